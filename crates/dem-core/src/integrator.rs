//! Time integrators for translation and rotation of spheres.
//!
//! Both evaluate forces once per step, after the drift, with the velocities
//! used for that drift: incremental springs then advance by exactly the
//! relative displacement the positions made, which keeps them consistent
//! with the positions to the integrator's order.

use crate::particles::advanced;
use crate::scene::Quadrature;
use crate::{Particles, Scene, StepError};

/// A time-stepping scheme over particles and a scene.
pub trait Integrator: Send + Sync {
    /// Short name for reports.
    fn name(&self) -> &'static str;
    /// Global order of accuracy in dt (conservative forces).
    fn order(&self) -> u32;
    /// Largest stable `omega * dt` for an undamped harmonic oscillator.
    fn stability_limit(&self) -> f64;
    /// Largest stable `lambda * dt` for a pure dashpot (x'' = -lambda x').
    fn damping_limit(&self) -> f64;
    /// Whether a step is stable for x'' = -omega^2 x - lambda x' at
    /// `w = omega dt`, `h = lambda dt` (see [`crate::stability`]).
    fn oscillator_stable(&self, w: f64, h: f64) -> bool;
    /// Largest stable dt for that damped oscillator, s.
    fn oscillator_critical_dt(&self, omega: f64, lambda: f64) -> f64 {
        let mut bracket = f64::INFINITY;
        if omega > 0.0 {
            bracket = bracket.min(self.stability_limit() / omega);
        }
        if lambda > 0.0 {
            bracket = bracket.min(self.damping_limit() / lambda);
        }
        crate::stability::bisect_critical_dt(
            |w, h| self.oscillator_stable(w, h),
            omega,
            lambda,
            bracket,
        )
    }
    /// Advance the state by one step of `dt` seconds.
    fn step(&mut self, p: &mut Particles, scene: &mut Scene, dt: f64) -> Result<(), StepError>;
}

/// Kick: v += f/m h, w += tau/I h. Always inlined: inside
/// [`crate::vectorized!`] it must be compiled for each tier.
#[inline(always)]
fn kick(p: &mut Particles, h: f64) {
    for i in 0..p.len() {
        p.vel[i] = advanced(&p.vel[i], &p.force[i], p.inv_mass[i], h);
        p.omega[i] = advanced(&p.omega[i], &p.torque[i], p.inv_inertia[i], h);
    }
}

/// Kick by `h`, drift by `dt` (positions and orientations), then the
/// dashpots' velocities predicted `h_pred` ahead with the same accelerations
/// ([`Particles::predict_damping_velocities`]), in one pass over the
/// particles (always inlined, as `kick`).
#[inline(always)]
fn kick_drift_predict(p: &mut Particles, h: f64, dt: f64, h_pred: f64) {
    let n = p.len();
    p.vel_damp.resize(n, crate::Vec3::zeros());
    p.omega_damp.resize(n, crate::Vec3::zeros());
    let (pos, vel, omega) = (&mut p.pos[..n], &mut p.vel[..n], &mut p.omega[..n]);
    let (vel_damp, omega_damp) = (&mut p.vel_damp[..n], &mut p.omega_damp[..n]);
    let (force, torque) = (&p.force[..n], &p.torque[..n]);
    let (inv_mass, inv_inertia) = (&p.inv_mass[..n], &p.inv_inertia[..n]);
    for i in 0..n {
        let v = advanced(&vel[i], &force[i], inv_mass[i], h);
        let w = advanced(&omega[i], &torque[i], inv_inertia[i], h);
        pos[i] += v * dt;
        vel_damp[i] = advanced(&v, &force[i], inv_mass[i], h_pred);
        omega_damp[i] = advanced(&w, &torque[i], inv_inertia[i], h_pred);
        vel[i] = v;
        omega[i] = w;
    }
    p.rotate_orientations(dt);
}

/// Velocity Verlet (kick-drift-kick) for translation and rotation: second
/// order, symplectic for conservative forces, energy error bounded by about
/// (omega dt)^2 / 8 relative, no secular drift. Stable for omega dt < 2
/// undamped and lambda dt < 1 for a pure dashpot (damping rate lambda), with
/// the region between from Jury's test ([`crate::stability`]). Dashpots see the end-of-step velocity predicted from the half-step
/// velocity and the previous acceleration, v + a dt/2, which keeps damping
/// (and the dissipated-work balance) second order; the plain half-step
/// velocity would make both first order.
#[derive(Debug, Clone, Copy, Default)]
pub struct VelocityVerlet;

impl Integrator for VelocityVerlet {
    fn name(&self) -> &'static str {
        "velocity-verlet"
    }
    fn order(&self) -> u32 {
        2
    }
    fn stability_limit(&self) -> f64 {
        2.0
    }
    fn damping_limit(&self) -> f64 {
        1.0
    }
    fn oscillator_stable(&self, w: f64, h: f64) -> bool {
        crate::stability::velocity_verlet_stable(w, h)
    }
    fn step(&mut self, p: &mut Particles, scene: &mut Scene, dt: f64) -> Result<(), StepError> {
        scene.ensure_forces(p);
        crate::vectorized!(kick_drift_predict(p, 0.5 * dt, dt, 0.5 * dt));
        scene.compute_forces(p, dt, Quadrature::Trapezoid);
        crate::vectorized!(kick(p, 0.5 * dt));
        scene.state.step += 1;
        scene.state.time += dt;
        Ok(())
    }
}

/// Semi-implicit (symplectic) Euler: kick with the current forces, then
/// drift with the new velocities. First order, symplectic (bounded energy
/// error of order omega dt), stable for (omega dt)^2 + 2 lambda dt < 4 (omega dt
/// < 2 undamped, lambda dt < 2 for a pure dashpot). One force evaluation
/// per step, like velocity Verlet; kept for the speed/accuracy comparison.
#[derive(Debug, Clone, Copy, Default)]
pub struct SemiImplicitEuler;

impl Integrator for SemiImplicitEuler {
    fn name(&self) -> &'static str {
        "semi-implicit-euler"
    }
    fn order(&self) -> u32 {
        1
    }
    fn stability_limit(&self) -> f64 {
        2.0
    }
    fn damping_limit(&self) -> f64 {
        2.0
    }
    fn oscillator_stable(&self, w: f64, h: f64) -> bool {
        crate::stability::semi_implicit_euler_stable(w, h)
    }
    fn step(&mut self, p: &mut Particles, scene: &mut Scene, dt: f64) -> Result<(), StepError> {
        scene.ensure_forces(p);
        kick_drift_predict(p, dt, dt, 0.0);
        scene.compute_forces(p, dt, Quadrature::Left);
        scene.state.step += 1;
        scene.state.time += dt;
        Ok(())
    }
}
