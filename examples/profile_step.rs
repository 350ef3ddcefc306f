//! One scene stepped in a loop, for profilers (callgrind counts instructions
//! regardless of machine load): `cargo run --release --example profile_step -- 20000`.

#[path = "../benches/common/mod.rs"]
mod common;

use dem_core::{Integrator, VelocityVerlet};

fn main() {
    // `-- STEPS compacted` profiles the compacted aggregate without necks.
    let (mut p, mut sc) = if std::env::args().nth(2).as_deref() == Some("compacted") {
        let (pos, rad) = common::compacted();
        common::build(pos, rad, true, 0.0)
    } else {
        let (pos, rad) = common::tiled(1);
        common::build(pos, rad, true, 0.7)
    };
    let mut vv = VelocityVerlet;
    let n: usize = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(20000);
    let t = std::time::Instant::now();
    for _ in 0..n {
        vv.step(&mut p, &mut sc, 5e-15).unwrap();
    }
    println!(
        "{:.2} us/step over {n} steps, {} neighbour-list builds",
        t.elapsed().as_secs_f64() / n as f64 * 1e6,
        sc.state.neighbors.builds
    );
}
