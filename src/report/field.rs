//! # Driven beds in the report: the temperature field beside the density
//!
//! For a run fitted with a temperature-field model (`luding-tz`, `luding-tz-linear`,
//! [`crate::stages::fit_field`]), the report draws
//! - in the density figure, the field models' curves beside the isothermal ones
//!   ([`nu_curve`]: the profile of the window's mass `mu_window` above `z_base` in the
//!   model's field, [`FieldProfile`], as bin means over the window);
//! - beside it, [`temperature_panel`]: the measured `t_kin_bin` with its block errors, the
//!   smoothed field `luding-tz` uses, the fitted linear field, and the isothermal fits'
//!   `T_fit` over the window, titled with the model that describes the run (the one that
//!   passes the model check, [`crate::analysis::model_check`]).
//!
//! Temperatures in `m g D`, heights in `D`.

use plotters::prelude::*;

use super::data::{FitRec, ProfileRec};
use super::figures::{draw_measured, draw_model_line, model_key, model_label};
use super::plot::{chart, figure, pm, sig, Axes, Entry, FigResult, Key, DATA, WINDOW};
use crate::analysis::field_fit::MeasuredField;
use crate::eos::{Eos, Model};
use crate::profile::field::{FieldProfile, TemperatureField};
use crate::stages::fit::{FIELD_MODEL, LINEAR_MODEL};

/// Whether `model` is one of the temperature-field models.
pub fn is_field(model: &str) -> bool {
    model == FIELD_MODEL || model == LINEAR_MODEL
}

/// The bin edges of `p` inside `fit`'s window, with the index of the first bin.
fn window_bins(fit: &FitRec, p: &ProfileRec) -> Result<(usize, Vec<f64>), String> {
    let (lo, hi) = fit.window;
    let first = p.edges.iter().position(|&e| e >= lo - 1e-9);
    let sub: Vec<f64> = p
        .edges
        .iter()
        .copied()
        .filter(|&e| e >= lo - 1e-9 && e <= hi + 1e-9)
        .collect();
    match first {
        Some(i) if sub.len() >= 2 => Ok((i, sub)),
        _ => Err(format!(
            "the window {lo}–{hi} D holds no bin of the profile"
        )),
    }
}

/// The temperature field of a field-model fit on `p`'s window: `(field, its points (z, T)
/// to draw)`.
pub fn field_of(
    fit: &FitRec,
    p: &ProfileRec,
) -> Result<(TemperatureField, Vec<(f64, f64)>), String> {
    let (first, sub) = window_bins(fit, p)?;
    let n = sub.len() - 1;
    let mids: Vec<f64> = sub.windows(2).map(|e| 0.5 * (e[0] + e[1])).collect();
    if fit.model == LINEAR_MODEL {
        if !fit.t_slope.is_finite() {
            return Err("the fit has no t_slope".into());
        }
        let f = TemperatureField::Linear {
            t0: fit.t_fit,
            slope: fit.t_slope,
        };
        let pts = [fit.z0, sub[n]]
            .iter()
            .map(|&z| (z, fit.t_fit + fit.t_slope * (z - fit.z0)))
            .collect();
        return Ok((f, pts));
    }
    let t = p
        .t_kin_bin
        .get(first..first + n)
        .ok_or("the profile has no t_kin_bin")?;
    let e = p
        .t_kin_bin_err
        .get(first..first + n)
        .ok_or("the profile has no t_kin_bin_err")?;
    let smooth = if fit.field_smooth.is_finite() {
        fit.field_smooth
    } else {
        crate::analysis::field_fit::DEFAULT_SMOOTH
    };
    let m = MeasuredField::smooth(&mids, t, e, smooth).map_err(|e| e.to_string())?;
    let pts = m.z.iter().copied().zip(m.t.iter().copied()).collect();
    Ok((m.field().map_err(|e| e.to_string())?, pts))
}

/// The density curve of a field-model fit: bin means over its window (see module docs).
pub fn nu_curve(fit: &FitRec, p: &ProfileRec) -> Result<Vec<(f64, f64)>, String> {
    let (field, _) = field_of(fit, p)?;
    let (_, sub) = window_bins(fit, p)?;
    let eos = Eos::with_model(Model::Luding);
    let prof = FieldProfile::new(&eos, fit.mu_window, field, fit.z0).map_err(|e| e.to_string())?;
    let mut means = Vec::new();
    prof.bin_means(&sub, &mut means);
    Ok(sub
        .windows(2)
        .zip(means)
        .map(|(e, m)| (0.5 * (e[0] + e[1]), m))
        .collect())
}

/// The sentence of which model describes the run: those of `fits` that pass the model
/// check, by name, or that none does.
pub fn verdict(fits: &[&FitRec]) -> String {
    let ok: Vec<&str> = fits
        .iter()
        .filter(|f| f.model_ok)
        .map(|f| model_label(&f.model))
        .collect();
    let bad: Vec<&str> = fits
        .iter()
        .filter(|f| !f.model_ok)
        .map(|f| model_label(&f.model))
        .collect();
    match (ok.is_empty(), bad.is_empty()) {
        (false, true) => format!("every model passes the model check ({})", ok.join(", ")),
        (false, false) => format!(
            "described by {}; not by {} (they fail the model check: their T_fit is not the bed's temperature)",
            ok.join(", "),
            bad.join(", ")
        ),
        (true, _) => format!(
            "no model describes it: all fail the model check ({})",
            bad.join(", ")
        ),
    }
}

/// The `T_kin(z)` panel of a driven run (module docs); `None` when no fit of `fits` is a
/// field model or the profile has no `t_kin_bin`.
pub fn temperature_panel(
    run: &str,
    p: &ProfileRec,
    fits: &[&FitRec],
) -> Option<FigResult<(String, Vec<String>)>> {
    if !fits.iter().any(|f| is_field(&f.model)) || p.t_kin_bin.iter().all(|t| !t.is_finite()) {
        return None;
    }
    let mids: Vec<f64> = p.edges.windows(2).map(|e| 0.5 * (e[0] + e[1])).collect();
    let top =
        p.nu.iter()
            .rposition(|&v| v > 0.0)
            .map_or(*p.edges.last().unwrap_or(&1.0), |i| p.edges[i + 1]);
    let mut notes = Vec::new();
    let mut lines: Vec<(&FitRec, Vec<(f64, f64)>)> = Vec::new();
    for f in fits.iter().copied() {
        if is_field(&f.model) {
            match field_of(f, p) {
                Ok((_, pts)) => lines.push((f, pts)),
                Err(e) => notes.push(format!("{} field of run {run}: {e}", model_label(&f.model))),
            }
        } else {
            lines.push((f, vec![(f.window.0, f.t_fit), (f.window.1, f.t_fit)]));
        }
    }
    let ymax = p
        .t_kin_bin
        .iter()
        .zip(&p.t_kin_bin_err)
        .map(|(t, e)| t + if e.is_finite() { *e } else { 0.0 })
        .chain(lines.iter().flat_map(|(_, l)| l.iter().map(|q| q.1)))
        .fold(0.0f64, |a, b| if b.is_finite() { a.max(b) } else { a });
    let window = fits.iter().find(|f| is_field(&f.model)).map(|f| f.window);
    let title = format!("{run}: kinetic temperature per bin and the models' fields");
    let mut entries = vec![Entry::new(
        Key::Dot(DATA),
        "measured T_kin per bin, t_kin_bin (± block SE)",
    )];
    if let Some((lo, hi)) = window {
        entries.insert(
            0,
            Entry::new(
                Key::Band(WINDOW),
                format!("fit window {}–{} D", sig(lo, 4), sig(hi, 4)),
            ),
        );
    }
    for (f, _) in &lines {
        let what = match f.model.as_str() {
            m if m == FIELD_MODEL => "the smoothed measured field (no free parameter)".to_string(),
            m if m == LINEAR_MODEL => format!(
                "fitted T(z) = t0 + slope (z − z_base): t0 = {}, slope = {} m g D/D",
                pm(f.t_fit, f.t_fit_err, 3),
                pm(f.t_slope, f.t_slope_err, 3)
            ),
            _ => format!("isothermal T_fit = {}", pm(f.t_fit, f.t_fit_err, 3)),
        };
        let mark = if f.model_ok {
            ""
        } else {
            " — fails the model check"
        };
        entries.push(Entry::new(
            model_key(&f.model),
            format!(
                "{}: {what}; χ²/dof = {}{mark}",
                model_label(&f.model),
                sig(f.redchi, 3)
            ),
        ));
    }
    let ytop = 1.06 * ymax.max(1e-3);
    let svg = figure((760, 400), &entries, |root| {
        let mut c = chart(
            root,
            &Axes {
                title: &title,
                x: (0.0, top.max(1.0)),
                y: (0.0, ytop),
                x_desc: "height z (D)",
                y_desc: "kinetic temperature T (m g D)",
                x_sci: false,
                y_sci: false,
            },
        )?;
        if let Some((lo, hi)) = window {
            c.draw_series(std::iter::once(Rectangle::new(
                [(lo, 0.0), (hi, ytop)],
                WINDOW.mix(0.25).filled(),
            )))?;
        }
        draw_measured(&mut c, &mids, &p.t_kin_bin, &p.t_kin_bin_err)?;
        for (f, pts) in &lines {
            draw_model_line(&mut c, &f.model, pts)?;
        }
        Ok(())
    });
    Some(svg.map(|s| (s, notes)))
}
