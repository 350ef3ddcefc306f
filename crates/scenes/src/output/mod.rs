//! Output formats shared by the scenes: the morphology of a state, the
//! time series, VTK XML snapshots and their `.pvd` index ([`vtk`]), and PNG
//! plots ([`plot`]). Pure functions from data to bytes (the caller writes
//! them atomically), so the same state always gives the same bytes.

pub mod font;
pub mod plot;
pub mod vtk;

pub use vtk::{pvd, vtp, Snapshot};

use crate::runner::SeriesRow;
use dem_core::Vec3;
use serde::{Deserialize, Serialize};

/// Morphology of the aggregate at one instant.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Morph {
    /// Average coordination number (Eq. 26).
    pub coordination_number: f64,
    /// 3D convexity.
    pub convexity_3d: f64,
    /// Mean 2D convexity of the xy, xz and yz projections.
    pub convexity_2d: f64,
    /// Radius of gyration, m.
    pub radius_of_gyration: f64,
}

/// Compute [`Morph`] of spheres; fails only on invalid geometry (non-finite values).
pub fn morphology(pos: &[Vec3], radii: &[f64], gap_fraction: f64) -> Result<Morph, String> {
    let c3 = analysis::convexity_3d(pos, radii).map_err(|e| e.to_string())?;
    let c2 = analysis::convexity_2d(pos, radii).map_err(|e| e.to_string())?;
    Ok(Morph {
        coordination_number: analysis::coordination_number(pos, radii, gap_fraction),
        convexity_3d: c3.value,
        convexity_2d: c2.mean,
        radius_of_gyration: analysis::radius_of_gyration(pos, radii),
    })
}

/// `timeseries.csv`: the header and one line per row.
pub fn timeseries_csv<R: SeriesRow>(rows: &[R]) -> String {
    let mut s = String::with_capacity(96 * (rows.len() + 1));
    s.push_str(R::HEADER);
    s.push('\n');
    for r in rows {
        r.write_csv(&mut s);
    }
    s
}
