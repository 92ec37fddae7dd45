//! # `frozen`: frozen layers per run (`frozen` table)
//!
//! For each run and each of its fluid-window fits (never the bed-window model
//! comparison) with the chosen model (default the global EOS), one row with `zeta_f`
//! measured two ways and predicted by theory ([`crate::analysis::frozen`],
//! [`crate::theory`]):
//! - **mobility**: the cage test over observation windows, streaming the run's
//!   snapshots in time order (`t, id, x, z`, read in slices; memory `O(N)`);
//! - **density**: the particles where the smoothed profile exceeds `nu_th`;
//! - **theory**: `mu (1 - T/T_c)` (0 above `T_c`) from `T_fit` and from `T_kin`, with
//!   `T_c` of the same EOS model and threshold, and errors `mu σ_T / T_c`;
//! - **front temperatures**: the measured `t_kin_bin` within 1 D of each measure's front
//!   (`t_front` at the mobility front `frozen_front`, `t_front_density` at `z_threshold`;
//!   [`crate::analysis::frozen::front_temperature`]): the temperature the frozen layers
//!   follow when the bed's temperature varies with height (docs/driven-beds.md);
//! - **the fitted field at the fronts**: where the profile was also fitted with
//!   `luding-tz-linear` ([`super::fit_field`]), its `T(z) = t0 + slope (z - z_base)` at
//!   each front (`t_front_field`, `t_front_field_density`; errors from the fit's `t0`,
//!   slope and their correlation), with `field_model_ok`, that fit's model check;
//! - `fit_model_ok`: whether the fit that gave `T_fit` passes the model check.
//!
//! The snapshots used start at the profile's equilibration cut (`t_min`), so all three
//! measurements see the same data. Output: `frozen/run=<id>/<key>.parquet`.

use std::path::PathBuf;

use polars::prelude::*;
use serde_json::json;

use super::shared::SharedPasses;
use super::table::{write, TableBuilder};
use super::{f64_col, positive, run_rows, settings_key, str_col, Result, StageError};
use crate::analysis::frozen::{
    density_layers, field_at, front_temperature, CageTracker, Mobility, DEFAULT_SMOOTH,
    DEFAULT_THRESHOLD, DEFAULT_WINDOW,
};
use crate::eos::{Eos, Model};
use crate::store::{RunEntry, Store};
use crate::theory::{front_density, Critical, NU_TH_DEFAULT};

/// Name of the table written by this stage.
pub const TABLE: &str = "frozen";

/// Rows per slice when streaming snapshots.
const SLICE_ROWS: usize = 1 << 20;

/// Settings of `frozen`.
#[derive(Debug, Clone, PartialEq)]
pub struct FrozenSettings {
    /// Observation window of the cage test (`sqrt(D/g)`).
    pub window: f64,
    /// Cage threshold (`D`).
    pub threshold: f64,
    /// Density threshold `nu_th` (1), also the threshold of `T_c`.
    pub nu_th: f64,
    /// Running-mean width of the density method (`D`).
    pub smooth: f64,
    /// The EOS model whose fits give `T_fit` (and whose `T_c` is used).
    pub model: Model,
}

impl Default for FrozenSettings {
    fn default() -> Self {
        FrozenSettings {
            window: DEFAULT_WINDOW,
            threshold: DEFAULT_THRESHOLD,
            nu_th: NU_TH_DEFAULT,
            smooth: DEFAULT_SMOOTH,
            model: Model::Luding,
        }
    }
}

impl FrozenSettings {
    /// Validate; errors name the setting.
    pub fn check(&self) -> Result<()> {
        positive("window", self.window)?;
        positive("threshold", self.threshold)?;
        positive("nu-th", self.nu_th)?;
        // A threshold the EOS cannot reach (at or above close packing) has no T_c.
        Critical::new(&Eos::with_model(self.model), 1.0, self.nu_th)
            .map_err(|e| StageError::setting("nu-th", e.to_string()))?;
        if !(self.smooth.is_finite() && self.smooth >= 0.0) {
            return Err(StageError::setting("smooth", "must be finite and >= 0"));
        }
        Ok(())
    }

    /// As JSON.
    pub fn to_json(&self) -> serde_json::Value {
        json!({"window": self.window, "threshold": self.threshold, "nu_th": self.nu_th,
               "smooth": self.smooth, "model": self.model.name()})
    }
}

/// Stream a run's snapshots in time order, from `t_min` on.
pub fn for_each_snapshot(
    store: &Store,
    run: &str,
    t_min: Option<f64>,
    mut f: impl FnMut(f64, &[i64], &[f64], &[f64]) -> Result<()>,
) -> Result<()> {
    let (mut cur_t, mut ids, mut xs, mut zs) = (f64::NAN, Vec::new(), Vec::new(), Vec::new());
    for file in store.snapshot_files(run)? {
        let lf = super::bin::scan_files(run, std::slice::from_ref(&file))?.select([
            col("t"),
            col("id"),
            col("x"),
            col("z"),
        ]);
        let mut offset: i64 = 0;
        loop {
            let df = lf
                .clone()
                .slice(offset, SLICE_ROWS as IdxSize)
                .collect_with_engine(Engine::Streaming)?
                .unwrap_single();
            let t = df.column("t")?.f64()?;
            let id = df.column("id")?.i64()?;
            let x = df.column("x")?.f64()?;
            let z = df.column("z")?.f64()?;
            for (((t, id), x), z) in t.iter().zip(id.iter()).zip(x.iter()).zip(z.iter()) {
                let (Some(t), Some(id), Some(x), Some(z)) = (t, id, x, z) else {
                    continue;
                };
                if t_min.is_some_and(|t0| t < t0) {
                    continue;
                }
                if t.to_bits() != cur_t.to_bits() {
                    if !ids.is_empty() {
                        f(cur_t, &ids, &xs, &zs)?;
                    }
                    ids.clear();
                    xs.clear();
                    zs.clear();
                    cur_t = t;
                }
                ids.push(id);
                xs.push(x);
                zs.push(z);
            }
            offset += df.height() as i64;
            if df.height() < SLICE_ROWS {
                break;
            }
        }
    }
    if !ids.is_empty() {
        f(cur_t, &ids, &xs, &zs)?;
    }
    Ok(())
}

/// The cage test over a run.
pub fn mobility(
    store: &Store,
    entry: &RunEntry,
    t_min: Option<f64>,
    s: &FrozenSettings,
) -> Result<Mobility> {
    let run = entry.run.as_str();
    // A window must span at least two snapshots, or the test sees no motion at all.
    if let (Some(a), Some(b)) = (entry.t_first, entry.t_last) {
        let dt = (b - a) / (entry.n_snapshots.max(2) - 1) as f64;
        if s.window < dt * (1.0 - 1e-9) {
            return Err(StageError::setting(
                "window",
                format!(
                    "{} sqrt(D/g) is shorter than run `{run}`'s snapshot interval ({dt} sqrt(D/g)): \
                     a cage-test window needs at least two snapshots",
                    s.window
                ),
            ));
        }
    }
    let mut c = CageTracker::new(
        s.window,
        s.threshold,
        entry.width_d,
        entry.boundary == "periodic",
    )
    .map_err(|e| StageError::setting("window", e.to_string()))?;
    for_each_snapshot(store, run, t_min, |t, id, x, z| {
        c.push(t, id, x, z)
            .map_err(|e| StageError::run(run, "snapshots", e.to_string()))
    })?;
    let m = c.finish();
    if m.windows == 0 {
        return Err(StageError::run(
            run,
            "snapshots",
            format!(
                "the run is shorter than one observation window of {} sqrt(D/g); lower --window",
                s.window
            ),
        ));
    }
    Ok(m)
}

/// Summary of one `frozen` row.
#[derive(Debug, Clone)]
pub struct FrozenRow {
    /// Run id.
    pub run: String,
    /// Fit key used.
    pub fit_key: String,
    /// Mobility layers and error.
    pub zeta_mobility: (f64, Option<f64>),
    /// Density layers.
    pub zeta_density: f64,
    /// Theory from T_fit, and error.
    pub zeta_theory_fit: (f64, f64),
    /// Theory from T_kin, and error.
    pub zeta_theory_kin: (f64, f64),
    /// Measured temperature at the mobility front and its error (`m g D`).
    pub t_front: Option<(f64, f64)>,
    /// T_c (m g D).
    pub tc: f64,
    /// T_fit (m g D).
    pub t_fit: f64,
}

/// Eq. 16 at `t` and its error: 0 at and above `T_c`, NaN for a temperature that is not
/// finite (never 0 layers by default).
fn theory(c: &Critical, mu: f64, t: f64, t_err: f64) -> (f64, f64) {
    if !t.is_finite() {
        (f64::NAN, f64::NAN)
    } else if t < c.tc_reduced {
        (c.zeta_f(t), mu * t_err / c.tc_reduced)
    } else {
        (0.0, 0.0)
    }
}

/// Compute and write the `frozen` rows of one run.
pub fn frozen_run(store: &Store, entry: &RunEntry, s: &FrozenSettings) -> Result<Vec<FrozenRow>> {
    Ok(frozen_run_incremental(store, entry, s, None, false)?.0)
}

/// The key of the `frozen` row of fit `fit_key` with settings `s`.
pub fn frozen_key(run: &str, fit_key: &str, s: &FrozenSettings) -> String {
    settings_key(
        "frozen",
        &json!({"run": run, "fit_key": fit_key, "settings": s.to_json()}),
    )
}

/// The settings id of `frozen` rows with settings `s` of fits with settings id `fit_id`.
pub fn frozen_settings_id(fit_id: &str, s: &FrozenSettings) -> String {
    settings_key("frozen", &json!({"fit": fit_id, "settings": s.to_json()}))
}

/// Like [`frozen_run`], but only for the fit `only_fit` (if given), skipping rows whose
/// file exists when `skip_existing`. Returns the rows done and the number skipped.
pub fn frozen_run_incremental(
    store: &Store,
    entry: &RunEntry,
    s: &FrozenSettings,
    only_fit: Option<&str>,
    skip_existing: bool,
) -> Result<(Vec<FrozenRow>, usize)> {
    let mut shared = SharedPasses::default();
    frozen_run_shared(store, entry, s, only_fit, skip_existing, &mut shared)
}

/// Like [`frozen_run_incremental`], with the cage test taken from `shared` when another
/// run of the same simulation was tested from the same start with the same settings.
pub fn frozen_run_shared(
    store: &Store,
    entry: &RunEntry,
    s: &FrozenSettings,
    only_fit: Option<&str>,
    skip_existing: bool,
    shared: &mut SharedPasses,
) -> Result<(Vec<FrozenRow>, usize)> {
    s.check()?;
    let mut skipped = 0;
    let run = entry.run.as_str();
    let fits = run_rows(store, super::fit::TABLE, run)?;
    if fits.height() == 0 {
        return Err(StageError::run(
            run,
            "fits",
            "no fits yet; run `frostbed fit` first",
        ));
    }
    let models = str_col(&fits, "model")?;
    let fit_keys = str_col(&fits, "key")?;
    let prof_keys = str_col(&fits, "profile_key")?;
    let t_fit = f64_col(&fits, "t_fit")?;
    let t_fit_err = f64_col(&fits, "t_fit_err")?;
    let fit_ids = str_col(&fits, "settings_id")?;
    // The luding-tz-linear fits' field (columns of later files: NaN before).
    let or_nan = |c: &str| f64_col(&fits, c).unwrap_or_else(|_| vec![f64::NAN; fits.height()]);
    let (slope, slope_err, corr, z0) = (
        or_nan("t_slope"),
        or_nan("t_slope_err"),
        or_nan("correlation"),
        or_nan("z0"),
    );
    // Whether each fit passes the model check (files written before it: yes).
    let fit_ok: Vec<bool> = match fits.column("model_ok") {
        Ok(c) => c
            .cast(&DataType::String)?
            .str()?
            .iter()
            .map(|v| v != Some("false"))
            .collect(),
        Err(_) => vec![true; fits.height()],
    };
    // The bed-window fits compare the equations of state; their T is not an estimate
    // (files written before the `window` column are fluid-window fits).
    let bed: Vec<bool> = match str_col(&fits, "window") {
        Ok(w) => w.iter().map(|w| w == "bed").collect(),
        Err(_) => vec![false; fits.height()],
    };
    let profiles = run_rows(store, super::bin::TABLE, run)?;
    let p_keys = str_col(&profiles, "key")?;
    // The profile columns used below, converted once.
    let p_cols: Vec<(&str, Vec<f64>)> = [
        "z_lo",
        "z_hi",
        "nu",
        "t_min",
        "t_kin",
        "t_kin_err",
        "t_kin_bin",
        "t_kin_bin_err",
    ]
    .into_iter()
    .map(|c| Ok((c, f64_col(&profiles, c)?)))
    .collect::<Result<_>>()?;
    let eos = Eos::with_model(s.model);
    let crit = Critical::new(&eos, entry.mu, s.nu_th)
        .map_err(|e| StageError::setting("nu-th", e.to_string()))?;
    let energy = entry.scales.energy_j();
    let mut out = Vec::new();
    for i in (0..fits.height()).filter(|&i| models[i] == s.model.name() && !bed[i]) {
        if only_fit.is_some_and(|k| k != fit_keys[i]) {
            continue;
        }
        if skip_existing
            && super::is_current(
                &store
                    .run_dir(TABLE, run)
                    .join(format!("{}.parquet", frozen_key(run, &fit_keys[i], s))),
            )
        {
            skipped += 1;
            continue;
        }
        let rows: Vec<usize> = (0..profiles.height())
            .filter(|&j| p_keys[j] == prof_keys[i])
            .collect();
        if rows.is_empty() {
            return Err(StageError::run(
                run,
                "profiles",
                format!(
                    "fit {} refers to profile {} which is gone; re-run `frostbed fit`",
                    fit_keys[i], prof_keys[i]
                ),
            ));
        }
        let pick = |name: &str| -> Result<Vec<f64>> {
            let all = &p_cols
                .iter()
                .find(|c| c.0 == name)
                .expect("a listed column")
                .1;
            Ok(rows.iter().map(|&j| all[j]).collect())
        };
        let (z_lo, z_hi, nu) = (pick("z_lo")?, pick("z_hi")?, pick("nu")?);
        let t_min = pick("t_min")?[0];
        let t_min = (!t_min.is_nan()).then_some(t_min);
        let t_kin = pick("t_kin")?[0];
        let t_kin_err = pick("t_kin_err")?[0];
        let dens = density_layers(&z_lo, &z_hi, &nu, s.nu_th, s.smooth);
        let (tb, tbe) = (pick("t_kin_bin")?, pick("t_kin_bin_err")?);
        let cage = json!({"window": s.window, "threshold": s.threshold});
        let mob = shared.mobility(entry, t_min, cage, || mobility(store, entry, t_min, s))?;
        // The local temperature at each measure's front (module docs).
        let front_t =
            |z: Option<f64>| z.and_then(|z| front_temperature(&z_lo, &z_hi, &tb, &tbe, z));
        let (t_front, t_front_den) = (front_t(mob.front), front_t(dens.z_th));
        // The fitted linear field of the same profile at each front, if fitted.
        let lin = (0..fits.height())
            .find(|&k| models[k] == super::fit::LINEAR_MODEL && prof_keys[k] == prof_keys[i]);
        let field_t = |z: Option<f64>| match (lin, z) {
            (Some(k), Some(z)) => field_at(
                (t_fit[k], t_fit_err[k]),
                (slope[k], slope_err[k]),
                corr[k],
                z0[k],
                z,
            ),
            _ => (None, None),
        };
        let (tf_mob, tf_den) = (field_t(mob.front), field_t(dens.z_th));
        let field_ok = lin.map(|k| fit_ok[k]);
        let th_fit = theory(&crit, entry.mu, t_fit[i], t_fit_err[i]);
        let th_kin = theory(&crit, entry.mu, t_kin, t_kin_err);
        let settings_id = frozen_settings_id(&fit_ids[i], s);
        let key = frozen_key(run, &fit_keys[i], s);
        let si = |v: f64| energy.map(|e| v * e);
        let mut b = TableBuilder::new();
        b.str("key", vec![key.clone()])
            .str("settings_id", vec![settings_id])
            .str("fit_key", vec![fit_keys[i].clone()])
            .str("profile_key", vec![prof_keys[i].clone()])
            .str("model", vec![s.model.name().to_string()])
            .str_opt("param_set", vec![entry.param_set.clone()])
            .f64("mu", "1", vec![entry.mu])
            .f64("width_d", "D", vec![entry.width_d])
            .i64("n_particles", "1", vec![entry.n_particles as i64])
            .f64("tc", "m g D", vec![crit.tc_reduced])
            .f64_opt("tc_j", "J", vec![si(crit.tc_reduced)])
            .f64("t_fit", "m g D", vec![t_fit[i]])
            .f64_opt("t_fit_err", "m g D", vec![Some(t_fit_err[i])])
            .f64_opt("t_fit_j", "J", vec![si(t_fit[i])])
            .f64("t_kin", "m g D", vec![t_kin])
            .f64_opt("t_kin_err", "m g D", vec![Some(t_kin_err)])
            .f64_opt("t_kin_j", "J", vec![si(t_kin)])
            .f64("zeta_mobility", "layers", vec![mob.zeta])
            .f64_opt("zeta_mobility_err", "layers", vec![mob.zeta_err])
            .i64("windows", "1", vec![mob.windows as i64])
            .f64_opt("frozen_front", "D", vec![mob.front])
            .f64_opt("t_front", "m g D", vec![t_front.map(|t| t.0)])
            .f64_opt("t_front_err", "m g D", vec![t_front.map(|t| t.1)])
            .bool("fit_model_ok", vec![fit_ok[i]])
            .f64_opt("t_front_field", "m g D", vec![tf_mob.0])
            .f64_opt("t_front_field_err", "m g D", vec![tf_mob.1])
            .f64_opt("t_front_field_density", "m g D", vec![tf_den.0])
            .f64_opt("t_front_field_density_err", "m g D", vec![tf_den.1])
            .bool_opt("field_model_ok", vec![field_ok])
            .f64("zeta_density", "layers", vec![dens.zeta])
            .f64_opt("z_threshold", "D", vec![dens.z_th])
            .f64_opt("t_front_density", "m g D", vec![t_front_den.map(|t| t.0)])
            .f64_opt(
                "t_front_density_err",
                "m g D",
                vec![t_front_den.map(|t| t.1)],
            )
            .f64("zeta_theory_fit", "layers", vec![th_fit.0])
            .f64("zeta_theory_fit_err", "layers", vec![th_fit.1])
            .f64("zeta_theory_kin", "layers", vec![th_kin.0])
            .f64("zeta_theory_kin_err", "layers", vec![th_kin.1])
            .f64_opt(
                "nu_front_fit",
                "1",
                vec![front_density(&eos, entry.mu, mob.zeta, t_fit[i])],
            )
            .f64_opt(
                "nu_front_kin",
                "1",
                vec![front_density(&eos, entry.mu, mob.zeta, t_kin)],
            )
            .f64("window", "sqrt(D/g)", vec![s.window])
            .f64("threshold", "D", vec![s.threshold])
            .f64("nu_th", "1", vec![s.nu_th])
            .f64("smooth", "D", vec![s.smooth]);
        write_row(store, run, &key, &b)?;
        out.push(FrozenRow {
            run: run.to_string(),
            fit_key: fit_keys[i].clone(),
            zeta_mobility: (mob.zeta, mob.zeta_err),
            zeta_density: dens.zeta,
            zeta_theory_fit: th_fit,
            zeta_theory_kin: th_kin,
            t_front,
            tc: crit.tc_reduced,
            t_fit: t_fit[i],
        });
    }
    if out.is_empty() && skipped == 0 {
        return Err(StageError::run(
            run,
            "fits",
            format!(
                "no fit with model `{}`; run `frostbed fit` with it",
                s.model.name()
            ),
        ));
    }
    Ok((out, skipped))
}

fn write_row(store: &Store, run: &str, key: &str, b: &TableBuilder) -> Result<PathBuf> {
    write(store, TABLE, &[("run", run)], key, b)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::eos::{Eos, Model};

    #[test]
    fn eq16_is_zero_above_tc_and_nan_without_a_temperature() {
        let c = Critical::new(
            &Eos::with_model(Model::Luding),
            40.0,
            std::f64::consts::FRAC_PI_4,
        )
        .unwrap();
        let tc = c.tc_reduced;
        let (z, e) = theory(&c, 40.0, 0.25 * tc, 0.01);
        assert!((z - 30.0).abs() < 1e-12 && (e - 40.0 * 0.01 / tc).abs() < 1e-15);
        assert_eq!(theory(&c, 40.0, 1.5 * tc, 0.01), (0.0, 0.0));
        for t in [f64::NAN, f64::INFINITY] {
            let (z, e) = theory(&c, 40.0, t, 0.01);
            assert!(z.is_nan() && e.is_nan(), "T = {t}: {z} {e}");
        }
    }
}
