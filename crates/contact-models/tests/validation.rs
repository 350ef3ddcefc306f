//! Parameter validation, neck selection and scene construction errors.

use contact_models::*;
use dem_core::{BondList, CoreError, Inertia, PairModel, Particles, Scene, Vec3};

const R: f64 = 14e-9;

#[test]
fn constructors_name_the_bad_parameter() {
    let e = ElasticBond::new(BondParams {
        k_t: -1.0,
        ..Default::default()
    })
    .unwrap_err();
    assert_eq!(e.name, "bond.k_t");
    let e = ElasticBond::new(BondParams {
        gamma_o: f64::NAN,
        ..Default::default()
    })
    .unwrap_err();
    assert_eq!(e.name, "bond.gamma_o");
    let e = LudingFriction::new(FrictionParams {
        phi_r: 1.5,
        ..Default::default()
    })
    .unwrap_err();
    assert_eq!(e.name, "friction.phi_r");
    let e = LudingFriction::new(FrictionParams {
        mu_t: -0.1,
        ..Default::default()
    })
    .unwrap_err();
    assert_eq!(e.name, "friction.mu_t");
    let e = Hamaker::new(VdwParams {
        cutoff_gap: 0.5e-9,
        ..Default::default()
    })
    .unwrap_err();
    assert_eq!(e.name, "vdw.cutoff_gap");
    let e = Capillary::new(CapillaryParams {
        kappa: f64::INFINITY,
        ..Default::default()
    })
    .unwrap_err();
    assert_eq!(e.name, "capillary.kappa");
    assert!(e.to_string().contains("capillary.kappa"));
}

#[test]
fn particles_reject_bad_radius_and_position() {
    let e = Particles::new(
        vec![Vec3::zeros(), Vec3::x()],
        vec![R, -R],
        1700.0,
        Inertia::Solid,
    )
    .unwrap_err();
    assert!(
        matches!(
            e,
            CoreError::BadParticle {
                index: 1,
                quantity: "radius",
                ..
            }
        ),
        "{e}"
    );
    let e = Particles::new(
        vec![Vec3::new(0.0, f64::NAN, 0.0)],
        vec![R],
        1700.0,
        Inertia::Solid,
    )
    .unwrap_err();
    assert!(
        matches!(
            e,
            CoreError::BadParticle {
                index: 0,
                quantity: "position",
                ..
            }
        ),
        "{e}"
    );
}

#[test]
fn scene_refuses_a_verlet_radius_below_a_model_range() {
    let p = Particles::new(
        vec![Vec3::zeros(), Vec3::new(2.0 * R, 0.0, 0.0)],
        vec![R, R],
        1700.0,
        Inertia::Solid,
    )
    .unwrap();
    let cap = Capillary::new(CapillaryParams::default()).unwrap();
    let range = cap.truncation();
    let models: Vec<Box<dyn PairModel>> = vec![Box::new(cap)];
    let e = Scene::new(models, BondList::default(), 60e-9, 20, &p)
        .err()
        .unwrap();
    match e {
        CoreError::VerletTooShort {
            model, range: r, ..
        } => {
            assert_eq!(model, "capillary");
            assert_eq!(r, range);
        }
        other => panic!("unexpected {other}"),
    }
    // The paper's 70 nm covers the default 68.9 nm truncation.
    let models: Vec<Box<dyn PairModel>> = vec![Box::new(
        Capillary::new(CapillaryParams::default()).unwrap(),
    )];
    assert!(Scene::new(models, BondList::default(), 70e-9, 20, &p).is_ok());
}

/// A ring of `n` touching spheres in the xy plane.
fn ring(n: usize) -> Vec<Vec3> {
    let rad = R / (std::f64::consts::PI / n as f64).sin();
    (0..n)
        .map(|k| {
            let a = 2.0 * std::f64::consts::PI * k as f64 / n as f64;
            Vec3::new(rad * a.cos(), rad * a.sin(), 0.0)
        })
        .collect()
}

#[test]
fn necks_follow_fraction_and_acyclic_rule() {
    let pos = ring(8);
    let radii = vec![R; 8];
    let rule = NeckRule {
        fraction: 1.0,
        d_crit: 1e-9,
        acyclic: false,
        seed: 3,
    };
    let (all, cand) = select_necks(&pos, &radii, &rule).unwrap();
    assert_eq!(
        (all.len(), cand),
        (8, 8),
        "every touching pair of the ring is a candidate"
    );
    let (tree, _) = select_necks(
        &pos,
        &radii,
        &NeckRule {
            acyclic: true,
            ..rule
        },
    )
    .unwrap();
    assert_eq!(tree.len(), 7, "a spanning tree of a ring drops one neck");
    let (none, _) = select_necks(
        &pos,
        &radii,
        &NeckRule {
            fraction: 0.0,
            ..rule
        },
    )
    .unwrap();
    assert!(none.is_empty());
    let (half, _) = select_necks(
        &pos,
        &radii,
        &NeckRule {
            fraction: 0.5,
            ..rule
        },
    )
    .unwrap();
    assert_eq!(half.len(), 4);
    // Deterministic for a seed, different subsets for different seeds.
    assert_eq!(
        half,
        select_necks(
            &pos,
            &radii,
            &NeckRule {
                fraction: 0.5,
                ..rule
            }
        )
        .unwrap()
        .0
    );
    let others: Vec<_> = (0..10)
        .map(|s| {
            select_necks(
                &pos,
                &radii,
                &NeckRule {
                    fraction: 0.5,
                    seed: s,
                    ..rule
                },
            )
            .unwrap()
            .0
        })
        .collect();
    assert!(others.iter().any(|o| *o != half));
    assert!(select_necks(
        &pos,
        &radii,
        &NeckRule {
            fraction: 1.2,
            ..rule
        }
    )
    .is_err());
}

#[test]
fn contact_history_is_created_on_contact_and_cleared_on_separation() {
    let mut p = Particles::new(
        vec![Vec3::zeros(), Vec3::new(2.0 * R + 0.5e-9, 0.0, 0.0)],
        vec![R, R],
        1700.0,
        Inertia::Solid,
    )
    .unwrap();
    p.vel[1] = Vec3::new(-20.0, 3.0, 0.0);
    let models: Vec<Box<dyn PairModel>> = vec![Box::new(
        LudingFriction::new(FrictionParams::default().undamped()).unwrap(),
    )];
    let mut sc = Scene::new(models, BondList::default(), 3.0 * R, 20, &p).unwrap();
    let mut vv = dem_core::VelocityVerlet;
    let mut seen = false;
    for _ in 0..40_000 {
        dem_core::Integrator::step(&mut vv, &mut p, &mut sc, 5e-15).unwrap();
        seen |= sc.contact_count() == 1;
    }
    assert!(seen, "the pair must have touched");
    assert!((p.pos[1] - p.pos[0]).norm() > 2.0 * R, "and separated");
    assert_eq!(sc.contact_count(), 0, "history cleared after separation");
}
