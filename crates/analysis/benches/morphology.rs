//! Morphology at N = 150 (the paper's aggregate size): coordination number (target
//! < 20 µs) and both convexities together (target < 5 ms).

use analysis::io::{read_aggregate, ReadOptions};
use analysis::*;
use criterion::{black_box, criterion_group, criterion_main, Criterion};
use nalgebra::Vector3;

/// The authors' N = 150 aggregate (a verbatim copy of
/// `../shared/reference/aggregates/authors_n150.txt` in `tests/data`).
fn aggregate() -> (Vec<Vector3<f64>>, Vec<f64>) {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/authors_n150.txt");
    let a = read_aggregate(std::path::Path::new(path), &ReadOptions::default())
        .expect("the authors' aggregate");
    (a.positions, a.radii)
}

/// The same aggregate shrunk towards its centre by `s`, so that pairs overlap (0.9: small
/// overlaps, pairs only; 0.8: deep overlaps with triple overlaps, the sliced fallback).
fn compacted(p: &[Vector3<f64>], s: f64) -> Vec<Vector3<f64>> {
    let c = p.iter().fold(Vector3::zeros(), |a, q| a + q) / p.len() as f64;
    p.iter().map(|q| c + (q - c) * s).collect()
}

fn bench(c: &mut Criterion) {
    let (p, r) = aggregate();
    let mut g = c.benchmark_group("n150/authors_n150");
    g.bench_function("coordination_number", |b| {
        b.iter(|| coordination_number(black_box(&p), black_box(&r), 0.01))
    });
    g.bench_function("convexity_3d", |b| {
        b.iter(|| convexity_3d(black_box(&p), black_box(&r)).unwrap())
    });
    g.bench_function("convexity_2d", |b| {
        b.iter(|| convexity_2d(black_box(&p), black_box(&r)).unwrap())
    });
    g.bench_function("convexity_3d_and_2d", |b| {
        b.iter(|| {
            (
                convexity_3d(black_box(&p), black_box(&r)).unwrap(),
                convexity_2d(black_box(&p), black_box(&r)).unwrap(),
            )
        })
    });
    for s in [0.9, 0.8] {
        let q = compacted(&p, s);
        let u = union_volume(&q, &r);
        eprintln!(
            "shrunk x{s}: {} overlapping pairs, {} triple overlaps",
            u.overlapping_pairs, u.triple_overlaps
        );
        g.bench_function(format!("shrunk_{s}/coordination_number"), |b| {
            b.iter(|| coordination_number(black_box(&q), black_box(&r), 0.01))
        });
        g.bench_function(format!("shrunk_{s}/convexity_3d_and_2d"), |b| {
            b.iter(|| {
                (
                    convexity_3d(black_box(&q), black_box(&r)).unwrap(),
                    convexity_2d(black_box(&q), black_box(&r)).unwrap(),
                )
            })
        });
    }
    let mut unequal = r.clone();
    for (k, x) in unequal.iter_mut().enumerate() {
        *x *= 0.8 + 0.4 * ((k * 37 % 101) as f64 / 100.0);
    }
    g.bench_function("unequal_radii/convexity_3d_and_2d", |b| {
        b.iter(|| {
            (
                convexity_3d(black_box(&p), black_box(&unequal)).unwrap(),
                convexity_2d(black_box(&p), black_box(&unequal)).unwrap(),
            )
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
