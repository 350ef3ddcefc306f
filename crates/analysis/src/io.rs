//! Aggregate files: the generator's CSV `x,y,z,r` (metres) and legacy VTK polydata.

use nalgebra::Vector3;
use std::fmt::Write;

/// A named per-point array for VTK output (scalars have 1 component, vectors 3).
pub struct PointArray<'a> {
    /// Array name as ParaView shows it.
    pub name: &'a str,
    /// Components per point (1 or 3).
    pub components: usize,
    /// `components * n` values, point-major.
    pub values: &'a [f64],
}

/// CSV with header `x,y,z,r`, one sphere per line, full round-trip precision.
pub fn write_csv(positions: &[Vector3<f64>], radii: &[f64]) -> String {
    let mut s = String::with_capacity(64 * positions.len() + 8);
    s.push_str("x,y,z,r\n");
    for (p, r) in positions.iter().zip(radii) {
        // `{:e}` of f64 prints the shortest string that parses back to the same value.
        let _ = writeln!(s, "{:e},{:e},{:e},{:e}", p.x, p.y, p.z, r);
    }
    s
}

/// Legacy VTK polydata: one vertex per sphere, a `radius` point array and any
/// `extra` arrays. ParaView's Glyph filter (sphere, scale by `radius`) renders it.
pub fn write_vtk(positions: &[Vector3<f64>], radii: &[f64], extra: &[PointArray<'_>], title: &str) -> String {
    let n = positions.len();
    let mut s = String::with_capacity(96 * n + 256);
    let title: String = title.chars().filter(|c| *c != '\n').take(200).collect();
    let _ = write!(s, "# vtk DataFile Version 3.0\n{title}\nASCII\nDATASET POLYDATA\nPOINTS {n} double\n");
    for p in positions {
        let _ = writeln!(s, "{:e} {:e} {:e}", p.x, p.y, p.z);
    }
    let _ = writeln!(s, "VERTICES {n} {}", 2 * n);
    for i in 0..n {
        let _ = writeln!(s, "1 {i}");
    }
    let _ = write!(s, "POINT_DATA {n}\nSCALARS radius double 1\nLOOKUP_TABLE default\n");
    for r in radii {
        let _ = writeln!(s, "{r:e}");
    }
    for a in extra {
        debug_assert_eq!(a.values.len(), a.components * n);
        if a.components == 3 {
            let _ = writeln!(s, "VECTORS {} double", a.name);
        } else {
            let _ = write!(s, "SCALARS {} double {}\nLOOKUP_TABLE default\n", a.name, a.components);
        }
        for chunk in a.values.chunks(a.components.max(1)) {
            let line: Vec<String> = chunk.iter().map(|v| format!("{v:e}")).collect();
            let _ = writeln!(s, "{}", line.join(" "));
        }
    }
    s
}
