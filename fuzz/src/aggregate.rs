//! The aggregate reader (`analysis::io::parse_aggregate`) on arbitrary bytes.
//!
//! An input is the text of a file followed by one byte that chooses the
//! [`ReadOptions`]: the column order, the unit and the primary radius, so that
//! the detection (`Auto`) and every forced choice are reached. The byte is
//! taken relative to a newline, so that a real file, which ends in one, is read
//! with the defaults (everything detected, 14 nm): the repository's files are
//! seeds as they are. Bytes that are not UTF-8 are replaced (U+FFFD), as a
//! lossy reader would.
//!
//! Each target keeps to one parser: CSV takes texts with a comma on a data
//! line (not blank, not a `#` comment), whitespace columns texts without one, and VTK texts with a `# vtk` first line, which is
//! added when missing. Whatever the reader returns must then hold:
//!
//! * an aggregate: as many radii as centres, at least one, all finite, radii
//!   positive, in the format of the target, with the options that were forced,
//!   within [`check_spread`] (in any order; so are no sphere and any one), and
//!   the same to the bit after a round trip through `write_csv` and
//!   `write_vtk` (which also finds coincident centres again);
//! * an error: one line, `NAME:LINE:COLUMN: message`, with a line of the text.

use analysis::io::{
    check_spread, parse_aggregate, write_csv, write_vtk, Columns, Format, ReadErrorKind,
    ReadOptions, Scale,
};

/// The parser a target keeps to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Parser {
    /// Comma-separated values.
    Csv,
    /// Whitespace-separated columns.
    Whitespace,
    /// Legacy VTK.
    Vtk,
}

impl Parser {
    fn format(self) -> Format {
        match self {
            Parser::Csv => Format::Csv,
            Parser::Whitespace => Format::Whitespace,
            Parser::Vtk => Format::Vtk,
        }
    }

    /// A file name with the usual extension, for the messages.
    pub fn file_name(self) -> &'static str {
        match self {
            Parser::Csv => "fuzz.csv",
            Parser::Whitespace => "fuzz.txt",
            Parser::Vtk => "fuzz.vtk",
        }
    }
}

/// The read options chosen by an input's last byte `b` (see the module doc).
pub fn options(b: u8) -> ReadOptions {
    let k = b.wrapping_sub(b'\n') as usize;
    ReadOptions {
        columns: [Columns::Auto, Columns::Xyzr, Columns::Rxyz][k % 3],
        scale: [Scale::Auto, Scale::Metres, Scale::Nanometres, Scale::Radius][k / 3 % 4],
        // The CLI takes any positive finite --radius.
        primary_radius: [14e-9, 1.0, 1e-300, 1e300][k / 12 % 4],
    }
}

/// Whether the text goes to the VTK parser (its first non-blank line, after a
/// byte-order mark, starts with `# vtk`), as `parse_aggregate` decides.
fn looks_like_vtk(text: &str) -> bool {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let first = text.lines().find(|l| !l.trim().is_empty()).unwrap_or("");
    first.trim_start().to_ascii_lowercase().starts_with("# vtk")
}

/// Whether a data line (not blank, not a `#` comment) holds a comma: the
/// reader then reports the file as CSV.
fn comma_separated(text: &str) -> bool {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    text.lines().any(|l| {
        let t = l.trim();
        !t.starts_with('#') && t.contains(',')
    })
}

/// The text and options of an input for `parser`, or `None` when the input
/// belongs to another parser.
pub fn decode(parser: Parser, data: &[u8]) -> Option<(String, ReadOptions)> {
    let (&last, body) = data.split_last()?;
    let mut text = String::from_utf8_lossy(body).into_owned();
    let (vtk, csv) = (looks_like_vtk(&text), comma_separated(&text));
    match parser {
        Parser::Csv if vtk || !csv => return None,
        Parser::Whitespace if vtk || csv => return None,
        Parser::Vtk if !vtk => text.insert_str(0, "# vtk DataFile Version 3.0\n"),
        _ => {}
    }
    Some((text, options(last)))
}

/// Read one input with `parser` and check what comes back (panics when a
/// property fails). Returns whether the input reached the parser.
pub fn check(parser: Parser, data: &[u8]) -> bool {
    let Some((text, opts)) = decode(parser, data) else {
        return false;
    };
    let name = parser.file_name();
    match parse_aggregate(&text, name, &opts) {
        Ok(a) => {
            let (p, r) = (&a.positions, &a.radii);
            assert!(
                !p.is_empty() && p.len() == r.len(),
                "{} {}",
                p.len(),
                r.len()
            );
            for (x, &s) in p.iter().zip(r) {
                assert!(x.iter().all(|c| c.is_finite()), "centre {x:?}");
                assert!(s.is_finite() && s > 0.0, "radius {s:e}");
            }
            let d = a.detected;
            assert_eq!(d.format, parser.format(), "{d}");
            if !d.header && opts.columns != Columns::Auto && parser != Parser::Vtk {
                assert_eq!(d.columns, opts.columns, "{d}");
            }
            if opts.scale != Scale::Auto {
                assert!(d.scale == opts.scale && !d.scale_detected, "{d}");
            }
            assert!(!d.to_string().is_empty());
            assert_eq!(check_spread(p, r), Ok(()));
            // The median and the largest radius do not depend on the order;
            // no sphere, or one, is never spread.
            let (rp, rr): (Vec<_>, Vec<_>) = p.iter().zip(r).rev().unzip();
            assert_eq!(check_spread(&rp, &rr), Ok(()), "reversed");
            assert_eq!(check_spread(&[], &[]), Ok(()));
            let k = data.len() % p.len();
            assert_eq!(check_spread(&p[k..=k], &r[k..=k]), Ok(()), "sphere {k}");
            // The writers' output reads back to the same bits.
            let metres = ReadOptions {
                columns: Columns::Xyzr,
                scale: Scale::Metres,
                ..opts
            };
            for (written, file) in [
                (write_csv(p, r), "round_trip.csv"),
                (write_vtk(p, r, &[], "round trip"), "round_trip.vtk"),
            ] {
                let b = parse_aggregate(&written, file, &metres)
                    .unwrap_or_else(|e| panic!("{e}\n{written}"));
                assert_eq!((&b.positions, &b.radii), (p, r), "{file}");
            }
        }
        Err(e) => {
            let s = e.to_string();
            assert!(!s.contains('\n'), "{s:?}");
            let at = format!("{name}:{}:{}: ", e.line, e.column);
            assert!(s.starts_with(&at), "{s}");
            assert!(!matches!(e.kind, ReadErrorKind::Io(_)), "{s}");
            let lines = text.lines().count().max(1);
            assert!((1..=lines).contains(&e.line), "{s} ({lines} lines)");
        }
    }
    true
}
