//! Shared checks of generated aggregates.
#![allow(dead_code)]

use fractal_gen::{law_radius_of_gyration, Aggregate, Params};

/// Relative tolerance of contacts and overlaps promised by the generator (times r).
pub const TOL: f64 = 1e-6;

/// Assert every promised property of `agg` for `p`: size, law (N >= 3), centring,
/// no overlap beyond 1e-6 r, every particle touching another within 1e-6 r, one
/// connected contact graph.
pub fn check(agg: &Aggregate, p: &Params) {
    let n = p.n;
    assert_eq!(agg.len(), n);
    assert_eq!(agg.radii.len(), n);
    let r_ref = p.radius;
    for (x, r) in agg.positions.iter().zip(&agg.radii) {
        assert!(x.iter().all(|c| c.is_finite()) && r.is_finite() && *r > 0.0);
    }
    // Centred on the mass-weighted centre of mass.
    let com = agg.centre_of_mass();
    assert!(
        com.norm() < 1e-9 * r_ref * (n as f64),
        "centre of mass {com:?}"
    );
    if n >= 3 {
        let rg = agg.radius_of_gyration();
        let law = law_radius_of_gyration(n, p.df, p.kf, r_ref);
        assert!(
            (rg / law - 1.0).abs() < 1e-6,
            "Rg {rg} vs law {law} for {p:?}"
        );
        if p.polydispersity.is_some() {
            assert!((agg.geometric_mean_radius() / r_ref - 1.0).abs() < 1e-9);
        }
    }
    if n == 1 {
        return;
    }
    // Overlaps: any pair closer than r_i + r_j - TOL r_min. All pairs within contact range.
    let pairs = agg.contact_pairs(TOL);
    let mut uf: Vec<usize> = (0..n).collect();
    fn find(uf: &mut [usize], mut i: usize) -> usize {
        while uf[i] != i {
            uf[i] = uf[uf[i]];
            i = uf[i];
        }
        i
    }
    let mut touches = vec![false; n];
    for &(i, j) in &pairs {
        let d = (agg.positions[i] - agg.positions[j]).norm();
        let rmin = agg.radii[i].min(agg.radii[j]);
        let overlap = agg.radii[i] + agg.radii[j] - d;
        assert!(
            overlap < TOL * rmin,
            "pair {i},{j} overlaps by {} r",
            overlap / rmin
        );
        touches[i] = true;
        touches[j] = true;
        let (a, b) = (find(&mut uf, i), find(&mut uf, j));
        uf[a] = b;
    }
    assert!(touches.iter().all(|&t| t), "a particle touches nothing");
    let root = find(&mut uf, 0);
    for i in 0..n {
        assert_eq!(
            find(&mut uf, i),
            root,
            "contact graph not connected at particle {i}"
        );
    }
}

/// Brute-force overlap check for small aggregates (independent of the grid).
pub fn brute_force_no_overlap(agg: &Aggregate) {
    let n = agg.len();
    for i in 0..n {
        for j in i + 1..n {
            let d = (agg.positions[i] - agg.positions[j]).norm();
            let rmin = agg.radii[i].min(agg.radii[j]);
            assert!(
                agg.radii[i] + agg.radii[j] - d < TOL * rmin,
                "pair {i},{j} overlaps"
            );
        }
    }
}

/// Bit-exact fingerprint of the coordinates.
pub fn bits(agg: &Aggregate) -> Vec<u64> {
    agg.positions
        .iter()
        .flat_map(|p| p.iter().map(|c| c.to_bits()).collect::<Vec<_>>())
        .chain(agg.radii.iter().map(|r| r.to_bits()))
        .collect()
}
