//! Ensembles: one run of a scene per seed, in parallel, and the statistics
//! of their end states.
//!
//! Member S is the run its configuration (the same settings with seed S)
//! makes alone, written to `DIR/seed-S`. Members run on `jobs` threads, one
//! scene per thread, so each member's files are the same bytes whatever the
//! thread count. `DIR/ensemble.toml` records every member's configuration
//! (for a resume); `DIR/ensemble.csv` has one row per member,
//! `DIR/ensemble_timeseries.csv` the mean and 95 % interval over the members
//! at each sample time (the paper's Figure 8 bands), and `DIR/ensemble.json`
//! the mean, standard deviation and 95 % interval of each quantity over the
//! complete members; with `output.plot`, `DIR/ensemble_plot.png` draws the
//! time series with their bands.

use crate::files::write_atomic;
use crate::output::plot::{panels_png, PLOT_H, PLOT_W};
use crate::output::Morph;
use crate::runner::{self, Recipe, RunOptions, SceneConfig};
use crate::schedule;
use crate::SceneError;
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

/// The manifest that makes a directory an ensemble.
pub const MANIFEST: &str = "ensemble.toml";

/// Most members one ensemble may have (its manifest holds about 1.2 kB per member).
pub const MAX_MEMBERS: usize = 100_000;

/// `ensemble.toml`: the scene, and each member's seed and resolved configuration.
#[derive(Debug, Serialize, Deserialize)]
struct Manifest {
    /// The scene; absent in restructuring ensembles (the only scene when
    /// the format was made).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    scene: Option<String>,
    member: Vec<MemberEntry>,
}

#[derive(Debug, Serialize, Deserialize)]
struct MemberEntry {
    seed: u64,
    /// The member's full configuration as TOML (`config.toml` of its folder).
    config: String,
}

/// One quantity an ensemble tabulates per member and summarises.
#[derive(Debug, Clone, PartialEq)]
pub struct Quantity {
    /// The group in `ensemble.json` (`initial`, `final`, a scene's own).
    pub group: &'static str,
    /// Its name inside the group.
    pub name: &'static str,
    /// Its column in `ensemble.csv`.
    pub column: String,
    /// Where `summary.json` holds it (a JSON pointer).
    pub pointer: String,
    /// Printed in exponent form (as `timeseries.csv` prints it).
    pub exp: bool,
}

/// The names of [`Morph`]'s quantities, in CSV order, with their exponent form.
pub const MORPH_QUANTITIES: [(&str, bool); 4] = [
    ("coordination_number", false),
    ("convexity_3d", false),
    ("convexity_2d", false),
    ("radius_of_gyration", true),
];

/// The initial and terminal morphology of `summary.json` (`initial_*`,
/// then the terminal values under their own names).
pub fn morphology_quantities() -> Vec<Quantity> {
    let mut q = Vec::new();
    for (group, prefix) in [("initial", "initial_"), ("final", "")] {
        for (name, exp) in MORPH_QUANTITIES {
            q.push(Quantity {
                group,
                name,
                column: format!("{prefix}{name}"),
                pointer: format!("/{group}/{name}"),
                exp,
            });
        }
    }
    q
}

/// Parse a seed list: comma-separated seeds and inclusive ranges, as in
/// `1-8` or `1,3,10-12`; in the order given, no seed twice, at least one.
pub fn parse_seeds(spec: &str) -> Result<Vec<u64>, String> {
    let bad =
        |item: &str, why: &str| format!("--seeds: {item:?} {why} (expected e.g. 1-8 or 1,3,10-12)");
    let mut seeds = Vec::new();
    for item in spec.split(',').map(str::trim) {
        let (a, b) = match item.split_once('-') {
            Some((a, b)) => (a.trim(), b.trim()),
            None => (item, item),
        };
        let parse = |s: &str| {
            s.parse::<u64>()
                .map_err(|_| bad(item, "is not a seed or a range of seeds"))
        };
        let (a, b) = (parse(a)?, parse(b)?);
        if b < a {
            return Err(bad(item, "is a range that ends before it starts"));
        }
        if (b - a) as u128 + seeds.len() as u128 >= MAX_MEMBERS as u128 {
            return Err(format!("--seeds: more than {MAX_MEMBERS} members"));
        }
        seeds.extend(a..=b);
    }
    let mut sorted = seeds.clone();
    sorted.sort_unstable();
    if let Some(w) = sorted.windows(2).find(|w| w[0] == w[1]) {
        return Err(format!("--seeds: seed {} appears more than once", w[0]));
    }
    Ok(seeds)
}

/// A member's folder inside the ensemble folder.
pub fn member_dir(out: &Path, seed: u64) -> PathBuf {
    out.join(format!("seed-{seed}"))
}

/// What to do for one member.
enum Task<C> {
    Start(Box<C>),
    /// From the checkpoint in the member's folder, decoded by the worker
    /// that resumes it (checkpoints are not all held at once).
    Resume,
    Done,
    /// Another process's member (`Part`): only reported.
    Other,
}

/// The members of one ensemble directory to run, and how much of the work
/// is done.
struct Plan<C> {
    out: PathBuf,
    tasks: Vec<(u64, Task<C>)>,
    total: u64,
    done: u64,
    plot: bool,
}

/// What an ensemble did, for the caller to report.
#[derive(Debug, Clone)]
pub struct EnsembleReport {
    /// The ensemble directory.
    pub dir: PathBuf,
    /// Members in the manifest.
    pub members: usize,
    /// Complete members (duration reached or steady).
    pub complete: usize,
    /// Seeds of members paused (with a checkpoint).
    pub paused: Vec<u64>,
    /// Seeds of members not started (a pause came first).
    pub not_started: Vec<u64>,
    /// Seeds of other processes' members with no summary yet (running, or
    /// not started).
    pub pending: Vec<u64>,
    /// Seeds of members that failed, with why.
    pub failures: Vec<(u64, SceneError)>,
    /// The statistics of each quantity over the complete members, by group and name.
    pub statistics: Vec<(&'static str, &'static str, analysis::Summary)>,
    /// Files written in the ensemble directory.
    pub written: Vec<String>,
    /// Threads used.
    pub jobs: usize,
    /// Wall time of this invocation, s.
    pub wall: f64,
    /// Whether a pause stopped members before they completed.
    pub interrupted: bool,
    /// The share of a job array this process ran (`None`: the whole ensemble).
    pub part: Option<Part>,
}

impl EnsembleReport {
    /// The summary of quantity `name` of `group`, if tabulated.
    pub fn statistic(&self, group: &str, name: &str) -> Option<&analysis::Summary> {
        self.statistics
            .iter()
            .find(|(g, n, _)| *g == group && *n == name)
            .map(|s| &s.2)
    }
}

/// Start a new ensemble of `members` (seed, resolved configuration) in
/// `out`, refused when a member's folder exists already.
pub fn start<R: Recipe>(
    members: Vec<(u64, R::Config)>,
    out: &Path,
    jobs: usize,
    opts: &RunOptions,
) -> Result<EnsembleReport, SceneError> {
    if members.is_empty() {
        return Err(SceneError::input(
            "--seeds: an ensemble needs at least one seed",
        ));
    }
    std::fs::create_dir_all(out)
        .map_err(|e| SceneError::io(format!("cannot create {}: {e}", out.display())))?;
    for (seed, _) in &members {
        let d = member_dir(out, *seed);
        if d.exists() {
            return Err(SceneError::input(format!(
                "{} already exists: choose another --out",
                d.display()
            )));
        }
    }
    // The members differ only in their seeds: one note for all.
    if let Some((_, cfg)) = members.first() {
        for n in R::notes(cfg) {
            opts.monitor.note(&n);
        }
    }
    let manifest = manifest_of::<R>(&members);
    let text = toml::to_string(&manifest).map_err(|e| SceneError::runtime(e.to_string()))?;
    write_atomic(&out.join(MANIFEST), text.as_bytes())?;
    let total = members.iter().map(|(_, c)| c.total_steps()).sum();
    let plot = members.iter().any(|(_, c)| c.output().plot);
    let tasks = members
        .into_iter()
        .map(|(seed, cfg)| (seed, Task::Start(Box::new(cfg))))
        .collect();
    let plan = Plan {
        out: out.to_path_buf(),
        tasks,
        total,
        done: 0,
        plot,
    };
    single(execute::<R>(vec![plan], jobs, opts)?)
}

/// The one report of a one-plan execution.
fn single(mut reports: Vec<EnsembleReport>) -> Result<EnsembleReport, SceneError> {
    Ok(reports.pop().expect("one plan, one report"))
}

/// The manifest of `members`.
fn manifest_of<R: Recipe>(members: &[(u64, R::Config)]) -> Manifest {
    Manifest {
        scene: (R::NAME != "restructure").then(|| R::NAME.to_string()),
        member: members
            .iter()
            .map(|(seed, cfg)| MemberEntry {
                seed: *seed,
                config: cfg.to_toml(),
            })
            .collect(),
    }
}

/// Whether `dir` holds an ensemble (its manifest).
pub fn is_ensemble(dir: &Path) -> bool {
    dir.join(MANIFEST).is_file()
}

/// The scene of the ensemble in `dir` (`restructure` when the manifest
/// does not say), or None without a readable manifest.
pub fn scene_of(dir: &Path) -> Option<String> {
    let text = std::fs::read_to_string(dir.join(MANIFEST)).ok()?;
    let m: Manifest = toml::from_str(&text).ok()?;
    Some(m.scene.unwrap_or_else(|| "restructure".into()))
}

/// The members (seed, resolved configuration) of the ensemble in `out`.
fn read_manifest<R: Recipe>(out: &Path) -> Result<Vec<(u64, R::Config)>, SceneError> {
    let path = out.join(MANIFEST);
    let text = std::fs::read_to_string(&path)
        .map_err(|e| SceneError::input(format!("cannot read {}: {e}", path.display())))?;
    let manifest: Manifest = toml::from_str(&text).map_err(|e| {
        SceneError::input(format!(
            "{}: invalid ensemble manifest: {e}",
            path.display()
        ))
    })?;
    let scene = manifest.scene.as_deref().unwrap_or("restructure");
    if scene != R::NAME {
        return Err(SceneError::input(format!(
            "{} is an ensemble of `soot {scene}`, not of `soot {}`",
            out.display(),
            R::NAME
        )));
    }
    manifest
        .member
        .into_iter()
        .map(|m| {
            let bad = |e: &dyn std::fmt::Display| {
                SceneError::input(format!(
                    "{}: configuration of seed {}: {e}",
                    path.display(),
                    m.seed
                ))
            };
            let cfg: R::Config = toml::from_str(&m.config).map_err(|e| bad(&e))?;
            let cfg = cfg.resolve().map_err(|e| bad(&e))?;
            Ok((m.seed, cfg))
        })
        .collect()
}

/// Continue the ensemble in `out`: members that are complete stay as they
/// are, members with a checkpoint resume from it, the others start again.
pub fn resume<R: Recipe>(
    out: &Path,
    jobs: usize,
    opts: &RunOptions,
) -> Result<EnsembleReport, SceneError> {
    let members = read_manifest::<R>(out)?;
    let plan = plan_continue::<R>(members, Part::WHOLE, out, opts, true)?;
    single(execute::<R>(vec![plan], jobs, opts)?)
}

/// Run the members of `part` of `members` in `out` as they stand: complete
/// ones stay, those with a checkpoint resume, the others start (again);
/// the rest are other processes'. `refuse_complete`: an error when there
/// is nothing to run.
fn plan_continue<R: Recipe>(
    members: Vec<(u64, R::Config)>,
    part: Part,
    out: &Path,
    opts: &RunOptions,
    refuse_complete: bool,
) -> Result<Plan<R::Config>, SceneError> {
    let (mut tasks, mut total, mut done) = (Vec::new(), 0, 0);
    let mut plot = false;
    for (position, (seed, cfg)) in members.into_iter().enumerate() {
        let dir = member_dir(out, seed);
        if !part.takes(position) {
            tasks.push((seed, Task::Other));
            continue;
        }
        if tasks.iter().all(|(_, t)| matches!(t, Task::Other)) {
            for n in R::notes(&cfg) {
                opts.monitor.note(&n);
            }
        }
        total += cfg.total_steps();
        plot |= cfg.output().plot;
        let summary = member_summary(&dir);
        let task = if summary.as_ref().is_some_and(|s| s.stop.complete) {
            done += cfg.total_steps();
            Task::Done
        } else if R::resumable(&dir) {
            // Progress starts from the steps the last summary reported.
            done += summary.map_or(0, |s| s.steps);
            Task::Resume
        } else {
            if let Some(s) = summary.filter(|s| s.steps > 0) {
                opts.monitor.note(&format!(
                    "note: {}: no {} although it ran {} steps; starting it again from step 0",
                    dir.display(),
                    runner::checkpoint::FILE,
                    s.steps
                ));
            }
            Task::Start(Box::new(cfg))
        };
        tasks.push((seed, task));
    }
    if refuse_complete
        && tasks
            .iter()
            .all(|(_, t)| matches!(t, Task::Done | Task::Other))
    {
        return Err(SceneError::input(format!(
            "{}: the ensemble is already complete ({} members)",
            out.display(),
            tasks.len()
        )));
    }
    Ok(Plan {
        out: out.to_path_buf(),
        tasks,
        total,
        done,
        plot,
    })
}

/// Which members of an ensemble a process runs: those at positions
/// `index`, `index + count`, `index + 2 count`, ... of the seed list
/// (positions from 0), so that `count` processes (a job array) cover it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Part {
    /// This process's position among the processes, from 0.
    pub index: usize,
    /// The number of processes.
    pub count: usize,
}

impl Part {
    /// Every member.
    pub const WHOLE: Part = Part { index: 0, count: 1 };

    /// `K/M` (from `--member-of`): K from 0, below M.
    pub fn parse(spec: &str) -> Result<Part, String> {
        let bad =
            |why: &str| format!("--member-of {spec:?}: {why} (expected K/M, 0 <= K < M, e.g. 0/4)");
        let (k, m) = spec.split_once('/').ok_or_else(|| bad("no '/'"))?;
        let k: usize = k
            .trim()
            .parse()
            .map_err(|_| bad("K is not a whole number"))?;
        let m: usize = m
            .trim()
            .parse()
            .map_err(|_| bad("M is not a whole number"))?;
        if m == 0 {
            return Err(bad("M must be at least 1"));
        }
        if k >= m {
            return Err(bad("K must be below M (K counts from 0)"));
        }
        Ok(Part { index: k, count: m })
    }

    /// Whether the member at `position` of the seed list is this part's.
    pub fn takes(&self, position: usize) -> bool {
        position % self.count == self.index
    }
}

/// Run this process's `part` of the ensemble of `members` in `out`, joining
/// the processes that run the other parts: the first to come writes the
/// manifest, the others check that theirs is the same (a directory holding
/// an ensemble of another configuration is refused, its members untouched).
/// A member complete already is kept, one with a checkpoint resumes (a task
/// killed at its time limit and submitted again), the others start. No
/// coordination between the processes is needed: each writes only its
/// members' folders, and every file is written whole (atomically), so the
/// ensemble files each process writes at its end, or [`collect`] at any
/// time, see complete members only.
pub fn start_part<R: Recipe>(
    members: Vec<(u64, R::Config)>,
    part: Part,
    out: &Path,
    jobs: usize,
    opts: &RunOptions,
) -> Result<EnsembleReport, SceneError> {
    let mut reports = run_parts::<R>(vec![(out.to_path_buf(), members, part)], jobs, opts)?;
    let mut report = reports.pop().expect("one part, one report");
    report.part = Some(part);
    Ok(report)
}

/// One ensemble's share to run: its directory, its members (seed,
/// configuration) and this process's part of them.
pub type EnsemblePart<C> = (PathBuf, Vec<(u64, C)>, Part);

/// Run the parts of several ensembles on one pool of threads, each joined
/// as [`start_part`] joins one.
pub fn run_parts<R: Recipe>(
    parts: Vec<EnsemblePart<R::Config>>,
    jobs: usize,
    opts: &RunOptions,
) -> Result<Vec<EnsembleReport>, SceneError> {
    let mut plans = Vec::with_capacity(parts.len());
    for (out, members, part) in parts {
        join::<R>(&members, &out)?;
        plans.push(plan_continue::<R>(members, part, &out, opts, false)?);
    }
    execute::<R>(plans, jobs, opts)
}

/// Make `out` the ensemble of `members`, or check that it is: a directory
/// holding a single run, or an ensemble of other seeds or settings, is
/// refused (its members untouched).
fn join<R: Recipe>(members: &[(u64, R::Config)], out: &Path) -> Result<(), SceneError> {
    if members.is_empty() {
        return Err(SceneError::input(
            "--seeds: an ensemble needs at least one seed",
        ));
    }
    std::fs::create_dir_all(out)
        .map_err(|e| SceneError::io(format!("cannot create {}: {e}", out.display())))?;
    if let Some(m) = ["summary.json", "timeseries.csv", "checkpoint.bin"]
        .iter()
        .find(|m| out.join(m).exists())
    {
        return Err(SceneError::input(format!(
            "{} holds a single run ({m} exists), not an ensemble: choose another --out",
            out.display()
        )));
    }
    let path = out.join(MANIFEST);
    if !path.is_file() {
        let text = toml::to_string(&manifest_of::<R>(members))
            .map_err(|e| SceneError::runtime(e.to_string()))?;
        return write_atomic(&path, text.as_bytes());
    }
    let theirs = read_manifest::<R>(out)?;
    let same_seeds =
        theirs.len() == members.len() && theirs.iter().zip(members).all(|(a, b)| a.0 == b.0);
    if !same_seeds {
        return Err(SceneError::input(format!(
            "{}: holds an ensemble of other seeds ({} members; this one has {}): every process of a job array must be given the same --seeds",
            out.display(),
            theirs.len(),
            members.len()
        )));
    }
    if let Some(((seed, _), _)) = theirs.iter().zip(members).find(|(a, b)| a.1 != b.1) {
        return Err(SceneError::input(format!(
            "{}: holds an ensemble of another configuration (seed {seed} differs): every process of a job array must be given the same settings",
            out.display()
        )));
    }
    Ok(())
}

/// The members (seed, resolved configuration) of the ensemble in `out`.
pub fn manifest_members<R: Recipe>(out: &Path) -> Result<Vec<(u64, R::Config)>, SceneError> {
    read_manifest::<R>(out)
}

/// Recompute the ensemble files of `out` from whatever members are
/// complete, running nothing: safe while members still run elsewhere.
pub fn collect<R: Recipe>(out: &Path) -> Result<EnsembleReport, SceneError> {
    let members = read_manifest::<R>(out)?;
    let plot = members.iter().any(|(_, c)| c.output().plot);
    let results = members
        .into_iter()
        .map(|(seed, _)| (seed, Outcome::Elsewhere))
        .collect();
    report::<R>(out, results, 0, 0.0, plot, &RunOptions::default())
}

/// Run the tasks of every plan on `jobs` threads under one progress
/// report, then write each ensemble's files: several ensembles (a study's
/// fractions) share the threads, so none waits for another's last member.
fn execute<R: Recipe>(
    plans: Vec<Plan<R::Config>>,
    jobs: usize,
    opts: &RunOptions,
) -> Result<Vec<EnsembleReport>, SceneError> {
    let runs = |t: &Task<R::Config>| matches!(t, Task::Start(_) | Task::Resume);
    let count = |p: &Plan<R::Config>, f: &dyn Fn(&Task<R::Config>) -> bool| {
        p.tasks.iter().filter(|(_, t)| f(t)).count()
    };
    let own = |t: &Task<R::Config>| !matches!(t, Task::Other);
    let todo: usize = plans.iter().map(|p| count(p, &runs)).sum();
    let mine: usize = plans.iter().map(|p| count(p, &own)).sum();
    let jobs = jobs.clamp(1, todo.max(1));
    for p in &plans {
        let (n, owned) = (p.tasks.len(), count(p, &own));
        let share = if owned < n {
            format!(", {owned} of them this process's")
        } else {
            String::new()
        };
        opts.monitor.note(&format!(
            "{}: ensemble of {n} members in {}{share} ({} to run on {jobs} thread{})",
            R::NAME,
            p.out.display(),
            count(p, &runs),
            if jobs == 1 { "" } else { "s" }
        ));
    }
    let (total, done) = plans
        .iter()
        .fold((0, 0), |(t, d), p| (t + p.total, d + p.done));
    opts.monitor.begin(total, done, Some(mine));
    let finished = AtomicUsize::new(mine - todo);
    opts.monitor.member_finished(mine - todo, mine);
    let member_opts = RunOptions {
        log: false,
        member: true,
        ..opts.clone()
    };
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(jobs)
        .build()
        .map_err(|e| SceneError::runtime(format!("cannot start {jobs} threads: {e}")))?;
    let wall0 = Instant::now();
    let mut heads = Vec::with_capacity(plans.len());
    let mut work = Vec::new();
    for (k, p) in plans.into_iter().enumerate() {
        heads.push((p.out, p.plot));
        work.extend(p.tasks.into_iter().map(move |(seed, task)| (k, seed, task)));
    }
    let run_one = |k: usize, seed: u64, task: Task<R::Config>| -> (usize, u64, Outcome) {
        let dir = member_dir(&heads[k].0, seed);
        if opts.pause.requested() && runs(&task) {
            // Not started: a later resume starts or resumes it as before.
            return (k, seed, Outcome::Skipped);
        }
        let r = match task {
            Task::Start(cfg) => R::launch(*cfg, &dir, &member_opts),
            Task::Resume => R::relaunch(&dir, &member_opts),
            Task::Done => return (k, seed, Outcome::Ran(Ok(()))),
            Task::Other => return (k, seed, Outcome::Elsewhere),
        };
        let n = finished.fetch_add(1, Ordering::Relaxed) + 1;
        opts.monitor.member_finished(n, mine);
        (k, seed, Outcome::Ran(r.map(|_| ())))
    };
    // Longest first, resumed members (whose cost is unknown) before all.
    let cost = |(_, _, t): &(usize, u64, Task<R::Config>)| match t {
        Task::Start(c) => c.total_steps(),
        Task::Resume => u64::MAX,
        Task::Done | Task::Other => 0,
    };
    let results = schedule::longest_first(&pool, jobs, work, cost, |(k, seed, task)| {
        run_one(k, seed, task)
    });
    opts.monitor.end();
    let wall = wall0.elapsed().as_secs_f64();
    let mut by_plan: Vec<Vec<(u64, Outcome)>> = heads.iter().map(|_| Vec::new()).collect();
    for (k, seed, o) in results {
        by_plan[k].push((seed, o));
    }
    heads
        .iter()
        .zip(by_plan)
        .map(|((out, plot), results)| report::<R>(out, results, jobs, wall, *plot, opts))
        .collect()
}

/// What an ensemble (or a resume) needs from a run's `summary.json` (the
/// other keys are ignored).
#[derive(Debug, Deserialize)]
pub struct MemberSummary {
    /// Completed steps.
    pub steps: u64,
    /// Simulated time, s.
    pub simulated_time: f64,
    /// Why it stopped.
    pub stop: StopSummary,
    /// Wall time of all its invocations, s.
    pub wall_seconds: f64,
    /// Morphology at the start.
    pub initial: Morph,
    /// Morphology at the end.
    #[serde(rename = "final")]
    pub fin: Morph,
}

/// `summary.json`'s `stop` object.
#[derive(Debug, Deserialize)]
pub struct StopSummary {
    /// Whether the run is complete.
    pub complete: bool,
    /// Why it stopped (`duration`, `steady`, `max_steps`, `interrupted`, `guard`).
    pub reason: String,
}

/// The `summary.json` of the run in `dir`, if it holds one that parses.
pub fn member_summary(dir: &Path) -> Option<MemberSummary> {
    let text = std::fs::read_to_string(dir.join("summary.json")).ok()?;
    serde_json::from_str(&text).ok()
}

/// `summary.json` of `dir` as JSON, if it parses.
fn summary_value(dir: &Path) -> Option<serde_json::Value> {
    let text = std::fs::read_to_string(dir.join("summary.json")).ok()?;
    serde_json::from_str(&text).ok()
}

/// `ensemble_timeseries.csv`: at each sample time of the members (the
/// columns `series` of their `timeseries.csv`), the number of complete
/// members with a value there, and the mean and the half-width of the
/// Student-t 95 % interval of each quantity (members stopped early by a
/// steady state count up to their last row). A member whose file cannot be
/// read is left out.
fn series_csv(
    out: &Path,
    seeds: &[u64],
    series: &[(&str, bool)],
) -> (String, Vec<f64>, Vec<Vec<analysis::Summary>>) {
    let mut t: Vec<f64> = Vec::new();
    let mut runs: Vec<Vec<Vec<f64>>> = vec![Vec::new(); series.len()];
    for seed in seeds {
        let Ok(text) = std::fs::read_to_string(member_dir(out, *seed).join("timeseries.csv"))
        else {
            continue;
        };
        let mut lines = text.lines();
        let Some(header) = lines.next() else {
            continue;
        };
        let names: Vec<&str> = header.split(',').collect();
        let Some(cols): Option<Vec<usize>> = std::iter::once("t")
            .chain(series.iter().map(|s| s.0))
            .map(|q| names.iter().position(|n| *n == q))
            .collect()
        else {
            continue;
        };
        let rows: Option<Vec<Vec<f64>>> = lines
            .map(|l| {
                let cells: Vec<&str> = l.split(',').collect();
                cols.iter()
                    .map(|&c| cells.get(c).and_then(|v| v.parse().ok()))
                    .collect()
            })
            .collect();
        let Some(rows) = rows else {
            continue;
        };
        if rows.len() > t.len() {
            t = rows.iter().map(|r| r[0]).collect();
        }
        for (k, run) in runs.iter_mut().enumerate() {
            run.push(rows.iter().map(|r| r[k + 1]).collect());
        }
    }
    let stats: Vec<Vec<analysis::Summary>> =
        runs.iter().map(|r| analysis::summarize_series(r)).collect();
    let mut s = String::from("t,members");
    for (q, _) in series {
        let _ = write!(s, ",{q}_mean,{q}_ci95");
    }
    s.push('\n');
    for (i, ti) in t.iter().enumerate() {
        let _ = write!(s, "{ti:e},{}", stats.first().map_or(0, |st| st[i].n));
        for (st, (_, exp)) in stats.iter().zip(series) {
            if *exp {
                let _ = write!(s, ",{:e},{:e}", st[i].mean, st[i].ci95_half_width);
            } else {
                let _ = write!(s, ",{},{}", st[i].mean, st[i].ci95_half_width);
            }
        }
        s.push('\n');
    }
    (s, t, stats)
}

/// The members' mean coordination number, 3D and 2D convexity with their
/// bands, when the scene's series hold them.
fn ensemble_plot(
    t: &[f64],
    series: &[(&str, bool)],
    stats: &[Vec<analysis::Summary>],
) -> Option<Result<Vec<u8>, String>> {
    let find = |q: &str| series.iter().position(|s| s.0 == q);
    let cols = [
        find("coordination_number")?,
        find("convexity_3d")?,
        find("convexity_2d")?,
    ];
    let t_ns: Vec<f64> = t.iter().map(|t| t * 1e9).collect();
    let mean = |k: usize, q: usize| stats[cols[q]][k].mean;
    let band = |k: usize, q: usize| stats[cols[q]][k].ci95_half_width;
    let panels = crate::restructure::morphology_panels(
        &t_ns,
        "coordination number (mean, 95 % band)",
        mean,
        Some(&band),
    );
    Some(panels_png(&panels, (2, 1), (PLOT_W, PLOT_H), true))
}

/// What became of a member in this invocation.
enum Outcome {
    /// It ran here (or was complete already), with this result.
    Ran(Result<(), SceneError>),
    /// A pause came before it started.
    Skipped,
    /// It is another process's (`Part`), or none ran (`collect`): its files tell.
    Elsewhere,
}

/// Write `ensemble.csv`, `ensemble_timeseries.csv` and `ensemble.json` (and
/// the plot), and gather what the caller reports.
fn report<R: Recipe>(
    out: &Path,
    results: Vec<(u64, Outcome)>,
    jobs: usize,
    wall: f64,
    plot: bool,
    opts: &RunOptions,
) -> Result<EnsembleReport, SceneError> {
    let quantities = R::ensemble_quantities();
    let mut csv = String::from("seed,status,steps,simulated_time");
    for q in &quantities {
        let _ = write!(csv, ",{}", q.column);
    }
    csv.push('\n');
    let mut values: Vec<Vec<f64>> = vec![Vec::new(); quantities.len()];
    let (mut complete, mut paused, mut not_started) = (0usize, Vec::new(), Vec::new());
    let mut pending = Vec::new();
    let mut complete_seeds = Vec::new();
    let mut failures = Vec::new();
    let mut member_wall = Vec::new();
    for (seed, r) in &results {
        let dir = member_dir(out, *seed);
        let summary = member_summary(&dir);
        let json = summary_value(&dir);
        let status = match (r, &summary) {
            (Outcome::Ran(Err(e)), _) => {
                failures.push((*seed, e.clone()));
                "failed"
            }
            (_, Some(s)) if s.stop.complete => {
                complete += 1;
                complete_seeds.push(*seed);
                for (q, v) in quantities.iter().zip(values.iter_mut()) {
                    let x = json
                        .as_ref()
                        .and_then(|j| j.pointer(&q.pointer))
                        .and_then(|x| x.as_f64())
                        .unwrap_or(f64::NAN);
                    v.push(x);
                }
                if s.stop.reason == "steady" {
                    "steady"
                } else {
                    "complete"
                }
            }
            (Outcome::Elsewhere, Some(s)) if s.stop.reason == "guard" => {
                let message = json
                    .as_ref()
                    .and_then(|j| j.pointer("/stop/message"))
                    .and_then(|m| m.as_str())
                    .unwrap_or("stopped by the guard");
                failures.push((*seed, SceneError::runtime(message)));
                "failed"
            }
            (_, Some(_)) => {
                paused.push(*seed);
                "paused"
            }
            (Outcome::Skipped, None) => {
                not_started.push(*seed);
                "not started"
            }
            (Outcome::Elsewhere, None) => {
                pending.push(*seed);
                "pending"
            }
            (Outcome::Ran(Ok(())), None) => {
                failures.push((*seed, SceneError::runtime("no summary.json was written")));
                "failed"
            }
        };
        let _ = write!(csv, "{seed},{status}");
        match (&summary, &json) {
            (Some(s), Some(j)) if status != "failed" => {
                member_wall
                    .push(serde_json::json!({ "seed": seed, "wall_seconds": s.wall_seconds }));
                let _ = write!(csv, ",{},{:e}", s.steps, s.simulated_time);
                // As in timeseries.csv: shortest round-trip floats, some in exponent form.
                for q in &quantities {
                    match j.pointer(&q.pointer).and_then(|x| x.as_f64()) {
                        Some(x) if q.exp => {
                            let _ = write!(csv, ",{x:e}");
                        }
                        Some(x) => {
                            let _ = write!(csv, ",{x}");
                        }
                        None => csv.push(','),
                    }
                }
            }
            _ => csv.push_str(&",".repeat(2 + quantities.len())),
        }
        csv.push('\n');
    }
    write_atomic(&out.join("ensemble.csv"), csv.as_bytes())?;
    let series = R::ensemble_series();
    let (series_text, t, stats) = series_csv(out, &complete_seeds, series);
    write_atomic(&out.join("ensemble_timeseries.csv"), series_text.as_bytes())?;
    let mut written: Vec<String> = ["ensemble.csv", "ensemble_timeseries.csv", "ensemble.json"]
        .map(String::from)
        .to_vec();
    if plot && !t.is_empty() {
        if let Some(png) = ensemble_plot(&t, series, &stats) {
            let png = png.map_err(|e| {
                SceneError::runtime(format!(
                    "cannot draw {}: {e}",
                    out.join("ensemble_plot.png").display()
                ))
            })?;
            write_atomic(&out.join("ensemble_plot.png"), &png)?;
            written.push("ensemble_plot.png".into());
        }
    }
    let statistics: Vec<(&'static str, &'static str, analysis::Summary)> = quantities
        .iter()
        .zip(&values)
        .map(|(q, v)| (q.group, q.name, analysis::summarize(v)))
        .collect();
    let mut json = serde_json::json!({
        "members": results.len(),
        "complete": complete,
        "paused": paused,
        "not_started": not_started,
        "pending": pending,
        "failed": failures.iter().map(|(s, e)| serde_json::json!({ "seed": s, "message": e.to_string() })).collect::<Vec<_>>(),
        "statistics_over": "complete members; ci95 is the Student-t 95 % interval of the mean",
        "jobs": jobs,
        "wall_seconds_this_invocation": wall,
        "member_wall_seconds": member_wall,
    });
    if let serde_json::Value::Object(m) = &mut json {
        for (group, name, s) in &statistics {
            let g = m
                .entry(*group)
                .or_insert_with(|| serde_json::Value::Object(Default::default()));
            if let serde_json::Value::Object(g) = g {
                g.insert((*name).into(), serde_json::json!(s));
            }
        }
    }
    let text =
        serde_json::to_string_pretty(&json).map_err(|e| SceneError::runtime(e.to_string()))? + "\n";
    write_atomic(&out.join("ensemble.json"), text.as_bytes())?;
    // A pause that came after the last member finished changes nothing.
    let interrupted = opts.pause.requested() && !(paused.is_empty() && not_started.is_empty());
    Ok(EnsembleReport {
        dir: out.to_path_buf(),
        members: results.len(),
        complete,
        paused,
        not_started,
        pending,
        failures,
        statistics,
        written,
        jobs,
        wall,
        interrupted,
        part: None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::runner::SeriesRow;

    #[test]
    fn morphology_quantities_are_the_timeseries_columns_after_t() {
        let names: Vec<&str> = MORPH_QUANTITIES.iter().map(|q| q.0).collect();
        let expected = format!("t,{},", names.join(","));
        let header = crate::restructure::Row::HEADER;
        assert!(header.starts_with(&expected), "{header}");
        let series: Vec<&str> = crate::restructure::Restructure::ensemble_series()
            .iter()
            .map(|s| s.0)
            .collect();
        assert_eq!(series, names);
    }

    #[test]
    fn seed_lists_and_ranges() {
        assert_eq!(parse_seeds("1-4").unwrap(), vec![1, 2, 3, 4]);
        assert_eq!(parse_seeds("7").unwrap(), vec![7]);
        assert_eq!(parse_seeds("3, 1,10-12").unwrap(), vec![3, 1, 10, 11, 12]);
        assert_eq!(parse_seeds("1-100000").unwrap().len(), MAX_MEMBERS);
        for (bad, says) in [
            ("", "is not a seed"),
            ("1,,2", "is not a seed"),
            ("4-2", "ends before it starts"),
            ("a-3", "is not a seed"),
            ("-1", "is not a seed"),
            ("1-3,2", "seed 2 appears more than once"),
            ("0-18446744073709551615", "more than"),
            ("1-100001", "more than 100000 members"),
            ("1-99999,200000-200001", "more than 100000 members"),
        ] {
            let e = parse_seeds(bad).unwrap_err();
            assert!(e.starts_with("--seeds") && e.contains(says), "{bad:?}: {e}");
        }
    }
}
