//! Morphology of aggregates of spheres: coordination number, convexity,
//! fractal parameters, the AFM cantilever filter and ensemble statistics;
//! and the aggregate file formats (CSV, whitespace columns, legacy VTK).
//!
//! All functions take plain slices (`&[Vector3<f64>]` centres, `&[f64]` radii) in any
//! consistent length unit, so a scene can call them at every output step.
//!
//! | quantity | function | paper | exactness |
//! |---|---|---|---|
//! | coordination number | [`coordination_number`] | Eq. 26 | exact (cell list) |
//! | radius of gyration, `k_f` | [`radius_of_gyration`], [`fractal_prefactor`] | Eq. 24 | exact |
//! | fractal dimension | [`fractal_dimension`] | Eq. 24 | least-squares fit with standard error |
//! | 3D convexity | [`convexity_3d`] | §3.2, Fig. 8c,d | exact for equal radii without triple overlaps; otherwise stated error |
//! | 2D convexity | [`convexity_2d`] | §3.2 | exact union area; hull exact for equal radii, bounded otherwise |
//! | AFM filter | [`AfmFilter`], [`afm_filter`] | App. A.1, Eq. 30 | exact discretisation (zero-order hold) |
//! | ensemble statistics | [`summarize`], [`summarize_series`] | Fig. 8 | Student t 95 % CI |
#![warn(missing_docs)]

pub mod afm;
pub mod convexity;
pub mod coordination;
pub mod discs;
pub mod fractal;
mod geometry;
pub mod hull;
pub mod io;
pub mod spheres;
pub mod stats;

pub use afm::{afm_filter, afm_filter_uniform, step_response, AfmFilter};
pub use convexity::{convexity_2d, convexity_3d, Convexity2d, Convexity3d, Projection};
pub use coordination::{
    coordination_number, neighbour_counts, neighbour_pairs, DEFAULT_GAP_FRACTION,
};
pub use discs::{hull_area_discs, union_area_discs, Estimate};
pub use fractal::{
    fractal_dimension, fractal_prefactor, radius_of_gyration, FractalDimension,
    DEFAULT_FRACTAL_DIMENSION,
};
pub use geometry::{validate, GeometryError};
pub use hull::PolytopeMeasures;
pub use spheres::{hull_volume_spheres, lens_volume, union_volume, UnionVolume};
pub use stats::{student_t_quantile, summarize, summarize_series, Summary};

use nalgebra::Vector3;

/// Options of [`analyze`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AnalysisOptions {
    /// Neighbour gap as a fraction of the primary diameter (Eq. 26; paper: 0.01).
    pub gap_fraction: f64,
    /// Fractal dimension at which the prefactor is evaluated (paper: 1.8).
    pub fractal_dimension: f64,
    /// Primary-particle radius for `k_f`; `None`: the mean radius.
    pub primary_radius: Option<f64>,
}

impl Default for AnalysisOptions {
    fn default() -> Self {
        Self {
            gap_fraction: DEFAULT_GAP_FRACTION,
            fractal_dimension: DEFAULT_FRACTAL_DIMENSION,
            primary_radius: None,
        }
    }
}

/// Every morphology quantity of one aggregate.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Morphology {
    /// Number of spheres.
    pub n: usize,
    /// Radius of gyration of the centres (input length unit).
    pub radius_of_gyration: f64,
    /// Average coordination number (Eq. 26).
    pub coordination_number: f64,
    /// 3D convexity and its parts.
    pub convexity_3d: Convexity3d,
    /// 2D convexities.
    pub convexity_2d: Convexity2d,
    /// `k_f` at [`AnalysisOptions::fractal_dimension`] (`None` where undefined: a
    /// single sphere, `R_g = 0`; see [`fractal_prefactor`]).
    pub fractal_prefactor: Option<f64>,
    /// Fitted fractal dimension (`None` for small or compact aggregates).
    pub fractal_dimension: Option<FractalDimension>,
}

/// Compute every quantity of [`Morphology`].
pub fn analyze(
    positions: &[Vector3<f64>],
    radii: &[f64],
    opts: &AnalysisOptions,
) -> Result<Morphology, GeometryError> {
    validate(positions, radii)?;
    let n = positions.len();
    let rg = radius_of_gyration(positions, radii);
    let r = opts
        .primary_radius
        .unwrap_or(radii.iter().sum::<f64>() / n as f64);
    Ok(Morphology {
        n,
        radius_of_gyration: rg,
        coordination_number: coordination_number(positions, radii, opts.gap_fraction),
        convexity_3d: convexity_3d(positions, radii)?,
        convexity_2d: convexity_2d(positions, radii)?,
        fractal_prefactor: fractal_prefactor(n, rg, r, opts.fractal_dimension),
        fractal_dimension: fractal_dimension(positions, radii),
    })
}
