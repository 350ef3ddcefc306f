//! Small geometric helpers: orthonormal bases, random directions, cell hashing.

use nalgebra::{Matrix3, Vector3};
use rand::Rng;
use std::collections::HashMap;
use std::hash::{BuildHasherDefault, Hasher};

/// Right-handed orthonormal basis `(e1, e2)` completing the unit vector `n`
/// (Duff et al. 2017, "Building an orthonormal basis, revisited").
#[inline]
pub(crate) fn basis(n: &Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
    let sign = if n.z >= 0.0 { 1.0 } else { -1.0 };
    let a = -1.0 / (sign + n.z);
    let b = n.x * n.y * a;
    let e1 = Vector3::new(1.0 + sign * n.x * n.x * a, sign * b, -sign * n.x);
    let e2 = Vector3::new(b, sign + n.y * n.y * a, -n.y);
    (e1, e2)
}

/// A direction drawn uniformly on the unit sphere (Marsaglia 1972). Basic arithmetic and
/// `sqrt` only, no `sin`/`cos` from the platform's math library, so the stream of
/// coordinates is bit-identical everywhere.
#[inline]
pub(crate) fn random_unit<R: Rng>(rng: &mut R) -> Vector3<f64> {
    loop {
        let u: f64 = rng.random_range(-1.0..1.0);
        let v: f64 = rng.random_range(-1.0..1.0);
        let s = u * u + v * v;
        if s < 1.0 && s > 0.0 {
            let f = 2.0 * (1.0 - s).sqrt();
            return Vector3::new(u * f, v * f, 1.0 - 2.0 * s);
        }
    }
}

/// `(cos phi, sin phi)` of an angle drawn uniformly, by rejection (no trigonometry).
#[inline]
pub(crate) fn random_circle<R: Rng>(rng: &mut R) -> (f64, f64) {
    loop {
        let u: f64 = rng.random_range(-1.0..1.0);
        let v: f64 = rng.random_range(-1.0..1.0);
        let s = u * u + v * v;
        if s < 1.0 && s > 1e-12 {
            let r = s.sqrt();
            return (u / r, v / r);
        }
    }
}

/// The rotation that maps the unit vector `from` onto the unit vector `to`, followed by a
/// spin about `to` by the angle whose cosine and sine are `spin`. Built from two
/// right-handed frames, so it is a proper rotation for any pair of directions (including
/// antiparallel ones).
#[inline]
pub(crate) fn rotation_onto(
    from: &Vector3<f64>,
    to: &Vector3<f64>,
    spin: (f64, f64),
) -> Matrix3<f64> {
    let (f1, f2) = basis(from);
    let (t1, t2) = basis(to);
    let (c, s) = spin;
    let u1 = c * t1 + s * t2;
    let u2 = -s * t1 + c * t2;
    let target = Matrix3::from_columns(&[*to, u1, u2]);
    let source = Matrix3::from_columns(&[*from, f1, f2]);
    target * source.transpose()
}

/// Multiply-shift hasher for integer cell keys. Only used for look-ups, never iterated,
/// so results do not depend on the table's order.
#[derive(Default)]
pub(crate) struct CellHasher(u64);

impl Hasher for CellHasher {
    #[inline]
    fn finish(&self) -> u64 {
        self.0
    }
    #[inline]
    fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.0 = (self.0.rotate_left(5) ^ u64::from(b)).wrapping_mul(0x9E37_79B9_7F4A_7C15);
        }
    }
    #[inline]
    fn write_u64(&mut self, k: u64) {
        let h = (self.0 ^ k).wrapping_mul(0x9E37_79B9_7F4A_7C15);
        self.0 = h ^ (h >> 29);
    }
}

const OFFSET: i64 = 1 << 20;
const MASK: i64 = (1 << 21) - 1;

/// Pack a cell's integer coordinates into one hash key (21 bits each).
#[inline]
pub(crate) fn pack(c: [i64; 3]) -> u64 {
    (((c[0] + OFFSET) & MASK) as u64)
        | ((((c[1] + OFFSET) & MASK) as u64) << 21)
        | ((((c[2] + OFFSET) & MASK) as u64) << 42)
}

/// Uniform-grid spatial index (cell hashing) over a fixed set of spheres.
///
/// The cell edge is at least the largest contact distance `2 r_max`, so every sphere
/// that can overlap a query sphere lies in the 27 cells around the query centre.
pub(crate) struct Grid {
    inv_h: f64,
    cells: HashMap<u64, (u32, u32), BuildHasherDefault<CellHasher>>,
    /// Particle indices sorted by cell key; `cells` maps a key to a range of this.
    order: Vec<u32>,
}

impl Grid {
    /// Index `pos` with cell edge `h`.
    pub(crate) fn new(pos: &[Vector3<f64>], h: f64) -> Self {
        let inv_h = 1.0 / h;
        let mut keyed: Vec<(u64, u32)> = pos
            .iter()
            .enumerate()
            .map(|(i, p)| (pack(Self::cell(inv_h, p)), i as u32))
            .collect();
        keyed.sort_unstable();
        let mut cells =
            HashMap::with_capacity_and_hasher(keyed.len(), BuildHasherDefault::default());
        let mut start = 0usize;
        while start < keyed.len() {
            let key = keyed[start].0;
            let mut end = start + 1;
            while end < keyed.len() && keyed[end].0 == key {
                end += 1;
            }
            cells.insert(key, (start as u32, end as u32));
            start = end;
        }
        let order = keyed.into_iter().map(|(_, i)| i).collect();
        Self {
            inv_h,
            cells,
            order,
        }
    }

    #[inline]
    fn cell(inv_h: f64, p: &Vector3<f64>) -> [i64; 3] {
        [
            (p.x * inv_h).floor() as i64,
            (p.y * inv_h).floor() as i64,
            (p.z * inv_h).floor() as i64,
        ]
    }

    /// Whether `f` returns `true` for any indexed particle in the 27 cells around `p`.
    #[inline]
    pub(crate) fn any_near(&self, p: &Vector3<f64>, mut f: impl FnMut(usize) -> bool) -> bool {
        let c = Self::cell(self.inv_h, p);
        for dx in -1..=1 {
            for dy in -1..=1 {
                for dz in -1..=1 {
                    if let Some(&(s, e)) = self.cells.get(&pack([c[0] + dx, c[1] + dy, c[2] + dz]))
                    {
                        for &i in &self.order[s as usize..e as usize] {
                            if f(i as usize) {
                                return true;
                            }
                        }
                    }
                }
            }
        }
        false
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn rotation_is_proper_and_maps_direction() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        for _ in 0..200 {
            let a = random_unit(&mut rng);
            let b = if rng.random_bool(0.1) {
                -a
            } else {
                random_unit(&mut rng)
            };
            let r = rotation_onto(&a, &b, random_circle(&mut rng));
            assert!((r * a - b).norm() < 1e-12);
            assert!((r.transpose() * r - Matrix3::identity()).norm() < 1e-12);
            assert!((r.determinant() - 1.0).abs() < 1e-12);
        }
    }

    #[test]
    fn grid_finds_all_neighbours() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
        let pts: Vec<Vector3<f64>> = (0..500)
            .map(|_| random_unit(&mut rng) * rng.random_range(0.0..20.0))
            .collect();
        let grid = Grid::new(&pts, 2.0);
        for _ in 0..200 {
            let q = random_unit(&mut rng) * rng.random_range(0.0..22.0);
            let brute = pts.iter().filter(|p| (*p - q).norm() < 2.0).count();
            let mut found = 0;
            grid.any_near(&q, |i| {
                if (pts[i] - q).norm() < 2.0 {
                    found += 1;
                }
                false
            });
            assert_eq!(brute, found);
        }
    }
}
