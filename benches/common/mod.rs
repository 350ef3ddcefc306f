//! Scenes shared by the step benchmark and the profiling example: a generated
//! fractal aggregate (N = 150, Df 1.8, kf 1.4, seed 1, 70 % necked), tiled on a
//! lattice, and a compacted one (the end state of a 50 ns restructuring run at
//! 0 % necks, `data/compacted_n150.csv`), where most of a run's time is spent.

use contact_models::*;
use dem_core::{BondList, Inertia, Integrator, PairModel, Particles, Scene, Vec3, VelocityVerlet};

const R: f64 = 14e-9;

pub fn aggregate() -> (Vec<Vec3>, Vec<f64>) {
    let a = fractal_gen::generate(
        &fractal_gen::Params::new(150, 1.8, 1.4)
            .with_seed(1)
            .with_radius(R),
    )
    .expect("generator");
    (a.positions.clone(), a.radii.clone())
}

/// `copies` copies of the aggregate on a cubic lattice, far enough apart not to interact.
#[allow(dead_code)] // the work-precision example uses the single aggregate
pub fn tiled(copies: usize) -> (Vec<Vec3>, Vec<f64>) {
    let (pos, rad) = aggregate();
    let ext = pos.iter().map(|p| p.amax()).fold(0.0, f64::max) * 2.0 + 200e-9;
    let side = (copies as f64).cbrt().ceil() as usize;
    let (mut p, mut r) = (Vec::new(), Vec::new());
    for c in 0..copies {
        let off = Vec3::new(
            (c % side) as f64,
            ((c / side) % side) as f64,
            (c / (side * side)) as f64,
        ) * ext;
        p.extend(pos.iter().map(|x| x + off));
        r.extend_from_slice(&rad);
    }
    (p, r)
}

/// The compacted aggregate (x, y, z, r in metres).
pub fn compacted() -> (Vec<Vec3>, Vec<f64>) {
    let text = include_str!("../data/compacted_n150.csv");
    let (mut p, mut r) = (Vec::new(), Vec::new());
    for line in text.lines().skip(1) {
        let v: Vec<f64> = line
            .split(',')
            .map(|s| s.parse().expect("number"))
            .collect();
        p.push(Vec3::new(v[0], v[1], v[2]));
        r.push(v[3]);
    }
    (p, r)
}

/// Which models a benchmark scene holds, and its Verlet radius.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[allow(dead_code)] // each of the bench and the profiling example uses a subset
pub enum Set {
    /// Bond + friction + van der Waals + capillary, Verlet radius 70 nm.
    Restructuring,
    /// Bond + friction + van der Waals, Verlet radius 42 nm (deposition, indentation).
    BondFrictionVdw,
    /// The restructuring set without the capillary model, still at 70 nm:
    /// what the capillary law costs.
    NoCapillary,
    /// Bond + friction alone, Verlet radius 30 nm: the step with no central
    /// forces, what the contact laws and the integrator cost.
    ContactLaws,
}

impl Set {
    /// Parse a profiling-example argument.
    #[allow(dead_code)]
    pub fn parse(s: &str) -> Option<Self> {
        Some(match s {
            "restructuring" => Self::Restructuring,
            "bond-friction-vdw" => Self::BondFrictionVdw,
            "no-capillary" => Self::NoCapillary,
            "contact-laws" => Self::ContactLaws,
            _ => return None,
        })
    }
}

/// The scene over `pos`, `rad` with `necking` of the touching pairs bonded
/// and the models of `set`, after 2,000 warm-up steps.
pub fn build(pos: Vec<Vec3>, rad: Vec<f64>, set: Set, necking: f64) -> (Particles, Scene) {
    let p = Particles::new(pos, rad, 1700.0, Inertia::Solid).unwrap();
    let (necks, _) = select_necks(
        &p.pos,
        &p.radius,
        &NeckRule {
            fraction: necking,
            d_crit: 1e-9,
            acyclic: false,
            seed: 1,
        },
    )
    .unwrap();
    let bonds = BondList::from_pairs(&necks, &p.pos).unwrap();
    let mut models: Vec<Box<dyn PairModel>> = vec![
        Box::new(ElasticBond::new(BondParams::default()).unwrap()),
        Box::new(LudingFriction::new(FrictionParams::default()).unwrap()),
    ];
    if set != Set::ContactLaws {
        models.push(Box::new(Hamaker::new(VdwParams::default()).unwrap()));
    }
    if set == Set::Restructuring {
        models.push(Box::new(
            Capillary::new(CapillaryParams::default()).unwrap(),
        ));
    }
    let verlet = match set {
        Set::Restructuring | Set::NoCapillary => 70e-9,
        Set::BondFrictionVdw => 42e-9,
        Set::ContactLaws => 30e-9,
    };
    let mut sc = Scene::new(models, bonds, verlet, 20, &p).unwrap();
    let mut p = p;
    // Warm up so contacts, history and the neighbour list are in steady use.
    let mut vv = VelocityVerlet;
    for _ in 0..2000 {
        vv.step(&mut p, &mut sc, 5e-15).unwrap();
    }
    (p, sc)
}

/// Bits of every position, velocity, angular velocity, force and torque (for
/// the tests that compare states exactly).
#[allow(dead_code)] // the tests use it, the bench and examples do not
pub fn state_bits(p: &Particles) -> Vec<u64> {
    [&p.pos, &p.vel, &p.omega, &p.force, &p.torque]
        .iter()
        .flat_map(|v| v.iter().flat_map(|x| x.iter().map(|c| c.to_bits())))
        .collect()
}
