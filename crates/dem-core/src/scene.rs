//! A scene: the composed force models and the interaction state they share.

use crate::history::NONE;
use crate::model::{HistoryMut, HistoryRef, Stiffness};
use crate::{
    BondList, CoreError, ForceAccum, NeighborList, PairBatch, PairGeom, PairHistory, PairModel,
    PairSource, Particles, StepError,
};
use serde::{Deserialize, Serialize};

/// Everything about the interactions that evolves in time: the part of a
/// scene a checkpoint must save (models are rebuilt from the configuration).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct SceneState {
    /// Simulated time, s.
    pub time: f64,
    /// Completed steps.
    pub step: u64,
    /// Verlet neighbour list.
    pub neighbors: NeighborList,
    /// Sparse history of unbonded neighbour pairs.
    pub history: PairHistory,
    /// Persistent bonds and their springs.
    pub bonds: BondList,
    /// Whether each listed neighbour pair is bonded (parallel to the list).
    pair_bonded: Vec<bool>,
    /// Work dissipated so far by each model, J.
    pub dissipated: Vec<f64>,
    /// Dashpot power of each model at the latest evaluation, W.
    pub last_power: Vec<f64>,
    /// Whether `Particles::force/torque` hold the forces of the current state.
    pub forces_valid: bool,
}

/// How a step's dashpot work follows from the dashpot powers at its ends,
/// as the integrator applies its forces.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Quadrature {
    /// Forces act half a step at each end (kick-drift-kick): the mean power.
    Trapezoid,
    /// The force from the start of the step acts over the whole step.
    Left,
}

/// Energies of the current state, for conservation checks.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct EnergyReport {
    /// Translational kinetic energy, J.
    pub kinetic_translational: f64,
    /// Rotational kinetic energy, J.
    pub kinetic_rotational: f64,
    /// Energy stored by each model (springs, van der Waals, capillary), J.
    pub stored: Vec<(&'static str, f64)>,
    /// Work dissipated so far by each model, J.
    pub dissipated: Vec<(&'static str, f64)>,
}

impl EnergyReport {
    /// Kinetic plus stored energy, J.
    pub fn mechanical(&self) -> f64 {
        self.kinetic_translational
            + self.kinetic_rotational
            + self.stored.iter().map(|s| s.1).sum::<f64>()
    }
    /// Mechanical energy plus the dissipated work: conserved by the exact dynamics, J.
    pub fn total(&self) -> f64 {
        self.mechanical() + self.dissipated.iter().map(|s| s.1).sum::<f64>()
    }
}

/// Composed force models over a particle set. Holds only the models the
/// scene needs: each costs one virtual call per step over its batch.
pub struct Scene {
    models: Vec<Box<dyn PairModel>>,
    /// Offset of each model inside a history record (its source's record).
    offsets: Vec<usize>,
    /// The evolving interaction state.
    pub state: SceneState,
    nb_batch: PairBatch,
    bond_batch: PairBatch,
    accum: ForceAccum,
    /// Largest centre-distance range over neighbour models, m.
    max_range: f64,
    /// Gap below which unbonded neighbour pairs keep history (if any model does).
    history_gap: Option<f64>,
    has_neighbor_models: bool,
    has_bond_models: bool,
}

impl Scene {
    /// Compose `models` over `p` with the given bonds, Verlet radius (centre
    /// distance, m) and scheduled rebuild period. Fails when the Verlet radius
    /// does not exceed some model's range.
    pub fn new(
        models: Vec<Box<dyn PairModel>>,
        mut bonds: BondList,
        verlet_radius: f64,
        period: u32,
        p: &Particles,
    ) -> Result<Self, CoreError> {
        if !(verlet_radius.is_finite() && verlet_radius > 0.0) {
            return Err(CoreError::BadParameter {
                name: "verlet_radius",
                value: verlet_radius,
                reason: "must be finite and > 0",
            });
        }
        for (k, &[i, j]) in bonds.pairs.iter().enumerate() {
            if i == j || j as usize >= p.len() {
                return Err(CoreError::BadBond {
                    index: k,
                    i,
                    j,
                    reason: "refers to a missing particle or to itself",
                });
            }
        }
        let r_max = p.max_radius();
        let mut max_range: f64 = 0.0;
        let (mut nb_width, mut bond_width) = (0, 0);
        let mut offsets = Vec::with_capacity(models.len());
        let mut history_gap: Option<f64> = None;
        for m in &models {
            match m.source() {
                PairSource::Neighbours => {
                    let range = m.range(r_max);
                    // Written negated so that a NaN range is refused too.
                    #[allow(clippy::neg_cmp_op_on_partial_ord)]
                    if !(range < verlet_radius) {
                        return Err(CoreError::VerletTooShort {
                            verlet: verlet_radius,
                            model: m.name(),
                            range,
                        });
                    }
                    max_range = max_range.max(range);
                    offsets.push(nb_width);
                    nb_width += m.history_len();
                    if let Some(g) = m.history_gap() {
                        history_gap = Some(history_gap.map_or(g, |h: f64| h.max(g)));
                    }
                }
                PairSource::Bonds => {
                    offsets.push(bond_width);
                    bond_width += m.history_len();
                }
            }
        }
        bonds.set_width(bond_width);
        let has_neighbor_models = models.iter().any(|m| m.source() == PairSource::Neighbours);
        let has_bond_models = models.iter().any(|m| m.source() == PairSource::Bonds);
        let state = SceneState {
            time: 0.0,
            step: 0,
            neighbors: NeighborList::new(verlet_radius, verlet_radius - max_range, period),
            history: PairHistory::new(nb_width),
            bonds,
            pair_bonded: Vec::new(),
            dissipated: vec![0.0; models.len()],
            last_power: vec![0.0; models.len()],
            forces_valid: false,
        };
        Ok(Self {
            models,
            offsets,
            state,
            nb_batch: PairBatch::default(),
            bond_batch: PairBatch::default(),
            accum: ForceAccum::new(p.len()),
            max_range,
            history_gap,
            has_neighbor_models,
            has_bond_models,
        })
    }

    /// The composed models.
    pub fn models(&self) -> &[Box<dyn PairModel>] {
        &self.models
    }

    /// Replace the evolving state (resume from a checkpoint). The state must
    /// come from a scene built with the same models.
    pub fn restore(&mut self, state: SceneState) -> Result<(), CoreError> {
        if state.dissipated.len() != self.models.len() {
            return Err(CoreError::Length {
                what: "checkpoint models",
                expected: self.models.len(),
                got: state.dissipated.len(),
            });
        }
        self.state = state;
        Ok(())
    }

    /// Remove bond `k` (neck fracture); the pair interacts as a contact from now on.
    pub fn break_bond(&mut self, k: usize) {
        self.state.bonds.remove(k);
        self.refresh_bonded_flags();
    }

    /// Largest neighbour-model range (centre distance), m.
    pub fn max_range(&self) -> f64 {
        self.max_range
    }

    /// Stiffest springs over all models (component-wise maximum).
    pub fn stiffness(&self) -> Stiffness {
        self.models
            .iter()
            .map(|m| m.stiffness())
            .fold(Stiffness::default(), |a, b| Stiffness {
                normal: a.normal.max(b.normal),
                tangential: a.tangential.max(b.tangential),
                rolling: a.rolling.max(b.rolling),
                torsion: a.torsion.max(b.torsion),
            })
    }

    /// Largest angular frequency of one spring of the scene acting between
    /// two of the lightest particles, rad/s: sqrt(k / m_eff) with the
    /// effective inverse mass of each degree of freedom (rotation included
    /// through the lever arm r and inertia I). This is the undamped one-pair
    /// bound used by the conservation tests; strong dashpots and particles
    /// with several springs lower the stable time step below
    /// `stability_limit / max_pair_frequency` (the restructure scene applies
    /// a network- and damping-aware estimate before it runs).
    pub fn max_pair_frequency(&self, p: &Particles) -> f64 {
        let k = self.stiffness();
        let mut w2: f64 = 0.0;
        for i in 0..p.len() {
            let (im, ii, r) = (p.inv_mass[i], p.inv_inertia[i], p.radius[i]);
            let lever = r * r * ii;
            w2 = w2
                .max(2.0 * k.normal * im)
                .max(2.0 * k.tangential * (im + lever))
                .max(2.0 * k.rolling * lever)
                .max(2.0 * k.torsion * lever);
        }
        w2.sqrt()
    }

    fn refresh_bonded_flags(&mut self) {
        let st = &mut self.state;
        st.pair_bonded.clear();
        if st.bonds.is_empty() {
            st.pair_bonded.resize(st.neighbors.pairs.len(), false);
            return;
        }
        // Both lists sorted: one merge walk.
        let mut bonds = st.bonds.pairs.clone();
        bonds.sort_unstable();
        let mut k = 0;
        st.pair_bonded.extend(st.neighbors.pairs.iter().map(|pr| {
            while k < bonds.len() && bonds[k] < *pr {
                k += 1;
            }
            k < bonds.len() && bonds[k] == *pr
        }));
    }

    fn maybe_rebuild(&mut self, p: &Particles) {
        if !self.has_neighbor_models {
            return;
        }
        let st = &mut self.state;
        // Rebuild when due, or when the per-pair arrays do not match the list
        // (a fresh scene or a restored state); the remap then re-keys the history.
        if st.neighbors.needs_rebuild(&p.pos)
            || st.pair_bonded.len() != st.neighbors.pairs.len()
            || st.history.slot_of_pair.len() != st.neighbors.pairs.len()
        {
            let old = std::mem::take(&mut st.neighbors.pairs);
            st.neighbors.build(&p.pos);
            if st.history.slot_of_pair.len() != old.len() {
                st.history.slot_of_pair.resize(old.len(), NONE);
            }
            st.history.remap(&old, &st.neighbors.pairs);
            self.refresh_bonded_flags();
        }
    }

    fn fill_batches(&mut self, p: &Particles) {
        let pos = &p.pos;
        let rad = &p.radius;
        if self.has_bond_models {
            self.bond_batch.clear();
            let b = &mut self.bond_batch.pairs;
            let bonds = &self.state.bonds;
            b.extend(bonds.pairs.iter().zip(&bonds.rest).enumerate().map(
                |(k, (&[i, j], &rest))| {
                    let (iu, ju) = (i as usize, j as usize);
                    let d = pos[ju] - pos[iu];
                    let dist = d.norm();
                    PairGeom {
                        n: d / dist,
                        dist,
                        gap: dist - rad[iu] - rad[ju],
                        rest,
                        i,
                        j,
                        slot: k as u32,
                        bonded: true,
                    }
                },
            ));
            let b = &mut self.bond_batch;
            b.dist.extend(b.pairs.iter().map(|g| g.dist));
        }
        if self.has_neighbor_models {
            self.nb_batch.clear();
            let b = &mut self.nb_batch.pairs;
            let st = &mut self.state;
            b.reserve(st.neighbors.pairs.len());
            let r2 = self.max_range * self.max_range;
            let hist = &mut st.history;
            for (k, (&[i, j], &bonded)) in
                st.neighbors.pairs.iter().zip(&st.pair_bonded).enumerate()
            {
                let (iu, ju) = (i as usize, j as usize);
                let d = pos[ju] - pos[iu];
                let d2 = d.norm_squared();
                let (ri, rj) = (rad[iu], rad[ju]);
                if let Some(g) = self.history_gap {
                    let lim = ri + rj + g;
                    if !bonded && d2 < lim * lim {
                        hist.ensure(k);
                    } else if hist.slot_of_pair[k] != NONE {
                        // Contact lost: the springs reset and their energy is dissipated.
                        let s = hist.slot_of_pair[k] as usize * hist.width;
                        let rec = &hist.data[s..s + hist.width];
                        for (m, model) in self.models.iter().enumerate() {
                            if model.source() == PairSource::Neighbours && model.history_len() > 0 {
                                let o = self.offsets[m];
                                st.dissipated[m] +=
                                    model.history_energy(&rec[o..o + model.history_len()]);
                            }
                        }
                        hist.clear(k);
                    }
                }
                if d2 < r2 {
                    let dist = d2.sqrt();
                    let slot = if self.history_gap.is_some() {
                        hist.slot_of_pair[k]
                    } else {
                        NONE
                    };
                    b.push(PairGeom {
                        n: d * (1.0 / dist),
                        dist,
                        gap: dist - ri - rj,
                        rest: 0.0,
                        i,
                        j,
                        slot,
                        bonded,
                    });
                    self.nb_batch.dist.push(dist);
                }
            }
        }
    }

    /// Evaluate all models at the current state into `p.force`/`p.torque`,
    /// advancing springs by `dt` (0 at the first evaluation), and add the
    /// dashpot work of the step by `rule`. Rebuilds the neighbour list when needed.
    pub fn compute_forces(&mut self, p: &mut Particles, dt: f64, rule: Quadrature) {
        self.maybe_rebuild(p);
        self.fill_batches(p);
        self.accum.reset(p.len());
        self.accum.radial.clear();
        self.accum.radial.resize(self.nb_batch.len(), 0.0);
        for (k, m) in self.models.iter().enumerate() {
            self.accum.dissipated = 0.0;
            self.accum.power = 0.0;
            let (batch, data, width) = match m.source() {
                PairSource::Bonds => (
                    &self.bond_batch,
                    &mut self.state.bonds.history[..],
                    self.state.bonds.width,
                ),
                PairSource::Neighbours => (
                    &self.nb_batch,
                    &mut self.state.history.data[..],
                    self.state.history.width,
                ),
            };
            let hist = HistoryMut {
                data,
                width,
                offset: self.offsets[k],
            };
            m.accumulate(batch, p, hist, &mut self.accum, dt);
            let (p0, p1) = (self.state.last_power[k], self.accum.power);
            self.state.dissipated[k] += self.accum.dissipated
                + dt * match rule {
                    Quadrature::Trapezoid => 0.5 * (p0 + p1),
                    Quadrature::Left => p0,
                };
            self.state.last_power[k] = p1;
        }
        for (g, &fr) in self.nb_batch.pairs.iter().zip(&self.accum.radial) {
            if fr != 0.0 {
                let f = g.n * fr;
                self.accum.force[g.i as usize] += f;
                self.accum.force[g.j as usize] -= f;
            }
        }
        std::mem::swap(&mut p.force, &mut self.accum.force);
        std::mem::swap(&mut p.torque, &mut self.accum.torque);
        self.state.neighbors.tick();
        self.state.forces_valid = true;
    }

    /// Compute the forces of the initial state if they are not valid yet.
    pub fn ensure_forces(&mut self, p: &mut Particles) {
        if !self.state.forces_valid {
            p.predict_damping_velocities(0.0);
            self.compute_forces(p, 0.0, Quadrature::Left);
        }
    }

    /// Energies of the current state (valid after a completed step or
    /// [`Scene::ensure_forces`]).
    pub fn energy(&mut self, p: &mut Particles) -> EnergyReport {
        self.ensure_forces(p);
        let mut stored = Vec::with_capacity(self.models.len());
        for (k, m) in self.models.iter().enumerate() {
            let (batch, data, width) = match m.source() {
                PairSource::Bonds => (
                    &self.bond_batch,
                    &self.state.bonds.history[..],
                    self.state.bonds.width,
                ),
                PairSource::Neighbours => (
                    &self.nb_batch,
                    &self.state.history.data[..],
                    self.state.history.width,
                ),
            };
            stored.push((
                m.name(),
                m.stored_energy(
                    batch,
                    p,
                    HistoryRef {
                        data,
                        width,
                        offset: self.offsets[k],
                    },
                ),
            ));
        }
        EnergyReport {
            kinetic_translational: p.kinetic_translational(),
            kinetic_rotational: p.kinetic_rotational(),
            stored,
            dissipated: self
                .models
                .iter()
                .zip(&self.state.dissipated)
                .map(|(m, d)| (m.name(), *d))
                .collect(),
        }
    }

    /// Unbonded neighbour pairs currently holding a history record (contacts).
    pub fn contact_count(&self) -> usize {
        self.state.history.live()
    }

    /// First particle with a non-finite position, velocity or force, if any.
    pub fn check_finite(&self, p: &Particles) -> Result<(), StepError> {
        let fields: [(&'static str, &Vec<crate::Vec3>); 5] = [
            ("position", &p.pos),
            ("velocity", &p.vel),
            ("angular velocity", &p.omega),
            ("force", &p.force),
            ("torque", &p.torque),
        ];
        for (quantity, v) in fields {
            if let Some(i) = v.iter().position(|x| !x.iter().all(|c| c.is_finite())) {
                return Err(StepError::NonFinite {
                    quantity,
                    particle: i,
                    step: self.state.step,
                    time: self.state.time,
                });
            }
        }
        Ok(())
    }
}
