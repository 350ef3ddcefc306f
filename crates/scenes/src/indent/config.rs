//! The resolved configuration of an indentation run (paper section 3.1.2):
//! defaults (the paper's values, `../shared/reference/parameters.toml`
//! `[indentation]`), overlaid by a TOML file, overlaid by the caller's
//! overrides. The reference parameter file is read as it is: its
//! `[deposition]` values are those of the deposition made first when no
//! deposited aggregate is given.

use crate::config::{
    check_fraction, check_integer, check_path, check_seed, check_time, move_keys, parse_file,
    positive, take_other_scenes, AggregateSource, AnalysisCfg, BondCfg, FileExtras, GuardCfg,
    NeighborCfg, OutputCfg, ParticleCfg, TimeStep,
};
use crate::deposit::{self, afm_neighbor_list, AnchoredCfg, Deposition, IntegratorCfg, AFM_DT};
use crate::surfaces::{SubstrateCfg, TipCfg};
use contact_models::{FrictionParams, VdwParams};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// `[indentation]`: time stepping, necks, the indentation point and the force record.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Indentation {
    /// Time step, s, or `"auto"` (default): the paper's 5e-14 s where the
    /// stability estimate admits it, else that estimate rounded down.
    #[serde(deserialize_with = "crate::deposit::afm_time_step")]
    pub dt: TimeStep,
    /// Simulated duration, s (paper: 5e-7).
    pub duration: f64,
    /// Fraction of the touching pairs left bonded (authors' example: 0.98);
    /// the others interact by friction and van der Waals only.
    pub necking: f64,
    /// Seed of the indentation point, of the necks removed and (when the
    /// aggregate is generated) of the aggregate.
    pub seed: u64,
    /// A deposition's directory (`soot deposit --out DIR`): its `final.csv`
    /// is the aggregate; for an ensemble of depositions, member `seed-S`'s
    /// (S = `seed`). With neither this nor `[aggregate] file`, the
    /// aggregate of `[aggregate]` is deposited first, in `RUN/deposit`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub deposited: Option<PathBuf>,
    /// The indented particle (its index), instead of a seeded choice among
    /// those not hindered from above.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub tip_particle: Option<usize>,
    /// Natural angular frequency of the cantilever filter (Eq. 30), rad/s
    /// (authors' example: 439822972).
    pub transfer_omega0: f64,
    /// Points of `force_curve.csv` (authors' example: 10000).
    pub force_samples: u64,
    /// A sawtooth peak must drop by more than this fraction of the
    /// pull-off force before the attraction rises above it again.
    pub peak_drop: f64,
    /// The tip carries a load while the filtered force exceeds this
    /// fraction of the pull-off force in magnitude.
    pub load_threshold: f64,
    /// `semi-implicit-euler` or `velocity-verlet`.
    pub integrator: IntegratorCfg,
}

impl Default for Indentation {
    fn default() -> Self {
        Self {
            dt: TimeStep::Auto { paper: AFM_DT },
            duration: 5e-7,
            necking: 0.98,
            seed: 1,
            deposited: None,
            tip_particle: None,
            transfer_omega0: 439_822_972.0,
            force_samples: 10_000,
            peak_drop: 0.1,
            load_threshold: 0.02,
            integrator: IntegratorCfg::default(),
        }
    }
}

/// Everything that determines an indentation run: a printed `Config` repeats it exactly.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Config {
    /// Time stepping, necks, indentation point, force record.
    pub indentation: Indentation,
    /// The deposition made first when no deposited aggregate is given
    /// (its seed is `indentation.seed`).
    pub deposition: Deposition,
    /// That deposition's early stop.
    pub anchored: AnchoredCfg,
    /// The aggregate: a deposited file, or the generator's (deposited first).
    pub aggregate: AggregateSource,
    /// Primary-particle material.
    pub particle: ParticleCfg,
    /// Verlet list (paper: 42 nm).
    pub neighbor_list: NeighborCfg,
    /// Frictional (non-bonded) contact between particles.
    pub friction: FrictionParams,
    /// Elastic bonds (necks) and the neck-candidate rule.
    pub bond: BondCfg,
    /// Particle-particle van der Waals attraction (and the walls' saturation and cutoff).
    pub vdw: VdwParams,
    /// The substrate.
    pub substrate: SubstrateCfg,
    /// The AFM tip.
    pub tip: TipCfg,
    /// Morphology analysis.
    pub analysis: AnalysisCfg,
    /// Runtime guard against blow-ups.
    pub guard: GuardCfg,
    /// Output files.
    pub output: OutputCfg,
}

impl Default for Config {
    fn default() -> Self {
        Self {
            indentation: Indentation::default(),
            deposition: Deposition::default(),
            anchored: AnchoredCfg::default(),
            aggregate: AggregateSource::default(),
            particle: ParticleCfg::default(),
            neighbor_list: afm_neighbor_list(),
            friction: FrictionParams::default(),
            bond: BondCfg::default(),
            vdw: VdwParams::default(),
            substrate: SubstrateCfg::default(),
            tip: TipCfg::default(),
            analysis: AnalysisCfg::default(),
            guard: GuardCfg::default(),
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
    /// `--necking`.
    pub necking: Option<f64>,
    /// `--seed`.
    pub seed: Option<u64>,
    /// `--deposited`.
    pub deposited: Option<PathBuf>,
    /// `--tip-particle`.
    pub tip_particle: Option<usize>,
    /// `--hamaker-particle`.
    pub hamaker_particle: Option<f64>,
    /// `--hamaker-tip`.
    pub hamaker_tip: Option<f64>,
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
    /// `--force-samples`.
    pub force_samples: Option<u64>,
    /// `--samples`.
    pub samples: Option<u64>,
    /// `--vtk-every`.
    pub vtk_every: Option<u64>,
    /// `--checkpoint-every`.
    pub checkpoint_every: Option<u64>,
    /// `--plot`.
    pub plot: bool,
}

/// Move the reference parameter file's other scenes out of `t` and its
/// indentation keys to where this configuration holds them; missing
/// `[substrate.friction]` and `[tip.friction]` take `[friction]`'s values.
fn take_reference_items(t: &mut toml::Table) -> Result<FileExtras, String> {
    let mut x = FileExtras::default();
    take_other_scenes(
        t,
        &["restructuring", "capillary"],
        &[("neighbor_list", "r_verlet_restructuring")],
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
            ("vdw", "hamaker_tip", "tip", "hamaker"),
            ("deposition", "substrate_z", "substrate", "z"),
            ("deposition", "substrate_side", "substrate", "side"),
            ("indentation", "tip_shape", "tip", "shape"),
            ("indentation", "tip_start_gap", "tip", "start_gap"),
            ("indentation", "tip_speed", "tip", "speed"),
            ("indentation", "tip_sharpness", "tip", "sharpness"),
            ("indentation", "tip_reversal_time", "tip", "reversal_time"),
        ],
    )?;
    deposit::copy_friction(t, "substrate")?;
    deposit::copy_friction(t, "tip")?;
    deposit::afm_verlet_radius(t)?;
    Ok(x)
}

/// Parse a TOML configuration; errors name the file, the line and the key.
/// A relative `indentation.deposited` is relative to the file too.
pub fn parse_toml(text: &str, path: &Path) -> Result<(Config, FileExtras), String> {
    let (mut cfg, x): (Config, FileExtras) =
        parse_file(text, path, take_reference_items, |c: &mut Config| {
            Some(&mut c.aggregate)
        })?;
    if let (Some(d), Some(dir)) = (&cfg.indentation.deposited, path.parent()) {
        if d.is_relative() && !dir.as_os_str().is_empty() {
            cfg.indentation.deposited = Some(dir.join(d));
        }
    }
    Ok((cfg, x))
}

impl Config {
    /// Apply the caller's overrides.
    pub fn apply(&mut self, o: &Overrides) {
        let d = &mut self.indentation;
        if let Some(v) = o.dt {
            d.dt = TimeStep::Fixed(v);
        }
        if let Some(v) = o.duration {
            d.duration = v;
        }
        if let Some(v) = o.necking {
            d.necking = v;
        }
        if let Some(v) = o.seed {
            d.seed = v;
        }
        if let Some(v) = &o.deposited {
            d.deposited = Some(v.clone());
            self.aggregate.file = None;
        }
        if let Some(v) = o.tip_particle {
            d.tip_particle = Some(v);
        }
        if let Some(v) = o.integrator {
            d.integrator = v;
        }
        if let Some(v) = o.force_samples {
            d.force_samples = v;
        }
        if let Some(v) = o.hamaker_particle {
            self.vdw.hamaker_particle = v;
        }
        if let Some(v) = o.hamaker_tip {
            self.tip.hamaker = v;
        }
        if o.aggregate.is_some() {
            self.indentation.deposited = None;
        }
        crate::config::apply_aggregate(&mut self.aggregate, o.n, o.df, o.kf, o.aggregate.as_ref());
        crate::config::apply_output(
            &mut self.output,
            o.samples,
            o.vtk_every,
            o.checkpoint_every,
            o.plot,
        );
    }

    /// Check every scalar the models do not check themselves. Errors name the key.
    pub fn resolve(self) -> Result<Self, String> {
        let d = &self.indentation;
        check_seed("indentation.seed", d.seed)?;
        check_time("indentation", d.dt.seconds(), d.duration)?;
        check_fraction("indentation.necking", d.necking)?;
        positive("indentation.transfer_omega0", d.transfer_omega0)?;
        if d.force_samples == 0 {
            return Err("indentation.force_samples = 0: must be at least 1".into());
        }
        check_integer("indentation.force_samples", d.force_samples)?;
        if let Some(i) = d.tip_particle {
            check_integer("indentation.tip_particle", i as u64)?;
        }
        if let Some(dir) = &d.deposited {
            check_path("indentation.deposited", dir)?;
        }
        check_fraction("indentation.peak_drop", d.peak_drop)?;
        check_fraction("indentation.load_threshold", d.load_threshold)?;
        if self.aggregate.file.is_some() && d.deposited.is_some() {
            return Err(
                "indentation.deposited and aggregate.file both name the aggregate: give one".into(),
            );
        }
        if self.depositing() {
            // The deposition's own checks, under its own keys.
            self.deposit_config().resolve()?;
        }
        self.particle.check()?;
        self.neighbor_list.check()?;
        self.analysis.check()?;
        self.guard.check()?;
        self.substrate.check()?;
        self.tip.check()?;
        positive("vdw.h0", self.vdw.h0)?;
        self.output.check()?;
        self.aggregate.check()?;
        Ok(self)
    }

    /// Total steps of the run.
    pub fn total_steps(&self) -> u64 {
        crate::config::total_steps(self.indentation.duration, self.indentation.dt.seconds())
    }

    /// Whether the aggregate must be deposited first (no file, no deposition given).
    pub fn depositing(&self) -> bool {
        self.aggregate.file.is_none() && self.indentation.deposited.is_none()
    }

    /// The deposition made first: this configuration's shared sections,
    /// `[deposition]` and `[anchored]`, seeded by `indentation.seed`.
    pub fn deposit_config(&self) -> deposit::Config {
        deposit::Config {
            deposition: Deposition {
                seed: self.indentation.seed,
                ..self.deposition.clone()
            },
            aggregate: self.aggregate.clone(),
            particle: self.particle.clone(),
            neighbor_list: self.neighbor_list.clone(),
            friction: self.friction,
            bond: self.bond.clone(),
            vdw: self.vdw,
            substrate: self.substrate.clone(),
            analysis: self.analysis.clone(),
            guard: self.guard.clone(),
            anchored: self.anchored.clone(),
            output: self.output.clone(),
        }
    }
}
