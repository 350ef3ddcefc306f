//! Property tests: invariance under rigid motions and scaling, bounds of the convexities.

use analysis::*;
use nalgebra::{Rotation3, Vector3};
use proptest::prelude::*;

/// A connected chain-like aggregate: each sphere touches or overlaps a random earlier one.
fn aggregate() -> impl Strategy<Value = (Vec<Vector3<f64>>, Vec<f64>)> {
    (2usize..25, any::<u64>()).prop_map(|(n, seed)| {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let mut p = vec![Vector3::zeros()];
        while p.len() < n {
            let j = rng.random_range(0..p.len());
            let u = Vector3::new(
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
            );
            if u.norm() < 0.1 {
                continue;
            }
            let d = rng.random_range(1.5..2.0);
            p.push(p[j] + u.normalize() * d);
        }
        (p, vec![1.0; n])
    })
}

/// Cases per property: `n` by default, or `PROPTEST_CASES` from the
/// environment for a longer search (`PROPTEST_CASES=100000 cargo test`).
fn cases(n: u32) -> u32 {
    std::env::var("PROPTEST_CASES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(n)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(cases(48)))]

    #[test]
    fn invariant_under_rotation_translation_and_scale(
        (p, r) in aggregate(),
        angles in (-3.0f64..3.0, -3.0f64..3.0, -3.0f64..3.0),
        shift in (-1e3f64..1e3, -1e3f64..1e3, -1e3f64..1e3),
        scale in 1e-9f64..1e3,
    ) {
        let rot = Rotation3::from_euler_angles(angles.0, angles.1, angles.2);
        let t = Vector3::new(shift.0, shift.1, shift.2);
        let q: Vec<_> = p.iter().map(|x| (rot * x + t) * scale).collect();
        let rq: Vec<_> = r.iter().map(|x| x * scale).collect();
        let a = convexity_3d(&p, &r).unwrap();
        let b = convexity_3d(&q, &rq).unwrap();
        prop_assert!((a.value - b.value).abs() < 1e-9, "{} vs {}", a.value, b.value);
        prop_assert!(a.value > 0.0 && a.value <= 1.0);
        // Coordination number: the gap test is at 1 % so rounding cannot flip pairs here
        // unless a pair sits at the threshold; the generator never makes such pairs.
        let c1 = coordination_number(&p, &r, 0.01);
        let c2 = coordination_number(&q, &rq, 0.01);
        prop_assert!((c1 - c2).abs() < 1e-12);
        prop_assert!(c1 >= 2.0 * (p.len() as f64 - 1.0) / p.len() as f64 - 1e-12);
        let rg1 = radius_of_gyration(&p, &r);
        let rg2 = radius_of_gyration(&q, &rq) / scale;
        prop_assert!((rg1 - rg2).abs() < 1e-9 * rg1.max(1.0));
        // 2D convexity is invariant under translation and scale (not rotation).
        let s: Vec<_> = p.iter().map(|x| (x + t) * scale).collect();
        let m1 = convexity_2d(&p, &r).unwrap();
        let m2 = convexity_2d(&s, &rq).unwrap();
        prop_assert!((m1.mean - m2.mean).abs() < 1e-9);
        for v in [m1.xy.value, m1.xz.value, m1.yz.value] {
            prop_assert!(v > 0.0 && v <= 1.0);
        }
    }

    #[test]
    fn union_volume_bounds((p, r) in aggregate()) {
        let u = union_volume(&p, &r);
        let single = 4.0 / 3.0 * std::f64::consts::PI;
        prop_assert!(u.value <= p.len() as f64 * single * (1.0 + 1e-12));
        prop_assert!(u.value >= single * (1.0 - 1e-12));
        let h = hull_volume_spheres(&p, &r);
        prop_assert!(u.value <= h.value * (1.0 + 1e-9));
    }

    #[test]
    fn coordination_matches_all_pairs((p, r) in aggregate(), gap in 0.0f64..0.3) {
        let n = p.len();
        let mut pairs = 0;
        for i in 0..n {
            for j in i + 1..n {
                if (p[i] - p[j]).norm() - r[i] - r[j] < gap * (r[i] + r[j]) {
                    pairs += 1;
                }
            }
        }
        prop_assert_eq!(neighbour_pairs(&p, &r, gap).len(), pairs);
    }
}
