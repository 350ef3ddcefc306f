//! Geometry queries of a sphere against a wall: pure `#[inline]` functions
//! (STYLE practice 7), one per shape pair, and the axis-aligned boxes that
//! cull the candidates.
//!
//! Conventions of the contact laws: the unit normal `n` points from the
//! particle centre toward the closest point of the wall (the wall plays j);
//! the gap is the distance to that point minus the radius (negative when
//! overlapping).

use crate::Vec3;

/// Which feature of a triangle a closest point lies on. Edges are numbered
/// by their first vertex: edge 0 is ab, 1 is bc, 2 is ca.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Region {
    /// Inside the triangle.
    Face,
    /// On edge k (0: ab, 1: bc, 2: ca), between its end points.
    Edge(u8),
    /// At vertex k (0: a, 1: b, 2: c).
    Vertex(u8),
}

/// Contact geometry of a sphere against a wall.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Contact {
    /// Unit normal from the sphere centre toward the closest point.
    pub n: Vec3,
    /// Distance to the closest point minus the radius, m.
    pub gap: f64,
    /// Closest point of the wall, m.
    pub point: Vec3,
}

/// Closest point of the triangle `[a, b, c]` to `p`, and the region it lies
/// in (Ericson, Real-Time Collision Detection, section 5.1.5): the Voronoi
/// regions of the three vertices, then of the three edges, are tested with
/// dot products; otherwise `p` projects inside the face. Each region's
/// formula gives the same point as its neighbour's on their common boundary
/// (a vertex is the end of the edge parameter range, an edge point is the
/// face projection with one barycentric coordinate zero), so the point is
/// continuous in `p`. A degenerate triangle (collinear vertices) is
/// handled by the vertex and edge regions, which then cover every `p`.
#[inline]
pub fn closest_point_triangle(p: &Vec3, [a, b, c]: &[Vec3; 3]) -> (Vec3, Region) {
    let (ab, ac, ap) = (b - a, c - a, p - a);
    let (d1, d2) = (ab.dot(&ap), ac.dot(&ap));
    if d1 <= 0.0 && d2 <= 0.0 {
        return (*a, Region::Vertex(0));
    }
    let bp = p - b;
    let (d3, d4) = (ab.dot(&bp), ac.dot(&bp));
    if d3 >= 0.0 && d4 <= d3 {
        return (*b, Region::Vertex(1));
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        return (a + ab * (d1 / (d1 - d3)), Region::Edge(0));
    }
    let cp = p - c;
    let (d5, d6) = (ab.dot(&cp), ac.dot(&cp));
    if d6 >= 0.0 && d5 <= d6 {
        return (*c, Region::Vertex(2));
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        return (a + ac * (d2 / (d2 - d6)), Region::Edge(2));
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && d4 - d3 >= 0.0 && d5 - d6 >= 0.0 {
        let w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
        return (b + (c - b) * w, Region::Edge(1));
    }
    let denom = 1.0 / (va + vb + vc);
    (a + ab * (vb * denom) + ac * (vc * denom), Region::Face)
}

/// Contact of a sphere (centre `x`, radius `r`) with the half-space behind
/// the plane through `point` with unit normal `normal` (particles live on
/// the side `normal` points to): `n = -normal`, the gap is the signed
/// distance of the centre minus `r` (so it stays continuous if the centre
/// crosses the plane), the point is the centre's projection. `None` when
/// the gap is not below `max_gap`.
#[inline]
pub fn contact_sphere_plane(
    x: &Vec3,
    r: f64,
    point: &Vec3,
    normal: &Vec3,
    max_gap: f64,
) -> Option<Contact> {
    let d = (x - point).dot(normal);
    let gap = d - r;
    (gap < max_gap).then(|| Contact {
        n: -normal,
        gap,
        point: x - normal * d,
    })
}

/// Contact of a sphere (centre `x`, radius `r`) with the triangle `tri`:
/// the closest point ([`closest_point_triangle`]), the normal toward it and
/// the gap. A centre exactly on the triangle (distance 0, no direction)
/// takes the normal opposite to the face normal (ab x ac), the side a
/// counter-clockwise facet seen from outside faces. `None` when the gap is
/// not below `max_gap`.
#[inline]
pub fn contact_sphere_triangle(x: &Vec3, r: f64, tri: &[Vec3; 3], max_gap: f64) -> Option<Contact> {
    let (q, _) = closest_point_triangle(x, tri);
    let d = q - x;
    let dist = d.norm();
    let gap = dist - r;
    // Written negated so that a NaN gap is no contact.
    #[allow(clippy::neg_cmp_op_on_partial_ord)]
    if !(gap < max_gap) {
        return None;
    }
    let n = if dist > 0.0 {
        d * (1.0 / dist)
    } else {
        -(tri[1] - tri[0]).cross(&(tri[2] - tri[0])).normalize()
    };
    Some(Contact { n, gap, point: q })
}

/// An axis-aligned box.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Aabb {
    /// Lowest corner, m.
    pub min: Vec3,
    /// Highest corner, m.
    pub max: Vec3,
}

impl Aabb {
    /// The smallest box holding `points` (an empty box, min > max, for none).
    pub fn of(points: impl IntoIterator<Item = Vec3>) -> Self {
        let mut b = Self {
            min: Vec3::repeat(f64::INFINITY),
            max: Vec3::repeat(f64::NEG_INFINITY),
        };
        for p in points {
            b.min = b.min.inf(&p);
            b.max = b.max.sup(&p);
        }
        b
    }

    /// Euclidean distance from `p` to the box (0 inside). A lower bound of
    /// the distance from `p` to anything inside the box.
    #[inline]
    pub fn distance(&self, p: &Vec3) -> f64 {
        let below = self.min - p;
        let above = p - self.max;
        below.sup(&above).sup(&Vec3::zeros()).norm()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tri() -> [Vec3; 3] {
        [
            Vec3::new(0.0, 0.0, 0.0),
            Vec3::new(1.0, 0.0, 0.0),
            Vec3::new(0.0, 1.0, 0.0),
        ]
    }

    #[test]
    fn each_region_is_found_with_its_point() {
        let t = tri();
        let cases = [
            (
                Vec3::new(0.2, 0.2, 0.5),
                Vec3::new(0.2, 0.2, 0.0),
                Region::Face,
            ),
            (Vec3::new(-1.0, -1.0, 0.3), t[0], Region::Vertex(0)),
            (Vec3::new(2.0, -0.5, -0.3), t[1], Region::Vertex(1)),
            (Vec3::new(-0.2, 3.0, 0.0), t[2], Region::Vertex(2)),
            (
                Vec3::new(0.5, -1.0, 1.0),
                Vec3::new(0.5, 0.0, 0.0),
                Region::Edge(0),
            ),
            (
                Vec3::new(1.0, 1.0, -2.0),
                Vec3::new(0.5, 0.5, 0.0),
                Region::Edge(1),
            ),
            (
                Vec3::new(-1.0, 0.25, 0.0),
                Vec3::new(0.0, 0.25, 0.0),
                Region::Edge(2),
            ),
        ];
        for (p, want, region) in cases {
            let (q, reg) = closest_point_triangle(&p, &t);
            assert_eq!(reg, region, "{p:?}");
            assert!((q - want).norm() < 1e-15, "{p:?}: {q:?} vs {want:?}");
        }
    }

    #[test]
    fn plane_and_triangle_contacts_report_normal_gap_and_point() {
        let x = Vec3::new(0.2, 0.2, 0.9);
        let c = contact_sphere_plane(&x, 1.0, &Vec3::zeros(), &Vec3::z(), 0.0).unwrap();
        assert_eq!((c.n, c.point), (-Vec3::z(), Vec3::new(0.2, 0.2, 0.0)));
        assert!((c.gap + 0.1).abs() < 1e-15);
        assert!(contact_sphere_plane(&x, 0.5, &Vec3::zeros(), &Vec3::z(), 0.4).is_none());
        let c = contact_sphere_triangle(&x, 1.0, &tri(), 0.0).unwrap();
        // The face formula's barycentric products round at 1e-16.
        assert!((c.n + Vec3::z()).norm() < 1e-15);
        assert!((c.point - Vec3::new(0.2, 0.2, 0.0)).norm() < 1e-15);
        assert!((c.gap + 0.1).abs() < 1e-15);
        // Beyond the edge ab the normal tilts toward the edge.
        let y = Vec3::new(0.5, -0.3, 0.4);
        let c = contact_sphere_triangle(&y, 1.0, &tri(), 0.0).unwrap();
        assert!((c.n - Vec3::new(0.0, 0.6, -0.8)).norm() < 1e-15);
        assert!((c.gap + 0.5).abs() < 1e-15);
        // A near miss is no contact.
        assert!(contact_sphere_triangle(&y, 0.49, &tri(), 0.0).is_none());
    }

    #[test]
    fn box_distance_is_zero_inside_and_euclidean_outside() {
        let b = Aabb::of(tri());
        assert_eq!(b.distance(&Vec3::new(0.5, 0.5, 0.0)), 0.0);
        assert!((b.distance(&Vec3::new(2.0, -1.0, 2.0)) - 6f64.sqrt()).abs() < 1e-15);
    }
}
