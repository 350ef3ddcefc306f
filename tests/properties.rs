//! Property tests of the pair models (issue 2): spring rotation, Newton's
//! third law with angular-momentum-conserving torques, the Coulomb limit and
//! invariance under rigid motions of the whole configuration.
//!
//! Tolerances: forces are sums of a few terms of similar size, so round-off
//! is a few ulps of the largest term; 1e-9 relative leaves a wide margin while
//! still failing on any sign or lever-arm error (those are O(1) relative).

use contact_models::kernels::{coulomb_spring, coulomb_spring_scalar, levers, rotate_spring};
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
/// The pair `c` under model `m` alone; `bonded`: joined by a bond at rest
/// 0.2 nm shorter than the current distance (stretched).
fn pair_scene(c: &Pair, m: Box<dyn PairModel>, bonded: bool) -> (Particles, Scene) {
    let mut p = Particles::new(c.x.to_vec(), c.r.to_vec(), 1700.0, Inertia::Solid).unwrap();
    p.vel = c.v.to_vec();
    p.omega = c.w.to_vec();
    let bonds = if bonded {
        let mut b = BondList::from_pairs(&[[0, 1]], &p.pos).unwrap();
        b.rest[0] -= 2e-10;
        b
    } else {
        BondList::default()
    };
    let sc = Scene::new(vec![m], bonds, 80e-9, 20, &p).unwrap();
    (p, sc)
}

fn forces(kind: Kind, c: &Pair, steps: usize) -> (Particles, [Vec3; 4]) {
    let (mut p, mut sc) = pair_scene(c, model(kind), matches!(kind, Kind::Bond));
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

    /// Both branches of Eqs. 13-17: the spring and the rate are drawn so
    /// that the test force |k xi + eta rate| spans 0 to 2.5 times the static
    /// limit, so about half the cases stick and half slip.
    #[test]
    fn coulomb_spring_never_exceeds_the_static_limit(
        dir in unit(), s in 0.0f64..2.0, rdir in unit(), q in 0.0f64..0.5,
        mu_fn in 1e-12f64..1e-9, phi in 0.0f64..1.0,
    ) {
        let (k, eta) = (1e4, 1e-9);
        let xi = dir * (s * mu_fn / k);
        let rate = rdir * (q * mu_fn / eta);
        let f0 = xi * k + rate * eta;
        let (f, xi_new, slip) = coulomb_spring(xi, &rate, k, eta, mu_fn, phi * mu_fn);
        prop_assert!(f.norm() <= mu_fn * (1.0 + 1e-12));
        // The switch of Eq. 13, on the same arithmetic as the kernel's.
        prop_assert_eq!(slip, f0.norm_squared() > mu_fn * mu_fn);
        if slip {
            // Eq. 14: the dynamic limit along the test force.
            prop_assert!((f.norm() - phi * mu_fn).abs() <= 1e-12 * mu_fn);
            prop_assert!((f.normalize() - f0.normalize()).norm() <= 1e-12 || phi == 0.0);
            // The stored spring reproduces the applied force (Eq. 17).
            prop_assert!((xi_new * k + rate * eta - f).norm() <= 1e-9 * mu_fn);
        } else {
            // Eq. 13: the test force itself, the spring unchanged.
            prop_assert_eq!(f, f0);
            prop_assert_eq!(xi_new, xi);
        }
        // The torsion spring's scalar version, along the x components.
        let (fs, xs, slip_s) = coulomb_spring_scalar(xi.x, rate.x, k, eta, mu_fn, phi * mu_fn);
        let f0s = k * xi.x + eta * rate.x;
        prop_assert!(fs.abs() <= mu_fn * (1.0 + 1e-12));
        prop_assert_eq!(slip_s, f0s.abs() > mu_fn);
        if slip_s {
            prop_assert!((fs.abs() - phi * mu_fn).abs() <= 1e-12 * mu_fn);
            prop_assert!((k * xs + eta * rate.x - fs).abs() <= 1e-9 * mu_fn);
        } else {
            prop_assert_eq!((fs, xs), (f0s, xi.x));
        }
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
            let fp = FrictionParams::default();
            prop_assert!(f_t <= fp.mu_t * f_n * (1.0 + 1e-9) + 1e-25, "tangential {f_t:e} above mu f_n {f_n:e}");
            // The rolling and torsion quasi-forces from i's torque, by the
            // levers of `apply_pair`: tau_i = a_i n x f_t + a_roll n x f_r
            // + r_tors f_o n.
            let (a_i, _, a_roll, r_tors) = levers(p.radius[0], p.radius[1], gap);
            let ft_vec = f[0] - n * f[0].dot(&n);
            let rest = f[2] - n.cross(&ft_vec) * a_i;
            let f_o = rest.dot(&n).abs() / r_tors;
            let f_r = (rest - n * rest.dot(&n)).norm() / a_roll;
            // Round-off: the torque is a sum of terms up to a_i |f_t|.
            let slack = 1e-9 * (a_i * f_t + f[2].norm()) / a_roll.min(r_tors) + 1e-25;
            prop_assert!(f_r <= fp.mu_r * f_n * (1.0 + 1e-9) + slack, "rolling {f_r:e} above mu_r f_n {:e}", fp.mu_r * f_n);
            prop_assert!(f_o <= fp.mu_o * f_n * (1.0 + 1e-9) + slack, "torsion {f_o:e} above mu_o f_n {:e}", fp.mu_o * f_n);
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
                prop_assert!((g[k] - expect).norm() <= 1e-9 * f[k].norm() + df * lever + 1e-40,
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
        moves in proptest::collection::vec(0.0f64..0.8, 0..4),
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
        // Builds after moves, filtered from the reservoir while every move
        // is below 0.49 of its shell and binned again beyond: the list is
        // still every pair, whichever way it was found.
        let shell = dem_core::neighbor::RESERVOIR_MARGIN * rv;
        let mut moved = pos.clone();
        for (k, &scale) in moves.iter().enumerate() {
            for (i, p) in moved.iter_mut().enumerate() {
                let u = Vec3::new(
                    ((i * 7 + k * 3) % 11) as f64 / 5.0 - 1.0,
                    ((i * 5 + k) % 13) as f64 / 6.0 - 1.0,
                    ((i * 3 + k * 5) % 7) as f64 / 3.0 - 1.0,
                );
                *p += u * (scale * shell / 3f64.sqrt());
            }
            nl.build(&moved);
            prop_assert_eq!(&nl.pairs, &all_pairs(&moved, rv), "move {} of {:?}", k, moves);
        }
    }
}

/// Largest |change| of linear momentum, angular momentum (about the
/// origin) and total energy over `steps` steps of one model from `c`, each
/// with the scale it is measured against: the largest sum of the terms'
/// magnitudes seen, and for the energy the initial kinetic plus the largest
/// |stored| energy. The bond runs without its dashpots.
fn drift(kind: Kind, c: &Pair, steps: usize, dt: f64) -> [(f64, f64); 3] {
    let m: Box<dyn PairModel> = match kind {
        Kind::Bond => Box::new(ElasticBond::new(BondParams::default().undamped()).unwrap()),
        _ => model(kind),
    };
    let (mut p, mut sc) = pair_scene(c, m, matches!(kind, Kind::Bond));
    let scales = |p: &Particles| {
        let pm: f64 = (0..2).map(|i| (p.vel[i] * p.mass[i]).norm()).sum();
        let lm: f64 = (0..2)
            .map(|i| {
                p.pos[i].norm() * p.mass[i] * p.vel[i].norm() + p.inertia[i] * p.omega[i].norm()
            })
            .sum();
        (pm, lm)
    };
    let (mom0, ang0) = (p.momentum(), p.angular_momentum());
    let e = sc.energy(&mut p);
    let (e0, ke0) = (e.total(), e.kinetic_translational + e.kinetic_rotational);
    let (mut pm, mut lm) = scales(&p);
    let mut stored = e.stored.iter().map(|s| s.1.abs()).sum::<f64>();
    let mut worst = [0.0f64; 3];
    let mut vv = dem_core::VelocityVerlet;
    for _ in 0..steps {
        dem_core::Integrator::step(&mut vv, &mut p, &mut sc, dt).unwrap();
        let e = sc.energy(&mut p);
        let (a, b) = scales(&p);
        (pm, lm) = (pm.max(a), lm.max(b));
        stored = stored.max(e.stored.iter().map(|s| s.1.abs()).sum::<f64>());
        worst[0] = worst[0].max((p.momentum() - mom0).norm());
        worst[1] = worst[1].max((p.angular_momentum() - ang0).norm());
        worst[2] = worst[2].max((e.total() - e0).abs());
    }
    [(worst[0], pm), (worst[1], lm), (worst[2], ke0 + stored)]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(cases(64)))]

    /// Along whole trajectories, not just at one evaluation: every model
    /// (dashpots and slip included) keeps the linear and angular momentum to
    /// round-off. Velocity Verlet conserves both exactly in exact arithmetic
    /// (the kicks add equal and opposite forces and balancing torques, the
    /// drift moves along the velocities), so only the rounding of each
    /// step's updates remains: a few ulps of the largest term per step,
    /// bounded by 16 eps per step. The conservative models (the undamped
    /// bond, van der Waals, capillary) also keep the total energy within
    /// velocity Verlet's bound: for an oscillator of frequency omega the
    /// energy oscillates by (omega dt)^2 / 4 of itself, and the bound allows
    /// four times that, with omega the scene's stiffest pair mode (or, for
    /// the central forces, the stiffness bound of `stiffness`).
    #[test]
    fn trajectories_conserve_momentum_angular_momentum_and_energy(
        cb in pair(-0.5e-9, 0.5e-9),
        cf in pair(-0.5e-9, -1e-12),
        cv in pair(-0.3e-9, 9e-9),
        cc in pair(-0.3e-9, 25e-9),
        steps in 20usize..120,
    ) {
        let dt = 2e-15;
        for (kind, c) in [(Kind::Bond, &cb), (Kind::Friction, &cf), (Kind::Vdw, &cv), (Kind::Capillary, &cc)] {
            let [(dp, pm), (dl, lm), (de, es)] = drift(kind, c, steps, dt);
            let round = 16.0 * f64::EPSILON * steps as f64;
            prop_assert!(dp <= round * pm, "{kind:?}: momentum changed by {dp:e} (scale {pm:e})");
            prop_assert!(dl <= round * lm, "{kind:?}: angular momentum changed by {dl:e} (scale {lm:e})");
            if matches!(kind, Kind::Friction) {
                continue;
            }
            let p = Particles::new(c.x.to_vec(), c.r.to_vec(), 1700.0, Inertia::Solid).unwrap();
            let s = dem_core::stability::pair_inverse_mass(&p).iter().fold(0.0f64, |a, &b| a.max(b));
            let omega = (stiffness(kind) * s).sqrt();
            let bound = (omega * dt).powi(2) * es + round * es;
            prop_assert!(de <= bound, "{kind:?}: energy changed by {de:e}, bound {bound:e} (omega dt {:e})", omega * dt);
        }
    }
}
