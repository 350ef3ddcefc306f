//! Tunable particle-cluster aggregation: grow a cluster one monomer at a time so that every
//! step meets the law (the CCA merge with a one-particle cluster, specialised: an
//! incremental grid and an exhaustive scan of the candidates instead of random tries).

use crate::cluster::{gamma_squared, Cluster, OVERLAP_TOL};
use crate::geom::{basis, pack, random_circle, random_unit, CellHasher};
use nalgebra::Vector3;
use rand::seq::SliceRandom;
use rand::Rng;
use std::collections::HashMap;
use std::hash::BuildHasherDefault;

/// Angles tried on each candidate's contact circle.
const ANGLES: usize = 12;

/// `(cos, sin)` of the multiples of 30 degrees, from `sqrt` only (bit-identical everywhere).
fn circle12() -> [(f64, f64); ANGLES] {
    let h = 3f64.sqrt() / 2.0;
    [
        (1.0, 0.0),
        (h, 0.5),
        (0.5, h),
        (0.0, 1.0),
        (-0.5, h),
        (-h, 0.5),
        (-1.0, 0.0),
        (-h, -0.5),
        (-0.5, -h),
        (0.0, -1.0),
        (0.5, -h),
        (h, -0.5),
    ]
}
/// Distances tried between the law's and the largest reachable one when relaxing.
const RELAX_STEPS: usize = 8;

/// Why a growth failed.
#[derive(Clone, Debug)]
pub(crate) enum PcaFail {
    /// The law's distance is beyond the cluster's reach at the final step.
    TooFar {
        k: usize,
        gamma: f64,
        gamma_max: f64,
    },
    /// No touching position without overlap, after backtracking.
    Stuck { k: usize, gamma: f64 },
    /// The work budget ran out.
    Budget,
}

/// Incremental uniform grid: cells hold particle indices in insertion order, so removing
/// the most recent particles is a pop.
struct LiveGrid {
    inv_h: f64,
    cells: HashMap<u64, Vec<u32>, BuildHasherDefault<CellHasher>>,
}

impl LiveGrid {
    fn cell(&self, p: &Vector3<f64>) -> [i64; 3] {
        [
            (p.x * self.inv_h).floor() as i64,
            (p.y * self.inv_h).floor() as i64,
            (p.z * self.inv_h).floor() as i64,
        ]
    }
    fn insert(&mut self, p: &Vector3<f64>, i: u32) {
        let c = pack(self.cell(p));
        self.cells.entry(c).or_default().push(i);
    }
    fn remove_last(&mut self, p: &Vector3<f64>, i: u32) {
        let c = pack(self.cell(p));
        if let Some(v) = self.cells.get_mut(&c) {
            debug_assert_eq!(v.last(), Some(&i));
            v.pop();
        }
    }
    /// Whether a sphere `(p, r)` overlaps any indexed one but `skip`; charges one work unit
    /// per particle examined.
    #[allow(clippy::too_many_arguments)]
    fn overlaps(
        &self,
        p: &Vector3<f64>,
        r: f64,
        pos: &[Vector3<f64>],
        rad: &[f64],
        skip: usize,
        work: &mut u64,
    ) -> bool {
        let c = self.cell(p);
        for dx in -1..=1 {
            for dy in -1..=1 {
                for dz in -1..=1 {
                    if let Some(v) = self.cells.get(&pack([c[0] + dx, c[1] + dy, c[2] + dz])) {
                        *work += v.len() as u64;
                        for &l in v {
                            let l = l as usize;
                            if l == skip {
                                continue;
                            }
                            let sum = r + rad[l];
                            if (pos[l] - p).norm_squared()
                                < sum * sum * (1.0 - OVERLAP_TOL) * (1.0 - OVERLAP_TOL)
                            {
                                return true;
                            }
                        }
                    }
                }
            }
        }
        false
    }
}

/// Settings of one growth.
pub(crate) struct PcaSpec<'a> {
    /// Radii of the monomers to add, in order.
    pub add: &'a [f64],
    /// Fractal law: `rg2(n)` is the law's Rg^2 for `n` particles.
    pub kf: f64,
    /// Fractal dimension.
    pub df: f64,
    /// Whether the final cluster must meet the law (no clamping at the last step).
    pub exact_last: bool,
    /// Largest radius of the aggregate (grid cell edge is twice it).
    pub r_max: f64,
}

/// Outcome counters of a growth.
#[derive(Default)]
pub(crate) struct PcaStats {
    pub clamped: usize,
    pub backtracks: usize,
}

/// Grow `start` by the monomers of `spec.add`. `work` is charged against `budget`.
pub(crate) fn grow<R: Rng>(
    start: &Cluster,
    spec: &PcaSpec<'_>,
    rng: &mut R,
    work: &mut u64,
    budget: u64,
    stats: &mut PcaStats,
) -> Result<Cluster, PcaFail> {
    let n0 = start.len();
    let total = n0 + spec.add.len();
    let mut pos: Vec<Vector3<f64>> = Vec::with_capacity(total);
    let mut rad: Vec<f64> = Vec::with_capacity(total);
    pos.extend_from_slice(&start.pos);
    rad.extend_from_slice(&start.rad);
    let mut grid = LiveGrid {
        inv_h: 1.0 / (2.0 * spec.r_max),
        cells: HashMap::default(),
    };
    for (i, p) in pos.iter().enumerate() {
        grid.insert(p, i as u32);
    }
    let mut a: Vec<f64> = Vec::with_capacity(total);
    let mut cand: Vec<u32> = Vec::with_capacity(total);
    // Backtracking is bounded: at most this many failed steps per growth.
    let mut failures_left = 4 * spec.add.len() + 8;
    let mut fails_at = vec![0u8; total + 1];

    while pos.len() < total {
        let k = pos.len();
        let r_new = rad_of(spec, n0, k);
        // Centre of mass and Rg of the current cluster, exactly from the coordinates.
        let (com, m1) = crate::cluster::centre_of_mass(&pos, &rad);
        a.clear();
        let mut s2 = 0.0;
        let mut reach: f64 = 0.0;
        for (p, r) in pos.iter().zip(&rad) {
            let d = (p - com).norm();
            s2 += r * r * r * d * d;
            reach = reach.max(d + r);
            a.push(d);
        }
        *work += k as u64;
        if *work > budget {
            return Err(PcaFail::Budget);
        }
        let rg1_2 = s2 / m1;
        let m2 = r_new * r_new * r_new;
        let placed = if k == 1 {
            // Dimer: fixed by contact, the law cannot be imposed.
            Some(pos[0] + random_unit(rng) * (rad[0] + r_new))
        } else {
            let target = ((k + 1) as f64 / spec.kf).powf(2.0 / spec.df);
            let g2 = gamma_squared(m1, rg1_2, m2, 0.0, target);
            let exact = k + 1 == total && spec.exact_last;
            let positive = g2 > 0.0; // false for NaN too
            let gamma_max = reach + r_new;
            let mut gamma = g2.max(0.0).sqrt();
            if gamma > gamma_max {
                if exact {
                    return Err(PcaFail::TooFar {
                        k: k + 1,
                        gamma,
                        gamma_max,
                    });
                }
                gamma = gamma_max * (1.0 - 1e-6);
                stats.clamped += 1;
            }
            if exact && !positive {
                return Err(PcaFail::Stuck {
                    k: k + 1,
                    gamma: 0.0,
                });
            }
            // An intermediate step whose law distance is unreachable (g2 <= 0: the parts
            // are already larger than the law allows, e.g. a dimer of two large spheres) or
            // that keeps failing after backtracking, moves out from the law's distance
            // towards the largest reachable one; the later steps meet the law again.
            let relax = !exact && (!positive || fails_at[k] >= 2);
            if relax {
                let top = gamma_max * (1.0 - 1e-6);
                let mut found = None;
                for step in 0..=RELAX_STEPS {
                    let g = gamma + (top - gamma).max(0.0) * step as f64 / RELAX_STEPS as f64;
                    if let Some(p) =
                        place(&pos, &rad, &a, &com, g, r_new, &grid, &mut cand, rng, work)
                    {
                        stats.clamped += usize::from(step > 0 || !positive);
                        found = Some(p);
                        break;
                    }
                }
                found
            } else {
                place(
                    &pos, &rad, &a, &com, gamma, r_new, &grid, &mut cand, rng, work,
                )
            }
        };
        match placed {
            Some(p) => {
                grid.insert(&p, k as u32);
                pos.push(p);
                rad.push(r_new);
            }
            None => {
                fails_at[k] = fails_at[k].saturating_add(1);
                if failures_left == 0 {
                    let target = ((k + 1) as f64 / spec.kf).powf(2.0 / spec.df);
                    let g = gamma_squared(m1, rg1_2, m2, 0.0, target).max(0.0).sqrt();
                    return Err(PcaFail::Stuck { k: k + 1, gamma: g });
                }
                failures_left -= 1;
                stats.backtracks += 1;
                // Drop the most recent monomers (never the start cluster) and regrow them.
                let grown = k - n0;
                let back = (grown / 4).max(1).min(grown);
                for _ in 0..back {
                    let i = pos.len() - 1;
                    grid.remove_last(&pos[i], i as u32);
                    pos.pop();
                    rad.pop();
                }
                if pos.is_empty() {
                    unreachable!("the start cluster is never removed");
                }
            }
        }
    }
    Ok(Cluster::from_parts(pos, rad))
}

fn rad_of(spec: &PcaSpec<'_>, n0: usize, k: usize) -> f64 {
    spec.add[k - n0]
}

/// Find a position at distance `gamma` from `com` touching one particle and overlapping
/// none: all candidates in random order, `ANGLES` points on each contact circle.
#[allow(clippy::too_many_arguments)]
fn place<R: Rng>(
    pos: &[Vector3<f64>],
    rad: &[f64],
    a: &[f64],
    com: &Vector3<f64>,
    gamma: f64,
    r_new: f64,
    grid: &LiveGrid,
    cand: &mut Vec<u32>,
    rng: &mut R,
    work: &mut u64,
) -> Option<Vector3<f64>> {
    cand.clear();
    *work += a.len() as u64 / 4;
    for (i, (&ai, &ri)) in a.iter().zip(rad).enumerate() {
        let s = ri + r_new;
        if (ai - gamma).abs() <= s && ai + gamma >= s {
            cand.push(i as u32);
        }
    }
    cand.shuffle(rng);
    for &i in cand.iter() {
        let i = i as usize;
        let s = rad[i] + r_new;
        let w = pos[i] - com;
        let ai = a[i];
        let (centre, rho, e1, e2) = if ai < 1e-12 {
            // The candidate sits at the centre of mass: any direction at distance s = gamma.
            let u = random_unit(rng);
            (*com + u * gamma, 0.0, Vector3::zeros(), Vector3::zeros())
        } else {
            let wh = w / ai;
            let h = (gamma * gamma + ai * ai - s * s) / (2.0 * ai);
            let rho = (gamma * gamma - h * h).max(0.0).sqrt();
            let (e1, e2) = basis(&wh);
            (*com + h * wh, rho, e1, e2)
        };
        let (oc, os) = random_circle(rng);
        let angles = if rho > 0.0 { ANGLES } else { 1 };
        for &(tc, ts) in &circle12()[..angles] {
            *work += 1;
            // The table's angle plus the random offset (a product of unit complex numbers).
            let (c, s) = (oc * tc - os * ts, oc * ts + os * tc);
            let p = centre + rho * (c * e1 + s * e2);
            if !grid.overlaps(&p, r_new, pos, rad, i, work) {
                // The contact itself: guard against rounding (it is exact to ~1e-15).
                let sum = s;
                if (pos[i] - p).norm_squared()
                    >= sum * sum * (1.0 - OVERLAP_TOL) * (1.0 - OVERLAP_TOL)
                {
                    return Some(p);
                }
            }
        }
    }
    None
}
