//! Particle state as a struct of arrays.

use crate::{CoreError, Vec3};
use nalgebra::{Quaternion, UnitQuaternion};
use serde::{Deserialize, Serialize};

/// Moment of inertia of a primary particle (paper section 2.1).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Inertia {
    /// Solid sphere, I = 2/5 m r^2.
    #[default]
    Solid,
    /// Hollow (internally oxidised) sphere, I = 2/3 m r^2.
    Hollow,
}

impl Inertia {
    /// The factor c in I = c m r^2.
    pub fn factor(self) -> f64 {
        match self {
            Inertia::Solid => 0.4,
            Inertia::Hollow => 2.0 / 3.0,
        }
    }
}

/// Spheres as separate arrays (SoA), indexed by particle. Units SI.
///
/// `force`/`torque` hold the resultant at the current positions (the
/// integrators keep them valid at the end of every step).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct Particles {
    /// Stable identifier (the index at creation; survives reordering).
    pub id: Vec<u32>,
    /// Centre position, m.
    pub pos: Vec<Vec3>,
    /// Translational velocity, m/s.
    pub vel: Vec<Vec3>,
    /// Angular velocity, rad/s.
    pub omega: Vec<Vec3>,
    /// Orientation, kept for output only (spheres are isotropic); empty
    /// when not tracked ([`Particles::track_orientations`]).
    pub orient: Vec<UnitQuaternion<f64>>,
    /// Radius, m. No model assumes equal radii.
    pub radius: Vec<f64>,
    /// Mass, kg.
    pub mass: Vec<f64>,
    /// 1 / mass, so the kick multiplies instead of divides.
    pub inv_mass: Vec<f64>,
    /// Moment of inertia, kg m^2.
    pub inertia: Vec<f64>,
    /// 1 / inertia.
    pub inv_inertia: Vec<f64>,
    /// Velocity the dashpots see: the end-of-step velocity predicted to
    /// second order by the integrator (`vel` itself where it is exact), m/s.
    #[serde(skip)]
    pub vel_damp: Vec<Vec3>,
    /// Angular velocity the dashpots see, rad/s.
    #[serde(skip)]
    pub omega_damp: Vec<Vec3>,
    /// Resultant force at the current state, N.
    pub force: Vec<Vec3>,
    /// Resultant torque at the current state, N m.
    pub torque: Vec<Vec3>,
}

impl Particles {
    /// Spheres of the given centres and radii, density (kg/m^3) and inertia
    /// model, at rest. Rejects non-finite positions and non-positive radii.
    pub fn new(
        pos: Vec<Vec3>,
        radius: Vec<f64>,
        density: f64,
        inertia: Inertia,
    ) -> Result<Self, CoreError> {
        if radius.len() != pos.len() {
            return Err(CoreError::Length {
                what: "radii",
                expected: pos.len(),
                got: radius.len(),
            });
        }
        if !(density.is_finite() && density > 0.0) {
            return Err(CoreError::BadParameter {
                name: "density",
                value: density,
                reason: "must be finite and > 0",
            });
        }
        if pos.len() > u32::MAX as usize {
            return Err(CoreError::BadParameter {
                name: "particle count",
                value: pos.len() as f64,
                reason: "exceeds u32",
            });
        }
        check_geometry(&pos, &radius)?;
        let n = pos.len();
        let mass: Vec<f64> = radius
            .iter()
            .map(|r| density * 4.0 / 3.0 * std::f64::consts::PI * r * r * r)
            .collect();
        let inert: Vec<f64> = mass
            .iter()
            .zip(&radius)
            .map(|(m, r)| inertia.factor() * m * r * r)
            .collect();
        Ok(Self {
            id: (0..n as u32).collect(),
            pos,
            vel: vec![Vec3::zeros(); n],
            omega: vec![Vec3::zeros(); n],
            orient: vec![UnitQuaternion::identity(); n],
            inv_mass: mass.iter().map(|m| 1.0 / m).collect(),
            inv_inertia: inert.iter().map(|i| 1.0 / i).collect(),
            radius,
            mass,
            inertia: inert,
            vel_damp: vec![Vec3::zeros(); n],
            omega_damp: vec![Vec3::zeros(); n],
            force: vec![Vec3::zeros(); n],
            torque: vec![Vec3::zeros(); n],
        })
    }

    /// Number of particles.
    pub fn len(&self) -> usize {
        self.pos.len()
    }

    /// True when there are no particles.
    pub fn is_empty(&self) -> bool {
        self.pos.is_empty()
    }

    /// Largest radius (0 for no particles).
    pub fn max_radius(&self) -> f64 {
        self.radius.iter().copied().fold(0.0, f64::max)
    }

    /// Translational kinetic energy, J.
    pub fn kinetic_translational(&self) -> f64 {
        self.vel
            .iter()
            .zip(&self.mass)
            .map(|(v, m)| 0.5 * m * v.norm_squared())
            .sum()
    }

    /// Rotational kinetic energy, J.
    pub fn kinetic_rotational(&self) -> f64 {
        self.omega
            .iter()
            .zip(&self.inertia)
            .map(|(w, i)| 0.5 * i * w.norm_squared())
            .sum()
    }

    /// Total linear momentum, kg m/s.
    pub fn momentum(&self) -> Vec3 {
        self.vel.iter().zip(&self.mass).map(|(v, m)| v * *m).sum()
    }

    /// Total angular momentum about the origin, orbital plus spin, kg m^2/s.
    pub fn angular_momentum(&self) -> Vec3 {
        (0..self.len())
            .map(|i| {
                self.pos[i].cross(&self.vel[i]) * self.mass[i] + self.omega[i] * self.inertia[i]
            })
            .sum()
    }

    /// Centre of mass, m.
    pub fn centre_of_mass(&self) -> Vec3 {
        let m: f64 = self.mass.iter().sum();
        self.pos
            .iter()
            .zip(&self.mass)
            .map(|(p, mi)| p * *mi)
            .sum::<Vec3>()
            / m
    }

    /// Set the dashpot velocities to the current velocities plus `h` times
    /// the current accelerations (h = 0: the velocities themselves).
    #[inline(always)]
    pub fn predict_damping_velocities(&mut self, h: f64) {
        let n = self.len();
        self.vel_damp.resize(n, Vec3::zeros());
        self.omega_damp.resize(n, Vec3::zeros());
        for i in 0..n {
            self.vel_damp[i] = advanced(&self.vel[i], &self.force[i], self.inv_mass[i], h);
            self.omega_damp[i] = advanced(&self.omega[i], &self.torque[i], self.inv_inertia[i], h);
        }
    }

    /// Check a state that did not come from [`Particles::new`] (a
    /// checkpoint): one entry per particle in every array (orientations: one
    /// or none), finite positions, velocities, spins, forces, torques and
    /// orientations, finite positive radii, masses and inertias.
    pub fn check(&self) -> Result<(), CoreError> {
        let n = self.pos.len();
        let lens = [
            ("id", self.id.len()),
            ("velocities", self.vel.len()),
            ("angular velocities", self.omega.len()),
            ("radii", self.radius.len()),
            ("masses", self.mass.len()),
            ("inverse masses", self.inv_mass.len()),
            ("inertias", self.inertia.len()),
            ("inverse inertias", self.inv_inertia.len()),
            ("forces", self.force.len()),
            ("torques", self.torque.len()),
        ];
        for (what, got) in lens {
            if got != n {
                return Err(CoreError::Length {
                    what,
                    expected: n,
                    got,
                });
            }
        }
        if !self.orient.is_empty() && self.orient.len() != n {
            return Err(CoreError::Length {
                what: "orientations",
                expected: n,
                got: self.orient.len(),
            });
        }
        check_geometry(&self.pos, &self.radius)?;
        // Forces and torques too: a step starts from them when the state
        // says they are valid, and a non-finite one stops the run at once.
        let vectors = [
            ("velocity", &self.vel),
            ("angular velocity", &self.omega),
            ("force", &self.force),
            ("torque", &self.torque),
        ];
        for (quantity, v) in vectors {
            for (index, x) in v.iter().enumerate() {
                if let Some(&value) = x.iter().find(|c| !c.is_finite()) {
                    return Err(CoreError::BadParticle {
                        index,
                        quantity,
                        value,
                        reason: "not finite",
                    });
                }
            }
        }
        for (index, q) in self.orient.iter().enumerate() {
            if let Some(&value) = q.as_ref().coords.iter().find(|c| !c.is_finite()) {
                return Err(CoreError::BadParticle {
                    index,
                    quantity: "orientation",
                    value,
                    reason: "not finite",
                });
            }
        }
        let scalars = [
            ("mass", &self.mass),
            ("inverse mass", &self.inv_mass),
            ("moment of inertia", &self.inertia),
            ("inverse moment of inertia", &self.inv_inertia),
        ];
        for (quantity, v) in scalars {
            if let Some((index, &value)) = v
                .iter()
                .enumerate()
                .find(|(_, &x)| !(x.is_finite() && x > 0.0))
            {
                return Err(CoreError::BadParticle {
                    index,
                    quantity,
                    value,
                    reason: "must be finite and > 0",
                });
            }
        }
        Ok(())
    }

    /// Integrate orientations from now on (from the identity, if they were
    /// not tracked), or stop and drop them. They feed only output, so a run
    /// that writes none need not pay for them (2 to 3 % of a step at N = 150).
    pub fn track_orientations(&mut self, on: bool) {
        if !on {
            self.orient = Vec::new();
        } else if self.orient.len() != self.len() {
            self.orient = vec![UnitQuaternion::identity(); self.len()];
        }
    }

    /// Whether orientations are integrated.
    pub fn tracks_orientations(&self) -> bool {
        !self.orient.is_empty()
    }

    /// Advance orientations by the angular velocities over `dt`
    /// (first-order quaternion update, renormalised to within
    /// (|w| dt / 2)^4; output only; nothing when they are not tracked).
    #[inline(always)]
    pub(crate) fn rotate_orientations(&mut self, dt: f64) {
        let h = 0.5 * dt;
        for (q, w) in self.orient.iter_mut().zip(&self.omega) {
            // u = q + (0, w) q dt/2 by components, (0, w)(s, v) = (-w.v,
            // s w + w x v): the compiler packs this, not nalgebra's generic
            // product.
            let c = &q.as_ref().coords;
            let (x, y, z, s) = (c[0], c[1], c[2], c[3]);
            let us = s - (w.x * x + w.y * y + w.z * z) * h;
            let ux = x + (s * w.x + (w.y * z - w.z * y)) * h;
            let uy = y + (s * w.y + (w.z * x - w.x * z)) * h;
            let uz = z + (s * w.z + (w.x * y - w.y * x)) * h;
            // |u|^2 = 1 + e with e = (|w| dt / 2)^2, tiny: one Newton step
            // for 1/|u|, (3 - |u|^2) / 2, normalises to within e^2 without a
            // square root or a division (a rotation does not depend on the
            // norm; the output needs it to stay 1).
            let inv = 0.5 * (3.0 - (ux * ux + uy * uy + uz * uz + us * us));
            *q = UnitQuaternion::new_unchecked(Quaternion::new(
                us * inv,
                ux * inv,
                uy * inv,
                uz * inv,
            ));
        }
    }
}

/// A velocity `v` advanced by `h` with the force `f` on inverse mass
/// `inv`, v + f (inv h) (or a spin, with torque and inverse inertia): the one
/// expression of the kicks and of the dashpots' predicted velocities.
#[inline(always)]
pub(crate) fn advanced(v: &Vec3, f: &Vec3, inv: f64, h: f64) -> Vec3 {
    v + f * (inv * h)
}

/// Finite centres and finite positive radii, particle by particle (the
/// check of [`Particles::new`] and of [`Particles::check`]).
fn check_geometry(pos: &[Vec3], radius: &[f64]) -> Result<(), CoreError> {
    for (i, (p, &r)) in pos.iter().zip(radius).enumerate() {
        if let Some(&v) = p.iter().find(|v| !v.is_finite()) {
            return Err(CoreError::BadParticle {
                index: i,
                quantity: "position",
                value: v,
                reason: "not finite",
            });
        }
        if !(r.is_finite() && r > 0.0) {
            return Err(CoreError::BadParticle {
                index: i,
                quantity: "radius",
                value: r,
                reason: "must be finite and > 0",
            });
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn check_names_what_is_wrong_in_a_restored_state() {
        let p = Particles::new(
            vec![Vec3::zeros(); 3],
            vec![1e-8; 3],
            1700.0,
            Inertia::Solid,
        )
        .unwrap();
        p.check().unwrap();
        let mut q = p.clone();
        q.mass.pop();
        assert!(matches!(
            q.check(),
            Err(CoreError::Length {
                what: "masses",
                expected: 3,
                got: 2
            })
        ));
        let mut q = p.clone();
        q.vel[1].y = f64::NAN;
        assert!(matches!(
            q.check(),
            Err(CoreError::BadParticle {
                index: 1,
                quantity: "velocity",
                ..
            })
        ));
        for quantity in ["force", "torque", "orientation"] {
            let mut q = p.clone();
            match quantity {
                "force" => q.force[2].x = f64::INFINITY,
                "torque" => q.torque[2].z = f64::NAN,
                _ => {
                    q.orient[2] =
                        UnitQuaternion::new_unchecked(Quaternion::new(f64::NAN, 0.0, 0.0, 0.0))
                }
            }
            let e = q.check().unwrap_err();
            assert!(
                matches!(e, CoreError::BadParticle { index: 2, quantity: got, .. } if got == quantity),
                "{e}"
            );
        }
        let mut q = p.clone();
        q.inertia[2] = 0.0;
        assert!(matches!(
            q.check(),
            Err(CoreError::BadParticle {
                index: 2,
                quantity: "moment of inertia",
                ..
            })
        ));
        let mut q = p.clone();
        q.orient.pop();
        assert!(matches!(
            q.check(),
            Err(CoreError::Length {
                what: "orientations",
                ..
            })
        ));
        let mut q = p.clone();
        q.track_orientations(false);
        q.check().unwrap();
    }

    /// The update q <- (q + dt/2 (0, w) q) / |...| turns a freely spinning
    /// sphere by exactly 2 atan(|w| dt / 2) per step about w: the rotation
    /// vector the VTK snapshots write.
    #[test]
    fn orientation_follows_a_steady_spin() {
        let mut p =
            Particles::new(vec![Vec3::zeros()], vec![14e-9], 1700.0, Inertia::Solid).unwrap();
        let w = Vec3::new(3e8, -4e8, 12e8); // |w| = 1.3e9 rad/s
        let dt = 1e-3 / w.norm(); // |w| dt = 1e-3
        p.omega[0] = w;
        let steps = 1000;
        for _ in 0..steps {
            p.rotate_orientations(dt);
        }
        let rv = p.orient[0].scaled_axis();
        // The Newton renormalisation leaves |q| within 3 e^2 / 8 of 1 per
        // step, e = (|w| dt / 2)^2 = 2.5e-7, without accumulating: 2.3e-14.
        let norm = p.orient[0].as_ref().norm();
        assert!((norm - 1.0).abs() < 5e-14, "|q| - 1 = {:e}", norm - 1.0);
        // Untracked: nothing to integrate, and tracking again starts from the identity.
        p.track_orientations(false);
        p.rotate_orientations(dt);
        assert!(!p.tracks_orientations() && p.orient.is_empty());
        p.track_orientations(true);
        assert_eq!(p.orient, vec![UnitQuaternion::identity()]);
        let exact_update = w.normalize() * (steps as f64 * 2.0 * (0.5e-3f64).atan());
        // 1,000 products and normalisations: a few ulps each.
        assert!(
            (rv - exact_update).norm() < 1e-12,
            "{rv:?} vs {exact_update:?}"
        );
        // Against the exact spin w t: first order, (|w| dt)^2 / 12 relative.
        let exact = w * (steps as f64 * dt);
        let rel = (rv - exact).norm() / exact.norm();
        assert!(rel < 1e-7 && rel > 5e-8, "relative error {rel:e}");
    }
}
