//! Frictional (non-bonded) contact after Luding (2008), paper section 2.1.3, Eqs. 13-17.

use crate::kernels::{
    coulomb_spring, coulomb_spring_scalar, rotate_spring, spring_energy, Kinematics,
};
use crate::lanes::{run_chunks, Chunk, Col, LANES};
use crate::{check, ParamError};
use dem_core::{
    ForceAccum, HistoryMut, HistoryRef, PairBatch, PairGeom, PairModel, PairSource, Particles, Vec3,
};
use serde::{Deserialize, Serialize};

/// Contact coefficients (TOML section `[friction]`). `mu_*` are static
/// friction coefficients, `phi_*` the dynamic/static ratio (mu_d = phi mu_s).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FrictionParams {
    /// Normal stiffness, N/m.
    pub k_n: f64,
    /// Normal damping, kg/s.
    pub gamma_n: f64,
    /// Tangential stiffness, N/m.
    pub k_t: f64,
    /// Tangential damping, kg/s.
    pub gamma_t: f64,
    /// Static sliding friction coefficient.
    pub mu_t: f64,
    /// Dynamic/static ratio for sliding.
    pub phi_t: f64,
    /// Rolling stiffness, N/m.
    pub k_r: f64,
    /// Rolling damping, kg/s.
    pub gamma_r: f64,
    /// Static rolling friction coefficient.
    pub mu_r: f64,
    /// Dynamic/static ratio for rolling.
    pub phi_r: f64,
    /// Torsion stiffness, N/m.
    pub k_o: f64,
    /// Torsion damping, kg/s.
    pub gamma_o: f64,
    /// Static torsion friction coefficient.
    pub mu_o: f64,
    /// Dynamic/static ratio for torsion.
    pub phi_o: f64,
}

impl Default for FrictionParams {
    /// The paper's values (Figure 3; `parameters.toml` `[friction]`).
    fn default() -> Self {
        Self {
            k_n: 1e4,
            gamma_n: 5e-9,
            k_t: 1e4,
            gamma_t: 1e-9,
            mu_t: 1.0,
            phi_t: 1.0,
            k_r: 1e4,
            gamma_r: 2.5e-10,
            mu_r: 0.1,
            phi_r: 1.0,
            k_o: 1e4,
            gamma_o: 2.5e-10,
            mu_o: 0.1,
            phi_o: 1.0,
        }
    }
}

impl FrictionParams {
    /// The same contact with every dashpot removed.
    pub fn undamped(mut self) -> Self {
        self.gamma_n = 0.0;
        self.gamma_t = 0.0;
        self.gamma_r = 0.0;
        self.gamma_o = 0.0;
        self
    }
}

/// The configuration keys of the fields of [`FrictionParams`] in section
/// `$section`, in the order [`validate`] checks them.
macro_rules! friction_keys {
    ($section:literal) => {
        [
            concat!($section, ".k_n"),
            concat!($section, ".k_t"),
            concat!($section, ".k_r"),
            concat!($section, ".k_o"),
            concat!($section, ".gamma_n"),
            concat!($section, ".gamma_t"),
            concat!($section, ".gamma_r"),
            concat!($section, ".gamma_o"),
            concat!($section, ".mu_t"),
            concat!($section, ".mu_r"),
            concat!($section, ".mu_o"),
            concat!($section, ".phi_t"),
            concat!($section, ".phi_r"),
            concat!($section, ".phi_o"),
        ]
    };
}
pub(crate) use friction_keys;

/// Stiffnesses > 0, dampings and static coefficients >= 0, dynamic ratios
/// in [0, 1] (dynamic friction cannot exceed static); errors name the
/// parameter by its key in `keys` ([`friction_keys`]).
pub(crate) fn validate(p: &FrictionParams, keys: [&'static str; 14]) -> Result<(), ParamError> {
    let stiff = [p.k_n, p.k_t, p.k_r, p.k_o];
    let others = [
        p.gamma_n, p.gamma_t, p.gamma_r, p.gamma_o, p.mu_t, p.mu_r, p.mu_o,
    ];
    for (k, &v) in stiff.iter().enumerate() {
        check(keys[k], v, 0.0, true)?;
    }
    for (k, &v) in others.iter().enumerate() {
        check(keys[4 + k], v, 0.0, false)?;
    }
    for (k, v) in [p.phi_t, p.phi_r, p.phi_o].into_iter().enumerate() {
        let name = keys[11 + k];
        check(name, v, 0.0, false)?;
        if v > 1.0 {
            return Err(ParamError {
                name,
                value: v,
                reason: "must be <= 1 (dynamic friction cannot exceed static)".into(),
            });
        }
    }
    Ok(())
}

/// Dissipation of a capped spring: while static, its dashpot's power; while
/// slipping, the work the applied force extracted from the particles over
/// the step minus the energy the spring kept (`new2`, `old2`: squared spring
/// lengths after and before the step).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn spring_loss(
    power: &mut f64,
    loss: &mut f64,
    slip: bool,
    f_dot_rate: f64,
    eta_rate2: f64,
    k: f64,
    new2: f64,
    old2: f64,
    dt: f64,
) {
    let slip_loss = f_dot_rate * dt - 0.5 * k * (new2 - old2);
    *loss += if slip { slip_loss } else { 0.0 };
    *power += if slip { 0.0 } else { eta_rate2 };
}

/// One Luding contact (paper Eqs. 12-17) with the coefficients `c`, unit
/// normal `n` from i to j, surface gap `gap` < 0, kinematics `k` (drift
/// velocities: they advance the springs) and `kd` (predicted velocities:
/// the dashpots see them), and the springs (tangential, rolling, torsion)
/// of the previous step. Shared by the pair law and the wall law, which
/// differ only in their kinematics and levers.
#[inline(always)]
pub(crate) fn luding_contact(
    c: &FrictionParams,
    n: &Vec3,
    gap: f64,
    (k, kd): (&Kinematics, &Kinematics),
    springs: (Vec3, Vec3, f64),
    dt: f64,
) -> LudingOut {
    let n = *n;
    // Normal: repulsive spring-dashpot on the overlap, never attractive.
    let ov = -gap;
    let ov_rate = -kd.normal_rate(&n);
    let f_el = c.k_n * ov;
    let f_n = (f_el + c.gamma_n * ov_rate).max(0.0);
    let mut pw = (f_n - f_el) * ov_rate;
    let mut ls = 0.0;
    // Tangential, rolling, torsion: rotate, advance with the drift rates,
    // then the test force decides static or dynamic (Eqs. 13-17).
    let (h_t, h_r, h_o) = springs;
    let old_t = rotate_spring(&h_t, &n);
    let vt = kd.tangential_rate(&n);
    let (f_t, xt, slip_t) = coulomb_spring(
        old_t + k.tangential_rate(&n) * dt,
        &vt,
        c.k_t,
        c.gamma_t,
        c.mu_t * f_n,
        c.phi_t * c.mu_t * f_n,
    );
    spring_loss(
        &mut pw,
        &mut ls,
        slip_t,
        f_t.dot(&vt),
        c.gamma_t * vt.norm_squared(),
        c.k_t,
        xt.norm_squared(),
        old_t.norm_squared(),
        dt,
    );
    let old_r = rotate_spring(&h_r, &n);
    let vr = kd.rolling_rate(&n);
    let (f_r, xr, slip_r) = coulomb_spring(
        old_r + k.rolling_rate(&n) * dt,
        &vr,
        c.k_r,
        c.gamma_r,
        c.mu_r * f_n,
        c.phi_r * c.mu_r * f_n,
    );
    spring_loss(
        &mut pw,
        &mut ls,
        slip_r,
        f_r.dot(&vr),
        c.gamma_r * vr.norm_squared(),
        c.k_r,
        xr.norm_squared(),
        old_r.norm_squared(),
        dt,
    );
    let old_o = h_o;
    let vo = kd.torsion_rate(&n);
    let (f_o, xo, slip_o) = coulomb_spring_scalar(
        old_o + k.torsion_rate(&n) * dt,
        vo,
        c.k_o,
        c.gamma_o,
        c.mu_o * f_n,
        c.phi_o * c.mu_o * f_n,
    );
    spring_loss(
        &mut pw,
        &mut ls,
        slip_o,
        f_o * vo,
        c.gamma_o * vo * vo,
        c.k_o,
        xo * xo,
        old_o * old_o,
        dt,
    );
    LudingOut {
        f_n,
        f_t,
        f_r,
        f_o,
        springs: (xt, xr, xo),
        power: pw,
        loss: ls,
    }
}

/// What [`luding_contact`] returns.
pub(crate) struct LudingOut {
    /// Normal force magnitude, repulsive (>= 0): the force on i is -f_n n, N.
    pub f_n: f64,
    /// Tangential force on i at the contact point, N.
    pub f_t: Vec3,
    /// Rolling quasi-force, N.
    pub f_r: Vec3,
    /// Torsion quasi-force along n, N.
    pub f_o: f64,
    /// The springs to store: tangential, rolling, torsion, m.
    pub springs: (Vec3, Vec3, f64),
    /// Dashpot power, W.
    pub power: f64,
    /// Energy lost in slip this step, J.
    pub loss: f64,
}

/// Whether a record is a frictional contact: unbonded and overlapping.
#[inline(always)]
fn is_contact(g: &PairGeom) -> bool {
    !g.bonded && g.gap < 0.0
}

/// History values per contact: tangential (3), rolling (3), torsion (1).
pub const FRICTION_HISTORY: usize = 7;
// The staged kernels carry exactly these springs.
const _: () = assert!(FRICTION_HISTORY == crate::lanes::SPRINGS);

/// Luding's frictional contact: active only while two unbonded particles
/// overlap and the normal force is repulsive; each of the tangential, rolling
/// and torsion springs switches between static and dynamic friction with its
/// own coefficients. The springs are reset when the contact is lost.
#[derive(Debug, Clone)]
pub struct LudingFriction {
    p: FrictionParams,
}

impl LudingFriction {
    /// Validate: stiffnesses > 0, dampings and static coefficients >= 0,
    /// dynamic ratios in [0, 1] (dynamic friction cannot exceed static).
    pub fn new(p: FrictionParams) -> Result<Self, ParamError> {
        validate(&p, friction_keys!("friction"))?;
        Ok(Self { p })
    }

    /// The coefficients.
    pub fn params(&self) -> &FrictionParams {
        &self.p
    }

    /// Contact arithmetic of a chunk (Eqs. 13-17). Returns the dashpot power
    /// and the energy lost in slip over the lanes in use.
    #[inline(always)]
    fn springs(&self, ch: &mut Chunk, dt: f64) -> (f64, f64) {
        let (mut power, mut loss): (Col, Col) = ([0.0; LANES], [0.0; LANES]);
        for l in 0..LANES {
            let n = ch.n.at(l);
            let (k, kd) = ch.kinematics(l);
            let o = luding_contact(&self.p, &n, ch.gap[l], (&k, &kd), ch.springs(l), dt);
            ch.set_springs(l, o.springs.0, o.springs.1, o.springs.2);
            ch.f_n[l] = -o.f_n;
            ch.f_t.set(l, o.f_t);
            ch.f_r.set(l, o.f_r);
            ch.f_o[l] = o.f_o;
            power[l] = o.power;
            loss[l] = o.loss;
        }
        (power[..ch.m].iter().sum(), loss[..ch.m].iter().sum())
    }

    /// Every contact of `b`, chunk by chunk; returns the dashpot power (W)
    /// and the slip loss (J). Its own function so that
    /// [`dem_core::vectorized!`] inlines it with its inputs as values.
    #[inline(always)]
    fn run(
        &self,
        b: &PairBatch,
        p: &Particles,
        hist: &mut HistoryMut<'_>,
        out: &mut ForceAccum,
        dt: f64,
    ) -> (f64, f64) {
        let contacts = b.pairs.iter().filter(|g| is_contact(g));
        run_chunks!(contacts, p, hist, out, |c| self.springs(c, dt))
    }
}

impl PairModel for LudingFriction {
    fn name(&self) -> &'static str {
        "friction"
    }
    fn source(&self) -> PairSource {
        PairSource::Neighbours
    }
    fn range(&self, r_max: f64) -> f64 {
        2.0 * r_max
    }
    fn records_only(&self) -> bool {
        true
    }
    fn history_len(&self) -> usize {
        FRICTION_HISTORY
    }
    fn history_gap(&self) -> Option<f64> {
        Some(0.0)
    }
    fn history_energy(&self, h: &[f64]) -> f64 {
        let c = &self.p;
        spring_energy(c.k_t, c.k_r, c.k_o, h)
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
        let (power, slip_loss) = dem_core::vectorized!(self.run(b, p, &mut hist, out, dt));
        out.power += power;
        out.dissipated += slip_loss;
    }

    fn stored_energy(&self, b: &PairBatch, _p: &Particles, hist: HistoryRef<'_>) -> f64 {
        let c = &self.p;
        let mut e_sum = 0.0;
        for g in b.pairs {
            if !is_contact(g) {
                continue;
            }
            let ov = -g.gap;
            e_sum +=
                0.5 * c.k_n * ov * ov + self.history_energy(hist.record(g.slot, FRICTION_HISTORY));
        }
        e_sum
    }
}
