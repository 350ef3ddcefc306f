//! What the scene subcommands share: the run options from their flags, the
//! output directory, a single run, an ensemble, a resume, and the messages
//! that report them. Every scene runs on [`scenes::runner`]; this module
//! only turns flags into its calls and its reports into lines and exit codes.

use crate::output::{exit_code, CliError};
use scenes::ensemble::{self, EnsembleReport};
use scenes::runner::{Checkpoint, SceneConfig};
use scenes::{Recipe, RunOptions, RunReport, Stop};
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// Flags every scene subcommand has, after its own.
#[derive(clap::Args, Debug)]
pub struct RunArgs {
    /// Run an ensemble, one member per seed (e.g. 1-8 or 1,3,10-12), each in
    /// DIR/seed-S, with ensemble.csv and ensemble.json over them.
    #[arg(long, value_name = "LIST", conflicts_with_all = ["seed", "resume"])]
    pub seeds: Option<String>,
    /// Members run at once in an ensemble (default: the number of cores).
    #[arg(long, value_name = "N")]
    pub jobs: Option<usize>,
    /// Run only this process's share of the --seeds ensemble: the members
    /// at positions K, K + M, K + 2M, ... of the seed list (K from 0), into
    /// the shared --out DIR, so that a job array of M tasks covers it (one
    /// task per value of K). Members already complete are kept, those with a
    /// checkpoint resume: submit the same command again after a time limit.
    /// `soot ensemble DIR` gathers the statistics at any time. With --seeds
    /// (an ensemble) or a study (`soot restructure --study`).
    #[arg(long, value_name = "K/M", requires = "out")]
    pub member_of: Option<String>,
    /// Output directory (default: a new folder under runs/).
    #[arg(long, value_name = "DIR", conflicts_with = "resume")]
    pub out: Option<PathBuf>,
    /// Time-series intervals over the run (rows = samples + 1).
    #[arg(long, value_name = "K", conflicts_with = "resume")]
    pub samples: Option<u64>,
    /// Write a VTK snapshot every K steps in vtk/, listed in SCENE.pvd for
    /// ParaView (the spheres, and each wall as a part of its own).
    #[arg(long, value_name = "K", conflicts_with = "resume")]
    pub vtk_every: Option<u64>,
    /// Draw plot.png: restructure, coordination number and convexity against
    /// time; deposit, heights, kinetic energy, substrate contacts and
    /// morphology; indent, the force curve (Figure 6a).
    #[arg(long, conflicts_with = "resume")]
    pub plot: bool,
    /// Write checkpoint.bin every K steps.
    #[arg(long, value_name = "K", conflicts_with = "resume")]
    pub checkpoint_every: Option<u64>,
    /// Stop after K steps in this invocation, writing a checkpoint (continue with --resume).
    #[arg(long, value_name = "K")]
    pub max_steps: Option<u64>,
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

impl RunArgs {
    /// The flags as the scene functions take them.
    pub fn common(&self) -> Common<'_> {
        Common {
            force: self.force,
            max_steps: self.max_steps,
            quiet: self.quiet,
            jobs: self.jobs,
            out: self.out.as_deref(),
            member_of: self.member_of.as_deref(),
        }
    }
}

/// Flags every scene subcommand has, as plain values.
pub struct Common<'a> {
    /// `--force`.
    pub force: bool,
    /// `--max-steps`.
    pub max_steps: Option<u64>,
    /// `--quiet`.
    pub quiet: bool,
    /// `--jobs`.
    pub jobs: Option<usize>,
    /// `--out`.
    pub out: Option<&'a Path>,
    /// `--member-of`.
    pub member_of: Option<&'a str>,
}

impl Common<'_> {
    /// The run options, with the pause requested by Ctrl-C or SIGTERM.
    pub fn options(&self, scene: &'static str) -> Result<RunOptions, CliError> {
        let pause = scenes::PauseFlag::new();
        crate::interrupt::install(pause.clone(), scene).map_err(CliError::runtime)?;
        Ok(RunOptions {
            force: self.force,
            max_steps: self.max_steps,
            log: true,
            monitor: Arc::new(crate::progress::Terminal::new(!self.quiet)),
            pause,
            member: false,
        })
    }

    /// Members run at once: `--jobs`, or the number of cores.
    pub fn jobs(&self) -> Result<usize, CliError> {
        match self.jobs {
            Some(0) => Err(CliError::usage("--jobs: must be at least 1")),
            Some(j) => Ok(j),
            None => Ok(std::thread::available_parallelism().map_or(1, |n| n.get())),
        }
    }

    /// Say that `--jobs` does nothing for a single run.
    pub fn note_jobs(&self) {
        if self.jobs.is_some() {
            eprintln!("note: --jobs sets how many members of an ensemble (--seeds) run at once; a single run uses one thread");
        }
    }

    /// The output directory: `--out` (refused when it already holds a run
    /// or an ensemble), or a new `runs/STEM-NNN`; whether it was created here.
    pub fn out_dir(&self, stem: &str) -> Result<(PathBuf, bool), CliError> {
        match self.out {
            Some(dir) => {
                scenes::files::check_new_dir(dir)?;
                Ok((dir.to_path_buf(), false))
            }
            None => Ok((
                scenes::files::new_numbered_dir(Path::new("runs"), stem)?,
                true,
            )),
        }
    }
}

/// Run `cfg` alone and report it.
pub fn run_one<R: Recipe>(
    cfg: R::Config,
    common: &Common,
    opts: &RunOptions,
) -> Result<RunReport, CliError> {
    if common.member_of.is_some() {
        return Err(CliError::usage(
            "--member-of shares an ensemble between processes: it needs --seeds",
        ));
    }
    common.note_jobs();
    // Everything that can be checked without the aggregate is checked before a folder is made.
    let (out, created) = common.out_dir(&R::dir_stem(&cfg, None))?;
    let result = R::launch(cfg, &out, opts);
    if result.is_err() && created {
        // Do not leave an empty default folder behind after a refused start.
        let _ = std::fs::remove_dir(&out);
    }
    let report = result?;
    print_run::<R>(&report)?;
    Ok(report)
}

/// Run one member per seed of `members` and report the ensemble.
pub fn run_ensemble<R: Recipe>(
    members: Vec<(u64, R::Config)>,
    seeds: &[u64],
    common: &Common,
    opts: &RunOptions,
) -> Result<EnsembleReport, CliError> {
    if let Some(why) = R::members_identical(&members) {
        return Err(CliError::usage(why));
    }
    let report = match common.member_of {
        Some(spec) => {
            let part = ensemble::Part::parse(spec).map_err(CliError::usage)?;
            let out = common.out.expect("clap requires --out with --member-of");
            ensemble::start_part::<R>(members, part, out, common.jobs()?, opts)?
        }
        None => {
            let (out, _) = common.out_dir(&R::dir_stem(&members[0].1, Some(seeds)))?;
            ensemble::start::<R>(members, &out, common.jobs()?, opts)?
        }
    };
    print_ensemble::<R>(&report)?;
    Ok(report)
}

/// Continue the run or ensemble in `dir` (`print_config`: print the
/// checkpoint's configuration instead).
pub fn resume<R: Recipe>(
    dir: &Path,
    print_config: bool,
    common: &Common,
    opts: &RunOptions,
) -> Result<(), CliError> {
    if ensemble::is_ensemble(dir) {
        if print_config {
            return Err(CliError::usage(format!(
                "--print-config: {} is an ensemble; each member's configuration is in its seed-S/config.toml",
                dir.display()
            )));
        }
        let report = ensemble::resume::<R>(dir, common.jobs()?, opts)?;
        return print_ensemble::<R>(&report);
    }
    if print_config {
        let ck: Checkpoint<R> = scenes::runner::load_checkpoint::<R>(dir)?;
        print!("{}", ck.config_toml);
        return Ok(());
    }
    common.note_jobs();
    let report = R::relaunch(dir, opts)?;
    print_run::<R>(&report)
}

/// The morphology line of a run: initial -> final.
fn morphology_line(i: &scenes::output::Morph, f: &scenes::output::Morph) -> String {
    format!(
        "  coordination number {:.3} -> {:.3}, 3D convexity {:.3} -> {:.3}, 2D convexity {:.3} -> {:.3}, Rg {:.3e} -> {:.3e} m",
        i.coordination_number,
        f.coordination_number,
        i.convexity_3d,
        f.convexity_3d,
        i.convexity_2d,
        f.convexity_2d,
        i.radius_of_gyration,
        f.radius_of_gyration,
    )
}

/// Print how a run ended; a pause requested by a signal is exit code 130.
fn print_run<R: Recipe>(r: &RunReport) -> Result<(), CliError> {
    println!(
        "{}: stopped at step {} (t = {:e} s): {}\n{}\n  {} steps in {:.1} s ({:.0} steps/s)\nwrote {} in {}",
        R::NAME,
        r.step,
        r.time,
        r.message,
        morphology_line(&r.initial, &r.fin),
        r.steps_now,
        r.wall_now,
        r.steps_per_second(),
        r.written.join(", "),
        r.dir.display()
    );
    if r.stop == Stop::Interrupted {
        return Err(CliError::with_code(
            format!(
                "interrupted at step {}; continue with soot {} --resume {}",
                r.step,
                R::NAME,
                r.dir.display()
            ),
            crate::interrupt::EXIT_CODE,
        ));
    }
    Ok(())
}

/// Seeds as ranges: `1-3,7,9-10`.
fn seed_list(seeds: &[u64]) -> String {
    let mut sorted = seeds.to_vec();
    sorted.sort_unstable();
    let mut parts: Vec<String> = Vec::new();
    let mut k = 0;
    while k < sorted.len() {
        let mut e = k;
        while e + 1 < sorted.len() && sorted[e + 1] == sorted[e] + 1 {
            e += 1;
        }
        parts.push(if e == k {
            sorted[k].to_string()
        } else {
            format!("{}-{}", sorted[k], sorted[e])
        });
        k = e + 1;
    }
    parts.join(",")
}

/// Recompute the ensemble files of `dir` from its complete members and report.
pub fn collect<R: Recipe>(dir: &Path) -> Result<(), CliError> {
    let report = ensemble::collect::<R>(dir)?;
    print_ensemble::<R>(&report)
}

/// How paused members continue: a job array's task by the same command, an
/// ensemble or study run whole by `soot SCENE --resume DIR`.
pub fn continue_how(shared: bool, scene: &str, dir: &Path) -> String {
    if shared {
        "submit the same command (the same --member-of) again".to_string()
    } else {
        format!("soot {scene} --resume {}", dir.display())
    }
}

/// Print an ensemble's outcome and statistics; failed members give the
/// largest of their exit codes, a pause 130.
pub fn print_ensemble<R: Recipe>(r: &EnsembleReport) -> Result<(), CliError> {
    println!(
        "{}: ensemble of {} in {}: {} complete, {} paused, {} failed ({:.1} s)",
        R::NAME,
        r.members,
        r.dir.display(),
        r.complete,
        r.paused.len(),
        r.failures.len(),
        r.wall
    );
    let show = |name: &str| {
        r.statistic("final", name).map_or("-".to_string(), |s| {
            if s.n >= 2 {
                format!("{:.3} ± {:.3}", s.mean, s.ci95_half_width)
            } else {
                format!("{:.3}", s.mean)
            }
        })
    };
    if r.complete > 0 {
        println!(
            "  terminal coordination number {}, 3D convexity {}, 2D convexity {} (mean ± 95 % over {})",
            show("coordination_number"),
            show("convexity_3d"),
            show("convexity_2d"),
            r.complete
        );
    }
    let members = |n: usize| format!("{n} member{}", crate::output::plural(n));
    if !r.not_started.is_empty() {
        println!("  {} not started", members(r.not_started.len()));
    }
    if !r.pending.is_empty() {
        println!(
            "  {} pending (no summary yet: running elsewhere, or not started): seeds {}",
            members(r.pending.len()),
            seed_list(&r.pending)
        );
    }
    if !r.failures.is_empty() {
        println!(
            "  failed: seeds {}",
            seed_list(&r.failures.iter().map(|f| f.0).collect::<Vec<_>>())
        );
    }
    let how = continue_how(r.part.is_some(), R::NAME, &r.dir);
    if !r.paused.is_empty() || !r.not_started.is_empty() {
        println!("  continue the paused members: {how}");
    }
    println!("wrote {} in {}", r.written.join(", "), r.dir.display());
    if r.failures.is_empty() && !r.interrupted {
        return Ok(());
    }
    let mut code = r
        .failures
        .iter()
        .map(|(_, e)| exit_code(e))
        .max()
        .unwrap_or(0);
    let mut msg = String::new();
    if r.interrupted {
        code = code.max(crate::interrupt::EXIT_CODE);
        msg += &format!(
            "interrupted: {} paused, {} not started; continue: {how}",
            members(r.paused.len()),
            r.not_started.len(),
        );
    }
    if !r.failures.is_empty() {
        if !msg.is_empty() {
            msg.push('\n');
        }
        msg += &format!("{} of {} members failed:", r.failures.len(), r.members);
    }
    for (seed, e) in &r.failures {
        msg += &format!(
            "\n  seed {seed}: {}",
            e.message().lines().next().unwrap_or("")
        );
    }
    Err(CliError::with_code(msg, code))
}

/// Configurations of `seeds`, each resolved from `cfg_for(seed)`.
pub fn members<C: SceneConfig>(
    seeds: &[u64],
    cfg_for: impl Fn(u64) -> Result<C, CliError>,
) -> Result<Vec<(u64, C)>, CliError> {
    seeds.iter().map(|&s| cfg_for(s).map(|c| (s, c))).collect()
}

/// The configuration file `path`, if any, parsed by `parse` over the
/// defaults; says which of its items belong to other scenes.
pub fn read_config<C: Default>(
    path: Option<&Path>,
    scene: &str,
    parse: scenes::config::Parse<C>,
) -> Result<C, CliError> {
    let Some(path) = path else {
        return Ok(C::default());
    };
    let text = std::fs::read_to_string(path)
        .map_err(|e| CliError::usage(format!("cannot read {}: {e}", path.display())))?;
    let (cfg, extras) = parse(&text, path).map_err(CliError::usage)?;
    if !extras.other_scenes.is_empty() {
        eprintln!(
            "{scene}: {}: not used by this scene (other scenes' parameters): {}",
            path.display(),
            extras.other_scenes.join(", ")
        );
    }
    Ok(cfg)
}
