//! Volumes of unions and convex hulls of spheres.

use crate::discs::{union_area_discs, Estimate};
use crate::geometry::pairs_within;
use crate::hull::{polytope_measures, Facet, PolytopeMeasures};
use nalgebra::{Vector2, Vector3};
use std::f64::consts::PI;
use std::sync::OnceLock;

/// Volume of the union of spheres and how it was obtained.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct UnionVolume {
    /// The volume.
    pub value: f64,
    /// Estimated bound on `|value - exact|` (0 when only pairwise lenses were needed).
    pub error: f64,
    /// Number of sphere triples with a common point (0: the lens formula is exact).
    pub triple_overlaps: usize,
    /// Number of overlapping pairs.
    pub overlapping_pairs: usize,
}

/// Volume of the intersection (lens) of two balls of radii `r1`, `r2` at centre distance `d`:
/// `pi (r1 + r2 - d)^2 (d^2 + 2 d (r1 + r2) - 3 (r1 - r2)^2) / (12 d)`; the smaller ball when
/// one contains the other, 0 when they do not overlap.
pub fn lens_volume(r1: f64, r2: f64, d: f64) -> f64 {
    if d >= r1 + r2 {
        return 0.0;
    }
    if d <= (r1 - r2).abs() {
        let r = r1.min(r2);
        return 4.0 / 3.0 * PI * r * r * r;
    }
    let h = r1 + r2 - d;
    PI * h * h * (d * d + 2.0 * d * (r1 + r2) - 3.0 * (r1 - r2) * (r1 - r2)) / (12.0 * d)
}

/// Whether three pairwise-overlapping balls have a common point: the distance from
/// `c3` to the lens `B1 ∩ B2` is at most `r3`. The closest lens point is the projection of
/// `c3` onto one ball if that lies in the other, else the nearest point of the rim circle.
pub(crate) fn triple_intersects(
    c1: Vector3<f64>,
    r1: f64,
    c2: Vector3<f64>,
    r2: f64,
    c3: Vector3<f64>,
    r3: f64,
) -> bool {
    let q = c3;
    let inside = |c: Vector3<f64>, r: f64, x: Vector3<f64>| (x - c).norm() <= r * (1.0 + 1e-12);
    if inside(c1, r1, q) && inside(c2, r2, q) {
        return true;
    }
    let d = (c2 - c1).norm();
    if d <= (r1 - r2).abs() {
        let (c, r) = if r1 < r2 { (c1, r1) } else { (c2, r2) };
        return (q - c).norm() - r <= r3;
    }
    let proj = |c: Vector3<f64>, r: f64| {
        let w = q - c;
        let l = w.norm();
        if l <= r {
            q
        } else {
            c + w * (r / l)
        }
    };
    let mut best = f64::INFINITY;
    let p1 = proj(c1, r1);
    if inside(c2, r2, p1) {
        best = best.min((q - p1).norm());
    }
    let p2 = proj(c2, r2);
    if inside(c1, r1, p2) {
        best = best.min((q - p2).norm());
    }
    let n = (c2 - c1) / d;
    let a = (d * d + r1 * r1 - r2 * r2) / (2.0 * d);
    let rho = (r1 * r1 - a * a).max(0.0).sqrt();
    let w = q - (c1 + n * a);
    let along = n.dot(&w);
    let perp = (w - n * along).norm();
    best = best.min((along * along + (perp - rho) * (perp - rho)).sqrt());
    best <= r3 * (1.0 + 1e-12)
}

/// Volume of the union of spheres.
///
/// Inclusion–exclusion truncated after pairs, `sum V_i - sum_{i<j} lens_ij`, is exact when
/// no three balls share a point; triples are detected exactly ([`triple_intersects`]).
/// If there are some, the higher-order remainder involves only the set `T` of spheres in
/// such triples: `R = vol(U_T) - sum_T V_i + sum_{pairs in T} lens_ij`, and `vol(U_T)` is
/// integrated over z slices, `int A(z) dz` with `A` the exact union area of the slice discs,
/// by adaptive 12-point Gauss–Legendre between the breakpoints where `A` is not smooth
/// (sphere poles, rim-circle extremes, triple points). The stated error is the sum of the
/// adaptive refinement differences; the requested tolerance is 1e-10 of `vol(U_T)`.
/// Cost: O(N) with a cell list, plus the slicing of `T` only.
pub fn union_volume(positions: &[Vector3<f64>], radii: &[f64]) -> UnionVolume {
    let n = positions.len().min(radii.len());
    if n == 0 {
        return UnionVolume {
            value: 0.0,
            error: 0.0,
            triple_overlaps: 0,
            overlapping_pairs: 0,
        };
    }
    let (p, r, s) = crate::geometry::normalise(&positions[..n], &radii[..n]);
    let u = union_volume_normalised(&p, &r);
    let s3 = s * s * s;
    UnionVolume {
        value: u.value * s3,
        error: u.error * s3,
        ..u
    }
}

fn union_volume_normalised(p: &[Vector3<f64>], r: &[f64]) -> UnionVolume {
    let n = p.len();
    let mut adj: Vec<Vec<usize>> = vec![Vec::new(); n];
    let mut total: f64 = r.iter().map(|r| 4.0 / 3.0 * PI * r * r * r).sum();
    let mut pairs = 0usize;
    pairs_within(
        p,
        r,
        0.0,
        |_, _| 0.0,
        |i, j, d| {
            total -= lens_volume(r[i], r[j], d);
            adj[i].push(j);
            adj[j].push(i);
            pairs += 1;
        },
    );
    for a in adj.iter_mut() {
        a.sort_unstable();
    }
    let mut in_t = vec![false; n];
    let mut triples = Vec::new();
    for i in 0..n {
        for &j in adj[i].iter().filter(|&&j| j > i) {
            // common neighbours k > j (sorted merge)
            let (a, b) = (&adj[i], &adj[j]);
            let (mut x, mut y) = (0, 0);
            while x < a.len() && y < b.len() {
                match a[x].cmp(&b[y]) {
                    std::cmp::Ordering::Less => x += 1,
                    std::cmp::Ordering::Greater => y += 1,
                    std::cmp::Ordering::Equal => {
                        let k = a[x];
                        if k > j && triple_intersects(p[i], r[i], p[j], r[j], p[k], r[k]) {
                            triples.push([i, j, k]);
                            in_t[i] = true;
                            in_t[j] = true;
                            in_t[k] = true;
                        }
                        x += 1;
                        y += 1;
                    }
                }
            }
        }
    }
    if triples.is_empty() {
        return UnionVolume {
            value: total,
            error: 0.0,
            triple_overlaps: 0,
            overlapping_pairs: pairs,
        };
    }
    // The remainder splits over the connected components of the overlap graph restricted
    // to T: every higher-order term lies inside one of them.
    let mut comp = vec![usize::MAX; n];
    let mut remainder = 0.0;
    let mut err = 0.0;
    for start in 0..n {
        if !in_t[start] || comp[start] != usize::MAX {
            continue;
        }
        comp[start] = start;
        let mut members = vec![start];
        let mut k = 0;
        while k < members.len() {
            let i = members[k];
            for &j in &adj[i] {
                if in_t[j] && comp[j] == usize::MAX {
                    comp[j] = start;
                    members.push(j);
                }
            }
            k += 1;
        }
        let tp: Vec<Vector3<f64>> = members.iter().map(|&i| p[i]).collect();
        let tr: Vec<f64> = members.iter().map(|&i| r[i]).collect();
        remainder -= tr.iter().map(|r| 4.0 / 3.0 * PI * r * r * r).sum::<f64>();
        for &i in &members {
            for &j in &adj[i] {
                if j > i && in_t[j] {
                    remainder += lens_volume(r[i], r[j], (p[i] - p[j]).norm());
                }
            }
        }
        let (vol_t, e) = sliced_union_volume(&tp, &tr, 1e-10);
        remainder += vol_t;
        err += e;
    }
    UnionVolume {
        value: total + remainder,
        error: err,
        triple_overlaps: triples.len(),
        overlapping_pairs: pairs,
    }
}

/// Gauss–Legendre nodes and weights on [-1, 1] (Newton on the Legendre recurrence).
fn gauss_legendre() -> &'static [(f64, f64)] {
    static GL: OnceLock<Vec<(f64, f64)>> = OnceLock::new();
    GL.get_or_init(|| {
        const M: usize = 12;
        let mut out = Vec::with_capacity(M);
        for k in 0..M {
            let mut x = (PI * (k as f64 + 0.75) / (M as f64 + 0.5)).cos();
            let mut dp = 1.0;
            for _ in 0..100 {
                let (mut p0, mut p1) = (1.0, x);
                for l in 2..=M {
                    let p2 = ((2 * l - 1) as f64 * x * p1 - (l - 1) as f64 * p0) / l as f64;
                    p0 = p1;
                    p1 = p2;
                }
                dp = M as f64 * (x * p1 - p0) / (x * x - 1.0);
                let dx = p1 / dp;
                x -= dx;
                if dx.abs() < 1e-16 {
                    break;
                }
            }
            out.push((x, 2.0 / ((1.0 - x * x) * dp * dp)));
        }
        out
    })
}

/// `int_a^b f` by 12-point Gauss–Legendre.
fn gl(f: &mut impl FnMut(f64) -> f64, a: f64, b: f64) -> f64 {
    let (m, h) = (0.5 * (a + b), 0.5 * (b - a));
    gauss_legendre()
        .iter()
        .map(|&(x, w)| w * f(m + h * x))
        .sum::<f64>()
        * h
}

/// Adaptive bisection of `int_a^b f` (`whole` its 12-point estimate) to
/// `tol`, at most `depth` levels deep and at most `budget` more pairs of
/// Gauss-Legendre rules; the estimated error is added to `err`. The budget
/// bounds the work where the tolerance cannot be met (a slice far thinner
/// than its coordinates' resolution, as in a damaged state), which would
/// otherwise double the work at every level.
#[allow(clippy::too_many_arguments)]
fn adaptive(
    f: &mut impl FnMut(f64) -> f64,
    a: f64,
    b: f64,
    whole: f64,
    tol: f64,
    depth: u32,
    err: &mut f64,
    budget: &mut u64,
) -> f64 {
    let m = 0.5 * (a + b);
    let (l, r) = (gl(f, a, m), gl(f, m, b));
    *budget = budget.saturating_sub(1);
    let diff = (l + r - whole).abs();
    if diff <= tol || depth == 0 || *budget == 0 {
        *err += diff;
        return l + r;
    }
    adaptive(f, a, m, l, 0.5 * tol, depth - 1, err, budget)
        + adaptive(f, m, b, r, 0.5 * tol, depth - 1, err, budget)
}

/// Work bound of [`sliced_union_volume`], in pairs of 12-point rules: a base
/// plus a share per slice window. The analysis tests and compacted aggregates
/// (the benchmark's, and it shrunk to 90, 80 and 70 %) use about one pair per
/// window, 2,575 at most in all: a hundredth of the bound.
const SLICE_BUDGET_BASE: u64 = 20_000;
const SLICE_BUDGET_PER_WINDOW: u64 = 200;

/// Union volume of a (small) set of spheres by slicing: `int A(z) dz`. Returns the
/// volume and the estimated quadrature error; `rel_tol` is relative to the volume.
pub(crate) fn sliced_union_volume(p: &[Vector3<f64>], r: &[f64], rel_tol: f64) -> (f64, f64) {
    let n = p.len();
    let mut zs: Vec<f64> = Vec::with_capacity(4 * n);
    for i in 0..n {
        zs.push(p[i].z - r[i]);
        zs.push(p[i].z + r[i]);
    }
    for i in 0..n {
        for j in i + 1..n {
            let d = (p[j] - p[i]).norm();
            if d >= r[i] + r[j] || d <= (r[i] - r[j]).abs() {
                continue;
            }
            let nn = (p[j] - p[i]) / d;
            let a = (d * d + r[i] * r[i] - r[j] * r[j]) / (2.0 * d);
            let rho = (r[i] * r[i] - a * a).max(0.0).sqrt();
            let qz = p[i].z + a * nn.z;
            let ext = rho * (1.0 - nn.z * nn.z).max(0.0).sqrt();
            zs.push(qz - ext);
            zs.push(qz + ext);
            for k in j + 1..n {
                if let Some((z1, z2)) = triple_point_z(p[i], r[i], p[j], r[j], p[k], r[k]) {
                    zs.push(z1);
                    zs.push(z2);
                }
            }
        }
    }
    zs.sort_unstable_by(f64::total_cmp);
    zs.dedup_by(|a, b| (*a - *b).abs() < 1e-13);
    let mut cs: Vec<Vector2<f64>> = Vec::with_capacity(n);
    let mut rs: Vec<f64> = Vec::with_capacity(n);
    let mut area = |z: f64| {
        cs.clear();
        rs.clear();
        for i in 0..n {
            let h = z - p[i].z;
            let r2 = r[i] * r[i] - h * h;
            if r2 > 0.0 {
                cs.push(p[i].xy());
                rs.push(r2.sqrt());
            }
        }
        union_area_discs(&cs, &rs)
    };
    let upper: f64 = r.iter().map(|r| 4.0 / 3.0 * PI * r * r * r).sum();
    let tol = rel_tol * upper;
    let (mut vol, mut err) = (0.0, 0.0);
    let span = zs.last().copied().unwrap_or(0.0) - zs.first().copied().unwrap_or(0.0);
    let mut budget = SLICE_BUDGET_BASE + SLICE_BUDGET_PER_WINDOW * zs.len() as u64;
    for w in zs.windows(2) {
        let (a, b) = (w[0], w[1]);
        if b <= a {
            continue;
        }
        // Smoothstep substitution z = a + (b - a)(3t^2 - 2t^3): the endpoint singularities
        // of A (powers 1/2 and 3/2 of the distance to a breakpoint) become analytic in t.
        let mut g = |t: f64| {
            let s = t * t * (3.0 - 2.0 * t);
            area(a + (b - a) * s) * (b - a) * 6.0 * t * (1.0 - t)
        };
        let whole = gl(&mut g, 0.0, 1.0);
        let part_tol = tol * (b - a) / span.max(f64::MIN_POSITIVE);
        vol += adaptive(&mut g, 0.0, 1.0, whole, part_tol, 40, &mut err, &mut budget);
    }
    (vol, err)
}

/// z of the two common points of three spheres, if they exist.
fn triple_point_z(
    p1: Vector3<f64>,
    r1: f64,
    p2: Vector3<f64>,
    r2: f64,
    p3: Vector3<f64>,
    r3: f64,
) -> Option<(f64, f64)> {
    let d = (p2 - p1).norm();
    if d == 0.0 {
        return None;
    }
    let ex = (p2 - p1) / d;
    let w = p3 - p1;
    let i = ex.dot(&w);
    let eyv = w - ex * i;
    let j = eyv.norm();
    if j < 1e-12 {
        return None;
    }
    let ey = eyv / j;
    let ez = ex.cross(&ey);
    let x = (r1 * r1 - r2 * r2 + d * d) / (2.0 * d);
    let y = (r1 * r1 - r3 * r3 + i * i + j * j - 2.0 * i * x) / (2.0 * j);
    let z2 = r1 * r1 - x * x - y * y;
    if z2 < 0.0 {
        return None;
    }
    let base = p1 + ex * x + ey * y;
    let z = z2.sqrt();
    Some((base.z - z * ez.z, base.z + z * ez.z))
}

/// Unit directions of a geodesic icosphere (`level` subdivisions) and their covering
/// radius `delta`: every unit vector is within angle `delta` of one of them (bounded by
/// the largest spherical circumradius of the triangles).
fn icosphere(level: usize) -> &'static (Vec<Vector3<f64>>, f64) {
    static LEVELS: OnceLock<Vec<(Vec<Vector3<f64>>, f64)>> = OnceLock::new();
    let all = LEVELS.get_or_init(|| {
        let t = (1.0 + 5f64.sqrt()) / 2.0;
        let mut v: Vec<Vector3<f64>> = [
            (-1.0, t, 0.0),
            (1.0, t, 0.0),
            (-1.0, -t, 0.0),
            (1.0, -t, 0.0),
            (0.0, -1.0, t),
            (0.0, 1.0, t),
            (0.0, -1.0, -t),
            (0.0, 1.0, -t),
            (t, 0.0, -1.0),
            (t, 0.0, 1.0),
            (-t, 0.0, -1.0),
            (-t, 0.0, 1.0),
        ]
        .iter()
        .map(|&(x, y, z)| Vector3::new(x, y, z).normalize())
        .collect();
        let mut f: Vec<[usize; 3]> = vec![
            [0, 11, 5],
            [0, 5, 1],
            [0, 1, 7],
            [0, 7, 10],
            [0, 10, 11],
            [1, 5, 9],
            [5, 11, 4],
            [11, 10, 2],
            [10, 7, 6],
            [7, 1, 8],
            [3, 9, 4],
            [3, 4, 2],
            [3, 2, 6],
            [3, 6, 8],
            [3, 8, 9],
            [4, 9, 5],
            [2, 4, 11],
            [6, 2, 10],
            [8, 6, 7],
            [9, 8, 1],
        ];
        let mut out = Vec::new();
        for _ in 0..=5 {
            let delta = f
                .iter()
                .map(|t| {
                    let nrm = (v[t[1]] - v[t[0]]).cross(&(v[t[2]] - v[t[0]])).normalize();
                    nrm.dot(&v[t[0]]).abs().min(1.0).acos()
                })
                .fold(0.0f64, f64::max);
            out.push((v.clone(), delta));
            let mut cache = std::collections::HashMap::new();
            let mut mid = |a: usize, b: usize, v: &mut Vec<Vector3<f64>>| -> usize {
                *cache.entry((a.min(b), a.max(b))).or_insert_with(|| {
                    v.push(((v[a] + v[b]) / 2.0).normalize());
                    v.len() - 1
                })
            };
            let mut nf = Vec::with_capacity(4 * f.len());
            for t in &f {
                let ab = mid(t[0], t[1], &mut v);
                let bc = mid(t[1], t[2], &mut v);
                let ca = mid(t[2], t[0], &mut v);
                nf.extend([[t[0], ab, ca], [t[1], bc, ab], [t[2], ca, bc], [ab, bc, ca]]);
            }
            f = nf;
        }
        out
    });
    &all[level.min(all.len() - 1)]
}

/// Volume of the convex hull of spheres (the hull wraps the sphere surfaces).
///
/// Equal radii: exact by the Steiner formula on the hull of the centres,
/// `V + S r + M r^2 + (4/3) pi r^3` with `M = (1/2) sum_edges length * exterior dihedral
/// angle`; flat centre sets are exact too (segment: capsule; polygon: rounded slab).
/// Unequal radii: sample every sphere that can reach the hull at the vertices of a
/// geodesic icosphere with covering angle `delta`; the sampled hull `K_s` lies inside the
/// true hull `K`, and `K` lies inside `K_s` grown by `eps = r_max (1 - cos delta)`, so
/// `vol K` is in `[V_s, V_s + S_s eps + M_s eps^2 + (4/3) pi eps^3]`. The icosphere is refined
/// until the half-width is below 1e-4 relative or level 4 is reached (2562 points per
/// sphere, `delta` ≈ 0.04 rad, half-width ≈ `S r_max delta^2 / 4`: about 1e-3 relative for
/// a 20-sphere aggregate, less for larger ones); the midpoint is returned with the
/// half-width as `error`, a rigorous bound.
pub fn hull_volume_spheres(positions: &[Vector3<f64>], radii: &[f64]) -> Estimate {
    let n = positions.len().min(radii.len());
    if n == 0 {
        return Estimate {
            value: 0.0,
            error: 0.0,
        };
    }
    let (p, r, s) = crate::geometry::normalise(&positions[..n], &radii[..n]);
    let e = hull_volume_normalised(&p, &r);
    let s3 = s * s * s;
    Estimate {
        value: e.value * s3,
        error: e.error * s3,
    }
}

/// Tolerance for flat hulls, in units of the mean radius.
pub(crate) fn flat_eps(p: &[Vector3<f64>]) -> f64 {
    1e-10 * (1.0 + p.iter().fold(0.0f64, |a, q| a.max(q.norm())))
}

pub(crate) fn centre_hull(p: &[Vector3<f64>]) -> (PolytopeMeasures, Option<Vec<Facet>>) {
    polytope_measures(p, flat_eps(p))
}

fn hull_volume_normalised(p: &[Vector3<f64>], r: &[f64]) -> Estimate {
    let (m, facets) = centre_hull(p);
    let (rlo, rhi) = r.iter().fold((f64::INFINITY, 0.0f64), |(lo, hi), &x| {
        (lo.min(x), hi.max(x))
    });
    if crate::geometry::equal_radii(r) {
        return Estimate {
            value: m.parallel_volume(r[0]),
            error: 0.0,
        };
    }
    let lower_exact = m.parallel_volume(rlo);
    let depth = |q: &Vector3<f64>| -> f64 {
        match &facets {
            Some(fs) => fs
                .iter()
                .map(|f| f.d - f.n.dot(q))
                .fold(f64::INFINITY, f64::min)
                .max(0.0),
            None => 0.0,
        }
    };
    // Spheres that are not candidates lie inside (centre hull) + r_min, which is the hull of
    // r_min balls at the centre-hull vertices: sample those instead.
    let mut sample: Vec<(usize, f64)> = Vec::new();
    match &facets {
        Some(fs) => {
            let mut on_hull = vec![false; p.len()];
            for f in fs {
                for &v in &f.v {
                    on_hull[v] = true;
                }
            }
            for i in 0..p.len() {
                if depth(&p[i]) + rlo < r[i] {
                    sample.push((i, r[i]));
                } else if on_hull[i] {
                    sample.push((i, rlo));
                }
            }
        }
        None => sample.extend((0..p.len()).map(|i| (i, r[i]))),
    }
    let eps = flat_eps(p);
    let mut best = Estimate {
        value: lower_exact,
        error: f64::INFINITY,
    };
    for level in 2..=4 {
        let (dirs, delta) = icosphere(level);
        let mut pts = Vec::with_capacity(sample.len() * dirs.len());
        for &(i, ri) in &sample {
            pts.extend(dirs.iter().map(|d| p[i] + d * ri));
        }
        let (ms, _) = polytope_measures(&pts, eps);
        let e = rhi * (1.0 - delta.cos());
        let hi = ms.parallel_volume(e);
        let lo = ms.volume.max(lower_exact);
        best = Estimate {
            value: 0.5 * (lo + hi),
            error: 0.5 * (hi - lo),
        };
        if best.error <= 1e-4 * best.value {
            break;
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn slicing_agrees_with_lens_formula_without_triples() {
        let p = [
            Vector3::new(0.0, 0.0, 0.0),
            Vector3::new(1.3, 0.4, -0.2),
            Vector3::new(2.9, 0.1, 0.5),
        ];
        let r = [1.0, 0.8, 1.1];
        let exact: f64 = r.iter().map(|r| 4.0 / 3.0 * PI * r * r * r).sum::<f64>()
            - lens_volume(r[0], r[1], (p[0] - p[1]).norm())
            - lens_volume(r[1], r[2], (p[1] - p[2]).norm());
        assert!(!triple_intersects(p[0], r[0], p[1], r[1], p[2], r[2]));
        let (v, e) = sliced_union_volume(&p, &r, 1e-10);
        assert!((v - exact).abs() < 1e-8 * exact, "{v} {exact} {e}");
        assert!(e < 1e-8 * exact);
    }

    #[test]
    fn triple_detection() {
        let c = |x: f64, y: f64| Vector3::new(x, y, 0.0);
        // Equilateral triangle of side s: common point iff circumradius s / sqrt(3) <= r.
        let s = 1.7;
        assert!(triple_intersects(
            c(0.0, 0.0),
            1.0,
            c(s, 0.0),
            1.0,
            c(s / 2.0, s * 0.75f64.sqrt()),
            1.0
        ));
        let s = 1.76;
        assert!(!triple_intersects(
            c(0.0, 0.0),
            1.0,
            c(s, 0.0),
            1.0,
            c(s / 2.0, s * 0.75f64.sqrt()),
            1.0
        ));
        // Third sphere centre inside the lens.
        assert!(triple_intersects(
            c(0.0, 0.0),
            1.0,
            c(1.0, 0.0),
            1.0,
            c(0.5, 3.0),
            2.9
        ));
    }

    #[test]
    fn covering_radius_shrinks() {
        let d: Vec<f64> = (0..=4).map(|l| icosphere(l).1).collect();
        assert!(d.windows(2).all(|w| w[1] < 0.6 * w[0]), "{d:?}");
        assert_eq!(icosphere(3).0.len(), 642);
    }
}
