//! # Plot helpers: SVG documents, charts with labelled axes, legends, number formats
//!
//! Charts are plotters' SVG backend rendered into a string (no bitmap backend, no font
//! files: text is SVG `<text>`, laid out by the browser; plotters only estimates its
//! width for the legend boxes). Every chart has a title, axis labels with their units
//! ([`Axes`]) and a legend ([`legend`]).

use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;

/// A figure's result: its SVG text, or why it could not be drawn.
pub type FigResult<T> = Result<T, Box<dyn std::error::Error + Send + Sync>>;

/// The drawing area of one SVG.
pub type Area<'a> = DrawingArea<SVGBackend<'a>, Shift>;
/// A 2D chart with f64 axes on an SVG.
pub type Chart<'a, 'b> =
    ChartContext<'a, SVGBackend<'b>, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// Measured data.
pub const DATA: RGBColor = RGBColor(0x22, 0x22, 0x22);
/// Global EOS (Luding).
pub const GLOBAL: RGBColor = RGBColor(0xd6, 0x27, 0x28);
/// Enskog (P4 only).
pub const ENSKOG: RGBColor = RGBColor(0x1f, 0x77, 0xb4);
/// Ideal gas.
pub const IDEAL: RGBColor = RGBColor(0x8c, 0x8c, 0x8c);
/// Theory lines.
pub const THEORY: RGBColor = RGBColor(0x2c, 0xa0, 0x2c);
/// Second measurement (density).
pub const SECOND: RGBColor = RGBColor(0xff, 0x7f, 0x0e);
/// Fit window shading.
pub const WINDOW: RGBColor = RGBColor(0xf2, 0xd3, 0x5b);

/// Render an SVG of `size` pixels with `draw`.
pub fn svg(size: (u32, u32), draw: impl FnOnce(&Area) -> FigResult<()>) -> FigResult<String> {
    let mut buf = String::new();
    {
        let root = SVGBackend::with_string(&mut buf, size).into_drawing_area();
        root.fill(&WHITE)?;
        draw(&root)?;
        root.present()?;
    }
    Ok(buf)
}

/// A padded, non-degenerate range over the finite values (`(0, 1)` if none).
pub fn span(vals: impl IntoIterator<Item = f64>, include_zero: bool) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in vals.into_iter().filter(|v| v.is_finite()) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    if include_zero {
        lo = lo.min(0.0);
        hi = hi.max(0.0);
    }
    let w = hi - lo;
    let pad = if w > 0.0 {
        0.05 * w
    } else {
        0.5 * hi.abs().max(1e-300)
    };
    let lo = if include_zero && lo >= 0.0 {
        lo
    } else {
        lo - pad
    };
    (lo, hi + pad)
}

/// Axis labels in scientific notation (SI values).
pub fn sci(v: &f64) -> String {
    format!("{v:.2e}")
}

/// Plain axis labels, trimmed.
pub fn plain(v: &f64) -> String {
    let s = format!("{v:.3}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" {
        "0".into()
    } else {
        s.to_string()
    }
}

/// Axis labels and units of one chart.
pub struct Axes<'s> {
    /// Title drawn above the chart.
    pub title: &'s str,
    /// x range.
    pub x: (f64, f64),
    /// y range.
    pub y: (f64, f64),
    /// x label with its unit.
    pub x_desc: &'s str,
    /// y label with its unit.
    pub y_desc: &'s str,
    /// Scientific x tick labels.
    pub x_sci: bool,
    /// Scientific y tick labels.
    pub y_sci: bool,
}

/// A chart with a caption, a mesh and axis labels.
pub fn chart<'a, 'b>(root: &'a Area<'b>, ax: &Axes) -> FigResult<Chart<'a, 'b>> {
    let mut c = ChartBuilder::on(root)
        .caption(ax.title, ("sans-serif", 17))
        .margin(12)
        .x_label_area_size(48)
        .y_label_area_size(if ax.y_sci { 84 } else { 64 })
        .build_cartesian_2d(ax.x.0..ax.x.1, ax.y.0..ax.y.1)?;
    let fx = if ax.x_sci { sci } else { plain };
    let fy = if ax.y_sci { sci } else { plain };
    c.configure_mesh()
        .x_desc(ax.x_desc)
        .y_desc(ax.y_desc)
        .x_label_formatter(&fx)
        .y_label_formatter(&fy)
        .axis_desc_style(("sans-serif", 15))
        .label_style(("sans-serif", 12))
        .light_line_style(RGBColor(0xee, 0xee, 0xee))
        .draw()?;
    Ok(c)
}

/// Draw the legend box.
pub fn legend<'a, 'b: 'a>(c: &mut Chart<'a, 'b>, pos: SeriesLabelPosition) -> FigResult<()> {
    c.configure_series_labels()
        .position(pos)
        .background_style(WHITE.mix(0.85))
        .border_style(RGBColor(0xaa, 0xaa, 0xaa))
        .label_font(("sans-serif", 13))
        .draw()?;
    Ok(())
}

pub fn line_key(color: RGBColor) -> impl Fn((i32, i32)) -> PathElement<(i32, i32)> {
    move |(x, y)| PathElement::new(vec![(x, y), (x + 22, y)], color.stroke_width(2))
}

pub fn dot_key(color: RGBColor) -> impl Fn((i32, i32)) -> Circle<(i32, i32), i32> {
    move |(x, y)| Circle::new((x + 11, y), 4, color.filled())
}

/// `v ± e`, or `v` when the error is unknown.
pub fn pm(v: f64, e: f64, n: usize) -> String {
    if e.is_finite() {
        format!("{} ± {}", sig(v, n), sig(e, 2))
    } else {
        sig(v, n)
    }
}

/// `x` to `n` significant digits (`–` when not finite).
pub fn sig(x: f64, n: usize) -> String {
    if !x.is_finite() {
        return "–".into();
    }
    if x == 0.0 {
        return "0".into();
    }
    let e = x.abs().log10().floor() as i32;
    if (-4..6).contains(&e) {
        let d = (n as i32 - 1 - e).max(0) as usize;
        format!("{x:.d$}")
    } else {
        format!("{x:.p$e}", p = n.saturating_sub(1))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ranges_are_padded_and_never_degenerate() {
        assert_eq!(span([], false), (0.0, 1.0));
        let (a, b) = span([2.0, 2.0], false);
        assert!(a < 2.0 && b > 2.0);
        let (a, b) = span([1.0, 3.0, f64::NAN], true);
        assert!(a == 0.0 && b > 3.0);
        assert_eq!(sig(1.23456, 3), "1.23");
        assert_eq!(sig(-1.668e11, 4), "-1.668e11");
        assert_eq!(sig(f64::NAN, 3), "–");
        assert_eq!(plain(&2.5), "2.5");
    }

    #[test]
    fn an_svg_has_its_axis_labels_as_text() {
        let s = svg((300, 200), |root| {
            let mut c = chart(
                root,
                &Axes {
                    title: "t <&>",
                    x: (0.0, 1.0),
                    y: (0.0, 2.0),
                    x_desc: "height z (D)",
                    y_desc: "area fraction ν (1)",
                    x_sci: false,
                    y_sci: true,
                },
            )?;
            c.draw_series(LineSeries::new(vec![(0.0, 0.0), (1.0, 2.0)], RED))?
                .label("line")
                .legend(line_key(RED));
            legend(&mut c, SeriesLabelPosition::UpperLeft)
        })
        .unwrap();
        assert!(s.starts_with("<svg") && s.trim_end().ends_with("</svg>"));
        assert!(s.contains("height z (D)") && s.contains("area fraction ν (1)"));
        assert!(s.contains("t &lt;&amp;&gt;"), "text is escaped");
    }
}
