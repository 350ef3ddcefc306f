//! Convex hulls of points in 3D (quickhull) and 2D (monotone chain) and the
//! measures the Steiner formula needs.
//!
//! Written here rather than taken from a crate (e.g. `parry3d-f64`): the Steiner
//! formula needs the facet adjacency and dihedral angle of every hull edge, and the
//! degenerate hulls (one point, collinear and coplanar centres: spheres, capsules,
//! slabs) must be recognised and measured exactly rather than rejected or perturbed.
//! Both are a few lines on top of an own quickhull, which also avoids pinning a
//! second `nalgebra` version. The hull is exact up to a relative tolerance of 1e-10
//! of the point-cloud extent (points that close to a facet plane are treated as on it).

use nalgebra::{Vector2, Vector3};

/// Intrinsic-volume measures of a convex polytope (possibly degenerate), enough for the
/// Steiner formula `vol(K + rB) = V + S r + M r^2 + (4/3) pi r^3`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PolytopeMeasures {
    /// Affine dimension of the point set: 0 (a point), 1, 2 or 3.
    pub dim: usize,
    /// Volume `V` (0 unless `dim == 3`).
    pub volume: f64,
    /// Surface area `S` (twice the polygon area for a planar set).
    pub area: f64,
    /// Integral of mean curvature `M = (1/2) sum_edges length * exterior dihedral angle`
    /// (`pi L` for a segment of length `L`, `pi P / 2` for a polygon of perimeter `P`).
    pub mean_curvature: f64,
}

impl PolytopeMeasures {
    /// Volume of the parallel body at distance `r`: the convex hull of equal spheres of
    /// radius `r` centred on the points (Steiner formula).
    pub fn parallel_volume(&self, r: f64) -> f64 {
        self.volume
            + self.area * r
            + self.mean_curvature * r * r
            + 4.0 / 3.0 * std::f64::consts::PI * r * r * r
    }
}

/// A triangular hull facet with outward unit normal `n` and plane offset `d` (`n.x = d`).
#[derive(Debug, Clone)]
pub(crate) struct Facet {
    pub v: [usize; 3],
    pub n: Vector3<f64>,
    pub d: f64,
    /// `nb[k]` shares the edge `v[k] -> v[(k + 1) % 3]`.
    pub nb: [usize; 3],
}

/// Result of [`hull3`]: either a full-dimensional hull or the dimension of a flat set.
pub(crate) enum Hull3 {
    Full(Vec<Facet>),
    Flat(usize),
}

fn plane(p: &[Vector3<f64>], v: [usize; 3]) -> (Vector3<f64>, f64) {
    let n = (p[v[1]] - p[v[0]]).cross(&(p[v[2]] - p[v[0]]));
    let len = n.norm();
    let n = if len > 0.0 { n / len } else { n };
    (n, n.dot(&p[v[0]]))
}

struct Work {
    f: Facet,
    alive: bool,
    outside: Vec<usize>,
}

/// Quickhull in 3D with absolute tolerance `eps`. Never panics: a point whose
/// horizon is not a simple cycle (possible only for numerically coplanar clutter
/// within `eps`) is skipped, which moves the hull by at most about `eps`.
pub(crate) fn hull3(p: &[Vector3<f64>], eps: f64) -> Hull3 {
    if p.is_empty() {
        return Hull3::Flat(0);
    }
    // Initial simplex: the farthest pair among axis extremes, then the farthest from
    // their line, then the farthest from their plane.
    let mut ext = [0usize; 6];
    for (i, q) in p.iter().enumerate() {
        for a in 0..3 {
            if q[a] < p[ext[2 * a]][a] {
                ext[2 * a] = i;
            }
            if q[a] > p[ext[2 * a + 1]][a] {
                ext[2 * a + 1] = i;
            }
        }
    }
    let (mut i0, mut i1, mut best) = (0, 0, -1.0);
    for &a in &ext {
        for &b in &ext {
            let d = (p[a] - p[b]).norm_squared();
            if d > best {
                (i0, i1, best) = (a, b, d);
            }
        }
    }
    if best.sqrt() <= eps {
        return Hull3::Flat(0);
    }
    let u = (p[i1] - p[i0]).normalize();
    let (mut i2, mut best) = (0, -1.0);
    for (i, q) in p.iter().enumerate() {
        let w = q - p[i0];
        let d = (w - u * u.dot(&w)).norm_squared();
        if d > best {
            (i2, best) = (i, d);
        }
    }
    if best.sqrt() <= eps {
        return Hull3::Flat(1);
    }
    let (n0, d0) = plane(p, [i0, i1, i2]);
    let (mut i3, mut best) = (0, -1.0);
    for (i, q) in p.iter().enumerate() {
        let d = (n0.dot(q) - d0).abs();
        if d > best {
            (i3, best) = (i, d);
        }
    }
    if best <= eps {
        return Hull3::Flat(2);
    }
    let inner = (p[i0] + p[i1] + p[i2] + p[i3]) / 4.0;
    let mut faces: Vec<Work> = Vec::with_capacity(64);
    for v in [[i0, i1, i2], [i0, i3, i1], [i0, i2, i3], [i1, i3, i2]] {
        let mut v = v;
        let (mut n, mut d) = plane(p, v);
        if n.dot(&inner) - d > 0.0 {
            v.swap(1, 2);
            (n, d) = plane(p, v);
        }
        faces.push(Work {
            f: Facet {
                v,
                n,
                d,
                nb: [usize::MAX; 3],
            },
            alive: true,
            outside: Vec::new(),
        });
    }
    for f in 0..4 {
        for k in 0..3 {
            let (a, b) = (faces[f].f.v[k], faces[f].f.v[(k + 1) % 3]);
            for g in 0..4 {
                if g != f {
                    for m in 0..3 {
                        if faces[g].f.v[m] == b && faces[g].f.v[(m + 1) % 3] == a {
                            faces[f].f.nb[k] = g;
                        }
                    }
                }
            }
        }
    }
    for (i, q) in p.iter().enumerate() {
        if [i0, i1, i2, i3].contains(&i) {
            continue;
        }
        for w in faces.iter_mut() {
            if w.f.n.dot(q) - w.f.d > eps {
                w.outside.push(i);
                break;
            }
        }
    }
    let mut stack: Vec<usize> = (0..4).collect();
    let mut visible_mark: Vec<u32> = vec![0; 4];
    let mut stamp = 0u32;
    let mut visible = Vec::new();
    let mut horizon: Vec<(usize, usize, usize)> = Vec::new();
    let mut orphans = Vec::new();
    while let Some(fi) = stack.pop() {
        if !faces[fi].alive || faces[fi].outside.is_empty() {
            continue;
        }
        let f0 = &faces[fi].f;
        let &apex = faces[fi]
            .outside
            .iter()
            .max_by(|&&a, &&b| (f0.n.dot(&p[a])).total_cmp(&f0.n.dot(&p[b])))
            .expect("non-empty");
        let q = p[apex];
        stamp += 1;
        visible.clear();
        visible.push(fi);
        visible_mark[fi] = stamp;
        let mut k = 0;
        while k < visible.len() {
            let f = visible[k];
            for &g in &faces[f].f.nb {
                if visible_mark[g] != stamp && faces[g].f.n.dot(&q) - faces[g].f.d > eps {
                    visible_mark[g] = stamp;
                    visible.push(g);
                }
            }
            k += 1;
        }
        horizon.clear();
        for &f in &visible {
            for k in 0..3 {
                let g = faces[f].f.nb[k];
                if visible_mark[g] != stamp {
                    horizon.push((faces[f].f.v[k], faces[f].f.v[(k + 1) % 3], g));
                }
            }
        }
        // The horizon must be a simple cycle: every vertex starts exactly one edge.
        let simple = {
            let mut starts: Vec<usize> = horizon.iter().map(|h| h.0).collect();
            starts.sort_unstable();
            starts.windows(2).all(|w| w[0] != w[1])
        };
        if !simple {
            // Drop the apex (numerically on the hull within eps) and carry on.
            faces[fi].outside.retain(|&i| i != apex);
            stack.push(fi);
            continue;
        }
        let base = faces.len();
        for (m, &(a, b, outer)) in horizon.iter().enumerate() {
            let v = [a, b, apex];
            let (n, d) = plane(p, v);
            faces.push(Work {
                f: Facet {
                    v,
                    n,
                    d,
                    nb: [outer, usize::MAX, usize::MAX],
                },
                alive: true,
                outside: Vec::new(),
            });
            visible_mark.push(0);
            let of = &mut faces[outer].f;
            for k in 0..3 {
                if of.v[k] == b && of.v[(k + 1) % 3] == a {
                    of.nb[k] = base + m;
                }
            }
        }
        for m in 0..horizon.len() {
            let (a, b, _) = horizon[m];
            for (m2, &(a2, b2, _)) in horizon.iter().enumerate() {
                if a2 == b {
                    faces[base + m].f.nb[1] = base + m2;
                }
                if b2 == a {
                    faces[base + m].f.nb[2] = base + m2;
                }
            }
        }
        orphans.clear();
        for &f in &visible {
            faces[f].alive = false;
            orphans.append(&mut faces[f].outside);
        }
        for &i in &orphans {
            if i == apex {
                continue;
            }
            let q = p[i];
            let mut best = (usize::MAX, eps);
            for (f, w) in faces[base..].iter().enumerate() {
                let d = w.f.n.dot(&q) - w.f.d;
                if d > best.1 {
                    best = (base + f, d);
                }
            }
            if best.0 != usize::MAX {
                faces[best.0].outside.push(i);
            }
        }
        stack.extend(base..faces.len());
    }
    // Compact: renumber alive faces and their neighbour links.
    let mut map = vec![usize::MAX; faces.len()];
    let mut out = Vec::new();
    for (i, w) in faces.iter().enumerate() {
        if w.alive {
            map[i] = out.len();
            out.push(w.f.clone());
        }
    }
    for f in out.iter_mut() {
        for k in 0..3 {
            f.nb[k] = map[f.nb[k]];
        }
    }
    Hull3::Full(out)
}

/// 2D convex hull (Andrew's monotone chain), counter-clockwise, collinear points
/// (within `eps` of twice the triangle area) removed. Returns indices.
pub(crate) fn hull2(p: &[Vector2<f64>], eps: f64) -> Vec<usize> {
    let mut idx: Vec<usize> = (0..p.len()).collect();
    idx.sort_unstable_by(|&a, &b| p[a].x.total_cmp(&p[b].x).then(p[a].y.total_cmp(&p[b].y)));
    idx.dedup_by(|a, b| (p[*a] - p[*b]).norm() <= eps);
    if idx.len() < 3 {
        return idx;
    }
    let cross = |o: usize, a: usize, b: usize| {
        let (u, v) = (p[a] - p[o], p[b] - p[o]);
        u.x * v.y - u.y * v.x
    };
    let mut h: Vec<usize> = Vec::with_capacity(2 * idx.len());
    for pass in 0..2 {
        let start = h.len();
        let iter: Box<dyn Iterator<Item = &usize>> = if pass == 0 {
            Box::new(idx.iter())
        } else {
            Box::new(idx.iter().rev())
        };
        for &i in iter {
            while h.len() >= start + 2 {
                let (o, a) = (h[h.len() - 2], h[h.len() - 1]);
                let scale = (p[a] - p[o]).norm().max(eps);
                if cross(o, a, i) <= eps * scale {
                    h.pop();
                } else {
                    break;
                }
            }
            h.push(i);
        }
        h.pop();
    }
    h
}

/// Area and perimeter of a 2D point set's convex hull (perimeter `2 L` for a segment).
pub(crate) fn polygon_measures(p: &[Vector2<f64>], eps: f64) -> (f64, f64, Vec<usize>) {
    let h = hull2(p, eps);
    let mut area = 0.0;
    let mut perim = 0.0;
    for k in 0..h.len() {
        let (a, b) = (p[h[k]], p[h[(k + 1) % h.len()]]);
        area += 0.5 * (a.x * b.y - a.y * b.x);
        perim += (b - a).norm();
    }
    if h.len() < 3 {
        area = 0.0;
    }
    (area, perim, h)
}

/// Steiner measures `V, S, M` of the convex hull of `p`, exact for every dimension
/// (a point, a segment, a polygon, a polyhedron). `eps` is the flatness tolerance.
pub(crate) fn polytope_measures(
    p: &[Vector3<f64>],
    eps: f64,
) -> (PolytopeMeasures, Option<Vec<Facet>>) {
    use std::f64::consts::PI;
    match hull3(p, eps) {
        Hull3::Full(facets) => {
            let o =
                facets.iter().fold(Vector3::zeros(), |a, f| a + p[f.v[0]]) / facets.len() as f64;
            let (mut v, mut s, mut m) = (0.0, 0.0, 0.0);
            for (fi, f) in facets.iter().enumerate() {
                let (a, b, c) = (p[f.v[0]], p[f.v[1]], p[f.v[2]]);
                let cr = (b - a).cross(&(c - a));
                s += 0.5 * cr.norm();
                v += (a - o).dot(&(b - o).cross(&(c - o))) / 6.0;
                for k in 0..3 {
                    let g = f.nb[k];
                    if fi < g {
                        let len = (p[f.v[(k + 1) % 3]] - p[f.v[k]]).norm();
                        let ng = facets[g].n;
                        let theta = f.n.cross(&ng).norm().atan2(f.n.dot(&ng));
                        m += 0.5 * len * theta;
                    }
                }
            }
            (
                PolytopeMeasures {
                    dim: 3,
                    volume: v,
                    area: s,
                    mean_curvature: m,
                },
                Some(facets),
            )
        }
        Hull3::Flat(0) => (
            PolytopeMeasures {
                dim: 0,
                volume: 0.0,
                area: 0.0,
                mean_curvature: 0.0,
            },
            None,
        ),
        Hull3::Flat(1) => {
            let (far, _) = p.iter().enumerate().fold((0, -1.0), |(bi, bd), (i, q)| {
                let d = (q - p[0]).norm_squared();
                if d > bd {
                    (i, d)
                } else {
                    (bi, bd)
                }
            });
            let u = (p[far] - p[0]).normalize();
            let (lo, hi) = p
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), q| {
                    let t = u.dot(&(q - p[0]));
                    (lo.min(t), hi.max(t))
                });
            (
                PolytopeMeasures {
                    dim: 1,
                    volume: 0.0,
                    area: 0.0,
                    mean_curvature: PI * (hi - lo),
                },
                None,
            )
        }
        Hull3::Flat(_) => {
            let (e1, e2) = plane_basis(p);
            let q: Vec<Vector2<f64>> = p
                .iter()
                .map(|x| Vector2::new(e1.dot(x), e2.dot(x)))
                .collect();
            let (area, perim, _) = polygon_measures(&q, eps);
            (
                PolytopeMeasures {
                    dim: 2,
                    volume: 0.0,
                    area: 2.0 * area,
                    mean_curvature: PI * perim / 2.0,
                },
                None,
            )
        }
    }
}

/// An orthonormal basis of the best plane through (nearly) coplanar points.
fn plane_basis(p: &[Vector3<f64>]) -> (Vector3<f64>, Vector3<f64>) {
    let far = |from: Vector3<f64>| {
        p.iter().fold((from, -1.0), |(bq, bd), q| {
            let d = (q - from).norm_squared();
            if d > bd {
                (*q, d)
            } else {
                (bq, bd)
            }
        })
    };
    let (a, _) = far(p[0]);
    let (b, _) = far(a);
    let e1 = (b - a).normalize();
    let (mut c, mut best) = (a, -1.0);
    for q in p {
        let w = q - a;
        let d = (w - e1 * e1.dot(&w)).norm_squared();
        if d > best {
            (c, best) = (*q, d);
        }
    }
    let w = c - a;
    let e2 = (w - e1 * e1.dot(&w)).normalize();
    (e1, e2)
}

/// Steiner measures of the convex hull of arbitrary points (any dimension, see
/// [`PolytopeMeasures`]); `vol` of the hull is `.volume` for a full-dimensional set.
pub fn convex_hull_measures(points: &[Vector3<f64>]) -> PolytopeMeasures {
    let scale = points.iter().fold(0.0f64, |a, q| a.max(q.norm()));
    polytope_measures(points, 1e-12 * scale.max(f64::MIN_POSITIVE)).0
}
