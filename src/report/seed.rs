//! # The details section: every regression, where the beds freeze, the seed's figures
//!
//! After the figures: the `regressions` table in reduced and SI units, the density at the
//! mobility front per set ([`super::freeze`]), and the seed's quoted figures beside ours
//! (its `h0`, theory and measured slopes, and Fig. 8's frozen layers).

use super::data::{Inputs, RegRec};
use super::freeze::freeze_table;
use super::html::{esc, regression_table, simple_table, Section};
use super::plot::{pm, sig};
use super::ReportOptions;
use crate::eos::{Eos, Model};
use crate::theory::{Critical, NU_TH_DEFAULT};
use crate::units::SiScale;

/// The seed's quoted figures (A. E. Koser and P. V. Quinn, arXiv:1011.5213; `docs/theory.md`).
const SEED_H0: f64 = 26.8097;
const SEED_SLOPE_THEORY: f64 = -1.631e11;
const SEED_SLOPE_MEASURED: f64 = -1.668e11;
const SEED_PCT: f64 = 2.45;
pub(crate) const SEED_FIG8_LAYERS: f64 = 30.95;
/// The seed's Fig. 7 bed: m (kg), g (m/s²), D (m), mu.
const SEED_BED: (f64, f64, f64, f64) = (8.378e-9, 9.81, 2e-4, 40.0);

/// The details section; `zeta_seen` is the bed figure's run, layers and `T/T_c`.
pub(crate) fn details_section(
    inp: &Inputs,
    zeta_seen: Option<(String, f64, f64)>,
    opts: &ReportOptions,
) -> Section {
    let docs = opts.docs_href.trim_end_matches('/');
    let mut s = Section {
        id: "details".into(),
        title: "Details: every regression, where the beds freeze, the seed's figures".into(),
        ..Default::default()
    };
    match inp.regressions.missing() {
        Some(m) => s.notes.push(format!("No regression summary: {m}.")),
        None => {
            let mut rows: Vec<&RegRec> = inp.regressions.rows().iter().collect();
            rows.sort_by(|a, b| {
                (&a.set, &a.measure, &a.t_source).cmp(&(&b.set, &b.measure, &b.t_source))
            });
            s.extra
                .push_str("<h3>Regressions of ζ_f on T (table <code>regressions</code>)</h3>\n");
            s.extra.push_str(&regression_table(&rows));
        }
    }
    if let Some(t) = freeze_table(inp.frozen.rows(), inp.regressions.rows()) {
        s.extra.push_str(&t);
    }
    // The seed's figures beside ours.
    let (m, g, d, mu) = SEED_BED;
    let eos = Eos::with_model(Model::Luding);
    let (h0, slope_si, tc_j) = match (
        Critical::new(&eos, mu, NU_TH_DEFAULT),
        SiScale::new(m, g, d),
    ) {
        (Ok(c), Ok(u)) => (c.h0, c.slope_si(&u), c.tc_si(&u)),
        _ => (f64::NAN, f64::NAN, f64::NAN),
    };
    let e_seed = m * g * d;
    // A set at the seed's scales; the seed's procedure from the same settings as the count.
    let at_seed_scales = |measure: &str, src: &str, sid: Option<&str>| {
        inp.regressions.rows().iter().find(|r| {
            r.measure == measure
                && r.t_source == src
                && r.slope_si.0.is_finite()
                && sid.is_none_or(|s| r.settings_id == s)
                && (r.mu - mu).abs() < 1e-9 * mu
                && (r.energy_unit_j / e_seed - 1.0).abs() < 1e-6
        })
    };
    let mob = at_seed_scales("mobility", "fit", None);
    let seed_way = at_seed_scales("eq16", "kin", mob.map(|r| r.settings_id.as_str()));
    let cell = |r: Option<&RegRec>| match r {
        Some(r) => format!(
            "{} /J ({}% from our theory, + shallower, − steeper; set {})",
            pm(r.slope_si.0, r.slope_si.1, 4),
            sig(r.pct_diff, 3),
            esc(&r.set)
        ),
        None => "no set at the seed's scales (μ = 40, m g D = 1.644e-11 J) in this store".into(),
    };
    let fig8 = match &zeta_seen {
        Some((run, z, tr)) => format!(
            "{} layers (run {}, T = {} T_c)",
            sig(*z, 4),
            esc(run),
            sig(*tr, 3)
        ),
        None => "no bed figure".into(),
    };
    let rows = vec![
        vec![
            "h0".into(),
            format!("{SEED_H0}"),
            format!("{} (= (4/π) ν_th Z(ν_th))", sig(h0, 10)),
            "–".into(),
        ],
        vec![
            "theoretical slope dζ_f/dT (μ = 40, m g D = 1.644e-11 J)".into(),
            format!("{} /J", sig(SEED_SLOPE_THEORY, 4)),
            format!("{} /J (T_c = {} J)", sig(slope_si, 6), sig(tc_j, 6)),
            "–".into(),
        ],
        vec![
            "measured slope: frozen layers counted by mobility, against T_fit".into(),
            "–".into(),
            "–".into(),
            cell(mob),
        ],
        vec![
            "measured slope by the seed's procedure: Eq. 16 at T_fit, against T_kin (measure eq16)"
                .into(),
            format!(
                "{} /J ({SEED_PCT}% as printed, steeper than its theory; its two slopes give {}%)",
                sig(SEED_SLOPE_MEASURED, 4),
                sig(100.0 * (SEED_SLOPE_MEASURED / SEED_SLOPE_THEORY - 1.0), 3)
            ),
            "–".into(),
            cell(seed_way),
        ],
        vec![
            "frozen layers in Fig. 8".into(),
            format!("{SEED_FIG8_LAYERS}"),
            "–".into(),
            fig8,
        ],
    ];
    s.extra
        .push_str("<h3>The seed's figures beside ours</h3>\n");
    s.extra.push_str(&simple_table(
        &["quantity", "seed", "frostbed theory", "this store"],
        &rows,
    ));
    s.extra.push_str(&format!(
        "<p>The seed's measured slope comes from its Eq. 16 evaluated at a temperature \"calculated numerically in the simulation\" (its Sec. 4; we read it as T_fit, \
the fitted one, plotted against T_kin): it tests one temperature against the other, not where the bed freezes. The counted layers (mobility, density) are the test of ζ_f = μ (1 − T/T_c); see the regressions above.</p>\n\
<p>Why our h0 and slope differ from the seed's (its h0 integrates over density instead of height; its printed slope is ten times \
smaller than its own formula): <a href=\"{0}/theory.md\">docs/theory.md</a>, section “The seed's figures beside ours”.</p>\n\
<p>Accuracy against run time of the profile and EOS solvers: <a href=\"{0}/work-precision.md\">docs/work-precision.md</a> \
(in the frostbed repository).</p>\n",
        esc(docs)
    ));
    s
}
