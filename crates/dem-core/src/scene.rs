//! A scene: the composed force models and the interaction state they share.

use crate::batch::{PairColumns, PAIR_BLOCK};
use crate::history::NONE;
use crate::model::{HistoryMut, HistoryRef, Stiffness};
use crate::{
    stability, BondList, CoreError, ForceAccum, Integrator, NeighborList, PairBatch, PairGeom,
    PairHistory, PairModel, PairSource, Particles, StepError,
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

impl Quadrature {
    /// Work over a step of `dt` of a power that is `p0` at its start and
    /// `p1` at its end, J.
    #[inline]
    pub fn work(self, dt: f64, p0: f64, p1: f64) -> f64 {
        dt * match self {
            Quadrature::Trapezoid => 0.5 * (p0 + p1),
            Quadrature::Left => p0,
        }
    }
}

/// Energies of the current state, for conservation checks.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct EnergyReport {
    /// Translational kinetic energy, J.
    pub kinetic_translational: f64,
    /// Rotational kinetic energy, J.
    pub kinetic_rotational: f64,
    /// Energy stored by each model (springs, van der Waals, capillary), J:
    /// the pair models, then the surface models of the walls.
    pub stored: Vec<(&'static str, f64)>,
    /// Work dissipated so far by each model, J, in the same order.
    pub dissipated: Vec<(&'static str, f64)>,
    /// Work done so far on the particles by moving walls, J: energy that
    /// entered the system from outside.
    pub wall_work: f64,
}

impl EnergyReport {
    /// Kinetic plus stored energy, J.
    pub fn mechanical(&self) -> f64 {
        self.kinetic_translational
            + self.kinetic_rotational
            + self.stored.iter().map(|s| s.1).sum::<f64>()
    }
    /// Mechanical energy plus the dissipated work, minus the work moving
    /// walls did on the particles: conserved by the exact dynamics, J.
    pub fn total(&self) -> f64 {
        self.mechanical() + self.dissipated.iter().map(|s| s.1).sum::<f64>() - self.wall_work
    }
}

/// Composed force models over a particle set. Holds only the models the
/// scene needs: each costs one virtual call per step over each of its
/// batches (the bonds, or each block of the neighbour list).
pub struct Scene {
    models: Vec<Box<dyn PairModel>>,
    /// Offset of each model inside a history record (its source's record).
    offsets: Vec<usize>,
    /// The evolving interaction state.
    pub state: SceneState,
    /// Records of the bonds: the bond batch.
    bond_recs: Vec<PairGeom>,
    /// Storage behind the neighbour batches.
    store: PairStore,
    /// Most listed pairs per neighbour batch.
    pair_block: usize,
    accum: ForceAccum,
    /// Per model: (slip losses, dashpot power) summed over its batches this step.
    sums: Vec<(f64, f64)>,
    /// Largest centre-distance range over neighbour models, m.
    max_range: f64,
    /// Gap below which unbonded neighbour pairs keep history (if any model does).
    history_gap: Option<f64>,
    /// Whether `store` holds the pairs and radii of the current list.
    columns_valid: bool,
    /// Listed pairs that may touch before the next list build.
    candidates: BlockLists,
    /// Whether `candidates` holds the pairs for the current list.
    candidates_valid: bool,
    /// Gap margin for the next candidate search, m: the skin right after a
    /// build, twice the skin otherwise (see `fill_block`).
    candidate_margin: f64,
    /// Per model: its range if it reads [`PairBatch::near`], and its list
    /// of indices within each block.
    near_range: Vec<Option<f64>>,
    near: Vec<BlockLists>,
    /// Whether `near` holds the pairs for the current list.
    near_valid: bool,
    /// Per model: evaluated apart, every few steps ([`Scene::set_slow_models`]).
    slow: Vec<bool>,
    /// What each evaluation needs: `[fast, slow]`.
    passes: [PassNeeds; 2],
    /// What every model together needs (for [`Scene::energy`], and whether
    /// the scene has bond or neighbour models at all).
    all: PassNeeds,
    /// Forces and torques of the slow models at the current positions.
    slow_accum: ForceAccum,
    /// Whether `slow_accum` holds them.
    slow_valid: bool,
    /// The walls and their surface models, if any ([`Scene::set_walls`]).
    pub(crate) walls: Option<Box<crate::walls::Walls>>,
}

/// Which of a scene's models an evaluation runs, and what they need of it.
#[derive(Debug, Clone, Copy, Default)]
struct PassNeeds {
    /// Some bond model runs.
    bonds: bool,
    /// Some neighbour model runs.
    neighbours: bool,
    /// Every neighbour model that runs reads only the contact records: the
    /// geometry of the contact candidates suffices, and no central force is
    /// scattered.
    records_only: bool,
    /// Some model that runs reads the contact records, or keeps history.
    records: bool,
}

impl PassNeeds {
    /// The needs of the models `models` for which `runs` holds.
    fn of(models: &[Box<dyn PairModel>], runs: impl Fn(usize) -> bool) -> Self {
        let mut n = PassNeeds {
            records_only: true,
            ..Self::default()
        };
        let chosen = models.iter().enumerate().filter(|&(k, _)| runs(k));
        for m in chosen.map(|(_, m)| m) {
            match m.source() {
                PairSource::Bonds => n.bonds = true,
                PairSource::Neighbours => {
                    n.neighbours = true;
                    n.records_only &= m.records_only();
                    n.records |= m.records_only() || m.history_gap().is_some();
                }
            }
        }
        n
    }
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
        check_bond_pairs(&bonds.pairs, p.len())?;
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
        let near_range = models
            .iter()
            .map(|m| {
                (m.source() == PairSource::Neighbours && m.near_pairs()).then(|| m.range(r_max))
            })
            .collect();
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
            offsets,
            state,
            bond_recs: Vec::new(),
            store: PairStore::default(),
            pair_block: PAIR_BLOCK,
            accum: ForceAccum::new(p.len()),
            sums: vec![(0.0, 0.0); models.len()],
            max_range,
            history_gap,
            columns_valid: false,
            candidates: BlockLists::default(),
            candidates_valid: false,
            candidate_margin: 2.0 * (verlet_radius - max_range),
            near: vec![BlockLists::default(); models.len()],
            near_range,
            near_valid: false,
            slow: vec![false; models.len()],
            passes: [PassNeeds::of(&models, |_| true), PassNeeds::default()],
            all: PassNeeds::of(&models, |_| true),
            slow_accum: ForceAccum::new(p.len()),
            slow_valid: false,
            walls: None,
            models,
        })
    }

    /// Evaluate the models named in `names` apart from the others, at the
    /// outer steps of a multiple-time-step integrator ([`crate::Respa`]),
    /// instead of at every step; an empty list makes every model fast again.
    /// Only neighbour models without springs or dashpots qualify (van der
    /// Waals, capillary): they are conservative and keep no per-step state,
    /// so evaluating them less often loses no work and advances no history.
    /// [`crate::VelocityVerlet`] and [`crate::SemiImplicitEuler`] refuse a
    /// scene with slow models.
    pub fn set_slow_models(&mut self, names: &[&str]) -> Result<(), CoreError> {
        let mut slow = vec![false; self.models.len()];
        for &name in names {
            let Some(k) = self.models.iter().position(|m| m.name() == name) else {
                return Err(CoreError::SlowModel {
                    model: name.to_string(),
                    reason: "the scene has no model of that name",
                });
            };
            let m = &self.models[k];
            let reason = if m.source() == PairSource::Bonds {
                Some("bond models act at every step")
            } else if m.history_len() > 0 || m.history_gap().is_some() {
                Some("its springs advance at every step")
            } else if m.damping() != crate::Damping::default() {
                Some("its dashpots dissipate at every step")
            } else {
                None
            };
            if let Some(reason) = reason {
                return Err(CoreError::SlowModel {
                    model: name.to_string(),
                    reason,
                });
            }
            slow[k] = true;
        }
        self.passes = [
            PassNeeds::of(&self.models, |k| !slow[k]),
            PassNeeds::of(&self.models, |k| slow[k]),
        ];
        self.slow = slow;
        self.state.forces_valid = false;
        self.slow_valid = false;
        Ok(())
    }

    /// Whether some model is evaluated apart ([`Scene::set_slow_models`]).
    pub fn has_slow_models(&self) -> bool {
        self.slow.iter().any(|&s| s)
    }

    /// Forces and torques of the slow models at the positions of the last
    /// [`Scene::compute_slow_forces`] (zero without slow models).
    pub fn slow_forces(&self) -> (&[crate::Vec3], &[crate::Vec3]) {
        (&self.slow_accum.force, &self.slow_accum.torque)
    }

    /// The composed models.
    pub fn models(&self) -> &[Box<dyn PairModel>] {
        &self.models
    }

    /// Most listed pairs per neighbour batch (default [`PAIR_BLOCK`]).
    pub fn pair_block(&self) -> usize {
        self.pair_block
    }

    /// Hand the neighbour list to the models in blocks of at most `pairs`
    /// (at least 1): a smaller block for a smaller cache. Forces agree with
    /// those of any other block size to round-off (the summation order
    /// differs).
    pub fn set_pair_block(&mut self, pairs: usize) {
        self.pair_block = pairs.max(1);
        self.invalidate_candidates(false);
    }

    /// Replace the evolving state (resume from a checkpoint) over the
    /// particles `p`. The state must come from a scene built with the same
    /// models and lists: it is checked against this one and in itself (pairs
    /// and bonds name existing particles, history slots exist), so that a
    /// damaged checkpoint is refused here instead of failing mid-run. A
    /// scene with walls restores theirs with [`Scene::restore_walls`].
    pub fn restore(&mut self, state: SceneState, p: &Particles) -> Result<(), CoreError> {
        self.check_state(&state, p.len())?;
        self.state = state;
        self.refresh_bonded_flags();
        self.columns_valid = false;
        self.invalidate_candidates(false);
        self.slow_valid = false;
        if let Some(w) = &mut self.walls {
            w.invalidate();
        }
        Ok(())
    }

    fn check_state(&self, st: &SceneState, n: usize) -> Result<(), CoreError> {
        let bad = |what: String, reason: String| Err(CoreError::BadState { what, reason });
        let m = self.models.len();
        for (what, got) in [
            ("dissipated work", st.dissipated.len()),
            ("dashpot powers", st.last_power.len()),
        ] {
            if got != m {
                return bad(format!("{what}:"), format!("{got} entries for {m} models"));
            }
        }
        if !(st.time.is_finite() && st.time >= 0.0) {
            return bad(
                "time".into(),
                format!("{} is not a finite time >= 0", st.time),
            );
        }
        let (nb, mine) = (&st.neighbors, &self.state.neighbors);
        if (nb.verlet_radius, nb.skin, nb.period) != (mine.verlet_radius, mine.skin, mine.period) {
            return bad(
                "neighbour list:".into(),
                format!(
                    "Verlet radius {:e} m, skin {:e} m, period {} differ from the scene's {:e} m, {:e} m, {}",
                    nb.verlet_radius, nb.skin, nb.period, mine.verlet_radius, mine.skin, mine.period
                ),
            );
        }
        for (k, w) in nb.pairs.windows(2).enumerate() {
            if w[0] >= w[1] {
                return bad(
                    format!("neighbour pair {}", k + 1),
                    "is out of order".into(),
                );
            }
        }
        if let Some((k, &[i, j])) = nb
            .pairs
            .iter()
            .enumerate()
            .find(|(_, &[i, j])| !(i < j && (j as usize) < n))
        {
            return bad(
                format!("neighbour pair {k} ({i}, {j})"),
                format!("is not i < j < {n}"),
            );
        }
        let h = &st.history;
        if h.width != self.state.history.width {
            return bad(
                "contact history:".into(),
                format!(
                    "{} values per record, the scene's models keep {}",
                    h.width, self.state.history.width
                ),
            );
        }
        let slots = h.data.len().checked_div(h.width).unwrap_or(0);
        if h.width > 0 && !h.data.len().is_multiple_of(h.width) {
            return bad(
                "contact history:".into(),
                format!(
                    "{} values are not whole records of {}",
                    h.data.len(),
                    h.width
                ),
            );
        }
        if h.slot_of_pair.len() != nb.pairs.len() {
            return bad(
                "contact history:".into(),
                format!(
                    "{} slots for {} listed pairs",
                    h.slot_of_pair.len(),
                    nb.pairs.len()
                ),
            );
        }
        if let Some((k, &s)) = h
            .slot_of_pair
            .iter()
            .enumerate()
            .find(|(_, &s)| s != NONE && s as usize >= slots)
        {
            return bad(
                format!("contact history of pair {k}:"),
                format!("slot {s} of {slots}"),
            );
        }
        if let Some(&s) = h.free_slots().iter().find(|&&s| s as usize >= slots) {
            return bad(
                "contact history:".into(),
                format!("free slot {s} of {slots}"),
            );
        }
        let b = &st.bonds;
        if b.width != self.state.bonds.width {
            return bad(
                "bonds:".into(),
                format!(
                    "{} values per record, the bond model keeps {}",
                    b.width, self.state.bonds.width
                ),
            );
        }
        if b.rest.len() != b.pairs.len() || b.history.len() != b.pairs.len() * b.width {
            return bad(
                "bonds:".into(),
                format!(
                    "{} pairs, {} rest lengths, {} history values",
                    b.pairs.len(),
                    b.rest.len(),
                    b.history.len()
                ),
            );
        }
        check_bond_pairs(&b.pairs, n)?;
        for (index, (&[i, j], &rest)) in b.pairs.iter().zip(&b.rest).enumerate() {
            if !(rest.is_finite() && rest > 0.0) {
                return bad(
                    format!("bond {index} ({i}, {j})"),
                    format!("rest length {rest:e} m is not finite and > 0"),
                );
            }
        }
        Ok(())
    }

    /// Remove bond `k` (neck fracture) of the scene over `p`; the pair
    /// interacts as a contact from now on. The energy its springs hold at
    /// `p` is lost with it, and counted as work dissipated by the bond
    /// models, so that the energy balance holds across the break. The forces
    /// held are no longer those of the state: the next step (or
    /// [`Scene::energy`]) computes them again. Panics if there is no bond `k`.
    pub fn break_bond(&mut self, k: usize, p: &Particles) {
        let bonds = &self.state.bonds;
        let rec = [bond_geom(
            &p.pos,
            &p.radius,
            k,
            bonds.pairs[k],
            bonds.rest[k],
        )];
        for (m, lost) in self.bond_energies(&rec, p) {
            self.state.dissipated[m] += lost;
        }
        self.state.bonds.remove(k);
        self.refresh_bonded_flags();
        self.invalidate_candidates(false);
        self.state.forces_valid = false;
        self.slow_valid = false;
    }

    /// (model, energy its springs store) of each bond model over the bond
    /// records `recs` at `p`.
    fn bond_energies(&self, recs: &[PairGeom], p: &Particles) -> Vec<(usize, f64)> {
        let b = &self.state.bonds;
        self.models
            .iter()
            .enumerate()
            .filter(|(_, m)| m.source() == PairSource::Bonds)
            .map(|(k, m)| {
                let hist = HistoryRef {
                    data: &b.history,
                    width: b.width,
                    offset: self.offsets[k],
                };
                (k, m.stored_energy(&PairBatch::of_records(recs), p, hist))
            })
            .collect()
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

    /// Critical time step of `integrator` for the scene's springs and
    /// dashpots, s. For each degree of freedom (normal, tangential, rolling,
    /// torsion), one spring-dashpot between two of the lightest particles has
    /// omega^2 = k s and lambda = gamma s ([`stability::pair_inverse_mass`]);
    /// a network multiplies both by its [`stability::network_factor`]: the
    /// bond graph for bond models, [`stability::MAX_CONTACTS`] for the
    /// neighbour models (frictional contacts come and go). Walls add their
    /// springs and dashpots on a single particle, a wall being infinitely
    /// massive (`Walls::stability_terms`: once per wall a surface model acts
    /// on, the tangential and rolling springs coupled through the particle's
    /// spin). The result is the
    /// smallest [`Integrator::oscillator_critical_dt`] over the four. The
    /// paper's bond dashpots are strongly overdamped, so with necks they, not
    /// the springs, set the limit. The bound is conservative: a scene's
    /// actual limit is at or above it (on a generated 150-particle aggregate
    /// at 70 and 100 % necks, 1.5 to 2 times it; `tests/stability.rs`).
    pub fn critical_dt(&self, p: &Particles, integrator: &dyn Integrator) -> f64 {
        let bonds = stability::network_factor(p.len(), &self.state.bonds.pairs);
        let (mut k, mut g) = ([0.0f64; 4], [0.0f64; 4]);
        for m in &self.models {
            let f = match m.source() {
                PairSource::Bonds => bonds,
                PairSource::Neighbours => stability::MAX_CONTACTS,
            };
            let (ks, gs) = (m.stiffness(), m.damping());
            let ks = [ks.normal, ks.tangential, ks.rolling, ks.torsion];
            let gs = [gs.normal, gs.tangential, gs.rolling, gs.torsion];
            for d in 0..4 {
                k[d] += f * ks[d];
                g[d] += f * gs[d];
            }
        }
        let s = stability::pair_inverse_mass(p);
        let (mut w2, mut lam) = ([0.0; 4], [0.0; 4]);
        for d in 0..4 {
            (w2[d], lam[d]) = (k[d] * s[d], g[d] * s[d]);
        }
        if let Some(walls) = &self.walls {
            let (ww, wl) = walls.stability_terms(p);
            for d in 0..4 {
                (w2[d], lam[d]) = (w2[d] + ww[d], lam[d] + wl[d]);
            }
        }
        (0..4)
            .map(|d| integrator.oscillator_critical_dt(w2[d].sqrt(), lam[d]))
            .fold(f64::INFINITY, f64::min)
    }

    /// [`Scene::critical_dt`], or an error naming both when `dt` exceeds it
    /// (or is not a positive finite number).
    pub fn check_time_step(
        &self,
        p: &Particles,
        integrator: &dyn Integrator,
        dt: f64,
    ) -> Result<f64, CoreError> {
        let critical = self.critical_dt(p, integrator);
        if !(dt.is_finite() && dt > 0.0) {
            return Err(CoreError::BadParameter {
                name: "dt",
                value: dt,
                reason: "the time step must be a positive finite number of seconds",
            });
        }
        if dt > critical {
            return Err(CoreError::TimeStepTooLarge {
                dt,
                critical,
                integrator: integrator.name(),
            });
        }
        Ok(critical)
    }

    /// Largest angular frequency of one spring of the scene acting between
    /// two of the lightest particles, rad/s: sqrt(k / m_eff) with the
    /// effective inverse mass of each degree of freedom (rotation included
    /// through the lever arm r and inertia I). This is the undamped one-pair
    /// bound used by the conservation tests; strong dashpots and particles
    /// with several springs lower the stable time step below
    /// `stability_limit / max_pair_frequency` ([`Scene::critical_dt`] accounts
    /// for both). With walls, also the stiffest mode of a particle against
    /// them (the wall terms of [`Scene::critical_dt`]), if it is faster.
    pub fn max_pair_frequency(&self, p: &Particles) -> f64 {
        let k = self.stiffness();
        let s = stability::pair_inverse_mass(p);
        let walls = self.walls.as_ref().map(|w| w.stability_terms(p).0);
        [k.normal, k.tangential, k.rolling, k.torsion]
            .iter()
            .zip(s)
            .map(|(k, s)| k * s)
            .chain(walls.into_iter().flatten())
            .fold(0.0f64, f64::max)
            .sqrt()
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
        if !self.all.neighbours {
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
            // Most scheduled rebuilds find the same pairs: then the history
            // keys, bonded flags and pair columns stand as they are.
            let same = old == st.neighbors.pairs
                && st.history.slot_of_pair.len() == old.len()
                && st.pair_bonded.len() == old.len();
            if !same {
                if st.history.slot_of_pair.len() != old.len() {
                    st.history.slot_of_pair.resize(old.len(), NONE);
                }
                st.history.remap(&old, &st.neighbors.pairs);
                self.refresh_bonded_flags();
                self.columns_valid = false;
            }
            self.invalidate_candidates(true);
        }
        if !self.columns_valid {
            self.refresh_columns(p);
        }
    }

    /// Copy the pair indices and radii of the current neighbour list into
    /// the store (after a rebuild or a restore).
    fn refresh_columns(&mut self, p: &Particles) {
        let c = &mut self.store;
        let pairs = &self.state.neighbors.pairs;
        c.ij.clear();
        c.ij.extend_from_slice(pairs);
        c.r_i.clear();
        c.r_i
            .extend(pairs.iter().map(|&[i, _]| p.radius[i as usize]));
        c.r_j.clear();
        c.r_j
            .extend(pairs.iter().map(|&[_, j]| p.radius[j as usize]));
        self.columns_valid = true;
    }

    /// Search the contact candidates again at the next evaluation. `at_build`:
    /// the positions are those the neighbour list was just built at.
    fn invalidate_candidates(&mut self, at_build: bool) {
        self.candidates_valid = false;
        self.near_valid = false;
        let skin = self.state.neighbors.skin;
        self.candidate_margin = if at_build { skin } else { 2.0 * skin };
    }

    /// The bond batch's records at the current positions.
    fn fill_bonds(&mut self, p: &Particles) {
        let b = &mut self.bond_recs;
        b.clear();
        if !self.all.bonds {
            return;
        }
        let (pos, rad) = (&p.pos[..], &p.radius[..]);
        let bonds = &self.state.bonds;
        b.extend(
            bonds
                .pairs
                .iter()
                .zip(&bonds.rest)
                .enumerate()
                .map(|(k, (&pair, &rest))| bond_geom(pos, rad, k, pair, rest)),
        );
    }

    /// The geometry and records of block `b` of the neighbour list into the
    /// store at the current positions; returns the block's pair range. The
    /// blocks are filled in order at each evaluation: the near lists and
    /// the contact candidates, when due, are searched block by block.
    // Inlined: as a call of its own, the compacted scene's step took 3 to
    // 4 % longer (minima of interleaved `profile_step` runs).
    #[inline(always)]
    fn fill_block(&mut self, p: &Particles, b: usize, needs: PassNeeds) -> (usize, usize) {
        let (len, pb) = (self.store.ij.len(), self.pair_block);
        let (b0, b1) = block_range(len, pb, b);
        let last = b + 1 == block_count(len, pb);
        let m = b1 - b0;
        let PairStore {
            ij,
            r_i,
            r_j,
            dx,
            dy,
            dz,
            dist,
            gap,
            records,
        } = &mut self.store;
        // Geometry of every pair of the block, as columns.
        for col in [&mut *dx, &mut *dy, &mut *dz, &mut *dist, &mut *gap] {
            col.resize(m, 0.0);
        }
        let pos = &p.pos[..];
        let (ij, r_i, r_j) = (&ij[b0..b1], &r_i[b0..b1], &r_j[b0..b1]);
        let (dx, dy, dz) = (&mut dx[..m], &mut dy[..m], &mut dz[..m]);
        let (dist, gap) = (&mut dist[..m], &mut gap[..m]);
        // Contact laws alone need the candidates' geometry only, once the
        // candidates (and the near lists, which need every pair) are known.
        if needs.records_only && self.near_valid && self.candidates_valid {
            let cand = self.candidates.part(b);
            pair_geometry_at(pos, ij, r_i, r_j, b0, cand, [dx, dy, dz], dist, gap);
        } else {
            crate::vectorized!(pair_geometry(pos, ij, r_i, r_j, [dx, dy, dz], dist, gap));
        }
        let (dx, dy, dz, dist, gap) = (&dx[..], &dy[..], &dz[..], &dist[..], &gap[..]);
        // Pairs that can come within a model's range before the next list
        // build (by the argument for contact candidates below).
        if !self.near_valid {
            let margin = self.candidate_margin * (1.0 + 1e-9);
            for (near, range) in self.near.iter_mut().zip(&self.near_range) {
                let out = near.begin_block(b);
                if let Some(range) = range {
                    select_indices(out, 0, m, |k| dist[k] < range + margin);
                }
                near.end_block();
            }
            self.near_valid = last;
        }
        // Records for the touching unbonded pairs; history created on
        // contact, and cleared (its spring energy dissipated) when the
        // contact is lost. Bonded pairs get none: the bonds act on them.
        records.clear();
        let Some(hg) = self.history_gap.filter(|_| needs.records) else {
            return (b0, b1);
        };
        let st = &mut self.state;
        let hist = &mut st.history;
        let bonded = &st.pair_bonded[b0..b1];
        // Pairs that can touch before the next list build: no particle moves
        // more than half the skin from where the list was built, so from the
        // build on no gap changes by more than the skin (by twice the skin
        // from any later state: a resume, a broken bond). Found once, without
        // branches (which would mispredict at every contact), with the pairs
        // holding a record. Bonded pairs are left out; a broken bond makes
        // its pair a candidate (`break_bond` searches again).
        let cand = &mut self.candidates;
        if !self.candidates_valid {
            let lim = hg + self.candidate_margin * (1.0 + 1e-9);
            let slots = &hist.slot_of_pair[b0..b1];
            let out = cand.begin_block(b);
            select_indices(out, b0, m, |k| {
                ((gap[k] < lim) & !bonded[k]) | (slots[k] != NONE)
            });
            cand.end_block();
            self.candidates_valid = last;
        }
        for &k in cand.part(b) {
            let (k, l) = (k as usize, k as usize - b0);
            let g = gap[l];
            if g < hg && !bonded[l] {
                let slot = hist.ensure(k);
                let [i, j] = ij[l];
                let inv = 1.0 / dist[l];
                records.push(PairGeom {
                    n: crate::Vec3::new(dx[l] * inv, dy[l] * inv, dz[l] * inv),
                    dist: dist[l],
                    gap: g,
                    rest: 0.0,
                    i,
                    j,
                    slot,
                    bonded: false,
                });
            } else if hist.slot_of_pair[k] != NONE {
                let s = hist.slot_of_pair[k] as usize * hist.width;
                let rec = &hist.data[s..s + hist.width];
                for (m, model) in self.models.iter().enumerate() {
                    if model.source() == PairSource::Neighbours && model.history_len() > 0 {
                        let o = self.offsets[m];
                        st.dissipated[m] += model.history_energy(&rec[o..o + model.history_len()]);
                    }
                }
                hist.clear(k);
            }
        }
        (b0, b1)
    }

    /// Evaluate the models at the current state into `p.force`/`p.torque`,
    /// advancing springs by `dt` (0 at the first evaluation), and add the
    /// dashpot work of the step by `rule`. Rebuilds the neighbour list when
    /// needed. With slow models ([`Scene::set_slow_models`]), every model
    /// but those.
    pub fn compute_forces(&mut self, p: &mut Particles, dt: f64, rule: Quadrature) {
        self.maybe_rebuild(p);
        self.fill_bonds(p);
        self.evaluate(p, dt, rule, false);
        if let Some(w) = &mut self.walls {
            let (t, skin, a) = (
                self.state.time + dt,
                self.state.neighbors.skin,
                &mut self.accum,
            );
            w.evaluate(p, (t, dt, rule), skin, (&mut a.force, &mut a.torque));
        }
        std::mem::swap(&mut p.force, &mut self.accum.force);
        std::mem::swap(&mut p.torque, &mut self.accum.torque);
        self.state.neighbors.tick();
        self.state.forces_valid = true;
    }

    /// Evaluate the slow models ([`Scene::set_slow_models`]) at the current
    /// positions into [`Scene::slow_forces`], over the neighbour list of the
    /// other models' last evaluation (made first if their forces are not
    /// valid, so that the list covers these positions).
    pub fn compute_slow_forces(&mut self, p: &mut Particles) {
        self.ensure_forces(p);
        // The list of the last evaluation, at these positions: no scheduled
        // rebuild here, which would move it from where the fast models' next
        // evaluation puts it. After a restore, its columns.
        let st = &self.state;
        let n = st.neighbors.pairs.len();
        if st.pair_bonded.len() != n || st.history.slot_of_pair.len() != n {
            self.maybe_rebuild(p);
        } else if !self.columns_valid {
            self.refresh_columns(p);
        }
        self.evaluate(p, 0.0, Quadrature::Left, true);
        std::mem::swap(&mut self.slow_accum, &mut self.accum);
        self.slow_valid = true;
    }

    /// [`Scene::compute_slow_forces`] if the slow forces are not valid.
    pub fn ensure_slow_forces(&mut self, p: &mut Particles) {
        if !self.slow_valid {
            self.compute_slow_forces(p);
        }
    }

    /// The models of one evaluation (the slow ones if `slow`, else the
    /// others) into `self.accum`, with their dissipated work.
    // Inlined for the same reason as `fill_block`.
    #[inline(always)]
    fn evaluate(&mut self, p: &Particles, dt: f64, rule: Quadrature, slow: bool) {
        let needs = self.passes[slow as usize];
        self.accum.reset(p.len());
        self.sums.clear();
        self.sums.resize(self.models.len(), (0.0, 0.0));
        // The bond models over all bonds, then the neighbour models block by
        // block, each block's central forces scattered once.
        for (k, m) in self.models.iter().enumerate() {
            if !needs.bonds || m.source() != PairSource::Bonds || self.slow[k] != slow {
                continue;
            }
            let batch = PairBatch::of_records(&self.bond_recs);
            let hist = HistoryMut {
                data: &mut self.state.bonds.history[..],
                width: self.state.bonds.width,
                offset: self.offsets[k],
            };
            (self.accum.dissipated, self.accum.power) = (0.0, 0.0);
            m.accumulate(&batch, p, hist, &mut self.accum, dt);
            self.sums[k] = (self.accum.dissipated, self.accum.power);
        }
        if needs.neighbours {
            for b in 0..block_count(self.store.ij.len(), self.pair_block) {
                let (b0, b1) = self.fill_block(p, b, needs);
                if !needs.records_only {
                    self.accum.radial.clear();
                    self.accum.radial.resize(b1 - b0, 0.0);
                }
                for (k, m) in self.models.iter().enumerate() {
                    if m.source() != PairSource::Neighbours || self.slow[k] != slow {
                        continue;
                    }
                    let near = self.near[k].part(b);
                    let hist = HistoryMut {
                        data: &mut self.state.history.data[..],
                        width: self.state.history.width,
                        offset: self.offsets[k],
                    };
                    (self.accum.dissipated, self.accum.power) = (0.0, 0.0);
                    m.accumulate(
                        &self.store.batch(b0, b1, near),
                        p,
                        hist,
                        &mut self.accum,
                        dt,
                    );
                    self.sums[k].0 += self.accum.dissipated;
                    self.sums[k].1 += self.accum.power;
                }
                if !needs.records_only {
                    let s = &self.store;
                    let m = b1 - b0;
                    let d = [&s.dx[..m], &s.dy[..m], &s.dz[..m]];
                    scatter_central(&s.ij[b0..b1], &self.accum.radial, d, &mut self.accum.force);
                }
            }
        }
        // Slow models neither dissipate nor store work in dashpots.
        if slow {
            return;
        }
        for (k, &(loss, p1)) in self.sums.iter().enumerate() {
            if self.slow[k] {
                continue;
            }
            let p0 = self.state.last_power[k];
            self.state.dissipated[k] += loss + rule.work(dt, p0, p1);
            self.state.last_power[k] = p1;
        }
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
        let mut stored = vec![0.0; self.models.len()];
        for (k, e) in self.bond_energies(&self.bond_recs, p) {
            stored[k] = e;
        }
        if self.all.neighbours {
            // After a restore, the pairs of the restored list.
            if !self.columns_valid {
                self.refresh_columns(p);
            }
            // The same blocks as the last evaluation, at the same positions.
            for b in 0..block_count(self.store.ij.len(), self.pair_block) {
                let (b0, b1) = self.fill_block(p, b, self.all);
                for (k, m) in self.models.iter().enumerate() {
                    if m.source() == PairSource::Neighbours {
                        let near = self.near[k].part(b);
                        let h = &self.state.history;
                        let hist = HistoryRef {
                            data: &h.data,
                            width: h.width,
                            offset: self.offsets[k],
                        };
                        stored[k] += m.stored_energy(&self.store.batch(b0, b1, near), p, hist);
                    }
                }
            }
        }
        let mut stored: Vec<_> = self
            .models
            .iter()
            .zip(stored)
            .map(|(m, e)| (m.name(), e))
            .collect();
        let mut dissipated: Vec<_> = self
            .models
            .iter()
            .zip(&self.state.dissipated)
            .map(|(m, d)| (m.name(), *d))
            .collect();
        let mut wall_work = 0.0;
        if let Some(w) = &mut self.walls {
            let [s, d] = w.energies(p, self.state.time, self.state.neighbors.skin);
            stored.extend(s);
            dissipated.extend(d);
            wall_work = w.work();
        }
        EnergyReport {
            kinetic_translational: p.kinetic_translational(),
            kinetic_rotational: p.kinetic_rotational(),
            stored,
            dissipated,
            wall_work,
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

/// Storage behind the neighbour batches: the pair indices and radii of the
/// whole list, and the geometry columns and records of the current block.
#[derive(Debug, Default)]
struct PairStore {
    ij: Vec<[u32; 2]>,
    r_i: Vec<f64>,
    r_j: Vec<f64>,
    dx: Vec<f64>,
    dy: Vec<f64>,
    dz: Vec<f64>,
    dist: Vec<f64>,
    gap: Vec<f64>,
    records: Vec<PairGeom>,
}

impl PairStore {
    /// The batch of the block of listed pairs `b0..b1` (filled last), with
    /// the near list `near`.
    fn batch<'a>(&'a self, b0: usize, b1: usize, near: &'a [u32]) -> PairBatch<'a> {
        let m = b1 - b0;
        PairBatch {
            pairs: &self.records,
            cols: PairColumns {
                ij: &self.ij[b0..b1],
                r_i: &self.r_i[b0..b1],
                r_j: &self.r_j[b0..b1],
                dx: &self.dx[..m],
                dy: &self.dy[..m],
                dz: &self.dz[..m],
                dist: &self.dist[..m],
                gap: &self.gap[..m],
            },
            near,
        }
    }
}

/// The record of bond `k` between the particles `[i, j]` with rest length
/// `rest`, at positions `pos` with radii `rad`.
#[inline(always)]
fn bond_geom(pos: &[crate::Vec3], rad: &[f64], k: usize, [i, j]: [u32; 2], rest: f64) -> PairGeom {
    let (iu, ju) = (i as usize, j as usize);
    let d = pos[ju] - pos[iu];
    let dist = d.norm();
    // One division, not three (a Vec3 divides per component).
    PairGeom {
        n: d * (1.0 / dist),
        dist,
        gap: dist - rad[iu] - rad[ju],
        rest,
        i,
        j,
        slot: k as u32,
        bonded: true,
    }
}

/// Blocks of at most `block` pairs in a neighbour list of `len` (one when
/// the list is empty, so that every model is evaluated).
fn block_count(len: usize, block: usize) -> usize {
    len.div_ceil(block).max(1)
}

/// The pairs of block `b` of a list of `len` in blocks of `block`.
fn block_range(len: usize, block: usize, b: usize) -> (usize, usize) {
    (b * block, ((b + 1) * block).min(len))
}

/// Indices kept block by block: block b's are `items[starts[b]..starts[b + 1]]`.
#[derive(Debug, Clone, Default)]
struct BlockLists {
    items: Vec<u32>,
    starts: Vec<usize>,
}

impl BlockLists {
    /// The indices, to append block `b`'s to (the blocks in order; block 0
    /// starts the lists again); [`BlockLists::end_block`] closes it.
    #[inline(always)]
    fn begin_block(&mut self, b: usize) -> &mut Vec<u32> {
        if b == 0 {
            self.items.clear();
            self.starts.clear();
            self.starts.push(0);
        }
        &mut self.items
    }

    /// Close the block whose indices were appended last.
    #[inline(always)]
    fn end_block(&mut self) {
        self.starts.push(self.items.len());
    }

    /// Block `b`'s indices.
    #[inline(always)]
    fn part(&self, b: usize) -> &[u32] {
        &self.items[self.starts[b]..self.starts[b + 1]]
    }
}

/// Add the central forces `radial` of the pairs `ij` (force over distance,
/// along the separations `d`) to `force`, i's and the opposite on j. The list
/// is sorted by i: i's share of a run of pairs is summed in registers, so
/// that its updates do not wait on each other through memory.
fn scatter_central(ij: &[[u32; 2]], radial: &[f64], d: [&[f64]; 3], force: &mut [crate::Vec3]) {
    let len = ij.len();
    let [dx, dy, dz] = d;
    let (radial, dx, dy, dz) = (&radial[..len], &dx[..len], &dy[..len], &dz[..len]);
    let mut k = 0;
    while k < len {
        let i = ij[k][0];
        let mut acc = crate::Vec3::zeros();
        while k < len && ij[k][0] == i {
            let fr = radial[k];
            let f = crate::Vec3::new(dx[k] * fr, dy[k] * fr, dz[k] * fr);
            acc += f;
            force[ij[k][1] as usize] -= f;
            k += 1;
        }
        force[i as usize] += acc;
    }
}

/// The indices `base + k`, k < `len`, for which `keep(k)`, ascending,
/// appended to `out`. Each index is written unconditionally and kept by
/// advancing the count: no branch, which would mispredict at every kept index.
#[inline(always)]
fn select_indices(out: &mut Vec<u32>, base: usize, len: usize, keep: impl Fn(usize) -> bool) {
    let mut m = out.len();
    out.resize(m + len + 1, 0);
    for k in 0..len {
        out[m] = (base + k) as u32;
        m += keep(k) as usize;
    }
    out.truncate(m);
}

/// Every bond joins two different particles among the `n` of the scene
/// (the check of [`Scene::new`] and of [`Scene::restore`]).
fn check_bond_pairs(pairs: &[[u32; 2]], n: usize) -> Result<(), CoreError> {
    for (k, &[i, j]) in pairs.iter().enumerate() {
        if i == j || i as usize >= n || j as usize >= n {
            return Err(CoreError::BadBond {
                index: k,
                i,
                j,
                reason: "refers to a missing particle or to itself",
            });
        }
    }
    Ok(())
}

/// Separation, distance and gap of every listed pair `ij` into the columns
/// `d`, `dist` and `gap`. The separations are gathered (indexed loads); the
/// square roots run in a loop of their own, which vectorises. The columns
/// are separate arguments so that the compiler knows they do not overlap.
#[inline(always)]
fn pair_geometry(
    pos: &[crate::Vec3],
    ij: &[[u32; 2]],
    r_i: &[f64],
    r_j: &[f64],
    d: [&mut [f64]; 3],
    dist: &mut [f64],
    gap: &mut [f64],
) {
    let len = ij.len();
    let [dx, dy, dz] = d;
    let (dx, dy, dz) = (&mut dx[..len], &mut dy[..len], &mut dz[..len]);
    let (r_i, r_j, dist, gap) = (&r_i[..len], &r_j[..len], &mut dist[..len], &mut gap[..len]);
    for k in 0..len {
        let [i, j] = ij[k];
        let d = pos[j as usize] - pos[i as usize];
        dx[k] = d.x;
        dy[k] = d.y;
        dz[k] = d.z;
        dist[k] = d.x * d.x + d.y * d.y + d.z * d.z;
    }
    for k in 0..len {
        let r = dist[k].sqrt();
        dist[k] = r;
        gap[k] = r - r_i[k] - r_j[k];
    }
}

/// [`pair_geometry`] at the pairs `idx` only (indices of `ij` plus `base`),
/// with the same arithmetic, so the same bits; the other entries are left.
#[allow(clippy::too_many_arguments)]
fn pair_geometry_at(
    pos: &[crate::Vec3],
    ij: &[[u32; 2]],
    r_i: &[f64],
    r_j: &[f64],
    base: usize,
    idx: &[u32],
    d: [&mut [f64]; 3],
    dist: &mut [f64],
    gap: &mut [f64],
) {
    let [dx, dy, dz] = d;
    for &k in idx {
        let l = k as usize - base;
        let [i, j] = ij[l];
        let d = pos[j as usize] - pos[i as usize];
        (dx[l], dy[l], dz[l]) = (d.x, d.y, d.z);
        let r = (d.x * d.x + d.y * d.y + d.z * d.z).sqrt();
        dist[l] = r;
        gap[l] = r - r_i[l] - r_j[l];
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{HistoryMut, HistoryRef, Inertia, Vec3};

    /// A neighbour model that keeps 7 history values per touching pair and
    /// exerts no force: enough to give a state contact records.
    struct Recorder;

    impl PairModel for Recorder {
        fn name(&self) -> &'static str {
            "recorder"
        }
        fn source(&self) -> PairSource {
            PairSource::Neighbours
        }
        fn range(&self, r_max: f64) -> f64 {
            2.0 * r_max
        }
        fn history_len(&self) -> usize {
            7
        }
        fn history_gap(&self) -> Option<f64> {
            Some(0.0)
        }
        fn accumulate(
            &self,
            _: &PairBatch,
            _: &Particles,
            _: HistoryMut<'_>,
            _: &mut crate::ForceAccum,
            _: f64,
        ) {
        }
        fn stored_energy(&self, b: &PairBatch, _: &Particles, _: HistoryRef<'_>) -> f64 {
            // One joule per record: the energy shows which pairs it saw.
            b.pairs.len() as f64
        }
    }

    /// Three overlapping spheres in a row, the first two bonded, forces evaluated once.
    fn scene() -> (Particles, Scene) {
        let pos = vec![
            Vec3::zeros(),
            Vec3::new(1.9, 0.0, 0.0),
            Vec3::new(3.8, 0.0, 0.0),
        ];
        let mut p = Particles::new(pos, vec![1.0; 3], 1.0, Inertia::Solid).unwrap();
        let bonds = BondList::from_pairs(&[[0, 1]], &p.pos).unwrap();
        let mut s = Scene::new(vec![Box::new(Recorder)], bonds, 3.0, 20, &p).unwrap();
        s.ensure_forces(&mut p);
        (p, s)
    }

    #[test]
    fn restore_accepts_its_own_state_and_refuses_damaged_ones() {
        let (p, mut s) = scene();
        let good = s.state.clone();
        assert_eq!(
            good.history.live(),
            1,
            "the unbonded touching pair (1, 2) has a record"
        );
        s.restore(good.clone(), &p).unwrap();
        type Damage = fn(&mut SceneState);
        let cases: [(&str, Damage); 9] = [
            ("slot 5 of 1", |st| st.history.slot_of_pair[1] = 5),
            ("slots for", |st| {
                st.history.slot_of_pair.pop();
            }),
            ("values per record", |st| st.history.width = 3),
            ("out of order", |st| st.neighbors.pairs.swap(0, 1)),
            ("is not i < j < 3", |st| st.neighbors.pairs[1] = [1, 7]),
            ("entries for 1 models", |st| st.dissipated.push(0.0)),
            ("differ from the scene", |st| {
                st.neighbors.verlet_radius = 2.5
            }),
            ("rest length", |st| st.bonds.rest[0] = f64::NAN),
            ("time", |st| st.time = -1.0),
        ];
        for (needle, damage) in cases {
            let mut st = good.clone();
            damage(&mut st);
            let e = s.restore(st, &p).unwrap_err().to_string();
            assert!(e.contains(needle), "{needle:?} not in {e:?}");
        }
        let mut st = good.clone();
        st.bonds.pairs[0] = [0, 9];
        assert!(matches!(
            s.restore(st, &p),
            Err(CoreError::BadBond { index: 0, .. })
        ));
        // A refused state leaves the scene as it was.
        assert_eq!(s.state, good);
    }

    /// The energy of a restored state, before any step, is that of the
    /// state saved: the restored list's pairs are in the batches.
    #[test]
    fn energy_right_after_a_restore_sees_the_restored_pairs() {
        let (mut p, mut s) = scene();
        let want = s.energy(&mut p).stored;
        assert_eq!(want, vec![("recorder", 1.0)]);
        let bonds = BondList::from_pairs(&[[0, 1]], &p.pos).unwrap();
        let mut fresh = Scene::new(vec![Box::new(Recorder)], bonds, 3.0, 20, &p).unwrap();
        fresh.restore(s.state.clone(), &p).unwrap();
        assert_eq!(fresh.energy(&mut p).stored, want);
    }

    /// Contact laws see the touching unbonded pairs only; a broken bond's
    /// pair becomes one at the next evaluation.
    #[test]
    fn records_leave_out_bonded_pairs_until_the_bond_breaks() {
        let (mut p, mut s) = scene();
        let recorded =
            |s: &Scene| -> Vec<[u32; 2]> { s.store.records.iter().map(|g| [g.i, g.j]).collect() };
        assert_eq!(recorded(&s), vec![[1, 2]]);
        assert!(s.store.records.iter().all(|g| !g.bonded && g.slot != NONE));
        s.break_bond(0, &p);
        s.compute_forces(&mut p, 0.0, Quadrature::Left);
        assert_eq!(recorded(&s), vec![[0, 1], [1, 2]]);
        assert_eq!(s.contact_count(), 2);
    }
}
