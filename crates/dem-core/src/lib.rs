//! Core of the soot-aggregate DEM: particle state (struct of arrays), the
//! cell-binned Verlet neighbour list, sparse per-pair history, persistent bond
//! lists, the force-model traits and the time integrators.
//!
//! A [`Scene`] composes force models as trait objects (`Vec<Box<dyn PairModel>>`).
//! Each step the core computes the shared pair geometry once into
//! [`PairBatch`]es and calls every model once per batch: the bonds, and each
//! block of the neighbour list (one block up to [`batch::PAIR_BLOCK`] listed
//! pairs); a scene pays only for the models it holds. Walls (a substrate
//! plane, a moving tip mesh) and their [`SurfaceModel`]s are composed apart,
//! in [`walls`], and given to a scene that needs them.
#![warn(missing_docs)]

pub mod batch;
pub mod bonds;
pub mod error;
pub mod history;
pub mod integrator;
pub mod model;
pub mod neighbor;
pub mod particles;
pub mod scene;
pub mod simd;
pub mod stability;
pub mod walls;

pub use batch::{PairBatch, PairGeom};
pub use bonds::BondList;
pub use error::{CoreError, StepError};
pub use history::PairHistory;
pub use integrator::{Integrator, Respa, SemiImplicitEuler, VelocityVerlet};
pub use model::{Damping, ForceAccum, HistoryMut, HistoryRef, PairModel, PairSource, Stiffness};
pub use neighbor::NeighborList;
pub use particles::{Inertia, Particles};
pub use scene::{EnergyReport, Quadrature, Scene, SceneState};
pub use walls::{
    SurfaceModel, Wall, WallAccum, WallBatch, WallContact, WallPath, WallState, Walls,
};

/// Re-exported vector type used throughout (metres, m/s, rad/s, N, N m).
pub type Vec3 = nalgebra::Vector3<f64>;
