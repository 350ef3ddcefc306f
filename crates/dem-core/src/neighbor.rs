//! Verlet neighbour list built by cell binning in O(N).
//!
//! A pair (i < j) is listed when its centre distance is below the Verlet
//! radius. The list stays valid while no particle has moved more than half
//! the skin (Verlet radius minus the largest model range) since the build;
//! [`NeighborList::needs_rebuild`] checks that every step, so correctness does
//! not depend on the rebuild period.

use crate::Vec3;
use serde::{Deserialize, Serialize};

/// Pairs within the Verlet radius, with the positions they were built from.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct NeighborList {
    /// Centre-distance threshold for listing a pair, m.
    pub verlet_radius: f64,
    /// Verlet radius minus the largest interaction range, m.
    pub skin: f64,
    /// Steps between scheduled rebuilds (the paper uses 20).
    pub period: u32,
    /// Listed pairs, i < j, sorted by i then j.
    pub pairs: Vec<[u32; 2]>,
    /// Positions at the last build, for the displacement check.
    built_at: Vec<Vec3>,
    /// Steps since the last build.
    pub age: u32,
    /// Number of builds so far (diagnostics).
    pub builds: u64,
    /// Cell-binning scratch, reused between builds.
    #[serde(skip)]
    scratch: CellScratch,
}

#[derive(Debug, Clone, Default, PartialEq)]
struct CellScratch {
    /// (cell, particle) of each particle, the start of each cell in
    /// `sorted`, and the fill pointers of the counting sorts.
    cell_of: Vec<[u32; 2]>,
    start: Vec<u32>,
    fill: Vec<u32>,
    /// (cell, particle) in cell order, and the coordinates as columns.
    sorted: Vec<[u32; 2]>,
    xs: Vec<f64>,
    ys: Vec<f64>,
    zs: Vec<f64>,
    /// Partners found for the current particle (branch-free writes).
    hits: Vec<u32>,
    /// Every pair found, as (lower, higher) index, before sorting.
    found: Vec<[u32; 2]>,
    /// Run starts of the pairs' counting sorts, one per particle.
    row: Vec<u32>,
    /// The reservoir: pairs within the Verlet radius plus [`RESERVOIR_MARGIN`]
    /// of it, in (i, j) order, and the positions it was found at.
    reservoir: Vec<[u32; 2]>,
    reservoir_at: Vec<Vec3>,
}

/// Width of the reservoir's shell beyond the Verlet radius, as a fraction of
/// it. While no particle has moved 0.49 of the shell since the reservoir was
/// found, it holds every pair within the Verlet radius (each centre distance
/// has changed by less than 0.98 of the shell), so a build filters it instead
/// of binning again. Wider: fewer binnings, more pairs to filter.
pub const RESERVOIR_MARGIN: f64 = 0.1;

impl NeighborList {
    /// An empty list; call [`NeighborList::build`] before use.
    pub fn new(verlet_radius: f64, skin: f64, period: u32) -> Self {
        Self {
            verlet_radius,
            skin,
            period: period.max(1),
            pairs: Vec::new(),
            built_at: Vec::new(),
            age: 0,
            builds: 0,
            scratch: CellScratch::default(),
        }
    }

    /// True when the scheduled period has elapsed or any particle has moved
    /// more than half the skin since the last build.
    pub fn needs_rebuild(&self, pos: &[Vec3]) -> bool {
        if self.built_at.len() != pos.len() || self.age >= self.period {
            return true;
        }
        let lim2 = 0.25 * self.skin * self.skin;
        pos.iter()
            .zip(&self.built_at)
            .any(|(p, q)| (p - q).norm_squared() > lim2)
    }

    /// The pairs within the Verlet radius, in (i, j) order, at `pos`. They
    /// are filtered from the reservoir ([`RESERVOIR_MARGIN`]) while it covers
    /// the positions, and the reservoir is found again by [`cell_pairs`]
    /// otherwise. Both give the same list: the filter applies the binning's
    /// own test, with the same arithmetic, to a superset of its pairs.
    pub fn build(&mut self, pos: &[Vec3]) {
        self.pairs.clear();
        self.built_at.clear();
        self.built_at.extend_from_slice(pos);
        self.age = 0;
        self.builds += 1;
        if pos.len() < 2 {
            return;
        }
        let s = &mut self.scratch;
        let shell = RESERVOIR_MARGIN * self.verlet_radius;
        let lim2 = (0.49 * shell) * (0.49 * shell);
        // A non-finite displacement fails `<=`: it counts as beyond.
        let covers = s.reservoir_at.len() == pos.len()
            && pos
                .iter()
                .zip(&s.reservoir_at)
                .all(|(p, q)| (p - q).norm_squared() <= lim2);
        if !covers {
            let mut reservoir = std::mem::take(&mut s.reservoir);
            cell_pairs(s, pos, self.verlet_radius + shell, &mut reservoir);
            s.reservoir = reservoir;
            s.reservoir_at.clear();
            s.reservoir_at.extend_from_slice(pos);
        }
        let rv2 = self.verlet_radius * self.verlet_radius;
        self.pairs.extend(s.reservoir.iter().filter(|&&[i, j]| {
            let (a, b) = (&pos[i as usize], &pos[j as usize]);
            let (dx, dy, dz) = (b.x - a.x, b.y - a.y, b.z - a.z);
            dx * dx + dy * dy + dz * dz < rv2
        }));
    }

    /// Count one more step since the build.
    pub fn tick(&mut self) {
        self.age = self.age.saturating_add(1);
    }
}

/// Every pair (i < j) closer than `radius` at `pos`, in (i, j) order, into
/// `out`: particles binned into cubic cells of side at least `radius`, each
/// cell paired with itself and its 13 forward neighbours (half of the 27) so
/// that every pair is tested once, and the pairs found put in order by two
/// stable counting sorts, by j and then by i.
fn cell_pairs(s: &mut CellScratch, pos: &[Vec3], radius: f64, out: &mut Vec<[u32; 2]>) {
    out.clear();
    let n = pos.len();
    if n < 2 {
        return;
    }
    // Bin finite positions only: a particle with a non-finite coordinate
    // (a blown-up run, caught by the scene's guard) has no neighbours.
    let finite = |p: &Vec3| p.iter().all(|c| c.is_finite());
    let Some(first) = pos.iter().find(|p| finite(p)) else {
        return;
    };
    let (mut lo, mut hi) = (*first, *first);
    for p in pos.iter().filter(|p| finite(p)) {
        lo = lo.inf(p);
        hi = hi.sup(p);
    }
    let ext = hi - lo;
    if !ext.iter().all(|e| e.is_finite()) {
        return;
    }
    // Cell side >= radius; coarsen so the dense grid holds at most ~4N + 64 cells.
    let mut side = radius;
    let max_cells = (4 * n + 64) as f64;
    loop {
        let cells: f64 = (0..3).map(|k| (ext[k] / side).floor() + 1.0).product();
        if cells <= max_cells {
            break;
        }
        side *= 1.26;
    }
    let dims = [0, 1, 2].map(|k| (ext[k] / side).floor() as usize + 1);
    let ncell = dims[0] * dims[1] * dims[2];
    s.cell_of.clear();
    let inv = 1.0 / side;
    let coord = |p: &Vec3| -> [usize; 3] {
        [0, 1, 2].map(|k| (((p[k] - lo[k]) * inv) as usize).min(dims[k] - 1))
    };
    for (i, p) in pos.iter().enumerate() {
        // Non-finite coordinates saturate to a cell here; their distances
        // are NaN or infinite below, so they pair with nothing.
        let c = coord(p);
        let id = (c[2] * dims[1] + c[1]) * dims[0] + c[0];
        s.cell_of.push([id as u32, i as u32]);
    }
    s.sorted.resize(n, [0, 0]);
    let by_cell = |x: &[u32; 2]| x[0] as usize;
    counting_sort(
        &s.cell_of,
        &mut s.sorted,
        ncell,
        by_cell,
        &mut s.start,
        &mut s.fill,
    );
    for col in [&mut s.xs, &mut s.ys, &mut s.zs] {
        col.clear();
    }
    for &[_, i] in &s.sorted {
        let p = &pos[i as usize];
        s.xs.push(p.x);
        s.ys.push(p.y);
        s.zs.push(p.z);
    }
    let rv2 = radius * radius;
    s.found.clear();
    let start = &s.start[..];
    let (sorted, xs, ys, zs) = (&s.sorted[..n], &s.xs[..n], &s.ys[..n], &s.zs[..n]);
    let row_id = |y: usize, z: usize| (z * dims[1] + y) * dims[0];
    for z in 0..dims[2] {
        for y in 0..dims[1] {
            for x in 0..dims[0] {
                let c = row_id(y, z) + x;
                let (c0, c1) = (start[c] as usize, start[c + 1] as usize);
                if c0 == c1 {
                    continue;
                }
                // Cells are numbered x-fastest, so the cells x-1..=x+1 of
                // a (y, z) row are one contiguous range of `sorted`. The
                // forward half of the neighbourhood: the rest of the own
                // cell and cell x+1 (range 0, from each particle on); row
                // y+1 of plane z; rows y-1..=y+1 of plane z+1.
                let (x0, x1) = (x.saturating_sub(1), (x + 1).min(dims[0] - 1));
                let span = |r: usize| (start[r + x0] as usize, start[r + x1 + 1] as usize);
                let mut ranges = [(0usize, 0usize); 5];
                ranges[0].1 = start[row_id(y, z) + x1 + 1] as usize;
                if y + 1 < dims[1] {
                    ranges[1] = span(row_id(y + 1, z));
                }
                if z + 1 < dims[2] {
                    let rows = y.saturating_sub(1)..=(y + 1).min(dims[1] - 1);
                    for (k, yy) in rows.enumerate() {
                        ranges[2 + k] = span(row_id(yy, z + 1));
                    }
                }
                let most: usize = ranges.iter().map(|r| r.1 - r.0).sum::<usize>() + c1 - c0;
                if s.hits.len() < most {
                    s.hits.resize(most, 0);
                }
                for a in c0..c1 {
                    ranges[0].0 = a + 1;
                    let (px, py, pz) = (xs[a], ys[a], zs[a]);
                    let mut m = 0;
                    for &(b0, b1) in &ranges {
                        let (bx, by, bz) = (&xs[b0..b1], &ys[b0..b1], &zs[b0..b1]);
                        let bi = &sorted[b0..b1];
                        let hits = &mut s.hits[m..m + bi.len()];
                        // Written unconditionally and kept by advancing
                        // the count: a branch would mispredict at every
                        // hit. A NaN or infinite distance fails the test.
                        let mut h = 0;
                        for k in 0..bi.len() {
                            let (dx, dy, dz) = (bx[k] - px, by[k] - py, bz[k] - pz);
                            hits[h] = bi[k][1];
                            h += (dx * dx + dy * dy + dz * dz < rv2) as usize;
                        }
                        m += h;
                    }
                    let i = sorted[a][1];
                    s.found.extend(
                        s.hits[..m]
                            .iter()
                            .map(|&j| if i < j { [i, j] } else { [j, i] }),
                    );
                }
            }
        }
    }
    // Sorted by i, then j: two stable counting sorts, by j and then by i.
    out.resize(s.found.len(), [0, 0]);
    let (by_j, by_i) = (|p: &[u32; 2]| p[1] as usize, |p: &[u32; 2]| p[0] as usize);
    counting_sort(&s.found, out, n, by_j, &mut s.row, &mut s.fill);
    counting_sort(out, &mut s.found, n, by_i, &mut s.row, &mut s.fill);
    std::mem::swap(out, &mut s.found);
}

/// Stable counting sort of `src` into `dst` (as long) by `key`, each below
/// `nkeys`. `start` receives where each key's run begins in `dst` (`nkeys`
/// + 1 entries); `fill` is scratch.
fn counting_sort<T: Copy>(
    src: &[T],
    dst: &mut [T],
    nkeys: usize,
    key: impl Fn(&T) -> usize,
    start: &mut Vec<u32>,
    fill: &mut Vec<u32>,
) {
    start.clear();
    start.resize(nkeys + 1, 0);
    for x in src {
        start[key(x) + 1] += 1;
    }
    for k in 0..nkeys {
        start[k + 1] += start[k];
    }
    fill.clear();
    fill.extend_from_slice(&start[..nkeys]);
    for &x in src {
        let f = &mut fill[key(&x)];
        dst[*f as usize] = x;
        *f += 1;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn brute(pos: &[Vec3], rv: f64) -> Vec<[u32; 2]> {
        let mut out = Vec::new();
        for i in 0..pos.len() {
            for j in i + 1..pos.len() {
                if (pos[j] - pos[i]).norm() < rv {
                    out.push([i as u32, j as u32]);
                }
            }
        }
        out
    }

    #[test]
    fn cell_list_matches_all_pairs() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        for &(n, box_side) in &[(2usize, 1.0), (50, 3.0), (400, 6.0), (300, 40.0)] {
            let pos: Vec<Vec3> = (0..n)
                .map(|_| {
                    Vec3::new(
                        rng.random::<f64>(),
                        rng.random::<f64>(),
                        rng.random::<f64>() * 0.1,
                    ) * box_side
                })
                .collect();
            let mut nl = NeighborList::new(1.0, 0.1, 20);
            nl.build(&pos);
            assert_eq!(nl.pairs, brute(&pos, 1.0), "n = {n}, box = {box_side}");
        }
    }

    /// Sparse sets, whose bounding box is mostly empty: a random walk (a
    /// chain, like a fractal aggregate's branches), the same with a far
    /// outlier that forces cells 1e7 to 1e8 times coarser than the Verlet
    /// radius, and coincident particles.
    #[test]
    fn sparse_and_extreme_sets_match_all_pairs() {
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let mut walk = vec![Vec3::new(-3.0, 2.0, -7.0)];
        for _ in 1..600 {
            let step = Vec3::new(
                rng.random::<f64>() - 0.5,
                rng.random::<f64>() - 0.5,
                rng.random::<f64>() - 0.5,
            );
            let last = walk[walk.len() - 1];
            walk.push(last + step.normalize() * 0.6);
        }
        let mut outlier = walk.clone();
        outlier.push(Vec3::new(4e9, -1e9, 3e8));
        outlier.push(Vec3::new(4e9 + 0.5, -1e9, 3e8));
        let mut twins = walk[..50].to_vec();
        twins.extend_from_slice(&walk[..50]);
        for (name, pos) in [("walk", walk), ("outlier", outlier), ("twins", twins)] {
            let mut nl = NeighborList::new(1.0, 0.1, 20);
            nl.build(&pos);
            assert_eq!(nl.pairs, brute(&pos, 1.0), "{name}");
            assert!(!nl.pairs.is_empty(), "{name}");
        }
    }

    #[test]
    fn non_finite_positions_terminate_and_drop_out() {
        let pos = vec![
            Vec3::zeros(),
            Vec3::new(0.5, 0.0, 0.0),
            Vec3::new(f64::NAN, 0.0, 0.0),
            Vec3::new(f64::INFINITY, 1.0, 0.0),
        ];
        let mut nl = NeighborList::new(1.0, 0.1, 20);
        nl.build(&pos);
        assert_eq!(nl.pairs, vec![[0, 1]]);
        nl.build(&[Vec3::new(f64::NAN, 0.0, 0.0); 3]);
        assert!(nl.pairs.is_empty());
    }

    #[test]
    fn rebuild_triggers_on_half_skin_displacement() {
        let mut pos = vec![Vec3::zeros(), Vec3::new(3.0, 0.0, 0.0)];
        let mut nl = NeighborList::new(2.0, 0.2, 1000);
        nl.build(&pos);
        pos[1].x -= 0.099;
        assert!(!nl.needs_rebuild(&pos));
        pos[1].x -= 0.002;
        assert!(nl.needs_rebuild(&pos));
    }
}
