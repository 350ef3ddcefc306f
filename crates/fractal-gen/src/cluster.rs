//! A rigid cluster in its centre-of-mass frame, and the merge step of tunable aggregation.

use crate::geom::{basis, random_circle, random_unit, rotation_onto, Grid};
use nalgebra::Vector3;
use rand::Rng;

/// Relative tolerance of the non-overlap test: a pair closer than `(1 - OVERLAP_TOL)` times
/// its contact distance is an overlap. Far below the 1e-6 r the outputs promise.
pub(crate) const OVERLAP_TOL: f64 = 1e-10;

/// A cluster in its own centre-of-mass frame (dimensionless units: lengths in `r_ref`).
#[derive(Clone, Debug)]
pub(crate) struct Cluster {
    pub pos: Vec<Vector3<f64>>,
    pub rad: Vec<f64>,
    /// Sum of `r_i^3`: the mass in units of a reference sphere's mass.
    pub mass: f64,
    /// Mass-weighted mean squared distance of the centres from the centre of mass.
    pub rg2: f64,
}

impl Cluster {
    pub(crate) fn monomer(r: f64) -> Self {
        Self {
            pos: vec![Vector3::zeros()],
            rad: vec![r],
            mass: r * r * r,
            rg2: 0.0,
        }
    }

    pub(crate) fn len(&self) -> usize {
        self.pos.len()
    }

    /// Build from positions in any frame: shift to the centre of mass and compute `rg2`.
    pub(crate) fn from_parts(mut pos: Vec<Vector3<f64>>, rad: Vec<f64>) -> Self {
        let (com, mass) = centre_of_mass(&pos, &rad);
        for p in &mut pos {
            *p -= com;
        }
        let rg2 = pos
            .iter()
            .zip(&rad)
            .map(|(p, r)| r * r * r * p.norm_squared())
            .sum::<f64>()
            / mass;
        Self {
            pos,
            rad,
            mass,
            rg2,
        }
    }
}

/// Mass-weighted (`r^3`) centre of mass and total mass.
pub(crate) fn centre_of_mass(pos: &[Vector3<f64>], rad: &[f64]) -> (Vector3<f64>, f64) {
    let mut m = 0.0;
    let mut c = Vector3::zeros();
    for (p, r) in pos.iter().zip(rad) {
        let w = r * r * r;
        m += w;
        c += w * p;
    }
    (c / m, m)
}

/// Why one merge did not produce a cluster.
#[derive(Clone, Debug)]
pub(crate) enum MergeFail {
    /// The law asks for a centre distance larger than the two clusters can span.
    TooFar { gamma: f64, gamma_max: f64 },
    /// The law asks for a merged Rg below the mass-weighted mean of the parts' Rg.
    Negative { rg_target: f64 },
    /// Every tried touching position overlapped.
    Overlap { gamma: f64, tries: usize },
    /// The work budget ran out.
    Budget,
}

/// Inputs of one merge that do not change between tries.
pub(crate) struct MergeSpec {
    /// The law's Rg^2 for the merged cluster.
    pub target_rg2: f64,
    /// Whether an unreachable distance may be clamped to the largest reachable one
    /// (allowed for intermediate clusters only, never for the final aggregate).
    pub allow_clamp: bool,
    /// Tries of a touching position before giving up.
    pub tries: usize,
    /// Largest radius of the whole aggregate: the grid cell edge is twice it.
    pub r_max: f64,
}

/// Outcome of a successful merge.
pub(crate) struct Merged {
    pub cluster: Cluster,
    pub clamped: bool,
}

/// Squared centre-of-mass distance that gives the merged cluster `target_rg2`
/// (see the crate docs for the derivation).
#[inline]
pub(crate) fn gamma_squared(m1: f64, rg1_2: f64, m2: f64, rg2_2: f64, target_rg2: f64) -> f64 {
    let m = m1 + m2;
    m * m / (m1 * m2) * (target_rg2 - (m1 * rg1_2 + m2 * rg2_2) / m)
}

/// Merge `c2` onto `c1` (the larger one stays fixed) so that their centres of mass are
/// `Gamma` apart, one particle of each touches, and nothing overlaps.
///
/// `work` counts particle checks plus tries, and is charged against `budget`.
pub(crate) fn merge<R: Rng>(
    c1: &Cluster,
    c2: &Cluster,
    spec: &MergeSpec,
    rng: &mut R,
    work: &mut u64,
    budget: u64,
) -> Result<Merged, MergeFail> {
    let (c1, c2) = if c2.len() > c1.len() {
        (c2, c1)
    } else {
        (c1, c2)
    };
    if c1.len() == 1 && c2.len() == 1 {
        // Two spheres: the distance is the contact distance; the law cannot be imposed.
        let u = random_unit(rng);
        let s = c1.rad[0] + c2.rad[0];
        let pos = vec![Vector3::zeros(), u * s];
        let rad = vec![c1.rad[0], c2.rad[0]];
        return Ok(Merged {
            cluster: Cluster::from_parts(pos, rad),
            clamped: true,
        });
    }
    let g2 = gamma_squared(c1.mass, c1.rg2, c2.mass, c2.rg2, spec.target_rg2);
    let positive = g2 > 0.0; // false for NaN too
    if !positive {
        return Err(MergeFail::Negative {
            rg_target: spec.target_rg2.sqrt(),
        });
    }
    let mut gamma = g2.sqrt();

    let a: Vec<f64> = c1.pos.iter().map(|p| p.norm()).collect();
    let b: Vec<f64> = c2.pos.iter().map(|p| p.norm()).collect();
    let reach1 = a
        .iter()
        .zip(&c1.rad)
        .map(|(a, r)| a + r)
        .fold(0.0, f64::max);
    let reach2 = b
        .iter()
        .zip(&c2.rad)
        .map(|(b, r)| b + r)
        .fold(0.0, f64::max);
    let r2max = c2.rad.iter().copied().fold(0.0, f64::max);
    let gamma_max = reach1 + reach2;
    let mut clamped = false;
    if gamma > gamma_max {
        if !spec.allow_clamp {
            return Err(MergeFail::TooFar { gamma, gamma_max });
        }
        gamma = gamma_max * (1.0 - 1e-6);
        clamped = true;
    }

    // Particles of cluster 2 sorted by distance from its centre, for range look-ups.
    let mut order2: Vec<u32> = (0..c2.len() as u32).collect();
    order2.sort_by(|&i, &j| b[i as usize].total_cmp(&b[j as usize]).then(i.cmp(&j)));
    let b_sorted: Vec<f64> = order2.iter().map(|&j| b[j as usize]).collect();
    let b_max = *b_sorted.last().unwrap_or(&0.0);

    // A cluster-1 particle can take part only if some cluster-2 particle at distance b from
    // its centre can reach it: |Gamma - a_i| <= b + r_i + r_j.
    let cand1: Vec<u32> = (0..c1.len() as u32)
        .filter(|&i| (gamma - a[i as usize]).abs() <= b_max + c1.rad[i as usize] + r2max)
        .collect();
    if cand1.is_empty() {
        return Err(MergeFail::TooFar { gamma, gamma_max });
    }

    let grid = Grid::new(&c1.pos, 2.0 * spec.r_max);
    *work += c1.len() as u64;
    let mut placed: Vec<Vector3<f64>> = Vec::with_capacity(c2.len());

    for _ in 0..spec.tries {
        *work += 1;
        if *work > budget {
            return Err(MergeFail::Budget);
        }
        let i = cand1[rng.random_range(0..cand1.len())] as usize;
        let (ai, ri) = (a[i], c1.rad[i]);
        let lo_b = (gamma - ai).abs() - ri - r2max;
        let hi_b = gamma + ai + ri + r2max;
        let j0 = b_sorted.partition_point(|&x| x < lo_b);
        let j1 = b_sorted.partition_point(|&x| x <= hi_b);
        if j0 >= j1 {
            continue;
        }
        let j = order2[rng.random_range(j0..j1)] as usize;
        let (bj, rj) = (b[j], c2.rad[j]);
        let s = ri + rj;
        // D = |x_i - c2| must let the sphere |y - c2| = b_j meet the sphere |y - x_i| = s,
        // and be reachable with |c2| = Gamma.
        let lo = (gamma - ai).abs().max((bj - s).abs());
        let hi = (gamma + ai).min(bj + s);
        if lo > hi + 1e-12 * (1.0 + hi) {
            continue;
        }
        let d = if hi > lo {
            lo + (hi - lo) * rng.random::<f64>()
        } else {
            lo
        };

        // Direction of cluster 2's centre: on the cone around x_i that gives |x_i - c2| = D.
        let u = if ai < 1e-12 {
            random_unit(rng)
        } else {
            let xi = c1.pos[i] / ai;
            let cos_t = ((ai * ai + gamma * gamma - d * d) / (2.0 * ai * gamma)).clamp(-1.0, 1.0);
            let sin_t = (1.0 - cos_t * cos_t).max(0.0).sqrt();
            let (e1, e2) = basis(&xi);
            let (c, s) = random_circle(rng);
            cos_t * xi + sin_t * (c * e1 + s * e2)
        };
        let c2pos = gamma * u;

        // Contact point of particle j: on the circle |p - c2| = b_j, |p - x_i| = s.
        let w = c1.pos[i] - c2pos;
        let dw = w.norm();
        let psi = random_circle(rng);
        let rot = if bj < 1e-12 {
            if (dw - s).abs() > 1e-9 * s {
                continue;
            }
            rotation_onto(&Vector3::z(), &random_unit(rng), psi)
        } else {
            if dw < 1e-12 {
                continue;
            }
            let wh = w / dw;
            let h = (dw * dw + bj * bj - s * s) / (2.0 * dw);
            let rho = (bj * bj - h * h).max(0.0).sqrt();
            let (f1, f2) = basis(&wh);
            let (c, s) = random_circle(rng);
            let t = (h * wh + rho * (c * f1 + s * f2)) / bj;
            let t = t / t.norm();
            rotation_onto(&(c2.pos[j] / bj), &t, psi)
        };

        // Overlap test of every cluster-2 particle against cluster 1's grid.
        placed.clear();
        let mut ok = true;
        for (k, (y, &rk)) in c2.pos.iter().zip(&c2.rad).enumerate() {
            let z = c2pos + rot * y;
            placed.push(z);
            if k == j {
                continue;
            }
            *work += 1;
            if z.norm() > reach1 + rk {
                continue;
            }
            let hit = grid.any_near(&z, |l| {
                *work += 1;
                let sum = rk + c1.rad[l];
                (c1.pos[l] - z).norm_squared()
                    < sum * sum * (1.0 - OVERLAP_TOL) * (1.0 - OVERLAP_TOL)
            });
            if hit {
                ok = false;
                break;
            }
        }
        if !ok {
            continue;
        }
        // Particle j touches particle i; check it against the rest of cluster 1 too.
        let zj = placed[j];
        let hit = grid.any_near(&zj, |l| {
            if l == i {
                return false;
            }
            let sum = rj + c1.rad[l];
            (c1.pos[l] - zj).norm_squared() < sum * sum * (1.0 - OVERLAP_TOL) * (1.0 - OVERLAP_TOL)
        });
        if hit {
            continue;
        }
        let mut pos = Vec::with_capacity(c1.len() + c2.len());
        pos.extend_from_slice(&c1.pos);
        pos.extend_from_slice(&placed);
        let mut rad = Vec::with_capacity(pos.len());
        rad.extend_from_slice(&c1.rad);
        rad.extend_from_slice(&c2.rad);
        return Ok(Merged {
            cluster: Cluster::from_parts(pos, rad),
            clamped,
        });
    }
    Err(MergeFail::Overlap {
        gamma,
        tries: spec.tries,
    })
}
