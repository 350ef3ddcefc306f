//! Tunable aggregation of fractal soot aggregates that obey the fractal law exactly.
//!
//! # The law
//!
//! Aggregates follow the fractal scaling law of the paper, section 2.1.6, Eq. 24:
//!
//! ```text
//! N = kf (Rg / r)^Df
//! ```
//!
//! with `N` primary particles, prefactor `kf`, fractal dimension `Df`, radius of gyration
//! `Rg` and primary-particle radius `r` (fresh soot: `Df = 1.8`, `kf = 1.4`).
//!
//! **Definition of `Rg`.** `Rg^2 = sum_i m_i |x_i - x_cm|^2 / sum_i m_i` with mass weights
//! `m_i = r_i^3` and the mass-weighted centre of mass `x_cm`. For monodisperse particles this
//! is the paper's root-mean-square distance of the centres from the centre of mass. The `r`
//! of Eq. 24 is always [`Params::radius`]: the common radius, or, for the lognormal option,
//! the geometric mean, to which the drawn radii are rescaled exactly (see [`LogNormalRadii`]).
//! [`Aggregate::radius_of_gyration`] computes this `Rg` from the output.
//!
//! # Algorithm
//!
//! Tunable particle-cluster aggregation (PCA) builds small clusters one monomer at a time;
//! tunable cluster-cluster aggregation (CCA) then merges them pairwise along a balanced
//! binary tree (Filippov, Zurita and Rosner 2000, *J. Colloid Interface Sci.* 229, 261;
//! the family of FLAGE and FracVAL). A PCA step is the CCA step with a one-particle cluster,
//! so both use the same merge.
//!
//! **Merge distance.** Let clusters 1 and 2 have masses `M1, M2` (`M = M1 + M2`), radii of
//! gyration `Rg1, Rg2` and centres of mass `c1, c2` with `Gamma = |c2 - c1|`. The merged
//! centre is `c = (M1 c1 + M2 c2) / M`, so `|c1 - c| = M2 Gamma / M` and
//! `|c2 - c| = M1 Gamma / M`. By the parallel-axis theorem applied to each part,
//!
//! ```text
//! M Rg^2 = M1 Rg1^2 + M1 |c1 - c|^2 + M2 Rg2^2 + M2 |c2 - c|^2
//!        = M1 Rg1^2 + M2 Rg2^2 + M1 M2 Gamma^2 / M,
//! Rg^2   = (M1 Rg1^2 + M2 Rg2^2) / M + M1 M2 Gamma^2 / M^2.
//! ```
//!
//! The law fixes the merged value `Rg^2 = r^2 ((N1 + N2) / kf)^(2 / Df)`, hence
//!
//! ```text
//! Gamma^2 = M^2 / (M1 M2) * ( r^2 ((N1 + N2) / kf)^(2 / Df) - (M1 Rg1^2 + M2 Rg2^2) / M ).
//! ```
//!
//! `Rg1` and `Rg2` are the parts' actual values, recomputed from their coordinates, so the
//! final aggregate meets the law up to floating-point rounding (about 1e-13 relative; the
//! tests check 1e-6) even where an intermediate cluster could not.
//!
//! **Placement.** Cluster 1 (the larger) stays fixed with its centre at the origin. A pair
//! `(i, j)` is drawn among the particles that can touch at this `Gamma`: with
//! `a_i = |x_i - c1|`, `b_j = |y_j - c2|` and `s = r_i + r_j`, the distance
//! `D = |x_i - c2|` must lie in `[max(|Gamma - a_i|, |b_j - s|), min(Gamma + a_i, b_j + s)]`.
//! `D` is drawn in that interval, `c2` on the cone around `x_i` that gives it, the contact
//! point `p` on the circle `|p - c2| = b_j`, `|p - x_i| = s`, and cluster 2 is rotated about
//! its own centre to bring particle `j` onto `p`, with a random spin about that axis. A
//! uniform grid (cell hashing, cell edge `2 r_max`) over cluster 1 tests the overlaps; a
//! pair closer than `(1 - 1e-10)` times its contact distance is an overlap. In a PCA step
//! (`b_j = 0`) every candidate `i` is scanned, 12 points on each contact circle.
//!
//! **Bounded search.** A merge makes at most 400 tries. After a failure it is retried
//! with a rebuilt PCA part (a fresh sub-seed); a PCA step that fails backtracks (drops the
//! last quarter of the monomers it added and regrows them). When equal-size merges of one
//! tree level keep failing (laws too compact for two clusters to interpenetrate as
//! deeply as `Gamma` demands, mostly at `Df >= 2.2`), the generator stops
//! trying them at that level and grows the larger part by PCA with the smaller part's
//! particles instead ([`Report::pca_fallbacks`]). The whole aggregate is restarted at
//! most 4 times, and all of it runs under a work budget of `30000 N + 3e6` particle
//! checks, so it always ends, with [`GenError::NoPlacement`] if nothing was found.
//!
//! **Intermediate clusters.** The geometry of two touching spheres is fixed, so the law is
//! not imposed on dimers; at small `kf` and `Df` it asks small clusters for more
//! extension than a straight chain has (for `Df = 1.5`, `kf = 1`: every `N <= 5`); with
//! broad size distributions a dimer of two large spheres may already exceed the law's
//! `Rg` for three. Where the law's `Gamma` is out of reach, or a step keeps failing, an
//! intermediate merge takes the nearest reachable `Gamma` instead
//! ([`Report::clamped_merges`]); every other merge, and always the final one, meets the
//! law exactly (up to rounding).
//!
//! **Polydisperse limits.** Because `r` in Eq. 24 is the geometric mean while the mass
//! sits in the larger spheres (`<r^3> = r^3 exp(4.5 ln^2 sigma_g)`), compact laws with
//! broad distributions ask for denser packing than aggregation reaches: with
//! `sigma_g = 1.35`, `Df = 2.5` and `kf = 2` fails from `N = 12` on; `sigma_g <= 1.35` with
//! `Df <= 2.1`, `kf <= 1.8` and `N >= 16` is tested to always succeed.
//!
//! **Cost.** A PCA step scans its cluster (`O(k)`), so PCA clusters cost `O(k^2)` but stay
//! small (8 to 15 particles); a CCA merge builds a grid over the larger part and tests the
//! smaller part's particles (`O(N1 + N2)` per try). The balanced tree has `log2(N / 8)`
//! levels of `O(N)` work each, so generation is `O(N log N)`; at compact laws the PCA
//! fallback at the top levels makes it up to `O(N^2)`.
//!
//! **Determinism.** All randomness comes from [`rand_chacha::ChaCha8Rng`] streams derived
//! from [`Params::seed`] with SplitMix64, one per merge attempt in a fixed sequential
//! order; no hash-table order reaches the results; random directions and angles use
//! rejection sampling with basic arithmetic and `sqrt` only (IEEE-754 correctly rounded),
//! never `sin`/`cos`. Same parameters give bit-identical coordinates on any thread count.
//! Across machines the only platform functions are `powf` (the law's `Rg`, once per
//! merge) and, for lognormal radii, `exp`/`ln`; these agree on every mainstream libm for
//! these arguments in practice, but are not guaranteed correctly rounded by the standard.
//!
//! ```
//! let p = fractal_gen::Params::new(150, 1.8, 1.4).with_seed(7);
//! let agg = fractal_gen::generate(&p).unwrap();
//! let law = fractal_gen::law_radius_of_gyration(150, 1.8, 1.4, p.radius);
//! assert!((agg.radius_of_gyration() / law - 1.0).abs() < 1e-9);
//! ```
#![warn(missing_docs)]

mod cluster;
mod geom;
mod pca;

use cluster::{Cluster, MergeFail, MergeSpec};
use nalgebra::Vector3;
use pca::PcaFail;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, LogNormal};

pub use geom_public::contact_pairs;

/// Generator parameters. Lengths in metres.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Params {
    /// Number of primary particles `N` (at least 1).
    pub n: usize,
    /// Fractal dimension `Df` of Eq. 24, in the open interval (1, 3).
    pub df: f64,
    /// Fractal prefactor `kf` of Eq. 24, positive.
    pub kf: f64,
    /// Primary-particle radius `r` of Eq. 24 in m: the common radius, or the geometric mean
    /// of the lognormal distribution. The paper uses 14 nm.
    pub radius: f64,
    /// Seed of every random stream; the same seed gives the same aggregate.
    pub seed: u64,
    /// Lognormal primary-particle sizes; `None` for monodisperse particles.
    pub polydispersity: Option<LogNormalRadii>,
}

/// Lognormal primary-particle radii with geometric mean [`Params::radius`].
///
/// Radii are drawn from `LogNormal(ln r, ln sigma_g)` and then rescaled by one common factor
/// so that their geometric mean is exactly `r`, the reference radius of Eq. 24.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct LogNormalRadii {
    /// Geometric standard deviation `sigma_g`, in [1, 4]; 1 is monodisperse.
    pub sigma_g: f64,
}

impl Params {
    /// Monodisperse parameters with the paper's 14 nm radius and seed 0.
    pub fn new(n: usize, df: f64, kf: f64) -> Self {
        Self {
            n,
            df,
            kf,
            radius: 14e-9,
            seed: 0,
            polydispersity: None,
        }
    }
    /// The same parameters with another seed.
    pub fn with_seed(mut self, seed: u64) -> Self {
        self.seed = seed;
        self
    }
    /// The same parameters with another primary radius (m).
    pub fn with_radius(mut self, radius: f64) -> Self {
        self.radius = radius;
        self
    }
    /// The same parameters with lognormal radii of geometric standard deviation `sigma_g`.
    pub fn with_lognormal(mut self, sigma_g: f64) -> Self {
        self.polydispersity = Some(LogNormalRadii { sigma_g });
        self
    }

    /// Check the ranges; the error names the offending parameter.
    pub fn validate(&self) -> Result<(), GenError> {
        let bad =
            |param: &'static str, reason: String| Err(GenError::InvalidParam { param, reason });
        if self.n < 1 {
            return bad("n", format!("must be at least 1, got {}", self.n));
        }
        if self.n > MAX_N {
            return bad("n", format!("must be at most {MAX_N}, got {}", self.n));
        }
        if !self.df.is_finite() || self.df <= 1.0 || self.df >= 3.0 {
            return bad(
                "df",
                format!(
                    "must be finite and in the open interval (1, 3), got {}",
                    self.df
                ),
            );
        }
        if !self.kf.is_finite() || self.kf <= 0.0 {
            return bad(
                "kf",
                format!("must be finite and positive, got {}", self.kf),
            );
        }
        if !self.radius.is_finite() || self.radius <= 0.0 {
            return bad(
                "radius",
                format!("must be finite and positive, got {}", self.radius),
            );
        }
        if !(RADIUS_RANGE.0..=RADIUS_RANGE.1).contains(&self.radius) {
            return bad(
                "radius",
                format!(
                    "must be between {:e} and {:e} m (the cubes and squares of lengths the \
                     generator sums would underflow or overflow), got {:e}",
                    RADIUS_RANGE.0, RADIUS_RANGE.1, self.radius
                ),
            );
        }
        if let Some(LogNormalRadii { sigma_g }) = self.polydispersity {
            if !sigma_g.is_finite() || !(1.0..=4.0).contains(&sigma_g) {
                return bad(
                    "sigma_g",
                    format!("must be finite and in [1, 4], got {sigma_g}"),
                );
            }
        }
        Ok(())
    }
}

/// Largest accepted `N`.
pub const MAX_N: usize = 10_000_000;

/// Accepted primary radii, m: far beyond any particle, and far inside f64's
/// range for the radii cubed (mass weights) and the squared distances of an
/// aggregate of [`MAX_N`] spheres (1e-300 and 1e300 produced NaN coordinates).
pub const RADIUS_RANGE: (f64, f64) = (1e-30, 1e30);

/// Why no aggregate was produced. `param` names the parameter to change.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum GenError {
    /// A parameter is out of its range or not finite.
    #[error("invalid {param}: {reason}")]
    InvalidParam {
        /// The parameter (`n`, `df`, `kf`, `radius`, `sigma_g`).
        param: &'static str,
        /// What is wrong with it.
        reason: String,
    },
    /// No arrangement of `N` touching, non-overlapping spheres can satisfy the law
    /// (a proven bound, checked before any work).
    #[error("infeasible {param}: {reason}")]
    Infeasible {
        /// The parameter to change (`kf`; the message says which way, and its range).
        param: &'static str,
        /// The bound that the law violates.
        reason: String,
    },
    /// The bounded search found no placement that meets the law.
    #[error("no aggregate found ({param}): {reason}")]
    NoPlacement {
        /// The parameter to relax (`df` or `kf`).
        param: &'static str,
        /// What the last failed merge needed.
        reason: String,
    },
}

/// A generated aggregate: sphere centres and radii in metres, centred on the
/// mass-weighted centre of mass.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Aggregate {
    /// Sphere centres (m).
    pub positions: Vec<Vector3<f64>>,
    /// Sphere radii (m).
    pub radii: Vec<f64>,
}

impl Aggregate {
    /// Number of primary particles.
    pub fn len(&self) -> usize {
        self.positions.len()
    }
    /// Whether there are no particles.
    pub fn is_empty(&self) -> bool {
        self.positions.is_empty()
    }
    /// Mass-weighted (`r^3`) centre of mass (m).
    pub fn centre_of_mass(&self) -> Vector3<f64> {
        cluster::centre_of_mass(&self.positions, &self.radii).0
    }
    /// Radius of gyration (m) as Eq. 24 uses it: mass-weighted (`r^3`) root-mean-square
    /// distance of the centres from the centre of mass.
    pub fn radius_of_gyration(&self) -> f64 {
        let (c, m) = cluster::centre_of_mass(&self.positions, &self.radii);
        let s: f64 = self
            .positions
            .iter()
            .zip(&self.radii)
            .map(|(p, r)| r * r * r * (p - c).norm_squared())
            .sum();
        (s / m).sqrt()
    }
    /// Geometric mean radius (m): the `r` of Eq. 24 for these particles.
    pub fn geometric_mean_radius(&self) -> f64 {
        (self.radii.iter().map(|r| r.ln()).sum::<f64>() / self.radii.len() as f64).exp()
    }
    /// The prefactor `kf = N (r / Rg)^Df` implied by Eq. 24 for dimension `df`, with `r` the
    /// geometric mean radius.
    pub fn prefactor(&self, df: f64) -> f64 {
        self.len() as f64 * (self.geometric_mean_radius() / self.radius_of_gyration()).powf(df)
    }
    /// Pairs `(i, j)`, `i < j`, whose surface gap is below `rel_tol` times the smaller
    /// radius (overlapping pairs included), sorted. Uses a uniform grid.
    pub fn contact_pairs(&self, rel_tol: f64) -> Vec<(usize, usize)> {
        contact_pairs(&self.positions, &self.radii, rel_tol)
    }
}

/// Radius of gyration (m) that Eq. 24 prescribes: `r (n / kf)^(1 / df)`.
pub fn law_radius_of_gyration(n: usize, df: f64, kf: f64, r: f64) -> f64 {
    r * (n as f64 / kf).powf(1.0 / df)
}

/// Rigorous bounds `(min, max)` on `Rg / r` for `n >= 2` touching, non-overlapping spheres
/// of equal radius `r` in one connected contact graph.
///
/// * Maximum: the straight chain, `sqrt((n^2 - 1) / 3)`. Centres at contact-graph
///   distance `k` are at most `2 r k` apart, and the path graph maximises every sum of
///   squared graph distances; the straight chain attains it.
/// * Minimum: the larger of `sqrt(2 (n - 1) / n)` (every pair at least `2 r` apart, since
///   `Rg^2 = sum_{i<j} d_ij^2 / n^2`; exact for `n <= 4`) and a volume bound (the `k`
///   nearest centres to the centre of mass fit, with their spheres, in a ball of radius
///   `t_k + r`, so `t_k >= r (k^(1/3) - 1)`).
pub fn rg_bounds(n: usize) -> (f64, f64) {
    let nf = n as f64;
    let max = ((nf * nf - 1.0) / 3.0).sqrt();
    let pair = (2.0 * (nf - 1.0) / nf).sqrt();
    let vol = ((1..=n)
        .map(|k| ((k as f64).cbrt() - 1.0).max(0.0).powi(2))
        .sum::<f64>()
        / nf)
        .sqrt();
    (pair.max(vol), max)
}

/// The parameters of aggregate `index` of a batch of `base`: its seed
/// derived from `base`'s and the index ([`derive_seed`]), so that each
/// aggregate of `soot generate --count` (and of the Python `generate`) is
/// the same whatever else is generated beside it.
pub fn batch_params(base: &Params, index: u64) -> Params {
    base.clone().with_seed(derive_seed(base.seed, index))
}

/// SplitMix64 of `seed` and `index`: independent seeds for aggregate `index` of a batch.
pub fn derive_seed(seed: u64, index: u64) -> u64 {
    splitmix(seed ^ splitmix(index.wrapping_add(0x5851_F42D_4C95_7F2D)))
}

#[inline]
fn splitmix(x: u64) -> u64 {
    let mut z = x.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Counters of one generation, for diagnostics and benchmarks.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Report {
    /// Merges performed in the successful build (N - 1).
    pub merges: usize,
    /// Intermediate merges whose law distance was out of reach and was clamped.
    pub clamped_merges: usize,
    /// Merges that failed and were redone with a rebuilt part.
    pub failed_merges: usize,
    /// Whole-aggregate restarts.
    pub restarts: usize,
    /// PCA steps undone by backtracking.
    pub backtracks: usize,
    /// CCA merges replaced by PCA growth of the larger part (too compact to interpenetrate).
    pub pca_fallbacks: usize,
    /// Work units spent (tries plus particle overlap checks).
    pub work: u64,
}

/// Generate one aggregate obeying Eq. 24 (see the crate docs). For `n = 1` the result is one
/// sphere at the origin, for `n = 2` two touching spheres: their `Rg` is fixed by geometry
/// and the law is not imposed.
pub fn generate(params: &Params) -> Result<Aggregate, GenError> {
    generate_with_report(params).map(|(a, _)| a)
}

/// [`generate`], also returning the counters of the search.
pub fn generate_with_report(params: &Params) -> Result<(Aggregate, Report), GenError> {
    params.validate()?;
    let n = params.n;
    let radii = draw_radii(params);
    if params.polydispersity.is_none() && n >= 3 {
        check_bounds(params)?;
    }
    let r_max = radii.iter().copied().fold(0.0, f64::max);
    let groups = group_count(n);
    let mut b = Builder {
        p: params,
        radii: &radii,
        r_max,
        counter: 0,
        work: 0,
        budget: WORK_PER_PARTICLE * n as u64 + WORK_BASE,
        report: Report::default(),
        last_fail: None,
        levels: Vec::new(),
    };
    let root = if groups == 1 {
        Node::Pca { lo: 0, hi: n }
    } else {
        Node::Cca {
            g0: 0,
            g1: groups,
            groups,
        }
    };
    let mut last = None;
    for restart in 0..MAX_RESTARTS {
        b.report.restarts = restart;
        b.report.merges = 0;
        b.report.clamped_merges = 0;
        match b.build(root, true) {
            Ok(c) => {
                b.report.work = b.work;
                return Ok((finish(c, params.radius), b.report));
            }
            Err(f) => {
                let budget_gone = f.is_budget();
                last = Some(f);
                if budget_gone {
                    break;
                }
            }
        }
    }
    Err(explain(params, b.last_fail.take().or(last)))
}

/// Tries of a touching position per merge.
const TRIES: usize = 400;
/// Attempts of one merge (each after rebuilding a part) before its parent is rebuilt.
const ATTEMPTS: usize = 3;
/// Whole-aggregate restarts.
const MAX_RESTARTS: usize = 4;
/// Work budget (tries plus particle checks) per particle, and its constant part.
const WORK_PER_PARTICLE: u64 = 30_000;
const WORK_BASE: u64 = 3_000_000;
/// Target size of the PCA clusters at the leaves of the CCA tree.
const PCA_SIZE: usize = 8;

/// Number of PCA groups: the largest power of two with at least `PCA_SIZE` particles each.
fn group_count(n: usize) -> usize {
    let mut g = 1;
    while 2 * g * PCA_SIZE <= n {
        g *= 2;
    }
    g
}

fn draw_radii(p: &Params) -> Vec<f64> {
    match p.polydispersity {
        Some(LogNormalRadii { sigma_g }) if sigma_g > 1.0 => {
            let mut rng = ChaCha8Rng::seed_from_u64(splitmix(p.seed ^ 0xA5A5_0000_0000_0001));
            let dist = LogNormal::new(0.0, sigma_g.ln()).expect("sigma_g validated");
            let mut r: Vec<f64> = (0..p.n).map(|_| dist.sample(&mut rng)).collect();
            let gm = (r.iter().map(|x| x.ln()).sum::<f64>() / p.n as f64).exp();
            for x in &mut r {
                *x /= gm;
            }
            r
        }
        _ => vec![1.0; p.n],
    }
}

/// A number for messages: four decimals in the usual range, scientific
/// notation outside it (Rust's `{}` writes 1e-300 with 300 digits).
struct Num(f64);

impl std::fmt::Display for Num {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let a = self.0.abs();
        if a == 0.0 || (1e-3..1e6).contains(&a) {
            // Shortest form that reads back, capped at four decimals.
            let four = format!("{:.4}", self.0);
            let short = self.0.to_string();
            f.write_str(if short.len() < four.len() {
                &short
            } else {
                &four
            })
        } else {
            write!(f, "{:.4e}", self.0)
        }
    }
}

fn check_bounds(p: &Params) -> Result<(), GenError> {
    let law = law_radius_of_gyration(p.n, p.df, p.kf, 1.0);
    let (min, max) = rg_bounds(p.n);
    let nf = p.n as f64;
    // kf range that keeps the law's Rg inside [min, max] at this n and df.
    let (kf_lo, kf_hi) = (nf / max.powf(p.df), nf / min.powf(p.df));
    if law > max * (1.0 + 1e-12) {
        return Err(GenError::Infeasible {
            param: "kf",
            reason: format!(
                "with n = {}, df = {}, kf = {} the law demands Rg = {} r, above the straight-chain \
                 maximum {:.4} r of {} touching spheres; kf must be at least {:.4} at this df",
                p.n,
                p.df,
                Num(p.kf),
                Num(law),
                max,
                p.n,
                kf_lo
            ),
        });
    }
    if law < min * (1.0 - 1e-12) {
        return Err(GenError::Infeasible {
            param: "kf",
            reason: format!(
                "with n = {}, df = {}, kf = {} the law demands Rg = {} r, below the minimum {:.4} r \
                 possible for {} non-overlapping spheres; kf must be at most {:.4} at this df",
                p.n,
                p.df,
                Num(p.kf),
                Num(law),
                min,
                p.n,
                kf_hi
            ),
        });
    }
    Ok(())
}

fn explain(p: &Params, f: Option<Failure>) -> GenError {
    let head = format!("n = {}, df = {}, kf = {}", p.n, p.df, Num(p.kf));
    let compact = |what: String| GenError::NoPlacement {
        param: "df",
        reason: format!("{head}: {what} (the law is too compact for the search; lower df or kf)"),
    };
    match f {
        None => compact("no merge was attempted".into()),
        Some(Failure::Merge(f, n1, n2)) => {
            let ctx = format!("merging clusters of {n1} and {n2} particles");
            match f {
                MergeFail::TooFar { gamma, gamma_max } => GenError::NoPlacement {
                    param: "kf",
                    reason: format!(
                        "{head}: {ctx}, the law needs their centres {gamma:.4} r apart but they reach at most \
                         {gamma_max:.4} r (the law is too loose for the clusters built; raise kf)"
                    ),
                },
                MergeFail::Negative { rg_target } => {
                    compact(format!("{ctx}, the law's Rg = {rg_target:.4} r is below the parts' own"))
                }
                MergeFail::Overlap { gamma, tries } => compact(format!(
                    "{ctx}, all {tries} touching positions with centres {gamma:.4} r apart overlapped, in every rebuild"
                )),
                MergeFail::Budget => compact(format!("{ctx}, the work budget ran out")),
            }
        }
        Some(Failure::Pca(f, n0)) => match f {
            PcaFail::TooFar { k, gamma, gamma_max } => GenError::NoPlacement {
                param: "kf",
                reason: format!(
                    "{head}: growing a cluster to {k} particles, the law puts the new monomer {gamma:.4} r from the \
                     centre of mass but the cluster reaches only {gamma_max:.4} r (raise kf)"
                ),
            },
            PcaFail::Stuck { k, gamma } => compact(format!(
                "growing a cluster from {n0} to {k} particles, no touching position {gamma:.4} r from the centre of \
                 mass was free of overlaps, after backtracking"
            )),
            PcaFail::Budget => compact(format!("growing a cluster from {n0} particles, the work budget ran out")),
        },
    }
}

fn finish(c: Cluster, radius: f64) -> Aggregate {
    let positions: Vec<Vector3<f64>> = c.pos.iter().map(|p| p * radius).collect();
    let radii: Vec<f64> = c.rad.iter().map(|r| r * radius).collect();
    // Rescaling commutes with centring up to rounding; recentre in metres.
    let (com, _) = cluster::centre_of_mass(&positions, &radii);
    let positions = positions.into_iter().map(|p| p - com).collect();
    Aggregate { positions, radii }
}

/// A node of the aggregation tree, over a contiguous range of particle indices.
#[derive(Clone, Copy, Debug)]
enum Node {
    /// PCA growth over particles `lo..hi` (one particle when `hi = lo + 1`).
    Pca { lo: usize, hi: usize },
    /// CCA over PCA groups `g0..g1` of `groups` groups.
    Cca { g0: usize, g1: usize, groups: usize },
}

/// A failed build: the last failure and the sizes involved.
#[derive(Clone, Debug)]
enum Failure {
    Merge(MergeFail, usize, usize),
    Pca(PcaFail, usize),
}

impl Failure {
    fn is_budget(&self) -> bool {
        matches!(
            self,
            Failure::Merge(MergeFail::Budget, ..) | Failure::Pca(PcaFail::Budget, _)
        )
    }
}

struct Builder<'a> {
    p: &'a Params,
    radii: &'a [f64],
    r_max: f64,
    /// Counts derived random streams: every merge or growth attempt gets a fresh one.
    counter: u64,
    work: u64,
    budget: u64,
    report: Report,
    last_fail: Option<Failure>,
    /// Per CCA tree level: merges that succeeded, nodes that fell back to PCA.
    levels: Vec<(u32, u32)>,
}

impl Builder<'_> {
    fn group_range(&self, g: usize, groups: usize) -> (usize, usize) {
        let n = self.p.n;
        (n * g / groups, n * (g + 1) / groups)
    }

    fn range(&self, node: Node) -> (usize, usize) {
        match node {
            Node::Pca { lo, hi } => (lo, hi),
            Node::Cca { g0, g1, groups } => (
                self.group_range(g0, groups).0,
                self.group_range(g1 - 1, groups).1,
            ),
        }
    }

    fn rng(&mut self) -> ChaCha8Rng {
        self.counter += 1;
        ChaCha8Rng::seed_from_u64(splitmix(self.p.seed ^ splitmix(self.counter)))
    }

    fn note(&mut self, f: &Failure) -> Result<(), Failure> {
        if f.is_budget() {
            return Err(f.clone());
        }
        self.last_fail = Some(f.clone());
        Ok(())
    }

    /// Grow `start` by PCA with the monomers `add`, retrying with fresh streams.
    fn grow(&mut self, start: &Cluster, add: &[f64], exact_last: bool) -> Result<Cluster, Failure> {
        let spec = pca::PcaSpec {
            add,
            kf: self.p.kf,
            df: self.p.df,
            exact_last,
            r_max: self.r_max,
        };
        let mut last = None;
        for _ in 0..ATTEMPTS {
            let mut rng = self.rng();
            let mut stats = pca::PcaStats::default();
            let out = pca::grow(
                start,
                &spec,
                &mut rng,
                &mut self.work,
                self.budget,
                &mut stats,
            );
            self.report.backtracks += stats.backtracks;
            match out {
                Ok(c) => {
                    self.report.merges += add.len();
                    self.report.clamped_merges += stats.clamped;
                    return Ok(c);
                }
                Err(f) => {
                    let f = Failure::Pca(f, start.len());
                    self.note(&f)?;
                    last = Some(f);
                }
            }
        }
        Err(last.expect("at least one attempt"))
    }

    fn build(&mut self, node: Node, is_root: bool) -> Result<Cluster, Failure> {
        let (ln, rn) = match node {
            Node::Pca { lo, hi } => {
                let start = Cluster::monomer(self.radii[lo]);
                let add = &self.radii[lo + 1..hi];
                return if add.is_empty() {
                    Ok(start)
                } else {
                    self.grow(&start, add, is_root)
                };
            }
            Node::Cca { g0, g1, groups } => {
                let mid = (g0 + g1) / 2;
                let side = |a: usize, b: usize| {
                    if b - a == 1 {
                        let (lo, hi) = self.group_range(a, groups);
                        Node::Pca { lo, hi }
                    } else {
                        Node::Cca {
                            g0: a,
                            g1: b,
                            groups,
                        }
                    }
                };
                (side(g0, mid), side(mid, g1))
            }
        };
        let mut left = self.build(ln, false)?;
        let mut right = self.build(rn, false)?;
        let n = left.len() + right.len();
        let spec = MergeSpec {
            target_rg2: (n as f64 / self.p.kf).powf(2.0 / self.p.df),
            allow_clamp: !is_root,
            tries: TRIES,
            r_max: self.r_max,
        };
        // Merges of one tree level have similar sizes and the same law ratio; once CCA has
        // failed there repeatedly and never succeeded, go straight to the fallback.
        let level = match node {
            Node::Cca { g0, g1, .. } => (g1 - g0).trailing_zeros() as usize,
            Node::Pca { .. } => 0,
        };
        if self.levels.len() <= level {
            self.levels.resize(level + 1, (0, 0));
        }
        let (ok, bad) = self.levels[level];
        if bad < 2 || bad < 2 * ok + 2 {
            for attempt in 0..ATTEMPTS {
                let mut rng = self.rng();
                match cluster::merge(&left, &right, &spec, &mut rng, &mut self.work, self.budget) {
                    Ok(m) => {
                        self.report.merges += 1;
                        self.report.clamped_merges += usize::from(m.clamped);
                        self.levels[level].0 += 1;
                        return Ok(m.cluster);
                    }
                    Err(f) => {
                        let f = Failure::Merge(f, left.len(), right.len());
                        self.note(&f)?;
                        self.report.failed_merges += 1;
                        // Rebuild a part only when it is a cheap PCA leaf; a rebuilt CCA
                        // subtree would redo all its own failures.
                        if attempt + 1 < ATTEMPTS {
                            if right.len() <= left.len() && matches!(rn, Node::Pca { .. }) {
                                right = self.build(rn, false)?;
                            } else if matches!(ln, Node::Pca { .. }) {
                                left = self.build(ln, false)?;
                            }
                        }
                    }
                }
            }
            self.levels[level].1 += 1;
        }
        // The law is too compact for these two shapes to interpenetrate: grow the larger
        // part by PCA with the smaller part's particles instead.
        self.report.pca_fallbacks += 1;
        let (big, small) = if right.len() <= left.len() {
            (&left, rn)
        } else {
            (&right, ln)
        };
        let (lo, hi) = self.range(small);
        let big = big.clone();
        self.grow(&big, &self.radii[lo..hi], is_root)
    }
}

mod geom_public {
    use super::geom::Grid;
    use nalgebra::Vector3;

    /// Pairs `(i, j)`, `i < j`, whose surface gap `|x_i - x_j| - r_i - r_j` is below
    /// `rel_tol * min(r_i, r_j)` (overlapping pairs included), sorted. Uses a uniform grid,
    /// so the cost is linear in the number of spheres.
    pub fn contact_pairs(
        positions: &[Vector3<f64>],
        radii: &[f64],
        rel_tol: f64,
    ) -> Vec<(usize, usize)> {
        let r_max = radii.iter().copied().fold(0.0, f64::max);
        if positions.is_empty() || r_max <= 0.0 {
            return Vec::new();
        }
        let h = 2.0 * r_max * (1.0 + rel_tol.max(0.0)) * (1.0 + 1e-12);
        let grid = Grid::new(positions, h);
        let mut out = Vec::new();
        for (i, (p, &ri)) in positions.iter().zip(radii).enumerate() {
            grid.any_near(p, |j| {
                if j > i {
                    let gap = (positions[j] - p).norm() - ri - radii[j];
                    if gap < rel_tol * ri.min(radii[j]) {
                        out.push((i, j));
                    }
                }
                false
            });
        }
        out.sort_unstable();
        out
    }
}
