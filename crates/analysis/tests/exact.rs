//! Exact cases of the issue: one sphere, straight chains, a 2x2x2 block, two overlapping
//! spheres, degenerate hulls; and the authors' reference aggregates.

use analysis::io::{read_aggregate, ReadOptions};
use analysis::*;
use nalgebra::{Rotation3, Vector3};
use std::f64::consts::PI;

fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol * b.abs().max(1.0)
}

fn chain(n: usize, r: f64, dir: Vector3<f64>) -> Vec<Vector3<f64>> {
    let d = dir.normalize();
    (0..n)
        .map(|i| d * (2.0 * r * i as f64) + Vector3::new(0.3, -1.2, 2.5) * r)
        .collect()
}

#[test]
fn one_sphere_has_no_neighbours_and_unit_convexities() {
    let p = [Vector3::new(1e-8, 2e-8, -3e-8)];
    let r = [14e-9];
    assert_eq!(coordination_number(&p, &r, 0.01), 0.0);
    let c3 = convexity_3d(&p, &r).unwrap();
    assert!(close(c3.value, 1.0, 1e-14), "{c3:?}");
    assert!(close(
        c3.union_volume.value,
        4.0 / 3.0 * PI * r[0].powi(3),
        1e-14
    ));
    let c2 = convexity_2d(&p, &r).unwrap();
    for v in [c2.xy.value, c2.xz.value, c2.yz.value, c2.mean] {
        assert!(close(v, 1.0, 1e-14));
    }
    assert_eq!(radius_of_gyration(&p, &r), 0.0);
    // N = k_f (R_g / r)^D_f holds for no k_f at R_g = 0.
    assert_eq!(fractal_prefactor(1, 0.0, r[0], 1.8), None);
    let m = analyze(&p, &r, &AnalysisOptions::default()).unwrap();
    assert_eq!((m.fractal_prefactor, m.fractal_dimension), (None, None));
}

/// Eq. 24 at its edges: two touching equal spheres have R_g = r, so k_f = N
/// = 2 at any D_f; centres that coincide, or lie so close that (R_g / r)^D_f
/// underflows, have no k_f (it would be infinite).
#[test]
fn the_fractal_prefactor_is_undefined_only_without_a_size() {
    let r = 14e-9;
    let two = [Vector3::zeros(), Vector3::new(2.0 * r, 0.0, 0.0)];
    let m = analyze(&two, &[r, r], &AnalysisOptions::default()).unwrap();
    assert_eq!(m.radius_of_gyration, r);
    assert_eq!(m.fractal_prefactor, Some(2.0));
    for gap in [0.0, 1e-200 * r] {
        let p = [Vector3::zeros(), Vector3::new(gap, 0.0, 0.0)];
        let m = analyze(&p, &[r, r], &AnalysisOptions::default()).unwrap();
        assert_eq!(m.fractal_prefactor, None, "gap {gap:e}");
    }
    // Compact but not coincident: defined, and huge.
    let kf = fractal_prefactor(2, 1e-100, 1.0, 1.8).unwrap();
    assert!(close(kf, 2e180, 1e-12), "{kf:e}");
    for (n, rg, pr) in [
        (0, 1.0, 1.0),
        (2, 1.0, 0.0),
        (2, 1.0, -1.0),
        (2, f64::NAN, 1.0),
    ] {
        assert_eq!(fractal_prefactor(n, rg, pr, 1.8), None, "{n} {rg} {pr}");
    }
}

/// The hull of two unequal discs, closed form: arcs of pi + 2 a and pi - 2 a
/// (sin a = (r1 - r2) / d) joined by two tangents of length d cos a, each
/// closing a trapezoid of area (r1 + r2) d cos a / 2 with the centres. The
/// smaller disc, on the hull of the centres, was skipped by the sampling, so
/// the area came out as the larger disc's alone (2D convexity 1).
#[test]
fn hull_of_two_unequal_discs_matches_the_closed_form() {
    use nalgebra::Vector2;
    for (r2, d) in [(0.5, 2.0), (0.5, 1.0), (0.9, 1.2), (1e-3, 3.0)] {
        let r1: f64 = 1.0;
        let a = ((r1 - r2) / d).asin();
        let exact = r1 * r1 * (PI / 2.0 + a) + r2 * r2 * (PI / 2.0 - a) + (r1 + r2) * d * a.cos();
        let c = [Vector2::new(0.3, -0.2), Vector2::new(0.3 + d, -0.2)];
        let est = hull_area_discs(&c, &[r1, r2]);
        // The stated bound, and 1e-5 relative (1024 points a circle).
        assert!(
            (est.value - exact).abs() <= est.error,
            "{r2} {d}: {est:?} vs {exact}"
        );
        assert!(est.error < 1e-5 * exact, "{est:?}");
    }
    // In the aggregate: (0.5, 2) in the xy projection, 0.7764 (the union is
    // pi (1 + 1/4)); along x the discs are concentric, 1.
    let p = [Vector3::zeros(), Vector3::new(2.0, 0.0, 0.0)];
    let c2 = convexity_2d(&p, &[1.0, 0.5]).unwrap();
    let a = 0.25f64.asin();
    let hull = PI / 2.0 + a + 0.25 * (PI / 2.0 - a) + 3.0 * a.cos();
    assert!(
        (c2.xy.value - 1.25 * PI / hull).abs() <= c2.xy.error,
        "{c2:?}"
    );
    assert!((c2.xy.value - 0.7764).abs() < 1e-4, "{c2:?}");
    assert_eq!(c2.yz.value, 1.0);
}

#[test]
fn straight_chain_coordination_and_capsule_convexity() {
    for n in [2usize, 3, 5, 10, 40] {
        for dir in [Vector3::x(), Vector3::new(1.0, 2.0, -0.5)] {
            let r = 14e-9;
            let p = chain(n, r, dir);
            let radii = vec![r; n];
            let c = coordination_number(&p, &radii, 0.01);
            assert!(
                close(c, 2.0 * (n as f64 - 1.0) / n as f64, 1e-14),
                "n={n} c={c}"
            );
            let c3 = convexity_3d(&p, &radii).unwrap();
            let expect = n as f64 * (4.0 / 3.0) / (2.0 * (n as f64 - 1.0) + 4.0 / 3.0);
            assert!(
                close(c3.value, expect, 1e-12),
                "n={n}: {} vs {expect}",
                c3.value
            );
            assert_eq!(c3.union_volume.triple_overlaps, 0);
            assert_eq!(c3.error, 0.0);
        }
    }
}

#[test]
fn chain_along_x_projections() {
    let n = 7;
    let p = chain(n, 1.0, Vector3::x());
    let c2 = convexity_2d(&p, &vec![1.0; n]).unwrap();
    // xy and xz: n touching discs in a stadium of area 4 (n - 1) + pi; yz: all discs coincide.
    let expect = n as f64 * PI / (4.0 * (n as f64 - 1.0) + PI);
    assert!(close(c2.xy.value, expect, 1e-12), "{}", c2.xy.value);
    assert!(close(c2.xz.value, expect, 1e-12));
    assert!(close(c2.yz.value, 1.0, 1e-12), "{}", c2.yz.value);
    assert!(close(c2.yz.union_area, PI, 1e-12));
}

#[test]
fn block_2x2x2_has_coordination_3() {
    let mut p = Vec::new();
    for i in 0..2 {
        for j in 0..2 {
            for k in 0..2 {
                p.push(Vector3::new(i as f64, j as f64, k as f64) * 2.0);
            }
        }
    }
    let r = vec![1.0; 8];
    assert!(close(coordination_number(&p, &r, 0.01), 3.0, 1e-14));
    // Hull of the spheres: cube of side 2 grown by 1: 8 + 6*4 + 3*pi*2 + 4/3 pi.
    let hull = 8.0 + 24.0 + 6.0 * PI + 4.0 / 3.0 * PI;
    let c3 = convexity_3d(&p, &r).unwrap();
    assert!(
        close(c3.hull_volume.value, hull, 1e-12),
        "{:?}",
        c3.hull_volume
    );
    assert!(close(c3.value, 8.0 * 4.0 / 3.0 * PI / hull, 1e-12));
    // Each projection: a 2x2 square of touching discs, hull 4 + 8 + pi.
    let c2 = convexity_2d(&p, &r).unwrap();
    assert!(close(c2.mean, 4.0 * PI / (12.0 + PI), 1e-12), "{c2:?}");
}

#[test]
fn two_overlapping_spheres_lens() {
    for (r1, r2, d) in [
        (1.0, 1.0, 1.5),
        (1.0, 1.0, 0.3),
        (1.0, 0.6, 1.1),
        (2.0, 0.5, 1.6),
    ] {
        let p = [Vector3::zeros(), Vector3::new(d, 0.0, 0.0)];
        let u = union_volume(&p, &[r1, r2]);
        // Lens by direct integration of the two caps: h_i = cap heights.
        let a = (d * d + r1 * r1 - r2 * r2) / (2.0 * d);
        let (h1, h2) = (r1 - a, r2 - (d - a));
        let cap = |r: f64, h: f64| PI * h * h * (3.0 * r - h) / 3.0;
        let lens = cap(r1, h1) + cap(r2, h2);
        assert!(close(lens_volume(r1, r2, d), lens, 1e-13), "{r1} {r2} {d}");
        let expect = 4.0 / 3.0 * PI * (r1.powi(3) + r2.powi(3)) - lens;
        assert!(close(u.value, expect, 1e-13), "{} vs {expect}", u.value);
        assert_eq!(u.triple_overlaps, 0);
    }
    // Contained sphere.
    let u = union_volume(
        &[Vector3::zeros(), Vector3::new(0.2, 0.0, 0.0)],
        &[1.0, 0.5],
    );
    assert!(close(u.value, 4.0 / 3.0 * PI, 1e-14));
    // Equal radii closed form pi (4r + d)(2r - d)^2 / 12.
    assert!(close(
        lens_volume(1.0, 1.0, 1.2),
        PI * 5.2 * 0.8 * 0.8 / 12.0,
        1e-14
    ));
}

#[test]
fn degenerate_hulls_are_exact() {
    // Two spheres: capsule.
    let p = [Vector3::zeros(), Vector3::new(3.0, 4.0, 0.0)];
    let h = hull_volume_spheres(&p, &[1.0, 1.0]);
    assert!(close(h.value, PI * 5.0 + 4.0 / 3.0 * PI, 1e-13));
    // Coplanar square of 4 (side 2, in a tilted plane): slab 2*A r + pi P r^2 / 2 + 4/3 pi r^3.
    let rot = Rotation3::from_euler_angles(0.3, -0.7, 1.1);
    let sq: Vec<_> = [(0.0, 0.0), (2.0, 0.0), (0.0, 2.0), (2.0, 2.0), (1.0, 1.0)]
        .iter()
        .map(|&(x, y)| rot * Vector3::new(x, y, 0.0))
        .collect();
    let h = hull_volume_spheres(&sq, &[0.5; 5]);
    let r: f64 = 0.5;
    let expect = 2.0 * 4.0 * r + PI * 8.0 * r * r / 2.0 + 4.0 / 3.0 * PI * r.powi(3);
    assert!(close(h.value, expect, 1e-12), "{} vs {expect}", h.value);
    // Identical centres.
    let h = hull_volume_spheres(&[Vector3::zeros(); 3], &[1.0; 3]);
    assert!(close(h.value, 4.0 / 3.0 * PI, 1e-14));
    let c = convexity_3d(&[Vector3::zeros(); 3], &[1.0; 3]).unwrap();
    assert!(close(c.value, 1.0, 1e-12), "{c:?}");
}

#[test]
fn authors_n150_reference_values() {
    // A verbatim copy of `../shared/reference/aggregates/authors_n150.txt`.
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/authors_n150.txt");
    let a = read_aggregate(std::path::Path::new(path), &ReadOptions::default()).unwrap();
    assert_eq!(a.positions.len(), 150);
    let r = 14e-9;
    let rg = radius_of_gyration(&a.positions, &a.radii);
    assert!((rg / r - 13.41).abs() < 0.005, "Rg/r = {}", rg / r);
    let kf = fractal_prefactor(150, rg, r, 1.8).unwrap();
    assert!((kf - 1.401).abs() < 0.0005, "kf = {kf}");
    // 150 pairs within 1 % of a diameter of touching.
    assert_eq!(neighbour_pairs(&a.positions, &a.radii, 0.01).len(), 150);
    assert!(close(
        coordination_number(&a.positions, &a.radii, 0.01),
        2.0,
        1e-14
    ));
    let m = analyze(&a.positions, &a.radii, &AnalysisOptions::default()).unwrap();
    eprintln!("{m:#?}");
    let df = m.fractal_dimension.unwrap();
    assert!((df.value - 1.8).abs() < 0.15, "{df:?}");
    assert!(df.std_error > 0.0 && df.std_error < 0.2, "{df:?}");
}

#[test]
fn authors_fractal_dimension_near_1_8() {
    for f in ["authors_n50", "authors_n150", "authors_n300"] {
        let path = format!("{}/tests/data/{f}.txt", env!("CARGO_MANIFEST_DIR"));
        let a = read_aggregate(std::path::Path::new(&path), &ReadOptions::default()).unwrap();
        let df = fractal_dimension(&a.positions, &a.radii).unwrap();
        // 0.15: about how much the estimate moves with its fit window (fractal.rs).
        assert!((df.value - 1.8).abs() < 0.15, "{f}: {df:?}");
        let kf = fractal_prefactor(
            a.positions.len(),
            radius_of_gyration(&a.positions, &a.radii),
            14e-9,
            1.8,
        )
        .unwrap();
        assert!((kf - 1.4).abs() < 0.1, "{f}: kf = {kf}");
    }
}

/// A random walk of touching spheres (each step 2 r in a direction from a
/// fixed LCG stream, refused when it would overlap an earlier sphere).
fn touching_walk(n: usize, r: f64) -> Vec<Vector3<f64>> {
    let mut state: u64 = 0x2545_f491_4f6c_dd1d;
    let mut uniform = move || {
        state = state
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1);
        (state >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    };
    let mut x = vec![Vector3::zeros()];
    while x.len() < n {
        let u = Vector3::new(uniform(), uniform(), uniform());
        if u.norm() > 1.0 || u.norm() < 0.1 {
            continue;
        }
        let next = x[x.len() - 1] + u.normalize() * (2.0 * r);
        let earlier = &x[..x.len() - 1];
        if earlier
            .iter()
            .all(|y| (y - next).norm() > 2.0 * r * (1.0 + 1e-9))
        {
            x.push(next);
        }
    }
    x
}

/// Touching spheres sit at 2 r give or take rounding: the fractal-dimension fit
/// must not depend on which side of 2 r the rounding puts them. Scaling the
/// whole aggregate by 1 +- 1e-12 moves every contact across 2 r; the estimate
/// may change only by the scaling's effect on a slope, about 1e-12.
#[test]
fn fractal_dimension_does_not_depend_on_the_rounding_of_contacts() {
    let r = 14e-9;
    let x = touching_walk(300, r);
    let radii = vec![r; x.len()];
    let scaled = |f: f64| x.iter().map(|p| p * f).collect::<Vec<_>>();
    let [lo, mid, hi] = [1.0 - 1e-12, 1.0, 1.0 + 1e-12]
        .map(|f| fractal_dimension(&scaled(f), &radii).unwrap().value);
    assert!(
        (lo - mid).abs() < 1e-9 && (hi - mid).abs() < 1e-9,
        "Df {lo} / {mid} / {hi} for contacts just below, at and above 2 r"
    );
}

/// R_g and the convexities do not depend on the length unit, as far out as
/// the reader takes lengths: radii of 1e150 m cubed overflow, and of 1e-300
/// m underflow, so R_g came out NaN and the 3D convexity 1 (NaN clamped).
/// 1e-12 relative: the same geometry, rounded differently.
#[test]
fn radius_of_gyration_and_convexity_take_any_unit() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/authors_n50.txt");
    let a = read_aggregate(std::path::Path::new(path), &ReadOptions::default()).unwrap();
    // And three unequal spheres with a triple overlap (the sliced union).
    let three = (
        vec![
            Vector3::zeros(),
            Vector3::new(1.0, 0.0, 0.0),
            Vector3::new(0.5, 0.8, 0.0),
        ],
        vec![1.0, 0.9, 1.1],
    );
    for (p, r) in [(a.positions, a.radii), three] {
        let rg = radius_of_gyration(&p, &r);
        let c3 = convexity_3d(&p, &r).unwrap().value;
        let c2 = convexity_2d(&p, &r).unwrap().mean;
        for k in [1e150, 1e-150, 1e295, 1e-290] {
            let pk: Vec<_> = p.iter().map(|x| x * k).collect();
            let rk: Vec<f64> = r.iter().map(|x| x * k).collect();
            let rgk = radius_of_gyration(&pk, &rk) / k;
            assert!((rgk / rg - 1.0).abs() < 1e-12, "x{k:e}: Rg {rgk} vs {rg}");
            let c3k = convexity_3d(&pk, &rk).unwrap().value;
            assert!(close(c3k, c3, 1e-12), "x{k:e}: {c3k} vs {c3}");
            let c2k = convexity_2d(&pk, &rk).unwrap().mean;
            assert!(close(c2k, c2, 1e-12), "x{k:e}: {c2k} vs {c2}");
        }
    }
}
