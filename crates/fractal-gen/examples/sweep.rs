//! Sweep the (Df, kf) grid and print success, time and search counters per point.
//! `cargo run --release -p fractal-gen --example sweep -- 150 3` (N, seeds per point).

use std::time::Instant;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let n: usize = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(150);
    let seeds: u64 = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(3);
    let sigma: Option<f64> = args.get(3).and_then(|s| s.parse().ok());
    for df10 in [15, 16, 17, 18, 19, 20, 21, 22, 23, 24, 25] {
        for kf10 in [10, 12, 14, 16, 18, 20] {
            let (df, kf) = (df10 as f64 / 10.0, kf10 as f64 / 10.0);
            let mut ok = 0;
            let mut worst: f64 = 0.0;
            let mut fails = 0;
            let mut restarts = 0;
            let mut msg = String::new();
            for s in 0..seeds {
                let mut p = fractal_gen::Params::new(n, df, kf).with_seed(s);
                if let Some(sg) = sigma {
                    p = p.with_lognormal(sg);
                }
                let t = Instant::now();
                match fractal_gen::generate_with_report(&p) {
                    Ok((_, r)) => {
                        ok += 1;
                        fails += r.failed_merges;
                        restarts += r.restarts;
                    }
                    Err(e) => msg = e.to_string(),
                }
                worst = worst.max(t.elapsed().as_secs_f64());
            }
            println!("df {df:.1} kf {kf:.1}: ok {ok}/{seeds} worst {:.4}s failed_merges {fails} restarts {restarts} {msg}", worst);
        }
    }
}
