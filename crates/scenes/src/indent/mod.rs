//! The indentation scene (paper section 3.1.2): a deposited aggregate, 98 %
//! of its touching pairs necked, indented by a tetrahedral AFM tip that
//! approaches, reverses and retracts on the path of Eq. 25; the z-force of
//! the particles on the tip is filtered by the cantilever's transfer
//! function (Eq. 30) at every step and recorded against the tip's
//! displacement: the sawtooth curve of Figure 6.
//!
//! Models: bonds on the necked pairs, Luding friction and Hamaker van der
//! Waals between particles; the substrate and the tip as walls, each with
//! its own friction and Hamaker constant. No capillary force. Records: the
//! force curve (`force_curve.csv`), the tip's height, the particles on the
//! tip and the substrate, bonds, contacts and the morphology. Without a
//! deposited aggregate, the aggregate is deposited first, in `RUN/deposit`.

mod config;
mod curve;
mod tip;

pub use config::{parse_toml, Config, Indentation, Overrides};
pub use curve::{curve_csv, sawtooth_peaks, CurvePoint, Recorder, CURVE_HEADER};
pub use tip::{clearance, components, unhindered, TipShape};

use crate::aggregate;
use crate::config::{AnalysisCfg, GuardCfg, OutputCfg};
use crate::deposit::{self, Deposit};
use crate::output::plot::{panels_png, Curve, Panel, Points, BLUE, GREY, PLOT_H, PLOT_W, RED};
use crate::output::Morph;
use crate::runner::{self, Recipe, RunOptions, RunReport, SceneConfig, SeriesRow, Setup, View};
use crate::surfaces::{self, WallSpec, SUBSTRATE, TIP};
use crate::SceneError;
use dem_core::walls::{Wall, WallState};
use dem_core::{BondList, Integrator, Particles, Scene, Vec3};
use serde::{Deserialize, Serialize};
use std::fmt::Write;
use std::path::{Path, PathBuf};

/// The indentation scene, on the shared runner.
#[derive(Debug, Clone, Copy)]
pub struct Indent;

/// One row of `timeseries.csv`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Row {
    /// Simulated time, s.
    pub t: f64,
    /// Displacement of the tip from its start along z, m.
    pub tip_displacement: f64,
    /// z-force of the particles on the tip, N.
    pub tip_force: f64,
    /// The same through the cantilever filter, N.
    pub filtered_force: f64,
    /// Particles touching the tip.
    pub tip_contacts: u32,
    /// Particles touching the substrate.
    pub substrate_contacts: u32,
    /// Translational plus rotational kinetic energy, J.
    pub kinetic_energy: f64,
    /// Bonds (necks).
    pub bonds: usize,
    /// Unbonded particle pairs in contact.
    pub contacts: usize,
    /// Morphology at `t`.
    pub morph: Morph,
}

impl SeriesRow for Row {
    const HEADER: &'static str = "t,tip_displacement,tip_force,filtered_force,tip_contacts,substrate_contacts,kinetic_energy,bonds,contacts,coordination_number,convexity_3d,convexity_2d,radius_of_gyration";
    fn t(&self) -> f64 {
        self.t
    }
    fn write_csv(&self, s: &mut String) {
        let m = &self.morph;
        let _ = writeln!(
            s,
            "{:e},{:e},{:e},{:e},{},{},{:e},{},{},{},{},{},{:e}",
            self.t,
            self.tip_displacement,
            self.tip_force,
            self.filtered_force,
            self.tip_contacts,
            self.substrate_contacts,
            self.kinetic_energy,
            self.bonds,
            self.contacts,
            m.coordination_number,
            m.convexity_3d,
            m.convexity_2d,
            m.radius_of_gyration
        );
    }
}

/// The scene's own state: the walls', the tip's particle and the force record.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct State {
    /// The walls' state at the last checkpoint.
    pub walls: Option<WallState>,
    /// The indented particle.
    pub tip_particle: usize,
    /// Height of the apex at the start, m.
    pub apex_z0: f64,
    /// The tip's vertices at the start (before its path moves them), m.
    pub tip_vertices: Vec<Vec3>,
    /// Its facets.
    pub tip_triangles: Vec<[u32; 3]>,
    /// The force record.
    pub recorder: Recorder,
}

impl SceneConfig for Config {
    fn dt(&self) -> f64 {
        self.indentation.dt.seconds()
    }
    fn settle_dt(&mut self, critical: f64) {
        self.indentation.dt.settle(critical);
    }
    fn total_steps(&self) -> u64 {
        Config::total_steps(self)
    }
    fn necking(&self) -> f64 {
        self.indentation.necking
    }
    fn output(&self) -> &OutputCfg {
        &self.output
    }
    fn guard(&self) -> &GuardCfg {
        &self.guard
    }
    fn analysis(&self) -> &AnalysisCfg {
        &self.analysis
    }
    fn resolve(self) -> Result<Self, String> {
        Config::resolve(self)
    }
}

/// The aggregate file of the run: `aggregate.file`, or the deposition's
/// `final.csv` (member `seed-S` of a deposition ensemble), refused when
/// that deposition did not land.
pub fn aggregate_file(cfg: &Config) -> Result<PathBuf, SceneError> {
    if let Some(f) = &cfg.aggregate.file {
        return Ok(f.clone());
    }
    let Some(dir) = &cfg.indentation.deposited else {
        return Err(SceneError::input(
            "no aggregate: give a deposited one (indentation.deposited or aggregate.file)",
        ));
    };
    let dir = if crate::ensemble::is_ensemble(dir) {
        crate::ensemble::member_dir(dir, cfg.indentation.seed)
    } else {
        dir.clone()
    };
    let summary = std::fs::read_to_string(dir.join("summary.json")).ok();
    let summary: Option<serde_json::Value> = summary.and_then(|t| serde_json::from_str(&t).ok());
    match summary {
        None => {
            return Err(SceneError::input(format!(
            "{}: no deposition there (no readable summary.json); run soot deposit --out {} first",
            dir.display(),
            dir.display()
        )))
        }
        Some(s) => {
            if s.pointer("/scene").and_then(|v| v.as_str()) != Some("deposit") {
                return Err(SceneError::input(format!(
                    "{}: not a deposition (its summary.json is of another scene)",
                    dir.display()
                )));
            }
            if s.pointer("/stop/complete").and_then(|v| v.as_bool()) != Some(true) {
                return Err(SceneError::input(format!(
                    "{}: the deposition is not complete; continue it with soot deposit --resume {}",
                    dir.display(),
                    dir.display()
                )));
            }
            if s.pointer("/deposition/landed").and_then(|v| v.as_bool()) != Some(true) {
                let status = s
                    .pointer("/deposition/status")
                    .and_then(|v| v.as_str())
                    .unwrap_or("?");
                return Err(SceneError::input(format!(
                    "{}: the aggregate did not land on the substrate (deposition status {status}): nothing to indent",
                    dir.display()
                )));
            }
        }
    }
    Ok(dir.join("final.csv"))
}

/// ChaCha stream of the indentation point.
const TIP_STREAM: u64 = 0x7469_7070_6172;

/// The indented particle: `indentation.tip_particle`, or one chosen by the
/// seed among those not hindered from above whose tip starts clear of the
/// aggregate; with the tip's vertices and facets above it.
/// A tip's vertices and facets.
type TipMesh = (Vec<Vec3>, Vec<[u32; 3]>);

fn indentation_point(cfg: &Config, p: &Particles) -> Result<(usize, TipMesh), SceneError> {
    let shape = cfg.tip.shape();
    let r = cfg.particle.radius;
    let free = unhindered(&p.pos, &p.radius);
    let tip_at = |i: usize| shape.mesh(p.pos[i], p.radius[i], r);
    let clear = |i: usize| {
        let (v, t) = tip_at(i);
        clearance(&v, &t, &p.pos, &p.radius)
    };
    let i = match cfg.indentation.tip_particle {
        Some(i) => {
            if i >= p.len() {
                return Err(SceneError::input(format!(
                    "indentation.tip_particle = {i}: the aggregate has {} particles (0 to {})",
                    p.len(),
                    p.len().saturating_sub(1)
                )));
            }
            if !free.contains(&i) {
                return Err(SceneError::input(format!(
                    "indentation.tip_particle = {i}: another particle lies above it (hindered from above); \
                     {} particles are not: e.g. {}",
                    free.len(),
                    free.iter().take(5).map(|k| k.to_string()).collect::<Vec<_>>().join(", ")
                )));
            }
            let (gap, k, inside) = clear(i);
            if gap <= 0.0 {
                return Err(SceneError::input(format!(
                    "the tip starts inside the aggregate: above particle {i} it {} particle {k} ({:e} m); \
                     choose another indentation.tip_particle or lower tip.height",
                    if inside { "encloses" } else { "overlaps" },
                    -gap
                )));
            }
            i
        }
        None => {
            let ok: Vec<usize> = free.iter().copied().filter(|&i| clear(i).0 > 0.0).collect();
            if free.is_empty() {
                return Err(SceneError::input(
                    "the aggregate has no particle free from above to indent",
                ));
            }
            if ok.is_empty() {
                return Err(SceneError::input(format!(
                    "the tip starts inside the aggregate above each of the {} particles free from above; \
                     lower tip.height or tip.start_gap's complement, or give indentation.tip_particle",
                    free.len()
                )));
            }
            use rand::{Rng, SeedableRng};
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(cfg.indentation.seed);
            rng.set_stream(TIP_STREAM);
            ok[rng.random_range(0..ok.len())]
        }
    };
    Ok((i, tip_at(i)))
}

/// The scene over `p` with `bonds`, the substrate, and the tip over `vertices`.
fn build_scene(
    cfg: &Config,
    bonds: BondList,
    p: &Particles,
    vertices: Vec<Vec3>,
    triangles: Vec<[u32; 3]>,
) -> Result<Scene, SceneError> {
    let models = deposit::pair_models(&cfg.friction, &cfg.bond, &cfg.vdw, !bonds.is_empty())?;
    let tip = Wall::mesh(TIP, vertices, triangles)
        .map_err(|e| SceneError::input(format!("tip: {e}")))?
        .with_path(cfg.tip.path());
    let walls = surfaces::walls(
        vec![
            WallSpec {
                wall: cfg.substrate.wall()?,
                hamaker: cfg.substrate.hamaker,
                friction: &cfg.substrate.friction,
                key: "substrate.friction",
            },
            WallSpec {
                wall: tip,
                hamaker: cfg.tip.hamaker,
                friction: &cfg.tip.friction,
                key: "tip.friction",
            },
        ],
        &cfg.vdw,
    )?;
    deposit::afm_scene(models, bonds, &cfg.neighbor_list, walls, p)
}

/// Index of the tip among the walls.
const TIP_WALL: usize = 1;

/// The z-force of the particles on the tip, N.
#[inline]
fn tip_force(scene: &Scene) -> f64 {
    scene.walls().map_or(0.0, |w| w.force_on(TIP_WALL).z)
}

/// The tip's displacement from its start, m.
#[inline]
fn tip_displacement(scene: &Scene) -> f64 {
    scene.walls().map_or(0.0, |w| w.offset(TIP_WALL).z)
}

/// Step of force sample `k` of `samples` over `total` steps.
fn force_sample_step(k: u64, samples: u64, total: u64) -> u64 {
    ((2 * k as u128 * total as u128 + samples as u128) / (2 * samples as u128)) as u64
}

/// Record the force sample due at `step`, if any.
#[inline]
fn sample_force(
    cfg: &Config,
    state: &mut State,
    step: u64,
    force: f64,
    filtered: f64,
    displacement: f64,
) {
    if step != state.recorder.next_step {
        return;
    }
    let samples = cfg.indentation.force_samples;
    let total = cfg.total_steps();
    let r = &mut state.recorder;
    r.points.push(CurvePoint {
        t: step as f64 * cfg.dt(),
        tip_z: state.apex_z0 + displacement,
        displacement,
        force,
        filtered,
    });
    while r.next <= samples && force_sample_step(r.next, samples, total) <= step {
        r.next += 1;
    }
    r.next_step = if r.next <= samples {
        force_sample_step(r.next, samples, total)
    } else {
        u64::MAX
    };
}

/// What the force curve says: the snap-in and pull-off forces, the sawtooth
/// peaks and where the tip last carried a load. Approach and retraction
/// are split at the tip's lowest sample: the pull-off force and the peaks
/// belong to the retraction (Figure 6a's sawtooth), the snap-in to the
/// approach, where the tip's van der Waals pull draws it onto the aggregate.
#[derive(Debug, Clone, PartialEq)]
pub struct CurveReading {
    /// Largest attraction of the filtered force while the tip approaches, N.
    pub snap_in: f64,
    /// Largest attraction of the filtered force while the tip retracts, N.
    pub pull_off: f64,
    /// Tip displacement at the pull-off, m.
    pub pull_off_displacement: f64,
    /// The sawtooth peaks of the retraction: (displacement, attraction), m and N.
    pub peaks: Vec<(f64, f64)>,
    /// Displacement at which the tip last carried a load, m.
    pub last_load: Option<f64>,
}

/// Read the force record `r` with the thresholds of `cfg`. The samples are
/// 50 ps apart at the defaults, 1/50 of the filter's time constant 1/omega0,
/// so a sampled maximum is within 1e-4 of the every-step one.
pub fn read_curve(r: &Recorder, cfg: &Indentation) -> CurveReading {
    let points = &r.points;
    let a: Vec<f64> = points.iter().map(|p| -p.filtered).collect();
    // The first sample at the tip's lowest point ends the approach.
    let turn = (0..points.len()).fold(0, |best, k| {
        if points[k].displacement < points[best].displacement {
            k
        } else {
            best
        }
    });
    let largest = |range: std::ops::Range<usize>| {
        range
            .filter(|&k| a[k].is_finite())
            .fold(None, |best: Option<usize>, k| match best {
                Some(b) if a[b] >= a[k] => Some(b),
                _ => Some(k),
            })
    };
    let snap_in = largest(0..(turn + 1).min(a.len())).map_or(0.0, |k| a[k].max(0.0));
    let (pull_off, pull_off_displacement) =
        largest(turn..a.len()).map_or((0.0, 0.0), |k| (a[k].max(0.0), points[k].displacement));
    let peaks = sawtooth_peaks(&a[turn.min(a.len())..], cfg.peak_drop * pull_off)
        .into_iter()
        .map(|k| (points[turn + k].displacement, a[turn + k]))
        .collect();
    let last_load =
        curve::last_loaded(points, cfg.load_threshold * pull_off).map(|p| p.displacement);
    CurveReading {
        snap_in,
        pull_off,
        pull_off_displacement,
        peaks,
        last_load,
    }
}

/// The fragments of the aggregate (components over bonds and touching
/// pairs, the coordination number's rule) and how many particles are in
/// those touching the tip (gap below the saturation distance).
fn fragments(v: &View<'_, Indent>) -> (usize, usize) {
    let p = v.p;
    let gap = v.cfg.analysis.neighbor_gap;
    let touching = analysis::neighbour_pairs(&p.pos, &p.radius, gap)
        .into_iter()
        .map(|(i, j)| [i as u32, j as u32]);
    let edges = v.scene.state.bonds.pairs.iter().copied().chain(touching);
    let (comp, count) = components(p.len(), edges);
    let mut on_tip = vec![false; count];
    if let Some(w) = v.scene.walls() {
        for c in w.contacts() {
            if c.wall as usize == TIP_WALL && c.gap < v.cfg.vdw.h0 {
                on_tip[comp[c.i as usize]] = true;
            }
        }
    }
    let attached = comp.iter().filter(|&&c| on_tip[c]).count();
    (count, attached)
}

impl Recipe for Indent {
    const NAME: &'static str = "indent";
    const MAGIC: &'static [u8; 8] = b"SOOTICK1";
    const FORCE_PARAMETERS: &'static str =
        "tip.hamaker, tip.speed, vdw.hamaker_particle, substrate.hamaker, stiffnesses";
    const SECTION: &'static str = "indentation";
    type Config = Config;
    type Row = Row;
    type State = State;

    fn setup(cfg: &Config) -> Result<Setup<State>, SceneError> {
        let file = aggregate_file(cfg)?;
        let source = crate::config::AggregateSource {
            file: Some(file),
            ..cfg.aggregate.clone()
        };
        let st = aggregate::load(
            &source,
            &cfg.particle,
            cfg.indentation.seed,
            cfg.neighbor_list.verlet_radius,
        )?;
        let z0 = cfg.substrate.z;
        if let Some((i, (x, r))) = st
            .pos
            .iter()
            .zip(&st.radii)
            .enumerate()
            .find(|(_, (x, r))| x.z - *r < z0 - cfg.guard.max_overlap * *r)
        {
            return Err(SceneError::input(format!(
                "the aggregate is below the substrate: particle {i} reaches z = {:e} m, the substrate is at {z0:e} m \
                 (deposit it first: soot deposit --aggregate FILE, then soot indent --deposited DIR)",
                x.z - r
            )));
        }
        let p = aggregate::particles(st.pos, st.radii, &cfg.particle)?;
        let (i, (vertices, triangles)) = indentation_point(cfg, &p)?;
        let apex_z0 = vertices[0].z;
        let (bonds, candidates) =
            aggregate::necks(&p, &cfg.bond, cfg.indentation.necking, cfg.indentation.seed)?;
        let necks = bonds.len();
        let scene = build_scene(cfg, bonds, &p, vertices.clone(), triangles.clone())?;
        let t = &cfg.tip;
        Ok(Setup {
            notes: vec![format!(
                "tip apex {:e} m above particle {i} (of {} free from above), at ({:e}, {:e}, {:e}) m; \
                 Eq. 25: z' = {} tanh({:e} (t - {:e})) m/s",
                t.start_gap * cfg.particle.radius,
                unhindered(&p.pos, &p.radius).len(),
                p.pos[i].x,
                p.pos[i].y,
                apex_z0,
                t.speed,
                t.sharpness,
                t.reversal_time
            )],
            particles: p,
            scene,
            state: State {
                walls: None,
                tip_particle: i,
                apex_z0,
                tip_vertices: vertices,
                tip_triangles: triangles,
                recorder: Recorder::new(cfg.indentation.transfer_omega0, 0.0),
            },
            source: st.source,
            necks,
            neck_candidates: candidates,
        })
    }

    /// The tip's facets as they were built at the start (the state keeps them).
    fn rebuild(
        cfg: &Config,
        p: &Particles,
        bonds: BondList,
        state: &State,
    ) -> Result<Scene, SceneError> {
        build_scene(
            cfg,
            bonds,
            p,
            state.tip_vertices.clone(),
            state.tip_triangles.clone(),
        )
    }

    fn restore(scene: &mut Scene, state: &State, p: &Particles) -> Result<(), String> {
        let w = state.walls.clone().ok_or("the walls' state is missing")?;
        scene.restore_walls(w, p).map_err(|e| e.to_string())
    }

    fn sync_state(state: &mut State, scene: &Scene) {
        state.walls = scene.wall_state().cloned();
    }

    fn integrator(cfg: &Config) -> Result<Box<dyn Integrator>, SceneError> {
        Ok(cfg.indentation.integrator.build())
    }

    fn started(cfg: &Config, state: &mut State, _p: &Particles, scene: &Scene) {
        let f = tip_force(scene);
        state.recorder = Recorder::new(cfg.indentation.transfer_omega0, f);
        state.recorder.pull_off = (-f, 0.0);
        sample_force(cfg, state, 0, f, f, 0.0);
    }

    #[inline]
    fn after_step(cfg: &Config, state: &mut State, _p: &Particles, scene: &Scene, step: u64) {
        let (f, d) = (tip_force(scene), tip_displacement(scene));
        let g = state.recorder.step(f, cfg.dt(), d);
        sample_force(cfg, state, step, f, g, d);
    }

    fn guard(v: &View<'_, Self>) -> Result<(), String> {
        deposit::wall_overlaps(v.scene, v.p, v.cfg.guard.max_overlap)
    }

    fn row(v: &View<'_, Self>, morph: Morph) -> Row {
        let w = v.scene.walls();
        Row {
            t: v.time(),
            tip_displacement: tip_displacement(v.scene),
            tip_force: tip_force(v.scene),
            filtered_force: v.state.recorder.filter.g,
            tip_contacts: w.map_or(0, |w| w.touching(TIP_WALL)),
            substrate_contacts: w.map_or(0, |w| w.touching(0)),
            kinetic_energy: v.p.kinetic_translational() + v.p.kinetic_rotational(),
            bonds: v.scene.state.bonds.len(),
            contacts: v.scene.contact_count(),
            morph,
        }
    }

    fn summary(v: &View<'_, Self>) -> serde_json::Map<String, serde_json::Value> {
        let c = read_curve(&v.state.recorder, &v.cfg.indentation);
        let (fragments, attached) = fragments(v);
        let mut m = serde_json::Map::new();
        m.insert(
            "indentation".into(),
            serde_json::json!({
                "tip_particle": v.state.tip_particle,
                "force_sign": "force of the particles on the tip along +z: negative is attraction toward the substrate",
                "phases": "approach up to the force sample at the tip's lowest point, retraction after it",
                "snap_in_force": c.snap_in,
                "pull_off_force": c.pull_off,
                "pull_off_displacement": c.pull_off_displacement,
                "max_attraction_every_step": v.state.recorder.pull_off.0.max(0.0),
                "peaks": c.peaks.len(),
                "peak_rule": format!(
                    "local maxima of the filtered attraction during the retraction that fall by more than indentation.peak_drop = {} of the pull-off force ({:e} N) before rising above them again",
                    v.cfg.indentation.peak_drop, v.cfg.indentation.peak_drop * c.pull_off
                ),
                "peak_forces": c.peaks.iter().map(|p| p.1).collect::<Vec<_>>(),
                "peak_displacements": c.peaks.iter().map(|p| p.0).collect::<Vec<_>>(),
                "last_load_displacement": c.last_load,
                "load_rule": format!(
                    "the last force sample whose filtered force exceeds indentation.load_threshold = {} of the pull-off force ({:e} N) in magnitude",
                    v.cfg.indentation.load_threshold, v.cfg.indentation.load_threshold * c.pull_off
                ),
                "attached_particles": attached,
                "fragments": fragments,
                "tip_displacement": tip_displacement(v.scene),
            }),
        );
        m
    }

    fn outputs(v: &View<'_, Self>) -> Result<Vec<(String, Vec<u8>)>, SceneError> {
        Ok(vec![(
            "force_curve.csv".into(),
            curve_csv(&v.state.recorder.points).into_bytes(),
        )])
    }

    fn plot(v: &View<'_, Self>) -> Result<Vec<u8>, String> {
        plot_png(&v.state.recorder, &v.cfg.indentation, true)
    }

    fn vtk_parts(v: &View<'_, Self>) -> Vec<(String, String)> {
        let mut parts = Vec::new();
        if let Some(doc) = deposit::substrate_vtp(v.scene, v.p, v.initial, v.cfg.substrate.z) {
            parts.push((SUBSTRATE.to_string(), doc));
        }
        if let Some(w) = v.scene.walls() {
            if let dem_core::walls::Shape::Mesh { triangles, .. } = w.walls()[TIP_WALL].shape() {
                parts.push((
                    TIP.to_string(),
                    surfaces::wall_vtp(&w.vertices(TIP_WALL), triangles),
                ));
            }
        }
        parts
    }

    fn dir_stem(cfg: &Config, seeds: Option<&[u64]>) -> String {
        deposit::stem("indent", &cfg.aggregate, cfg.indentation.seed, seeds)
    }

    fn ensemble_quantities() -> Vec<crate::ensemble::Quantity> {
        let mut q = crate::ensemble::morphology_quantities();
        for (name, exp) in [
            ("snap_in_force", true),
            ("pull_off_force", true),
            ("peaks", false),
            ("last_load_displacement", true),
            ("attached_particles", false),
            ("fragments", false),
        ] {
            q.push(crate::ensemble::Quantity {
                group: "indentation",
                name,
                column: name.to_string(),
                pointer: format!("/indentation/{name}"),
                exp,
            });
        }
        q
    }

    fn launch(cfg: Config, dir: &Path, opts: &RunOptions) -> Result<RunReport, SceneError> {
        if !cfg.depositing() {
            return runner::start::<Indent>(cfg, dir, opts);
        }
        let mut cfg = cfg;
        cfg.indentation.deposited = Some(dir.join(DEPOSIT_DIR));
        std::fs::create_dir_all(dir)
            .map_err(|e| SceneError::io(format!("cannot create {}: {e}", dir.display())))?;
        // The indentation's configuration first: a resume of a paused
        // deposition knows from it what comes next.
        crate::files::write_atomic(&dir.join("config.toml"), cfg.to_toml().as_bytes())?;
        let r = runner::start::<Deposit>(cfg.deposit_config(), &dir.join(DEPOSIT_DIR), opts)?;
        then_indent(cfg, dir, r, opts)
    }

    fn resumable(dir: &Path) -> bool {
        dir.join(runner::checkpoint::FILE).is_file() || deposition_in(dir).is_some()
    }

    fn relaunch(dir: &Path, opts: &RunOptions) -> Result<RunReport, SceneError> {
        if dir.join(runner::checkpoint::FILE).is_file() {
            let ck = runner::load_checkpoint::<Indent>(dir)?;
            return runner::resume::<Indent>(ck, dir, opts);
        }
        let Some(cfg) = deposition_in(dir) else {
            // The runner's message (complete, or stopped without a checkpoint).
            let ck = runner::load_checkpoint::<Indent>(dir)?;
            return runner::resume::<Indent>(ck, dir, opts);
        };
        let dep = dir.join(DEPOSIT_DIR);
        let complete = crate::ensemble::member_summary(&dep).is_some_and(|s| s.stop.complete);
        let r = if complete {
            None
        } else {
            let ck = runner::load_checkpoint::<Deposit>(&dep)?;
            Some(runner::resume::<Deposit>(ck, &dep, opts)?)
        };
        match r {
            Some(r) => then_indent(cfg, dir, r, opts),
            None => runner::start::<Indent>(cfg, dir, opts),
        }
    }
}

/// Folder of the deposition an indentation makes first.
pub const DEPOSIT_DIR: &str = "deposit";

/// The configuration of the indentation in `dir` whose own deposition has
/// not led to an indentation yet (no indentation summary or checkpoint).
fn deposition_in(dir: &Path) -> Option<Config> {
    if dir.join("summary.json").exists() || dir.join(runner::checkpoint::FILE).exists() {
        return None;
    }
    let text = std::fs::read_to_string(dir.join("config.toml")).ok()?;
    let cfg: Config = toml::from_str(&text).ok()?;
    let cfg = cfg.resolve().ok()?;
    (cfg.indentation.deposited.as_deref() == Some(&dir.join(DEPOSIT_DIR))).then_some(cfg)
}

/// After the deposition `r` of the indentation `cfg` in `dir`: a paused
/// deposition is the run's report (the indentation starts on resume);
/// a complete one is indented.
fn then_indent(
    cfg: Config,
    dir: &Path,
    r: RunReport,
    opts: &RunOptions,
) -> Result<RunReport, SceneError> {
    if r.stop.is_pause() {
        return Ok(RunReport {
            message: format!(
                "the deposition made first (in {}) is paused; continue it, and the indentation after it, with --resume {}",
                r.dir.display(),
                dir.display()
            ),
            dir: dir.to_path_buf(),
            ..r
        });
    }
    runner::start::<Indent>(cfg, dir, opts)
}

/// PNG of the force curve against the tip's displacement, in nN and nm,
/// as the paper's Figure 6a: the filtered force (and the raw one, faint),
/// with the sawtooth peaks marked.
pub fn plot_png(r: &Recorder, cfg: &Indentation, text: bool) -> Result<Vec<u8>, String> {
    let x: Vec<f64> = r.points.iter().map(|p| p.displacement * 1e9).collect();
    let reading = read_curve(r, cfg);
    let mut raw = Curve::new(
        "force on the tip",
        GREY,
        r.points.iter().map(|p| p.force * 1e9).collect(),
    );
    raw.faint = true;
    let panel = Panel {
        x_label: "tip displacement (nm)".into(),
        y_label: "force (nN; < 0: attraction)".into(),
        x,
        curves: vec![
            raw,
            Curve::new(
                "filtered (cantilever, Eq. 30)",
                BLUE,
                r.points.iter().map(|p| p.filtered * 1e9).collect(),
            ),
        ],
        points: vec![Points {
            name: format!("{} sawtooth peaks", reading.peaks.len()),
            color: RED,
            xy: reading
                .peaks
                .iter()
                .map(|&(d, a)| (d * 1e9, -a * 1e9, f64::NAN))
                .collect(),
            hollow: false,
        }],
    };
    panels_png(&[panel], (1, 1), (PLOT_W, PLOT_H), text)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A record whose approach has a snap-in larger than anything on the
    /// retraction, then two sawtooth teeth while the tip retracts.
    #[test]
    fn the_pull_off_and_the_peaks_are_read_on_the_retraction() {
        let mut r = Recorder::new(4.4e8, 0.0);
        // (displacement in nm, attraction in nN): down to -10 nm with a
        // 1 nN snap-in at -5 nm, then up with teeth of 0.6 and 0.4 nN.
        let path: Vec<(f64, f64)> = (0..=10)
            .map(|k| (-(k as f64), if k == 5 { 1.0 } else { 0.0 }))
            .chain((1..=40).map(|k| {
                let d = -10.0 + k as f64;
                let a = match k {
                    1..=10 => 0.06 * k as f64,
                    11..=20 => 0.04 * (k - 10) as f64,
                    _ => 0.0,
                };
                (d, a)
            }))
            .collect();
        for (k, &(d, a)) in path.iter().enumerate() {
            r.points.push(CurvePoint {
                t: k as f64 * 1e-10,
                tip_z: d * 1e-9,
                displacement: d * 1e-9,
                force: -a * 1e-9,
                filtered: -a * 1e-9,
            });
        }
        let c = read_curve(&r, &Indentation::default());
        assert!((c.snap_in - 1e-9).abs() < 1e-21, "{}", c.snap_in);
        assert!((c.pull_off - 0.6e-9).abs() < 1e-21, "{}", c.pull_off);
        assert!((c.pull_off_displacement - 0.0).abs() < 1e-18);
        let heights: Vec<f64> = c.peaks.iter().map(|p| p.1 * 1e9).collect();
        assert_eq!(heights.len(), 2, "{heights:?}");
        assert!((heights[1] - 0.4).abs() < 1e-9);
        // The last load is the last sample above 2 % of the pull-off.
        assert!((c.last_load.unwrap() - 10e-9).abs() < 1e-18);
    }
}
