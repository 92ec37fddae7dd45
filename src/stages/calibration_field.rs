//! # Calibration of the temperature-field fits on beds drawn in a known field
//!
//! The counterpart of [`super::calibration`] for `luding-tz-linear` and `luding-tz`
//! ([`super::fit_field`]). Each trial is a synthetic run drawn particle by particle in the
//! linear field `T(z) = T0 + slope (z - z0)` ([`super::synthetic::write_field_run`]: every
//! disk height an independent draw from the exact profile in that field, its velocity of
//! variance `T(z)`), binned and fitted with both field models exactly as a user's run is.
//!
//! Over the trials:
//! - the pulls of `luding-tz-linear`'s `t0` against the field at the window's base,
//!   `T0 + slope (z_base - z0)`, and of its slope against the true slope, summarised as
//!   [`super::calibration`] does (mean pull, pull SD, coverage, scatter over mean error);
//! - the model check of `luding-tz` (the measured, smoothed `t_kin_bin` field, no free
//!   parameter): the fraction of trials that pass it and the median `χ²/dof`, which must be
//!   near 1 when the model is right.
//!
//! Reduced units: `T` in `m g D`, heights in `D`, slopes in `m g D` per `D`.

use std::path::Path;

use super::bin::bin_run;
use super::calibration::{summarise, CalibrationRow, CalibrationSpec, Trial};
use super::fit::{fit_run, FitModel, FitSettings};
use super::synthetic::{write_field_run, SyntheticSpec};
use super::{Result, StageError};
use crate::analysis::model_check;
use crate::eos::Eos;
use crate::store::Store;
use crate::theory::{Critical, NU_TH_DEFAULT};

/// One field of the calibration.
#[derive(Debug, Clone, PartialEq)]
pub struct FieldCase {
    /// `T0 / T_c`, the field at the floor's lowest centres (`T_c`: global EOS,
    /// `nu_th = pi/4`).
    pub t_over_tc: f64,
    /// `dT/dz` (`m g D` per `D`).
    pub slope: f64,
}

/// The fields of `frostbed study calibration --field linear`: above `T_c` with a gentle
/// rise, and below it with a crystal at the floor and a steep rise (as in the driven beds,
/// whose `t_kin_bin` rises by ~0.1 `m g D` per `D`).
pub fn default_field_cases() -> Vec<FieldCase> {
    vec![
        FieldCase {
            t_over_tc: 1.5,
            slope: 0.05,
        },
        FieldCase {
            t_over_tc: 0.6,
            slope: 0.1,
        },
    ]
}

/// The calibration of one field.
#[derive(Debug, Clone, PartialEq)]
pub struct FieldCalibration {
    /// The case.
    pub case: FieldCase,
    /// `T0` (`m g D`).
    pub t0: f64,
    /// `luding-tz-linear`'s `t0` (the truth shown: the median window base's).
    pub t_base: CalibrationRow,
    /// `luding-tz-linear`'s slope.
    pub slope: CalibrationRow,
    /// Fraction of the trials whose `luding-tz` row passes the model check.
    pub tz_pass: f64,
    /// Median `χ²/dof` of `luding-tz` (its `model_stat / n_points`).
    pub tz_redchi: f64,
}

/// Run `spec.trials` trials of `case` in fresh stores under `scratch` (each removed after
/// its fits); `progress(k)` after trial `k`.
pub fn calibrate_field(
    scratch: &Path,
    spec: &CalibrationSpec,
    case: &FieldCase,
    eos: &Eos,
    mut progress: impl FnMut(usize),
) -> Result<FieldCalibration> {
    let tc = Critical::new(eos, spec.mu, NU_TH_DEFAULT)
        .map_err(|e| StageError::setting("mu", e.to_string()))?
        .tc_reduced;
    let t0 = case.t_over_tc * tc;
    let mut settings = FitSettings::default();
    settings.set_models(&[FitModel::MeasuredField, FitModel::LinearField]);
    let (mut base, mut slope, mut tz) = (Vec::new(), Vec::new(), Vec::new());
    let mut first_failure = None;
    for k in 0..spec.trials {
        let dir = scratch.join(format!("field-{}-{}-{k}", case.t_over_tc, case.slope));
        let _ = std::fs::remove_dir_all(&dir);
        let one = trial(&dir, spec, case, t0, &settings, eos, spec.seed + k as u64);
        let _ = std::fs::remove_dir_all(&dir);
        match one {
            Ok((b, s, z)) => {
                base.push(b);
                slope.push(s);
                tz.push(z);
            }
            Err(e) => {
                first_failure.get_or_insert_with(|| e.to_string());
            }
        }
        progress(k);
    }
    let mut truths: Vec<f64> = base.iter().map(|x: &Trial| x.4).collect();
    truths.sort_by(f64::total_cmp);
    let t_shown = truths.get(truths.len() / 2).copied().unwrap_or(f64::NAN);
    let n = tz.len().max(1) as f64;
    let mut redchi: Vec<f64> = tz.iter().map(|x: &(bool, f64)| x.1).collect();
    redchi.sort_by(f64::total_cmp);
    Ok(FieldCalibration {
        case: case.clone(),
        t0,
        t_base: summarise(
            case.t_over_tc,
            spec.trials,
            t_shown,
            &base,
            first_failure.clone(),
        ),
        slope: summarise(
            case.t_over_tc,
            spec.trials,
            case.slope,
            &slope,
            first_failure,
        ),
        tz_pass: tz.iter().filter(|x| x.0).count() as f64 / n,
        tz_redchi: redchi.get(redchi.len() / 2).copied().unwrap_or(f64::NAN),
    })
}

/// One trial: the `t0` and slope trials of `luding-tz-linear`, and `luding-tz`'s
/// (model check passed, `χ²/dof`).
fn trial(
    dir: &Path,
    spec: &CalibrationSpec,
    case: &FieldCase,
    t0: f64,
    settings: &FitSettings,
    eos: &Eos,
    seed: u64,
) -> Result<(Trial, Trial, (bool, f64))> {
    let store = Store::open(dir)?;
    let syn = SyntheticSpec {
        n: spec.n,
        mu: spec.mu,
        t: t0,
        snapshots: spec.snapshots,
        dt: 1.0,
        seed,
        pool: None,
        param_set: None,
    };
    let run = format!("calibration-field-s{seed}");
    let entry = write_field_run(&store, &run, &syn, case.slope, eos)?;
    bin_run(&store, &entry, &spec.bin)?;
    let rows = fit_run(&store, &entry, settings)?;
    let row = |m: FitModel| {
        rows.iter()
            .find(|r| r.fit_model == m)
            .ok_or_else(|| StageError::run(&run, "fit", format!("no {} fit", m.name())))
    };
    let lin = row(FitModel::LinearField)?;
    let r = &lin.result;
    let fail = || StageError::run(&run, "fit (luding-tz-linear)", r.status.clone());
    if !r.converged {
        return Err(fail());
    }
    let t_err = r.temperature_err.filter(|e| *e > 0.0).ok_or_else(fail)?;
    let (s, s_err) = lin.slope.ok_or_else(fail)?;
    let s_err = s_err.filter(|e| *e > 0.0).ok_or_else(fail)?;
    let bins = lin.window.end - lin.window.first;
    // The field at the window's base (the lowest centres sit at z0 = 0.5 D).
    let truth = t0 + case.slope * (r.z_base - 0.5);
    let tz = row(FitModel::MeasuredField)?;
    let dof = tz.result.n_points.saturating_sub(tz.result.n_free);
    let check = (
        model_check::model_ok(tz.model_stat, dof),
        tz.model_stat / dof.max(1) as f64,
    );
    Ok((
        (r.temperature, t_err, bins, lin.t_err_dof, truth),
        (s, s_err, bins, lin.t_err_dof, case.slope),
        check,
    ))
}
