//! Hamaker van der Waals attraction between spheres, paper Eqs. 18-20.

use crate::kernels::{hamaker_force, hamaker_potential};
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
        let (gap, r_i, r_j) = (&c.gap[..len], &c.r_i[..len], &c.r_j[..len]);
        for (k, fr) in out.radial[..len].iter_mut().enumerate() {
            if gap[k] < cut {
                *fr += hamaker_force(a, r_i[k], r_j[k], gap[k], h0);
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
