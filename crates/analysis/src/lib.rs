//! Morphology of aggregates of spheres: coordination number, convexity,
//! fractal parameters, the AFM cantilever filter and ensemble statistics;
//! and the aggregate file formats (CSV, whitespace columns, legacy VTK).
#![warn(missing_docs)]

pub mod io;
