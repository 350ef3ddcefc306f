//! `soot generate`: fractal aggregates by tunable aggregation (paper Eq. 24), written as
//! CSV (`x,y,z,r`, metres, centred on the centre of mass) and/or legacy VTK polydata.
//!
//! Flags are parsed by clap, resolved into a validated [`Plan`] (library parameters,
//! output paths, checked writable), and only then is the generator run.

use crate::output::{write_atomic, CliError};
use analysis::io::{write_csv, write_vtk};
use fractal_gen::{batch_params, generate, Aggregate, GenError, Params};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use rayon::prelude::*;
use std::path::{Path, PathBuf};

/// Output file formats.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Format {
    /// CSV with header `x,y,z,r` (metres).
    Csv,
    /// Legacy VTK polydata with a `radius` point array (ParaView: Glyph filter, sphere,
    /// scale by `radius`).
    Vtk,
    /// Both, as `<path>.csv` and `<path>.vtk`.
    Both,
}

/// Flags of `soot generate`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Number of primary particles N (at least 1).
    #[arg(long, allow_negative_numbers = true)]
    pub n: i64,
    /// Fractal dimension Df of Eq. 24, in (1, 3).
    #[arg(long, default_value_t = 1.8, allow_negative_numbers = true)]
    pub df: f64,
    /// Fractal prefactor kf of Eq. 24, positive.
    #[arg(long, default_value_t = 1.4, allow_negative_numbers = true)]
    pub kf: f64,
    /// Random seed; with --count, aggregate i uses a seed derived from it and i.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Primary-particle radius in metres (the geometric mean with --sigma-g).
    #[arg(
        long,
        alias = "geometric-mean",
        default_value_t = 14e-9,
        allow_negative_numbers = true
    )]
    pub radius: f64,
    /// Geometric standard deviation of lognormal primary radii (1 = monodisperse).
    #[arg(long = "sigma-g", allow_negative_numbers = true)]
    pub sigma_g: Option<f64>,
    /// Output file for one aggregate.
    #[arg(long, conflicts_with = "out_dir")]
    pub out: Option<PathBuf>,
    /// Output directory for --count aggregates, written as agg_0001.csv, ... (created if missing).
    #[arg(long = "out-dir")]
    pub out_dir: Option<PathBuf>,
    /// Number of aggregates, generated in parallel (needs --out-dir when above 1).
    #[arg(long, default_value_t = 1, allow_negative_numbers = true)]
    pub count: i64,
    /// Output format.
    #[arg(long, value_enum, default_value_t = Format::Csv)]
    pub format: Format,
}

/// A validated run: one entry per aggregate.
#[derive(Debug)]
struct Plan {
    jobs: Vec<Job>,
}

#[derive(Debug)]
struct Job {
    params: Params,
    /// Files to write: (path, format of that file).
    files: Vec<(PathBuf, Format)>,
}

/// Library parameter names → the flags that set them.
fn flag_of(param: &str) -> &'static str {
    match param {
        "n" => "--n",
        "df" => "--df",
        "kf" => "--kf",
        "radius" => "--radius",
        "sigma_g" => "--sigma-g",
        _ => "--n",
    }
}

fn gen_error(e: GenError, index: Option<usize>) -> CliError {
    let at = index
        .map(|i| format!(" (aggregate {})", i + 1))
        .unwrap_or_default();
    match e {
        GenError::InvalidParam { param, reason } => {
            CliError::usage(format!("{}: {reason}", flag_of(param)))
        }
        GenError::Infeasible { param, reason } => {
            CliError::usage(format!("{}: infeasible{at}: {reason}", flag_of(param)))
        }
        GenError::NoPlacement { param, reason } => CliError::runtime(format!(
            "{}: no aggregate found{at}: {reason}",
            flag_of(param)
        )),
    }
}

/// Check that files can be created in `dir` (a probe file, removed at once).
fn check_writable(dir: &Path, flag: &str) -> Result<(), CliError> {
    if !dir.is_dir() {
        return Err(CliError::usage(format!(
            "{flag}: {} is not a directory",
            dir.display()
        )));
    }
    let probe = dir.join(format!(".soot-generate-probe.{}", std::process::id()));
    match std::fs::File::create(&probe) {
        Ok(_) => {
            let _ = std::fs::remove_file(&probe);
            Ok(())
        }
        Err(e) => Err(CliError::usage(format!(
            "{flag}: cannot write in {}: {e}",
            dir.display()
        ))),
    }
}

fn files_for(base: &Path, format: Format) -> Vec<(PathBuf, Format)> {
    match format {
        Format::Csv | Format::Vtk => vec![(base.to_path_buf(), format)],
        Format::Both => vec![
            (base.with_extension("csv"), Format::Csv),
            (base.with_extension("vtk"), Format::Vtk),
        ],
    }
}

impl Plan {
    fn resolve(a: &Args) -> Result<Self, CliError> {
        if a.n < 1 {
            return Err(CliError::usage(format!(
                "--n: must be at least 1, got {}",
                a.n
            )));
        }
        if a.count < 1 {
            return Err(CliError::usage(format!(
                "--count: must be at least 1, got {}",
                a.count
            )));
        }
        if a.count > 1_000_000 {
            return Err(CliError::usage(format!(
                "--count: must be at most 1000000, got {}",
                a.count
            )));
        }
        let mut base = Params::new(usize::try_from(a.n).unwrap_or(usize::MAX), a.df, a.kf)
            .with_seed(a.seed)
            .with_radius(a.radius);
        if let Some(s) = a.sigma_g {
            base = base.with_lognormal(s);
        }
        base.validate().map_err(|e| gen_error(e, None))?;
        let count = a.count as usize;
        let jobs = match (&a.out, &a.out_dir) {
            (Some(out), None) => {
                if count > 1 {
                    return Err(CliError::usage(
                        "--count: more than one aggregate needs --out-dir, not --out",
                    ));
                }
                if out.as_os_str().is_empty() || out.file_name().is_none() || out.is_dir() {
                    return Err(CliError::usage(format!(
                        "--out: {} is not a file path",
                        out.display()
                    )));
                }
                let dir = match out.parent() {
                    Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
                    _ => PathBuf::from("."),
                };
                check_writable(&dir, "--out")?;
                vec![Job {
                    params: base,
                    files: files_for(out, a.format),
                }]
            }
            (None, Some(dir)) => {
                if !dir.exists() {
                    std::fs::create_dir_all(dir).map_err(|e| {
                        CliError::usage(format!("--out-dir: cannot create {}: {e}", dir.display()))
                    })?;
                }
                check_writable(dir, "--out-dir")?;
                let ext = if a.format == Format::Vtk {
                    "vtk"
                } else {
                    "csv"
                };
                let width = count.to_string().len().max(4);
                (0..count)
                    .map(|i| {
                        let params = batch_params(&base, i as u64);
                        let path = dir.join(format!("agg_{:0width$}.{ext}", i + 1));
                        Job {
                            params,
                            files: files_for(&path, a.format),
                        }
                    })
                    .collect()
            }
            (None, None) => return Err(CliError::usage("--out: give --out FILE or --out-dir DIR")),
            (Some(_), Some(_)) => {
                return Err(CliError::usage(
                    "--out: give either --out or --out-dir, not both",
                ))
            }
        };
        Ok(Self { jobs })
    }
}

fn render(agg: &Aggregate, p: &Params, format: Format) -> String {
    match format {
        Format::Vtk => {
            let title = format!(
                "soot generate: n={} df={} kf={} radius={:e} seed={} (Eq. 24, metres)",
                p.n, p.df, p.kf, p.radius, p.seed
            );
            write_vtk(&agg.positions, &agg.radii, &[], &title)
        }
        _ => write_csv(&agg.positions, &agg.radii),
    }
}

fn run_job(job: &Job) -> Result<Aggregate, GenError> {
    generate(&job.params)
}

fn write_job(job: &Job, agg: &Aggregate, flag: &str) -> Result<(), CliError> {
    for (path, format) in &job.files {
        let text = render(agg, &job.params, *format);
        write_atomic(path, text.as_bytes()).map_err(|e| CliError::usage(format!("{flag}: {e}")))?;
    }
    Ok(())
}

/// Run `soot generate`.
pub fn run(args: Args) -> Result<(), CliError> {
    let plan = Plan::resolve(&args)?;
    let flag = if args.out_dir.is_some() {
        "--out-dir"
    } else {
        "--out"
    };
    if plan.jobs.len() == 1 && args.out.is_some() {
        let job = &plan.jobs[0];
        let agg = run_job(job).map_err(|e| gen_error(e, None))?;
        write_job(job, &agg, flag)?;
        let names: Vec<String> = job
            .files
            .iter()
            .map(|(p, _)| p.display().to_string())
            .collect();
        println!(
            "wrote {} ({} particle{}, Rg = {:.6e} m, df = {}, kf = {})",
            names.join(", "),
            agg.len(),
            crate::output::plural(agg.len()),
            agg.radius_of_gyration(),
            job.params.df,
            job.params.kf
        );
        return Ok(());
    }
    let bar =
        ProgressBar::with_draw_target(Some(plan.jobs.len() as u64), ProgressDrawTarget::stderr());
    if let Ok(style) = ProgressStyle::with_template(
        "{bar:40} {pos}/{len} aggregates [{elapsed_precise}, eta {eta}]",
    ) {
        bar.set_style(style);
    }
    // Each aggregate is generated and written independently (its file atomically); the
    // seeds depend only on --seed and the index, so the files do not depend on threads.
    let results: Vec<Result<(), CliError>> = plan
        .jobs
        .par_iter()
        .enumerate()
        .map(|(i, job)| {
            let out = run_job(job)
                .map_err(|e| gen_error(e, Some(i)))
                .and_then(|agg| write_job(job, &agg, flag));
            bar.inc(1);
            out
        })
        .collect();
    bar.finish_and_clear();
    let failed = results.iter().filter(|r| r.is_err()).count();
    if let Some(Err(first)) = results.into_iter().find(|r| r.is_err()) {
        let code = first.exit_code();
        let more = if failed > 1 {
            format!(" ({failed} of {} aggregates failed)", plan.jobs.len())
        } else {
            String::new()
        };
        return Err(CliError::with_code(format!("{first}{more}"), code));
    }
    let dir = args.out_dir.as_deref().unwrap_or(Path::new("."));
    println!("wrote {} aggregates to {}", plan.jobs.len(), dir.display());
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Parser)]
    struct Cli {
        #[command(flatten)]
        args: Args,
    }

    fn args(v: &[&str]) -> Args {
        Cli::try_parse_from(std::iter::once("generate").chain(v.iter().copied()))
            .unwrap()
            .args
    }

    fn read_csv(text: &str) -> (Vec<nalgebra::Vector3<f64>>, Vec<f64>) {
        let mut lines = text.lines();
        assert_eq!(lines.next(), Some("x,y,z,r"));
        let mut pos = Vec::new();
        let mut rad = Vec::new();
        for l in lines {
            let v: Vec<f64> = l.split(',').map(|s| s.parse().unwrap()).collect();
            assert_eq!(v.len(), 4);
            pos.push(nalgebra::Vector3::new(v[0], v[1], v[2]));
            rad.push(v[3]);
        }
        (pos, rad)
    }

    #[test]
    fn single_csv_round_trips_and_is_centred() {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("agg.csv");
        let o = out.to_str().unwrap();
        run(args(&[
            "--n", "150", "--df", "1.8", "--kf", "1.4", "--seed", "1", "--out", o,
        ]))
        .unwrap();
        let text = std::fs::read_to_string(&out).unwrap();
        let (pos, rad) = read_csv(&text);
        let agg = generate(&Params::new(150, 1.8, 1.4).with_seed(1)).unwrap();
        assert_eq!(pos, agg.positions);
        assert_eq!(rad, agg.radii);
        assert!(rad.iter().all(|&r| r == 14e-9));
        let back = Aggregate {
            positions: pos,
            radii: rad,
        };
        assert!(back.centre_of_mass().norm() < 1e-20);
        let law = fractal_gen::law_radius_of_gyration(150, 1.8, 1.4, 14e-9);
        assert!((back.radius_of_gyration() / law - 1.0).abs() < 1e-9);
    }

    #[test]
    fn both_formats_and_vtk_radius_array() {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("a.csv");
        run(args(&[
            "--n",
            "20",
            "--out",
            out.to_str().unwrap(),
            "--format",
            "both",
        ]))
        .unwrap();
        assert!(dir.path().join("a.csv").is_file());
        let vtk = std::fs::read_to_string(dir.path().join("a.vtk")).unwrap();
        assert!(vtk.starts_with("# vtk DataFile Version 3.0\n"));
        assert!(vtk.contains("DATASET POLYDATA\nPOINTS 20 double\n"));
        assert!(vtk.contains("SCALARS radius double 1\n"));
    }

    #[test]
    fn batch_is_deterministic_across_thread_counts() {
        let read_all = |threads: usize| {
            let dir = tempfile::tempdir().unwrap();
            let d = dir.path().join("batch");
            let a = args(&[
                "--n",
                "60",
                "--count",
                "6",
                "--seed",
                "3",
                "--out-dir",
                d.to_str().unwrap(),
            ]);
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            pool.install(|| run(a)).unwrap();
            let mut names: Vec<_> = std::fs::read_dir(&d)
                .unwrap()
                .map(|e| e.unwrap().file_name())
                .collect();
            names.sort();
            let texts: Vec<String> = names
                .iter()
                .map(|n| std::fs::read_to_string(d.join(n)).unwrap())
                .collect();
            (names, texts)
        };
        let (names, one) = read_all(1);
        assert_eq!(names.len(), 6);
        assert_eq!(names[0], "agg_0001.csv");
        assert_eq!(names[5], "agg_0006.csv");
        assert_ne!(one[0], one[1]);
        assert_eq!(read_all(2).1, one);
    }

    #[test]
    fn bad_input_names_the_flag_and_exits_2_without_files() {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("x.csv");
        let o = out.to_str().unwrap();
        let cases: &[(&[&str], &str)] = &[
            (&["--n", "0", "--out", o], "--n"),
            (&["--n", "-3", "--out", o], "--n"),
            (&["--n", "10", "--df", "3", "--out", o], "--df"),
            (&["--n", "10", "--df", "1", "--out", o], "--df"),
            (&["--n", "10", "--df", "NaN", "--out", o], "--df"),
            (&["--n", "10", "--kf", "0", "--out", o], "--kf"),
            (&["--n", "10", "--kf", "inf", "--out", o], "--kf"),
            (&["--n", "10", "--radius=-1e-9", "--out", o], "--radius"),
            (&["--n", "10", "--radius", "0", "--out", o], "--radius"),
            (&["--n", "10", "--sigma-g", "0.5", "--out", o], "--sigma-g"),
            (
                &["--n", "4", "--df", "1.5", "--kf", "1.0", "--out", o],
                "--kf",
            ),
            (&["--n", "10", "--count", "0", "--out-dir", o], "--count"),
            (&["--n", "10", "--count", "2", "--out", o], "--count"),
            (&["--n", "10", "--out", "/nonexistent-dir/x.csv"], "--out"),
            (&["--n", "10"], "--out"),
        ];
        for (v, flag) in cases {
            let e = run(args(v)).unwrap_err();
            let msg = e.to_string();
            assert_eq!(e.exit_code(), 2, "{v:?}: {msg}");
            assert!(msg.starts_with(flag), "{v:?}: {msg}");
            assert!(!msg.contains('\n'), "{v:?}: {msg}");
        }
        assert_eq!(
            std::fs::read_dir(dir.path()).unwrap().count(),
            0,
            "no file may be left"
        );
    }
}
