//! # The report's inputs: the stage tables as typed rows, and the settings shown
//!
//! Each table is read whole with [`Store::scan`] (they are small: one row per fit, per
//! frozen-layer measurement, per regression; `profiles` one row per bin). A table that is
//! missing, empty or unreadable becomes a [`Loaded::Missing`] with the reason, never an
//! error: the report shows a note in its place.
//!
//! Stage tables keep the outputs of different settings side by side ([`settings_key`]
//! ids). The report shows one settings id per table (per model for `fits`): the one given
//! in [`super::ReportOptions::settings`] if present, else the one with the most rows.
//!
//! Units are those of the tables (`docs/stages.md`): lengths in `D`, temperatures in
//! `m g D`, SI columns in J.
//!
//! [`settings_key`]: crate::stages::settings_key

use std::collections::BTreeMap;

use polars::prelude::{DataFrame, DataType};

use crate::stages::{f64_col, str_col, StageError};
use crate::store::Store;

/// A table as read for the report: its rows, or why there are none.
#[derive(Debug, Clone)]
pub enum Loaded<T> {
    /// The rows (at least one).
    Rows(Vec<T>),
    /// No rows: the reason, for a note in the page.
    Missing(String),
}

impl<T> Loaded<T> {
    /// The rows, or an empty slice.
    pub fn rows(&self) -> &[T] {
        match self {
            Loaded::Rows(r) => r,
            Loaded::Missing(_) => &[],
        }
    }
    /// The reason there are no rows, if so.
    pub fn missing(&self) -> Option<&str> {
        match self {
            Loaded::Rows(_) => None,
            Loaded::Missing(m) => Some(m),
        }
    }
}

/// One row of `fits` (the columns the report uses).
#[derive(Debug, Clone)]
pub struct FitRec {
    /// Run id.
    pub run: String,
    /// Parameter set (`unlabelled` if none).
    pub set: String,
    /// Settings id.
    pub settings_id: String,
    /// The binned profile fitted.
    pub profile_key: String,
    /// EOS model name (`luding`, `enskog`, `ideal`, …).
    pub model: String,
    /// Fitted temperature and its error (`m g D`).
    pub t_fit: f64,
    /// Standard error of `t_fit` (`m g D`; NaN if none).
    pub t_fit_err: f64,
    /// Jackknife error of `t_fit` over quarters of the run (`m g D`; NaN if none).
    pub t_fit_err_jk4: f64,
    /// Kinetic temperature of the run and its error (`m g D`).
    pub t_kin: f64,
    /// Standard error of `t_kin` (`m g D`).
    pub t_kin_err: f64,
    /// Base height of the model profile (`D`).
    pub z0: f64,
    /// Fit window (`D`).
    pub window: (f64, f64),
    /// Mass of the model profile above its base (layers).
    pub mu_window: f64,
    /// Reduced χ².
    pub redchi: f64,
    /// χ².
    pub chi2: f64,
    /// Bins in the window.
    pub n_points: f64,
    /// Layers of the run (`mu`; NaN in files without the column).
    pub mu: f64,
    /// Region of the automatic window: `fluid` (the temperature) or `bed` (the model
    /// comparison over the whole bed).
    pub region: String,
    /// Whether the optimiser converged.
    pub converged: bool,
    /// Whether the fit's data were slice-area fractions (`fit --area`, the bed window).
    pub area: bool,
    /// Whether the model passes the check of its fit (`model_ok`; `true` for files written
    /// before the check): see [`crate::analysis::model_check`].
    pub model_ok: bool,
    /// `luding-tz-linear`'s slope `dT/dz` and its error (`m g D` per `D`; NaN otherwise).
    pub t_slope: f64,
    /// Standard error of `t_slope` (`m g D` per `D`; NaN if none).
    pub t_slope_err: f64,
    /// `luding-tz`'s smoothing width (`D`; NaN otherwise).
    pub field_smooth: f64,
}

/// One binned profile of `profiles` (all its bins, in order).
#[derive(Debug, Clone)]
pub struct ProfileRec {
    /// Run id.
    pub run: String,
    /// Profile key (referenced by fits as `profile_key`).
    pub key: String,
    /// Settings id.
    pub settings_id: String,
    /// Bin edges (`D`), one more than the bins.
    pub edges: Vec<f64>,
    /// `nu` per bin (1).
    pub nu: Vec<f64>,
    /// Block standard error of `nu` per bin (1).
    pub nu_err: Vec<f64>,
    /// Exact slice-area fraction per bin (1; NaN when binned without `--area`).
    pub nu_area: Vec<f64>,
    /// Block standard error of `nu_area` (1; NaN when binned without `--area`).
    pub nu_area_err: Vec<f64>,
    /// Equilibration cut (`sqrt(D/g)`), if any.
    pub t_min: Option<f64>,
    /// Kinetic temperature per bin (`m g D`; NaN where the bin has none or the file lacks it).
    pub t_kin_bin: Vec<f64>,
    /// Block standard error of `t_kin_bin` (`m g D`).
    pub t_kin_bin_err: Vec<f64>,
}

/// One row of `frozen`.
#[derive(Debug, Clone)]
pub struct FrozenRec {
    /// Run id.
    pub run: String,
    /// Settings id.
    pub settings_id: String,
    /// Profile the fit used (its `t_min` is the data's start).
    pub profile_key: String,
    /// Parameter set (`unlabelled` if none).
    pub set: String,
    /// EOS model of `T_fit` and `T_c`.
    pub model: String,
    /// Layers `mu`.
    pub mu: f64,
    /// Theory `T_c` (`m g D`).
    pub tc: f64,
    /// Theory `T_c` in J (NaN without SI scales).
    pub tc_j: f64,
    /// Fitted temperature and its error (`m g D`).
    pub t_fit: (f64, f64),
    /// Kinetic temperature and its error (`m g D`).
    pub t_kin: (f64, f64),
    /// Frozen layers by mobility and its error (layers; error NaN if none).
    pub zeta_mobility: (f64, f64),
    /// Frozen layers by density (layers).
    pub zeta_density: f64,
    /// The seed's Eq. 16 at `T_kin`: `mu (1 - T_kin/T_c)` below `T_c`, 0 above (layers;
    /// the `frozen` column `zeta_theory_kin`; NaN if the column is absent or `T_kin` is
    /// not finite).
    pub zeta_eq16_kin: f64,
    /// Cage-test window (`sqrt(D/g)`) and threshold (`D`).
    pub window: f64,
    /// Cage threshold (`D`).
    pub threshold: f64,
    /// Density threshold `nu_th` (1).
    pub nu_th: f64,
    /// Density at the mobility front by force balance at `T_fit` (1; NaN if none, or in
    /// rows written before it was recorded).
    pub nu_front: f64,
}

/// One row of `regressions`.
#[derive(Debug, Clone)]
pub struct RegRec {
    /// Parameter set.
    pub set: String,
    /// Settings id (that of the `frozen` rows regressed).
    pub settings_id: String,
    /// `mobility` or `density`.
    pub measure: String,
    /// `fit` or `kin`.
    pub t_source: String,
    /// Runs in the regression.
    pub n: f64,
    /// Layers `mu`.
    pub mu: f64,
    /// Theory `T_c` (`m g D`).
    pub tc: f64,
    /// Slope and its error (1/(m g D); NaN if none).
    pub slope: (f64, f64),
    /// Intercept (layers).
    pub intercept: f64,
    /// `T_c` estimate `-a/b` and its error (`m g D`).
    pub tc_est: (f64, f64),
    /// Theory slope `-mu/T_c` (1/(m g D)).
    pub slope_theory: f64,
    /// `100 (slope - theory)/|theory|` (%).
    pub pct_diff: f64,
    /// `m g D` in J (NaN when unknown or not shared).
    pub energy_unit_j: f64,
    /// Slope and its error in 1/J.
    pub slope_si: (f64, f64),
    /// Theory slope in 1/J.
    pub slope_theory_si: f64,
    /// Theory `T_c` in J.
    pub tc_j: f64,
    /// `T_c` estimate and its error in J.
    pub tc_est_j: (f64, f64),
}

/// Every input of the report.
#[derive(Debug, Clone)]
pub struct Inputs {
    /// Fluid-window fits of the settings shown (one per run and model).
    pub fits: Loaded<FitRec>,
    /// Bed-window fits (the model comparison) of the settings shown, one per run and
    /// model; empty when the store has none.
    pub bed_fits: Vec<FitRec>,
    /// Profiles referenced by the fits shown, by key.
    pub profiles: BTreeMap<String, ProfileRec>,
    /// Why profiles are missing, if they are.
    pub profiles_missing: Option<String>,
    /// `frozen` rows of the settings shown.
    pub frozen: Loaded<FrozenRec>,
    /// `regressions` rows of the settings shown.
    pub regressions: Loaded<RegRec>,
    /// Settings ids shown, per table (and model): `(table, label, id, rows shown, ids present)`.
    pub settings: Vec<SettingsShown>,
}

/// Which settings id a table shows.
#[derive(Debug, Clone, PartialEq)]
pub struct SettingsShown {
    /// Table name.
    pub table: String,
    /// What the id is chosen for (e.g. the model), or empty.
    pub scope: String,
    /// The id shown.
    pub id: String,
    /// Rows with that id (profiles, for `profiles`).
    pub rows: usize,
    /// Distinct ids in the table (for the scope).
    pub ids_present: usize,
}

/// A float column, or NaN when the table has no such column (older files).
fn f64_or_nan(df: &DataFrame, name: &str) -> Result<Vec<f64>, StageError> {
    if df.column(name).is_err() {
        return Ok(vec![f64::NAN; df.height()]);
    }
    f64_col(df, name)
}

/// A string column, with `default` for nulls or when the column is absent.
fn str_or(df: &DataFrame, name: &str, default: &str) -> Result<Vec<String>, StageError> {
    let Ok(c) = df.column(name) else {
        return Ok(vec![default.to_string(); df.height()]);
    };
    let c = c.cast(&DataType::String)?;
    Ok(c.str()?
        .iter()
        .map(|v| v.unwrap_or(default).to_string())
        .collect())
}

/// Read a whole table, or the reason it has no rows.
fn read_table(store: &Store, table: &str, stage: &str) -> Result<DataFrame, String> {
    let lf = match store.scan(table) {
        Ok(Some(lf)) => lf,
        Ok(None) => {
            return Err(format!(
                "table `{table}` is missing from the store; run `frostbed {stage}`"
            ))
        }
        Err(e) => return Err(format!("table `{table}` could not be read: {e}")),
    };
    match lf.collect() {
        Ok(df) if df.height() == 0 => {
            Err(format!("table `{table}` is empty; run `frostbed {stage}`"))
        }
        Ok(df) => Ok(df),
        Err(e) => Err(format!("table `{table}` could not be read: {e}")),
    }
}

/// The settings id to show among `ids` (one per row): the first of `preferred` present,
/// else the most frequent (ties: the smallest).
pub fn pick_settings<'a>(
    ids: impl Iterator<Item = &'a str>,
    preferred: &[String],
) -> Option<(String, usize, usize)> {
    let mut count: BTreeMap<&str, usize> = BTreeMap::new();
    for id in ids {
        *count.entry(id).or_default() += 1;
    }
    let chosen = preferred
        .iter()
        .find(|p| count.contains_key(p.as_str()))
        .map(|p| p.as_str())
        .or_else(|| {
            count
                .iter()
                .max_by(|a, b| a.1.cmp(b.1).then(b.0.cmp(a.0)))
                .map(|(k, _)| *k)
        })?;
    Some((chosen.to_string(), count[chosen], count.len()))
}

fn fits_of(df: &DataFrame) -> Result<Vec<FitRec>, StageError> {
    let run = str_col(df, "run")?;
    let sid = str_col(df, "settings_id")?;
    let pk = str_col(df, "profile_key")?;
    let model = str_col(df, "model")?;
    let t_fit = f64_col(df, "t_fit")?;
    let t_fit_err = f64_or_nan(df, "t_fit_err")?;
    let t_fit_err_jk4 = f64_or_nan(df, "t_fit_err_jk4")?;
    let t_kin = f64_col(df, "t_kin")?;
    let t_kin_err = f64_or_nan(df, "t_kin_err")?;
    let z0 = f64_col(df, "z0")?;
    let (lo, hi) = (f64_col(df, "window_lo")?, f64_col(df, "window_hi")?);
    let mu_w = f64_col(df, "mu_window")?;
    let redchi = f64_or_nan(df, "redchi")?;
    let chi2 = f64_or_nan(df, "chi2")?;
    let np = f64_or_nan(df, "n_points")?;
    let mu = f64_or_nan(df, "mu")?;
    let region = str_or(df, "window", "fluid")?;
    let conv = str_or(df, "converged", "true")?;
    let set = str_or(df, "param_set", crate::stages::regress::UNLABELLED)?;
    let area = str_or(df, "area", "false")?;
    let ok = str_or(df, "model_ok", "")?;
    let (slope, slope_err) = (f64_or_nan(df, "t_slope")?, f64_or_nan(df, "t_slope_err")?);
    let smooth = f64_or_nan(df, "field_smooth")?;
    Ok((0..df.height())
        .map(|i| FitRec {
            run: run[i].clone(),
            set: set[i].clone(),
            settings_id: sid[i].clone(),
            profile_key: pk[i].clone(),
            model: model[i].clone(),
            t_fit: t_fit[i],
            t_fit_err: t_fit_err[i],
            t_fit_err_jk4: t_fit_err_jk4[i],
            t_kin: t_kin[i],
            t_kin_err: t_kin_err[i],
            z0: z0[i],
            window: (lo[i], hi[i]),
            mu_window: mu_w[i],
            redchi: redchi[i],
            chi2: chi2[i],
            n_points: np[i],
            mu: mu[i],
            region: region[i].clone(),
            converged: conv[i] == "true",
            area: area[i] == "true",
            // Files written before the check have no mark.
            model_ok: ok[i] != "false",
            t_slope: slope[i],
            t_slope_err: slope_err[i],
            field_smooth: smooth[i],
        })
        .collect())
}

fn profiles_of(df: &DataFrame, keys: &[&str]) -> Result<BTreeMap<String, ProfileRec>, StageError> {
    let key = str_col(df, "key")?;
    let run = str_col(df, "run")?;
    let sid = str_col(df, "settings_id")?;
    let bin = f64_col(df, "bin")?;
    let (lo, hi) = (f64_col(df, "z_lo")?, f64_col(df, "z_hi")?);
    let (nu, err) = (f64_col(df, "nu")?, f64_col(df, "nu_err")?);
    let t_min = f64_or_nan(df, "t_min")?;
    let (area, area_err) = (f64_or_nan(df, "nu_area")?, f64_or_nan(df, "nu_area_err")?);
    let (tk, tk_err) = (
        f64_or_nan(df, "t_kin_bin")?,
        f64_or_nan(df, "t_kin_bin_err")?,
    );
    let mut idx: BTreeMap<&str, Vec<usize>> = BTreeMap::new();
    for (i, k) in key.iter().enumerate() {
        if keys.contains(&k.as_str()) {
            idx.entry(k.as_str()).or_default().push(i);
        }
    }
    let mut out = BTreeMap::new();
    for (k, mut ix) in idx {
        ix.sort_by(|&a, &b| bin[a].total_cmp(&bin[b]));
        let i0 = ix[0];
        let mut edges: Vec<f64> = ix.iter().map(|&i| lo[i]).collect();
        edges.push(hi[*ix.last().expect("non-empty")]);
        out.insert(
            k.to_string(),
            ProfileRec {
                run: run[i0].clone(),
                key: k.to_string(),
                settings_id: sid[i0].clone(),
                edges,
                nu: ix.iter().map(|&i| nu[i]).collect(),
                nu_err: ix.iter().map(|&i| err[i]).collect(),
                nu_area: ix.iter().map(|&i| area[i]).collect(),
                nu_area_err: ix.iter().map(|&i| area_err[i]).collect(),
                t_min: (!t_min[i0].is_nan()).then_some(t_min[i0]),
                t_kin_bin: ix.iter().map(|&i| tk[i]).collect(),
                t_kin_bin_err: ix.iter().map(|&i| tk_err[i]).collect(),
            },
        );
    }
    Ok(out)
}

fn frozen_of(df: &DataFrame) -> Result<Vec<FrozenRec>, StageError> {
    let run = str_col(df, "run")?;
    let sid = str_col(df, "settings_id")?;
    let pk = str_col(df, "profile_key")?;
    let set = str_or(df, "param_set", crate::stages::regress::UNLABELLED)?;
    let model = str_or(df, "model", "luding")?;
    let g = |n: &str| f64_or_nan(df, n);
    let (mu, tc, tc_j) = (g("mu")?, g("tc")?, g("tc_j")?);
    let (tf, tfe, tk, tke) = (g("t_fit")?, g("t_fit_err")?, g("t_kin")?, g("t_kin_err")?);
    let (zm, zme, zd, zq) = (
        g("zeta_mobility")?,
        g("zeta_mobility_err")?,
        g("zeta_density")?,
        g("zeta_theory_kin")?,
    );
    let (w, th, nuth, nuf) = (
        g("window")?,
        g("threshold")?,
        g("nu_th")?,
        g("nu_front_fit")?,
    );
    Ok((0..df.height())
        .map(|i| FrozenRec {
            run: run[i].clone(),
            settings_id: sid[i].clone(),
            profile_key: pk[i].clone(),
            set: set[i].clone(),
            model: model[i].clone(),
            mu: mu[i],
            tc: tc[i],
            tc_j: tc_j[i],
            t_fit: (tf[i], tfe[i]),
            t_kin: (tk[i], tke[i]),
            zeta_mobility: (zm[i], zme[i]),
            zeta_density: zd[i],
            zeta_eq16_kin: zq[i],
            window: w[i],
            threshold: th[i],
            nu_th: nuth[i],
            nu_front: nuf[i],
        })
        .collect())
}

fn regressions_of(df: &DataFrame) -> Result<Vec<RegRec>, StageError> {
    let set = str_col(df, "set")?;
    let sid = str_col(df, "settings_id")?;
    let measure = str_col(df, "measure")?;
    let src = str_col(df, "t_source")?;
    let g = |n: &str| f64_or_nan(df, n);
    let (n, mu, tc) = (g("n")?, g("mu")?, g("tc")?);
    let (b, be, a) = (g("slope")?, g("slope_err")?, g("intercept")?);
    let (te, tee, bt, pct) = (
        g("tc_est")?,
        g("tc_est_err")?,
        g("slope_theory")?,
        g("pct_diff")?,
    );
    let (ej, bsi, bsie, btsi) = (
        g("energy_unit_j")?,
        g("slope_si")?,
        g("slope_si_err")?,
        g("slope_theory_si")?,
    );
    let (tcj, tej, teje) = (g("tc_j")?, g("tc_est_j")?, g("tc_est_j_err")?);
    Ok((0..df.height())
        .map(|i| RegRec {
            set: set[i].clone(),
            settings_id: sid[i].clone(),
            measure: measure[i].clone(),
            t_source: src[i].clone(),
            n: n[i],
            mu: mu[i],
            tc: tc[i],
            slope: (b[i], be[i]),
            intercept: a[i],
            tc_est: (te[i], tee[i]),
            slope_theory: bt[i],
            pct_diff: pct[i],
            energy_unit_j: ej[i],
            slope_si: (bsi[i], bsie[i]),
            slope_theory_si: btsi[i],
            tc_j: tcj[i],
            tc_est_j: (tej[i], teje[i]),
        })
        .collect())
}

/// Keep the rows of the chosen settings id (per scope) and record the choice.
fn choose<T: Clone>(
    rows: Vec<T>,
    table: &str,
    scope_of: impl Fn(&T) -> String,
    id_of: impl Fn(&T) -> &str,
    preferred: &[String],
    shown: &mut Vec<SettingsShown>,
) -> Vec<T> {
    let mut scopes: Vec<String> = rows.iter().map(&scope_of).collect();
    scopes.sort();
    scopes.dedup();
    let mut out = Vec::new();
    for scope in scopes {
        let in_scope: Vec<&T> = rows.iter().filter(|r| scope_of(r) == scope).collect();
        let Some((id, n, present)) = pick_settings(in_scope.iter().map(|r| id_of(r)), preferred)
        else {
            continue;
        };
        out.extend(in_scope.into_iter().filter(|r| id_of(r) == id).cloned());
        shown.push(SettingsShown {
            table: table.into(),
            scope,
            id,
            rows: n,
            ids_present: present,
        });
    }
    out
}

fn loaded<T>(r: Result<Vec<T>, String>) -> Loaded<T> {
    match r {
        Ok(v) if v.is_empty() => Loaded::Missing("no rows".into()),
        Ok(v) => Loaded::Rows(v),
        Err(e) => Loaded::Missing(e),
    }
}

/// Read every table the report uses; `preferred` settings ids win where present.
pub fn load(store: &Store, preferred: &[String], runs: &[String]) -> Inputs {
    // The rows of the runs shown (all when `runs` is empty).
    let shown_run = |run: &str| runs.is_empty() || runs.iter().any(|r| r == run);
    let mut shown = Vec::new();
    let mut bed_fits = Vec::new();
    let fits = loaded(read_table(store, "fits", "fit").and_then(|df| {
        let mut rows = fits_of(&df).map_err(|e| format!("table `fits`: {e}"))?;
        rows.retain(|r| shown_run(&r.run));
        let (bed, rows): (Vec<FitRec>, Vec<FitRec>) =
            rows.into_iter().partition(|r| r.region == "bed");
        bed_fits = choose(
            bed,
            "fits",
            |r: &FitRec| format!("bed window, model {}", r.model),
            |r| &r.settings_id,
            preferred,
            &mut shown,
        );
        one_per_run_and_model(&mut bed_fits);
        // The main model (the global EOS) first; the other models' fits are taken
        // among those of the same profiles, so one figure shows one binning.
        let main = if rows.iter().any(|r| r.model == "luding") {
            "luding".to_string()
        } else {
            rows.first().map(|r| r.model.clone()).unwrap_or_default()
        };
        let (main_rows, others): (Vec<FitRec>, Vec<FitRec>) =
            rows.into_iter().partition(|r| r.model == main);
        let scope = |r: &FitRec| format!("model {}", r.model);
        let mut rows = choose(
            main_rows,
            "fits",
            scope,
            |r| &r.settings_id,
            preferred,
            &mut shown,
        );
        let keys: Vec<&str> = rows.iter().map(|r| r.profile_key.as_str()).collect();
        let others: Vec<FitRec> = others
            .into_iter()
            .filter(|r| keys.is_empty() || keys.contains(&r.profile_key.as_str()))
            .collect();
        let others = choose(
            others,
            "fits",
            scope,
            |r| &r.settings_id,
            preferred,
            &mut shown,
        );
        rows.extend(others);
        // One fit per run and model (the same settings id means the same binning).
        one_per_run_and_model(&mut rows);
        Ok(rows)
    }));
    let frozen = loaded(read_table(store, "frozen", "frozen").and_then(|df| {
        let mut rows = frozen_of(&df).map_err(|e| format!("table `frozen`: {e}"))?;
        rows.retain(|r| shown_run(&r.run));
        let mut rows = choose(
            rows,
            "frozen",
            |_| String::new(),
            |r| &r.settings_id,
            preferred,
            &mut shown,
        );
        rows.sort_by(|a, b| a.run.cmp(&b.run));
        rows.dedup_by(|a, b| a.run == b.run);
        Ok(rows)
    }));
    let keys: Vec<&str> = fits
        .rows()
        .iter()
        .chain(&bed_fits)
        .map(|f| f.profile_key.as_str())
        .chain(frozen.rows().iter().map(|f| f.profile_key.as_str()))
        .collect();
    let (profiles, profiles_missing) = if keys.is_empty() {
        (BTreeMap::new(), None)
    } else {
        match read_table(store, "profiles", "bin").and_then(|df| {
            profiles_of(&df, &keys)
                .map_err(|e| format!("table `profiles`: {e}"))
                .map(|p| (p, df))
        }) {
            Ok((p, df)) => {
                // The binnings shown, for the settings table.
                let all = str_col(&df, "settings_id").unwrap_or_default();
                let mut present: Vec<&str> = all.iter().map(String::as_str).collect();
                present.sort();
                present.dedup();
                let mut ids: BTreeMap<&str, usize> = BTreeMap::new();
                for q in p.values() {
                    *ids.entry(q.settings_id.as_str()).or_default() += 1;
                }
                for (id, n) in ids {
                    shown.push(SettingsShown {
                        table: "profiles".into(),
                        scope: "binnings of the fits and frozen rows shown".into(),
                        id: id.to_string(),
                        rows: n,
                        ids_present: present.len(),
                    });
                }
                (p, None)
            }
            Err(e) => (BTreeMap::new(), Some(e)),
        }
    };
    // Regressions of the frozen rows shown, when there are any.
    let mut reg_pref: Vec<String> = preferred.to_vec();
    if let Some(f) = frozen_settings_of(&frozen) {
        reg_pref.push(f);
    }
    let regressions = loaded(read_table(store, "regressions", "regress").and_then(|df| {
        let rows = regressions_of(&df).map_err(|e| format!("table `regressions`: {e}"))?;
        Ok(choose(
            rows,
            "regressions",
            |r: &RegRec| format!("set {}", r.set),
            |r| &r.settings_id,
            &reg_pref,
            &mut shown,
        ))
    }));
    Inputs {
        fits,
        bed_fits,
        profiles,
        profiles_missing,
        frozen,
        regressions,
        settings: shown,
    }
}

/// Sort fits by run and model and keep the first of each pair.
fn one_per_run_and_model(rows: &mut Vec<FitRec>) {
    rows.sort_by(|a, b| (&a.run, &a.model).cmp(&(&b.run, &b.model)));
    rows.dedup_by(|a, b| a.run == b.run && a.model == b.model);
}

fn frozen_settings_of(frozen: &Loaded<FrozenRec>) -> Option<String> {
    frozen.rows().first().map(|r| r.settings_id.clone())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn settings_choice_prefers_the_given_id_then_the_most_rows() {
        let ids = ["a", "b", "b", "c"];
        let (id, n, k) = pick_settings(ids.iter().copied(), &[]).unwrap();
        assert_eq!((id.as_str(), n, k), ("b", 2, 3));
        let (id, n, _) = pick_settings(ids.iter().copied(), &["c".into()]).unwrap();
        assert_eq!((id.as_str(), n), ("c", 1));
        // Ties go to the smallest id.
        let (id, _, _) = pick_settings(["y", "x"].iter().copied(), &["zz".into()]).unwrap();
        assert_eq!(id, "x");
        assert!(pick_settings(std::iter::empty(), &[]).is_none());
    }
}
