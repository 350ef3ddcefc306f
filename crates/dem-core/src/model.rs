//! The force-model trait and the buffers models write into.

use crate::{PairBatch, Particles, Vec3};

/// Which pairs a model acts on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PairSource {
    /// The persistent bond list, whatever the distance.
    Bonds,
    /// Neighbour-list pairs: all of them as columns, the touching ones also
    /// as records (bonded or not; the model checks `PairGeom::bonded` itself).
    Neighbours,
}

/// Resultant forces and torques of one evaluation, plus what the model
/// being evaluated dissipates.
#[derive(Debug, Clone, Default)]
pub struct ForceAccum {
    /// Force on each particle, N.
    pub force: Vec<Vec3>,
    /// Torque on each particle, N m.
    pub torque: Vec<Vec3>,
    /// Central force on i for each pair of the neighbour batch's columns (the
    /// current block), divided by the centre distance, N/m (positive: toward
    /// j). Central models (van der Waals, capillary) add to it instead of
    /// scattering; the core scatters the sum once per pair, times the
    /// separation x_j - x_i. Divided by the distance because the models fold
    /// that division into their own: the unit normal of every listed pair is
    /// never needed.
    pub radial: Vec<f64>,
    /// Power of the dashpots at this evaluation, W. The core integrates it
    /// over time with the quadrature its integrator implies.
    pub power: f64,
    /// Energy lost in discrete events of this step (friction slip), J.
    pub dissipated: f64,
}

impl ForceAccum {
    /// Zeroed buffers for `n` particles.
    pub fn new(n: usize) -> Self {
        Self {
            force: vec![Vec3::zeros(); n],
            torque: vec![Vec3::zeros(); n],
            radial: Vec::new(),
            power: 0.0,
            dissipated: 0.0,
        }
    }

    /// Zero all entries, resizing to `n`.
    pub fn reset(&mut self, n: usize) {
        self.force.clear();
        self.force.resize(n, Vec3::zeros());
        self.torque.clear();
        self.torque.resize(n, Vec3::zeros());
        self.power = 0.0;
        self.dissipated = 0.0;
    }
}

/// A model's view of the history records: `record(slot)` is its own
/// `history_len()` values inside each pair's record.
pub struct HistoryMut<'a> {
    /// All records.
    pub data: &'a mut [f64],
    /// Values per record.
    pub width: usize,
    /// This model's offset inside a record.
    pub offset: usize,
}

impl HistoryMut<'_> {
    /// This model's part of record `slot`.
    #[inline]
    pub fn record(&mut self, slot: u32, len: usize) -> &mut [f64] {
        let s = slot as usize * self.width + self.offset;
        &mut self.data[s..s + len]
    }
}

/// Read-only counterpart of [`HistoryMut`].
#[derive(Clone, Copy)]
pub struct HistoryRef<'a> {
    /// All records.
    pub data: &'a [f64],
    /// Values per record.
    pub width: usize,
    /// This model's offset inside a record.
    pub offset: usize,
}

impl HistoryRef<'_> {
    /// This model's part of record `slot`.
    #[inline]
    pub fn record(&self, slot: u32, len: usize) -> &[f64] {
        let s = slot as usize * self.width + self.offset;
        &self.data[s..s + len]
    }
}

/// Spring stiffnesses of a model, for the critical time-step estimate.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Stiffness {
    /// Normal spring, N/m.
    pub normal: f64,
    /// Tangential spring, N/m.
    pub tangential: f64,
    /// Rolling spring (quasi-force per length), N/m.
    pub rolling: f64,
    /// Torsion spring, N/m.
    pub torsion: f64,
}

/// Dashpot coefficients of a model, for the critical time-step estimate.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Damping {
    /// Normal dashpot, kg/s.
    pub normal: f64,
    /// Tangential dashpot, kg/s.
    pub tangential: f64,
    /// Rolling dashpot, kg/s.
    pub rolling: f64,
    /// Torsion dashpot, kg/s.
    pub torsion: f64,
}

/// A pair force law evaluated over a whole batch: one virtual call per model
/// per step. Forces and torques are equal and opposite (Newton's third law) and
/// conserve angular momentum; implementors test that.
pub trait PairModel: Send + Sync {
    /// Short name for reports and errors.
    fn name(&self) -> &'static str;

    /// Which pairs the model acts on.
    fn source(&self) -> PairSource;

    /// Largest centre distance (m) at which the model acts on two particles
    /// of radius at most `r_max`. The Verlet radius must exceed it.
    /// Ignored for [`PairSource::Bonds`].
    fn range(&self, r_max: f64) -> f64;

    /// Whether `accumulate` reads only the pairs of [`PairBatch::near`]
    /// rather than every listed pair: worth it for a model whose range is
    /// well inside the Verlet radius. Ignored for [`PairSource::Bonds`].
    fn near_pairs(&self) -> bool {
        false
    }

    /// Whether `accumulate` reads only the records of the touching pairs
    /// ([`PairBatch::pairs`]) and applies its forces itself, leaving
    /// `radial` alone (a contact law). When every neighbour model of an
    /// evaluation does, the scene computes the geometry of the contact
    /// candidates only, and scatters no central forces. Ignored for
    /// [`PairSource::Bonds`].
    fn records_only(&self) -> bool {
        false
    }

    /// Values of per-pair history the model keeps (springs).
    fn history_len(&self) -> usize {
        0
    }

    /// Surface gap below which an unbonded neighbour pair needs a history
    /// record (e.g. 0 for contact springs). The record is cleared when the pair
    /// leaves it. `None`: the model keeps no neighbour history.
    fn history_gap(&self) -> Option<f64> {
        None
    }

    /// Energy held in one history record of this model (its springs), J.
    /// When a contact's record is cleared this energy is lost to the system
    /// and counted as dissipated by the model.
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

    /// Add this model's forces and torques for every applicable pair of
    /// `batch` into `out`, advancing its springs by their rates times `dt`
    /// (`dt = 0` evaluates without advancing); add the dashpot power to
    /// `out.power` and energy lost in slip events to `out.dissipated`. A
    /// neighbour model is called once per block of the neighbour list, each
    /// listed pair in one block: the calls' contributions add up.
    fn accumulate(
        &self,
        batch: &PairBatch<'_>,
        p: &Particles,
        hist: HistoryMut<'_>,
        out: &mut ForceAccum,
        dt: f64,
    );

    /// Energy stored by the model over `batch` at the current state, J
    /// (for a neighbour model, summed over the blocks by the scene).
    fn stored_energy(&self, batch: &PairBatch<'_>, p: &Particles, hist: HistoryRef<'_>) -> f64;
}
