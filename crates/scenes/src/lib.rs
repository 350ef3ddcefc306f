//! The paper's scenes on one runner. A scene module lists the particles,
//! models and walls it builds and the quantities it records
//! ([`runner::Recipe`]); the runner ([`runner`]) owns the time loop, the
//! guard, sampling, progress, pausing, checkpoints and resume, the time
//! series, VTK/PVD snapshots, plots and `summary.json`; [`ensemble`] runs
//! one member per seed on all cores. The CLI and the Python package only
//! parse their arguments into a scene's configuration and call these
//! functions: nothing here prints.
//!
//! Scenes: [`restructure`] (capillary compaction, paper section 3.2),
//! [`deposit`] (an aggregate landing on a substrate, section 3.1.1) and
//! [`indent`] (an AFM tip indenting it, section 3.1.2); their walls are in
//! [`surfaces`].
#![warn(missing_docs)]

pub mod aggregate;
pub mod analyze;
pub mod config;
pub mod deposit;
pub mod ensemble;
pub mod error;
pub mod files;
pub mod indent;
pub mod output;
pub mod restructure;
pub mod runner;
mod schedule;
pub mod study;
pub mod surfaces;

pub use error::{Result, SceneError};
pub use runner::{Monitor, PauseFlag, Recipe, RunOptions, RunReport, Stop};
