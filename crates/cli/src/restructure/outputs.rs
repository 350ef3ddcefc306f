//! Output formats of `soot restructure`: the time series, the VTK XML
//! snapshots and their `.pvd` index, and the PNG plot. Pure functions from
//! data to bytes (the caller writes them atomically), so the same state
//! always gives the same bytes.

use dem_core::{Particles, Vec3};
use serde::{Deserialize, Serialize};
use std::fmt::Write;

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

/// One row of `timeseries.csv`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Row {
    /// Simulated time, s.
    pub t: f64,
    /// Morphology at `t`.
    pub morph: Morph,
    /// Translational plus rotational kinetic energy, J.
    pub kinetic_energy: f64,
    /// Bonds (necks).
    pub bonds: usize,
    /// Unbonded pairs in contact (holding friction history).
    pub contacts: usize,
}

/// Header of `timeseries.csv`.
pub const TIMESERIES_HEADER: &str = "t,coordination_number,convexity_3d,convexity_2d,radius_of_gyration,kinetic_energy,bonds,contacts";

/// `timeseries.csv`: the header and one line per row, shortest round-trip floats.
pub fn timeseries_csv(rows: &[Row]) -> String {
    let mut s = String::with_capacity(96 * (rows.len() + 1));
    s.push_str(TIMESERIES_HEADER);
    s.push('\n');
    for r in rows {
        let m = &r.morph;
        let _ = writeln!(
            s,
            "{:e},{},{},{},{:e},{:e},{},{}",
            r.t,
            m.coordination_number,
            m.convexity_3d,
            m.convexity_2d,
            m.radius_of_gyration,
            r.kinetic_energy,
            r.bonds,
            r.contacts
        );
    }
    s
}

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
pub fn pvd(snaps: &[Snapshot]) -> String {
    let mut s =
        String::from("<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">\n<Collection>\n");
    for sn in snaps {
        let _ = writeln!(
            s,
            "<DataSet timestep=\"{:e}\" group=\"\" part=\"0\" file=\"{}\"/>",
            sn.t, sn.file
        );
    }
    s.push_str("</Collection>\n</VTKFile>\n");
    s
}

/// Plot size, pixels.
const PLOT_W: u32 = 1000;
const PLOT_H: u32 = 700;

/// One curve of a plot: legend, colour, values, and for an ensemble the
/// half-width of the band drawn around it (NaN where there is none).
struct Curve {
    name: &'static str,
    color: (u8, u8, u8),
    y: Vec<f64>,
    band: Option<Vec<f64>>,
}

const BLUE: (u8, u8, u8) = (31, 119, 180);
const ORANGE: (u8, u8, u8) = (255, 127, 14);
const GREEN: (u8, u8, u8) = (44, 160, 44);
const CONV_2D: &str = "2D convexity (mean of xy, xz, yz)";

/// PNG of the coordination number (top) and the 3D and 2D convexity
/// (bottom) against time in ns. Labels need a font (see [`crate::font`]);
/// with `text = false` or no font the curves are drawn without labels.
pub fn plot_png(rows: &[Row], text: bool) -> Result<Vec<u8>, String> {
    let t: Vec<f64> = rows.iter().map(|r| r.t).collect();
    let curve = |name, color, f: fn(&Row) -> f64| Curve {
        name,
        color,
        y: rows.iter().map(f).collect(),
        band: None,
    };
    plot_curves_png(
        &t,
        [
            (
                "coordination number",
                vec![curve("coordination number", BLUE, |r| {
                    r.morph.coordination_number
                })],
            ),
            (
                "convexity",
                vec![
                    curve("3D convexity", ORANGE, |r| r.morph.convexity_3d),
                    curve(CONV_2D, GREEN, |r| r.morph.convexity_2d),
                ],
            ),
        ],
        text,
    )
}

/// [`plot_png`] for an ensemble: the members' mean at each sample time `t`
/// (s) with its 95 % interval as a band; `stats` holds the coordination
/// number, 3D and 2D convexity in that order.
pub fn plot_ensemble_png(
    t: &[f64],
    stats: &[Vec<analysis::Summary>],
    text: bool,
) -> Result<Vec<u8>, String> {
    let curve = |name, color, k: usize| Curve {
        name,
        color,
        y: stats[k].iter().map(|s| s.mean).collect(),
        band: Some(stats[k].iter().map(|s| s.ci95_half_width).collect()),
    };
    plot_curves_png(
        t,
        [
            (
                "coordination number",
                vec![curve("coordination number (mean, 95 % band)", BLUE, 0)],
            ),
            (
                "convexity",
                vec![curve("3D convexity", ORANGE, 1), curve(CONV_2D, GREEN, 2)],
            ),
        ],
        text,
    )
}

/// Two panels of curves against `t` (s, drawn in ns), each with its y label.
fn plot_curves_png(
    t: &[f64],
    panels: [(&str, Vec<Curve>); 2],
    text: bool,
) -> Result<Vec<u8>, String> {
    use plotters::prelude::*;
    let text = text && crate::font::ensure_font();
    let mut rgb = vec![0u8; (PLOT_W * PLOT_H * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut rgb, (PLOT_W, PLOT_H)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| e.to_string())?;
        let (top, bottom) = root.split_vertically(PLOT_H / 2);
        let t_ns: Vec<f64> = t.iter().map(|t| t * 1e9).collect();
        let t_max = t_ns.last().copied().unwrap_or(0.0).max(1e-12);
        // The y range covers every curve and band, padded by 5 %.
        let range = |curves: &[Curve]| {
            let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
            for c in curves {
                for (k, &y) in c.y.iter().enumerate() {
                    let w = c.band.as_ref().map_or(0.0, |b| b[k]);
                    let w = if w.is_finite() { w } else { 0.0 };
                    if y.is_finite() {
                        lo = lo.min(y - w);
                        hi = hi.max(y + w);
                    }
                }
            }
            if !lo.is_finite() {
                return (0.0, 1.0);
            }
            let pad = ((hi - lo) * 0.05).max(1e-3);
            (lo - pad, hi + pad)
        };
        for (area, (ylabel, curves)) in [&top, &bottom].into_iter().zip(panels) {
            let (lo, hi) = range(&curves);
            let mut b = ChartBuilder::on(area);
            b.margin(15);
            if text {
                b.x_label_area_size(40).y_label_area_size(70);
            } else {
                b.x_label_area_size(5).y_label_area_size(5);
            }
            let mut chart = b
                .build_cartesian_2d(0.0..t_max, lo..hi)
                .map_err(|e| e.to_string())?;
            if text {
                chart
                    .configure_mesh()
                    .x_desc("t (ns)")
                    .y_desc(ylabel)
                    .label_style(("sans-serif", 16))
                    .draw()
                    .map_err(|e| e.to_string())?;
            } else {
                chart
                    .configure_mesh()
                    .x_labels(0)
                    .y_labels(0)
                    .disable_x_mesh()
                    .disable_y_mesh()
                    .draw()
                    .map_err(|e| e.to_string())?;
            }
            for c in curves {
                let color = RGBColor(c.color.0, c.color.1, c.color.2);
                if let Some(band) = &c.band {
                    let w = |k: usize| if band[k].is_finite() { band[k] } else { 0.0 };
                    let upper = (0..c.y.len()).map(|k| (t_ns[k], c.y[k] + w(k)));
                    let lower = (0..c.y.len()).rev().map(|k| (t_ns[k], c.y[k] - w(k)));
                    chart
                        .draw_series(std::iter::once(Polygon::new(
                            upper.chain(lower).collect::<Vec<_>>(),
                            color.mix(0.2).filled(),
                        )))
                        .map_err(|e| e.to_string())?;
                }
                let s = chart
                    .draw_series(LineSeries::new(
                        t_ns.iter().copied().zip(c.y),
                        color.stroke_width(2),
                    ))
                    .map_err(|e| e.to_string())?;
                if text {
                    s.label(c.name).legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
                    });
                }
            }
            if text {
                chart
                    .configure_series_labels()
                    .background_style(WHITE.mix(0.8))
                    .border_style(BLACK)
                    .label_font(("sans-serif", 15))
                    .position(SeriesLabelPosition::LowerRight)
                    .draw()
                    .map_err(|e| e.to_string())?;
            }
        }
        root.present().map_err(|e| e.to_string())?;
    }
    encode_png(&rgb, PLOT_W, PLOT_H)
}

fn encode_png(rgb: &[u8], w: u32, h: u32) -> Result<Vec<u8>, String> {
    use image::ImageEncoder;
    let mut out = Vec::new();
    image::codecs::png::PngEncoder::new(&mut out)
        .write_image(rgb, w, h, image::ColorType::Rgb8)
        .map_err(|e| e.to_string())?;
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rows() -> Vec<Row> {
        (0..50)
            .map(|k| {
                let x = k as f64 / 49.0;
                Row {
                    t: x * 2e-9,
                    morph: Morph {
                        coordination_number: 2.0 + 2.0 * x,
                        convexity_3d: 0.2 + 0.1 * x,
                        convexity_2d: 0.5 + 0.2 * x,
                        radius_of_gyration: 1e-7,
                    },
                    kinetic_energy: 1e-18,
                    bonds: 3,
                    contacts: k,
                }
            })
            .collect()
    }

    #[test]
    fn timeseries_has_the_documented_header() {
        let s = timeseries_csv(&rows());
        let mut lines = s.lines();
        assert_eq!(lines.next().unwrap(), TIMESERIES_HEADER);
        assert_eq!(lines.count(), 50);
    }

    #[test]
    fn plot_is_a_deterministic_png_with_and_without_text() {
        for text in [false, true] {
            let a = plot_png(&rows(), text).unwrap();
            let b = plot_png(&rows(), text).unwrap();
            assert_eq!(&a[..8], b"\x89PNG\r\n\x1a\n");
            assert_eq!(a, b);
        }
    }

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
