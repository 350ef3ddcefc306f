//! Conservation laws of every pair model in two- and three-particle scenes
//! (paper section 3, "Elementary models"; issue 2 validation list).
//!
//! Tolerances: velocity Verlet's energy error for a harmonic mode oscillates
//! with peak-to-peak (omega dt)^2 / 4 of the mode energy and does not drift,
//! so |E(t) - E(0)| <= (omega dt)^2 / 4 E with omega the stiffest pair
//! frequency of the scene; linear momentum is conserved to round-off and
//! angular momentum (orbital plus spin) to 1e-9 relative, since every pair
//! force is equal and opposite with torques balanced about the contact point.

use contact_models::{
    BondParams, Capillary, CapillaryParams, ElasticBond, FrictionParams, Hamaker, LudingFriction,
    VdwParams,
};
use dem_core::{BondList, Inertia, Integrator, PairModel, Particles, Scene, Vec3, VelocityVerlet};

const R: f64 = 14e-9;
const RHO: f64 = 1700.0;
const DT: f64 = 5e-15;

struct Trace {
    mech: Vec<f64>,
    total: Vec<f64>,
    momentum: Vec<Vec3>,
    angular: Vec<Vec3>,
    scale_p: f64,
    scale_l: f64,
    /// Largest sampled kinetic energy, J.
    kinetic_max: f64,
    /// Whether any frictional contact existed after any step.
    touched: bool,
}

/// Run `steps` steps, sampling energies and momenta `samples` times.
fn run(p: &mut Particles, scene: &mut Scene, steps: usize, samples: usize) -> Trace {
    let mut vv = VelocityVerlet;
    let every = (steps / samples).max(1);
    let mut t = Trace {
        mech: vec![],
        total: vec![],
        momentum: vec![],
        angular: vec![],
        scale_p: 0.0,
        scale_l: 0.0,
        kinetic_max: 0.0,
        touched: false,
    };
    for s in 0..=steps {
        if s % every == 0 {
            let e = scene.energy(p);
            t.mech.push(e.mechanical());
            t.total.push(e.total());
            t.momentum.push(p.momentum());
            t.angular.push(p.angular_momentum());
            let sp: f64 = (0..p.len()).map(|i| p.mass[i] * p.vel[i].norm()).sum();
            let sl: f64 = (0..p.len())
                .map(|i| {
                    p.mass[i] * p.pos[i].norm() * p.vel[i].norm() + p.inertia[i] * p.omega[i].norm()
                })
                .sum();
            t.scale_p = t.scale_p.max(sp);
            t.scale_l = t.scale_l.max(sl);
            t.kinetic_max = t
                .kinetic_max
                .max(e.kinetic_translational + e.kinetic_rotational);
        }
        if s < steps {
            vv.step(p, scene, DT).unwrap();
            t.touched |= scene.contact_count() > 0;
        }
    }
    t
}

fn assert_momenta(t: &Trace) {
    let (p0, l0) = (t.momentum[0], t.angular[0]);
    for (p, l) in t.momentum.iter().zip(&t.angular) {
        assert!(
            (p - p0).norm() <= 1e-12 * t.scale_p,
            "linear momentum drift {:e} of {:e}",
            (p - p0).norm(),
            t.scale_p
        );
        assert!(
            (l - l0).norm() <= 1e-9 * t.scale_l,
            "angular momentum drift {:e} of {:e}",
            (l - l0).norm(),
            t.scale_l
        );
    }
}

/// Largest deviation of a series from its first value.
fn worst_error(series: &[f64]) -> f64 {
    series
        .iter()
        .map(|e| (e - series[0]).abs())
        .fold(0.0, f64::max)
}

/// Energy within the Verlet bound of its initial value.
fn assert_bounded(series: &[f64], scale: f64, omega: f64) -> f64 {
    let bound = (omega * DT).powi(2) / 4.0 * scale;
    let worst = worst_error(series);
    assert!(
        worst <= bound,
        "energy error {worst:e} J exceeds the Verlet bound {bound:e} J (scale {scale:e} J)"
    );
    bound
}

/// Energy within the Verlet bound and no secular drift: the mean over the
/// last tenth equals the mean over the first tenth within a tenth of the bound.
fn assert_energy(series: &[f64], scale: f64, omega: f64) {
    let bound = assert_bounded(series, scale, omega);
    let k = (series.len() / 10).max(1);
    let first: f64 = series[..k].iter().sum::<f64>() / k as f64;
    let last: f64 = series[series.len() - k..].iter().sum::<f64>() / k as f64;
    assert!(
        (last - first).abs() <= 0.1 * bound + 1e-12 * scale,
        "secular drift {:e} J (bound {bound:e} J)",
        last - first
    );
}

fn particles(pos: Vec<Vec3>, radii: Vec<f64>) -> Particles {
    Particles::new(pos, radii, RHO, Inertia::Solid).unwrap()
}

fn scene(models: Vec<Box<dyn PairModel>>, bonds: &[[u32; 2]], p: &Particles, verlet: f64) -> Scene {
    let bl = BondList::from_pairs(bonds, &p.pos).unwrap();
    Scene::new(models, bl, verlet, 20, p).unwrap()
}

fn undamped_friction_no_slip() -> FrictionParams {
    let mut f = FrictionParams::default().undamped();
    f.mu_t = 1e9;
    f.mu_r = 1e9;
    f.mu_o = 1e9;
    f
}

#[test]
fn bonded_pair_vibrating_and_spinning_conserves_energy_and_momenta() {
    // Unequal radii on purpose: nothing may assume equal spheres.
    let (ri, rj) = (R, 0.8 * R);
    let dir = Vec3::new(0.3, 0.5, -0.2).normalize();
    let mut p = particles(
        vec![
            Vec3::new(1e-8, -2e-8, 3e-8),
            Vec3::new(1e-8, -2e-8, 3e-8) + dir * (ri + rj),
        ],
        vec![ri, rj],
    );
    let mut sc = scene(
        vec![Box::new(
            ElasticBond::new(BondParams::default().undamped()).unwrap(),
        )],
        &[[0, 1]],
        &p,
        4.0 * R,
    );
    // Stretch, shear and twist the bond, then release with spins and velocities.
    p.pos[1] += Vec3::new(2e-3, -1e-3, 1.5e-3) * R;
    p.vel[0] = Vec3::new(20.0, -5.0, 3.0);
    p.vel[1] = Vec3::new(-10.0, 15.0, 4.0);
    p.omega[0] = Vec3::new(1e9, -2e9, 5e8);
    p.omega[1] = Vec3::new(-3e9, 1e9, 2e9);
    let omega = sc.max_pair_frequency(&p);
    let t = run(&mut p, &mut sc, 100_000, 2000);
    let scale = t.mech.iter().copied().fold(0.0, f64::max);
    assert_energy(&t.mech, scale, omega);
    assert_momenta(&t);
}

#[test]
fn damped_bond_dissipated_work_balances_energy_loss() {
    let dir = Vec3::new(-0.6, 0.2, 0.7).normalize();
    let mut p = particles(vec![Vec3::zeros(), dir * 2.0 * R], vec![R, R]);
    let mut sc = scene(
        vec![Box::new(ElasticBond::new(BondParams::default()).unwrap())],
        &[[0, 1]],
        &p,
        4.0 * R,
    );
    p.pos[1] += Vec3::new(1e-3, 2e-3, -1e-3) * R;
    p.omega[0] = Vec3::new(2e9, 0.0, -1e9);
    p.vel[1] = Vec3::new(0.0, 30.0, 0.0);
    let omega = sc.max_pair_frequency(&p);
    let t = run(&mut p, &mut sc, 100_000, 1000);
    let e0 = t.mech[0];
    assert!(
        *t.mech.last().unwrap() < 0.5 * e0,
        "the dashpots must dissipate a large part of the energy"
    );
    assert_energy(&t.total, e0, omega);
}

#[test]
fn bonded_pair_spun_and_translated_keeps_its_length() {
    // Paper stiffnesses and damping; rigid spin of 2e9 rad/s plus translation.
    let mut p = particles(
        vec![Vec3::new(-R, 0.0, 0.0), Vec3::new(R, 0.0, 0.0)],
        vec![R, R],
    );
    let mut sc = scene(
        vec![Box::new(ElasticBond::new(BondParams::default()).unwrap())],
        &[[0, 1]],
        &p,
        4.0 * R,
    );
    let w = Vec3::new(0.0, 0.3, 1.0).normalize() * 2e9;
    let vc = Vec3::new(5.0, -3.0, 1.0);
    for i in 0..2 {
        p.vel[i] = vc + w.cross(&p.pos[i]);
        p.omega[i] = w;
    }
    let mut vv = VelocityVerlet;
    let mut worst: f64 = 0.0;
    for _ in 0..100_000 {
        vv.step(&mut p, &mut sc, DT).unwrap();
        worst = worst.max(((p.pos[1] - p.pos[0]).norm() - 2.0 * R).abs());
    }
    assert!(
        worst < 1e-3 * R,
        "centre distance deviated by {:e} r",
        worst / R
    );
    // Tighter, from the physics: the spin loads the normal spring with the
    // centripetal force m w^2 R of each particle (w is normal to the bond),
    // so it stretches to s = m w^2 R / k_n (about 8e-7 R). The paper's
    // normal dashpot is twice critical (gamma_n = 1.25e-7 against
    // 2 sqrt(k_n m / 2) = 6.2e-8 kg/s), so the stretch creeps up to s within
    // a few ps and does not overshoot; 1 % covers the discretisation.
    let s_eq = p.mass[0] * w.norm_squared() * R / BondParams::default().k_n;
    assert!(
        (worst - s_eq).abs() <= 0.01 * s_eq,
        "largest stretch {worst:e} m against the centrifugal {s_eq:e} m"
    );
    // The pair still turns as one body: relative angular velocity stays small.
    assert!((p.omega[1] - p.omega[0]).norm() < 1e-3 * w.norm());
}

/// A frictional collision; returns (energy trace, stiffest pair frequency).
fn collide(friction: FrictionParams, oblique: f64, dt_scale: usize) -> (Trace, f64, Particles) {
    let mut p = particles(
        vec![
            Vec3::new(-R - 1e-9, 0.0, 0.0),
            Vec3::new(R + 1e-9, oblique, 0.0),
        ],
        vec![R, 1.2 * R],
    );
    let mut sc = scene(
        vec![Box::new(LudingFriction::new(friction).unwrap())],
        &[],
        &p,
        5.0 * R,
    );
    p.vel[0] = Vec3::new(40.0, 0.0, 0.0);
    p.vel[1] = Vec3::new(-40.0, 5.0, 0.0);
    p.omega[0] = Vec3::new(1e9, 0.0, 2e9);
    p.omega[1] = Vec3::new(0.0, -1e9, 5e8);
    let omega = sc.max_pair_frequency(&p);
    let mut vv = VelocityVerlet;
    let dt = DT / dt_scale as f64;
    let mut t = Trace {
        mech: vec![],
        total: vec![],
        momentum: vec![],
        angular: vec![],
        scale_p: 0.0,
        scale_l: 0.0,
        kinetic_max: 0.0,
        touched: false,
    };
    for s in 0..=60_000 * dt_scale {
        if s % (30 * dt_scale) == 0 {
            let e = sc.energy(&mut p);
            t.mech.push(e.mechanical());
            t.total.push(e.total());
            t.momentum.push(p.momentum());
            t.angular.push(p.angular_momentum());
            t.scale_p = t
                .scale_p
                .max((0..2).map(|i| p.mass[i] * p.vel[i].norm()).sum());
            t.scale_l = t.scale_l.max(
                (0..2)
                    .map(|i| {
                        p.mass[i] * p.pos[i].norm() * p.vel[i].norm()
                            + p.inertia[i] * p.omega[i].norm()
                    })
                    .sum(),
            );
        }
        vv.step(&mut p, &mut sc, dt).unwrap();
    }
    (t, omega, p)
}

/// The coefficient C of the first-order balance bound C omega dt E (see
/// [`assert_first_order_balance`]). Measured, not derived: 6e-4 for the
/// oblique undamped collision, 9.3e-3 for the sliding one and 1.6e-3 for the
/// three particles (deterministic runs, the same bits on every CPU). 1/32
/// leaves a margin of 3.4 over the largest; a slip loss left out of the
/// bookkeeping is of order the whole energy, far above it.
const FIRST_ORDER: f64 = 1.0 / 32.0;

/// Contacts are non-smooth: the springs start at contact, switch between
/// stick and slip and reset at separation, events at which velocity
/// Verlet's local error is first order. The balance E + W therefore holds to
/// first order, within [`FIRST_ORDER`] omega dt of the energy, and the error
/// at dt/2 is at most 0.6 of that at dt (first-order convergence, with margin).
fn assert_first_order_balance(friction: FrictionParams, oblique: f64) {
    let (t1, omega, p) = collide(friction, oblique, 1);
    assert!(
        (p.pos[1] - p.pos[0]).norm() > 2.2 * R + 2e-9,
        "the particles must have collided and separated"
    );
    let (t2, _, _) = collide(friction, oblique, 2);
    let e0 = t1.mech[0];
    let (err1, err2) = (worst_error(&t1.total), worst_error(&t2.total));
    assert!(
        err1 <= FIRST_ORDER * omega * DT * e0,
        "balance error {err1:e} J, bound {:e} J",
        FIRST_ORDER * omega * DT * e0
    );
    assert!(
        err2 <= 0.6 * err1 + 1e-12 * e0,
        "no first-order convergence: {err1:e} J at dt, {err2:e} J at dt/2"
    );
    assert_momenta(&t1);
}

#[test]
fn oblique_undamped_collision_with_spin_balances_energy() {
    // No dashpots, no slip: only the spring reset at separation removes energy.
    assert_first_order_balance(undamped_friction_no_slip(), 0.6 * R);
}

#[test]
fn head_on_undamped_collision_without_spin_conserves_energy_to_second_order() {
    // Central impact without spin: only the normal spring acts, which is smooth.
    let mut p = particles(
        vec![
            Vec3::new(-R - 1e-9, 0.0, 0.0),
            Vec3::new(R + 1e-9, 0.0, 0.0),
        ],
        vec![R, 1.2 * R],
    );
    let mut sc = scene(
        vec![Box::new(
            LudingFriction::new(FrictionParams::default().undamped()).unwrap(),
        )],
        &[],
        &p,
        5.0 * R,
    );
    p.vel[0] = Vec3::new(40.0, 0.0, 0.0);
    p.vel[1] = Vec3::new(-40.0, 0.0, 0.0);
    let omega = sc.max_pair_frequency(&p);
    let t = run(&mut p, &mut sc, 60_000, 2000);
    assert!(
        p.vel[0].x < 0.0 && p.vel[1].x > 0.0,
        "the particles must have bounced"
    );
    assert_energy(&t.mech, t.mech[0], omega);
    assert_momenta(&t);
}

#[test]
fn sliding_collision_dissipated_work_balances_energy_loss() {
    // Paper friction: dashpots, stick-slip and reset all act.
    let (t, _, _) = collide(FrictionParams::default(), 0.9 * R, 1);
    let lost = t.mech[0] - t.mech.last().unwrap();
    assert!(
        lost > 1e-3 * t.mech[0],
        "friction must dissipate energy (lost {lost:e} of {:e})",
        t.mech[0]
    );
    assert_first_order_balance(FrictionParams::default(), 0.9 * R);
}

#[test]
fn van_der_waals_approach_from_rest_conserves_energy() {
    // From rest at a 2 nm gap, slightly off-centre: the attraction pulls the
    // pair into contact in about 1 ns, where the (undamped, non-slipping)
    // contact springs bounce it; it then oscillates in the well.
    let gap0 = 2e-9;
    let mut p = particles(
        vec![Vec3::zeros(), Vec3::new(2.0 * R + gap0, 1e-9, 0.0)],
        vec![R, R],
    );
    let vdw = VdwParams::default();
    let models: Vec<Box<dyn PairModel>> = vec![
        Box::new(LudingFriction::new(undamped_friction_no_slip()).unwrap()),
        Box::new(Hamaker::new(vdw).unwrap()),
    ];
    let mut sc = scene(models, &[], &p, 3.0 * R);
    let omega = sc.max_pair_frequency(&p);
    let t = run(&mut p, &mut sc, 400_000, 4000);
    // The energy the fall to contact releases: U(gap0) - U(0).
    let u =
        |g: f64| contact_models::kernels::hamaker_potential(vdw.hamaker_particle, R, R, g, vdw.h0);
    let fall = u(gap0) - u(0.0);
    assert!(t.touched, "the pair must have come into contact");
    assert!(
        t.kinetic_max > 0.5 * fall,
        "the pair must have fallen into the well: kinetic {:e} J of {fall:e} J",
        t.kinetic_max
    );
    // Velocity Verlet's energy oscillates by (omega dt)^2 / 4 of the
    // oscillation energy, here at most the fall; a contact's onset adds no
    // more at this order, since the contact force starts from zero.
    let swing = t
        .mech
        .iter()
        .map(|e| (e - t.mech[0]).abs())
        .fold(0.0, f64::max);
    assert!(
        swing <= (omega * DT).powi(2) / 4.0 * fall,
        "energy error {swing:e} J vs fall {fall:e} J"
    );
    assert_momenta(&t);
}

#[test]
fn capillary_pair_conserves_energy() {
    let mut p = particles(
        vec![
            Vec3::zeros(),
            Vec3::new(60e-9, 0.0, 0.0),
            Vec3::new(30e-9, 40e-9, 0.0),
        ],
        vec![R, R, R],
    );
    let models: Vec<Box<dyn PairModel>> = vec![
        Box::new(LudingFriction::new(undamped_friction_no_slip()).unwrap()),
        Box::new(Capillary::new(CapillaryParams::default()).unwrap()),
    ];
    let mut sc = scene(models, &[], &p, 70e-9);
    let t = run(&mut p, &mut sc, 100_000, 2000);
    let swing = t
        .mech
        .iter()
        .map(|e| (e - t.mech[0]).abs())
        .fold(0.0, f64::max);
    // The work the capillary force can do over the approach, psi times a few nm.
    let cap = CapillaryParams::default();
    assert!(
        t.kinetic_max > 1e-3 * cap.psi * 30e-9,
        "the capillary force must have accelerated the particles"
    );
    assert!(
        !t.touched,
        "the particles stay apart, so only the capillary force acts"
    );
    // Velocity Verlet's energy oscillates by (omega dt)^2 / 4 of the energy
    // in motion. omega: the steepest slope of the sigmoid, psi kappa / 2 (at
    // d_cutoff), on the reduced mass m / 2, twice over for a particle with two
    // partners: omega^2 = 2 psi kappa / m.
    let omega = (2.0 * cap.psi * cap.kappa / p.mass[0]).sqrt();
    let bound = (omega * DT).powi(2) / 4.0 * t.kinetic_max;
    assert!(
        swing <= bound,
        "energy error {swing:e} J, bound {bound:e} J"
    );
    assert_momenta(&t);
}

#[test]
fn three_particles_all_models_conserve_with_dissipation_accounted() {
    // A bonded pair hit by a third particle, with every model on and the paper's damping.
    let mut p = particles(
        vec![
            Vec3::zeros(),
            Vec3::new(2.0 * R, 0.0, 0.0),
            Vec3::new(R, 2.0 * R + 3e-9, 0.2 * R),
        ],
        vec![R, R, R],
    );
    let models: Vec<Box<dyn PairModel>> = vec![
        Box::new(ElasticBond::new(BondParams::default()).unwrap()),
        Box::new(LudingFriction::new(FrictionParams::default()).unwrap()),
        Box::new(Hamaker::new(VdwParams::default()).unwrap()),
        Box::new(Capillary::new(CapillaryParams::default()).unwrap()),
    ];
    let mut sc = scene(models, &[[0, 1]], &p, 70e-9);
    p.vel[2] = Vec3::new(0.0, -30.0, 0.0);
    p.omega[2] = Vec3::new(1e9, 0.0, 0.0);
    let omega = sc.max_pair_frequency(&p);
    let t = run(&mut p, &mut sc, 100_000, 2000);
    // Contact events make the balance first order (see assert_first_order_balance).
    let scale = t.mech.iter().map(|e| e.abs()).fold(0.0, f64::max);
    let err = worst_error(&t.total);
    assert!(
        err <= FIRST_ORDER * omega * DT * scale,
        "balance error {err:e} J of {scale:e} J"
    );
    assert!(t.touched, "the third particle must have hit the pair");
    assert_momenta(&t);
}

/// Energy error of an undamped vibrating bond over 2e4 steps of `dt`.
fn bond_energy_error(integrator: &mut dyn Integrator, dt: f64) -> f64 {
    let mut p = particles(
        vec![Vec3::zeros(), Vec3::new(2.0 * R, 0.0, 0.0)],
        vec![R, R],
    );
    let mut sc = scene(
        vec![Box::new(
            ElasticBond::new(BondParams::default().undamped()).unwrap(),
        )],
        &[[0, 1]],
        &p,
        4.0 * R,
    );
    p.pos[1] += Vec3::new(2e-3, 1e-3, 0.0) * R;
    p.omega[0] = Vec3::new(0.0, 0.0, 1e9);
    let e0 = sc.energy(&mut p).mechanical();
    let mut worst: f64 = 0.0;
    for _ in 0..(1e-10 / dt) as usize {
        integrator.step(&mut p, &mut sc, dt).unwrap();
        worst = worst.max((sc.energy(&mut p).mechanical() - e0).abs());
    }
    worst / e0
}

#[test]
fn integrators_show_their_documented_order() {
    use dem_core::SemiImplicitEuler;
    let (vv1, vv2) = (
        bond_energy_error(&mut VelocityVerlet, 1e-14),
        bond_energy_error(&mut VelocityVerlet, 5e-15),
    );
    let (se1, se2) = (
        bond_energy_error(&mut SemiImplicitEuler, 1e-14),
        bond_energy_error(&mut SemiImplicitEuler, 5e-15),
    );
    // Halving dt divides a p-th order energy error by 2^p (3 and 1.5 leave margin for the oscillation phase).
    assert!(vv1 / vv2 > 3.0, "velocity Verlet: {vv1:e} -> {vv2:e}");
    assert!(
        se1 / se2 > 1.5 && se1 / se2 < 3.0,
        "semi-implicit Euler: {se1:e} -> {se2:e}"
    );
    assert!(
        se2 > 10.0 * vv2,
        "Verlet must be far more accurate at the same dt"
    );
}

/// `n` spheres in a line along x at the capillary equilibrium overlap
/// (psi / k_n), with capillary attraction and undamped friction whose
/// tangential, rolling and torsion coefficients are `mu`.
fn capillary_line(n: usize, mu: [f64; 3]) -> (Particles, Scene) {
    let cap = CapillaryParams::default();
    let mut f = FrictionParams::default().undamped();
    [f.mu_t, f.mu_r, f.mu_o] = mu;
    let d = 2.0 * R - cap.psi / f.k_n;
    let p = particles(
        (0..n).map(|k| Vec3::new(k as f64 * d, 0.0, 0.0)).collect(),
        vec![R; n],
    );
    let sc = scene(
        vec![
            Box::new(LudingFriction::new(f).unwrap()),
            Box::new(Capillary::new(cap).unwrap()),
        ],
        &[],
        &p,
        70e-9,
    );
    (p, sc)
}

/// Three spheres in a line along x (contacts 0-1 and 1-2), held at the
/// capillary equilibrium overlap (psi / k_n) so that neither contact opens,
/// with undamped friction: sphere 1 moves along z and sphere 2 with `v2`.
/// Returns the positions after 20 ps of steps `dt`, the friction's
/// dissipated work (slip only, since nothing else dissipates) and whether the
/// contacts stayed closed at every step.
fn slide(v2: Vec3, mu_t: f64, mu_r: f64, dt: f64) -> (Vec<Vec3>, f64, bool) {
    let (mut p, mut sc) = capillary_line(3, [mu_t, mu_r, mu_r]);
    p.vel[1] = Vec3::new(0.0, 0.0, 0.3);
    p.vel[2] = v2;
    let mut vv = VelocityVerlet;
    let mut closed = true;
    for _ in 0..(20e-12 / dt).round() as usize {
        vv.step(&mut p, &mut sc, dt).unwrap();
        closed &= sc.contact_count() == 2;
    }
    let slip = sc.energy(&mut p).dissipated[0].1;
    (p.pos.clone(), slip, closed)
}

/// Error ratios of `slide` from 2 DT to DT and from DT to DT/2, against a
/// run at DT/32 (RMS position error).
fn slide_error_ratios(v2: Vec3, mu_t: f64, mu_r: f64) -> [f64; 2] {
    let (reference, slip, closed) = slide(v2, mu_t, mu_r, DT / 32.0);
    assert!(closed, "a contact opened: the scene must keep both closed");
    assert!(
        (mu_t < 1e3) == (slip > 0.0),
        "slip work {slip:e} J for mu_t = {mu_t}, mu_r = {mu_r}"
    );
    let err = |dt: f64| {
        let (x, _, _) = slide(v2, mu_t, mu_r, dt);
        let sq: f64 = x
            .iter()
            .zip(&reference)
            .map(|(a, b)| (a - b).norm_squared())
            .sum();
        (sq / 3.0).sqrt()
    };
    let e = [err(2.0 * DT), err(DT), err(DT / 2.0)];
    [e[0] / e[1], e[1] / e[2]]
}

/// Where velocity Verlet loses its order with frictional contacts
/// (docs/PERFORMANCE.md, *Accuracy against cost*): with no slip, and with
/// slip whose direction stays fixed, halving dt divides the error by 4; when
/// the slip directions turn, by 2. Luding's slip reset puts the spring on
/// the Coulomb limit along the test force, and the part of the step's
/// increment along the old spring, which the reset removes, also shortens
/// the turn of its direction: an O(dt^2) error per step. Bands: 2^p with
/// margins around the measured 4.00 to 4.26 and 2.12. With the along-part
/// halved in the reset (an experiment, not the paper's algorithm) the turning
/// case measured 4.1 and 4.5, so this test tells the two apart.
#[test]
fn velocity_verlet_is_second_order_unless_slip_directions_turn() {
    let straight = Vec3::new(0.0, 0.0, -0.1);
    let turning = Vec3::new(0.0, 0.2, -0.1);
    for (name, v2, mu_t, mu_r, lo, hi) in [
        ("no slip", turning, 1e9, 1e9, 3.5, 4.5),
        ("straight slip", straight, 1.0, 0.1, 3.3, 4.7),
        ("turning slip", turning, 1.0, 0.1, 1.8, 2.6),
    ] {
        let r = slide_error_ratios(v2, mu_t, mu_r);
        assert!(
            r.iter().all(|&x| (lo..=hi).contains(&x)),
            "{name}: error ratios {r:?} per halving of dt, expected {lo} to {hi}"
        );
    }
}

/// Two spheres held at the capillary equilibrium overlap, undamped friction
/// that can slip only in torsion (`mu_o`), sphere 1 spinning about the line
/// of centres at 5e9 rad/s. Returns both angular velocities after 20 ps of
/// steps `dt`, and the work dissipated by slip.
fn spin(mu_o: f64, dt: f64) -> (Vec<Vec3>, f64) {
    let (mut p, mut sc) = capillary_line(2, [1e9, 1e9, mu_o]);
    p.omega[1] = Vec3::new(5e9, 0.0, 0.0);
    let mut vv = VelocityVerlet;
    for _ in 0..(20e-12 / dt).round() as usize {
        vv.step(&mut p, &mut sc, dt).unwrap();
    }
    let slip = sc.energy(&mut p).dissipated[0].1;
    (p.omega.clone(), slip)
}

/// The second place where velocity Verlet loses its order with friction
/// (docs/PERFORMANCE.md, *Accuracy against cost*): a spring that reaches its
/// Coulomb limit within one step. Here the torsion spring of a fresh contact
/// loads to mu_o f_n / k_o = 1e-14 m in 3 % of the first step (torsion rate
/// r w = 70 m/s), so the torque jumps from 0 to its limit inside that step,
/// and the trapezoid rule of the velocity update takes half the step's
/// impulse: an O(dt) error in w, made once. The sustained slip that follows
/// has a constant torque, which the integrator follows exactly. Without slip
/// (mu_o = 1e9) the same spin converges at second order. Bands as in the
/// slide test (measured 4.00, 4.01 and 2.03, 2.07).
#[test]
fn velocity_verlet_is_first_order_when_a_spring_reaches_its_limit_within_a_step() {
    for (name, mu_o, lo, hi) in [("stick", 1e9, 3.5, 4.5), ("slip", 0.1, 1.8, 2.6)] {
        let (reference, slip) = spin(mu_o, DT / 32.0);
        assert!(
            (mu_o < 1.0) == (slip > 0.0),
            "{name}: slip work {slip:e} J for mu_o = {mu_o}"
        );
        let err = |dt: f64| {
            let (w, _) = spin(mu_o, dt);
            let sq: f64 = w
                .iter()
                .zip(&reference)
                .map(|(a, b)| (a - b).norm_squared())
                .sum();
            sq.sqrt()
        };
        let e = [err(2.0 * DT), err(DT), err(DT / 2.0)];
        let r = [e[0] / e[1], e[1] / e[2]];
        assert!(
            r.iter().all(|&x| (lo..=hi).contains(&x)),
            "{name}: error ratios {r:?} per halving of dt, expected {lo} to {hi}"
        );
    }
}

/// The neighbour list only decides which pairs are looked at: every model
/// applies its own range, so a longer Verlet radius or another rebuild period
/// adds pairs that contribute exactly zero and must leave the trajectory
/// unchanged to the last bit (pairs are summed in the same sorted order, in
/// one block: a list longer than `Scene::pair_block` would split elsewhere).
#[test]
fn trajectory_does_not_depend_on_verlet_radius_or_rebuild_period() {
    let run_with = |verlet: f64, period: u32| {
        // A bonded pair, a particle in contact with it and one that the capillary pulls in.
        let mut p = particles(
            vec![
                Vec3::zeros(),
                Vec3::new(2.0 * R, 0.0, 0.0),
                Vec3::new(R, 2.0 * R - 0.5e-9, 0.0),
                Vec3::new(-R, -2.0 * R - 25e-9, 0.3 * R),
            ],
            vec![R, R, R, R],
        );
        let models: Vec<Box<dyn PairModel>> = vec![
            Box::new(ElasticBond::new(BondParams::default()).unwrap()),
            Box::new(LudingFriction::new(FrictionParams::default()).unwrap()),
            Box::new(Hamaker::new(VdwParams::default()).unwrap()),
            Box::new(Capillary::new(CapillaryParams::default()).unwrap()),
        ];
        let bl = BondList::from_pairs(&[[0, 1]], &p.pos).unwrap();
        let mut sc = Scene::new(models, bl, verlet, period, &p).unwrap();
        p.omega[2] = Vec3::new(0.0, 0.0, 2e9);
        let mut vv = VelocityVerlet;
        for _ in 0..20_000 {
            vv.step(&mut p, &mut sc, DT).unwrap();
        }
        (p.pos, p.omega, sc.state.neighbors.builds)
    };
    let (pos_a, omega_a, builds_a) = run_with(70e-9, 20);
    let (pos_b, omega_b, builds_b) = run_with(95e-9, 7);
    assert!(builds_b > 2 * builds_a, "{builds_a} vs {builds_b} builds");
    assert!(
        (pos_a[3] - Vec3::new(-R, -2.0 * R - 25e-9, 0.3 * R)).norm() > 1e-12,
        "the capillary must have moved the far particle"
    );
    assert_eq!(pos_a, pos_b);
    assert_eq!(omega_a, omega_b);
}

/// Contact records are searched only among pairs that can touch before the
/// next list build. A pair approaching head-on through many displacement-
/// triggered rebuilds must get its record at the first step its gap is
/// negative and lose it at the first step it is not, also in a scene resumed
/// mid-interval from a copy of the state (where the search margin doubles).
#[test]
fn contacts_are_found_at_the_first_overlapping_step_across_rebuilds_and_resume() {
    let make = |p: &Particles| {
        let models: Vec<Box<dyn PairModel>> = vec![Box::new(
            LudingFriction::new(FrictionParams::default()).unwrap(),
        )];
        // Skin 0.5 nm, scheduled rebuild only every 5,000 steps: rebuilds are
        // triggered by displacement, every 1,250 steps (0.25 nm at 40 m/s).
        // The gap shrinks by one skin per interval and is 0.45 nm at the build
        // of step 6,250; the pair touches at step 7,375, before the next build.
        // The copy resumes at step 6,300 with a gap of 0.43 nm, more than half
        // the skin: a search margin of half a skin from that state would miss
        // the contact (checked by mutation, as was a margin below one skin at
        // a build).
        Scene::new(models, BondList::default(), 2.0 * R + 0.5e-9, 5000, p).unwrap()
    };
    let mut p = particles(
        vec![Vec3::zeros(), Vec3::new(2.0 * R + 2.95e-9, 0.0, 0.0)],
        vec![R, R],
    );
    p.vel[0] = Vec3::new(40.0, 0.0, 0.0);
    p.vel[1] = Vec3::new(-40.0, 0.0, 0.0);
    let mut sc = make(&p);
    let mut vv = VelocityVerlet;
    let gap = |p: &Particles| (p.pos[1] - p.pos[0]).norm() - 2.0 * R;
    let (mut touched, mut resumed) = (0, None);
    for step in 0..40_000 {
        if step == 6_300 {
            // A copy resumed from here, between two builds.
            let mut q = particles(p.pos.clone(), p.radius.clone());
            (q.vel, q.omega, q.orient) = (p.vel.clone(), p.omega.clone(), p.orient.clone());
            (q.force, q.torque) = (p.force.clone(), p.torque.clone());
            let mut s2 = make(&q);
            s2.restore(sc.state.clone(), &q).unwrap();
            resumed = Some((q, s2));
        }
        vv.step(&mut p, &mut sc, DT).unwrap();
        assert_eq!(
            sc.contact_count(),
            usize::from(gap(&p) < 0.0),
            "step {step}"
        );
        touched += usize::from(gap(&p) < 0.0);
        if let Some((q, s2)) = resumed.as_mut() {
            vv.step(q, s2, DT).unwrap();
            assert_eq!(
                s2.contact_count(),
                usize::from(gap(q) < 0.0),
                "resumed, step {step}"
            );
            assert_eq!(p.pos, q.pos, "resumed, step {step}");
        }
    }
    assert!(
        sc.state.neighbors.builds > 10,
        "{} builds",
        sc.state.neighbors.builds
    );
    assert!(
        touched > 0 && gap(&p) > 0.0,
        "the pair must collide and separate"
    );
    assert!(resumed.is_some());
}

/// Van der Waals reads only the pairs that can come within its range before
/// the next list build. A pair approaching head-on from beyond that range,
/// through displacement-triggered rebuilds, passing through each other (no
/// contact law) and separating again, must feel exactly Hamaker's force at
/// every step its gap is below the cutoff and none otherwise; so must a copy
/// resumed between two builds (where the margin doubles).
#[test]
fn van_der_waals_acts_at_every_step_within_its_cutoff_across_rebuilds_and_resume() {
    let vdw = VdwParams::default();
    let make = |p: &Particles| {
        let models: Vec<Box<dyn PairModel>> = vec![Box::new(Hamaker::new(vdw).unwrap())];
        // Skin 0.5 nm: rebuilds every 500 steps at 100 m/s each way.
        let verlet = 2.0 * R + vdw.cutoff_gap + 0.5e-9;
        Scene::new(models, BondList::default(), verlet, 5000, p).unwrap()
    };
    // Offset sideways by 0.3 r, so that the centres never coincide.
    let start = 2.0 * R + vdw.cutoff_gap + 2.95e-9;
    let mut p = particles(
        vec![Vec3::zeros(), Vec3::new(start, 0.3 * R, 0.0)],
        vec![R, R],
    );
    p.vel[0] = Vec3::new(100.0, 0.0, 0.0);
    p.vel[1] = Vec3::new(-100.0, 0.0, 0.0);
    let mut sc = make(&p);
    let mut vv = VelocityVerlet;
    let check = |p: &Particles, what: &str| {
        let d = p.pos[1] - p.pos[0];
        let gap = d.norm() - 2.0 * R;
        let want = if gap < vdw.cutoff_gap {
            contact_models::kernels::hamaker_force(vdw.hamaker_particle, R, R, gap, vdw.h0)
        } else {
            0.0
        };
        // Along the centre line, toward j; one-division form: a few ulps.
        let got = p.force[0].dot(&d.normalize());
        assert!(
            (got - want).abs() <= 1e-14 * want.abs(),
            "{what}: gap {gap:e}: {got:e} vs {want:e}"
        );
        gap
    };
    let (mut inside, mut resumed) = (0, None);
    for step in 0..90_000 {
        if step == 8_300 {
            let mut q = particles(p.pos.clone(), p.radius.clone());
            (q.vel, q.omega) = (p.vel.clone(), p.omega.clone());
            (q.force, q.torque) = (p.force.clone(), p.torque.clone());
            let mut s2 = make(&q);
            s2.restore(sc.state.clone(), &q).unwrap();
            resumed = Some((q, s2));
        }
        vv.step(&mut p, &mut sc, DT).unwrap();
        let gap = check(&p, &format!("step {step}"));
        inside += usize::from(gap < vdw.cutoff_gap);
        if let Some((q, s2)) = resumed.as_mut() {
            vv.step(q, s2, DT).unwrap();
            check(q, &format!("resumed, step {step}"));
            assert_eq!(p.pos, q.pos, "resumed, step {step}");
        }
    }
    let gap = (p.pos[1] - p.pos[0]).norm() - 2.0 * R;
    assert!(
        sc.state.neighbors.builds > 10,
        "{} builds",
        sc.state.neighbors.builds
    );
    assert!(
        inside > 1000 && gap > vdw.cutoff_gap,
        "the pair must pass through the cutoff and leave it ({inside}, {gap:e})"
    );
}

/// The same for a cloud: 40 particles at a few hundred m/s through one
/// another (van der Waals only, skin 0.5 nm, so the list is rebuilt by
/// displacement every few dozen steps). At every step each particle's force
/// equals Hamaker's over all pairs within the cutoff, summed directly, to
/// round-off of the largest term (up to 39 terms of a few ulps each in
/// either sum: 1e-13; the worst seen is 2e-15). A near-list margin of 0.3
/// skins fails it (checked).
#[test]
fn van_der_waals_of_a_fast_cloud_matches_the_sum_over_all_pairs() {
    use rand::{Rng, SeedableRng};
    let vdw = VdwParams::default();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
    let side = 120e-9;
    let pos: Vec<Vec3> = (0..40)
        .map(|_| Vec3::new(rng.random(), rng.random(), rng.random()) * side)
        .collect();
    let mut p = particles(pos, vec![R; 40]);
    for v in p.vel.iter_mut() {
        *v = Vec3::new(rng.random(), rng.random(), rng.random()).map(|c| 600.0 * (c - 0.5));
    }
    let models: Vec<Box<dyn PairModel>> = vec![Box::new(Hamaker::new(vdw).unwrap())];
    let verlet = 2.0 * R + vdw.cutoff_gap + 0.5e-9;
    let mut sc = Scene::new(models, BondList::default(), verlet, 5000, &p).unwrap();
    let mut vv = VelocityVerlet;
    let (mut within, mut worst) = (0usize, 0.0f64);
    for step in 0..3000 {
        vv.step(&mut p, &mut sc, DT).unwrap();
        let mut want = vec![Vec3::zeros(); p.len()];
        let mut scale: f64 = 0.0;
        for i in 0..p.len() {
            for j in i + 1..p.len() {
                let d = p.pos[j] - p.pos[i];
                let gap = d.norm() - 2.0 * R;
                if gap < vdw.cutoff_gap {
                    let f = contact_models::kernels::hamaker_force(
                        vdw.hamaker_particle,
                        R,
                        R,
                        gap,
                        vdw.h0,
                    );
                    want[i] += d.normalize() * f;
                    want[j] -= d.normalize() * f;
                    scale = scale.max(f);
                    within += 1;
                }
            }
        }
        for (i, (got, want)) in p.force.iter().zip(&want).enumerate() {
            let err = (got - want).norm();
            worst = worst.max(err / scale.max(1e-30));
            assert!(
                err <= 1e-13 * scale,
                "step {step}, particle {i}: {got:?} vs {want:?}"
            );
        }
    }
    assert!(
        sc.state.neighbors.builds > 20,
        "{} builds",
        sc.state.neighbors.builds
    );
    assert!(within > 3000, "{within} pair-steps within the cutoff");
    assert!(worst > 0.0);
}

/// The neighbour list reaches the models in blocks (`Scene::set_pair_block`):
/// any block size gives the forces, torques, contacts and energies of one
/// block. A jittered lattice of 343 spheres of unequal radii, some touching,
/// some bonded, all moving and spinning, with the four models of the
/// restructuring set (about 8,000 listed pairs): one block, blocks of 2048
/// (the default), of 97 and of one pair, stepped side by side, with a bond
/// broken and a resume in the blocked scenes on the way. Only the order of
/// the sums differs, so the forces agree to round-off of the largest: a
/// sum of some 100 terms reordered is off by up to 100 ulps of its largest
/// term, 1e-14, and the trajectories, which share no state, drift apart from
/// there (3.6e-14 at worst over the 300 steps). The bound is 1e-12. Contacts
/// and history slots must agree exactly; a candidate search with block-local
/// indices fails it (checked).
#[test]
fn neighbour_blocks_give_the_forces_of_one_block() {
    use rand::{Rng, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
    let side = 7;
    let (mut pos, mut rad) = (Vec::new(), Vec::new());
    for x in 0..side {
        for y in 0..side {
            for z in 0..side {
                let jitter = Vec3::new(rng.random(), rng.random(), rng.random()).map(|c| c - 0.5);
                pos.push((Vec3::new(x as f64, y as f64, z as f64) * 2.0 + jitter * 0.1) * R);
                rad.push(R * (0.9 + 0.2 * rng.random::<f64>()));
            }
        }
    }
    let base = particles(pos, rad);
    // Bonds between touching lattice neighbours along x, every other one.
    let bonds: Vec<[u32; 2]> = (0..base.len() as u32 - 1)
        .filter(|&i| {
            let j = i as usize + 1;
            i % 2 == 0
                && (base.pos[j] - base.pos[i as usize]).norm()
                    < base.radius[i as usize] + base.radius[j]
        })
        .map(|i| [i, i + 1])
        .collect();
    assert!(bonds.len() > 20, "{} bonds", bonds.len());
    let models = || -> Vec<Box<dyn PairModel>> {
        vec![
            Box::new(ElasticBond::new(BondParams::default()).unwrap()),
            Box::new(LudingFriction::new(FrictionParams::default()).unwrap()),
            Box::new(Hamaker::new(VdwParams::default()).unwrap()),
            Box::new(Capillary::new(CapillaryParams::default()).unwrap()),
        ]
    };
    let mut vel = Vec::new();
    for _ in 0..base.len() {
        let v = Vec3::new(rng.random(), rng.random(), rng.random()).map(|c| 20.0 * (c - 0.5));
        let w = Vec3::new(rng.random(), rng.random(), rng.random()).map(|c| 2e9 * (c - 0.5));
        vel.push((v, w));
    }
    let mut runs: Vec<(Particles, Scene)> = [usize::MAX, 2048, 97, 1]
        .iter()
        .map(|&block| {
            let mut p = base.clone();
            for (k, &(v, w)) in vel.iter().enumerate() {
                (p.vel[k], p.omega[k]) = (v, w);
            }
            let mut sc = scene(models(), &bonds, &p, 70e-9);
            sc.set_pair_block(block);
            (p, sc)
        })
        .collect();
    let mut vv = VelocityVerlet;
    let mut worst: f64 = 0.0;
    for step in 0..300 {
        for (k, (p, sc)) in runs.iter_mut().enumerate() {
            if step == 100 {
                sc.break_bond(3, p);
            }
            if k > 0 && step == 200 {
                let st = sc.state.clone();
                sc.restore(st, p).unwrap();
            }
            vv.step(p, sc, DT).unwrap();
        }
        let (first, rest) = runs.split_first_mut().unwrap();
        let (p0, s0) = first;
        let scale = p0.force.iter().map(|f| f.norm()).fold(0.0, f64::max);
        let tscale = p0.torque.iter().map(|t| t.norm()).fold(0.0, f64::max);
        let e0 = s0.energy(p0);
        for (p, sc) in rest.iter_mut() {
            for i in 0..p.len() {
                let df = (p.force[i] - p0.force[i]).norm() / scale;
                let dt = (p.torque[i] - p0.torque[i]).norm() / tscale;
                worst = worst.max(df).max(dt);
                assert!(
                    df <= 1e-12 && dt <= 1e-12,
                    "block {}, step {step}, particle {i}: {df:e}, {dt:e}",
                    sc.pair_block()
                );
            }
            assert_eq!(sc.contact_count(), s0.contact_count(), "step {step}");
            assert_eq!(
                sc.state.history.slot_of_pair, s0.state.history.slot_of_pair,
                "step {step}"
            );
            let e = sc.energy(p);
            for ((name, a), (_, b)) in e.stored.iter().zip(&e0.stored) {
                assert!(
                    (a - b).abs() <= 1e-12 * e0.mechanical().abs().max(b.abs()),
                    "{name}: {a:e} vs {b:e}"
                );
            }
        }
    }
    let (p0, s0) = &runs[0];
    let pairs = s0.state.neighbors.pairs.len();
    eprintln!(
        "worst {worst:e}, pairs {pairs}, contacts {}, builds {}",
        s0.contact_count(),
        s0.state.neighbors.builds
    );
    assert!(pairs > 4 * 2048, "{pairs} listed pairs");
    assert!(s0.contact_count() > 100 && s0.state.neighbors.builds > 10);
    assert!(p0.len() == 343);
}

/// A broken neck's springs take their energy with them: `break_bond`
/// counts it as work the bond model dissipated, so kinetic plus stored plus
/// dissipated energy is the same just before and just after the break (to
/// round-off of the few terms summed: 1e-12 relative). Unequal radii, all
/// four springs loaded by a stretch, a shear and a spin.
#[test]
fn a_broken_bond_gives_its_stored_energy_to_the_dissipated_work() {
    let mut p = particles(
        vec![Vec3::zeros(), Vec3::new(1.9 * R, 0.0, 0.0)],
        vec![R, 0.9 * R],
    );
    let bond = ElasticBond::new(BondParams::default().undamped()).unwrap();
    let mut sc = scene(vec![Box::new(bond)], &[[0, 1]], &p, 4.0 * R);
    p.vel[1] = Vec3::new(1.0, 2.0, -1.5);
    p.omega[0] = Vec3::new(1e8, -2e8, 3e8);
    let mut vv = VelocityVerlet;
    for _ in 0..300 {
        vv.step(&mut p, &mut sc, DT).unwrap();
    }
    let before = sc.energy(&mut p);
    let stored: f64 = before.stored.iter().map(|s| s.1).sum();
    assert!(
        stored > 0.1 * before.mechanical(),
        "the springs must hold energy: {stored:e} of {:e} J",
        before.mechanical()
    );
    sc.break_bond(0, &p);
    let after = sc.energy(&mut p);
    assert_eq!(sc.state.bonds.len(), 0);
    let after_stored: f64 = after.stored.iter().map(|s| s.1).sum();
    assert_eq!(after_stored, 0.0);
    let err = (after.total() - before.total()).abs();
    assert!(
        err <= 1e-12 * before.total().abs(),
        "balance {:e} J before, {:e} J after",
        before.total(),
        after.total()
    );
    assert!((after.dissipated[0].1 - before.dissipated[0].1 - stored).abs() <= 1e-12 * stored);
}
