//! # `fit --model luding-tz,luding-tz-linear`: the global EOS in a temperature field
//!
//! ## `luding-tz`: the measured field
//!
//! Beside the isothermal fits, `fit` can compare each profile with the global EOS in the
//! bed's own kinetic temperature field ([`crate::analysis::field_fit`]): the `t_kin_bin` of
//! the fluid window's bins, smoothed over `field_smooth` (default 2.5 D), with the measured
//! mass above the window's base. Nothing is fitted, so its row in `fits` has `n_free = 0`
//! and its `χ²` counts every bin. Its `t_fit` is the smoothed field at the window's base
//! (the bottom of the fluid, `error_method = measured_field`): a measured temperature, not a
//! fitted one. `chi2` is `rᵀ C⁻¹ r` with the field's errors propagated; the model check
//! (`model_stat`, `model_ok`) takes each bin's total error, `sqrt(nu_err² + model_err²)`.
//!
//! ## `luding-tz-linear`: a fitted linear field
//!
//! The parametric counterpart ([`crate::analysis::field_linear`]): `T(z) = t0 + slope (z -
//! z_base)` with both parameters fitted to the window's bin means. Its row has `n_free = 2`,
//! `t_fit = t0`, and the slope in `t_slope` (`m g D` per `D`). Their errors are the
//! delete-a-block jackknife of the whole fit (each leave-out profile refitted with its own
//! mass above the base and its own block errors as weights,
//! [`crate::analysis::jackknife::jackknife_cov_by_group`]), with `B - 1` degrees of freedom
//! (`error_method = jackknife_blocks`); `t_fit_err_jk4` is the jackknife over quarters, the
//! blocking check. On particle-level synthetic beds drawn in a linear field (`frostbed study
//! calibration --field`, docs/driven-beds.md) they are not yet calibrated: their size is
//! about right, but the slope is biased high by 6–8% and above `T_c` the pulls of `t0`
//! are too wide.
//!
//! The window of both is the isothermal fits' automatic (or hand) window, so the models are
//! compared on the same bins.

use std::str::FromStr;
use std::time::Instant;

use super::fit::FitSettings;
use super::fit_errors::{ErrorMethod, FitOutcome};
use super::fit_input::{layers_above, JackknifeErrors, StoredProfile, Window};
use crate::analysis::binning::block_mean_se;
use crate::analysis::field_fit::{fit_measured_field, FieldFitError};
use crate::analysis::field_linear::fit_linear_field;
use crate::analysis::fit::{fit_statistics, BinnedProfile, FitResult};
use crate::analysis::jackknife::{groups, jackknife_cov_by_group};
use crate::eos::{Eos, EosError, Model};

/// The name of the measured-field model in tables and on the command line.
pub const FIELD_MODEL: &str = "luding-tz";
/// The name of the fitted linear-field model in tables and on the command line.
pub const LINEAR_MODEL: &str = "luding-tz-linear";

/// A model `fit` can be asked for: an equation of state fitted isothermally, or the global
/// EOS in a temperature field (`luding-tz`, `luding-tz-linear`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FitModel {
    /// An isothermal fit of `T` with this EOS.
    Eos(Model),
    /// The global EOS in the measured, smoothed `t_kin_bin` field (no free parameter).
    MeasuredField,
    /// The global EOS in a linear field `t0 + slope (z - z_base)`, both fitted.
    LinearField,
}

impl FromStr for FitModel {
    type Err = EosError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        if s.eq_ignore_ascii_case(FIELD_MODEL) {
            return Ok(FitModel::MeasuredField);
        }
        if s.eq_ignore_ascii_case(LINEAR_MODEL) {
            return Ok(FitModel::LinearField);
        }
        s.parse::<Model>().map(FitModel::Eos)
    }
}

impl FitModel {
    /// Its name in tables and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            FitModel::Eos(m) => m.name(),
            FitModel::MeasuredField => FIELD_MODEL,
            FitModel::LinearField => LINEAR_MODEL,
        }
    }

    /// Whether it is one of the temperature-field models.
    pub fn is_field(self) -> bool {
        !matches!(self, FitModel::Eos(_))
    }
}

impl FitSettings {
    /// Set the models from a list: the equations of state fitted isothermally, and which
    /// field models are compared too.
    pub fn set_models(&mut self, models: &[FitModel]) {
        self.models = models
            .iter()
            .filter_map(|m| match m {
                FitModel::Eos(e) => Some(*e),
                _ => None,
            })
            .collect();
        self.measured_field = models.contains(&FitModel::MeasuredField);
        self.linear_field = models.contains(&FitModel::LinearField);
    }

    /// The field models asked for, in table order.
    pub fn field_models(&self) -> Vec<FitModel> {
        [
            (self.measured_field, FitModel::MeasuredField),
            (self.linear_field, FitModel::LinearField),
        ]
        .into_iter()
        .filter_map(|(on, m)| on.then_some(m))
        .collect()
    }

    /// The settings of field model `m`'s comparison as JSON (`m` one of
    /// [`Self::field_models`]; an EOS gets its isothermal settings).
    pub fn field_json(&self, m: FitModel) -> serde_json::Value {
        let mut j = self.to_json(Model::Luding);
        match m {
            FitModel::Eos(e) => return self.to_json(e),
            FitModel::MeasuredField => j["field_smooth"] = self.field_smooth.into(),
            FitModel::LinearField => {}
        }
        j["model"] = m.name().into();
        j
    }
}

/// The keys of the field-model comparisons of profile `profile_key` with settings `s`.
pub fn field_keys(profile_key: &str, s: &FitSettings) -> Vec<String> {
    s.field_models()
        .into_iter()
        .map(|m| {
            super::settings_key(
                "fit",
                &serde_json::json!({"profile_key": profile_key, "settings": s.field_json(m)}),
            )
        })
        .collect()
}

/// The global EOS in the measured field of profile `p`'s window `w`, as a fit outcome
/// (module docs). Errors name the input.
pub fn field_outcome(
    p: &StoredProfile,
    w: &Window,
    s: &FitSettings,
) -> Result<FitOutcome, FieldFitError> {
    let start = Instant::now();
    let eos = Eos::with_model(Model::Luding);
    let (a, b) = (w.first, w.end);
    let (t_raw, t_err) = &p.t_kin_bin;
    if t_raw.len() != p.nu.len() {
        return Err(FieldFitError::Input {
            what: "t_kin_bin".into(),
            reason: "the profile has no kinetic temperature per bin (re-bin it)".into(),
        });
    }
    let f = fit_measured_field(
        &eos,
        &p.edges[a..=b],
        &p.nu[a..b],
        &p.nu_err[a..b],
        &t_raw[a..b],
        &t_err[a..b],
        w.mu,
        w.z_base,
        s.field_smooth,
    )?;
    let n = f.n_points;
    let (redchi, aic, bic) = fit_statistics(f.chi2, n, 0);
    let (t0, t0_err) = (f.field.t[0], f.field.t_err[0]);
    let result = FitResult {
        eos_model: Model::Luding,
        mu: w.mu,
        z_base: w.z_base,
        z0_bounds: None,
        temperature: t0,
        temperature_err: Some(t0_err),
        z0: w.z_base,
        z0_err: None,
        correlation: None,
        chi_square: f.chi2,
        reduced_chi_square: redchi,
        n_points: n,
        n_free: 0,
        n_evals: (n + 1) as u64,
        iterations: 0,
        restarts: 0,
        converged: true,
        status: "measured field: no free parameter".into(),
        wall_time: start.elapsed().as_secs_f64(),
        aic,
        bic,
        t_guess: t0,
        t_init: t0,
        z0_init: w.z_base,
        model: f.model.clone(),
    };
    Ok(FitOutcome {
        result,
        window: *w,
        jackknife: JackknifeErrors {
            blocks: None,
            quarters: None,
        },
        err_dof: (p.blocks >= 2.0).then(|| p.blocks as usize - 1),
        method: ErrorMethod::MeasuredField,
        model_err: f.model_err,
        slope: None,
    })
}

/// The fit of a linear field to profile `p`'s window `w`, with jackknife errors over its
/// time blocks (module docs). Errors name the input.
pub fn linear_outcome(
    p: &StoredProfile,
    w: &Window,
    s: &FitSettings,
) -> Result<FitOutcome, FieldFitError> {
    let eos = Eos::with_model(Model::Luding);
    let (a, b) = (w.first, w.end);
    let data = |nu: &[f64]| -> Vec<f64> { nu[a..b].to_vec() };
    let fit_of = |nu: &[f64], err: &[f64], mu: f64, start: Option<(f64, f64)>| {
        let nu = data(nu);
        let d = BinnedProfile {
            edges: &p.edges[a..=b],
            nu: &nu,
            nu_err: err,
        };
        fit_linear_field(&eos, &d, mu, w.z_base, start, &s.options)
    };
    let f = fit_of(&p.nu, &p.nu_err[a..b], w.mu, None)?;
    let blocks = p.block_snapshots.len();
    let full = [f.t0, f.slope];
    // The weights are the bins' block errors, data too: each leave-out recomputes them
    // from its own blocks (the full error where that is not positive).
    let est = |nu: &[f64], g: &std::ops::Range<usize>| -> Option<Vec<f64>> {
        let kept: Vec<usize> = (0..blocks).filter(|k| !g.contains(k)).collect();
        let ws: Vec<f64> = kept.iter().map(|&k| p.block_snapshots[k]).collect();
        let err: Vec<f64> = (a..b)
            .map(|i| {
                let xs: Vec<f64> = kept.iter().map(|&k| p.nu_blocks[i][k]).collect();
                match block_mean_se(&xs, &ws).1 {
                    Some(e) if e > 0.0 && e.is_finite() => e,
                    _ => p.nu_err[i],
                }
            })
            .collect();
        let r = fit_of(
            nu,
            &err,
            layers_above(&p.edges, nu, a),
            Some((f.t0, f.slope)),
        )
        .ok()?;
        r.converged.then(|| vec![r.t0, r.slope])
    };
    let usable = f.converged && p.nu_blocks.len() == p.nu.len() && blocks >= 4;
    let cov = |g: usize| {
        usable.then(|| groups(blocks, g)).flatten().and_then(|gs| {
            jackknife_cov_by_group(&p.nu_blocks, &p.block_snapshots, &gs, &full, est)
        })
    };
    let (c, c4) = (cov(blocks), cov(4));
    let t_err = c.as_ref().map(|c| c[0].sqrt());
    let slope_err = c.as_ref().map(|c| c[3].sqrt());
    let correlation = c
        .as_ref()
        .map(|c| c[1] / (c[0] * c[3]).sqrt())
        .filter(|r| r.is_finite());
    let result = FitResult {
        eos_model: Model::Luding,
        mu: w.mu,
        z_base: w.z_base,
        z0_bounds: None,
        temperature: f.t0,
        temperature_err: t_err,
        z0: w.z_base,
        z0_err: None,
        correlation,
        chi_square: f.chi2,
        reduced_chi_square: f.redchi,
        n_points: f.n_points,
        n_free: 2,
        n_evals: f.n_evals,
        iterations: f.iterations,
        restarts: 0,
        converged: f.converged,
        status: f.status,
        wall_time: f.wall_time,
        aic: f.aic,
        bic: f.bic,
        t_guess: f.t_start,
        t_init: f.t_start,
        z0_init: w.z_base,
        model: f.model,
    };
    Ok(FitOutcome {
        result,
        window: *w,
        jackknife: JackknifeErrors {
            blocks: t_err,
            quarters: c4.map(|c| c[0].sqrt()),
        },
        err_dof: t_err.map(|_| blocks - 1),
        method: ErrorMethod::JackknifeBlocks,
        model_err: Vec::new(),
        slope: Some((f.slope, slope_err)),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn luding_tz_parses_beside_the_equations_of_state() {
        assert_eq!("luding-tz".parse::<FitModel>(), Ok(FitModel::MeasuredField));
        assert_eq!("LUDING-TZ".parse::<FitModel>(), Ok(FitModel::MeasuredField));
        assert_eq!(
            "enskog".parse::<FitModel>(),
            Ok(FitModel::Eos(Model::Enskog))
        );
        assert!("luding-t".parse::<FitModel>().is_err());
        let mut s = FitSettings::default();
        s.set_models(&[FitModel::Eos(Model::Ideal), FitModel::MeasuredField]);
        assert_eq!(s.models, vec![Model::Ideal]);
        assert!(s.measured_field && !s.linear_field);
        assert_eq!(s.field_models(), vec![FitModel::MeasuredField]);
        assert_eq!(s.field_json(FitModel::MeasuredField)["model"], FIELD_MODEL);
        assert_ne!(
            s.field_json(FitModel::MeasuredField),
            s.to_json(Model::Luding)
        );
        assert_eq!(
            "luding-tz-linear".parse::<FitModel>(),
            Ok(FitModel::LinearField)
        );
        s.set_models(&[FitModel::LinearField, FitModel::MeasuredField]);
        assert!(s.models.is_empty());
        assert_eq!(
            s.field_models(),
            vec![FitModel::MeasuredField, FitModel::LinearField]
        );
        let keys = field_keys("p", &s);
        assert_eq!(keys.len(), 2);
        assert_ne!(keys[0], keys[1]);
        assert!(FitModel::LinearField.is_field() && !FitModel::Eos(Model::Luding).is_field());
    }
}
