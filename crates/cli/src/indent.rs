//! `soot indent`: an AFM tip driven into a deposited aggregate and pulled
//! away (paper section 3.1.2), the scene [`scenes::indent`].
//!
//! Parse (clap [`Args`]) → resolve (a validated [`Config`]: paper defaults,
//! then `--config FILE`, then flags) → run. Exit codes as for `soot
//! restructure`.

use crate::deposit::IntegratorArg;
use crate::output::CliError;
use crate::scene::{self, RunArgs};
use scenes::indent::{Config, Indent, Overrides};
use std::path::PathBuf;

/// Flags of `soot indent`. With none, deposits the default aggregate first
/// (as `soot deposit` does with its defaults, kept in RUN/deposit), necks 98
/// % of its touching pairs, and indents it at a particle chosen by seed 1
/// among those free from above, for the paper's 5e-7 s at dt 5e-14 s.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// TOML configuration (sections [indentation], [deposition], [anchored],
    /// [aggregate], [particle], [neighbor_list], [friction], [bond], [vdw],
    /// [substrate], [tip], [analysis], [guard], [output]; see
    /// --print-config). The reference parameters.toml is read as it is.
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// A deposition's directory (soot deposit --out DIR): its final.csv is the
    /// aggregate; for an ensemble of depositions, member seed-S's.
    #[arg(long, value_name = "DIR", conflicts_with = "aggregate")]
    pub deposited: Option<PathBuf>,
    /// A deposited aggregate file (CSV x,y,z,r, whitespace columns, legacy VTK).
    #[arg(long, value_name = "FILE")]
    pub aggregate: Option<PathBuf>,
    /// Time step, s.
    #[arg(long, value_name = "S")]
    pub dt: Option<f64>,
    /// Simulated duration, s.
    #[arg(long, value_name = "S")]
    pub duration: Option<f64>,
    /// Fraction of the touching pairs left bonded, in [0, 1].
    #[arg(long, value_name = "F")]
    pub necking: Option<f64>,
    /// Seed of the indentation point and the necks removed (and of the aggregate deposited first).
    #[arg(long)]
    pub seed: Option<u64>,
    /// The indented particle's index, instead of a seeded choice.
    #[arg(long, value_name = "I")]
    pub tip_particle: Option<usize>,
    /// Particle-particle Hamaker constant, J.
    #[arg(long, value_name = "J")]
    pub hamaker_particle: Option<f64>,
    /// Particle-tip Hamaker constant, J.
    #[arg(long, value_name = "J")]
    pub hamaker_tip: Option<f64>,
    /// Time integrator.
    #[arg(long, value_enum)]
    pub integrator: Option<IntegratorArg>,
    /// Primary particles of the aggregate generated (and deposited first).
    #[arg(long, conflicts_with_all = ["aggregate", "deposited"])]
    pub n: Option<usize>,
    /// Fractal dimension of the generated aggregate.
    #[arg(long, conflicts_with_all = ["aggregate", "deposited"])]
    pub df: Option<f64>,
    /// Fractal prefactor of the generated aggregate.
    #[arg(long, conflicts_with_all = ["aggregate", "deposited"])]
    pub kf: Option<f64>,
    /// Points of force_curve.csv.
    #[arg(long, value_name = "K")]
    pub force_samples: Option<u64>,
    /// Continue the run (or ensemble) in DIR.
    #[arg(long, value_name = "DIR", conflicts_with_all = [
        "config", "deposited", "aggregate", "dt", "duration", "necking", "seed", "tip_particle",
        "hamaker_particle", "hamaker_tip", "integrator", "n", "df", "kf", "force_samples",
    ])]
    pub resume: Option<PathBuf>,
    /// Flags every scene has.
    #[command(flatten)]
    pub run: RunArgs,
}

impl Args {
    fn overrides(&self, seed: Option<u64>) -> Overrides {
        Overrides {
            dt: self.dt,
            duration: self.duration,
            necking: self.necking,
            seed,
            deposited: self.deposited.clone(),
            tip_particle: self.tip_particle,
            hamaker_particle: self.hamaker_particle,
            hamaker_tip: self.hamaker_tip,
            integrator: self.integrator.map(IntegratorArg::cfg),
            n: self.n,
            df: self.df,
            kf: self.kf,
            aggregate: self.aggregate.clone(),
            force_samples: self.force_samples,
            samples: self.run.samples,
            vtk_every: self.run.vtk_every,
            checkpoint_every: self.run.checkpoint_every,
            plot: self.run.plot,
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

/// The force curve's reading, as lines.
fn curve_lines(summary: &serde_json::Value) {
    let get = |k: &str| summary.pointer(&format!("/indentation/{k}"));
    let f = |k: &str| get(k).and_then(|v| v.as_f64());
    if let Some(p) = f("pull_off_force") {
        println!(
            "  snap-in {:.3} nN; pull-off {:.3} nN at {:.1} nm; {} sawtooth peak{} on retraction; last load at {}; {} particles on the tip, {} fragment{}",
            f("snap_in_force").unwrap_or(f64::NAN) * 1e9,
            p * 1e9,
            f("pull_off_displacement").unwrap_or(f64::NAN) * 1e9,
            get("peaks").and_then(|v| v.as_u64()).unwrap_or(0),
            if get("peaks").and_then(|v| v.as_u64()) == Some(1) { "" } else { "s" },
            f("last_load_displacement").map_or("-".into(), |d| format!("{:.1} nm", d * 1e9)),
            get("attached_particles").and_then(|v| v.as_u64()).unwrap_or(0),
            get("fragments").and_then(|v| v.as_u64()).unwrap_or(0),
            if get("fragments").and_then(|v| v.as_u64()) == Some(1) { "" } else { "s" },
        );
    }
}

/// Run `soot indent`.
pub fn run(args: Args) -> Result<(), CliError> {
    let common = args.run.common();
    let opts = common.options("indent")?;
    if let Some(dir) = &args.resume {
        return scene::resume::<Indent>(dir, args.run.print_config, &common, &opts);
    }
    let base = scene::read_config(args.config.as_deref(), "indent", scenes::indent::parse_toml)?;
    if let Some(spec) = &args.run.seeds {
        let seeds = scenes::ensemble::parse_seeds(spec).map_err(CliError::usage)?;
        let members = scene::members(&seeds, |s| resolve(&args, &base, Some(s)))?;
        if args.run.print_config {
            print!("{}", scenes::runner::SceneConfig::to_toml(&members[0].1));
            return Ok(());
        }
        scene::run_ensemble::<Indent>(members, &seeds, &common, &opts)?;
        return Ok(());
    }
    let cfg = resolve(&args, &base, args.seed)?;
    if args.run.print_config {
        print!("{}", scenes::runner::SceneConfig::to_toml(&cfg));
        return Ok(());
    }
    let report = scene::run_one::<Indent>(cfg, &common, &opts)?;
    curve_lines(&report.summary);
    Ok(())
}
