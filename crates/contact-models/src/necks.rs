//! Choosing which touching pairs are joined by sintered necks.

use crate::{check, ParamError};
use dem_core::{NeighborList, Vec3};
use rand::seq::SliceRandom;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// How necks are assigned (TOML: `necking`, `d_crit`, `acyclic`, `neck_seed`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct NeckRule {
    /// Fraction of candidate pairs that become bonded, in [0, 1].
    pub fraction: f64,
    /// Pairs with surface gap below this are candidates, m.
    pub d_crit: f64,
    /// Keep the neck graph a forest: drop candidates that would close a
    /// cycle (what the authors' code does: 149 necks for its 150-particle
    /// aggregate). Off by default: every touching pair of a real aggregate
    /// can carry a neck.
    pub acyclic: bool,
    /// Seed of the random subset.
    pub seed: u64,
}

impl NeckRule {
    /// Validate the rule.
    pub fn validate(&self) -> Result<(), ParamError> {
        check("necking", self.fraction, 0.0, false)?;
        if self.fraction > 1.0 {
            return Err(ParamError {
                name: "necking",
                value: self.fraction,
                reason: "must be <= 1".into(),
            });
        }
        check("bond.d_crit", self.d_crit, 0.0, false)?;
        Ok(())
    }
}

fn find(parent: &mut [u32], mut x: u32) -> u32 {
    while parent[x as usize] != x {
        parent[x as usize] = parent[parent[x as usize] as usize];
        x = parent[x as usize];
    }
    x
}

/// Candidate pairs (gap < d_crit, sorted), then a seeded shuffle; with
/// `acyclic`, candidates closing a cycle are dropped in shuffled order; the
/// first round(fraction x remaining) become necks. Returns (necks, candidates).
pub fn select_necks(
    pos: &[Vec3],
    radii: &[f64],
    rule: &NeckRule,
) -> Result<(Vec<[u32; 2]>, usize), ParamError> {
    rule.validate()?;
    let r_max = radii.iter().copied().fold(0.0, f64::max);
    let mut nl = NeighborList::new(2.0 * r_max + rule.d_crit.max(1e-30), 0.0, 1);
    nl.build(pos);
    let mut cand: Vec<[u32; 2]> = nl
        .pairs
        .iter()
        .copied()
        .filter(|&[i, j]| {
            (pos[j as usize] - pos[i as usize]).norm() - radii[i as usize] - radii[j as usize]
                < rule.d_crit
        })
        .collect();
    let total = cand.len();
    cand.shuffle(&mut ChaCha8Rng::seed_from_u64(rule.seed));
    if rule.acyclic {
        let mut parent: Vec<u32> = (0..pos.len() as u32).collect();
        cand.retain(|&[i, j]| {
            let (a, b) = (find(&mut parent, i), find(&mut parent, j));
            if a == b {
                false
            } else {
                parent[a as usize] = b;
                true
            }
        });
    }
    let keep = (rule.fraction * cand.len() as f64).round() as usize;
    cand.truncate(keep);
    cand.sort_unstable();
    Ok((cand, total))
}
