//! Union volumes and projected areas against seeded brute-force Monte Carlo within its
//! own statistical error (4 sigma); hull volumes against finely sampled sphere surfaces.

use analysis::hull::convex_hull_measures;
use analysis::*;
use nalgebra::{Vector2, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// A random aggregate: each sphere attached to a random earlier one at centre distance
/// `dmin..2` radii (overlapping for `dmin < 2`), radii in `rlo..rhi`.
fn aggregate(seed: u64, n: usize, dmin: f64, rlo: f64, rhi: f64) -> (Vec<Vector3<f64>>, Vec<f64>) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut p = vec![Vector3::zeros()];
    let mut r = vec![rng.random_range(rlo..=rhi)];
    while p.len() < n {
        let j = rng.random_range(0..p.len());
        let u = loop {
            let v = Vector3::new(
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
            );
            if v.norm() > 0.1 && v.norm() <= 1.0 {
                break v.normalize();
            }
        };
        let ri = rng.random_range(rlo..=rhi);
        let d = rng.random_range(dmin..=1.0) * (r[j] + ri);
        p.push(p[j] + u * d);
        r.push(ri);
    }
    (p, r)
}

fn mc_volume(p: &[Vector3<f64>], r: &[f64], samples: usize, seed: u64) -> (f64, f64) {
    let mut lo = Vector3::repeat(f64::INFINITY);
    let mut hi = Vector3::repeat(f64::NEG_INFINITY);
    for (q, &ri) in p.iter().zip(r) {
        lo = lo.inf(&(q - Vector3::repeat(ri)));
        hi = hi.sup(&(q + Vector3::repeat(ri)));
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut hits = 0usize;
    for _ in 0..samples {
        let x = Vector3::new(
            rng.random_range(lo.x..hi.x),
            rng.random_range(lo.y..hi.y),
            rng.random_range(lo.z..hi.z),
        );
        if p.iter()
            .zip(r)
            .any(|(q, &ri)| (x - q).norm_squared() < ri * ri)
        {
            hits += 1;
        }
    }
    let vbox = (hi - lo).product();
    let f = hits as f64 / samples as f64;
    (vbox * f, vbox * (f * (1.0 - f) / samples as f64).sqrt())
}

fn mc_area(c: &[Vector2<f64>], r: &[f64], samples: usize, seed: u64) -> (f64, f64) {
    let mut lo = Vector2::repeat(f64::INFINITY);
    let mut hi = Vector2::repeat(f64::NEG_INFINITY);
    for (q, &ri) in c.iter().zip(r) {
        lo = lo.inf(&(q - Vector2::repeat(ri)));
        hi = hi.sup(&(q + Vector2::repeat(ri)));
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut hits = 0usize;
    for _ in 0..samples {
        let x = Vector2::new(rng.random_range(lo.x..hi.x), rng.random_range(lo.y..hi.y));
        if c.iter()
            .zip(r)
            .any(|(q, &ri)| (x - q).norm_squared() < ri * ri)
        {
            hits += 1;
        }
    }
    let abox = (hi - lo).product();
    let f = hits as f64 / samples as f64;
    (abox * f, abox * (f * (1.0 - f) / samples as f64).sqrt())
}

#[test]
fn union_volume_matches_monte_carlo_pairs_only() {
    // Small overlaps (d >= 1.8 (r_i + r_j) / 2): typically pairs only.
    for seed in 0..3 {
        let (p, r) = aggregate(seed, 30, 0.9, 1.0, 1.0);
        let u = union_volume(&p, &r);
        let (mc, sigma) = mc_volume(&p, &r, 400_000, 100 + seed);
        assert!(
            (u.value - mc).abs() < 4.0 * sigma,
            "seed {seed}: {u:?} vs {mc} ± {sigma}"
        );
    }
}

#[test]
fn union_volume_matches_monte_carlo_with_triple_overlaps() {
    // Deep overlaps and unequal radii: many triple overlaps, the sliced fallback runs.
    for seed in 0..3 {
        let (p, r) = aggregate(10 + seed, 25, 0.45, 0.6, 1.3);
        let u = union_volume(&p, &r);
        assert!(
            u.triple_overlaps > 0,
            "seed {seed}: expected triple overlaps"
        );
        assert!(u.error < 1e-8 * u.value, "{u:?}");
        let (mc, sigma) = mc_volume(&p, &r, 400_000, 200 + seed);
        assert!(
            (u.value - mc).abs() < 4.0 * sigma,
            "seed {seed}: {u:?} vs {mc} ± {sigma}"
        );
    }
}

#[test]
fn projected_area_matches_monte_carlo() {
    for seed in 0..3 {
        let (p, r) = aggregate(20 + seed, 40, 0.7, 0.7, 1.2);
        let c: Vec<Vector2<f64>> = p.iter().map(|q| q.xy()).collect();
        let a = union_area_discs(&c, &r);
        let (mc, sigma) = mc_area(&c, &r, 400_000, 300 + seed);
        assert!(
            (a - mc).abs() < 4.0 * sigma,
            "seed {seed}: {a} vs {mc} ± {sigma}"
        );
    }
}

/// `k` nearly uniform directions (Fibonacci sphere).
fn fibonacci(k: usize) -> Vec<Vector3<f64>> {
    let ga = std::f64::consts::PI * (3.0 - 5f64.sqrt());
    (0..k)
        .map(|i| {
            let z = 1.0 - 2.0 * (i as f64 + 0.5) / k as f64;
            let s = (1.0 - z * z).sqrt();
            Vector3::new(s * (ga * i as f64).cos(), s * (ga * i as f64).sin(), z)
        })
        .collect()
}

#[test]
fn steiner_hull_volume_matches_fine_sampled_hull() {
    let dirs = fibonacci(4000);
    for seed in 0..3 {
        let (p, r) = aggregate(30 + seed, 40, 1.0, 1.0, 1.0);
        let exact = hull_volume_spheres(&p, &r);
        assert_eq!(exact.error, 0.0);
        let pts: Vec<_> = p
            .iter()
            .flat_map(|c| dirs.iter().map(move |d| c + d))
            .collect();
        let sampled = convex_hull_measures(&pts).volume;
        // Inscribed: below the exact value, and within the sampling error (~1e-3).
        assert!(
            sampled <= exact.value * (1.0 + 1e-12),
            "{sampled} > {}",
            exact.value
        );
        assert!(
            (exact.value - sampled) / exact.value < 2e-3,
            "{sampled} vs {}",
            exact.value
        );
    }
}

#[test]
fn unequal_radii_hull_volume_within_its_stated_error() {
    let dirs = fibonacci(20000);
    for seed in 0..2 {
        let (p, r) = aggregate(40 + seed, 20, 0.9, 0.6, 1.4);
        let est = hull_volume_spheres(&p, &r);
        assert!(est.error > 0.0 && est.error < 1e-3 * est.value, "{est:?}");
        let pts: Vec<_> = p
            .iter()
            .zip(&r)
            .flat_map(|(c, &ri)| dirs.iter().map(move |d| c + d * ri))
            .collect();
        let fine = convex_hull_measures(&pts).volume;
        // The fine inscribed hull is a lower bound converging to the truth (gap ~ 2e-4 here).
        assert!(fine <= est.value + est.error, "{fine} vs {est:?}");
        assert!(
            fine >= est.value - est.error - 3e-4 * est.value,
            "{fine} vs {est:?}"
        );
    }
}

#[test]
fn unequal_radii_hull_area_within_its_stated_error() {
    for seed in 0..3 {
        let (p, r) = aggregate(50 + seed, 30, 0.9, 0.5, 1.5);
        let c: Vec<Vector2<f64>> = p.iter().map(|q| q.xy()).collect();
        let est = hull_area_discs(&c, &r);
        assert!(est.error > 0.0 && est.error < 1e-5 * est.value, "{est:?}");
        // A fine inscribed polygon (20000 points per circle) is below the exact area by
        // at most P r (1 - cos(pi / 20000)) ~ 1e-6.
        let k = 20_000;
        let pts: Vec<Vector3<f64>> = c
            .iter()
            .zip(&r)
            .flat_map(|(q, &ri)| {
                (0..k).map(move |m| {
                    let t = std::f64::consts::TAU * m as f64 / k as f64;
                    Vector3::new(q.x + ri * t.cos(), q.y + ri * t.sin(), 0.0)
                })
            })
            .collect();
        let hm = convex_hull_measures(&pts);
        assert_eq!(hm.dim, 2);
        let fine = hm.area / 2.0;
        assert!(fine <= est.value + est.error, "{est:?} vs {fine}");
        assert!(
            fine >= est.value - est.error - 1e-6 * fine,
            "{est:?} vs {fine}"
        );
    }
}
