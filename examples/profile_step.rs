//! One scene stepped in a loop, for profilers (callgrind counts instructions
//! regardless of machine load):
//! `cargo run --release --example profile_step -- STEPS [SCENE] [SET]`.
//!
//! SCENE: `compacted` (the compacted aggregate without necks) or K (the
//! generated aggregate tiled K times, N = 150 K; default 1, 70 % necked).
//! SET: `restructuring` (default), `bond-friction-vdw`, `no-capillary` or
//! `contact-laws` (see `common::Set`). A fourth argument K steps with
//! `dem_core::Respa`, van der Waals and capillary every K steps.

#[path = "../benches/common/mod.rs"]
mod common;

use common::Set;
use dem_core::{Integrator, Respa, VelocityVerlet};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let n: usize = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(20000);
    let set = match args.get(3) {
        None => Set::Restructuring,
        Some(s) => Set::parse(s).unwrap_or_else(|| {
            eprintln!("profile_step: unknown model set {s:?}");
            std::process::exit(2)
        }),
    };
    let (mut p, mut sc) = if args.get(2).map(String::as_str) == Some("compacted") {
        let (pos, rad) = common::compacted();
        common::build(pos, rad, set, 0.0)
    } else {
        let copies = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(1);
        let (pos, rad) = common::tiled(copies);
        common::build(pos, rad, set, 0.7)
    };
    let mut integ: Box<dyn Integrator> = match args.get(4).and_then(|s| s.parse().ok()) {
        Some(k) => {
            sc.set_slow_models(&["vdw", "capillary"]).unwrap();
            Box::new(Respa::new(k).unwrap())
        }
        None => Box::new(VelocityVerlet),
    };
    let t = std::time::Instant::now();
    for _ in 0..n {
        integ.step(&mut p, &mut sc, 5e-15).unwrap();
    }
    println!(
        "{:.2} us/step over {n} steps, {} neighbour-list builds; N = {}, listed pairs = {}, bonds = {}, contacts = {}",
        t.elapsed().as_secs_f64() / n as f64 * 1e6,
        sc.state.neighbors.builds,
        p.len(),
        sc.state.neighbors.pairs.len(),
        sc.state.bonds.len(),
        sc.contact_count()
    );
}
