//! The fuzz targets' inputs on the stable toolchain (docs/fuzzing.md).
//!
//! `tests/data/fuzz/` holds, per target, the seeds (the repository's own
//! files and small hand-made ones), the minimized corpus (`cargo fuzz cmin`)
//! and the inputs that found a bug, minimized by hand (`regressions/`). Every
//! one goes through the very checks the fuzzer ran (`fuzz/src/aggregate.rs`,
//! included below); each input that found a bug also gets the error it must
//! now give.

#[path = "../../../fuzz/src/aggregate.rs"]
#[allow(dead_code)]
mod harness;

use analysis::io::{check_spread, parse_aggregate, read_aggregate, ReadError, ReadErrorKind};
use harness::Parser;
use nalgebra::Vector3;
use std::path::{Path, PathBuf};

const TARGETS: [(&str, Parser); 3] = [
    ("aggregate_csv", Parser::Csv),
    ("aggregate_whitespace", Parser::Whitespace),
    ("aggregate_vtk", Parser::Vtk),
];

/// The fuzzers' largest input (`-max_len` in fuzz/run.sh); the reader's work
/// grows as N log N with the size of its input, so a bounded size bounds the
/// time this test takes without timing anything.
const MAX_LEN: usize = 4096;

fn data(kind: &str, target: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/fuzz")
        .join(kind)
        .join(target)
}

fn files(kind: &str, target: &str) -> Vec<PathBuf> {
    let Ok(dir) = std::fs::read_dir(data(kind, target)) else {
        return Vec::new();
    };
    let mut v: Vec<PathBuf> = dir.map(|e| e.unwrap().path()).collect();
    v.sort();
    v
}

#[test]
fn every_committed_input_is_read_or_refused_with_a_typed_error() {
    let mut reached = 0;
    for (target, parser) in TARGETS {
        let mut n = 0;
        for kind in ["seeds", "corpus", "regressions"] {
            for f in files(kind, target) {
                let bytes = std::fs::read(&f).unwrap();
                assert!(
                    bytes.len() <= MAX_LEN,
                    "{}: {} bytes",
                    f.display(),
                    bytes.len()
                );
                // Panics, with the input's name, when a property fails.
                let ok = std::panic::catch_unwind(|| harness::check(parser, &bytes))
                    .unwrap_or_else(|_| panic!("{} fails the fuzz checks", f.display()));
                assert!(ok, "{} does not reach the {target} parser", f.display());
                n += 1;
            }
        }
        assert!(n >= 3, "{target}: only {n} inputs");
        reached += n;
    }
    eprintln!("{reached} inputs checked");
}

/// What the reader makes of the committed input `regressions/TARGET/NAME`.
fn regression(target: &str, name: &str) -> ReadError {
    let (_, parser) = TARGETS.into_iter().find(|t| t.0 == target).unwrap();
    let bytes = std::fs::read(data("regressions", target).join(name)).unwrap();
    let (text, opts) = harness::decode(parser, &bytes).unwrap();
    parse_aggregate(&text, parser.file_name(), &opts).unwrap_err()
}

/// A POINTS count far beyond the file asked for a 74-exabyte vector
/// (capacity overflow, a panic); now refused at the count, before any
/// allocation.
#[test]
fn a_points_count_beyond_the_file_is_refused_at_the_count() {
    let e = regression("aggregate_vtk", "points_count_beyond_the_file");
    assert_eq!((e.line, e.column), (5, 2), "{e}");
    assert_eq!(
        e.to_string(),
        "fuzz.vtk:5:2: POINTS count 3074457345618258602 needs 3 values a point, but only 3 values follow"
    );
    // As the fuzzer found it (the writer's seed, mutated).
    let e = regression("aggregate_vtk", "points_count_beyond_the_file.as_found");
    assert_eq!((e.line, e.column), (5, 2), "{e}");
    assert!(
        e.to_string()
            .contains("POINTS count 3074457345618258602 needs 3 values a point"),
        "{e}"
    );
    // A count whose 3 n overflows usize is refused the same way.
    let text = "# vtk DataFile Version 3.0\nt\nASCII\nDATASET POLYDATA\nPOINTS 18446744073709551615 double\n0 0 0\n";
    let e = parse_aggregate(text, "t.vtk", &Default::default()).unwrap_err();
    assert!(matches!(e.kind, ReadErrorKind::Format(_)), "{e}");
    assert_eq!((e.line, e.column), (5, 2), "{e}");
}

/// Coordinates in radius units times a large --radius overflowed to
/// infinity and came back as an aggregate with an infinite centre; now the
/// value is named with its line and cell.
#[test]
fn lengths_that_overflow_in_metres_are_refused_with_their_cell() {
    let e = regression("aggregate_vtk", "radius_units_overflow_to_infinity");
    assert_eq!((e.line, e.column), (6, 2), "{e}");
    assert_eq!(
        e.kind,
        ReadErrorKind::OutOfRange {
            value: -2.5e8,
            unit: "primary radii of 1e300 m".into(),
            metres: f64::NEG_INFINITY,
            why: "beyond the largest double",
        }
    );
    assert!(
        e.to_string().ends_with(
            "-2.5e8 primary radii of 1e300 m is -inf m, beyond the largest double: is the unit right?"
        ),
        "{e}"
    );
    let e = regression(
        "aggregate_vtk",
        "radius_units_overflow_to_infinity.as_found",
    );
    assert!(
        matches!(e.kind, ReadErrorKind::OutOfRange { metres, .. } if metres.is_infinite()),
        "{e}"
    );
    let e = regression("aggregate_csv", "radius_units_overflow_to_infinity");
    assert_eq!((e.line, e.column), (3, 1), "{e}");
    assert!(
        matches!(e.kind, ReadErrorKind::OutOfRange { value: 1e10, .. }),
        "{e}"
    );
}

/// A radius that becomes subnormal in metres (1e-10 radii of 1e-300 m)
/// passed every check, and the analysis then divided by it (1 / 1e-310 is
/// infinite). Found by review, beside the fuzzers' overflow.
#[test]
fn a_radius_below_the_normal_doubles_is_refused() {
    let e = regression("aggregate_whitespace", "radius_underflow_to_subnormal");
    assert_eq!((e.line, e.column), (1, 4), "{e}");
    assert!(
        matches!(
            e.kind,
            ReadErrorKind::OutOfRange {
                value: 1e-10,
                why: "below the smallest normal double for a radius",
                ..
            }
        ),
        "{e}"
    );
    // The smallest normal radius itself is read.
    let a = parse_aggregate(
        "0 0 0 2.2250738585072014e-308\n",
        "t.txt",
        &Default::default(),
    )
    .unwrap();
    assert_eq!(a.radii, vec![f64::MIN_POSITIVE]);
}

/// `check_spread` of no spheres took the median of nothing (an index
/// underflow, a panic): the first input of every target found it. A state
/// from elsewhere (a checkpoint) may be empty or hold a non-finite value,
/// which the reader never returns.
#[test]
fn check_spread_takes_no_spheres_and_refuses_non_finite_centres() {
    assert_eq!(check_spread(&[], &[]), Ok(()));
    let r = [1.0, 1.0, 1.0];
    for bad in [f64::NAN, f64::INFINITY] {
        // One sphere alone at a NaN centre, and one of three: amax skipped
        // the NaN and called it 0 radii away.
        let p = [Vector3::new(bad, 0.0, 0.0)];
        let e = check_spread(&p, &r[..1]).unwrap_err();
        assert!(
            matches!(e.1, ReadErrorKind::TooSpread { index: 0, .. }),
            "{bad}"
        );
        let p = [
            Vector3::zeros(),
            Vector3::new(2.0, bad, 0.0),
            Vector3::x() * 4.0,
        ];
        let e = check_spread(&p, &r).unwrap_err();
        assert!(
            matches!(e.1, ReadErrorKind::TooSpread { index: 1, .. }),
            "{bad}"
        );
    }
}

/// A file larger than MAX_FILE_BYTES is refused by its size, before it is
/// read (a sparse file here); a device such as /dev/zero is read up to the
/// limit only.
#[test]
fn a_file_beyond_the_size_limit_is_refused_unread() {
    let path = Path::new(env!("CARGO_TARGET_TMPDIR")).join("too_large.csv");
    let f = std::fs::File::create(&path).unwrap();
    f.set_len(analysis::io::MAX_FILE_BYTES + 1).unwrap();
    drop(f);
    let e = read_aggregate(&path, &Default::default()).unwrap_err();
    std::fs::remove_file(&path).unwrap();
    assert_eq!(
        e.kind,
        ReadErrorKind::TooLarge {
            limit: analysis::io::MAX_FILE_BYTES
        }
    );
    assert!(
        e.to_string().ends_with(
            "too_large.csv:0:0: larger than 1073741824 bytes, more than an aggregate file holds"
        ),
        "{e}"
    );
}
