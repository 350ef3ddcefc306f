//! The deposition scene (paper section 3.1.1): a fully necked aggregate,
//! every particle moving at `deposition.approach_velocity` toward the
//! substrate, released with its lowest particle `deposition.gap` above it;
//! it lands, adheres (van der Waals, Eqs. 21-22) and comes to rest
//! anchored at several contact points.
//!
//! Models: elastic bonds on the touching pairs (all of them at the paper's
//! necking 1), Luding friction on the other contacts and Hamaker van der
//! Waals between particles; the substrate wall with its own friction and
//! Hamaker constant. No capillary force. Records: the centre of mass's and
//! the lowest point's height, the kinetic energy, the particles touching
//! the substrate, bonds, contacts and the morphology. With
//! `anchored.enabled`, stops once the particles touching the substrate have
//! not changed and the kinetic energy stayed below its threshold over a
//! window. The summary says whether the aggregate landed, stayed anchored,
//! bounced off or never reached the substrate; `final.csv` is the input of
//! `indent`.

mod config;

pub use config::{
    afm_neighbor_list, parse_toml, AnchoredCfg, Config, Deposition, IntegratorCfg, Orientation,
    Overrides, AFM_DT,
};
pub(crate) use config::{afm_time_step, afm_verlet_radius, copy_friction};

use crate::aggregate;
use crate::config::{AnalysisCfg, GuardCfg, OutputCfg};
use crate::output::plot::{panels_png, Curve, Panel, BLUE, GREEN, ORANGE, PLOT_W, RED};
use crate::output::Morph;
use crate::runner::{Recipe, SceneConfig, SeriesRow, Setup, View};
use crate::surfaces::{self, WallSpec, SUBSTRATE};
use crate::SceneError;
use contact_models::{ElasticBond, Hamaker, LudingFriction};
use dem_core::walls::WallState;
use dem_core::{BondList, Integrator, PairModel, Particles, Scene, Vec3};
use serde::{Deserialize, Serialize};
use std::fmt::Write;

/// The deposition scene, on the shared runner.
#[derive(Debug, Clone, Copy)]
pub struct Deposit;

/// One row of `timeseries.csv`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Row {
    /// Simulated time, s.
    pub t: f64,
    /// Height of the centre of mass above the substrate's plane, m.
    pub z_com: f64,
    /// Lowest point of the aggregate (min z - r) above the substrate's plane, m.
    pub z_lowest: f64,
    /// Translational plus rotational kinetic energy, J.
    pub kinetic_energy: f64,
    /// Particles touching the substrate (overlapping it).
    pub substrate_contacts: u32,
    /// Bonds (necks).
    pub bonds: usize,
    /// Unbonded particle pairs in contact.
    pub contacts: usize,
    /// Morphology at `t`.
    pub morph: Morph,
}

impl SeriesRow for Row {
    const HEADER: &'static str = "t,z_com,z_lowest,kinetic_energy,substrate_contacts,bonds,contacts,coordination_number,convexity_3d,convexity_2d,radius_of_gyration";
    fn t(&self) -> f64 {
        self.t
    }
    fn write_csv(&self, s: &mut String) {
        let m = &self.morph;
        let _ = writeln!(
            s,
            "{:e},{:e},{:e},{:e},{},{},{},{},{},{},{:e}",
            self.t,
            self.z_com,
            self.z_lowest,
            self.kinetic_energy,
            self.substrate_contacts,
            self.bonds,
            self.contacts,
            m.coordination_number,
            m.convexity_3d,
            m.convexity_2d,
            m.radius_of_gyration
        );
    }
}

/// The scene's own state: the substrate's, and when the aggregate first touched it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct State {
    /// The walls' state at the last checkpoint.
    pub walls: Option<WallState>,
    /// Kinetic energy at the start, J.
    pub kinetic0: f64,
    /// First step at which a particle touched the substrate.
    pub first_contact: Option<u64>,
    /// Most particles touching the substrate at once.
    pub max_contacts: u32,
}

impl SceneConfig for Config {
    fn dt(&self) -> f64 {
        self.deposition.dt.seconds()
    }
    fn settle_dt(&mut self, critical: f64) {
        self.deposition.dt.settle(critical);
    }
    fn total_steps(&self) -> u64 {
        Config::total_steps(self)
    }
    fn necking(&self) -> f64 {
        self.deposition.necking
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

/// The sections an AFM scene's particle models are built from.
pub struct PairModels<'a> {
    /// `[friction]`.
    pub friction: &'a contact_models::FrictionParams,
    /// `[bond]`.
    pub bond: &'a crate::config::BondCfg,
    /// `[vdw]`.
    pub vdw: &'a contact_models::VdwParams,
    /// `[neighbor_list]`.
    pub neighbor_list: &'a crate::config::NeighborCfg,
}

/// The particle models of an AFM scene: bonds (with necks), friction, and
/// van der Waals (with a non-zero Hamaker constant); every one validated.
pub fn pair_models(
    friction: &contact_models::FrictionParams,
    bond: &crate::config::BondCfg,
    vdw: &contact_models::VdwParams,
    with_bonds: bool,
) -> Result<Vec<Box<dyn PairModel>>, SceneError> {
    let bad = |e: contact_models::ParamError| SceneError::input(format!("invalid parameter {e}"));
    let mut models: Vec<Box<dyn PairModel>> = Vec::new();
    let b = ElasticBond::new(bond.params()).map_err(bad)?;
    if with_bonds {
        models.push(Box::new(b));
    }
    models.push(Box::new(LudingFriction::new(*friction).map_err(bad)?));
    let h = Hamaker::new(*vdw).map_err(bad)?;
    if vdw.hamaker_particle > 0.0 {
        models.push(Box::new(h));
    }
    Ok(models)
}

/// The pair models over `p` with `bonds` and the Verlet list of `nl`, and
/// the walls `walls`.
pub(crate) fn afm_scene(
    models: Vec<Box<dyn PairModel>>,
    bonds: BondList,
    nl: &crate::config::NeighborCfg,
    walls: dem_core::walls::Walls,
    p: &Particles,
) -> Result<Scene, SceneError> {
    let mut scene = nl.scene(models, bonds, p)?;
    scene
        .set_walls(walls)
        .map_err(|e| SceneError::input(format!("cannot place the walls: {e}")))?;
    Ok(scene)
}

fn build_scene(cfg: &Config, bonds: BondList, p: &Particles) -> Result<Scene, SceneError> {
    let models = pair_models(&cfg.friction, &cfg.bond, &cfg.vdw, !bonds.is_empty())?;
    let walls = surfaces::walls(
        vec![WallSpec {
            wall: cfg.substrate.wall()?,
            hamaker: cfg.substrate.hamaker,
            friction: &cfg.substrate.friction,
            key: "substrate.friction",
        }],
        &cfg.vdw,
    )?;
    afm_scene(models, bonds, &cfg.neighbor_list, walls, p)
}

/// ChaCha stream of the random orientation.
const ORIENTATION_STREAM: u64 = 0x6f72_6965_6e74;

/// A rotation drawn uniformly from SO(3) with `seed` (Shoemake's method).
pub fn random_rotation(seed: u64) -> nalgebra::UnitQuaternion<f64> {
    use rand::{Rng, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(ORIENTATION_STREAM);
    let (u1, u2, u3): (f64, f64, f64) = (rng.random(), rng.random(), rng.random());
    let tau = std::f64::consts::TAU;
    let (a, b) = ((1.0 - u1).sqrt(), u1.sqrt());
    nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
        b * (tau * u3).cos(),
        a * (tau * u2).sin(),
        a * (tau * u2).cos(),
        b * (tau * u3).sin(),
    ))
}

/// Place the spheres for a drop: turned by `rotation` about their centre,
/// the centre over the origin, the lowest point `gap` above `z0`.
pub fn place(
    pos: &mut [Vec3],
    radii: &[f64],
    rotation: Option<nalgebra::UnitQuaternion<f64>>,
    z0: f64,
    gap: f64,
) {
    let n = pos.len().max(1) as f64;
    let c = pos.iter().sum::<Vec3>() / n;
    for x in pos.iter_mut() {
        let d = *x - c;
        *x = rotation.map_or(d, |q| q * d);
    }
    let low = pos
        .iter()
        .zip(radii)
        .map(|(x, r)| x.z - r)
        .fold(f64::INFINITY, f64::min);
    let shift = Vec3::new(0.0, 0.0, z0 + gap - low);
    for x in pos.iter_mut() {
        *x += shift;
    }
}

/// The lowest point of the spheres (min z - r), m.
pub fn lowest(p: &Particles) -> f64 {
    p.pos
        .iter()
        .zip(&p.radius)
        .map(|(x, r)| x.z - r)
        .fold(f64::INFINITY, f64::min)
}

/// Where the aggregate is at the end of a deposition.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Landing {
    /// Touching the substrate and at rest (below the kinetic threshold).
    Anchored,
    /// Touching the substrate, still moving.
    Landed,
    /// Touched it, and is off it now, still coming down (a branch that
    /// touched first rebounded while the aggregate turns).
    Rebounding,
    /// Touched it, and is off it now, moving away.
    Bounced,
    /// Never touched it.
    NotLanded,
}

impl Landing {
    /// Its name in `summary.json`.
    pub fn name(self) -> &'static str {
        match self {
            Landing::Anchored => "anchored",
            Landing::Landed => "landed",
            Landing::Rebounding => "rebounding",
            Landing::Bounced => "bounced",
            Landing::NotLanded => "not_landed",
        }
    }
}

/// Whether, over the last `window`, the particles touching the substrate
/// stayed the same number (at least one) and the kinetic energy at most
/// `fraction` of `kinetic0`.
fn anchored(a: &AnchoredCfg, rows: &[Row], kinetic0: f64) -> Option<String> {
    let last = rows.last()?;
    if last.t < a.window {
        return None;
    }
    let from = last.t - a.window * (1.0 + 1e-9);
    let win: Vec<&Row> = rows.iter().filter(|r| r.t >= from).collect();
    let limit = a.kinetic_fraction * kinetic0;
    let still = win.len() >= 3
        && last.substrate_contacts > 0
        && win
            .iter()
            .all(|r| r.substrate_contacts == last.substrate_contacts)
        && win.iter().all(|r| r.kinetic_energy <= limit);
    still.then(|| {
        format!(
            "anchored at t = {:e} s: over the last {:e} s {} particle{} touched the substrate throughout \
             and the kinetic energy stayed below {:e} J ({} of its start)",
            last.t,
            a.window,
            last.substrate_contacts,
            crate::files::plural(last.substrate_contacts as usize),
            limit,
            a.kinetic_fraction
        )
    })
}

impl Recipe for Deposit {
    const NAME: &'static str = "deposit";
    const MAGIC: &'static [u8; 8] = b"SOOTDCK1";
    const FORCE_PARAMETERS: &'static str =
        "deposition.approach_velocity, vdw.hamaker_particle, substrate.hamaker, stiffnesses";
    const SECTION: &'static str = "deposition";
    type Config = Config;
    type Row = Row;
    type State = State;

    fn setup(cfg: &Config) -> Result<Setup<State>, SceneError> {
        let d = &cfg.deposition;
        let mut st = aggregate::load(
            &cfg.aggregate,
            &cfg.particle,
            d.seed,
            cfg.neighbor_list.verlet_radius,
        )?;
        let rotation = (d.orientation == Orientation::Random).then(|| random_rotation(d.seed));
        place(&mut st.pos, &st.radii, rotation, cfg.substrate.z, d.gap);
        if rotation.is_some() {
            st.source.detail += &format!(", turned at random (seed {})", d.seed);
        }
        let mut p = aggregate::particles(st.pos, st.radii, &cfg.particle)?;
        let (bonds, candidates) = aggregate::necks(&p, &cfg.bond, d.necking, d.seed)?;
        let necks = bonds.len();
        for v in p.vel.iter_mut() {
            *v = Vec3::new(0.0, 0.0, -d.approach_velocity);
        }
        let kinetic0 = p.kinetic_translational();
        let scene = build_scene(cfg, bonds, &p)?;
        Ok(Setup {
            particles: p,
            scene,
            state: State {
                walls: None,
                kinetic0,
                first_contact: None,
                max_contacts: 0,
            },
            source: st.source,
            necks,
            neck_candidates: candidates,
            notes: vec![format!(
                "dropped at {} m/s from {:e} m above the substrate ({})",
                d.approach_velocity,
                d.gap,
                match cfg.substrate.shape {
                    surfaces::SubstrateShape::Plane => "the plane z = substrate.z".to_string(),
                    surfaces::SubstrateShape::Square =>
                        format!("a square of side {:e} m", cfg.substrate.side),
                }
            )],
        })
    }

    fn rebuild(
        cfg: &Config,
        p: &Particles,
        bonds: BondList,
        _state: &State,
    ) -> Result<Scene, SceneError> {
        build_scene(cfg, bonds, p)
    }

    fn restore(scene: &mut Scene, state: &State, p: &Particles) -> Result<(), String> {
        let w = state.walls.clone().ok_or("the walls' state is missing")?;
        scene.restore_walls(w, p).map_err(|e| e.to_string())
    }

    fn sync_state(state: &mut State, scene: &Scene) {
        state.walls = scene.wall_state().cloned();
    }

    fn integrator(cfg: &Config) -> Result<Box<dyn Integrator>, SceneError> {
        Ok(cfg.deposition.integrator.build())
    }

    #[inline]
    fn after_step(_cfg: &Config, state: &mut State, _p: &Particles, scene: &Scene, step: u64) {
        if let Some(w) = scene.walls() {
            let touching = w.touching(0);
            if touching > 0 && state.first_contact.is_none() {
                state.first_contact = Some(step);
            }
            state.max_contacts = state.max_contacts.max(touching);
        }
    }

    fn guard(v: &View<'_, Self>) -> Result<(), String> {
        wall_overlaps(v.scene, v.p, v.cfg.guard.max_overlap)
    }

    fn row(v: &View<'_, Self>, morph: Morph) -> Row {
        let z0 = v.cfg.substrate.z;
        Row {
            t: v.time(),
            z_com: v.p.centre_of_mass().z - z0,
            z_lowest: lowest(v.p) - z0,
            kinetic_energy: v.p.kinetic_translational() + v.p.kinetic_rotational(),
            substrate_contacts: v.scene.walls().map_or(0, |w| w.touching(0)),
            bonds: v.scene.state.bonds.len(),
            contacts: v.scene.contact_count(),
            morph,
        }
    }

    fn steady(v: &View<'_, Self>) -> Option<String> {
        if !v.cfg.anchored.enabled {
            return None;
        }
        anchored(&v.cfg.anchored, v.rows, v.state.kinetic0)
    }

    fn summary(v: &View<'_, Self>) -> serde_json::Map<String, serde_json::Value> {
        let landing = landing(v);
        let dt = v.cfg.dt();
        let last = v.rows.last();
        let mut m = serde_json::Map::new();
        m.insert(
            "deposition".into(),
            serde_json::json!({
                "status": landing.name(),
                "landed": matches!(landing, Landing::Anchored | Landing::Landed),
                "first_contact_time": v.state.first_contact.map(|s| s as f64 * dt),
                "substrate_contacts": v.scene.walls().map_or(0, |w| w.touching(0)),
                "max_substrate_contacts": v.state.max_contacts,
                "z_com": v.p.centre_of_mass().z - v.cfg.substrate.z,
                "z_lowest": lowest(v.p) - v.cfg.substrate.z,
                "kinetic_energy": last.map(|r| r.kinetic_energy),
                "initial_kinetic_energy": v.state.kinetic0,
            }),
        );
        m
    }

    fn plot(v: &View<'_, Self>) -> Result<Vec<u8>, String> {
        plot_png(v.rows, true)
    }

    fn vtk_parts(v: &View<'_, Self>) -> Vec<(String, String)> {
        substrate_vtp(v.scene, v.p, v.initial, v.cfg.substrate.z)
            .map(|doc| vec![(SUBSTRATE.to_string(), doc)])
            .unwrap_or_default()
    }

    fn dir_stem(cfg: &Config, seeds: Option<&[u64]>) -> String {
        stem("deposit", &cfg.aggregate, cfg.deposition.seed, seeds)
    }

    fn ensemble_quantities() -> Vec<crate::ensemble::Quantity> {
        let mut q = crate::ensemble::morphology_quantities();
        for (name, exp) in [
            ("landed", false),
            ("first_contact_time", true),
            ("substrate_contacts", false),
        ] {
            q.push(crate::ensemble::Quantity {
                group: "deposition",
                name,
                column: name.to_string(),
                pointer: format!("/deposition/{name}"),
                exp,
            });
        }
        q
    }

    fn members_identical(members: &[(u64, Config)]) -> Option<String> {
        let (_, c) = members.first()?;
        let same = members.len() > 1
            && c.aggregate.file.is_some()
            && c.deposition.orientation == Orientation::Asis
            && (c.deposition.necking == 0.0 || (c.deposition.necking == 1.0 && !c.bond.acyclic));
        same.then(|| {
            "--seeds: every member would be the same run: the aggregate comes from a file, all \
             its touching pairs are necked and it is not turned; add --orientation random for \
             distinct drops of this aggregate"
                .to_string()
        })
    }
}

/// The landing of the run `v` at its current state.
fn landing(v: &View<'_, Deposit>) -> Landing {
    let touching = v.scene.walls().map_or(0, |w| w.touching(0));
    let ke = v.p.kinetic_translational() + v.p.kinetic_rotational();
    let rising = v.p.momentum().z > 0.0;
    match (v.state.first_contact, touching) {
        (None, _) => Landing::NotLanded,
        (Some(_), 0) if rising => Landing::Bounced,
        (Some(_), 0) => Landing::Rebounding,
        _ if ke <= v.cfg.anchored.kinetic_fraction * v.state.kinetic0 => Landing::Anchored,
        _ => Landing::Landed,
    }
}

/// A particle deeper in a wall than `max_overlap` of its radius, named.
pub(crate) fn wall_overlaps(scene: &Scene, p: &Particles, max_overlap: f64) -> Result<(), String> {
    let Some(w) = scene.walls() else {
        return Ok(());
    };
    let worst = w
        .contacts()
        .iter()
        .map(|c| (-c.gap / p.radius[c.i as usize], c))
        .fold(None, |a: Option<(f64, _)>, b| match a {
            Some(a) if a.0 >= b.0 => Some(a),
            _ => Some(b),
        });
    match worst {
        Some((frac, c)) if frac > max_overlap => Err(format!(
            "particle {} is {:e} m ({frac:.3} of its radius) inside the wall {:?}, beyond guard.max_overlap = {max_overlap}",
            c.i,
            -c.gap,
            w.walls()[c.wall as usize].name()
        )),
        _ => Ok(()),
    }
}

/// The substrate as a VTK piece: its facets, or for the plane a square of
/// eight radii of gyration (at the start) around the centre of mass.
pub(crate) fn substrate_vtp(
    scene: &Scene,
    p: &Particles,
    initial: &Morph,
    z0: f64,
) -> Option<String> {
    let w = scene.walls()?;
    let k = w.index(SUBSTRATE)?;
    match w.walls()[k].shape() {
        dem_core::walls::Shape::Mesh { triangles, .. } => {
            Some(surfaces::wall_vtp(&w.vertices(k), triangles))
        }
        dem_core::walls::Shape::Plane { .. } => {
            let c = p.centre_of_mass();
            let h = 4.0 * initial.radius_of_gyration.max(p.max_radius());
            let v = [(-h, -h), (h, -h), (h, h), (-h, h)]
                .map(|(x, y)| Vec3::new(c.x + x, c.y + y, z0))
                .to_vec();
            Some(surfaces::wall_vtp(&v, &[[0, 1, 2], [0, 2, 3]]))
        }
    }
}

/// Stem of a run folder: the scene, the aggregate (file stem, or the
/// generator's N and seed or seeds).
pub(crate) fn stem(
    scene: &str,
    a: &crate::config::AggregateSource,
    seed: u64,
    seeds: Option<&[u64]>,
) -> String {
    let what = match &a.file {
        Some(f) => f
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| "file".into()),
        None => match seeds {
            Some(s) => format!(
                "n{}-seeds{}-{}",
                a.n,
                s.first().copied().unwrap_or(0),
                s.last().copied().unwrap_or(0)
            ),
            None => format!("n{}-seed{seed}", a.n),
        },
    };
    let kind = if seeds.is_some() { "-ensemble" } else { "" };
    format!("{scene}{kind}-{what}")
}

/// PNG of a deposition: heights (top left), kinetic energy (top right),
/// particles on the substrate (bottom left), coordination number and
/// convexity (bottom right), against time in ns.
pub fn plot_png(rows: &[Row], text: bool) -> Result<Vec<u8>, String> {
    let t: Vec<f64> = rows.iter().map(|r| r.t * 1e9).collect();
    let col = |f: fn(&Row) -> f64| rows.iter().map(f).collect::<Vec<f64>>();
    let panel = |y_label: &str, curves: Vec<Curve>| Panel {
        x_label: "t (ns)".into(),
        y_label: y_label.into(),
        x: t.clone(),
        curves,
        points: Vec::new(),
    };
    let panels = [
        panel(
            "height above the substrate (nm)",
            vec![
                Curve::new("centre of mass", BLUE, col(|r| r.z_com * 1e9)),
                Curve::new("lowest point", ORANGE, col(|r| r.z_lowest * 1e9)),
            ],
        ),
        panel(
            "kinetic energy (aJ)",
            vec![Curve::new(
                "kinetic energy",
                RED,
                col(|r| r.kinetic_energy * 1e18),
            )],
        ),
        panel(
            "particles on the substrate",
            vec![Curve::new(
                "touching the substrate",
                GREEN,
                col(|r| r.substrate_contacts as f64),
            )],
        ),
        panel(
            "morphology",
            vec![
                Curve::new(
                    "coordination number",
                    BLUE,
                    col(|r| r.morph.coordination_number),
                ),
                Curve::new("3D convexity", ORANGE, col(|r| r.morph.convexity_3d)),
                Curve::new(
                    crate::restructure::CONV_2D,
                    GREEN,
                    col(|r| r.morph.convexity_2d),
                ),
            ],
        ),
    ];
    panels_png(&panels, (2, 2), (PLOT_W * 3 / 2, 900), text)
}
