//! Aggregate files: the generator's CSV `x,y,z,r` (metres) and legacy VTK polydata.

use nalgebra::Vector3;
use std::fmt::Write;

/// A named per-point array for VTK output (scalars have 1 component, vectors 3).
pub struct PointArray<'a> {
    /// Array name as ParaView shows it.
    pub name: &'a str,
    /// Components per point (1 or 3).
    pub components: usize,
    /// `components * n` values, point-major.
    pub values: &'a [f64],
}

/// CSV with header `x,y,z,r`, one sphere per line, full round-trip precision.
pub fn write_csv(positions: &[Vector3<f64>], radii: &[f64]) -> String {
    let mut s = String::with_capacity(64 * positions.len() + 8);
    s.push_str("x,y,z,r\n");
    for (p, r) in positions.iter().zip(radii) {
        // `{:e}` of f64 prints the shortest string that parses back to the same value.
        let _ = writeln!(s, "{:e},{:e},{:e},{:e}", p.x, p.y, p.z, r);
    }
    s
}

/// Legacy VTK polydata: one vertex per sphere, a `radius` point array and any
/// `extra` arrays. ParaView's Glyph filter (sphere, scale by `radius`) renders it.
pub fn write_vtk(
    positions: &[Vector3<f64>],
    radii: &[f64],
    extra: &[PointArray<'_>],
    title: &str,
) -> String {
    let n = positions.len();
    let mut s = String::with_capacity(96 * n + 256);
    let title: String = title.chars().filter(|c| *c != '\n').take(200).collect();
    let _ = write!(
        s,
        "# vtk DataFile Version 3.0\n{title}\nASCII\nDATASET POLYDATA\nPOINTS {n} double\n"
    );
    for p in positions {
        let _ = writeln!(s, "{:e} {:e} {:e}", p.x, p.y, p.z);
    }
    let _ = writeln!(s, "VERTICES {n} {}", 2 * n);
    for i in 0..n {
        let _ = writeln!(s, "1 {i}");
    }
    let _ = write!(
        s,
        "POINT_DATA {n}\nSCALARS radius double 1\nLOOKUP_TABLE default\n"
    );
    for r in radii {
        let _ = writeln!(s, "{r:e}");
    }
    for a in extra {
        debug_assert_eq!(a.values.len(), a.components * n);
        if a.components == 3 {
            let _ = writeln!(s, "VECTORS {} double", a.name);
        } else {
            let _ = write!(
                s,
                "SCALARS {} double {}\nLOOKUP_TABLE default\n",
                a.name, a.components
            );
        }
        for chunk in a.values.chunks(a.components.max(1)) {
            let line: Vec<String> = chunk.iter().map(|v| format!("{v:e}")).collect();
            let _ = writeln!(s, "{}", line.join(" "));
        }
    }
    s
}

// ---------------------------------------------------------------------------------------
// Readers
// ---------------------------------------------------------------------------------------

use std::path::Path;

/// Order of the four columns of a headerless file.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize)]
pub enum Columns {
    /// Detect: a column that cannot be a radius (a non-positive value) or a constant
    /// column at one end decides; otherwise the file is ambiguous.
    #[default]
    Auto,
    /// `x y z r` (the generator's CSV).
    Xyzr,
    /// `r x y z` (the authors' aggregates).
    Rxyz,
}

/// Length unit of a file.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize)]
pub enum Scale {
    /// Detect from the median radius: below 1e-4, metres; in [0.25, 4], units of the
    /// primary radius (monodisperse files hold 1); in [5, 500], nanometres (soot
    /// primaries are 5 to 40 nm); anything else is ambiguous and needs the unit given.
    #[default]
    Auto,
    /// Metres.
    Metres,
    /// Nanometres.
    Nanometres,
    /// Units of the primary-particle radius (multiplied by [`ReadOptions::primary_radius`]).
    Radius,
}

/// The file formats the reader recognises.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub enum Format {
    /// Comma-separated, optionally with a header naming `x, y, z, r` in any order.
    Csv,
    /// Whitespace-separated columns, optionally with such a header.
    Whitespace,
    /// Legacy VTK polydata with `POINTS` and a point-data array named `radius`.
    Vtk,
}

/// Options of [`read_aggregate`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReadOptions {
    /// Column order of headerless text files.
    pub columns: Columns,
    /// Length unit.
    pub scale: Scale,
    /// Primary radius in metres for [`Scale::Radius`] (the paper's 14 nm by default).
    pub primary_radius: f64,
}

impl Default for ReadOptions {
    fn default() -> Self {
        Self {
            columns: Columns::Auto,
            scale: Scale::Auto,
            primary_radius: 14e-9,
        }
    }
}

/// What the reader found and decided.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Detected {
    /// File format.
    pub format: Format,
    /// Column order used (`Xyzr` for files with a header or VTK).
    pub columns: Columns,
    /// Whether the column order came from a header line.
    pub header: bool,
    /// Whether the column order was detected (not given, not from a header).
    pub columns_detected: bool,
    /// Unit of the file.
    pub scale: Scale,
    /// Whether the unit was detected.
    pub scale_detected: bool,
    /// Factor applied to every length (1 for metres, the primary radius for radius units).
    pub factor: f64,
}

impl std::fmt::Display for Detected {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let fmt = match self.format {
            Format::Csv => "CSV",
            Format::Whitespace => "whitespace columns",
            Format::Vtk => "legacy VTK",
        };
        let cols = match self.columns {
            Columns::Rxyz => "r x y z",
            _ => "x y z r",
        };
        let how = if self.header {
            "from header"
        } else if self.columns_detected {
            "detected"
        } else if self.format == Format::Vtk {
            "points + radius array"
        } else {
            "given"
        };
        let unit = match self.scale {
            Scale::Radius => format!("radius units x {:e} m", self.factor),
            Scale::Nanometres => "nanometres".to_string(),
            _ => "metres".to_string(),
        };
        let uhow = if self.scale_detected {
            "detected"
        } else {
            "given"
        };
        write!(f, "{fmt}, {cols} ({how}), {unit} ({uhow})")
    }
}

/// An aggregate read from a file, in metres.
#[derive(Debug, Clone, PartialEq)]
pub struct ReadAggregate {
    /// Sphere centres (m).
    pub positions: Vec<Vector3<f64>>,
    /// Sphere radii (m).
    pub radii: Vec<f64>,
    /// What was detected.
    pub detected: Detected,
}

/// Why a file could not be read.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ReadErrorKind {
    /// The file could not be opened or is not UTF-8.
    #[error("cannot read: {0}")]
    Io(String),
    /// The file is larger than [`MAX_FILE_BYTES`].
    #[error("larger than {limit} bytes, more than an aggregate file holds")]
    TooLarge {
        /// The limit in bytes.
        limit: u64,
    },
    /// No data lines.
    #[error("no spheres in file")]
    Empty,
    /// A data line has fewer than four cells.
    #[error("missing column: expected 4 values, found {found}")]
    MissingColumn {
        /// Cells present.
        found: usize,
    },
    /// A data line has more than four cells.
    #[error("extra column: expected 4 values, found {found}")]
    ExtraColumn {
        /// Cells present.
        found: usize,
    },
    /// A cell is not a number.
    #[error("not a number: {0:?}")]
    NotANumber(String),
    /// A cell is NaN or infinite.
    #[error("non-finite value: {0:?}")]
    NonFinite(String),
    /// A radius is zero or negative.
    #[error("radius must be positive, found {0}")]
    NonPositiveRadius(f64),
    /// A sphere lies implausibly far from the others (a wrong unit or a stray value).
    #[error(
        "sphere {index} lies {spread:.3e} radii from the aggregate's centre, beyond the \
         {MAX_SPREAD:e} radii an aggregate may span (wrong unit or a stray value?)"
    )]
    TooSpread {
        /// 0-based index of the sphere.
        index: usize,
        /// Its distance from the median centre over the largest radius.
        spread: f64,
    },
    /// Two spheres have the same centre (a duplicated line, most often).
    #[error("sphere {index} has the same centre as sphere {other} (line {other_line}): a duplicated or misplaced sphere?")]
    Coincident {
        /// 0-based index of the later sphere.
        index: usize,
        /// 0-based index of the earlier one.
        other: usize,
        /// Its line in the file.
        other_line: usize,
    },
    /// A value is out of range once in metres: infinite, or for a radius below
    /// the smallest normal double (a wrong unit or primary radius, most often).
    #[error("{value:e} {unit} is {metres:e} m, {why}: is the unit right?")]
    OutOfRange {
        /// The value as read.
        value: f64,
        /// Its unit.
        unit: String,
        /// The value in metres.
        metres: f64,
        /// What is wrong with it.
        why: &'static str,
    },
    /// Column order or unit could not be detected.
    #[error("{0}")]
    Ambiguous(String),
    /// A header or VTK structure problem.
    #[error("{0}")]
    Format(String),
}

/// A read failure with its location. `line` and `column` are 1-based (0: not applicable);
/// `column` counts values (cells) on the line, not characters.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{file}:{line}:{column}: {kind}")]
pub struct ReadError {
    /// File name as given.
    pub file: String,
    /// Line number.
    pub line: usize,
    /// Cell number on the line.
    pub column: usize,
    /// What went wrong.
    pub kind: ReadErrorKind,
}

/// Read an aggregate file: the generator's CSV (`x,y,z,r` header, metres), whitespace- or
/// comma-separated four-column files in order `x y z r` or `r x y z`, in metres or units of
/// the primary radius (e.g. the authors' `r x y z` aggregates), or legacy VTK polydata as
/// written by [`write_vtk`]. Lines starting with `#` (outside VTK) and blank lines are
/// skipped. See [`Columns::Auto`] and [`Scale::Auto`] for the detection rules; the result
/// says what was detected. A file over [`MAX_FILE_BYTES`] is refused unread, and every
/// length must stay a finite double in metres (a radius a normal one).
pub fn read_aggregate(path: &Path, opts: &ReadOptions) -> Result<ReadAggregate, ReadError> {
    use std::io::Read;
    let name = path.display().to_string();
    let io = |e: std::io::Error| err(&name, 0, 0, ReadErrorKind::Io(e.to_string()));
    let too_large = || {
        let limit = MAX_FILE_BYTES;
        err(&name, 0, 0, ReadErrorKind::TooLarge { limit })
    };
    let file = std::fs::File::open(path).map_err(io)?;
    // A regular file's size is known; a device or a pipe (/dev/zero) is
    // read up to the limit and no further.
    if file.metadata().map_err(io)?.len() > MAX_FILE_BYTES {
        return Err(too_large());
    }
    let mut bytes = Vec::new();
    file.take(MAX_FILE_BYTES + 1)
        .read_to_end(&mut bytes)
        .map_err(io)?;
    if bytes.len() as u64 > MAX_FILE_BYTES {
        return Err(too_large());
    }
    let text = String::from_utf8(bytes).map_err(|e| {
        let upto = &e.as_bytes()[..e.utf8_error().valid_up_to()];
        let line = upto.iter().filter(|&&b| b == b'\n').count() + 1;
        err(&name, line, 0, ReadErrorKind::Io("not UTF-8 text".into()))
    })?;
    parse_aggregate(&text, &name, opts)
}

/// The largest file [`read_aggregate`] reads: 1 GiB, ten million spheres
/// at a hundred bytes a line, far more than the pair counts of the analysis
/// can take (they grow as N^2).
pub const MAX_FILE_BYTES: u64 = 1 << 30;

fn err(file: &str, line: usize, column: usize, kind: ReadErrorKind) -> ReadError {
    ReadError {
        file: file.to_string(),
        line,
        column,
        kind,
    }
}

fn number(file: &str, line: usize, column: usize, cell: &str) -> Result<f64, ReadError> {
    let v: f64 = cell.parse().map_err(|_| {
        err(
            file,
            line,
            column,
            ReadErrorKind::NotANumber(cell.to_string()),
        )
    })?;
    if !v.is_finite() {
        return Err(err(
            file,
            line,
            column,
            ReadErrorKind::NonFinite(cell.to_string()),
        ));
    }
    Ok(v)
}

/// [`read_aggregate`] on text already in memory; `name` is used in errors.
pub fn parse_aggregate(
    text: &str,
    name: &str,
    opts: &ReadOptions,
) -> Result<ReadAggregate, ReadError> {
    // A byte-order mark (spreadsheet exports) is not part of the data.
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let first = text.lines().find(|l| !l.trim().is_empty()).unwrap_or("");
    if first.trim_start().to_ascii_lowercase().starts_with("# vtk") {
        return parse_vtk(text, name, opts);
    }
    // Data lines: (line number, cells).
    let mut rows: Vec<(usize, Vec<&str>)> = Vec::new();
    let mut format = Format::Whitespace;
    for (k, line) in text.lines().enumerate() {
        let t = line.trim();
        if t.is_empty() || t.starts_with('#') {
            continue;
        }
        let cells: Vec<&str> = if t.contains(',') {
            format = Format::Csv;
            // A trailing separator (spreadsheet exports) ends the line, it adds no cell.
            t.trim_end_matches(|c: char| c == ',' || c.is_whitespace())
                .split(',')
                .map(str::trim)
                .collect()
        } else {
            t.split_whitespace().collect()
        };
        rows.push((k + 1, cells));
    }
    // Optional header: all cells non-numeric.
    let mut map: Option<[usize; 4]> = None; // indices of x, y, z, r
    if let Some((line, cells)) = rows.first() {
        if cells.iter().all(|c| c.parse::<f64>().is_err()) {
            let mut m = [usize::MAX; 4];
            for (ci, c) in cells.iter().enumerate() {
                let key = c.trim_matches('"').to_ascii_lowercase();
                let slot = match key.as_str() {
                    "x" => 0,
                    "y" => 1,
                    "z" => 2,
                    "r" | "radius" => 3,
                    _ => {
                        return Err(err(
                            name,
                            *line,
                            ci + 1,
                            ReadErrorKind::Format(if c.contains(';') {
                                format!(
                                    "unknown header column {c:?}: separate columns by commas or \
                                     whitespace, not semicolons"
                                )
                            } else {
                                format!("unknown header column {c:?} (expected x, y, z, r)")
                            }),
                        ))
                    }
                };
                m[slot] = ci;
            }
            if cells.len() != 4 || m.contains(&usize::MAX) {
                return Err(err(
                    name,
                    *line,
                    cells.len() + 1,
                    ReadErrorKind::Format("header must name x, y, z and r once each".into()),
                ));
            }
            map = Some(m);
            rows.remove(0);
        }
    }
    if rows.is_empty() {
        return Err(err(
            name,
            text.lines().count().max(1),
            0,
            ReadErrorKind::Empty,
        ));
    }
    let mut values: Vec<[f64; 4]> = Vec::with_capacity(rows.len());
    for (line, cells) in &rows {
        for (ci, c) in cells.iter().enumerate().take(4) {
            if c.is_empty() {
                return Err(err(
                    name,
                    *line,
                    ci + 1,
                    ReadErrorKind::MissingColumn {
                        found: cells.iter().filter(|c| !c.is_empty()).count(),
                    },
                ));
            }
        }
        if cells.len() < 4 {
            return Err(err(
                name,
                *line,
                cells.len() + 1,
                ReadErrorKind::MissingColumn { found: cells.len() },
            ));
        }
        if cells.len() > 4 {
            return Err(err(
                name,
                *line,
                5,
                ReadErrorKind::ExtraColumn { found: cells.len() },
            ));
        }
        let mut v = [0.0; 4];
        for (ci, c) in cells.iter().enumerate() {
            v[ci] = number(name, *line, ci + 1, c)?;
        }
        values.push(v);
    }
    // Column order.
    let (columns, columns_detected) = match (map, opts.columns) {
        (Some(_), _) => (Columns::Xyzr, false),
        (None, Columns::Auto) => (
            detect_columns(&values)
                .map_err(|m| err(name, rows[0].0, 0, ReadErrorKind::Ambiguous(m)))?,
            true,
        ),
        (None, c) => (c, false),
    };
    let m = match (map, columns) {
        (Some(m), _) => m,
        (None, Columns::Rxyz) => [1, 2, 3, 0],
        _ => [0, 1, 2, 3],
    };
    for ((line, _), v) in rows.iter().zip(&values) {
        let r = v[m[3]];
        if r <= 0.0 {
            return Err(err(
                name,
                *line,
                m[3] + 1,
                ReadErrorKind::NonPositiveRadius(r),
            ));
        }
    }
    let radii: Vec<f64> = values.iter().map(|v| v[m[3]]).collect();
    let (scale, factor, scale_detected) = resolve_scale(&radii, opts)
        .map_err(|msg| err(name, rows[0].0, m[3] + 1, ReadErrorKind::Ambiguous(msg)))?;
    let (positions, radii) = to_metres(values.iter().map(|v| m.map(|c| v[c])), scale, factor)
        .map_err(|(k, c, kind)| err(name, rows[k].0, m[c] + 1, kind))?;
    check_spread(&positions, &radii).map_err(|(k, kind)| err(name, rows[k].0, 0, kind))?;
    check_coincident(&positions, |k| rows[k].0)
        .map_err(|(k, kind)| err(name, rows[k].0, 0, kind))?;
    Ok(ReadAggregate {
        positions,
        radii,
        detected: Detected {
            format,
            columns,
            header: map.is_some(),
            columns_detected,
            scale,
            scale_detected,
            factor,
        },
    })
}

/// Largest distance of a sphere from the aggregate's centre (the coordinate-wise
/// median, which a stray value cannot move), in units of the largest radius,
/// that a file may hold: 1e6 radii is a thousand times the radius of gyration
/// of a million-particle aggregate (Df 1.8, kf 1.4), and keeps gap round-off
/// (extent times eps) below 1e-9 r. Beyond it a coordinate is in the wrong
/// unit or stray, and sums of squares may overflow.
pub const MAX_SPREAD: f64 = 1e6;

/// The first sphere (in file order) whose centre equals an earlier one's;
/// `line_of` gives a sphere's line. By sorting: O(N log N).
fn check_coincident(
    positions: &[Vector3<f64>],
    line_of: impl Fn(usize) -> usize,
) -> Result<(), (usize, ReadErrorKind)> {
    let mut order: Vec<usize> = (0..positions.len()).collect();
    // + 0.0 turns -0.0 into 0.0, which `==` already equates.
    let key = |k: &usize| [0, 1, 2].map(|c| positions[*k][c] + 0.0);
    order.sort_unstable_by(|a, b| {
        let (ka, kb) = (key(a), key(b));
        (0..3)
            .map(|c| ka[c].total_cmp(&kb[c]))
            .find(|o| o.is_ne())
            .unwrap_or(a.cmp(b))
    });
    // Equal centres are adjacent, in index order; report the latest-placed
    // duplicate's earliest partner, the first in file order.
    let dup = order
        .windows(2)
        .filter(|w| positions[w[0]] == positions[w[1]])
        .map(|w| (w[1], w[0]))
        .min();
    match dup {
        None => Ok(()),
        Some((index, other)) => {
            // The earliest sphere at that centre.
            let other = (0..other + 1)
                .find(|&k| positions[k] == positions[index])
                .unwrap_or(other);
            Err((
                index,
                ReadErrorKind::Coincident {
                    index,
                    other,
                    other_line: line_of(other),
                },
            ))
        }
    }
}

/// The sphere farthest from the median centre, with its spread, if beyond
/// [`MAX_SPREAD`] largest radii (also for states read from elsewhere, such
/// as a checkpoint). No spheres: nothing is spread.
pub fn check_spread(
    positions: &[Vector3<f64>],
    radii: &[f64],
) -> Result<(), (usize, ReadErrorKind)> {
    if positions.is_empty() {
        return Ok(());
    }
    let median = |c: usize| {
        let mut v: Vec<f64> = positions.iter().map(|x| x[c]).collect();
        v.sort_unstable_by(f64::total_cmp);
        let n = v.len();
        // Halves first: no overflow for any finite coordinates.
        v[(n - 1) / 2] / 2.0 + v[n / 2] / 2.0
    };
    let centre = Vector3::new(median(0), median(1), median(2));
    let r_max = radii.iter().copied().fold(0.0f64, f64::max);
    let (mut worst, mut spread) = (0, 0.0f64);
    for (k, x) in positions.iter().enumerate() {
        // Scaled by its largest component before squaring: only a
        // difference beyond f64's range overflows.
        let d = (x - centre) / r_max;
        let m = d.amax();
        let s = if !d.iter().all(|c| c.is_finite()) {
            // A non-finite coordinate (not from the reader, which
            // refuses them) is beyond any extent; amax would skip a NaN.
            f64::INFINITY
        } else if m > 0.0 {
            m * (d / m).norm()
        } else {
            m
        };
        // Negated, so that an overflow to inf or NaN counts as beyond.
        #[allow(clippy::neg_cmp_op_on_partial_ord)]
        if !(s <= spread) {
            (worst, spread) = (k, s);
            if s.is_nan() {
                break;
            }
        }
    }
    #[allow(clippy::neg_cmp_op_on_partial_ord)]
    if !(spread <= MAX_SPREAD) {
        return Err((
            worst,
            ReadErrorKind::TooSpread {
                index: worst,
                spread,
            },
        ));
    }
    Ok(())
}

fn detect_columns(values: &[[f64; 4]]) -> Result<Columns, String> {
    let positive = |c: usize| values.iter().all(|v| v[c] > 0.0);
    let constant = |c: usize| values.iter().all(|v| v[c] == values[0][c]);
    let (p0, p3) = (positive(0), positive(3));
    if p0 != p3 {
        return Ok(if p3 { Columns::Xyzr } else { Columns::Rxyz });
    }
    if values.len() > 1 {
        let (c0, c3) = (constant(0), constant(3));
        if c0 != c3 {
            return Ok(if c3 { Columns::Xyzr } else { Columns::Rxyz });
        }
    }
    Err("cannot tell whether the radius is the first or the last column; pass --columns xyzr or --columns rxyz".into())
}

/// A length read in `scale` (with its `factor`), in metres. Nanometres are
/// divided by 1e9, which rounds `14` to the same double as the literal `14e-9`
/// (multiplying by 1e-9 would be an ulp off).
fn in_metres(x: f64, scale: Scale, factor: f64) -> f64 {
    if scale == Scale::Nanometres {
        x / 1e9
    } else {
        x * factor
    }
}

/// Spheres `[x, y, z, r]` read in `scale` (with its `factor`) as centres and
/// radii in metres, or the first value that is out of range there: its
/// sphere, its place in `[x, y, z, r]` and why. Every length must stay
/// finite, and a radius a normal double, which the geometry can divide by.
#[allow(clippy::type_complexity)]
fn to_metres(
    spheres: impl Iterator<Item = [f64; 4]>,
    scale: Scale,
    factor: f64,
) -> Result<(Vec<Vector3<f64>>, Vec<f64>), (usize, usize, ReadErrorKind)> {
    let (mut positions, mut radii) = (Vec::new(), Vec::new());
    for (k, v) in spheres.enumerate() {
        let w = v.map(|x| in_metres(x, scale, factor));
        let why = (0..4).find_map(|c| {
            if !w[c].is_finite() {
                Some((c, "beyond the largest double"))
            } else if c == 3 && w[c] < f64::MIN_POSITIVE {
                Some((c, "below the smallest normal double for a radius"))
            } else {
                None
            }
        });
        if let Some((c, why)) = why {
            let unit = match scale {
                Scale::Nanometres => "nm".to_string(),
                Scale::Radius => format!("primary radii of {factor:e} m"),
                _ => "m".to_string(),
            };
            let kind = ReadErrorKind::OutOfRange {
                value: v[c],
                unit,
                metres: w[c],
                why,
            };
            return Err((k, c, kind));
        }
        positions.push(Vector3::new(w[0], w[1], w[2]));
        radii.push(w[3]);
    }
    Ok((positions, radii))
}

fn resolve_scale(radii: &[f64], opts: &ReadOptions) -> Result<(Scale, f64, bool), String> {
    match opts.scale {
        Scale::Metres => Ok((Scale::Metres, 1.0, false)),
        Scale::Nanometres => Ok((Scale::Nanometres, 1e-9, false)),
        Scale::Radius => Ok((Scale::Radius, opts.primary_radius, false)),
        Scale::Auto => {
            let mut r = radii.to_vec();
            r.sort_unstable_by(f64::total_cmp);
            let med = r[r.len() / 2];
            if (0.25..=4.0).contains(&med) {
                Ok((Scale::Radius, opts.primary_radius, true))
            } else if (5.0..=500.0).contains(&med) {
                Ok((Scale::Nanometres, 1e-9, true))
            } else if med < 1e-4 {
                Ok((Scale::Metres, 1.0, true))
            } else {
                Err(format!(
                    "cannot tell the unit from a median radius of {med} (radius units hold 0.25 to 4, \
                     nanometres 5 to 500, metres below 1e-4); pass --scale metres, nanometres or radius"
                ))
            }
        }
    }
}

fn parse_vtk(text: &str, name: &str, opts: &ReadOptions) -> Result<ReadAggregate, ReadError> {
    // Tokens with their line numbers, skipping the two header lines (version, title).
    let mut lines = text
        .lines()
        .enumerate()
        .skip_while(|(_, l)| l.trim().is_empty());
    lines.next(); // "# vtk DataFile Version x"
    lines.next(); // title
                  // (line, cell on the line, token), both 1-based.
    let mut toks: Vec<(usize, usize, &str)> = Vec::new();
    for (k, l) in lines {
        toks.extend(
            l.split_whitespace()
                .enumerate()
                .map(|(c, t)| (k + 1, c + 1, t)),
        );
    }
    let last_line = text.lines().count().max(1);
    let end = |what: &str| {
        err(
            name,
            last_line,
            0,
            ReadErrorKind::Format(format!("unexpected end of file: {what}")),
        )
    };
    let find = |key: &str, from: usize| {
        toks[from..]
            .iter()
            .position(|t| t.2.eq_ignore_ascii_case(key))
            .map(|p| p + from)
    };
    if let Some(&(line, _, t)) = toks.first() {
        if !t.eq_ignore_ascii_case("ASCII") {
            return Err(err(
                name,
                line,
                1,
                ReadErrorKind::Format(format!("only ASCII VTK is supported, found {t:?}")),
            ));
        }
    }
    if let Some(i) = find("DATASET", 0) {
        if let Some(&(line, _, t)) = toks.get(i + 1) {
            if !t.eq_ignore_ascii_case("POLYDATA") && !t.eq_ignore_ascii_case("UNSTRUCTURED_GRID") {
                return Err(err(
                    name,
                    line,
                    2,
                    ReadErrorKind::Format(format!("unsupported dataset {t:?}")),
                ));
            }
        }
    }
    let pi = find("POINTS", 0).ok_or_else(|| end("no POINTS section"))?;
    let &(pline, _, ncell) = toks.get(pi + 1).ok_or_else(|| end("POINTS count"))?;
    let n: usize = ncell
        .parse()
        .map_err(|_| err(name, pline, 2, ReadErrorKind::NotANumber(ncell.into())))?;
    if n == 0 {
        return Err(err(name, pline, 2, ReadErrorKind::Empty));
    }
    let mut k = pi + 3;
    // A count the rest of the file cannot hold is refused before anything
    // is allocated for it.
    let after = toks.len().saturating_sub(k);
    if n.checked_mul(3).is_none_or(|v| v > after) {
        return Err(err(
            name,
            pline,
            2,
            ReadErrorKind::Format(format!(
                "POINTS count {n} needs 3 values a point, but only {after} values follow"
            )),
        ));
    }
    let mut coords = Vec::with_capacity(3 * n);
    // The line and cell of each coordinate.
    let mut coord_at = Vec::with_capacity(3 * n);
    for _ in 0..3 * n {
        let &(line, col, t) = toks.get(k).ok_or_else(|| end("POINTS values"))?;
        if t.parse::<f64>().is_err()
            && t.chars().next().is_some_and(|c| c.is_ascii_alphabetic())
            && !t.eq_ignore_ascii_case("nan")
            && !t.eq_ignore_ascii_case("inf")
        {
            return Err(err(
                name,
                line,
                col,
                ReadErrorKind::MissingColumn {
                    found: coords.len() % 3,
                },
            ));
        }
        coords.push(number(name, line, col, t)?);
        coord_at.push((line, col));
        k += 1;
    }
    // The radius array: SCALARS <name containing "radius"> type [ncomp], LOOKUP_TABLE name.
    let mut ri = None;
    let mut s = k;
    while let Some(i) = find("SCALARS", s) {
        if toks.get(i + 1).is_some_and(|t| {
            t.2.to_ascii_lowercase().contains("radius") || t.2.eq_ignore_ascii_case("r")
        }) {
            ri = Some(i);
            break;
        }
        s = i + 1;
    }
    let ri = ri.ok_or_else(|| end("no SCALARS radius array in POINT_DATA"))?;
    let mut k = ri + 3;
    if toks.get(k).is_some_and(|t| t.2.parse::<usize>().is_ok()) {
        k += 1; // component count
    }
    if toks
        .get(k)
        .is_some_and(|t| t.2.eq_ignore_ascii_case("LOOKUP_TABLE"))
    {
        k += 2;
    }
    let mut radii = Vec::with_capacity(n);
    let mut where_ = Vec::with_capacity(n);
    for _ in 0..n {
        let &(line, col, t) = toks.get(k).ok_or_else(|| end("radius values"))?;
        let r = number(name, line, col, t)?;
        if r <= 0.0 {
            return Err(err(name, line, col, ReadErrorKind::NonPositiveRadius(r)));
        }
        radii.push(r);
        where_.push((line, col));
        k += 1;
    }
    let (scale, factor, scale_detected) = resolve_scale(&radii, opts)
        .map_err(|m| err(name, where_[0].0, where_[0].1, ReadErrorKind::Ambiguous(m)))?;
    let spheres = coords
        .chunks(3)
        .zip(&radii)
        .map(|(c, &r)| [c[0], c[1], c[2], r]);
    let (positions, radii) = to_metres(spheres, scale, factor).map_err(|(k, c, kind)| {
        let (line, col) = if c < 3 {
            coord_at[3 * k + c]
        } else {
            where_[k]
        };
        err(name, line, col, kind)
    })?;
    let point_line = |k: usize| coord_at[3 * k].0;
    check_spread(&positions, &radii).map_err(|(k, kind)| err(name, point_line(k), 0, kind))?;
    check_coincident(&positions, point_line)
        .map_err(|(k, kind)| err(name, point_line(k), 0, kind))?;
    Ok(ReadAggregate {
        positions,
        radii,
        detected: Detected {
            format: Format::Vtk,
            columns: Columns::Xyzr,
            header: false,
            columns_detected: false,
            scale,
            scale_detected,
            factor,
        },
    })
}
