//! Property tests of the pair models (issue 2): spring rotation, Newton's
//! third law with angular-momentum-conserving torques, the Coulomb limit and
//! invariance under rigid motions of the whole configuration.
//!
//! Tolerances: forces are sums of a few terms of similar size, so round-off
//! is a few ulps of the largest term; 1e-9 relative leaves a wide margin while
//! still failing on any sign or lever-arm error (those are O(1) relative).

use contact_models::kernels::{coulomb_spring, coulomb_spring_scalar, rotate_spring};
use contact_models::{
    BondParams, Capillary, CapillaryParams, ElasticBond, FrictionParams, Hamaker, LudingFriction,
    VdwParams,
};
use dem_core::{BondList, Inertia, PairModel, Particles, Scene, Vec3};
use nalgebra::{Rotation3, Unit};
use proptest::prelude::*;

const R: f64 = 14e-9;

fn vec3(range: f64) -> impl Strategy<Value = Vec3> {
    (-range..range, -range..range, -range..range).prop_map(|(x, y, z)| Vec3::new(x, y, z))
}

fn unit() -> impl Strategy<Value = Vec3> {
    vec3(1.0)
        .prop_filter("non-zero", |v| v.norm() > 0.1)
        .prop_map(|v| v.normalize())
}

/// A two-particle configuration: centres, radii, velocities, spins.
#[derive(Debug, Clone)]
struct Pair {
    x: [Vec3; 2],
    r: [f64; 2],
    v: [Vec3; 2],
    w: [Vec3; 2],
}

fn pair(gap_lo: f64, gap_hi: f64) -> impl Strategy<Value = Pair> {
    (
        vec3(1e-7),
        unit(),
        gap_lo..gap_hi,
        0.6f64..1.4,
        0.6f64..1.4,
        vec3(50.0),
        vec3(50.0),
        vec3(3e9),
        vec3(3e9),
    )
        .prop_map(|(x0, n, gap, a, b, v0, v1, w0, w1)| {
            let r = [a * R, b * R];
            Pair {
                x: [x0, x0 + n * (r[0] + r[1] + gap)],
                r,
                v: [v0, v1],
                w: [w0, w1],
            }
        })
}

#[derive(Debug, Clone, Copy)]
enum Kind {
    Bond,
    Friction,
    Vdw,
    Capillary,
}

fn model(kind: Kind) -> Box<dyn PairModel> {
    match kind {
        Kind::Bond => Box::new(ElasticBond::new(BondParams::default()).unwrap()),
        Kind::Friction => Box::new(LudingFriction::new(FrictionParams::default()).unwrap()),
        Kind::Vdw => Box::new(Hamaker::new(VdwParams::default()).unwrap()),
        Kind::Capillary => Box::new(Capillary::new(CapillaryParams::default()).unwrap()),
    }
}

/// The largest |dF/dx| of a model at its default coefficients: its stiffest
/// spring, or (van der Waals, capillary) a bound far above their curvature
/// (0.23 and 0.09 N/m at these parameters).
fn stiffness(kind: Kind) -> f64 {
    match kind {
        Kind::Bond => {
            let b = BondParams::default();
            b.k_n.max(b.k_t).max(b.k_r).max(b.k_o)
        }
        Kind::Friction => {
            let f = FrictionParams::default();
            f.k_n.max(f.k_t).max(f.k_r).max(f.k_o)
        }
        Kind::Vdw | Kind::Capillary => 1.0,
    }
}

/// Forces and torques on both particles after `steps` steps of one model
/// (steps > 0 loads the history springs).
fn forces(kind: Kind, c: &Pair, steps: usize) -> (Particles, [Vec3; 4]) {
    let mut p = Particles::new(c.x.to_vec(), c.r.to_vec(), 1700.0, Inertia::Solid).unwrap();
    p.vel = c.v.to_vec();
    p.omega = c.w.to_vec();
    let bonds = match kind {
        // Bond at rest 0.2 nm shorter than the current distance: stretched.
        Kind::Bond => {
            let mut b = BondList::from_pairs(&[[0, 1]], &p.pos).unwrap();
            b.rest[0] -= 2e-10;
            b
        }
        _ => BondList::default(),
    };
    let mut sc = Scene::new(vec![model(kind)], bonds, 80e-9, 20, &p).unwrap();
    sc.ensure_forces(&mut p);
    let mut vv = dem_core::VelocityVerlet;
    for _ in 0..steps {
        dem_core::Integrator::step(&mut vv, &mut p, &mut sc, 1e-15).unwrap();
    }
    let f = [p.force[0], p.force[1], p.torque[0], p.torque[1]];
    (p, f)
}

fn check_third_law(p: &Particles, f: &[Vec3; 4]) -> Result<(), TestCaseError> {
    let scale = f[0].norm().max(f[1].norm()).max(1e-30);
    prop_assert!(
        (f[0] + f[1]).norm() <= 1e-9 * scale,
        "forces not opposite: {:?} {:?}",
        f[0],
        f[1]
    );
    // Total torque about the origin: x_i x f_i + tau_i summed.
    let total = p.pos[0].cross(&f[0]) + p.pos[1].cross(&f[1]) + f[2] + f[3];
    let tscale = (p.pos[0].norm() + p.pos[1].norm()) * scale + f[2].norm() + f[3].norm();
    prop_assert!(
        total.norm() <= 1e-9 * tscale.max(1e-40),
        "angular momentum not conserved: {:?}",
        total
    );
    Ok(())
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
    #![proptest_config(ProptestConfig::with_cases(cases(200)))]

    #[test]
    fn spring_rotation_preserves_magnitude_and_is_tangent(xi in vec3(1e-9), n in unit()) {
        let t = rotate_spring(&xi, &n);
        prop_assert!((t.norm() - xi.norm()).abs() <= 1e-12 * xi.norm());
        prop_assert!(t.dot(&n).abs() <= 1e-12 * xi.norm());
    }

    #[test]
    fn coulomb_spring_never_exceeds_the_static_limit(xi in vec3(1e-9), rate in vec3(10.0), mu_fn in 0.0f64..1e-9, phi in 0.0f64..1.0) {
        let (f, xi_new, slip) = coulomb_spring(xi, &rate, 1e4, 1e-9, mu_fn, phi * mu_fn);
        prop_assert!(f.norm() <= mu_fn * (1.0 + 1e-12));
        if slip {
            prop_assert!((f.norm() - phi * mu_fn).abs() <= 1e-12 * mu_fn.max(1e-30));
            // The stored spring reproduces the applied force (Eq. 17).
            prop_assert!((xi_new * 1e4 + rate * 1e-9 - f).norm() <= 1e-9 * (f.norm() + 1e-20));
        }
        let (fs, _, _) = coulomb_spring_scalar(xi.x, rate.x, 1e4, 1e-9, mu_fn, phi * mu_fn);
        prop_assert!(fs.abs() <= mu_fn * (1.0 + 1e-12));
    }

    #[test]
    fn bond_obeys_third_law(c in pair(-0.5e-9, 0.5e-9), steps in 0usize..30) {
        let (p, f) = forces(Kind::Bond, &c, steps);
        check_third_law(&p, &f)?;
    }

    #[test]
    fn friction_obeys_third_law_and_coulomb_limit(c in pair(-0.5e-9, -1e-12), steps in 0usize..30) {
        let (p, f) = forces(Kind::Friction, &c, steps);
        check_third_law(&p, &f)?;
        let gap = (p.pos[1] - p.pos[0]).norm() - p.radius[0] - p.radius[1];
        if gap < 0.0 {
            let n = (p.pos[1] - p.pos[0]).normalize();
            let f_n = f[0].dot(&n).abs();
            let f_t = (f[0] - n * f[0].dot(&n)).norm();
            prop_assert!(f_t <= FrictionParams::default().mu_t * f_n * (1.0 + 1e-9) + 1e-25, "tangential {f_t:e} above mu f_n {f_n:e}");
        }
    }

    #[test]
    fn van_der_waals_and_capillary_obey_third_law(c in pair(-0.3e-9, 30e-9)) {
        for kind in [Kind::Vdw, Kind::Capillary] {
            let (p, f) = forces(kind, &c, 0);
            check_third_law(&p, &f)?;
        }
    }

    #[test]
    fn forces_are_invariant_under_rigid_motion(c in pair(-0.4e-9, 0.4e-9), axis in unit(), angle in -3.0f64..3.0, shift in vec3(1e-6), steps in 0usize..10) {
        let rot = Rotation3::from_axis_angle(&Unit::new_normalize(axis), angle);
        let moved = Pair {
            x: [rot * c.x[0] + shift, rot * c.x[1] + shift],
            r: c.r,
            v: [rot * c.v[0], rot * c.v[1]],
            w: [rot * c.w[0], rot * c.w[1]],
        };
        for kind in [Kind::Bond, Kind::Friction, Kind::Vdw, Kind::Capillary] {
            let (p, f) = forces(kind, &c, steps);
            let (q, g) = forces(kind, &moved, steps);
            // Absolute round-off: coordinates of size L carry eps L each, so
            // the pair's separation (and its overlap) is uncertain by a few
            // eps L, again at every position update; a spring of stiffness k
            // turns that into a force error of k times as much, and a torque
            // error of (r_i + r_j) times that. Contacts of 1e-16 m overlap
            // make this term dominate the relative one.
            let l = p.pos.iter().chain(&q.pos).map(|x| x.norm()).fold(0.0, f64::max);
            let df = stiffness(kind) * 4.0 * (steps as f64 + 1.0) * f64::EPSILON * l;
            for k in 0..4 {
                let expect = rot * f[k];
                let lever = if k < 2 { 1.0 } else { c.r[0] + c.r[1] };
                prop_assert!((g[k] - expect).norm() <= 1e-7 * f[k].norm() + df * lever + 1e-40,
                    "{kind:?} component {k}: {:?} vs {:?} (round-off allowance {:e})", g[k], expect, df * lever);
            }
        }
    }
}

/// Every pair closer than `rv`, by testing all of them.
fn all_pairs(pos: &[Vec3], rv: f64) -> Vec<[u32; 2]> {
    let mut out = Vec::new();
    for i in 0..pos.len() {
        for j in i + 1..pos.len() {
            if (pos[j] - pos[i]).norm_squared() < rv * rv {
                out.push([i as u32, j as u32]);
            }
        }
    }
    out
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(cases(300)))]

    /// The cell-binned list is exactly the brute-force list, in (i, j) order,
    /// for clouds of any shape: points snapped to a lattice of spacing
    /// `rv / q` (so that many sit on cell faces and at exactly `rv`), and
    /// boxes flattened to a plane or a line (one or two cells across).
    #[test]
    fn neighbour_list_is_every_pair_within_the_verlet_radius(
        raw in proptest::collection::vec((0.0f64..1.0, 0.0f64..1.0, 0.0f64..1.0), 2..160),
        side in 0.5f64..12.0,
        flat in 0usize..4,
        q in 0u32..4,
    ) {
        let rv = 1.0;
        let pos: Vec<Vec3> = raw
            .iter()
            .map(|&(x, y, z)| {
                let mut p = Vec3::new(x, y, z) * side;
                if q > 0 {
                    p = p.map(|c| (c * q as f64).round() / q as f64);
                }
                match flat {
                    1 => p.z = 0.0,
                    2 => { p.y = 0.0; p.z = 0.0 }
                    _ => {}
                }
                p
            })
            .collect();
        let mut nl = dem_core::NeighborList::new(rv, 0.1, 20);
        nl.build(&pos);
        prop_assert_eq!(&nl.pairs, &all_pairs(&pos, rv));
        // A second build into the same scratch gives the same list.
        let first = nl.pairs.clone();
        nl.build(&pos);
        prop_assert_eq!(&nl.pairs, &first);
    }
}
