//! Elastic bond (sintered neck), paper section 2.1.2, Eqs. 3-12.

use crate::kernels::{apply_pair, pair_kinematics, rotate_spring, spring_energy};
use crate::{check, ParamError};
use dem_core::{
    ForceAccum, HistoryMut, HistoryRef, PairBatch, PairModel, PairSource, Particles, Stiffness,
    Vec3,
};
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
}

/// History values per bond.
pub const BOND_HISTORY: usize = 7;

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
    fn stiffness(&self) -> Stiffness {
        Stiffness {
            normal: self.p.k_n,
            tangential: self.p.k_t,
            rolling: self.p.k_r,
            torsion: self.p.k_o,
        }
    }

    fn accumulate(
        &self,
        b: &PairBatch,
        p: &Particles,
        mut hist: HistoryMut<'_>,
        out: &mut ForceAccum,
        dt: f64,
    ) {
        let c = &self.p;
        let mut diss = 0.0;
        for g in &b.pairs {
            let (i, j) = (g.i as usize, g.j as usize);
            let n = &g.n;
            // Springs advance with the drift velocities, dashpots see the predicted ones.
            let (k, kd) = pair_kinematics(p, g);
            let h = hist.record(g.slot, BOND_HISTORY);
            // Normal: stretch from rest length; positive force pulls i toward j.
            let vn = kd.normal_rate(n);
            let f_n = c.k_n * (g.dist - g.rest) + c.gamma_n * vn;
            // Tangential, rolling: rotate stored springs onto the tangent plane, then increment.
            let xt = rotate_spring(&Vec3::new(h[0], h[1], h[2]), n) + k.tangential_rate(n) * dt;
            let xr = rotate_spring(&Vec3::new(h[3], h[4], h[5]), n) + k.rolling_rate(n) * dt;
            let xo = h[6] + k.torsion_rate(n) * dt;
            h.copy_from_slice(&[xt.x, xt.y, xt.z, xr.x, xr.y, xr.z, xo]);
            let (vt, vr, vo) = (
                kd.tangential_rate(n),
                kd.rolling_rate(n),
                kd.torsion_rate(n),
            );
            let f_t = xt * c.k_t + vt * c.gamma_t;
            let f_r = xr * c.k_r + vr * c.gamma_r;
            let f_o = c.k_o * xo + c.gamma_o * vo;
            diss += c.gamma_n * vn * vn
                + c.gamma_t * vt.norm_squared()
                + c.gamma_r * vr.norm_squared()
                + c.gamma_o * vo * vo;
            apply_pair(out, i, j, n, &k, &(n * f_n), &f_t, &f_r, f_o);
        }
        out.power += diss;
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
