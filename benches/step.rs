//! One full integration step of fractal aggregates (issue 2 performance):
//! N = 150 with the restructuring set (bond + friction + van der Waals +
//! capillary, Verlet radius 70 nm) and with bond + friction + van der Waals
//! (Verlet radius 42 nm), and N = 1,500 and 15,000 as tiled copies.
//!
//! Run: `cargo bench --bench step`. Results in docs/PERFORMANCE.md.

use contact_models::*;
use criterion::{criterion_group, criterion_main, BatchSize, Criterion, Throughput};
use dem_core::{BondList, Inertia, Integrator, PairModel, Particles, Scene, Vec3, VelocityVerlet};

const R: f64 = 14e-9;

fn aggregate() -> (Vec<Vec3>, Vec<f64>) {
    let a = fractal_gen::generate(
        &fractal_gen::Params::new(150, 1.8, 1.4)
            .with_seed(1)
            .with_radius(R),
    )
    .expect("generator");
    (a.positions.clone(), a.radii.clone())
}

/// `copies` copies of the aggregate on a cubic lattice, far enough apart not to interact.
fn tiled(copies: usize) -> (Vec<Vec3>, Vec<f64>) {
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

fn build(pos: Vec<Vec3>, rad: Vec<f64>, capillary: bool) -> (Particles, Scene) {
    let p = Particles::new(pos, rad, 1700.0, Inertia::Solid).unwrap();
    let (necks, _) = select_necks(
        &p.pos,
        &p.radius,
        &NeckRule {
            fraction: 0.7,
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
        Box::new(Hamaker::new(VdwParams::default()).unwrap()),
    ];
    let verlet = if capillary {
        models.push(Box::new(
            Capillary::new(CapillaryParams::default()).unwrap(),
        ));
        70e-9
    } else {
        42e-9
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

fn bench_steps(c: &mut Criterion) {
    let mut g = c.benchmark_group("step");
    for &(name, copies, capillary) in &[
        ("n150_restructuring_set", 1usize, true),
        ("n150_bond_friction_vdw", 1, false),
        ("n1500_restructuring_set", 10, true),
        ("n15000_restructuring_set", 100, true),
    ] {
        let (pos, rad) = tiled(copies);
        let (mut p, mut sc) = build(pos, rad, capillary);
        g.throughput(Throughput::Elements(p.len() as u64));
        if copies >= 100 {
            g.sample_size(20);
        }
        let mut vv = VelocityVerlet;
        g.bench_function(name, |b| {
            b.iter(|| vv.step(&mut p, &mut sc, 5e-15).unwrap())
        });
        eprintln!(
            "{name}: N = {}, neighbour pairs = {}, bonds = {}, contacts = {}",
            p.len(),
            sc.state.neighbors.pairs.len(),
            sc.state.bonds.len(),
            sc.contact_count()
        );
    }
    g.finish();
    let _ = BatchSize::SmallInput;
}

criterion_group!(benches, bench_steps);
criterion_main!(benches);
