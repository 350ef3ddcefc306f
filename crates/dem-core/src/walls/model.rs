//! The surface-model trait and the buffers surface models read and write.

use crate::model::{Damping, HistoryMut, HistoryRef, Stiffness};
use crate::{Particles, Vec3};

/// One (particle, wall) pair within some surface model's range: the
/// geometry of the closest point of the wall (over all facets of a mesh).
/// `n` points from the particle centre toward the closest point (the wall
/// plays j of the pair convention).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WallContact {
    /// Unit normal from the particle centre toward the closest point.
    pub n: Vec3,
    /// Distance to the closest point minus the radius (negative when
    /// overlapping), m.
    pub gap: f64,
    /// Closest point of the wall, m.
    pub point: Vec3,
    /// Velocity of the wall (at the closest point: walls only translate), m/s.
    pub v_wall: Vec3,
    /// The particle.
    pub i: u32,
    /// The wall (its index in [`crate::walls::Walls`]).
    pub wall: u32,
    /// History record of the pair ([`crate::history::NONE`] when the pair
    /// has none: its gap is not below the history gap of its wall).
    pub slot: u32,
}

/// The (particle, wall) pairs a surface model acts on at one evaluation: those
/// of its walls whose gap is below its range, ordered by particle then wall.
#[derive(Debug, Clone, Copy, Default)]
pub struct WallBatch<'a> {
    /// The pairs.
    pub contacts: &'a [WallContact],
}

/// What a surface model returns for each pair of its batch (parallel to
/// [`WallBatch::contacts`]), plus its dissipation. The core applies the
/// forces to the particles and their opposites to the walls, one pair at a
/// time in batch order (deterministic, Newton's third law by construction).
#[derive(Debug, Clone, Default)]
pub struct WallAccum {
    /// Force on the particle of each pair, N.
    pub force: Vec<Vec3>,
    /// Torque on the particle of each pair about its centre, N m. The wall
    /// receives the opposite of the pair's force and of its torque about any
    /// point, so angular momentum is conserved.
    pub torque: Vec<Vec3>,
    /// Dashpot power at this evaluation, W (integrated by the core).
    pub power: f64,
    /// Energy lost in discrete events of this step (friction slip), J.
    pub dissipated: f64,
}

impl WallAccum {
    /// Zeroed, for `len` pairs.
    pub fn reset(&mut self, len: usize) {
        self.force.clear();
        self.force.resize(len, Vec3::zeros());
        self.torque.clear();
        self.torque.resize(len, Vec3::zeros());
        self.power = 0.0;
        self.dissipated = 0.0;
    }
}

/// A particle-wall force law evaluated over a whole batch: one virtual call
/// per model per step (the counterpart of [`crate::PairModel`]). A model is
/// given the walls it acts on when the walls are composed
/// ([`crate::walls::Walls::new`]), each model with its own coefficients.
pub trait SurfaceModel: Send + Sync {
    /// Short name for reports and errors.
    fn name(&self) -> &'static str;

    /// Largest surface gap at which the model acts, m (0 for a contact law).
    fn range(&self) -> f64;

    /// Values of per-pair history the model keeps (springs).
    fn history_len(&self) -> usize {
        0
    }

    /// Gap below which a (particle, wall) pair needs a history record; it is
    /// cleared, its energy counted as dissipated, when the pair leaves it.
    /// `None`: no history.
    fn history_gap(&self) -> Option<f64> {
        None
    }

    /// Energy held in one history record of this model, J.
    fn history_energy(&self, _record: &[f64]) -> f64 {
        0.0
    }

    /// Spring stiffnesses, for the stability limit.
    fn stiffness(&self) -> Stiffness {
        Stiffness::default()
    }

    /// Dashpot coefficients, for the stability limit.
    fn damping(&self) -> Damping {
        Damping::default()
    }

    /// Add the force and torque on the particle of every applicable pair of
    /// `batch` into `out` (index k for pair k), advancing springs by their
    /// rates times `dt` (0: evaluate without advancing); add the dashpot
    /// power to `out.power` and slip losses to `out.dissipated`.
    fn accumulate(
        &self,
        batch: &WallBatch<'_>,
        p: &Particles,
        hist: HistoryMut<'_>,
        out: &mut WallAccum,
        dt: f64,
    );

    /// Energy stored by the model over `batch` at the current state, J.
    fn stored_energy(&self, batch: &WallBatch<'_>, p: &Particles, hist: HistoryRef<'_>) -> f64;
}
