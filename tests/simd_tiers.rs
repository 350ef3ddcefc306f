//! The vectorised loops give the same bits on every instruction-set tier
//! (`dem_core::simd`): the same scenes stepped with each tier this CPU runs
//! end in bit-identical states. No tier enables FMA, so this must hold
//! exactly; a difference of one ulp would show that some loop is not plain
//! IEEE arithmetic. Its own test binary: the tier is a process-wide setting.

#[path = "../benches/common/mod.rs"]
#[allow(dead_code)] // the bench scenes; this file uses two of them
mod common;

use common::Set;
use dem_core::simd::{self, Tier};
use dem_core::{Integrator, VelocityVerlet};

/// Bits of every position, velocity, angular velocity, force and torque,
/// and of every model's stored energy and dissipated work, after the scene's
/// 2,000 warm-up steps and `steps` more.
fn final_state(tier: Tier, compacted: bool, steps: usize) -> Vec<u64> {
    simd::set_tier(tier).expect("the tier was checked to be supported");
    let (mut p, mut sc) = if compacted {
        let (pos, rad) = common::compacted();
        common::build(pos, rad, Set::Restructuring, 0.0)
    } else {
        let (pos, rad) = common::aggregate();
        common::build(pos, rad, Set::Restructuring, 0.7)
    };
    let mut vv = VelocityVerlet;
    for _ in 0..steps {
        vv.step(&mut p, &mut sc, 5e-15).unwrap();
    }
    let e = sc.energy(&mut p);
    let mut bits = common::state_bits(&p);
    // Each model's stored energy and dissipated work on its own: in a total,
    // the work's last bits would be rounded away.
    bits.extend(e.stored.iter().chain(&e.dissipated).map(|s| s.1.to_bits()));
    bits
}

#[test]
fn every_tier_gives_the_same_bits() {
    let tiers: Vec<Tier> = Tier::ALL.into_iter().filter(|t| t.supported()).collect();
    assert_eq!(tiers[0], Tier::Portable, "every CPU runs the portable tier");
    if tiers.len() < 2 {
        // Nothing to compare on this CPU; say so rather than pass silently.
        eprintln!("every_tier_gives_the_same_bits: this CPU runs only the portable tier, nothing compared");
    }
    // 70 % necks (bonds, few contacts) and the compacted aggregate without
    // necks (hundreds of frictional contacts, a third of them slipping).
    for compacted in [false, true] {
        let reference = final_state(Tier::Portable, compacted, 1000);
        for &t in &tiers[1..] {
            let got = final_state(t, compacted, 1000);
            let first = reference.iter().zip(&got).position(|(a, b)| a != b);
            assert!(
                first.is_none(),
                "{} differs from portable (compacted: {compacted}) at value {first:?}",
                t.name()
            );
        }
    }
    simd::set_tier(Tier::best()).unwrap();
}
