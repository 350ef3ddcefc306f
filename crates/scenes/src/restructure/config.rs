//! The resolved configuration of a restructuring run: defaults (the paper's
//! values, `../shared/reference/parameters.toml`), overlaid by a TOML file,
//! overlaid by flags. Serde structs with `deny_unknown_fields`, so a typo in a
//! key is an error naming the key. The reference parameter file is read as it
//! is: its study-level and other-scene items are taken out first
//! ([`FileExtras`]). Shared sections are those of [`crate::config`].

use crate::config::{
    check_fraction, check_seed, check_time, move_keys, nonneg, parse_file, take_other_scenes,
    AggregateSource, AnalysisCfg, BondCfg, FileExtras, GuardCfg, NeighborCfg, OutputCfg,
    ParticleCfg,
};
use contact_models::{CapillaryParams, FrictionParams, VdwParams};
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
    /// within 0.024 in 2D convexity (docs/VALIDATION.md, "Multiple time
    /// stepping over whole runs").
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

/// Move the reference parameter file's items that are not part of one run's
/// configuration out of `t`, and its study-level aggregate keys
/// (`restructuring.aggregate_n`, `fractal_dimension`, `fractal_prefactor`)
/// to `[aggregate]`.
fn take_reference_items(t: &mut toml::Table) -> Result<FileExtras, String> {
    let mut x = FileExtras::default();
    take_other_scenes(
        t,
        &["deposition", "indentation"],
        &[
            ("neighbor_list", "r_verlet_deposition"),
            ("vdw", "hamaker_substrate"),
            ("vdw", "hamaker_tip"),
        ],
        &mut x,
    );
    if let Some(v) = t.remove("study") {
        let toml::Value::Table(study) = v else {
            return Err("study: must be a table ([study])".into());
        };
        x.study = Some(study);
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
    move_keys(
        t,
        &[
            ("restructuring", "aggregate_n", "aggregate", "n"),
            ("restructuring", "fractal_dimension", "aggregate", "df"),
            ("restructuring", "fractal_prefactor", "aggregate", "kf"),
        ],
    )?;
    Ok(x)
}

/// Parse a TOML configuration; errors name the file, the line and the key.
/// The reference parameter file is read as it is (see [`FileExtras`]).
pub fn parse_toml(text: &str, path: &Path) -> Result<(Config, FileExtras), String> {
    parse_file(text, path, take_reference_items, |c: &mut Config| {
        Some(&mut c.aggregate)
    })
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
        crate::config::apply_aggregate(&mut self.aggregate, o.n, o.df, o.kf, o.aggregate.as_ref());
        crate::config::apply_output(
            &mut self.output,
            o.samples,
            o.vtk_every,
            o.checkpoint_every,
            o.plot,
        );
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
        check_seed("restructuring.seed", r.seed)?;
        check_seed("restructuring.neck_seed", self.neck_seed())?;
        check_time("restructuring", r.dt, r.duration)?;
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
        check_fraction("restructuring.necking", r.necking)?;
        self.particle.check()?;
        self.neighbor_list.check()?;
        self.analysis.check()?;
        self.guard.check()?;
        crate::config::positive("steady.window", self.steady.window)?;
        nonneg(
            "steady.coordination_tolerance",
            self.steady.coordination_tolerance,
        )?;
        nonneg(
            "steady.convexity_tolerance",
            self.steady.convexity_tolerance,
        )?;
        self.output.check()?;
        if self.steady.enabled {
            let interval = self.restructuring.duration / self.output.samples as f64;
            if self.steady.window < 2.0 * interval {
                return Err(format!(
                    "steady.window = {:e} s must span at least two sample intervals ({:e} s each: duration / output.samples)",
                    self.steady.window, interval
                ));
            }
        }
        self.aggregate.check()?;
        Ok(self)
    }

    /// Total steps of the run: duration / dt rounded to the nearest integer (at least 1).
    pub fn total_steps(&self) -> u64 {
        crate::config::total_steps(self.restructuring.duration, self.restructuring.dt)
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
