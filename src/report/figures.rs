//! # The report's figures (SVG, drawn with plotters)
//!
//! Every figure is a function of typed rows ([`super::data`]) that returns the SVG text,
//! with its legend below the plot (never over the data) and one colour per EOS model
//! ([`model_color`]) in every figure.
//! Axes carry their units: lengths in `D`, temperatures in `m g D` (reduced) or J (SI),
//! frozen layers in layers of `L/D` disks. Text is plain SVG `<text>` (no font files:
//! the browser lays it out).
//!
//! - [`profile_fit`]: measured `nu(z)` of one run with block errors (slice-area fractions
//!   by default, [`Density`]), and the fitted model curves recomputed with [`Profile`]:
//!   the EOS profile of mass `mu_window` with its base at `z0`, at `T_fit`, as bin means
//!   over the fit window (the seed's Figs. 2–6; Fig. 1, the whole bed, is
//!   [`super::whole_bed`]);
//! - [`zeta_vs_t`]: frozen layers against `T_fit` for one parameter set, with the theory
//!   `mu (1 - T/T_c)` and the OLS lines of `regressions` (the seed's Fig. 7);
//! - [`tfit_vs_tkin`]: fitted against kinetic temperature, with the identity;
//! - [`tc_vs_energy`]: `T_c` in J against `m g D` in J across parameter sets, with the
//!   proportionality `T_c = T_c* m g D`.

use std::str::FromStr;

use plotters::prelude::*;

use super::data::{FitRec, FrozenRec, ProfileRec, RegRec};
use super::plot::{
    chart, clip, figure, plain, pm, sig, span, Axes, Chart, Entry, FigResult, Key, DATA, ENSKOG,
    FROZEN, GLOBAL, IDEAL, OTHER_MODEL, SECOND, THEORY, WINDOW,
};
use crate::eos::{Eos, Model};
use crate::profile::Profile;

/// Readable model names.
pub fn model_label(model: &str) -> &str {
    match model {
        "luding" => "global EOS (Luding)",
        "enskog" => "Enskog (P4 only)",
        "ideal" => "ideal gas",
        "henderson" => "Henderson",
        "luding-tz" => "global EOS in the measured T(z)",
        "luding-tz-linear" => "global EOS in a fitted linear T(z)",
        other => other,
    }
}

/// Drawing order of the models: the global EOS first, so the others show on top.
pub fn model_rank(model: &str) -> u8 {
    match model {
        "luding" => 0,
        "enskog" => 1,
        "ideal" => 3,
        _ => 2,
    }
}

/// The colour of a model, the same in every figure.
pub fn model_color(model: &str) -> RGBColor {
    match model {
        "luding" => GLOBAL,
        "enskog" => ENSKOG,
        "ideal" => IDEAL,
        "luding-tz" => SECOND,
        "luding-tz-linear" => FROZEN,
        _ => OTHER_MODEL,
    }
}

/// The key of a model's curve: the P4-only model dashed (it lies on the global EOS in
/// the fluid), the others solid.
pub fn model_key(model: &str) -> Key {
    let c = model_color(model);
    if model == "enskog" {
        Key::Dashed(c)
    } else {
        Key::Line(c)
    }
}

/// Draw a model curve with its key, cut at the edge of the plot.
pub(crate) fn draw_model_line(c: &mut Chart, model: &str, pts: &[(f64, f64)]) -> FigResult<()> {
    let (x, y) = (c.x_range(), c.y_range());
    for part in clip(pts, (x.start, x.end), (y.start, y.end)) {
        match model_key(model) {
            Key::Dashed(col) => {
                c.draw_series(DashedLineSeries::new(part, 6, 4, col.stroke_width(2)))?;
            }
            _ => {
                c.draw_series(LineSeries::new(part, model_color(model).stroke_width(2)))?;
            }
        }
    }
    Ok(())
}

/// Which density a profile figure draws.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Density {
    /// Exact slice-area fractions (`nu_area`, binned with `--area`): bounded by close
    /// packing. Profiles binned without `--area` fall back to centre counts, with a note.
    #[default]
    Area,
    /// Centre counts per bin as an area fraction, `(pi/4) n D²` (`nu`): in the crystal
    /// they alias its rows and exceed close packing.
    Centres,
}

/// The measured density of a profile to draw: values, errors and whether they are slice
/// areas. A fit to slice areas draws slice areas whatever is asked (they are its data).
pub fn measured(p: &ProfileRec, want: Density, fit_area: bool) -> (&[f64], &[f64], bool) {
    let has_area = p.nu_area.iter().any(|v| v.is_finite());
    if has_area && (fit_area || want == Density::Area) {
        (&p.nu_area, &p.nu_area_err, true)
    } else {
        (&p.nu, &p.nu_err, false)
    }
}

/// The y-axis label of a measured density.
pub fn density_label(area: bool) -> &'static str {
    if area {
        "area fraction ν, disk slices (1)"
    } else {
        "area fraction ν = (π/4) n D², centre counts (1)"
    }
}

/// Fitted model curve: bin means of the EOS profile of `mu_window` layers at `T_fit`
/// with its base at `z0`, over the bins of `edges` inside the fit window.
pub fn model_curve(fit: &FitRec, edges: &[f64]) -> Result<Vec<(f64, f64)>, String> {
    let model = Model::from_str(&fit.model).map_err(|e| e.to_string())?;
    let eos = Eos::with_model(model);
    let p = Profile::new(&eos, fit.mu_window, fit.t_fit, fit.z0).map_err(|e| e.to_string())?;
    let (lo, hi) = fit.window;
    let sub: Vec<f64> = edges
        .iter()
        .copied()
        .filter(|&e| e >= lo - 1e-9 && e <= hi + 1e-9)
        .collect();
    if sub.len() < 2 {
        return Err(format!(
            "the window {lo}–{hi} D holds no bin of the profile"
        ));
    }
    let mut means = Vec::new();
    p.bin_means(&sub, &mut means);
    Ok(sub
        .windows(2)
        .zip(means)
        .map(|(e, m)| (0.5 * (e[0] + e[1]), m))
        .collect())
}

/// Measured points with vertical error bars.
pub(crate) fn draw_measured(c: &mut Chart, z: &[f64], v: &[f64], e: &[f64]) -> FigResult<()> {
    let pts = || {
        z.iter()
            .zip(v.iter().zip(e))
            .filter(|(z, (v, _))| z.is_finite() && v.is_finite())
    };
    c.draw_series(
        pts()
            .filter(|(_, (_, e))| e.is_finite())
            .map(|(&z, (&v, &e))| {
                ErrorBar::new_vertical(z, v - e, v, v + e, DATA.stroke_width(1), 3)
            }),
    )?;
    c.draw_series(pts().map(|(&z, (&v, _))| Circle::new((z, v), 2, DATA.filled())))?;
    Ok(())
}

/// The seed's Figs. 2–6 for one run: `nu(z)` with error bars (slice-area fractions unless
/// `want` is [`Density::Centres`] or the profile has none), the fitted model curves over
/// the fit window (shaded), and the legend below. Returns the SVG, whether slice areas
/// were drawn, and notes on curves that could not be computed.
pub fn profile_fit(
    run: &str,
    p: &ProfileRec,
    fits: &[&FitRec],
    want: Density,
) -> FigResult<(String, bool, Vec<String>)> {
    let mids: Vec<f64> = p.edges.windows(2).map(|e| 0.5 * (e[0] + e[1])).collect();
    let top =
        p.nu.iter()
            .rposition(|&v| v > 0.0)
            .map_or(*p.edges.last().unwrap_or(&1.0), |i| p.edges[i + 1]);
    let mut notes = Vec::new();
    let mut curves = Vec::new();
    let mut fits: Vec<&FitRec> = fits.to_vec();
    fits.sort_by_key(|f| model_rank(&f.model));
    let (nu, nu_err, area) = measured(p, want, fits.iter().any(|f| f.area));
    for f in fits.iter().copied() {
        let curve = if super::field::is_field(&f.model) {
            super::field::nu_curve(f, p)
        } else {
            model_curve(f, &p.edges)
        };
        match curve {
            Ok(c) => curves.push((f, c)),
            Err(e) => notes.push(format!("{} curve of run {run}: {e}", model_label(&f.model))),
        }
    }
    let ymax = nu
        .iter()
        .zip(nu_err)
        .map(|(v, e)| v + if e.is_finite() { *e } else { 0.0 })
        .chain(curves.iter().flat_map(|(_, c)| c.iter().map(|q| q.1)))
        .fold(0.0f64, |a, b| if b.is_finite() { a.max(b) } else { a });
    let ytop = 1.06 * ymax.max(1e-3);
    let global = fits.iter().find(|f| f.model == "luding").or(fits.first());
    let title = match global {
        Some(g) => format!(
            "{run}: T_kin = {}, T_fit = {} m g D ({})",
            pm(g.t_kin, g.t_kin_err, 4),
            pm(g.t_fit, g.t_fit_err, 4),
            g.model
        ),
        None => format!("run {run}"),
    };
    let mut entries = Vec::new();
    if let Some(g) = global {
        entries.push(Entry::new(
            Key::Band(WINDOW),
            format!("fit window {}–{} D", plain(&g.window.0), plain(&g.window.1)),
        ));
    }
    entries.push(Entry::new(
        Key::Dot(DATA),
        if area {
            "measured ν, slice areas (± block SE)"
        } else {
            "measured ν, centre counts (± block SE)"
        },
    ));
    for (f, _) in &curves {
        entries.push(Entry::new(
            model_key(&f.model),
            format!(
                "{}: T_fit = {}, χ²/dof = {}{}",
                model_label(&f.model),
                pm(f.t_fit, f.t_fit_err, 4),
                sig(f.redchi, 3),
                if f.model_ok {
                    ""
                } else {
                    " — fails the model check"
                }
            ),
        ));
    }
    let text = figure((760, 440), &entries, |root| {
        let mut c = chart(
            root,
            &Axes {
                title: &title,
                x: (0.0, top.max(1.0)),
                y: (0.0, ytop),
                x_desc: "height z (D)",
                y_desc: density_label(area),
                x_sci: false,
                y_sci: false,
            },
        )?;
        if let Some(g) = global {
            let (lo, hi) = g.window;
            c.draw_series(std::iter::once(Rectangle::new(
                [(lo, 0.0), (hi, ytop)],
                WINDOW.mix(0.25).filled(),
            )))?;
        }
        draw_measured(&mut c, &mids, nu, nu_err)?;
        for (f, pts) in &curves {
            draw_model_line(&mut c, &f.model, pts)?;
        }
        Ok(())
    })?;
    Ok((text, area, notes))
}

/// The seed's Fig. 7 for one parameter set: `zeta_f` (mobility ± SE, density) against
/// `T_fit`, the theory `mu (1 - T/T_c)` and the regressions' lines, and Eq. 16 at `T_kin`
/// (one reading of the seed's own procedure; `regress` measure `eq16`, `t_source = fit`).
pub fn zeta_vs_t(set: &str, rows: &[&FrozenRec], regs: &[&RegRec]) -> FigResult<String> {
    let mu = rows.first().map_or(f64::NAN, |r| r.mu);
    let tc = rows.first().map_or(f64::NAN, |r| r.tc);
    let xmax = rows
        .iter()
        .map(|r| r.t_fit.0 + r.t_fit.1.max(0.0))
        .chain([tc])
        .chain(regs.iter().map(|r| r.tc_est.0))
        .filter(|v| v.is_finite())
        .fold(0.0f64, f64::max)
        * 1.08;
    let ymax = rows
        .iter()
        .flat_map(|r| {
            [
                r.zeta_mobility.0 + r.zeta_mobility.1.max(0.0),
                r.zeta_density,
            ]
        })
        .chain([mu])
        .filter(|v| v.is_finite())
        .fold(0.0f64, f64::max)
        * 1.06;
    let title = format!(
        "set {set}: frozen layers against T (μ = {}, T_c = {} m g D)",
        sig(mu, 4),
        sig(tc, 5)
    );
    // Lines of the regressions (through three runs or more: fewer leave no error).
    let lines: Vec<(&str, RGBColor, &RegRec)> = [("mobility", DATA), ("density", SECOND)]
        .into_iter()
        .filter_map(|(m, col)| {
            regs.iter()
                .find(|r| r.measure == m && r.t_source == "fit")
                .filter(|r| r.slope.0.is_finite() && r.intercept.is_finite() && r.n >= 3.0)
                .map(|r| (m, col, *r))
        })
        .collect();
    let mut entries = Vec::new();
    let theory = tc.is_finite() && mu.is_finite();
    if theory {
        entries.push(Entry::new(
            Key::Line(THEORY),
            format!("theory μ (1 − T/T_c), slope {} /(m g D)", sig(-mu / tc, 4)),
        ));
    }
    for (m, col, r) in &lines {
        entries.push(Entry::new(
            Key::Dashed(*col),
            format!(
                "OLS {m}: slope {} /(m g D), n = {}",
                pm(r.slope.0, r.slope.1, 4),
                r.n
            ),
        ));
    }
    entries.push(Entry::new(
        Key::Dot(DATA),
        "ζ_f by mobility (cage test), ± SE",
    ));
    entries.push(Entry::new(
        Key::Triangle(SECOND),
        "ζ_f by density (ν > ν_th)",
    ));
    entries.push(Entry::new(
        Key::Cross(THEORY),
        "Eq. 16 at T_kin (measure eq16, t_source fit: not a count)",
    ));
    figure((760, 460), &entries, |root| {
        let mut c = chart(
            root,
            &Axes {
                title: &title,
                x: (0.0, xmax.max(1e-6)),
                y: (0.0, ymax.max(1.0)),
                x_desc: "temperature T_fit (m g D)",
                y_desc: "frozen layers ζ_f (layers)",
                x_sci: false,
                y_sci: false,
            },
        )?;
        if theory {
            let pts = vec![(0.0, mu), (tc, 0.0), (xmax, 0.0)];
            c.draw_series(LineSeries::new(pts, THEORY.stroke_width(2)))?;
        }
        for (_, col, r) in &lines {
            let (b, a) = (r.slope.0, r.intercept);
            let x_end = if b < 0.0 {
                (-a / b).clamp(0.0, xmax)
            } else {
                xmax
            };
            for part in clip(
                &[(0.0, a), (x_end, a + b * x_end)],
                (0.0, xmax),
                (0.0, ymax.max(1.0)),
            ) {
                c.draw_series(DashedLineSeries::new(part, 8, 4, col.stroke_width(1)))?;
            }
        }
        c.draw_series(
            rows.iter()
                .filter(|r| r.zeta_mobility.1.is_finite())
                .map(|r| {
                    let (z, e) = r.zeta_mobility;
                    ErrorBar::new_vertical(r.t_fit.0, z - e, z, z + e, DATA.stroke_width(1), 5)
                }),
        )?;
        c.draw_series(rows.iter().filter(|r| r.t_fit.1.is_finite()).map(|r| {
            let (t, e) = r.t_fit;
            ErrorBar::new_horizontal(r.zeta_mobility.0, t - e, t, t + e, DATA.stroke_width(1), 5)
        }))?;
        c.draw_series(
            rows.iter()
                .map(|r| Circle::new((r.t_fit.0, r.zeta_mobility.0), 4, DATA.filled())),
        )?;
        c.draw_series(
            rows.iter()
                .map(|r| TriangleMarker::new((r.t_fit.0, r.zeta_density), 5, SECOND.filled())),
        )?;
        c.draw_series(
            rows.iter()
                .filter(|r| r.zeta_eq16_kin.is_finite())
                .map(|r| Cross::new((r.t_fit.0, r.zeta_eq16_kin), 4, THEORY.stroke_width(2))),
        )?;
        Ok(())
    })
}

/// `T_fit` against `T_kin` for every run, per model (the ideal gas is left out: its
/// temperatures are several times larger), with the identity line.
pub fn tfit_vs_tkin(fits: &[&FitRec]) -> FigResult<String> {
    let (lo, hi) = span(
        fits.iter().flat_map(|f| {
            [
                f.t_kin - f.t_kin_err.max(0.0),
                f.t_kin + f.t_kin_err.max(0.0),
                f.t_fit,
            ]
        }),
        false,
    );
    let lo = lo.max(0.0);
    let mut models: Vec<&str> = fits.iter().map(|f| f.model.as_str()).collect();
    models.sort_by_key(|m| (model_rank(m), m.to_string()));
    models.dedup();
    let mut entries = vec![Entry::new(Key::Line(THEORY), "identity T_fit = T_kin")];
    for m in &models {
        let n = fits.iter().filter(|f| f.model == *m).count();
        entries.push(Entry::new(
            Key::Dot(model_color(m)),
            format!("{} ({n} runs)", model_label(m)),
        ));
    }
    figure((640, 540), &entries, |root| {
        let mut c = chart(
            root,
            &Axes {
                title: "fitted against kinetic temperature, every run",
                x: (lo, hi),
                y: (lo, hi),
                x_desc: "kinetic temperature T_kin (m g D)",
                y_desc: "fitted temperature T_fit (m g D)",
                x_sci: false,
                y_sci: false,
            },
        )?;
        c.draw_series(LineSeries::new(
            vec![(lo, lo), (hi, hi)],
            THEORY.stroke_width(1),
        ))?;
        for m in models {
            let col = model_color(m);
            let rows: Vec<&&FitRec> = fits.iter().filter(|f| f.model == m).collect();
            c.draw_series(rows.iter().filter(|f| f.t_fit_err.is_finite()).map(|f| {
                let e = f.t_fit_err;
                ErrorBar::new_vertical(
                    f.t_kin,
                    f.t_fit - e,
                    f.t_fit,
                    f.t_fit + e,
                    col.stroke_width(1),
                    4,
                )
            }))?;
            c.draw_series(rows.iter().filter(|f| f.t_kin_err.is_finite()).map(|f| {
                let e = f.t_kin_err;
                ErrorBar::new_horizontal(
                    f.t_fit,
                    f.t_kin - e,
                    f.t_kin,
                    f.t_kin + e,
                    col.stroke_width(1),
                    4,
                )
            }))?;
            let size = if m == "luding" { 5 } else { 3 };
            c.draw_series(
                rows.iter()
                    .map(|f| Circle::new((f.t_kin, f.t_fit), size, col.filled())),
            )?;
        }
        Ok(())
    })
}

/// `T_c` in J against `m g D` in J, one point per parameter set with known SI scales:
/// the theory `T_c* m g D` and the estimates `-a/b` of the regressions (mobility and
/// density against `T_fit`), with the theory proportionality (one line per `mu`) and a
/// least-squares line through the origin for each estimate and `mu` (theory makes the
/// constant depend on `mu`). Lines are cut where they leave the plot; sets whose line
/// rests on fewer than three runs (no error) show no estimate.
pub fn tc_vs_energy(regs: &[&RegRec]) -> FigResult<String> {
    // A line through fewer than three runs has no error: its estimate is not shown.
    let pick = |m: &str| -> Vec<&RegRec> {
        regs.iter()
            .copied()
            .filter(|r| {
                r.measure == m && r.t_source == "fit" && r.energy_unit_j.is_finite() && r.n >= 3.0
            })
            .collect()
    };
    let (mob, den) = (pick("mobility"), pick("density"));
    let xmax = 1.12
        * mob
            .iter()
            .chain(&den)
            .map(|r| r.energy_unit_j)
            .fold(0.0f64, f64::max);
    let ymax = 1.1
        * mob
            .iter()
            .chain(&den)
            .flat_map(|r| [r.tc_j, r.tc_est_j.0 + r.tc_est_j.1.max(0.0)])
            .filter(|v| v.is_finite())
            .fold(0.0f64, f64::max);
    let mut mus: Vec<(f64, f64)> = mob.iter().chain(&den).map(|r| (r.mu, r.tc)).collect();
    mus.sort_by(|a, b| a.0.total_cmp(&b.0));
    mus.dedup_by(|a, b| (a.0 - b.0).abs() <= 1e-9 * b.0);
    let same_mu = |r: &RegRec, mu: f64| (r.mu - mu).abs() <= 1e-9 * mu;
    let (xmax, ymax) = (xmax.max(1e-30), ymax.max(1e-30));
    let ray = |k: f64| clip(&[(0.0, 0.0), (xmax, k * xmax)], (0.0, xmax), (0.0, ymax));
    // Dash patterns tell the systems (one per mu) apart.
    let dashes = [(8u32, 4u32), (3, 3), (12, 3), (2, 6)];
    let measures = [(&mob, DATA, "mobility"), (&den, SECOND, "density")];
    // One least-squares line through the origin per system (mu): theory makes the
    // proportionality constant depend on mu, so one line across systems means nothing.
    let through_origin = |rows: &[&RegRec], mu: f64| {
        let (sxy, sxx) = rows
            .iter()
            .filter(|r| same_mu(r, mu) && r.tc_est_j.0.is_finite())
            .fold((0.0, 0.0), |(a, b), r| {
                (
                    a + r.energy_unit_j * r.tc_est_j.0,
                    b + r.energy_unit_j.powi(2),
                )
            });
        (sxx > 0.0).then(|| sxy / sxx)
    };
    let mut entries = Vec::new();
    for (k, (mu, tc)) in mus.iter().enumerate() {
        let label = format!(
            "theory T_c = (μ/h0) m g D = {} m g D (μ = {mu})",
            sig(*tc, 5)
        );
        entries.push(Entry::new(
            if k == 0 {
                Key::Line(THEORY)
            } else {
                Key::Dashed(THEORY)
            },
            label,
        ));
    }
    entries.push(Entry::new(Key::Cross(THEORY), "theory T_c of each set"));
    for (rows, col, what) in measures {
        if !rows.iter().any(|r| r.tc_est_j.0.is_finite()) {
            continue;
        }
        entries.push(Entry::new(
            Key::Dot(col),
            format!("estimate −a/b ({what}, T_fit)"),
        ));
        for (mu, _) in &mus {
            if let Some(k) = through_origin(rows, *mu) {
                entries.push(Entry::new(
                    Key::Dashed(col),
                    format!(
                        "through the origin: T_c = {} m g D ({what}, μ = {mu})",
                        sig(k, 4)
                    ),
                ));
            }
        }
    }
    figure((680, 500), &entries, |root| {
        let mut c = chart(
            root,
            &Axes {
                title: "critical temperature against m g D, per parameter set",
                x: (0.0, xmax),
                y: (0.0, ymax),
                x_desc: "energy unit m g D (J)",
                y_desc: "critical temperature T_c (J)",
                x_sci: true,
                y_sci: true,
            },
        )?;
        for (k, (_, tc)) in mus.iter().enumerate() {
            let (size, gap) = dashes[k % dashes.len()];
            for part in ray(*tc) {
                if k == 0 {
                    c.draw_series(LineSeries::new(part, THEORY.stroke_width(2)))?;
                } else {
                    c.draw_series(DashedLineSeries::new(
                        part,
                        size,
                        gap,
                        THEORY.stroke_width(2),
                    ))?;
                }
            }
        }
        c.draw_series(
            mob.iter()
                .map(|r| Cross::new((r.energy_unit_j, r.tc_j), 5, THEORY.stroke_width(2))),
        )?;
        for (rows, col, _) in measures {
            let shown: Vec<&&RegRec> = rows.iter().filter(|r| r.tc_est_j.0.is_finite()).collect();
            c.draw_series(shown.iter().filter(|r| r.tc_est_j.1.is_finite()).map(|r| {
                let (t, e) = r.tc_est_j;
                ErrorBar::new_vertical(r.energy_unit_j, t - e, t, t + e, col.stroke_width(1), 5)
            }))?;
            c.draw_series(
                shown
                    .iter()
                    .map(|r| Circle::new((r.energy_unit_j, r.tc_est_j.0), 4, col.filled())),
            )?;
            for (k, (mu, _)) in mus.iter().enumerate() {
                if let Some(slope) = through_origin(rows, *mu) {
                    let (size, gap) = dashes[k % dashes.len()];
                    for part in ray(slope) {
                        c.draw_series(DashedLineSeries::new(part, size, gap, col.stroke_width(1)))?;
                    }
                }
            }
        }
        Ok(())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn reg(set: &str, mu: f64, tc: f64, e: f64, n: f64, est: f64) -> RegRec {
        RegRec {
            set: set.into(),
            settings_id: "s".into(),
            measure: "mobility".into(),
            t_source: "fit".into(),
            n,
            mu,
            tc,
            slope: (-mu / tc, 0.1),
            intercept: mu,
            tc_est: (est, 0.02),
            slope_theory: -mu / tc,
            pct_diff: 0.0,
            energy_unit_j: e,
            slope_si: (-mu / tc / e, 0.1 / e),
            slope_theory_si: -mu / tc / e,
            tc_j: tc * e,
            tc_est_j: (est * e, 0.02 * e),
        }
    }

    #[test]
    fn tc_figure_fits_each_system_apart_and_leaves_out_lines_without_an_error() {
        let regs = [
            reg("a", 20.0, 1.34, 1e-11, 10.0, 1.86),
            reg("b", 20.0, 1.34, 2e-11, 10.0, 1.86),
            reg("c", 40.0, 2.68, 1.5e-11, 10.0, 3.99),
            // Two runs: a line with no error, and no estimate to draw.
            reg("c-driven", 40.0, 2.68, 1.5e-11, 2.0, f64::NAN),
        ];
        let all: Vec<&RegRec> = regs.iter().collect();
        let svg = tc_vs_energy(&all).unwrap();
        for label in [
            "through the origin: T_c = 1.860 m g D (mobility, μ = 20)",
            "through the origin: T_c = 3.990 m g D (mobility, μ = 40)",
            "(μ = 20)",
            "(μ = 40)",
        ] {
            assert!(svg.contains(label), "{label}");
        }
        let without: Vec<&RegRec> = regs[..3].iter().collect();
        let count = |s: &str| s.matches("<circle").count();
        assert_eq!(count(&svg), count(&tc_vs_energy(&without).unwrap()));
    }
}
