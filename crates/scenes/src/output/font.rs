//! The font of the plot labels: DejaVu Sans, shipped with the program
//! (`crates/scenes/assets/DejaVuSans.ttf`, under the Bitstream Vera
//! licence of `assets/DejaVuSans.LICENSE`), so that every machine draws
//! labelled axes, and the same plot is the same bytes on every machine.
//! Registered with plotters once per process; shared by the `soot` plots
//! and the `work_precision` example.

/// DejaVu Sans 2.37 (Book), 760 kB.
pub static DEJAVU_SANS: &[u8] = include_bytes!("../../assets/DejaVuSans.ttf");

/// Register the shipped font as plotters' "sans-serif" once per process;
/// false only if plotters refuses it (it does not: a test says so).
pub fn ensure_font() -> bool {
    use std::sync::OnceLock;
    static LOADED: OnceLock<bool> = OnceLock::new();
    *LOADED.get_or_init(|| {
        plotters::style::register_font(
            "sans-serif",
            plotters::style::FontStyle::Normal,
            DEJAVU_SANS,
        )
        .is_ok()
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::output::plot::{panels_png, Curve, Panel, BLUE, PLOT_H, PLOT_W};

    /// Columns left of x = 60 px holding dark pixels above y = 600 px (the
    /// x axis is below it): glyphs of the y labels fill many; an unlabelled
    /// plot's y axis (at x = 20) one or two.
    fn dark_columns(png: &[u8]) -> usize {
        let img = image::load_from_memory_with_format(png, image::ImageFormat::Png)
            .expect("a PNG")
            .to_rgb8();
        (0..60)
            .filter(|&x| (0..600).any(|y| img.get_pixel(x, y).0.iter().all(|&c| c < 100)))
            .count()
    }

    /// The labels are drawn whatever fonts the machine has: the shipped one
    /// is registered, and the label strip holds glyphs.
    #[test]
    fn plots_carry_their_labels_without_a_system_font() {
        assert!(ensure_font());
        let x: Vec<f64> = (0..20).map(f64::from).collect();
        let panel = Panel {
            x_label: "t (ns)".into(),
            y_label: "coordination number".into(),
            curves: vec![Curve::new("c", BLUE, x.iter().map(|v| v * 0.1).collect())],
            points: Vec::new(),
            x,
        };
        let png = |text| {
            panels_png(std::slice::from_ref(&panel), (1, 1), (PLOT_W, PLOT_H), text).unwrap()
        };
        let (with, without) = (dark_columns(&png(true)), dark_columns(&png(false)));
        assert!(
            with >= 10 && without <= 2,
            "dark columns: {with} labelled, {without} not"
        );
    }
}
