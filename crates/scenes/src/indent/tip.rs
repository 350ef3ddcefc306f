//! Where the AFM tip starts: the indentation point (a particle not hindered
//! from above, chosen by seed), the tip's facets above it, and the
//! fragments the aggregate ends in.

use dem_core::walls::geometry::closest_point_triangle;
use dem_core::Vec3;

/// The particles not hindered from above: no other particle lies above one
/// whose projection on the substrate (the xy plane) overlaps its own.
pub fn unhindered(pos: &[Vec3], radii: &[f64]) -> Vec<usize> {
    (0..pos.len())
        .filter(|&i| {
            !(0..pos.len()).any(|j| {
                let d = pos[j].xy() - pos[i].xy();
                j != i && pos[j].z > pos[i].z && d.norm() < radii[i] + radii[j]
            })
        })
        .collect()
}

/// The tip's shape (paper section 3.1.2), in units of the primary radius:
/// three triangular facets meeting at the apex, their far vertices on a
/// base triangle `height` above it.
#[derive(Debug, Clone, PartialEq)]
pub struct TipShape {
    /// Gap between the apex and the top of the indented particle.
    pub start_gap: f64,
    /// Height of the base triangle above the apex.
    pub height: f64,
    /// The base triangle's vertices, (x, y) from the apex.
    pub base: [[f64; 2]; 3],
}

impl TipShape {
    /// The facets' vertices (apex first) and triangles for a tip above the
    /// particle at `x` of radius `r_i`, all lengths scaled by `r`.
    pub fn mesh(&self, x: Vec3, r_i: f64, r: f64) -> (Vec<Vec3>, Vec<[u32; 3]>) {
        let apex = x + Vec3::new(0.0, 0.0, r_i + self.start_gap * r);
        let mut v = vec![apex];
        v.extend(
            self.base
                .iter()
                .map(|[bx, by]| apex + Vec3::new(bx * r, by * r, self.height * r)),
        );
        (v, vec![[0, 1, 2], [0, 2, 3], [0, 3, 1]])
    }
}

/// The smallest surface gap between a particle and the facets, with the
/// particle; and whether a particle's centre lies inside the tip (the
/// tetrahedron the facets and the base close).
pub fn clearance(
    vertices: &[Vec3],
    triangles: &[[u32; 3]],
    pos: &[Vec3],
    radii: &[f64],
) -> (f64, usize, bool) {
    let tri = |t: &[u32; 3]| t.map(|k| vertices[k as usize]);
    let mut worst = (f64::INFINITY, 0usize, false);
    for (i, (x, r)) in pos.iter().zip(radii).enumerate() {
        let d = triangles
            .iter()
            .map(|t| (closest_point_triangle(x, &tri(t)).0 - x).norm())
            .fold(f64::INFINITY, f64::min);
        let inside = inside_tetrahedron(vertices, x);
        let gap = if inside { -d - r } else { d - r };
        if gap < worst.0 {
            worst = (gap, i, inside);
        }
    }
    worst
}

/// Whether `x` lies inside the tetrahedron of the four `vertices`.
fn inside_tetrahedron(v: &[Vec3], x: &Vec3) -> bool {
    if v.len() != 4 {
        return false;
    }
    let side = |a: usize, b: usize, c: usize, d: usize| {
        let n = (v[b] - v[a]).cross(&(v[c] - v[a]));
        let s = n.dot(&(v[d] - v[a]));
        s * n.dot(&(x - v[a])) > 0.0
    };
    side(0, 1, 2, 3) && side(0, 2, 3, 1) && side(0, 3, 1, 2) && side(1, 2, 3, 0)
}

/// Connected components over `edges` of `n` nodes: each node's component,
/// numbered from 0 in order of their smallest node, and the count.
pub fn components(n: usize, edges: impl IntoIterator<Item = [u32; 2]>) -> (Vec<usize>, usize) {
    let mut parent: Vec<usize> = (0..n).collect();
    fn find(p: &mut [usize], mut i: usize) -> usize {
        while p[i] != i {
            p[i] = p[p[i]];
            i = p[i];
        }
        i
    }
    for [a, b] in edges {
        let (ra, rb) = (find(&mut parent, a as usize), find(&mut parent, b as usize));
        if ra != rb {
            parent[ra.max(rb)] = ra.min(rb);
        }
    }
    let mut label = vec![usize::MAX; n];
    let mut count = 0;
    let comp = (0..n)
        .map(|i| {
            let r = find(&mut parent, i);
            if label[r] == usize::MAX {
                label[r] = count;
                count += 1;
            }
            label[r]
        })
        .collect();
    (comp, count)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_top_of_each_column_is_unhindered() {
        let r = vec![1.0; 4];
        let pos = vec![
            Vec3::new(0.0, 0.0, 0.0),
            Vec3::new(0.0, 1.5, 1.0), // above 0, projections overlap: 0 is hindered
            Vec3::new(5.0, 0.0, 0.0),
            Vec3::new(7.5, 0.0, 3.0), // beside 2, projections do not overlap
        ];
        assert_eq!(unhindered(&pos, &r), vec![1, 2, 3]);
    }

    #[test]
    fn the_paper_tip_clears_the_particle_below_it_by_its_start_gap() {
        let shape = TipShape {
            start_gap: 0.5,
            height: 5.0,
            base: [[-6.0, -3.0], [6.0, -3.0], [0.0, 6.0]],
        };
        let r = 14e-9;
        let x = Vec3::new(1e-8, -2e-8, 5e-8);
        let (v, t) = shape.mesh(x, r, r);
        let (gap, i, inside) = clearance(&v, &t, &[x], &[r]);
        assert!(
            (gap - 0.5 * r).abs() < 1e-12 * r && i == 0 && !inside,
            "{gap:e}"
        );
        // A sphere at the centroid of the tip is inside it.
        let c = v.iter().sum::<Vec3>() / 4.0;
        let (gap, _, inside) = clearance(&v, &t, &[c], &[r]);
        assert!(inside && gap < 0.0);
    }

    #[test]
    fn components_of_a_forest() {
        let (c, n) = components(6, [[0, 1], [1, 2], [4, 3]]);
        assert_eq!(n, 3);
        assert_eq!(c, vec![0, 0, 0, 1, 1, 2]);
    }
}
