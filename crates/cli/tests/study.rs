//! `soot restructure --study` (issue 22): a small study's files, its
//! members equal to ensembles run alone, its resume, and its refusals.

mod common;

use common::{ok, refused, soot_in};
use std::path::Path;
use std::process::Output;

fn soot(args: &[&str], cwd: &Path) -> Output {
    soot_in(args, cwd, &[])
}

/// A study of 2 small aggregates per fraction over 5e-11 s, with `extra`
/// flags replacing those of the same name.
fn small(out: &Path, extra: &[&str]) -> Output {
    let mut a: Vec<&str> = vec!["restructure", "--quiet", "--out", out.to_str().unwrap()];
    let defaults = [
        ("--study", "figure8"),
        ("--seeds", "1-2"),
        ("--n", "15"),
        ("--duration", "5e-11"),
    ];
    for (flag, value) in defaults {
        if !extra.contains(&flag) {
            a.extend([flag, value]);
        }
    }
    a.extend_from_slice(extra);
    soot(&a, out.parent().unwrap())
}

#[test]
fn a_study_writes_its_files_and_its_members_are_the_ensembles_runs() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("study");
    let o = small(&out, &[]);
    ok(&o);
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(
        text.contains("0 % necks: 2 of 2 complete")
            && text.contains("100 % necks: 2 of 2 complete"),
        "{text}"
    );
    let csv = std::fs::read_to_string(out.join("study.csv")).unwrap();
    assert_eq!(csv.lines().count(), 1 + 3 * 2, "{csv}");
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("study.json")).unwrap()).unwrap();
    let fractions = json["fractions"].as_array().unwrap();
    assert_eq!(fractions.len(), 3);
    assert_eq!(json["settings"], "fast");
    for (f, want) in fractions.iter().zip([0.0, 0.7, 1.0]) {
        assert_eq!(f["necking"], want);
        assert_eq!(f["complete"], 2);
        let c = &f["final"]["coordination_number"];
        assert!(c["mean"].as_f64().unwrap() > 0.0 && c["n"] == 2, "{c}");
    }
    assert!(out.join("figure8.png").is_file());
    // The 70 % member with seed 1 is the run its settings make alone.
    let cfg = std::fs::read_to_string(out.join("necking-0.7/seed-1/config.toml")).unwrap();
    let alone = tmp.path().join("alone");
    std::fs::write(tmp.path().join("alone.toml"), &cfg).unwrap();
    ok(&soot(
        &[
            "restructure",
            "--config",
            tmp.path().join("alone.toml").to_str().unwrap(),
            "--quiet",
            "--out",
            alone.to_str().unwrap(),
        ],
        tmp.path(),
    ));
    for f in ["timeseries.csv", "final.csv"] {
        assert_eq!(
            std::fs::read(out.join("necking-0.7/seed-1").join(f)).unwrap(),
            std::fs::read(alone.join(f)).unwrap(),
            "{f}"
        );
    }
    // Resumed complete, it runs nothing and writes the same statistics.
    let before = std::fs::read(out.join("study.csv")).unwrap();
    ok(&soot(
        &["restructure", "--resume", out.to_str().unwrap(), "--quiet"],
        tmp.path(),
    ));
    assert_eq!(std::fs::read(out.join("study.csv")).unwrap(), before);
    // The paper's settings everywhere (paused after 100 steps: they are 1e7),
    // and said in study.json.
    let paper = tmp.path().join("paper");
    ok(&small(&paper, &["--paper-settings", "--max-steps", "100"]));
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(paper.join("study.json")).unwrap()).unwrap();
    assert_eq!(json["settings"], "paper");
    for f in json["fractions"].as_array().unwrap() {
        assert_eq!(f["settings"]["dt"], 5e-15);
        assert_eq!(f["settings"]["duration"], 5e-8);
    }
    let member = std::fs::read_to_string(paper.join("necking-0/seed-1/config.toml")).unwrap();
    assert!(
        member.contains("dt = 0.000000000000005\nduration = 0.00000005\n"),
        "{member}"
    );
}

#[test]
fn bad_studies_are_refused_and_overwrite_nothing() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    let out = dir.join("s");
    refused(
        &small(&out, &["--study", "figure9"]),
        "no such study (known: figure8)",
    );
    refused(&small(&out, &["--seeds", ""]), "is not a seed");
    assert!(!out.exists());
    let cfg = dir.join("study.toml");
    std::fs::write(&cfg, "[study]\nnecking = [0.0, 1.5]\n").unwrap();
    refused(
        &small(&out, &["--config", cfg.to_str().unwrap()]),
        "study.necking[1] = 1.5: must be in [0, 1]",
    );
    // The study's seeds from the file (no --seeds flag, which would win).
    std::fs::write(&cfg, "[study]\nseeds = \"3-1\"\n").unwrap();
    let o = soot(
        &[
            "restructure",
            "--study",
            "figure8",
            "--config",
            cfg.to_str().unwrap(),
            "--quiet",
            "--out",
            out.to_str().unwrap(),
        ],
        dir,
    );
    refused(
        &o,
        "study.seeds: \"3-1\" is a range that ends before it starts",
    );
    std::fs::write(&cfg, "[study]\nnecking = [0.5, 0.5]\n").unwrap();
    refused(
        &small(&out, &["--config", cfg.to_str().unwrap()]),
        "appears more than once",
    );
    assert!(!out.exists());
    // A study in the directory, and then one of another configuration there.
    ok(&small(&out, &["--duration", "2e-11"]));
    let before = std::fs::read(out.join("study.toml")).unwrap();
    let members = std::fs::read(out.join("necking-0/seed-1/final.csv")).unwrap();
    refused(
        &small(&out, &["--duration", "3e-11"]),
        "holds a study of another configuration",
    );
    assert_eq!(std::fs::read(out.join("study.toml")).unwrap(), before);
    assert_eq!(
        std::fs::read(out.join("necking-0/seed-1/final.csv")).unwrap(),
        members
    );
}

/// study.csv without its wall_seconds column (the only one that depends on
/// when and where a member ran).
fn without_wall(csv: &[u8]) -> Vec<String> {
    let text = String::from_utf8_lossy(csv);
    let header: Vec<&str> = text.lines().next().unwrap().split(',').collect();
    let wall = header.iter().position(|h| *h == "wall_seconds").unwrap();
    text.lines()
        .map(|l| {
            let mut cells: Vec<&str> = l.split(',').collect();
            cells.remove(wall);
            cells.join(",")
        })
        .collect()
}

#[test]
fn a_study_shared_between_processes_is_the_study_run_whole() {
    let tmp = tempfile::tempdir().unwrap();
    let whole = tmp.path().join("whole");
    ok(&small(&whole, &["--seeds", "1-3"]));
    let shared = tmp.path().join("shared");
    // The first of two tasks: its members only; the others are pending.
    let o = small(&shared, &["--seeds", "1-3", "--member-of", "0/2"]);
    ok(&o);
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(
        text.contains("0 % necks: 2 of 3 complete") && text.contains("1 pending"),
        "{text}"
    );
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(shared.join("study.json")).unwrap()).unwrap();
    assert_eq!(json["fractions"][0]["complete"], 2);
    ok(&small(&shared, &["--seeds", "1-3", "--member-of", "1/2"]));
    // Gathered, the shares make the study run whole: the same rows and members.
    let o = soot(&["ensemble", shared.to_str().unwrap()], tmp.path());
    ok(&o);
    assert!(
        String::from_utf8_lossy(&o.stdout).contains("100 % necks: 3 of 3 complete"),
        "{}",
        String::from_utf8_lossy(&o.stdout)
    );
    assert_eq!(
        without_wall(&std::fs::read(shared.join("study.csv")).unwrap()),
        without_wall(&std::fs::read(whole.join("study.csv")).unwrap())
    );
    for f in [
        "necking-0.7/seed-2/timeseries.csv",
        "necking-0/seed-3/final.csv",
    ] {
        assert_eq!(
            std::fs::read(shared.join(f)).unwrap(),
            std::fs::read(whole.join(f)).unwrap(),
            "{f}"
        );
    }
    // A share of another study in the same directory is refused.
    refused(
        &small(
            &shared,
            &[
                "--seeds",
                "1-3",
                "--member-of",
                "0/2",
                "--duration",
                "2e-11",
            ],
        ),
        "holds a study of another configuration",
    );
    // --member-of needs an ensemble or a study.
    refused(
        &soot(
            &["restructure", "--member-of", "0/2", "--out", "x", "--quiet"],
            tmp.path(),
        ),
        "--member-of shares an ensemble between processes: it needs --seeds",
    );
}

/// The `[study]` table that `--study figure8 --print-config` prints with `extra` flags.
fn study_of(extra: &[&str], cwd: &Path) -> toml::Value {
    let mut a = vec!["restructure", "--study", "figure8", "--print-config"];
    a.extend_from_slice(extra);
    let o = soot(&a, cwd);
    ok(&o);
    let printed: toml::Table = toml::from_str(&String::from_utf8_lossy(&o.stdout)).unwrap();
    printed["study"].clone()
}

/// The settings a printed study lists for necking fraction `f`.
fn settings_at(study: &toml::Value, f: f64) -> Option<toml::Value> {
    study["fast"]
        .as_array()
        .unwrap()
        .iter()
        .find(|e| e["necking"].as_float() == Some(f))
        .cloned()
}

#[test]
fn the_example_study_configuration_reads_as_it_says() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let example = root.join("examples/figure8_fractions.toml");
    let tmp = tempfile::tempdir().unwrap();
    let study_of = |extra: &[&str]| study_of(extra, tmp.path());
    let listed = study_of(&["--config", example.to_str().unwrap()]);
    let default = study_of(&[]);
    let necking: Vec<f64> = listed["necking"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_float().unwrap())
        .collect();
    assert_eq!(necking, [0.0, 0.3, 0.5, 0.7, 1.0]);
    // The fractions it lists run the default study's settings; the others none.
    let at = settings_at;
    for f in [0.0, 0.7, 1.0] {
        assert_eq!(at(&listed, f), at(&default, f), "necking {f}");
        assert!(at(&listed, f).is_some());
    }
    assert!(at(&listed, 0.3).is_none() && at(&listed, 0.5).is_none());
}

/// The two configurations docs/VALIDATION.md pairs at 70 % necks: the
/// default's fraction alone, and the same seeds at the paper's dt.
#[test]
fn the_validation_configurations_run_what_the_docs_say() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let tmp = tempfile::tempdir().unwrap();
    let study_of = |extra: &[&str]| study_of(extra, tmp.path());
    let at_70 = |s: &toml::Value| settings_at(s, 0.7).unwrap();
    let default = study_of(&[]);
    let config = |name: &str| root.join("docs/figure8").join(name);
    let alone = study_of(&["--config", config("necking_0.7.toml").to_str().unwrap()]);
    let refs = study_of(&[
        "--config",
        config("necking_0.7_paper_dt.toml").to_str().unwrap(),
    ]);
    for s in [&alone, &refs] {
        assert_eq!(s["necking"].as_array().unwrap().len(), 1);
        assert_eq!(s["necking"][0].as_float(), Some(0.7));
    }
    assert_eq!(at_70(&alone), at_70(&default));
    // The references differ from the default only in dt and K.
    let (r, d) = (at_70(&refs), at_70(&default));
    assert_eq!(r["dt"].as_float(), Some(5e-15));
    assert_eq!(r["slow_every"].as_integer(), Some(1));
    for key in [
        "until_steady",
        "steady_window",
        "coordination_tolerance",
        "convexity_tolerance",
    ] {
        assert_eq!(r[key], d[key], "{key}");
    }
    assert_ne!(d["dt"].as_float(), Some(5e-15));
}
