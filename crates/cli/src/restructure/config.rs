//! The resolved configuration of a restructuring run: defaults (the paper's
//! values, `../shared/reference/parameters.toml`), overlaid by a TOML file,
//! overlaid by flags. Serde structs with `deny_unknown_fields`, so a typo in a
//! key is an error naming the key. The reference parameter file is read as it
//! is: its study-level and other-scene items are taken out first
//! ([`FileExtras`]). No clap type appears here.

use contact_models::{BondParams, CapillaryParams, FrictionParams, VdwParams};
use dem_core::Inertia;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// Everything that determines a run: a printed `Config` repeats it exactly.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct Config {
    /// Time stepping, necking and seeds.
    pub restructuring: Restructuring,
    /// Where the aggregate comes from.
    pub aggregate: AggregateSource,
    /// Primary-particle material.
    pub particle: ParticleCfg,
    /// Verlet list.
    pub neighbor_list: NeighborCfg,
    /// Frictional (non-bonded) contact.
    pub friction: FrictionParams,
    /// Elastic bonds (necks) and the neck-candidate rule.
    pub bond: BondCfg,
    /// Van der Waals attraction.
    pub vdw: VdwParams,
    /// Capillary attraction (Eq. 23).
    pub capillary: CapillaryParams,
    /// Morphology analysis.
    pub analysis: AnalysisCfg,
    /// Runtime guard against blow-ups.
    pub guard: GuardCfg,
    /// Early stop once the morphology is steady.
    pub steady: SteadyCfg,
    /// Output files.
    pub output: OutputCfg,
}

/// `[restructuring]`: the scene's time stepping and necks.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Restructuring {
    /// Time step, s (paper: 5e-15).
    pub dt: f64,
    /// Simulated duration, s (paper: 5e-8).
    pub duration: f64,
    /// Fraction of neck candidates (touching pairs) bonded at the start, in [0, 1].
    pub necking: f64,
    /// Seed of the generated aggregate.
    pub seed: u64,
    /// Seed of the random choice of necks (defaults to `seed`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub neck_seed: Option<u64>,
    /// Displace every particle at the start by a random vector (seeded by
    /// `seed`, uniform in a ball) of at most this fraction of its radius, in
    /// [0, 1e-3]: distinct trajectories of one aggregate, since compaction is
    /// chaotic. 1e-6 is enough; larger values create overlaps storing about
    /// k (2 jitter r)^2 / 2 each. 0: none.
    pub jitter: f64,
    /// Multiple time stepping: van der Waals and capillary forces evaluated
    /// every this many steps, as kicks at both ends of each such outer step
    /// (`dem_core::Respa`), instead of at every step. 1: velocity Verlet, the
    /// paper's scheme. 10 makes the 70 %-neck step about 30 % cheaper for
    /// errors of the size of velocity Verlet's own over 50 ps
    /// (docs/PERFORMANCE.md), and ends 50-ns runs of 50 aggregates as compact,
    /// within 0.024 in 2D convexity (docs/VALIDATION.md section 15).
    #[serde(skip_serializing_if = "is_one")]
    pub slow_every: u32,
}

fn is_one(v: &u32) -> bool {
    *v == 1
}

impl Default for Restructuring {
    fn default() -> Self {
        Self {
            dt: 5e-15,
            duration: 5e-8,
            necking: 0.0,
            seed: 1,
            neck_seed: None,
            jitter: 0.0,
            slow_every: 1,
        }
    }
}

/// Most steps per outer step of `restructuring.slow_every`: far beyond any
/// useful value (the outer step must also resolve the stiffest spring,
/// which the run checks).
pub const MAX_SLOW_EVERY: u32 = 100_000;

/// Column order of a headerless aggregate file.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum ColumnsCfg {
    /// Detect from the values.
    #[default]
    Auto,
    /// `x y z r`.
    Xyzr,
    /// `r x y z` (the authors' files).
    Rxyz,
}

/// Length unit of an aggregate file.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum UnitsCfg {
    /// Detect from the radii.
    #[default]
    Auto,
    /// Metres.
    Metres,
    /// Nanometres.
    Nanometres,
    /// Units of the primary radius (`particle.radius`).
    Radius,
}

/// `[aggregate]`: a file, or the generator's parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AggregateSource {
    /// Aggregate file (CSV, whitespace columns or legacy VTK); when absent one
    /// is generated from `n`, `df`, `kf` and `restructuring.seed`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub file: Option<PathBuf>,
    /// Column order of a headerless file.
    pub columns: ColumnsCfg,
    /// Length unit of the file.
    pub units: UnitsCfg,
    /// Primary particles of a generated aggregate.
    pub n: usize,
    /// Fractal dimension of a generated aggregate.
    pub df: f64,
    /// Fractal prefactor of a generated aggregate.
    pub kf: f64,
}

impl Default for AggregateSource {
    fn default() -> Self {
        Self {
            file: None,
            columns: ColumnsCfg::Auto,
            units: UnitsCfg::Auto,
            n: 150,
            df: 1.8,
            kf: 1.4,
        }
    }
}

/// `[particle]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ParticleCfg {
    /// Primary radius of generated aggregates (and the unit of radius-unit files), m.
    pub radius: f64,
    /// Material density, kg/m^3.
    pub density: f64,
    /// `solid` (I = 2/5 m r^2) or `hollow` (2/3 m r^2).
    pub inertia: Inertia,
}

impl Default for ParticleCfg {
    fn default() -> Self {
        Self {
            radius: 14e-9,
            density: 1700.0,
            inertia: Inertia::Solid,
        }
    }
}

/// `[neighbor_list]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct NeighborCfg {
    /// Steps between scheduled rebuilds.
    pub update_period: u32,
    /// Verlet radius (centre distance), m.
    #[serde(alias = "r_verlet_restructuring")]
    pub verlet_radius: f64,
}

impl Default for NeighborCfg {
    fn default() -> Self {
        Self {
            update_period: 20,
            verlet_radius: 70e-9,
        }
    }
}

/// `[bond]`: the bond springs plus the rule choosing neck candidates.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BondCfg {
    /// Normal stiffness, N/m.
    pub k_n: f64,
    /// Normal damping, kg/s.
    pub gamma_n: f64,
    /// Tangential stiffness, N/m.
    pub k_t: f64,
    /// Tangential damping, kg/s.
    pub gamma_t: f64,
    /// Rolling stiffness, N/m.
    pub k_r: f64,
    /// Rolling damping, kg/s.
    pub gamma_r: f64,
    /// Torsion stiffness, N/m.
    pub k_o: f64,
    /// Torsion damping, kg/s.
    pub gamma_o: f64,
    /// Pairs closer than this surface gap are neck candidates, m.
    pub d_crit: f64,
    /// Keep the neck graph a forest (the authors' code does).
    pub acyclic: bool,
}

impl Default for BondCfg {
    fn default() -> Self {
        let b = BondParams::default();
        Self {
            k_n: b.k_n,
            gamma_n: b.gamma_n,
            k_t: b.k_t,
            gamma_t: b.gamma_t,
            k_r: b.k_r,
            gamma_r: b.gamma_r,
            k_o: b.k_o,
            gamma_o: b.gamma_o,
            d_crit: 1e-9,
            acyclic: false,
        }
    }
}

impl BondCfg {
    /// The spring coefficients for the bond model.
    pub fn params(&self) -> BondParams {
        BondParams {
            k_n: self.k_n,
            gamma_n: self.gamma_n,
            k_t: self.k_t,
            gamma_t: self.gamma_t,
            k_r: self.k_r,
            gamma_r: self.gamma_r,
            k_o: self.k_o,
            gamma_o: self.gamma_o,
        }
    }
}

/// `[analysis]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AnalysisCfg {
    /// Neighbours for the coordination number: surface gap below this
    /// fraction of the primary diameter (Eq. 26; paper 0.01).
    pub neighbor_gap: f64,
}

impl Default for AnalysisCfg {
    fn default() -> Self {
        Self { neighbor_gap: 0.01 }
    }
}

/// `[guard]`: checks every few steps that the state is physical.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GuardCfg {
    /// Steps between checks.
    pub every: u64,
    /// Largest physical particle speed, m/s. The capillary force of the
    /// paper accelerates a primary particle to tens of m/s at most.
    pub max_speed: f64,
    /// Largest physical overlap of two particles, as a fraction of the
    /// smaller radius (contacts settle at overlaps below 1e-4 r).
    pub max_overlap: f64,
}

/// Default of `guard.max_overlap`: half the smaller radius.
pub const DEFAULT_MAX_OVERLAP: f64 = 0.5;

impl Default for GuardCfg {
    fn default() -> Self {
        Self {
            every: 20,
            max_speed: 1000.0,
            max_overlap: DEFAULT_MAX_OVERLAP,
        }
    }
}

/// `[steady]`: stop early when the morphology has settled.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SteadyCfg {
    /// Whether to stop early (`--until-steady`).
    pub enabled: bool,
    /// Window over which the changes are measured, s.
    pub window: f64,
    /// Largest change (max - min) of the coordination number over the window.
    pub coordination_tolerance: f64,
    /// Largest change (max - min) of the 3D convexity over the window.
    pub convexity_tolerance: f64,
}

impl Default for SteadyCfg {
    fn default() -> Self {
        Self {
            enabled: false,
            window: 5e-9,
            coordination_tolerance: 0.02,
            convexity_tolerance: 0.005,
        }
    }
}

/// `[output]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct OutputCfg {
    /// Time-series intervals over the run (rows = samples + 1, with t = 0).
    pub samples: u64,
    /// Steps between VTK snapshots (0: none).
    pub vtk_every: u64,
    /// Steps between checkpoints (0: none).
    pub checkpoint_every: u64,
    /// Write `plot.png`.
    pub plot: bool,
}

impl Default for OutputCfg {
    fn default() -> Self {
        Self {
            samples: 200,
            vtk_every: 0,
            checkpoint_every: 0,
            plot: false,
        }
    }
}

/// Overrides from the command line, already parsed (plain values, no clap types).
#[derive(Debug, Clone, Default)]
pub struct Overrides {
    /// `--necking`.
    pub necking: Option<f64>,
    /// `--dt`.
    pub dt: Option<f64>,
    /// `--duration`.
    pub duration: Option<f64>,
    /// `--psi`.
    pub psi: Option<f64>,
    /// `--seed`.
    pub seed: Option<u64>,
    /// `--jitter`.
    pub jitter: Option<f64>,
    /// `--slow-every`.
    pub slow_every: Option<u32>,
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

/// What a configuration file said beyond one run's configuration: the
/// study-level and other-scene values of the reference parameter file
/// (`../shared/reference/parameters.toml`), which can be passed as it is.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct FileExtras {
    /// Keys of other scenes (deposition, indentation), not used here.
    pub other_scenes: Vec<String>,
    /// `restructuring.necking` given as a list, the study's fractions: a run
    /// needs `--necking` to choose one.
    pub necking_choices: Option<Vec<f64>>,
    /// `restructuring.ensemble`: aggregates per necking fraction in the study.
    pub ensemble: Option<u64>,
}

/// Move the reference parameter file's items that are not part of one run's
/// configuration out of `t`, and its study-level aggregate keys
/// (`restructuring.aggregate_n`, `fractal_dimension`, `fractal_prefactor`)
/// to `[aggregate]`.
fn take_reference_items(t: &mut toml::Table) -> Result<FileExtras, String> {
    let mut x = FileExtras::default();
    for section in ["deposition", "indentation"] {
        if t.remove(section).is_some() {
            x.other_scenes.push(format!("[{section}]"));
        }
    }
    for (section, key) in [
        ("neighbor_list", "r_verlet_deposition"),
        ("vdw", "hamaker_substrate"),
        ("vdw", "hamaker_tip"),
    ] {
        if let Some(toml::Value::Table(s)) = t.get_mut(section) {
            if s.remove(key).is_some() {
                x.other_scenes.push(format!("{section}.{key}"));
            }
        }
    }
    let Some(toml::Value::Table(r)) = t.get_mut("restructuring") else {
        return Ok(x);
    };
    if let Some(toml::Value::Array(list)) = r.get("necking") {
        let values: Option<Vec<f64>> = list
            .iter()
            .map(|v| v.as_float().or_else(|| v.as_integer().map(|i| i as f64)))
            .collect();
        match values {
            Some(v) if !v.is_empty() => x.necking_choices = Some(v),
            _ => return Err("restructuring.necking: must be a number or a list of numbers".into()),
        }
        r.remove("necking");
    }
    if let Some(v) = r.remove("ensemble") {
        match v.as_integer() {
            Some(k) if k >= 1 => x.ensemble = Some(k as u64),
            _ => {
                return Err(format!(
                    "restructuring.ensemble = {v}: must be a whole number >= 1"
                ))
            }
        }
    }
    let moved: Vec<(&str, toml::Value)> = [
        ("aggregate_n", "n"),
        ("fractal_dimension", "df"),
        ("fractal_prefactor", "kf"),
    ]
    .into_iter()
    .filter_map(|(from, to)| r.remove(from).map(|v| (to, v)))
    .collect();
    if !moved.is_empty() {
        let a = t
            .entry("aggregate")
            .or_insert_with(|| toml::Value::Table(toml::Table::new()));
        let toml::Value::Table(a) = a else {
            return Err("aggregate: must be a table".into());
        };
        for (to, v) in moved {
            match a.get(to) {
                Some(old) if *old != v => {
                    return Err(format!(
                        "aggregate.{to} = {old} and its study-level twin in [restructuring] = {v} disagree"
                    ))
                }
                _ => {
                    a.insert(to.into(), v);
                }
            }
        }
    }
    Ok(x)
}

/// Parse a TOML configuration; errors name the file, the line and the key.
/// The reference parameter file is read as it is (see [`FileExtras`]).
pub fn parse_toml(text: &str, path: &Path) -> Result<(Config, FileExtras), String> {
    let bad = |e: &dyn std::fmt::Display| {
        format!(
            "{}: invalid configuration: {}",
            path.display(),
            e.to_string().trim_end()
        )
    };
    let mut table: toml::Table = toml::from_str(text).map_err(|e| bad(&e))?;
    let original = table.clone();
    let extras = take_reference_items(&mut table).map_err(|e| bad(&e))?;
    // Without reference items, parse the text itself, whose errors carry lines and columns.
    let mut cfg: Config = if table != original {
        toml::Value::Table(table)
            .try_into()
            .map_err(|e: toml::de::Error| bad(&e.to_string().replace('\n', " ")))?
    } else {
        toml::from_str(text).map_err(|e| bad(&e))?
    };
    // A relative aggregate path in a file is relative to that file.
    if let Some(f) = &cfg.aggregate.file {
        if f.is_relative() {
            if let Some(dir) = path.parent() {
                if !dir.as_os_str().is_empty() {
                    cfg.aggregate.file = Some(dir.join(f));
                }
            }
        }
    }
    Ok((cfg, extras))
}

impl Config {
    /// Apply command-line overrides on top of this configuration.
    pub fn apply(&mut self, o: &Overrides) {
        let r = &mut self.restructuring;
        if let Some(v) = o.necking {
            r.necking = v;
        }
        if let Some(v) = o.dt {
            r.dt = v;
        }
        if let Some(v) = o.duration {
            r.duration = v;
        }
        if let Some(v) = o.seed {
            r.seed = v;
        }
        if let Some(v) = o.jitter {
            r.jitter = v;
        }
        if let Some(v) = o.slow_every {
            r.slow_every = v;
        }
        if let Some(v) = o.psi {
            self.capillary.psi = v;
        }
        let a = &mut self.aggregate;
        if let Some(v) = o.n {
            a.n = v;
            a.file = None;
        }
        if let Some(v) = o.df {
            a.df = v;
            a.file = None;
        }
        if let Some(v) = o.kf {
            a.kf = v;
            a.file = None;
        }
        if let Some(v) = &o.aggregate {
            a.file = Some(v.clone());
        }
        let out = &mut self.output;
        if let Some(v) = o.samples {
            out.samples = v;
        }
        if let Some(v) = o.vtk_every {
            out.vtk_every = v;
        }
        if let Some(v) = o.checkpoint_every {
            out.checkpoint_every = v;
        }
        if o.plot {
            out.plot = true;
        }
        if o.until_steady {
            self.steady.enabled = true;
        }
    }

    /// Fill the values that default to others (`neck_seed`) and check every
    /// scalar the models do not check themselves. Errors name the key.
    pub fn resolve(mut self) -> Result<Self, String> {
        if self.restructuring.neck_seed.is_none() {
            self.restructuring.neck_seed = Some(self.restructuring.seed);
        }
        let r = &self.restructuring;
        for (name, v) in [
            ("restructuring.seed", r.seed),
            ("restructuring.neck_seed", self.neck_seed()),
        ] {
            if v > i64::MAX as u64 {
                return Err(format!(
                    "{name} = {v}: must be at most {} (TOML integers are signed 64-bit)",
                    i64::MAX
                ));
            }
        }
        positive("restructuring.dt", r.dt)?;
        positive("restructuring.duration", r.duration)?;
        if r.duration < r.dt {
            return Err(format!(
                "restructuring.duration = {:e} s is shorter than one time step (dt = {:e} s)",
                r.duration, r.dt
            ));
        }
        let steps = r.duration / r.dt;
        if steps > 1e15 {
            return Err(format!(
                "restructuring.duration / dt = {steps:e} steps is too many"
            ));
        }
        if !(r.jitter.is_finite() && (0.0..=1e-3).contains(&r.jitter)) {
            return Err(format!(
                "restructuring.jitter = {}: must be in [0, 1e-3] (a fraction of the radius)",
                r.jitter
            ));
        }
        if !(1..=MAX_SLOW_EVERY).contains(&r.slow_every) {
            return Err(format!(
                "restructuring.slow_every = {}: must be 1 to {MAX_SLOW_EVERY} steps (1: every step)",
                r.slow_every
            ));
        }
        if r.slow_every > 1 {
            let k = u64::from(r.slow_every);
            let (total, out) = (self.total_steps(), &self.output);
            for (name, v) in [
                ("restructuring.duration / dt", total),
                ("output.vtk_every", out.vtk_every),
                ("output.checkpoint_every", out.checkpoint_every),
            ] {
                if !v.is_multiple_of(k) {
                    return Err(format!(
                        "{name} = {v} steps is not a multiple of restructuring.slow_every = {k}: \
                         outputs and the end of the run must fall at the end of an outer step"
                    ));
                }
            }
        }
        if !(r.necking.is_finite() && (0.0..=1.0).contains(&r.necking)) {
            return Err(format!(
                "restructuring.necking = {}: must be in [0, 1]",
                r.necking
            ));
        }
        positive("particle.radius", self.particle.radius)?;
        positive("particle.density", self.particle.density)?;
        positive(
            "neighbor_list.verlet_radius",
            self.neighbor_list.verlet_radius,
        )?;
        if self.neighbor_list.update_period == 0 {
            return Err("neighbor_list.update_period = 0: must be at least 1".into());
        }
        if !(self.analysis.neighbor_gap.is_finite() && self.analysis.neighbor_gap >= 0.0) {
            return Err(format!(
                "analysis.neighbor_gap = {}: must be finite and >= 0",
                self.analysis.neighbor_gap
            ));
        }
        if self.guard.every == 0 {
            return Err("guard.every = 0: must be at least 1".into());
        }
        positive("guard.max_speed", self.guard.max_speed)?;
        positive("guard.max_overlap", self.guard.max_overlap)?;
        positive("steady.window", self.steady.window)?;
        nonneg(
            "steady.coordination_tolerance",
            self.steady.coordination_tolerance,
        )?;
        nonneg(
            "steady.convexity_tolerance",
            self.steady.convexity_tolerance,
        )?;
        if self.output.samples == 0 {
            return Err("output.samples = 0: must be at least 1".into());
        }
        if self.steady.enabled {
            let interval = self.restructuring.duration / self.output.samples as f64;
            if self.steady.window < 2.0 * interval {
                return Err(format!(
                    "steady.window = {:e} s must span at least two sample intervals ({:e} s each: duration / output.samples)",
                    self.steady.window, interval
                ));
            }
        }
        // The generator checks df and kf itself, naming them.
        if self.aggregate.file.is_none() && self.aggregate.n < 1 {
            return Err("aggregate.n = 0: must be at least 1".into());
        }
        Ok(self)
    }

    /// Total steps of the run: duration / dt rounded to the nearest integer (at least 1).
    pub fn total_steps(&self) -> u64 {
        ((self.restructuring.duration / self.restructuring.dt).round() as u64).max(1)
    }

    /// The neck seed after [`Config::resolve`].
    pub fn neck_seed(&self) -> u64 {
        self.restructuring
            .neck_seed
            .unwrap_or(self.restructuring.seed)
    }

    /// The configuration as TOML (what `--print-config` prints and `config.toml` holds).
    pub fn to_toml(&self) -> String {
        toml::to_string(self).expect("configuration serialises to TOML")
    }
}

fn positive(name: &str, v: f64) -> Result<(), String> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(format!("{name} = {v}: must be finite and > 0"))
    }
}

fn nonneg(name: &str, v: f64) -> Result<(), String> {
    if v.is_finite() && v >= 0.0 {
        Ok(())
    } else {
        Err(format!("{name} = {v}: must be finite and >= 0"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_the_paper_values() {
        let c = Config::default().resolve().unwrap();
        assert_eq!(c.restructuring.dt, 5e-15);
        assert_eq!(c.restructuring.duration, 5e-8);
        assert_eq!(c.capillary.psi, 1e-9);
        assert_eq!(c.neighbor_list.verlet_radius, 70e-9);
        assert_eq!(c.neighbor_list.update_period, 20);
        assert_eq!(c.total_steps(), 10_000_000);
        assert_eq!(
            (
                c.aggregate.n,
                c.aggregate.df,
                c.aggregate.kf,
                c.restructuring.seed
            ),
            (150, 1.8, 1.4, 1)
        );
        assert_eq!(c.neck_seed(), 1);
    }

    #[test]
    fn printed_config_round_trips() {
        let mut c = Config::default();
        c.aggregate.file = Some(PathBuf::from("/tmp/agg.csv"));
        c.restructuring.necking = 0.7;
        let c = c.resolve().unwrap();
        let back: Config = toml::from_str(&c.to_toml()).unwrap();
        assert_eq!(back, c);
    }

    #[test]
    fn unknown_key_is_named() {
        let e = parse_toml("[restructuring]\ndtt = 1e-15\n", Path::new("x.toml")).unwrap_err();
        assert!(e.contains("dtt"), "{e}");
        let e = parse_toml("[friction]\nk_nn = 1.0\n", Path::new("x.toml")).unwrap_err();
        assert!(e.contains("k_nn"), "{e}");
        let e = parse_toml("[nope]\n", Path::new("x.toml")).unwrap_err();
        assert!(e.contains("nope"), "{e}");
    }

    #[test]
    fn reference_parameter_sections_parse() {
        // The [bond], [friction], [vdw] and [capillary] sections of parameters.toml are accepted as they are.
        let text = "[bond]\nk_n = 1.0e5\ngamma_n = 1.25e-7\nd_crit = 1e-9\n[friction]\nk_n = 10000\nmu_t = 1.0\n\
                    [vdw]\nhamaker_particle = 1.0e-19\nh0 = 1.0e-9\n[capillary]\npsi = 1.0e-9\nd_cutoff = 56e-9\n\
                    [neighbor_list]\nupdate_period = 20\nr_verlet_restructuring = 70e-9\n";
        let (c, _) = parse_toml(text, Path::new("p.toml")).unwrap();
        assert_eq!(c.friction.k_n, 1e4);
        assert_eq!(c.neighbor_list.verlet_radius, 70e-9);
    }

    #[test]
    fn overrides_win_and_bad_values_are_named() {
        let mut c = Config::default();
        c.apply(&Overrides {
            dt: Some(1e-14),
            psi: Some(2e-9),
            seed: Some(7),
            ..Default::default()
        });
        let c = c.resolve().unwrap();
        assert_eq!(
            (c.restructuring.dt, c.capillary.psi, c.neck_seed()),
            (1e-14, 2e-9, 7)
        );
        let mut bad = Config::default();
        bad.restructuring.necking = 1.5;
        assert!(bad.resolve().unwrap_err().contains("restructuring.necking"));
        let mut bad = Config::default();
        bad.restructuring.dt = -1.0;
        assert!(bad.resolve().unwrap_err().contains("restructuring.dt"));
    }

    #[test]
    fn reference_file_study_values_are_checked() {
        let p = Path::new("r.toml");
        let (c, x) = parse_toml("[restructuring]\nnecking = [0, 0.7]\nensemble = 5\n", p).unwrap();
        assert_eq!(x.necking_choices, Some(vec![0.0, 0.7]));
        assert_eq!(x.ensemble, Some(5));
        assert_eq!(c, Config::default());
        for (text, needle) in [
            (
                "[restructuring]\nnecking = [0.5, \"x\"]\n",
                "restructuring.necking",
            ),
            ("[restructuring]\nnecking = []\n", "restructuring.necking"),
            ("[restructuring]\nensemble = 0\n", "restructuring.ensemble"),
            ("[restructuring]\nensemble = 2\ndtt = 1.0\n", "dtt"),
        ] {
            let e = parse_toml(text, p).unwrap_err();
            assert!(
                e.contains(needle) && e.contains("r.toml") && !e.contains('\n'),
                "{text:?}: {e}"
            );
        }
    }

    #[test]
    fn relative_aggregate_path_is_relative_to_the_config_file() {
        let (c, _) = parse_toml(
            "[aggregate]\nfile = \"a.csv\"\n",
            Path::new("/some/dir/run.toml"),
        )
        .unwrap();
        assert_eq!(c.aggregate.file.unwrap(), PathBuf::from("/some/dir/a.csv"));
    }
}
