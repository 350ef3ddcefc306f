//! Hamaker van der Waals attraction between spheres, paper Eqs. 18-20.

use crate::kernels::{hamaker_potential, hamaker_radial};
use crate::{check, ParamError};
use dem_core::{ForceAccum, HistoryMut, HistoryRef, PairBatch, PairModel, PairSource, Particles};
use serde::{Deserialize, Serialize};

/// Van der Waals coefficients (TOML section `[vdw]`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct VdwParams {
    /// Particle-particle Hamaker constant A, J.
    pub hamaker_particle: f64,
    /// Saturation distance h0: gaps below it are clamped to it, m.
    pub h0: f64,
    /// Surface gap beyond which the attraction is truncated (the potential is
    /// shifted to vanish there), m. The paper does not state one: its code
    /// acts over the neighbour list. 10 nm keeps the truncated force below
    /// 1.5 % of the saturated force for 14 nm spheres and fits inside the
    /// paper's 42 nm Verlet radius.
    pub cutoff_gap: f64,
}

impl Default for VdwParams {
    /// The paper's values (`parameters.toml` `[vdw]`).
    fn default() -> Self {
        Self {
            hamaker_particle: 1e-19,
            h0: 1e-9,
            cutoff_gap: 10e-9,
        }
    }
}

/// Hamaker sphere-sphere attraction for any radii (Eq. 18, force from its
/// derivative; Eq. 20 for equal radii), with saturation at `h0`. Acts on
/// every listed pair within the cutoff, bonded or not: it is a body force.
#[derive(Debug, Clone)]
pub struct Hamaker {
    p: VdwParams,
}

impl Hamaker {
    /// Validate: A >= 0, h0 > 0, cutoff > h0.
    pub fn new(p: VdwParams) -> Result<Self, ParamError> {
        check("vdw.hamaker_particle", p.hamaker_particle, 0.0, false)?;
        check("vdw.h0", p.h0, 0.0, true)?;
        check("vdw.cutoff_gap", p.cutoff_gap, p.h0, true)?;
        Ok(Self { p })
    }

    /// The coefficients.
    pub fn params(&self) -> &VdwParams {
        &self.p
    }
}

impl PairModel for Hamaker {
    fn name(&self) -> &'static str {
        "vdw"
    }
    fn source(&self) -> PairSource {
        PairSource::Neighbours
    }
    fn range(&self, r_max: f64) -> f64 {
        2.0 * r_max + self.p.cutoff_gap
    }
    fn near_pairs(&self) -> bool {
        true
    }

    fn accumulate(
        &self,
        b: &PairBatch,
        _p: &Particles,
        _hist: HistoryMut<'_>,
        out: &mut ForceAccum,
        _dt: f64,
    ) {
        let (a, h0, cut) = (self.p.hamaker_particle, self.p.h0, self.p.cutoff_gap);
        let c = &b.cols;
        let len = c.len();
        let cols = [&c.gap[..len], &c.dist[..len], &c.r_i[..len], &c.r_j[..len]];
        let radial = &mut out.radial[..len];
        let mut f = [0.0; BLOCK];
        for near in b.near.chunks(BLOCK) {
            dem_core::vectorized!(near_forces(a, h0, cut, near, cols, &mut f));
            for (&k, &fk) in near.iter().zip(&f) {
                radial[k as usize] += fk;
            }
        }
    }

    fn stored_energy(&self, b: &PairBatch, _p: &Particles, _hist: HistoryRef<'_>) -> f64 {
        let (a, h0, cut) = (self.p.hamaker_particle, self.p.h0, self.p.cutoff_gap);
        let c = &b.cols;
        (0..c.len())
            .filter(|&k| c.gap[k] < cut)
            .map(|k| {
                let (ri, rj) = (c.r_i[k], c.r_j[k]);
                hamaker_potential(a, ri, rj, c.gap[k], h0) - hamaker_potential(a, ri, rj, cut, h0)
            })
            .sum()
    }
}

/// Near pairs per block of [`near_forces`].
const BLOCK: usize = 64;

/// The force over the distance of each near pair `near` into `f`, zero
/// beyond the cutoff gap; `cols` are the gap, distance and radius columns.
/// Gathers, then branch-free arithmetic over the block: nearly every near
/// pair is within the cutoff, so computing all of them wastes little and the
/// loop vectorises (packed divisions).
#[inline(always)]
fn near_forces(a: f64, h0: f64, cut: f64, near: &[u32], cols: [&[f64]; 4], f: &mut [f64; BLOCK]) {
    let [gap, dist, r_i, r_j] = cols;
    // Unused lanes: beyond the cutoff, with finite values.
    let (mut g, mut d) = ([cut; BLOCK], [1.0; BLOCK]);
    let (mut ri, mut rj) = ([1.0; BLOCK], [1.0; BLOCK]);
    for (m, &k) in near.iter().enumerate().take(BLOCK) {
        let k = k as usize;
        (g[m], d[m], ri[m], rj[m]) = (gap[k], dist[k], r_i[k], r_j[k]);
    }
    for m in 0..BLOCK {
        let fr = hamaker_radial(a, ri[m], rj[m], g[m], d[m], h0);
        f[m] = if g[m] < cut { fr } else { 0.0 };
    }
}
