//! The runner every scene shares: a scene module ([`Recipe`]) says which
//! particles, models and walls it builds, what it records and when it
//! stops; the runner owns the rest, written once: the time-step check, the
//! time loop, the guard, sampling, progress, pausing on request,
//! checkpoints and resume, the time series, VTK/PVD snapshots, the plot and
//! `summary.json`. Ensembles of runs are in [`crate::ensemble`].
//!
//! Files of a run directory: `config.toml` (the resolved configuration),
//! `initial.csv` and `final.csv` (`x,y,z,r`, metres), `timeseries.csv`,
//! `summary.json`, with `output.vtk_every` `vtk/step_*.vtp` and
//! `SCENE.pvd`, with `output.plot` `plot.png`, with `output.checkpoint_every`
//! or a pause `checkpoint.bin`; after a guard stop `last_good.csv` and
//! `last_good.vtp`; plus what the scene adds.

pub mod checkpoint;
mod sim;

pub use checkpoint::{Checkpoint, Progress, Source};
#[cfg(test)]
pub(crate) use sim::check_dt;
pub(crate) use sim::floor2;
pub use sim::{max_overlap, touching_pairs};

use crate::config::{AnalysisCfg, GuardCfg, OutputCfg};
use crate::output::Morph;
use crate::SceneError;
use dem_core::{BondList, Integrator, Particles, Scene, VelocityVerlet};
use serde::de::DeserializeOwned;
use serde::Serialize;
use std::fmt::Debug;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

/// A scene's resolved configuration, as the runner needs it.
pub trait SceneConfig:
    Clone + PartialEq + Debug + Serialize + DeserializeOwned + Send + Sync + 'static
{
    /// Time step, s.
    fn dt(&self) -> f64;
    /// Choose a time step left to the scene (`"auto"`) from the critical
    /// one, `critical` s, once the scene is built.
    fn settle_dt(&mut self, _critical: f64) {}
    /// Steps of the whole run.
    fn total_steps(&self) -> u64;
    /// Steps per outer step of a multiple-time-step integrator: samples,
    /// pauses and checkpoints fall on its multiples (1 otherwise).
    fn outer_steps(&self) -> u64 {
        1
    }
    /// Fraction of the neck candidates bonded at the start.
    fn necking(&self) -> f64;
    /// `[output]`.
    fn output(&self) -> &OutputCfg;
    /// `[guard]`.
    fn guard(&self) -> &GuardCfg;
    /// `[analysis]`.
    fn analysis(&self) -> &AnalysisCfg;
    /// Fill defaults that follow from other values and check every scalar
    /// the models do not check themselves; errors name the key.
    fn resolve(self) -> Result<Self, String>;
    /// The configuration as TOML (`config.toml`, `--print-config`).
    fn to_toml(&self) -> String {
        toml::to_string(self).expect("configuration serialises to TOML")
    }
}

/// One row of a scene's `timeseries.csv`.
pub trait SeriesRow:
    Copy + Debug + PartialEq + Serialize + DeserializeOwned + Send + Sync + 'static
{
    /// The CSV header line (without its newline); the first column is `t`.
    const HEADER: &'static str;
    /// Simulated time of the row, s.
    fn t(&self) -> f64;
    /// The row as one CSV line, shortest round-trip floats, with its newline.
    fn write_csv(&self, out: &mut String);
}

/// What a scene builds at the start of a run.
pub struct Setup<S> {
    /// Particles with their initial velocities.
    pub particles: Particles,
    /// The composed models (and walls).
    pub scene: Scene,
    /// The scene's own observer state at the start.
    pub state: S,
    /// Where the aggregate came from.
    pub source: Source,
    /// Necks created, and the candidate pairs they were chosen from.
    pub necks: usize,
    /// Neck candidates (touching pairs).
    pub neck_candidates: usize,
    /// Lines said at the start (after the particle and time-step lines).
    pub notes: Vec<String>,
}

/// Read access to a run in progress, for a scene's observers.
pub struct View<'a, R: Recipe> {
    /// The configuration.
    pub cfg: &'a R::Config,
    /// The particles now.
    pub p: &'a Particles,
    /// The scene now.
    pub scene: &'a Scene,
    /// The scene's own state.
    pub state: &'a R::State,
    /// Rows recorded so far.
    pub rows: &'a [R::Row],
    /// Morphology at the start.
    pub initial: &'a Morph,
    /// Completed steps.
    pub step: u64,
}

impl<R: Recipe> View<'_, R> {
    /// Simulated time, s (steps times dt, not a sum of steps).
    pub fn time(&self) -> f64 {
        self.step as f64 * self.cfg.dt()
    }
}

/// A scene: what it builds and records, on the shared runner.
pub trait Recipe: Sized + Send + Sync + 'static {
    /// The scene's name: its subcommand, the prefix of its messages, and
    /// `summary.json`'s `scene`.
    const NAME: &'static str;
    /// First bytes of its checkpoints (name and format version).
    const MAGIC: &'static [u8; 8];
    /// Older checkpoint magics still read (without a checksum).
    const MAGIC_UNCHECKED: Option<&'static [u8; 8]> = None;
    /// Force parameters to suspect when the guard stops a run stable by dt.
    const FORCE_PARAMETERS: &'static str;
    /// The configuration section of its time step (`restructuring`, ...), in messages.
    const SECTION: &'static str;
    /// The resolved configuration.
    type Config: SceneConfig;
    /// A row of `timeseries.csv`.
    type Row: SeriesRow;
    /// The scene's own evolving state (its observers', its walls'), saved
    /// in checkpoints after the runner's.
    type State: Clone + Debug + PartialEq + Serialize + DeserializeOwned + Send + Sync + 'static;

    /// Build the particles, models and walls of a new run.
    fn setup(cfg: &Self::Config) -> Result<Setup<Self::State>, SceneError>;

    /// The models and walls again, for a run resumed with `bonds` (the
    /// runner then restores the pair state, and [`Recipe::restore`] the
    /// scene's own).
    fn rebuild(
        cfg: &Self::Config,
        p: &Particles,
        bonds: BondList,
        state: &Self::State,
    ) -> Result<Scene, SceneError>;

    /// Put what the scene keeps inside `scene` (its walls' state) back from
    /// a checkpoint's `state`; an error says what is damaged.
    fn restore(_scene: &mut Scene, _state: &Self::State, _p: &Particles) -> Result<(), String> {
        Ok(())
    }

    /// The integrator (velocity Verlet unless the scene says otherwise).
    fn integrator(_cfg: &Self::Config) -> Result<Box<dyn Integrator>, SceneError> {
        Ok(Box::new(VelocityVerlet))
    }

    /// Checks of the integrator beyond the critical time step (unless `force`).
    fn check_integrator(
        _cfg: &Self::Config,
        _integrator: &dyn Integrator,
        _scene: &Scene,
        _p: &Particles,
        _force: bool,
    ) -> Result<(), SceneError> {
        Ok(())
    }

    /// Notes on the settings, said once for a run or an ensemble, new or resumed.
    fn notes(_cfg: &Self::Config) -> Vec<String> {
        Vec::new()
    }

    /// The time-series row of the current state, with its morphology.
    fn row(v: &View<'_, Self>, morph: Morph) -> Self::Row;

    /// At the start of a new run, once the forces of the initial state are
    /// known (before the first row is recorded).
    fn started(_cfg: &Self::Config, _state: &mut Self::State, _p: &Particles, _scene: &Scene) {}

    /// After every step: cheap observers (a force filtered at every step).
    #[inline(always)]
    fn after_step(
        _cfg: &Self::Config,
        _state: &mut Self::State,
        _p: &Particles,
        _scene: &Scene,
        _step: u64,
    ) {
    }

    /// Copy what the scene keeps inside `scene` (its walls) into `state`
    /// before a checkpoint is written.
    fn sync_state(_state: &mut Self::State, _scene: &Scene) {}

    /// Checks of the guard beyond speeds and pair overlaps (walls), as a
    /// sentence naming the particle.
    fn guard(_v: &View<'_, Self>) -> Result<(), String> {
        Ok(())
    }

    /// A reason to stop early, checked after each sample.
    fn steady(_v: &View<'_, Self>) -> Option<String> {
        None
    }

    /// Keys the scene adds to `summary.json` (merged with the runner's).
    fn summary(v: &View<'_, Self>) -> serde_json::Map<String, serde_json::Value>;

    /// Files the scene writes at the end of a run (or a pause), beside the runner's.
    fn outputs(_v: &View<'_, Self>) -> Result<Vec<(String, Vec<u8>)>, SceneError> {
        Ok(Vec::new())
    }

    /// `plot.png` of the time series.
    fn plot(v: &View<'_, Self>) -> Result<Vec<u8>, String>;

    /// Extra VTK pieces of a snapshot (walls), each a whole `.vtp` document
    /// with its file stem; listed in the `.pvd` as parts 1, 2, ...
    fn vtk_parts(_v: &View<'_, Self>) -> Vec<(String, String)> {
        Vec::new()
    }

    /// Stem of a new run folder under `runs/` (`seeds`: an ensemble's).
    fn dir_stem(cfg: &Self::Config, seeds: Option<&[u64]>) -> String;

    /// The quantities of each member an ensemble tabulates, from `summary.json`.
    fn ensemble_quantities() -> Vec<crate::ensemble::Quantity> {
        crate::ensemble::morphology_quantities()
    }

    /// The `timeseries.csv` columns an ensemble averages at each sample time
    /// (name, printed in exponent form).
    fn ensemble_series() -> &'static [(&'static str, bool)] {
        &[
            ("coordination_number", false),
            ("convexity_3d", false),
            ("convexity_2d", false),
            ("radius_of_gyration", true),
        ]
    }

    /// Start a run of `cfg` in `dir` (a scene that first runs another one,
    /// as indentation may deposit first, does so here).
    fn launch(cfg: Self::Config, dir: &Path, opts: &RunOptions) -> Result<RunReport, SceneError> {
        start::<Self>(cfg, dir, opts)
    }

    /// Whether the run in `dir` can continue (it holds a checkpoint).
    fn resumable(dir: &Path) -> bool {
        dir.join(checkpoint::FILE).is_file()
    }

    /// Continue the run in `dir`.
    fn relaunch(dir: &Path, opts: &RunOptions) -> Result<RunReport, SceneError> {
        let ck = load_checkpoint::<Self>(dir)?;
        resume::<Self>(ck, dir, opts)
    }

    /// Why the members of an ensemble would all be the same run, if they would.
    fn members_identical(_members: &[(u64, Self::Config)]) -> Option<String> {
        None
    }
}

/// A request to pause, shared by whoever may ask (a signal handler, a
/// notebook's interrupt) and the runs that obey: each finishes its step,
/// writes its checkpoint and outputs, and returns [`Stop::Interrupted`].
#[derive(Debug, Clone, Default)]
pub struct PauseFlag(Arc<AtomicBool>);

impl PauseFlag {
    /// No pause requested.
    pub fn new() -> Self {
        Self::default()
    }
    /// Ask the runs to pause.
    pub fn request(&self) {
        self.0.store(true, Ordering::SeqCst);
    }
    /// Whether a pause was requested.
    #[inline]
    pub fn requested(&self) -> bool {
        self.0.load(Ordering::Relaxed)
    }
}

/// Where a run's messages and progress go. The library prints nothing: the
/// CLI prints notes on stderr and draws a bar; a notebook may do otherwise.
pub trait Monitor: Send + Sync {
    /// A line about the run (the start, a setting outside the checked range).
    fn note(&self, _text: &str) {}
    /// Progress over `total` steps begins, `done` of them already done
    /// (`members`: an ensemble's member count).
    fn begin(&self, _total: u64, _done: u64, _members: Option<usize>) {}
    /// `steps` more steps were taken.
    fn advance(&self, _steps: u64) {}
    /// `finished` of the ensemble's `members` are done.
    fn member_finished(&self, _finished: usize, _members: usize) {}
    /// Progress ends.
    fn end(&self) {}
}

/// A monitor that drops everything.
#[derive(Debug, Clone, Copy, Default)]
pub struct Silent;
impl Monitor for Silent {}

/// How to run (not part of the physics: never saved in a checkpoint).
#[derive(Clone)]
pub struct RunOptions {
    /// Run even when dt exceeds the critical time step.
    pub force: bool,
    /// Stop after this many steps in this invocation, writing a checkpoint.
    pub max_steps: Option<u64>,
    /// Say the start messages and notes (off for ensemble members).
    pub log: bool,
    /// Where messages and progress go.
    pub monitor: Arc<dyn Monitor>,
    /// Pause when this is requested.
    pub pause: PauseFlag,
    /// Report progress only through `advance` (an ensemble's bar over all its members' steps).
    pub member: bool,
}

impl Default for RunOptions {
    fn default() -> Self {
        Self {
            force: false,
            max_steps: None,
            log: true,
            monitor: Arc::new(Silent),
            pause: PauseFlag::new(),
            member: false,
        }
    }
}

/// Why a run stopped.
#[derive(Debug, Clone, PartialEq)]
pub enum Stop {
    /// The configured duration was reached.
    Duration,
    /// The scene's steady-state test stopped it early (its message).
    Steady(String),
    /// `max_steps` were taken: paused.
    MaxSteps,
    /// A pause was requested: paused.
    Interrupted,
    /// The guard found an unphysical state (its message).
    Guard(String),
}

impl Stop {
    /// Short name, as `summary.json`'s `stop.reason`.
    pub fn reason(&self) -> &'static str {
        match self {
            Stop::Duration => "duration",
            Stop::Steady(_) => "steady",
            Stop::MaxSteps => "max_steps",
            Stop::Interrupted => "interrupted",
            Stop::Guard(_) => "guard",
        }
    }
    /// A pause: the run continues with `--resume` from the checkpoint written now.
    pub fn is_pause(&self) -> bool {
        matches!(self, Stop::MaxSteps | Stop::Interrupted)
    }
    /// Whether the run is complete.
    pub fn is_complete(&self) -> bool {
        matches!(self, Stop::Duration | Stop::Steady(_))
    }
    /// A sentence for the user.
    pub fn describe(&self, total: u64) -> String {
        match self {
            Stop::Duration => format!("the configured duration ({total} steps) was reached"),
            Stop::Steady(m) => m.clone(),
            Stop::MaxSteps => {
                "--max-steps reached: the run is paused; continue it with --resume".to_string()
            }
            Stop::Interrupted => {
                "interrupted by a signal: the run is paused; continue it with --resume".to_string()
            }
            Stop::Guard(m) => m.clone(),
        }
    }
}

/// What a run did, for the caller to report.
#[derive(Debug, Clone)]
pub struct RunReport {
    /// The run directory.
    pub dir: PathBuf,
    /// Why it stopped.
    pub stop: Stop,
    /// Its sentence.
    pub message: String,
    /// Completed steps.
    pub step: u64,
    /// Simulated time, s.
    pub time: f64,
    /// Steps taken in this invocation.
    pub steps_now: u64,
    /// Wall time of this invocation, s.
    pub wall_now: f64,
    /// Morphology at the start and at the end (the last good state after a guard stop).
    pub initial: Morph,
    /// See `initial`.
    pub fin: Morph,
    /// Files written, in order.
    pub written: Vec<String>,
    /// After a guard stop: the step and time of the last good state.
    pub last_good: Option<(u64, f64)>,
    /// The run's `summary.json`.
    pub summary: serde_json::Value,
}

impl RunReport {
    /// Steps per second in this invocation.
    pub fn steps_per_second(&self) -> f64 {
        if self.wall_now > 0.0 {
            self.steps_now as f64 / self.wall_now
        } else {
            0.0
        }
    }
}

/// Start a new run of `cfg` writing into `out` (created here, after every
/// check passed). A guard stop is an error naming the last good state; a
/// pause is a report whose `stop` says so.
pub fn start<R: Recipe>(
    cfg: R::Config,
    out: &Path,
    opts: &RunOptions,
) -> Result<RunReport, SceneError> {
    sim::start::<R>(cfg, out, opts)
}

/// Continue the run saved in `dir` with its checkpoint `ck`.
pub fn resume<R: Recipe>(
    ck: Checkpoint<R>,
    dir: &Path,
    opts: &RunOptions,
) -> Result<RunReport, SceneError> {
    sim::resume::<R>(ck, dir, opts)
}

/// Check everything a resume checks of the checkpoint `ck` (named `name`
/// in errors) but its directory: its configuration, particles and states,
/// with the models rebuilt from the configuration. What the fuzz target
/// `checkpoint_decode` and `--resume` share.
pub fn check_checkpoint<R: Recipe>(ck: &Checkpoint<R>, name: &Path) -> Result<(), SceneError> {
    let cfg = sim::checkpoint_config(ck, name)?;
    sim::restored_scene(ck, &cfg, name).map(|_| ())
}

/// Read the checkpoint of the run in `dir`; errors name the file, and say
/// when the run is complete or stopped without one.
pub fn load_checkpoint<R: Recipe>(dir: &Path) -> Result<Checkpoint<R>, SceneError> {
    checkpoint::load::<R>(dir).map_err(SceneError::input)
}

/// Critical time step of velocity Verlet for the stiffest spring alone (the
/// core's estimate: stability limit / largest pair frequency), s.
pub fn spring_critical_dt(scene: &Scene, p: &Particles, integrator: &dyn Integrator) -> f64 {
    let w = scene.max_pair_frequency(p);
    if w > 0.0 {
        integrator.stability_limit() / w
    } else {
        f64::INFINITY
    }
}

/// The name of `integrator` in messages.
pub fn integrator_label(integrator: &dyn Integrator) -> &'static str {
    match integrator.name() {
        "velocity-verlet" | "respa" => "velocity Verlet",
        "semi-implicit-euler" => "semi-implicit Euler",
        other => other,
    }
}
