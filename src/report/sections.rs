//! The sections of the report page: which rows each figure shows, captions and notes.

use std::collections::BTreeMap;

use super::bed::{bed_figure, frozen_bed};
use super::data::{load, FitRec, FrozenRec, Inputs, RegRec, SettingsShown};
use super::figures::{model_label, profile_fit, tc_vs_energy, tfit_vs_tkin, zeta_vs_t};
use super::freeze::freeze_table;
use super::html::{esc, regression_table, simple_table, Fig, Section};
use super::plot::{pm, sig};
use super::{slug, spread, Rendered, ReportOptions};
use crate::eos::{Eos, Model};
use crate::store::{RunEntry, Store};
use crate::theory::{Critical, NU_TH_DEFAULT};
use crate::units::SiScale;

/// The seed's quoted figures (A. E. Koser and P. V. Quinn, arXiv:1011.5213; `docs/theory.md`).
const SEED_H0: f64 = 26.8097;
const SEED_SLOPE_THEORY: f64 = -1.631e11;
const SEED_SLOPE_MEASURED: f64 = -1.668e11;
const SEED_PCT: f64 = 2.45;
const SEED_FIG8_LAYERS: f64 = 30.95;
/// The seed's Fig. 7 bed: m (kg), g (m/s²), D (m), mu.
const SEED_BED: (f64, f64, f64, f64) = (8.378e-9, 9.81, 2e-4, 40.0);

/// Everything the page needs: its sections, the figures to write, the settings shown.
pub(crate) fn build(
    store: &Store,
    opts: &ReportOptions,
) -> (Vec<Section>, Vec<Rendered>, Vec<SettingsShown>) {
    let inp = load(store, &opts.settings, &opts.runs);
    let (runs, catalog_note) = match store.runs() {
        Ok(r) => (r, None),
        Err(e) => (
            Vec::new(),
            Some(format!("the run catalog could not be read: {e}")),
        ),
    };
    let mut out = Vec::new();
    let mut sections = vec![
        profile_section(&inp, opts, &mut out),
        compare_section(&inp),
        zeta_section(&inp, &mut out),
    ];
    let (bed, zeta_seen) = bed_section(store, &inp, &runs, catalog_note, opts, &mut out);
    sections.push(bed);
    sections.push(tfit_section(&inp, &mut out));
    sections.push(tc_section(&inp, &mut out));
    let mut summary = summary_section(&inp, zeta_seen, opts);
    summary.notes.extend(super::failed_note(&runs));
    sections.push(summary);
    (sections, out, inp.settings)
}

/// Add a figure to a section (`fig`: file name, alt text and caption) and its SVG to
/// the files to write.
fn push(
    out: &mut Vec<Rendered>,
    s: &mut Section,
    fig: Fig,
    kind: &'static str,
    subject: &str,
    svg: String,
) {
    out.push(Rendered {
        file: fig.file.clone(),
        kind,
        subject: subject.to_string(),
        svg,
    });
    s.figures.push(fig);
}

/// The global-EOS fit of a run's fits, else the first.
fn main_fit<'a>(fits: &[&'a FitRec]) -> Option<&'a FitRec> {
    fits.iter()
        .find(|f| f.model == "luding")
        .or(fits.first())
        .copied()
}

fn profile_section(inp: &Inputs, opts: &ReportOptions, out: &mut Vec<Rendered>) -> Section {
    let mut s = Section {
        id: "profiles".into(),
        title: "Density profiles and their fits (seed's Figs. 1–6)".into(),
        intro: "Measured area fraction ν(z) from centre counts per bin, with block-averaged standard errors (table <code>profiles</code>), \
and the fitted model profiles (table <code>fits</code>) recomputed from T_fit: by hydrostatics the profile above the window's lower edge z_b \
depends only on T and the measured mass μ_w above it, so each curve is the EOS profile carrying μ_w layers with its base at z0, drawn as \
bin means over the fit window (shaded)."
            .into(),
        ..Default::default()
    };
    if let Some(m) = inp.fits.missing() {
        s.notes.push(format!("No profile fits: {m}."));
        return s;
    }
    if let Some(m) = &inp.profiles_missing {
        s.notes.push(format!("No measured profiles: {m}."));
        return s;
    }
    let mut by_run: BTreeMap<&str, Vec<&FitRec>> = BTreeMap::new();
    for f in inp.fits.rows() {
        by_run.entry(f.run.as_str()).or_default().push(f);
    }
    let mut runs: Vec<(&str, Vec<&FitRec>, f64)> = by_run
        .into_iter()
        .map(|(r, fs)| {
            let t = main_fit(&fs).map_or(f64::NAN, |f| f.t_kin);
            (r, fs, t)
        })
        .collect();
    runs.sort_by(|a, b| a.2.total_cmp(&b.2).then(a.0.cmp(b.0)));
    let pick = spread(runs.len(), opts.max_profile_runs);
    if pick.len() < runs.len() {
        s.notes.push(format!(
            "Showing {} of {} runs, spread evenly over T_kin (raise the cap with --max-runs).",
            pick.len(),
            runs.len()
        ));
    }
    for i in pick {
        let (run, fits, _) = &runs[i];
        let Some(main) = main_fit(fits) else { continue };
        let Some(p) = inp.profiles.get(&main.profile_key) else {
            s.notes.push(format!(
                "run {run}: the profile {} its fits used is not in table `profiles` (re-run `frostbed bin` and `frostbed fit`).",
                main.profile_key
            ));
            continue;
        };
        match profile_fit(run, p, fits) {
            Ok((svg, notes)) => {
                s.notes.extend(notes);
                let models: Vec<String> = fits
                    .iter()
                    .map(|f| {
                        let jk = if f.t_fit_err_jk4.is_finite() {
                            format!(", jackknife over quarters ±{}", sig(f.t_fit_err_jk4, 2))
                        } else {
                            String::new()
                        };
                        format!(
                            "{} T_fit = {}{jk} (χ²/dof {}, {} bins)",
                            model_label(&f.model),
                            pm(f.t_fit, f.t_fit_err, 5),
                            sig(f.redchi, 3),
                            f.n_points
                        )
                    })
                    .collect();
                let caption = format!(
                    "Run <b>{}</b>: T_kin = {} m g D; fit window {}–{} D, model mass μ_w = {} layers above z0 = {} D; {}.",
                    esc(run),
                    pm(main.t_kin, main.t_kin_err, 5),
                    sig(main.window.0, 4),
                    sig(main.window.1, 4),
                    sig(main.mu_window, 4),
                    sig(main.z0, 4),
                    esc(&models.join("; "))
                );
                push(
                    out,
                    &mut s,
                    Fig {
                        file: format!("fig-profile-{}.svg", slug(run)),
                        alt: format!("density profile and fits of run {run}"),
                        caption,
                    },
                    "profile-fit",
                    run,
                    svg,
                );
            }
            Err(e) => s.notes.push(format!(
                "run {run}: the profile figure could not be drawn: {e}"
            )),
        }
    }
    s
}

/// The model comparison over the whole bed (bed-window fits): per run, the χ² of each
/// model, and how often the global EOS has the lowest χ² below `T_c`.
fn compare_section(inp: &Inputs) -> Section {
    let mut s = Section {
        id: "compare".into(),
        title: "Which equation of state fits the whole bed (seed's Fig. 1)".into(),
        intro: "Each model fitted to the whole bed above the floor layering, crystal included: slice-area fractions in wide bins (the <code>[compare]</code> table of the pipeline; <code>frostbed fit --window bed</code>), rows <code>window = \"bed\"</code> of table <code>fits</code>. In the fluid window above the crystal the global EOS and the P4-only model coincide; here they do not. T_c is that of the global EOS at ν_th = π/4. The fits' temperatures are biased by the crystal's structure and are not used downstream."
            .into(),
        ..Default::default()
    };
    if inp.bed_fits.is_empty() {
        s.notes.push(
            "No bed-window fits in the store: add a [compare] table to the pipeline, or run `frostbed bin --area --bin-width 4` and `frostbed fit --window bed`."
                .into(),
        );
        return s;
    }
    let eos = Eos::with_model(Model::Luding);
    let mut by_run: BTreeMap<&str, Vec<&FitRec>> = BTreeMap::new();
    for f in &inp.bed_fits {
        by_run.entry(f.run.as_str()).or_default().push(f);
    }
    let models = ["luding", "enskog", "ideal"];
    let mut rows: Vec<(f64, Vec<String>)> = Vec::new();
    let (mut below, mut global_best) = (0, 0);
    // Runs that share a simulation (sets identical in reduced units) have bit-identical
    // fits: count each simulation once.
    let mut seen: std::collections::BTreeSet<(u64, u64)> = std::collections::BTreeSet::new();
    let mut below_runs = 0;
    for (run, fits) in by_run {
        let get = |m: &str| fits.iter().find(|f| f.model == m).copied();
        let Some(any) = get("luding").or(fits.first().copied()) else {
            continue;
        };
        let tc = Critical::new(&eos, any.mu, NU_TH_DEFAULT).map_or(f64::NAN, |c| c.tc_reduced);
        let ratio = any.t_kin / tc;
        let best = fits
            .iter()
            .filter(|f| f.chi2.is_finite())
            .min_by(|a, b| a.chi2.total_cmp(&b.chi2))
            .map(|f| f.model.clone())
            .unwrap_or_default();
        if let (true, Some(l), Some(_)) = (ratio < 1.0, get("luding"), get("enskog")) {
            below_runs += 1;
            if seen.insert((l.t_kin.to_bits(), l.chi2.to_bits())) {
                below += 1;
                if best == "luding" {
                    global_best += 1;
                }
            }
        }
        let mut r = vec![
            esc(run),
            sig(any.t_kin, 4),
            sig(ratio, 3),
            format!("{}–{}", sig(any.window.0, 3), sig(any.window.1, 3)),
        ];
        for m in models {
            r.push(match get(m) {
                Some(f) if f.converged => sig(f.chi2, 4),
                Some(f) => format!("{} (not converged)", sig(f.chi2, 4)),
                None => "–".into(),
            });
        }
        r.push(format!("{}", any.n_points));
        r.push(model_label(&best).to_string());
        rows.push((any.t_kin, r));
    }
    rows.sort_by(|a, b| a.0.total_cmp(&b.0));
    let rows: Vec<Vec<String>> = rows.into_iter().map(|r| r.1).collect();
    s.extra = format!(
        "<p>Below T_c the global EOS has the lowest χ² in <b>{global_best} of {below}</b> simulations ({below_runs} runs; runs that share a simulation count once).</p>\n{}",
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

fn by_set(rows: &[FrozenRec]) -> BTreeMap<&str, Vec<&FrozenRec>> {
    let mut m: BTreeMap<&str, Vec<&FrozenRec>> = BTreeMap::new();
    for r in rows {
        m.entry(r.set.as_str()).or_default().push(r);
    }
    m
}

fn zeta_section(inp: &Inputs, out: &mut Vec<Rendered>) -> Section {
    let mut s = Section {
        id: "zeta".into(),
        title: "Frozen layers against temperature (seed's Fig. 7)".into(),
        intro: "ζ_f per run (table <code>frozen</code>): by mobility (cage test; mean over observation windows ± window-to-window SE) and by density \
(the particles below the height where the smoothed profile falls through ν_th), against the fitted temperature; the theory μ (1 − T/T_c); \
and the OLS lines of table <code>regressions</code> over the set's runs below T_c."
            .into(),
        ..Default::default()
    };
    if let Some(m) = inp.frozen.missing() {
        s.notes.push(format!("No frozen layers: {m}."));
        return s;
    }
    if let Some(m) = inp.regressions.missing() {
        s.notes.push(format!("No regression lines: {m}."));
    }
    for (set, rows) in by_set(inp.frozen.rows()) {
        let regs: Vec<&RegRec> = inp
            .regressions
            .rows()
            .iter()
            .filter(|r| r.set == set)
            .collect();
        let r0 = rows[0];
        match zeta_vs_t(set, &rows, &regs) {
            Ok(svg) => {
                let caption = format!(
                    "Set <b>{}</b>: {} runs, μ = {}, T_c = {} m g D ({} EOS, ν_th = {}); cage window τ = {} sqrt(D/g), threshold δ = {} D.",
                    esc(set),
                    rows.len(),
                    sig(r0.mu, 4),
                    sig(r0.tc, 5),
                    esc(model_label(&r0.model)),
                    sig(r0.nu_th, 4),
                    sig(r0.window, 3),
                    sig(r0.threshold, 3)
                );
                push(
                    out,
                    &mut s,
                    Fig {
                        file: format!("fig-zeta-{}.svg", slug(set)),
                        alt: format!("frozen layers against temperature, set {set}"),
                        caption,
                    },
                    "zeta-vs-t",
                    set,
                    svg,
                );
            }
            Err(e) => s
                .notes
                .push(format!("set {set}: the figure could not be drawn: {e}")),
        }
    }
    s
}

/// The bed section, and the frozen layers seen in its last window (for the seed comparison).
fn bed_section(
    store: &Store,
    inp: &Inputs,
    runs: &[RunEntry],
    catalog_note: Option<String>,
    opts: &ReportOptions,
    out: &mut Vec<Rendered>,
) -> (Section, Option<(String, f64, f64)>) {
    let mut s = Section {
        id: "bed".into(),
        title: "The bed with its frozen disks (seed's Fig. 8)".into(),
        intro: "The last snapshot of one run below T_c, disks drawn to scale (diameter D, equal axes). Frozen flags are not stored: they are \
recomputed with the cage test of the <code>frozen</code> stage over the run's observation windows (its window and threshold), and the flags of \
the last complete window are shown."
            .into(),
        ..Default::default()
    };
    if let Some(n) = catalog_note {
        s.notes.push(n);
    }
    if let Some(m) = inp.frozen.missing() {
        s.notes.push(format!("No run to show: {m}."));
        return (s, None);
    }
    let rows = inp.frozen.rows();
    let chosen = match &opts.snapshot_run {
        Some(r) => match rows.iter().find(|f| &f.run == r) {
            Some(f) => Some(f),
            None => {
                s.notes.push(format!(
                    "run {r} (--snapshot-run) has no `frozen` row of the settings shown."
                ));
                None
            }
        },
        None => rows
            .iter()
            .filter(|f| f.t_fit.0 < f.tc)
            .min_by(|a, b| (a.t_fit.0 / a.tc).total_cmp(&(b.t_fit.0 / b.tc))),
    };
    let Some(f) = chosen else {
        if opts.snapshot_run.is_none() {
            s.notes
                .push("No run below T_c in table `frozen`: nothing frozen to show.".into());
        }
        return (s, None);
    };
    let Some(entry) = runs.iter().find(|e| e.run == f.run) else {
        s.notes
            .push(format!("run {} is not in the catalog.", f.run));
        return (s, None);
    };
    let t_min = inp.profiles.get(&f.profile_key).and_then(|p| p.t_min);
    let bed = match frozen_bed(store, entry, t_min, f.window, f.threshold) {
        Ok(b) => b,
        Err(e) => {
            s.notes.push(format!("run {}: {e}", f.run));
            return (s, None);
        }
    };
    match bed_figure(&bed, f.t_fit.0, f.tc) {
        Ok(svg) => {
            let caption = format!(
                "Run <b>{}</b> at T_fit = {} m g D = {} T_c: {} of {} disks frozen in the last of {} windows = {} layers \
(mean over windows {}; density {}; theory μ (1 − T/T_c) = {}). The seed's Fig. 8 shows {} frozen layers.",
                esc(&f.run),
                sig(f.t_fit.0, 4),
                sig(f.t_fit.0 / f.tc, 3),
                bed.n_frozen(),
                bed.frozen.len(),
                bed.windows,
                sig(bed.zeta(), 4),
                pm(f.zeta_mobility.0, f.zeta_mobility.1, 4),
                sig(f.zeta_density, 4),
                sig(theory_zeta(f), 4),
                SEED_FIG8_LAYERS
            );
            let z = bed.zeta();
            push(
                out,
                &mut s,
                Fig {
                    file: format!("fig-bed-{}.svg", slug(&f.run)),
                    alt: format!("bed of run {} with frozen disks", f.run),
                    caption,
                },
                "bed",
                &f.run,
                svg,
            );
            (s, Some((f.run.clone(), z, f.t_fit.0 / f.tc)))
        }
        Err(e) => {
            s.notes.push(format!(
                "run {}: the bed figure could not be drawn: {e}",
                f.run
            ));
            (s, None)
        }
    }
}

fn theory_zeta(f: &FrozenRec) -> f64 {
    if f.t_fit.0 < f.tc {
        f.mu * (f.tc - f.t_fit.0) / f.tc
    } else {
        0.0
    }
}

fn tfit_section(inp: &Inputs, out: &mut Vec<Rendered>) -> Section {
    let mut s = Section {
        id: "tfit".into(),
        title: "Fitted against kinetic temperature".into(),
        intro: "T_fit of every run (table <code>fits</code>) against its kinetic temperature T_kin = ⟨v²⟩/2, with their standard errors.".into(),
        ..Default::default()
    };
    if let Some(m) = inp.fits.missing() {
        s.notes.push(format!("No fits: {m}."));
        return s;
    }
    let shown: Vec<&FitRec> = inp
        .fits
        .rows()
        .iter()
        .filter(|f| f.model != "ideal")
        .collect();
    let ideal: Vec<f64> = inp
        .fits
        .rows()
        .iter()
        .filter(|f| f.model == "ideal")
        .map(|f| f.t_fit / f.t_kin)
        .filter(|v| v.is_finite())
        .collect();
    if !ideal.is_empty() {
        let (lo, hi) = ideal
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
                (a.min(v), b.max(v))
            });
        s.notes.push(format!(
            "The ideal-gas fits are left out of this figure for scale: their T_fit/T_kin is {}–{} over {} runs (the ideal gas ignores excluded volume).",
            sig(lo, 3),
            sig(hi, 3),
            ideal.len()
        ));
    }
    s.notes.extend(thin_window_note(inp.fits.rows()));
    if shown.is_empty() {
        return s;
    }
    match tfit_vs_tkin(&shown) {
        Ok(svg) => {
            let caption = format!(
                "{} fits of {} models; identity line in green.",
                shown.len(),
                {
                    let mut m: Vec<&str> = shown.iter().map(|f| f.model.as_str()).collect();
                    m.sort();
                    m.dedup();
                    m.len()
                }
            );
            push(
                out,
                &mut s,
                Fig {
                    file: "fig-tfit-tkin.svg".into(),
                    alt: "fitted against kinetic temperature".into(),
                    caption,
                },
                "tfit-vs-tkin",
                "",
                svg,
            );
        }
        Err(e) => s
            .notes
            .push(format!("the T_fit figure could not be drawn: {e}")),
    }
    s
}

/// The global-EOS fits resting on less than half a layer of fluid (as `fit` and `run`
/// warn), as one note.
fn thin_window_note(fits: &[FitRec]) -> Option<String> {
    use crate::stages::fit::THIN_WINDOW_LAYERS;
    let thin: Vec<String> = fits
        .iter()
        .filter(|f| f.model == "luding" && f.mu_window < THIN_WINDOW_LAYERS)
        .map(|f| {
            format!(
                "{} (T_fit/T_kin = {}: {} layers in {} bins)",
                f.run,
                sig(f.t_fit / f.t_kin, 4),
                sig(f.mu_window, 2),
                f.n_points
            )
        })
        .collect();
    (!thin.is_empty()).then(|| {
        format!(
            "Thin fit windows (under {THIN_WINDOW_LAYERS} layers of fluid above the ordered region; T_fit rests on a few disks): {}.",
            thin.join("; ")
        )
    })
}

fn tc_section(inp: &Inputs, out: &mut Vec<Rendered>) -> Section {
    let mut s = Section {
        id: "tc".into(),
        title: "Critical temperature in SI against m g D".into(),
        intro: "T_c = (μ/h0) m g D: per parameter set with known SI scales (table <code>regressions</code>, columns <code>tc_j</code>, \
<code>tc_est_j</code>, <code>energy_unit_j</code>), the theory and the estimates −a/b of the OLS lines, against the set's energy unit m g D."
            .into(),
        ..Default::default()
    };
    if let Some(m) = inp.regressions.missing() {
        s.notes.push(format!("No regressions: {m}."));
        return s;
    }
    let si: Vec<&RegRec> = inp
        .regressions
        .rows()
        .iter()
        .filter(|r| r.energy_unit_j.is_finite())
        .collect();
    if si.is_empty() {
        s.notes.push(
            "No parameter set has SI scales (diameter, mass and gravity in the catalog, shared by its runs): nothing to draw in J.".into(),
        );
        return s;
    }
    let mut sets: Vec<&str> = si.iter().map(|r| r.set.as_str()).collect();
    sets.sort();
    sets.dedup();
    match tc_vs_energy(&si) {
        Ok(svg) => {
            let caption = format!(
                "{} parameter set(s) with SI scales: {}.",
                sets.len(),
                esc(&sets.join(", "))
            );
            push(
                out,
                &mut s,
                Fig {
                    file: "fig-tc-energy.svg".into(),
                    alt: "critical temperature against m g D".into(),
                    caption,
                },
                "tc-vs-energy",
                "",
                svg,
            );
        }
        Err(e) => s
            .notes
            .push(format!("the T_c figure could not be drawn: {e}")),
    }
    s
}

fn summary_section(
    inp: &Inputs,
    zeta_seen: Option<(String, f64, f64)>,
    opts: &ReportOptions,
) -> Section {
    let docs = opts.docs_href.trim_end_matches('/');
    let mut s = Section {
        id: "summary".into(),
        title: "Summary and the seed's figures".into(),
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

#[cfg(test)]
mod tests {
    use super::*;

    fn fit_rec(run: &str, model: &str, mu_window: f64) -> FitRec {
        FitRec {
            run: run.into(),
            settings_id: "s".into(),
            profile_key: "p".into(),
            model: model.into(),
            t_fit: 0.38,
            t_fit_err: 0.005,
            t_fit_err_jk4: 0.004,
            t_kin: 0.40,
            t_kin_err: 0.001,
            z0: 21.5,
            window: (21.5, 23.0),
            mu_window,
            redchi: 0.4,
            chi2: 0.8,
            n_points: 3.0,
            mu: 20.0,
            region: "fluid".into(),
            converged: true,
        }
    }

    #[test]
    fn thin_windows_of_the_global_eos_are_noted_with_their_numbers() {
        let fits = [
            fit_rec("cold", "luding", 0.057),
            fit_rec("cold", "enskog", 0.057),
            fit_rec("warm", "luding", 3.2),
        ];
        let note = thin_window_note(&fits).expect("one thin window");
        assert!(
            note.contains("cold (T_fit/T_kin = 0.9500: 0.057 layers in 3 bins)"),
            "{note}"
        );
        assert!(
            !note.contains("warm") && note.matches("cold").count() == 1,
            "{note}"
        );
        assert!(thin_window_note(&fits[2..]).is_none());
    }
}
