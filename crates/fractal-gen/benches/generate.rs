//! Criterion benchmark of `fractal_gen::generate` at the paper's fresh-soot law
//! (Df = 1.8, kf = 1.4) for N = 150, 1000 and 10000, plus a compact law (Df = 2.5, kf = 2).

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use fractal_gen::{generate, Params};
use std::time::Duration;

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("generate");
    for &(n, df, kf, samples, secs) in &[
        (150usize, 1.8, 1.4, 100usize, 5u64),
        (1000, 1.8, 1.4, 30, 8),
        (10000, 1.8, 1.4, 10, 20),
        (150, 2.5, 2.0, 30, 5),
        (1000, 2.5, 2.0, 10, 10),
    ] {
        g.sample_size(samples)
            .measurement_time(Duration::from_secs(secs));
        let id = BenchmarkId::new(format!("df{df}_kf{kf}"), n);
        let mut seed = 0u64;
        g.bench_function(id, |b| {
            b.iter(|| {
                // A new seed per iteration: the time is the mean over aggregates.
                seed += 1;
                generate(&Params::new(n, df, kf).with_seed(seed)).expect("feasible")
            })
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
