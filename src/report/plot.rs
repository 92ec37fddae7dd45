//! # Plot helpers: SVG documents, charts with labelled axes, legends, number formats
//!
//! Charts are plotters' SVG backend rendered into a string (no bitmap backend, no font
//! files: text is SVG `<text>`, laid out by the browser; plotters only estimates its
//! width, [`legend_height`]). Every chart has a title and axis labels with their units
//! ([`Axes`]); a [`figure`] puts its legend in a strip below the plot, so that no legend
//! covers data, and [`clip`] cuts lines at the plot's edge.

use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

/// A figure's result: its SVG text, or why it could not be drawn.
pub type FigResult<T> = Result<T, Box<dyn std::error::Error + Send + Sync>>;

/// The drawing area of one SVG.
pub type Area<'a> = DrawingArea<SVGBackend<'a>, Shift>;
/// A 2D chart with f64 axes on an SVG.
pub type Chart<'a, 'b> =
    ChartContext<'a, SVGBackend<'b>, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

// One colour per meaning, the same in every figure: each EOS model has its own, and no
// other series uses it.
/// Measured data.
pub const DATA: RGBColor = RGBColor(0x22, 0x22, 0x22);
/// Global EOS (Luding).
pub const GLOBAL: RGBColor = RGBColor(0xd6, 0x27, 0x28);
/// Enskog (P4 only).
pub const ENSKOG: RGBColor = RGBColor(0x1f, 0x77, 0xb4);
/// Ideal gas.
pub const IDEAL: RGBColor = RGBColor(0x94, 0x67, 0xbd);
/// Theory lines.
pub const THEORY: RGBColor = RGBColor(0x2c, 0xa0, 0x2c);
/// Second measurement (density).
pub const SECOND: RGBColor = RGBColor(0xff, 0x7f, 0x0e);
/// Fit window shading.
pub const WINDOW: RGBColor = RGBColor(0xf2, 0xd3, 0x5b);
/// Another EOS model (Henderson, or a model without a colour of its own).
pub const OTHER_MODEL: RGBColor = RGBColor(0x8c, 0x56, 0x4b);
/// Frozen disks of the bed figure.
pub const FROZEN: RGBColor = RGBColor(0x00, 0x6d, 0x77);
/// Reference lines (close packing, zero).
pub const REFERENCE: RGBColor = RGBColor(0x99, 0x99, 0x99);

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

/// How a series is drawn, for its legend key.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Key {
    /// A solid line.
    Line(RGBColor),
    /// A dashed line.
    Dashed(RGBColor),
    /// A filled dot.
    Dot(RGBColor),
    /// A filled triangle.
    Triangle(RGBColor),
    /// A cross.
    Cross(RGBColor),
    /// A shaded band (a window).
    Band(RGBColor),
}

/// One line of a legend: its key and its text.
#[derive(Debug, Clone, PartialEq)]
pub struct Entry {
    /// How the series is drawn.
    pub key: Key,
    /// What it is.
    pub label: String,
}

impl Entry {
    /// An entry.
    pub fn new(key: Key, label: impl Into<String>) -> Self {
        Entry {
            key,
            label: label.into(),
        }
    }
}

/// Legend text size (px) and line height.
const LEGEND_FONT: u32 = 13;
const LEGEND_LINE: u32 = 20;
/// Width of a key and the gap after it and after an entry (px).
const KEY_W: i32 = 26;
const GAP: i32 = 8;
const ENTRY_GAP: i32 = 22;

/// Estimated width of `text` at the legend's size: about 0.58 em per character for a
/// sans-serif (the browser lays the text out; plotters has no font to measure with).
fn text_px(text: &str) -> i32 {
    (text.chars().count() as f64 * 0.58 * LEGEND_FONT as f64).ceil() as i32
}

/// Entries packed into lines `width` pixels wide: (line, x) of each, and the lines used.
fn pack(entries: &[Entry], width: u32) -> (Vec<(u32, i32)>, u32) {
    let (left, right) = (12, width as i32 - 12);
    let (mut line, mut x) = (0u32, left);
    let mut at = Vec::with_capacity(entries.len());
    for e in entries {
        let w = KEY_W + GAP + text_px(&e.label);
        if x > left && x + w > right {
            line += 1;
            x = left;
        }
        at.push((line, x));
        x += w + ENTRY_GAP;
    }
    (at, if entries.is_empty() { 0 } else { line + 1 })
}

/// Height of the legend strip of a figure `width` pixels wide.
pub fn legend_height(entries: &[Entry], width: u32) -> u32 {
    let (_, lines) = pack(entries, width);
    if lines == 0 {
        0
    } else {
        lines * LEGEND_LINE + 12
    }
}

/// Draw a legend key centred on the left of `(x, y)` (pixels of `area`).
fn draw_key(area: &Area, key: Key, x: i32, y: i32) -> FigResult<()> {
    match key {
        Key::Line(c) => area.draw(&PathElement::new(
            vec![(x, y), (x + KEY_W - 4, y)],
            c.stroke_width(2),
        ))?,
        Key::Dashed(c) => {
            for k in 0..3 {
                let x0 = x + 9 * k;
                area.draw(&PathElement::new(
                    vec![(x0, y), (x0 + 5, y)],
                    c.stroke_width(2),
                ))?;
            }
        }
        Key::Dot(c) => area.draw(&Circle::new((x + 11, y), 4, c.filled()))?,
        Key::Triangle(c) => area.draw(&TriangleMarker::new((x + 11, y), 5, c.filled()))?,
        Key::Cross(c) => area.draw(&Cross::new((x + 11, y), 4, c.stroke_width(2)))?,
        Key::Band(c) => area.draw(&Rectangle::new(
            [(x, y - 6), (x + KEY_W - 4, y + 6)],
            c.mix(0.5).filled(),
        ))?,
    }
    Ok(())
}

/// Draw the legend into its strip (below the plot: it never covers data).
fn draw_legend(area: &Area, entries: &[Entry]) -> FigResult<()> {
    let (at, _) = pack(entries, area.dim_in_pixel().0);
    let style = ("sans-serif", LEGEND_FONT)
        .into_font()
        .color(&BLACK)
        .pos(Pos::new(HPos::Left, VPos::Center));
    for (e, &(line, x)) in entries.iter().zip(&at) {
        let y = 6 + (line * LEGEND_LINE + LEGEND_LINE / 2) as i32;
        draw_key(area, e.key, x, y)?;
        area.draw_text(&e.label, &style, (x + KEY_W + GAP - 4, y))?;
    }
    Ok(())
}

/// An SVG figure: `draw` fills a plot area of `size` pixels, and the legend `entries`
/// go in a strip below it, so that no legend covers data.
pub fn figure(
    size: (u32, u32),
    entries: &[Entry],
    draw: impl FnOnce(&Area) -> FigResult<()>,
) -> FigResult<String> {
    let h = legend_height(entries, size.0);
    svg((size.0, size.1 + h), |root| {
        let (plot, strip) = root.split_vertically(size.1);
        draw(&plot)?;
        draw_legend(&strip, entries)
    })
}

/// The parts of a polyline inside the box `x` × `y`, cut where it crosses the box's edge.
/// plotters pins points outside a chart to its edge, which would draw a curve that leaves
/// the plot as a line along the border; non-finite points split the line too.
pub fn clip(points: &[(f64, f64)], x: (f64, f64), y: (f64, f64)) -> Vec<Vec<(f64, f64)>> {
    let mut out: Vec<Vec<(f64, f64)>> = Vec::new();
    let mut cur: Vec<(f64, f64)> = Vec::new();
    let finite = |p: &(f64, f64)| p.0.is_finite() && p.1.is_finite();
    for w in points.windows(2) {
        let (a, b) = (w[0], w[1]);
        let seg = if finite(&a) && finite(&b) {
            clip_segment(a, b, x, y)
        } else {
            None
        };
        match seg {
            Some((p, q)) => {
                let joins = cur.last().is_some_and(|l| *l == p);
                if !joins {
                    if cur.len() > 1 {
                        out.push(std::mem::take(&mut cur));
                    }
                    cur = vec![p];
                }
                cur.push(q);
                if q != b {
                    out.push(std::mem::take(&mut cur));
                }
            }
            None => {
                if cur.len() > 1 {
                    out.push(std::mem::take(&mut cur));
                }
                cur.clear();
            }
        }
    }
    if cur.len() > 1 {
        out.push(cur);
    }
    out
}

/// Liang–Barsky: the part of the segment `a`–`b` inside the box, if any.
fn clip_segment(
    a: (f64, f64),
    b: (f64, f64),
    x: (f64, f64),
    y: (f64, f64),
) -> Option<((f64, f64), (f64, f64))> {
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    for (p, q) in [
        (-dx, a.0 - x.0),
        (dx, x.1 - a.0),
        (-dy, a.1 - y.0),
        (dy, y.1 - a.1),
    ] {
        if p == 0.0 {
            if q < 0.0 {
                return None;
            }
        } else {
            let r = q / p;
            if p < 0.0 {
                t0 = t0.max(r);
            } else {
                t1 = t1.min(r);
            }
        }
    }
    if t0 > t1 {
        return None;
    }
    // The ends inside the box are kept exactly (t0 only grows from 0, t1 only shrinks
    // from 1), so that consecutive segments join.
    let at = |t: f64| (a.0 + t * dx, a.1 + t * dy);
    Some((
        if t0 <= 0.0 { a } else { at(t0) },
        if t1 >= 1.0 { b } else { at(t1) },
    ))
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
        let entries = [Entry::new(Key::Line(RED), "line")];
        let s = figure((300, 200), &entries, |root| {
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
            c.draw_series(LineSeries::new(vec![(0.0, 0.0), (1.0, 2.0)], RED))?;
            Ok(())
        })
        .unwrap();
        assert!(s.starts_with("<svg") && s.trim_end().ends_with("</svg>"));
        assert!(s.contains("height z (D)") && s.contains("area fraction ν (1)"));
        assert!(s.contains("t &lt;&amp;&gt;"), "text is escaped");
        assert!(
            s.contains(">\nline\n</text>") && s.contains("height=\"232\""),
            "{s}"
        );
    }

    #[test]
    fn legends_wrap_below_the_plot() {
        let long = |k| Entry::new(Key::Dot(RED), format!("entry {k} with a long label"));
        let entries: Vec<Entry> = (0..4).map(long).collect();
        // About 190 px each: two per line in 500 px, one per line in 250.
        assert_eq!(legend_height(&entries, 500), 2 * LEGEND_LINE + 12);
        assert_eq!(legend_height(&entries, 250), 4 * LEGEND_LINE + 12);
        assert_eq!(legend_height(&[], 500), 0);
    }

    #[test]
    fn lines_are_cut_at_the_edge_of_the_plot() {
        let b = ((0.0, 10.0), (0.0, 1.0));
        // Inside, out through the top, back in: two pieces, cut at y = 1.
        let pts = [(0.0, 0.5), (2.0, 0.5), (4.0, 1.5), (6.0, 0.5), (8.0, 0.5)];
        let parts = clip(&pts, b.0, b.1);
        assert_eq!(parts.len(), 2, "{parts:?}");
        assert_eq!(parts[0], vec![(0.0, 0.5), (2.0, 0.5), (3.0, 1.0)]);
        assert_eq!(parts[1], vec![(5.0, 1.0), (6.0, 0.5), (8.0, 0.5)]);
        // Wholly outside, and NaN gaps.
        assert!(clip(&[(0.0, 2.0), (5.0, 3.0)], b.0, b.1).is_empty());
        let gap = [
            (0.0, 0.1),
            (1.0, 0.2),
            (2.0, f64::NAN),
            (3.0, 0.2),
            (4.0, 0.3),
        ];
        assert_eq!(clip(&gap, b.0, b.1).len(), 2);
    }
}
