//! Multiple time stepping (`dem_core::Respa`): the slow models (van der
//! Waals, capillary) evaluated once per outer step of K steps, as kicks of
//! K dt / 2 at its ends. The scheme must conserve what velocity Verlet
//! conserves, converge at second order in the outer step, resume to the same
//! bits, and refuse what it cannot do. Also: contact laws alone get the
//! geometry of their candidates only, with the same bits as with every pair's.
//!
//! Tolerances: the energy error of a second-order symplectic scheme
//! oscillates within (omega h)^2 / 4 of the energy in motion for each mode of
//! frequency omega integrated with step h; here h is dt for the fast springs
//! and K dt for the slow forces. Momenta are conserved to round-off, since
//! every kick is a sum of equal and opposite pair forces.

#[path = "../benches/common/mod.rs"]
#[allow(dead_code)] // the bench scenes; this file uses three of them
mod common;

use contact_models::{
    BondParams, Capillary, CapillaryParams, ElasticBond, FrictionParams, Hamaker, LudingFriction,
    VdwParams,
};
use dem_core::{
    BondList, CoreError, ForceAccum, HistoryMut, HistoryRef, Inertia, Integrator, PairBatch,
    PairModel, PairSource, Particles, Respa, Scene, SemiImplicitEuler, StepError, Vec3,
    VelocityVerlet,
};

const R: f64 = 14e-9;
const DT: f64 = 5e-15;

fn particles(pos: Vec<Vec3>) -> Particles {
    let n = pos.len();
    Particles::new(pos, vec![R; n], 1700.0, Inertia::Solid).unwrap()
}

fn no_slip_friction() -> LudingFriction {
    let mut f = FrictionParams::default().undamped();
    (f.mu_t, f.mu_r, f.mu_o) = (1e9, 1e9, 1e9);
    LudingFriction::new(f).unwrap()
}

/// Bond (undamped) and frictional contact fast; van der Waals and capillary
/// (with `psi`) slow, over `p` with `bonds`.
fn split_scene(p: &Particles, bonds: &[[u32; 2]], psi: f64) -> Scene {
    let models: Vec<Box<dyn PairModel>> = vec![
        Box::new(ElasticBond::new(BondParams::default().undamped()).unwrap()),
        Box::new(no_slip_friction()),
        Box::new(Hamaker::new(VdwParams::default()).unwrap()),
        Box::new(
            Capillary::new(CapillaryParams {
                psi,
                ..CapillaryParams::default()
            })
            .unwrap(),
        ),
    ];
    let bl = BondList::from_pairs(bonds, &p.pos).unwrap();
    let mut sc = Scene::new(models, bl, 70e-9, 20, p).unwrap();
    sc.set_slow_models(&["vdw", "capillary"]).unwrap();
    sc
}

/// Largest |E - E(0)| of the mechanical energy sampled after every outer
/// step, the largest kinetic energy, and the largest momentum and angular
/// momentum changes, over `steps` steps.
fn run(p: &mut Particles, sc: &mut Scene, k: u32, steps: usize) -> (f64, f64, f64, f64) {
    let mut respa = Respa::new(k).unwrap();
    let e0 = sc.energy(p).mechanical();
    let (m0, l0) = (p.momentum(), p.angular_momentum());
    let (mut swing, mut kin, mut dm, mut dl) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
    for s in 1..=steps {
        respa.step(p, sc, DT).unwrap();
        assert_eq!(
            sc.contact_count(),
            0,
            "the particles were meant to stay apart"
        );
        if s % k as usize == 0 {
            let e = sc.energy(p);
            swing = swing.max((e.mechanical() - e0).abs());
            kin = kin.max(e.kinetic_translational + e.kinetic_rotational);
            dm = dm.max((p.momentum() - m0).norm());
            dl = dl.max((p.angular_momentum() - l0).norm());
        }
    }
    (swing, kin, dm, dl)
}

/// Scales for round-off in momentum and angular momentum: sums of |m v|
/// and of |m x||v| + I |w|.
fn momentum_scales(p: &Particles) -> (f64, f64) {
    let sp = (0..p.len()).map(|i| p.mass[i] * p.vel[i].norm()).sum();
    let sl = (0..p.len())
        .map(|i| p.mass[i] * p.pos[i].norm() * p.vel[i].norm() + p.inertia[i] * p.omega[i].norm())
        .sum();
    (sp, sl)
}

/// Steepest capillary slope on the reduced mass, twice over for a particle
/// with two partners: omega^2 = 2 psi kappa / m (as in tests/conservation.rs).
fn capillary_omega(psi: f64, p: &Particles) -> f64 {
    (2.0 * psi * CapillaryParams::default().kappa / p.mass[0]).sqrt()
}

#[test]
fn capillary_and_van_der_waals_as_slow_kicks_conserve_energy_and_momenta() {
    // Three free spheres 6 to 18 nm apart: capillary everywhere, van der
    // Waals on the closest pair; nothing touches within the run.
    let mut p = particles(vec![
        Vec3::zeros(),
        Vec3::new(34e-9, 0.0, 0.0),
        Vec3::new(15e-9, 40e-9, 5e-9),
    ]);
    p.vel[2] = Vec3::new(0.0, -1.0, 0.0);
    let psi = CapillaryParams::default().psi;
    let mut sc = split_scene(&p, &[], psi);
    let (sp, sl) = momentum_scales(&p);
    for k in [1, 10, 40] {
        let (mut q, mut s) = (p.clone(), split_scene(&p, &[], psi));
        let (swing, kin, dm, dl) = run(&mut q, &mut s, k, 40_000);
        // Only the slow forces act: the outer step is their step.
        let bound = (capillary_omega(psi, &p) * f64::from(k) * DT).powi(2) / 4.0 * kin;
        assert!(
            swing <= bound,
            "K = {k}: energy swing {swing:e} J, bound {bound:e} J"
        );
        // From 0.5 m (1 m/s)^2: the capillary force must have done work.
        assert!(
            kin > 10.0 * 0.5 * p.mass[2],
            "the particles must have sped up"
        );
        // 16 eps per step and particle, as in tests/properties.rs.
        let eps = 16.0 * f64::EPSILON * 40_000.0;
        assert!(dm <= eps * sp, "K = {k}: momentum drift {dm:e}");
        assert!(dl <= 1e-9 * sl, "K = {k}: angular momentum drift {dl:e}");
    }
    // The same scene stepped by velocity Verlet would leave the slow models out.
    let err = VelocityVerlet.step(&mut p, &mut sc, DT).unwrap_err();
    assert_eq!(
        err,
        StepError::SlowModels {
            integrator: "velocity-verlet"
        }
    );
    let err = SemiImplicitEuler.step(&mut p, &mut sc, DT).unwrap_err();
    assert!(matches!(err, StepError::SlowModels { .. }));
}

#[test]
fn fast_bond_and_slow_capillary_conserve_energy_and_momenta() {
    // A bonded pair vibrating and spinning, and a third sphere 8 nm from it,
    // pulled in by the capillary force and van der Waals.
    let mut p = particles(vec![
        Vec3::zeros(),
        Vec3::new(2.0 * R, 0.0, 0.0),
        Vec3::new(2.0 * R, 2.0 * R + 8e-9, 0.0),
    ]);
    let psi = CapillaryParams::default().psi;
    let mut sc = split_scene(&p, &[[0, 1]], psi);
    p.pos[1] += Vec3::new(2e-3, -1e-3, 1.5e-3) * R;
    p.vel[0] = Vec3::new(20.0, -5.0, 3.0);
    p.omega[1] = Vec3::new(-3e9, 1e9, 2e9);
    let (sp, sl) = momentum_scales(&p);
    let omega_fast = sc.max_pair_frequency(&p);
    let k = 10;
    Respa::new(k)
        .unwrap()
        .check_outer_step(&sc, &p, DT)
        .unwrap();
    let e_bond = sc.energy(&mut p).mechanical();
    let (swing, kin, dm, dl) = run(&mut p, &mut sc, k, 50_000);
    let bound = (omega_fast * DT).powi(2) / 4.0 * e_bond.max(kin)
        + (capillary_omega(psi, &p) * f64::from(k) * DT).powi(2) / 4.0 * kin;
    assert!(
        swing <= bound,
        "energy swing {swing:e} J, bound {bound:e} J"
    );
    let eps = 16.0 * f64::EPSILON * 50_000.0;
    assert!(dm <= eps * sp, "momentum drift {dm:e}");
    assert!(dl <= 1e-9 * sl, "angular momentum drift {dl:e}");
}

/// Positions after `steps` steps of the bonded pair and its capillary
/// partner with an outer step of `k` steps.
fn trajectory(k: u32, steps: usize) -> Vec<Vec3> {
    let mut p = particles(vec![
        Vec3::zeros(),
        Vec3::new(2.0 * R, 0.0, 0.0),
        Vec3::new(2.0 * R + 10e-9, 2.0 * R + 10e-9, 0.0),
    ]);
    let psi = 10.0 * CapillaryParams::default().psi;
    let mut sc = split_scene(&p, &[[0, 1]], psi);
    p.pos[1] += Vec3::new(2e-3, 0.0, 0.0) * R;
    let mut respa = Respa::new(k).unwrap();
    for _ in 0..steps {
        respa.step(&mut p, &mut sc, DT).unwrap();
    }
    p.pos
}

#[test]
fn outer_step_error_is_second_order() {
    // K = 1 is velocity Verlet with the total force (the two kicks commute).
    // Both carry an error of order (K dt)^2 in the slow forces, so K against
    // K = 1 differs as K^2 - 1: doubling K from 4 multiplies it by 4.2, then
    // 4.05, while the outer step resolves the bond's vibration.
    let steps = 8_000;
    let reference = trajectory(1, steps);
    let err: Vec<f64> = [4, 8, 16]
        .iter()
        .map(|&k| largest_distance(&trajectory(k, steps), &reference))
        .collect();
    assert_ratios(&err, 3.5..5.0, "doubling K");
    // Far above round-off: eps of the 3e-8 m coordinates at every step.
    assert!(
        err[0] > 100.0 * f64::EPSILON * 3e-8 * steps as f64,
        "errors {err:?}"
    );
}

/// Positions after `t` seconds of the bonded pair (the paper's dashpots)
/// and its capillary partner, stepped by `integ` at `dt`.
fn damped_trajectory(integ: &mut dyn Integrator, dt: f64, t: f64, slow: bool) -> Vec<Vec3> {
    let mut p = particles(vec![
        Vec3::zeros(),
        Vec3::new(2.0 * R, 0.0, 0.0),
        Vec3::new(2.0 * R + 10e-9, 2.0 * R + 10e-9, 0.0),
    ]);
    let models: Vec<Box<dyn PairModel>> = vec![
        Box::new(ElasticBond::new(BondParams::default()).unwrap()),
        Box::new(
            Capillary::new(CapillaryParams {
                psi: 10.0 * CapillaryParams::default().psi,
                ..CapillaryParams::default()
            })
            .unwrap(),
        ),
    ];
    let bl = BondList::from_pairs(&[[0, 1]], &p.pos).unwrap();
    let mut sc = Scene::new(models, bl, 70e-9, 20, &p).unwrap();
    if slow {
        sc.set_slow_models(&["capillary"]).unwrap();
    }
    p.pos[1] += Vec3::new(2e-3, 1e-3, 0.0) * R;
    p.omega[0] = Vec3::new(0.0, 0.0, 2e9);
    for _ in 0..(t / dt).round() as usize {
        integ.step(&mut p, &mut sc, dt).unwrap();
    }
    p.pos
}

#[test]
fn damped_bonds_keep_second_order_in_dt() {
    // The dashpots must see the slow forces as acting all along: seeing
    // only their kicks, they lag by the slow acceleration times dt / 2, and
    // the error halves with dt instead of falling by 4 (checked). K fixed at
    // 4, so the outer step shrinks with dt; reference: velocity Verlet at
    // dt / 16 (its error is (1/16)^2 of Respa's at dt).
    let t = 8_000.0 * DT;
    let reference = damped_trajectory(&mut VelocityVerlet, DT / 16.0, t, false);
    let err: Vec<f64> = [DT, DT / 2.0, DT / 4.0]
        .iter()
        .map(|&dt| {
            let end = damped_trajectory(&mut Respa::new(4).unwrap(), dt, t, true);
            largest_distance(&end, &reference)
        })
        .collect();
    let inverse: Vec<f64> = err.iter().map(|e| 1.0 / e).collect();
    assert_ratios(&inverse, 3.3..4.7, "halving dt (inverted)");
}

/// Largest distance between corresponding points of `a` and `b`, m.
fn largest_distance(a: &[Vec3], b: &[Vec3]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).norm())
        .fold(0.0, f64::max)
}

/// Each value of `v` over the one before lies in `band`: the factor by which
/// `what` multiplied the error.
fn assert_ratios(v: &[f64], band: std::ops::Range<f64>, what: &str) {
    for w in v.windows(2) {
        let ratio = w[1] / w[0];
        assert!(
            band.contains(&ratio),
            "{v:?}: {what} multiplied the error by {ratio}, outside {band:?}"
        );
    }
}

#[test]
fn resume_at_the_end_of_an_outer_step_gives_the_same_bits() {
    let (a, b) = resume_at(40);
    assert_eq!(common::state_bits(&a.0), common::state_bits(&b.0));
    assert_eq!(a.1.state, b.1.state);
    // Within an outer step the slow forces of its start are not in the
    // state: the dashpots' prediction uses those of the restored positions
    // for the rest of it. Not the same bits, but within 1e-12 r (5e-15 r
    // measured), far below the scheme's own error, about 1e-8 r after 50 ps
    // (docs/PERFORMANCE.md).
    let (a, b) = resume_at(37);
    let worst = largest_distance(&a.0.pos, &b.0.pos);
    assert!(
        worst > 0.0 && worst < 1e-12 * 14e-9,
        "largest difference {worst:e} m"
    );
}

/// A run of K = 10 checkpointed after `stop` steps and resumed into a new
/// scene, against the run going on, 55 steps later: (particles, scene) of both.
fn resume_at(stop: usize) -> ((Particles, Scene), (Particles, Scene)) {
    let (pos, rad) = common::aggregate();
    let (mut p, mut sc) = common::build(pos, rad, common::Set::Restructuring, 0.7);
    sc.set_slow_models(&["vdw", "capillary"]).unwrap();
    let mut respa = Respa::new(10).unwrap();
    for _ in 0..stop {
        respa.step(&mut p, &mut sc, DT).unwrap();
    }
    // A checkpoint: particles and state; the slow forces are not in it.
    let (mut q, state) = (p.clone(), sc.state.clone());
    for _ in 0..55 {
        respa.step(&mut p, &mut sc, DT).unwrap();
    }
    let (pos, rad) = common::aggregate();
    let (mut other, mut resumed) = common::build(pos, rad, common::Set::Restructuring, 0.7);
    // Another neighbour list before the restore: the aggregate dilated.
    for x in other.pos.iter_mut() {
        *x *= 1.5;
    }
    VelocityVerlet.step(&mut other, &mut resumed, DT).unwrap();
    assert_ne!(resumed.state.neighbors.pairs, state.neighbors.pairs);
    resumed.set_slow_models(&["vdw", "capillary"]).unwrap();
    resumed.restore(state, &q).unwrap();
    let mut respa = Respa::new(10).unwrap();
    for _ in 0..55 {
        respa.step(&mut q, &mut resumed, DT).unwrap();
    }
    ((p, sc), (q, resumed))
}

#[test]
fn respa_without_slow_models_is_velocity_verlet_to_the_bit() {
    let (pos, rad) = common::aggregate();
    let (mut p, mut sc) = common::build(pos.clone(), rad.clone(), common::Set::Restructuring, 0.7);
    let (mut q, mut sq) = common::build(pos, rad, common::Set::Restructuring, 0.7);
    let mut respa = Respa::new(7).unwrap();
    for _ in 0..500 {
        VelocityVerlet.step(&mut p, &mut sc, DT).unwrap();
        respa.step(&mut q, &mut sq, DT).unwrap();
    }
    assert_eq!(common::state_bits(&p), common::state_bits(&q));
}

/// A central neighbour model that exerts nothing: with it, the scene
/// computes every pair's geometry and scatters central forces, as for van
/// der Waals. With `damped`, it declares a dashpot.
struct Inert {
    damped: bool,
}

impl PairModel for Inert {
    fn name(&self) -> &'static str {
        "inert"
    }
    fn damping(&self) -> dem_core::Damping {
        dem_core::Damping {
            normal: if self.damped { 1e-9 } else { 0.0 },
            ..Default::default()
        }
    }
    fn source(&self) -> PairSource {
        PairSource::Neighbours
    }
    fn range(&self, r_max: f64) -> f64 {
        2.0 * r_max
    }
    fn accumulate(
        &self,
        _b: &PairBatch<'_>,
        _p: &Particles,
        _h: HistoryMut<'_>,
        _out: &mut ForceAccum,
        _dt: f64,
    ) {
    }
    fn stored_energy(&self, _b: &PairBatch<'_>, _p: &Particles, _h: HistoryRef<'_>) -> f64 {
        0.0
    }
}

#[test]
fn contact_laws_alone_use_the_candidates_geometry_to_the_same_bits() {
    // The compacted aggregate without necks: hundreds of contacts, coming
    // and going. Bond and friction alone take the candidates-only path; with
    // the inert model, the every-pair path.
    let run = |with_inert: bool| {
        let (pos, rad) = common::compacted();
        let p = Particles::new(pos, rad, 1700.0, Inertia::Solid).unwrap();
        let mut models: Vec<Box<dyn PairModel>> = vec![
            Box::new(ElasticBond::new(BondParams::default()).unwrap()),
            Box::new(LudingFriction::new(FrictionParams::default()).unwrap()),
        ];
        if with_inert {
            models.push(Box::new(Inert { damped: false }));
        }
        let bl = BondList::from_pairs(&[], &p.pos).unwrap();
        let mut sc = Scene::new(models, bl, 30e-9, 20, &p).unwrap();
        let mut p = p;
        // A squeeze toward the centre (neighbours close at up to 30 m/s), so
        // that contacts form, and some slip and break.
        let c = p.pos.iter().sum::<Vec3>() / p.len() as f64;
        for i in 0..p.len() {
            p.vel[i] = (c - p.pos[i]) * 1e9;
        }
        let mut most = 0;
        for _ in 0..6000 {
            VelocityVerlet.step(&mut p, &mut sc, DT).unwrap();
            most = most.max(sc.contact_count());
        }
        let e = sc.energy(&mut p);
        (common::state_bits(&p), e.total().to_bits(), most)
    };
    let (a, b) = (run(false), run(true));
    assert!(
        a.2 > 100,
        "at most {} contacts: the scene must be in contact",
        a.2
    );
    assert_eq!(a, b);
}

#[test]
fn what_cannot_be_slow_is_refused_by_name() {
    let p = particles(vec![Vec3::zeros(), Vec3::new(2.0 * R, 0.0, 0.0)]);
    let mut sc = split_scene(&p, &[[0, 1]], 1e-9);
    for (name, reason) in [
        ("bond", "bond models act at every step"),
        ("friction", "its springs advance at every step"),
        ("lubrication", "the scene has no model of that name"),
    ] {
        assert_eq!(
            sc.set_slow_models(&[name]),
            Err(CoreError::SlowModel {
                model: name.into(),
                reason
            })
        );
    }
    let bl = BondList::from_pairs(&[], &p.pos).unwrap();
    let models: Vec<Box<dyn PairModel>> = vec![Box::new(Inert { damped: true })];
    assert_eq!(
        Scene::new(models, bl, 70e-9, 20, &p)
            .unwrap()
            .set_slow_models(&["inert"]),
        Err(CoreError::SlowModel {
            model: "inert".into(),
            reason: "its dashpots dissipate at every step"
        })
    );
    // A refused list leaves the slow set as it was.
    assert!(sc.has_slow_models());
    sc.set_slow_models(&[]).unwrap();
    assert!(!sc.has_slow_models());
    assert!(matches!(
        Respa::new(0),
        Err(CoreError::BadParameter {
            name: "slow_every",
            ..
        })
    ));
    // The outer step must stay below 1 / omega of the stiffest spring.
    let limit = 1.0 / sc.max_pair_frequency(&p);
    let k = (limit / DT) as u32;
    Respa::new(k)
        .unwrap()
        .check_outer_step(&sc, &p, DT)
        .unwrap();
    assert!(matches!(
        Respa::new(k + 1).unwrap().check_outer_step(&sc, &p, DT),
        Err(CoreError::OuterStepTooLarge { .. })
    ));
}
