//! PNG plots: panels of curves (with optional 95 % bands) and of points
//! with error bars, drawn with plotters into memory and encoded as PNG, so
//! the same data give the same bytes. Text uses the font of
//! [`super::font`].

/// Width of a plot, pixels.
pub const PLOT_W: u32 = 1000;
/// Height of a plot, pixels.
pub const PLOT_H: u32 = 700;

/// The colours of the curves, in the order matplotlib's default cycle uses.
pub const BLUE: (u8, u8, u8) = (31, 119, 180);
/// Second colour.
pub const ORANGE: (u8, u8, u8) = (255, 127, 14);
/// Third colour.
pub const GREEN: (u8, u8, u8) = (44, 160, 44);
/// Fourth colour.
pub const RED: (u8, u8, u8) = (214, 39, 40);
/// Fifth colour.
pub const PURPLE: (u8, u8, u8) = (148, 103, 189);
/// Grey, for reference values.
pub const GREY: (u8, u8, u8) = (90, 90, 90);

/// A panel's margin, and the heights of its x and widths of its y labels,
/// pixels (with text).
const MARGIN: u32 = 15;
const X_LABELS: u32 = 40;
const Y_LABELS: u32 = 70;

/// One curve of a panel: legend, colour, values at the panel's `x`, and for
/// an ensemble the half-width of the band drawn around it (NaN where there
/// is none). A faint curve is drawn thin and pale, behind the others.
#[derive(Debug, Clone)]
pub struct Curve {
    /// Legend text.
    pub name: String,
    /// Colour.
    pub color: (u8, u8, u8),
    /// Values, one per `x`.
    pub y: Vec<f64>,
    /// Half-width of a band around `y`.
    pub band: Option<Vec<f64>>,
    /// Drawn pale and thin (a raw signal behind its filtered one).
    pub faint: bool,
}

impl Curve {
    /// A plain curve.
    pub fn new(name: impl Into<String>, color: (u8, u8, u8), y: Vec<f64>) -> Self {
        Self {
            name: name.into(),
            color,
            y,
            band: None,
            faint: false,
        }
    }
}

/// Points with vertical error bars (half-widths; NaN: none), drawn as
/// circles, or as hollow squares when `hollow` (reference values).
#[derive(Debug, Clone)]
pub struct Points {
    /// Legend text.
    pub name: String,
    /// Colour.
    pub color: (u8, u8, u8),
    /// (x, y, half-width of the error bar).
    pub xy: Vec<(f64, f64, f64)>,
    /// Hollow squares instead of filled circles.
    pub hollow: bool,
}

/// One panel: its axes, its curves over `x`, and its points.
#[derive(Debug, Clone, Default)]
pub struct Panel {
    /// x axis label.
    pub x_label: String,
    /// y axis label.
    pub y_label: String,
    /// x values of the curves (in the units of the label).
    pub x: Vec<f64>,
    /// Curves over `x`.
    pub curves: Vec<Curve>,
    /// Points with error bars.
    pub points: Vec<Points>,
}

/// The x and y ranges of a panel, the y range padded by 5 % and covering
/// every curve, band, point and error bar.
fn ranges(p: &Panel) -> ((f64, f64), (f64, f64)) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    let (mut xlo, mut xhi) = (f64::INFINITY, f64::NEG_INFINITY);
    let mut take = |x: f64, y: f64, w: f64| {
        let w = if w.is_finite() { w } else { 0.0 };
        if y.is_finite() && x.is_finite() {
            lo = lo.min(y - w);
            hi = hi.max(y + w);
        }
    };
    // Faint curves (a raw signal) are drawn within the others' range.
    for c in p.curves.iter().filter(|c| !c.faint) {
        for (k, &y) in c.y.iter().enumerate() {
            let w = c.band.as_ref().map_or(0.0, |b| b[k]);
            take(p.x.get(k).copied().unwrap_or(0.0), y, w);
        }
    }
    for pts in &p.points {
        for &(x, y, w) in &pts.xy {
            take(x, y, w);
            if x.is_finite() {
                xlo = xlo.min(x);
                xhi = xhi.max(x);
            }
        }
    }
    for &x in &p.x {
        if x.is_finite() {
            xlo = xlo.min(x);
            xhi = xhi.max(x);
        }
    }
    let y = if lo.is_finite() {
        let pad = ((hi - lo) * 0.05).max(1e-3);
        (lo - pad, hi + pad)
    } else {
        (0.0, 1.0)
    };
    let x = if !xlo.is_finite() {
        (0.0, 1.0)
    } else if p.points.is_empty() {
        // Curves over time start at their first x and end at their last.
        (xlo, xhi.max(xlo + 1e-12))
    } else {
        let pad = ((xhi - xlo) * 0.08).max(0.05);
        (xlo - pad, xhi + pad)
    };
    (x, y)
}

/// A PNG of `panels` on a grid of `rows` by `cols` (filled row by row), of
/// `w` by `h` pixels ([`PLOT_W`] by [`PLOT_H`] for two panels stacked).
/// Labels need a font ([`super::font`]); with `text = false` or no font
/// the curves are drawn without labels.
pub fn panels_png(
    panels: &[Panel],
    (rows, cols): (usize, usize),
    (w, h): (u32, u32),
    text: bool,
) -> Result<Vec<u8>, String> {
    use plotters::prelude::*;
    let text = text && super::font::ensure_font();
    let mut rgb = vec![0u8; (w * h * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut rgb, (w, h)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| e.to_string())?;
        let areas = root.split_evenly((rows.max(1), cols.max(1)));
        for (area, panel) in areas.iter().zip(panels) {
            let ((xlo, xhi), (lo, hi)) = ranges(panel);
            let mut b = ChartBuilder::on(area);
            b.margin(MARGIN);
            if text {
                b.x_label_area_size(X_LABELS).y_label_area_size(Y_LABELS);
            } else {
                b.x_label_area_size(5).y_label_area_size(5);
            }
            let mut chart = b
                .build_cartesian_2d(xlo..xhi, lo..hi)
                .map_err(|e| e.to_string())?;
            if text {
                let (fx, fy) = (tick_format(xhi - xlo), tick_format(hi - lo));
                chart
                    .configure_mesh()
                    .x_desc(panel.x_label.as_str())
                    .y_desc(panel.y_label.as_str())
                    .x_label_formatter(&fx)
                    .y_label_formatter(&fy)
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
            let x = &panel.x;
            let mut curves: Vec<&Curve> = panel.curves.iter().filter(|c| c.faint).collect();
            curves.extend(panel.curves.iter().filter(|c| !c.faint));
            for c in curves {
                let color = RGBColor(c.color.0, c.color.1, c.color.2);
                if let Some(band) = &c.band {
                    let w = |k: usize| if band[k].is_finite() { band[k] } else { 0.0 };
                    let upper = (0..c.y.len()).map(|k| (x[k], c.y[k] + w(k)));
                    let lower = (0..c.y.len()).rev().map(|k| (x[k], c.y[k] - w(k)));
                    chart
                        .draw_series(std::iter::once(Polygon::new(
                            upper.chain(lower).collect::<Vec<_>>(),
                            color.mix(0.2).filled(),
                        )))
                        .map_err(|e| e.to_string())?;
                }
                let style = if c.faint {
                    color.mix(0.15).stroke_width(1)
                } else {
                    color.stroke_width(2)
                };
                let clip = |y: f64| if c.faint { y.clamp(lo, hi) } else { y };
                let s = chart
                    .draw_series(LineSeries::new(
                        x.iter().copied().zip(c.y.iter().map(|&y| clip(y))),
                        style,
                    ))
                    .map_err(|e| e.to_string())?;
                if text {
                    s.label(c.name.as_str())
                        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], style));
                }
            }
            for pts in &panel.points {
                let color = RGBColor(pts.color.0, pts.color.1, pts.color.2);
                let bars = pts.xy.iter().filter(|p| p.2.is_finite() && p.2 > 0.0);
                chart
                    .draw_series(bars.map(|&(x, y, e)| {
                        ErrorBar::new_vertical(x, y - e, y, y + e, color.stroke_width(2), 10)
                    }))
                    .map_err(|e| e.to_string())?;
                // Hollow squares (reference values) or filled circles.
                let xy = pts.xy.iter().map(|&(x, y, _)| (x, y));
                let s = if pts.hollow {
                    let style = color.stroke_width(2);
                    chart
                        .draw_series(xy.map(|c| {
                            EmptyElement::at(c) + Rectangle::new([(-6, -6), (6, 6)], style)
                        }))
                        .map_err(|e| e.to_string())?
                        .label(pts.name.as_str())
                        .legend(move |(x, y)| {
                            Rectangle::new([(x + 5, y - 5), (x + 15, y + 5)], style)
                        })
                } else {
                    let style = color.filled();
                    chart
                        .draw_series(
                            xy.map(|c| EmptyElement::at(c) + Circle::new((0, 0), 5, style)),
                        )
                        .map_err(|e| e.to_string())?
                        .label(pts.name.as_str())
                        .legend(move |(x, y)| Circle::new((x + 10, y), 4, style))
                };
                let _ = s;
            }
            if text {
                chart
                    .configure_series_labels()
                    .background_style(WHITE.mix(0.8))
                    .border_style(BLACK)
                    .label_font(("sans-serif", 15))
                    .position(legend_corner(
                        panel,
                        (xlo, xhi),
                        (lo, hi),
                        area.dim_in_pixel(),
                    ))
                    .draw()
                    .map_err(|e| e.to_string())?;
            }
        }
        root.present().map_err(|e| e.to_string())?;
    }
    encode_png(&rgb, w, h)
}

/// The corner (or side) of the plot whose legend box covers the fewest
/// drawn values (curve samples, band edges, points and error-bar ends), the
/// lower right on a tie: a legend must not hide data, such as a study's
/// 100 % point.
/// The box's size is estimated from the entries and the longest label.
fn legend_corner(
    p: &Panel,
    (xlo, xhi): (f64, f64),
    (lo, hi): (f64, f64),
    (w, h): (u32, u32),
) -> plotters::chart::SeriesLabelPosition {
    use plotters::chart::SeriesLabelPosition as Pos;
    let entries = p.curves.len() + p.points.len();
    let longest = p
        .curves
        .iter()
        .map(|c| c.name.chars().count())
        .chain(p.points.iter().map(|q| q.name.chars().count()))
        .max()
        .unwrap_or(0);
    // The plot area: the panel without its margins and label areas.
    let (pw, ph) = (
        (f64::from(w) - f64::from(2 * MARGIN + Y_LABELS)).max(1.0),
        (f64::from(h) - f64::from(2 * MARGIN + X_LABELS)).max(1.0),
    );
    let bw = ((longest as f64 * 8.0 + 60.0) / pw).min(1.0);
    let bh = ((entries as f64 * 20.0 + 25.0) / ph).min(1.0);
    let (sx, sy) = (
        (xhi - xlo).max(f64::MIN_POSITIVE),
        (hi - lo).max(f64::MIN_POSITIVE),
    );
    let mut at: Vec<(f64, f64)> = Vec::new();
    for c in &p.curves {
        for (k, &y) in c.y.iter().enumerate() {
            let x = p.x.get(k).copied().unwrap_or(f64::NAN);
            let b = c.band.as_ref().map_or(0.0, |b| b[k]);
            let b = if b.is_finite() { b } else { 0.0 };
            at.extend([(x, y), (x, y - b), (x, y + b)]);
        }
    }
    for q in &p.points {
        for &(x, y, e) in &q.xy {
            let e = if e.is_finite() { e } else { 0.0 };
            at.extend([(x, y), (x, y - e), (x, y + e)]);
        }
    }
    // Vertical placement: 0 lower, 1 middle, 2 upper.
    let covered = |right: bool, level: u8| {
        let (v0, v1) = match level {
            0 => (0.0, bh),
            1 => (0.5 - 0.5 * bh, 0.5 + 0.5 * bh),
            _ => (1.0 - bh, 1.0),
        };
        at.iter()
            .filter(|(x, y)| {
                let (u, v) = ((x - xlo) / sx, (y - lo) / sy);
                let inx = if right { u >= 1.0 - bw } else { u <= bw };
                inx && (v0..=v1).contains(&v)
            })
            .count()
    };
    [
        (Pos::LowerRight, true, 0),
        (Pos::UpperRight, true, 2),
        (Pos::UpperLeft, false, 2),
        (Pos::LowerLeft, false, 0),
        (Pos::MiddleRight, true, 1),
        (Pos::MiddleLeft, false, 1),
    ]
    .into_iter()
    .min_by_key(|&(_, right, level)| covered(right, level))
    .map_or(Pos::LowerRight, |(pos, _, _)| pos)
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

    fn panel() -> Panel {
        let x: Vec<f64> = (0..50).map(|k| k as f64 / 49.0 * 2.0).collect();
        Panel {
            x_label: "t (ns)".into(),
            y_label: "c".into(),
            curves: vec![Curve::new("c", BLUE, x.iter().map(|t| 2.0 + t).collect())],
            points: vec![Points {
                name: "paper".into(),
                color: GREY,
                xy: vec![(1.0, 3.0, 0.1), (1.5, f64::NAN, f64::NAN)],
                hollow: true,
            }],
            x,
        }
    }

    #[test]
    fn the_legend_leaves_the_corners_that_hold_data() {
        use plotters::chart::SeriesLabelPosition as Pos;
        let pts = |xy: Vec<(f64, f64, f64)>| Points {
            name: "this study (mean, 95 % interval)".into(),
            color: BLUE,
            xy,
            hollow: false,
        };
        // A study's terminal c: high at 0 %, low at 100 %, as in Figure 8 b.
        let mut panel = Panel {
            points: vec![pts(vec![
                (0.0, 4.7, 0.03),
                (70.0, 3.1, 0.02),
                (100.0, 2.0, 0.004),
            ])],
            ..Panel::default()
        };
        let pos = |p: &Panel| {
            let (x, y) = ranges(p);
            legend_corner(p, x, y, (800, 550))
        };
        assert!(matches!(pos(&panel), Pos::UpperRight), "{:?}", pos(&panel));
        // Rising to the right: the lower right is free and is kept.
        panel.points = vec![pts(vec![
            (0.0, 2.0, 0.0),
            (70.0, 3.1, 0.0),
            (100.0, 4.7, 0.0),
        ])];
        assert!(matches!(pos(&panel), Pos::LowerRight), "{:?}", pos(&panel));
        // A falling curve leaves the upper right and the lower left free.
        let panel = Panel {
            x: (0..100).map(f64::from).collect(),
            curves: vec![Curve::new(
                "c",
                BLUE,
                (0..100).map(|k| 100.0 - f64::from(k)).collect(),
            )],
            ..Panel::default()
        };
        assert!(
            matches!(pos(&panel), Pos::UpperRight | Pos::LowerLeft),
            "{:?}",
            pos(&panel)
        );
    }

    #[test]
    fn plots_are_deterministic_pngs_with_and_without_text() {
        for text in [false, true] {
            let size = (PLOT_W, PLOT_H);
            let a = panels_png(&[panel(), panel()], (2, 1), size, text).unwrap();
            let b = panels_png(&[panel(), panel()], (2, 1), size, text).unwrap();
            assert_eq!(&a[..8], b"\x89PNG\r\n\x1a\n");
            assert_eq!(a, b);
        }
    }
}

/// A tick label formatter for an axis spanning `span`: as many decimals as
/// ticks about a tenth of the span apart need, no "-0", and powers of ten
/// where the values are too small or large to read as decimals.
fn tick_format(span: f64) -> impl Fn(&f64) -> String {
    let step = if span.is_finite() && span > 0.0 {
        span / 10.0
    } else {
        1.0
    };
    let decimals = (-step.log10().floor()).max(0.0) as usize;
    let scientific = !(1e-4..1e6).contains(&step);
    move |v: &f64| {
        let v = if v.abs() < step * 1e-6 { 0.0 } else { *v };
        if scientific && v != 0.0 {
            format!("{v:.1e}")
        } else {
            format!("{v:.decimals$}")
        }
    }
}

#[cfg(test)]
mod tick_tests {
    use super::tick_format;

    #[test]
    fn ticks_read_as_decimals_without_minus_zero() {
        let f = tick_format(0.25);
        assert_eq!(f(&-1e-18), "0.00");
        assert_eq!(f(&-0.05), "-0.05");
        let g = tick_format(700.0);
        assert_eq!(g(&100.0), "100");
        assert_eq!(tick_format(3e-18)(&1.5e-18), "1.5e-18");
    }
}
