//! # The report page: summary first, then the figures, provenance last
//!
//! One self-contained `index.html` (inline CSS, no external resources) that references
//! the figures as `<img src="fig-….svg">`. Its order answers first: a title line, the
//! summary panel (`<section id="summary">`, [`super::summary`]), the sections of figures,
//! and the provenance (settings ids, versions, the store) in a collapsed `<details>`.
//!
//! An inline script writes, after the `load` event, into
//! `<p id="image-check" data-loaded="k" data-total="n" data-summary-top="y"
//! data-viewport-width="w">`: how many of its images decoded (`naturalWidth > 0`), and
//! where the summary panel starts (px from the top of the page) in a window `w` px wide.
//! A headless browser's `--dump-dom` shows them (`.ci/report-check.sh`).

use std::fmt::Write;

use super::data::{RegRec, SettingsShown};
use super::plot::sig;

/// Escape text for HTML.
pub fn esc(s: &str) -> String {
    let mut o = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => o.push_str("&amp;"),
            '<' => o.push_str("&lt;"),
            '>' => o.push_str("&gt;"),
            '"' => o.push_str("&quot;"),
            '\'' => o.push_str("&#39;"),
            c => o.push(c),
        }
    }
    o
}

/// One figure of a section.
#[derive(Debug, Clone)]
pub struct Fig {
    /// File name beside `index.html`.
    pub file: String,
    /// Alternative text.
    pub alt: String,
    /// Caption (HTML).
    pub caption: String,
}

/// One section of the page.
#[derive(Debug, Clone, Default)]
pub struct Section {
    /// Anchor id.
    pub id: String,
    /// Heading.
    pub title: String,
    /// Introduction (HTML).
    pub intro: String,
    /// Figures.
    pub figures: Vec<Fig>,
    /// More figures, in a collapsed block after the others.
    pub more_figures: Vec<Fig>,
    /// Notes: why something is not shown (plain text).
    pub notes: Vec<String>,
    /// More HTML after the figures (tables).
    pub extra: String,
}

const STYLE: &str = "body{font-family:sans-serif;max-width:1100px;margin:1.2em auto;padding:0 1em;color:#222;line-height:1.4}\
h1{font-size:1.5em;margin:.2em 0}h2{font-size:1.25em;border-bottom:1px solid #ccc;padding-bottom:.2em;margin-top:2em}\
p.lede{margin:.2em 0 .8em;color:#444}\
section.panel{border:1px solid #bbb;border-radius:4px;padding:.2em 1em .6em;background:#fafcff}section.panel h2{margin-top:.4em}\
figure{display:inline-block;margin:.6em;vertical-align:top;max-width:100%}figure img{max-width:100%;height:auto;border:1px solid #ddd}\
figcaption{font-size:.9em;color:#444;max-width:760px}.note{background:#fff6d6;border-left:4px solid #e0b000;padding:.4em .7em;margin:.5em 0}\
table{border-collapse:collapse;font-size:.9em;margin:.6em 0}td,th{border:1px solid #ccc;padding:.25em .5em;text-align:right;vertical-align:top}\
th{background:#f3f3f3}td.l,th.l{text-align:left}code{background:#f3f3f3;padding:0 .2em}\
table.summary td code{word-break:break-all;background:none}.d{color:#555;font-size:.92em}\
ul.criteria{padding-left:1.2em;margin:.4em 0}ul.criteria li{margin:.25em 0}\
.verdict{display:inline-block;min-width:5.5em;text-align:center;font-weight:bold;border-radius:3px;padding:0 .3em;margin-right:.3em}\
.holds{background:#d7f0d7;color:#185c18}.fails{background:#f7d4d4;color:#8a1c1c}.untested{background:#e8e8e8;color:#444}\
details{margin:.6em 0}summary{cursor:pointer;font-weight:bold}";

const IMAGE_CHECK: &str = r#"<p id="image-check" hidden></p>
<script>
window.addEventListener('load', function () {
  var imgs = Array.prototype.slice.call(document.images);
  var ok = imgs.filter(function (i) { return i.complete && i.naturalWidth > 0; }).length;
  var p = document.getElementById('image-check');
  p.setAttribute('data-loaded', String(ok));
  p.setAttribute('data-total', String(imgs.length));
  var panel = document.getElementById('summary');
  if (panel) {
    p.setAttribute('data-summary-top', String(Math.round(panel.getBoundingClientRect().top + window.scrollY)));
  }
  p.setAttribute('data-viewport-width', String(window.innerWidth));
  p.textContent = 'images loaded: ' + ok + ' of ' + imgs.length;
});
</script>"#;

/// One section as HTML.
fn section_html(h: &mut String, s: &Section, class: &str) {
    let _ = write!(
        h,
        "<section id=\"{}\"{class}>\n<h2>{}</h2>\n",
        esc(&s.id),
        esc(&s.title)
    );
    if !s.intro.is_empty() {
        let _ = writeln!(h, "<p>{}</p>", s.intro);
    }
    for n in &s.notes {
        let _ = writeln!(h, "<p class=\"note\">{}</p>", esc(n));
    }
    let fig = |h: &mut String, f: &Fig| {
        let _ = writeln!(
            h,
            "<figure><img src=\"{}\" alt=\"{}\"><figcaption>{}</figcaption></figure>",
            esc(&f.file),
            esc(&f.alt),
            f.caption
        );
    };
    for f in &s.figures {
        fig(h, f);
    }
    if !s.more_figures.is_empty() {
        let _ = writeln!(
            h,
            "<details><summary>{} more figure(s) of this kind</summary>",
            s.more_figures.len()
        );
        for f in &s.more_figures {
            fig(h, f);
        }
        h.push_str("</details>\n");
    }
    h.push_str(&s.extra);
    h.push_str("</section>\n");
}

/// The whole page: `lede` (HTML, one line under the title), the summary panel, the
/// sections, and the provenance of the store, build and settings shown.
pub fn page(
    store: &str,
    version: &str,
    lede: &str,
    settings: &[SettingsShown],
    summary: &Section,
    sections: &[Section],
) -> String {
    let mut h = String::new();
    let _ = write!(
        h,
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>frostbed report</title>\n<style>{STYLE}</style>\n</head>\n<body>\n<h1>frostbed report</h1>\n<p class=\"lede\">{lede}</p>\n"
    );
    section_html(&mut h, summary, " class=\"panel\"");
    h.push_str("<p>Figures: ");
    let links: Vec<String> = sections
        .iter()
        .map(|s| format!("<a href=\"#{}\">{}</a>", esc(&s.id), esc(&s.title)))
        .chain(std::iter::once(
            "<a href=\"#provenance\">provenance</a>".to_string(),
        ))
        .collect();
    h.push_str(&links.join(" · "));
    h.push_str("</p>\n");
    for s in sections {
        section_html(&mut h, s, "");
    }
    let _ = writeln!(
        h,
        "<details id=\"provenance\"><summary>Provenance: the store, the build, the settings ids shown</summary>\n<p>Store <code>{}</code>; this page written by frostbed {} (the catalog's <code>engine_code</code> names the engine of each simulation).</p>",
        esc(store),
        esc(version)
    );
    h.push_str(&settings_table(settings));
    h.push_str("</details>\n");
    h.push_str(IMAGE_CHECK);
    h.push_str("\n</body>\n</html>\n");
    h
}

fn settings_table(settings: &[SettingsShown]) -> String {
    if settings.is_empty() {
        return "<p class=\"note\">No stage table with settings ids in this store.</p>\n".into();
    }
    let mut h = String::from(
        "<table><tr><th class=\"l\">table</th><th class=\"l\">for</th><th class=\"l\">settings id shown</th><th>rows</th><th>ids in the table</th></tr>\n",
    );
    for s in settings {
        let _ = writeln!(
            h,
            "<tr><td class=\"l\">{}</td><td class=\"l\">{}</td><td class=\"l\"><code>{}</code></td><td>{}</td><td>{}</td></tr>",
            esc(&s.table),
            esc(&s.scope),
            esc(&s.id),
            s.rows,
            s.ids_present
        );
    }
    h.push_str("</table>\n");
    if settings.iter().any(|s| s.ids_present > 1) {
        h.push_str("<p class=\"note\">Some tables hold results of several settings; the ones shown are those the pipeline's run asked for (<code>frostbed run</code>), else those with the most rows. Choose others with <code>frostbed report --settings ID</code>.</p>\n");
    }
    h
}

fn pm(v: (f64, f64), n: usize) -> String {
    super::plot::pm(v.0, v.1, n)
}

/// The regressions as a table: reduced and SI.
pub fn regression_table(rows: &[&RegRec]) -> String {
    let mut h = String::from(
        "<table><tr><th class=\"l\">set</th><th class=\"l\">measure</th><th class=\"l\">T source</th><th>n</th>\
<th>slope (1/(m g D))</th><th>theory slope −μ/T_c</th><th>% difference</th><th>T_c theory (m g D)</th><th>T_c estimate −a/b (m g D)</th>\
<th>slope (1/J)</th><th>theory slope (1/J)</th><th>T_c theory (J)</th><th>T_c estimate (J)</th></tr>\n",
    );
    let mut few = false;
    for r in rows {
        // A line through fewer than three runs has no error: no result to show.
        let line = |v: String| {
            if r.n < 3.0 {
                "–".to_string()
            } else {
                v
            }
        };
        few |= r.n < 3.0;
        let _ = writeln!(
            h,
            "<tr><td class=\"l\">{}</td><td class=\"l\">{}</td><td class=\"l\">{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>",
            esc(&r.set),
            esc(&r.measure),
            esc(&r.t_source),
            r.n,
            line(pm(r.slope, 4)),
            sig(r.slope_theory, 4),
            line(sig(r.pct_diff, 3)),
            sig(r.tc, 5),
            line(pm(r.tc_est, 4)),
            line(pm(r.slope_si, 4)),
            sig(r.slope_theory_si, 4),
            sig(r.tc_j, 4),
            line(pm(r.tc_est_j, 4)),
        );
    }
    h.push_str("</table>\n");
    if few {
        h.push_str(
            "<p>Rows with fewer than 3 runs below T_c (n) show no line: through two points a \
             line has no error, and its slope says nothing.</p>\n",
        );
    }
    h
}

/// A simple table of text cells (already HTML) with a header row.
pub fn simple_table(header: &[&str], rows: &[Vec<String>]) -> String {
    let mut h = String::from("<table><tr>");
    for (i, c) in header.iter().enumerate() {
        let cls = if i == 0 { " class=\"l\"" } else { "" };
        let _ = write!(h, "<th{cls}>{c}</th>");
    }
    h.push_str("</tr>\n");
    for r in rows {
        h.push_str("<tr>");
        for (i, c) in r.iter().enumerate() {
            let cls = if i == 0 { " class=\"l\"" } else { "" };
            let _ = write!(h, "<td{cls}>{c}</td>");
        }
        h.push_str("</tr>\n");
    }
    h.push_str("</table>\n");
    h
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn page_escapes_and_carries_the_image_check() {
        let s = Section {
            id: "a".into(),
            title: "A <b>".into(),
            notes: vec!["missing & empty".into()],
            figures: vec![Fig {
                file: "fig-a.svg".into(),
                alt: "alt".into(),
                caption: "cap".into(),
            }],
            ..Default::default()
        };
        let summary = Section {
            id: "summary".into(),
            title: "Summary".into(),
            extra: "<table></table>".into(),
            ..Default::default()
        };
        let p = page("/data/<s>", "0.1.0", "lede", &[], &summary, &[s]);
        assert!(p.contains("A &lt;b&gt;") && p.contains("missing &amp; empty"));
        assert!(p.contains("<img src=\"fig-a.svg\""));
        assert!(p.contains("id=\"image-check\"") && p.contains("naturalWidth"));
        assert!(p.contains("/data/&lt;s&gt;"));
        // The summary panel comes before every section, the provenance after them.
        let at = |t: &str| p.find(t).unwrap_or_else(|| panic!("no {t}"));
        assert!(at("<section id=\"summary\" class=\"panel\">") < at("<section id=\"a\">"));
        assert!(at("<section id=\"a\">") < at("<details id=\"provenance\">"));
        assert!(p.contains("data-summary-top"));
    }

    #[test]
    fn a_regression_through_two_runs_shows_no_line() {
        let r = |n: f64| RegRec {
            set: "s".into(),
            settings_id: "i".into(),
            measure: "eq16".into(),
            t_source: "kin".into(),
            n,
            mu: 40.0,
            tc: 2.68,
            slope: (29.36, f64::NAN),
            intercept: 1.0,
            tc_est: (0.6958, f64::NAN),
            slope_theory: -14.9,
            pct_diff: 296.0,
            energy_unit_j: 1.0,
            slope_si: (29.36, f64::NAN),
            slope_theory_si: -14.9,
            tc_j: 2.68,
            tc_est_j: (0.6958, f64::NAN),
        };
        let (two, three) = (r(2.0), r(3.0));
        let t = regression_table(&[&two]);
        assert!(!t.contains("29.36") && !t.contains("296") && t.contains("show no line"));
        let t = regression_table(&[&three]);
        assert!(t.contains("29.36") && !t.contains("show no line"));
    }
}
