//! Properties of generated aggregates: Eq. 24 holds, contacts, no overlaps, connectivity,
//! determinism, exact small cases, validation and proven infeasibility.

mod common;

use common::{bits, brute_force_no_overlap, check};
use fractal_gen::{
    generate, generate_with_report, law_radius_of_gyration, rg_bounds, GenError, Params,
};
use proptest::prelude::*;

/// Cases per property: `n` by default, or `PROPTEST_CASES` from the
/// environment for a longer search (`PROPTEST_CASES=100000 cargo test`).
fn cases(n: u32) -> u32 {
    std::env::var("PROPTEST_CASES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(n)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(cases(256)))]

    /// Law, contacts, overlaps and connectivity over seeds and parameters; same seed twice
    /// gives bit-identical coordinates.
    #[test]
    fn law_contacts_connectivity_determinism(
        seed in any::<u64>(),
        n in 2usize..=500,
        df in 1.5f64..=2.5,
        kf in 1.0f64..=2.0,
    ) {
        let p = Params::new(n, df, kf).with_seed(seed);
        match generate(&p) {
            Ok(a) => {
                check(&a, &p);
                let again = generate(&p).unwrap();
                prop_assert_eq!(bits(&a), bits(&again));
            }
            // Only genuinely infeasible small clusters may fail (checked in the sweep tests).
            Err(e) => prop_assert!(n < 10 && matches!(e, GenError::Infeasible { .. }), "{e} for {p:?}"),
        }
    }

    /// The same with lognormal radii (sigma_g up to 1.35). The law uses the geometric
    /// mean radius, so broad distributions make compact laws unreachable (documented);
    /// this range is where the generator is expected to always succeed.
    #[test]
    fn lognormal_law_contacts_connectivity(
        seed in any::<u64>(),
        n in 16usize..=200,
        df in 1.6f64..=2.1,
        kf in 1.2f64..=1.8,
        sigma_g in 1.0f64..=1.35,
    ) {
        let p = Params::new(n, df, kf).with_seed(seed).with_lognormal(sigma_g);
        let a = generate(&p).map_err(|e| TestCaseError::fail(format!("{e} for {p:?}")))?;
        check(&a, &p);
        prop_assert_eq!(bits(&a), bits(&generate(&p).unwrap()));
    }
}

#[test]
fn single_particle_is_one_sphere_at_origin() {
    let p = Params::new(1, 1.8, 1.4).with_seed(5);
    let a = generate(&p).unwrap();
    assert_eq!(a.positions.len(), 1);
    assert_eq!(a.positions[0], nalgebra::Vector3::zeros());
    assert_eq!(a.radii, vec![14e-9]);
    assert_eq!(a.radius_of_gyration(), 0.0);
}

#[test]
fn two_particles_touch_exactly_about_the_origin() {
    for seed in 0..20 {
        let p = Params::new(2, 1.8, 1.4).with_seed(seed);
        let a = generate(&p).unwrap();
        let r = 14e-9;
        let d = (a.positions[0] - a.positions[1]).norm();
        assert!((d / (2.0 * r) - 1.0).abs() < 1e-14, "distance {d}");
        assert!((a.positions[0] + a.positions[1]).norm() < 1e-14 * r);
        assert!((a.radius_of_gyration() / r - 1.0).abs() < 1e-14);
        check(&a, &p);
    }
    // Polydisperse dimer: centres r1 + r2 apart, mass-weighted centre at the origin.
    let p = Params::new(2, 1.8, 1.4).with_seed(3).with_lognormal(1.5);
    let a = generate(&p).unwrap();
    let d = (a.positions[0] - a.positions[1]).norm();
    assert!((d / (a.radii[0] + a.radii[1]) - 1.0).abs() < 1e-14);
    assert!(a.centre_of_mass().norm() < 1e-14 * 14e-9);
}

#[test]
fn fresh_soot_150_matches_law_tightly() {
    let p = Params::new(150, 1.8, 1.4).with_seed(1);
    let (a, report) = generate_with_report(&p).unwrap();
    check(&a, &p);
    brute_force_no_overlap(&a);
    let law = law_radius_of_gyration(150, 1.8, 1.4, 14e-9);
    assert!((a.radius_of_gyration() / law - 1.0).abs() < 1e-12);
    assert!((a.prefactor(1.8) / 1.4 - 1.0).abs() < 1e-11);
    assert_eq!(report.merges, 149);
}

#[test]
fn thread_count_does_not_change_output() {
    use rayon::prelude::*;
    let ps: Vec<Params> = (0..8)
        .map(|i| Params::new(120, 1.8, 1.4).with_seed(fractal_gen::derive_seed(9, i)))
        .collect();
    let serial: Vec<Vec<u64>> = ps.iter().map(|p| bits(&generate(p).unwrap())).collect();
    for threads in [1, 2, 4] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        let par: Vec<Vec<u64>> =
            pool.install(|| ps.par_iter().map(|p| bits(&generate(p).unwrap())).collect());
        assert_eq!(serial, par, "{threads} threads");
    }
}

#[test]
fn seeds_give_different_aggregates() {
    let a = generate(&Params::new(100, 1.8, 1.4).with_seed(1)).unwrap();
    let b = generate(&Params::new(100, 1.8, 1.4).with_seed(2)).unwrap();
    assert_ne!(bits(&a), bits(&b));
}

#[test]
fn invalid_parameters_name_the_parameter() {
    let cases: Vec<(Params, &str)> = vec![
        (Params::new(0, 1.8, 1.4), "n"),
        (Params::new(10, 1.0, 1.4), "df"),
        (Params::new(10, 3.0, 1.4), "df"),
        (Params::new(10, f64::NAN, 1.4), "df"),
        (Params::new(10, 1.8, 0.0), "kf"),
        (Params::new(10, 1.8, -1.0), "kf"),
        (Params::new(10, 1.8, f64::INFINITY), "kf"),
        (Params::new(10, 1.8, 1.4).with_radius(0.0), "radius"),
        (Params::new(10, 1.8, 1.4).with_radius(f64::NAN), "radius"),
        (Params::new(10, 1.8, 1.4).with_radius(1e100), "radius"),
        (Params::new(10, 1.8, 1.4).with_radius(1e-150), "radius"),
        (Params::new(10, 1.8, 1.4).with_lognormal(0.9), "sigma_g"),
        (
            Params::new(10, 1.8, 1.4).with_lognormal(f64::NAN),
            "sigma_g",
        ),
    ];
    for (p, name) in cases {
        match generate(&p) {
            Err(GenError::InvalidParam { param, reason }) => {
                assert_eq!(param, name, "{reason}");
                assert!(!reason.contains('\n'));
            }
            other => panic!("{p:?}: expected InvalidParam({name}), got {other:?}"),
        }
    }
}

/// Every radius in the accepted range gives finite coordinates, at its ends too.
#[test]
fn radii_at_the_ends_of_the_range_give_finite_aggregates() {
    let (lo, hi) = fractal_gen::RADIUS_RANGE;
    for r in [lo, 1.4e-8, hi] {
        for p in [
            Params::new(60, 1.8, 1.4).with_radius(r),
            Params::new(60, 1.8, 1.4).with_radius(r).with_lognormal(2.0),
        ] {
            let a = generate(&p).unwrap();
            assert!(
                a.positions.iter().all(|x| x.iter().all(|c| c.is_finite()))
                    && a.radii.iter().all(|x| x.is_finite() && *x > 0.0),
                "radius {r:e}"
            );
            check(&a, &p);
        }
    }
}

/// The bounds used to reject parameters are genuine: a straight chain and a tetrahedron
/// attain them, and generated clusters lie between them.
#[test]
fn rg_bounds_are_attained_and_respected() {
    let (min4, max4) = rg_bounds(4);
    assert!((min4 - (1.5f64).sqrt()).abs() < 1e-12); // regular tetrahedron, edge 2r
    assert!((max4 - 5f64.sqrt()).abs() < 1e-12); // chain at -3, -1, 1, 3
    let (min2, max2) = rg_bounds(2);
    assert!((min2 - 1.0).abs() < 1e-12 && (max2 - 1.0).abs() < 1e-12);
    for n in [3, 10, 100, 1000] {
        let (lo, hi) = rg_bounds(n);
        assert!(lo < hi);
        // The law of fresh soot lies inside.
        let law = law_radius_of_gyration(n, 1.8, 1.4, 1.0);
        assert!(lo < law && law < hi, "n = {n}");
    }
}

/// Small clusters that no arrangement of touching spheres can make are rejected up
/// front with the reason; the reported kf range is right.
#[test]
fn infeasible_small_clusters_are_reported() {
    // Df = 1.5, kf = 1: the law asks N = 3..5 for more extension than a straight chain.
    for n in 3..=5 {
        let p = Params::new(n, 1.5, 1.0);
        let law = law_radius_of_gyration(n, 1.5, 1.0, 1.0);
        let (_, chain) = rg_bounds(n);
        assert!(law > chain);
        match generate(&p) {
            Err(GenError::Infeasible {
                param: "kf",
                reason,
            }) => {
                assert!(reason.contains("straight-chain"), "{reason}")
            }
            other => panic!("n = {n}: {other:?}"),
        }
    }
    // N = 6 at the same law is feasible (chain Rg 3.42 r > law 3.30 r) and is built.
    let p = Params::new(6, 1.5, 1.0).with_seed(4);
    check(&generate(&p).unwrap(), &p);
    // Too compact: three spheres with Rg below the touching triangle's 2/sqrt(3) r.
    let p = Params::new(3, 2.9, 3.0);
    match generate(&p) {
        Err(GenError::Infeasible {
            param: "kf",
            reason,
        }) => assert!(reason.contains("below the minimum"), "{reason}"),
        other => panic!("{other:?}"),
    }
}

#[test]
fn errors_are_one_line() {
    for p in [
        Params::new(4, 1.5, 1.0),
        Params::new(3, 2.9, 3.0),
        Params::new(0, 1.8, 1.4),
    ] {
        let e = generate(&p).unwrap_err().to_string();
        assert!(!e.contains('\n') && !e.is_empty(), "{e}");
    }
    // Extreme values are written in scientific notation, not as 300 digits.
    for (kf, needle) in [(1e-300, "kf = 1.0000e-300"), (1e300, "kf = 1.0000e300")] {
        let e = generate(&Params::new(150, 1.8, kf))
            .unwrap_err()
            .to_string();
        assert!(e.contains(needle) && e.len() < 300, "{e}");
    }
}

/// Reading back the CSV that the CLI writes (`analysis::io::write_csv`,
/// read by the CLI's own reader) reproduces the cluster bit for bit.
#[test]
fn csv_round_trip() {
    let p = Params::new(80, 1.8, 1.4).with_seed(11).with_lognormal(1.3);
    let a = generate(&p).unwrap();
    let text = analysis::io::write_csv(&a.positions, &a.radii);
    let read =
        analysis::io::parse_aggregate(&text, "agg.csv", &analysis::io::ReadOptions::default())
            .unwrap();
    let back = fractal_gen::Aggregate {
        positions: read.positions,
        radii: read.radii,
    };
    assert_eq!(back, a);
    check(&back, &p);
}
