//! # `fit`: the temperature of each profile, per EOS model (`fits` table)
//!
//! For each profile (one run × one binning) and each model (default: the global EOS
//! `luding`, the P4-only `enskog` and the `ideal` gas), fit `T` by Nelder–Mead on
//! `log T` ([`crate::analysis::fit()`]) to the bins of the fit window, weighted by their
//! block errors.
//!
//! ## The fit window and the model's mass
//! Hydrostatics makes the profile above any height `z_b` depend only on the mass above
//! `z_b` and on `T`. The model is therefore the EOS profile of the measured mass above
//! the window's lower edge `z_b`, `mu_w = (4/pi) ∫_{z_b}^∞ nu dz` (layers), with its
//! base at `z_b` (or at the floor's `D/2` when the window starts there): what lies below
//! the window — wall layering, the crystal — enters only through its weight, never
//! through its structure.
//!
//! Default window (see `docs/stages.md`):
//! - lower edge: the higher of `floor_exclusion` (default 3 D: the contact density at a
//!   hard wall is `Z` times the bulk one, and its layering decays over a few diameters)
//!   and the top of the ordered region, i.e. the upper edge of the highest bin whose
//!   density, averaged over 2 D, reaches `ordered_nu` (default 0.70: hard disks order
//!   above the liquid–hexatic coexistence at `nu ≈ 0.700–0.716`, E. P. Bernard and
//!   W. Krauth, Phys. Rev. Lett. 107, 155704 (2011); centre-count bins alias the
//!   crystal rows there). `ordered_nu >= 1` disables the cut;
//! - upper edge: below the first bin with fewer than `min_count` centres per block on
//!   average (default 5), where block errors stop being Gaussian.
//!
//! `--z-lo`/`--z-hi` set the window by hand. `z0` is fixed at the base unless
//! `free_z0` (then fitted within `± z0_range`).
//!
//! ## Two windows: the temperature, and the model comparison
//! The default window ([`FitWindow::Fluid`]) gives `T_fit`: in it the global EOS and the
//! P4-only model coincide (Luding's merging function is below 3% for `nu < 0.66`), so it
//! cannot tell them apart. [`FitWindow::Bed`] is the seed's Fig. 1 comparison: the whole
//! bed above `floor_exclusion`, crystal included, fitted to the exact slice-area
//! fractions of wide bins (`bin --area --bin-width 4`). Centre counts alias the crystal
//! rows (spacing ≈ 0.94 D at `nu ≈ 0.77`); slab-averaged slice areas suppress the rows by
//! the chord's Fourier factor times the bin's (≈ 0.1 × h/(π w) for bins of width `w`).
//! The model stays the bin-averaged centre density: for a profile smooth on the disk
//! scale, the slab mean of the area fraction differs from it by
//! `(D²/(32 w)) [nu'(z_hi) - nu'(z_lo)]` (the chord's variance is `D²/16`), ≲ 1e-4 for
//! `w = 4 D`. The bed window's `T` is biased by the crystal's structure, so `frozen`
//! never uses it.

use serde_json::json;

pub use super::fit_errors::{fit_profile, ErrorMethod, FitOutcome};
pub use super::fit_field::{
    field_keys, field_outcome, linear_outcome, FitModel, FIELD_MODEL, LINEAR_MODEL,
};
pub use super::fit_input::{
    fit_window, jackknife_t, profiles_of, window, JackknifeErrors, StoredProfile, Window,
};
pub use super::fit_warnings::{
    jackknife_warning, thin_window_warning, JACKKNIFE_WARN_RATIO, THIN_WINDOW_LAYERS,
};
use super::shared::SharedPasses;
use super::table::{write, TableBuilder};
use super::{positive, settings_key, Result, StageError};
use crate::analysis::fit::{FitOptions, FitResult};
use crate::analysis::model_check;
use crate::eos::{Eos, Model};
use crate::store::{RunEntry, Store};

/// Name of the table written by this stage.
pub const TABLE: &str = "fits";

/// The models fitted by default (the seed's Fig. 1 comparison).
pub const DEFAULT_MODELS: [Model; 3] = [Model::Luding, Model::Enskog, Model::Ideal];

/// Which region of the bed a fit's automatic window covers (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum FitWindow {
    /// The fluid above the ordered region and its interface: the temperature.
    #[default]
    Fluid,
    /// The whole bed above the floor layering, on slice-area fractions: the comparison
    /// of the equations of state.
    Bed,
}

impl FitWindow {
    /// Its name in tables and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            FitWindow::Fluid => "fluid",
            FitWindow::Bed => "bed",
        }
    }
}

impl std::str::FromStr for FitWindow {
    type Err = String;
    fn from_str(s: &str) -> std::result::Result<Self, String> {
        match s {
            "fluid" => Ok(FitWindow::Fluid),
            "bed" => Ok(FitWindow::Bed),
            _ => Err(format!("unknown fit window `{s}` (fluid, bed)")),
        }
    }
}

/// Settings of `fit`.
#[derive(Debug, Clone, PartialEq)]
pub struct FitSettings {
    /// EOS models to fit.
    pub models: Vec<Model>,
    /// Region of the automatic window.
    pub window: FitWindow,
    /// Lower edge of the window (`D`); `None`: automatic.
    pub z_lo: Option<f64>,
    /// Upper edge of the window (`D`); `None`: automatic.
    pub z_hi: Option<f64>,
    /// Automatic window: exclude this much above the floor (`D`).
    pub floor_exclusion: f64,
    /// Automatic window: start above the region where the 2 D-averaged `nu` reaches this.
    pub ordered_nu: f64,
    /// Automatic window: also exclude this much above the ordered region (`D`): the
    /// fluid is layered at the crystal surface as at a wall.
    pub interface_exclusion: f64,
    /// Automatic window: end below the first bin with fewer centres per block than this.
    pub min_count: f64,
    /// Fit `z0` too, within `± z0_range` (`D`) of the base.
    pub free_z0: bool,
    /// Range of a free `z0` (`D`).
    pub z0_range: f64,
    /// Fit the exact slice-area fractions (`nu_area`, from `bin --area`) instead of
    /// the centre-count densities (`nu`).
    pub area: bool,
    /// Optimiser settings.
    pub options: FitOptions,
    /// Also compare each profile with the global EOS in its measured temperature field
    /// (`luding-tz`, [`super::fit_field`]).
    pub measured_field: bool,
    /// Width of the running mean of `t_kin_bin` for `luding-tz` (`D`, `>= 0`).
    pub field_smooth: f64,
    /// Also fit the global EOS in a linear temperature field (`luding-tz-linear`).
    pub linear_field: bool,
}

impl Default for FitSettings {
    fn default() -> Self {
        FitSettings {
            models: DEFAULT_MODELS.to_vec(),
            window: FitWindow::Fluid,
            z_lo: None,
            z_hi: None,
            floor_exclusion: 3.0,
            ordered_nu: 0.70,
            interface_exclusion: 5.0,
            min_count: 5.0,
            free_z0: false,
            z0_range: 1.0,
            area: false,
            options: FitOptions::default(),
            measured_field: false,
            field_smooth: crate::analysis::field_fit::DEFAULT_SMOOTH,
            linear_field: false,
        }
    }
}

impl FitSettings {
    /// The settings of the model comparison over the whole bed ([`FitWindow::Bed`]):
    /// these models on slice-area fractions, the other settings at their defaults.
    pub fn bed(models: Vec<Model>) -> Self {
        FitSettings {
            models,
            window: FitWindow::Bed,
            area: true,
            ..Default::default()
        }
    }

    /// Validate; errors name the setting.
    pub fn check(&self) -> Result<()> {
        if self.models.is_empty() && self.field_models().is_empty() {
            return Err(StageError::setting("model", "give at least one model"));
        }
        if !self.field_models().is_empty() && self.window == FitWindow::Bed {
            return Err(StageError::setting(
                "model",
                "luding-tz and luding-tz-linear compare the fluid window (the field is a fluid's temperature)",
            ));
        }
        if !(self.field_smooth.is_finite() && self.field_smooth >= 0.0) {
            return Err(StageError::setting(
                "field-smooth",
                "must be finite and >= 0",
            ));
        }
        if self.window == FitWindow::Bed && !self.area {
            return Err(StageError::setting(
                "window",
                "the bed window fits slice-area fractions (--area): centre counts alias the crystal rows",
            ));
        }
        if !(self.floor_exclusion.is_finite() && self.floor_exclusion >= 0.0) {
            return Err(StageError::setting(
                "floor-exclusion",
                "must be finite and >= 0",
            ));
        }
        positive("ordered-nu", self.ordered_nu)?;
        if !(self.interface_exclusion.is_finite() && self.interface_exclusion >= 0.0) {
            return Err(StageError::setting(
                "interface-exclusion",
                "must be finite and >= 0",
            ));
        }
        positive("min-count", self.min_count)?;
        positive("z0-range", self.z0_range)?;
        for (name, v) in [("z-lo", self.z_lo), ("z-hi", self.z_hi)] {
            if v.is_some_and(|v| !v.is_finite()) {
                return Err(StageError::setting(name, "must be finite"));
            }
        }
        if let (Some(a), Some(b)) = (self.z_lo, self.z_hi) {
            if b <= a {
                return Err(StageError::setting(
                    "z-hi",
                    format!("must exceed --z-lo ({a}), got {b}"),
                ));
            }
        }
        if self.options.max_iters == 0 {
            return Err(StageError::setting("max-iters", "must be >= 1"));
        }
        Ok(())
    }

    /// The settings as JSON (without the model list: each row has one model).
    pub fn to_json(&self, model: Model) -> serde_json::Value {
        let o = &self.options;
        json!({"model": model.name(), "window": self.window.name(), "z_lo": self.z_lo, "z_hi": self.z_hi,
               "floor_exclusion": self.floor_exclusion, "ordered_nu": self.ordered_nu,
               "interface_exclusion": self.interface_exclusion,
               "min_count": self.min_count, "free_z0": self.free_z0, "z0_range": self.z0_range,
               "area": self.area,
               "max_iters": o.max_iters, "sd_tolerance": o.sd_tolerance,
               "chi2_tolerance": o.chi2_tolerance, "target_error": o.target_error})
    }
}

/// Fit an in-memory profile estimate (nothing is read or written): the window and
/// model as [`fit_run`], for one model, with its errors ([`fit_profile`]).
pub fn fit_estimate(
    est: &crate::analysis::binning::ProfileEstimate,
    s: &FitSettings,
    model: Model,
    run: &str,
) -> Result<FitOutcome> {
    let bins = &est.bins;
    if bins.is_empty() {
        return Err(StageError::run(run, "profile", "no bins"));
    }
    let mut edges: Vec<f64> = bins.iter().map(|b| b.z_lo).collect();
    edges.push(bins[bins.len() - 1].z_hi);
    let p = StoredProfile {
        key: String::new(),
        settings_id: String::new(),
        edges,
        nu: bins.iter().map(|b| b.nu).collect(),
        nu_err: bins.iter().map(|b| b.nu_err).collect(),
        count_mean: bins.iter().map(|b| b.count_mean).collect(),
        nu_blocks: bins.iter().map(|b| b.nu_blocks.clone()).collect(),
        block_snapshots: est.block_snapshots.iter().map(|&b| b as f64).collect(),
        snapshots: est.snapshots as f64,
        blocks: est.block_snapshots.len() as f64,
        t_kin: (est.t_kin, est.t_kin_err),
        t_kin_bin: (
            bins.iter().map(|b| b.t_kin.unwrap_or(f64::NAN)).collect(),
            bins.iter()
                .map(|b| b.t_kin_err.unwrap_or(f64::NAN))
                .collect(),
        ),
        area: false,
    };
    let w = window(&p, s, run)?;
    let eos = Eos::with_model(model);
    fit_profile(&p, &w, s, &eos)
        .map_err(|e| StageError::run(run, &format!("fit ({})", model.name()), e.to_string()))
}

/// One fit, as written.
#[derive(Debug, Clone)]
pub struct FitRow {
    /// Run id.
    pub run: String,
    /// Fit key.
    pub key: String,
    /// Profile key.
    pub profile_key: String,
    /// The window.
    pub window: Window,
    /// Which region the settings' automatic window covers.
    pub region: FitWindow,
    /// Its lower and upper edge (`D`).
    pub z_window: (f64, f64),
    /// The fit.
    pub result: FitResult,
    /// Run kinetic temperature and its error (`m g D`).
    pub t_kin: (f64, f64),
    /// Jackknife errors of `T_fit` (`m g D`), see [`jackknife_t`].
    pub t_err_jk: JackknifeErrors,
    /// Degrees of freedom of `t_fit_err` (blocks − 1), see [`fit_profile`].
    pub t_err_dof: Option<usize>,
    /// How the errors were computed.
    pub error_method: ErrorMethod,
    /// The model check's statistic ([`model_check::score_chi2`], dimensionless).
    pub model_stat: f64,
    /// The model compared: an isothermal EOS fit, or a field model.
    pub fit_model: FitModel,
    /// `luding-tz-linear`'s slope `dT/dz` and its error (`m g D` per `D`).
    pub slope: Option<(f64, Option<f64>)>,
}

/// The model check's statistic of outcome `o` on profile `p`: its residuals in the fitted
/// window against the bins' block errors, as normal scores ([`model_check::score_chi2`]).
fn model_stat(p: &StoredProfile, o: &FitOutcome) -> f64 {
    let (w, r) = (&o.window, &o.result);
    let (nu, err) = (&p.nu[w.first..w.end], &p.nu_err[w.first..w.end]);
    if o.model_err.len() == err.len() {
        // luding-tz: the measured field's errors are part of each bin's.
        let total: Vec<f64> = err
            .iter()
            .zip(&o.model_err)
            .map(|(a, b)| a.hypot(*b))
            .collect();
        return model_check::score_chi2(nu, &total, &r.model, p.blocks - 1.0);
    }
    model_check::score_chi2(nu, err, &r.model, p.blocks - 1.0)
}

impl FitRow {
    /// The warning for a fit that did not converge, naming run, model and status.
    pub fn not_converged(&self) -> Option<String> {
        let r = &self.result;
        let whole = match self.region {
            FitWindow::Fluid => "",
            FitWindow::Bed => " of the whole bed",
        };
        (!r.converged).then(|| {
            format!(
                "warning: run {}: the {} fit{whole} did not converge: {}",
                self.run,
                r.eos_model.name(),
                r.status
            )
        })
    }

    /// See [`jackknife_warning`].
    pub fn error_too_small(&self) -> Option<String> {
        jackknife_warning(
            &self.run,
            self.result.eos_model,
            self.result.temperature_err,
            &self.t_err_jk,
        )
    }

    /// The warning for a fit whose model fails the χ² test ([`model_check`]): its `T_fit`
    /// is not a measurement of the bed's temperature.
    pub fn model_mismatch(&self) -> Option<String> {
        let r = &self.result;
        let dof = r.n_points.saturating_sub(r.n_free);
        (!model_check::model_ok(self.model_stat, dof)).then(|| {
            format!(
                "warning: run {}: the {} model does not describe this profile: its residuals \
                 give {:.1} per degree of freedom at {dof}, above {:.3} (the 1 - {:e} quantile; \
                 columns model_stat, model_ok); its T_fit is not the bed's temperature",
                self.run,
                self.fit_model.name(),
                self.model_stat / dof as f64,
                model_check::chi2_max(dof) / dof as f64,
                model_check::MODEL_CHECK_P
            )
        })
    }

    /// See [`thin_window_warning`].
    pub fn thin_window(&self) -> Option<String> {
        thin_window_warning(
            &self.run,
            self.result.eos_model,
            &self.window,
            self.z_window,
        )
    }
}

/// Fit every profile of a run with every model and write the rows.
pub fn fit_run(store: &Store, entry: &RunEntry, s: &FitSettings) -> Result<Vec<FitRow>> {
    Ok(fit_run_incremental(store, entry, s, None, false)?.0)
}

/// The keys of the fits of profile `profile_key` with settings `s`: `(model, key)`.
pub fn fit_keys(profile_key: &str, s: &FitSettings) -> Vec<(Model, String)> {
    s.models
        .iter()
        .map(|&m| {
            let settings = s.to_json(m);
            (
                m,
                settings_key(
                    "fit",
                    &json!({"profile_key": profile_key, "settings": settings}),
                ),
            )
        })
        .collect()
}

/// The settings id of fits with settings `s` (model `m`) of profiles binned with
/// settings id `profile_settings_id`.
pub fn fit_settings_id(profile_settings_id: &str, s: &FitSettings, m: Model) -> String {
    settings_key(
        "fit",
        &json!({"profile": profile_settings_id, "settings": s.to_json(m)}),
    )
}

/// Like [`fit_run`], but only for the profile `only_profile` (if given), and skipping
/// fits whose output file already exists when `skip_existing`. Returns the fits done and
/// the number skipped.
pub fn fit_run_incremental(
    store: &Store,
    entry: &RunEntry,
    s: &FitSettings,
    only_profile: Option<&str>,
    skip_existing: bool,
) -> Result<(Vec<FitRow>, usize)> {
    let mut shared = SharedPasses::default();
    fit_run_shared(store, entry, s, only_profile, skip_existing, &mut shared)
}

/// Like [`fit_run_incremental`], with each fit taken from `shared` when another run of the
/// same simulation had its profile of the same binning fitted with the same settings (the
/// fit is in reduced units; the SI columns are this run's).
pub fn fit_run_shared(
    store: &Store,
    entry: &RunEntry,
    s: &FitSettings,
    only_profile: Option<&str>,
    skip_existing: bool,
    shared: &mut SharedPasses,
) -> Result<(Vec<FitRow>, usize)> {
    s.check()?;
    let run = entry.run.as_str();
    let mut out = Vec::new();
    let mut skipped = 0;
    let profiles = profiles_of(store, run, s.area)?;
    // A profile named by key is fitted as asked; otherwise the binnings of the kind the
    // settings fit: centre counts those binned without `--area`, slice areas those with.
    let chosen: Vec<StoredProfile> = profiles
        .into_iter()
        .filter(|p| match only_profile {
            Some(k) => k == p.key,
            None => p.area == s.area,
        })
        .filter(|p| !(s.area && p.nu.iter().all(|v| v.is_nan())))
        .collect();
    if chosen.is_empty() && only_profile.is_none() {
        let how = if s.area { "with" } else { "without" };
        return Err(StageError::run(
            run,
            "profiles",
            format!(
                "no profile binned {how} --area to fit {}; run `frostbed bin{}`{}",
                if s.area {
                    "slice areas"
                } else {
                    "centre counts"
                },
                if s.area { " --area" } else { "" },
                if s.area { "" } else { ", or fit --area" }
            ),
        ));
    }
    for p in chosen {
        // (model, settings, key) of each comparison asked for, isothermal fits first.
        let mut asked: Vec<(FitModel, serde_json::Value)> = s
            .models
            .iter()
            .map(|&m| (FitModel::Eos(m), s.to_json(m)))
            .collect();
        asked.extend(s.field_models().into_iter().map(|m| (m, s.field_json(m))));
        let todo: Vec<(FitModel, serde_json::Value, String)> = asked
            .into_iter()
            .map(|(m, settings)| {
                let key = settings_key("fit", &json!({"profile_key": p.key, "settings": settings}));
                (m, settings, key)
            })
            .filter(|(_, _, k)| {
                let exists =
                    super::is_current(&store.run_dir(TABLE, run).join(format!("{k}.parquet")));
                if skip_existing && exists {
                    skipped += 1;
                }
                !(skip_existing && exists)
            })
            .collect();
        if todo.is_empty() {
            continue;
        }
        let w0 = window(&p, s, run)?;
        for (model, settings, key) in todo {
            let o = shared.fit(entry, &p.settings_id, settings.clone(), || {
                let failed =
                    |e: String| StageError::run(run, &format!("fit ({})", model.name()), e);
                match model {
                    FitModel::Eos(m) => fit_profile(&p, &w0, s, &Eos::with_model(m))
                        .map_err(|e| failed(e.to_string())),
                    FitModel::MeasuredField => {
                        field_outcome(&p, &w0, s).map_err(|e| failed(e.to_string()))
                    }
                    FitModel::LinearField => {
                        linear_outcome(&p, &w0, s).map_err(|e| failed(e.to_string()))
                    }
                }
            })?;
            let settings_id = settings_key(
                "fit",
                &json!({"profile": p.settings_id, "settings": settings}),
            );
            let stat = model_stat(&p, &o);
            write_row(store, entry, (&key, &settings_id), model, &p, &o, stat, s)?;
            let w = o.window;
            out.push(FitRow {
                run: run.to_string(),
                key,
                profile_key: p.key.clone(),
                window: w,
                region: s.window,
                z_window: (p.edges[w.first], p.edges[w.end]),
                result: o.result,
                t_kin: p.t_kin,
                t_err_jk: o.jackknife,
                t_err_dof: o.err_dof,
                error_method: o.method,
                model_stat: stat,
                fit_model: model,
                slope: o.slope,
            });
        }
    }
    Ok((out, skipped))
}

#[allow(clippy::too_many_arguments)] // one row: its identity, inputs and result
fn write_row(
    store: &Store,
    entry: &RunEntry,
    (key, settings_id): (&str, &str),
    model: FitModel,
    p: &StoredProfile,
    o: &FitOutcome,
    stat: f64,
    s: &FitSettings,
) -> Result<()> {
    let (r, jk, w) = (&o.result, &o.jackknife, &o.window);
    let energy = entry.scales.energy_j();
    let dof = r.n_points.saturating_sub(r.n_free);
    let mut b = TableBuilder::new();
    b.str("key", vec![key.into()])
        .str("settings_id", vec![settings_id.into()])
        .str("profile_key", vec![p.key.clone()])
        .str("model", vec![model.name().into()])
        .str("window", vec![s.window.name().into()])
        .bool("area", vec![s.area])
        .str_opt("param_set", vec![entry.param_set.clone()])
        .f64("mu", "1", vec![entry.mu])
        .f64("t_fit", "m g D", vec![r.temperature])
        .f64_opt("t_fit_err", "m g D", vec![r.temperature_err])
        .i64_opt("t_fit_err_dof", "1", vec![o.err_dof.map(|d| d as i64)])
        .str("error_method", vec![o.method.name().into()])
        .f64_opt("t_fit_err_jk", "m g D", vec![jk.blocks])
        .f64_opt("t_fit_err_jk4", "m g D", vec![jk.quarters])
        .f64_opt("t_fit_j", "J", vec![energy.map(|e| e * r.temperature)])
        .f64("t_kin", "m g D", vec![p.t_kin.0])
        .f64_opt("t_kin_err", "m g D", vec![Some(p.t_kin.1)])
        .f64("t_ratio", "1", vec![r.temperature / p.t_kin.0])
        .f64_opt("t_slope", "m g D / D", vec![o.slope.map(|x| x.0)])
        .f64_opt("t_slope_err", "m g D / D", vec![o.slope.and_then(|x| x.1)])
        .f64_opt(
            "field_smooth",
            "D",
            vec![(model == FitModel::MeasuredField).then_some(s.field_smooth)],
        )
        .f64("z0", "D", vec![r.z0])
        .f64_opt("z0_err", "D", vec![r.z0_err])
        .bool("z0_free", vec![s.free_z0])
        .f64_opt("correlation", "1", vec![r.correlation])
        .f64("chi2", "1", vec![r.chi_square])
        .f64("redchi", "1", vec![r.reduced_chi_square])
        .f64("model_stat", "1", vec![stat])
        .bool("model_ok", vec![model_check::model_ok(stat, dof)])
        .f64("chi2_max", "1", vec![model_check::chi2_max(dof)])
        .i64("n_points", "1", vec![r.n_points as i64])
        .i64("n_free", "1", vec![r.n_free as i64])
        .i64("n_evals", "1", vec![r.n_evals as i64])
        .i64("iterations", "1", vec![r.iterations as i64])
        .bool("converged", vec![r.converged])
        .str("status", vec![r.status.clone()])
        .f64("wall_s", "s", vec![r.wall_time])
        .f64("aic", "1", vec![r.aic])
        .f64("bic", "1", vec![r.bic])
        .f64("window_lo", "D", vec![p.edges[w.first]])
        .f64("window_hi", "D", vec![p.edges[w.end]])
        .f64("z_base", "D", vec![w.z_base])
        .f64("mu_window", "1", vec![w.mu])
        .f64("floor_exclusion", "D", vec![s.floor_exclusion])
        .f64("ordered_nu", "1", vec![s.ordered_nu])
        .f64("interface_exclusion", "D", vec![s.interface_exclusion])
        .f64("min_count", "1", vec![s.min_count])
        .i64("max_iters", "1", vec![s.options.max_iters as i64])
        .f64("sd_tolerance", "1", vec![s.options.sd_tolerance]);
    write(store, TABLE, &[("run", entry.run.as_str())], key, &b)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::FRAC_PI_4;

    /// A bed of 1 D bins: a crystal (`nu = 0.78`) up to 20 D, then a fluid thinning out.
    fn bed_profile() -> StoredProfile {
        let n = 40;
        let nu: Vec<f64> = (0..n)
            .map(|i| {
                if i < 20 {
                    0.78
                } else {
                    0.6 * (-(i as f64 - 20.0) / 6.0).exp()
                }
            })
            .collect();
        StoredProfile {
            key: "k".into(),
            settings_id: "s".into(),
            edges: (0..=n).map(|i| i as f64).collect(),
            count_mean: nu.iter().map(|v| 25.0 * v / FRAC_PI_4).collect(),
            nu_err: vec![0.01; n],
            nu,
            nu_blocks: Vec::new(),
            block_snapshots: Vec::new(),
            snapshots: 160.0,
            blocks: 16.0,
            t_kin: (1.0, 0.01),
            t_kin_bin: (vec![1.0; n], vec![0.01; n]),
            area: true,
        }
    }

    #[test]
    fn a_jackknife_error_over_twice_the_reported_one_warns() {
        let jk = |b, q| JackknifeErrors {
            blocks: b,
            quarters: q,
        };
        let w = |e, j: JackknifeErrors| jackknife_warning("r", Model::Luding, e, &j);
        assert!(w(Some(1.0), jk(Some(1.9), Some(2.0))).is_none());
        let m = w(Some(1.0), jk(Some(2.5), Some(2.1))).unwrap();
        assert!(
            m.contains("run r") && m.contains("t_fit_err_jk = 2.50e0"),
            "{m}"
        );
        assert!(m.contains("2.5x"), "{m}");
        let m = w(Some(1.0), jk(None, Some(3.0))).unwrap();
        assert!(m.contains("t_fit_err_jk4 = 3.00e0"), "{m}");
        assert!(w(None, jk(Some(5.0), Some(5.0))).is_none());
        assert!(w(Some(1.0), jk(None, None)).is_none());
    }

    #[test]
    fn the_fluid_window_starts_above_the_crystal_and_the_bed_window_at_the_floor_cut() {
        let p = bed_profile();
        let fluid = window(&p, &FitSettings::default(), "r").unwrap();
        // Ordered up to 20 D, plus the 5 D interface exclusion.
        assert_eq!(fluid.first, 25);
        let bed = window(&p, &FitSettings::bed(DEFAULT_MODELS.to_vec()), "r").unwrap();
        assert_eq!(bed.first, 3, "only the 3 D floor exclusion");
        assert_eq!(bed.end, fluid.end, "the same upper edge");
        // The model's mass is the measured mass above the window's lower edge.
        let mass: f64 = p.nu[3..].iter().sum();
        assert!((bed.mu - mass / FRAC_PI_4).abs() < 1e-12);
        assert!(bed.mu > fluid.mu);
    }

    #[test]
    fn the_bed_window_needs_slice_areas_and_is_part_of_the_key() {
        let mut s = FitSettings::bed(vec![Model::Luding]);
        assert!(s.check().is_ok());
        s.area = false;
        let e = s.check().unwrap_err().to_string();
        assert!(e.contains("window") && e.contains("--area"), "{e}");
        let fluid = FitSettings {
            area: true,
            ..FitSettings::default()
        };
        assert_ne!(
            fit_settings_id("b", &fluid, Model::Luding),
            fit_settings_id("b", &FitSettings::bed(vec![Model::Luding]), Model::Luding)
        );
        assert_eq!("bed".parse::<FitWindow>(), Ok(FitWindow::Bed));
        assert!("crystal".parse::<FitWindow>().is_err());
    }

    #[test]
    fn a_hand_window_starts_at_its_first_usable_bin() {
        let mut p = bed_profile();
        for i in [0, 1] {
            p.nu_err[i] = 0.0; // empty bins at the floor
            p.nu[i] = 0.0;
        }
        let s = FitSettings {
            z_lo: Some(0.0),
            z_hi: Some(20.0),
            ..FitSettings::default()
        };
        let w = window(&p, &s, "r").unwrap();
        assert_eq!((w.first, w.end), (2, 20));
    }

    #[test]
    fn a_hand_window_bound_must_be_finite_even_alone() {
        for (lo, hi, name) in [
            (None, Some(f64::NAN), "z-hi"),
            (Some(f64::INFINITY), None, "z-lo"),
            (Some(2.0), Some(1.0), "z-hi"),
        ] {
            let s = FitSettings {
                z_lo: lo,
                z_hi: hi,
                ..FitSettings::default()
            };
            let e = s.check().unwrap_err().to_string();
            assert!(e.contains(name), "{e}");
        }
        let ok = FitSettings {
            z_hi: Some(20.0),
            ..FitSettings::default()
        };
        assert!(ok.check().is_ok());
    }

    #[test]
    fn thin_windows_are_warned_about_with_their_numbers() {
        let w = |mu: f64| Window {
            first: 43,
            end: 46,
            z_base: 21.5,
            mu,
        };
        let msg = thin_window_warning("r1", Model::Luding, &w(0.057), (21.5, 23.0))
            .expect("0.057 layers is thin");
        assert!(
            msg.contains("run r1") && msg.contains("0.057 layers in 3 bins"),
            "{msg}"
        );
        assert!(msg.contains("21.5-23.0 D"), "{msg}");
        assert!(
            thin_window_warning("r1", Model::Luding, &w(THIN_WINDOW_LAYERS), (0.0, 1.0)).is_none()
        );
        assert!(thin_window_warning("r1", Model::Enskog, &w(3.2), (0.0, 1.0)).is_none());
    }
}
