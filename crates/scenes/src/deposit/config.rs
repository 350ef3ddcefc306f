//! The resolved configuration of a deposition run (paper section 3.1.1):
//! defaults (the paper's values, `../shared/reference/parameters.toml`
//! `[deposition]`), overlaid by a TOML file, overlaid by the caller's
//! overrides. The reference parameter file is read as it is.

use crate::config::{
    check_fraction, check_seed, check_time, move_keys, nonneg, parse_file, positive,
    take_other_scenes, AggregateSource, AnalysisCfg, BondCfg, FileExtras, GuardCfg, NeighborCfg,
    OutputCfg, ParticleCfg, TimeStep,
};
use crate::surfaces::SubstrateCfg;
use contact_models::{FrictionParams, VdwParams};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// The time integrator of an AFM scene.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum IntegratorCfg {
    /// Velocity Verlet: second order; its damping limit (lambda dt < 1) is
    /// below the paper's dt with the paper's bond dashpots.
    VelocityVerlet,
    /// Semi-implicit Euler: first order, twice velocity Verlet's damping
    /// limit (lambda dt < 2).
    #[default]
    SemiImplicitEuler,
}

impl IntegratorCfg {
    /// The integrator.
    pub fn build(self) -> Box<dyn dem_core::Integrator> {
        match self {
            Self::VelocityVerlet => Box::new(dem_core::VelocityVerlet),
            Self::SemiImplicitEuler => Box::new(dem_core::SemiImplicitEuler),
        }
    }
}

/// How the aggregate is turned before it is dropped.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Orientation {
    /// As generated or read.
    #[default]
    Asis,
    /// A rotation drawn uniformly (seeded by `deposition.seed`).
    Random,
}

/// `[deposition]`: time stepping, the drop and the necks.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Deposition {
    /// Time step, s, or `"auto"` (default): the paper's 5e-14 s where the
    /// stability estimate admits it, else that estimate rounded down.
    #[serde(deserialize_with = "afm_time_step")]
    pub dt: TimeStep,
    /// Simulated duration, s (paper: 5e-7).
    pub duration: f64,
    /// Speed of every particle toward the substrate at the start, m/s (paper: 1).
    pub approach_velocity: f64,
    /// Gap between the lowest particle and the substrate at the start, m:
    /// 2 nm, within the van der Waals range (`vdw.cutoff_gap`) so the
    /// aggregate lands within a few ns.
    pub gap: f64,
    /// `asis` or `random` (a seeded uniformly random rotation first).
    pub orientation: Orientation,
    /// Fraction of touching pairs joined by necks (paper: 1, all).
    #[serde(alias = "initial_necking")]
    pub necking: f64,
    /// Seed of a generated aggregate, its orientation and the neck choice.
    pub seed: u64,
    /// `semi-implicit-euler` or `velocity-verlet`.
    pub integrator: IntegratorCfg,
}

/// The paper's time step of the AFM scenes, s.
pub const AFM_DT: f64 = 5e-14;

/// A time step of an AFM scene from TOML (`auto`: [`AFM_DT`] at most).
pub(crate) fn afm_time_step<'de, D: serde::Deserializer<'de>>(d: D) -> Result<TimeStep, D::Error> {
    Ok(crate::config::TimeStepText::deserialize(d)?.step(AFM_DT))
}

impl Default for Deposition {
    fn default() -> Self {
        Self {
            dt: TimeStep::Auto { paper: AFM_DT },
            duration: 5e-7,
            approach_velocity: 1.0,
            gap: 2e-9,
            orientation: Orientation::Asis,
            necking: 1.0,
            seed: 1,
            integrator: IntegratorCfg::default(),
        }
    }
}

/// `[anchored]`: stop early once the aggregate is anchored.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AnchoredCfg {
    /// Whether to stop early (`--until-steady`).
    pub enabled: bool,
    /// Window over which the particles on the substrate must not change
    /// and the kinetic energy must stay low, s.
    pub window: f64,
    /// Largest kinetic energy over the window, as a fraction of the
    /// kinetic energy at the start.
    pub kinetic_fraction: f64,
}

impl Default for AnchoredCfg {
    fn default() -> Self {
        Self {
            enabled: false,
            window: 2e-8,
            kinetic_fraction: 1e-4,
        }
    }
}

/// Everything that determines a deposition run: a printed `Config` repeats it exactly.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Config {
    /// Time stepping, the drop, necks and seed.
    pub deposition: Deposition,
    /// Where the aggregate comes from.
    pub aggregate: AggregateSource,
    /// Primary-particle material.
    pub particle: ParticleCfg,
    /// Verlet list (paper: 42 nm for the AFM scenes).
    pub neighbor_list: NeighborCfg,
    /// Frictional (non-bonded) contact between particles.
    pub friction: FrictionParams,
    /// Elastic bonds (necks) and the neck-candidate rule.
    pub bond: BondCfg,
    /// Particle-particle van der Waals attraction (and the saturation and
    /// cutoff of the walls' attraction).
    pub vdw: VdwParams,
    /// The substrate.
    pub substrate: SubstrateCfg,
    /// Morphology analysis.
    pub analysis: AnalysisCfg,
    /// Runtime guard against blow-ups.
    pub guard: GuardCfg,
    /// Early stop once anchored.
    pub anchored: AnchoredCfg,
    /// Output files.
    pub output: OutputCfg,
}

/// The AFM scenes' neighbour list (paper: Verlet radius 42 nm).
pub fn afm_neighbor_list() -> NeighborCfg {
    NeighborCfg::with_radius(42e-9)
}

impl Default for Config {
    /// The paper's deposition.
    fn default() -> Self {
        Self {
            deposition: Deposition::default(),
            aggregate: AggregateSource::default(),
            particle: ParticleCfg::default(),
            neighbor_list: afm_neighbor_list(),
            friction: FrictionParams::default(),
            bond: BondCfg::default(),
            vdw: VdwParams::default(),
            substrate: SubstrateCfg::default(),
            analysis: AnalysisCfg::default(),
            guard: GuardCfg::default(),
            anchored: AnchoredCfg::default(),
            output: OutputCfg::default(),
        }
    }
}

/// Overrides from the caller (the CLI's flags), plain values.
#[derive(Debug, Clone, Default)]
pub struct Overrides {
    /// `--dt`.
    pub dt: Option<f64>,
    /// `--duration`.
    pub duration: Option<f64>,
    /// `--seed`.
    pub seed: Option<u64>,
    /// `--velocity`.
    pub approach_velocity: Option<f64>,
    /// `--gap`.
    pub gap: Option<f64>,
    /// `--orientation`.
    pub orientation: Option<Orientation>,
    /// `--integrator`.
    pub integrator: Option<IntegratorCfg>,
    /// `--n`.
    pub n: Option<usize>,
    /// `--df`.
    pub df: Option<f64>,
    /// `--kf`.
    pub kf: Option<f64>,
    /// `--aggregate`.
    pub aggregate: Option<PathBuf>,
    /// `--samples`.
    pub samples: Option<u64>,
    /// `--vtk-every`.
    pub vtk_every: Option<u64>,
    /// `--checkpoint-every`.
    pub checkpoint_every: Option<u64>,
    /// `--plot`.
    pub plot: bool,
    /// `--until-steady`.
    pub until_steady: bool,
}

/// Move the reference parameter file's other scenes out of `t` and its
/// deposition keys to where this configuration holds them; a missing
/// `[substrate.friction]` takes `[friction]`'s values.
pub(crate) fn take_reference_items(t: &mut toml::Table) -> Result<FileExtras, String> {
    let mut x = FileExtras::default();
    take_other_scenes(
        t,
        &["restructuring", "indentation", "capillary"],
        &[
            ("neighbor_list", "r_verlet_restructuring"),
            ("vdw", "hamaker_tip"),
        ],
        &mut x,
    );
    move_keys(
        t,
        &[
            (
                "neighbor_list",
                "r_verlet_deposition",
                "neighbor_list",
                "verlet_radius",
            ),
            ("vdw", "hamaker_substrate", "substrate", "hamaker"),
            ("deposition", "substrate_z", "substrate", "z"),
            ("deposition", "substrate_side", "substrate", "side"),
        ],
    )?;
    copy_friction(t, "substrate")?;
    afm_verlet_radius(t)?;
    Ok(x)
}

/// A `[neighbor_list]` without a Verlet radius gets the AFM scenes' 42 nm
/// (not the restructuring scene's default).
pub(crate) fn afm_verlet_radius(t: &mut toml::Table) -> Result<(), String> {
    if let Some(toml::Value::Table(nl)) = t.get_mut("neighbor_list") {
        if !nl.contains_key("verlet_radius") && !nl.contains_key("r_verlet_restructuring") {
            nl.insert(
                "verlet_radius".into(),
                toml::Value::Float(afm_neighbor_list().verlet_radius),
            );
        }
    }
    Ok(())
}

/// `[section.friction]`, when absent, as `[friction]` (the reference file
/// gives the walls the particles' values).
pub(crate) fn copy_friction(t: &mut toml::Table, section: &str) -> Result<(), String> {
    let Some(f) = t.get("friction").cloned() else {
        return Ok(());
    };
    let s = crate::config::table_at(t, section)?;
    s.entry("friction").or_insert(f);
    Ok(())
}

/// Parse a TOML configuration; errors name the file, the line and the key.
pub fn parse_toml(text: &str, path: &Path) -> Result<(Config, FileExtras), String> {
    parse_file(text, path, take_reference_items, |c: &mut Config| {
        Some(&mut c.aggregate)
    })
}

impl Config {
    /// Apply the caller's overrides.
    pub fn apply(&mut self, o: &Overrides) {
        let d = &mut self.deposition;
        if let Some(v) = o.dt {
            d.dt = TimeStep::Fixed(v);
        }
        if let Some(v) = o.duration {
            d.duration = v;
        }
        if let Some(v) = o.seed {
            d.seed = v;
        }
        if let Some(v) = o.approach_velocity {
            d.approach_velocity = v;
        }
        if let Some(v) = o.gap {
            d.gap = v;
        }
        if let Some(v) = o.orientation {
            d.orientation = v;
        }
        if let Some(v) = o.integrator {
            d.integrator = v;
        }
        crate::config::apply_aggregate(&mut self.aggregate, o.n, o.df, o.kf, o.aggregate.as_ref());
        crate::config::apply_output(
            &mut self.output,
            o.samples,
            o.vtk_every,
            o.checkpoint_every,
            o.plot,
        );
        if o.until_steady {
            self.anchored.enabled = true;
        }
    }

    /// Check every scalar the models do not check themselves. Errors name the key.
    pub fn resolve(self) -> Result<Self, String> {
        let d = &self.deposition;
        check_seed("deposition.seed", d.seed)?;
        check_time("deposition", d.dt.seconds(), d.duration)?;
        if !d.approach_velocity.is_finite() {
            return Err(format!(
                "deposition.approach_velocity = {}: must be finite (m/s toward the substrate)",
                d.approach_velocity
            ));
        }
        nonneg("deposition.gap", d.gap)?;
        check_fraction("deposition.necking", d.necking)?;
        self.particle.check()?;
        self.neighbor_list.check()?;
        self.analysis.check()?;
        self.guard.check()?;
        self.substrate.check()?;
        positive("anchored.window", self.anchored.window)?;
        nonneg("anchored.kinetic_fraction", self.anchored.kinetic_fraction)?;
        self.output.check()?;
        if self.anchored.enabled {
            let interval = d.duration / self.output.samples as f64;
            if self.anchored.window < 2.0 * interval {
                return Err(format!(
                    "anchored.window = {:e} s must span at least two sample intervals ({:e} s each: duration / output.samples)",
                    self.anchored.window, interval
                ));
            }
        }
        self.aggregate.check()?;
        Ok(self)
    }

    /// Total steps of the run.
    pub fn total_steps(&self) -> u64 {
        crate::config::total_steps(self.deposition.duration, self.deposition.dt.seconds())
    }
}
