//! The run itself: from a [`Setup`] (or a checkpoint) through the time loop
//! to the files of its directory.

use super::checkpoint::{self, Checkpoint, Progress};
use super::{
    integrator_label, spring_critical_dt, Recipe, RunOptions, RunReport, SceneConfig, Setup, Stop,
    View,
};
use crate::files::{plural, write_atomic};
use crate::output::{self, Morph, Snapshot};
use crate::SceneError;
use dem_core::{CoreError, Integrator, Particles, Scene};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// `x` rounded down to two significant digits (a safe value to suggest).
pub(crate) fn floor2(x: f64) -> f64 {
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

/// Smallest critical time step a run may have, s: a millionth of the paper's
/// limit (about 1.5e-13 s) and 1e7 times below any step a run of this
/// program has used; below it a stiffness, the density or the radii are out
/// of range.
const MIN_CRITICAL_DT: f64 = 1e-20;

/// The critical time step of `integrator` for `scene` (dem-core's damping-
/// and network-aware estimate), or an input error suggesting a safe dt when
/// `dt` exceeds it and `force` is off.
pub(crate) fn check_dt(
    scene: &Scene,
    p: &Particles,
    integrator: &dyn Integrator,
    section: &str,
    dt: f64,
    force: bool,
) -> Result<f64, SceneError> {
    let checked = scene.check_time_step(p, integrator, dt);
    let critical = match &checked {
        Ok(c) | Err(CoreError::TimeStepTooLarge { critical: c, .. }) => *c,
        Err(e) => return Err(SceneError::input(format!("{section}.{e}"))),
    };
    // A limit below any usable step means parameters out of range (springs
    // far too stiff for the particles' mass), not a dt to suggest. NaN
    // counts as below too.
    if critical.is_nan() || critical < MIN_CRITICAL_DT {
        let k = scene.stiffness();
        let stiffest = k.normal.max(k.tangential).max(k.rolling).max(k.torsion);
        let lightest = p.mass.iter().copied().fold(f64::INFINITY, f64::min);
        return Err(SceneError::input(format!(
            "the critical time step is {critical:e} s, below {MIN_CRITICAL_DT:e} s: no time step \
             can integrate these springs (stiffest {stiffest:e} N/m) on these particles (lightest \
             {lightest:e} kg); check the stiffnesses ([friction], [bond]) and particle.density \
             and the radii"
        )));
    }
    match checked {
        Err(e) if !force => Err(SceneError::input(format!(
            "{e}; use --dt {:e} or smaller (or --force to run anyway)",
            floor2(critical)
        ))),
        _ => Ok(critical),
    }
}

/// Largest overlap of listed pairs as a fraction of the smaller radius, with the pair.
pub fn max_overlap(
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

/// All pairs of `p` within touching distance (centre distance below the
/// largest diameter, plus 1e-4 of it).
pub fn touching_pairs(p: &Particles) -> Vec<[u32; 2]> {
    let mut nl = dem_core::NeighborList::new(2.0 * p.max_radius() * 1.0001, 0.0, 1);
    nl.build(&p.pos);
    nl.pairs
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

/// A run in progress.
struct Sim<R: Recipe> {
    cfg: R::Config,
    out: PathBuf,
    p: Particles,
    scene: Scene,
    state: R::State,
    integ: Box<dyn Integrator>,
    prog: Progress<R::Row>,
    dt_crit: f64,
    total: u64,
    /// State at the last passed guard check.
    last_good: Particles,
    last_good_step: u64,
    last_good_time: f64,
    written: Vec<String>,
}

impl<R: Recipe> Sim<R> {
    fn dt(&self) -> f64 {
        self.cfg.dt()
    }

    fn view(&self) -> View<'_, R> {
        View {
            cfg: &self.cfg,
            p: &self.p,
            scene: &self.scene,
            state: &self.state,
            rows: &self.prog.rows,
            initial: &self.prog.initial,
            step: self.scene.state.step,
        }
    }

    /// Step of time-series sample `k`, at the end of an outer step.
    fn sample_at(&self, k: u64) -> u64 {
        let outer = self.cfg.outer_steps();
        outer_sample_step(k, self.cfg.output().samples, self.total, outer)
    }

    fn morph(&self) -> Result<Morph, SceneError> {
        output::morphology(
            &self.p.pos,
            &self.p.radius,
            self.cfg.analysis().neighbor_gap,
        )
        .map_err(|e| {
            SceneError::runtime(format!("morphology at step {}: {e}", self.scene.state.step))
        })
    }

    fn write(&mut self, name: &str, bytes: &[u8]) -> Result<(), SceneError> {
        write_atomic(&self.out.join(name), bytes)
            .map_err(|e| SceneError::runtime(e.to_string()))?;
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
                "likely cause: the forces are too strong for the time step (dt = {dt:e} s, critical {:e} s) or a force parameter is out of range ({}); \
                 reduce dt or check the parameters",
                self.dt_crit,
                R::FORCE_PARAMETERS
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
        let g = self.cfg.guard();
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
        if let Err(m) = R::guard(&self.view()) {
            return Err(format!(
                "guard: {m} at step {step} (t = {t:e} s); {}",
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
    ///
    /// One pass without branches, which vectorises: the largest squared
    /// speed (translation and surface speed of rotation), and the sum of
    /// every force and torque component, which is finite if each of them
    /// is (a sum that overflows only calls the full guard early).
    fn quick_ok(&self) -> bool {
        let vmax = self.cfg.guard().max_speed;
        let p = &self.p;
        let n = p.len();
        let (vel, omega, radius) = (&p.vel[..n], &p.omega[..n], &p.radius[..n]);
        let (force, torque) = (&p.force[..n], &p.torque[..n]);
        let (mut v2, mut sum) = (0.0f64, 0.0f64);
        for i in 0..n {
            let w2 = omega[i].norm_squared() * (radius[i] * radius[i]);
            v2 = v2.max(vel[i].norm_squared()).max(w2);
            // A NaN or infinite component anywhere makes the sum so (max skips NaN).
            let (v, w, f, t) = (vel[i], omega[i], force[i], torque[i]);
            sum +=
                ((v.x + v.y + v.z) + (w.x + w.y + w.z)) + ((f.x + f.y + f.z) + (t.x + t.y + t.z));
        }
        v2 <= vmax * vmax && sum.is_finite()
    }

    fn snapshot(&mut self) -> Result<(), SceneError> {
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
            SceneError::runtime(format!("cannot create {}/vtk: {e}", self.out.display()))
        })?;
        let file = format!("vtk/step_{step:010}.vtp");
        let text = output::vtp(&self.p, &self.scene.state.bonds.pairs);
        write_atomic(&self.out.join(&file), text.as_bytes())
            .map_err(|e| SceneError::runtime(e.to_string()))?;
        let t = step as f64 * self.dt();
        let mut parts = Vec::new();
        for (stem, doc) in R::vtk_parts(&self.view()) {
            let part = format!("vtk/{stem}_{step:010}.vtp");
            write_atomic(&self.out.join(&part), doc.as_bytes())
                .map_err(|e| SceneError::runtime(e.to_string()))?;
            parts.push(Snapshot { t, file: part });
        }
        self.prog.snapshots.push(Snapshot { t, file });
        self.prog.snapshots.extend(parts);
        let index = output::pvd(&self.prog.snapshots);
        self.write(&format!("{}.pvd", R::NAME), index.as_bytes())
    }

    fn checkpoint(&mut self, wall_now: f64) -> Result<(), SceneError> {
        let mut prog = self.prog.clone();
        prog.wall_seconds = wall_now;
        R::sync_state(&mut self.state, &self.scene);
        let ck = Checkpoint::<R> {
            config_toml: self.cfg.to_toml(),
            particles: self.p.clone(),
            scene: self.scene.state.clone(),
            progress: prog,
            state: self.state.clone(),
        };
        let bytes = checkpoint::encode(&ck).map_err(SceneError::runtime)?;
        self.write(checkpoint::FILE, &bytes)
    }

    /// Record the samples due at the current step; returns a steady-state stop if reached.
    fn sample_if_due(&mut self) -> Result<Option<Stop>, SceneError> {
        let samples = self.cfg.output().samples;
        let step = self.scene.state.step;
        let k = self.prog.next_sample;
        if k > samples || self.sample_at(k) != step {
            return Ok(None);
        }
        let m = self.morph()?;
        let row = R::row(&self.view(), m);
        self.prog.rows.push(row);
        while self.prog.next_sample <= samples && self.sample_at(self.prog.next_sample) <= step {
            self.prog.next_sample += 1;
        }
        Ok(R::steady(&self.view()).map(Stop::Steady))
    }

    /// Step until a stop condition; observers run after each step.
    fn advance(&mut self, opts: &RunOptions, wall0: Instant) -> Result<(Stop, u64), SceneError> {
        // Progress only ever advances by the steps taken (an ensemble's bar is shared).
        let mut reported = self.scene.state.step;
        let result = self.advance_counted(opts, wall0, &mut reported);
        opts.monitor.advance(self.scene.state.step - reported);
        result
    }

    /// [`Sim::advance`], with `reported` the steps already reported.
    fn advance_counted(
        &mut self,
        opts: &RunOptions,
        wall0: Instant,
        reported: &mut u64,
    ) -> Result<(Stop, u64), SceneError> {
        let start_step = self.scene.state.step;
        let c = self.cfg.output().clone();
        let every = self.cfg.guard().every;
        let dt = self.dt();
        let outer = self.cfg.outer_steps();
        // The step of the next sample, kept rather than recomputed each step.
        let due = |sim: &Self| {
            let k = sim.prog.next_sample;
            if k <= c.samples {
                sim.sample_at(k)
            } else {
                u64::MAX
            }
        };
        let mut next_due = due(self);
        while self.scene.state.step < self.total {
            // A pause waits for the end of an outer step, where the state is
            // the scheme's (and a checkpoint of it resumes to the same bits).
            let pause = if !self.scene.state.step.is_multiple_of(outer) {
                None
            } else if opts.pause.requested() {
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
                .map_err(|e| SceneError::runtime(e.to_string()))?;
            let step = self.scene.state.step;
            R::after_step(&self.cfg, &mut self.state, &self.p, &self.scene, step);
            let sample_due = step == next_due;
            let vtk_due =
                c.vtk_every > 0 && (step.is_multiple_of(c.vtk_every) || step == self.total);
            let ck_due = c.checkpoint_every > 0 && step.is_multiple_of(c.checkpoint_every);
            if !self.quick_ok()
                || step.is_multiple_of(every)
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
                let stop = self.sample_if_due()?;
                next_due = due(self);
                if let Some(stop) = stop {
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
            if step.is_multiple_of(512) {
                opts.monitor.advance(step - *reported);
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
    ) -> Result<(Morph, serde_json::Value), SceneError> {
        let step = self.scene.state.step;
        let guard = matches!(stop, Stop::Guard(_));
        let final_morph = if guard {
            output::morphology(
                &self.last_good.pos,
                &self.last_good.radius,
                self.cfg.analysis().neighbor_gap,
            )
            .map_err(SceneError::runtime)?
        } else {
            // A pause between samples adds no row: the resumed run keeps the schedule.
            self.morph()?
        };
        let ts = output::timeseries_csv(&self.prog.rows);
        self.write("timeseries.csv", ts.as_bytes())?;
        if guard {
            let csv = analysis::io::write_csv(&self.last_good.pos, &self.last_good.radius);
            self.write("last_good.csv", csv.as_bytes())?;
            let vtp = output::vtp(&self.last_good, &self.scene.state.bonds.pairs);
            self.write("last_good.vtp", vtp.as_bytes())?;
        } else {
            let csv = analysis::io::write_csv(&self.p.pos, &self.p.radius);
            self.write("final.csv", csv.as_bytes())?;
            // The final state gets a snapshot; a pause does not (the resumed run must match a straight one).
            if self.cfg.output().vtk_every > 0 && !stop.is_pause() {
                self.snapshot()?;
            }
        }
        for (name, bytes) in R::outputs(&self.view())? {
            self.write(&name, &bytes)?;
        }
        // A paused run needs its checkpoint; so does a completed one that left an
        // earlier checkpoint behind, or a later --resume would repeat its tail.
        let stale = matches!(stop, Stop::Duration) && self.out.join(checkpoint::FILE).is_file();
        if stop.is_pause() || stale {
            self.checkpoint(wall_total)?;
        }
        if self.cfg.output().plot && !self.prog.rows.is_empty() {
            let png = R::plot(&self.view())
                .map_err(|e| SceneError::runtime(format!("cannot draw the plot: {e}")))?;
            self.write("plot.png", &png)?;
        }
        let parameters: serde_json::Value =
            serde_json::to_value(&self.cfg).map_err(|e| SceneError::runtime(e.to_string()))?;
        let (stop_step, stop_time) = if guard {
            (self.last_good_step, self.last_good_time)
        } else {
            (step, step as f64 * self.dt())
        };
        let mut summary = serde_json::json!({
            "scene": R::NAME,
            "steps": step,
            "simulated_time": step as f64 * self.dt(),
            "steps_this_invocation": steps_now,
            "wall_seconds": wall_total,
            "steps_per_second": if wall_now > 0.0 { steps_now as f64 / wall_now } else { 0.0 },
            "simd": dem_core::simd::tier().name(),
            "integrator": self.integ.name(),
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
                "complete": stop.is_complete(),
            },
            "initial": self.prog.initial,
            "final": final_morph,
            "parameters": parameters,
        });
        if let serde_json::Value::Object(m) = &mut summary {
            m.extend(R::summary(&self.view()));
        }
        let text = serde_json::to_string_pretty(&summary)
            .map_err(|e| SceneError::runtime(e.to_string()))?
            + "\n";
        self.write("summary.json", text.as_bytes())?;
        Ok((final_morph, summary))
    }
}

/// Say `text` when the run logs.
fn say(opts: &RunOptions, text: &str) {
    if opts.log {
        opts.monitor.note(text);
    }
}

/// See [`super::start`].
pub(super) fn start<R: Recipe>(
    mut cfg: R::Config,
    out: &Path,
    opts: &RunOptions,
) -> Result<RunReport, SceneError> {
    let Setup {
        particles: mut p,
        scene,
        state,
        source,
        necks,
        neck_candidates,
        notes,
    } = R::setup(&cfg)?;
    let integ = R::integrator(&cfg)?;
    let dt_crit = scene.critical_dt(&p, integ.as_ref());
    cfg.settle_dt(dt_crit);
    say(
        opts,
        &format!(
            "{}: {} particle{} ({}), {} neck{} of {} candidate pair{} (necking {}), {} steps of dt = {:e} s\n\
             {}: critical dt = {:e} s for {} (stiffest spring-dashpot, lightest particle, bond network, \
             up to 12 contacts per particle; {:e} s for one undamped spring pair)",
            R::NAME,
            p.len(),
            plural(p.len()),
            source.detail,
            necks,
            plural(necks),
            neck_candidates,
            plural(neck_candidates),
            cfg.necking(),
            cfg.total_steps(),
            cfg.dt(),
            R::NAME,
            dt_crit,
            integrator_label(integ.as_ref()),
            spring_critical_dt(&scene, &p, integ.as_ref()),
        ),
    );
    for n in &notes {
        say(opts, &format!("{}: {n}", R::NAME));
    }
    check_dt(&scene, &p, integ.as_ref(), R::SECTION, cfg.dt(), opts.force)?;
    R::check_integrator(&cfg, integ.as_ref(), &scene, &p, opts.force)?;
    for n in R::notes(&cfg) {
        say(opts, &n);
    }
    // Overlaps in the input beyond the guard's bound would stop the run at once: say so now.
    let (frac, i, j, _) = max_overlap(&p.pos, &p.radius, &touching_pairs(&p));
    if frac > cfg.guard().max_overlap {
        return Err(SceneError::input(format!(
            "the aggregate's particles {i} and {j} overlap by {frac:.3} of the smaller radius, beyond guard.max_overlap = {}",
            cfg.guard().max_overlap
        )));
    }
    std::fs::create_dir_all(out)
        .map_err(|e| SceneError::io(format!("cannot create {}: {e}", out.display())))?;
    let initial = output::morphology(&p.pos, &p.radius, cfg.analysis().neighbor_gap)
        .map_err(|e| SceneError::input(format!("invalid aggregate: {e}")))?;
    let prog = Progress {
        rows: Vec::new(),
        initial,
        next_sample: 0,
        snapshots: Vec::new(),
        wall_seconds: 0.0,
        neck_candidates,
        necks,
        source,
        forced: cfg.dt() > dt_crit,
    };
    let total = cfg.total_steps();
    // Orientations feed only the VTK snapshots.
    p.track_orientations(cfg.output().vtk_every > 0);
    let mut sim = Sim::<R> {
        last_good: p.clone(),
        last_good_step: 0,
        last_good_time: 0.0,
        cfg,
        out: out.to_path_buf(),
        p,
        scene,
        state,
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
    R::started(&sim.cfg, &mut sim.state, &sim.p, &sim.scene);
    let row = R::row(&sim.view(), initial);
    sim.prog.rows.push(row);
    while sim.prog.next_sample <= sim.cfg.output().samples
        && sim.sample_at(sim.prog.next_sample) == 0
    {
        sim.prog.next_sample += 1;
    }
    if sim.cfg.output().vtk_every > 0 {
        sim.snapshot()?;
    }
    drive(sim, opts)
}

/// The resolved configuration inside the checkpoint `ck` of the file `name`.
pub(super) fn checkpoint_config<R: Recipe>(
    ck: &Checkpoint<R>,
    name: &Path,
) -> Result<R::Config, SceneError> {
    let cfg: R::Config = toml::from_str(&ck.config_toml).map_err(|e| {
        let (at, m) = crate::config::toml_error(&e, &ck.config_toml);
        let at = at.map_or(String::new(), |(l, c)| format!("line {l}, column {c}: "));
        SceneError::input(format!(
            "{}: configuration inside the checkpoint is invalid: {at}{m}",
            name.display()
        ))
    })?;
    cfg.resolve()
        .map_err(|e| SceneError::input(format!("{}: {e}", name.display())))
}

/// The scene of the checkpoint `ck` (of the file `name`) under its
/// configuration `cfg`: its particles checked, the models rebuilt and the
/// pair and scene states restored, each checked; a damaged part is refused.
pub(super) fn restored_scene<R: Recipe>(
    ck: &Checkpoint<R>,
    cfg: &R::Config,
    name: &Path,
) -> Result<Scene, SceneError> {
    let p = &ck.particles;
    let damaged =
        |e: String| SceneError::input(format!("{}: damaged checkpoint: {e}", name.display()));
    p.check().map_err(|e| damaged(e.to_string()))?;
    // The bounds a file's aggregate must meet (a forged or damaged state
    // with a stray coordinate would otherwise run, or stall the analysis).
    analysis::io::check_spread(&p.pos, &p.radius).map_err(|(_, e)| damaged(e.to_string()))?;
    // From the configuration (the models check what `resolve` leaves to
    // them) and the saved bonds and scene state (a tip's facets): say whose.
    let mut scene = R::rebuild(cfg, p, ck.scene.bonds.clone(), &ck.state).map_err(|e| {
        SceneError::input(format!(
            "{}: cannot rebuild the checkpoint's scene: {}",
            name.display(),
            e.message()
        ))
    })?;
    scene
        .restore(ck.scene.clone(), p)
        .map_err(|e| damaged(e.to_string()))?;
    R::restore(&mut scene, &ck.state, p).map_err(damaged)?;
    Ok(scene)
}

/// See [`super::resume`].
pub(super) fn resume<R: Recipe>(
    ck: Checkpoint<R>,
    dir: &Path,
    opts: &RunOptions,
) -> Result<RunReport, SceneError> {
    let name = dir.join(checkpoint::FILE);
    let cfg = checkpoint_config(&ck, &name)?;
    // A checkpoint copied in from another run would write its outputs next
    // to this run's config.toml and initial.csv.
    let here = dir.join("config.toml");
    if !here.exists() && dir.join("initial.csv").exists() {
        return Err(SceneError::input(format!(
            "{}: {} is missing, so the checkpoint cannot be matched to the run whose \
             initial.csv is there; restore it (`--resume {} --print-config` prints the \
             checkpoint's own)",
            name.display(),
            here.display(),
            dir.display()
        )));
    }
    if let Ok(text) = std::fs::read_to_string(&here) {
        let same = toml::from_str::<R::Config>(&text)
            .ok()
            .and_then(|c| c.resolve().ok())
            .is_some_and(|c| c == cfg);
        if !same {
            return Err(SceneError::input(format!(
                "{}: the checkpoint belongs to another run: its configuration differs from {} \
                 (was it copied from another directory?)",
                name.display(),
                here.display()
            )));
        }
    }
    let scene = restored_scene(&ck, &cfg, &name)?;
    let p = ck.particles;
    let integ = R::integrator(&cfg)?;
    let dt_crit = scene.critical_dt(&p, integ.as_ref());
    let total = cfg.total_steps();
    say(
        opts,
        &format!(
            "{}: resuming {} at step {} of {} (t = {:e} s), dt = {:e} s, critical dt = {:e} s",
            R::NAME,
            dir.display(),
            scene.state.step,
            total,
            scene.state.step as f64 * cfg.dt(),
            cfg.dt(),
            dt_crit
        ),
    );
    let force = opts.force || ck.progress.forced;
    check_dt(&scene, &p, integ.as_ref(), R::SECTION, cfg.dt(), force)?;
    R::check_integrator(&cfg, integ.as_ref(), &scene, &p, force)?;
    for n in R::notes(&cfg) {
        say(opts, &n);
    }
    if scene.state.step >= total {
        return Err(SceneError::input(format!(
            "{}: the run is already complete ({} of {} steps)",
            dir.display(),
            scene.state.step,
            total
        )));
    }
    let sim = Sim::<R> {
        last_good: p.clone(),
        last_good_step: scene.state.step,
        last_good_time: scene.state.step as f64 * cfg.dt(),
        cfg,
        out: dir.to_path_buf(),
        p,
        scene,
        state: ck.state,
        integ,
        prog: ck.progress,
        dt_crit,
        total,
        written: Vec::new(),
    };
    drive(sim, opts)
}

fn drive<R: Recipe>(mut sim: Sim<R>, opts: &RunOptions) -> Result<RunReport, SceneError> {
    if !opts.member {
        opts.monitor.begin(sim.total, sim.scene.state.step, None);
    }
    let wall0 = Instant::now();
    let (stop, steps_now) = sim.advance(opts, wall0)?;
    if !opts.member {
        opts.monitor.end();
    }
    let wall_now = wall0.elapsed().as_secs_f64();
    let wall_total = sim.prog.wall_seconds + wall_now;
    let (fin, summary) = sim.finish(&stop, steps_now, wall_now, wall_total)?;
    let step = sim.scene.state.step;
    let report = RunReport {
        dir: sim.out.clone(),
        message: stop.describe(sim.total),
        stop: stop.clone(),
        step,
        time: step as f64 * sim.dt(),
        steps_now,
        wall_now,
        initial: sim.prog.initial,
        fin,
        written: sim.written.clone(),
        last_good: matches!(stop, Stop::Guard(_))
            .then_some((sim.last_good_step, sim.last_good_time)),
        summary,
    };
    if let Stop::Guard(msg) = &stop {
        return Err(SceneError::runtime(format!(
            "{msg}\nlast good state (step {}, t = {:e} s) written to {}; also wrote {} in {}",
            sim.last_good_step,
            sim.last_good_time,
            sim.out.join("last_good.csv").display(),
            sim.written.join(", "),
            sim.out.display()
        )));
    }
    Ok(report)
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
    fn floor2_is_a_safe_two_digit_value() {
        assert!(floor2(1.954781e-14) <= 1.954781e-14 && floor2(1.954781e-14) >= 1.9e-14);
        assert_eq!(format!("{:e}", floor2(1.954781e-14)), "1.9e-14");
    }
}
