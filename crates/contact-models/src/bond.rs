//! Elastic bond (sintered neck), paper section 2.1.2, Eqs. 3-12.

use crate::kernels::{rotate_spring, spring_energy};
use crate::lanes::{run_chunks, Chunk, Col, LANES};
use crate::{check, ParamError};
use dem_core::{ForceAccum, HistoryMut, HistoryRef, PairBatch, PairModel, PairSource, Particles};
use serde::{Deserialize, Serialize};

/// Bond coefficients (TOML section `[bond]`): stiffness k (N/m) and damping
/// gamma (kg/s, the paper's eta) of the normal, tangential, rolling and torsion springs.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BondParams {
    /// Normal stiffness, N/m.
    pub k_n: f64,
    /// Normal damping, kg/s.
    pub gamma_n: f64,
    /// Tangential stiffness, N/m.
    pub k_t: f64,
    /// Tangential damping, kg/s.
    pub gamma_t: f64,
    /// Rolling stiffness, N/m.
    pub k_r: f64,
    /// Rolling damping, kg/s.
    pub gamma_r: f64,
    /// Torsion stiffness, N/m.
    pub k_o: f64,
    /// Torsion damping, kg/s.
    pub gamma_o: f64,
}

impl Default for BondParams {
    /// The paper's values (Figure 3; `parameters.toml` `[bond]`).
    fn default() -> Self {
        Self {
            k_n: 1e5,
            gamma_n: 1.25e-7,
            k_t: 1e5,
            gamma_t: 2.5e-8,
            k_r: 1e5,
            gamma_r: 6.25e-9,
            k_o: 1e5,
            gamma_o: 6.25e-9,
        }
    }
}

impl BondParams {
    /// The same springs with every dashpot removed (conservation tests).
    pub fn undamped(mut self) -> Self {
        self.gamma_n = 0.0;
        self.gamma_t = 0.0;
        self.gamma_r = 0.0;
        self.gamma_o = 0.0;
        self
    }
}

/// Spring-dashpot bond on all four degrees of freedom. History per bond:
/// tangential spring (3), rolling spring (3), torsion spring along n (1).
///
/// Force on i from each spring: f = k xi + eta xi_dot (Eq. 12). The normal
/// spring is the change of centre distance from the bond's rest length; the
/// others start at zero when the bond forms. The torsion spring is stored as
/// a signed length along the current n, so it is re-aligned with n every step
/// rather than projected onto the tangent plane (which would destroy it).
#[derive(Debug, Clone)]
pub struct ElasticBond {
    p: BondParams,
}

impl ElasticBond {
    /// Validate the coefficients: stiffnesses > 0, dampings >= 0, all finite.
    pub fn new(p: BondParams) -> Result<Self, ParamError> {
        check("bond.k_n", p.k_n, 0.0, true)?;
        check("bond.k_t", p.k_t, 0.0, true)?;
        check("bond.k_r", p.k_r, 0.0, true)?;
        check("bond.k_o", p.k_o, 0.0, true)?;
        check("bond.gamma_n", p.gamma_n, 0.0, false)?;
        check("bond.gamma_t", p.gamma_t, 0.0, false)?;
        check("bond.gamma_r", p.gamma_r, 0.0, false)?;
        check("bond.gamma_o", p.gamma_o, 0.0, false)?;
        Ok(Self { p })
    }

    /// The coefficients.
    pub fn params(&self) -> &BondParams {
        &self.p
    }

    /// Spring arithmetic of a chunk of bonds:
    /// the springs are rotated onto the tangent plane and incremented with
    /// the drift rates, the forces follow Eq. 12 (f = k xi + eta xi_dot,
    /// dashpots on the predicted rates). Returns the dashpot power, W.
    #[inline(always)]
    fn springs(&self, c: &mut Chunk, dt: f64) -> f64 {
        let k = &self.p;
        let mut power: Col = [0.0; LANES];
        for (l, pw) in power.iter_mut().enumerate() {
            let n = c.n.at(l);
            let (kv, kd) = c.kinematics(l);
            // Normal: stretch from rest length; positive force pulls i toward j.
            let vn = kd.normal_rate(&n);
            let f_n = k.k_n * c.stretch[l] + k.gamma_n * vn;
            let (h_t, h_r, h_o) = c.springs(l);
            let xt = rotate_spring(&h_t, &n) + kv.tangential_rate(&n) * dt;
            let xr = rotate_spring(&h_r, &n) + kv.rolling_rate(&n) * dt;
            let xo = h_o + kv.torsion_rate(&n) * dt;
            let (vt, vr, vo) = (
                kd.tangential_rate(&n),
                kd.rolling_rate(&n),
                kd.torsion_rate(&n),
            );
            c.f_n[l] = f_n;
            c.f_t.set(l, xt * k.k_t + vt * k.gamma_t);
            c.f_r.set(l, xr * k.k_r + vr * k.gamma_r);
            c.f_o[l] = k.k_o * xo + k.gamma_o * vo;
            c.set_springs(l, xt, xr, xo);
            *pw = k.gamma_n * vn * vn
                + k.gamma_t * vt.norm_squared()
                + k.gamma_r * vr.norm_squared()
                + k.gamma_o * vo * vo;
        }
        power[..c.m].iter().sum()
    }

    /// Every bond of `b`, chunk by chunk; returns the dashpot power, W. Its
    /// own function so that [`dem_core::vectorized!`] inlines it with its
    /// inputs as values.
    #[inline(always)]
    fn run(
        &self,
        b: &PairBatch,
        p: &Particles,
        hist: &mut HistoryMut<'_>,
        out: &mut ForceAccum,
        dt: f64,
    ) -> f64 {
        run_chunks!(b.pairs.iter(), p, hist, out, |c| (self.springs(c, dt), 0.0)).0
    }
}

/// History values per bond.
pub const BOND_HISTORY: usize = 7;
// The staged kernels carry exactly these springs.
const _: () = assert!(BOND_HISTORY == crate::lanes::SPRINGS);

impl PairModel for ElasticBond {
    fn name(&self) -> &'static str {
        "bond"
    }
    fn source(&self) -> PairSource {
        PairSource::Bonds
    }
    fn range(&self, _r_max: f64) -> f64 {
        0.0
    }
    fn history_len(&self) -> usize {
        BOND_HISTORY
    }
    spring_dashpot_coefficients!();

    fn accumulate(
        &self,
        b: &PairBatch,
        p: &Particles,
        mut hist: HistoryMut<'_>,
        out: &mut ForceAccum,
        dt: f64,
    ) {
        let power = dem_core::vectorized!(self.run(b, p, &mut hist, out, dt));
        out.power += power;
    }

    fn stored_energy(&self, b: &PairBatch, _p: &Particles, hist: HistoryRef<'_>) -> f64 {
        let c = &self.p;
        b.pairs
            .iter()
            .map(|g| {
                let h = hist.record(g.slot, BOND_HISTORY);
                let s = g.dist - g.rest;
                0.5 * c.k_n * s * s + spring_energy(c.k_t, c.k_r, c.k_o, h)
            })
            .sum()
    }
}
