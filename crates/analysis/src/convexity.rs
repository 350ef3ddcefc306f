//! 3D and 2D convexity (paper section 3.2, Figure 8c,d): aggregate volume (or projected
//! area) over the volume (or area) of its convex hull, the hull wrapping the sphere surfaces.

use crate::discs::{hull_area_discs, union_area_discs, Estimate};
use crate::geometry::{normalise, validate, GeometryError};
use crate::spheres::{hull_volume_spheres, union_volume, UnionVolume};
use nalgebra::{Vector2, Vector3};

/// 3D convexity with its parts.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Convexity3d {
    /// `union_volume / hull_volume`, in (0, 1].
    pub value: f64,
    /// Bound on the error of `value` propagated from both parts (0 when both are exact).
    pub error: f64,
    /// Volume of the union of the spheres (m^3 for inputs in metres).
    pub union_volume: UnionVolume,
    /// Volume of the convex hull of the spheres.
    pub hull_volume: Estimate,
}

/// 3D convexity `vol(union of spheres) / vol(convex hull of spheres)`; see
/// [`union_volume`] and [`hull_volume_spheres`] for the methods and their exactness.
/// Exact (to rounding) for equal radii without triple overlaps. Any length unit: where
/// the volumes leave the normal doubles (radii beyond about 1e100 or below 1e-100) the
/// ratio is taken from the volumes in units of the mean radius.
pub fn convexity_3d(
    positions: &[Vector3<f64>],
    radii: &[f64],
) -> Result<Convexity3d, GeometryError> {
    validate(positions, radii)?;
    let u = union_volume(positions, radii);
    let h = hull_volume_spheres(positions, radii);
    let ratio = |u: &UnionVolume, h: &Estimate| {
        let value = (u.value / h.value).min(1.0);
        (value, value * (u.error / u.value + h.error / h.value))
    };
    let (value, error) = if u.value.is_normal() && h.value.is_normal() {
        ratio(&u, &h)
    } else {
        let (p, r, _) = normalise(positions, radii);
        ratio(&union_volume(&p, &r), &hull_volume_spheres(&p, &r))
    };
    Ok(Convexity3d {
        value,
        error,
        union_volume: u,
        hull_volume: h,
    })
}

/// Convexity of one projection.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Projection {
    /// `union_area / hull_area`.
    pub value: f64,
    /// Error bound of `value` (0 for equal radii).
    pub error: f64,
    /// Exact area of the union of the projected discs.
    pub union_area: f64,
    /// Area of the convex hull of the projected discs.
    pub hull_area: Estimate,
}

/// 2D convexity of the projections onto the xy, xz and yz planes and their mean (the
/// paper's terminal 2D convexity averages the three).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Convexity2d {
    /// Projection along z.
    pub xy: Projection,
    /// Projection along y.
    pub xz: Projection,
    /// Projection along x.
    pub yz: Projection,
    /// Mean of the three values.
    pub mean: f64,
}

/// 2D convexity: projected area of the union of discs over the area of the convex hull of
/// the discs, for each axis projection. The union area is exact (boundary arcs and Green's
/// theorem, [`union_area_discs`]); the hull area is exact for equal radii and a bounded
/// approximation otherwise ([`hull_area_discs`]).
pub fn convexity_2d(
    positions: &[Vector3<f64>],
    radii: &[f64],
) -> Result<Convexity2d, GeometryError> {
    validate(positions, radii)?;
    let (p, r, _) = normalise(positions, radii);
    let one = |f: fn(&Vector3<f64>) -> Vector2<f64>| {
        let c: Vec<Vector2<f64>> = p.iter().map(f).collect();
        let u = union_area_discs(&c, &r);
        let h = hull_area_discs(&c, &r);
        let value = (u / h.value).min(1.0);
        Projection {
            value,
            error: value * h.error / h.value,
            union_area: u,
            hull_area: h,
        }
    };
    let s2 = (radii.iter().sum::<f64>() / radii.len() as f64).powi(2);
    let scale = |mut q: Projection| {
        q.union_area *= s2;
        q.hull_area.value *= s2;
        q.hull_area.error *= s2;
        q
    };
    let xy = scale(one(|q| Vector2::new(q.x, q.y)));
    let xz = scale(one(|q| Vector2::new(q.x, q.z)));
    let yz = scale(one(|q| Vector2::new(q.y, q.z)));
    Ok(Convexity2d {
        xy,
        xz,
        yz,
        mean: (xy.value + xz.value + yz.value) / 3.0,
    })
}
