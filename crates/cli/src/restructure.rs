//! `soot restructure`: capillary compaction of an aggregate (paper section 3.2).
//!
//! Parse (clap [`Args`]) → resolve (a validated [`config::Config`]: paper
//! defaults, then `--config FILE`, then flags) → run ([`run::start`] or
//! [`run::resume`]). Only this module knows about clap.
//!
//! Outputs in the run directory: `config.toml` (the resolved configuration),
//! `initial.csv` and `final.csv` (`x,y,z,r`, metres), `timeseries.csv`,
//! `summary.json`, with `--vtk-every` `vtk/step_*.vtp` and `restructure.pvd`,
//! with `--plot` `plot.png`, with `--checkpoint-every`/`--max-steps`
//! `checkpoint.bin`; after a guard stop `last_good.csv` and `last_good.vtp`.
//! With `--seeds LIST`, one such run per seed in `DIR/seed-S`, plus
//! `ensemble.toml`, `ensemble.csv` and `ensemble.json` ([`ensemble`]).
//!
//! Exit codes: 0 success, 2 bad input (flags, configuration, aggregate file,
//! a time step above the critical one without `--force`), 1 a run stopped by
//! its guard or an I/O failure while running; for an ensemble, the largest
//! code of its failed members.

mod checkpoint;
mod config;
mod ensemble;
mod outputs;
mod run;

pub(crate) use config::DEFAULT_MAX_OVERLAP;
pub(crate) use run::{max_overlap, RADIUS_RANGE};

use crate::output::CliError;
use config::{Config, Overrides};
use std::path::{Path, PathBuf};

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
    /// compact as velocity Verlet (docs/VALIDATION.md section 15). Samples fall
    /// on multiples of K, and a pause waits for the next one.
    #[arg(long, value_name = "K", conflicts_with = "resume")]
    pub slow_every: Option<u32>,
    /// Run an ensemble, one member per seed (e.g. 1-8 or 1,3,10-12), each in
    /// DIR/seed-S, with ensemble.csv and ensemble.json over them.
    #[arg(long, value_name = "LIST", conflicts_with_all = ["seed", "resume"])]
    pub seeds: Option<String>,
    /// Members run at once in an ensemble (default: the number of cores).
    #[arg(long, value_name = "N")]
    pub jobs: Option<usize>,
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
    /// Output directory (default: a new folder under runs/).
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Time-series intervals over the run (rows = samples + 1).
    #[arg(long, value_name = "K")]
    pub samples: Option<u64>,
    /// Write a VTK snapshot every K steps (plus restructure.pvd for ParaView).
    #[arg(long, value_name = "K")]
    pub vtk_every: Option<u64>,
    /// Draw plot.png of coordination number and convexity against time.
    #[arg(long)]
    pub plot: bool,
    /// Write checkpoint.bin every K steps.
    #[arg(long, value_name = "K")]
    pub checkpoint_every: Option<u64>,
    /// Stop after K steps in this invocation, writing a checkpoint (continue with --resume).
    #[arg(long, value_name = "K")]
    pub max_steps: Option<u64>,
    /// Continue the run whose checkpoint is in DIR (writes its outputs there).
    #[arg(long, value_name = "DIR", conflicts_with_all = [
        "config", "necking", "dt", "duration", "psi", "seed", "n", "df", "kf", "aggregate",
        "out", "samples", "vtk_every", "plot", "checkpoint_every", "until_steady",
    ])]
    pub resume: Option<PathBuf>,
    /// Stop early once coordination number and 3D convexity are steady ([steady] section).
    #[arg(long)]
    pub until_steady: bool,
    /// Run even with a time step above the critical one.
    #[arg(long)]
    pub force: bool,
    /// Print the full resolved configuration as TOML and exit.
    #[arg(long)]
    pub print_config: bool,
    /// Hide the progress bar.
    #[arg(long)]
    pub quiet: bool,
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
            samples: self.samples,
            vtk_every: self.vtk_every,
            checkpoint_every: self.checkpoint_every,
            plot: self.plot,
            until_steady: self.until_steady,
        }
    }
}

/// The configuration file, if any, over the defaults, with what it says
/// beyond one run. A list of necking fractions (a study, as in the reference
/// parameter file) needs `--necking` to choose one.
fn read_config(args: &Args) -> Result<(Config, config::FileExtras), CliError> {
    let Some(path) = &args.config else {
        return Ok((Config::default(), config::FileExtras::default()));
    };
    let text = std::fs::read_to_string(path)
        .map_err(|e| CliError::usage(format!("cannot read {}: {e}", path.display())))?;
    let (cfg, extras) = config::parse_toml(&text, path).map_err(CliError::usage)?;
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
fn note_file_extras(args: &Args, x: &config::FileExtras) {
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
    if let (Some(k), None) = (x.ensemble, &args.seeds) {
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

/// Whether the seeds cannot tell the members apart: the aggregate comes
/// from a file (the seed does not choose it) and the neck choice does not
/// depend on the seed.
fn members_identical(members: &[(u64, Config)]) -> bool {
    let c = &members[0].1;
    if c.aggregate.file.is_none() || c.restructuring.jitter > 0.0 {
        return false;
    }
    let necking = c.restructuring.necking;
    let no_choice = necking == 0.0 || (necking == 1.0 && !c.bond.acyclic);
    no_choice || members.iter().all(|(_, m)| m.neck_seed() == c.neck_seed())
}

/// Files that mark a directory as holding a run.
const RUN_MARKERS: &[&str] = &[
    "summary.json",
    "timeseries.csv",
    "checkpoint.bin",
    "config.toml",
];

/// The output directory: `--out` (refused when it already holds a run or an
/// ensemble), or a new `runs/restructure-...-NNN` that never overwrites anything.
fn out_dir(args: &Args, cfg: &Config, seeds: Option<&[u64]>) -> Result<PathBuf, CliError> {
    if let Some(dir) = &args.out {
        let markers = RUN_MARKERS.iter().chain([&ensemble::MANIFEST]);
        if let Some(m) = markers.into_iter().find(|m| dir.join(m).exists()) {
            return Err(CliError::usage(format!(
                "{} already holds a run ({m} exists): choose another --out, or continue it with --resume {}",
                dir.display(),
                dir.display()
            )));
        }
        return Ok(dir.clone());
    }
    let runs = Path::new("runs");
    std::fs::create_dir_all(runs)
        .map_err(|e| CliError::usage(format!("cannot create runs/: {e}")))?;
    let what = match &cfg.aggregate.file {
        Some(f) => f
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| "file".into()),
        None => match seeds {
            Some(s) => format!(
                "n{}-seeds{}-{}",
                cfg.aggregate.n,
                s.first().copied().unwrap_or(0),
                s.last().copied().unwrap_or(0)
            ),
            None => format!("n{}-seed{}", cfg.aggregate.n, cfg.restructuring.seed),
        },
    };
    let kind = if seeds.is_some() {
        "restructure-ensemble"
    } else {
        "restructure"
    };
    for k in 1..100_000u32 {
        let dir = runs.join(format!(
            "{kind}-{what}-necking{}-{k:03}",
            cfg.restructuring.necking
        ));
        match std::fs::create_dir(&dir) {
            Ok(()) => return Ok(dir),
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => continue,
            Err(e) => {
                return Err(CliError::usage(format!(
                    "cannot create {}: {e}",
                    dir.display()
                )))
            }
        }
    }
    Err(CliError::usage(
        "runs/ holds too many restructure runs of this kind; pass --out DIR",
    ))
}

/// Say that `--jobs` does nothing for a single run.
fn note_jobs(args: &Args) {
    if args.jobs.is_some() {
        eprintln!("note: --jobs sets how many members of an ensemble (--seeds) run at once; a single run uses one thread");
    }
}

/// Run `soot restructure`.
pub fn run(args: Args) -> Result<(), CliError> {
    let opts = run::RunOptions {
        force: args.force,
        max_steps: args.max_steps,
        progress: !args.quiet,
        log: true,
        shared_bar: None,
    };
    let jobs = match args.jobs {
        Some(0) => return Err(CliError::usage("--jobs: must be at least 1")),
        Some(j) => j,
        None => std::thread::available_parallelism().map_or(1, |n| n.get()),
    };
    if let Some(dir) = &args.resume {
        if dir.join(ensemble::MANIFEST).is_file() {
            if args.print_config {
                return Err(CliError::usage(format!(
                    "--print-config: {} is an ensemble; each member's configuration is in its seed-S/config.toml",
                    dir.display()
                )));
            }
            return ensemble::resume(dir, jobs, &opts);
        }
        let ck = checkpoint::load(dir).map_err(CliError::usage)?;
        if args.print_config {
            print!("{}", ck.config_toml);
            return Ok(());
        }
        note_jobs(&args);
        return run::resume(ck, dir, &opts);
    }
    let (base, extras) = read_config(&args)?;
    note_file_extras(&args, &extras);
    if let Some(spec) = &args.seeds {
        let seeds = ensemble::parse_seeds(spec).map_err(CliError::usage)?;
        let members = seeds
            .iter()
            .map(|&s| resolve_with_seed(&args, &base, Some(s)).map(|c| (s, c)))
            .collect::<Result<Vec<_>, _>>()?;
        if args.print_config {
            print!("{}", members[0].1.to_toml());
            return Ok(());
        }
        if members.len() > 1 && members_identical(&members) {
            return Err(CliError::usage(
                "--seeds: every member would be the same run. With --aggregate the seed only chooses \
                 the necks, and here there is no choice to make (necking 0, necking 1 without \
                 bond.acyclic, or a fixed restructuring.neck_seed); add --jitter 1e-6 for distinct \
                 trajectories of this aggregate",
            ));
        }
        let out = out_dir(&args, &members[0].1, Some(&seeds))?;
        return ensemble::start(members, &out, jobs, &opts);
    }
    let cfg = resolve_with_seed(&args, &base, args.seed)?;
    if args.print_config {
        print!("{}", cfg.to_toml());
        return Ok(());
    }
    note_jobs(&args);
    // Validate everything that can be checked without the aggregate before creating a folder.
    let out = out_dir(&args, &cfg, None)?;
    let result = run::start(cfg, &out, &opts);
    if result.is_err() && args.out.is_none() {
        // Do not leave an empty default folder behind after a refused start.
        let _ = std::fs::remove_dir(&out);
    }
    result
}
