//! Shared pair geometry, computed once per step for all models (SoA).

use crate::Vec3;

/// Pairs that some model may act on this step, with their geometry.
/// `n` points from i to j; `gap` is the surface separation (negative when overlapping).
#[derive(Debug, Clone, Default)]
pub struct PairBatch {
    /// First particle.
    pub i: Vec<u32>,
    /// Second particle.
    pub j: Vec<u32>,
    /// Unit normal from i to j.
    pub n: Vec<Vec3>,
    /// Centre distance, m.
    pub dist: Vec<f64>,
    /// Surface gap `dist - r_i - r_j`, m.
    pub gap: Vec<f64>,
    /// History slot (neighbour pairs: `history::NONE` when none; bonds: the bond index).
    pub slot: Vec<u32>,
    /// Whether the pair is bonded (neighbour batch), always true in the bond batch.
    pub bonded: Vec<bool>,
    /// Rest distance of the bond (bond batch only), m.
    pub rest: Vec<f64>,
}

impl PairBatch {
    /// Number of pairs.
    pub fn len(&self) -> usize {
        self.i.len()
    }

    /// True when empty.
    pub fn is_empty(&self) -> bool {
        self.i.is_empty()
    }

    /// Empty the batch, keeping its allocations.
    pub fn clear(&mut self) {
        self.i.clear();
        self.j.clear();
        self.n.clear();
        self.dist.clear();
        self.gap.clear();
        self.slot.clear();
        self.bonded.clear();
        self.rest.clear();
    }

    /// Append one pair (`rest` is only stored when `Some`).
    #[inline]
    #[allow(clippy::too_many_arguments)]
    pub fn push(&mut self, i: u32, j: u32, n: Vec3, dist: f64, gap: f64, slot: u32, bonded: bool, rest: Option<f64>) {
        self.i.push(i);
        self.j.push(j);
        self.n.push(n);
        self.dist.push(dist);
        self.gap.push(gap);
        self.slot.push(slot);
        self.bonded.push(bonded);
        if let Some(r) = rest {
            self.rest.push(r);
        }
    }
}
