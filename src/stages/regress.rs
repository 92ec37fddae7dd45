//! # `regress`: frozen layers against temperature, per parameter set (`regressions`)
//!
//! For each parameter set, each frozen-layer measure (`mobility`, `density`, `eq16`) and
//! each temperature source (`fit`: `T_fit`; `kin`: `T_kin`; `front`: the measured
//! temperature at the measure's front, `t_front` or `t_front_density` of `frozen`;
//! `field`: the fitted `luding-tz-linear` field at that front, `t_front_field` or
//! `t_front_field_density`; the last two for `mobility` and `density`), an OLS line
//! `zeta_f = a + b T` over the set's runs below `T_c` ([`crate::analysis::ols`]), in
//! reduced units (`T` in `m g D`) and, when the set's SI scales are known and shared, in
//! SI (`T` in J). It records slope ± SE, intercept ± SE, `R^2`, `n`, the critical
//! temperature estimated from the intercept on the `T` axis (`-a/b`, delta-method
//! error), the theory slope `-mu/T_c` and the percent difference
//! `100 (b - b_theory)/|b_theory|`.
//!
//! **Effective freezing pressure.** The slope of the counted layers is also written as
//! `p_f = -slope` with its error (`p_f`, `p_f_err`): by force balance the fluid above the
//! crystal holds `p_f T*` layers, so `p_f` is `beta P D^2` at the top of the crystal
//! ([`crate::theory`]). Beside it, `nu_f_luding`, `nu_f_henderson` and `nu_f_enskog` give the
//! density at which each EOS carries that pressure ([`crate::theory::freezing_density`]):
//! the threshold `nu_th` whose theory slope the measure reproduces. Compare them with the
//! hard-disk phase boundaries ([`crate::theory::COEXISTENCE`]). For `eq16` these only restate
//! the temperature comparison.
//!
//! The measures: `mobility` and `density` count the frozen layers in the bed
//! ([`super::frozen`]). `eq16` is the seed's own procedure (A. E. Koser and P. V. Quinn,
//! its Sec. 4 and Fig. 7: "To calculate the number of frozen layers for each
//! simulation, we use Eq. (16), where T is calculated numerically"): `zeta_f` is
//! `mu (1 - T'/T_c)` evaluated at the *other* temperature `T'` (`T_kin` for
//! `t_source = fit`, `T_fit` for `kin`; the `frozen` columns `zeta_theory_kin` and
//! `zeta_theory_fit`). While `T'` is below `T_c` too, its slope is exactly `-mu/T_c`
//! times the slope of `T'` against `T` (a run with `T < T_c <= T'` enters with 0 layers,
//! as Eq. 16 gives). So it tests the fitted temperature against the kinetic one through
//! Eq. 16, and says nothing about where the bed freezes. It is there to put the seed's 2.45% beside
//! the same number from our runs; the counted measures are the test of the theory.
//!
//! **The model check.** `fits_failing` counts the runs of a line whose `T_fit` comes from a
//! fit that fails the model check (`fits.model_ok`), and `model_ok` is false when there is
//! any: such a slope is not a measurement of the bed (e.g. a driven set against its
//! isothermal `T_fit`; regress it against `front` instead, docs/driven-beds.md).
//!
//! A set's regression uses every complete run of the set in the catalog (or, from
//! [`regress_runs`], every run of a given list: `frostbed run` gives its pipeline's runs)
//! that has `frozen` rows with the same settings (`settings_id`, which chains the bin,
//! fit and frozen settings); rows of runs no longer in the catalog or the list are left
//! out. The selection only chooses which sets to recompute. Output:
//! `regressions/set=<label>/<key>.parquet`, keyed by the settings, so re-running after
//! new runs arrive replaces the set's earlier regression. Runs without a parameter set
//! are grouped under `unlabelled`.

use std::collections::{BTreeMap, BTreeSet};

use serde_json::json;

use super::table::{write, TableBuilder};
use super::{f64_col, settings_key, str_col, Result, Selection, StageError};
use crate::analysis::ols::{fit_line, Line};
use crate::eos::{Eos, Model};
use crate::store::Store;
use crate::theory::freezing_density;

/// Name of the table written by this stage.
pub const TABLE: &str = "regressions";

/// Label of runs without a parameter set.
pub const UNLABELLED: &str = "unlabelled";

/// One regression.
#[derive(Debug, Clone)]
pub struct Regression {
    /// Parameter set.
    pub set: String,
    /// `mobility`, `density` or `eq16` (the seed's procedure; module docs).
    pub measure: String,
    /// `fit` or `kin`.
    pub t_source: String,
    /// The line in reduced units (`zeta` against `T*`); `None` with fewer than 2 runs below `T_c`.
    pub line: Option<Line>,
    /// Layers `mu`.
    pub mu: f64,
    /// Theory `T_c*` (`m g D`).
    pub tc: f64,
    /// Theory slope `-mu/T_c*` (1/(m g D)).
    pub slope_theory: f64,
    /// Energy unit `m g D` in J, when shared by the set.
    pub energy_j: Option<f64>,
    /// Runs used.
    pub runs: Vec<String>,
    /// Runs used whose `T_fit` comes from a fit that fails the model check
    /// ([`crate::analysis::model_check`]): the line then rests on temperatures the model
    /// does not give (empty for the sources that do not use `T_fit`).
    pub failing_fits: Vec<String>,
    /// Settings id of the inputs.
    pub settings_id: String,
    /// Hash of the `frozen` row keys the set's regressions were computed from.
    pub inputs: String,
}

/// The `param_set` column of `frozen` rows, `unlabelled` for nulls.
fn set_labels(df: &polars::prelude::DataFrame) -> Result<Vec<String>> {
    Ok(df
        .column("param_set")?
        .str()?
        .iter()
        .map(|v| v.unwrap_or(UNLABELLED).to_string())
        .collect())
}

/// Hash of a sorted list of `frozen` keys and of the analysis code digest (the identity
/// of a regression's inputs: a new build of the analysis regresses again, as it recomputes
/// the `frozen` rows under the same keys).
pub fn inputs_hash(keys: &mut [String]) -> String {
    keys.sort();
    settings_key(
        "inputs",
        &json!({"frozen": keys, "code": crate::version::ANALYSIS_CODE}),
    )
}

/// The inputs hash of set `label`'s `frozen` rows with settings id `settings_id` as
/// they are now, and the one recorded in its `regressions` rows (if any).
///
/// Only rows of the runs in `runs` count (see [`regress_runs`]).
pub fn staleness(
    store: &Store,
    label: &str,
    settings_id: &str,
    runs: &BTreeSet<String>,
) -> Result<(Option<String>, Option<String>)> {
    let now = match store.scan(super::frozen::TABLE)? {
        None => None,
        Some(lf) => {
            let df = lf.collect()?;
            if df.height() == 0 {
                None
            } else {
                let keys = str_col(&df, "key")?;
                let run = str_col(&df, "run")?;
                let sid = str_col(&df, "settings_id")?;
                let set = set_labels(&df)?;
                let mut k: Vec<String> = (0..df.height())
                    .filter(|&i| set[i] == label && sid[i] == settings_id && runs.contains(&run[i]))
                    .map(|i| keys[i].clone())
                    .collect();
                (!k.is_empty()).then(|| inputs_hash(&mut k))
            }
        }
    };
    let dir = store.table_dir(TABLE).join(format!("set={label}"));
    let stored = if dir.exists() {
        let files: Vec<_> = crate::store::read::table_files(&dir)?
            .into_iter()
            .map(|f| f.0)
            .collect();
        let mut found = None;
        for f in files {
            let df = super::read_file(&f)?;
            if let (Ok(sids), Ok(inp)) = (str_col(&df, "settings_id"), str_col(&df, "inputs")) {
                if let Some(i) = (0..df.height()).find(|&i| sids[i] == settings_id) {
                    found = Some(inp[i].clone());
                }
            }
        }
        found
    } else {
        None
    };
    Ok((now, stored))
}

/// The models whose freezing density `regressions` gives (`nu_f_<model>`).
pub const FREEZING_MODELS: [Model; 3] = [Model::Luding, Model::Henderson, Model::Enskog];

impl Regression {
    /// Effective freezing pressure `p_f = -slope` (`beta P D^2`, dimensionless) and its
    /// standard error (module docs).
    pub fn p_f(&self) -> Option<(f64, Option<f64>)> {
        self.line.as_ref().map(|l| (-l.slope, l.slope_err))
    }

    /// The density at which `model` carries `p_f` ([`crate::theory::freezing_density`]).
    pub fn nu_f(&self, model: Model) -> Option<f64> {
        let (p, _) = self.p_f()?;
        freezing_density(&Eos::with_model(model), p)
    }

    /// Percent difference of the slope from theory.
    pub fn pct_diff(&self) -> Option<f64> {
        self.line
            .as_ref()
            .map(|l| 100.0 * (l.slope - self.slope_theory) / self.slope_theory.abs())
    }
}

/// Regress the frozen layers of the selected sets over the complete runs of the catalog,
/// and write the `regressions` rows.
pub fn regress(store: &Store, sel: &Selection) -> Result<Vec<Regression>> {
    regress_runs(store, sel, &complete_runs(store)?)
}

/// The ids of the catalog's complete runs.
pub fn complete_runs(store: &Store) -> Result<BTreeSet<String>> {
    Ok(store
        .runs()?
        .into_iter()
        .filter(|e| e.status == crate::store::catalog::RunStatus::Complete)
        .map(|e| e.run)
        .collect())
}

/// Like [`regress`], over the `frozen` rows of the runs in `runs` only.
pub fn regress_runs(
    store: &Store,
    sel: &Selection,
    runs: &BTreeSet<String>,
) -> Result<Vec<Regression>> {
    let entries = store.runs()?;
    let wanted: Vec<String> = {
        let picked = sel.resolve(store)?;
        let mut s: Vec<String> = picked
            .iter()
            .map(|e| e.param_set.clone().unwrap_or_else(|| UNLABELLED.into()))
            .collect();
        s.sort();
        s.dedup();
        s
    };
    let Some(lf) = store.scan(super::frozen::TABLE)? else {
        return Err(StageError::Selection(
            "no `frozen` table yet; run `frostbed frozen` first".into(),
        ));
    };
    let df = lf.collect()?;
    if df.height() == 0 {
        return Err(StageError::Selection(
            "the `frozen` table is empty; run `frostbed frozen` first".into(),
        ));
    }
    let run = str_col(&df, "run")?;
    let fkeys = str_col(&df, "key")?;
    let sid = str_col(&df, "settings_id")?;
    let set = set_labels(&df)?;
    let mu = f64_col(&df, "mu")?;
    let tc = f64_col(&df, "tc")?;
    let t_fit = f64_col(&df, "t_fit")?;
    let t_kin = f64_col(&df, "t_kin")?;
    let z_mob = f64_col(&df, "zeta_mobility")?;
    let z_den = f64_col(&df, "zeta_density")?;
    let z_th_fit = f64_col(&df, "zeta_theory_fit")?;
    let z_th_kin = f64_col(&df, "zeta_theory_kin")?;
    // Columns added later: NaN (front) and `true` (model check) for older rows.
    let or_nan = |c: &str| f64_col(&df, c).unwrap_or_else(|_| vec![f64::NAN; df.height()]);
    let (t_front, t_front_den) = (or_nan("t_front"), or_nan("t_front_density"));
    let (t_field, t_field_den) = (or_nan("t_front_field"), or_nan("t_front_field_density"));
    let ok_col = |name: &str| -> Result<Vec<bool>> {
        Ok(match df.column(name) {
            Ok(c) => c
                .cast(&polars::prelude::DataType::String)?
                .str()?
                .iter()
                .map(|v| v != Some("false"))
                .collect(),
            Err(_) => vec![true; df.height()],
        })
    };
    let (fit_ok, field_ok) = (ok_col("fit_model_ok")?, ok_col("field_model_ok")?);
    // Group row indices by (set, settings id).
    let mut groups: BTreeMap<(String, String), Vec<usize>> = BTreeMap::new();
    for i in 0..df.height() {
        if wanted.contains(&set[i]) && runs.contains(&run[i]) {
            groups
                .entry((set[i].clone(), sid[i].clone()))
                .or_default()
                .push(i);
        }
    }
    if groups.is_empty() {
        return Err(StageError::Selection(format!(
            "no `frozen` rows for the selected set(s) {}; run `frostbed frozen` first",
            wanted.join(", ")
        )));
    }
    let mut out = Vec::new();
    for ((label, settings_id), idx) in groups {
        let mu0 = mu[idx[0]];
        if let Some(&j) = idx.iter().find(|&&j| (mu[j] - mu0).abs() > 1e-9 * mu0) {
            return Err(StageError::run(
                &run[j],
                "mu",
                format!(
                    "parameter set `{label}` mixes mu = {mu0} and mu = {}; give runs with different mu different sets",
                    mu[j]
                ),
            ));
        }
        let tc0 = tc[idx[0]];
        // Shared SI energy unit, if every run has the same one.
        let units: Vec<Option<f64>> = idx
            .iter()
            .map(|&j| {
                entries
                    .iter()
                    .find(|e| e.run == run[j])
                    .and_then(|e| e.scales.energy_j())
            })
            .collect();
        let energy_j = match units.first().copied().flatten() {
            Some(u)
                if units
                    .iter()
                    .all(|v| v.is_some_and(|w| (w - u).abs() <= 1e-12 * u)) =>
            {
                Some(u)
            }
            _ => None,
        };
        let mut keys: Vec<String> = idx.iter().map(|&j| fkeys[j].clone()).collect();
        let inputs = inputs_hash(&mut keys);
        let mut group_out = Vec::new();
        // (measure, temperature source, its temperatures, the layers regressed on them,
        // the model check of the fit the temperatures come from, if one does).
        let series = [
            ("mobility", "fit", &t_fit, &z_mob, Some(&fit_ok)),
            ("mobility", "kin", &t_kin, &z_mob, None),
            ("mobility", "front", &t_front, &z_mob, None),
            ("mobility", "field", &t_field, &z_mob, Some(&field_ok)),
            ("density", "fit", &t_fit, &z_den, Some(&fit_ok)),
            ("density", "kin", &t_kin, &z_den, None),
            ("density", "front", &t_front_den, &z_den, None),
            ("density", "field", &t_field_den, &z_den, Some(&field_ok)),
            ("eq16", "fit", &t_fit, &z_th_kin, Some(&fit_ok)),
            ("eq16", "kin", &t_kin, &z_th_fit, Some(&fit_ok)),
        ];
        for (measure, src, ts, zs, checked) in series {
            let below: Vec<usize> = idx
                .iter()
                .copied()
                .filter(|&j| ts[j] < tc0 && zs[j].is_finite())
                .collect();
            let x: Vec<f64> = below.iter().map(|&j| ts[j]).collect();
            let y: Vec<f64> = below.iter().map(|&j| zs[j]).collect();
            let line = if x.len() >= 2 {
                fit_line(&x, &y).ok()
            } else {
                None
            };
            let mut runs: Vec<String> = below.iter().map(|&j| run[j].clone()).collect();
            runs.sort();
            let mut failing: Vec<String> = below
                .iter()
                .filter(|&&j| checked.is_some_and(|ok| !ok[j]))
                .map(|&j| run[j].clone())
                .collect();
            failing.sort();
            group_out.push(Regression {
                set: label.clone(),
                measure: measure.into(),
                t_source: src.into(),
                line,
                mu: mu0,
                tc: tc0,
                slope_theory: -mu0 / tc0,
                energy_j,
                runs,
                failing_fits: failing,
                settings_id: settings_id.clone(),
                inputs: inputs.clone(),
            });
        }
        let key = settings_key("regress", &json!({"set": label, "inputs": settings_id}));
        write_set(store, &label, &key, &group_out)?;
        out.extend(group_out);
    }
    Ok(out)
}

fn write_set(store: &Store, label: &str, key: &str, rs: &[Regression]) -> Result<()> {
    let n = rs.len();
    let l = |f: &dyn Fn(&Line) -> Option<f64>| -> Vec<Option<f64>> {
        rs.iter().map(|r| r.line.as_ref().and_then(f)).collect()
    };
    let si =
        |f: &dyn Fn(&Regression) -> Option<f64>| -> Vec<Option<f64>> { rs.iter().map(f).collect() };
    let mut b = TableBuilder::new();
    b.str("key", vec![key.to_string(); n])
        .str(
            "settings_id",
            rs.iter().map(|r| r.settings_id.clone()).collect(),
        )
        .str("measure", rs.iter().map(|r| r.measure.clone()).collect())
        .str("t_source", rs.iter().map(|r| r.t_source.clone()).collect())
        .i64(
            "n",
            "1",
            rs.iter()
                .map(|r| r.line.as_ref().map_or(r.runs.len(), |l| l.n) as i64)
                .collect(),
        )
        .f64("mu", "1", rs.iter().map(|r| r.mu).collect())
        .f64("tc", "m g D", rs.iter().map(|r| r.tc).collect())
        .f64_opt("slope", "1/(m g D)", l(&|x| Some(x.slope)))
        .f64_opt("slope_err", "1/(m g D)", l(&|x| x.slope_err))
        .f64_opt("intercept", "layers", l(&|x| Some(x.intercept)))
        .f64_opt("intercept_err", "layers", l(&|x| x.intercept_err))
        .f64_opt("r2", "1", l(&|x| Some(x.r2)))
        .f64_opt("tc_est", "m g D", l(&|x| Some(x.root)))
        .f64_opt("tc_est_err", "m g D", l(&|x| x.root_err))
        .f64(
            "slope_theory",
            "1/(m g D)",
            rs.iter().map(|r| r.slope_theory).collect(),
        )
        .f64_opt("pct_diff", "%", rs.iter().map(|r| r.pct_diff()).collect())
        .f64_opt("p_f", "1", si(&|r| Some(r.p_f()?.0)))
        .f64_opt("p_f_err", "1", si(&|r| r.p_f()?.1));
    for m in FREEZING_MODELS {
        b.f64_opt(&format!("nu_f_{}", m.name()), "1", si(&|r| r.nu_f(m)));
    }
    b.f64_opt("energy_unit_j", "J", si(&|r| r.energy_j))
        .f64_opt(
            "slope_si",
            "1/J",
            si(&|r| Some(r.line.as_ref()?.slope / r.energy_j?)),
        )
        .f64_opt(
            "slope_si_err",
            "1/J",
            si(&|r| Some(r.line.as_ref()?.slope_err? / r.energy_j?)),
        )
        .f64_opt("tc_j", "J", si(&|r| Some(r.tc * r.energy_j?)))
        .f64_opt(
            "tc_est_j",
            "J",
            si(&|r| Some(r.line.as_ref()?.root * r.energy_j?)),
        )
        .f64_opt(
            "tc_est_j_err",
            "J",
            si(&|r| Some(r.line.as_ref()?.root_err? * r.energy_j?)),
        )
        .f64_opt(
            "slope_theory_si",
            "1/J",
            si(&|r| Some(r.slope_theory / r.energy_j?)),
        )
        .str("runs", rs.iter().map(|r| r.runs.join(",")).collect())
        .i64(
            "fits_failing",
            "1",
            rs.iter().map(|r| r.failing_fits.len() as i64).collect(),
        )
        .bool(
            "model_ok",
            rs.iter().map(|r| r.failing_fits.is_empty()).collect(),
        )
        .str("inputs", rs.iter().map(|r| r.inputs.clone()).collect());
    write(store, TABLE, &[("set", label)], key, &b)?;
    Ok(())
}
