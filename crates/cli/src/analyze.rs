//! `soot analyze`: morphology of aggregate files (paper section 3.2, Eqs. 24 and 26).
//!
//! Parse (clap) → resolve (validated read and analysis options) → run (the `analysis`
//! library) → report (a table, or JSON).

use crate::output::CliError;
use analysis::io::{read_aggregate, Columns, ReadOptions, Scale};
use analysis::{analyze, AnalysisOptions, Morphology, Summary};
use scenes::analyze::values;
use std::path::{Path, PathBuf};

const JSON_HELP: &str = "\
Input formats: the generator's CSV (header x,y,z,r, metres); whitespace- or comma-separated
four-column files in order `x y z r` or `r x y z`, in metres, nanometres or units of the
primary radius (e.g. the authors' aggregates, `r x y z` with r = 1); legacy VTK polydata with a
`radius` point array. The column order and the unit are detected where unambiguous (a radius
column is positive; a constant end column is the radius; a median radius in [0.25, 4] means
radius units, in [5, 500] nanometres, below 1e-4 metres) and the decision is printed (on stderr
with --json).
A directory stands for its *.csv, *.txt, *.dat, *.xyz and *.vtk files, sorted by name.

JSON (--json), one file: one object with exactly the keys
  n, radius_of_gyration (m), coordination_number, convexity_3d, convexity_2d (mean of the
  three projections), convexity_2d_xy, convexity_2d_xz, convexity_2d_yz, fractal_prefactor
  (at --df), fractal_dimension (pair-correlation slope).
A quantity that is undefined for the file is null (`-` in the table):
  fractal_prefactor when R_g = 0 (a single sphere: N = k_f (R_g / r)^Df holds for no k_f);
  fractal_dimension below 8 spheres, or when R_g < 3 r (too compact for a fractal range).
Several files: {\"files\": [{\"path\": P, \"metrics\": {the object above}}, ...],
  \"ensemble\": {KEY: {\"n\", \"mean\", \"sd\", \"ci95_low\", \"ci95_high\"}, ...}} with the
  Student-t 95 % confidence interval of the mean over the files where the key is defined
  (\"n\" counts them; sd and the interval are null below 2).

Errors (unreadable or malformed file) are one line `FILE:LINE:COLUMN: message`, exit code 2.";

/// Column order flag.
#[derive(Clone, Copy, Debug, clap::ValueEnum)]
pub enum ColumnsArg {
    /// Detect where unambiguous.
    Auto,
    /// `x y z r`.
    Xyzr,
    /// `r x y z`.
    Rxyz,
}

/// Unit flag.
#[derive(Clone, Copy, Debug, clap::ValueEnum)]
pub enum ScaleArg {
    /// Detect from the radii.
    Auto,
    /// Lengths in metres.
    Metres,
    /// Lengths in nanometres.
    #[value(alias = "nm")]
    Nanometres,
    /// Lengths in units of the primary radius (multiplied by --radius).
    Radius,
}

/// Flags of `soot analyze`.
#[derive(clap::Args)]
#[command(after_long_help = JSON_HELP)]
pub struct Args {
    /// Aggregate files, or directories of them.
    #[arg(required = true, value_name = "FILE|DIR")]
    pub inputs: Vec<PathBuf>,
    /// Print JSON instead of a table (see --help for the shape). A quantity
    /// that is undefined for a file is null there, `-` in the table.
    #[arg(long)]
    pub json: bool,
    /// Column order of headerless text files.
    #[arg(long, value_enum, default_value = "auto")]
    pub columns: ColumnsArg,
    /// Length unit of the files.
    #[arg(long, value_enum, default_value = "auto")]
    pub scale: ScaleArg,
    /// Primary-particle radius in metres, for files in radius units.
    #[arg(long, default_value_t = 14e-9)]
    pub radius: f64,
    /// Neighbour gap as a fraction of the primary diameter (Eq. 26).
    #[arg(long, default_value_t = 0.01)]
    pub gap: f64,
    /// Fractal dimension at which the prefactor k_f is evaluated (Eq. 24).
    /// k_f is undefined for a single sphere (R_g = 0: N = k_f (R_g / r)^Df
    /// holds for no k_f); the fitted Df below 8 spheres or when R_g < 3 r.
    #[arg(long, default_value_t = 1.8)]
    pub df: f64,
}

/// Validated configuration.
struct Config {
    files: Vec<PathBuf>,
    json: bool,
    read: ReadOptions,
    analysis: AnalysisOptions,
}

fn resolve(a: Args) -> Result<Config, CliError> {
    if !(a.radius.is_finite() && a.radius > 0.0) {
        return Err(CliError::usage(format!(
            "--radius must be a positive length in metres, got {}",
            a.radius
        )));
    }
    if !(a.gap.is_finite() && a.gap >= 0.0) {
        return Err(CliError::usage(format!(
            "--gap must be a non-negative fraction, got {}",
            a.gap
        )));
    }
    if !(a.df.is_finite() && a.df > 0.0) {
        return Err(CliError::usage(format!(
            "--df must be positive, got {}",
            a.df
        )));
    }
    let mut files = Vec::new();
    for p in &a.inputs {
        if p.is_dir() {
            let entries = std::fs::read_dir(p).map_err(|e| {
                CliError::usage(format!("{}: cannot read directory: {e}", p.display()))
            })?;
            let mut found: Vec<PathBuf> = entries
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|f| f.is_file() && is_aggregate_file(f))
                .collect();
            if found.is_empty() {
                return Err(CliError::usage(format!(
                    "{}: no .csv, .txt, .dat, .xyz or .vtk files",
                    p.display()
                )));
            }
            found.sort();
            files.extend(found);
        } else {
            files.push(p.clone());
        }
    }
    let columns = match a.columns {
        ColumnsArg::Auto => Columns::Auto,
        ColumnsArg::Xyzr => Columns::Xyzr,
        ColumnsArg::Rxyz => Columns::Rxyz,
    };
    let scale = match a.scale {
        ScaleArg::Auto => Scale::Auto,
        ScaleArg::Metres => Scale::Metres,
        ScaleArg::Nanometres => Scale::Nanometres,
        ScaleArg::Radius => Scale::Radius,
    };
    Ok(Config {
        files,
        json: a.json,
        read: ReadOptions {
            columns,
            scale,
            primary_radius: a.radius,
        },
        analysis: AnalysisOptions {
            gap_fraction: a.gap,
            fractal_dimension: a.df,
            primary_radius: None,
        },
    })
}

fn is_aggregate_file(p: &Path) -> bool {
    let hidden = p
        .file_name()
        .and_then(|n| n.to_str())
        .is_some_and(|n| n.starts_with('.'));
    let ext = p
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    !hidden && matches!(ext.as_deref(), Some("csv" | "txt" | "dat" | "xyz" | "vtk"))
}

/// The keys of the JSON object, in table order.
/// Say on stderr which pair of `file` overlaps deepest, if beyond the
/// restructuring guard's default bound (`guard.max_overlap`), which a
/// sintered aggregate stays within; beyond it a sphere is most likely
/// misplaced or duplicated. Sintered and compacted aggregates overlap
/// legitimately, so it is a note, not an error.
fn note_deep_overlap(file: &Path, pos: &[nalgebra::Vector3<f64>], radii: &[f64]) {
    let pairs: Vec<[u32; 2]> = analysis::neighbour_pairs(pos, radii, 0.0)
        .into_iter()
        .map(|(i, j)| [i as u32, j as u32])
        .collect();
    let (frac, i, j, _) = scenes::runner::max_overlap(pos, radii, &pairs);
    let bound = scenes::config::DEFAULT_MAX_OVERLAP;
    if frac > bound {
        eprintln!(
            "note: {}: spheres {i} and {j} overlap by {frac:.3} of the smaller radius (more than {bound}: misplaced or duplicated?)",
            file.display()
        );
    }
}

/// Say on stderr when `file`'s radii lie outside the range `soot
/// restructure` accepts (1e-10 to 1e-3 m): a wrong or misdetected unit,
/// most likely. The geometry does not depend on the unit, so it is a note.
fn note_radius_range(file: &Path, radii: &[f64], detected: &str) {
    let (lo, hi) = scenes::aggregate::RADIUS_RANGE;
    let r_min = radii.iter().copied().fold(f64::INFINITY, f64::min);
    let r_max = radii.iter().copied().fold(0.0f64, f64::max);
    if r_min < lo || r_max > hi {
        eprintln!(
            "note: {}: radii {r_min:e} to {r_max:e} m, outside {lo:e} to {hi:e} m: is the unit right? ({detected}; --scale sets it)",
            file.display()
        );
    }
}

/// Run `soot analyze`.
pub fn run(args: Args) -> Result<(), CliError> {
    let cfg = resolve(args)?;
    let mut results: Vec<(String, String, Morphology)> = Vec::with_capacity(cfg.files.len());
    for f in &cfg.files {
        let a = read_aggregate(f, &cfg.read).map_err(|e| CliError::usage(e.to_string()))?;
        note_deep_overlap(f, &a.positions, &a.radii);
        note_radius_range(f, &a.radii, &a.detected.to_string());
        let m = analyze(&a.positions, &a.radii, &cfg.analysis)
            .map_err(|e| CliError::usage(format!("{}: {e}", f.display())))?;
        results.push((f.display().to_string(), a.detected.to_string(), m));
    }
    let morphs: Vec<(String, Morphology)> =
        results.iter().map(|(p, _, m)| (p.clone(), *m)).collect();
    let ensemble = scenes::analyze::ensemble(&morphs);
    if cfg.json {
        for (path, det, _) in &results {
            eprintln!("note: {path}: {det}");
        }
        let out = scenes::analyze::json(&morphs);
        println!(
            "{}",
            serde_json::to_string_pretty(&out).map_err(|e| CliError::runtime(e.to_string()))?
        );
        return Ok(());
    }
    print!("{}", table(&results, &ensemble, &cfg));
    Ok(())
}

fn table(results: &[(String, String, Morphology)], ensemble: &[Summary], cfg: &Config) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    for (path, det, m) in results {
        let _ = writeln!(s, "{path}: {det}");
        let u = &m.convexity_3d.union_volume;
        if u.triple_overlaps > 0 {
            let _ = writeln!(
                s,
                "  {} triple overlaps: union volume by slicing, error {:.1e} relative",
                u.triple_overlaps,
                u.error / u.value
            );
        }
        if m.convexity_3d.error > 0.0 {
            let _ = writeln!(
                s,
                "  convexity_3d error bound {:.1e} (unequal radii or triple overlaps)",
                m.convexity_3d.error
            );
        }
    }
    let _ = writeln!(
        s,
        "gap {} of a diameter, k_f at Df = {}, Df from the pair-correlation slope (± standard error); -: undefined (--help says when)\n",
        cfg.analysis.gap_fraction, cfg.analysis.fractal_dimension
    );
    let head = [
        "file", "N", "Rg/nm", "c", "conv3D", "conv2D", "xy", "xz", "yz", "kf", "Df",
    ];
    let mut rows: Vec<Vec<String>> = vec![head.iter().map(|h| h.to_string()).collect()];
    for (path, _, m) in results {
        let v = values(m);
        let name = Path::new(path)
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_else(|| path.clone());
        let mut row = vec![
            name,
            m.n.to_string(),
            format!("{:.3}", m.radius_of_gyration * 1e9),
        ];
        row.extend(v[2..9].iter().map(|x| match x {
            Some(x) if x.is_finite() => format!("{x:.4}"),
            _ => "-".into(),
        }));
        row.push(match m.fractal_dimension {
            Some(d) => format!("{:.3} ± {:.3}", d.value, d.std_error),
            None => "-".into(),
        });
        rows.push(row);
    }
    if results.len() > 1 {
        let fmt = |k: usize, x: f64| {
            if !x.is_finite() {
                "-".to_string()
            } else if k == 1 {
                format!("{:.3}", x * 1e9)
            } else if k == 0 {
                format!("{x:.1}")
            } else {
                format!("{x:.4}")
            }
        };
        for (label, pick) in [
            ("mean", (|s: &Summary| s.mean) as fn(&Summary) -> f64),
            ("sd", |s: &Summary| s.sd),
            ("95% CI low", |s: &Summary| s.ci95_low),
            ("95% CI high", |s: &Summary| s.ci95_high),
        ] {
            let mut row = vec![label.to_string()];
            row.extend(ensemble.iter().enumerate().map(|(k, e)| fmt(k, pick(e))));
            rows.push(row);
        }
    }
    let widths: Vec<usize> = (0..head.len())
        .map(|c| rows.iter().map(|r| r[c].chars().count()).max().unwrap_or(0))
        .collect();
    for (i, r) in rows.iter().enumerate() {
        let line: Vec<String> = r
            .iter()
            .enumerate()
            .map(|(c, x)| {
                if c == 0 {
                    format!("{x:<w$}", w = widths[c])
                } else {
                    format!("{x:>w$}", w = widths[c])
                }
            })
            .collect();
        let _ = writeln!(s, "{}", line.join("  ").trim_end());
        if i == 0 || (results.len() > 1 && i == results.len()) {
            let _ = writeln!(
                s,
                "{}",
                "-".repeat(widths.iter().sum::<usize>() + 2 * (widths.len() - 1))
            );
        }
    }
    s
}
