//! Sigmoid capillary attraction, paper Eq. 23.

use crate::kernels::{capillary_potential, capillary_radial};
use crate::{check, ParamError};
use dem_core::{ForceAccum, HistoryMut, HistoryRef, PairBatch, PairModel, PairSource, Particles};
use serde::{Deserialize, Serialize};

/// Capillary coefficients (TOML section `[capillary]`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CapillaryParams {
    /// Maximum force psi, N.
    pub psi: f64,
    /// Centre distance at which the force has fallen to psi/2, m.
    pub d_cutoff: f64,
    /// Sharpness of the drop, 1/m.
    pub kappa: f64,
    /// Fraction of psi at which the sigmoid tail is truncated. The
    /// truncation distance is d_cutoff + atanh(1 - 2 tail) / kappa (68.9 nm
    /// for the paper's values and the default 0.01), inside the paper's 70 nm
    /// Verlet radius.
    pub tail: f64,
}

impl Default for CapillaryParams {
    /// The paper's values (`parameters.toml` `[capillary]`).
    fn default() -> Self {
        Self {
            psi: 1e-9,
            d_cutoff: 56e-9,
            kappa: 1.78571429e8,
            tail: 0.01,
        }
    }
}

/// f = psi/2 [1 - tanh(kappa (|x_j - x_i| - d_cutoff))], attractive, along
/// the centre line (Eq. 23); acts on every listed pair within the
/// truncation distance, bonded or not.
#[derive(Debug, Clone)]
pub struct Capillary {
    p: CapillaryParams,
    range: f64,
}

impl Capillary {
    /// Validate: psi >= 0, d_cutoff > 0, kappa > 0, 0 < tail < 0.5.
    pub fn new(p: CapillaryParams) -> Result<Self, ParamError> {
        check("capillary.psi", p.psi, 0.0, false)?;
        check("capillary.d_cutoff", p.d_cutoff, 0.0, true)?;
        check("capillary.kappa", p.kappa, 0.0, true)?;
        check("capillary.tail", p.tail, 0.0, true)?;
        if p.tail >= 0.5 {
            return Err(ParamError {
                name: "capillary.tail",
                value: p.tail,
                reason: "must be < 0.5 (the force is psi/2 at d_cutoff)".into(),
            });
        }
        let range = p.d_cutoff + (1.0 - 2.0 * p.tail).atanh() / p.kappa;
        Ok(Self { p, range })
    }

    /// The coefficients.
    pub fn params(&self) -> &CapillaryParams {
        &self.p
    }

    /// Truncation distance (centre to centre), m.
    pub fn truncation(&self) -> f64 {
        self.range
    }
}

impl PairModel for Capillary {
    fn name(&self) -> &'static str {
        "capillary"
    }
    fn source(&self) -> PairSource {
        PairSource::Neighbours
    }
    fn range(&self, _r_max: f64) -> f64 {
        self.range
    }

    fn accumulate(
        &self,
        b: &PairBatch,
        _p: &Particles,
        _hist: HistoryMut<'_>,
        out: &mut ForceAccum,
        _dt: f64,
    ) {
        let (psi, kappa, dc, range) = (self.p.psi, self.p.kappa, self.p.d_cutoff, self.range);
        let (dist, radial) = (b.cols.dist, &mut out.radial[..]);
        dem_core::vectorized!(add_forces(psi, kappa, dc, range, dist, radial))
    }

    fn stored_energy(&self, b: &PairBatch, _p: &Particles, _hist: HistoryRef<'_>) -> f64 {
        let (psi, kappa, dc, range) = (self.p.psi, self.p.kappa, self.p.d_cutoff, self.range);
        b.cols
            .dist
            .iter()
            .map(|&d| capillary_potential(psi, kappa, dc, range, d))
            .sum()
    }
}

/// Add the force of Eq. 23 over the distance (see `ForceAccum::radial`) at
/// each distance below `range` to `radial`.
/// Branch-free over the distance column: the loop vectorises. Its inputs are
/// arguments so that, inlined into [`dem_core::vectorized!`]'s closures,
/// they are values rather than captured references.
#[inline(always)]
fn add_forces(psi: f64, kappa: f64, dc: f64, range: f64, dist: &[f64], radial: &mut [f64]) {
    for (&d, fr) in dist.iter().zip(radial.iter_mut()) {
        let f = capillary_radial(psi, kappa, dc, d);
        *fr += if d < range { f } else { 0.0 };
    }
}
