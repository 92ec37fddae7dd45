//! # Calibration: do `fit`'s error bars match their scatter?
//!
//! What `frostbed study calibration` computes: the same check as
//! [`super::convergence`], on particle-level synthetic runs, where the temperature is
//! known. Trials of independent snapshots drawn from the exact global-EOS profile at
//! 1.5 `T_c`, `T_c` and 0.3 `T_c` ([`crate::stages::calibration::default_cases`]) are
//! appended, binned and fitted ([`crate::stages::calibration::calibrate`]), with the mean
//! pull, pull SD, coverage and scatter ratio per temperature (docs/stages.md, "Error
//! bars").
//!
//! With `--field`, the same on beds drawn in linear temperature fields, for
//! `luding-tz-linear`'s `t0` and slope and `luding-tz`'s model check
//! ([`crate::stages::calibration_field`]).
//!
//! Units: reduced (`T` in `m g D`, lengths in `D`, `mu` in layers).

use std::path::PathBuf;

use serde_json::Value;

use crate::eos::{Eos, Model};
use crate::stages::bin::BinSettings;
use crate::stages::calibration::{
    calibrate, default_cases, student_sd, CalibrationRow, CalibrationSpec,
};
use crate::stages::calibration_field::{calibrate_field, default_field_cases};
use crate::stages::fit::FitSettings;
use crate::stages::StageError;
use crate::table::{num, Table};

/// Errors of the calibration study.
#[derive(Debug, thiserror::Error)]
pub enum CalibrationError {
    /// A setting cannot make a trial: names the `study calibration` flag and why.
    #[error("{0}")]
    Setting(String),
    /// A stage failed outside a trial (a trial's failure is counted, not an error).
    #[error(transparent)]
    Stage(#[from] StageError),
}

/// The settings of a calibration.
#[derive(Debug, Clone, PartialEq)]
pub struct CalibrationOptions {
    /// Trials per temperature (at least 2).
    pub trials: usize,
    /// Disks per snapshot.
    pub n: usize,
    /// Layers `mu = N D / L` (1).
    pub mu: f64,
    /// Snapshots per run (independent draws).
    pub snapshots: usize,
    /// Time blocks of the errors (`bin`'s blocks).
    pub blocks: usize,
    /// Seed of the first trial.
    pub seed: u64,
    /// Scratch directory for the trials' stores (each removed after its fit); `None`: a
    /// directory in the system's temporary directory.
    pub scratch: Option<PathBuf>,
    /// Calibrate the temperature-field fits on beds drawn in linear fields
    /// ([`crate::stages::calibration_field`]) instead of the isothermal fit.
    pub field: bool,
}

impl Default for CalibrationOptions {
    fn default() -> Self {
        let s = CalibrationSpec::default();
        CalibrationOptions {
            trials: s.trials,
            n: s.n,
            mu: s.mu,
            snapshots: s.snapshots,
            blocks: s.bin.blocks,
            seed: s.seed,
            scratch: None,
            field: false,
        }
    }
}

impl CalibrationOptions {
    /// The trials' spec, if every setting can make a trial.
    pub fn spec(&self) -> Result<CalibrationSpec, CalibrationError> {
        let refuse = |m: String| Err(CalibrationError::Setting(m));
        if self.trials < 2 {
            return refuse("--trials must be at least 2".into());
        }
        if self.n == 0 {
            return refuse("--n must be at least 1 disk".into());
        }
        if !(self.mu.is_finite() && self.mu > 0.0) {
            return refuse(format!("--mu = {}: must be finite and > 0 layers", self.mu));
        }
        if self.snapshots < self.blocks {
            return refuse(format!(
                "--snapshots = {}: needs at least one snapshot per block (--blocks {})",
                self.snapshots, self.blocks
            ));
        }
        let spec = CalibrationSpec {
            n: self.n,
            mu: self.mu,
            snapshots: self.snapshots,
            trials: self.trials,
            seed: self.seed,
            bin: BinSettings {
                blocks: self.blocks,
                ..Default::default()
            },
        };
        spec.bin.check()?;
        Ok(spec)
    }

    /// The key/value summary printed above the table of temperatures.
    pub fn summary(&self) -> Vec<(&'static str, Value)> {
        vec![
            ("n", Value::from(self.n)),
            ("mu", num(self.mu)),
            ("snapshots", Value::from(self.snapshots)),
            ("blocks", Value::from(self.blocks)),
            ("trials", Value::from(self.trials)),
            ("seed", Value::from(self.seed)),
            (
                "fits",
                Value::from(if self.field {
                    "luding-tz-linear, luding-tz"
                } else {
                    "luding"
                }),
            ),
        ]
    }
}

/// Run the calibration: one row per temperature (`t_over_tc`, `t` in `m g D`, the window,
/// fitted/trials, the pull statistics, coverage, scatter ratio, bias in %, median bins).
/// `note` receives the progress every 50 trials and, per temperature, the trials without
/// a fit (`study: …`, one line each). The scratch directory is removed at the end.
pub fn calibration(
    o: &CalibrationOptions,
    note: &mut dyn FnMut(&str),
) -> Result<Table, CalibrationError> {
    let spec = o.spec()?;
    let scratch = o.scratch.clone().unwrap_or_else(|| {
        std::env::temp_dir().join(format!("frostbed-calibration-{}", std::process::id()))
    });
    let eos = Eos::with_model(Model::Luding);
    if o.field {
        let table = field_calibration(o, &spec, &scratch, &eos, note);
        let _ = std::fs::remove_dir_all(&scratch);
        return table;
    }
    let fit = FitSettings {
        models: vec![Model::Luding],
        ..Default::default()
    };
    let mut table = Table::new(&[&["t_over_tc", "t", "window"][..], &STAT_COLUMNS].concat());
    for case in default_cases(&fit) {
        let row = calibrate(&scratch, &spec, &case, &eos, |k| {
            if (k + 1) % 50 == 0 {
                note(&format!(
                    "study: T = {} T_c: {} of {} trials",
                    case.t_over_tc,
                    k + 1,
                    o.trials
                ));
            }
        })?;
        if let Some(f) = &row.first_failure {
            note(&format!(
                "study: T = {} T_c: {} of {} trials without a fit; the first: {f}",
                case.t_over_tc,
                row.trials - row.fitted,
                row.trials
            ));
        }
        let mut cells = vec![num(row.t_over_tc), num(row.t), Value::from(case.window)];
        cells.extend(stat_cells(&row));
        table.push(cells);
    }
    let _ = std::fs::remove_dir_all(&scratch);
    Ok(table)
}

/// `--field`: one row per field and parameter of `luding-tz-linear` (`t0` at the window's
/// base, `slope`), with `luding-tz`'s model-check pass rate and median `χ²/dof` per field.
fn field_calibration(
    o: &CalibrationOptions,
    spec: &CalibrationSpec,
    scratch: &std::path::Path,
    eos: &Eos,
    note: &mut dyn FnMut(&str),
) -> Result<Table, CalibrationError> {
    let mut table = Table::new(
        &[
            &["t0_over_tc", "slope", "parameter", "truth"][..],
            &STAT_COLUMNS,
            &["tz_model_ok", "tz_redchi_median"],
        ]
        .concat(),
    );
    for case in default_field_cases() {
        let c = calibrate_field(scratch, spec, &case, eos, |k| {
            if (k + 1) % 50 == 0 {
                note(&format!(
                    "study: T0 = {} T_c, slope {}: {} of {} trials",
                    case.t_over_tc,
                    case.slope,
                    k + 1,
                    o.trials
                ));
            }
        })?;
        if let Some(f) = &c.t_base.first_failure {
            note(&format!(
                "study: T0 = {} T_c, slope {}: {} of {} trials without a fit; the first: {f}",
                case.t_over_tc,
                case.slope,
                c.t_base.trials - c.t_base.fitted,
                c.t_base.trials
            ));
        }
        for (name, row) in [("t0", &c.t_base), ("slope", &c.slope)] {
            let mut cells = vec![
                num(case.t_over_tc),
                num(case.slope),
                Value::from(name),
                num(row.t),
            ];
            cells.extend(stat_cells(row));
            cells.extend([num(c.tz_pass), num(c.tz_redchi)]);
            table.push(cells);
        }
    }
    Ok(table)
}

/// The pull statistics' columns of a calibration row, in table order.
const STAT_COLUMNS: [&str; 11] = [
    "fitted",
    "mean_pull",
    "mean_pull_se",
    "pull_sd",
    "student_sd",
    "within_1sigma",
    "within_2sigma",
    "scatter_ratio",
    "scatter_ratio_se",
    "bias_pct",
    "median_bins",
];

/// The cells of [`STAT_COLUMNS`] of `row`.
fn stat_cells(row: &CalibrationRow) -> Vec<Value> {
    vec![
        Value::from(format!("{}/{}", row.fitted, row.trials)),
        num(row.mean_pull.0),
        num(row.mean_pull.1),
        num(row.pull_sd),
        num(row.err_dof.map_or(f64::NAN, student_sd)),
        num(row.coverage.0),
        num(row.coverage.1),
        num(row.scatter_ratio.0),
        num(row.scatter_ratio.1),
        num(100.0 * row.bias),
        Value::from(row.median_bins),
    ]
}
