//! # `fit --model luding-tz`: the global EOS in the bed's measured temperature field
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
//! The window is the isothermal fits' automatic (or hand) window, so the two models are
//! compared on the same bins.

use std::str::FromStr;
use std::time::Instant;

use super::fit::FitSettings;
use super::fit_errors::{ErrorMethod, FitOutcome};
use super::fit_input::{JackknifeErrors, StoredProfile, Window};
use crate::analysis::field_fit::{fit_measured_field, FieldFitError};
use crate::analysis::fit::{fit_statistics, FitResult};
use crate::eos::{Eos, EosError, Model};

/// The name of the measured-field model in tables and on the command line.
pub const FIELD_MODEL: &str = "luding-tz";

/// A model `fit` can be asked for: an equation of state fitted isothermally, or the global
/// EOS in the measured field (`luding-tz`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FitModel {
    /// An isothermal fit of `T` with this EOS.
    Eos(Model),
    /// The global EOS in the measured, smoothed `t_kin_bin` field (no free parameter).
    MeasuredField,
}

impl FromStr for FitModel {
    type Err = EosError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        if s.eq_ignore_ascii_case(FIELD_MODEL) {
            return Ok(FitModel::MeasuredField);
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
        }
    }
}

impl FitSettings {
    /// Set the models from a list: the equations of state fitted isothermally, and whether
    /// `luding-tz` is compared too.
    pub fn set_models(&mut self, models: &[FitModel]) {
        self.models = models
            .iter()
            .filter_map(|m| match m {
                FitModel::Eos(e) => Some(*e),
                FitModel::MeasuredField => None,
            })
            .collect();
        self.measured_field = models.contains(&FitModel::MeasuredField);
    }

    /// The settings of the `luding-tz` comparison as JSON.
    pub fn field_json(&self) -> serde_json::Value {
        let mut j = self.to_json(Model::Luding);
        j["model"] = FIELD_MODEL.into();
        j["field_smooth"] = self.field_smooth.into();
        j
    }
}

/// The global EOS in the measured field of profile `p`'s window `w`, as a fit outcome
/// (module docs). Errors name the input.
pub fn field_outcome(p: &StoredProfile, w: &Window, s: &FitSettings) -> Result<FitOutcome, FieldFitError> {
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
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn luding_tz_parses_beside_the_equations_of_state() {
        assert_eq!("luding-tz".parse::<FitModel>(), Ok(FitModel::MeasuredField));
        assert_eq!("LUDING-TZ".parse::<FitModel>(), Ok(FitModel::MeasuredField));
        assert_eq!("enskog".parse::<FitModel>(), Ok(FitModel::Eos(Model::Enskog)));
        assert!("luding-t".parse::<FitModel>().is_err());
        let mut s = FitSettings::default();
        s.set_models(&[FitModel::Eos(Model::Ideal), FitModel::MeasuredField]);
        assert_eq!(s.models, vec![Model::Ideal]);
        assert!(s.measured_field);
        assert_eq!(s.field_json()["model"], FIELD_MODEL);
        assert_ne!(s.field_json(), s.to_json(Model::Luding));
    }
}
