//! Ensembles split over processes (issue 20): `--member-of K/M` tasks
//! writing into one directory give the members a one-machine `--seeds` run
//! gives, byte for byte; a task paused at its time limit continues when
//! submitted again; `soot ensemble DIR` gathers whatever is complete; and
//! the refusals leave existing members untouched.

mod common;

use common::{ok, refused, stderr};
use std::path::Path;
use std::process::Output;

fn soot(args: &[&str], cwd: &Path) -> Output {
    common::soot_in(args, cwd, &[])
}

/// The short restructuring ensemble of the tests.
const RUN: &[&str] = &[
    "restructure",
    "--n",
    "20",
    "--duration",
    "5e-11",
    "--seeds",
    "1-5",
    "--checkpoint-every",
    "1000",
    "--quiet",
];

fn task(dir: &Path, part: &str, extra: &[&str]) -> Output {
    let mut a = RUN.to_vec();
    a.extend(["--member-of", part, "--out", dir.to_str().unwrap()]);
    a.extend_from_slice(extra);
    soot(&a, dir.parent().unwrap())
}

/// The bytes of a member's outputs (summary.json without its wall times).
fn member(dir: &Path, seed: u64) -> Vec<(String, Vec<u8>)> {
    let d = dir.join(format!("seed-{seed}"));
    [
        "timeseries.csv",
        "final.csv",
        "initial.csv",
        "config.toml",
        "summary.json",
    ]
    .iter()
    .map(|f| {
        let b = std::fs::read(d.join(f)).unwrap();
        let b = if f.ends_with(".json") {
            String::from_utf8(b)
                .unwrap()
                .lines()
                .filter(|l| {
                    !l.contains("wall_seconds")
                        && !l.contains("steps_per_second")
                        && !l.contains("steps_this_invocation")
                })
                .collect::<Vec<_>>()
                .join("\n")
                .into_bytes()
        } else {
            b
        };
        (f.to_string(), b)
    })
    .collect()
}

#[test]
fn job_array_tasks_make_the_one_machine_ensemble() {
    let tmp = tempfile::tempdir().unwrap();
    let whole = tmp.path().join("whole");
    let mut a = RUN.to_vec();
    a.extend(["--out", whole.to_str().unwrap()]);
    ok(&soot(&a, tmp.path()));
    let split = tmp.path().join("split");
    // Task 1 of 2 runs seeds 2 and 4 (positions 1 and 3); the others are pending.
    let o = task(&split, "1/2", &[]);
    ok(&o);
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(
        out.contains("3 members pending") && out.contains("seeds 1,3,5"),
        "{out}"
    );
    // soot ensemble while members are missing: says which.
    let o = soot(&["ensemble", split.to_str().unwrap()], tmp.path());
    ok(&o);
    assert!(
        String::from_utf8_lossy(&o.stdout).contains("2 complete"),
        "{}",
        String::from_utf8_lossy(&o.stdout)
    );
    // Task 0 paused by its time limit (--max-steps as SIGTERM would), then submitted again.
    let o = task(&split, "0/2", &["--max-steps", "3000"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(split.join("seed-1/checkpoint.bin").is_file());
    ok(&task(&split, "0/2", &[]));
    for seed in 1..=5 {
        assert_eq!(member(&split, seed), member(&whole, seed), "seed {seed}");
    }
    let o = soot(&["ensemble", split.to_str().unwrap()], tmp.path());
    ok(&o);
    assert_eq!(
        std::fs::read(split.join("ensemble.csv")).unwrap(),
        std::fs::read(whole.join("ensemble.csv")).unwrap()
    );
    assert!(String::from_utf8_lossy(&o.stdout).contains("5 complete"));
}

#[test]
fn mismatched_tasks_are_refused_and_leave_the_members() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("ens");
    ok(&task(&dir, "0/3", &[]));
    let before = member(&dir, 1);
    // Another configuration in the same directory.
    let mut a: Vec<&str> = RUN
        .iter()
        .map(|s| if *s == "20" { "21" } else { s })
        .collect();
    a.extend(["--member-of", "1/3", "--out", dir.to_str().unwrap()]);
    refused(&soot(&a, tmp.path()), "another configuration");
    // Other seeds.
    let mut a: Vec<&str> = RUN
        .iter()
        .map(|s| if *s == "1-5" { "1-6" } else { s })
        .collect();
    a.extend(["--member-of", "1/3", "--out", dir.to_str().unwrap()]);
    refused(&soot(&a, tmp.path()), "other seeds");
    refused(&task(&dir, "3/3", &[]), "K must be below M");
    refused(&task(&dir, "0/0", &[]), "M must be at least 1");
    refused(&task(&dir, "x/2", &[]), "K is not a whole number");
    assert_eq!(member(&dir, 1), before);
    assert!(!dir.join("seed-2").exists());
    // Without --out each task would make a folder of its own.
    let mut a = RUN.to_vec();
    a.extend(["--member-of", "0/2"]);
    let o = soot(&a, tmp.path());
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("--out"), "{}", stderr(&o));
    // soot ensemble of a directory that holds none.
    let o = soot(&["ensemble", tmp.path().to_str().unwrap()], tmp.path());
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("not an ensemble"), "{}", stderr(&o));
}

/// The same for an indentation ensemble: two tasks over one deposited
/// aggregate give the members of a one-machine run.
#[test]
fn indentation_tasks_make_the_one_machine_ensemble() {
    let tmp = tempfile::tempdir().unwrap();
    let raw = tmp.path().join("raw.csv");
    ok(&soot(
        &[
            "generate",
            "--n",
            "12",
            "--seed",
            "1",
            "--out",
            raw.to_str().unwrap(),
        ],
        tmp.path(),
    ));
    // Lift it onto the plane z = 0.
    let text = std::fs::read_to_string(&raw).unwrap();
    let rows: Vec<Vec<f64>> = text
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(|c| c.parse().unwrap()).collect())
        .collect();
    let low = rows
        .iter()
        .map(|r| r[2] - r[3])
        .fold(f64::INFINITY, f64::min);
    let mut csv = String::from("x,y,z,r\n");
    for r in &rows {
        csv += &format!("{:e},{:e},{:e},{:e}\n", r[0], r[1], r[2] - low, r[3]);
    }
    let agg = tmp.path().join("resting.csv");
    std::fs::write(&agg, csv).unwrap();
    let args = |out: &Path| -> Vec<String> {
        [
            "indent",
            "--aggregate",
            agg.to_str().unwrap(),
            "--dt",
            "2e-14",
            "--duration",
            "1e-10",
            "--force-samples",
            "10",
            "--seeds",
            "1-3",
            "--quiet",
            "--out",
            out.to_str().unwrap(),
        ]
        .map(String::from)
        .to_vec()
    };
    let run = |a: Vec<String>| {
        ok(&soot(
            &a.iter().map(String::as_str).collect::<Vec<_>>(),
            tmp.path(),
        ))
    };
    let whole = tmp.path().join("whole");
    run(args(&whole));
    let split = tmp.path().join("split");
    for k in ["1/2", "0/2"] {
        let mut a = args(&split);
        a.extend(["--member-of".to_string(), k.to_string()]);
        run(a);
    }
    for seed in 1..=3 {
        for f in ["force_curve.csv", "timeseries.csv", "final.csv"] {
            let p = format!("seed-{seed}/{f}");
            assert_eq!(
                std::fs::read(split.join(&p)).unwrap(),
                std::fs::read(whole.join(&p)).unwrap(),
                "{p}"
            );
        }
    }
}
