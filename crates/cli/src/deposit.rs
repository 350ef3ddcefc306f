//! `soot deposit`: an aggregate dropped onto a substrate (paper section
//! 3.1.1), the scene [`scenes::deposit`].
//!
//! Parse (clap [`Args`]) → resolve (a validated [`Config`]: paper defaults,
//! then `--config FILE`, then flags) → run. Exit codes as for `soot
//! restructure`; a completed run whose aggregate bounced off or never
//! reached the substrate exits with 1 (its files are written).

use crate::output::CliError;
use crate::scene::{self, RunArgs};
use scenes::deposit::{Config, Deposit, IntegratorCfg, Orientation, Overrides};
use std::path::PathBuf;

/// Flags of `soot deposit`. With none, drops a generated N = 150, Df 1.8,
/// kf 1.4 aggregate (seed 1), all its touching pairs necked, at 1 m/s from
/// 2 nm above the substrate, for the paper's 5e-7 s at dt 5e-14 s.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// TOML configuration (sections [deposition], [aggregate], [particle],
    /// [neighbor_list], [friction], [bond], [vdw], [substrate],
    /// [substrate.friction], [analysis], [guard], [anchored], [output]; see
    /// --print-config). The reference parameters.toml is read as it is.
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// Time step, s.
    #[arg(long, value_name = "S")]
    pub dt: Option<f64>,
    /// Simulated duration, s.
    #[arg(long, value_name = "S")]
    pub duration: Option<f64>,
    /// Speed of every particle toward the substrate at the start, m/s.
    #[arg(long, value_name = "M/S")]
    pub velocity: Option<f64>,
    /// Gap between the lowest particle and the substrate at the start, m.
    #[arg(long, value_name = "M")]
    pub gap: Option<f64>,
    /// Turn the aggregate first: asis, or random (seeded by --seed).
    #[arg(long, value_enum, value_name = "HOW")]
    pub orientation: Option<OrientationArg>,
    /// Time integrator.
    #[arg(long, value_enum)]
    pub integrator: Option<IntegratorArg>,
    /// Seed of the generated aggregate, its orientation and the neck choice.
    #[arg(long)]
    pub seed: Option<u64>,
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
    /// columns, legacy VTK).
    #[arg(long, value_name = "FILE")]
    pub aggregate: Option<PathBuf>,
    /// Continue the run (or ensemble) in DIR.
    #[arg(long, value_name = "DIR", conflicts_with_all = [
        "config", "dt", "duration", "velocity", "gap", "orientation", "integrator", "seed", "n",
        "df", "kf", "aggregate", "until_steady",
    ])]
    pub resume: Option<PathBuf>,
    /// Stop once anchored: the particles touching the substrate unchanged and
    /// the kinetic energy below anchored.kinetic_fraction of its start over
    /// anchored.window (default 1e-4 over 2e-8 s).
    #[arg(long)]
    pub until_steady: bool,
    /// Flags every scene has.
    #[command(flatten)]
    pub run: RunArgs,
}

/// `--orientation`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum OrientationArg {
    /// As generated or read.
    Asis,
    /// A uniformly random rotation, seeded by --seed.
    Random,
}

/// `--integrator`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum IntegratorArg {
    /// Semi-implicit Euler (first order; stable with the paper's bond dashpots at dt 5e-14 s).
    SemiImplicitEuler,
    /// Velocity Verlet (second order; needs dt below about 3e-14 s with the paper's bond dashpots).
    VelocityVerlet,
}

impl IntegratorArg {
    /// The configuration's value.
    pub fn cfg(self) -> IntegratorCfg {
        match self {
            Self::SemiImplicitEuler => IntegratorCfg::SemiImplicitEuler,
            Self::VelocityVerlet => IntegratorCfg::VelocityVerlet,
        }
    }
}

impl Args {
    fn overrides(&self, seed: Option<u64>) -> Overrides {
        Overrides {
            dt: self.dt,
            duration: self.duration,
            seed,
            approach_velocity: self.velocity,
            gap: self.gap,
            orientation: self.orientation.map(|o| match o {
                OrientationArg::Asis => Orientation::Asis,
                OrientationArg::Random => Orientation::Random,
            }),
            integrator: self.integrator.map(IntegratorArg::cfg),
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

/// `base` with the flags, `seed` in place of `--seed`, validated.
fn resolve(args: &Args, base: &Config, seed: Option<u64>) -> Result<Config, CliError> {
    let mut cfg = base.clone();
    cfg.apply(&args.overrides(seed));
    cfg.resolve()
        .map_err(|e| CliError::usage(format!("invalid configuration: {e}")))
}

/// Say how a run landed; a completed run that did not land is exit code 1.
fn landing(summary: &serde_json::Value) -> Result<(), CliError> {
    let status = summary
        .pointer("/deposition/status")
        .and_then(|v| v.as_str())
        .unwrap_or("?");
    let touching = summary
        .pointer("/deposition/substrate_contacts")
        .and_then(|v| v.as_u64())
        .unwrap_or(0);
    let complete = summary
        .pointer("/stop/complete")
        .and_then(|v| v.as_bool())
        .unwrap_or(false);
    match status {
        "anchored" | "landed" => {
            println!("  {status}: {touching} particles touch the substrate");
            Ok(())
        }
        _ if !complete => Ok(()),
        "rebounding" => Err(CliError::runtime(
            "the aggregate touched the substrate and is off it again, still coming down: not landed within the duration (summary.json, deposition); raise --duration",
        )),
        "bounced" => Err(CliError::runtime(
            "the aggregate bounced off the substrate: it touched it, then left it (summary.json, deposition)",
        )),
        _ => Err(CliError::runtime(
            "the aggregate never reached the substrate within the duration (summary.json, deposition): raise --duration or lower --gap",
        )),
    }
}

/// Run `soot deposit`.
pub fn run(args: Args) -> Result<(), CliError> {
    let common = args.run.common();
    let opts = common.options("deposit")?;
    if let Some(dir) = &args.resume {
        return scene::resume::<Deposit>(dir, args.run.print_config, &common, &opts);
    }
    let base = scene::read_config(
        args.config.as_deref(),
        "deposit",
        scenes::deposit::parse_toml,
    )?;
    if let Some(spec) = &args.run.seeds {
        let seeds = scenes::ensemble::parse_seeds(spec).map_err(CliError::usage)?;
        let members = scene::members(&seeds, |s| resolve(&args, &base, Some(s)))?;
        if args.run.print_config {
            print!("{}", scenes::runner::SceneConfig::to_toml(&members[0].1));
            return Ok(());
        }
        scene::run_ensemble::<Deposit>(members, &seeds, &common, &opts)?;
        return Ok(());
    }
    let cfg = resolve(&args, &base, args.seed)?;
    if args.run.print_config {
        print!("{}", scenes::runner::SceneConfig::to_toml(&cfg));
        return Ok(());
    }
    let report = scene::run_one::<Deposit>(cfg, &common, &opts)?;
    landing(&report.summary)
}
