//! Radius of gyration, fractal prefactor and a single-aggregate fractal dimension
//! (paper Eq. 24, `N = k_f (R_g / r)^D_f`).

use nalgebra::Vector3;
use rayon::prelude::*;

/// Fractal dimension of fresh soot used by the paper (section 2.1.6).
pub const DEFAULT_FRACTAL_DIMENSION: f64 = 1.8;

/// Radius of gyration: the root-mean-square distance of the primary-particle centres from
/// their centre of mass (paper, text after Eq. 24), mass-weighted with `m_i ∝ r_i^3`. For
/// equal spheres this is the plain RMS distance of the centres, the paper's definition; the
/// spheres' own moments of inertia (`(3/5) r^2` each) are not included.
///
/// Any length unit: where `r^3` or the squares leave the normal doubles (radii beyond
/// about 1e100 or below 1e-100), the sums are taken again in units of the largest radius.
pub fn radius_of_gyration(positions: &[Vector3<f64>], radii: &[f64]) -> f64 {
    let n = positions.len().min(radii.len());
    if n == 0 {
        return 0.0;
    }
    let (positions, radii) = (&positions[..n], &radii[..n]);
    let (rg, wsum) = gyration(positions, radii);
    if rg.is_finite() && wsum.is_normal() {
        return rg;
    }
    let s = radii.iter().copied().fold(0.0f64, f64::max);
    let p: Vec<Vector3<f64>> = positions.iter().map(|p| p / s).collect();
    let r: Vec<f64> = radii.iter().map(|r| r / s).collect();
    s * gyration(&p, &r).0
}

/// Radius of gyration, mass-weighted with `r^3`, and the sum of the weights.
fn gyration(positions: &[Vector3<f64>], radii: &[f64]) -> (f64, f64) {
    let n = positions.len();
    let w: Vec<f64> = radii[..n].iter().map(|r| r * r * r).collect();
    let wsum: f64 = w.iter().sum();
    let cm = positions[..n]
        .iter()
        .zip(&w)
        .fold(Vector3::zeros(), |a, (p, &m)| a + p * m)
        / wsum;
    let s: f64 = positions[..n]
        .iter()
        .zip(&w)
        .map(|(p, &m)| m * (p - cm).norm_squared())
        .sum();
    ((s / wsum).sqrt(), wsum)
}

/// Fractal prefactor implied by Eq. 24 at a given dimension: `k_f = N / (R_g / r)^D_f`.
///
/// `None` where it is undefined: `R_g = 0` (a single sphere, or centres that all
/// coincide, has no size for `N` to scale with; Eq. 24 would give infinity), and any
/// input that makes it no positive finite number (`R_g / r` so small that its power
/// underflows, a non-positive radius, no spheres).
///
/// ```
/// use analysis::fractal_prefactor;
/// assert_eq!(fractal_prefactor(2, 1.0, 1.0, 1.8), Some(2.0));
/// assert_eq!(fractal_prefactor(1, 0.0, 1.0, 1.8), None);
/// ```
pub fn fractal_prefactor(
    n: usize,
    radius_of_gyration: f64,
    primary_radius: f64,
    fractal_dimension: f64,
) -> Option<f64> {
    let kf = n as f64 / (radius_of_gyration / primary_radius).powf(fractal_dimension);
    (radius_of_gyration > 0.0 && kf.is_finite() && kf > 0.0).then_some(kf)
}

/// A single-aggregate fractal-dimension estimate with its uncertainty.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct FractalDimension {
    /// The slope `D_f`.
    pub value: f64,
    /// Standard error of the slope from the least-squares fit.
    pub std_error: f64,
    /// Number of radii in the fit.
    pub points: usize,
}

/// Lower end of the pair-correlation fit in mean radii: the centre distance
/// of neighbours with a surface gap of 1 % of a diameter (Eq. 26).
pub const FIRST_SHELL: f64 = 2.02;

/// Fractal dimension of one aggregate from the slope of its pair-correlation (mass–radius)
/// relation: `C(R)`, the number of ordered pairs of centres closer than `R`, scales as
/// `N R^D_f` in the fractal range. `D_f` is the least-squares slope of `ln C` against `ln R`
/// at 12 log-spaced radii from [`FIRST_SHELL`] `r` (just beyond the touching first
/// neighbours, so that rounding of their distances cannot change the count) to `2 R_g` (where the
/// finite size has bent the curve), with `r` the mean radius; `std_error` is the slope's
/// standard error from the residuals. The cumulative counts are correlated and the window
/// is a choice, so the error is a fit statistic, not a full uncertainty: on the authors'
/// Df = 1.8 aggregates the estimate is 1.68 (N = 50), 1.74 (N = 150) and 1.73 (N = 300)
/// (finite size bends the curve: generated Df = 1.8 aggregates give 1.74 to 1.76 at
/// N = 3,000), and moving the window to `[4 r, R_g]` raises it by 0.04 to 0.18. Returns `None` for fewer than 8
/// spheres or when `R_g < 3 r` (too compact to have a fractal range).
pub fn fractal_dimension(positions: &[Vector3<f64>], radii: &[f64]) -> Option<FractalDimension> {
    let n = positions.len().min(radii.len());
    if n < 8 {
        return None;
    }
    let r = radii[..n].iter().sum::<f64>() / n as f64;
    let rg = radius_of_gyration(positions, radii);
    // Just beyond the first shell: touching pairs sit at 2 r give or take
    // rounding, so C(2 r) itself counts a random part of them (half, for a
    // generated aggregate). 2.02 r, the neighbour distance of Eq. 26, counts
    // the whole shell.
    let (lo, hi) = (FIRST_SHELL * r, 2.0 * rg);
    if rg < 3.0 * r {
        return None;
    }
    const K: usize = 12;
    let radii: Vec<f64> = (0..K)
        .map(|k| lo * (hi / lo).powf(k as f64 / (K - 1) as f64))
        .collect();
    // Pairs counted into the bins between the radii, in parallel over i:
    // memory O(K), not one distance per pair (N = 60,000 took 14 GB). The
    // counts are integers, so the result does not depend on the threads.
    let p = &positions[..n];
    let bins = (0..n)
        .into_par_iter()
        .fold(
            || [0u64; K + 1],
            |mut h, i| {
                for q in &p[i + 1..] {
                    let d = (p[i] - q).norm();
                    h[radii.partition_point(|&r| r <= d)] += 1;
                }
                h
            },
        )
        .reduce(
            || [0u64; K + 1],
            |mut a, b| {
                a.iter_mut().zip(b).for_each(|(x, y)| *x += y);
                a
            },
        );
    let (mut xs, mut ys) = (Vec::with_capacity(K), Vec::with_capacity(K));
    let mut c = 0u64;
    for (k, &radius) in radii.iter().enumerate() {
        // Pairs closer than radius k: those in bins 0..=k.
        c += bins[k];
        if c > 0 {
            xs.push(radius.ln());
            ys.push((2.0 * c as f64).ln());
        }
    }
    let (slope, se) = ols_slope(&xs, &ys)?;
    Some(FractalDimension {
        value: slope,
        std_error: se,
        points: xs.len(),
    })
}

/// Least-squares slope and its standard error.
pub(crate) fn ols_slope(x: &[f64], y: &[f64]) -> Option<(f64, f64)> {
    let n = x.len();
    if n < 3 {
        return None;
    }
    let mx = x.iter().sum::<f64>() / n as f64;
    let my = y.iter().sum::<f64>() / n as f64;
    let sxx: f64 = x.iter().map(|a| (a - mx) * (a - mx)).sum();
    let sxy: f64 = x.iter().zip(y).map(|(a, b)| (a - mx) * (b - my)).sum();
    if sxx <= 0.0 {
        return None;
    }
    let slope = sxy / sxx;
    let icpt = my - slope * mx;
    let ss: f64 = x
        .iter()
        .zip(y)
        .map(|(a, b)| (b - icpt - slope * a).powi(2))
        .sum();
    Some((slope, (ss / (n - 2) as f64 / sxx).sqrt()))
}
