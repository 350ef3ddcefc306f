//! A study: the restructuring ensembles of several necking fractions run as
//! one job, with the paper's Figure 8 drawn from them (`soot restructure
//! --study figure8`).
//!
//! Layout of a study directory: `study.toml` (the study and the base
//! configuration, for a resume), one ensemble per fraction in
//! `necking-F/` ([`crate::ensemble`]), and `study.csv` (one row per member),
//! `study.json` (per fraction: mean, standard deviation and 95 % interval of
//! the terminal quantities, and the settings used) and `figure8.png` (the
//! four panels of the paper's Figure 8, with its values where it gives them).
//! All members of all fractions share the threads.
//!
//! Settings: by default each fraction runs with the settings chosen for it
//! from measured accuracy ([`FractionSettings`], docs/VALIDATION.md); with
//! `paper_settings`, the paper's dt (5e-15 s) and duration (5e-8 s)
//! everywhere, without an early stop.

use crate::ensemble::{self, EnsembleReport, Part};
use crate::files::write_atomic;
use crate::output::plot::{panels_png, Curve, Panel, Points, BLUE, GREEN, GREY, ORANGE};
use crate::restructure::{Config, Restructure};
use crate::runner::RunOptions;
use crate::SceneError;
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// The manifest that makes a directory a study.
pub const MANIFEST: &str = "study.toml";

/// How one necking fraction of a study runs, unless the study runs the paper's settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FractionSettings {
    /// The necking fraction these settings are for.
    pub necking: f64,
    /// Time step, s.
    pub dt: f64,
    /// Multiple time stepping's K (1: velocity Verlet).
    pub slow_every: u32,
    /// Stop each member once steady (`[steady]`, with the tolerances below).
    pub until_steady: bool,
    /// `steady.window`, s.
    pub steady_window: f64,
    /// `steady.coordination_tolerance`.
    pub coordination_tolerance: f64,
    /// `steady.convexity_tolerance`.
    pub convexity_tolerance: f64,
}

/// A study's description (`[study]`, or a named one).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct StudyCfg {
    /// Its name (`figure8`).
    pub name: String,
    /// The necking fractions, each in [0, 1].
    pub necking: Vec<f64>,
    /// The seeds of each fraction's members (a list as `--seeds` takes).
    pub seeds: String,
    /// Run the paper's dt and duration everywhere instead of `fast`.
    pub paper_settings: bool,
    /// The settings of each fraction; a fraction not listed runs the paper's.
    pub fast: Vec<FractionSettings>,
}

/// The paper's restructuring time step and duration, s.
pub const PAPER_DT: f64 = 5e-15;
/// See [`PAPER_DT`].
pub const PAPER_DURATION: f64 = 5e-8;

impl Default for StudyCfg {
    fn default() -> Self {
        figure8()
    }
}

/// The paper's Figure 8: 50 aggregates at 0, 70 and 100 % necks, with the
/// settings chosen from measured accuracy against cost (docs/VALIDATION.md,
/// *Figure 8 study*): 0 % at 10 times the paper's dt for the full 50 ns (a
/// steady stop there cut runs whose 2D convexity still crept); 70 % at 4
/// times the paper's dt with the slow forces every 5 steps, stopped once
/// steady over 20 ns (within the study's bounds over 100 paired
/// aggregates); 100 % the same but stopped over 5 ns (nothing moves).
pub fn figure8() -> StudyCfg {
    let settings = |necking, dt, slow_every, steady: Option<f64>| FractionSettings {
        necking,
        dt,
        slow_every,
        until_steady: steady.is_some(),
        steady_window: steady.unwrap_or(2e-8),
        coordination_tolerance: 0.02,
        convexity_tolerance: 0.005,
    };
    StudyCfg {
        name: "figure8".into(),
        necking: vec![0.0, 0.7, 1.0],
        seeds: "1-50".into(),
        paper_settings: false,
        fast: vec![
            settings(0.0, 5e-14, 1, None),
            settings(0.7, 2e-14, 5, Some(2e-8)),
            settings(1.0, 2e-14, 5, Some(5e-9)),
        ],
    }
}

/// The studies `--study` knows.
pub const STUDIES: &[&str] = &["figure8"];

/// The named study, or an input error listing the known ones.
pub fn named(name: &str) -> Result<StudyCfg, SceneError> {
    match name {
        "figure8" => Ok(figure8()),
        other => Err(SceneError::input(format!(
            "--study {other:?}: no such study (known: {})",
            STUDIES.join(", ")
        ))),
    }
}

/// The study `name` as a configuration file changes it: by its `[study]`
/// table, or else by the reference file's study-level values (the list in
/// `restructuring.necking`, `restructuring.ensemble` aggregates per
/// fraction); then `seeds` and `paper_settings` as the caller gives them.
pub fn assemble(
    name: &str,
    extras: crate::config::FileExtras,
    seeds: Option<&str>,
    paper_settings: bool,
) -> Result<StudyCfg, SceneError> {
    let mut study = named(name)?;
    match extras.study {
        Some(table) => study = StudyCfg::from_table(table)?,
        None => {
            if let Some(f) = extras.necking_choices {
                study.necking = f;
            }
            if let Some(k) = extras.ensemble {
                study.seeds = format!("1-{k}");
            }
        }
    }
    if let Some(s) = seeds {
        study.seeds = s.to_string();
    }
    study.paper_settings |= paper_settings;
    Ok(study)
}

impl StudyCfg {
    /// A study from a `[study]` table over the named one.
    pub fn from_table(t: toml::Table) -> Result<Self, SceneError> {
        toml::Value::Table(t)
            .try_into()
            .map_err(|e: toml::de::Error| {
                SceneError::input(format!("[study]: {}", e.to_string().replace('\n', " ")))
            })
    }

    /// Checks: fractions in [0, 1] and distinct, at least one; seeds a
    /// non-empty list; fast settings valid.
    pub fn check(&self) -> Result<Vec<u64>, SceneError> {
        if self.necking.is_empty() {
            return Err(SceneError::input(
                "study.necking: at least one necking fraction",
            ));
        }
        for (k, f) in self.necking.iter().enumerate() {
            crate::config::check_fraction(&format!("study.necking[{k}]"), *f)
                .map_err(SceneError::input)?;
            if self.necking[..k].contains(f) {
                return Err(SceneError::input(format!(
                    "study.necking: {f} appears more than once"
                )));
            }
        }
        let seeds = ensemble::parse_seeds(&self.seeds)
            .map_err(|e| SceneError::input(e.replacen("--seeds", "study.seeds", 1)))?;
        for (k, s) in self.fast.iter().enumerate() {
            crate::config::check_fraction(&format!("study.fast[{k}].necking"), s.necking)
                .map_err(SceneError::input)?;
        }
        Ok(seeds)
    }

    /// The settings fraction `necking` runs with (None: the paper's).
    pub fn settings(&self, necking: f64) -> Option<&FractionSettings> {
        if self.paper_settings {
            return None;
        }
        self.fast
            .iter()
            .find(|s| (s.necking - necking).abs() < 1e-12)
    }
}

/// A fraction's folder in the study directory.
pub fn fraction_dir(out: &Path, necking: f64) -> PathBuf {
    out.join(format!("necking-{necking}"))
}

/// The members of fraction `necking`: `base` with the fraction, each seed,
/// and the fraction's settings; resolved.
pub fn members(
    study: &StudyCfg,
    base: &Config,
    necking: f64,
    seeds: &[u64],
) -> Result<Vec<(u64, Config)>, SceneError> {
    seeds
        .iter()
        .map(|&seed| {
            let mut c = base.clone();
            c.restructuring.necking = necking;
            c.restructuring.seed = seed;
            c.restructuring.neck_seed = None;
            match study.settings(necking) {
                Some(s) => {
                    c.restructuring.dt = s.dt;
                    c.restructuring.slow_every = s.slow_every;
                    c.steady.enabled = s.until_steady;
                    c.steady.window = s.steady_window;
                    c.steady.coordination_tolerance = s.coordination_tolerance;
                    c.steady.convexity_tolerance = s.convexity_tolerance;
                }
                None => {
                    c.restructuring.dt = PAPER_DT;
                    c.restructuring.duration = PAPER_DURATION;
                    c.restructuring.slow_every = 1;
                    c.steady.enabled = false;
                }
            }
            c.resolve().map(|c| (seed, c)).map_err(|e| {
                SceneError::input(format!(
                    "study at necking {necking}: invalid configuration: {e}"
                ))
            })
        })
        .collect()
}

/// `study.toml`: the study and the base configuration.
#[derive(Debug, Serialize, Deserialize)]
struct Manifest {
    study: StudyCfg,
    /// The base configuration as TOML (each member's is it with its
    /// fraction, seed and settings).
    base: String,
}

/// What a study did, for the caller to report.
#[derive(Debug, Clone)]
pub struct StudyReport {
    /// The study directory.
    pub dir: PathBuf,
    /// Each fraction's ensemble report, in the study's order.
    pub fractions: Vec<(f64, EnsembleReport)>,
    /// Files written in the study directory.
    pub written: Vec<String>,
    /// Wall time of this invocation, s.
    pub wall: f64,
    /// This process's share of the members (`--member-of`), if not all.
    pub part: Option<Part>,
}

/// Run (or continue) `part` of `study` over `base` in `out`: a directory
/// holding another study's manifest is refused, one holding this study's is
/// continued (complete members kept, paused ones resumed). A part takes the
/// same positions of every fraction's seed list, so the processes of a job
/// array share out each fraction; they need no coordination, as an
/// ensemble's parts need none ([`ensemble::start_part`]).
pub fn run(
    study: StudyCfg,
    base: Config,
    out: &Path,
    part: Part,
    jobs: usize,
    opts: &RunOptions,
) -> Result<StudyReport, SceneError> {
    let seeds = study.check()?;
    let base = base
        .resolve()
        .map_err(|e| SceneError::input(format!("invalid configuration: {e}")))?;
    let manifest = Manifest {
        study: study.clone(),
        base: base.to_toml(),
    };
    let text = toml::to_string(&manifest).map_err(|e| SceneError::runtime(e.to_string()))?;
    let path = out.join(MANIFEST);
    match std::fs::read_to_string(&path) {
        Ok(old) => {
            let theirs: Manifest = toml::from_str(&old).map_err(|e| {
                SceneError::input(format!("{}: invalid study manifest: {e}", path.display()))
            })?;
            let same_base = toml::from_str::<Config>(&theirs.base)
                .ok()
                .and_then(|c| c.resolve().ok())
                .is_some_and(|c| c == base);
            if theirs.study != study || !same_base {
                return Err(SceneError::input(format!(
                    "{}: holds a study of another configuration ({}); choose another --out, or continue it with --resume {}",
                    out.display(),
                    if theirs.study != study { "its [study] differs" } else { "its base configuration differs" },
                    out.display()
                )));
            }
        }
        Err(_) => {
            crate::files::check_new_dir(out)?;
            std::fs::create_dir_all(out)
                .map_err(|e| SceneError::io(format!("cannot create {}: {e}", out.display())))?;
            write_atomic(&path, text.as_bytes())?;
        }
    }
    let started = std::time::Instant::now();
    let mut parts = Vec::new();
    for &f in &study.necking {
        parts.push((
            fraction_dir(out, f),
            members(&study, &base, f, &seeds)?,
            part,
        ));
    }
    let reports = ensemble::run_parts::<Restructure>(parts, jobs, opts)?;
    let fractions: Vec<(f64, EnsembleReport)> =
        study.necking.iter().copied().zip(reports).collect();
    let written = write_outputs(&study, out, &fractions)?;
    Ok(StudyReport {
        dir: out.to_path_buf(),
        fractions,
        written,
        wall: started.elapsed().as_secs_f64(),
        part: (part != Part::WHOLE).then_some(part),
    })
}

/// Recompute the study files of `out` from whatever members are complete,
/// running nothing (`soot ensemble DIR`): safe while parts still run.
pub fn collect(out: &Path) -> Result<StudyReport, SceneError> {
    let (study, _) = read_manifest(out)?;
    let mut fractions = Vec::with_capacity(study.necking.len());
    for &f in &study.necking {
        // Every process makes all the fractions' ensembles before it runs a member.
        fractions.push((f, ensemble::collect::<Restructure>(&fraction_dir(out, f))?));
    }
    let written = write_outputs(&study, out, &fractions)?;
    Ok(StudyReport {
        dir: out.to_path_buf(),
        fractions,
        written,
        wall: 0.0,
        part: None,
    })
}

/// Whether `dir` holds a study.
pub fn is_study(dir: &Path) -> bool {
    dir.join(MANIFEST).is_file()
}

/// Continue the study in `out` with the configuration it was started with.
pub fn resume(out: &Path, jobs: usize, opts: &RunOptions) -> Result<StudyReport, SceneError> {
    let (study, base) = read_manifest(out)?;
    run(study, base, out, Part::WHOLE, jobs, opts)
}

/// The study and base configuration of the study in `out`.
fn read_manifest(out: &Path) -> Result<(StudyCfg, Config), SceneError> {
    let path = out.join(MANIFEST);
    let text = std::fs::read_to_string(&path)
        .map_err(|e| SceneError::io(format!("cannot read {}: {e}", path.display())))?;
    let m: Manifest = toml::from_str(&text).map_err(|e| {
        SceneError::input(format!("{}: invalid study manifest: {e}", path.display()))
    })?;
    let base: Config = toml::from_str(&m.base).map_err(|e| {
        SceneError::input(format!(
            "{}: invalid base configuration: {e}",
            path.display()
        ))
    })?;
    Ok((m.study, base))
}

/// The paper's values (`../shared/reference/targets.md`): terminal
/// coordination number and 2D convexity (mean, 95 % half-width) by
/// necking fraction, where it gives them.
pub const PAPER_C: &[(f64, f64)] = &[(0.0, 4.48)];
/// See [`PAPER_C`].
pub const PAPER_CONVEXITY_2D: &[(f64, f64, f64)] =
    &[(0.0, 0.81, 0.03), (0.7, 0.80, 0.03), (1.0, 0.72, 0.02)];

/// Per sample: the mean and 95 % half-width over the fraction's complete
/// members of quantity `q` of their time series, a member that stopped
/// early (steady) counting with its last value.
fn series(dir: &Path, seeds: &[u64], q: &str) -> (Vec<f64>, Vec<analysis::Summary>) {
    let mut t: Vec<f64> = Vec::new();
    let mut runs: Vec<Vec<f64>> = Vec::new();
    for &s in seeds {
        let Ok(text) = std::fs::read_to_string(ensemble::member_dir(dir, s).join("timeseries.csv"))
        else {
            continue;
        };
        let mut lines = text.lines();
        let header: Vec<&str> = lines.next().unwrap_or("").split(',').collect();
        let (Some(ct), Some(cq)) = (
            header.iter().position(|h| *h == "t"),
            header.iter().position(|h| *h == q),
        ) else {
            continue;
        };
        let rows: Vec<(f64, f64)> = lines
            .filter_map(|l| {
                let c: Vec<&str> = l.split(',').collect();
                Some((c.get(ct)?.parse().ok()?, c.get(cq)?.parse().ok()?))
            })
            .collect();
        if rows.len() > t.len() {
            t = rows.iter().map(|r| r.0).collect();
        }
        runs.push(rows.iter().map(|r| r.1).collect());
    }
    for r in &mut runs {
        if let Some(&last) = r.last() {
            r.resize(t.len(), last);
        }
    }
    (t, analysis::summarize_series(&runs))
}

/// Write `study.csv`, `study.json` and `figure8.png`.
fn write_outputs(
    study: &StudyCfg,
    out: &Path,
    fractions: &[(f64, EnsembleReport)],
) -> Result<Vec<String>, SceneError> {
    let quantities = crate::ensemble::MORPH_QUANTITIES;
    let mut csv = String::from(
        "necking,seed,dt,slow_every,until_steady,status,steps,simulated_time,wall_seconds",
    );
    for (q, _) in quantities {
        let _ = write!(csv, ",{q}");
    }
    csv.push('\n');
    let mut json_fractions = Vec::new();
    for (f, r) in fractions {
        let dir = fraction_dir(out, *f);
        let text = std::fs::read_to_string(dir.join("ensemble.csv")).unwrap_or_default();
        let members = ensemble::manifest_members::<Restructure>(&dir).unwrap_or_default();
        for (line, (seed, cfg)) in text.lines().skip(1).zip(&members) {
            let cells: Vec<&str> = line.split(',').collect();
            let status = cells.get(1).copied().unwrap_or("");
            let s = ensemble::member_summary(&ensemble::member_dir(&dir, *seed));
            let _ = write!(
                csv,
                "{f},{seed},{:e},{},{},{status},",
                cfg.restructuring.dt, cfg.restructuring.slow_every, cfg.steady.enabled
            );
            match &s {
                Some(s) if s.stop.complete => {
                    let m = &s.fin;
                    let _ = write!(
                        csv,
                        "{},{:e},{},{},{},{},{:e}",
                        s.steps,
                        s.simulated_time,
                        s.wall_seconds,
                        m.coordination_number,
                        m.convexity_3d,
                        m.convexity_2d,
                        m.radius_of_gyration
                    );
                }
                _ => csv.push_str(&",".repeat(2 + quantities.len())),
            }
            csv.push('\n');
        }
        let stat = |q: &str| serde_json::json!(r.statistic("final", q));
        let settings = match study.settings(*f) {
            Some(s) => {
                serde_json::json!({ "kind": "fast", "dt": s.dt, "slow_every": s.slow_every, "until_steady": s.until_steady,
                "steady_window": s.steady_window, "coordination_tolerance": s.coordination_tolerance, "convexity_tolerance": s.convexity_tolerance })
            }
            None => {
                serde_json::json!({ "kind": "paper", "dt": PAPER_DT, "duration": PAPER_DURATION, "slow_every": 1, "until_steady": false })
            }
        };
        json_fractions.push(serde_json::json!({
            "necking": f,
            "members": r.members,
            "complete": r.complete,
            "failed": r.failures.iter().map(|(s, e)| serde_json::json!({ "seed": s, "message": e.message() })).collect::<Vec<_>>(),
            "settings": settings,
            "final": {
                "coordination_number": stat("coordination_number"),
                "convexity_3d": stat("convexity_3d"),
                "convexity_2d": stat("convexity_2d"),
                "radius_of_gyration": stat("radius_of_gyration"),
            },
            "member_wall_seconds": members.iter().filter_map(|(s, _)| ensemble::member_summary(&ensemble::member_dir(&dir, *s)).map(|m| m.wall_seconds)).sum::<f64>(),
        }));
    }
    write_atomic(&out.join("study.csv"), csv.as_bytes())?;
    let json = serde_json::json!({
        "study": study.name,
        "settings": if study.paper_settings { "paper" } else { "fast" },
        "statistics_over": "complete members; ci95 is the Student-t 95 % interval of the mean",
        "fractions": json_fractions,
        "paper": {
            "terminal_coordination_number": PAPER_C.iter().map(|&(f, c)| serde_json::json!({ "necking": f, "mean": c })).collect::<Vec<_>>(),
            "terminal_convexity_2d": PAPER_CONVEXITY_2D.iter().map(|&(f, c, e)| serde_json::json!({ "necking": f, "mean": c, "ci95": e })).collect::<Vec<_>>(),
        },
    });
    let text =
        serde_json::to_string_pretty(&json).map_err(|e| SceneError::runtime(e.to_string()))? + "\n";
    write_atomic(&out.join("study.json"), text.as_bytes())?;
    let png = figure8_png(study, out, fractions)
        .map_err(|e| SceneError::runtime(format!("cannot draw figure8.png: {e}")))?;
    write_atomic(&out.join("figure8.png"), &png)?;
    Ok(vec![
        "study.csv".into(),
        "study.json".into(),
        "figure8.png".into(),
    ])
}

/// The paper's Figure 8 from the study: (a) coordination number against
/// time, each fraction's mean with its 95 % band; (b) terminal coordination
/// number against necking, 95 % error bars, the paper's value; (c) 2D
/// convexity against time; (d) terminal 2D convexity against necking, with
/// the paper's values.
fn figure8_png(
    study: &StudyCfg,
    out: &Path,
    fractions: &[(f64, EnsembleReport)],
) -> Result<Vec<u8>, String> {
    let colors = [
        BLUE,
        ORANGE,
        GREEN,
        crate::output::plot::RED,
        crate::output::plot::PURPLE,
    ];
    let seeds = ensemble::parse_seeds(&study.seeds).unwrap_or_default();
    let time_panel = |q: &str, label: &str| {
        let mut p = Panel {
            x_label: "t (ns)".into(),
            y_label: label.into(),
            ..Panel::default()
        };
        for (k, (f, _)) in fractions.iter().enumerate() {
            let (t, s) = series(&fraction_dir(out, *f), &seeds, q);
            if p.x.is_empty() || t.len() > p.x.len() {
                p.x = t.iter().map(|t| t * 1e9).collect();
            }
            let mut c = Curve::new(
                format!("{} % necks (mean, 95 % band)", f * 100.0),
                colors[k % colors.len()],
                s.iter().map(|s| s.mean).collect(),
            );
            c.band = Some(s.iter().map(|s| s.ci95_half_width).collect());
            p.curves.push(c);
        }
        // Curves of fewer samples than the longest are padded with their last value.
        let n = p.x.len();
        for c in &mut p.curves {
            let last = c.y.last().copied().unwrap_or(f64::NAN);
            c.y.resize(n, last);
            if let Some(b) = &mut c.band {
                let lb = b.last().copied().unwrap_or(f64::NAN);
                b.resize(n, lb);
            }
        }
        p
    };
    let terminal_panel = |q: &str, label: &str, paper: Vec<(f64, f64, f64)>| {
        let xy = fractions
            .iter()
            .filter_map(|(f, r)| {
                r.statistic("final", q)
                    .map(|s| (*f * 100.0, s.mean, s.ci95_half_width))
            })
            .collect();
        let mut points = vec![Points {
            name: "this study (mean, 95 % interval)".into(),
            color: BLUE,
            xy,
            hollow: false,
        }];
        if !paper.is_empty() {
            points.push(Points {
                name: "paper".into(),
                color: GREY,
                xy: paper,
                hollow: true,
            });
        }
        Panel {
            x_label: "necking (%)".into(),
            y_label: label.into(),
            points,
            ..Panel::default()
        }
    };
    let panels = [
        time_panel("coordination_number", "(a) coordination number"),
        terminal_panel(
            "coordination_number",
            "(b) terminal coordination number",
            PAPER_C
                .iter()
                .map(|&(f, c)| (f * 100.0, c, f64::NAN))
                .collect(),
        ),
        time_panel("convexity_2d", "(c) 2D convexity"),
        terminal_panel(
            "convexity_2d",
            "(d) terminal 2D convexity",
            PAPER_CONVEXITY_2D
                .iter()
                .map(|&(f, c, e)| (f * 100.0, c, e))
                .collect(),
        ),
    ];
    panels_png(&panels, (2, 2), (1600, 1100), true)
}
