//! `soot analyze` end to end: formats, detection, JSON shape, ensembles, errors.

use std::process::{Command, Output};

fn soot(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_soot"))
        .args(args)
        .output()
        .expect("run soot")
}

fn json(out: &Output) -> serde_json::Value {
    assert!(
        out.status.success(),
        "stderr: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("valid JSON")
}

/// A straight chain of `n` touching spheres of radius 14 nm as the generator's CSV.
fn chain_csv(n: usize) -> String {
    let r = 14e-9;
    let mut s = String::from("x,y,z,r\n");
    for i in 0..n {
        s.push_str(&format!("{:e},0,0,{:e}\n", 2.0 * r * i as f64, r));
    }
    s
}

const KEYS: [&str; 10] = [
    "n",
    "radius_of_gyration",
    "coordination_number",
    "convexity_3d",
    "convexity_2d",
    "convexity_2d_xy",
    "convexity_2d_xz",
    "convexity_2d_yz",
    "fractal_prefactor",
    "fractal_dimension",
];

#[test]
fn json_for_one_csv_has_exactly_the_keys_and_exact_chain_values() {
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join("chain.csv");
    std::fs::write(&f, chain_csv(10)).unwrap();
    let v = json(&soot(&["analyze", "--json", f.to_str().unwrap()]));
    let obj = v.as_object().unwrap();
    let mut keys: Vec<&str> = obj.keys().map(String::as_str).collect();
    keys.sort_unstable();
    let mut want = KEYS.to_vec();
    want.sort_unstable();
    assert_eq!(keys, want);
    assert_eq!(v["n"], 10);
    assert!((v["coordination_number"].as_f64().unwrap() - 1.8).abs() < 1e-12);
    let c3 = 10.0 * (4.0 / 3.0) / (18.0 + 4.0 / 3.0);
    assert!((v["convexity_3d"].as_f64().unwrap() - c3).abs() < 1e-12);
    assert!((v["convexity_2d_yz"].as_f64().unwrap() - 1.0).abs() < 1e-12);
    // Rg of 10 equally spaced points 2r apart: 2r sqrt((n^2 - 1) / 12).
    let rg = 28e-9 * (99.0f64 / 12.0).sqrt();
    assert!((v["radius_of_gyration"].as_f64().unwrap() - rg).abs() < 1e-20);
}

#[test]
fn authors_file_is_detected_as_rxyz_in_radius_units() {
    // A verbatim copy of `../shared/reference/aggregates/authors_n150.txt`.
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../analysis/tests/data/authors_n150.txt"
    );
    let out = soot(&["analyze", "--json", path]);
    let note = String::from_utf8_lossy(&out.stderr).to_string();
    assert!(
        note.contains("r x y z (detected)") && note.contains("radius units"),
        "{note}"
    );
    let v = json(&out);
    assert!((v["radius_of_gyration"].as_f64().unwrap() / 14e-9 - 13.41).abs() < 0.005);
    assert!((v["fractal_prefactor"].as_f64().unwrap() - 1.401).abs() < 0.0005);
    assert_eq!(v["coordination_number"].as_f64().unwrap(), 2.0);
    // Table mode says what was detected.
    let t = soot(&["analyze", path]);
    assert!(t.status.success());
    let s = String::from_utf8_lossy(&t.stdout);
    assert!(
        s.contains("r x y z (detected)") && s.contains("authors_n150.txt"),
        "{s}"
    );
}

#[test]
fn several_files_and_directories_give_ensemble_statistics() {
    let dir = tempfile::tempdir().unwrap();
    for n in [4, 6, 8] {
        std::fs::write(dir.path().join(format!("chain{n}.csv")), chain_csv(n)).unwrap();
    }
    std::fs::write(dir.path().join("README.md"), "not an aggregate").unwrap();
    let v = json(&soot(&["analyze", "--json", dir.path().to_str().unwrap()]));
    let files = v["files"].as_array().unwrap();
    assert_eq!(files.len(), 3);
    assert!(files[0]["path"].as_str().unwrap().ends_with("chain4.csv"));
    assert_eq!(files[0]["metrics"].as_object().unwrap().len(), 10);
    let c: Vec<f64> = [4.0, 6.0, 8.0]
        .iter()
        .map(|n: &f64| 2.0 * (n - 1.0) / n)
        .collect();
    let mean = c.iter().sum::<f64>() / 3.0;
    let e = &v["ensemble"]["coordination_number"];
    assert_eq!(e["n"], 3);
    assert!((e["mean"].as_f64().unwrap() - mean).abs() < 1e-12);
    let sd = (c.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / 2.0).sqrt();
    assert!((e["sd"].as_f64().unwrap() - sd).abs() < 1e-12);
    let h = 4.302_652_729_911_275 * sd / 3f64.sqrt();
    assert!((e["ci95_high"].as_f64().unwrap() - (mean + h)).abs() < 1e-9);
    assert_eq!(v["ensemble"].as_object().unwrap().len(), 10);
    // Explicit files and a table.
    let a = dir.path().join("chain4.csv");
    let b = dir.path().join("chain6.csv");
    let t = soot(&["analyze", a.to_str().unwrap(), b.to_str().unwrap()]);
    assert!(t.status.success());
    let s = String::from_utf8_lossy(&t.stdout);
    assert!(s.contains("95% CI low") && s.contains("chain6.csv"), "{s}");
}

#[test]
fn flags_override_detection() {
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join("amb.txt");
    // Both end columns constant: ambiguous without --columns.
    std::fs::write(&f, "1 0 0 1\n1 2 0 1\n").unwrap();
    let out = soot(&["analyze", f.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--columns"));
    let v = json(&soot(&[
        "analyze",
        "--json",
        "--columns",
        "xyzr",
        "--scale",
        "radius",
        "--radius",
        "1e-8",
        f.to_str().unwrap(),
    ]));
    // Spheres at x = 1 and 1 (y 0 and 2): touching, c = 1.
    assert_eq!(v["coordination_number"].as_f64().unwrap(), 1.0);
    assert!((v["radius_of_gyration"].as_f64().unwrap() - 1e-8).abs() < 1e-22);
    // --gap widens the neighbour criterion.
    std::fs::write(&f, "0 0 0 1\n2.1 0 0 1\n").unwrap();
    let v = json(&soot(&[
        "analyze",
        "--json",
        "--gap",
        "0.1",
        f.to_str().unwrap(),
    ]));
    assert_eq!(v["coordination_number"].as_f64().unwrap(), 1.0);
    let v = json(&soot(&["analyze", "--json", f.to_str().unwrap()]));
    assert_eq!(v["coordination_number"].as_f64().unwrap(), 0.0);
}

fn expect_error(content: &str, name: &str, needle: &str) {
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join(name);
    std::fs::write(&f, content).unwrap();
    let out = soot(&["analyze", f.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2), "{content:?}");
    let err = String::from_utf8_lossy(&out.stderr).to_string();
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    assert!(
        err.contains(&format!("{}:{needle}", f.display())),
        "{err} lacks {needle}"
    );
    assert!(!err.contains("panicked"));
}

#[test]
fn malformed_inputs_exit_2_with_file_line_column() {
    expect_error(
        "x,y,z,r\n0,0,0,1.4e-8\n0,0,2.8e-8\n",
        "a.csv",
        "3:4: missing column",
    );
    expect_error("1 0 0 0\n1 2 abc 0\n", "b.txt", "2:3: not a number");
    expect_error("1 0 0 0\n1 2 nan 0\n", "c.txt", "2:3: non-finite");
    expect_error(
        "x,y,z,r\n0,0,0,1.4e-8\n0,0,2.8e-8,-1.4e-8\n",
        "d.csv",
        "3:4: radius must be positive",
    );
    expect_error("", "e.txt", "1:0: no spheres");
    let out = soot(&["analyze", "/nonexistent/agg.csv"]);
    assert_eq!(out.status.code(), Some(2));
    expect_error(
        "x,y,z,r\n0,0,0,1.4e-8\n2.8e-8,0,0,1.4e-8\n1e300,0,0,1.4e-8\n",
        "f.csv",
        "4:0: sphere 2 lies 7.143e307 radii",
    );
    // A negative value reaches the parameter check (it is not taken for a flag).
    let out = soot(&["analyze", "--radius", "-1", "/nonexistent/agg.csv"]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("--radius") && !err.contains("unexpected argument"),
        "{err}"
    );
}

#[test]
fn reads_vtk() {
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join("a.vtk");
    let vtk = "# vtk DataFile Version 3.0\nagg\nASCII\nDATASET POLYDATA\nPOINTS 2 double\n0 0 0\n2.8e-8 0 0\nVERTICES 2 4\n1 0\n1 1\nPOINT_DATA 2\nSCALARS radius double 1\nLOOKUP_TABLE default\n1.4e-8\n1.4e-8\n";
    std::fs::write(&f, vtk).unwrap();
    let v = json(&soot(&["analyze", "--json", f.to_str().unwrap()]));
    assert_eq!(v["n"], 2);
    assert_eq!(v["coordination_number"].as_f64().unwrap(), 1.0);
    assert!((v["convexity_3d"].as_f64().unwrap() - (8.0 / 3.0) / (2.0 + 4.0 / 3.0)).abs() < 1e-12);
    assert!(v["fractal_dimension"].is_null());
}

/// A duplicated sphere is refused with both lines; a sphere sunk almost into
/// another is analysed, with a note naming the pair.
#[test]
fn duplicated_spheres_are_refused_and_deep_overlaps_noted() {
    let dir = tempfile::tempdir().unwrap();
    let dup = dir.path().join("dup.csv");
    std::fs::write(
        &dup,
        "x,y,z,r\n0,0,0,1.4e-8\n2.8e-8,0,0,1.4e-8\n0,0,0,1.4e-8\n",
    )
    .unwrap();
    let o = soot(&["analyze", dup.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(
        e.contains("dup.csv:4:0: sphere 2 has the same centre as sphere 0 (line 2)"),
        "{e}"
    );
    let deep = dir.path().join("deep.csv");
    std::fs::write(
        &deep,
        "x,y,z,r\n0,0,0,1.4e-8\n1e-9,0,0,1.4e-8\n2.9e-8,0,0,1.4e-8\n",
    )
    .unwrap();
    let o = soot(&["analyze", "--json", deep.to_str().unwrap()]);
    json(&o);
    let e = String::from_utf8_lossy(&o.stderr);
    // (2 r - 1 nm) / r = 1.929.
    assert!(
        e.contains("spheres 0 and 1 overlap by 1.929 of the smaller radius"),
        "{e}"
    );
    // Radii no particle has: a note on the unit.
    let tiny = dir.path().join("tiny.csv");
    std::fs::write(&tiny, "x,y,z,r\n0,0,0,1e-30\n2e-30,0,0,1e-30\n").unwrap();
    let o = soot(&["analyze", tiny.to_str().unwrap()]);
    assert!(o.status.success());
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(
        e.contains("radii 1e-30 to 1e-30 m, outside 1e-10 to 1e-3 m"),
        "{e}"
    );
    // Touching chains get no note.
    let chain = dir.path().join("chain.csv");
    std::fs::write(&chain, chain_csv(5)).unwrap();
    let o = soot(&["analyze", chain.to_str().unwrap()]);
    assert!(!String::from_utf8_lossy(&o.stderr).contains("note"));
}

/// The table's cells of `file`'s row (split on runs of spaces; the Df cell
/// `1.739 ± 0.062` is three of them).
fn table_row(stdout: &[u8], file: &str) -> Vec<String> {
    let s = String::from_utf8_lossy(stdout);
    let line = s
        .lines()
        .find(|l| l.starts_with(file))
        .unwrap_or_else(|| panic!("no row for {file} in\n{s}"));
    line.split_whitespace().map(str::to_string).collect()
}

/// A single sphere has R_g = 0: N = k_f (R_g / r)^Df holds for no k_f (the
/// table printed `inf`), and there is no Df to fit. Both are `-` in the
/// table and null in JSON, and an ensemble counts k_f over the other files.
#[test]
fn a_single_sphere_has_no_fractal_prefactor_or_dimension() {
    let dir = tempfile::tempdir().unwrap();
    let one = dir.path().join("one.csv");
    std::fs::write(&one, "x,y,z,r\n1e-8,2e-8,-3e-8,1.4e-8\n").unwrap();
    let t = soot(&["analyze", one.to_str().unwrap()]);
    assert!(t.status.success());
    let row = table_row(&t.stdout, "one.csv");
    let want = [
        "one.csv", "1", "0.000", "0.0000", "1.0000", "1.0000", "1.0000", "1.0000", "1.0000", "-",
        "-",
    ];
    assert_eq!(row, want);
    let s = String::from_utf8_lossy(&t.stdout);
    assert!(!s.contains("inf") && !s.contains("NaN"), "{s}");
    let v = json(&soot(&["analyze", "--json", one.to_str().unwrap()]));
    assert_eq!(v["n"], 1);
    assert_eq!(v["radius_of_gyration"].as_f64(), Some(0.0));
    assert_eq!(v["coordination_number"].as_f64(), Some(0.0));
    assert_eq!(v["convexity_3d"].as_f64(), Some(1.0));
    assert!(v["fractal_prefactor"].is_null(), "{v}");
    assert!(v["fractal_dimension"].is_null(), "{v}");
    // Beside two chains: k_f over the chains alone, which have one.
    for n in [3, 5] {
        std::fs::write(dir.path().join(format!("chain{n}.csv")), chain_csv(n)).unwrap();
    }
    let v = json(&soot(&["analyze", "--json", dir.path().to_str().unwrap()]));
    // Sorted by name: chain3, chain5, one.
    assert!(v["files"][2]["path"].as_str().unwrap().ends_with("one.csv"));
    let kf: Vec<f64> = (0..2)
        .map(|k| {
            v["files"][k]["metrics"]["fractal_prefactor"]
                .as_f64()
                .unwrap()
        })
        .collect();
    let e = &v["ensemble"]["fractal_prefactor"];
    assert_eq!(e["n"], 2);
    assert!((e["mean"].as_f64().unwrap() - (kf[0] + kf[1]) / 2.0).abs() < 1e-12);
    assert_eq!(v["ensemble"]["n"]["n"], 3);
}

/// Two spheres. Touching and equal: R_g = r, so k_f = N = 2 at any Df, and
/// Df is undefined (fewer than 8). A radius of 7 nm beside 14 nm, 28 nm
/// apart: the side projections' hull has the closed form of
/// `hull_of_two_unequal_discs_matches_the_closed_form` (analysis), and
/// their 2D convexity is 0.7764; it was 1, the smaller disc left out of
/// the hull.
#[test]
fn two_spheres_have_a_prefactor_and_the_exact_convexity() {
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join("two.csv");
    std::fs::write(&f, "x,y,z,r\n0,0,0,1.4e-8\n2.8e-8,0,0,1.4e-8\n").unwrap();
    let v = json(&soot(&["analyze", "--json", f.to_str().unwrap()]));
    assert!((v["fractal_prefactor"].as_f64().unwrap() - 2.0).abs() < 1e-12);
    assert!(v["fractal_dimension"].is_null(), "{v}");
    let t = soot(&["analyze", f.to_str().unwrap()]);
    let row = table_row(&t.stdout, "two.csv");
    assert_eq!((row[9].as_str(), row[10].as_str()), ("2.0000", "-"));
    std::fs::write(&f, "x,y,z,r\n0,0,0,1.4e-8\n2.8e-8,0,0,7e-9\n").unwrap();
    let v = json(&soot(&["analyze", "--json", f.to_str().unwrap()]));
    let a = 0.25f64.asin();
    let pi = std::f64::consts::PI;
    let hull = pi / 2.0 + a + 0.25 * (pi / 2.0 - a) + 3.0 * a.cos();
    for key in ["convexity_2d_xy", "convexity_2d_xz"] {
        // The hull of 1024 points a circle, within 1e-5 (its stated bound).
        let c = v[key].as_f64().unwrap();
        assert!((c - 1.25 * pi / hull).abs() < 1e-5, "{key} {c}");
    }
    assert_eq!(v["convexity_2d_yz"].as_f64(), Some(1.0));
    // R_g of masses 1 and 1/8 (r^3) d apart: d sqrt(m1 m2) / (m1 + m2);
    // k_f with the mean radius, 10.5 nm.
    let rg = 2.8e-8 * (1.0f64 / 8.0).sqrt() / (9.0 / 8.0);
    let kf = 2.0 / (rg / 1.05e-8).powf(1.8);
    assert!((v["radius_of_gyration"].as_f64().unwrap() / rg - 1.0).abs() < 1e-12);
    assert!((v["fractal_prefactor"].as_f64().unwrap() / kf - 1.0).abs() < 1e-12);
}

/// The authors' aggregate, where every quantity is defined, gives the
/// values it gave before undefined ones became null (printed by the build
/// before, 1e-12 relative: the same arithmetic, give or take the order of a
/// sum), and its table row has no `-`.
#[test]
fn the_authors_aggregate_is_unchanged() {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../analysis/tests/data/authors_n150.txt"
    );
    let v = json(&soot(&["analyze", "--json", path]));
    for (key, before) in [
        ("radius_of_gyration", 1.8778806083599856e-7),
        ("coordination_number", 2.0),
        ("convexity_3d", 0.08104292921564253),
        ("convexity_2d", 0.5463729133555824),
        ("convexity_2d_xy", 0.40690329952080817),
        ("convexity_2d_xz", 0.7349275792789967),
        ("convexity_2d_yz", 0.4972878612669423),
        ("fractal_prefactor", 1.4012620624679173),
        ("fractal_dimension", 1.7390736550855026),
    ] {
        let x = v[key]
            .as_f64()
            .unwrap_or_else(|| panic!("{key}: {}", v[key]));
        assert!((x / before - 1.0).abs() < 1e-12, "{key}: {x} vs {before}");
    }
    let t = soot(&["analyze", path]);
    let row = table_row(&t.stdout, "authors_n150.txt");
    assert_eq!(row.len(), 13, "{row:?}");
    assert!(row.iter().all(|c| c != "-"), "{row:?}");
    assert_eq!(&row[9..], ["1.4013", "1.739", "±", "0.062"]);
}

/// --help says when a quantity is undefined, in the flags and the long help.
#[test]
fn help_says_when_a_quantity_is_undefined() {
    let out = soot(&["analyze", "--help"]);
    let s = String::from_utf8_lossy(&out.stdout);
    assert!(s.contains("k_f is undefined for a single sphere"), "{s}");
    assert!(s.contains("is null there, `-` in the table"), "{s}");
    assert!(s.contains("fractal_prefactor when R_g = 0"), "{s}");
}
