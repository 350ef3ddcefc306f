//! Shared pair geometry, computed once per step for all models.
//!
//! Stored as an array of small records: every model reads all fields of a
//! pair together, so one contiguous record per pair is the cache-friendly
//! layout, and filling it costs one capacity check per pair.

use crate::Vec3;

/// Geometry of one pair. `n` points from i to j; `gap` is the surface
/// separation (negative when overlapping).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PairGeom {
    /// Unit normal from i to j.
    pub n: Vec3,
    /// Centre distance, m.
    pub dist: f64,
    /// Surface gap `dist - r_i - r_j`, m.
    pub gap: f64,
    /// Rest distance of the bond (bond batch only; 0 otherwise), m.
    pub rest: f64,
    /// First particle.
    pub i: u32,
    /// Second particle.
    pub j: u32,
    /// History slot (neighbour pairs: `history::NONE` when none; bonds: the bond index).
    pub slot: u32,
    /// Whether the pair is bonded (always true in the bond batch).
    pub bonded: bool,
}

/// Pairs that some model may act on this step, with their geometry.
#[derive(Debug, Clone, Default)]
pub struct PairBatch {
    /// The pairs.
    pub pairs: Vec<PairGeom>,
    /// `pairs[k].dist` as a contiguous column, for central-force loops the
    /// compiler can vectorise. Deliberately redundant: dropping `dist` from the
    /// record (56-byte instead of 64-byte records) cost 2 % more instructions
    /// per step in the batch fill.
    pub dist: Vec<f64>,
}

impl PairBatch {
    /// Number of pairs.
    pub fn len(&self) -> usize {
        self.pairs.len()
    }

    /// True when empty.
    pub fn is_empty(&self) -> bool {
        self.pairs.is_empty()
    }

    /// Empty the batch, keeping its allocation.
    pub fn clear(&mut self) {
        self.pairs.clear();
        self.dist.clear();
    }
}
