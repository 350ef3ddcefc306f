//! End-to-end tests of `soot restructure` (issue 5): the physics of short
//! runs on a 30-particle aggregate, the time-step refusal and the guard,
//! checkpoint/resume equality, determinism, and input errors.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn soot(args: &[&str], cwd: &Path) -> Output {
    soot_env(args, cwd, &[])
}

fn soot_env(args: &[&str], cwd: &Path, env: &[(&str, &str)]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_soot"))
        .arg("restructure")
        .args(args)
        .envs(env.iter().copied())
        .current_dir(cwd)
        .output()
        .expect("run soot")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// The x of line `line` (0-based, the header is 0) of a CSV the program wrote.
fn first_x(csv: &str, line: usize) -> f64 {
    let row = csv.lines().nth(line).expect("the line");
    row.split(',').next().unwrap().parse().unwrap()
}

/// `o` was refused as a usage error (exit 2) with `needle` in its message.
fn refused(o: &Output, needle: &str) {
    assert_eq!(o.status.code(), Some(2), "{}", stderr(o));
    assert!(
        stderr(o).contains(needle),
        "{needle:?} not in {}",
        stderr(o)
    );
}

fn ok(o: &Output) {
    assert!(
        o.status.success(),
        "exit {:?}\nstdout:\n{}\nstderr:\n{}",
        o.status.code(),
        String::from_utf8_lossy(&o.stdout),
        stderr(o)
    );
}

/// Columns of `timeseries.csv` by header name.
fn timeseries(dir: &Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let text = std::fs::read_to_string(dir.join("timeseries.csv")).unwrap();
    let mut lines = text.lines();
    let header: Vec<String> = lines.next().unwrap().split(',').map(String::from).collect();
    let rows = lines
        .map(|l| l.split(',').map(|c| c.parse::<f64>().unwrap()).collect())
        .collect();
    (header, rows)
}

fn column(rows: &[Vec<f64>], header: &[String], name: &str) -> Vec<f64> {
    let k = header.iter().position(|h| h == name).unwrap();
    rows.iter().map(|r| r[k]).collect()
}

fn summary(dir: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap()
}

/// The 30-particle aggregate of the physics tests (generated, seed 1).
const SMALL: &[&str] = &["--n", "30", "--quiet"];

fn run_small(extra: &[&str], out: &Path) -> Output {
    run_small_env(extra, out, &[])
}

/// As [`run_small`], without `--quiet`, which silences the notes.
fn run_loud(extra: &[&str], out: &Path) -> Output {
    let mut args: Vec<&str> = SMALL.iter().copied().filter(|a| *a != "--quiet").collect();
    args.extend_from_slice(extra);
    args.extend_from_slice(&["--out", out.to_str().unwrap()]);
    soot(&args, out.parent().unwrap())
}

fn run_small_env(extra: &[&str], out: &Path, env: &[(&str, &str)]) -> Output {
    let mut args: Vec<&str> = SMALL.to_vec();
    args.extend_from_slice(extra);
    args.extend_from_slice(&["--out", out.to_str().unwrap()]);
    soot_env(&args, out.parent().unwrap(), env)
}

#[test]
fn no_necks_compacts_coordination_rises_and_rg_falls() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("r");
    let o = run_small(
        &["--necking", "0", "--dt", "5e-14", "--duration", "2e-9"],
        &out,
    );
    ok(&o);
    let (h, rows) = timeseries(&out);
    assert_eq!(h.join(","), "t,coordination_number,convexity_3d,convexity_2d,radius_of_gyration,kinetic_energy,bonds,contacts");
    assert!(rows.len() >= 200, "{} rows", rows.len());
    let c = column(&rows, &h, "coordination_number");
    let rg = column(&rows, &h, "radius_of_gyration");
    let bonds = column(&rows, &h, "bonds");
    let (c0, c1) = (c[0], *c.last().unwrap());
    let (rg0, rg1) = (rg[0], *rg.last().unwrap());
    assert!(c1 > c0 + 0.5, "coordination number {c0} -> {c1}");
    assert!(rg1 < 0.95 * rg0, "Rg {rg0:e} -> {rg1:e}");
    assert!(bonds.iter().all(|&b| b == 0.0));
    let t = column(&rows, &h, "t");
    assert_eq!(t[0], 0.0);
    assert!((t.last().unwrap() - 2e-9).abs() < 1e-20);
    // The summary agrees with the series and names the stop.
    let s = summary(&out);
    assert_eq!(s["steps"], 40000);
    assert_eq!(s["stop"]["reason"], "duration");
    assert!((s["initial"]["coordination_number"].as_f64().unwrap() - c0).abs() < 1e-12);
    assert!((s["final"]["coordination_number"].as_f64().unwrap() - c1).abs() < 1e-12);
    for key in ["wall_seconds", "steps_per_second"] {
        assert!(s[key].as_f64().unwrap() > 0.0, "{key}");
    }
    for key in [
        "coordination_number",
        "convexity_3d",
        "convexity_2d",
        "radius_of_gyration",
    ] {
        assert!(s["final"][key].is_number(), "final.{key}");
    }
    assert_eq!(
        s["parameters"]["restructuring"]["dt"].as_f64().unwrap(),
        5e-14
    );
    // final.csv: x,y,z,r of every particle; the stdout names the folder.
    let fin = std::fs::read_to_string(out.join("final.csv")).unwrap();
    assert!(fin.starts_with("x,y,z,r\n"));
    assert_eq!(fin.lines().count(), 31);
    assert!(String::from_utf8_lossy(&o.stdout).contains(out.to_str().unwrap()));
    assert!(stderr(&o).contains("critical dt"), "{}", stderr(&o));
}

#[test]
fn full_necking_keeps_coordination_within_ten_percent() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("r");
    ok(&run_small(
        &[
            "--necking",
            "1",
            "--dt",
            "1e-14",
            "--duration",
            "2e-9",
            "--samples",
            "50",
        ],
        &out,
    ));
    let (h, rows) = timeseries(&out);
    let c = column(&rows, &h, "coordination_number");
    let bonds = column(&rows, &h, "bonds");
    assert!(bonds[0] > 0.0 && bonds.iter().all(|&b| b == bonds[0]));
    let (c0, c1) = (c[0], *c.last().unwrap());
    assert!(
        (c1 - c0).abs() < 0.1 * c0,
        "coordination number {c0} -> {c1}"
    );
}

#[test]
fn absurd_dt_is_refused_naming_both_numbers() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("r");
    let o = run_small(&["--dt", "1e-9", "--duration", "1e-8"], &out);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(e.contains("dt = 1e-9 s"), "{e}");
    let crit: f64 = e
        .split("critical time step ")
        .nth(1)
        .and_then(|r| r.split_whitespace().next())
        .and_then(|x| x.parse().ok())
        .unwrap_or_else(|| panic!("no critical time step in: {e}"));
    assert!(crit > 1e-15 && crit < 1e-11, "{crit:e}");
    assert!(e.contains("--force"), "{e}");
    assert!(!out.exists(), "a refused run must not create its folder");
    // The number given is the threshold itself: 1 % above it is refused,
    // 1 % below it runs.
    let above = format!("{:e}", 1.01 * crit);
    let o = run_small(&["--dt", &above, "--duration", "1e-8"], &out);
    assert_eq!(o.status.code(), Some(2), "dt {above}: {}", stderr(&o));
    let below = format!("{:e}", 0.99 * crit);
    let o = run_small(
        &["--dt", &below, "--duration", "1e-8", "--max-steps", "1"],
        &out,
    );
    ok(&o);
}

#[test]
fn forced_unstable_dt_is_stopped_by_the_guard() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("r");
    let o = run_small(&["--dt", "2e-11", "--duration", "1e-8", "--force"], &out);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    let e = stderr(&o);
    for needle in [
        "guard:",
        "particle",
        "step",
        "t = ",
        "likely cause",
        "exceeds the critical time step",
        "last_good.csv",
    ] {
        assert!(e.contains(needle), "missing {needle:?} in: {e}");
    }
    let last = std::fs::read_to_string(out.join("last_good.csv")).unwrap();
    assert_eq!(last.lines().count(), 31);
    assert!(last
        .lines()
        .skip(1)
        .all(|l| l.split(',').all(|c| c.parse::<f64>().unwrap().is_finite())));
    let s = summary(&out);
    assert_eq!(s["stop"]["reason"], "guard");
    assert_eq!(s["stop"]["complete"], false);
    assert!(s["stop"]["message"].as_str().unwrap().contains("guard"));
    // Without --vtk-every the orientations are not integrated, and not written.
    let vtp = std::fs::read_to_string(out.join("last_good.vtp")).unwrap();
    assert!(vtp.contains("NumberOfPoints=\"30\"") && !vtp.contains("Name=\"rotation\""));
    assert!(!out.join("final.csv").exists());
}

#[test]
fn checkpoint_resume_is_bit_identical_to_a_straight_run() {
    let tmp = tempfile::tempdir().unwrap();
    let (a, b) = (tmp.path().join("a"), tmp.path().join("b"));
    // Half the pairs necked: bond springs and contact springs both carry history across the pause.
    let common = [
        "--necking",
        "0.5",
        "--dt",
        "2e-14",
        "--duration",
        "2.4e-10",
        "--samples",
        "40",
        "--vtk-every",
        "3000",
        "--plot",
    ];
    ok(&run_small(&common, &a));
    // Interrupted after 5013 of 12000 steps (between samples, snapshots and
    // neighbour-list rebuilds), with periodic checkpoints.
    let mut paused: Vec<&str> = common.to_vec();
    paused.extend_from_slice(&["--checkpoint-every", "2000", "--max-steps", "5013"]);
    ok(&run_small(&paused, &b));
    let s = summary(&b);
    assert_eq!(s["stop"]["reason"], "max_steps");
    assert_eq!(s["steps"], 5013);
    assert!(s["necks"].as_u64().unwrap() > 0);
    assert!(b.join("checkpoint.bin").exists());
    let o = soot(&["--resume", b.to_str().unwrap(), "--quiet"], tmp.path());
    ok(&o);
    assert_eq!(summary(&b)["steps"], 12000);
    for f in [
        "final.csv",
        "timeseries.csv",
        "restructure.pvd",
        "plot.png",
        "vtk/step_0000009000.vtp",
        "vtk/step_0000012000.vtp",
    ] {
        let (x, y) = (
            std::fs::read(a.join(f)).unwrap(),
            std::fs::read(b.join(f)).unwrap(),
        );
        assert!(
            x == y,
            "{f} differs between the straight and the resumed run"
        );
    }
    // A finished run cannot be resumed again.
    let o = soot(&["--resume", b.to_str().unwrap(), "--quiet"], tmp.path());
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("already complete"), "{}", stderr(&o));
}

/// Every sphere's centre in a `final.csv`, m.
fn centres(dir: &Path) -> Vec<[f64; 3]> {
    let text = std::fs::read_to_string(dir.join("final.csv")).unwrap();
    text.lines()
        .skip(1)
        .map(|l| {
            let v: Vec<f64> = l.split(',').take(3).map(|x| x.parse().unwrap()).collect();
            [v[0], v[1], v[2]]
        })
        .collect()
}

#[test]
fn slow_every_steps_with_respa_resumes_to_the_same_bytes_and_refuses_bad_outer_steps() {
    let tmp = tempfile::tempdir().unwrap();
    let (a, b, v) = (
        tmp.path().join("a"),
        tmp.path().join("b"),
        tmp.path().join("v"),
    );
    let common = [
        "--necking",
        "0.5",
        "--duration",
        "3e-11",
        "--samples",
        "12",
        "--slow-every",
        "10",
    ];
    ok(&run_small(&common, &a));
    let s = summary(&a);
    assert_eq!(s["integrator"], "respa");
    assert_eq!(s["slow_every"], 10);
    assert!(std::fs::read_to_string(a.join("config.toml"))
        .unwrap()
        .contains("slow_every = 10"));
    // Asked to pause within an outer step, it pauses at its end; resumed,
    // the same bytes.
    let mut paused: Vec<&str> = common.to_vec();
    paused.extend_from_slice(&["--checkpoint-every", "1000", "--max-steps", "2503"]);
    ok(&run_small(&paused, &b));
    assert_eq!(summary(&b)["steps"], 2510);
    let o = soot(&["--resume", b.to_str().unwrap()], tmp.path());
    ok(&o);
    assert!(
        stderr(&o).contains(
            "slow_every = 10 (multiple time stepping) was compared with the paper's settings over whole runs only at 70 % necks"
        ),
        "a resumed run at 50 % necks must say where Respa was checked: {}",
        stderr(&o)
    );
    for f in ["final.csv", "timeseries.csv"] {
        assert!(
            std::fs::read(a.join(f)).unwrap() == std::fs::read(b.join(f)).unwrap(),
            "{f} differs between the straight and the resumed run"
        );
    }
    // Where it was checked (70 % necks, the paper's dt, K <= 20), no note.
    let o = run_loud(
        &[
            "--necking",
            "0.7",
            "--duration",
            "1e-12",
            "--slow-every",
            "10",
        ],
        &tmp.path().join("w"),
    );
    ok(&o);
    assert!(
        !stderr(&o).contains("multiple time stepping"),
        "no note at the checked settings: {}",
        stderr(&o)
    );
    // An ensemble outside them says so once, not once per member.
    let o = run_loud(
        &[
            "--necking",
            "0",
            "--seeds",
            "1-2",
            "--duration",
            "1e-12",
            "--slow-every",
            "10",
        ],
        &tmp.path().join("e2"),
    );
    ok(&o);
    assert_eq!(
        stderr(&o)
            .matches("(multiple time stepping) was compared")
            .count(),
        1,
        "{}",
        stderr(&o)
    );
    // Velocity Verlet over the same 6,000 steps ends within 1e-6 r: the
    // accuracy study puts the difference near 1e-8 r after 10,000 steps.
    ok(&run_small(&common[..6], &v));
    assert_eq!(summary(&v)["integrator"], "velocity-verlet");
    let worst = centres(&a)
        .iter()
        .zip(centres(&v))
        .map(|(x, y)| (0..3).map(|d| (x[d] - y[d]).abs()).fold(0.0, f64::max))
        .fold(0.0, f64::max);
    assert!(
        worst > 0.0 && worst < 1e-6 * 14e-9,
        "largest difference {worst:e} m"
    );
    // An outer step the stiffest spring does not allow, and nonsense.
    let short = ["--duration", "5e-11"];
    let o = run_small(
        &[&short[..], &["--slow-every", "1000"]].concat(),
        &tmp.path().join("c"),
    );
    refused(
        &o,
        "restructuring.slow_every: the outer step of respa, slow_every = 1000 steps",
    );
    let o = run_small(
        &[&short[..], &["--slow-every", "0"]].concat(),
        &tmp.path().join("d"),
    );
    refused(&o, "restructuring.slow_every = 0: must be 1 to 100000");
    let o = run_small(
        &[&short[..], &["--slow-every", "3"]].concat(),
        &tmp.path().join("e"),
    );
    refused(&o, "restructuring.duration / dt = 10000 steps is not a multiple of restructuring.slow_every = 3");
    let o = soot(
        &["--resume", b.to_str().unwrap(), "--slow-every", "5"],
        tmp.path(),
    );
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
}

#[test]
fn a_run_completed_after_a_pause_cannot_be_resumed_again() {
    // Only the pause writes a checkpoint here (no --checkpoint-every), so the
    // completed run must replace it, or a second --resume would redo the tail.
    let tmp = tempfile::tempdir().unwrap();
    let b = tmp.path().join("b");
    let args: Vec<&str> = "--necking 0.3 --dt 2e-14 --duration 4e-11 --max-steps 700"
        .split(' ')
        .collect();
    ok(&run_small(&args, &b));
    assert_eq!(summary(&b)["steps"], 700);
    ok(&soot(
        &["--resume", b.to_str().unwrap(), "--quiet"],
        tmp.path(),
    ));
    assert_eq!(summary(&b)["steps"], 2000);
    let o = soot(&["--resume", b.to_str().unwrap(), "--quiet"], tmp.path());
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("already complete (2000 of 2000 steps)"),
        "{}",
        stderr(&o)
    );
}

/// Also whatever vector instructions the machine has: the second run uses
/// the portable loops, the first the widest this CPU runs.
#[test]
fn same_inputs_give_the_same_bytes() {
    let tmp = tempfile::tempdir().unwrap();
    let (a, b) = (tmp.path().join("a"), tmp.path().join("b"));
    let args = [
        "--necking",
        "0.5",
        "--dt",
        "2e-14",
        "--duration",
        "2e-10",
        "--samples",
        "20",
        "--vtk-every",
        "5000",
    ];
    ok(&run_small(&args, &a));
    ok(&run_small_env(&args, &b, &[("SOOT_SIMD", "portable")]));
    assert_eq!(summary(&b)["simd"], "portable");
    // The first run's tier is this process's: the widest, unless SOOT_SIMD lowers it.
    assert_eq!(summary(&a)["simd"], dem_core::simd::tier().name());
    for f in [
        "final.csv",
        "timeseries.csv",
        "initial.csv",
        "config.toml",
        "restructure.pvd",
        "vtk/step_0000010000.vtp",
    ] {
        assert_eq!(
            std::fs::read(a.join(f)).unwrap(),
            std::fs::read(b.join(f)).unwrap(),
            "{f}"
        );
    }
    let vtp = std::fs::read_to_string(a.join("vtk/step_0000000000.vtp")).unwrap();
    for name in [
        "Name=\"radius\"",
        "Name=\"velocity\"",
        "Name=\"rotation\"",
        "Name=\"bonded\"",
    ] {
        assert!(vtp.contains(name), "{name}");
    }
    let pvd = std::fs::read_to_string(a.join("restructure.pvd")).unwrap();
    assert_eq!(pvd.matches("<DataSet").count(), 3);
}

#[test]
fn an_unknown_simd_tier_is_named_and_the_widest_used() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("r");
    let o = run_small_env(&["--duration", "1e-12"], &out, &[("SOOT_SIMD", "sse9")]);
    ok(&o);
    assert!(
        stderr(&o)
            .contains("note: SOOT_SIMD=\"sse9\" names no vector tier (portable, avx2, avx512)"),
        "{}",
        stderr(&o)
    );
    assert_eq!(summary(&out)["simd"], dem_core::simd::Tier::best().name());
}

#[test]
fn print_config_is_complete_toml_that_round_trips() {
    let tmp = tempfile::tempdir().unwrap();
    let o = soot(
        &["--print-config", "--psi", "2e-9", "--necking", "0.7"],
        tmp.path(),
    );
    ok(&o);
    let text = String::from_utf8(o.stdout).unwrap();
    let v: toml::Value = toml::from_str(&text).unwrap();
    for section in [
        "restructuring",
        "aggregate",
        "particle",
        "neighbor_list",
        "friction",
        "bond",
        "vdw",
        "capillary",
        "analysis",
        "guard",
        "steady",
        "output",
    ] {
        assert!(v.get(section).is_some(), "missing [{section}] in:\n{text}");
    }
    assert_eq!(v["capillary"]["psi"].as_float(), Some(2e-9));
    assert_eq!(v["restructuring"]["necking"].as_float(), Some(0.7));
    assert_eq!(v["restructuring"]["dt"].as_float(), Some(5e-15));
    assert_eq!(v["neighbor_list"]["verlet_radius"].as_float(), Some(70e-9));
    // Feeding it back gives the same configuration.
    let path = tmp.path().join("c.toml");
    std::fs::write(&path, &text).unwrap();
    let o2 = soot(
        &["--print-config", "--config", path.to_str().unwrap()],
        tmp.path(),
    );
    ok(&o2);
    assert_eq!(String::from_utf8(o2.stdout).unwrap(), text);
    assert!(
        !tmp.path().join("runs").exists(),
        "--print-config must not run"
    );
}

#[test]
fn malformed_config_gives_clear_errors() {
    let tmp = tempfile::tempdir().unwrap();
    let cases: [(&str, &[&str]); 9] = [
        ("[restructuring]\ndtt = 1e-15\n", &["dtt", "bad.toml"]),
        // Impossible values named as such, not as their consequences (an
        // absurd dt to suggest).
        (
            "[particle]\nradius = 1e-30\n",
            &["radii (1e-30 m, particle.radius) are outside 1e-10 to 1e-3 m"],
        ),
        (
            "[particle]\ndensity = 1e-300\n",
            &["critical time step is 0e0 s", "particle.density"],
        ),
        (
            "[friction]\nk_n = 1e300\n",
            &["critical time step is 0e0 s", "stiffest 1e300 N/m"],
        ),
        // Refused without necks too (the default necking is 0), where the
        // bond model is not built.
        ("[bond]\nk_n = nan\n", &["bond.k_n = NaN"]),
        ("[bond]\nk_r = -1e5\n", &["bond.k_r"]),
        ("[capillary]\npsi = \"strong\"\n", &["psi", "bad.toml"]),
        ("[restructuring\n", &["bad.toml"]),
        (
            "[restructuring]\nnecking = 2.0\n",
            &["restructuring.necking"],
        ),
    ];
    for (text, needles) in cases {
        let path = tmp.path().join("bad.toml");
        std::fs::write(&path, text).unwrap();
        let o = soot(&["--config", path.to_str().unwrap(), "--quiet"], tmp.path());
        assert_eq!(o.status.code(), Some(2), "{text:?}: {}", stderr(&o));
        for n in needles {
            assert!(
                stderr(&o).contains(n),
                "{text:?}: {n:?} not in {}",
                stderr(&o)
            );
        }
    }
    let o = soot(&["--config", "/nonexistent/x.toml"], tmp.path());
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("/nonexistent/x.toml"));
    // Negative values are values, and get the parameter's own message.
    for (flag, value, needle) in [
        ("--dt", "-1", "restructuring.dt"),
        ("--dt", "-1e-15", "restructuring.dt"),
        ("--psi", "-1", "capillary.psi"),
        ("--seeds", "-3-2", "--seeds"),
    ] {
        let o = soot(&[flag, value, "--quiet"], tmp.path());
        assert_eq!(o.status.code(), Some(2), "{flag}: {}", stderr(&o));
        assert!(
            stderr(&o).contains(needle),
            "{flag} {value}: {}",
            stderr(&o)
        );
    }
    // A signed exponent too, where clap's negative-number test fails, also
    // after an option's alias.
    for flag in ["--radius", "--geometric-mean"] {
        let o = Command::new(env!("CARGO_BIN_EXE_soot"))
            .args(["generate", "--n", "20", flag, "-1e-8", "--out", "x.csv"])
            .current_dir(tmp.path())
            .output()
            .unwrap();
        refused(&o, "--radius: must be finite and positive");
    }
}

#[test]
fn malformed_aggregate_file_gives_clear_errors() {
    let tmp = tempfile::tempdir().unwrap();
    let cases: [(&str, &str); 6] = [
        ("x,y,z,r\n0,0,0,1.4e-8\n2.8e-8,0,0\n", "missing column"),
        // Millimetres read as metres: the radius is named, with the unit
        // it was read in, not the Verlet radius it overflows.
        (
            "x,y,z,r\n0,0,0,1.4e-5\n2.8e-5,0,0,1.4e-5\n",
            "must exceed the largest diameter, 2.8e-5 m (radius 1.4e-5 m, /",
        ),
        (
            "x,y,z,r\n0,0,0,1.4e-8\n2.8e-8,0,0,1.4e-8\n0,0,0,1.4e-8\n",
            "duplicated or misplaced sphere",
        ),
        (
            "x,y,z,r\n0,0,0,1.4e-8\n2.8e-8,0,0,1.4e-8\n0,1e300,0,1.4e-8\n",
            "radii from the aggregate's centre",
        ),
        (
            "x,y,z,r\n0,0,0,1.4e-8\n2.8e-8,0,zero,1.4e-8\n",
            "not a number",
        ),
        ("", "no spheres"),
    ];
    for (text, needle) in cases {
        let path = tmp.path().join("agg.csv");
        std::fs::write(&path, text).unwrap();
        let o = soot(
            &["--aggregate", path.to_str().unwrap(), "--quiet"],
            tmp.path(),
        );
        assert_eq!(o.status.code(), Some(2), "{text:?}: {}", stderr(&o));
        assert!(
            stderr(&o).contains(needle) && stderr(&o).contains("agg.csv"),
            "{text:?}: {}",
            stderr(&o)
        );
    }
    let o = soot(&["--aggregate", "missing.csv"], tmp.path());
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("missing.csv"));
    assert!(!tmp
        .path()
        .join("runs")
        .join("restructure-missing-necking0-001")
        .exists());
}

#[test]
fn aggregate_file_runs_and_default_folders_never_overwrite() {
    let tmp = tempfile::tempdir().unwrap();
    // Three touching spheres in a bent chain, in the authors' `r x y z` radius units.
    let path = tmp.path().join("chain.txt");
    std::fs::write(&path, "1 0 0 0\n1 2 0 0\n1 2 2 0\n1 4 2 0\n").unwrap();
    let args = [
        "--aggregate",
        "chain.txt",
        "--dt",
        "5e-14",
        "--duration",
        "1e-10",
        "--samples",
        "10",
        "--quiet",
    ];
    ok(&soot(&args, tmp.path()));
    ok(&soot(&args, tmp.path()));
    let runs: Vec<PathBuf> = {
        let mut v: Vec<PathBuf> = std::fs::read_dir(tmp.path().join("runs"))
            .unwrap()
            .map(|e| e.unwrap().path())
            .collect();
        v.sort();
        v
    };
    assert_eq!(runs.len(), 2, "{runs:?}");
    assert!(
        runs[0].ends_with("restructure-chain-necking0-001")
            && runs[1].ends_with("restructure-chain-necking0-002"),
        "{runs:?}"
    );
    let s = summary(&runs[0]);
    assert_eq!(s["particles"], 4);
    assert_eq!(s["aggregate"]["source"], "file");
    let init = std::fs::read_to_string(runs[0].join("initial.csv")).unwrap();
    assert!(
        init.lines()
            .nth(2)
            .unwrap()
            .starts_with("2.8e-8,0e0,0e0,1.4e-8"),
        "{init}"
    );
    // An explicit --out that already holds a run is refused, not overwritten.
    let o = soot(
        &[
            "--out",
            runs[0].to_str().unwrap(),
            "--duration",
            "1e-10",
            "--dt",
            "5e-14",
        ],
        tmp.path(),
    );
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("already holds a run"), "{}", stderr(&o));
}

#[test]
fn until_steady_stops_early_and_says_why() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = tmp.path().join("steady.toml");
    // A loose tolerance: steady as soon as the window is filled.
    std::fs::write(
        &cfg,
        "[steady]\nwindow = 2e-10\ncoordination_tolerance = 10.0\nconvexity_tolerance = 1.0\n",
    )
    .unwrap();
    let out = tmp.path().join("r");
    let o = run_small(
        &[
            "--config",
            cfg.to_str().unwrap(),
            "--until-steady",
            "--dt",
            "5e-14",
            "--duration",
            "2e-9",
            "--samples",
            "100",
        ],
        &out,
    );
    ok(&o);
    let s = summary(&out);
    assert_eq!(s["stop"]["reason"], "steady");
    assert_eq!(s["stop"]["complete"], true);
    assert!(s["stop"]["message"].as_str().unwrap().contains("steady"));
    let steps = s["steps"].as_u64().unwrap();
    assert!((4000..40000).contains(&steps), "{steps}");
    assert_eq!(s["parameters"]["steady"]["enabled"], true);
    // A window shorter than two samples is refused.
    let o = run_small(
        &[
            "--until-steady",
            "--duration",
            "2e-8",
            "--dt",
            "5e-14",
            "--samples",
            "2",
        ],
        &tmp.path().join("q"),
    );
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("steady.window"), "{}", stderr(&o));
}

#[test]
fn resume_rejects_garbage_and_conflicting_flags() {
    let tmp = tempfile::tempdir().unwrap();
    std::fs::write(tmp.path().join("checkpoint.bin"), b"not a checkpoint").unwrap();
    let o = soot(&["--resume", tmp.path().to_str().unwrap()], tmp.path());
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("not a `soot restructure` checkpoint"),
        "{}",
        stderr(&o)
    );
    let o = soot(
        &["--resume", tmp.path().to_str().unwrap(), "--dt", "1e-15"],
        tmp.path(),
    );
    assert_eq!(o.status.code(), Some(2));
}

/// `ensemble.csv` rows (without the header) and the member files that must
/// not depend on how the ensemble was run.
fn ensemble_files(dir: &Path, seeds: &[u64]) -> Vec<(String, Vec<u8>)> {
    let mut files: Vec<(String, Vec<u8>)> = [
        "ensemble.csv",
        "ensemble_timeseries.csv",
        "ensemble_plot.png",
    ]
    .iter()
    .map(|f| (f.to_string(), std::fs::read(dir.join(f)).unwrap()))
    .collect();
    for s in seeds {
        for f in ["final.csv", "timeseries.csv", "config.toml"] {
            let name = format!("seed-{s}/{f}");
            files.push((name.clone(), std::fs::read(dir.join(&name)).unwrap()));
        }
    }
    files
}

const ENSEMBLE: &[&str] = &[
    "--plot",
    "--necking",
    "0.3",
    "--dt",
    "2e-14",
    "--duration",
    "6e-11",
    "--samples",
    "6",
];

#[test]
fn ensemble_members_equal_single_runs_whatever_the_thread_count() {
    let tmp = tempfile::tempdir().unwrap();
    let (one, three, single) = (
        tmp.path().join("one"),
        tmp.path().join("three"),
        tmp.path().join("single"),
    );
    let with = |extra: &[&str], out: &Path| {
        let mut a = ENSEMBLE.to_vec();
        a.extend_from_slice(extra);
        run_small(&a, out)
    };
    ok(&with(&["--seeds", "1-3", "--jobs", "1"], &one));
    ok(&with(&["--seeds", "1-3", "--jobs", "3"], &three));
    ok(&with(&["--seed", "2"], &single));
    assert_eq!(
        ensemble_files(&one, &[1, 2, 3]),
        ensemble_files(&three, &[1, 2, 3])
    );
    // Member 2 is the run `--seed 2` makes.
    for f in ["final.csv", "timeseries.csv", "config.toml"] {
        assert_eq!(
            std::fs::read(one.join("seed-2").join(f)).unwrap(),
            std::fs::read(single.join(f)).unwrap(),
            "{f}"
        );
    }
    assert_ne!(
        std::fs::read(one.join("seed-1/final.csv")).unwrap(),
        std::fs::read(one.join("seed-2/final.csv")).unwrap()
    );
    // The statistics are those of the members' summaries.
    let e: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(one.join("ensemble.json")).unwrap()).unwrap();
    assert_eq!(e["members"], 3);
    assert_eq!(e["complete"], 3);
    let c: Vec<f64> = (1..=3)
        .map(|s| {
            summary(&one.join(format!("seed-{s}")))["final"]["coordination_number"]
                .as_f64()
                .unwrap()
        })
        .collect();
    let mean = c.iter().sum::<f64>() / 3.0;
    let got = e["final"]["coordination_number"]["mean"].as_f64().unwrap();
    assert!((got - mean).abs() <= 1e-15 * mean, "{got} vs {mean}");
    assert_eq!(e["final"]["coordination_number"]["n"], 3);
    let csv = std::fs::read_to_string(one.join("ensemble.csv")).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(lines.len(), 4);
    assert!(lines[0].starts_with("seed,status,steps,simulated_time,initial_coordination_number,"));
    assert!(lines[2].starts_with("2,complete,3000,"), "{}", lines[2]);
    let c2: f64 = lines[2].split(',').nth(8).unwrap().parse().unwrap();
    assert_eq!(
        c2, c[1],
        "ensemble.csv carries the member's value to the last bit"
    );
    // The time series: one row per sample, the members' mean at each; the last is the end state.
    let ts = std::fs::read_to_string(one.join("ensemble_timeseries.csv")).unwrap();
    let rows: Vec<Vec<f64>> = ts
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(|c| c.parse().unwrap()).collect())
        .collect();
    assert!(ts.starts_with(
        "t,members,coordination_number_mean,coordination_number_ci95,convexity_3d_mean,"
    ));
    assert_eq!(rows.len(), 7);
    assert!(rows.iter().all(|r| r.len() == 10 && r[1] == 3.0));
    assert_eq!(rows[6][0], 6e-11);
    assert!(
        (rows[6][2] - mean).abs() <= 1e-15 * mean,
        "{} vs {mean}",
        rows[6][2]
    );
    let ci = e["final"]["coordination_number"]["ci95_half_width"]
        .as_f64()
        .unwrap();
    assert!(
        (rows[6][3] - ci).abs() <= 1e-12 * ci.max(1e-30),
        "{} vs {ci}",
        rows[6][3]
    );
}

#[test]
fn an_ensemble_paused_and_resumed_matches_a_straight_one() {
    let tmp = tempfile::tempdir().unwrap();
    let (a, b) = (tmp.path().join("a"), tmp.path().join("b"));
    let with = |extra: &[&str], out: &Path| {
        let mut v = ENSEMBLE.to_vec();
        v.extend_from_slice(&["--seeds", "4,7"]);
        v.extend_from_slice(extra);
        run_small(&v, out)
    };
    ok(&with(&[], &a));
    let o = with(&["--max-steps", "1234"], &b);
    ok(&o);
    let csv = std::fs::read_to_string(b.join("ensemble.csv")).unwrap();
    assert!(
        csv.contains("\n4,paused,1234,") && csv.contains("\n7,paused,1234,"),
        "{csv}"
    );
    assert!(String::from_utf8_lossy(&o.stdout).contains("--resume"));
    let resume = |dir: &Path| {
        soot(
            &["--resume", dir.to_str().unwrap(), "--quiet", "--jobs", "2"],
            tmp.path(),
        )
    };
    ok(&resume(&b));
    assert_eq!(ensemble_files(&a, &[4, 7]), ensemble_files(&b, &[4, 7]));
    // Resumed from the checkpoints, not run again.
    for s in [4, 7] {
        assert_eq!(
            summary(&b.join(format!("seed-{s}")))["steps_this_invocation"],
            3000 - 1234
        );
    }
    let o = resume(&b);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("the ensemble is already complete (2 members)"),
        "{}",
        stderr(&o)
    );
    // A member lost before its first checkpoint starts again from its recorded configuration.
    std::fs::remove_dir_all(a.join("seed-7")).unwrap();
    ok(&resume(&a));
    assert_eq!(ensemble_files(&a, &[4, 7]), ensemble_files(&b, &[4, 7]));
    assert_eq!(summary(&a.join("seed-7"))["steps_this_invocation"], 3000);
    // A damaged checkpoint fails its member only; the others still finish.
    let c = tmp.path().join("c");
    ok(&with(&["--max-steps", "1234"], &c));
    std::fs::write(c.join("seed-7/checkpoint.bin"), b"not a checkpoint").unwrap();
    let o = resume(&c);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("1 of 2 members failed") && stderr(&o).contains("seed 7: "),
        "{}",
        stderr(&o)
    );
    let csv = std::fs::read_to_string(c.join("ensemble.csv")).unwrap();
    assert!(
        csv.contains("\n4,complete,3000,") && csv.contains("\n7,failed,"),
        "{csv}"
    );
}

#[test]
fn ensemble_input_errors_and_failed_members_are_reported() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("e");
    for (args, says) in [
        (
            vec!["--seeds", "4-2"],
            "--seeds: \"4-2\" is a range that ends before it starts",
        ),
        (
            vec!["--seeds", "1,2,1"],
            "--seeds: seed 1 appears more than once",
        ),
        (
            vec!["--seeds", "1-2", "--jobs", "0"],
            "--jobs: must be at least 1",
        ),
        (vec!["--seeds", "1-2", "--seed", "3"], "cannot be used with"),
    ] {
        let o = run_small(&args, &out);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        assert!(stderr(&o).contains(says), "{args:?}: {}", stderr(&o));
        assert!(!out.exists(), "{args:?} left {}", out.display());
    }
    // From a file at necking 0, the seed changes nothing: refused before anything runs.
    let agg = tmp.path().join("pair.csv");
    std::fs::write(&agg, "x,y,z,r\n0,0,0,1.4e-8\n2.8e-8,0,0,1.4e-8\n").unwrap();
    let file_args = [
        "--aggregate",
        agg.to_str().unwrap(),
        "--seeds",
        "1-2",
        "--quiet",
    ];
    let from_file = |extra: &[&str], dir: &Path| {
        let mut a = file_args.to_vec();
        a.extend_from_slice(extra);
        a.extend_from_slice(&["--out", dir.to_str().unwrap()]);
        soot(&a, tmp.path())
    };
    let o = from_file(&[], &out);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("every member would be the same run"),
        "{}",
        stderr(&o)
    );
    assert!(!out.exists());
    let short = ["--duration", "1e-12"];
    let necked = tmp.path().join("necked");
    ok(&from_file(
        &[&short[..], &["--necking", "0.5"]].concat(),
        &necked,
    ));
    // With a jitter the members are distinct trajectories of the same aggregate.
    let jittered = tmp.path().join("jittered");
    ok(&from_file(
        &[&short[..], &["--jitter", "1e-6"]].concat(),
        &jittered,
    ));
    let initial =
        |s: u64| std::fs::read_to_string(jittered.join(format!("seed-{s}/initial.csv"))).unwrap();
    assert_ne!(initial(1), initial(2));
    let x = first_x(&initial(1), 2);
    assert!(x != 2.8e-8 && (x - 2.8e-8).abs() <= 1.4e-14, "{x:e}");
    for bad in ["--jitter=-1e-6", "--jitter=0.01", "--jitter=NaN"] {
        let o = run_small(&[bad], &tmp.path().join("bad"));
        assert_eq!(o.status.code(), Some(2), "{bad}: {}", stderr(&o));
        assert!(
            stderr(&o).contains("restructuring.jitter"),
            "{bad}: {}",
            stderr(&o)
        );
    }
    // Every member refused: a time step above the critical one.
    let o = run_small(&["--seeds", "1-2", "--dt", "1e-9"], &out);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(
        e.contains("2 of 2 members failed") && e.contains("seed 1: ") && e.contains("seed 2: "),
        "{e}"
    );
    let csv = std::fs::read_to_string(out.join("ensemble.csv")).unwrap();
    assert!(
        csv.contains("\n1,failed,") && csv.contains("\n2,failed,"),
        "{csv}"
    );
    // The folder now holds an ensemble and is not reused.
    let o = run_small(&["--seeds", "1-2"], &out);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("already holds a run (ensemble.toml exists)"),
        "{}",
        stderr(&o)
    );
    // Forced past the limit, the guard stops each member: exit 1, the others still reported.
    let forced = tmp.path().join("f");
    let o = run_small(
        &[
            "--seeds",
            "1-2",
            "--dt",
            "2e-11",
            "--duration",
            "1e-8",
            "--force",
        ],
        &forced,
    );
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("2 of 2 members failed"),
        "{}",
        stderr(&o)
    );
    assert!(forced.join("seed-1/last_good.csv").exists());
}

/// Start `soot restructure` on the small scene with ARGS in `cwd`, for 2e-8 s
/// (4e6 steps, far longer than the test) with a checkpoint every 100 steps;
/// wait until it has written the checkpoint `watch` (so that it is stepping:
/// a fixed wait would not prove that on a loaded machine), then send SIGINT
/// and SIGTERM; its output once it exits.
fn interrupt_after_start(args: &[&str], cwd: &Path, watch: &Path) -> Output {
    let child = Command::new(env!("CARGO_BIN_EXE_soot"))
        .arg("restructure")
        .args(SMALL)
        .args(["--duration", "2e-8", "--checkpoint-every", "100"])
        .args(args)
        .current_dir(cwd)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("run soot");
    let t0 = std::time::Instant::now();
    while !watch.exists() {
        assert!(
            t0.elapsed().as_secs() < 120,
            "{} never appeared",
            watch.display()
        );
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    // Twice at once, as `timeout` delivers it (to the process and to its
    // group): the same request, not a request to quit at once.
    for signal in ["-INT", "-TERM"] {
        let killed = Command::new("kill")
            .args([signal, &child.id().to_string()])
            .status()
            .expect("run kill");
        assert!(killed.success());
    }
    child.wait_with_output().unwrap()
}

#[test]
fn ctrl_c_pauses_a_run_with_its_checkpoint_and_resume_continues_it() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("r");
    let args = ["--out", out.to_str().unwrap()];
    let o = interrupt_after_start(&args, tmp.path(), &out.join("checkpoint.bin"));
    assert_eq!(o.status.code(), Some(130), "{}", stderr(&o));
    assert!(stderr(&o).contains("--resume"), "{}", stderr(&o));
    let s = summary(&out);
    assert_eq!(s["stop"]["reason"], "interrupted");
    assert_eq!(s["stop"]["complete"], false);
    let step = s["steps"].as_u64().unwrap();
    assert!((100..4_000_000).contains(&step), "paused at step {step}");
    assert!(out.join("checkpoint.bin").is_file() && out.join("final.csv").is_file());
    // The resumed run continues from the paused step.
    let o = soot(
        &[
            "--resume",
            out.to_str().unwrap(),
            "--max-steps",
            "50",
            "--quiet",
        ],
        tmp.path(),
    );
    ok(&o);
    let s = summary(&out);
    assert_eq!(s["steps"].as_u64().unwrap(), step + 50);
    assert_eq!(s["steps_this_invocation"].as_u64().unwrap(), 50);
}

#[test]
fn ctrl_c_pauses_an_ensemble_and_resume_starts_the_members_not_started() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("e");
    let args = [
        "--seeds",
        "1-3",
        "--jobs",
        "1",
        "--out",
        out.to_str().unwrap(),
    ];
    let watch = out.join("seed-1").join("checkpoint.bin");
    let o = interrupt_after_start(&args, tmp.path(), &watch);
    assert_eq!(o.status.code(), Some(130), "{}", stderr(&o));
    let csv = std::fs::read_to_string(out.join("ensemble.csv")).unwrap();
    let status: Vec<&str> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth(1).unwrap())
        .collect();
    assert_eq!(status, ["paused", "not started", "not started"], "{csv}");
    assert!(!out.join("seed-2").exists());
    let o = soot(
        &[
            "--resume",
            out.to_str().unwrap(),
            "--max-steps",
            "20",
            "--quiet",
        ],
        tmp.path(),
    );
    ok(&o);
    let csv = std::fs::read_to_string(out.join("ensemble.csv")).unwrap();
    assert!(
        csv.lines()
            .skip(1)
            .all(|l| l.split(',').nth(1) == Some("paused")),
        "{csv}"
    );
    let first = summary(&out.join("seed-1"))["steps"].as_u64().unwrap();
    assert!(
        first >= 120,
        "seed 1 resumed from its pause (at 100 steps or later): {first} steps"
    );
    assert_eq!(summary(&out.join("seed-3"))["steps"].as_u64().unwrap(), 20);
}

/// The reference parameter file (a verbatim copy of
/// `../shared/reference/parameters.toml`) is a valid `--config`: its values
/// are the defaults, its study-level necking list asks for `--necking`, and
/// the values of other scenes and the ensemble size are named in a note.
#[test]
fn the_reference_parameter_file_is_a_valid_config() {
    let tmp = tempfile::tempdir().unwrap();
    let reference =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/reference_parameters.toml");
    let cfg = reference.to_str().unwrap();
    let o = soot(&["--config", cfg, "--quiet"], tmp.path());
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("(0, 0.7, 1): choose one with --necking"),
        "{}",
        stderr(&o)
    );
    let printed = |args: &[&str]| {
        let o = soot(args, tmp.path());
        ok(&o);
        (String::from_utf8_lossy(&o.stdout).into_owned(), stderr(&o))
    };
    let (defaults, _) = printed(&["--necking", "0.7", "--print-config"]);
    let (from_file, note) = printed(&["--config", cfg, "--necking", "0.7", "--print-config"]);
    assert_eq!(from_file, defaults, "the reference values are the defaults");
    for key in [
        "[deposition]",
        "[indentation]",
        "neighbor_list.r_verlet_deposition",
        "vdw.hamaker_substrate",
        "vdw.hamaker_tip",
        "--seeds 1-50",
    ] {
        assert!(note.contains(key), "{key:?} not in {note}");
    }
    // Its study-level aggregate keys reach [aggregate]; a disagreeing twin is named.
    let path = tmp.path().join("study.toml");
    std::fs::write(
        &path,
        "[restructuring]\naggregate_n = 40\nfractal_dimension = 2.0\n",
    )
    .unwrap();
    let (text, _) = printed(&["--config", path.to_str().unwrap(), "--print-config"]);
    assert!(text.contains("n = 40\ndf = 2.0\n"), "{text}");
    std::fs::write(
        &path,
        "[restructuring]\naggregate_n = 40\n[aggregate]\nn = 41\n",
    )
    .unwrap();
    let o = soot(&["--config", path.to_str().unwrap(), "--quiet"], tmp.path());
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("aggregate.n = 41"), "{}", stderr(&o));
}

/// `--resume` refuses a checkpoint copied in from another run (its outputs
/// would land next to this run's config.toml and initial.csv) and a state
/// with a stray coordinate (which a file's aggregate could not have: it
/// would run, or stall the analysis), each naming the file.
#[test]
fn resume_refuses_a_foreign_or_implausible_checkpoint() {
    let tmp = tempfile::tempdir().unwrap();
    let (a, b) = (tmp.path().join("a"), tmp.path().join("b"));
    ok(&run_small(&["--max-steps", "5"], &a));
    ok(&run_small(&["--max-steps", "5", "--seed", "2"], &b));
    let ck = a.join("checkpoint.bin");
    let mine = std::fs::read(&ck).unwrap();
    std::fs::copy(b.join("checkpoint.bin"), &ck).unwrap();
    let resume = || soot(&["--resume", a.to_str().unwrap(), "--quiet"], tmp.path());
    refused(&resume(), "belongs to another run");
    // The run's own checkpoint, with the x of its first sphere (as final.csv
    // has it, to the bit) moved 1 m away and the checksum made to match:
    // the version-2 layout is the magic, the bincode payload, then the
    // payload's FNV-1a hash.
    let csv = std::fs::read_to_string(a.join("final.csv")).unwrap();
    let x = first_x(&csv, 1);
    let (magic, rest) = mine.split_at(8);
    let mut payload = rest[..rest.len() - 8].to_vec();
    let at = payload
        .windows(8)
        .position(|w| w == x.to_le_bytes())
        .expect("the coordinate in the checkpoint");
    payload[at..at + 8].copy_from_slice(&(x + 1.0).to_le_bytes());
    let hash = payload.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, &c| {
        (h ^ c as u64).wrapping_mul(0x0000_0100_0000_01b3)
    });
    let forged = [magic, &payload, &hash.to_le_bytes()].concat();
    std::fs::write(&ck, forged).unwrap();
    refused(
        &resume(),
        "checkpoint.bin: damaged checkpoint: sphere 0 lies",
    );
    // The genuine one resumes, but not without the config.toml that ties it
    // to the initial.csv beside it.
    std::fs::write(&ck, mine).unwrap();
    let config = std::fs::read(a.join("config.toml")).unwrap();
    std::fs::remove_file(a.join("config.toml")).unwrap();
    refused(
        &resume(),
        "config.toml is missing, so the checkpoint cannot be matched",
    );
    std::fs::write(a.join("config.toml"), config).unwrap();
    ok(&soot(
        &[
            "--resume",
            a.to_str().unwrap(),
            "--max-steps",
            "5",
            "--quiet",
        ],
        tmp.path(),
    ));
}
