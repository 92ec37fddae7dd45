//! # The seed's Fig. 1 section: which equation of state describes the whole bed
//!
//! From the bed-window fits (`fit --window bed`, the pipeline's `[compare]`): one
//! whole-bed figure per run ([`super::whole_bed`]), the χ² of each model per run, and how
//! often the global EOS has the lowest χ² below `T_c` ([`Ranking`], counting each
//! simulation once: runs that share one have bit-identical fits).

use std::collections::{BTreeMap, BTreeSet};

use super::data::{FitRec, Inputs};
use super::figures::model_label;
use super::html::{esc, simple_table, Fig, Section};
use super::plot::sig;
use super::whole_bed::whole_bed;
use super::{slug, spread, Rendered, ReportOptions};
use crate::eos::{Eos, Model};
use crate::theory::{Critical, NU_TH_DEFAULT};

/// How often the global EOS fits the whole bed best below `T_c`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Ranking {
    /// Simulations below `T_c` with global-EOS and P4-only bed fits.
    pub below: usize,
    /// Of those, how many have the global EOS's χ² lowest.
    pub global_best: usize,
    /// Runs below `T_c` (runs that share a simulation counted apart).
    pub below_runs: usize,
}

/// The bed-window fits by run.
fn by_run(fits: &[FitRec]) -> BTreeMap<&str, Vec<&FitRec>> {
    let mut m: BTreeMap<&str, Vec<&FitRec>> = BTreeMap::new();
    for f in fits {
        m.entry(f.run.as_str()).or_default().push(f);
    }
    m
}

/// `T_c` of the global EOS at `nu_th = pi/4` for `mu` layers (`m g D`).
fn tc_of(mu: f64) -> f64 {
    Critical::new(&Eos::with_model(Model::Luding), mu, NU_TH_DEFAULT)
        .map_or(f64::NAN, |c| c.tc_reduced)
}

/// The model with the lowest finite χ² among a run's fits.
fn lowest(fits: &[&FitRec]) -> String {
    fits.iter()
        .filter(|f| f.chi2.is_finite())
        .min_by(|a, b| a.chi2.total_cmp(&b.chi2))
        .map(|f| f.model.clone())
        .unwrap_or_default()
}

/// Count the simulations below `T_c` whose bed is fitted best by the global EOS.
pub fn ranking(bed_fits: &[FitRec]) -> Ranking {
    let mut r = Ranking::default();
    let mut seen: BTreeSet<(u64, u64)> = BTreeSet::new();
    for fits in by_run(bed_fits).values() {
        let get = |m: &str| fits.iter().find(|f| f.model == m).copied();
        let (Some(l), Some(_)) = (get("luding"), get("enskog")) else {
            continue;
        };
        if l.t_kin / tc_of(l.mu) >= 1.0 {
            continue;
        }
        r.below_runs += 1;
        if seen.insert((l.t_kin.to_bits(), l.chi2.to_bits())) {
            r.below += 1;
            r.global_best += usize::from(lowest(fits) == "luding");
        }
    }
    r
}

/// The section: figures (a spread inline, the others collapsed) and the χ² table.
pub(crate) fn compare_section(
    inp: &Inputs,
    opts: &ReportOptions,
    out: &mut Vec<Rendered>,
) -> Section {
    let mut s = Section {
        id: "whole-bed".into(),
        title: "The whole bed and three equations of state (seed's Fig. 1)".into(),
        intro: "Each model is fitted to the whole bed above the floor's layering, crystal included (slice-area fractions in wide bins: the pipeline's <code>[compare]</code>, rows <code>window = \"bed\"</code> of table <code>fits</code>), and its fitted profile is continued by hydrostatics below the window to the run's whole mass. In the fluid above the crystal the global EOS and P4 alone coincide; in the crystal they do not. These fits rank the models: their temperatures are biased by the crystal's structure, and the temperature of every other section comes from the fluid window.".into(),
        ..Default::default()
    };
    if inp.bed_fits.is_empty() {
        s.notes.push(
            "No bed-window fits in the store: add a [compare] table to the pipeline, or run `frostbed bin --area --bin-width 4` and `frostbed fit --window bed`."
                .into(),
        );
        return s;
    }
    let runs = by_run(&inp.bed_fits);
    // The fluid window's profile of each run, drawn as the fine line where it has slice areas.
    let fine: BTreeMap<&str, &str> = inp
        .fits
        .rows()
        .iter()
        .filter(|f| f.model == "luding")
        .map(|f| (f.run.as_str(), f.profile_key.as_str()))
        .collect();
    let mut order: Vec<(&str, &Vec<&FitRec>, f64)> = runs
        .iter()
        .map(|(r, fs)| (*r, fs, fs.first().map_or(f64::NAN, |f| f.t_kin)))
        .collect();
    order.sort_by(|a, b| a.2.total_cmp(&b.2).then(a.0.cmp(b.0)));
    let inline: BTreeSet<usize> = spread(order.len(), opts.max_profile_runs)
        .into_iter()
        .collect();
    let mut rows: Vec<Vec<String>> = Vec::new();
    for (i, (run, fits, t_kin)) in order.iter().enumerate() {
        let any = fits[0];
        let tc = tc_of(any.mu);
        let best = lowest(fits);
        let get = |m: &str| fits.iter().find(|f| f.model == m).copied();
        let mut r = vec![
            esc(run),
            sig(*t_kin, 4),
            sig(t_kin / tc, 3),
            format!("{}–{}", sig(any.window.0, 3), sig(any.window.1, 3)),
        ];
        for m in ["luding", "enskog", "ideal"] {
            r.push(match get(m) {
                Some(f) if f.converged => sig(f.chi2, 4),
                Some(f) => format!("{} (not converged)", sig(f.chi2, 4)),
                None => "–".into(),
            });
        }
        r.push(format!("{}", any.n_points));
        r.push(model_label(&best).to_string());
        rows.push(r);
        let Some(p) = inp.profiles.get(&any.profile_key) else {
            s.notes.push(format!(
                "run {run}: the profile {} of its bed-window fits is not in table `profiles`.",
                any.profile_key
            ));
            continue;
        };
        let fine_p = fine
            .get(run)
            .and_then(|k| inp.profiles.get(*k))
            .filter(|q| q.nu_area.iter().any(|v| v.is_finite()));
        match whole_bed(run, p, fits, fine_p, any.mu) {
            Ok(wb) => {
                s.notes.extend(wb.notes);
                let chi = |m: &str| get(m).map_or("–".into(), |f| sig(f.chi2, 4));
                let short: Vec<String> = wb
                    .models
                    .iter()
                    .filter(|c| !c.carries)
                    .map(|c| {
                        format!(
                            "{} has no profile below z = {} D (its pressure maximum)",
                            model_label(&c.model),
                            sig(c.base, 3)
                        )
                    })
                    .collect();
                let global_base = wb
                    .models
                    .iter()
                    .find(|c| c.model == "luding" && c.carries)
                    .map(|c| format!(" The global EOS's continued profile carries the whole bed from z = {} D up (disk centres on the floor are at 0.5 D).", sig(c.base, 3)))
                    .unwrap_or_default();
                let caption = format!(
                    "Look at the crystal below the fluid: which model's curve follows the measured density there, and whose residuals (lower panel) stay near zero. \
Run <b>{}</b>, T_kin = {} m g D = {} T_c; bed window {}–{} D; χ² global EOS {}, P4 alone {}, ideal gas {}: lowest <b>{}</b>.{}{}",
                    esc(run),
                    sig(*t_kin, 4),
                    sig(t_kin / tc, 3),
                    sig(any.window.0, 3),
                    sig(any.window.1, 3),
                    chi("luding"),
                    chi("enskog"),
                    chi("ideal"),
                    esc(model_label(&best)),
                    global_base,
                    if short.is_empty() { String::new() } else { format!(" {}.", esc(&short.join("; "))) },
                );
                let fig = Fig {
                    file: format!("fig-bed-profile-{}.svg", slug(run)),
                    alt: format!("whole-bed profile of run {run} with three EOS models"),
                    caption,
                };
                out.push(Rendered {
                    file: fig.file.clone(),
                    kind: "whole-bed",
                    subject: run.to_string(),
                    svg: wb.svg,
                });
                if inline.contains(&i) {
                    s.figures.push(fig);
                } else {
                    s.more_figures.push(fig);
                }
            }
            Err(e) => s.notes.push(format!(
                "run {run}: the whole-bed figure could not be drawn: {e}"
            )),
        }
    }
    let r = ranking(&inp.bed_fits);
    s.extra = format!(
        "<p>Below T_c the global EOS has the lowest χ² in <b>{} of {}</b> simulations ({} runs; runs that share a simulation count once).</p>\n<details><summary>χ² of each model, every run ({} runs)</summary>\n{}</details>\n",
        r.global_best,
        r.below,
        r.below_runs,
        rows.len(),
        simple_table(
            &[
                "run",
                "T_kin (m g D)",
                "T_kin/T_c",
                "window (D)",
                "χ² global",
                "χ² Enskog (P4)",
                "χ² ideal gas",
                "bins",
                "lowest χ²",
            ],
            &rows
        )
    );
    s
}
