//! Average coordination number, paper Eq. (26).

use crate::geometry::pairs_within;
use nalgebra::Vector3;

/// The paper's neighbour criterion: surface separation below 1 % of a primary diameter
/// (section 3.2, text after Eq. 26).
pub const DEFAULT_GAP_FRACTION: f64 = 0.01;

/// Neighbour pairs `(i, j)`, `i < j`: spheres whose surface separation
/// `|x_i - x_j| - r_i - r_j` is below `gap_fraction * (r_i + r_j)`, i.e. `gap_fraction`
/// times the primary diameter (for unequal radii the pair's mean diameter). Overlapping
/// pairs count. Found with a cell list, O(N) for bounded density.
pub fn neighbour_pairs(
    positions: &[Vector3<f64>],
    radii: &[f64],
    gap_fraction: f64,
) -> Vec<(usize, usize)> {
    let mut out = Vec::with_capacity(2 * positions.len());
    let n = positions.len().min(radii.len());
    let (positions, radii) = (&positions[..n], &radii[..n]);
    if n < 2 {
        return out;
    }
    let g = gap_fraction.max(0.0);
    let rmax = radii.iter().fold(0.0f64, |a, &b| a.max(b));
    pairs_within(
        positions,
        radii,
        2.0 * rmax * g,
        |a, b| g * (a + b),
        |i, j, _| out.push((i, j)),
    );
    out
}

/// Average coordination number `c = (1/N) sum_i N_nb,i` (paper Eq. 26) with the
/// neighbour criterion of [`neighbour_pairs`]; `c = 2 * pairs / N`. Returns 0 for
/// fewer than two spheres. Lengths beyond the shorter of the two slices are ignored.
///
/// ```
/// use analysis::coordination_number;
/// use nalgebra::Vector3;
/// // A straight chain of 3 touching unit spheres: c = 2 (N - 1) / N.
/// let p: Vec<_> = (0..3).map(|i| Vector3::new(2.0 * i as f64, 0.0, 0.0)).collect();
/// assert!((coordination_number(&p, &[1.0; 3], 0.01) - 4.0 / 3.0).abs() < 1e-12);
/// ```
pub fn coordination_number(positions: &[Vector3<f64>], radii: &[f64], gap_fraction: f64) -> f64 {
    let n = positions.len().min(radii.len());
    if n < 2 {
        return 0.0;
    }
    let g = gap_fraction.max(0.0);
    let rmax = radii[..n].iter().fold(0.0f64, |a, &b| a.max(b));
    let mut pairs = 0usize;
    pairs_within(
        &positions[..n],
        &radii[..n],
        2.0 * rmax * g,
        |a, b| g * (a + b),
        |_, _, _| pairs += 1,
    );
    2.0 * pairs as f64 / n as f64
}

/// Number of neighbours of every sphere (the `N_nb,i` of Eq. 26).
pub fn neighbour_counts(
    positions: &[Vector3<f64>],
    radii: &[f64],
    gap_fraction: f64,
) -> Vec<usize> {
    let mut counts = vec![0usize; positions.len().min(radii.len())];
    for (i, j) in neighbour_pairs(positions, radii, gap_fraction) {
        counts[i] += 1;
        counts[j] += 1;
    }
    counts
}
