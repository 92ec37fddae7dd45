//! # The seed's Fig. 1: one run's whole bed and the three equations of state
//!
//! A bed-window fit (`fit --window bed`, the pipeline's `[compare]`) describes the bed
//! above its window's base `z_b` by the EOS profile of the measured mass `mu_w` above
//! `z_b`, at the fitted `T*`. Hydrostatics continues that profile below `z_b` with the
//! same `T*`: `z(nu) = z_b + T* [F(nu_b) - F(nu)]` (`docs/theory.md`), down to where it
//! has carried the run's whole mass `mu`, i.e. where `nu Z(nu) = (pi/4) mu / T*`
//! ([`continue_fit`]). The figure draws each model's continued profile over the whole
//! bed, crystal included, against the measured slice-area fractions, and the residuals
//! (measured minus the model's bin mean) in a panel below.
//!
//! - The global EOS can carry any weight (its pressure diverges at close packing): its
//!   continuation ends at a base height, which is where the model puts the floor.
//! - P4 alone has a pressure maximum: below the height where it is reached the model has
//!   no profile, and the figure draws none (its bin means there are NaN, not 0).
//! - The ideal gas carries any weight at any density, past close packing: its curve
//!   leaves the plot at the top.
//!
//! Inside the fit window the continued profile is the fitted one: its χ² over the window
//! is the stored `chi2` (tested). Units: heights in `D`, densities are area fractions.

use std::f64::consts::FRAC_PI_4;
use std::str::FromStr;

use plotters::prelude::*;

use super::data::{FitRec, ProfileRec};
use super::figures::{draw_model_line, model_color, model_key, model_label, model_rank};
use super::plot::{clip, figure, plain, sig, Entry, FigResult, Key, DATA, REFERENCE, WINDOW};
use crate::eos::{Eos, Model};
use crate::profile::{solve_pressure, Profile, ProfileError};

/// Hexagonal close packing `pi / (2 sqrt 3)`.
const NU_MAX: f64 = 0.906_899_682_117_108_9;

/// One model's fitted profile, continued over the whole bed.
#[derive(Debug, Clone)]
pub struct Continued {
    /// EOS model name.
    pub model: String,
    /// Height where the continued profile begins (`D`): the model's floor where it carries
    /// the whole mass, else the height of its pressure maximum.
    pub base: f64,
    /// Whether the model carries the run's whole mass.
    pub carries: bool,
    /// Bin means of the continued profile over the given edges (1; NaN below `base` when
    /// the model cannot carry the mass there).
    pub means: Vec<f64>,
    /// Point values `(z, nu)` from `base` to the top edge, for the curve.
    pub curve: Vec<(f64, f64)>,
}

/// Continue the fitted profile of `fit` below its window to the whole mass `mu_total`
/// (layers), and evaluate it over `edges` (ascending, `D`).
pub fn continue_fit(fit: &FitRec, mu_total: f64, edges: &[f64]) -> Result<Continued, String> {
    let model = Model::from_str(&fit.model).map_err(|e| e.to_string())?;
    let eos = Eos::with_model(model);
    let t = fit.t_fit;
    let window = Profile::new(&eos, fit.mu_window, t, fit.z0).map_err(|e| e.to_string())?;
    let f_base = eos.eval(window.bottom()).f;
    let mass = mu_total.max(fit.mu_window);
    let (bottom, mass, carries) = match solve_pressure(&eos, FRAC_PI_4 * mass / t) {
        Ok(p) => (p, mass, true),
        Err(ProfileError::PressureTooHigh { max, .. }) => {
            // As much as the model can carry: just below its pressure maximum.
            let p = max * (1.0 - 1e-9);
            let pt = solve_pressure(&eos, p).map_err(|e| e.to_string())?;
            (pt, p * t / FRAC_PI_4, false)
        }
        Err(e) => return Err(e.to_string()),
    };
    let base = fit.z0 - t * (eos.eval(&bottom).f - f_base);
    if !base.is_finite() {
        return Err(format!("the continued {} profile has no base", fit.model));
    }
    // A profile's base is at z >= 0: evaluate one shifted up where the model's base lies
    // below the floor (a model too dilute to hold the bed above it).
    let shift = (-base).max(0.0);
    let prof = Profile::new(&eos, mass, t, base + shift).map_err(|e| e.to_string())?;
    let shifted: Vec<f64> = edges.iter().map(|e| e + shift).collect();
    let mut means = Vec::new();
    prof.bin_means(&shifted, &mut means);
    if !carries {
        for (m, lo) in means.iter_mut().zip(edges) {
            if *lo < base {
                *m = f64::NAN;
            }
        }
    }
    let (lo, hi) = (
        base.max(edges.first().copied().unwrap_or(0.0)),
        edges.last().copied().unwrap_or(base),
    );
    let n = 400;
    let zs: Vec<f64> = (0..=n)
        .map(|i| lo + (hi - lo) * i as f64 / n as f64)
        .collect();
    let mut nu = vec![0.0; zs.len()];
    let at: Vec<f64> = zs.iter().map(|z| z + shift).collect();
    prof.nu_at_sorted(&at, &mut nu);
    Ok(Continued {
        model: fit.model.clone(),
        base,
        carries,
        means,
        curve: zs.into_iter().zip(nu).collect(),
    })
}

/// What the figure of one run found, for its caption and the page.
#[derive(Debug, Clone)]
pub struct WholeBed {
    /// The SVG.
    pub svg: String,
    /// Each model's continuation, in drawing order.
    pub models: Vec<Continued>,
    /// Notes on models that could not be drawn.
    pub notes: Vec<String>,
}

/// The seed's Fig. 1 for one run: `p` is the bed-window binning (slice areas), `fits` its
/// bed-window fits (one per model), `fine` an optional finer slice-area profile of the
/// same run drawn as a thin line, `mu_total` the run's layers.
pub fn whole_bed(
    run: &str,
    p: &ProfileRec,
    fits: &[&FitRec],
    fine: Option<&ProfileRec>,
    mu_total: f64,
) -> FigResult<WholeBed> {
    let mids: Vec<f64> = p.edges.windows(2).map(|e| 0.5 * (e[0] + e[1])).collect();
    let (nu, err) = (&p.nu_area, &p.nu_area_err);
    let occupied = |q: &ProfileRec| {
        q.nu_area
            .iter()
            .rposition(|&v| v > 0.0)
            .map(|i| q.edges[i + 1])
    };
    let top = occupied(p)
        .into_iter()
        .chain(fine.and_then(occupied))
        .fold(1.0f64, f64::max);
    let mut fits: Vec<&FitRec> = fits.to_vec();
    fits.sort_by_key(|f| model_rank(&f.model));
    let mut notes = Vec::new();
    let mut models = Vec::new();
    let mut shown: Vec<&FitRec> = Vec::new();
    for f in fits {
        match continue_fit(f, mu_total, &p.edges) {
            Ok(c) => {
                models.push(c);
                shown.push(f);
            }
            Err(e) => notes.push(format!(
                "run {run}: the {} curve over the whole bed could not be drawn: {e}",
                model_label(&f.model)
            )),
        }
    }
    let window = shown.first().map(|f| f.window);
    let ytop = nu
        .iter()
        .zip(err)
        .map(|(v, e)| v + e.max(0.0))
        .filter(|v| v.is_finite())
        .fold(NU_MAX, f64::max)
        * 1.06;
    let res: Vec<Vec<f64>> = models
        .iter()
        .map(|c| nu.iter().zip(&c.means).map(|(d, m)| d - m).collect())
        .collect();
    // The residual panel's range: the data's errors and the residuals of every model but
    // the ideal gas, whose run-away below the fluid is cut at the panel's edge.
    let r = res
        .iter()
        .zip(&models)
        .filter(|(_, c)| c.model != "ideal")
        .flat_map(|(r, _)| r.iter().copied())
        .chain(err.iter().map(|e| 2.0 * e))
        .filter(|v| v.is_finite())
        .fold(0.01f64, |a, v| a.max(v.abs()))
        * 1.15;
    let mut entries = Vec::new();
    if let Some((lo, hi)) = window {
        entries.push(Entry::new(
            Key::Band(WINDOW),
            format!("bed window {}–{} D (fitted)", plain(&lo), plain(&hi)),
        ));
    }
    entries.push(Entry::new(
        Key::Dot(DATA),
        format!(
            "measured ν, slice areas in {} D bins (± block SE)",
            plain(&(p.edges.get(1).copied().unwrap_or(1.0) - p.edges[0]))
        ),
    ));
    if fine.is_some() {
        entries.push(Entry::new(
            Key::Line(REFERENCE),
            "measured ν, slice areas in the fine binning",
        ));
    }
    entries.push(Entry::new(
        Key::Dashed(REFERENCE),
        format!("close packing ν_max = {}", sig(NU_MAX, 4)),
    ));
    for (f, c) in shown.iter().zip(&models) {
        let conv = if f.converged { "" } else { ", not converged" };
        let reach = if c.carries {
            String::new()
        } else {
            format!("; cannot carry the bed below z = {} D", sig(c.base, 3))
        };
        entries.push(Entry::new(
            model_key(&f.model),
            format!(
                "{}: T_fit = {} m g D, χ² = {}{conv}{reach}",
                model_label(&f.model),
                sig(f.t_fit, 4),
                sig(f.chi2, 4)
            ),
        ));
    }
    let title = format!("{run}: the whole bed, crystal included");
    let svg = figure((760, 600), &entries, |root| {
        let (upper, lower) = root.split_vertically(410);
        let mut c = ChartBuilder::on(&upper)
            .caption(&title, ("sans-serif", 17))
            .margin(12)
            .x_label_area_size(30)
            .y_label_area_size(64)
            .build_cartesian_2d(0.0..top, 0.0..ytop)?;
        c.configure_mesh()
            .y_desc("area fraction ν, disk slices (1)")
            .x_label_formatter(&plain)
            .y_label_formatter(&plain)
            .axis_desc_style(("sans-serif", 15))
            .label_style(("sans-serif", 12))
            .light_line_style(RGBColor(0xee, 0xee, 0xee))
            .draw()?;
        if let Some((lo, hi)) = window {
            c.draw_series(std::iter::once(Rectangle::new(
                [(lo, 0.0), (hi.min(top), ytop)],
                WINDOW.mix(0.25).filled(),
            )))?;
        }
        c.draw_series(DashedLineSeries::new(
            vec![(0.0, NU_MAX), (top, NU_MAX)],
            5,
            4,
            REFERENCE.stroke_width(1),
        ))?;
        if let Some(q) = fine {
            let pts: Vec<(f64, f64)> = q
                .edges
                .windows(2)
                .zip(&q.nu_area)
                .map(|(e, &v)| (0.5 * (e[0] + e[1]), v))
                .collect();
            for part in clip(&pts, (0.0, top), (0.0, ytop)) {
                c.draw_series(LineSeries::new(part, REFERENCE.stroke_width(1)))?;
            }
        }
        for m in &models {
            draw_model_line(&mut c, &m.model, &m.curve)?;
        }
        // Each bin's mean as a bar over the bin, its error, and a dot at its middle.
        let bins = || {
            p.edges
                .windows(2)
                .zip(nu.iter().zip(err))
                .filter(|(_, (v, _))| v.is_finite())
        };
        for (e, (&v, _)) in bins() {
            c.draw_series(LineSeries::new(
                vec![(e[0], v), (e[1].min(top), v)],
                DATA.stroke_width(1),
            ))?;
        }
        c.draw_series(
            bins()
                .filter(|(_, (_, e))| e.is_finite())
                .map(|(e, (&v, &s))| {
                    let z = 0.5 * (e[0] + e[1]);
                    ErrorBar::new_vertical(z, v - s, v, v + s, DATA.stroke_width(1), 4)
                }),
        )?;
        c.draw_series(
            bins().map(|(e, (&v, _))| Circle::new((0.5 * (e[0] + e[1]), v), 3, DATA.filled())),
        )?;

        let mut rc = ChartBuilder::on(&lower)
            .margin(12)
            .margin_top(0)
            .x_label_area_size(44)
            .y_label_area_size(64)
            .build_cartesian_2d(0.0..top, -r..r)?;
        rc.configure_mesh()
            .x_desc("height z (D)")
            .y_desc("measured − model (1)")
            .x_label_formatter(&plain)
            .y_label_formatter(&plain)
            .y_labels(5)
            .axis_desc_style(("sans-serif", 15))
            .label_style(("sans-serif", 12))
            .light_line_style(RGBColor(0xee, 0xee, 0xee))
            .draw()?;
        if let Some((lo, hi)) = window {
            rc.draw_series(std::iter::once(Rectangle::new(
                [(lo, -r), (hi.min(top), r)],
                WINDOW.mix(0.25).filled(),
            )))?;
        }
        rc.draw_series(LineSeries::new(
            vec![(0.0, 0.0), (top, 0.0)],
            REFERENCE.stroke_width(1),
        ))?;
        for (m, rs) in models.iter().zip(&res) {
            let col = model_color(&m.model);
            let pts: Vec<(f64, f64)> = mids.iter().copied().zip(rs.iter().copied()).collect();
            for part in clip(&pts, (0.0, top), (-r, r)) {
                rc.draw_series(LineSeries::new(part, col.stroke_width(1)))?;
            }
            rc.draw_series(
                pts.iter()
                    .zip(err)
                    .filter(|((_, v), e)| v.is_finite() && e.is_finite() && v.abs() <= r)
                    .map(|(&(z, v), &e)| {
                        ErrorBar::new_vertical(z, v - e, v, v + e, col.stroke_width(1), 3)
                    }),
            )?;
            rc.draw_series(
                pts.iter()
                    .filter(|(_, v)| v.is_finite() && v.abs() <= r)
                    .map(|&q| Circle::new(q, 3, col.filled())),
            )?;
        }
        Ok(())
    })?;
    Ok(WholeBed { svg, models, notes })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn bed_fit(model: &str, t: f64, mu_w: f64, z_b: f64) -> FitRec {
        FitRec {
            run: "r".into(),
            set: "s".into(),
            settings_id: "x".into(),
            profile_key: "p".into(),
            model: model.into(),
            t_fit: t,
            t_fit_err: 0.01,
            t_fit_err_jk4: f64::NAN,
            t_kin: t,
            t_kin_err: 0.01,
            z0: z_b,
            window: (z_b, 60.0),
            mu_window: mu_w,
            redchi: 1.0,
            chi2: 1.0,
            n_points: 10.0,
            mu: 40.0,
            region: "bed".into(),
            converged: true,
            area: true,
            model_ok: true,
            t_slope: f64::NAN,
            t_slope_err: f64::NAN,
            field_smooth: f64::NAN,
        }
    }

    #[test]
    fn the_continuation_is_the_fitted_profile_above_its_base_and_carries_the_bed() {
        // A global-EOS bed of 40 layers at T* = 1.2 with its floor at 0.5 D: the profile
        // above 4 D, continued down, is the whole bed again, floor included.
        let eos = Eos::with_model(Model::Luding);
        let bed = Profile::new(&eos, 40.0, 1.2, 0.5).unwrap();
        let z_b = 4.0;
        let mu_w = bed.mass_above(z_b) / FRAC_PI_4;
        let fit = bed_fit("luding", 1.2, mu_w, z_b);
        let edges: Vec<f64> = (0..=15).map(|i| 4.0 * i as f64).collect();
        let c = continue_fit(&fit, 40.0, &edges).unwrap();
        assert!(c.carries);
        assert!((c.base - 0.5).abs() < 1e-9, "base {}", c.base);
        let mut want = Vec::new();
        bed.bin_means(&edges, &mut want);
        for (a, b) in c.means.iter().zip(&want) {
            assert!((a - b).abs() < 1e-9 * b.max(1e-3), "{a} vs {b}");
        }
        // P4 alone at T* = 0.8 cannot carry 40 layers: no values below its base.
        let cold = Profile::new(&eos, 40.0, 0.8, 0.5).unwrap();
        let mu_w = cold.mass_above(20.0) / FRAC_PI_4;
        let c = continue_fit(&bed_fit("enskog", 0.8, mu_w, 20.0), 40.0, &edges).unwrap();
        assert!(!c.carries && c.base > 0.5 && c.base < 20.0, "{}", c.base);
        let k = edges.iter().position(|&e| e >= c.base).unwrap();
        assert!(c.means[..k - 1].iter().all(|m| m.is_nan()));
        assert!(c.means[k..].iter().all(|m| m.is_finite()));
        // The ideal gas carries any weight, beyond close packing.
        let c = continue_fit(&bed_fit("ideal", 0.8, mu_w, 20.0), 40.0, &edges).unwrap();
        assert!(c.carries && c.curve.iter().any(|&(_, v)| v > 1.0));
    }
}
