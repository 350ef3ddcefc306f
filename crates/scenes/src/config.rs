//! Configuration sections every scene shares, and the TOML reading they
//! share: serde structs with `deny_unknown_fields`, so a typo in a key is an
//! error naming the key; defaults are the paper's values
//! (`../shared/reference/parameters.toml`). Each scene composes its own
//! configuration from these sections and its own.

use contact_models::BondParams;
use dem_core::Inertia;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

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
    /// is generated from `n`, `df`, `kf` and the scene's seed.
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

impl AggregateSource {
    /// The reader's options for `file`, with `radius` the primary radius
    /// (the unit of radius-unit files).
    pub fn read_options(&self, radius: f64) -> analysis::io::ReadOptions {
        analysis::io::ReadOptions {
            columns: match self.columns {
                ColumnsCfg::Auto => analysis::io::Columns::Auto,
                ColumnsCfg::Xyzr => analysis::io::Columns::Xyzr,
                ColumnsCfg::Rxyz => analysis::io::Columns::Rxyz,
            },
            scale: match self.units {
                UnitsCfg::Auto => analysis::io::Scale::Auto,
                UnitsCfg::Metres => analysis::io::Scale::Metres,
                UnitsCfg::Nanometres => analysis::io::Scale::Nanometres,
                UnitsCfg::Radius => analysis::io::Scale::Radius,
            },
            primary_radius: radius,
        }
    }

    /// Checks of a generated aggregate's size (the generator checks df and
    /// kf itself, naming them), and that the file's path and the size print
    /// as TOML.
    pub fn check(&self) -> Result<(), String> {
        if self.file.is_none() && self.n < 1 {
            return Err("aggregate.n = 0: must be at least 1".into());
        }
        check_integer("aggregate.n", self.n as u64)?;
        if let Some(f) = &self.file {
            check_path("aggregate.file", f)?;
        }
        Ok(())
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

impl ParticleCfg {
    /// Positive radius and density.
    pub fn check(&self) -> Result<(), String> {
        positive("particle.radius", self.radius)?;
        positive("particle.density", self.density)
    }
}

/// `[neighbor_list]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct NeighborCfg {
    /// Steps between scheduled rebuilds.
    pub update_period: u32,
    /// Verlet radius (centre distance), m. The reference parameter file
    /// gives one per scene (`r_verlet_restructuring`, `r_verlet_deposition`);
    /// each scene reads its own.
    #[serde(alias = "r_verlet_restructuring")]
    pub verlet_radius: f64,
}

impl NeighborCfg {
    /// The paper's list for a scene with Verlet radius `verlet_radius`, m.
    pub fn with_radius(verlet_radius: f64) -> Self {
        Self {
            update_period: 20,
            verlet_radius,
        }
    }

    /// Positive radius, a period of at least one step.
    pub fn check(&self) -> Result<(), String> {
        positive("neighbor_list.verlet_radius", self.verlet_radius)?;
        if self.update_period == 0 {
            return Err("neighbor_list.update_period = 0: must be at least 1".into());
        }
        Ok(())
    }
}

impl NeighborCfg {
    /// The scene of `models` over `p` with `bonds` and this list; an error
    /// names the list's key where it is about the list.
    pub fn scene(
        &self,
        models: Vec<Box<dyn dem_core::PairModel>>,
        bonds: dem_core::BondList,
        p: &dem_core::Particles,
    ) -> Result<dem_core::Scene, crate::SceneError> {
        dem_core::Scene::new(models, bonds, self.verlet_radius, self.update_period, p).map_err(
            |e| {
                let key = match e {
                    dem_core::CoreError::BadBond { .. } => "",
                    _ => " (neighbor_list.verlet_radius)",
                };
                crate::SceneError::input(format!("cannot build the scene: {e}{key}"))
            },
        )
    }
}

impl Default for NeighborCfg {
    /// The restructuring scene's (paper: 70 nm).
    fn default() -> Self {
        Self::with_radius(70e-9)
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

impl AnalysisCfg {
    /// A finite, non-negative gap.
    pub fn check(&self) -> Result<(), String> {
        if !(self.neighbor_gap.is_finite() && self.neighbor_gap >= 0.0) {
            return Err(format!(
                "analysis.neighbor_gap = {}: must be finite and >= 0",
                self.neighbor_gap
            ));
        }
        Ok(())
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
    /// Largest physical overlap of two particles, or of a particle and a
    /// wall, as a fraction of the smaller radius (contacts settle at
    /// overlaps below 1e-4 r).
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

impl GuardCfg {
    /// A period of at least one step, positive bounds.
    pub fn check(&self) -> Result<(), String> {
        if self.every == 0 {
            return Err("guard.every = 0: must be at least 1".into());
        }
        check_integer("guard.every", self.every)?;
        positive("guard.max_speed", self.max_speed)?;
        positive("guard.max_overlap", self.max_overlap)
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

impl OutputCfg {
    /// At least one sample interval; counts that print as TOML.
    pub fn check(&self) -> Result<(), String> {
        if self.samples == 0 {
            return Err("output.samples = 0: must be at least 1".into());
        }
        check_integer("output.samples", self.samples)?;
        check_integer("output.vtk_every", self.vtk_every)?;
        check_integer("output.checkpoint_every", self.checkpoint_every)
    }
}

/// Apply the generator and file overrides to `[aggregate]`: a generator
/// parameter selects a generated aggregate, a file a read one.
pub fn apply_aggregate(
    a: &mut AggregateSource,
    n: Option<usize>,
    df: Option<f64>,
    kf: Option<f64>,
    file: Option<&PathBuf>,
) {
    if let Some(v) = n {
        a.n = v;
        a.file = None;
    }
    if let Some(v) = df {
        a.df = v;
        a.file = None;
    }
    if let Some(v) = kf {
        a.kf = v;
        a.file = None;
    }
    if let Some(v) = file {
        a.file = Some(v.clone());
    }
}

/// Apply the output overrides to `[output]`.
pub fn apply_output(
    out: &mut OutputCfg,
    samples: Option<u64>,
    vtk_every: Option<u64>,
    checkpoint_every: Option<u64>,
    plot: bool,
) {
    if let Some(v) = samples {
        out.samples = v;
    }
    if let Some(v) = vtk_every {
        out.vtk_every = v;
    }
    if let Some(v) = checkpoint_every {
        out.checkpoint_every = v;
    }
    if plot {
        out.plot = true;
    }
}

/// A scene's time step: a number of seconds, or `"auto"`: the paper's
/// step where the scene's stability estimate admits it, otherwise the
/// estimate rounded down to two significant digits (chosen once the
/// aggregate and its necks are known; the run's `config.toml` records the
/// number).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum TimeStep {
    /// Chosen from the critical time step, at most `paper` s.
    Auto {
        /// The paper's step, s.
        paper: f64,
    },
    /// This many seconds.
    Fixed(f64),
}

impl TimeStep {
    /// The step, s (for `Auto`, the paper's, until [`TimeStep::settle`]).
    pub fn seconds(self) -> f64 {
        match self {
            Self::Auto { paper } => paper,
            Self::Fixed(dt) => dt,
        }
    }

    /// Fix an `Auto` step from the critical time step `critical`, s.
    pub fn settle(&mut self, critical: f64) {
        if let Self::Auto { paper } = *self {
            let safe = crate::runner::floor2(critical);
            *self = Self::Fixed(if safe.is_finite() && safe > 0.0 {
                paper.min(safe)
            } else {
                paper
            });
        }
    }
}

impl Serialize for TimeStep {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            Self::Auto { .. } => s.serialize_str("auto"),
            Self::Fixed(dt) => s.serialize_f64(*dt),
        }
    }
}

/// A time step read from TOML, whose `auto` needs the scene's paper step.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(untagged)]
pub(crate) enum TimeStepText {
    Seconds(f64),
    Word(Word),
}

/// The one word a time step may be.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub(crate) enum Word {
    Auto,
}

impl TimeStepText {
    /// The step, `auto` standing for `paper` s.
    pub(crate) fn step(self, paper: f64) -> TimeStep {
        match self {
            Self::Seconds(v) => TimeStep::Fixed(v),
            Self::Word(Word::Auto) => TimeStep::Auto { paper },
        }
    }
}

/// Checks of a scene's time step and duration (`section.dt`, `section.duration`).
pub fn check_time(section: &str, dt: f64, duration: f64) -> Result<(), String> {
    positive(&format!("{section}.dt"), dt)?;
    positive(&format!("{section}.duration"), duration)?;
    if duration < dt {
        return Err(format!(
            "{section}.duration = {duration:e} s is shorter than one time step (dt = {dt:e} s)"
        ));
    }
    let steps = duration / dt;
    if steps > 1e15 {
        return Err(format!(
            "{section}.duration / dt = {steps:e} steps is too many"
        ));
    }
    Ok(())
}

/// Steps of a run of `duration` at `dt`: the ratio rounded to the nearest integer (at least 1).
pub fn total_steps(duration: f64, dt: f64) -> u64 {
    ((duration / dt).round() as u64).max(1)
}

/// A seed that TOML can hold (a signed 64-bit integer).
pub fn check_seed(name: &str, v: u64) -> Result<(), String> {
    check_integer(name, v)
}

/// A count that TOML can hold (a signed 64-bit integer): a configuration
/// that `resolve` accepts prints as TOML (`config.toml`, `--print-config`),
/// and a flag may give any `u64`.
pub fn check_integer(name: &str, v: u64) -> Result<(), String> {
    if v > i64::MAX as u64 {
        return Err(format!(
            "{name} = {v}: must be at most {} (TOML integers are signed 64-bit)",
            i64::MAX
        ));
    }
    Ok(())
}

/// A path that TOML can hold (UTF-8), for the same reason.
pub fn check_path(name: &str, path: &Path) -> Result<(), String> {
    if path.to_str().is_none() {
        return Err(format!(
            "{name} = {}: not UTF-8, which a configuration file (TOML) cannot hold",
            path.display()
        ));
    }
    Ok(())
}

/// A fraction in [0, 1].
pub fn check_fraction(name: &str, v: f64) -> Result<(), String> {
    if !(v.is_finite() && (0.0..=1.0).contains(&v)) {
        return Err(format!("{name} = {v}: must be in [0, 1]"));
    }
    Ok(())
}

/// A finite value > 0.
pub fn positive(name: &str, v: f64) -> Result<(), String> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(format!("{name} = {v}: must be finite and > 0"))
    }
}

/// A finite value >= 0.
pub fn nonneg(name: &str, v: f64) -> Result<(), String> {
    if v.is_finite() && v >= 0.0 {
        Ok(())
    } else {
        Err(format!("{name} = {v}: must be finite and >= 0"))
    }
}

/// What a configuration file said beyond one run's configuration: the
/// study-level and other-scene values of the reference parameter file
/// (`../shared/reference/parameters.toml`), which every scene reads as it is.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct FileExtras {
    /// Keys of other scenes, not used by this one.
    pub other_scenes: Vec<String>,
    /// The scene's necking fraction given as a list, the study's fractions
    /// (`restructuring.necking`): a run needs one chosen.
    pub necking_choices: Option<Vec<f64>>,
    /// `restructuring.ensemble`: aggregates per necking fraction in the study.
    pub ensemble: Option<u64>,
    /// A `[study]` table ([`crate::study`]), kept apart from the run's configuration.
    pub study: Option<toml::Table>,
}

/// A scene's configuration parser (`parse_toml`): the text of the file at
/// the path, to the configuration and what the file says beyond it.
pub type Parse<C> = fn(&str, &Path) -> Result<(C, FileExtras), String>;

/// Remove the tables `sections` and the keys `keys` ((section, key)) from
/// `t`, naming each removed one in `x.other_scenes`.
pub(crate) fn take_other_scenes(
    t: &mut toml::Table,
    sections: &[&str],
    keys: &[(&str, &str)],
    x: &mut FileExtras,
) {
    for &section in sections {
        if t.remove(section).is_some() {
            x.other_scenes.push(format!("[{section}]"));
        }
    }
    for &(section, key) in keys {
        if let Some(toml::Value::Table(s)) = t.get_mut(section) {
            if s.remove(key).is_some() {
                x.other_scenes.push(format!("{section}.{key}"));
            }
        }
    }
}

/// Move the keys `moves` ((from section, from key, to section, to key)) of
/// `t`, creating the target sections; a key given in both places with
/// different values is an error naming both.
pub(crate) fn move_keys(
    t: &mut toml::Table,
    moves: &[(&str, &str, &str, &str)],
) -> Result<(), String> {
    for &(from_s, from_k, to_s, to_k) in moves {
        let Some(toml::Value::Table(s)) = t.get_mut(from_s) else {
            continue;
        };
        let Some(v) = s.remove(from_k) else {
            continue;
        };
        let target = table_at(t, to_s)?;
        match target.get(to_k) {
            Some(old) if *old != v => {
                return Err(format!(
                    "{to_s}.{to_k} = {old} and its twin {from_s}.{from_k} = {v} disagree"
                ))
            }
            _ => {
                target.insert(to_k.into(), v);
            }
        }
    }
    Ok(())
}

/// The table at the dotted path `path` of `t` (created when absent).
pub(crate) fn table_at<'a>(
    t: &'a mut toml::Table,
    path: &str,
) -> Result<&'a mut toml::Table, String> {
    let mut cur = t;
    for part in path.split('.') {
        let v = cur
            .entry(part)
            .or_insert_with(|| toml::Value::Table(toml::Table::new()));
        let toml::Value::Table(next) = v else {
            return Err(format!("{path}: must be a table"));
        };
        cur = next;
    }
    Ok(cur)
}

/// `text` as one line: its lines, trimmed, joined by "; ".
pub(crate) fn one_line(text: &str) -> String {
    let lines: Vec<&str> = text
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty())
        .collect();
    lines.join("; ")
}

/// Most characters of a line quoted in a TOML error.
const QUOTED: usize = 60;

/// A TOML error on one line, and where it is in `text` (its line and
/// column, from 1, in characters), when it has a place there. The error's
/// own text (`Display`) shows the line under a caret, on several lines;
/// here the message quotes the line, where the key often is alone:
/// ``invalid type: string "strong", expected f64 (in `psi = "strong"`)``.
pub(crate) fn toml_error(e: &toml::de::Error, text: &str) -> (Option<(usize, usize)>, String) {
    let Some(span) = e.span() else {
        return (None, one_line(&e.to_string()));
    };
    let at = span.start.min(text.len());
    // The span's start is on a character boundary, but keep to one anyway.
    let at = (0..=at)
        .rev()
        .find(|&k| text.is_char_boundary(k))
        .unwrap_or(0);
    let before = &text[..at];
    let line = before.matches('\n').count() + 1;
    let start = before.rfind('\n').map_or(0, |k| k + 1);
    let column = before[start..].chars().count() + 1;
    let whole = text[start..].lines().next().unwrap_or("").trim();
    // Control characters (a carriage return) would break the line too.
    let mut quoted: String = whole
        .chars()
        .take(QUOTED)
        .map(|c| if c.is_control() { ' ' } else { c })
        .collect();
    if whole.chars().nth(QUOTED).is_some() {
        quoted.push_str("...");
    }
    let message = one_line(e.message());
    let message = if quoted.is_empty() {
        message
    } else {
        format!("{message} (in `{quoted}`)")
    };
    (Some((line, column)), message)
}

/// Parse the TOML `text` of the file `path` into `C` after `prepare` has
/// taken the reference file's other items out of its table. Errors are one
/// line and name the file, and the key; without reference items the text
/// itself is parsed, whose errors carry lines and columns
/// (`PATH:LINE:COLUMN: invalid configuration: ...`). A relative aggregate
/// path in the file is made relative to the file (`aggregate` returns the
/// configuration's aggregate source).
pub(crate) fn parse_file<C: serde::de::DeserializeOwned>(
    text: &str,
    path: &Path,
    prepare: impl FnOnce(&mut toml::Table) -> Result<FileExtras, String>,
    aggregate: impl FnOnce(&mut C) -> Option<&mut AggregateSource>,
) -> Result<(C, FileExtras), String> {
    let bad = |e: &str| format!("{}: invalid configuration: {}", path.display(), one_line(e));
    let bad_toml = |e: toml::de::Error| match toml_error(&e, text) {
        (Some((line, column)), m) => format!(
            "{}:{line}:{column}: invalid configuration: {m}",
            path.display()
        ),
        (None, m) => bad(&m),
    };
    let mut table: toml::Table = toml::from_str(text).map_err(bad_toml)?;
    let original = table.clone();
    let extras = prepare(&mut table).map_err(|e| bad(&e))?;
    let mut cfg: C = if table != original {
        // A table has no places in the text: the message names the key.
        toml::Value::Table(table)
            .try_into()
            .map_err(|e: toml::de::Error| bad(&e.to_string()))?
    } else {
        toml::from_str(text).map_err(bad_toml)?
    };
    if let Some(a) = aggregate(&mut cfg) {
        if let Some(f) = &a.file {
            if f.is_relative() {
                if let Some(dir) = path.parent() {
                    if !dir.as_os_str().is_empty() {
                        a.file = Some(dir.join(f));
                    }
                }
            }
        }
    }
    Ok((cfg, extras))
}
