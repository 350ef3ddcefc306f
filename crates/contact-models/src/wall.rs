//! Particle-wall force laws (paper sections 2.1.3-2.1.4, 3.1): Luding
//! friction against a wall (Eqs. 13-17) and the sphere-plane Hamaker
//! attraction (Eqs. 21-22), as pure kernels plus validated structs that
//! implement [`dem_core::SurfaceModel`].
//!
//! A wall law is the pair law's limit r_j -> infinity with the wall as j,
//! not rotating, moving with velocity v_wall: with `n` the unit vector from
//! the particle centre toward the wall's closest point and `gap` the
//! distance to that point minus r_i,
//! - contact-point velocity of the wall relative to i: v_wall - v_i - a_i w_i x n;
//! - relative spin w_wall - w_i = -w_i;
//! - levers (limits of [`crate::kernels::levers`]): a_i = r_i + gap/2 for the
//!   tangential force, 2 a_i a_j / (a_i + a_j) -> 2 a_i for rolling,
//!   2 r_i r_j / (r_i + r_j) -> 2 r_i for torsion.
//!
//! For a facet of a mesh the gap is measured to the closest point of the
//! facet, and the plane formulas are applied there (the tip's facets are
//! large against the particles).

use crate::friction::{friction_keys, luding_contact, validate, FRICTION_HISTORY};
use crate::kernels::{spring_energy, Kinematics};
use crate::{check, FrictionParams, ParamError};
use dem_core::{
    HistoryMut, HistoryRef, Particles, SurfaceModel, Vec3, WallAccum, WallBatch, WallContact,
};
use serde::{Deserialize, Serialize};

/// Sphere-plane Hamaker potential (Eq. 21) at surface gap `gap > 0`, J:
/// -(A/6) [r/gap + r/(2r + gap) + ln(gap/(2r + gap))], the limit of Eq. 18
/// as the other radius grows without bound.
#[inline]
pub fn hamaker_plane_potential_raw(a: f64, r: f64, gap: f64) -> f64 {
    let s = 2.0 * r + gap;
    -a / 6.0 * (r / gap + r / s + (gap / s).ln())
}

/// Eq. 22: magnitude of the attraction of a sphere of radius `r` toward a
/// plane at surface gap `gap > 0`, (2A/3) r^3 / (gap^2 (gap + 2r)^2), N. It
/// is dU/dgap of Eq. 21 (the force on the particle, -dU/dgap along the gap,
/// points toward the plane).
///
/// A 14 nm sphere at the saturation gap of 1 nm from the substrate
/// (A = 1e-19 J): (2/3) 1e-19 (14e-9)^3 / ((1e-9)^2 (29e-9)^2) = 0.2175 nN.
/// ```
/// let f = contact_models::wall::hamaker_plane_force_raw(1e-19, 14e-9, 1e-9);
/// assert!((f - 2.0 / 3.0 * 1e-19 * 2.744e-24 / (1e-18 * 8.41e-16)).abs() < 1e-24);
/// assert!((f - 2.1752e-10).abs() < 1e-14);
/// ```
#[inline]
pub fn hamaker_plane_force_raw(a: f64, r: f64, gap: f64) -> f64 {
    let s = gap * (gap + 2.0 * r);
    2.0 * a / 3.0 * r * r * r / (s * s)
}

/// [`hamaker_plane_force_raw`] with saturation: the gap clamped to `h0`
/// below `h0` (section 2.1.4, as the pair law does), N.
#[inline]
pub fn hamaker_plane_force(a: f64, r: f64, gap: f64, h0: f64) -> f64 {
    hamaker_plane_force_raw(a, r, gap.max(h0))
}

/// Potential consistent with [`hamaker_plane_force`]: Eq. 21 above `h0`,
/// its linear continuation (constant force) below, J.
#[inline]
pub fn hamaker_plane_potential(a: f64, r: f64, gap: f64, h0: f64) -> f64 {
    if gap >= h0 {
        hamaker_plane_potential_raw(a, r, gap)
    } else {
        hamaker_plane_potential_raw(a, r, h0) - hamaker_plane_force_raw(a, r, h0) * (h0 - gap)
    }
}

/// Coefficients of the sphere-wall van der Waals attraction (one model per
/// wall: the substrate and the tip have their own A).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct WallVdwParams {
    /// Particle-wall Hamaker constant A, J (paper: 1e-19 for the
    /// substrate, 1e-18 for the tip).
    pub hamaker: f64,
    /// Saturation distance: gaps below it are clamped to it, m.
    pub h0: f64,
    /// Gap beyond which the attraction is truncated, the potential shifted
    /// to vanish there, m. 10 nm, as for the pairs ([`crate::VdwParams`]):
    /// the sphere-plane force there is 0.6 % of its saturated value for
    /// 14 nm spheres.
    pub cutoff_gap: f64,
}

impl Default for WallVdwParams {
    /// The substrate's values (`parameters.toml` `[vdw]`).
    fn default() -> Self {
        Self {
            hamaker: 1e-19,
            h0: 1e-9,
            cutoff_gap: 10e-9,
        }
    }
}

/// Sphere-wall Hamaker attraction (Eq. 22) with saturation at `h0` and a
/// cutoff, along n toward the wall's closest point. A body force: it acts
/// whatever the friction does.
#[derive(Debug, Clone)]
pub struct WallHamaker {
    p: WallVdwParams,
}

impl WallHamaker {
    /// Validate: A >= 0, h0 > 0, cutoff > h0.
    pub fn new(p: WallVdwParams) -> Result<Self, ParamError> {
        check("wall_vdw.hamaker", p.hamaker, 0.0, false)?;
        check("wall_vdw.h0", p.h0, 0.0, true)?;
        check("wall_vdw.cutoff_gap", p.cutoff_gap, p.h0, true)?;
        Ok(Self { p })
    }

    /// The coefficients.
    pub fn params(&self) -> &WallVdwParams {
        &self.p
    }
}

impl SurfaceModel for WallHamaker {
    fn name(&self) -> &'static str {
        "wall-vdw"
    }
    fn range(&self) -> f64 {
        self.p.cutoff_gap
    }
    fn accumulate(
        &self,
        b: &WallBatch<'_>,
        p: &Particles,
        _hist: HistoryMut<'_>,
        out: &mut WallAccum,
        _dt: f64,
    ) {
        let (a, h0, cut) = (self.p.hamaker, self.p.h0, self.p.cutoff_gap);
        for (k, c) in b.contacts.iter().enumerate() {
            if c.gap < cut {
                let f = hamaker_plane_force(a, p.radius[c.i as usize], c.gap, h0);
                out.force[k] += c.n * f;
            }
        }
    }
    fn stored_energy(&self, b: &WallBatch<'_>, p: &Particles, _hist: HistoryRef<'_>) -> f64 {
        let (a, h0, cut) = (self.p.hamaker, self.p.h0, self.p.cutoff_gap);
        b.contacts
            .iter()
            .filter(|c| c.gap < cut)
            .map(|c| {
                let r = p.radius[c.i as usize];
                hamaker_plane_potential(a, r, c.gap, h0) - hamaker_plane_potential(a, r, cut, h0)
            })
            .sum()
    }
}

/// Kinematics of particle i against a wall (module docs): unit normal `n`
/// toward the wall, gap `gap`, radius `r_i`, the wall's velocity `v_wall`
/// and the particle's `v_i`, `w_i`. `a_j` is infinite (the wall's lever):
/// the wall law never reads it.
#[inline(always)]
pub fn wall_kinematics(
    n: &Vec3,
    gap: f64,
    r_i: f64,
    v_wall: &Vec3,
    v_i: &Vec3,
    w_i: &Vec3,
) -> Kinematics {
    let a_i = r_i + 0.5 * gap;
    Kinematics {
        a_i,
        a_j: f64::INFINITY,
        a_roll: 2.0 * a_i,
        r_tors: 2.0 * r_i,
        v: v_wall - v_i - (w_i * a_i).cross(n),
        w: -w_i,
    }
}

/// Result of [`wall_friction`] for one particle against one wall.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WallFrictionForce {
    /// Force on the particle, N.
    pub force: Vec3,
    /// Torque on the particle about its centre, N m.
    pub torque: Vec3,
    /// The springs to store: tangential, rolling, torsion, m.
    pub springs: (Vec3, Vec3, f64),
    /// Dashpot power, W.
    pub power: f64,
    /// Energy lost in slip this step, J.
    pub loss: f64,
}

/// Luding's contact of a particle against a wall (Eqs. 13-17; the pair
/// law's arithmetic, [`crate::LudingFriction`], with the wall's kinematics
/// `k` (drift velocities) and `kd` (predicted, for the dashpots) from
/// [`wall_kinematics`]): the normal spring-dashpot repulsive only, and the
/// tangential, rolling and torsion springs each static or slipping. The
/// torque on i is that of the pair law, a_i n x f_t + a_roll n x f_r +
/// r_tors f_o n.
#[inline(always)]
pub fn wall_friction(
    c: &FrictionParams,
    n: &Vec3,
    gap: f64,
    (k, kd): (&Kinematics, &Kinematics),
    springs: (Vec3, Vec3, f64),
    dt: f64,
) -> WallFrictionForce {
    let o = luding_contact(c, n, gap, (k, kd), springs, dt);
    let torque = n.cross(&o.f_t) * k.a_i + n.cross(&o.f_r) * k.a_roll + n * (k.r_tors * o.f_o);
    WallFrictionForce {
        force: n * (-o.f_n) + o.f_t,
        torque,
        springs: o.springs,
        power: o.power,
        loss: o.loss,
    }
}

/// Luding friction between particles and walls, with the wall's own
/// coefficients (the reference gives the substrate and the tip the
/// particle-particle values). Acts while a particle overlaps a wall; the
/// springs are kept per (particle, wall), across the facets of a mesh, and
/// reset when the contact is lost.
#[derive(Debug, Clone)]
pub struct WallFriction {
    p: FrictionParams,
}

impl WallFriction {
    /// Validate as [`crate::LudingFriction::new`] does, naming the
    /// parameters `wall_friction.*`.
    pub fn new(p: FrictionParams) -> Result<Self, ParamError> {
        validate(&p, friction_keys!("wall_friction"))?;
        Ok(Self { p })
    }

    /// The coefficients.
    pub fn params(&self) -> &FrictionParams {
        &self.p
    }

    /// The kinematics of pair `c` with the drift and the predicted velocities.
    #[inline(always)]
    fn kinematics(c: &WallContact, p: &Particles) -> (Kinematics, Kinematics) {
        let i = c.i as usize;
        let r = p.radius[i];
        (
            wall_kinematics(&c.n, c.gap, r, &c.v_wall, &p.vel[i], &p.omega[i]),
            wall_kinematics(&c.n, c.gap, r, &c.v_wall, &p.vel_damp[i], &p.omega_damp[i]),
        )
    }
}

impl SurfaceModel for WallFriction {
    fn name(&self) -> &'static str {
        "wall-friction"
    }
    fn range(&self) -> f64 {
        0.0
    }
    fn history_len(&self) -> usize {
        FRICTION_HISTORY
    }
    fn history_gap(&self) -> Option<f64> {
        Some(0.0)
    }
    fn history_energy(&self, h: &[f64]) -> f64 {
        spring_energy(self.p.k_t, self.p.k_r, self.p.k_o, h)
    }
    spring_dashpot_coefficients!();

    fn accumulate(
        &self,
        b: &WallBatch<'_>,
        p: &Particles,
        mut hist: HistoryMut<'_>,
        out: &mut WallAccum,
        dt: f64,
    ) {
        for (k, c) in b.contacts.iter().enumerate() {
            if c.gap >= 0.0 {
                continue;
            }
            let h = hist.record(c.slot, FRICTION_HISTORY);
            let springs = (
                Vec3::new(h[0], h[1], h[2]),
                Vec3::new(h[3], h[4], h[5]),
                h[6],
            );
            let (kin, kd) = Self::kinematics(c, p);
            let f = wall_friction(&self.p, &c.n, c.gap, (&kin, &kd), springs, dt);
            let (t, r, o) = f.springs;
            h.copy_from_slice(&[t.x, t.y, t.z, r.x, r.y, r.z, o]);
            out.force[k] += f.force;
            out.torque[k] += f.torque;
            out.power += f.power;
            out.dissipated += f.loss;
        }
    }

    fn stored_energy(&self, b: &WallBatch<'_>, _p: &Particles, hist: HistoryRef<'_>) -> f64 {
        b.contacts
            .iter()
            .filter(|c| c.gap < 0.0)
            .map(|c| {
                let ov = -c.gap;
                0.5 * self.p.k_n * ov * ov
                    + self.history_energy(hist.record(c.slot, FRICTION_HISTORY))
            })
            .sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Eq. 22 is dU/dgap of Eq. 21. Central differences with step h err by
    /// (h^2/6) |U'''| ~ (h/gap)^2 |f| (U''' ~ 6 f / gap^2 near the wall) plus
    /// the round-off eps |U| / h: with h = 1e-4 gap both stay below 1e-7
    /// of f (|U| is at most a few gap |f|), so 1e-6 relative.
    #[test]
    fn eq22_is_minus_the_gradient_of_eq21() {
        let (a, r) = (1e-19, 14e-9);
        for &g in &[0.3e-9, 1e-9, 3e-9, 10e-9, 40e-9] {
            let h = 1e-4 * g;
            let num = (hamaker_plane_potential_raw(a, r, g + h)
                - hamaker_plane_potential_raw(a, r, g - h))
                / (2.0 * h);
            let f = hamaker_plane_force_raw(a, r, g);
            assert!((num - f).abs() <= 1e-6 * f, "gap {g:e}: {num:e} vs {f:e}");
        }
        // Saturated: constant force below h0, the potential continued along it.
        let h0 = 1e-9;
        let f0 = hamaker_plane_force_raw(a, r, h0);
        assert_eq!(hamaker_plane_force(a, r, 0.2e-9, h0), f0);
        let u = |g| hamaker_plane_potential(a, r, g, h0);
        assert!(((u(0.5e-9) - u(0.4e-9)) / 0.1e-9 - f0).abs() <= 1e-6 * f0);
        // Derjaguin limit A r / (6 gap^2) for gap << r.
        let g = 0.1e-9;
        assert!(
            (hamaker_plane_force_raw(a, r, g) / (a * r / (6.0 * g * g)) - 1.0).abs() < 2.0 * g / r
        );
    }

    #[test]
    fn parameters_are_validated_with_their_names() {
        let bad = WallVdwParams {
            cutoff_gap: 0.5e-9,
            ..Default::default()
        };
        assert_eq!(
            WallHamaker::new(bad).unwrap_err().name,
            "wall_vdw.cutoff_gap"
        );
        let bad = FrictionParams {
            phi_r: 1.5,
            ..Default::default()
        };
        assert_eq!(
            WallFriction::new(bad).unwrap_err().name,
            "wall_friction.phi_r"
        );
        let bad = FrictionParams {
            k_o: 0.0,
            ..Default::default()
        };
        assert_eq!(
            crate::LudingFriction::new(bad).unwrap_err().name,
            "friction.k_o"
        );
    }

    /// The wall law is the pair law's limit: a pair with a huge, still j
    /// gives i the same force and torque as the wall does.
    #[test]
    fn the_wall_law_is_the_limit_of_the_pair_law() {
        let c = FrictionParams::default();
        let (r, gap) = (14e-9, -0.3e-9);
        let n = Vec3::new(0.2, -0.3, -0.9).normalize();
        let (vi, wi, vw) = (
            Vec3::new(0.3, -0.1, 0.2),
            Vec3::new(2e7, 1e7, -3e7),
            Vec3::new(0.0, 0.05, 0.1),
        );
        let springs = (Vec3::new(1e-12, 0.0, 0.0), Vec3::zeros(), 2e-13);
        let kw = wall_kinematics(&n, gap, r, &vw, &vi, &wi);
        let fw = wall_friction(&c, &n, gap, (&kw, &kw), springs, 1e-14);
        let big = 1e6;
        let kp = crate::kernels::kinematics(&n, gap, r, big, &vi, &vw, &wi, &Vec3::zeros());
        let fp = wall_friction(&c, &n, gap, (&kp, &kp), springs, 1e-14);
        // The levers differ from the limit by O(r / big) = 1e-14 relative.
        assert!((fw.force - fp.force).norm() <= 1e-9 * fw.force.norm());
        assert!((fw.torque - fp.torque).norm() <= 1e-9 * fw.torque.norm());
    }
}
