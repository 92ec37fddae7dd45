//! # The summary panel: the study's answers per parameter set, and the seed's criteria
//!
//! The first thing on the page. [`summarize`] turns the stage tables into a typed
//! [`Summary`]: per parameter set ([`SetSummary`]) the number of runs, the theory `T_c`,
//! the slopes of `zeta_f` against `T` by the seed's procedure (`eq16` against `T_kin`) and
//! by the counted layers (mobility and density against `T_fit`), each with its difference
//! from `-mu/T_c` in per cent and in standard errors and its `T_c` estimate `-a/b`, and the
//! range of `T_fit/T_kin`; then one [`Criterion`] per claim of the seed, each saying
//! whether it holds here (the seed's Sec. 4 and Figs. 1 and 7; what each means:
//! `docs/reproduce-koser-quinn.md`).
//!
//! Beside the counted slopes, their effective freezing pressure `p_f = −slope` (`beta P D²`
//! at the top of the crystal, [`crate::theory`]) with the density at which the global EOS
//! carries it, and the hard-disk coexistence pressures from the literature.
//!
//! The panel's table is built from [`Summary::rows`]: one [`SummaryRow`] per quantity,
//! one cell per set. A new quantity is a field of [`SetSummary`] and one row there.
//!
//! Units: temperatures in `m g D` (and J where the set's scales are known), slopes in
//! layers per `m g D`.

use std::collections::{BTreeMap, BTreeSet};

use super::compare::Ranking;
use super::data::{FitRec, Inputs, RegRec};
use super::html::esc;
use super::plot::{pm, sig};
use crate::eos::Eos;
use crate::store::RunEntry;
use crate::theory::{freezing_density, COEXISTENCE};

/// `|T_fit/T_kin - 1|` allowed in an elastic run (the seed's fits recover the
/// temperature; 2%).
pub const T_RATIO_TOLERANCE: f64 = 0.02;
/// The seed's slope criterion: every set within 5% of theory ...
pub const SLOPE_TOLERANCE_PCT: f64 = 5.0;
/// ... and within 2.5% for `mu = 40` (its Fig. 7: 2.45%).
pub const SLOPE_TOLERANCE_MU40_PCT: f64 = 2.5;

/// One regression line of a set, beside theory.
#[derive(Debug, Clone, PartialEq)]
pub struct Slope {
    /// `eq16`, `mobility` or `density`.
    pub measure: String,
    /// The temperature regressed against: `kin` or `fit`.
    pub t_source: String,
    /// Runs below `T_c` in the line.
    pub n: f64,
    /// Slope and its standard error (layers per `m g D`).
    pub slope: (f64, f64),
    /// Theory `-mu/T_c` (layers per `m g D`).
    pub theory: f64,
    /// `100 (slope - theory)/|theory|` (%).
    pub pct: f64,
    /// `(slope - theory)/SE`: how many standard errors from theory.
    pub sigma: f64,
    /// `T_c` estimate `-a/b` and its error (`m g D`).
    pub tc_est: (f64, f64),
    /// `T_c` estimate and its error in J (NaN without SI scales).
    pub tc_est_j: (f64, f64),
    /// `m g D` in J (NaN without SI scales).
    pub energy_unit_j: f64,
}

impl Slope {
    /// A line through three runs or more (through fewer a line has no error).
    pub fn is_line(&self) -> bool {
        self.n >= 3.0 && self.slope.0.is_finite()
    }
}

/// `T_fit/T_kin` over a set's runs (global EOS, fluid window).
#[derive(Debug, Clone, PartialEq)]
pub struct RatioRange {
    /// Smallest and largest `T_fit/T_kin - 1`.
    pub min: f64,
    /// Largest `T_fit/T_kin - 1`.
    pub max: f64,
    /// The run farthest from 1, and its `T_fit/T_kin - 1`.
    pub worst: (String, f64),
    /// Runs counted.
    pub n: usize,
}

/// The answers for one parameter set.
#[derive(Debug, Clone, PartialEq)]
pub struct SetSummary {
    /// Set label.
    pub set: String,
    /// Layers `mu`.
    pub mu: f64,
    /// Runs with a fluid-window fit.
    pub runs: usize,
    /// Whether every run is elastic (restitution 1, or not recorded).
    pub elastic: bool,
    /// Theory `T_c` (`m g D`) and in J (NaN without SI scales).
    pub tc: (f64, f64),
    /// Theory slope `-mu/T_c` (layers per `m g D`).
    pub slope_theory: f64,
    /// The seed's procedure, `eq16` against `T_kin`.
    pub eq16: Option<Slope>,
    /// Frozen layers counted by mobility, against `T_fit`.
    pub mobility: Option<Slope>,
    /// Frozen layers counted by density, against `T_fit`.
    pub density: Option<Slope>,
    /// `T_fit/T_kin` over the set's runs.
    pub ratio: Option<RatioRange>,
}

/// Whether a criterion holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Verdict {
    /// It holds for every case it applies to.
    Holds,
    /// It fails for at least one.
    Fails,
    /// No case to test it on in this store.
    NotTested,
}

/// One claim of the seed, tested on this store.
#[derive(Debug, Clone, PartialEq)]
pub struct Criterion {
    /// The claim.
    pub claim: String,
    /// Whether it holds.
    pub verdict: Verdict,
    /// The evidence: the worst case, the counts (plain text).
    pub detail: String,
}

/// The whole panel.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Summary {
    /// Per parameter set, by label.
    pub sets: Vec<SetSummary>,
    /// The seed's criteria.
    pub criteria: Vec<Criterion>,
}

/// One quantity of the panel's table: its label (HTML, with its unit) and one cell per
/// set (HTML).
#[derive(Debug, Clone, PartialEq)]
pub struct SummaryRow {
    /// What the row shows.
    pub label: String,
    /// One cell per set, in the order of [`Summary::sets`].
    pub cells: Vec<String>,
}

fn slope_of(r: &RegRec) -> Slope {
    Slope {
        measure: r.measure.clone(),
        t_source: r.t_source.clone(),
        n: r.n,
        slope: r.slope,
        theory: r.slope_theory,
        pct: r.pct_diff,
        sigma: (r.slope.0 - r.slope_theory) / r.slope.1,
        tc_est: r.tc_est,
        tc_est_j: r.tc_est_j,
        energy_unit_j: r.energy_unit_j,
    }
}

/// The global-EOS fits of the fluid window (the temperature), else those of the first
/// model present.
fn temperature_fits(fits: &[FitRec]) -> Vec<&FitRec> {
    let main = if fits.iter().any(|f| f.model == "luding") {
        "luding"
    } else {
        fits.first().map_or("", |f| f.model.as_str())
    };
    fits.iter().filter(|f| f.model == main).collect()
}

fn ratio_range(fits: &[&FitRec]) -> Option<RatioRange> {
    let mut out: Option<RatioRange> = None;
    for f in fits {
        let d = f.t_fit / f.t_kin - 1.0;
        if !d.is_finite() {
            continue;
        }
        let r = out.get_or_insert(RatioRange {
            min: d,
            max: d,
            worst: (f.run.clone(), d),
            n: 0,
        });
        r.min = r.min.min(d);
        r.max = r.max.max(d);
        r.n += 1;
        if d.abs() > r.worst.1.abs() {
            r.worst = (f.run.clone(), d);
        }
    }
    out
}

/// The summary of the report's inputs; `catalog` tells elastic runs from driven ones.
pub fn summarize(inp: &Inputs, catalog: &[RunEntry], ranking: Option<&Ranking>) -> Summary {
    let fits = temperature_fits(inp.fits.rows());
    let regs = inp.regressions.rows();
    let frozen = inp.frozen.rows();
    let mut labels: BTreeSet<&str> = fits.iter().map(|f| f.set.as_str()).collect();
    labels.extend(frozen.iter().map(|f| f.set.as_str()));
    labels.extend(regs.iter().map(|r| r.set.as_str()));
    let restitution: BTreeMap<&str, Option<f64>> = catalog
        .iter()
        .map(|e| (e.run.as_str(), e.restitution))
        .collect();
    let is_elastic = |run: &str| {
        restitution
            .get(run)
            .copied()
            .flatten()
            .is_none_or(|e| e >= 1.0)
    };
    let mut sets = Vec::new();
    for set in labels {
        let line = |m: &str, t: &str| {
            regs.iter()
                .find(|r| r.set == set && r.measure == m && r.t_source == t)
                .map(slope_of)
        };
        let set_fits: Vec<&FitRec> = fits.iter().copied().filter(|f| f.set == set).collect();
        let fz = frozen.iter().find(|f| f.set == set);
        let reg = regs.iter().find(|r| r.set == set);
        let mu = fz
            .map(|f| f.mu)
            .or(reg.map(|r| r.mu))
            .or(set_fits.first().map(|f| f.mu))
            .unwrap_or(f64::NAN);
        let tc = fz
            .map(|f| (f.tc, f.tc_j))
            .or(reg.map(|r| (r.tc, r.tc_j)))
            .unwrap_or((f64::NAN, f64::NAN));
        let mut runs: Vec<&str> = set_fits.iter().map(|f| f.run.as_str()).collect();
        runs.extend(
            frozen
                .iter()
                .filter(|f| f.set == set)
                .map(|f| f.run.as_str()),
        );
        runs.sort();
        runs.dedup();
        sets.push(SetSummary {
            set: set.to_string(),
            mu,
            runs: runs.len(),
            elastic: runs.iter().all(|r| is_elastic(r)),
            tc,
            slope_theory: reg.map_or(-mu / tc.0, |r| r.slope_theory),
            eq16: line("eq16", "kin"),
            mobility: line("mobility", "fit"),
            density: line("density", "fit"),
            ratio: ratio_range(&set_fits),
        });
    }
    let elastic_fits: Vec<&FitRec> = fits
        .iter()
        .copied()
        .filter(|f| is_elastic(&f.run))
        .collect();
    let criteria = vec![
        slope_criterion(&sets, None),
        slope_criterion(&sets, Some(40.0)),
        ratio_criterion(&elastic_fits, &fits),
        si_criterion(&sets),
        ranking_criterion(ranking),
    ];
    Summary { sets, criteria }
}

fn verdict(tested: usize, failed: usize) -> Verdict {
    match (tested, failed) {
        (0, _) => Verdict::NotTested,
        (_, 0) => Verdict::Holds,
        _ => Verdict::Fails,
    }
}

/// The seed's procedure within 5% of theory in every set, or within 2.5% for `mu = 40`.
fn slope_criterion(sets: &[SetSummary], mu: Option<f64>) -> Criterion {
    let (tol, claim) = match mu {
        None => (
            SLOPE_TOLERANCE_PCT,
            format!(
                "The seed's procedure (Eq. 16 at T_fit, regressed on T_kin) gives the theory slope −μ/T_c within {SLOPE_TOLERANCE_PCT}% in every set"
            ),
        ),
        Some(m) => (
            SLOPE_TOLERANCE_MU40_PCT,
            format!("… and within {SLOPE_TOLERANCE_MU40_PCT}% for μ = {m} (the seed's Fig. 7: 2.45%)"),
        ),
    };
    let cand: Vec<&SetSummary> = sets
        .iter()
        .filter(|s| mu.is_none_or(|m| (s.mu - m).abs() < 1e-9 * m))
        .collect();
    let lines: Vec<(&str, &Slope)> = cand
        .iter()
        .filter_map(|s| {
            s.eq16
                .as_ref()
                .filter(|l| l.is_line())
                .map(|l| (s.set.as_str(), l))
        })
        .collect();
    let failed: Vec<String> = lines
        .iter()
        .filter(|(_, l)| l.pct.abs() > tol)
        .map(|(s, l)| format!("{s} {:+.2}%", l.pct))
        .collect();
    let without: Vec<&str> = cand
        .iter()
        .filter(|s| !s.eq16.as_ref().is_some_and(Slope::is_line))
        .map(|s| s.set.as_str())
        .collect();
    let mut detail = match lines
        .iter()
        .max_by(|a, b| a.1.pct.abs().total_cmp(&b.1.pct.abs()))
    {
        Some((s, l)) => format!(
            "largest difference {:+.2}% (set {s}) over {} set(s)",
            l.pct,
            lines.len()
        ),
        None => match mu {
            Some(m) => format!("no set with μ = {m} and a line through three runs below T_c"),
            None => "no set with a line through three runs below T_c".into(),
        },
    };
    if !failed.is_empty() {
        detail.push_str(&format!("; beyond {tol}%: {}", failed.join(", ")));
    }
    if !without.is_empty() && !lines.is_empty() {
        detail.push_str(&format!(
            "; not tested (fewer than three runs below T_c): {}",
            without.join(", ")
        ));
    }
    Criterion {
        claim,
        verdict: verdict(lines.len(), failed.len()),
        detail,
    }
}

/// `|T_fit/T_kin - 1| <= 2%` in every elastic run.
fn ratio_criterion(elastic: &[&FitRec], all: &[&FitRec]) -> Criterion {
    let r = ratio_range(elastic);
    let failed = elastic
        .iter()
        .filter(|f| (f.t_fit / f.t_kin - 1.0).abs() > T_RATIO_TOLERANCE)
        .count();
    let mut detail = match &r {
        Some(r) => format!(
            "T_fit/T_kin − 1 from {:+.2}% to {:+.2}% over {} elastic run(s); farthest: {} ({:+.2}%)",
            100.0 * r.min,
            100.0 * r.max,
            r.n,
            r.worst.0,
            100.0 * r.worst.1
        ),
        None => "no elastic run with a fit".into(),
    };
    if failed > 0 {
        detail.push_str(&format!("; {failed} beyond 2%"));
    }
    let mismatch: Vec<&str> = elastic
        .iter()
        .filter(|f| !f.model_ok)
        .map(|f| f.run.as_str())
        .collect();
    if let Some(first) = mismatch.first() {
        detail.push_str(&format!(
            "; {} of them fail the model check (χ² above its 1 − 1e-6 quantile, column model_ok: \
             {first}{}), so their T_fit is not a measured temperature",
            mismatch.len(),
            if mismatch.len() > 1 { ", …" } else { "" }
        ));
    }
    if all.len() > elastic.len() {
        // The elastic fits are a part of `all`.
        let driven_bad = all.iter().filter(|f| !f.model_ok).count() - mismatch.len();
        detail.push_str(&format!(
            "; {} driven run(s) are not held to it (no equilibrium profile; {driven_bad} fail the \
             model check)",
            all.len() - elastic.len()
        ));
    }
    Criterion {
        claim: format!(
            "The fitted temperature is the kinetic one: |T_fit/T_kin − 1| ≤ {}% in every elastic run (global EOS, fluid window)",
            100.0 * T_RATIO_TOLERANCE
        ),
        verdict: verdict(r.map_or(0, |r| r.n), failed),
        detail,
    }
}

/// `T_c` in SI proportional to `m g D` across sets of one `mu` (the seed's sets 1–4):
/// every estimate `T_c / (m g D)` of a measure within two combined standard errors of
/// every other set's.
fn si_criterion(sets: &[SetSummary]) -> Criterion {
    let mut groups: BTreeMap<u64, Vec<&SetSummary>> = BTreeMap::new();
    for s in sets.iter().filter(|s| s.mu.is_finite()) {
        groups.entry(s.mu.to_bits()).or_default().push(s);
    }
    let (mut tested, mut failed, mut parts) = (0, 0, Vec::new());
    for group in groups.values() {
        for (name, get) in [
            (
                "eq16",
                (|s: &SetSummary| s.eq16.clone()) as fn(&SetSummary) -> Option<Slope>,
            ),
            ("mobility", |s: &SetSummary| s.mobility.clone()),
            ("density", |s: &SetSummary| s.density.clone()),
        ] {
            let ratios: Vec<(&str, f64, f64)> = group
                .iter()
                .filter_map(|s| {
                    let l = get(s)?;
                    (l.is_line() && l.energy_unit_j.is_finite() && l.tc_est_j.0.is_finite()).then(
                        || {
                            (
                                s.set.as_str(),
                                l.tc_est_j.0 / l.energy_unit_j,
                                l.tc_est_j.1 / l.energy_unit_j,
                            )
                        },
                    )
                })
                .collect();
            if ratios.len() < 2 {
                continue;
            }
            tested += 1;
            let apart = ratios.iter().enumerate().any(|(i, a)| {
                ratios[i + 1..]
                    .iter()
                    .any(|b| (a.1 - b.1).abs() > 2.0 * a.2.hypot(b.2))
            });
            failed += usize::from(apart);
            let (lo, hi) = ratios
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), r| {
                    (l.min(r.1), h.max(r.1))
                });
            let names: Vec<&str> = ratios.iter().map(|r| r.0).collect();
            parts.push(format!(
                "{name}, μ = {}: T_c/(m g D) = {}{} over {} ({})",
                group[0].mu,
                pm(ratios[0].1, ratios[0].2, 4),
                if hi > lo {
                    format!(", spread {}%", sig(100.0 * (hi - lo) / lo.abs(), 2))
                } else {
                    ", the same in each".into()
                },
                names.join(", "),
                if apart { "apart" } else { "within errors" }
            ));
        }
    }
    Criterion {
        claim: "T_c in SI scales as m g D: sets that differ only in m, g and D (the seed's sets 1–4) give one T_c/(m g D), within two standard errors".into(),
        verdict: verdict(tested, failed),
        detail: if parts.is_empty() {
            "needs two sets with SI scales, one μ and lines through three runs below T_c".into()
        } else {
            parts.join("; ")
        },
    }
}

/// The global EOS fits the whole bed best below `T_c` (the seed's Fig. 1).
fn ranking_criterion(r: Option<&Ranking>) -> Criterion {
    let claim = "The global EOS describes the whole bed, crystal included, better than P4 alone and the ideal gas: lowest χ² in the bed window in every simulation below T_c (the seed's Fig. 1)".to_string();
    match r {
        Some(r) if r.below > 0 => Criterion {
            claim,
            verdict: verdict(r.below, r.below - r.global_best),
            detail: format!(
                "lowest in {} of {} simulations below T_c ({} runs; runs that share a simulation count once)",
                r.global_best, r.below, r.below_runs
            ),
        },
        _ => Criterion {
            claim,
            verdict: Verdict::NotTested,
            detail: "no bed-window fit below T_c (add [compare] to the pipeline)".into(),
        },
    }
}

/// The hard-disk phase boundaries beside which the panel's `p_f` is read
/// ([`crate::theory::COEXISTENCE`]), with the density each puts in the global EOS.
fn coexistence_note() -> String {
    let eos = Eos::default();
    let parts: Vec<String> = COEXISTENCE
        .iter()
        .map(|b| {
            let nu = if (b.nu_hi - b.nu_lo).abs() < 1e-12 {
                format!("ν = {:.3}", b.nu_lo)
            } else {
                format!("ν = {:.3}–{:.3}", b.nu_lo, b.nu_hi)
            };
            let model =
                freezing_density(&eos, b.pressure).map_or("–".into(), |v| format!("{v:.3}"));
            format!(
                "{} β P D² = {} ({nu}; global EOS: ν {model})",
                esc(b.name),
                b.pressure
            )
        })
        .collect();
    format!(
        "<p class=\"d\">The counted layers are a finding, read as a pressure: by force balance the fluid above the crystal holds p_f T layers, so p_f is β P D² at the crystal's top. Hard-disk phase boundaries: {} (E. P. Bernard and W. Krauth, PRL 107, 155704 (2011); M. Engel et al., PRE 87, 042134 (2013)). A p_f above them puts the counted crystal tops in the hard-disk solid.</p>\n",
        parts.join("; ")
    )
}

impl Summary {
    /// The panel's table, one row per quantity.
    pub fn rows(&self) -> Vec<SummaryRow> {
        let cells = |f: &dyn Fn(&SetSummary) -> String| self.sets.iter().map(f).collect();
        let slope_cell = |l: &Option<Slope>| {
            match l {
            Some(l) if l.is_line() => format!(
                "<b>{}</b><br><span class=\"d\">{:+.2}%, {}σ; n = {}</span><br><span class=\"d\">T_c est {}</span>",
                pm(l.slope.0, l.slope.1, 4),
                l.pct,
                sig(l.sigma, 2),
                l.n,
                pm(l.tc_est.0, l.tc_est.1, 4)
            ),
            Some(l) => format!("– <span class=\"d\">(n = {}: too few runs below T_c)</span>", l.n),
            None => "– <span class=\"d\">(no run below T_c)</span>".into(),
        }
        };
        vec![
            SummaryRow {
                label: "runs".into(),
                cells: cells(&|s| {
                    format!("{}{}", s.runs, if s.elastic { "" } else { " (driven)" })
                }),
            },
            SummaryRow {
                label: "T_c, theory (m g D; J)".into(),
                cells: cells(&|s| {
                    let j = if s.tc.1.is_finite() {
                        format!("<br><span class=\"d\">{} J</span>", sig(s.tc.1, 4))
                    } else {
                        String::new()
                    };
                    format!("{}{j}", sig(s.tc.0, 5))
                }),
            },
            SummaryRow {
                label: "theory slope −μ/T_c (1/(m g D))".into(),
                cells: cells(&|s| sig(s.slope_theory, 5)),
            },
            SummaryRow {
                label: "slope, the seed's procedure: Eq. 16 at T_fit vs T_kin (1/(m g D))".into(),
                cells: cells(&|s| slope_cell(&s.eq16)),
            },
            SummaryRow {
                label: "slope, frozen layers counted by mobility vs T_fit (1/(m g D))".into(),
                cells: cells(&|s| slope_cell(&s.mobility)),
            },
            SummaryRow {
                label: "slope, frozen layers counted by density vs T_fit (1/(m g D))".into(),
                cells: cells(&|s| slope_cell(&s.density)),
            },
            SummaryRow {
                label: "effective freezing pressure p_f = −slope (β P D²), counted layers; ν where the global EOS carries it".into(),
                cells: cells(&|s| {
                    let one = |name: &str, l: &Option<Slope>| match l {
                        Some(l) if l.is_line() => {
                            let p = -l.slope.0;
                            let nu = freezing_density(&Eos::default(), p)
                                .map_or("–".into(), |v| format!("{v:.3}"));
                            format!("{name} <b>{}</b> <span class=\"d\">(ν {nu})</span>", pm(p, l.slope.1, 4))
                        }
                        _ => format!("{name} –"),
                    };
                    format!("{}<br>{}", one("mobility", &s.mobility), one("density", &s.density))
                }),
            },
            SummaryRow {
                label: "T_fit/T_kin − 1: range; farthest run".into(),
                cells: cells(&|s| match &s.ratio {
                    Some(r) => format!(
                        "{:+.2}% … {:+.2}%<br><span class=\"d\"><code>{}</code> {:+.2}%</span>",
                        100.0 * r.min,
                        100.0 * r.max,
                        esc(&r.worst.0),
                        100.0 * r.worst.1
                    ),
                    None => "–".into(),
                }),
            },
        ]
    }

    /// The panel as HTML (a table and the list of criteria).
    pub fn html(&self) -> String {
        if self.sets.is_empty() {
            return "<p class=\"note\">No parameter set with fits in this store: nothing to summarise yet (run <code>frostbed run</code>, or the stages).</p>\n".into();
        }
        let mut h =
            String::from("<table class=\"summary\"><tr><th class=\"l\">per parameter set</th>");
        for s in &self.sets {
            h.push_str(&format!(
                "<th>{}<br><span class=\"d\">μ = {}</span></th>",
                esc(&s.set),
                sig(s.mu, 3)
            ));
        }
        h.push_str("</tr>\n");
        for r in self.rows() {
            h.push_str(&format!("<tr><td class=\"l\">{}</td>", r.label));
            for c in &r.cells {
                h.push_str(&format!("<td>{c}</td>"));
            }
            h.push_str("</tr>\n");
        }
        h.push_str("</table>\n");
        h.push_str(&coexistence_note());
        h.push_str("<ul class=\"criteria\">\n");
        for c in &self.criteria {
            let (cls, word) = match c.verdict {
                Verdict::Holds => ("holds", "holds"),
                Verdict::Fails => ("fails", "fails"),
                Verdict::NotTested => ("untested", "not tested"),
            };
            h.push_str(&format!(
                "<li><span class=\"verdict {cls}\">{word}</span> {}. <span class=\"d\">{}.</span></li>\n",
                esc(&c.claim),
                esc(&c.detail)
            ));
        }
        h.push_str("</ul>\n");
        h
    }
}
