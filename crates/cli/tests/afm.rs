//! End-to-end tests of `soot deposit` and `soot indent` (issue 19): short
//! runs of small aggregates, the tip's path against Eq. 25, pause and
//! resume, the same bytes at any thread count, and the refusals.

mod common;

use common::{ok, refused, stderr, summary};
use std::path::{Path, PathBuf};
use std::process::Output;

fn soot(args: &[&str], cwd: &Path) -> Output {
    common::soot_in(args, cwd, &[])
}

/// Rows of a CSV the program wrote, by header name.
fn csv(path: &Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header = lines.next().unwrap().split(',').map(String::from).collect();
    let rows = lines
        .map(|l| l.split(',').map(|c| c.parse().unwrap()).collect())
        .collect();
    (header, rows)
}

fn column(t: &(Vec<String>, Vec<Vec<f64>>), name: &str) -> Vec<f64> {
    let k = t.0.iter().position(|h| h == name).unwrap();
    t.1.iter().map(|r| r[k]).collect()
}

/// The primary radius, m.
const R: f64 = 14e-9;

/// A generated aggregate of `n` spheres (seed 1) resting on the plane z = 0
/// (its lowest sphere touching it), as a CSV file in `dir`: a deposited
/// aggregate without the cost of a deposition.
fn resting_aggregate(dir: &Path, n: usize) -> PathBuf {
    let raw = dir.join("raw.csv");
    ok(&soot(
        &[
            "generate",
            "--n",
            &n.to_string(),
            "--seed",
            "1",
            "--out",
            raw.to_str().unwrap(),
        ],
        dir,
    ));
    let (_, rows) = csv(&raw);
    let low = rows
        .iter()
        .map(|r| r[2] - r[3])
        .fold(f64::INFINITY, f64::min);
    let mut text = String::from("x,y,z,r\n");
    for r in rows {
        text += &format!("{:e},{:e},{:e},{:e}\n", r[0], r[1], r[2] - low, r[3]);
    }
    let path = dir.join("resting.csv");
    std::fs::write(&path, text).unwrap();
    path
}

/// Files of a run directory with their bytes, summaries without wall
/// times, the checkpoint left out (it holds wall time too).
fn run_files(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
                continue;
            }
            let name = p.strip_prefix(dir).unwrap().to_string_lossy().into_owned();
            if name.ends_with("checkpoint.bin") {
                continue;
            }
            let bytes = std::fs::read(&p).unwrap();
            let bytes = if name.ends_with(".json") {
                let text = String::from_utf8(bytes).unwrap();
                text.lines()
                    .filter(|l| {
                        !l.contains("wall_seconds")
                            && !l.contains("steps_per_second")
                            && !l.contains("steps_this_invocation")
                            && !l.contains("\"jobs\"")
                    })
                    .collect::<Vec<_>>()
                    .join("\n")
                    .into_bytes()
            } else {
                bytes
            };
            out.push((name, bytes));
        }
    }
    out.sort();
    out
}

/// A deposition of 20 spheres dropped from 0.5 nm: its lowest sphere meets
/// the substrate within the first nanosecond; the necks keep the shape.
#[test]
fn a_deposition_lands_and_keeps_its_shape() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("dep");
    let (gap, v, dt) = (0.5e-9, 1.0, 2e-14);
    let o = soot(
        &[
            "deposit",
            "--n",
            "20",
            "--gap",
            "5e-10",
            "--dt",
            "2e-14",
            "--duration",
            "3e-9",
            "--quiet",
            "--plot",
            "--vtk-every",
            "50000",
            "--out",
            out.to_str().unwrap(),
        ],
        tmp.path(),
    );
    let s = summary(&out);
    let d = &s["deposition"];
    // 3 ns is too short to come to rest: the branch that touched first
    // rebounds while the aggregate turns, which is said, with exit code 1.
    match d["status"].as_str().unwrap() {
        "landed" | "anchored" => ok(&o),
        "rebounding" => {
            assert_eq!(o.status.code(), Some(1));
            assert!(stderr(&o).contains("still coming down"), "{}", stderr(&o));
        }
        other => panic!("status {other}: {}", stderr(&o)),
    }
    // The lowest sphere falls at 1 m/s, sped up only by the attraction:
    // it arrives within gap / v, and after half of it (the saturated
    // attraction, 0.22 nN on 2e-20 kg, cannot double the speed in 0.5 ns).
    let first = d["first_contact_time"].as_f64().unwrap();
    assert!(first <= gap / v + dt && first > 0.5 * gap / v, "{first:e}");
    let ts = csv(&out.join("timeseries.csv"));
    let z_low = column(&ts, "z_lowest");
    assert!((z_low[0] - gap).abs() < 1e-15, "{}", z_low[0]);
    // All neighbours necked: the bonds hold the distances to k_n
    // deformations (1e-14 m), far below the coordination rule's 0.28 nm.
    let c = column(&ts, "coordination_number");
    assert!(c.iter().all(|&x| x == c[0]), "{c:?}");
    let c3 = column(&ts, "convexity_3d");
    assert!(c3.iter().all(|&x| (x - c3[0]).abs() < 1e-3), "{c3:?}");
    assert_eq!(s["necks"], s["neck_candidates"]);
    for f in [
        "final.csv",
        "plot.png",
        "deposit.pvd",
        "vtk/substrate_0000000000.vtp",
    ] {
        assert!(out.join(f).is_file(), "{f}");
    }
    let pvd = std::fs::read_to_string(out.join("deposit.pvd")).unwrap();
    assert!(pvd.contains("part=\"1\" file=\"vtk/substrate_"), "{pvd}");
}

/// The tip's displacement in force_curve.csv is the integral of Eq. 25,
/// z' = 1.5 tanh(1e8 (t - 1.08e-8)), checked against a Simpson quadrature
/// of it (error below 1e-20 m at these steps).
#[test]
fn the_tip_follows_eq_25_and_its_force_is_filtered() {
    let tmp = tempfile::tempdir().unwrap();
    let agg = resting_aggregate(tmp.path(), 15);
    let out = tmp.path().join("ind");
    ok(&soot(
        &[
            "indent",
            "--aggregate",
            agg.to_str().unwrap(),
            "--dt",
            "2e-14",
            "--duration",
            "2e-8",
            "--force-samples",
            "200",
            "--quiet",
            "--plot",
            "--out",
            out.to_str().unwrap(),
        ],
        tmp.path(),
    ));
    let curve = csv(&out.join("force_curve.csv"));
    assert_eq!(curve.1.len(), 201);
    let (t, d) = (column(&curve, "t"), column(&curve, "tip_displacement"));
    let v = |t: f64| 1.5 * (1e8 * (t - 1.08e-8)).tanh();
    let mut lowest = 0.0f64;
    for (&t, &d) in t.iter().zip(&d) {
        let m = 2000;
        let h = t / m as f64;
        let simpson = (0..=m)
            .map(|k| {
                let w = if k == 0 || k == m {
                    1.0
                } else if k % 2 == 1 {
                    4.0
                } else {
                    2.0
                };
                w * v(k as f64 * h)
            })
            .sum::<f64>()
            * h
            / 3.0;
        assert!(
            (d - simpson).abs() < 1e-17,
            "t = {t:e}: {d:e} vs {simpson:e}"
        );
        lowest = lowest.min(d);
    }
    // The turning point: (1.5 / 1e8) ln cosh(1.08) below the start, 7.48 nm.
    let turn = -1.5e-8 * 1.08f64.cosh().ln();
    assert!((lowest - turn).abs() < 1e-11, "{lowest:e} vs {turn:e}");
    let z = column(&curve, "tip_z");
    assert!((z[0] - d[0] - (z[1] - d[1])).abs() < 1e-20);
    let s = summary(&out);
    let i = &s["indentation"];
    assert!(i["pull_off_force"].as_f64().unwrap() > 0.0);
    assert!(i["snap_in_force"].as_f64().unwrap() >= 0.0);
    // The pull-off is read on the retraction, after the turning point.
    let at = i["pull_off_displacement"].as_f64().unwrap();
    let turned = t.iter().zip(&d).position(|(_, &d)| d == lowest).unwrap();
    let pull_at = d.iter().position(|&x| x == at).unwrap();
    assert!(
        pull_at >= turned,
        "pull-off at sample {pull_at}, turn at {turned}"
    );
    assert!(i["fragments"].as_u64().unwrap() >= 1);
    assert!(out.join("plot.png").is_file());
}

#[test]
fn an_indentation_paused_and_resumed_ends_bit_identical() {
    let tmp = tempfile::tempdir().unwrap();
    let agg = resting_aggregate(tmp.path(), 15);
    let args = |out: &Path| -> Vec<String> {
        [
            "indent",
            "--aggregate",
            agg.to_str().unwrap(),
            "--dt",
            "2e-14",
            "--duration",
            "4e-10",
            "--force-samples",
            "50",
            "--vtk-every",
            "5000",
            "--quiet",
            "--out",
            out.to_str().unwrap(),
        ]
        .map(String::from)
        .to_vec()
    };
    let straight = tmp.path().join("straight");
    let a = args(&straight);
    ok(&soot(
        &a.iter().map(String::as_str).collect::<Vec<_>>(),
        tmp.path(),
    ));
    let paused = tmp.path().join("paused");
    let mut a = args(&paused);
    a.extend(["--max-steps", "7777"].map(String::from));
    let o = soot(
        &a.iter().map(String::as_str).collect::<Vec<_>>(),
        tmp.path(),
    );
    ok(&o);
    assert_eq!(summary(&paused)["stop"]["reason"], "max_steps");
    ok(&soot(
        &["indent", "--resume", paused.to_str().unwrap(), "--quiet"],
        tmp.path(),
    ));
    assert_eq!(run_files(&straight), run_files(&paused));
}

#[test]
fn ensembles_give_the_same_bytes_at_any_thread_count() {
    let tmp = tempfile::tempdir().unwrap();
    let agg = resting_aggregate(tmp.path(), 15);
    let run = |jobs: &str| {
        let out = tmp.path().join(format!("ens-{jobs}"));
        ok(&soot(
            &[
                "indent",
                "--aggregate",
                agg.to_str().unwrap(),
                "--dt",
                "2e-14",
                "--duration",
                "2e-10",
                "--force-samples",
                "20",
                "--seeds",
                "1-3",
                "--jobs",
                jobs,
                "--quiet",
                "--out",
                out.to_str().unwrap(),
            ],
            tmp.path(),
        ));
        run_files(&out)
    };
    let one = run("1");
    assert!(one.iter().any(|(n, _)| n == "ensemble.csv"));
    assert_eq!(one, run("2"));
    let dep = |jobs: &str| {
        let out = tmp.path().join(format!("dep-{jobs}"));
        ok(&soot(
            &[
                "deposit",
                "--n",
                "12",
                "--dt",
                "2e-14",
                "--duration",
                "2e-10",
                "--seeds",
                "4-5",
                "--jobs",
                jobs,
                "--orientation",
                "random",
                "--quiet",
                "--out",
                out.to_str().unwrap(),
            ],
            tmp.path(),
        ));
        run_files(&out)
    };
    assert_eq!(dep("1"), dep("2"));
}

#[test]
fn bad_scenes_are_refused_with_their_cause_and_no_files() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    // An aggregate as generated: centred on the origin, half below the substrate.
    let raw = dir.join("raw.csv");
    ok(&soot(
        &["generate", "--n", "10", "--out", raw.to_str().unwrap()],
        dir,
    ));
    let out = dir.join("below");
    refused(
        &soot(
            &[
                "indent",
                "--aggregate",
                raw.to_str().unwrap(),
                "--quiet",
                "--out",
                out.to_str().unwrap(),
            ],
            dir,
        ),
        "below the substrate",
    );
    assert!(!out.exists());
    // Two spheres: 0 rests on the substrate, 1 floats beside it where the
    // tip above 0 would enclose it; 1 is free from above too.
    let two = dir.join("two.csv");
    std::fs::write(
        &two,
        format!(
            "x,y,z,r\n0,0,{:e},{R:e}\n{:e},0,{:e},{R:e}\n",
            R,
            3.0 * R,
            7.0 * R
        ),
    )
    .unwrap();
    let o = soot(
        &[
            "indent",
            "--aggregate",
            two.to_str().unwrap(),
            "--tip-particle",
            "0",
            "--quiet",
            "--out",
            out.to_str().unwrap(),
        ],
        dir,
    );
    refused(&o, "the tip starts inside the aggregate");
    assert!(!out.exists());
    refused(
        &soot(
            &[
                "indent",
                "--aggregate",
                two.to_str().unwrap(),
                "--tip-particle",
                "5",
                "--quiet",
                "--out",
                out.to_str().unwrap(),
            ],
            dir,
        ),
        "indentation.tip_particle = 5",
    );
    // Particle 0 is hindered by a sphere right above it.
    let stacked = dir.join("stacked.csv");
    std::fs::write(
        &stacked,
        format!("x,y,z,r\n0,0,{:e},{R:e}\n0,0,{:e},{R:e}\n", R, 3.0 * R),
    )
    .unwrap();
    refused(
        &soot(
            &[
                "indent",
                "--aggregate",
                stacked.to_str().unwrap(),
                "--tip-particle",
                "0",
                "--quiet",
                "--out",
                out.to_str().unwrap(),
            ],
            dir,
        ),
        "hindered from above",
    );
    // Seeded choice: the tip goes above the particle it clears.
    let ok_out = dir.join("two-seeded");
    ok(&soot(
        &[
            "indent",
            "--aggregate",
            two.to_str().unwrap(),
            "--duration",
            "1e-11",
            "--quiet",
            "--out",
            ok_out.to_str().unwrap(),
        ],
        dir,
    ));
    assert_eq!(summary(&ok_out)["indentation"]["tip_particle"], 1);
    // An empty seed list, a directory that holds no deposition, a bad key.
    for (args, needle) in [
        (vec!["indent", "--seeds", "", "--quiet"], "--seeds"),
        (
            vec!["deposit", "--seeds", "3-1", "--quiet"],
            "ends before it starts",
        ),
        (
            vec!["indent", "--deposited", dir.to_str().unwrap(), "--quiet"],
            "no deposition there",
        ),
        (
            vec!["deposit", "--gap", "-1e-9", "--quiet"],
            "deposition.gap",
        ),
        (
            vec!["indent", "--necking", "1.5", "--quiet"],
            "indentation.necking",
        ),
    ] {
        let mut a = args.clone();
        a.extend(["--out", out.to_str().unwrap()]);
        refused(&soot(&a, dir), needle);
        assert!(!out.exists(), "{args:?} left {}", out.display());
    }
}

#[test]
fn the_reference_parameter_file_configures_both_scenes() {
    let tmp = tempfile::tempdir().unwrap();
    let reference =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/reference_parameters.toml");
    let cfg = reference.to_str().unwrap();
    for (scene, others) in [
        (
            "deposit",
            &[
                "[restructuring]",
                "[indentation]",
                "[capillary]",
                "vdw.hamaker_tip",
            ][..],
        ),
        ("indent", &["[restructuring]", "[capillary]"][..]),
    ] {
        let from_file = soot(&[scene, "--config", cfg, "--print-config"], tmp.path());
        ok(&from_file);
        let defaults = soot(&[scene, "--print-config"], tmp.path());
        assert_eq!(
            String::from_utf8_lossy(&from_file.stdout),
            String::from_utf8_lossy(&defaults.stdout)
                .replace("dt = \"auto\"", "dt = 0.00000000000005"),
            "{scene}: the reference values are the defaults (the paper's dt instead of auto)"
        );
        for key in others {
            assert!(
                stderr(&from_file).contains(key),
                "{scene}: {key:?} not in {}",
                stderr(&from_file)
            );
        }
    }
}
