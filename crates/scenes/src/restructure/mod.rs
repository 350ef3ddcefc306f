//! The restructuring scene (paper section 3.2): an aggregate pulled into a
//! compact shape by capillary forces (Eq. 23).
//!
//! Models: elastic bonds on a seeded fraction of the touching pairs (only
//! with necks), Luding friction on the other contacts, Hamaker van der Waals
//! and the capillary force (each only when its strength is non-zero). No
//! walls. Records: coordination number, 3D and 2D convexity, radius of
//! gyration, kinetic energy, bonds and contacts; stops early, with
//! `steady.enabled`, once the coordination number and 3D convexity are
//! steady. `restructuring.slow_every` > 1 integrates with multiple time
//! stepping (van der Waals and capillary forces every K steps).

mod config;

pub use config::{parse_toml, Config, Overrides, Restructuring, SteadyCfg, MAX_SLOW_EVERY};

use crate::aggregate;
use crate::config::{AnalysisCfg, GuardCfg, OutputCfg};
use crate::output::plot::{panels_png, Curve, Panel, BLUE, GREEN, ORANGE, PLOT_H, PLOT_W};
use crate::output::Morph;
use crate::runner::{Recipe, SceneConfig, SeriesRow, Setup, View};
use crate::SceneError;
use contact_models::{Capillary, ElasticBond, Hamaker, LudingFriction};
use dem_core::{BondList, Integrator, PairModel, Particles, Respa, Scene, VelocityVerlet};
use serde::{Deserialize, Serialize};
use std::fmt::Write;

/// The restructuring scene, on the shared runner.
#[derive(Debug, Clone, Copy)]
pub struct Restructure;

/// One row of `timeseries.csv`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Row {
    /// Simulated time, s.
    pub t: f64,
    /// Morphology at `t`.
    pub morph: Morph,
    /// Translational plus rotational kinetic energy, J.
    pub kinetic_energy: f64,
    /// Bonds (necks).
    pub bonds: usize,
    /// Unbonded pairs in contact (holding friction history).
    pub contacts: usize,
}

impl SeriesRow for Row {
    const HEADER: &'static str = "t,coordination_number,convexity_3d,convexity_2d,radius_of_gyration,kinetic_energy,bonds,contacts";
    fn t(&self) -> f64 {
        self.t
    }
    fn write_csv(&self, s: &mut String) {
        let m = &self.morph;
        let _ = writeln!(
            s,
            "{:e},{},{},{},{:e},{:e},{},{}",
            self.t,
            m.coordination_number,
            m.convexity_3d,
            m.convexity_2d,
            m.radius_of_gyration,
            self.kinetic_energy,
            self.bonds,
            self.contacts
        );
    }
}

impl SceneConfig for Config {
    fn dt(&self) -> f64 {
        self.restructuring.dt
    }
    fn total_steps(&self) -> u64 {
        Config::total_steps(self)
    }
    fn outer_steps(&self) -> u64 {
        u64::from(self.restructuring.slow_every)
    }
    fn necking(&self) -> f64 {
        self.restructuring.necking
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
    fn to_toml(&self) -> String {
        Config::to_toml(self)
    }
}

/// The models the scene needs: bonds only with necks, van der Waals and
/// capillary only with non-zero strength; frictional contact always.
fn build_models(cfg: &Config, with_bonds: bool) -> Result<Vec<Box<dyn PairModel>>, SceneError> {
    let bad = |e: contact_models::ParamError| SceneError::input(format!("invalid parameter {e}"));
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

/// The models `restructuring.slow_every` evaluates apart, where the scene has them.
const SLOW_MODELS: [&str; 2] = ["vdw", "capillary"];

fn build_scene(cfg: &Config, bonds: BondList, p: &Particles) -> Result<Scene, SceneError> {
    let models = build_models(cfg, !bonds.is_empty())?;
    let mut scene = cfg.neighbor_list.scene(models, bonds, p)?;
    if cfg.restructuring.slow_every > 1 {
        let present: Vec<&str> = SLOW_MODELS
            .into_iter()
            .filter(|n| scene.models().iter().any(|m| m.name() == *n))
            .collect();
        scene
            .set_slow_models(&present)
            .map_err(|e| SceneError::input(format!("restructuring.slow_every: {e}")))?;
    }
    Ok(scene)
}

/// Where multiple time stepping was compared over whole runs with the
/// paper's settings (docs/VALIDATION.md): the necking fraction, the largest
/// dt, s, and the largest K at that dt.
const RESPA_CHECKED: [(f64, f64, u32); 3] = [(0.7, 5e-15, 20), (0.7, 2e-14, 5), (1.0, 2e-14, 5)];

/// The note for a run with multiple time stepping outside the settings
/// where its morphology was checked.
fn slow_every_note(cfg: &Config) -> Option<String> {
    let r = &cfg.restructuring;
    let inside = RESPA_CHECKED.iter().any(|&(necking, dt, k)| {
        (r.necking - necking).abs() <= 1e-12 && r.dt <= dt * (1.0 + 1e-12) && r.slow_every <= k
    });
    (r.slow_every > 1 && !inside).then(|| {
        let checked: Vec<String> = RESPA_CHECKED
            .iter()
            .map(|(n, dt, k)| format!("{} % necks with dt <= {dt:e} s and K <= {k}", n * 100.0))
            .collect();
        format!(
            "restructure: note: slow_every = {} (multiple time stepping) was compared with the paper's settings \
             over whole runs only at {} (docs/VALIDATION.md); here necking = {}, dt = {:e} s",
            r.slow_every,
            checked.join(", "),
            r.necking,
            r.dt
        )
    })
}

/// Whether the coordination number and 3D convexity changed by at most
/// their tolerances over the last `steady.window` (at least three rows).
fn steady_check(s: &SteadyCfg, rows: &[Row]) -> Option<String> {
    let last = rows.last()?;
    if !s.enabled || last.t < s.window {
        return None;
    }
    let from = last.t - s.window * (1.0 + 1e-9);
    let win: Vec<&Row> = rows.iter().filter(|r| r.t >= from).collect();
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
        format!(
            "steady at t = {:e} s: over the last {:e} s the coordination number changed by {dc:.4} (tolerance {}) \
             and the 3D convexity by {dx:.5} (tolerance {})",
            last.t, s.window, s.coordination_tolerance, s.convexity_tolerance
        )
    })
}

/// The legend of the 2D convexity.
pub(crate) const CONV_2D: &str = "2D convexity (mean of xy, xz, yz)";

/// The two panels of a morphology plot over `t_ns`: the coordination number
/// (top), the 3D and 2D convexity (bottom), from `value(k, q)` the value of
/// quantity q (c, 3D, 2D) at sample k, with bands of half-width `band(k, q)`.
pub(crate) fn morphology_panels(
    t_ns: &[f64],
    c_name: &str,
    value: impl Fn(usize, usize) -> f64,
    band: Option<&dyn Fn(usize, usize) -> f64>,
) -> [Panel; 2] {
    let curve = |name: &str, color, q: usize| Curve {
        name: name.to_string(),
        color,
        y: (0..t_ns.len()).map(|k| value(k, q)).collect(),
        band: band.map(|b| (0..t_ns.len()).map(|k| b(k, q)).collect()),
        faint: false,
    };
    [
        Panel {
            x_label: "t (ns)".into(),
            y_label: "coordination number".into(),
            x: t_ns.to_vec(),
            curves: vec![curve(c_name, BLUE, 0)],
            points: Vec::new(),
        },
        Panel {
            x_label: "t (ns)".into(),
            y_label: "convexity".into(),
            x: t_ns.to_vec(),
            curves: vec![curve("3D convexity", ORANGE, 1), curve(CONV_2D, GREEN, 2)],
            points: Vec::new(),
        },
    ]
}

/// PNG of the coordination number (top) and the 3D and 2D convexity
/// (bottom) against time in ns.
pub fn plot_png(rows: &[Row], text: bool) -> Result<Vec<u8>, String> {
    let t: Vec<f64> = rows.iter().map(|r| r.t * 1e9).collect();
    let q = |k: usize, q: usize| {
        let m = &rows[k].morph;
        [m.coordination_number, m.convexity_3d, m.convexity_2d][q]
    };
    let panels = morphology_panels(&t, "coordination number", q, None);
    panels_png(&panels, (2, 1), (PLOT_W, PLOT_H), text)
}

impl Recipe for Restructure {
    const NAME: &'static str = "restructure";
    const MAGIC: &'static [u8; 8] = b"SOOTRCK2";
    const MAGIC_UNCHECKED: Option<&'static [u8; 8]> = Some(b"SOOTRCK1");
    const FORCE_PARAMETERS: &'static str = "capillary.psi, vdw.hamaker_particle, stiffnesses";
    const SECTION: &'static str = "restructuring";
    type Config = Config;
    type Row = Row;
    type State = ();

    fn setup(cfg: &Config) -> Result<Setup<()>, SceneError> {
        let r = &cfg.restructuring;
        let mut st = aggregate::load(
            &cfg.aggregate,
            &cfg.particle,
            r.seed,
            cfg.neighbor_list.verlet_radius,
        )?;
        if r.jitter > 0.0 {
            aggregate::jitter(&mut st.pos, &st.radii, r.jitter, r.seed);
            st.source.detail += &format!(", jittered by up to {} r (seed {})", r.jitter, r.seed);
        }
        let p = aggregate::particles(st.pos, st.radii, &cfg.particle)?;
        let (bonds, candidates) = aggregate::necks(&p, &cfg.bond, r.necking, cfg.neck_seed())?;
        let necks = bonds.len();
        let scene = build_scene(cfg, bonds, &p)?;
        Ok(Setup {
            particles: p,
            scene,
            state: (),
            source: st.source,
            necks,
            neck_candidates: candidates,
            notes: Vec::new(),
        })
    }

    fn rebuild(
        cfg: &Config,
        p: &Particles,
        bonds: BondList,
        _state: &(),
    ) -> Result<Scene, SceneError> {
        build_scene(cfg, bonds, p)
    }

    fn integrator(cfg: &Config) -> Result<Box<dyn Integrator>, SceneError> {
        let k = cfg.restructuring.slow_every;
        if k <= 1 {
            return Ok(Box::new(VelocityVerlet));
        }
        let respa = Respa::new(k).map_err(|e| SceneError::input(format!("restructuring.{e}")))?;
        Ok(Box::new(respa))
    }

    /// Multiple time stepping's outer step is checked against the stiffest spring.
    fn check_integrator(
        cfg: &Config,
        _integrator: &dyn Integrator,
        scene: &Scene,
        p: &Particles,
        force: bool,
    ) -> Result<(), SceneError> {
        let k = cfg.restructuring.slow_every;
        if k <= 1 {
            return Ok(());
        }
        let respa = Respa::new(k).map_err(|e| SceneError::input(format!("restructuring.{e}")))?;
        match respa.check_outer_step(scene, p, cfg.restructuring.dt) {
            Err(e) if !force => Err(SceneError::input(format!(
                "restructuring.slow_every: {e} (or --force to run anyway)"
            ))),
            _ => Ok(()),
        }
    }

    fn notes(cfg: &Config) -> Vec<String> {
        slow_every_note(cfg).into_iter().collect()
    }

    fn row(v: &View<'_, Self>, morph: Morph) -> Row {
        Row {
            t: v.time(),
            morph,
            kinetic_energy: v.p.kinetic_translational() + v.p.kinetic_rotational(),
            bonds: v.scene.state.bonds.len(),
            contacts: v.scene.contact_count(),
        }
    }

    fn steady(v: &View<'_, Self>) -> Option<String> {
        steady_check(&v.cfg.steady, v.rows)
    }

    fn summary(v: &View<'_, Self>) -> serde_json::Map<String, serde_json::Value> {
        let mut m = serde_json::Map::new();
        m.insert("slow_every".into(), v.cfg.restructuring.slow_every.into());
        m
    }

    fn plot(v: &View<'_, Self>) -> Result<Vec<u8>, String> {
        plot_png(v.rows, true)
    }

    fn dir_stem(cfg: &Config, seeds: Option<&[u64]>) -> String {
        let what = match &cfg.aggregate.file {
            Some(f) => f
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_else(|| "file".into()),
            None => match seeds {
                Some(s) => format!(
                    "n{}-seeds{}-{}",
                    cfg.aggregate.n,
                    s.first().copied().unwrap_or(0),
                    s.last().copied().unwrap_or(0)
                ),
                None => format!("n{}-seed{}", cfg.aggregate.n, cfg.restructuring.seed),
            },
        };
        let kind = if seeds.is_some() {
            "restructure-ensemble"
        } else {
            "restructure"
        };
        format!("{kind}-{what}-necking{}", cfg.restructuring.necking)
    }

    /// The aggregate comes from a file (the seed does not choose it) and
    /// the neck choice does not depend on the seed (or is no choice).
    fn members_identical(members: &[(u64, Config)]) -> Option<String> {
        let (_, c) = members.first()?;
        if members.len() < 2 || c.aggregate.file.is_none() || c.restructuring.jitter > 0.0 {
            return None;
        }
        let necking = c.restructuring.necking;
        let no_choice = necking == 0.0 || (necking == 1.0 && !c.bond.acyclic);
        (no_choice || members.iter().all(|(_, m)| m.neck_seed() == c.neck_seed())).then(|| {
            "--seeds: every member would be the same run. With --aggregate the seed only chooses \
             the necks, and here there is no choice to make (necking 0, necking 1 without \
             bond.acyclic, or a fixed restructuring.neck_seed); add --jitter 1e-6 for distinct \
             trajectories of this aggregate"
                .to_string()
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::runner::{spring_critical_dt, SeriesRow};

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
        use crate::runner::check_dt;
        let cfg = Config::default();
        let p = touching_pair();
        let scene = |pairs: &[[u32; 2]]| {
            build_scene(&cfg, BondList::from_pairs(pairs, &p.pos).unwrap(), &p).unwrap()
        };
        let (bonded, free) = (scene(&[[0, 1]]), scene(&[]));
        let springs = spring_critical_dt(&bonded, &p, &VelocityVerlet);
        let with_bonds = bonded.critical_dt(&p, &VelocityVerlet);
        let without = free.critical_dt(&p, &VelocityVerlet);
        assert!(
            with_bonds > cfg.restructuring.dt && with_bonds <= springs,
            "{with_bonds:e} vs {springs:e}"
        );
        assert!(without > with_bonds && without < 2e-12, "{without:e}");
        let check = |dt, force| check_dt(&bonded, &p, &VelocityVerlet, "restructuring", dt, force);
        assert_eq!(check(1e-15, false).unwrap(), with_bonds);
        let e = check(1e-9, false).unwrap_err().to_string();
        let safe = crate::runner::floor2(with_bonds);
        assert!(
            e.contains("dt = 1e-9 s") && e.contains(&format!("--dt {safe:e} or smaller")),
            "{e}"
        );
        assert_eq!(check(1e-9, true).unwrap(), with_bonds);
        assert!(check(f64::NAN, true).is_err());
    }

    #[test]
    fn timeseries_has_the_documented_header() {
        let m = Morph {
            coordination_number: 2.0,
            convexity_3d: 0.2,
            convexity_2d: 0.5,
            radius_of_gyration: 1e-7,
        };
        let rows: Vec<Row> = (0..50)
            .map(|k| Row {
                t: k as f64 * 1e-11,
                morph: m,
                kinetic_energy: 1e-18,
                bonds: 3,
                contacts: k,
            })
            .collect();
        let s = crate::output::timeseries_csv(&rows);
        let mut lines = s.lines();
        assert_eq!(lines.next().unwrap(), Row::HEADER);
        assert_eq!(lines.count(), 50);
        for text in [false, true] {
            let a = plot_png(&rows, text).unwrap();
            assert_eq!(a, plot_png(&rows, text).unwrap());
        }
    }
}
