//! The scene's critical time step (`Scene::critical_dt`) against real runs:
//! for one bonded pair, where the estimate has no network slack, each
//! integrator stays bounded just below it and blows up just above it, with
//! the paper's dashpots and without them. On a generated aggregate the
//! estimate is a safe bound that is not far from the true limit. The bond
//! network's factor bounds the largest Laplacian eigenvalue from above on
//! random graphs, exactly on trees.

#[path = "../benches/common/mod.rs"]
#[allow(dead_code)] // the bench scenes; this file uses the aggregate only
mod common;

use contact_models::{BondParams, ElasticBond};
use dem_core::stability::laplacian_bound;
use dem_core::{
    BondList, CoreError, Inertia, Integrator, PairModel, Particles, Scene, SemiImplicitEuler, Vec3,
    VelocityVerlet,
};
use proptest::prelude::*;

/// Two of the paper's particles joined by one neck, moving and spinning.
fn bonded_pair(bond: BondParams) -> (Particles, Scene) {
    let mut p = Particles::new(
        vec![Vec3::zeros(), Vec3::new(28e-9, 0.0, 0.0)],
        vec![14e-9; 2],
        1700.0,
        Inertia::Solid,
    )
    .unwrap();
    p.vel[1] = Vec3::new(0.3, 0.2, -0.1);
    p.omega[0] = Vec3::new(1e8, -2e8, 3e7);
    let bonds = BondList::from_pairs(&[[0, 1]], &p.pos).unwrap();
    let models: Vec<Box<dyn PairModel>> = vec![Box::new(ElasticBond::new(bond).unwrap())];
    let scene = Scene::new(models, bonds, 42e-9, 20, &p).unwrap();
    (p, scene)
}

/// Whether 4,000 steps of `dt` keep particle 1's speed below 10 m/s. A
/// stable run cannot exceed 2.0 m/s, the speed the whole initial kinetic
/// energy would give it (m (0.068 + 2.0) m^2/s^2 of translation and spin, m
/// the particle mass). A blow-up grows by orders of magnitude.
fn stays_bounded(integrator: &mut dyn Integrator, bond: BondParams, dt: f64) -> bool {
    let (mut p, mut scene) = bonded_pair(bond);
    for _ in 0..4000 {
        if integrator.step(&mut p, &mut scene, dt).is_err() {
            return false;
        }
        let v = p.vel[1].norm();
        if v.is_nan() || v >= 10.0 {
            return false;
        }
    }
    true
}

#[test]
fn each_integrator_is_stable_below_its_critical_dt_and_not_above() {
    for bond in [BondParams::default(), BondParams::default().undamped()] {
        let integrators: [Box<dyn Integrator>; 2] =
            [Box::new(VelocityVerlet), Box::new(SemiImplicitEuler)];
        for mut int in integrators {
            let (p, scene) = bonded_pair(bond);
            let dc = scene.critical_dt(&p, int.as_ref());
            assert!(dc.is_finite() && dc > 0.0, "{}: {dc:e}", int.name());
            for (factor, stable) in [(0.9, true), (1.2, false)] {
                assert_eq!(
                    stays_bounded(int.as_mut(), bond, factor * dc),
                    stable,
                    "{} at {factor} x {dc:e} s (damped: {})",
                    int.name(),
                    bond.gamma_n > 0.0
                );
            }
        }
    }
}

#[test]
fn with_overdamped_necks_verlet_allows_about_half_the_euler_step_and_the_check_names_it() {
    // The paper's bond dashpots dominate: velocity Verlet with predicted
    // velocities is limited near lambda dt = 1, semi-implicit Euler near
    // lambda dt = 2, so Euler allows the larger step here (but only first order).
    let (p, scene) = bonded_pair(BondParams::default());
    let (vv, se) = (
        scene.critical_dt(&p, &VelocityVerlet),
        scene.critical_dt(&p, &SemiImplicitEuler),
    );
    assert!(se > 1.5 * vv && se < 2.0 * vv, "{vv:e} {se:e}");
    assert_eq!(scene.check_time_step(&p, &VelocityVerlet, 0.5 * vv), Ok(vv));
    match scene.check_time_step(&p, &VelocityVerlet, 2.0 * vv) {
        Err(CoreError::TimeStepTooLarge {
            dt,
            critical,
            integrator,
        }) => {
            assert_eq!(
                (dt, critical, integrator),
                (2.0 * vv, vv, "velocity-verlet")
            );
        }
        other => panic!("{other:?}"),
    }
    assert!(matches!(
        scene.check_time_step(&p, &VelocityVerlet, -1e-15),
        Err(CoreError::BadParameter { name: "dt", .. })
    ));
}

/// Whether `steps` steps of `dt` on the warmed-up aggregate (restructuring
/// model set, `necking` of the touching pairs bonded) stay finite and gain
/// less than kT per particle of spurious energy (kinetic + stored +
/// dissipated; the paper's dt gains about 0.02 kT in all over 50 ps).
fn aggregate_stays_bounded(
    integrator: &mut dyn Integrator,
    necking: f64,
    fraction: f64,
    time: f64,
) -> (bool, f64) {
    let (pos, rad) = common::aggregate();
    let (mut p, mut sc) = common::build(pos, rad, common::Set::Restructuring, necking);
    let dt = fraction * sc.critical_dt(&p, integrator);
    let kt_n = 1.380649e-23 * 300.0 * p.len() as f64;
    let e0 = sc.energy(&mut p).total();
    for k in 0..(time / dt).ceil() as usize {
        if integrator.step(&mut p, &mut sc, dt).is_err() {
            return (false, dt);
        }
        if k % 10 == 9 {
            let e = sc.energy(&mut p).total();
            if !e.is_finite() || (e - e0).abs() >= kt_n {
                return (false, dt);
            }
        }
    }
    (true, dt)
}

/// The estimate bounds the stiffest mode by a bound on the bond graph's
/// largest Laplacian eigenvalue and by 12 contacts per particle, so on a
/// real aggregate the true limit lies above it. Measured with this
/// function: both integrators, at 70 and 100 % necks, are stable at 1.5
/// times their estimate and unstable at 2 times (velocity Verlet at 100 %:
/// estimate 2.16e-14 s, stable at 1.7 times, 3.67e-14 s, not at 1.8). So
/// 0.9 must hold and 3 must fail: an estimate that is unsafe fails the
/// first, one more than three times too strict fails the second.
#[test]
fn on_an_aggregate_the_estimate_is_safe_and_within_three_times_the_true_limit() {
    for necking in [1.0, 0.7] {
        let integrators: [Box<dyn Integrator>; 2] =
            [Box::new(VelocityVerlet), Box::new(SemiImplicitEuler)];
        for mut int in integrators {
            for (fraction, stable) in [(0.9, true), (3.0, false)] {
                let (bounded, dt) =
                    aggregate_stays_bounded(int.as_mut(), necking, fraction, 50e-12);
                assert_eq!(
                    bounded,
                    stable,
                    "{}, {necking} necked, dt = {dt:e} s ({fraction} x estimate)",
                    int.name()
                );
            }
        }
    }
}

/// The largest eigenvalue of the Laplacian of `edges` over `n` nodes, by
/// nalgebra's symmetric eigensolver.
fn exact_laplacian_max(n: usize, edges: &[[u32; 2]]) -> f64 {
    let mut l = nalgebra::DMatrix::<f64>::zeros(n, n);
    for &[i, j] in edges {
        let (i, j) = (i as usize, j as usize);
        l[(i, i)] += 1.0;
        l[(j, j)] += 1.0;
        l[(i, j)] -= 1.0;
        l[(j, i)] -= 1.0;
    }
    l.symmetric_eigen()
        .eigenvalues
        .iter()
        .copied()
        .fold(0.0, f64::max)
}

proptest! {
    /// On any graph, at any iteration count, the bound is at or above the
    /// exact eigenvalue (the solver's error, 1e-12 of values up to 24, is
    /// far below the bound's 1e-12 inflation plus its own tolerance here).
    #[test]
    fn the_network_bound_is_never_below_the_largest_laplacian_eigenvalue(
        n in 2usize..14,
        pairs in proptest::collection::vec((0u32..14, 0u32..14), 0..40),
        iterations in 0usize..300,
    ) {
        let mut edges: Vec<[u32; 2]> = pairs
            .into_iter()
            .filter(|&(i, j)| i != j && (i as usize) < n && (j as usize) < n)
            .map(|(i, j)| [i.min(j), i.max(j)])
            .collect();
        edges.sort_unstable();
        edges.dedup();
        let exact = exact_laplacian_max(n, &edges);
        let bound = laplacian_bound(n, &edges, iterations);
        prop_assert!(bound >= exact - 1e-10 * exact.max(1.0), "{bound} < {exact} for {edges:?}");
    }

    /// On a tree (bipartite) the spectral radius of Q = D + A equals the
    /// Laplacian's largest eigenvalue, and the power iteration reaches it:
    /// 20,000 iterations contract the error by (lambda_2 / lambda_1)^20000,
    /// below 1e-6 for trees of up to 16 nodes.
    #[test]
    fn on_trees_the_network_bound_is_the_largest_laplacian_eigenvalue(
        parents in proptest::collection::vec(0.0f64..1.0, 1..16),
    ) {
        // Node k + 1 hangs from a node below it.
        let edges: Vec<[u32; 2]> = parents
            .iter()
            .enumerate()
            .map(|(k, &u)| [(u * (k + 1) as f64) as u32, k as u32 + 1])
            .collect();
        let n = parents.len() + 1;
        let exact = exact_laplacian_max(n, &edges);
        let bound = laplacian_bound(n, &edges, 20_000);
        prop_assert!((bound - exact).abs() <= 1e-6 * exact, "{bound} vs {exact} for {edges:?}");
    }
}
