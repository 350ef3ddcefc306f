//! VTK XML files for ParaView: PolyData snapshots of the spheres and their
//! bonds, and the `.pvd` collection that lists them as a time series.

use dem_core::{Particles, Vec3};
use serde::{Deserialize, Serialize};
use std::fmt::Write;

/// A VTK XML PolyData snapshot (`.vtp`, ASCII): one vertex per sphere with
/// point arrays `radius`, `velocity`, `angular_velocity`, `rotation` (each
/// sphere's rotation since the start as a rotation vector, axis times angle in
/// rad: its magnitude shows which spheres rolled or spun; only when the
/// orientations are tracked) and `bonded` (1 when the particle has at least
/// one neck), and one line cell per bond.
/// ParaView: Glyph filter, sphere, scale by `radius`.
pub fn vtp(p: &Particles, bonds: &[[u32; 2]]) -> String {
    let (pos, radii) = (&p.pos[..], &p.radius[..]);
    let rotation: Vec<Vec3> = p.orient.iter().map(|q| q.scaled_axis()).collect();
    let n = pos.len();
    let mut bonded = vec![0u8; n];
    for &[i, j] in bonds {
        bonded[i as usize] = 1;
        bonded[j as usize] = 1;
    }
    let mut s = String::with_capacity(160 * n + 32 * bonds.len() + 1024);
    s.push_str("<?xml version=\"1.0\"?>\n<VTKFile type=\"PolyData\" version=\"0.1\" byte_order=\"LittleEndian\">\n<PolyData>\n");
    let _ = writeln!(
        s,
        "<Piece NumberOfPoints=\"{n}\" NumberOfVerts=\"{n}\" NumberOfLines=\"{}\" NumberOfStrips=\"0\" NumberOfPolys=\"0\">",
        bonds.len()
    );
    s.push_str("<PointData Scalars=\"radius\" Vectors=\"velocity\">\n");
    s.push_str("<DataArray type=\"Float64\" Name=\"radius\" format=\"ascii\">\n");
    for r in radii {
        let _ = writeln!(s, "{r:e}");
    }
    s.push_str("</DataArray>\n");
    let mut arrays = vec![("velocity", &p.vel[..]), ("angular_velocity", &p.omega[..])];
    if rotation.len() == n {
        arrays.push(("rotation", &rotation[..]));
    }
    for (name, v) in arrays {
        let _ = writeln!(s, "<DataArray type=\"Float64\" Name=\"{name}\" NumberOfComponents=\"3\" format=\"ascii\">");
        for x in v {
            let _ = writeln!(s, "{:e} {:e} {:e}", x.x, x.y, x.z);
        }
        s.push_str("</DataArray>\n");
    }
    s.push_str("<DataArray type=\"UInt8\" Name=\"bonded\" format=\"ascii\">\n");
    for b in &bonded {
        let _ = writeln!(s, "{b}");
    }
    s.push_str("</DataArray>\n</PointData>\n<Points>\n<DataArray type=\"Float64\" NumberOfComponents=\"3\" format=\"ascii\">\n");
    for p in pos {
        let _ = writeln!(s, "{:e} {:e} {:e}", p.x, p.y, p.z);
    }
    s.push_str("</DataArray>\n</Points>\n<Verts>\n<DataArray type=\"Int64\" Name=\"connectivity\" format=\"ascii\">\n");
    for i in 0..n {
        let _ = writeln!(s, "{i}");
    }
    s.push_str("</DataArray>\n<DataArray type=\"Int64\" Name=\"offsets\" format=\"ascii\">\n");
    for i in 1..=n {
        let _ = writeln!(s, "{i}");
    }
    s.push_str("</DataArray>\n</Verts>\n<Lines>\n<DataArray type=\"Int64\" Name=\"connectivity\" format=\"ascii\">\n");
    for &[i, j] in bonds {
        let _ = writeln!(s, "{i} {j}");
    }
    s.push_str("</DataArray>\n<DataArray type=\"Int64\" Name=\"offsets\" format=\"ascii\">\n");
    for k in 1..=bonds.len() {
        let _ = writeln!(s, "{}", 2 * k);
    }
    s.push_str("</DataArray>\n</Lines>\n</Piece>\n</PolyData>\n</VTKFile>\n");
    s
}

/// One snapshot listed in the `.pvd` index.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Snapshot {
    /// Simulated time, s.
    pub t: f64,
    /// Path relative to the output directory.
    pub file: String,
}

/// A ParaView collection (`.pvd`) listing the snapshots as a time series.
/// Files of one kind (the same name before `_STEP.vtp`: the spheres'
/// `step`, a wall's own) form one part, numbered in order of first
/// appearance, so ParaView shows the spheres and each wall as blocks of one
/// time series.
pub fn pvd(snaps: &[Snapshot]) -> String {
    let mut s =
        String::from("<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">\n<Collection>\n");
    let mut kinds: Vec<&str> = Vec::new();
    for sn in snaps {
        let kind = sn.file.rsplit_once('_').map_or(&sn.file[..], |(k, _)| k);
        let part = kinds.iter().position(|k| *k == kind).unwrap_or_else(|| {
            kinds.push(kind);
            kinds.len() - 1
        });
        let _ = writeln!(
            s,
            "<DataSet timestep=\"{:e}\" group=\"\" part=\"{part}\" file=\"{}\"/>",
            sn.t, sn.file
        );
    }
    s.push_str("</Collection>\n</VTKFile>\n");
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn vtp_lists_points_and_bonds() {
        let pos = vec![
            Vec3::zeros(),
            Vec3::new(2.0, 0.0, 0.0),
            Vec3::new(4.0, 0.0, 0.0),
        ];
        let mut p = Particles::new(pos, vec![1.0; 3], 1700.0, dem_core::Inertia::Solid).unwrap();
        // Sphere 2 turned by 0.5 rad about z.
        p.orient[2] = nalgebra::UnitQuaternion::from_scaled_axis(Vec3::new(0.0, 0.0, 0.5));
        let s = vtp(&p, &[[0, 1]]);
        assert!(s.contains("NumberOfPoints=\"3\""));
        let rot = s
            .split("Name=\"rotation\" NumberOfComponents=\"3\" format=\"ascii\">\n")
            .nth(1)
            .unwrap();
        let rows: Vec<Vec<f64>> = rot
            .lines()
            .take(3)
            .map(|l| l.split(' ').map(|x| x.parse().unwrap()).collect())
            .collect();
        assert_eq!(rows[0], [0.0; 3]);
        // The rotation vector round-trips to 1e-15 rad (quaternion round-off).
        assert!(
            (rows[2][2] - 0.5).abs() < 1e-15 && rows[2][0] == 0.0,
            "{:?}",
            rows[2]
        );
        assert!(s.contains("NumberOfLines=\"1\""));
        assert!(s.contains("Name=\"bonded\" format=\"ascii\">\n1\n1\n0\n"));
        let p = pvd(&[Snapshot {
            t: 0.0,
            file: "vtk/a.vtp".into(),
        }]);
        assert!(p.contains("file=\"vtk/a.vtp\""));
    }
}
