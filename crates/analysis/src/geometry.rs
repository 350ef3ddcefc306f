//! Shared plumbing: input validation, normalisation and a cell list for pair search.

use nalgebra::Vector3;

/// Invalid input to a morphology function.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GeometryError {
    /// No spheres.
    #[error("the aggregate has no spheres")]
    Empty,
    /// `positions` and `radii` differ in length.
    #[error("{positions} positions but {radii} radii")]
    LengthMismatch {
        /// Number of positions.
        positions: usize,
        /// Number of radii.
        radii: usize,
    },
    /// A coordinate or radius is NaN or infinite.
    #[error("sphere {index}: non-finite position or radius")]
    NonFinite {
        /// Index of the offending sphere.
        index: usize,
    },
    /// A radius is zero or negative.
    #[error("sphere {index}: radius {radius} is not positive")]
    NonPositiveRadius {
        /// Index of the offending sphere.
        index: usize,
        /// The radius.
        radius: f64,
    },
}

/// Check lengths, finiteness and positive radii.
pub fn validate(positions: &[Vector3<f64>], radii: &[f64]) -> Result<(), GeometryError> {
    if positions.len() != radii.len() {
        return Err(GeometryError::LengthMismatch {
            positions: positions.len(),
            radii: radii.len(),
        });
    }
    if positions.is_empty() {
        return Err(GeometryError::Empty);
    }
    for (index, (p, &r)) in positions.iter().zip(radii).enumerate() {
        if !(p.x.is_finite() && p.y.is_finite() && p.z.is_finite() && r.is_finite()) {
            return Err(GeometryError::NonFinite { index });
        }
        if r <= 0.0 {
            return Err(GeometryError::NonPositiveRadius { index, radius: r });
        }
    }
    Ok(())
}

/// Positions centred on their centroid and divided by the mean radius, so that
/// tolerances inside the geometry code can be absolute. Returns `(positions, radii, scale)`
/// with `original = scale * normalised + centroid`.
pub(crate) fn normalise(
    positions: &[Vector3<f64>],
    radii: &[f64],
) -> (Vec<Vector3<f64>>, Vec<f64>, f64) {
    let n = positions.len().max(1) as f64;
    let centroid = positions.iter().fold(Vector3::zeros(), |a, p| a + p) / n;
    let scale = radii.iter().sum::<f64>() / n;
    let inv = 1.0 / scale;
    let p = positions.iter().map(|p| (p - centroid) * inv).collect();
    let r = radii.iter().map(|r| r * inv).collect();
    (p, r, scale)
}

/// Whether all radii agree to 1e-12 relative (then the exact equal-radius formulas apply).
pub(crate) fn equal_radii(radii: &[f64]) -> bool {
    let (lo, hi) = radii
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &r| {
            (lo.min(r), hi.max(r))
        });
    hi - lo <= 1e-12 * hi
}

/// A cell list over sphere centres: cubic cells of side `h`, only occupied cells stored,
/// sorted by packed `(ix, iy, iz)` so that each `(ix, iy)` column is a contiguous run of
/// cells ordered by `iz`; columns are found through a small open-addressing hash table.
/// Pair enumeration visits each unordered pair of neighbouring cells once (half stencil:
/// the next cell up the own column, and four forward columns). O(N log N) time, O(N)
/// memory, independent of the bounding box (fractal aggregates are mostly empty space).
pub(crate) struct CellList {
    /// Particle indices sorted by cell.
    order: Vec<u32>,
    /// Occupied cells: packed key and range into `order`.
    cells: Vec<(u64, u32, u32)>,
    /// Hash table of columns: `(column key, first cell, end cell)`; key `u64::MAX` = empty.
    table: Vec<(u64, u32, u32)>,
}

const BITS: u32 = 21;
const MASK: u64 = (1 << BITS) - 1;

#[inline]
fn pack(ix: u64, iy: u64, iz: u64) -> u64 {
    (ix << (2 * BITS)) | (iy << BITS) | iz
}

#[inline]
fn slot(key: u64, mask: usize) -> usize {
    (key.wrapping_mul(0x9E37_79B9_7F4A_7C15) >> 40) as usize & mask
}

impl CellList {
    /// Build with cell side `h` (must be at least the largest pair cutoff).
    pub(crate) fn new(positions: &[Vector3<f64>], h: f64) -> Self {
        let n = positions.len();
        let mut lo = Vector3::repeat(f64::INFINITY);
        let mut hi = Vector3::repeat(f64::NEG_INFINITY);
        for p in positions {
            lo = lo.inf(p);
            hi = hi.sup(p);
        }
        // Keep coordinates below 2^20 cells per axis; coarser cells stay correct.
        let h = h
            .max((hi - lo).max() / ((1u64 << 20) as f64))
            .max(f64::MIN_POSITIVE);
        let inv = 1.0 / h;
        let mut keyed: Vec<(u64, u32)> = positions
            .iter()
            .enumerate()
            .map(|(i, p)| {
                let c = (p - lo) * inv;
                // +1 so that the neighbour `i - 1` never underflows.
                (
                    pack(c.x as u64 + 1, c.y as u64 + 1, c.z as u64 + 1),
                    i as u32,
                )
            })
            .collect();
        keyed.sort_unstable_by_key(|e| e.0);
        let mut cells = Vec::with_capacity(n);
        let mut start = 0usize;
        for i in 1..=n {
            if i == n || keyed[i].0 != keyed[start].0 {
                cells.push((keyed[start].0, start as u32, i as u32));
                start = i;
            }
        }
        let tsize = (2 * cells.len()).next_power_of_two().max(16);
        let mask = tsize - 1;
        let mut table = vec![(u64::MAX, 0u32, 0u32); tsize];
        let mut c0 = 0usize;
        for c in 1..=cells.len() {
            if c == cells.len() || cells[c].0 >> BITS != cells[c0].0 >> BITS {
                let col = cells[c0].0 >> BITS;
                let mut s = slot(col, mask);
                while table[s].0 != u64::MAX {
                    s = (s + 1) & mask;
                }
                table[s] = (col, c0 as u32, c as u32);
                c0 = c;
            }
        }
        let order = keyed.into_iter().map(|e| e.1).collect();
        Self {
            order,
            cells,
            table,
        }
    }

    #[inline]
    fn column(&self, col: u64) -> (usize, usize) {
        let mask = self.table.len() - 1;
        let mut s = slot(col, mask);
        loop {
            let (k, a, b) = self.table[s];
            if k == col {
                return (a as usize, b as usize);
            }
            if k == u64::MAX {
                return (0, 0);
            }
            s = (s + 1) & mask;
        }
    }

    /// Call `f(i, j)` once for every unordered pair of particles in the same or
    /// neighbouring cells (a superset of the pairs closer than the cell side).
    #[inline]
    pub(crate) fn for_each_candidate_pair(&self, mut f: impl FnMut(usize, usize)) {
        let (order, cells) = (&self.order, &self.cells);
        for (ci, &(key, s, e)) in cells.iter().enumerate() {
            let own = &order[s as usize..e as usize];
            for a in 0..own.len() {
                for b in a + 1..own.len() {
                    f(own[a] as usize, own[b] as usize);
                }
            }
            let mut pair_with = |c2: usize| {
                let (_, s2, e2) = cells[c2];
                for &i in own {
                    for &j in &order[s2 as usize..e2 as usize] {
                        f(i as usize, j as usize);
                    }
                }
            };
            // The next cell up the own column.
            if ci + 1 < cells.len() && cells[ci + 1].0 == key + 1 {
                pair_with(ci + 1);
            }
            let (ix, iy, iz) = (key >> (2 * BITS), (key >> BITS) & MASK, key & MASK);
            for (x, y) in [
                (ix, iy + 1),
                (ix + 1, iy - 1),
                (ix + 1, iy),
                (ix + 1, iy + 1),
            ] {
                let (a, b) = self.column((x << BITS) | y);
                for (c2, cell) in cells.iter().enumerate().take(b).skip(a) {
                    let z = cell.0 & MASK;
                    if z + 1 < iz {
                        continue;
                    }
                    if z > iz + 1 {
                        break;
                    }
                    pair_with(c2);
                }
            }
        }
    }
}

/// All unordered pairs `(i, j)`, `i < j`, whose centre distance is below
/// `r_i + r_j + margin(r_i, r_j)`, found with a cell list. `max_margin` bounds `margin`.
pub(crate) fn pairs_within(
    positions: &[Vector3<f64>],
    radii: &[f64],
    max_margin: f64,
    margin: impl Fn(f64, f64) -> f64,
    mut f: impl FnMut(usize, usize, f64),
) {
    let rmax = radii.iter().fold(0.0f64, |a, &b| a.max(b));
    let cells = CellList::new(positions, 2.0 * rmax + max_margin);
    cells.for_each_candidate_pair(|i, j| {
        let cut = radii[i] + radii[j] + margin(radii[i], radii[j]);
        let d2 = (positions[i] - positions[j]).norm_squared();
        if d2 < cut * cut {
            let (a, b) = if i < j { (i, j) } else { (j, i) };
            f(a, b, d2.sqrt());
        }
    });
}
