//! Areas of unions and convex hulls of discs (the 2D projections of an aggregate).

use crate::hull::polygon_measures;
use nalgebra::Vector2;
use std::f64::consts::{PI, TAU};

/// Tolerance (in units of the mean radius after normalisation) under which two discs
/// count as the same disc.
const SAME: f64 = 1e-12;

/// Exact area of the union of discs by Green's theorem over the exposed boundary arcs:
/// `A = (1/2) sum_arcs int (x dy - y dx)`, each arc of circle `(c, r)` from `t1` to `t2`
/// contributing `(1/2) [r^2 (t2 - t1) + r c_x (sin t2 - sin t1) - r c_y (cos t2 - cos t1)]`.
/// Holes are counted correctly because their boundaries are also exposed arcs, traversed
/// clockwise with respect to the hole. Coincident discs are counted once; tangent discs do
/// not cover each other. Exact up to rounding; O(N log N + K log K) for K overlapping pairs.
pub fn union_area_discs(centres: &[Vector2<f64>], radii: &[f64]) -> f64 {
    let n = centres.len().min(radii.len());
    if n == 0 {
        return 0.0;
    }
    let neighbours = disc_neighbours(&centres[..n], &radii[..n]);
    let mut total = 0.0;
    let mut cover: Vec<(f64, f64)> = Vec::new();
    'disc: for i in 0..n {
        let (ci, ri) = (centres[i], radii[i]);
        cover.clear();
        for &j in &neighbours[i] {
            let (cj, rj) = (centres[j], radii[j]);
            let dv = cj - ci;
            let d = dv.norm();
            let tol = SAME * (ri + rj);
            if d <= tol && (ri - rj).abs() <= tol {
                if j < i {
                    continue 'disc; // duplicate of an earlier disc
                }
                continue;
            }
            if d >= ri + rj {
                continue;
            }
            if d <= rj - ri {
                continue 'disc; // inside disc j
            }
            if d <= ri - rj {
                continue; // disc j inside disc i
            }
            let phi = dv.y.atan2(dv.x);
            let alpha = ((ri * ri + d * d - rj * rj) / (2.0 * ri * d))
                .clamp(-1.0, 1.0)
                .acos();
            let a = (phi - alpha).rem_euclid(TAU);
            let b = a + 2.0 * alpha;
            if b > TAU {
                cover.push((a, TAU));
                cover.push((0.0, b - TAU));
            } else {
                cover.push((a, b));
            }
        }
        let arc = |t1: f64, t2: f64| {
            0.5 * (ri * ri * (t2 - t1) + ri * ci.x * (t2.sin() - t1.sin())
                - ri * ci.y * (t2.cos() - t1.cos()))
        };
        if cover.is_empty() {
            total += PI * ri * ri;
            continue;
        }
        cover.sort_unstable_by(|a, b| a.0.total_cmp(&b.0));
        let mut t = 0.0;
        for &(a, b) in &cover {
            if a > t {
                total += arc(t, a);
            }
            t = t.max(b);
        }
        if t < TAU {
            total += arc(t, TAU);
        }
    }
    total
}

/// For every disc, the discs that overlap or touch it (sweep along x).
pub(crate) fn disc_neighbours(c: &[Vector2<f64>], r: &[f64]) -> Vec<Vec<usize>> {
    let n = c.len();
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_unstable_by(|&a, &b| (c[a].x - r[a]).total_cmp(&(c[b].x - r[b])));
    let mut out = vec![Vec::new(); n];
    for (k, &i) in order.iter().enumerate() {
        let right = c[i].x + r[i];
        for &j in &order[k + 1..] {
            if c[j].x - r[j] > right {
                break;
            }
            let s = r[i] + r[j];
            if (c[i] - c[j]).norm_squared() <= s * s * (1.0 + 1e-15) {
                out[i].push(j);
                out[j].push(i);
            }
        }
    }
    out
}

/// Area of the convex hull of discs with a bound on its error.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Estimate {
    /// Best value.
    pub value: f64,
    /// Bound on `|value - exact|` (0 when the formula is exact up to rounding).
    pub error: f64,
}

/// Area of the convex hull of discs. Equal radii: exact, `A + P r + pi r^2` with `A`, `P`
/// the area and perimeter of the hull of the centres (Steiner formula in 2D; a segment
/// has `P = 2L`). Unequal radii: the hull of `K = 1024` points on each circle that can touch
/// the hull is inscribed in the true hull and its parallel polygon at
/// `eps = r_max (1 - cos(pi / K))` contains it, so the area lies in
/// `[A_s, A_s + P_s eps + pi eps^2]`; the midpoint is returned with half that width.
pub fn hull_area_discs(centres: &[Vector2<f64>], radii: &[f64]) -> Estimate {
    let n = centres.len().min(radii.len());
    if n == 0 {
        return Estimate {
            value: 0.0,
            error: 0.0,
        };
    }
    let (c, r) = (&centres[..n], &radii[..n]);
    let scale = r.iter().sum::<f64>() / n as f64;
    let eps = 1e-10 * scale * (1.0 + c.iter().fold(0.0f64, |a, p| a.max(p.norm())) / scale);
    let (rlo, rhi) = r.iter().fold((f64::INFINITY, 0.0f64), |(lo, hi), &x| {
        (lo.min(x), hi.max(x))
    });
    let (a, p, h) = polygon_measures(c, eps);
    if rhi - rlo <= 1e-12 * rhi {
        return Estimate {
            value: a + p * rhi + PI * rhi * rhi,
            error: 0.0,
        };
    }
    // Discs that cannot reach beyond (hull of centres) + r_min are skipped,
    // but never those centred on a vertex of that hull: their circles are
    // what puts (hull of centres) + r_min inside the sampled hull (skipping
    // a smallest disc there missed its corner: two unequal discs came out
    // as the larger one alone, a 2D convexity of 1).
    let hv: Vec<Vector2<f64>> = h.iter().map(|&i| c[i]).collect();
    let mut on_hull = vec![false; n];
    h.iter().for_each(|&i| on_hull[i] = true);
    let inside_depth = |q: Vector2<f64>| -> f64 {
        if hv.len() < 3 {
            return 0.0;
        }
        let mut m = f64::INFINITY;
        for k in 0..hv.len() {
            let (a, b) = (hv[k], hv[(k + 1) % hv.len()]);
            let e = b - a;
            let out = Vector2::new(e.y, -e.x) / e.norm();
            m = m.min(-(q - a).dot(&out));
        }
        m.max(0.0)
    };
    const K: usize = 1024;
    let mut pts = Vec::new();
    for i in 0..n {
        if !on_hull[i] && inside_depth(c[i]) + rlo >= r[i] {
            continue;
        }
        for k in 0..K {
            let t = TAU * k as f64 / K as f64;
            pts.push(c[i] + r[i] * Vector2::new(t.cos(), t.sin()));
        }
    }
    if pts.is_empty() {
        return Estimate {
            value: a + p * rlo + PI * rlo * rlo,
            error: 0.0,
        };
    }
    let (as_, ps, _) = polygon_measures(&pts, eps);
    let e = rhi * (1.0 - (PI / K as f64).cos());
    let hi = as_ + ps * e + PI * e * e;
    // The hull always contains the hull of centres grown by r_min (exact lower bound).
    let lo = as_.max(a + p * rlo + PI * rlo * rlo);
    Estimate {
        value: 0.5 * (lo + hi),
        error: 0.5 * (hi - lo),
    }
}
