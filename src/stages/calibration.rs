//! # Calibration of `fit`'s error bars on particle-level synthetic runs
//!
//! Each trial is a synthetic run ([`super::synthetic`]: every disk centre an independent
//! draw from the exact global-EOS profile at a known `T*`, by the inverse CDF of its
//! mass) written into a fresh store, binned ([`super::bin::bin_run`], default settings)
//! and fitted ([`super::fit::fit_run`]) exactly as a user's run is. Over the trials the
//! pulls `(T_fit − T*)/t_fit_err` give the mean pull with its standard error, the pull SD,
//! the 1σ and 2σ coverage, and the ratio of the scatter of `T_fit` to its mean reported
//! error (with its standard error, `ratio / sqrt(2 (n − 1))` for Gaussian scatter).
//!
//! The error has `B − 1` degrees of freedom (`B` time blocks), so for independent
//! snapshots the pulls follow Student's `t_{B−1}`: SD `sqrt(ν/(ν − 2))` (1.074 for 16
//! blocks), 1σ coverage 66.7% and 2σ coverage 93.6% for `ν = 15`; [`student_sd`] gives
//! the SD printed beside the measured one.
//!
//! Reduced units: `T*` in `m g D`, heights in `D`.

use std::path::Path;

use super::bin::{bin_run, BinSettings};
use super::fit::{fit_run, FitSettings};
use super::synthetic::{write_run, SyntheticSpec};
use super::{Result, StageError};
use crate::analysis::convergence::scatter_ratio;
use crate::eos::Eos;
use crate::store::Store;
use crate::theory::{Critical, NU_TH_DEFAULT};

/// The synthetic bed of every trial.
#[derive(Debug, Clone, PartialEq)]
pub struct CalibrationSpec {
    /// Disks per snapshot.
    pub n: usize,
    /// Layers `mu = N D / L`.
    pub mu: f64,
    /// Snapshots per run (independent draws).
    pub snapshots: usize,
    /// Trials per temperature.
    pub trials: usize,
    /// Seed of the first trial (trial `k` uses `seed + k`).
    pub seed: u64,
    /// Binning (blocks, bin width).
    pub bin: BinSettings,
}

impl Default for CalibrationSpec {
    fn default() -> Self {
        CalibrationSpec {
            n: 400,
            mu: 20.0,
            snapshots: 64,
            trials: 200,
            seed: 1,
            bin: BinSettings::default(),
        }
    }
}

/// One temperature of the calibration and the fit settings it covers.
#[derive(Debug, Clone)]
pub struct CalibrationCase {
    /// `T / T_c` (global EOS, `nu_th = pi/4`).
    pub t_over_tc: f64,
    /// What the window covers, for the table.
    pub window: &'static str,
    /// The fit's settings.
    pub settings: FitSettings,
}

/// The three temperatures of the calibration: 1.5 `T_c` and `T_c` with the default fluid
/// window; 0.3 `T_c`, where the fluid above the crystal is thinner than the default
/// window's exclusions, over the whole bed above the floor's layering (the ordered-region
/// cut off, `ordered_nu = 1`): the error of the global-EOS fit of a near-close-packed bed.
pub fn default_cases(settings: &FitSettings) -> Vec<CalibrationCase> {
    let whole = FitSettings {
        ordered_nu: 1.0,
        ..settings.clone()
    };
    vec![
        CalibrationCase {
            t_over_tc: 1.5,
            window: "fluid (default)",
            settings: settings.clone(),
        },
        CalibrationCase {
            t_over_tc: 1.0,
            window: "fluid (default)",
            settings: settings.clone(),
        },
        CalibrationCase {
            t_over_tc: 0.3,
            window: "whole bed above 3 D (--ordered-nu 1)",
            settings: whole,
        },
    ]
}

/// The calibration of one temperature.
#[derive(Debug, Clone, PartialEq)]
pub struct CalibrationRow {
    /// `T / T_c`.
    pub t_over_tc: f64,
    /// `T*` (`m g D`).
    pub t: f64,
    /// Trials run.
    pub trials: usize,
    /// Trials with a converged fit and an error bar.
    pub fitted: usize,
    /// The first failure's message, if any trial had no fit.
    pub first_failure: Option<String>,
    /// Mean pull and its standard error.
    pub mean_pull: (f64, f64),
    /// Pull SD.
    pub pull_sd: f64,
    /// Fractions of the pulls within 1 and 2.
    pub coverage: (f64, f64),
    /// Scatter of `T_fit` over its mean reported error, and the ratio's standard error.
    pub scatter_ratio: (f64, f64),
    /// Relative bias of `T_fit`, `mean(T_fit)/T* − 1`.
    pub bias: f64,
    /// Median bins in the window.
    pub median_bins: usize,
    /// Degrees of freedom of the error bars (blocks − 1), when all agree.
    pub err_dof: Option<usize>,
}

/// The SD of Student's `t` with `dof` degrees of freedom (NaN for `dof <= 2`).
pub fn student_sd(dof: usize) -> f64 {
    let v = dof as f64;
    if dof > 2 {
        (v / (v - 2.0)).sqrt()
    } else {
        f64::NAN
    }
}

/// The per-trial results of one case: `(estimate, its error, window bins, error dof, truth)`.
pub(super) type Trial = (f64, f64, usize, Option<usize>, f64);

/// Run `spec.trials` trials of `case` with model `eos` in fresh stores under `scratch`
/// (each removed after its fit); `progress(k)` after trial `k`.
pub fn calibrate(
    scratch: &Path,
    spec: &CalibrationSpec,
    case: &CalibrationCase,
    eos: &Eos,
    mut progress: impl FnMut(usize),
) -> Result<CalibrationRow> {
    let tc = Critical::new(eos, spec.mu, NU_TH_DEFAULT)
        .map_err(|e| StageError::setting("mu", e.to_string()))?
        .tc_reduced;
    let t = case.t_over_tc * tc;
    let mut trials: Vec<Trial> = Vec::new();
    let mut first_failure = None;
    for k in 0..spec.trials {
        let dir = scratch.join(format!("trial-{}-{k}", case.t_over_tc));
        let _ = std::fs::remove_dir_all(&dir);
        let one = trial(&dir, spec, case, eos, t, spec.seed + k as u64);
        let _ = std::fs::remove_dir_all(&dir);
        match one {
            Ok(x) => trials.push(x),
            Err(e) => {
                first_failure.get_or_insert_with(|| e.to_string());
            }
        }
        progress(k);
    }
    Ok(summarise(
        case.t_over_tc,
        spec.trials,
        t,
        &trials,
        first_failure,
    ))
}

fn trial(
    dir: &Path,
    spec: &CalibrationSpec,
    case: &CalibrationCase,
    eos: &Eos,
    t: f64,
    seed: u64,
) -> Result<Trial> {
    let store = Store::open(dir)?;
    let syn = SyntheticSpec {
        n: spec.n,
        mu: spec.mu,
        t,
        snapshots: spec.snapshots,
        dt: 1.0,
        seed,
        pool: None,
        param_set: None,
    };
    let run = format!("calibration-s{seed}");
    let entry = write_run(&store, &run, &syn, eos)?;
    bin_run(&store, &entry, &spec.bin)?;
    let rows = fit_run(&store, &entry, &case.settings)?;
    let row = rows
        .first()
        .ok_or_else(|| StageError::run(&run, "fit", "no fit"))?;
    let r = &row.result;
    let err = r.temperature_err.filter(|e| *e > 0.0 && r.converged);
    let err = err.ok_or_else(|| StageError::run(&run, "fit", r.status.clone()))?;
    Ok((
        r.temperature,
        err,
        row.window.end - row.window.first,
        row.t_err_dof,
        t,
    ))
}

/// The row of `trials` of the case at `t_over_tc` (`t`: the truth shown; each trial's
/// pull is against its own truth).
pub(super) fn summarise(
    t_over_tc: f64,
    n_trials: usize,
    t: f64,
    trials: &[Trial],
    first_failure: Option<String>,
) -> CalibrationRow {
    let n = trials.len() as f64;
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    let sd = |v: &[f64]| {
        let m = mean(v);
        (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (v.len() as f64 - 1.0)).sqrt()
    };
    let pulls: Vec<f64> = trials.iter().map(|x| (x.0 - x.4) / x.1).collect();
    let tf: Vec<f64> = trials.iter().map(|x| x.0 - x.4).collect();
    let rel: Vec<f64> = trials.iter().map(|x| x.0 / x.4).collect();
    let errs: Vec<f64> = trials.iter().map(|x| x.1).collect();
    let within = |z: f64| pulls.iter().filter(|p| p.abs() <= z).count() as f64 / n;
    let mut bins: Vec<usize> = trials.iter().map(|x| x.2).collect();
    bins.sort_unstable();
    let dof = trials.first().and_then(|x| x.3);
    let ratio = scatter_ratio(&tf, &errs).unwrap_or((f64::NAN, f64::NAN));
    CalibrationRow {
        t_over_tc,
        t,
        trials: n_trials,
        fitted: trials.len(),
        first_failure,
        mean_pull: (mean(&pulls), sd(&pulls) / n.sqrt()),
        pull_sd: sd(&pulls),
        coverage: (within(1.0), within(2.0)),
        scatter_ratio: ratio,
        bias: mean(&rel) - 1.0,
        median_bins: bins.get(bins.len() / 2).copied().unwrap_or(0),
        err_dof: dof.filter(|d| trials.iter().all(|x| x.3 == Some(*d))),
    }
}
