//! `soot restructure --seeds LIST`: one run per seed, in parallel, and the
//! statistics of their end states.
//!
//! Member S is the run `soot restructure <the same flags> --seed S` would
//! make, written to `DIR/seed-S`. Members run on `--jobs` threads, one scene
//! per thread, so each member's files are the same bytes whatever the thread
//! count. `DIR/ensemble.toml` records every member's configuration (for
//! `--resume DIR`); `DIR/ensemble.csv` has one row per member,
//! `DIR/ensemble_timeseries.csv` the mean and 95 % interval over the members
//! at each sample time (the paper's Figure 8 bands), and `DIR/ensemble.json`
//! the mean, standard deviation and 95 % interval of each initial and
//! terminal quantity over the complete members; with `--plot`,
//! `DIR/ensemble_plot.png` draws the time series with their bands.

use super::checkpoint;
use super::config::Config;
use super::outputs::{self, Morph};
use super::run::{self, RunOptions};
use crate::output::{write_atomic, CliError};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

/// The manifest that makes a directory an ensemble.
pub const MANIFEST: &str = "ensemble.toml";

/// Most members one ensemble may have (its manifest holds about 1.2 kB per member).
const MAX_MEMBERS: usize = 100_000;

/// The quantities of `summary.json`'s `initial` and `final` objects, in CSV order.
const QUANTITIES: [&str; 4] = [
    "coordination_number",
    "convexity_3d",
    "convexity_2d",
    "radius_of_gyration",
];

/// `ensemble.toml`: each member's seed and resolved configuration.
#[derive(Debug, Serialize, Deserialize)]
struct Manifest {
    member: Vec<MemberEntry>,
}

#[derive(Debug, Serialize, Deserialize)]
struct MemberEntry {
    seed: u64,
    /// The member's full configuration as TOML (`config.toml` of its folder).
    config: String,
}

/// Parse a seed list: comma-separated seeds and inclusive ranges, as in
/// `1-8` or `1,3,10-12`; in the order given, no seed twice.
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
fn member_dir(out: &Path, seed: u64) -> PathBuf {
    out.join(format!("seed-{seed}"))
}

/// What to do for one member.
enum Task {
    Start(Box<Config>),
    /// From the checkpoint in the member's folder, decoded by the worker
    /// that resumes it (checkpoints are not all held at once).
    Resume,
    Done,
}

/// Start a new ensemble of `members` (seed, resolved configuration) in `out`.
pub fn start(
    members: Vec<(u64, Config)>,
    out: &Path,
    jobs: usize,
    opts: &RunOptions,
) -> Result<(), CliError> {
    std::fs::create_dir_all(out)
        .map_err(|e| CliError::usage(format!("cannot create {}: {e}", out.display())))?;
    for (seed, _) in &members {
        let d = member_dir(out, *seed);
        if d.exists() {
            return Err(CliError::usage(format!(
                "{} already exists: choose another --out",
                d.display()
            )));
        }
    }
    // The members differ only in their seeds: one note for all.
    if let Some((_, cfg)) = members.first() {
        run::slow_every_note(cfg, opts);
    }
    let manifest = Manifest {
        member: members
            .iter()
            .map(|(seed, cfg)| MemberEntry {
                seed: *seed,
                config: cfg.to_toml(),
            })
            .collect(),
    };
    let text = toml::to_string(&manifest).map_err(|e| CliError::runtime(e.to_string()))?;
    write_atomic(&out.join(MANIFEST), text.as_bytes())?;
    let total = members.iter().map(|(_, c)| c.total_steps()).sum();
    let plot = members.iter().any(|(_, c)| c.output.plot);
    let tasks = members
        .into_iter()
        .map(|(seed, cfg)| (seed, Task::Start(Box::new(cfg))))
        .collect();
    execute(tasks, out, jobs, opts, total, 0, plot)
}

/// Continue the ensemble in `out`: members that are complete stay as they
/// are, members with a checkpoint resume from it, the others start again.
pub fn resume(out: &Path, jobs: usize, opts: &RunOptions) -> Result<(), CliError> {
    let path = out.join(MANIFEST);
    let text = std::fs::read_to_string(&path)
        .map_err(|e| CliError::usage(format!("cannot read {}: {e}", path.display())))?;
    let manifest: Manifest = toml::from_str(&text).map_err(|e| {
        CliError::usage(format!(
            "{}: invalid ensemble manifest: {e}",
            path.display()
        ))
    })?;
    let (mut tasks, mut total, mut done) = (Vec::new(), 0, 0);
    let mut plot = false;
    for m in manifest.member {
        let dir = member_dir(out, m.seed);
        let cfg: Config = toml::from_str(&m.config).map_err(|e| {
            CliError::usage(format!(
                "{}: configuration of seed {}: {e}",
                path.display(),
                m.seed
            ))
        })?;
        let cfg = cfg.resolve().map_err(|e| {
            CliError::usage(format!(
                "{}: configuration of seed {}: {e}",
                path.display(),
                m.seed
            ))
        })?;
        if tasks.is_empty() {
            run::slow_every_note(&cfg, opts);
        }
        total += cfg.total_steps();
        plot |= cfg.output.plot;
        let summary = member_summary(&dir);
        let task = if summary.as_ref().is_some_and(|s| s.stop.complete) {
            done += cfg.total_steps();
            Task::Done
        } else if dir.join(checkpoint::FILE).is_file() {
            // The bar starts from the steps the last summary reported.
            done += summary.map_or(0, |s| s.steps);
            Task::Resume
        } else {
            if let Some(s) = summary.filter(|s| s.steps > 0) {
                eprintln!(
                    "note: {}: no {} although it ran {} steps; starting it again from step 0",
                    dir.display(),
                    checkpoint::FILE,
                    s.steps
                );
            }
            Task::Start(Box::new(cfg))
        };
        tasks.push((m.seed, task));
    }
    if tasks.iter().all(|(_, t)| matches!(t, Task::Done)) {
        return Err(CliError::usage(format!(
            "{}: the ensemble is already complete ({} members)",
            out.display(),
            tasks.len()
        )));
    }
    execute(tasks, out, jobs, opts, total, done, plot)
}

/// Run the tasks on `jobs` threads under one progress bar, then write the
/// ensemble's files; an error names every member that failed.
#[allow(clippy::too_many_arguments)]
fn execute(
    tasks: Vec<(u64, Task)>,
    out: &Path,
    jobs: usize,
    opts: &RunOptions,
    total_steps: u64,
    done_steps: u64,
    plot: bool,
) -> Result<(), CliError> {
    let n = tasks.len();
    let todo = tasks
        .iter()
        .filter(|(_, t)| !matches!(t, Task::Done))
        .count();
    let jobs = jobs.clamp(1, todo.max(1));
    eprintln!(
        "restructure: ensemble of {n} members in {} ({todo} to run on {jobs} thread{})",
        out.display(),
        if jobs == 1 { "" } else { "s" }
    );
    let bar = run::step_bar(opts.progress, total_steps, done_steps, true);
    let finished = AtomicUsize::new(n - todo);
    bar.set_message(format!("{}/{n} members", n - todo));
    let member_opts = RunOptions {
        force: opts.force,
        max_steps: opts.max_steps,
        progress: false,
        log: false,
        shared_bar: Some(bar.clone()),
    };
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(jobs)
        .build()
        .map_err(|e| CliError::runtime(format!("cannot start {jobs} threads: {e}")))?;
    let wall0 = Instant::now();
    let results: Vec<(u64, Option<Result<(), CliError>>)> = pool.install(|| {
        tasks
            .into_par_iter()
            .map(|(seed, task)| {
                let dir = member_dir(out, seed);
                if crate::interrupt::requested() && !matches!(task, Task::Done) {
                    // Not started: a later --resume starts or resumes it as before.
                    return (seed, None);
                }
                let r = match task {
                    Task::Start(cfg) => run::start(*cfg, &dir, &member_opts),
                    Task::Resume => checkpoint::load(&dir)
                        .map_err(CliError::usage)
                        .and_then(|ck| run::resume(ck, &dir, &member_opts)),
                    Task::Done => return (seed, Some(Ok(()))),
                };
                let k = finished.fetch_add(1, Ordering::Relaxed) + 1;
                bar.set_message(format!("{k}/{n} members"));
                (seed, Some(r))
            })
            .collect()
    });
    bar.finish_and_clear();
    let wall = wall0.elapsed().as_secs_f64();
    report(out, &results, jobs, wall, plot)
}

/// What an ensemble (or a resume) needs from a run's `summary.json` (the
/// other keys are ignored).
#[derive(Deserialize)]
pub(super) struct MemberSummary {
    pub(super) steps: u64,
    simulated_time: f64,
    pub(super) stop: StopSummary,
    wall_seconds: f64,
    initial: Morph,
    #[serde(rename = "final")]
    fin: Morph,
}

/// `summary.json`'s `stop` object.
#[derive(Deserialize)]
pub(super) struct StopSummary {
    pub(super) complete: bool,
    pub(super) reason: String,
}

/// The `summary.json` of the run in `dir`, if it holds one that parses.
pub(super) fn member_summary(dir: &Path) -> Option<MemberSummary> {
    let text = std::fs::read_to_string(dir.join("summary.json")).ok()?;
    serde_json::from_str(&text).ok()
}

/// The [`QUANTITIES`] of `m`, in that order.
fn quantities(m: &Morph) -> [f64; 4] {
    [
        m.coordination_number,
        m.convexity_3d,
        m.convexity_2d,
        m.radius_of_gyration,
    ]
}

/// `ensemble_timeseries.csv`: at each sample time of the members (the
/// [`QUANTITIES`] are the columns of their `timeseries.csv` after `t`), the number
/// of complete members with a value there, and the mean and the half-width of
/// the Student-t 95 % interval of each quantity (members stopped early by
/// `--until-steady` count up to their last row). A member whose file cannot
/// be read is left out.
fn series_csv(out: &Path, seeds: &[u64]) -> (String, Vec<f64>, Vec<Vec<analysis::Summary>>) {
    let mut t: Vec<f64> = Vec::new();
    let mut runs: [Vec<Vec<f64>>; 4] = Default::default();
    for seed in seeds {
        let Ok(text) = std::fs::read_to_string(member_dir(out, *seed).join("timeseries.csv"))
        else {
            continue;
        };
        let rows: Option<Vec<Vec<f64>>> = text
            .lines()
            .skip(1)
            .map(|l| {
                l.split(',')
                    .take(1 + QUANTITIES.len())
                    .map(|c| c.parse().ok())
                    .collect()
            })
            .collect();
        let Some(rows) = rows.filter(|r| r.iter().all(|v| v.len() == 1 + QUANTITIES.len())) else {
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
    for q in QUANTITIES {
        let _ = write!(s, ",{q}_mean,{q}_ci95");
    }
    s.push('\n');
    for (i, ti) in t.iter().enumerate() {
        let _ = write!(s, "{ti:e},{}", stats[0][i].n);
        // As in timeseries.csv: Rg (the last) in exponent form.
        for (k, st) in stats.iter().enumerate() {
            if k + 1 < stats.len() {
                let _ = write!(s, ",{},{}", st[i].mean, st[i].ci95_half_width);
            } else {
                let _ = write!(s, ",{:e},{:e}", st[i].mean, st[i].ci95_half_width);
            }
        }
        s.push('\n');
    }
    (s, t, stats)
}

/// Write `ensemble.csv`, `ensemble_timeseries.csv` and `ensemble.json`,
/// print the statistics, and turn member failures into one error.
fn report(
    out: &Path,
    results: &[(u64, Option<Result<(), CliError>>)],
    jobs: usize,
    wall: f64,
    plot: bool,
) -> Result<(), CliError> {
    let mut csv = String::from("seed,status,steps,simulated_time");
    for prefix in ["initial_", ""] {
        for q in QUANTITIES {
            let _ = write!(csv, ",{prefix}{q}");
        }
    }
    csv.push('\n');
    let (mut initial, mut fin): (Vec<Vec<f64>>, Vec<Vec<f64>>) =
        (vec![Vec::new(); 4], vec![Vec::new(); 4]);
    let (mut complete, mut paused, mut not_started) = (0usize, Vec::new(), Vec::new());
    let mut complete_seeds = Vec::new();
    let mut failures = Vec::new();
    let mut member_wall = Vec::new();
    for (seed, r) in results {
        let summary = member_summary(&member_dir(out, *seed));
        let status = match (r.as_ref(), &summary) {
            (Some(Err(e)), _) => {
                failures.push((*seed, e.to_string(), e.exit_code()));
                "failed"
            }
            (Some(Ok(())), Some(s)) if s.stop.complete => {
                complete += 1;
                complete_seeds.push(*seed);
                let (a, b) = (quantities(&s.initial), quantities(&s.fin));
                for k in 0..4 {
                    initial[k].push(a[k]);
                    fin[k].push(b[k]);
                }
                if s.stop.reason == "steady" {
                    "steady"
                } else {
                    "complete"
                }
            }
            (_, Some(_)) => {
                paused.push(*seed);
                "paused"
            }
            (None, None) => {
                not_started.push(*seed);
                "not started"
            }
            (Some(Ok(())), None) => {
                failures.push((*seed, "no summary.json was written".into(), 1));
                "failed"
            }
        };
        let _ = write!(csv, "{seed},{status}");
        match &summary {
            Some(s) if status != "failed" => {
                member_wall
                    .push(serde_json::json!({ "seed": seed, "wall_seconds": s.wall_seconds }));
                let _ = write!(csv, ",{},{:e}", s.steps, s.simulated_time);
                // As in timeseries.csv: shortest round-trip floats, Rg in exponent form.
                for v in [quantities(&s.initial), quantities(&s.fin)] {
                    let _ = write!(csv, ",{},{},{},{:e}", v[0], v[1], v[2], v[3]);
                }
            }
            _ => csv.push_str(&",".repeat(2 + 2 * QUANTITIES.len())),
        }
        csv.push('\n');
    }
    write_atomic(&out.join("ensemble.csv"), csv.as_bytes())?;
    let (series, t, stats) = series_csv(out, &complete_seeds);
    write_atomic(&out.join("ensemble_timeseries.csv"), series.as_bytes())?;
    let mut written = "ensemble.csv, ensemble_timeseries.csv, ensemble.json".to_string();
    if plot && !t.is_empty() {
        let png = outputs::plot_ensemble_png(&t, &stats, true).map_err(|e| {
            CliError::runtime(format!(
                "cannot draw {}: {e}",
                out.join("ensemble_plot.png").display()
            ))
        })?;
        write_atomic(&out.join("ensemble_plot.png"), &png)?;
        written += ", ensemble_plot.png";
    }
    let (initial, fin): (Vec<_>, Vec<_>) = (
        initial.iter().map(|v| analysis::summarize(v)).collect(),
        fin.iter().map(|v| analysis::summarize(v)).collect(),
    );
    let by_name = |summaries: &[analysis::Summary]| {
        let mut m = serde_json::Map::new();
        for (q, s) in QUANTITIES.iter().zip(summaries) {
            m.insert((*q).into(), serde_json::json!(s));
        }
        serde_json::Value::Object(m)
    };
    let json = serde_json::json!({
        "members": results.len(),
        "complete": complete,
        "paused": paused,
        "not_started": not_started,
        "failed": failures.iter().map(|(s, m, _)| serde_json::json!({ "seed": s, "message": m })).collect::<Vec<_>>(),
        "statistics_over": "complete members; ci95 is the Student-t 95 % interval of the mean",
        "initial": by_name(&initial),
        "final": by_name(&fin),
        "jobs": jobs,
        "wall_seconds_this_invocation": wall,
        "member_wall_seconds": member_wall,
    });
    let text =
        serde_json::to_string_pretty(&json).map_err(|e| CliError::runtime(e.to_string()))? + "\n";
    write_atomic(&out.join("ensemble.json"), text.as_bytes())?;
    let show = |k: usize| {
        let s = &fin[k];
        if s.n >= 2 {
            format!("{:.3} ± {:.3}", s.mean, s.ci95_half_width)
        } else {
            format!("{:.3}", s.mean)
        }
    };
    println!(
        "restructure: ensemble of {} in {}: {complete} complete, {} paused, {} failed ({wall:.1} s)",
        results.len(),
        out.display(),
        paused.len(),
        failures.len()
    );
    if complete > 0 {
        println!(
            "  terminal coordination number {}, 3D convexity {}, 2D convexity {} (mean ± 95 % over {complete})",
            show(0),
            show(1),
            show(2)
        );
    }
    if !not_started.is_empty() {
        println!("  {} members not started", not_started.len());
    }
    if !paused.is_empty() || !not_started.is_empty() {
        println!(
            "  continue the paused members with --resume {}",
            out.display()
        );
    }
    println!("wrote {written} in {}", out.display());
    // A signal that came after the last member finished changes nothing.
    let interrupted =
        crate::interrupt::requested() && !(paused.is_empty() && not_started.is_empty());
    if failures.is_empty() && !interrupted {
        return Ok(());
    }
    let mut code = failures.iter().map(|f| f.2).max().unwrap_or(0);
    let mut msg = String::new();
    if interrupted {
        code = code.max(crate::interrupt::EXIT_CODE);
        let _ = write!(
            msg,
            "interrupted: {} members paused, {} not started; continue with soot restructure --resume {}",
            paused.len(),
            not_started.len(),
            out.display()
        );
    }
    if !failures.is_empty() {
        if !msg.is_empty() {
            msg.push('\n');
        }
        let _ = write!(
            msg,
            "{} of {} members failed:",
            failures.len(),
            results.len()
        );
    }
    for (seed, m, _) in &failures {
        let _ = write!(msg, "\n  seed {seed}: {}", m.lines().next().unwrap_or(""));
    }
    Err(CliError::with_code(msg, code))
}

#[cfg(test)]
mod tests {
    use super::{parse_seeds, QUANTITIES};

    #[test]
    fn quantities_are_the_timeseries_columns_after_t() {
        let expected = format!("t,{},", QUANTITIES.join(","));
        assert!(
            super::outputs::TIMESERIES_HEADER.starts_with(&expected),
            "{}",
            super::outputs::TIMESERIES_HEADER
        );
    }

    #[test]
    fn seed_lists_and_ranges() {
        assert_eq!(parse_seeds("1-4").unwrap(), vec![1, 2, 3, 4]);
        assert_eq!(parse_seeds("7").unwrap(), vec![7]);
        assert_eq!(parse_seeds("3, 1,10-12").unwrap(), vec![3, 1, 10, 11, 12]);
        assert_eq!(parse_seeds("1-100000").unwrap().len(), super::MAX_MEMBERS);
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
