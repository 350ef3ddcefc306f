//! Walls: rigid surfaces the particles interact with (the substrate plane,
//! the AFM tip's triangles), beside the pair models.
//!
//! A [`Wall`] is a name, a [`Shape`] (an infinite plane or a rigid triangle
//! mesh) and an optional prescribed translation ([`WallPath`]). [`Walls`]
//! composes the walls with [`SurfaceModel`]s, each acting on a chosen set of
//! walls with its own coefficients, and is handed to a scene
//! ([`crate::Scene::set_walls`]). A scene without walls pays one `Option`
//! check per evaluation.
//!
//! Per evaluation the core finds, for each (particle, wall) candidate, the
//! closest point of the wall: for a mesh the closest over all its facets,
//! so that a sphere near an edge or vertex shared by two facets has one
//! contact, whose force is continuous as it crosses the shared edge of a
//! convex mesh. Each surface model is then called once over the batch of its
//! pairs in range; the core applies the forces to the particles and their
//! opposites to the walls, pair by pair in (particle, wall) order, so the
//! walls' loads are summed sequentially and deterministically.
//!
//! Friction history is keyed by (particle, wall), not by facet: it survives
//! a move from one facet to the next, and is cleared (its energy counted as
//! dissipated) when the pair leaves the history gap. Everything that evolves
//! is in [`WallState`], apart from [`crate::SceneState`], so that a scene
//! without walls saves the same bytes as before.

pub mod geometry;
pub mod model;
pub mod motion;

pub use geometry::{
    closest_point_triangle, contact_sphere_plane, contact_sphere_triangle, Aabb, Contact, Region,
};
pub use model::{SurfaceModel, WallAccum, WallBatch, WallContact};
pub use motion::{Linear, TanhReversal, WallPath};

use crate::history::NONE;
use crate::model::{HistoryMut, HistoryRef};
use crate::scene::Quadrature;
use crate::{CoreError, Particles, Vec3};
use serde::{Deserialize, Serialize};

/// The geometry of a wall, in the frame it was built in (a moving wall is
/// this shape displaced by its path's offset).
#[derive(Debug, Clone, PartialEq)]
pub enum Shape {
    /// Infinite plane through `point`; particles live on the side the unit
    /// `normal` points to.
    Plane {
        /// A point of the plane, m.
        point: Vec3,
        /// Unit normal toward the particles.
        normal: Vec3,
    },
    /// Rigid triangle mesh (e.g. the tetrahedral tip's facets).
    Mesh {
        /// Vertex positions, m.
        vertices: Vec<Vec3>,
        /// Vertex indices of each facet.
        triangles: Vec<[u32; 3]>,
    },
}

/// A named rigid surface, possibly moving on a prescribed path.
pub struct Wall {
    name: String,
    shape: Shape,
    /// Point about which [`Walls::torque_on`] is reported (before the
    /// offset): the plane's point, the mesh's vertex centroid by default.
    reference: Vec3,
    path: Option<Box<dyn WallPath>>,
    /// Mesh: each facet's box and the box of all of them, for the culling.
    facet_boxes: Vec<Aabb>,
    bounds: Aabb,
}

impl std::fmt::Debug for Wall {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Wall")
            .field("name", &self.name)
            .field("shape", &self.shape)
            .field("reference", &self.reference)
            .field("moving", &self.path.is_some())
            .finish()
    }
}

fn bad_wall(wall: &str, reason: impl Into<String>) -> CoreError {
    CoreError::BadWall {
        wall: wall.to_string(),
        reason: reason.into(),
    }
}

impl Wall {
    /// The plane through `point` with normal `normal` (normalised here;
    /// particles live on its side). Refuses a non-finite point or a zero or
    /// non-finite normal.
    pub fn plane(name: impl Into<String>, point: Vec3, normal: Vec3) -> Result<Self, CoreError> {
        let name = name.into();
        let len = normal.norm();
        if !(len.is_finite() && len > 0.0 && point.iter().all(|c| c.is_finite())) {
            return Err(bad_wall(
                &name,
                format!("plane point {point:?} and normal {normal:?} must be finite, the normal non-zero"),
            ));
        }
        Ok(Self {
            name,
            shape: Shape::Plane {
                point,
                normal: normal / len,
            },
            reference: point,
            path: None,
            facet_boxes: Vec::new(),
            bounds: Aabb::of([]),
        })
    }

    /// The rigid mesh of `triangles` over `vertices`. Refuses no facets,
    /// non-finite vertices, indices past the vertices, and facets of zero
    /// area (no normal).
    pub fn mesh(
        name: impl Into<String>,
        vertices: Vec<Vec3>,
        triangles: Vec<[u32; 3]>,
    ) -> Result<Self, CoreError> {
        let name = name.into();
        if triangles.is_empty() {
            return Err(bad_wall(&name, "a mesh needs at least one triangle"));
        }
        if let Some(k) = vertices
            .iter()
            .position(|v| !v.iter().all(|c| c.is_finite()))
        {
            return Err(bad_wall(&name, format!("vertex {k} is not finite")));
        }
        let mut facet_boxes = Vec::with_capacity(triangles.len());
        for (k, t) in triangles.iter().enumerate() {
            if t.iter().any(|&v| v as usize >= vertices.len()) {
                return Err(bad_wall(
                    &name,
                    format!(
                        "triangle {k} {t:?} names a vertex past the {}",
                        vertices.len()
                    ),
                ));
            }
            let [a, b, c] = t.map(|v| vertices[v as usize]);
            if (b - a).cross(&(c - a)).norm_squared() == 0.0 {
                return Err(bad_wall(&name, format!("triangle {k} {t:?} has no area")));
            }
            facet_boxes.push(Aabb::of([a, b, c]));
        }
        // The vertices the facets use, each once.
        let mut on_facet = vec![false; vertices.len()];
        for &v in triangles.iter().flatten() {
            on_facet[v as usize] = true;
        }
        let used: Vec<Vec3> = vertices
            .iter()
            .zip(&on_facet)
            .filter_map(|(v, &on)| on.then_some(*v))
            .collect();
        let reference = used.iter().sum::<Vec3>() / used.len() as f64;
        Ok(Self {
            name,
            bounds: Aabb::of(used),
            shape: Shape::Mesh {
                vertices,
                triangles,
            },
            reference,
            path: None,
            facet_boxes,
        })
    }

    /// The same wall moving on `path`.
    pub fn with_path(mut self, path: impl WallPath + 'static) -> Self {
        self.path = Some(Box::new(path));
        self
    }

    /// The same wall with the reference point of its torque at `point`
    /// (in the frame it was built in).
    pub fn with_reference(mut self, point: Vec3) -> Self {
        self.reference = point;
        self
    }

    /// Its name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Its shape, as built.
    pub fn shape(&self) -> &Shape {
        &self.shape
    }

    /// Whether it moves.
    pub fn is_moving(&self) -> bool {
        self.path.is_some()
    }

    /// Displacement and velocity at time `t` (zero for a fixed wall).
    fn pose(&self, t: f64) -> (Vec3, Vec3) {
        match &self.path {
            Some(path) => (path.offset(t), path.velocity(t)),
            None => (Vec3::zeros(), Vec3::zeros()),
        }
    }

    /// Facet `f` of a mesh (in the frame it was built in).
    #[inline]
    fn facet(vertices: &[Vec3], t: &[u32; 3]) -> [Vec3; 3] {
        t.map(|v| vertices[v as usize])
    }
}

/// What one wall received at the last evaluation.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct WallLoad {
    /// Force on the wall, N.
    pub force: Vec3,
    /// Torque on the wall about its reference point at its current offset, N m.
    pub torque: Vec3,
    /// Particles touching it (gap < 0).
    pub touching: u32,
}

/// Everything about the walls that evolves in time: the part a checkpoint
/// must save beside [`crate::SceneState`] (the walls and models are rebuilt
/// from the configuration, their pose from the scene time). The candidate
/// pairs are not saved: a restored scene searches them again, and the
/// forces do not depend on when they were searched (every pair within range
/// is a candidate, and the contacts are evaluated in (particle, wall)
/// order), so a resumed run repeats the uninterrupted one to the bit.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct WallState {
    /// Values per history record (the surface models' history lengths summed).
    pub width: usize,
    /// (particle, wall) of each history record, strictly ascending.
    pub keys: Vec<[u32; 2]>,
    /// History records, `width` values each, parallel to `keys`.
    pub history: Vec<f64>,
    /// Work dissipated so far by each surface model, J.
    pub dissipated: Vec<f64>,
    /// Dashpot power of each surface model at the last evaluation, W.
    pub last_power: Vec<f64>,
    /// Work done so far on the particles by each wall (moving walls only), J.
    pub work: Vec<f64>,
    /// Power of each wall on the particles at the last evaluation, W.
    pub wall_power: Vec<f64>,
    /// Each wall's load at the last evaluation (outputs: kept so that a
    /// resumed run reports what the uninterrupted one would).
    pub loads: Vec<WallLoad>,
}

/// A (particle, wall) pair that may come within range before the next
/// candidate search, with its mesh facets that may.
#[derive(Debug, Clone, Copy)]
struct Candidate {
    i: u32,
    wall: u32,
    /// Range of `Walls::cand_facets`.
    facets: [u32; 2],
}

/// Walls composed with the surface models that act on them, and their state.
pub struct Walls {
    walls: Vec<Wall>,
    models: Vec<Box<dyn SurfaceModel>>,
    /// `acts[m][w]`: model m acts on wall w.
    acts: Vec<Vec<bool>>,
    /// Offset of each model inside a history record.
    offsets: Vec<usize>,
    /// Per wall: the largest range of its models (None: no model acts on it).
    range: Vec<Option<f64>>,
    /// Per wall: the gap below which its pairs keep history.
    history_gap: Vec<Option<f64>>,
    state: WallState,
    /// Pose of each wall at the last evaluation.
    offset: Vec<Vec3>,
    velocity: Vec<Vec3>,
    /// Candidates, the facets they list, and where the particles and walls
    /// were when they were searched.
    cand: Vec<Candidate>,
    cand_facets: Vec<u32>,
    cand_valid: bool,
    ref_pos: Vec<Vec3>,
    ref_offset: Vec<Vec3>,
    /// Pairs within range at the last evaluation, and each model's batch.
    contacts: Vec<WallContact>,
    batches: Vec<Vec<WallContact>>,
    /// Whether `batches` hold the pairs of the current positions.
    batches_valid: bool,
    accum: WallAccum,
    /// Each wall's power at the evaluation in progress.
    wall_power: Vec<f64>,
    /// Spare history buffers for the merge of each evaluation.
    spare_keys: Vec<[u32; 2]>,
    spare_history: Vec<f64>,
}

impl std::fmt::Debug for Walls {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let models: Vec<_> = self.models.iter().map(|m| m.name()).collect();
        f.debug_struct("Walls")
            .field("walls", &self.walls)
            .field("models", &models)
            .field("state", &self.state)
            .finish()
    }
}

impl Walls {
    /// Compose `walls` with `models`, each given the names of the walls it
    /// acts on. Refuses duplicate wall names, unknown or missing wall names
    /// and ranges or history gaps that are not finite (ranges >= 0).
    pub fn new(
        walls: Vec<Wall>,
        models: Vec<(Box<dyn SurfaceModel>, Vec<&str>)>,
    ) -> Result<Self, CoreError> {
        for (k, w) in walls.iter().enumerate() {
            if walls[..k].iter().any(|v| v.name == w.name) {
                return Err(bad_wall(&w.name, "two walls have this name"));
            }
        }
        let nw = walls.len();
        let (mut acts, mut offsets, mut width) = (Vec::new(), Vec::new(), 0);
        let mut range: Vec<Option<f64>> = vec![None; nw];
        let mut history_gap: Vec<Option<f64>> = vec![None; nw];
        let mut boxed = Vec::with_capacity(models.len());
        for (m, names) in models {
            let r = m.range();
            if !(r.is_finite() && r >= 0.0) {
                return Err(bad_wall(
                    m.name(),
                    format!("model range {r:e} m is not finite and >= 0"),
                ));
            }
            let hg = m.history_gap();
            if hg.is_some_and(|g| !g.is_finite()) {
                return Err(bad_wall(m.name(), "history gap is not finite"));
            }
            if names.is_empty() {
                return Err(bad_wall(m.name(), "the model acts on no wall"));
            }
            let mut on = vec![false; nw];
            for name in names {
                let Some(w) = walls.iter().position(|v| v.name == name) else {
                    return Err(bad_wall(
                        name,
                        format!("model `{}` names no such wall", m.name()),
                    ));
                };
                on[w] = true;
                range[w] = Some(range[w].map_or(r, |x: f64| x.max(r)));
                if let Some(g) = hg {
                    history_gap[w] = Some(history_gap[w].map_or(g, |x: f64| x.max(g)));
                }
            }
            acts.push(on);
            offsets.push(width);
            width += m.history_len();
            boxed.push(m);
        }
        let nm = boxed.len();
        let state = WallState {
            width,
            keys: Vec::new(),
            history: Vec::new(),
            dissipated: vec![0.0; nm],
            last_power: vec![0.0; nm],
            work: vec![0.0; nw],
            wall_power: vec![0.0; nw],
            loads: vec![WallLoad::default(); nw],
        };
        Ok(Self {
            walls,
            models: boxed,
            acts,
            offsets,
            range,
            history_gap,
            state,
            offset: vec![Vec3::zeros(); nw],
            velocity: vec![Vec3::zeros(); nw],
            cand: Vec::new(),
            cand_facets: Vec::new(),
            cand_valid: false,
            ref_pos: Vec::new(),
            ref_offset: Vec::new(),
            contacts: Vec::new(),
            batches: vec![Vec::new(); nm],
            batches_valid: false,
            accum: WallAccum::default(),
            wall_power: Vec::new(),
            spare_keys: Vec::new(),
            spare_history: Vec::new(),
        })
    }

    /// The walls.
    pub fn walls(&self) -> &[Wall] {
        &self.walls
    }

    /// The surface models.
    pub fn models(&self) -> &[Box<dyn SurfaceModel>] {
        &self.models
    }

    /// Index of the wall named `name`.
    pub fn index(&self, name: &str) -> Option<usize> {
        self.walls.iter().position(|w| w.name == name)
    }

    /// The evolving state.
    pub fn state(&self) -> &WallState {
        &self.state
    }

    /// Force on wall `w` at the last evaluation, N: minus the sum of the
    /// forces its pairs put on the particles.
    pub fn force_on(&self, w: usize) -> Vec3 {
        self.state.loads[w].force
    }

    /// Torque on wall `w` about its reference point at its current offset
    /// ([`Walls::reference_point`]) at the last evaluation, N m.
    pub fn torque_on(&self, w: usize) -> Vec3 {
        self.state.loads[w].torque
    }

    /// Particles touching wall `w` (gap < 0) at the last evaluation.
    pub fn touching(&self, w: usize) -> u32 {
        self.state.loads[w].touching
    }

    /// Displacement of wall `w` at the last evaluation, m.
    pub fn offset(&self, w: usize) -> Vec3 {
        self.offset[w]
    }

    /// Reference point of wall `w` at its current offset, m.
    pub fn reference_point(&self, w: usize) -> Vec3 {
        self.walls[w].reference + self.offset[w]
    }

    /// Vertices of wall `w` at its current offset (a plane: its point), m.
    pub fn vertices(&self, w: usize) -> Vec<Vec3> {
        let o = self.offset[w];
        match &self.walls[w].shape {
            Shape::Plane { point, .. } => vec![point + o],
            Shape::Mesh { vertices, .. } => vertices.iter().map(|v| v + o).collect(),
        }
    }

    /// The pairs within some model's range at the last evaluation, ordered
    /// by particle then wall.
    pub fn contacts(&self) -> &[WallContact] {
        &self.contacts
    }

    /// Work done so far on the particles by all walls, J.
    pub fn work(&self) -> f64 {
        self.state.work.iter().sum()
    }

    /// Search the candidates again, and the batches, at the next use (the
    /// particles were replaced).
    pub(crate) fn invalidate(&mut self) {
        self.cand_valid = false;
        self.batches_valid = false;
    }

    /// Replace the evolving state over `n` particles at scene time `t`,
    /// after checking it against these walls and models and in itself.
    pub(crate) fn restore(&mut self, st: WallState, n: usize, t: f64) -> Result<(), CoreError> {
        self.check_state(&st, n)?;
        self.state = st;
        self.set_pose(t);
        self.invalidate();
        Ok(())
    }

    fn check_state(&self, st: &WallState, n: usize) -> Result<(), CoreError> {
        let bad = |what: &str, reason: String| {
            Err(CoreError::BadState {
                what: format!("walls: {what}"),
                reason,
            })
        };
        let (nm, nw) = (self.models.len(), self.walls.len());
        for (what, got, want) in [
            ("dissipated work", st.dissipated.len(), nm),
            ("dashpot powers", st.last_power.len(), nm),
            ("wall work", st.work.len(), nw),
            ("wall powers", st.wall_power.len(), nw),
            ("wall loads", st.loads.len(), nw),
        ] {
            if got != want {
                return bad(what, format!("{got} entries for {want}"));
            }
        }
        if st.width != self.state.width {
            return bad(
                "history",
                format!(
                    "{} values per record, the surface models keep {}",
                    st.width, self.state.width
                ),
            );
        }
        if st.history.len() != st.keys.len() * st.width {
            return bad(
                "history",
                format!(
                    "{} values for {} records of {}",
                    st.history.len(),
                    st.keys.len(),
                    st.width
                ),
            );
        }
        for (k, w) in st.keys.windows(2).enumerate() {
            if w[0] >= w[1] {
                return bad(&format!("history key {}", k + 1), "is out of order".into());
            }
        }
        if let Some((k, &[i, w])) = st
            .keys
            .iter()
            .enumerate()
            .find(|(_, &[i, w])| i as usize >= n || w as usize >= nw)
        {
            return bad(
                &format!("history key {k} ({i}, {w})"),
                format!("is not (particle < {n}, wall < {nw})"),
            );
        }
        let loads = st
            .loads
            .iter()
            .flat_map(|l| l.force.iter().chain(l.torque.iter()));
        let scalars = st
            .history
            .iter()
            .chain(&st.dissipated)
            .chain(&st.last_power);
        if scalars
            .chain(&st.work)
            .chain(&st.wall_power)
            .chain(loads)
            .any(|x| !x.is_finite())
        {
            return bad("values", "are not all finite".into());
        }
        Ok(())
    }

    /// The poses of the walls at time `t`.
    fn set_pose(&mut self, t: f64) {
        for (k, w) in self.walls.iter().enumerate() {
            (self.offset[k], self.velocity[k]) = w.pose(t);
        }
    }

    /// Whether the candidates must be searched again: none yet, or some
    /// particle or wall moved more than half of `skin` since they were.
    fn needs_search(&self, p: &Particles, skin: f64) -> bool {
        if !self.cand_valid || self.ref_pos.len() != p.len() {
            return true;
        }
        let lim2 = 0.25 * skin * skin;
        // Written negated so that a non-finite displacement counts as moved.
        #[allow(clippy::neg_cmp_op_on_partial_ord)]
        let moved = |a: &[Vec3], b: &[Vec3]| {
            a.iter()
                .zip(b)
                .any(|(x, y)| !((x - y).norm_squared() <= lim2))
        };
        moved(&self.offset, &self.ref_offset) || moved(&p.pos, &self.ref_pos)
    }

    /// The (particle, wall) pairs, and the facets of a mesh, whose gap is
    /// below their wall's range plus `margin`. Between searches no particle
    /// and no wall moves more than half the margin (`needs_search`), so no
    /// distance from a particle centre to a point of a wall changes by more
    /// than the margin: a pair (or facet) within range now was within range
    /// plus the margin at the search. Facets are culled by their boxes,
    /// whose distance is a lower bound of the facet's, so the test errs on
    /// the side of keeping. Ordered by particle, then wall, then facet.
    fn search(&mut self, p: &Particles, margin: f64) {
        self.cand.clear();
        self.cand_facets.clear();
        let margin = margin * (1.0 + 1e-9);
        for i in 0..p.len() {
            for (w, wall) in self.walls.iter().enumerate() {
                let Some(range) = self.range[w] else {
                    continue;
                };
                let x = p.pos[i] - self.offset[w];
                let lim = range + margin + p.radius[i];
                let start = self.cand_facets.len() as u32;
                let keep = match &wall.shape {
                    Shape::Plane { point, normal } => (x - point).dot(normal) < lim,
                    Shape::Mesh { .. } => {
                        if wall.bounds.distance(&x) < lim {
                            for (f, b) in wall.facet_boxes.iter().enumerate() {
                                if b.distance(&x) < lim {
                                    self.cand_facets.push(f as u32);
                                }
                            }
                        }
                        self.cand_facets.len() as u32 > start
                    }
                };
                if keep {
                    self.cand.push(Candidate {
                        i: i as u32,
                        wall: w as u32,
                        facets: [start, self.cand_facets.len() as u32],
                    });
                }
            }
        }
        self.ref_pos.clear();
        self.ref_pos.extend_from_slice(&p.pos);
        self.ref_offset.clone_from(&self.offset);
        self.cand_valid = true;
    }

    /// The pairs within range at the current positions into `contacts`
    /// (slots unset). For a mesh, the closest point over the listed facets:
    /// the first of equally close ones.
    fn find_contacts(&mut self, p: &Particles) {
        self.contacts.clear();
        for c in &self.cand {
            let (i, w) = (c.i as usize, c.wall as usize);
            let wall = &self.walls[w];
            let Some(range) = self.range[w] else {
                continue;
            };
            let x = p.pos[i] - self.offset[w];
            let r = p.radius[i];
            let found = match &wall.shape {
                Shape::Plane { point, normal } => contact_sphere_plane(&x, r, point, normal, range),
                Shape::Mesh {
                    vertices,
                    triangles,
                } => {
                    let mut best: Option<Contact> = None;
                    for &f in &self.cand_facets[c.facets[0] as usize..c.facets[1] as usize] {
                        let tri = Wall::facet(vertices, &triangles[f as usize]);
                        if let Some(ct) = contact_sphere_triangle(&x, r, &tri, range) {
                            if best.is_none_or(|b| ct.gap < b.gap) {
                                best = Some(ct);
                            }
                        }
                    }
                    best
                }
            };
            if let Some(ct) = found {
                self.contacts.push(WallContact {
                    n: ct.n,
                    gap: ct.gap,
                    point: ct.point + self.offset[w],
                    v_wall: self.velocity[w],
                    i: c.i,
                    wall: c.wall,
                    slot: NONE,
                });
            }
        }
    }

    /// Give each pair below its wall's history gap a record: carried over by
    /// key from the previous evaluation, zeroed when new. Records of pairs
    /// no longer below it are dropped, their energy counted as dissipated
    /// by their models. One merge walk of the two key lists (both ascending).
    fn update_history(&mut self) {
        let st = &mut self.state;
        let width = st.width;
        let old_keys = std::mem::replace(&mut st.keys, std::mem::take(&mut self.spare_keys));
        let old = std::mem::replace(&mut st.history, std::mem::take(&mut self.spare_history));
        st.keys.clear();
        st.history.clear();
        let (models, offsets) = (&self.models, &self.offsets);
        let drop_record = |dissipated: &mut [f64], rec: &[f64]| {
            for (m, model) in models.iter().enumerate() {
                let len = model.history_len();
                if len > 0 {
                    let o = offsets[m];
                    dissipated[m] += model.history_energy(&rec[o..o + len]);
                }
            }
        };
        let mut k = 0;
        for c in &mut self.contacts {
            let key = [c.i, c.wall];
            while k < old_keys.len() && old_keys[k] < key {
                drop_record(&mut st.dissipated, &old[k * width..(k + 1) * width]);
                k += 1;
            }
            let carried = k < old_keys.len() && old_keys[k] == key;
            let within = self.history_gap[c.wall as usize].is_some_and(|g| c.gap < g);
            if within {
                c.slot = st.keys.len() as u32;
                st.keys.push(key);
                if carried {
                    st.history
                        .extend_from_slice(&old[k * width..(k + 1) * width]);
                } else {
                    st.history.resize(st.history.len() + width, 0.0);
                }
            } else if carried {
                drop_record(&mut st.dissipated, &old[k * width..(k + 1) * width]);
            }
            k += carried as usize;
        }
        for r in k..old_keys.len() {
            drop_record(&mut st.dissipated, &old[r * width..(r + 1) * width]);
        }
        self.spare_keys = old_keys;
        self.spare_history = old;
    }

    /// Slots of the pairs by key, without changing the history (the
    /// geometry of a restored state, for its energy).
    fn lookup_slots(&mut self) {
        let keys = &self.state.keys;
        for c in &mut self.contacts {
            c.slot = keys
                .binary_search(&[c.i, c.wall])
                .map_or(NONE, |s| s as u32);
        }
    }

    /// Each model's batch: the pairs of its walls within its range.
    fn fill_batches(&mut self) {
        for (m, model) in self.models.iter().enumerate() {
            let range = model.range();
            let on = &self.acts[m];
            let b = &mut self.batches[m];
            b.clear();
            b.extend(
                self.contacts
                    .iter()
                    .filter(|c| on[c.wall as usize] && c.gap < range),
            );
        }
        self.batches_valid = true;
    }

    /// The geometry at time `t`: poses, candidates (searched again when due,
    /// with margin `skin`) and pairs.
    fn geometry(&mut self, p: &Particles, t: f64, skin: f64) {
        self.set_pose(t);
        if self.needs_search(p, skin) {
            self.search(p, skin);
        }
        self.find_contacts(p);
    }

    /// Evaluate the surface models at time `t` (the time of the positions
    /// `p.pos`), adding their forces and torques on the particles to
    /// `force` and `torque`, advancing springs by `dt`, and add the step's
    /// dashpot work and the walls' work on the particles by `rule`.
    /// `skin`: the candidates' margin (the neighbour list's).
    pub(crate) fn evaluate(
        &mut self,
        p: &Particles,
        (t, dt, rule): (f64, f64, Quadrature),
        skin: f64,
        (force, torque): (&mut [Vec3], &mut [Vec3]),
    ) {
        self.geometry(p, t, skin);
        self.update_history();
        self.fill_batches();
        let nw = self.walls.len();
        self.state.loads.fill(WallLoad::default());
        let wall_power = &mut self.wall_power;
        wall_power.clear();
        wall_power.resize(nw, 0.0);
        for (m, model) in self.models.iter().enumerate() {
            let batch = &self.batches[m];
            self.accum.reset(batch.len());
            let st = &mut self.state;
            let hist = HistoryMut {
                data: &mut st.history[..],
                width: st.width,
                offset: self.offsets[m],
            };
            model.accumulate(&WallBatch { contacts: batch }, p, hist, &mut self.accum, dt);
            // The pairs' forces on the particles, their opposites on the walls,
            // one at a time in batch order.
            for (k, c) in batch.iter().enumerate() {
                let (f, tq) = (self.accum.force[k], self.accum.torque[k]);
                let (i, w) = (c.i as usize, c.wall as usize);
                force[i] += f;
                torque[i] += tq;
                let (load, o) = (&mut st.loads[w], self.walls[w].reference + self.offset[w]);
                load.force -= f;
                load.torque -= (p.pos[i] - o).cross(&f) + tq;
                wall_power[w] += f.dot(&c.v_wall);
            }
            let (p0, p1) = (st.last_power[m], self.accum.power);
            st.dissipated[m] += self.accum.dissipated + rule.work(dt, p0, p1);
            st.last_power[m] = p1;
        }
        let st = &mut self.state;
        for c in &self.contacts {
            st.loads[c.wall as usize].touching += (c.gap < 0.0) as u32;
        }
        for (work, (&p0, &p1)) in st
            .work
            .iter_mut()
            .zip(st.wall_power.iter().zip(wall_power.iter()))
        {
            *work += rule.work(dt, p0, p1);
        }
        std::mem::swap(&mut st.wall_power, wall_power);
    }

    /// [(name, stored energy)] and [(name, dissipated work)] of each surface
    /// model at the positions `p` of scene time `t`, J.
    pub(crate) fn energies(
        &mut self,
        p: &Particles,
        t: f64,
        skin: f64,
    ) -> [Vec<(&'static str, f64)>; 2] {
        if !self.batches_valid {
            self.geometry(p, t, skin);
            self.lookup_slots();
            self.fill_batches();
        }
        let st = &self.state;
        let stored = self
            .models
            .iter()
            .enumerate()
            .map(|(m, model)| {
                let hist = HistoryRef {
                    data: &st.history,
                    width: st.width,
                    offset: self.offsets[m],
                };
                let b = WallBatch {
                    contacts: &self.batches[m],
                };
                (model.name(), model.stored_energy(&b, p, hist))
            })
            .collect();
        let names = self.models.iter().map(|m| m.name());
        [stored, names.zip(st.dissipated.iter().copied()).collect()]
    }

    /// Squared angular frequencies and damping rates, per degree of freedom
    /// (normal, tangential, rolling, torsion), of the stiffest particle
    /// against the walls, for [`crate::Scene::critical_dt`]. A wall has an
    /// infinite mass: one contact is a spring between the particle and a
    /// fixed point, with the levers of the contact laws' wall limit (normal:
    /// 1/m; tangential: 1/m + r^2/I at lever r; rolling and torsion: lever
    /// 2 r, so (2 r)^2 / I, twice a pair's r^2 (1/I + 1/I)). Against a wall
    /// the tangential and rolling springs share the particle's spin and
    /// couple (a pair's do not: its tangential spring sees the sum of the
    /// spins, its rolling spring the difference): their joint mode has the
    /// largest eigenvalue of the 2 x 2 matrix [[k_t u.u, sqrt(k_t k_r) u.q],
    /// [., k_r q.q]] with u = (1/sqrt m, r/sqrt I), q = (0, 2 r/sqrt I),
    /// which bounds both slots. Each model counts once per wall it acts on
    /// (a particle touches each wall at most once), summed over models: an
    /// upper bound of the eigenvalue of the sum (Weyl).
    pub(crate) fn stability_terms(&self, p: &Particles) -> ([f64; 4], [f64; 4]) {
        let (mut w2, mut lam) = ([0.0f64; 4], [0.0f64; 4]);
        for i in 0..p.len() {
            let (im, r2i) = (p.inv_mass[i], p.radius[i] * p.radius[i] * p.inv_inertia[i]);
            let (uu, qq, uq) = (im + r2i, 4.0 * r2i, 2.0 * r2i);
            let joint = |kt: f64, kr: f64| {
                let (a, d, b) = (kt * uu, kr * qq, (kt * kr).sqrt() * uq);
                0.5 * (a + d) + (0.25 * (a - d) * (a - d) + b * b).sqrt()
            };
            let (mut wi, mut li) = ([0.0f64; 4], [0.0f64; 4]);
            for (m, model) in self.models.iter().enumerate() {
                let f = self.acts[m].iter().filter(|&&a| a).count() as f64;
                let (k, g) = (model.stiffness(), model.damping());
                let kw = [
                    k.normal * im,
                    joint(k.tangential, k.rolling),
                    0.0,
                    k.torsion * qq,
                ];
                let gw = [
                    g.normal * im,
                    joint(g.tangential, g.rolling),
                    0.0,
                    g.torsion * qq,
                ];
                for d in 0..4 {
                    wi[d] += f * kw[d];
                    li[d] += f * gw[d];
                }
            }
            (wi[2], li[2]) = (wi[1], li[1]);
            for d in 0..4 {
                w2[d] = w2[d].max(wi[d]);
                lam[d] = lam[d].max(li[d]);
            }
        }
        (w2, lam)
    }
}

/// The scene's hooks for walls.
impl crate::Scene {
    /// Give the scene `walls` (replacing any it had). Their surface models
    /// are evaluated with the fast models at every step, after the pair
    /// models, at the time of the positions. Refuses a wall whose path is
    /// not finite at the scene's time. The forces held are no longer those
    /// of the state: the next step computes them again.
    pub fn set_walls(&mut self, walls: Walls) -> Result<(), CoreError> {
        let mut walls = Box::new(walls);
        walls.set_pose(self.state.time);
        walls.invalidate();
        let finite = |v: &Vec3| v.iter().all(|c| c.is_finite());
        if let Some(w) = (0..walls.walls.len())
            .find(|&w| !(finite(&walls.offset[w]) && finite(&walls.velocity[w])))
        {
            return Err(bad_wall(
                walls.walls[w].name(),
                format!("its path is not finite at t = {:e} s", self.state.time),
            ));
        }
        self.walls = Some(walls);
        self.state.forces_valid = false;
        Ok(())
    }

    /// The walls, if the scene has any.
    pub fn walls(&self) -> Option<&Walls> {
        self.walls.as_deref()
    }

    /// The walls' evolving state, for a checkpoint (beside [`crate::Scene::state`]).
    pub fn wall_state(&self) -> Option<&WallState> {
        self.walls.as_deref().map(Walls::state)
    }

    /// Replace the walls' evolving state (resume from a checkpoint, after
    /// [`crate::Scene::restore`]) over the particles `p`, at the scene's
    /// time. Checked against the scene's walls and models and in itself;
    /// a damaged state is refused and the scene left as it was.
    pub fn restore_walls(&mut self, state: WallState, p: &Particles) -> Result<(), CoreError> {
        let t = self.state.time;
        let Some(w) = &mut self.walls else {
            return Err(CoreError::BadState {
                what: "walls:".into(),
                reason: "the scene has no walls".into(),
            });
        };
        w.restore(state, p.len(), t)
    }
}
