//! One full integration step of fractal aggregates (issue 2 performance):
//! N = 150 with the restructuring set (bond + friction + van der Waals +
//! capillary, Verlet radius 70 nm) and with bond + friction + van der Waals
//! (Verlet radius 42 nm), the compacted end state of a 0 %-neck restructuring
//! run, N = 1,500 and 15,000 as tiled copies, and all but the second again
//! with the scheduled list rebuild off (group `step`); then the first and the
//! compacted scene under each SIMD tier the CPU runs (group `tier`); the
//! restructuring set under multiple time stepping (group `respa`); one
//! neighbour-list build of each (group `list_build`); and the step at
//! N = 15,000 with the neighbour pairs in blocks of various sizes (group
//! `pair_block`).
//!
//! Every timed step starts from within 2,000 steps of the warmed-up state:
//! the state is restored (untimed) every 2,000 steps. Otherwise the scene
//! would keep restructuring over the millions of steps criterion runs, and a
//! faster build, running more of them, would time a more compact state.
//!
//! Run: `cargo bench --bench step`. Results in docs/PERFORMANCE.md.

use common::{build, compacted, tiled, Set};
use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use dem_core::simd::{self, Tier};
use dem_core::{Integrator, NeighborList, Particles, Respa, Scene, VelocityVerlet};
use std::time::{Duration, Instant};

mod common;

fn bench_steps(c: &mut Criterion) {
    let mut g = c.benchmark_group("step");
    // The paper's rebuild period (20 steps), and (`_period_1e8`) none but the
    // rebuilds the displacement check asks for: the same forces, to the bit.
    let (paper, off) = (20, 100_000_000);
    for &(name, copies, set, period) in &[
        ("n150_restructuring_set", 1usize, Set::Restructuring, paper),
        ("n150_bond_friction_vdw", 1, Set::BondFrictionVdw, paper),
        ("n150_compacted_no_necks", 0, Set::Restructuring, paper),
        ("n1500_restructuring_set", 10, Set::Restructuring, paper),
        ("n15000_restructuring_set", 100, Set::Restructuring, paper),
        ("n150_restructuring_period_1e8", 1, Set::Restructuring, off),
        ("n150_compacted_period_1e8", 0, Set::Restructuring, off),
        (
            "n1500_restructuring_period_1e8",
            10,
            Set::Restructuring,
            off,
        ),
        (
            "n15000_restructuring_period_1e8",
            100,
            Set::Restructuring,
            off,
        ),
    ] {
        // copies = 0: the compacted aggregate without necks.
        let (mut p, mut sc) = if copies == 0 {
            let (pos, rad) = compacted();
            build(pos, rad, set, 0.0)
        } else {
            let (pos, rad) = tiled(copies);
            build(pos, rad, set, 0.7)
        };
        sc.state.neighbors.period = period;
        g.throughput(Throughput::Elements(p.len() as u64));
        if copies >= 100 {
            g.sample_size(20);
        }
        g.bench_function(name, |b| {
            b.iter_custom(|iters| from_warm_state(&mut p, &mut sc, iters))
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

/// Steps between restores of the warmed-up state.
const CHUNK: u64 = 2000;

/// Time `iters` velocity-Verlet steps of `p`, `sc`, restoring their state
/// of entry (untimed) every [`CHUNK`] steps; leaves them as they entered.
fn from_warm_state(p: &mut Particles, sc: &mut Scene, iters: u64) -> Duration {
    stepped_from_warm_state(&mut VelocityVerlet, p, sc, iters)
}

/// [`from_warm_state`] with the integrator `integ`.
fn stepped_from_warm_state(
    integ: &mut dyn Integrator,
    p: &mut Particles,
    sc: &mut Scene,
    iters: u64,
) -> Duration {
    let (p0, s0) = (p.clone(), sc.state.clone());
    let (mut total, mut done) = (Duration::ZERO, 0);
    while done < iters {
        let m = CHUNK.min(iters - done);
        let t = Instant::now();
        for _ in 0..m {
            integ.step(p, sc, 5e-15).unwrap();
        }
        total += t.elapsed();
        done += m;
        *p = p0.clone();
        sc.restore(s0.clone(), p).unwrap();
    }
    total
}

/// The restructuring set with van der Waals and capillary as slow models
/// under multiple time stepping (`dem_core::Respa`), evaluated every K
/// steps (group `respa`; K = 1 evaluates them at every step, as kicks of
/// their own). The outer steps divide [`CHUNK`], so every restore falls on
/// one.
fn bench_respa(c: &mut Criterion) {
    let mut g = c.benchmark_group("respa");
    for &(name, copies, k) in &[
        ("n150_restructuring_set/k1", 1usize, 1u32),
        ("n150_restructuring_set/k5", 1, 5),
        ("n150_restructuring_set/k10", 1, 10),
        ("n150_restructuring_set/k20", 1, 20),
        ("n150_compacted_no_necks/k10", 0, 10),
        ("n1500_restructuring_set/k10", 10, 10),
        ("n15000_restructuring_set/k10", 100, 10),
    ] {
        let (mut p, mut sc) = if copies == 0 {
            let (pos, rad) = compacted();
            build(pos, rad, Set::Restructuring, 0.0)
        } else {
            let (pos, rad) = tiled(copies);
            build(pos, rad, Set::Restructuring, 0.7)
        };
        sc.set_slow_models(&["vdw", "capillary"]).unwrap();
        let mut respa = Respa::new(k).unwrap();
        respa.check_outer_step(&sc, &p, 5e-15).unwrap();
        g.throughput(Throughput::Elements(p.len() as u64));
        if copies >= 100 {
            g.sample_size(20);
        }
        g.bench_function(name, |b| {
            b.iter_custom(|iters| stepped_from_warm_state(&mut respa, &mut p, &mut sc, iters))
        });
    }
    g.finish();
}

/// One neighbour-list build (Verlet radius 70 nm) of the scenes above: the
/// list is rebuilt every 20 steps, so a twentieth of this is in each step.
/// `binned`: a fresh list, which bins the particles into cells to find its
/// reservoir; `filtered`: a list whose reservoir still covers the positions,
/// as at nearly every scheduled rebuild of a run.
fn bench_list_build(c: &mut Criterion) {
    let mut g = c.benchmark_group("list_build");
    for (name, (pos, _)) in [
        ("n150", tiled(1)),
        ("n150_compacted", compacted()),
        ("n1500", tiled(10)),
        ("n15000", tiled(100)),
    ] {
        g.throughput(Throughput::Elements(pos.len() as u64));
        if pos.len() >= 15_000 {
            g.sample_size(20);
        }
        let mut list = NeighborList::new(70e-9, 1.1e-9, 20);
        g.bench_function(format!("{name}/binned"), |b| {
            b.iter(|| {
                let mut fresh = NeighborList::new(70e-9, 1.1e-9, 20);
                fresh.build(std::hint::black_box(&pos));
                fresh.pairs.len()
            })
        });
        g.bench_function(format!("{name}/filtered"), |b| {
            b.iter(|| list.build(std::hint::black_box(&pos)))
        });
    }
    g.finish();
}

/// Two of the scenes above under every SIMD tier this CPU runs
/// (`dem_core::simd`; the group above uses the widest, or `SOOT_SIMD`'s).
fn bench_tiers(c: &mut Criterion) {
    let before = simd::tier();
    let mut g = c.benchmark_group("tier");
    for t in Tier::ALL.into_iter().filter(|t| t.supported()) {
        simd::set_tier(t).expect("supported");
        for (name, compacted_scene) in [
            ("n150_restructuring_set", false),
            ("n150_compacted_no_necks", true),
        ] {
            let (mut p, mut sc) = if compacted_scene {
                let (pos, rad) = compacted();
                build(pos, rad, Set::Restructuring, 0.0)
            } else {
                let (pos, rad) = tiled(1);
                build(pos, rad, Set::Restructuring, 0.7)
            };
            g.bench_function(format!("{name}/{}", t.name()), |b| {
                b.iter_custom(|iters| from_warm_state(&mut p, &mut sc, iters))
            });
        }
    }
    g.finish();
    simd::set_tier(before).expect("it was in use");
}

/// The step at N = 15,000 (76,800 listed pairs) with the neighbour list
/// handed to the models in blocks of various sizes (`Scene::set_pair_block`;
/// the default is `dem_core::batch::PAIR_BLOCK`), and as one block.
fn bench_pair_block(c: &mut Criterion) {
    let mut g = c.benchmark_group("pair_block");
    g.sample_size(10);
    let (pos, rad) = tiled(100);
    let (mut p, mut sc) = build(pos, rad, Set::Restructuring, 0.7);
    g.throughput(Throughput::Elements(p.len() as u64));
    for (name, block) in [
        ("n15000/256", 256),
        ("n15000/1024", 1024),
        ("n15000/2048", 2048),
        ("n15000/8192", 8192),
        ("n15000/one_block", usize::MAX),
    ] {
        sc.set_pair_block(block);
        g.bench_function(name, |b| {
            b.iter_custom(|iters| from_warm_state(&mut p, &mut sc, iters))
        });
    }
    g.finish();
}

criterion_group!(
    benches,
    bench_steps,
    bench_respa,
    bench_list_build,
    bench_tiers,
    bench_pair_block
);
criterion_main!(benches);
