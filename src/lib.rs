//! Facade over the soot-aggregate DEM workspace: one import path for the
//! top-level integration tests, benchmarks and downstream users.
#![warn(missing_docs)]

pub use analysis;
pub use contact_models;
pub use dem_core;
pub use fractal_gen;
