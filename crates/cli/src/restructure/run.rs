//! The restructuring scene: build it from a resolved [`Config`], step it
//! with velocity Verlet, observe it (time series, VTK, checkpoints), guard
//! it, and write the outputs.

use super::checkpoint::{self, Checkpoint, Progress, Source};
use super::config::{ColumnsCfg, Config, UnitsCfg};
use super::outputs::{self, Morph, Row, Snapshot};
use crate::output::{write_atomic, CliError};
use contact_models::{select_necks, Capillary, ElasticBond, Hamaker, LudingFriction, NeckRule};
use dem_core::{
    BondList, CoreError, Integrator, PairModel, Particles, Respa, Scene, VelocityVerlet,
};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// How to run (not part of the physics: never saved in a checkpoint).
#[derive(Debug, Clone, Default)]
pub struct RunOptions {
    /// Run even when dt exceeds the critical time step.
    pub force: bool,
    /// Stop after this many steps in this invocation, writing a checkpoint.
    pub max_steps: Option<u64>,
    /// Show the progress bar (on stderr, only when it is a terminal).
    pub progress: bool,
    /// Print the start and end messages (off for ensemble members).
    pub log: bool,
    /// Advance this bar by the steps taken instead of drawing one's own
    /// (an ensemble's bar over all its members' steps).
    pub shared_bar: Option<indicatif::ProgressBar>,
}

/// The aggregate the run starts from.
struct Start {
    pos: Vec<dem_core::Vec3>,
    radii: Vec<f64>,
    source: Source,
}

fn load_aggregate(cfg: &Config) -> Result<Start, CliError> {
    let a = &cfg.aggregate;
    match &a.file {
        Some(path) => {
            let opts = analysis::io::ReadOptions {
                columns: match a.columns {
                    ColumnsCfg::Auto => analysis::io::Columns::Auto,
                    ColumnsCfg::Xyzr => analysis::io::Columns::Xyzr,
                    ColumnsCfg::Rxyz => analysis::io::Columns::Rxyz,
                },
                scale: match a.units {
                    UnitsCfg::Auto => analysis::io::Scale::Auto,
                    UnitsCfg::Metres => analysis::io::Scale::Metres,
                    UnitsCfg::Nanometres => analysis::io::Scale::Nanometres,
                    UnitsCfg::Radius => analysis::io::Scale::Radius,
                },
                primary_radius: cfg.particle.radius,
            };
            let agg = analysis::io::read_aggregate(path, &opts)
                .map_err(|e| CliError::usage(format!("cannot read the aggregate: {e}")))?;
            let detail = format!(
                "{} ({}, {} spheres)",
                path.display(),
                agg.detected,
                agg.positions.len()
            );
            check_radii(
                &agg.radii,
                cfg,
                &format!("{} read as {}", path.display(), agg.detected),
            )?;
            Ok(Start {
                pos: agg.positions,
                radii: agg.radii,
                source: Source {
                    kind: "file".into(),
                    detail,
                },
            })
        }
        None => {
            let params = fractal_gen::Params::new(a.n, a.df, a.kf)
                .with_seed(cfg.restructuring.seed)
                .with_radius(cfg.particle.radius);
            check_radii(&[cfg.particle.radius], cfg, "particle.radius")?;
            let agg = fractal_gen::generate(&params)
                .map_err(|e| CliError::usage(format!("cannot generate the aggregate: {e}")))?;
            let detail = format!(
                "fractal-gen N = {}, Df = {}, kf = {}, r = {:e} m, seed {}",
                a.n, a.df, a.kf, cfg.particle.radius, cfg.restructuring.seed
            );
            Ok(Start {
                pos: agg.positions,
                radii: agg.radii,
                source: Source {
                    kind: "generated".into(),
                    detail,
                },
            })
        }
    }
}

/// The models the scene needs: bonds only with necks, van der Waals and
/// capillary only with non-zero strength; frictional contact always.
fn build_models(cfg: &Config, with_bonds: bool) -> Result<Vec<Box<dyn PairModel>>, CliError> {
    let bad = |e: contact_models::ParamError| CliError::usage(format!("invalid parameter {e}"));
    let mut models: Vec<Box<dyn PairModel>> = Vec::new();
    // Every model is constructed, so its parameters are validated, even where
    // the scene leaves it out (no necks, or a zero Hamaker constant or psi):
    // a run's config.toml never holds a value that would be refused.
    let bond = ElasticBond::new(cfg.bond.params()).map_err(bad)?;
    if with_bonds {
        models.push(Box::new(bond));
    }
    models.push(Box::new(LudingFriction::new(cfg.friction).map_err(bad)?));
    let vdw = Hamaker::new(cfg.vdw).map_err(bad)?;
    if cfg.vdw.hamaker_particle > 0.0 {
        models.push(Box::new(vdw));
    }
    let cap = Capillary::new(cfg.capillary).map_err(bad)?;
    if cfg.capillary.psi > 0.0 {
        models.push(Box::new(cap));
    }
    Ok(models)
}

fn build_scene(cfg: &Config, bonds: BondList, p: &Particles) -> Result<Scene, CliError> {
    let models = build_models(cfg, !bonds.is_empty())?;
    let mut scene = Scene::new(
        models,
        bonds,
        cfg.neighbor_list.verlet_radius,
        cfg.neighbor_list.update_period,
        p,
    )
    .map_err(|e| {
        CliError::usage(format!(
            "cannot build the scene: {e} (neighbor_list.verlet_radius)"
        ))
    })?;
    if cfg.restructuring.slow_every > 1 {
        let present: Vec<&str> = SLOW_MODELS
            .into_iter()
            .filter(|n| scene.models().iter().any(|m| m.name() == *n))
            .collect();
        scene
            .set_slow_models(&present)
            .map_err(|e| CliError::usage(format!("restructuring.slow_every: {e}")))?;
    }
    Ok(scene)
}

/// The models `restructuring.slow_every` evaluates apart, where the scene has them.
const SLOW_MODELS: [&str; 2] = ["vdw", "capillary"];

/// The run's integrator: velocity Verlet, or multiple time stepping when
/// `restructuring.slow_every` > 1, whose outer step is checked against the
/// stiffest spring (unless `force`).
fn integrator(
    cfg: &Config,
    scene: &Scene,
    p: &Particles,
    force: bool,
) -> Result<Box<dyn Integrator>, CliError> {
    let k = cfg.restructuring.slow_every;
    if k <= 1 {
        return Ok(Box::new(VelocityVerlet));
    }
    let respa = Respa::new(k).map_err(|e| CliError::usage(format!("restructuring.{e}")))?;
    match respa.check_outer_step(scene, p, cfg.restructuring.dt) {
        Err(e) if !force => Err(CliError::usage(format!(
            "restructuring.slow_every: {e} (or --force to run anyway)"
        ))),
        _ => Ok(Box::new(respa)),
    }
}

/// Where multiple time stepping was compared with velocity Verlet over whole
/// runs (docs/VALIDATION.md sections 14 and 15): the necking fraction, the
/// largest dt, s, and the largest K.
const RESPA_CHECKED: (f64, f64, u32) = (0.7, 5e-15, 20);

/// Says, on new and resumed runs and ensembles alike, when multiple time
/// stepping runs outside the settings where its morphology was checked.
pub(crate) fn slow_every_note(cfg: &Config, opts: &RunOptions) {
    let r = &cfg.restructuring;
    let (necking, dt, k) = RESPA_CHECKED;
    let outside =
        (r.necking - necking).abs() > 1e-12 || r.dt > dt * (1.0 + 1e-12) || r.slow_every > k;
    if opts.log && r.slow_every > 1 && outside {
        eprintln!(
            "restructure: note: slow_every = {} (multiple time stepping) was compared with velocity Verlet \
             over whole runs only at {} % necks, dt <= {dt:e} s and slow_every <= {k} \
             (docs/VALIDATION.md section 15); here necking = {}, dt = {:e} s",
            r.slow_every,
            necking * 100.0,
            r.necking,
            r.dt
        );
    }
}

/// Critical time step of velocity Verlet for the stiffest spring alone
/// (the core's estimate: stability limit / largest pair frequency), s.
fn spring_critical_dt(scene: &Scene, p: &Particles) -> f64 {
    let w = scene.max_pair_frequency(p);
    if w > 0.0 {
        VelocityVerlet.stability_limit() / w
    } else {
        f64::INFINITY
    }
}

/// `x` rounded down to two significant digits (a safe value to suggest).
fn floor2(x: f64) -> f64 {
    if !(x.is_finite() && x > 0.0) {
        return x;
    }
    let e = 10f64.powf(x.log10().floor() - 1.0);
    let v = (x / e).floor() * e;
    // Undo representation error upward (1.9e-14 printed, not 1.8999999e-14), never above x.
    let r: f64 = format!("{v:.1e}").parse().unwrap_or(v);
    if r <= x {
        r
    } else {
        v
    }
}

/// The critical time step of velocity Verlet for `scene` (dem-core's
/// damping- and network-aware estimate), or a usage error suggesting a safe
/// dt when `dt` exceeds it and `force` is off.
fn check_dt(scene: &Scene, p: &Particles, dt: f64, force: bool) -> Result<f64, CliError> {
    let checked = scene.check_time_step(p, &VelocityVerlet, dt);
    let critical = match &checked {
        Ok(c) | Err(CoreError::TimeStepTooLarge { critical: c, .. }) => *c,
        Err(e) => return Err(CliError::usage(format!("restructuring.{e}"))),
    };
    // A limit below any usable step means parameters out of range (springs
    // far too stiff for the particles' mass), not a dt to suggest. NaN
    // counts as below too.
    if critical.is_nan() || critical < MIN_CRITICAL_DT {
        let k = scene.stiffness();
        let stiffest = k.normal.max(k.tangential).max(k.rolling).max(k.torsion);
        let lightest = p.mass.iter().copied().fold(f64::INFINITY, f64::min);
        return Err(CliError::usage(format!(
            "the critical time step is {critical:e} s, below {MIN_CRITICAL_DT:e} s: no time step \
             can integrate these springs (stiffest {stiffest:e} N/m) on these particles (lightest \
             {lightest:e} kg); check the stiffnesses ([friction], [bond]) and particle.density \
             and the radii"
        )));
    }
    match checked {
        Err(e) if !force => Err(CliError::usage(format!(
            "{e}; use --dt {:e} or smaller (or --force to run anyway)",
            floor2(critical)
        ))),
        _ => Ok(critical),
    }
}

/// Smallest critical time step a run may have, s: a millionth of the paper's
/// limit (about 1.5e-13 s) and 1e7 times below any step a run of this
/// program has used; below it a stiffness, the density or the radii are out
/// of range.
const MIN_CRITICAL_DT: f64 = 1e-20;

/// Primary radii a scene accepts, m: from an atom to a millimetre. Outside,
/// the radii are almost surely in the wrong unit.
pub(crate) const RADIUS_RANGE: (f64, f64) = (1e-10, 1e-3);

/// The aggregate's radii against [`RADIUS_RANGE`] and against the Verlet
/// radius, which must exceed the diameter (the frictional contact's range):
/// errors that name the radius, its unit and where it came from, rather than
/// the scene's consequences (a Verlet radius too small, an absurd dt).
fn check_radii(radii: &[f64], cfg: &Config, source: &str) -> Result<(), CliError> {
    let r_max = radii.iter().copied().fold(0.0f64, f64::max);
    let r_min = radii.iter().copied().fold(f64::INFINITY, f64::min);
    let (lo, hi) = RADIUS_RANGE;
    if !(r_min >= lo && r_max <= hi) {
        let radii = if r_min == r_max {
            format!("{r_min:e} m")
        } else {
            format!("{r_min:e} to {r_max:e} m")
        };
        return Err(CliError::usage(format!(
            "the aggregate's radii ({radii}, {source}) are outside {lo:e} to {hi:e} m: a wrong \
             unit? (check [aggregate] units, or particle.radius)"
        )));
    }
    let rv = cfg.neighbor_list.verlet_radius;
    if 2.0 * r_max >= rv {
        let unexpected = if cfg.aggregate.file.is_some() {
            "check the file's unit ([aggregate] units)"
        } else {
            "lower particle.radius"
        };
        return Err(CliError::usage(format!(
            "neighbor_list.verlet_radius = {rv:e} m must exceed the largest diameter, {:e} m \
             (radius {r_max:e} m, {source}): raise the Verlet radius, or if that radius is \
             unexpected, {unexpected}",
            2.0 * r_max
        )));
    }
    Ok(())
}

/// Largest overlap of listed pairs as a fraction of the smaller radius, with the pair.
pub(crate) fn max_overlap(
    pos: &[dem_core::Vec3],
    radii: &[f64],
    pairs: &[[u32; 2]],
) -> (f64, u32, u32, f64) {
    let mut worst = (0.0, 0, 0, 0.0);
    for &[i, j] in pairs {
        let (iu, ju) = (i as usize, j as usize);
        let ov = radii[iu] + radii[ju] - (pos[ju] - pos[iu]).norm();
        let frac = ov / radii[iu].min(radii[ju]);
        if frac > worst.0 {
            worst = (frac, i, j, ov);
        }
    }
    worst
}

/// Step of sample `k` of `samples` over `total` steps (rounded to the nearest step).
fn sample_step(k: u64, samples: u64, total: u64) -> u64 {
    ((2 * k as u128 * total as u128 + samples as u128) / (2 * samples as u128)) as u64
}

/// [`sample_step`] in whole outer steps of `outer` steps (`total` a multiple
/// of it): with multiple time stepping the velocities are synchronised
/// only at their ends.
fn outer_sample_step(k: u64, samples: u64, total: u64, outer: u64) -> u64 {
    outer * sample_step(k, samples, total / outer)
}

/// Why a run stopped.
#[derive(Debug, Clone, PartialEq)]
enum Stop {
    Duration,
    Steady(String),
    MaxSteps,
    /// Ctrl-C or SIGTERM ([`crate::interrupt`]): paused like `MaxSteps`.
    Interrupted,
    Guard(String),
}

impl Stop {
    fn reason(&self) -> &'static str {
        match self {
            Stop::Duration => "duration",
            Stop::Steady(_) => "steady",
            Stop::MaxSteps => "max_steps",
            Stop::Interrupted => "interrupted",
            Stop::Guard(_) => "guard",
        }
    }
    /// A pause: the run continues with `--resume` from the checkpoint written now.
    fn is_pause(&self) -> bool {
        matches!(self, Stop::MaxSteps | Stop::Interrupted)
    }
    fn describe(&self, total: u64) -> String {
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

/// A run in progress.
struct Sim {
    cfg: Config,
    out: PathBuf,
    p: Particles,
    scene: Scene,
    integ: Box<dyn Integrator>,
    prog: Progress,
    dt_crit: f64,
    total: u64,
    /// State at the last passed guard check.
    last_good: Particles,
    last_good_step: u64,
    last_good_time: f64,
    written: Vec<String>,
}

impl Sim {
    fn dt(&self) -> f64 {
        self.cfg.restructuring.dt
    }

    /// Step of time-series sample `k`, at the end of an outer step.
    fn sample_at(&self, k: u64) -> u64 {
        let outer = u64::from(self.cfg.restructuring.slow_every);
        outer_sample_step(k, self.cfg.output.samples, self.total, outer)
    }

    fn morph(&self) -> Result<Morph, CliError> {
        outputs::morphology(&self.p.pos, &self.p.radius, self.cfg.analysis.neighbor_gap).map_err(
            |e| CliError::runtime(format!("morphology at step {}: {e}", self.scene.state.step)),
        )
    }

    fn row(&self, morph: Morph) -> Row {
        Row {
            t: self.scene.state.step as f64 * self.dt(),
            morph,
            kinetic_energy: self.p.kinetic_translational() + self.p.kinetic_rotational(),
            bonds: self.scene.state.bonds.len(),
            contacts: self.scene.contact_count(),
        }
    }

    fn write(&mut self, name: &str, bytes: &[u8]) -> Result<(), CliError> {
        write_atomic(&self.out.join(name), bytes).map_err(|e| CliError::runtime(e.to_string()))?;
        if !self.written.iter().any(|w| w == name) {
            self.written.push(name.to_string());
        }
        Ok(())
    }

    fn likely_cause(&self) -> String {
        let dt = self.dt();
        if dt > self.dt_crit {
            format!(
                "likely cause: the time step dt = {dt:e} s exceeds the critical time step {:e} s (accepted with --force), \
                 so the integration is unstable; use dt <= {:e} s",
                self.dt_crit, self.dt_crit
            )
        } else {
            format!(
                "likely cause: the forces are too strong for the time step (dt = {dt:e} s, critical {:e} s) or a force parameter is out of range (capillary.psi, vdw.hamaker_particle, stiffnesses); \
                 reduce dt or check the parameters",
                self.dt_crit
            )
        }
    }

    /// The runtime guard: finite values, speeds and overlaps within bounds.
    fn guard(&mut self) -> Result<(), String> {
        let (step, t) = (
            self.scene.state.step,
            self.scene.state.step as f64 * self.dt(),
        );
        if let Err(e) = self.scene.check_finite(&self.p) {
            return Err(format!("guard: {e}; {}", self.likely_cause()));
        }
        let g = &self.cfg.guard;
        let mut worst = (0.0f64, 0usize, "speed");
        for i in 0..self.p.len() {
            let v = self.p.vel[i].norm();
            let w = self.p.omega[i].norm() * self.p.radius[i];
            if v > worst.0 {
                worst = (v, i, "speed");
            }
            if w > worst.0 {
                worst = (w, i, "surface speed of rotation");
            }
        }
        if worst.0 > g.max_speed {
            return Err(format!(
                "guard: particle {} has a {} of {:e} m/s at step {step} (t = {t:e} s), beyond the physical bound guard.max_speed = {:e} m/s; {}",
                worst.1,
                worst.2,
                worst.0,
                g.max_speed,
                self.likely_cause()
            ));
        }
        let (frac, i, j, ov) = max_overlap(
            &self.p.pos,
            &self.p.radius,
            &self.scene.state.neighbors.pairs,
        );
        if frac > g.max_overlap {
            return Err(format!(
                "guard: particles {i} and {j} overlap by {ov:e} m ({frac:.3} of the smaller radius) at step {step} (t = {t:e} s), \
                 beyond the physical bound guard.max_overlap = {}; {}",
                g.max_overlap,
                self.likely_cause()
            ));
        }
        self.last_good.clone_from(&self.p);
        self.last_good_step = step;
        self.last_good_time = t;
        Ok(())
    }

    /// The cheap part of the guard, run after every step: speeds within the
    /// bound and finite forces. A blow-up grows by orders of magnitude per
    /// step; catching it here keeps non-finite positions out of the next
    /// step (the neighbour-list build does not terminate on them).
    fn quick_ok(&self) -> bool {
        let v2 = self.cfg.guard.max_speed * self.cfg.guard.max_speed;
        let p = &self.p;
        (0..p.len()).all(|i| {
            p.vel[i].norm_squared() <= v2
                && p.omega[i].norm_squared() * (p.radius[i] * p.radius[i]) <= v2
                && p.force[i].iter().all(|c| c.is_finite())
                && p.torque[i].iter().all(|c| c.is_finite())
        })
    }

    fn snapshot(&mut self) -> Result<(), CliError> {
        let step = self.scene.state.step;
        if self
            .prog
            .snapshots
            .last()
            .is_some_and(|s| s.file.contains(&format!("{step:010}")))
        {
            return Ok(());
        }
        std::fs::create_dir_all(self.out.join("vtk")).map_err(|e| {
            CliError::runtime(format!("cannot create {}/vtk: {e}", self.out.display()))
        })?;
        let file = format!("vtk/step_{step:010}.vtp");
        let text = outputs::vtp(&self.p, &self.scene.state.bonds.pairs);
        write_atomic(&self.out.join(&file), text.as_bytes())
            .map_err(|e| CliError::runtime(e.to_string()))?;
        self.prog.snapshots.push(Snapshot {
            t: step as f64 * self.dt(),
            file,
        });
        let index = outputs::pvd(&self.prog.snapshots);
        self.write("restructure.pvd", index.as_bytes())
    }

    fn checkpoint(&mut self, wall_now: f64) -> Result<(), CliError> {
        let mut prog = self.prog.clone();
        prog.wall_seconds = wall_now;
        let ck = Checkpoint {
            config_toml: self.cfg.to_toml(),
            particles: self.p.clone(),
            scene: self.scene.state.clone(),
            progress: prog,
        };
        let bytes = checkpoint::encode(&ck).map_err(CliError::runtime)?;
        self.write(checkpoint::FILE, &bytes)
    }

    /// Record the samples due at the current step; returns a steady-state stop if reached.
    fn sample_if_due(&mut self) -> Result<Option<Stop>, CliError> {
        let samples = self.cfg.output.samples;
        let step = self.scene.state.step;
        let k = self.prog.next_sample;
        if k > samples || self.sample_at(k) != step {
            return Ok(None);
        }
        let m = self.morph()?;
        let row = self.row(m);
        self.prog.rows.push(row);
        while self.prog.next_sample <= samples && self.sample_at(self.prog.next_sample) <= step {
            self.prog.next_sample += 1;
        }
        Ok(self.steady_check())
    }

    fn steady_check(&self) -> Option<Stop> {
        let s = &self.cfg.steady;
        let last = self.prog.rows.last()?;
        if !s.enabled || last.t < s.window {
            return None;
        }
        let from = last.t - s.window * (1.0 + 1e-9);
        let win: Vec<&Row> = self.prog.rows.iter().filter(|r| r.t >= from).collect();
        if win.len() < 3 {
            return None;
        }
        let spread = |f: fn(&Row) -> f64| {
            let (lo, hi) = win
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), r| {
                    (a.min(f(r)), b.max(f(r)))
                });
            hi - lo
        };
        let dc = spread(|r| r.morph.coordination_number);
        let dx = spread(|r| r.morph.convexity_3d);
        (dc <= s.coordination_tolerance && dx <= s.convexity_tolerance).then(|| {
            Stop::Steady(format!(
                "steady at t = {:e} s: over the last {:e} s the coordination number changed by {dc:.4} (tolerance {}) \
                 and the 3D convexity by {dx:.5} (tolerance {})",
                last.t, s.window, s.coordination_tolerance, s.convexity_tolerance
            ))
        })
    }

    /// Step until a stop condition; observers run after each step.
    fn advance(
        &mut self,
        opts: &RunOptions,
        wall0: Instant,
        bar: &indicatif::ProgressBar,
    ) -> Result<(Stop, u64), CliError> {
        // The bar may be shared by an ensemble: it only ever advances by the steps taken.
        let mut reported = self.scene.state.step;
        let result = self.advance_counted(opts, wall0, bar, &mut reported);
        bar.inc(self.scene.state.step - reported);
        result
    }

    /// [`Sim::advance`], with `reported` the steps already added to `bar`.
    // `u64::is_multiple_of` needs Rust 1.87; the workspace supports 1.85.
    #[allow(unknown_lints, clippy::manual_is_multiple_of)]
    fn advance_counted(
        &mut self,
        opts: &RunOptions,
        wall0: Instant,
        bar: &indicatif::ProgressBar,
        reported: &mut u64,
    ) -> Result<(Stop, u64), CliError> {
        let start_step = self.scene.state.step;
        let c = self.cfg.output.clone();
        let every = self.cfg.guard.every;
        let dt = self.dt();
        let outer = u64::from(self.cfg.restructuring.slow_every);
        while self.scene.state.step < self.total {
            // A pause waits for the end of an outer step, where the state is
            // the scheme's (and a checkpoint of it resumes to the same bits).
            let pause = if !self.scene.state.step.is_multiple_of(outer) {
                None
            } else if crate::interrupt::requested() {
                Some(Stop::Interrupted)
            } else {
                opts.max_steps
                    .filter(|&m| self.scene.state.step - start_step >= m)
                    .map(|_| Stop::MaxSteps)
            };
            if let Some(stop) = pause {
                if let Err(msg) = self.guard() {
                    return Ok((Stop::Guard(msg), self.scene.state.step - start_step));
                }
                return Ok((stop, self.scene.state.step - start_step));
            }
            self.integ
                .step(&mut self.p, &mut self.scene, dt)
                .map_err(|e| CliError::runtime(e.to_string()))?;
            let step = self.scene.state.step;
            let k = self.prog.next_sample;
            let sample_due = k <= c.samples && self.sample_at(k) == step;
            let vtk_due = c.vtk_every > 0 && (step % c.vtk_every == 0 || step == self.total);
            let ck_due = c.checkpoint_every > 0 && step % c.checkpoint_every == 0;
            if !self.quick_ok()
                || step % every == 0
                || sample_due
                || vtk_due
                || ck_due
                || step == self.total
            {
                if let Err(msg) = self.guard() {
                    return Ok((Stop::Guard(msg), step - start_step));
                }
            }
            if sample_due {
                if let Some(stop) = self.sample_if_due()? {
                    if c.vtk_every > 0 {
                        self.snapshot()?;
                    }
                    return Ok((stop, step - start_step));
                }
            }
            if vtk_due {
                self.snapshot()?;
            }
            if ck_due {
                let wall = self.prog.wall_seconds + wall0.elapsed().as_secs_f64();
                self.checkpoint(wall)?;
            }
            if step % 512 == 0 {
                bar.inc(step - *reported);
                *reported = step;
            }
        }
        Ok((Stop::Duration, self.scene.state.step - start_step))
    }

    /// Write the outputs of a stopped run; for a guard stop, the last good state.
    fn finish(
        &mut self,
        stop: &Stop,
        steps_now: u64,
        wall_now: f64,
        wall_total: f64,
    ) -> Result<Morph, CliError> {
        let step = self.scene.state.step;
        let guard = matches!(stop, Stop::Guard(_));
        let final_morph = if guard {
            outputs::morphology(
                &self.last_good.pos,
                &self.last_good.radius,
                self.cfg.analysis.neighbor_gap,
            )
            .map_err(CliError::runtime)?
        } else {
            // A pause between samples adds no row: the resumed run keeps the schedule.
            self.morph()?
        };
        let ts = outputs::timeseries_csv(&self.prog.rows);
        self.write("timeseries.csv", ts.as_bytes())?;
        if guard {
            let csv = analysis::io::write_csv(&self.last_good.pos, &self.last_good.radius);
            self.write("last_good.csv", csv.as_bytes())?;
            let vtp = outputs::vtp(&self.last_good, &self.scene.state.bonds.pairs);
            self.write("last_good.vtp", vtp.as_bytes())?;
        } else {
            let csv = analysis::io::write_csv(&self.p.pos, &self.p.radius);
            self.write("final.csv", csv.as_bytes())?;
            // The final state gets a snapshot; a pause does not (the resumed run must match a straight one).
            if self.cfg.output.vtk_every > 0 && !stop.is_pause() {
                self.snapshot()?;
            }
        }
        // A paused run needs its checkpoint; so does a completed one that left an
        // earlier checkpoint behind, or a later --resume would repeat its tail.
        let stale = matches!(stop, Stop::Duration) && self.out.join(checkpoint::FILE).is_file();
        if stop.is_pause() || stale {
            self.checkpoint(wall_total)?;
        }
        if self.cfg.output.plot && !self.prog.rows.is_empty() {
            let png = outputs::plot_png(&self.prog.rows, true)
                .map_err(|e| CliError::runtime(format!("cannot draw the plot: {e}")))?;
            self.write("plot.png", &png)?;
        }
        let parameters: serde_json::Value =
            serde_json::to_value(&self.cfg).map_err(|e| CliError::runtime(e.to_string()))?;
        let (stop_step, stop_time) = if guard {
            (self.last_good_step, self.last_good_time)
        } else {
            (step, step as f64 * self.dt())
        };
        let summary = serde_json::json!({
            "scene": "restructure",
            "steps": step,
            "simulated_time": step as f64 * self.dt(),
            "steps_this_invocation": steps_now,
            "wall_seconds": wall_total,
            "steps_per_second": if wall_now > 0.0 { steps_now as f64 / wall_now } else { 0.0 },
            "simd": dem_core::simd::tier().name(),
            "integrator": self.integ.name(),
            "slow_every": self.cfg.restructuring.slow_every,
            "particles": self.p.len(),
            "necks": self.prog.necks,
            "neck_candidates": self.prog.neck_candidates,
            "dt": self.dt(),
            "critical_dt": self.dt_crit,
            "forced": self.prog.forced,
            "aggregate": { "source": self.prog.source.kind, "detail": self.prog.source.detail },
            "stop": {
                "reason": stop.reason(),
                "message": stop.describe(self.total),
                "step": stop_step,
                "time": stop_time,
                "complete": matches!(stop, Stop::Duration | Stop::Steady(_)),
            },
            "initial": self.prog.initial,
            "final": final_morph,
            "parameters": parameters,
        });
        let text = serde_json::to_string_pretty(&summary)
            .map_err(|e| CliError::runtime(e.to_string()))?
            + "\n";
        self.write("summary.json", text.as_bytes())?;
        Ok(final_morph)
    }
}

/// ChaCha stream of the start jitter (the generator and the neck choice use their own).
const JITTER_STREAM: u64 = 0x6a69_7474_6572;

/// Move each particle by a random vector uniform in the ball of radius
/// `fraction` times its radius, from the seeded stream [`JITTER_STREAM`].
fn jitter(pos: &mut [dem_core::Vec3], radii: &[f64], fraction: f64, seed: u64) {
    use rand::{Rng, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(JITTER_STREAM);
    for (x, r) in pos.iter_mut().zip(radii) {
        let u = loop {
            let u = dem_core::Vec3::new(
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
            );
            if u.norm_squared() <= 1.0 {
                break u;
            }
        };
        *x += u * (fraction * r);
    }
}

/// Start a new run of `cfg` writing into `out` (created here, after every check passed).
pub fn start(cfg: Config, out: &Path, opts: &RunOptions) -> Result<(), CliError> {
    let mut st = load_aggregate(&cfg)?;
    let j = cfg.restructuring.jitter;
    if j > 0.0 {
        jitter(&mut st.pos, &st.radii, j, cfg.restructuring.seed);
        st.source.detail += &format!(
            ", jittered by up to {j} r (seed {})",
            cfg.restructuring.seed
        );
    }
    let mut p = Particles::new(st.pos, st.radii, cfg.particle.density, cfg.particle.inertia)
        .map_err(|e| CliError::usage(format!("invalid aggregate: {e}")))?;
    // Orientations feed only the VTK snapshots.
    p.track_orientations(cfg.output.vtk_every > 0);
    let rule = NeckRule {
        fraction: cfg.restructuring.necking,
        d_crit: cfg.bond.d_crit,
        acyclic: cfg.bond.acyclic,
        seed: cfg.neck_seed(),
    };
    let (necks, candidates) = select_necks(&p.pos, &p.radius, &rule)
        .map_err(|e| CliError::usage(format!("invalid parameter {e}")))?;
    let bonds = BondList::from_pairs(&necks, &p.pos).map_err(|e| CliError::usage(e.to_string()))?;
    let scene = build_scene(&cfg, bonds, &p)?;
    let dt_crit = scene.critical_dt(&p, &VelocityVerlet);
    if opts.log {
        eprintln!(
        "restructure: {} particle{} ({}), {} neck{} of {} candidate pair{} (necking {}), {} steps of dt = {:e} s\n\
         restructure: critical dt = {:e} s for velocity Verlet (stiffest spring-dashpot, lightest particle, bond network, \
         up to 12 contacts per particle; {:e} s for one undamped spring pair)",
        p.len(),
        crate::output::plural(p.len()),
        st.source.detail,
        necks.len(),
        crate::output::plural(necks.len()),
        candidates,
        crate::output::plural(candidates),
        cfg.restructuring.necking,
        cfg.total_steps(),
        cfg.restructuring.dt,
        dt_crit,
        spring_critical_dt(&scene, &p),
    );
    }
    check_dt(&scene, &p, cfg.restructuring.dt, opts.force)?;
    let integ = integrator(&cfg, &scene, &p, opts.force)?;
    slow_every_note(&cfg, opts);
    // Overlaps in the input beyond the guard's bound would stop the run at once: say so now.
    let all_pairs = contact_models_pairs(&p);
    let (frac, i, j, _) = max_overlap(&p.pos, &p.radius, &all_pairs);
    if frac > cfg.guard.max_overlap {
        return Err(CliError::usage(format!(
            "the aggregate's particles {i} and {j} overlap by {frac:.3} of the smaller radius, beyond guard.max_overlap = {}",
            cfg.guard.max_overlap
        )));
    }
    std::fs::create_dir_all(out)
        .map_err(|e| CliError::usage(format!("cannot create {}: {e}", out.display())))?;
    let initial = outputs::morphology(&p.pos, &p.radius, cfg.analysis.neighbor_gap)
        .map_err(|e| CliError::usage(format!("invalid aggregate: {e}")))?;
    let prog = Progress {
        rows: Vec::new(),
        initial,
        next_sample: 0,
        snapshots: Vec::new(),
        wall_seconds: 0.0,
        neck_candidates: candidates,
        necks: necks.len(),
        source: st.source,
        forced: cfg.restructuring.dt > dt_crit,
    };
    let total = cfg.total_steps();
    let mut sim = Sim {
        last_good: p.clone(),
        last_good_step: 0,
        last_good_time: 0.0,
        cfg,
        out: out.to_path_buf(),
        p,
        scene,
        integ,
        prog,
        dt_crit,
        total,
        written: Vec::new(),
    };
    let toml = sim.cfg.to_toml();
    sim.write("config.toml", toml.as_bytes())?;
    let csv = analysis::io::write_csv(&sim.p.pos, &sim.p.radius);
    sim.write("initial.csv", csv.as_bytes())?;
    sim.scene.ensure_forces(&mut sim.p);
    let row = sim.row(initial);
    sim.prog.rows.push(row);
    while sim.prog.next_sample <= sim.cfg.output.samples && sim.sample_at(sim.prog.next_sample) == 0
    {
        sim.prog.next_sample += 1;
    }
    if sim.cfg.output.vtk_every > 0 {
        sim.snapshot()?;
    }
    drive(sim, opts)
}

/// All pairs within touching distance plus the guard bound (for the input check).
fn contact_models_pairs(p: &Particles) -> Vec<[u32; 2]> {
    let mut nl = dem_core::NeighborList::new(2.0 * p.max_radius() * 1.0001, 0.0, 1);
    nl.build(&p.pos);
    nl.pairs
}

/// Continue the run saved in `dir`.
pub fn resume(ck: Checkpoint, dir: &Path, opts: &RunOptions) -> Result<(), CliError> {
    let name = dir.join(checkpoint::FILE);
    let cfg: Config = toml::from_str(&ck.config_toml).map_err(|e| {
        CliError::usage(format!(
            "{}: configuration inside the checkpoint is invalid: {e}",
            name.display()
        ))
    })?;
    let cfg = cfg
        .resolve()
        .map_err(|e| CliError::usage(format!("{}: {e}", name.display())))?;
    // A checkpoint copied in from another run would write its outputs next
    // to this run's config.toml and initial.csv.
    let here = dir.join("config.toml");
    if !here.exists() && dir.join("initial.csv").exists() {
        return Err(CliError::usage(format!(
            "{}: {} is missing, so the checkpoint cannot be matched to the run whose \
             initial.csv is there; restore it (`--resume {} --print-config` prints the \
             checkpoint's own)",
            name.display(),
            here.display(),
            dir.display()
        )));
    }
    if let Ok(text) = std::fs::read_to_string(&here) {
        let same = toml::from_str::<Config>(&text)
            .ok()
            .and_then(|c| c.resolve().ok())
            .is_some_and(|c| c == cfg);
        if !same {
            return Err(CliError::usage(format!(
                "{}: the checkpoint belongs to another run: its configuration differs from {} \
                 (was it copied from another directory?)",
                name.display(),
                here.display()
            )));
        }
    }
    let p = ck.particles;
    let damaged =
        |e: String| CliError::usage(format!("{}: damaged checkpoint: {e}", name.display()));
    p.check().map_err(|e| damaged(e.to_string()))?;
    // The bounds a file's aggregate must meet (a forged or damaged state
    // with a stray coordinate would otherwise run, or stall the analysis).
    analysis::io::check_spread(&p.pos, &p.radius).map_err(|(_, e)| damaged(e.to_string()))?;
    let mut scene = build_scene(&cfg, ck.scene.bonds.clone(), &p)?;
    scene
        .restore(ck.scene, &p)
        .map_err(|e| damaged(e.to_string()))?;
    let dt_crit = scene.critical_dt(&p, &VelocityVerlet);
    let total = cfg.total_steps();
    if opts.log {
        eprintln!(
            "restructure: resuming {} at step {} of {} (t = {:e} s), dt = {:e} s, critical dt = {:e} s",
            dir.display(),
            scene.state.step,
            total,
            scene.state.step as f64 * cfg.restructuring.dt,
            cfg.restructuring.dt,
            dt_crit
        );
    }
    check_dt(
        &scene,
        &p,
        cfg.restructuring.dt,
        opts.force || ck.progress.forced,
    )?;
    let integ = integrator(&cfg, &scene, &p, opts.force || ck.progress.forced)?;
    slow_every_note(&cfg, opts);
    if scene.state.step >= total {
        return Err(CliError::usage(format!(
            "{}: the run is already complete ({} of {} steps)",
            dir.display(),
            scene.state.step,
            total
        )));
    }
    let sim = Sim {
        last_good: p.clone(),
        last_good_step: scene.state.step,
        last_good_time: scene.state.step as f64 * cfg.restructuring.dt,
        cfg,
        out: dir.to_path_buf(),
        p,
        scene,
        integ,
        prog: ck.progress,
        dt_crit,
        total,
        written: Vec::new(),
    };
    drive(sim, opts)
}

/// A bar over `len` steps from `pos` with an ETA, on stderr (drawn only on a
/// terminal), followed by its message when `message`; hidden unless `show`.
pub(super) fn step_bar(show: bool, len: u64, pos: u64, message: bool) -> indicatif::ProgressBar {
    if !show {
        return indicatif::ProgressBar::hidden();
    }
    let b = indicatif::ProgressBar::with_draw_target(
        Some(len),
        indicatif::ProgressDrawTarget::stderr(),
    );
    let template = if message {
        "{elapsed_precise} [{wide_bar}] {pos}/{len} steps, {per_sec}, ETA {eta}, {msg}"
    } else {
        "{elapsed_precise} [{wide_bar}] {pos}/{len} steps, {per_sec}, ETA {eta}"
    };
    b.set_style(
        indicatif::ProgressStyle::with_template(template)
            .expect("valid progress template")
            .progress_chars("=> "),
    );
    b.set_position(pos);
    b.reset_eta();
    b
}

fn drive(mut sim: Sim, opts: &RunOptions) -> Result<(), CliError> {
    let bar = match &opts.shared_bar {
        Some(b) => b.clone(),
        None => step_bar(opts.progress, sim.total, sim.scene.state.step, false),
    };
    let wall0 = Instant::now();
    let (stop, steps_now) = sim.advance(opts, wall0, &bar)?;
    if opts.shared_bar.is_none() {
        bar.finish_and_clear();
    }
    let wall_now = wall0.elapsed().as_secs_f64();
    let wall_total = sim.prog.wall_seconds + wall_now;
    let fin = sim.finish(&stop, steps_now, wall_now, wall_total)?;
    let i = sim.prog.initial;
    let step = sim.scene.state.step;
    let sps = if wall_now > 0.0 {
        steps_now as f64 / wall_now
    } else {
        0.0
    };
    let files = sim.written.join(", ");
    match &stop {
        Stop::Guard(msg) => Err(CliError::runtime(format!(
            "{msg}\nlast good state (step {}, t = {:e} s) written to {}; also wrote {} in {}",
            sim.last_good_step,
            sim.last_good_time,
            sim.out.join("last_good.csv").display(),
            files,
            sim.out.display()
        ))),
        _ if !opts.log => Ok(()),
        stop => {
            println!(
                "restructure: stopped at step {step} (t = {:e} s): {}\n  coordination number {:.3} -> {:.3}, 3D convexity {:.3} -> {:.3}, 2D convexity {:.3} -> {:.3}, Rg {:.3e} -> {:.3e} m\n  {steps_now} steps in {wall_now:.1} s ({sps:.0} steps/s)\nwrote {files} in {}",
                step as f64 * sim.dt(),
                stop.describe(sim.total),
                i.coordination_number,
                fin.coordination_number,
                i.convexity_3d,
                fin.convexity_3d,
                i.convexity_2d,
                fin.convexity_2d,
                i.radius_of_gyration,
                fin.radius_of_gyration,
                sim.out.display()
            );
            if *stop == Stop::Interrupted {
                return Err(CliError::with_code(
                    format!(
                        "interrupted at step {step}; continue with soot restructure --resume {}",
                        sim.out.display()
                    ),
                    crate::interrupt::EXIT_CODE,
                ));
            }
            Ok(())
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn samples_cover_the_run_evenly() {
        assert_eq!(sample_step(0, 200, 1000), 0);
        assert_eq!(sample_step(200, 200, 1000), 1000);
        assert_eq!(sample_step(1, 200, 1000), 5);
        // Fewer steps than samples: monotone, ends at the last step.
        let s: Vec<u64> = (0..=10).map(|k| sample_step(k, 10, 3)).collect();
        assert!(s.windows(2).all(|w| w[0] <= w[1]));
        assert_eq!(*s.last().unwrap(), 3);
    }

    #[test]
    fn jitter_is_seeded_bounded_and_uniform_in_the_ball() {
        let n = 4000;
        let radii: Vec<f64> = (0..n).map(|k| 1e-8 * (1.0 + (k % 3) as f64)).collect();
        let at = |seed| {
            let mut pos = vec![dem_core::Vec3::new(1e-7, -2e-7, 3e-7); n];
            jitter(&mut pos, &radii, 1e-3, seed);
            pos
        };
        let (a, b) = (at(5), at(6));
        assert_eq!(a, at(5));
        assert_ne!(a, b);
        let rel: Vec<f64> = a
            .iter()
            .zip(&radii)
            .map(|(x, r)| (x - dem_core::Vec3::new(1e-7, -2e-7, 3e-7)).norm() / (1e-3 * r))
            .collect();
        assert!(rel.iter().all(|&u| u <= 1.0 + 1e-9));
        // Uniform in the unit ball: E|u| = 3/4, sd 0.19, so the mean of 4000 is within 0.02.
        let mean = rel.iter().sum::<f64>() / n as f64;
        assert!((mean - 0.75).abs() < 0.02, "{mean}");
    }

    #[test]
    fn paper_scene_needs_no_bond_model_without_necks() {
        let cfg = Config::default();
        let m = build_models(&cfg, false).unwrap();
        let names: Vec<_> = m.iter().map(|m| m.name()).collect();
        assert!(!names.contains(&"bond"), "{names:?}");
        assert_eq!(build_models(&cfg, true).unwrap().len(), names.len() + 1);
    }

    /// Two of the paper's particles, touching, along x.
    fn touching_pair() -> Particles {
        Particles::new(
            vec![
                dem_core::Vec3::zeros(),
                dem_core::Vec3::new(28e-9, 0.0, 0.0),
            ],
            vec![14e-9; 2],
            1700.0,
            dem_core::Inertia::Solid,
        )
        .unwrap()
    }

    #[test]
    fn critical_dt_of_the_paper_scene_admits_the_paper_dt() {
        let cfg = Config::default();
        let p = touching_pair();
        let scene = |pairs: &[[u32; 2]]| {
            build_scene(&cfg, BondList::from_pairs(pairs, &p.pos).unwrap(), &p).unwrap()
        };
        let (bonded, free) = (scene(&[[0, 1]]), scene(&[]));
        let springs = spring_critical_dt(&bonded, &p);
        let with_bonds = bonded.critical_dt(&p, &VelocityVerlet);
        let without = free.critical_dt(&p, &VelocityVerlet);
        assert!(
            with_bonds > cfg.restructuring.dt && with_bonds <= springs,
            "{with_bonds:e} vs {springs:e}"
        );
        assert!(without > with_bonds && without < 2e-12, "{without:e}");
        assert_eq!(check_dt(&bonded, &p, 1e-15, false).unwrap(), with_bonds);
        let e = check_dt(&bonded, &p, 1e-9, false).unwrap_err().to_string();
        assert!(
            e.contains("dt = 1e-9 s")
                && e.contains(&format!("--dt {:e} or smaller", floor2(with_bonds))),
            "{e}"
        );
        assert!(floor2(1.954781e-14) <= 1.954781e-14 && floor2(1.954781e-14) >= 1.9e-14);
        assert_eq!(format!("{:e}", floor2(1.954781e-14)), "1.9e-14");
        assert_eq!(check_dt(&bonded, &p, 1e-9, true).unwrap(), with_bonds);
        assert!(check_dt(&bonded, &p, f64::NAN, true).is_err());
    }
}
