//! `soot restructure`: capillary compaction of an aggregate (paper section
//! 3.2), the scene [`scenes::restructure`].
//!
//! Parse (clap [`Args`]) → resolve (a validated [`Config`]: paper defaults,
//! then `--config FILE`, then flags) → run ([`scene::run_one`],
//! [`scene::run_ensemble`] or [`scene::resume`]). Only this module knows
//! the flags.
//!
//! Exit codes: 0 success, 2 bad input (flags, configuration, aggregate file,
//! a time step above the critical one without `--force`), 1 a run stopped by
//! its guard or an I/O failure while running, 130 paused by a signal; for an
//! ensemble, the largest code of its failed members.

use crate::output::CliError;
use crate::scene::{self, RunArgs};
use scenes::config::FileExtras;
use scenes::ensemble;
use scenes::restructure::{Config, Overrides, Restructure};
use std::path::PathBuf;

/// Flags of `soot restructure`. With none, runs the paper's scene (dt 5e-15 s,
/// 5e-8 s, psi 1e-9 N) on a generated N = 150, Df 1.8, kf 1.4 aggregate
/// (seed 1) with no necks.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// TOML configuration (sections [restructuring], [aggregate], [particle],
    /// [neighbor_list], [friction], [bond], [vdw], [capillary], [analysis],
    /// [guard], [steady], [output]; see --print-config). Unknown keys are
    /// errors; the reference parameters.toml is read as it is (its other
    /// scenes' values are named and not used).
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// Fraction of touching pairs joined by necks, in [0, 1].
    #[arg(long, value_name = "F")]
    pub necking: Option<f64>,
    /// Time step, s.
    #[arg(long, value_name = "S")]
    pub dt: Option<f64>,
    /// Simulated duration, s.
    #[arg(long, value_name = "S")]
    pub duration: Option<f64>,
    /// Capillary force magnitude psi, N.
    #[arg(long, value_name = "N")]
    pub psi: Option<f64>,
    /// Seed of the generated aggregate and of the neck choice.
    #[arg(long)]
    pub seed: Option<u64>,
    /// Displace every particle at the start by up to this fraction of its
    /// radius, seeded by --seed (e.g. 1e-6): distinct trajectories of one aggregate.
    #[arg(long, value_name = "F", conflicts_with = "resume")]
    pub jitter: Option<f64>,
    /// Evaluate van der Waals and capillary forces every K steps only
    /// (multiple time stepping); 1, the default, evaluates them at every step.
    /// At 70 % necks, K = 10 makes a step 30 % cheaper and ends 50-ns runs as
    /// compact as velocity Verlet (docs/VALIDATION.md, "Multiple time stepping
    /// over whole runs"). Samples fall on multiples of K, and a pause waits for
    /// the next one.
    #[arg(long, value_name = "K", conflicts_with = "resume")]
    pub slow_every: Option<u32>,
    /// Primary particles of the generated aggregate.
    #[arg(long, conflicts_with = "aggregate")]
    pub n: Option<usize>,
    /// Fractal dimension of the generated aggregate.
    #[arg(long, conflicts_with = "aggregate")]
    pub df: Option<f64>,
    /// Fractal prefactor of the generated aggregate.
    #[arg(long, conflicts_with = "aggregate")]
    pub kf: Option<f64>,
    /// Aggregate file instead of a generated one (CSV x,y,z,r, whitespace
    /// columns x y z r or r x y z in metres, nanometres or radius units, legacy VTK).
    #[arg(long, value_name = "FILE")]
    pub aggregate: Option<PathBuf>,
    /// Continue the run whose checkpoint is in DIR (writes its outputs there).
    #[arg(long, value_name = "DIR", conflicts_with_all = [
        "config", "necking", "dt", "duration", "psi", "seed", "n", "df", "kf", "aggregate",
        "until_steady",
    ])]
    pub resume: Option<PathBuf>,
    /// Stop early once coordination number and 3D convexity are steady ([steady] section).
    #[arg(long)]
    pub until_steady: bool,
    /// Run a study: the ensembles of several necking fractions as one job,
    /// with its figure. `figure8`: 50 aggregates (--seeds to change) at 0, 70
    /// and 100 % necks, each fraction with the settings chosen for it from
    /// measured accuracy (docs/VALIDATION.md), summarised in study.csv,
    /// study.json and figure8.png (the paper's Figure 8 a-d, with its values).
    /// A [study] section of --config sets the fractions, seeds and settings
    /// (examples/figure8_fractions.toml: five fractions).
    #[arg(long, value_name = "NAME", conflicts_with_all = ["necking", "seed", "resume"])]
    pub study: Option<String>,
    /// With --study: the paper's dt (5e-15 s) and duration (5e-8 s) for every
    /// member, without an early stop.
    #[arg(long, requires = "study")]
    pub paper_settings: bool,
    /// Flags every scene has.
    #[command(flatten)]
    pub run: RunArgs,
}

impl Args {
    fn overrides(&self) -> Overrides {
        Overrides {
            necking: self.necking,
            dt: self.dt,
            duration: self.duration,
            psi: self.psi,
            seed: self.seed,
            jitter: self.jitter,
            slow_every: self.slow_every,
            n: self.n,
            df: self.df,
            kf: self.kf,
            aggregate: self.aggregate.clone(),
            samples: self.run.samples,
            vtk_every: self.run.vtk_every,
            checkpoint_every: self.run.checkpoint_every,
            plot: self.run.plot,
            until_steady: self.until_steady,
        }
    }
}

/// The configuration file, if any, over the defaults, with what it says
/// beyond one run. A list of necking fractions (a study, as in the reference
/// parameter file) needs `--necking` to choose one.
fn read_config(args: &Args) -> Result<(Config, FileExtras), CliError> {
    let Some(path) = &args.config else {
        return Ok((Config::default(), FileExtras::default()));
    };
    let text = std::fs::read_to_string(path)
        .map_err(|e| CliError::usage(format!("cannot read {}: {e}", path.display())))?;
    let (cfg, extras) = scenes::restructure::parse_toml(&text, path).map_err(CliError::usage)?;
    if let (Some(list), None) = (&extras.necking_choices, args.necking) {
        let list: Vec<String> = list.iter().map(|v| v.to_string()).collect();
        return Err(CliError::usage(format!(
            "{}: restructuring.necking lists the fractions of a study ({}): choose one with --necking",
            path.display(),
            list.join(", ")
        )));
    }
    Ok((cfg, extras))
}

/// Say what the configuration file holds beyond this run: other scenes'
/// parameters, and the study's ensemble size (the reference parameter file
/// has both).
fn note_file_extras(args: &Args, x: &FileExtras) {
    let Some(path) = &args.config else {
        return;
    };
    if !x.other_scenes.is_empty() {
        eprintln!(
            "restructure: {}: not used by this scene (other scenes' parameters): {}",
            path.display(),
            x.other_scenes.join(", ")
        );
    }
    if let (Some(k), None) = (x.ensemble, &args.run.seeds) {
        eprintln!(
            "restructure: {}: restructuring.ensemble = {k} aggregates; this is one run (an ensemble: --seeds 1-{k})",
            path.display()
        );
    }
}

/// `base` (the defaults overlaid by the configuration file), then the flags,
/// with `seed` in place of `--seed`; validated.
fn resolve_with_seed(args: &Args, base: &Config, seed: Option<u64>) -> Result<Config, CliError> {
    let mut cfg = base.clone();
    cfg.apply(&Overrides {
        seed,
        ..args.overrides()
    });
    cfg.resolve()
        .map_err(|e| CliError::usage(format!("invalid configuration: {e}")))
}

/// `soot restructure --study NAME`: the study named, or the [study] of
/// --config over it, its fractions and seeds from the reference file's
/// study-level values where it has no [study]; the flags for everything else.
fn study(
    args: &Args,
    name: &str,
    common: &scene::Common,
    opts: &scenes::RunOptions,
) -> Result<(), CliError> {
    let (base, extras) = match &args.config {
        Some(path) => {
            let text = std::fs::read_to_string(path)
                .map_err(|e| CliError::usage(format!("cannot read {}: {e}", path.display())))?;
            scenes::restructure::parse_toml(&text, path).map_err(CliError::usage)?
        }
        None => (Config::default(), FileExtras::default()),
    };
    let study =
        scenes::study::assemble(name, extras, args.run.seeds.as_deref(), args.paper_settings)?;
    let base = resolve_with_seed(args, &base, None)?;
    if args.run.print_config {
        print!("{}", toml_study(&study));
        print!("{}", base.to_toml());
        return Ok(());
    }
    // Refuse a bad study before a folder is made for it.
    study.check()?;
    let part = match common.member_of {
        Some(spec) => ensemble::Part::parse(spec).map_err(CliError::usage)?,
        None => ensemble::Part::WHOLE,
    };
    let out = match common.out {
        Some(d) => d.to_path_buf(),
        None => scenes::files::new_numbered_dir(
            std::path::Path::new("runs"),
            &format!("study-{}", study.name),
        )?,
    };
    let report = scenes::study::run(study, base, &out, part, common.jobs()?, opts)?;
    print_study(&report)
}

/// The `[study]` section of `study`, as TOML.
fn toml_study(study: &scenes::study::StudyCfg) -> String {
    #[derive(serde::Serialize)]
    struct Wrap<'a> {
        study: &'a scenes::study::StudyCfg,
    }
    toml::to_string(&Wrap { study }).unwrap_or_default()
}

/// Print a study's outcome: each fraction's terminal values; failures and
/// a pause as an ensemble's are.
pub fn print_study(r: &scenes::study::StudyReport) -> Result<(), CliError> {
    let show = |e: &scenes::ensemble::EnsembleReport, q: &str| {
        e.statistic("final", q).map_or("-".to_string(), |s| {
            if s.n >= 2 {
                format!("{:.3} ± {:.3}", s.mean, s.ci95_half_width)
            } else {
                format!("{:.3}", s.mean)
            }
        })
    };
    println!(
        "restructure: study in {} ({:.1} s)",
        r.dir.display(),
        r.wall
    );
    let mut failed = 0;
    let mut paused = false;
    for (f, e) in &r.fractions {
        println!(
            "  {} % necks: {} of {} complete; terminal coordination number {}, 3D convexity {}, 2D convexity {}",
            f * 100.0,
            e.complete,
            e.members,
            show(e, "coordination_number"),
            show(e, "convexity_3d"),
            show(e, "convexity_2d"),
        );
        if !e.pending.is_empty() {
            println!(
                "    {} pending (running elsewhere, or not started)",
                e.pending.len()
            );
        }
        failed += e.failures.len();
        paused |= e.interrupted;
    }
    println!("wrote {} in {}", r.written.join(", "), r.dir.display());
    if r.part.is_some() {
        println!(
            "  this process's share; `soot ensemble {}` gathers the study from every share",
            r.dir.display()
        );
    }
    if paused {
        let how = scene::continue_how(r.part.is_some(), "restructure", &r.dir);
        return Err(CliError::with_code(
            format!("interrupted: continue with {how}"),
            crate::interrupt::EXIT_CODE,
        ));
    }
    if failed > 0 {
        return Err(CliError::runtime(format!(
            "{failed} members failed (study.csv, and each fraction's ensemble.json, say which)"
        )));
    }
    Ok(())
}

/// Run `soot restructure`.
pub fn run(args: Args) -> Result<(), CliError> {
    let common = args.run.common();
    let opts = common.options("restructure")?;
    if let Some(dir) = &args.resume {
        if scenes::study::is_study(dir) {
            let report = scenes::study::resume(dir, common.jobs()?, &opts)?;
            return print_study(&report);
        }
        return scene::resume::<Restructure>(dir, args.run.print_config, &common, &opts);
    }
    if let Some(name) = &args.study {
        return study(&args, name, &common, &opts);
    }
    let (base, extras) = read_config(&args)?;
    note_file_extras(&args, &extras);
    if let Some(spec) = &args.run.seeds {
        let seeds = ensemble::parse_seeds(spec).map_err(CliError::usage)?;
        let members = scene::members(&seeds, |s| resolve_with_seed(&args, &base, Some(s)))?;
        if args.run.print_config {
            print!("{}", members[0].1.to_toml());
            return Ok(());
        }
        scene::run_ensemble::<Restructure>(members, &seeds, &common, &opts)?;
        return Ok(());
    }
    let cfg = resolve_with_seed(&args, &base, args.seed)?;
    if args.run.print_config {
        print!("{}", cfg.to_toml());
        return Ok(());
    }
    scene::run_one::<Restructure>(cfg, &common, &opts)?;
    Ok(())
}
