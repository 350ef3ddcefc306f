//! One full integration step of fractal aggregates (issue 2 performance):
//! N = 150 with the restructuring set (bond + friction + van der Waals +
//! capillary, Verlet radius 70 nm) and with bond + friction + van der Waals
//! (Verlet radius 42 nm), the compacted end state of a 0 %-neck restructuring
//! run, and N = 1,500 and 15,000 as tiled copies.
//!
//! Run: `cargo bench --bench step`. Results in docs/PERFORMANCE.md.

use common::{build, compacted, tiled, Set};
use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use dem_core::{Integrator, VelocityVerlet};

mod common;

fn bench_steps(c: &mut Criterion) {
    let mut g = c.benchmark_group("step");
    for &(name, copies, set) in &[
        ("n150_restructuring_set", 1usize, Set::Restructuring),
        ("n150_bond_friction_vdw", 1, Set::BondFrictionVdw),
        ("n150_compacted_no_necks", 0, Set::Restructuring),
        ("n1500_restructuring_set", 10, Set::Restructuring),
        ("n15000_restructuring_set", 100, Set::Restructuring),
    ] {
        // copies = 0: the compacted aggregate without necks.
        let (mut p, mut sc) = if copies == 0 {
            let (pos, rad) = compacted();
            build(pos, rad, set, 0.0)
        } else {
            let (pos, rad) = tiled(copies);
            build(pos, rad, set, 0.7)
        };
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
}

criterion_group!(benches, bench_steps);
criterion_main!(benches);
