//! Reach: the grid Df 1.5..2.5 x kf 1.0..2.0 for N = 50, 150 (full 5 x 5 grid, two seeds)
//! and N = 1000 (corners and the centre). Each point either succeeds with every property
//! or returns a typed infeasibility error whose bound is verified here.

mod common;

use common::check;
use fractal_gen::{generate, law_radius_of_gyration, rg_bounds, GenError, Params};

/// Outcome of one grid point; panics on anything but success or a verified infeasibility.
fn point(n: usize, df: f64, kf: f64, seed: u64) -> bool {
    let p = Params::new(n, df, kf).with_seed(seed);
    match generate(&p) {
        Ok(a) => {
            check(&a, &p);
            true
        }
        Err(GenError::Infeasible { param, reason }) => {
            // Genuine: the law's Rg lies outside the proven bounds for n spheres.
            let law = law_radius_of_gyration(n, df, kf, 1.0);
            let (lo, hi) = rg_bounds(n);
            assert!(
                law < lo || law > hi,
                "{param}: {reason} but {lo} <= {law} <= {hi}"
            );
            false
        }
        Err(e) => panic!("n = {n}, df = {df}, kf = {kf}, seed = {seed}: {e}"),
    }
}

fn grid() -> Vec<(f64, f64)> {
    let mut v = Vec::new();
    for i in 0..5 {
        for j in 0..5 {
            v.push((1.5 + 0.25 * i as f64, 1.0 + 0.25 * j as f64));
        }
    }
    v
}

#[test]
fn grid_n50() {
    for (df, kf) in grid() {
        for seed in 0..2 {
            assert!(
                point(50, df, kf, seed),
                "n = 50 is feasible everywhere on the grid"
            );
        }
    }
}

#[test]
fn grid_n150() {
    for (df, kf) in grid() {
        for seed in 10..12 {
            assert!(point(150, df, kf, seed));
        }
    }
}

#[test]
fn grid_n1000_corners_and_centre() {
    for (df, kf) in [
        (1.5, 1.0),
        (1.5, 2.0),
        (2.5, 1.0),
        (2.5, 2.0),
        (2.0, 1.5),
        (1.8, 1.4),
        (2.2, 1.4),
    ] {
        assert!(point(1000, df, kf, 7));
    }
}

/// Small N at the loose corner: infeasible below 6 (the law wants more than a straight
/// chain), feasible from 6 on; the error is the typed one with a verified reason.
#[test]
fn small_n_loose_corner() {
    for n in 3..=5 {
        assert!(
            !point(n, 1.5, 1.0, 0),
            "n = {n} must be reported infeasible"
        );
    }
    for n in 6..=20 {
        assert!(point(n, 1.5, 1.0, 0), "n = {n}");
    }
}

/// The whole grid at small N, where only proven infeasibility may fail.
#[test]
fn grid_small_n() {
    for n in [3, 4, 5, 8, 12, 20] {
        for (df, kf) in grid() {
            point(n, df, kf, 1);
        }
    }
}
