//! # A stage over several runs, and its rows as a table
//!
//! What `frostbed bin | fit | frozen | regress` do with a [`super::Selection`] of runs:
//! each stage runs on every selected run; a run that fails is reported (through the
//! caller's `note`, as `error: …`) and the others go on ([`RunErrors`]); the command fails
//! at the end, naming how many runs failed ([`RunsFailed`]). The rows of the runs come
//! back as one [`Table`], in the columns the command prints (`--format table|json|csv`).
//!
//! Units: as in the stage tables (reduced: `T` in `m g D`, heights in `D`); wall times in
//! seconds (`seconds`) or milliseconds (`ms`).

use std::time::Instant;

use serde_json::Value;

use super::bin::{bin_run, BinSettings};
use super::fit::{fit_run, FitSettings};
use super::frozen::{frozen_run, FrozenSettings};
use super::regress::Regression;
use super::Result;
use crate::eos::Model;
use crate::store::{RunEntry, Store};
use crate::table::{num, Table};

/// Per-run failures of a stage over several runs: each is reported and the other runs go
/// on; the command fails at the end, naming how many runs failed.
#[derive(Debug, Default)]
pub struct RunErrors {
    failed: usize,
    ok: usize,
}

/// How a stage over several runs failed: the runs' own errors were reported before.
#[derive(Debug, thiserror::Error)]
pub enum RunsFailed {
    /// No run could be processed.
    #[error("no run could be {what} (errors above); nothing is written")]
    All {
        /// What the stage does to a run (`fitted`, `counted`).
        what: String,
    },
    /// Some runs could not be processed.
    #[error(
        "{failed} run(s) could not be {what} (errors above); the other runs' rows are written"
    )]
    Some {
        /// How many runs failed.
        failed: usize,
        /// What the stage does to a run.
        what: String,
    },
}

impl RunErrors {
    /// The stage's rows of one run, or `None` after reporting its error to `note`.
    pub fn take<T>(&mut self, r: Result<T>, note: &mut dyn FnMut(&str)) -> Option<T> {
        match r {
            Ok(v) => {
                self.ok += 1;
                Some(v)
            }
            Err(e) => {
                note(&format!("error: {e}"));
                self.failed += 1;
                None
            }
        }
    }

    /// Runs that failed.
    pub fn failed(&self) -> usize {
        self.failed
    }

    /// `Err` if every run failed (then nothing is to be printed); `what` is what the stage
    /// does to a run (`fitted`).
    pub fn some_done(&self, what: &str) -> std::result::Result<(), RunsFailed> {
        if self.failed > 0 && self.ok == 0 {
            return Err(RunsFailed::All { what: what.into() });
        }
        Ok(())
    }

    /// `Ok` if no run failed.
    pub fn finish(self, what: &str) -> std::result::Result<(), RunsFailed> {
        self.some_done(what)?;
        if self.failed > 0 {
            return Err(RunsFailed::Some {
                failed: self.failed,
                what: what.into(),
            });
        }
        Ok(())
    }
}

/// The rows of a stage over several runs, and the runs that failed.
#[derive(Debug)]
pub struct Batch {
    /// The rows, as printed.
    pub rows: Table,
    /// The runs that failed (reported already).
    pub errors: RunErrors,
}

/// `bin` each run (stopping at the first error): one row per run with its snapshots, bins,
/// `T_kin` and its error, snapshot rows read, wall time (s) and file key.
pub fn bin_runs(store: &Store, runs: &[RunEntry], s: &BinSettings) -> Result<Table> {
    let mut t = Table::new(&[
        "run",
        "snapshots",
        "bins",
        "t_kin",
        "t_kin_err",
        "rows",
        "seconds",
        "key",
    ]);
    for e in runs {
        let t0 = Instant::now();
        let b = bin_run(store, e, s)?;
        t.push(vec![
            Value::from(b.run.clone()),
            Value::from(b.estimate.snapshots),
            Value::from(b.estimate.bins.len()),
            num(b.estimate.t_kin),
            num(b.estimate.t_kin_err),
            Value::from(b.rows),
            num(t0.elapsed().as_secs_f64()),
            Value::from(b.key),
        ]);
    }
    Ok(t)
}

/// A JSON cell of an optional float (`null` when absent).
fn opt(v: Option<f64>) -> Value {
    v.map_or(Value::Null, num)
}

/// `fit` each run: one row per profile × model, and the number of fits that did not
/// converge. `note` receives, in order, each run's error, the lmfit-style report of every
/// fit when `report`, and each fit's warnings (not converged, thin window, error too
/// small).
pub fn fit_runs(
    store: &Store,
    runs: &[RunEntry],
    s: &FitSettings,
    report: bool,
    note: &mut dyn FnMut(&str),
) -> (Batch, usize) {
    let mut t = Table::new(&[
        "run",
        "model",
        "window",
        "t_fit",
        "t_fit_err",
        "t_fit_err_jk4",
        "t_kin",
        "t_ratio",
        "chi2",
        "redchi",
        "model_ok",
        "n_points",
        "window_lo",
        "window_hi",
        "evals",
        "converged",
        "ms",
    ]);
    let mut failed = 0;
    let mut errors = RunErrors::default();
    for e in runs {
        let Some(fits) = errors.take(fit_run(store, e, s), note) else {
            continue;
        };
        for f in fits {
            let r = &f.result;
            if report {
                note(&format!(
                    "== run {} · profile {} · fit {}",
                    f.run, f.profile_key, f.key
                ));
                note(&crate::analysis::report::report(r, 0.1));
            }
            if let Some(w) = f.not_converged() {
                failed += 1;
                note(&w);
            }
            let checks = [f.model_mismatch(), f.thin_window(), f.error_too_small()];
            for w in checks.into_iter().flatten() {
                note(&w);
            }
            t.push(vec![
                Value::from(f.run.clone()),
                Value::from(f.fit_model.name()),
                Value::from(s.window.name()),
                num(r.temperature),
                opt(r.temperature_err),
                opt(f.t_err_jk.quarters),
                num(f.t_kin.0),
                num(r.temperature / f.t_kin.0),
                num(r.chi_square),
                num(r.reduced_chi_square),
                Value::from(f.model_mismatch().is_none()),
                Value::from(r.n_points),
                num(f.z_window.0),
                num(f.z_window.1),
                Value::from(r.n_evals),
                Value::from(r.converged),
                num(1e3 * r.wall_time),
            ]);
        }
    }
    (Batch { rows: t, errors }, failed)
}

/// `frozen` on each run: one row per fit with `T_fit`, `T_c` (`m g D`), the mobility
/// layers and their error, the density layers and the theory from `T_fit` and `T_kin`.
/// `note` receives each run's error.
pub fn frozen_runs(
    store: &Store,
    runs: &[RunEntry],
    s: &FrozenSettings,
    note: &mut dyn FnMut(&str),
) -> Batch {
    let mut t = Table::new(&[
        "run",
        "t_fit",
        "tc",
        "zeta_mobility",
        "zeta_mobility_err",
        "zeta_density",
        "zeta_theory_fit",
        "zeta_theory_kin",
    ]);
    let mut errors = RunErrors::default();
    for e in runs {
        let Some(rows) = errors.take(frozen_run(store, e, s), note) else {
            continue;
        };
        for r in rows {
            t.push(vec![
                Value::from(r.run.clone()),
                num(r.t_fit),
                num(r.tc),
                num(r.zeta_mobility.0),
                opt(r.zeta_mobility.1),
                num(r.zeta_density),
                num(r.zeta_theory_fit.0),
                num(r.zeta_theory_kin.0),
            ]);
        }
    }
    Batch { rows: t, errors }
}

/// The warnings of `regress`: per set, the rows without a line (fewer than two runs below
/// `T_c`), which are written but have no slope.
pub fn regress_warnings(rs: &[Regression]) -> Vec<String> {
    let mut sets: Vec<&str> = rs.iter().map(|r| r.set.as_str()).collect();
    sets.dedup();
    let mut out = Vec::new();
    for set in sets {
        let missing: Vec<String> = rs
            .iter()
            .filter(|r| r.set == set && r.line.is_none())
            .map(|r| format!("{}/{} (n {})", r.measure, r.t_source, r.runs.len()))
            .collect();
        if !missing.is_empty() {
            out.push(format!(
                "warning: set {set}: no line for {}: a line needs at least 2 runs below T_c; \
                 these rows have no slope",
                missing.join(", ")
            ));
        }
    }
    out
}

/// The regressions as printed: one row per set × measure × `T` source, with the slope
/// (1/(m g D)) and its error, theory's slope, their difference (%), the intercept, `R²`,
/// the estimated `T_c` and its error, theory's `T_c` (`m g D`), `p_f` and its error, and
/// Luding's `nu_f` (1).
pub fn regress_table(rs: &[Regression]) -> Table {
    let mut t = Table::new(&[
        "set",
        "measure",
        "t_source",
        "n",
        "slope",
        "slope_err",
        "slope_theory",
        "pct_diff",
        "intercept",
        "r2",
        "tc_est",
        "tc_est_err",
        "tc",
        "p_f",
        "p_f_err",
        "nu_f_luding",
    ]);
    for r in rs {
        let l = r.line.as_ref();
        t.push(vec![
            Value::from(r.set.clone()),
            Value::from(r.measure.clone()),
            Value::from(r.t_source.clone()),
            Value::from(l.map_or(r.runs.len(), |l| l.n)),
            opt(l.map(|l| l.slope)),
            opt(l.and_then(|l| l.slope_err)),
            num(r.slope_theory),
            opt(r.pct_diff()),
            opt(l.map(|l| l.intercept)),
            opt(l.map(|l| l.r2)),
            opt(l.map(|l| l.root)),
            opt(l.and_then(|l| l.root_err)),
            num(r.tc),
            opt(r.p_f().map(|p| p.0)),
            opt(r.p_f().and_then(|p| p.1)),
            opt(r.nu_f(Model::Luding)),
        ]);
    }
    t
}

#[cfg(test)]
mod tests {
    use super::RunErrors;
    use crate::stages::StageError;

    /// A failed run is reported as `error: …` and counted; the end names how many failed,
    /// or that none could be done.
    #[test]
    fn run_errors_report_each_failure_and_count_them() {
        let mut notes = Vec::new();
        let mut note = |m: &str| notes.push(m.to_string());
        let mut e = RunErrors::default();
        let bad = || Err::<u8, _>(StageError::Selection("no such run".into()));
        assert_eq!(e.take(bad(), &mut note), None);
        assert_eq!(
            e.some_done("fitted").unwrap_err().to_string(),
            "no run could be fitted (errors above); nothing is written"
        );
        assert_eq!(e.take(Ok(1), &mut note), Some(1));
        assert!(e.some_done("fitted").is_ok());
        assert_eq!(e.failed(), 1);
        assert_eq!(
            e.finish("fitted").unwrap_err().to_string(),
            "1 run(s) could not be fitted (errors above); the other runs' rows are written"
        );
        let mut ok = RunErrors::default();
        assert_eq!(ok.take(Ok(()), &mut note), Some(()));
        assert!(ok.finish("counted").is_ok());
        assert_eq!(notes, ["error: no such run"]);
    }
}
