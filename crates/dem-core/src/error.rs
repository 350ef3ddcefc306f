//! Typed errors of the core.

use thiserror::Error;

/// Invalid input when building particles, lists or scenes.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum CoreError {
    /// A per-particle quantity is not finite or out of its range.
    #[error("particle {index}: {quantity} = {value} is invalid ({reason})")]
    BadParticle {
        /// Particle index.
        index: usize,
        /// Name of the quantity (position, radius, ...).
        quantity: &'static str,
        /// Offending value (first bad component for vectors).
        value: f64,
        /// Why it is rejected.
        reason: &'static str,
    },
    /// A scalar parameter is not finite or out of its range.
    #[error("{name} = {value} is invalid: {reason}")]
    BadParameter {
        /// Parameter name.
        name: &'static str,
        /// Offending value.
        value: f64,
        /// Why it is rejected.
        reason: &'static str,
    },
    /// The Verlet radius does not cover a model's interaction range plus a skin.
    #[error("Verlet radius {verlet:e} m does not cover the range {range:e} m of model `{model}`: raise the Verlet radius above the largest model range")]
    VerletTooShort {
        /// Verlet radius (centre distance, m).
        verlet: f64,
        /// Model whose range is not covered.
        model: &'static str,
        /// The model's range (centre distance, m).
        range: f64,
    },
    /// The time step exceeds the integrator's critical time step for the scene.
    #[error("time step dt = {dt:e} s exceeds the critical time step {critical:e} s of {integrator} for the stiffest spring-dashpot")]
    TimeStepTooLarge {
        /// The requested time step, s.
        dt: f64,
        /// The critical time step ([`crate::Scene::critical_dt`]), s.
        critical: f64,
        /// The integrator's name.
        integrator: &'static str,
    },
    /// Array lengths disagree.
    #[error("{what}: expected {expected} entries, got {got}")]
    Length {
        /// Which array.
        what: &'static str,
        /// Expected length.
        expected: usize,
        /// Actual length.
        got: usize,
    },
    /// A restored state (a checkpoint) is inconsistent in itself or with the
    /// scene it is restored into.
    #[error("restored state: {what} {reason}")]
    BadState {
        /// Which part, with the index where it applies.
        what: String,
        /// What is wrong.
        reason: String,
    },
    /// A model cannot be evaluated apart at outer steps ([`crate::Scene::set_slow_models`]).
    #[error("model `{model}` cannot be a slow model: {reason}")]
    SlowModel {
        /// The model's name as given.
        model: String,
        /// Why not.
        reason: &'static str,
    },
    /// The outer step of [`crate::Respa`] does not resolve the fastest motion.
    #[error("the outer step of respa, slow_every = {slow_every} steps or {outer:e} s, is not below 1/omega = {limit:e} s of the fastest pair spring: lower slow_every or dt")]
    OuterStepTooLarge {
        /// Steps per outer step.
        slow_every: u32,
        /// The outer step, s.
        outer: f64,
        /// 1 / the fastest pair frequency, s.
        limit: f64,
    },
    /// A wall, or the composition of walls and surface models, is invalid.
    #[error("wall `{wall}`: {reason}")]
    BadWall {
        /// The wall's (or the surface model's) name.
        wall: String,
        /// What is wrong.
        reason: String,
    },
    /// A bond refers to a missing particle or joins a particle to itself.
    #[error("bond {index} ({i}, {j}) is invalid: {reason}")]
    BadBond {
        /// Bond index.
        index: usize,
        /// First particle.
        i: u32,
        /// Second particle.
        j: u32,
        /// Why.
        reason: &'static str,
    },
}

/// A failure during time stepping.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum StepError {
    /// The scene evaluates some models apart, which only a multiple-time-step
    /// integrator applies.
    #[error("{integrator} cannot step a scene with slow models: use the multiple-time-step integrator (respa), or make every model fast")]
    SlowModels {
        /// The integrator's name.
        integrator: &'static str,
    },
    /// A force, position or velocity became non-finite.
    #[error("non-finite {quantity} on particle {particle} at step {step} (t = {time:e} s)")]
    NonFinite {
        /// Which quantity.
        quantity: &'static str,
        /// Particle index.
        particle: usize,
        /// Step number.
        step: u64,
        /// Simulated time.
        time: f64,
    },
}
