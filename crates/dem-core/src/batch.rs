//! Shared pair geometry, computed once per step for all models.
//!
//! Two views of the same pairs. Central forces (van der Waals, capillary)
//! act on every listed pair and need only distances: they get contiguous
//! columns parallel to the neighbour list, which their loops vectorise over.
//! Contact laws (friction, bonds) act on the few pairs that touch and read
//! every field of a pair together: they get one record per pair.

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

/// Every listed neighbour pair as columns, index k for the k-th pair of the
/// neighbour list, beyond the models' ranges too (each model applies its own
/// range). `ij`, `r_i`, `r_j` are refreshed at each list rebuild (radii are
/// constant during a scene), the rest every step.
#[derive(Debug, Clone, Default)]
pub struct PairColumns {
    /// The two particles of each pair (i < j).
    pub ij: Vec<[u32; 2]>,
    /// Radius of i, m.
    pub r_i: Vec<f64>,
    /// Radius of j, m.
    pub r_j: Vec<f64>,
    /// Separation x_j - x_i, x component, m. Not normalised: the central
    /// forces are scattered along it (see [`crate::ForceAccum::radial`]),
    /// which saves a division per pair.
    pub dx: Vec<f64>,
    /// Separation, y component, m.
    pub dy: Vec<f64>,
    /// Separation, z component, m.
    pub dz: Vec<f64>,
    /// Centre distance, m.
    pub dist: Vec<f64>,
    /// Surface gap, m.
    pub gap: Vec<f64>,
}

impl PairColumns {
    /// Number of pairs.
    pub fn len(&self) -> usize {
        self.ij.len()
    }

    /// True when empty.
    pub fn is_empty(&self) -> bool {
        self.ij.is_empty()
    }
}

/// Pairs that some model may act on this step, with their geometry.
#[derive(Debug, Clone, Default)]
pub struct PairBatch {
    /// Records of the pairs contact laws act on. Neighbour batch: the
    /// unbonded listed pairs whose gap is below the scene's history gap
    /// (touching pairs; a bond acts through the bond batch instead). Bond
    /// batch: every bond.
    pub pairs: Vec<PairGeom>,
    /// Neighbour batch: every listed pair as columns (empty for bonds).
    pub cols: PairColumns,
    /// Neighbour batch, while a model whose [`crate::PairModel::near_pairs`]
    /// is true is called: the indices into `cols`, ascending, of the listed
    /// pairs that can come within its range before the next list build.
    /// Empty otherwise.
    pub near: Vec<u32>,
}

impl PairBatch {
    /// Number of records.
    pub fn len(&self) -> usize {
        self.pairs.len()
    }

    /// True when there are no records.
    pub fn is_empty(&self) -> bool {
        self.pairs.is_empty()
    }
}
