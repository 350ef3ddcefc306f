//! Readers: the generator's CSV, whitespace columns in both orders and units, legacy
//! VTK, round trips through the writers, and typed errors with file, line and column.

use analysis::io::*;
use nalgebra::Vector3;

fn opts() -> ReadOptions {
    ReadOptions::default()
}

#[test]
fn csv_round_trip_in_metres() {
    let p = vec![
        Vector3::new(1e-8, -2.5e-8, 3.0e-9),
        Vector3::new(2.8e-8, 0.0, 1e-9),
    ];
    let r = vec![14e-9, 14e-9];
    let a = parse_aggregate(&write_csv(&p, &r), "agg.csv", &opts()).unwrap();
    assert_eq!((a.positions.clone(), a.radii.clone()), (p, r));
    assert_eq!(a.detected.format, Format::Csv);
    assert!(a.detected.header);
    assert_eq!(
        (a.detected.scale, a.detected.scale_detected),
        (Scale::Metres, true)
    );
}

#[test]
fn vtk_round_trip() {
    let p = vec![
        Vector3::new(1e-8, -2.5e-8, 3.0e-9),
        Vector3::new(2.8e-8, 0.0, 1e-9),
        Vector3::new(0.0, 1e-8, 0.0),
    ];
    let r = vec![14e-9, 13e-9, 15e-9];
    let v = [1.0, 2.0, 3.0];
    let extra = [PointArray {
        name: "id",
        components: 1,
        values: &v,
    }];
    let a = parse_aggregate(&write_vtk(&p, &r, &extra, "test"), "agg.vtk", &opts()).unwrap();
    assert_eq!((a.positions, a.radii), (p, r));
    assert_eq!(a.detected.format, Format::Vtk);
}

#[test]
fn whitespace_rxyz_in_radius_units_is_detected() {
    let text = "  1.     5.381048    18.483654     5.143242\n  1.     5.949202    16.941475     6.282927\n";
    let a = parse_aggregate(text, "authors.txt", &opts()).unwrap();
    let d = a.detected;
    assert_eq!(
        (d.format, d.columns, d.columns_detected),
        (Format::Whitespace, Columns::Rxyz, true)
    );
    assert_eq!(
        (d.scale, d.scale_detected, d.factor),
        (Scale::Radius, true, 14e-9)
    );
    assert!((a.positions[0] - Vector3::new(5.381048, 18.483654, 5.143242) * 14e-9).norm() < 1e-20);
    assert_eq!(a.radii, vec![14e-9, 14e-9]);
    assert!(d.to_string().contains("r x y z (detected)"), "{d}");
    // Same data as x y z r: the constant last column is the radius.
    let text = "5.381048 18.483654 5.143242 1\n5.949202 16.941475 6.282927 1\n";
    let a = parse_aggregate(text, "t.txt", &opts()).unwrap();
    assert_eq!(a.detected.columns, Columns::Xyzr);
    // A negative first column cannot be a radius.
    let a = parse_aggregate("-1 2 3 1\n", "t.txt", &opts()).unwrap();
    assert_eq!(a.detected.columns, Columns::Xyzr);
}

#[test]
fn ambiguous_files_need_flags() {
    let text = "1 2 3 1\n1 2 4 1\n";
    let e = parse_aggregate(text, "t.txt", &opts()).unwrap_err();
    assert!(matches!(e.kind, ReadErrorKind::Ambiguous(_)), "{e}");
    let a = parse_aggregate(
        text,
        "t.txt",
        &ReadOptions {
            columns: Columns::Rxyz,
            ..opts()
        },
    )
    .unwrap();
    assert_eq!(a.positions[1], Vector3::new(2.0, 4.0, 1.0) * 14e-9);
    // Unit: a radius of 1 mm is neither.
    let e = parse_aggregate("x,y,z,r\n0,0,0,0.001\n", "t.csv", &opts()).unwrap_err();
    assert!(matches!(e.kind, ReadErrorKind::Ambiguous(_)), "{e}");
    let a = parse_aggregate(
        "x,y,z,r\n0,0,0,0.001\n",
        "t.csv",
        &ReadOptions {
            scale: Scale::Metres,
            ..opts()
        },
    )
    .unwrap();
    assert_eq!(a.radii, vec![0.001]);
    let a = parse_aggregate(
        "0 0 0 2\n",
        "t.txt",
        &ReadOptions {
            scale: Scale::Radius,
            primary_radius: 1e-8,
            ..opts()
        },
    )
    .unwrap();
    assert_eq!(a.radii, vec![2e-8]);
}

#[test]
fn nanometre_files_are_detected_and_the_gap_to_radius_units_is_refused() {
    // Soot primaries of 14 nm written in nanometres.
    let a = parse_aggregate("x,y,z,r\n0,0,0,14\n28,0,0,14\n", "nm.csv", &opts()).unwrap();
    assert_eq!(a.detected.scale, Scale::Nanometres);
    assert!(a.detected.scale_detected);
    assert_eq!(a.radii, vec![14e-9, 14e-9]);
    assert_eq!(a.positions[1], Vector3::new(28e-9, 0.0, 0.0));
    assert!(
        a.detected.to_string().contains("nanometres"),
        "{}",
        a.detected
    );
    // Radius units, polydisperse around 1.
    let a = parse_aggregate("x,y,z,r\n0,0,0,0.8\n2,0,0,1.2\n", "r.csv", &opts()).unwrap();
    assert_eq!(a.detected.scale, Scale::Radius);
    // Between the two ranges: refused, with the choices named.
    let e = parse_aggregate("x,y,z,r\n0,0,0,4.5\n9,0,0,4.5\n", "t.csv", &opts()).unwrap_err();
    assert!(matches!(e.kind, ReadErrorKind::Ambiguous(_)), "{e}");
    assert!(e.to_string().contains("nanometres"), "{e}");
    // Given explicitly, any value is taken in that unit.
    let a = parse_aggregate(
        "x,y,z,r\n0,0,0,4.5\n9,0,0,4.5\n",
        "t.csv",
        &ReadOptions {
            scale: Scale::Nanometres,
            ..opts()
        },
    )
    .unwrap();
    assert_eq!(a.radii, vec![4.5e-9, 4.5e-9]);
}

#[test]
fn spreadsheet_exports_are_read() {
    // A byte-order mark, CRLF line ends and a trailing comma on every line.
    let text = "\u{feff}x,y,z,r,\r\n0,0,0,1.4e-8,\r\n2.8e-8,0,0,1.4e-8,\r\n";
    let a = parse_aggregate(text, "excel.csv", &opts()).unwrap();
    assert_eq!(a.radii, vec![1.4e-8, 1.4e-8]);
    assert_eq!(a.positions[1], Vector3::new(2.8e-8, 0.0, 0.0));
    // An empty cell inside a line is still missing.
    let e = parse_aggregate("x,y,z,r\n0,,0,1.4e-8\n", "t.csv", &opts()).unwrap_err();
    assert!(matches!(e.kind, ReadErrorKind::MissingColumn { .. }), "{e}");
    // Semicolons get a message that says so.
    let e = parse_aggregate("x;y;z;r\n0;0;0;1.4e-8\n", "t.csv", &opts()).unwrap_err();
    assert!(e.to_string().contains("semicolons"), "{e}");
}

#[test]
fn header_in_any_order() {
    let a = parse_aggregate("r x y z\n1 2 3 4\n", "t.txt", &opts()).unwrap();
    assert_eq!(a.positions[0], Vector3::new(2.0, 3.0, 4.0) * 14e-9);
    assert!(a.detected.header);
}

fn error(text: &str) -> ReadError {
    parse_aggregate(text, "bad.txt", &opts()).unwrap_err()
}

#[test]
fn malformed_inputs_give_file_line_and_column() {
    let e = error("x,y,z,r\n1e-8,2e-8,3e-8,1.4e-8\n1e-8,2e-8,3e-8\n");
    assert_eq!((e.line, e.column), (3, 4));
    assert!(
        matches!(e.kind, ReadErrorKind::MissingColumn { found: 3 }),
        "{e}"
    );
    assert!(
        e.to_string().starts_with("bad.txt:3:4: missing column"),
        "{e}"
    );
    let e = error("1 5.3 18.4 5.1\n1 5.9 abc 6.2\n");
    assert_eq!(
        (e.line, e.column, e.kind.clone()),
        (2, 3, ReadErrorKind::NotANumber("abc".into()))
    );
    let e = error("1 5.3 18.4 5.1\n1 5.9 NaN 6.2\n");
    assert_eq!((e.line, e.column), (2, 3));
    assert!(matches!(e.kind, ReadErrorKind::NonFinite(_)));
    let e = error("x,y,z,r\n0,0,0,1.4e-8\n0,0,3e-8,-1.4e-8\n");
    assert_eq!(
        (e.line, e.column, e.kind.clone()),
        (3, 4, ReadErrorKind::NonPositiveRadius(-1.4e-8))
    );
    let e = error("");
    assert_eq!(e.kind, ReadErrorKind::Empty);
    let e = error("# only a comment\n\n");
    assert_eq!(e.kind, ReadErrorKind::Empty);
    let e = error("x,y,z,r\n");
    assert_eq!(e.kind, ReadErrorKind::Empty);
    let e = error("1 2 3 4 5\n");
    assert_eq!((e.line, e.column), (1, 5));
    let e = error("x,y,z,r\n1,,3,4\n");
    assert_eq!((e.line, e.column), (2, 2));
    // VTK: a bad radius value.
    let vtk = "# vtk DataFile Version 3.0\nt\nASCII\nDATASET POLYDATA\nPOINTS 2 double\n0 0 0\n1e-8 0 0\nPOINT_DATA 2\nSCALARS radius double 1\nLOOKUP_TABLE default\n1.4e-8\nfoo\n";
    let e = error(vtk);
    assert_eq!(
        (e.line, e.column, e.kind.clone()),
        (12, 1, ReadErrorKind::NotANumber("foo".into()))
    );
    let e =
        error("# vtk DataFile Version 3.0\nt\nASCII\nDATASET POLYDATA\nPOINTS 2 double\n0 0 0\n");
    assert!(matches!(e.kind, ReadErrorKind::Format(_)), "{e}");
}

#[test]
fn missing_file_is_an_io_error() {
    let e = read_aggregate(std::path::Path::new("/nonexistent/agg.csv"), &opts()).unwrap_err();
    assert!(matches!(e.kind, ReadErrorKind::Io(_)));
    assert!(
        e.to_string()
            .starts_with("/nonexistent/agg.csv:0:0: cannot read"),
        "{e}"
    );
}

#[test]
fn a_sphere_beyond_the_plausible_extent_is_named() {
    // 1e300 m would overflow Rg (a sum of squares) to inf; 1.7e308 overflows the centroid
    // sum too. Both must be refused with the sphere's line, not analysed as garbage.
    for far in ["1e300", "1.7e308", "-1.7e308"] {
        let e = error(&format!(
            "x,y,z,r\n0,0,0,1.4e-8\n2.8e-8,0,0,1.4e-8\n{far},0,0,1.4e-8\n"
        ));
        assert_eq!(e.line, 4, "{far}: {e}");
        assert!(
            matches!(e.kind, ReadErrorKind::TooSpread { index: 2, .. }),
            "{far}: {e}"
        );
        assert!(
            e.to_string().contains("radii from the aggregate's centre"),
            "{e}"
        );
    }
    // In radius units (the authors' r x y z files), and in VTK.
    let e = error("1 0 0 0\n1 2 0 0\n1 0 3e6 0\n");
    assert!(
        matches!(e.kind, ReadErrorKind::TooSpread { index: 2, .. }),
        "{e}"
    );
    let vtk = "# vtk DataFile Version 3.0\nt\nASCII\nDATASET POLYDATA\nPOINTS 3 double\n0 0 0\n2.8e-8 0 0\n1 0 0\nPOINT_DATA 3\nSCALARS radius double 1\nLOOKUP_TABLE default\n1.4e-8\n1.4e-8\n1.4e-8\n";
    let e = error(vtk);
    assert_eq!(e.line, 8, "{e}");
    assert!(
        matches!(e.kind, ReadErrorKind::TooSpread { index: 2, .. }),
        "{e}"
    );
    // Just inside the limit: two spheres 1.9e6 radii apart are each 0.95e6 from their median.
    let a = parse_aggregate("1 0 0 0\n1 1.9e6 0 0\n", "ok.txt", &opts()).unwrap();
    assert_eq!(a.positions.len(), 2);
    // Just outside it: 2.1e6 apart (equally far: the first is named).
    let e = error("1 0 0 0\n1 2.1e6 0 0\n");
    assert!(
        matches!(e.kind, ReadErrorKind::TooSpread { index: 0, .. }),
        "{e}"
    );
}

/// `e` is a `Coincident` error at file line `line` naming spheres `index`
/// and `other` (the latter at `other_line`).
fn assert_coincident(e: &ReadError, line: usize, index: usize, other: usize, other_line: usize) {
    assert_eq!(e.line, line, "{e}");
    let want = ReadErrorKind::Coincident {
        index,
        other,
        other_line,
    };
    assert_eq!(e.kind, want, "{e}");
    assert!(
        e.to_string().contains("duplicated or misplaced sphere"),
        "{e}"
    );
}

#[test]
fn a_duplicated_sphere_is_named_with_both_lines() {
    // The third sphere repeats the first (-0 equals 0); a later fifth
    // repeats the second: the first duplicate in file order is named.
    let e = error("x,y,z,r\n0,5e-9,0,1.4e-8\n2.8e-8,0,0,1.4e-8\n-0,5e-9,0,1.4e-8\n0,-1e-9,0,1.4e-8\n2.8e-8,0,0,1.4e-8\n");
    assert_coincident(&e, 4, 2, 0, 2);
    // In VTK, by the point's line.
    let vtk = "# vtk DataFile Version 3.0\nt\nASCII\nDATASET POLYDATA\nPOINTS 3 double\n0 0 0\n2.8e-8 0 0\n0 0 0\nPOINT_DATA 3\nSCALARS radius double 1\nLOOKUP_TABLE default\n1.4e-8\n1.4e-8\n1.4e-8\n";
    assert_coincident(&error(vtk), 8, 2, 0, 6);
    // Touching and overlapping spheres are fine.
    let a = parse_aggregate(
        "x,y,z,r\n0,0,0,1.4e-8\n1e-9,0,0,1.4e-8\n",
        "ok.csv",
        &opts(),
    )
    .unwrap();
    assert_eq!(a.positions.len(), 2);
}
