//! The sections of the report page: which rows each figure shows, captions and notes.

use std::collections::BTreeMap;

use super::bed::{bed_figure, frozen_bed};
use super::compare::{compare_section, ranking};
use super::data::{load, FitRec, FrozenRec, Inputs, RegRec, SettingsShown};
use super::figures::{
    density_label, model_label, profile_fit, tc_vs_energy, tfit_vs_tkin, zeta_vs_t, Density,
};
use super::html::{esc, Fig, Section};
use super::plot::{pm, sig};
use super::seed::{details_section, SEED_FIG8_LAYERS};
use super::summary::summarize;
use super::{slug, spread, Rendered, ReportOptions};
use crate::store::{RunEntry, Store};

/// What the page shows: the summary panel, the sections of figures in page order, the
/// figures to write, the settings shown and the line under the title.
pub(crate) struct Built {
    pub summary: Section,
    pub sections: Vec<Section>,
    pub rendered: Vec<Rendered>,
    pub settings: Vec<SettingsShown>,
    pub lede: String,
}

/// Everything the page needs.
pub(crate) fn build(store: &Store, opts: &ReportOptions) -> Built {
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
        compare_section(&inp, opts, &mut out),
        profile_section(&inp, opts, &mut out),
        zeta_section(&inp, &mut out),
    ];
    let (bed, zeta_seen) = bed_section(store, &inp, &runs, catalog_note, opts, &mut out);
    sections.push(bed);
    sections.push(tfit_section(&inp, &mut out));
    sections.push(tc_section(&inp, &mut out));
    sections.push(details_section(&inp, zeta_seen, opts));
    let sum = summarize(&inp, &runs, Some(&ranking(&inp.bed_fits)));
    let mut summary = Section {
        id: "summary".into(),
        title: "Summary: the study's answers".into(),
        extra: sum.html(),
        ..Default::default()
    };
    if let Some(m) = inp.fits.missing() {
        summary.notes.push(format!("No fits: {m}."));
    }
    summary.notes.extend(super::failed_note(&runs));
    let n_runs: usize = sum.sets.iter().map(|s| s.runs).sum();
    let lede = format!(
        "{n_runs} run(s) in {} parameter set(s). Reduced units: lengths in <i>D</i>, temperatures in <i>m g D</i>; SI values in J. The figures follow the summary; the store, build and settings are at the end.",
        sum.sets.len()
    );
    Built {
        summary,
        sections,
        rendered: out,
        settings: inp.settings,
        lede,
    }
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
        title: "The temperature fits (seed's Figs. 2–6)".into(),
        intro: "Measured area fraction ν(z) per bin with block-averaged standard errors (table <code>profiles</code>): the exact area of the disk slices in each bin, \
bounded by close packing (<code>frostbed report --centres</code> draws centre counts instead). The fitted model profiles (table <code>fits</code>, fluid window) are recomputed from T_fit: \
by hydrostatics the profile above the window's lower edge z_b depends only on T and the measured mass μ_w above it, so each curve is the EOS profile carrying μ_w layers \
with its base at z0, drawn as bin means over the fit window (shaded). The fits themselves use the centre counts (unless fitted with <code>--area</code>); \
in the fluid the two densities agree."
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
    let mut centres_only = Vec::new();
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
        match profile_fit(run, p, fits, opts.density) {
            Ok((svg, area, notes)) => {
                s.notes.extend(notes);
                if opts.density == Density::Area && !area {
                    centres_only.push(run.to_string());
                }
                let models: Vec<String> = fits
                    .iter()
                    .map(|f| {
                        let jk = if f.t_fit_err_jk4.is_finite() {
                            format!(", jackknife over quarters ±{}", sig(f.t_fit_err_jk4, 2))
                        } else {
                            String::new()
                        };
                        format!(
                            "{} T_fit = {}{jk} (χ²/dof {}, {} bins{})",
                            model_label(&f.model),
                            pm(f.t_fit, f.t_fit_err, 5),
                            sig(f.redchi, 3),
                            f.n_points,
                            if f.model_ok {
                                ""
                            } else {
                                "; fails the model check: not the bed's temperature"
                            }
                        )
                    })
                    .collect();
                let caption = format!(
                    "Look at the shaded fit window: the model curves should run through the measured points within their errors (χ²/dof near 1). \
Run <b>{}</b>: T_kin = {} m g D; fit window {}–{} D, model mass μ_w = {} layers above z0 = {} D; {}. Points: {}.",
                    esc(run),
                    pm(main.t_kin, main.t_kin_err, 5),
                    sig(main.window.0, 4),
                    sig(main.window.1, 4),
                    sig(main.mu_window, 4),
                    sig(main.z0, 4),
                    esc(&models.join("; ")),
                    esc(density_label(area))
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
                match super::field::temperature_panel(run, p, fits) {
                    Some(Ok((svg, notes))) => {
                        s.notes.extend(notes);
                        let caption = format!(
                            "Run <b>{}</b>: its kinetic temperature per bin (table <code>profiles</code>, column <code>t_kin_bin</code>) beside the density above. The isothermal fits assume one T over the shaded window; <code>luding-tz</code> solves the global EOS in the measured T(z), smoothed, with nothing fitted, and <code>luding-tz-linear</code> fits T(z) = t0 + slope (z − z_base). This run is {}.",
                            esc(run),
                            esc(&super::field::verdict(fits))
                        );
                        push(
                            out,
                            &mut s,
                            Fig {
                                file: format!("fig-tkin-{}.svg", slug(run)),
                                alt: format!(
                                    "kinetic temperature profile and model fields of run {run}"
                                ),
                                caption,
                            },
                            "temperature-field",
                            run,
                            svg,
                        );
                    }
                    Some(Err(e)) => s.notes.push(format!(
                        "run {run}: the temperature panel could not be drawn: {e}"
                    )),
                    None => {}
                }
            }
            Err(e) => s.notes.push(format!(
                "run {run}: the profile figure could not be drawn: {e}"
            )),
        }
    }
    if !centres_only.is_empty() {
        s.notes.push(format!(
            "{} run(s) were binned without --area and show centre counts, which alias the crystal's rows and exceed close packing there: {} (a pipeline with `[bin] area = true` bins both and fits the centre counts; `frostbed report --centres` draws centre counts throughout).",
            centres_only.len(),
            centres_only.join(", ")
        ));
    }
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
                    "Look at the dots against the green theory line μ (1 − T/T_c): counted frozen layers on it mean the bed freezes where theory says; a shallower dashed fit line means fewer layers freeze than predicted. \
Set <b>{}</b>: {} runs, μ = {}, T_c = {} m g D ({} EOS, ν_th = {}); cage window τ = {} sqrt(D/g), threshold δ = {} D.",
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
                "Look at where the dark frozen disks stop: that height is the frozen front, the layers the cage test counts. \
Run <b>{}</b> at T_fit = {} m g D = {} T_c: {} of {} disks frozen in the last of {} windows = {} layers \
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
                "Look at the distance of each dot from the green identity line: on it, the fitted temperature is the kinetic one. {} fits of {} models.",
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
                "Look at whether the estimates (dots) of one μ lie on one line through the origin: T_c in J then scales as m g D, as theory says. {} parameter set(s) with SI scales: {}.",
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

#[cfg(test)]
mod tests {
    use super::*;

    fn fit_rec(run: &str, model: &str, mu_window: f64) -> FitRec {
        FitRec {
            run: run.into(),
            set: "set".into(),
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
            area: false,
            model_ok: true,
            t_slope: f64::NAN,
            t_slope_err: f64::NAN,
            field_smooth: f64::NAN,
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
