//! One prefix of the convergence study: every run binned and fitted up to `tau`, and the
//! statistics of their errors over the seeds.

use std::time::Instant;

use serde_json::Value;

use super::{ConvergenceStudy, Result};
use crate::analysis::convergence::{scatter_ratio, LevelStats};
use crate::eos::Model;
use crate::stages::bin::{estimate, BinSettings};
use crate::stages::fit::{fit_estimate, FitSettings};
use crate::store::{RunEntry, Store};
use crate::table::num;

/// Columns of [`super::ConvergenceReport::prefixes`].
pub(super) const COLUMNS: [&str; 16] = [
    "tau",
    "snapshots",
    "n",
    "not_converged",
    "mean_error",
    "mean_error_se",
    "sd_error",
    "rms_error",
    "mean_sigma",
    "mean_sigma_jk",
    "mean_sigma_jk4",
    "pull_sd",
    "scatter_ratio",
    "scatter_ratio_se",
    "wall_s",
    "stage_s",
];

/// The statistics of one prefix over the seeds, and its row.
pub(super) struct Level {
    /// The prefix (`sqrt(D/g)`).
    pub tau: f64,
    /// The relative errors over the seeds.
    pub stats: LevelStats,
    /// Stage time per run (s).
    pub stage_s: f64,
    /// Its row of [`super::ConvergenceReport::prefixes`].
    pub row: Vec<Value>,
}

impl ConvergenceStudy {
    /// Fit the prefix `tau` of every run of `t_full` (`(run, T_kin, its error)`); `None`
    /// when no fit of it converged.
    pub(super) fn level(
        &self,
        store: &Store,
        t_full: &[(RunEntry, f64, f64)],
        tau: f64,
        sim_wall: f64,
        note: &mut dyn FnMut(&str),
    ) -> Result<Option<Level>> {
        let (t_eq, t_prod) = (self.params.equilibration, self.params.production);
        let fit = FitSettings {
            models: vec![Model::Luding],
            ..Default::default()
        };
        let (mut errs, mut sig) = (Vec::new(), Vec::new());
        let (mut sig_jk, mut sig_jk4) = (Vec::new(), Vec::new());
        let (mut stage_s, mut fitted) = (0.0, 0usize);
        let mut not_converged = 0usize;
        let mut snaps = 0;
        // Pulls of T_fit against T_kin and the combined relative error of their ratio,
        // counting T_kin's own block error.
        let (mut pulls, mut ratios, mut ratio_errs) = (Vec::new(), Vec::new(), Vec::new());
        for (e, t_kin, t_kin_err) in t_full {
            let id = &e.run;
            let s = BinSettings {
                // Production only, also when the scene records its equilibration.
                t_min: Some(t_eq),
                t_max: Some(t_eq + tau + 1e-9),
                ..Default::default()
            };
            let t0 = Instant::now();
            let (est, _) = match estimate(store, e, &s) {
                Ok(x) => x,
                Err(err) => {
                    note(&format!("study: {id} at tau = {tau}: {err}"));
                    continue;
                }
            };
            snaps = est.snapshots;
            let o = fit_estimate(&est, &fit, Model::Luding, id)?;
            let (r, jk) = (o.result, o.jackknife);
            stage_s += t0.elapsed().as_secs_f64();
            fitted += 1;
            if !r.converged {
                // Its temperature is where Nelder-Mead stopped, not an estimate.
                note(&format!(
                    "study: {id} at tau = {tau}: the fit did not converge; left out"
                ));
                not_converged += 1;
                continue;
            }
            errs.push(r.temperature / t_kin - 1.0);
            sig.extend(r.temperature_err.map(|e| e / r.temperature));
            if let Some(sf) = r
                .temperature_err
                .filter(|s| *s > 0.0 && t_kin_err.is_finite())
            {
                pulls.push((r.temperature - t_kin) / sf.hypot(*t_kin_err));
                let q = r.temperature / t_kin;
                ratios.push(q - 1.0);
                ratio_errs.push(q * (sf / r.temperature).hypot(t_kin_err / t_kin));
            }
            sig_jk.extend(jk.blocks.map(|e| e / r.temperature));
            sig_jk4.extend(jk.quarters.map(|e| e / r.temperature));
        }
        let Some(st) = LevelStats::of(&errs) else {
            return Ok(None);
        };
        let pull_sd = LevelStats::of(&pulls).map_or(f64::NAN, |p| p.sd);
        let (ratio, ratio_se) = scatter_ratio(&ratios, &ratio_errs).unwrap_or((f64::NAN, f64::NAN));
        let stage = stage_s / fitted.max(1) as f64;
        let w = sim_wall * (t_eq + tau) / (t_eq + t_prod) + stage;
        let row = vec![
            num(tau),
            Value::from(snaps),
            Value::from(st.n),
            Value::from(not_converged),
            num(st.mean),
            num(st.mean_se),
            num(st.sd),
            num(st.rms),
            num(mean_or_nan(&sig)),
            num(mean_or_nan(&sig_jk)),
            num(mean_or_nan(&sig_jk4)),
            num(pull_sd),
            num(ratio),
            num(ratio_se),
            num(w),
            num(stage),
        ];
        Ok(Some(Level {
            tau,
            stats: st,
            stage_s: stage,
            row,
        }))
    }
}

/// The mean of `v` (NaN if empty).
pub(super) fn mean_or_nan(v: &[f64]) -> f64 {
    if v.is_empty() {
        f64::NAN
    } else {
        v.iter().sum::<f64>() / v.len() as f64
    }
}
