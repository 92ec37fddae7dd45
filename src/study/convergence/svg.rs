//! The log-log plot of the study: RMS error of `T_fit/T_kin` against simulated time.

/// A minimal log-log SVG of the RMS error (1) against simulated time (`sqrt(D/g)`), one
/// point `(tau, rms)` per prefix.
pub(super) fn plot(pts: &[(f64, f64)]) -> String {
    let (w, h, m) = (560.0, 380.0, 60.0);
    let lx: Vec<f64> = pts.iter().map(|p| p.0.log10()).collect();
    let ly: Vec<f64> = pts.iter().map(|p| p.1.log10()).collect();
    let (x0, x1) = (
        lx.iter().cloned().fold(f64::INFINITY, f64::min).floor(),
        lx.iter().cloned().fold(f64::NEG_INFINITY, f64::max).ceil(),
    );
    let (y0, y1) = (
        (ly.iter().cloned().fold(f64::INFINITY, f64::min).min(-2.0)).floor(),
        ly.iter().cloned().fold(f64::NEG_INFINITY, f64::max).ceil(),
    );
    let px = |x: f64| m + (x - x0) / (x1 - x0).max(1e-9) * (w - 2.0 * m);
    let py = |y: f64| h - m - (y - y0) / (y1 - y0).max(1e-9) * (h - 2.0 * m);
    let mut s = format!("<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{w}\" height=\"{h}\" font-family=\"sans-serif\" font-size=\"12\">\n<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n");
    s += &format!("<line x1=\"{m}\" y1=\"{}\" x2=\"{}\" y2=\"{}\" stroke=\"black\"/><line x1=\"{m}\" y1=\"{m}\" x2=\"{m}\" y2=\"{}\" stroke=\"black\"/>\n", h - m, w - m, h - m, h - m);
    for e in (x0 as i32)..=(x1 as i32) {
        s += &format!(
            "<text x=\"{:.1}\" y=\"{:.1}\" text-anchor=\"middle\">1e{e}</text>\n",
            px(e as f64),
            h - m + 16.0
        );
    }
    for e in (y0 as i32)..=(y1 as i32) {
        s += &format!(
            "<text x=\"{:.1}\" y=\"{:.1}\" text-anchor=\"end\">1e{e}</text>\n",
            m - 6.0,
            py(e as f64) + 4.0
        );
    }
    s += &format!("<text x=\"{:.1}\" y=\"{:.1}\" text-anchor=\"middle\">simulated production time tau (sqrt(D/g))</text>\n", w / 2.0, h - 16.0);
    s += &format!("<text x=\"16\" y=\"{:.1}\" transform=\"rotate(-90 16 {:.1})\" text-anchor=\"middle\">RMS |T_fit/T_kin - 1|</text>\n", h / 2.0, h / 2.0);
    let one = py(-2.0);
    s += &format!("<line x1=\"{m}\" y1=\"{one:.1}\" x2=\"{}\" y2=\"{one:.1}\" stroke=\"gray\" stroke-dasharray=\"4 3\"/><text x=\"{}\" y=\"{:.1}\" text-anchor=\"end\" fill=\"gray\">1%</text>\n", w - m, w - m, one - 4.0);
    let path: Vec<String> = lx
        .iter()
        .zip(&ly)
        .map(|(x, y)| format!("{:.1},{:.1}", px(*x), py(*y)))
        .collect();
    s += &format!(
        "<polyline points=\"{}\" fill=\"none\" stroke=\"steelblue\" stroke-width=\"2\"/>\n",
        path.join(" ")
    );
    for (x, y) in lx.iter().zip(&ly) {
        s += &format!(
            "<circle cx=\"{:.1}\" cy=\"{:.1}\" r=\"4\" fill=\"steelblue\"/>\n",
            px(*x),
            py(*y)
        );
    }
    s += "</svg>\n";
    s
}
