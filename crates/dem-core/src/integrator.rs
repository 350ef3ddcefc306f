//! Time integrators for translation and rotation of spheres.
//!
//! Both evaluate forces once per step, after the drift, with the velocities
//! used for that drift: incremental springs then advance by exactly the
//! relative displacement the positions made, which keeps them consistent
//! with the positions to the integrator's order.

use crate::particles::advanced;
use crate::scene::Quadrature;
use crate::{CoreError, Particles, Scene, StepError, Vec3};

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

/// Kick: v += f/m h, w += tau/I h, with the particles' own forces. Always
/// inlined: inside [`crate::vectorized!`] it must be compiled for each tier.
#[inline(always)]
fn kick(p: &mut Particles, h: f64) {
    kick_with(
        (&mut p.vel, &mut p.omega),
        (&p.force, &p.torque),
        (&p.inv_mass, &p.inv_inertia),
        h,
    );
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

/// A single-rate integrator would leave the slow models out.
fn refuse_slow_models(i: &dyn Integrator, scene: &Scene) -> Result<(), StepError> {
    if scene.has_slow_models() {
        return Err(StepError::SlowModels {
            integrator: i.name(),
        });
    }
    Ok(())
}

/// Advance the velocities `vel`, `omega` by `h` with the forces `force`,
/// `torque`: the kicks, and the slow models' share of the dashpots'
/// predicted velocities.
#[inline(always)]
fn kick_with(
    (vel, omega): (&mut [Vec3], &mut [Vec3]),
    (force, torque): (&[Vec3], &[Vec3]),
    (inv_mass, inv_inertia): (&[f64], &[f64]),
    h: f64,
) {
    let n = vel.len();
    let (omega, force, torque) = (&mut omega[..n], &force[..n], &torque[..n]);
    let (inv_mass, inv_inertia) = (&inv_mass[..n], &inv_inertia[..n]);
    for i in 0..n {
        vel[i] = advanced(&vel[i], &force[i], inv_mass[i], h);
        omega[i] = advanced(&omega[i], &torque[i], inv_inertia[i], h);
    }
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
        refuse_slow_models(self, scene)?;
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
        refuse_slow_models(self, scene)?;
        scene.ensure_forces(p);
        crate::vectorized!(kick_drift_predict(p, dt, dt, 0.0));
        scene.compute_forces(p, dt, Quadrature::Left);
        scene.state.step += 1;
        scene.state.time += dt;
        Ok(())
    }
}

/// Multiple time stepping, reversible RESPA (Tuckerman, Berne and Martyna,
/// J. Chem. Phys. 97, 1990 (1992)): the slow models of the scene
/// ([`Scene::set_slow_models`]) act as kicks of `slow_every dt / 2` at both
/// ends of each outer step, which is `slow_every` velocity Verlet steps with
/// the other models. Second order and symplectic for conservative forces,
/// like velocity Verlet, with the slow models evaluated once per outer step
/// instead of at every step. After a step that completes an outer step
/// (`step` a multiple of `slow_every`) the state is that of the scheme;
/// within an outer step the velocities include its first slow kick. The
/// inner steps have velocity Verlet's limits; the outer step must also
/// resolve the fastest motion, since resonances set in as it nears half the
/// fastest period (omega K dt = pi): [`Respa::check_outer_step`] keeps
/// omega K dt below 1. The dashpots see the velocities predicted as for
/// velocity Verlet, with the slow forces counted as acting all along the
/// outer step rather than as its kicks, which keeps damping second order.
/// That needs the slow forces of the outer step's start, which a
/// [`crate::SceneState`] does not hold: a state saved at the end of an outer
/// step resumes to the same bits; one saved within it resumes with the slow
/// forces of the restored positions for the rest of that outer step.
#[derive(Debug, Clone, Copy)]
pub struct Respa {
    slow_every: u32,
}

impl Respa {
    /// Slow models every `slow_every` steps (at least 1; 1 is velocity
    /// Verlet with the slow forces applied as separate kicks).
    pub fn new(slow_every: u32) -> Result<Self, CoreError> {
        if slow_every == 0 {
            return Err(CoreError::BadParameter {
                name: "slow_every",
                value: 0.0,
                reason: "the slow models need an outer step of at least one step",
            });
        }
        Ok(Self { slow_every })
    }

    /// Steps per outer step.
    pub fn slow_every(&self) -> u32 {
        self.slow_every
    }

    /// Refuse an outer step `slow_every dt` of 1 / omega or more, omega the
    /// fastest pair frequency of `scene` ([`Scene::max_pair_frequency`]).
    pub fn check_outer_step(&self, scene: &Scene, p: &Particles, dt: f64) -> Result<(), CoreError> {
        let outer = f64::from(self.slow_every) * dt;
        let limit = 1.0 / scene.max_pair_frequency(p);
        // Written negated so that a NaN step is refused too.
        #[allow(clippy::neg_cmp_op_on_partial_ord)]
        if !(outer < limit) {
            return Err(CoreError::OuterStepTooLarge {
                slow_every: self.slow_every,
                outer,
                limit,
            });
        }
        Ok(())
    }
}

/// The inner steps are velocity Verlet's, and so are the order and limits.
impl Integrator for Respa {
    fn name(&self) -> &'static str {
        "respa"
    }
    fn order(&self) -> u32 {
        VelocityVerlet.order()
    }
    fn stability_limit(&self) -> f64 {
        VelocityVerlet.stability_limit()
    }
    fn damping_limit(&self) -> f64 {
        VelocityVerlet.damping_limit()
    }
    fn oscillator_stable(&self, w: f64, h: f64) -> bool {
        VelocityVerlet.oscillator_stable(w, h)
    }
    fn step(&mut self, p: &mut Particles, scene: &mut Scene, dt: f64) -> Result<(), StepError> {
        let k = u64::from(self.slow_every);
        let outer_half = 0.5 * f64::from(self.slow_every) * dt;
        let slow = scene.has_slow_models();
        let phase = scene.state.step % k;
        scene.ensure_forces(p);
        if slow {
            // Those of this outer step's start, unless the state was restored
            // within it (see the type's documentation).
            scene.ensure_slow_forces(p);
        }
        if slow && phase == 0 {
            slow_kick(p, scene, outer_half, false);
        }
        crate::vectorized!(kick_drift_predict(p, 0.5 * dt, dt, 0.5 * dt));
        if slow {
            // The dashpots see the velocity the slow forces would have given
            // by acting all along, (phase + 1) dt since the outer step began,
            // not the K dt / 2 of the kick: otherwise they lag by the slow
            // acceleration times dt / 2 on average, a first-order error.
            let lag = (phase as f64 + 1.0) * dt - outer_half;
            slow_kick(p, scene, lag, true);
        }
        scene.compute_forces(p, dt, Quadrature::Trapezoid);
        crate::vectorized!(kick(p, 0.5 * dt));
        scene.state.step += 1;
        scene.state.time += dt;
        if slow && scene.state.step.is_multiple_of(k) {
            scene.compute_slow_forces(p);
            slow_kick(p, scene, outer_half, false);
        }
        Ok(())
    }
}

/// Kick the velocities by `h` with the scene's slow forces, or with
/// `predicted` the dashpots' predicted velocities.
fn slow_kick(p: &mut Particles, scene: &Scene, h: f64, predicted: bool) {
    let v = if predicted {
        (&mut p.vel_damp[..], &mut p.omega_damp[..])
    } else {
        (&mut p.vel[..], &mut p.omega[..])
    };
    let m = (&p.inv_mass[..], &p.inv_inertia[..]);
    crate::vectorized!(kick_with(v, scene.slow_forces(), m, h));
}
