//! Time-step stability limits for the springs and dashpots of a scene.
//!
//! Each degree of freedom of a pair (normal, tangential, rolling, torsion) is
//! a damped oscillator x'' = -omega^2 x - lambda x'. An integrator is stable for
//! it when its one-step amplification matrix at (omega dt, lambda dt) has every
//! eigenvalue inside the unit circle ([`crate::Integrator::oscillator_stable`]).
//! A network of springs is stiffer than one pair: the scene scales omega^2 and
//! lambda by a bound on the largest eigenvalue of the network's graph Laplacian.

use crate::Particles;

/// Largest number of equal spheres touching one sphere (the kissing number):
/// bounds the frictional contacts per particle, which come and go.
pub const MAX_CONTACTS: f64 = 12.0;

/// Whether velocity Verlet as implemented here (dashpots see the predicted
/// velocity v + a dt / 2) is stable for the damped oscillator at
/// `w = omega dt`, `h = lambda dt`. The step is linear in (x / dt, v, a dt);
/// Jury's test on its characteristic cubic. Limits: w < 2 undamped, h < 1 for
/// a pure dashpot.
pub fn velocity_verlet_stable(w: f64, h: f64) -> bool {
    let w2 = w * w;
    let m = [
        [1.0, 1.0, 0.5],
        [-0.5 * w2, 1.0 - 0.5 * (w2 + h), 0.5 - 0.25 * w2 - 0.5 * h],
        [-w2, -w2 - h, -0.5 * w2 - h],
    ];
    let tr = m[0][0] + m[1][1] + m[2][2];
    let minors = (m[0][0] * m[1][1] - m[0][1] * m[1][0])
        + (m[0][0] * m[2][2] - m[0][2] * m[2][0])
        + (m[1][1] * m[2][2] - m[1][2] * m[2][1]);
    let det = m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
        - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
        + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]);
    // p(z) = z^3 + a2 z^2 + a1 z + a0
    let (a2, a1, a0) = (-tr, minors, -det);
    let p1 = 1.0 + a2 + a1 + a0;
    let pm1 = -1.0 + a2 - a1 + a0;
    // Non-strict with a rounding tolerance: undamped springs put the
    // eigenvalues on the unit circle, which is bounded (stable).
    let eps = 1e-12;
    p1 > -eps
        && pm1 < eps
        && a0.abs() <= 1.0 + eps
        && (a0 * a0 - 1.0).abs() >= (a0 * a2 - a1).abs() - eps
}

/// Whether semi-implicit Euler as implemented here (kick with the forces at
/// the current positions and velocities, then drift) is stable at
/// `w = omega dt`, `h = lambda dt`. The map (x / dt, v) -> (x / dt + v', v')
/// with v' = (1 - h) v - w^2 x / dt has trace 2 - w^2 - h and determinant
/// 1 - h; Jury's conditions reduce to 0 <= h and w^2 + 2 h <= 4.
pub fn semi_implicit_euler_stable(w: f64, h: f64) -> bool {
    let eps = 1e-12;
    h >= 0.0 && w * w + 2.0 * h <= 4.0 + eps
}

/// Largest dt for which `stable(omega dt, lambda dt)` holds, by bisection
/// below `bracket` (a dt at or beyond the limit), s. Infinite without a
/// spring or a dashpot.
pub fn bisect_critical_dt(
    stable: impl Fn(f64, f64) -> bool,
    omega: f64,
    lambda: f64,
    bracket: f64,
) -> f64 {
    if !(omega > 0.0 || lambda > 0.0) {
        return f64::INFINITY;
    }
    let (mut lo, mut hi) = (0.0, bracket * (1.0 + 1e-9));
    for _ in 0..100 {
        let mid = 0.5 * (lo + hi);
        if stable(omega * mid, lambda * mid) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    lo
}

/// Power iterations of [`laplacian_bound`] in [`network_factor`]. Each costs
/// one pass over the edges; the bound is taken at every one and the least is
/// kept, so more only tighten it (on the generated 150-particle aggregates
/// the bound has settled to 1e-3 well before; `tests/stability.rs`).
pub const NETWORK_ITERATIONS: usize = 200;

/// An upper bound on the largest eigenvalue of the graph Laplacian
/// L = D - A of `edges` over `n` nodes, after `iterations` power iterations
/// on the signless Laplacian Q = D + A (0 without edges).
///
/// lambda_max(L) <= rho(Q): |L| entrywise is Q, and the spectral radius of
/// a matrix is at most that of its entrywise absolute value; the two are
/// equal when every component of the graph is bipartite (a tree, a chain
/// of necks). For any nonnegative matrix and positive vector x, rho(Q) <=
/// max_i (Q x)_i / x_i (Collatz-Wielandt: that maximum is the norm of Q in
/// the max-norm weighted by x, and a spectral radius is at most any induced
/// norm). So every iterate x_k = Q^k 1 (positive on the nodes with edges,
/// since Q's diagonal is their degree; isolated nodes have eigenvalue 0 and
/// are left out) gives an upper bound, and the least over the iterations is
/// kept, inflated by 1e-12 for the rounding of the sums. The Anderson-Morley
/// bound max over edges of deg(i) + deg(j), which the first iterates
/// already approach, caps it. Deterministic: a fixed count of sequential
/// passes, O(edges) each.
pub fn laplacian_bound(n: usize, edges: &[[u32; 2]], iterations: usize) -> f64 {
    let mut deg = vec![0u32; n];
    for &[i, j] in edges {
        deg[i as usize] += 1;
        deg[j as usize] += 1;
    }
    let mut best = edges
        .iter()
        .map(|&[i, j]| f64::from(deg[i as usize] + deg[j as usize]))
        .fold(0.0, f64::max);
    if best == 0.0 {
        return 0.0;
    }
    let d: Vec<f64> = deg.iter().map(|&k| f64::from(k)).collect();
    let (mut x, mut y) = (vec![1.0; n], vec![0.0; n]);
    for _ in 0..iterations {
        // y = Q x.
        for (yi, (di, xi)) in y.iter_mut().zip(d.iter().zip(&x)) {
            *yi = di * xi;
        }
        for &[i, j] in edges {
            let (i, j) = (i as usize, j as usize);
            y[i] += x[j];
            y[j] += x[i];
        }
        let (mut ratio, mut top) = (0.0f64, 0.0f64);
        for k in 0..n {
            if deg[k] > 0 {
                ratio = ratio.max(y[k] / x[k]);
                top = top.max(y[k]);
            }
        }
        best = best.min(ratio * (1.0 + 1e-12));
        // Scaled to a largest entry of 1: no overflow, the ratios unchanged.
        let scale = 1.0 / top;
        for (xi, yi) in x.iter_mut().zip(&y) {
            *xi = yi * scale;
        }
    }
    best
}

/// [`laplacian_bound`] with [`NETWORK_ITERATIONS`], divided by its value 2
/// for a single pair: how much stiffer, and more damped, the stiffest
/// collective mode of a network of identical springs is than one pair. Zero
/// without edges.
pub fn network_factor(n: usize, edges: &[[u32; 2]]) -> f64 {
    laplacian_bound(n, edges, NETWORK_ITERATIONS) / 2.0
}

/// Largest effective inverse mass of a pair of particles, per degree of
/// freedom (normal, tangential, rolling, torsion), 1/kg: omega^2 = k s and
/// lambda = gamma s for one spring-dashpot between two of the lightest
/// particles (the lever arm r and the inertia I enter through r^2 / I).
pub fn pair_inverse_mass(p: &Particles) -> [f64; 4] {
    let (mut s_n, mut s_t, mut s_r) = (0.0f64, 0.0f64, 0.0f64);
    for i in 0..p.len() {
        let lever = p.radius[i] * p.radius[i] * p.inv_inertia[i];
        s_n = s_n.max(2.0 * p.inv_mass[i]);
        s_t = s_t.max(2.0 * (p.inv_mass[i] + lever));
        s_r = s_r.max(2.0 * lever);
    }
    [s_n, s_t, s_r, s_r]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Integrator, SemiImplicitEuler, VelocityVerlet};

    #[test]
    fn oscillator_limits_match_theory() {
        let vv = VelocityVerlet;
        // Undamped: omega dt < 2. Pure dashpot with the predicted velocity: lambda dt < 1.
        assert!((vv.oscillator_critical_dt(1.0, 0.0) - 2.0).abs() < 1e-6);
        assert!((vv.oscillator_critical_dt(0.0, 1.0) - 1.0).abs() < 1e-6);
        // Damping only lowers the limit, and the limit is a threshold in dt.
        let d = vv.oscillator_critical_dt(1.0, 3.0);
        assert!(d < 1.0 / 3.0 + 1e-9);
        assert!(
            velocity_verlet_stable(0.99 * d, 3.0 * 0.99 * d)
                && !velocity_verlet_stable(1.01 * d, 3.0 * 1.01 * d)
        );
        assert_eq!(vv.oscillator_critical_dt(0.0, 0.0), f64::INFINITY);
    }

    #[test]
    fn semi_implicit_euler_limit_is_the_closed_form() {
        // (omega dt)^2 + 2 lambda dt = 4  =>  dt = (sqrt(lambda^2 + 4 omega^2) - lambda) / omega^2.
        let se = SemiImplicitEuler;
        for &(w, l) in &[
            (1.0f64, 0.0f64),
            (1.0, 0.5),
            (2.0, 3.0),
            (1e12, 1e13),
            (1e9, 1e5),
        ] {
            let exact = ((l * l + 4.0 * w * w).sqrt() - l) / (w * w);
            let got = se.oscillator_critical_dt(w, l);
            assert!(
                (got - exact).abs() <= 1e-9 * exact,
                "{w} {l}: {got:e} vs {exact:e}"
            );
        }
        assert!((se.oscillator_critical_dt(0.0, 1.0) - 2.0).abs() < 1e-6);
    }

    #[test]
    fn the_stability_tests_agree_with_iterating_the_maps() {
        // Iterate each integrator's amplification map on a damped oscillator
        // just inside and just outside the computed limit: bounded inside,
        // growing by orders of magnitude outside.
        let run_vv = |w: f64, h: f64| {
            // (x/dt, v, a dt) with a = -w^2 x - h v predicted.
            let (mut x, mut v) = (1.0f64, 0.0f64);
            let mut a = -w * w * x;
            let mut peak: f64 = 0.0;
            for _ in 0..4000 {
                let vh = v + 0.5 * a;
                x += vh;
                let vp = vh + 0.5 * a;
                a = -w * w * x - h * vp;
                v = vh + 0.5 * a;
                peak = peak.max(x.abs());
            }
            peak
        };
        let run_se = |w: f64, h: f64| {
            let (mut x, mut v) = (1.0f64, 0.0f64);
            let mut peak: f64 = 0.0;
            for _ in 0..4000 {
                v += -w * w * x - h * v;
                x += v;
                peak = peak.max(x.abs());
            }
            peak
        };
        let (vv, se) = (VelocityVerlet, SemiImplicitEuler);
        for &(omega, lambda) in &[(1.0, 0.0), (1.0, 0.4), (1.0, 3.0), (0.2, 1.0)] {
            let d = vv.oscillator_critical_dt(omega, lambda);
            assert!(run_vv(0.98 * omega * d, 0.98 * lambda * d) < 10.0);
            assert!(run_vv(1.02 * omega * d, 1.02 * lambda * d) > 1e6);
            let d = se.oscillator_critical_dt(omega, lambda);
            assert!(run_se(0.98 * omega * d, 0.98 * lambda * d) < 100.0);
            assert!(run_se(1.02 * omega * d, 1.02 * lambda * d) > 1e6);
        }
    }

    #[test]
    fn network_factor_of_small_graphs() {
        assert_eq!(network_factor(2, &[]), 0.0);
        assert_eq!(network_factor(2, &[[0, 1]]), 1.0);
        // A star of four leaves: L's eigenvalues are 0, 1, 1, 1 and 5, and
        // a star is bipartite, so the bound is exact (the Anderson-Morley
        // bound 4 + 1 is too). Both to round-off (1e-12 of inflation).
        let star = network_factor(5, &[[0, 1], [0, 2], [0, 3], [0, 4]]);
        assert!((star - 2.5).abs() <= 1e-11, "{star}");
        // A triangle: L's eigenvalues 0, 3, 3; Q's largest is 4 (not
        // bipartite), as is Anderson-Morley's 2 + 2.
        let tri = network_factor(3, &[[0, 1], [1, 2], [0, 2]]);
        assert!((tri - 2.0).abs() <= 1e-11, "{tri}");
        // A chain of 5: L's largest eigenvalue is 2 + 2 cos(pi / 5) = 3.618,
        // below Anderson-Morley's 4; isolated nodes change nothing.
        let chain = [[0, 1], [1, 2], [2, 3], [3, 4]];
        let want = 1.0 + (std::f64::consts::PI / 5.0).cos();
        assert!((network_factor(8, &chain) - want).abs() <= 1e-9 * want);
    }
}
