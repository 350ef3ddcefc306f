//! Shared pair geometry, computed once per step for all models.
//!
//! Two views of the same pairs. Central forces (van der Waals, capillary)
//! act on every listed pair and need only distances: they get contiguous
//! columns parallel to the neighbour list, which their loops vectorise over.
//! Contact laws (friction, bonds) act on the few pairs that touch and read
//! every field of a pair together: they get one record per pair.
//!
//! The neighbour list reaches the models in blocks of consecutive pairs (at
//! most [`PAIR_BLOCK`] by default), each model called once per block, so
//! that a block's columns stay in cache from the geometry through every
//! model to the scatter. A list that fits one block (up to a few hundred
//! particles) is one call per model per step.

use crate::Vec3;

/// Most listed pairs per neighbour batch, by default
/// ([`crate::Scene::set_pair_block`]). A block's columns, records and lists
/// take about 80 bytes per pair, 160 kB in all: they stay in a second-level
/// cache of 256 kB or more, with room for the particles they touch.
pub const PAIR_BLOCK: usize = 2048;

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

/// The listed neighbour pairs of one block as columns, index k for the k-th
/// pair of the block, beyond the models' ranges too (each model applies its
/// own range).
#[derive(Debug, Clone, Copy, Default)]
pub struct PairColumns<'a> {
    /// The two particles of each pair (i < j).
    pub ij: &'a [[u32; 2]],
    /// Radius of i, m.
    pub r_i: &'a [f64],
    /// Radius of j, m.
    pub r_j: &'a [f64],
    /// Separation x_j - x_i, x component, m. Not normalised: the central
    /// forces are scattered along it (see [`crate::ForceAccum::radial`]),
    /// which saves a division per pair.
    pub dx: &'a [f64],
    /// Separation, y component, m.
    pub dy: &'a [f64],
    /// Separation, z component, m.
    pub dz: &'a [f64],
    /// Centre distance, m.
    pub dist: &'a [f64],
    /// Surface gap, m.
    pub gap: &'a [f64],
}

impl PairColumns<'_> {
    /// Number of pairs.
    pub fn len(&self) -> usize {
        self.ij.len()
    }

    /// True when empty.
    pub fn is_empty(&self) -> bool {
        self.ij.is_empty()
    }
}

/// Pairs that some model may act on, with their geometry: the bonds, or one
/// block of the neighbour list.
#[derive(Debug, Clone, Copy, Default)]
pub struct PairBatch<'a> {
    /// Records of the pairs contact laws act on. Neighbour batch: the
    /// unbonded pairs of the block whose gap is below the scene's history
    /// gap (touching pairs; a bond acts through the bond batch instead).
    /// Bond batch: every bond.
    pub pairs: &'a [PairGeom],
    /// Neighbour batch: the block's pairs as columns (empty for bonds).
    pub cols: PairColumns<'a>,
    /// Neighbour batch, when the model's [`crate::PairModel::near_pairs`] is
    /// true: the indices into `cols`, ascending, of the block's pairs that can
    /// come within its range before the next list build. Empty otherwise.
    pub near: &'a [u32],
}

impl<'a> PairBatch<'a> {
    /// A batch of records only (the bond batch).
    pub fn of_records(pairs: &'a [PairGeom]) -> Self {
        Self {
            pairs,
            ..Self::default()
        }
    }

    /// Number of records.
    pub fn len(&self) -> usize {
        self.pairs.len()
    }

    /// True when there are no records.
    pub fn is_empty(&self) -> bool {
        self.pairs.is_empty()
    }
}
