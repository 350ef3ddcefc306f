//! Staged contact kernels. A chunk of up to [`LANES`] pairs is gathered from
//! the particle arrays into one array per quantity; the model's spring
//! arithmetic then runs as a loop across the chunk with no branches, so that
//! consecutive pairs are independent work for the processor (and for the
//! vectoriser); forces, torques and springs are scattered back.

use crate::kernels::{apply_pair, contact_velocity, levers, Kinematics};
use dem_core::{ForceAccum, HistoryMut, PairGeom, Particles, Vec3};

/// Pairs per chunk.
pub const LANES: usize = 4;

/// One value per lane.
pub type Col = [f64; LANES];

/// A vector per lane, one array per component.
#[derive(Debug, Clone, Copy)]
pub struct Col3 {
    /// x components.
    pub x: Col,
    /// y components.
    pub y: Col,
    /// z components.
    pub z: Col,
}

impl Col3 {
    const ZERO: Self = Self {
        x: [0.0; LANES],
        y: [0.0; LANES],
        z: [0.0; LANES],
    };

    /// The vector of lane `l`.
    #[inline(always)]
    pub fn at(&self, l: usize) -> Vec3 {
        Vec3::new(self.x[l], self.y[l], self.z[l])
    }

    /// Store `v` in lane `l`.
    #[inline(always)]
    pub fn set(&mut self, l: usize, v: Vec3) {
        self.x[l] = v.x;
        self.y[l] = v.y;
        self.z[l] = v.z;
    }
}

/// The per-particle arrays the contact kernels read, all sliced to the
/// particle count so that one index check covers every access.
pub(crate) struct ParticleView<'a> {
    /// Particle count.
    n: usize,
    radius: &'a [f64],
    vel: &'a [Vec3],
    omega: &'a [Vec3],
    vel_damp: &'a [Vec3],
    omega_damp: &'a [Vec3],
}

impl<'a> ParticleView<'a> {
    /// View of `p`.
    #[inline(always)]
    pub(crate) fn new(p: &'a Particles) -> Self {
        let n = p.len();
        Self {
            n,
            radius: &p.radius[..n],
            vel: &p.vel[..n],
            omega: &p.omega[..n],
            vel_damp: &p.vel_damp[..n],
            omega_damp: &p.omega_damp[..n],
        }
    }
}

/// Run a contact law over `pairs` in chunks of [`LANES`]: gather each chunk,
/// let `springs` compute it, scatter it, all in pair order. `springs` returns
/// the chunk's (dashpot power, slip loss); their sums over the chunks are
/// returned. A macro rather than a generic function: each model's loop is
/// then expanded in its own `accumulate`, where LLVM vectorises the lane
/// arithmetic; through a generic function taking a closure it did not for
/// the frictional contact (scalar code, 5 to 10 % slower compacted steps).
macro_rules! run_chunks {
    ($pairs:expr, $p:expr, $hist:expr, $out:expr, |$c:ident| $springs:expr) => {{
        let mut chunk = $crate::lanes::Chunk::default();
        let view = $crate::lanes::ParticleView::new($p);
        let hist: &mut dem_core::HistoryMut<'_> = $hist;
        let out: &mut dem_core::ForceAccum = $out;
        let (mut power, mut loss) = (0.0f64, 0.0f64);
        let mut pairs = $pairs.peekable();
        while pairs.peek().is_some() {
            chunk.m = 0;
            while chunk.m < $crate::lanes::LANES {
                match pairs.next() {
                    Some(g) => chunk.push(g, &view, hist),
                    None => break,
                }
            }
            let (pw, ls): (f64, f64) = {
                let $c = &mut chunk;
                $springs
            };
            power += pw;
            loss += ls;
            chunk.scatter(hist, out);
        }
        (power, loss)
    }};
}
pub(crate) use run_chunks;

/// History values per pair that the staged kernels carry (tangential 3,
/// rolling 3, torsion 1).
pub const SPRINGS: usize = 7;

/// Inputs and outputs of one chunk of pairs (n from i to j, forces on i).
#[derive(Debug, Clone)]
pub struct Chunk {
    /// Lanes in use.
    pub m: usize,
    /// Particles and history slot of each lane.
    pub ids: [(u32, u32, u32); LANES],
    /// Unit normal.
    pub n: Col3,
    /// Surface gap, m.
    pub gap: Col,
    /// Centre distance minus the bond rest distance (the centre distance for contacts), m.
    pub stretch: Col,
    /// Lever arm of i to the contact point, m (see [`crate::kernels::Kinematics`]).
    pub a_i: Col,
    /// Lever arm of j, m.
    pub a_j: Col,
    /// Rolling lever, m.
    pub a_roll: Col,
    /// Torsion lever, m.
    pub r_tors: Col,
    /// Contact-point velocity of j relative to i, drift velocities, m/s.
    pub v: Col3,
    /// w_j - w_i, drift velocities, rad/s.
    pub w: Col3,
    /// Contact-point velocity for the dashpots (predicted velocities), m/s.
    pub vd: Col3,
    /// w_j - w_i for the dashpots, rad/s.
    pub wd: Col3,
    /// Springs: tangential, rolling (3 each), torsion; updated in place, m.
    pub h: [Col; SPRINGS],
    /// Output: normal force on i along n, N.
    pub f_n: Col,
    /// Output: tangential force on i at the contact point, N.
    pub f_t: Col3,
    /// Output: rolling quasi-force, N.
    pub f_r: Col3,
    /// Output: torsion quasi-force along n, N.
    pub f_o: Col,
}

impl Default for Chunk {
    fn default() -> Self {
        let z = [0.0; LANES];
        Self {
            m: 0,
            ids: [(0, 0, 0); LANES],
            n: Col3::ZERO,
            gap: z,
            stretch: z,
            a_i: z,
            a_j: z,
            a_roll: z,
            r_tors: z,
            v: Col3::ZERO,
            w: Col3::ZERO,
            vd: Col3::ZERO,
            wd: Col3::ZERO,
            h: [z; SPRINGS],
            f_n: z,
            f_t: Col3::ZERO,
            f_r: Col3::ZERO,
            f_o: z,
        }
    }
}

impl Chunk {
    /// Append pair `g` with its kinematics (Eqs. 4-11) and its springs from
    /// record `g.slot` of `hist`.
    #[inline(always)]
    pub(crate) fn push(&mut self, g: &PairGeom, p: &ParticleView<'_>, hist: &HistoryMut<'_>) {
        let l = self.m;
        let (i, j) = (g.i as usize, g.j as usize);
        // One check for every indexed access below.
        assert!(l < LANES && i < p.n && j < p.n);
        let n = g.n;
        let (a_i, a_j, a_roll, r_tors) = levers(p.radius[i], p.radius[j], g.gap);
        self.ids[l] = (g.i, g.j, g.slot);
        self.n.set(l, n);
        self.gap[l] = g.gap;
        self.stretch[l] = g.dist - g.rest;
        self.a_i[l] = a_i;
        self.a_j[l] = a_j;
        self.a_roll[l] = a_roll;
        self.r_tors[l] = r_tors;
        let (vi, vj, wi, wj) = (p.vel[i], p.vel[j], p.omega[i], p.omega[j]);
        self.v.set(l, contact_velocity(n, a_i, a_j, vi, vj, wi, wj));
        self.w.set(l, wj - wi);
        let (vi, vj) = (p.vel_damp[i], p.vel_damp[j]);
        let (wi, wj) = (p.omega_damp[i], p.omega_damp[j]);
        self.vd
            .set(l, contact_velocity(n, a_i, a_j, vi, vj, wi, wj));
        self.wd.set(l, wj - wi);
        let s = g.slot as usize * hist.width + hist.offset;
        let rec = &hist.data[s..s + SPRINGS];
        for (col, &v) in self.h.iter_mut().zip(rec) {
            col[l] = v;
        }
        self.m += 1;
    }

    /// Springs of lane `l`: tangential, rolling, torsion.
    #[inline(always)]
    pub fn springs(&self, l: usize) -> (Vec3, Vec3, f64) {
        let h = &self.h;
        (
            Vec3::new(h[0][l], h[1][l], h[2][l]),
            Vec3::new(h[3][l], h[4][l], h[5][l]),
            h[6][l],
        )
    }

    /// Store the springs of lane `l`.
    #[inline(always)]
    pub fn set_springs(&mut self, l: usize, t: Vec3, r: Vec3, o: f64) {
        for (col, x) in self.h.iter_mut().zip([t.x, t.y, t.z, r.x, r.y, r.z, o]) {
            col[l] = x;
        }
    }

    /// Kinematics of lane `l` with the drift velocities (they advance the
    /// springs) and with the predicted ones (the dashpots see those).
    #[inline(always)]
    pub fn kinematics(&self, l: usize) -> (Kinematics, Kinematics) {
        let k = Kinematics {
            a_i: self.a_i[l],
            a_j: self.a_j[l],
            a_roll: self.a_roll[l],
            r_tors: self.r_tors[l],
            v: self.v.at(l),
            w: self.w.at(l),
        };
        let kd = Kinematics {
            v: self.vd.at(l),
            w: self.wd.at(l),
            ..k
        };
        (k, kd)
    }

    /// Write the springs back to `hist` and apply the forces of every lane
    /// in use: `n f_n + f_t` on i (`f_t` at the contact point), the
    /// opposite on j, with torques that conserve angular momentum.
    #[inline(always)]
    pub(crate) fn scatter(&self, hist: &mut HistoryMut<'_>, out: &mut ForceAccum) {
        // Slices, not the vectors: stores through them cannot move the
        // vectors' own pointers, so those stay in registers.
        let force = &mut out.force[..];
        let torque = &mut out.torque[..force.len()];
        let data = &mut hist.data[..];
        for l in 0..self.m.min(LANES) {
            let (i, j, slot) = self.ids[l];
            assert!((i as usize) < force.len() && (j as usize) < force.len());
            let s = slot as usize * hist.width + hist.offset;
            for (v, col) in data[s..s + SPRINGS].iter_mut().zip(&self.h) {
                *v = col[l];
            }
            let n = self.n.at(l);
            apply_pair(
                (&mut *force, &mut *torque),
                (i as usize, j as usize),
                &n,
                (self.a_i[l], self.a_j[l], self.a_roll[l], self.r_tors[l]),
                &(n * self.f_n[l]),
                &self.f_t.at(l),
                &self.f_r.at(l),
                self.f_o[l],
            );
        }
    }
}
