//! What a study ends with ([`RunSummary`]): per stage what was computed and what was up to
//! date, what failed, and the study's result read back from the `regressions` table
//! ([`result_table`]: per parameter set, the slopes of the frozen layers against
//! temperature beside theory; docs/pipelines.md, "Progress"; docs/stages.md, `regress`).

use std::collections::BTreeMap;
use std::path::PathBuf;

use serde_json::Value;

use crate::stages;
use crate::store::Store;
use crate::table::Table;

/// The summary of a study run here ([`super::Outcome::Done`]).
#[derive(Debug, Clone)]
pub struct RunSummary {
    /// The pipeline's name.
    pub pipeline: String,
    /// The store's root.
    pub store: PathBuf,
    /// The report's page, unless the report was off.
    pub report: Option<PathBuf>,
    /// Per stage (`simulate`, `share`, `bin`, `fit`, `compare`, `frozen`, `regress`,
    /// `report`): (items computed now, items up to date).
    pub counts: BTreeMap<&'static str, (usize, usize)>,
    /// Per stage: the items that failed (warned about; left out downstream).
    pub failed: BTreeMap<&'static str, usize>,
    /// Items computed now, over all stages.
    pub work_done: usize,
    /// The scenes that shared another's simulation, one line each.
    pub shared_simulations: Vec<String>,
    /// Snapshot passes (binning, fit, cage test) reused from another run of the same
    /// simulation.
    pub shared_passes: usize,
    /// The settings id of the `frozen` and `regressions` rows of the pipeline.
    pub settings_id: String,
    /// The study's result, when a set has a regression: see [`result_table`].
    pub result: Option<Table>,
}

impl RunSummary {
    /// Failed items over all stages.
    pub fn n_failed(&self) -> usize {
        self.failed.values().sum()
    }
}

/// The study's result per parameter set, from the `regressions` rows of the pipeline's
/// settings: the slope of the frozen layers against `T_fit` counted by mobility and by
/// density, and of the seed's procedure (`eq16` against `T_kin`), beside the theory
/// `-mu/T_c` (all in 1/(m g D)), and the mobility line's `T_c` estimate. Nothing when
/// the table cannot be read or has no such rows (no set below `T_c`). The slopes are
/// text: value ± error, % from theory and the number of runs.
pub fn result_table(store: &Store, labels: &[String], frozen_id: &str) -> Option<Table> {
    let sql = format!(
        "SELECT set, measure, t_source, n, slope, slope_err, slope_theory, pct_diff, tc, tc_est, \
         tc_est_err FROM regressions WHERE settings_id = '{frozen_id}'"
    );
    let Ok(df) = store.query(&sql) else {
        return None;
    };
    let cols = (|| {
        Some((
            stages::str_col(&df, "set").ok()?,
            stages::str_col(&df, "measure").ok()?,
            stages::str_col(&df, "t_source").ok()?,
            [
                "n",
                "slope",
                "slope_err",
                "slope_theory",
                "pct_diff",
                "tc",
                "tc_est",
                "tc_est_err",
            ]
            .map(|c| stages::f64_col(&df, c).ok()),
        ))
    })();
    let Some((
        set,
        measure,
        src,
        [Some(n), Some(b), Some(be), Some(bt), Some(pct), Some(tc), Some(est), Some(este)],
    )) = cols
    else {
        return None;
    };
    let find = |label: &str, m: &str, t: &str| {
        (0..set.len())
            .find(|&i| set[i] == label && measure[i] == m && src[i] == t && b[i].is_finite())
    };
    let pm = |v: f64, e: f64, d: usize| match e.is_finite() {
        true => format!("{v:.d$} ± {e:.2}"),
        false => format!("{v:.d$}"),
    };
    // A line through two runs has no error (no degree of freedom left): not a result.
    let slope = |i: Option<usize>| match i {
        Some(i) if n[i] < 3.0 => format!("– (n {}: too few runs)", n[i]),
        Some(i) => format!("{} ({:+.1}%, n {})", pm(b[i], be[i], 3), pct[i], n[i]),
        None => "–".into(),
    };
    let mut t = Table::new(&[
        "set",
        "mobility vs T_fit",
        "density vs T_fit",
        "seed's eq16 vs T_kin",
        "theory",
        "T_c",
        "T_c est (mobility)",
    ]);
    for label in labels {
        let mob = find(label, "mobility", "fit");
        let (den, seed) = (find(label, "density", "fit"), find(label, "eq16", "kin"));
        let Some(any) = mob.or(den).or(seed) else {
            continue;
        };
        let tc_est = mob
            .filter(|&i| est[i].is_finite() && n[i] >= 3.0)
            .map_or("–".into(), |i| pm(est[i], este[i], 4));
        t.push(vec![
            Value::from(label.clone()),
            Value::from(slope(mob)),
            Value::from(slope(den)),
            Value::from(slope(seed)),
            Value::from(format!("{:.4}", bt[any])),
            Value::from(format!("{:.4}", tc[any])),
            Value::from(tc_est),
        ]);
    }
    (!t.rows.is_empty()).then_some(t)
}
