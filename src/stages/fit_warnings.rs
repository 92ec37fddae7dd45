//! # Warnings of `fit` about error bars that cannot be trusted
//!
//! Two checks beside the model check ([`crate::analysis::model_check`]): a jackknife error
//! over time blocks far above the reported one (the profile fluctuates on times longer
//! than a block), and a window with too little fluid to fit `T` from. Units: `m g D` for
//! errors, `D` for heights, layers of `L/D` disks for masses.

use super::fit_input::{JackknifeErrors, Window};
use crate::eos::Model;

/// The jackknife error over quarters must exceed the reported error by this factor before
/// `fit` and `run` warn that the error bar is too small.
pub const JACKKNIFE_WARN_RATIO: f64 = 2.0;

/// The warning for a fit whose larger jackknife error (over blocks or over quarters of the
/// run) exceeds its reported error `err` (`m g D`) by more than [`JACKKNIFE_WARN_RATIO`]:
/// the profile fluctuates on times longer than a block, and `t_fit_err` is too small.
pub fn jackknife_warning(
    run: &str,
    model: Model,
    err: Option<f64>,
    jk: &JackknifeErrors,
) -> Option<String> {
    let e = err.filter(|e| *e > 0.0)?;
    let (name, q) = [("t_fit_err_jk", jk.blocks), ("t_fit_err_jk4", jk.quarters)]
        .into_iter()
        .filter_map(|(n, q)| Some((n, q?)))
        .max_by(|a, b| a.1.total_cmp(&b.1))?;
    (q > JACKKNIFE_WARN_RATIO * e).then(|| {
        format!(
            "warning: run {run}: the {} fit's jackknife error over time blocks, {name} = {q:.2e}, \
             is {:.1}x its reported error {e:.2e}: the profile fluctuates on times longer than \
             a block, so read T_fit as good to {name}",
            model.name(),
            q / e
        )
    })
}

/// Below this mass in the fit window (layers of `L/D` disks) a fit rests on a handful of
/// disks in the dilute tail, and `fit` and `run` warn (docs/stages.md, "Default window").
pub const THIN_WINDOW_LAYERS: f64 = 0.5;

/// The warning for a fit whose window holds less than [`THIN_WINDOW_LAYERS`] of fluid
/// (`None` otherwise): too little above the ordered region to fit `T` from the profile.
pub fn thin_window_warning(run: &str, model: Model, w: &Window, z: (f64, f64)) -> Option<String> {
    (w.mu < THIN_WINDOW_LAYERS).then(|| {
        format!(
            "warning: run {run}: the {} fit's window {:.1}-{:.1} D holds {:.3} layers in {} bins \
             (< {THIN_WINDOW_LAYERS}): too little fluid above the ordered region to fit T \
             from the profile; its T_fit rests on a few disks",
            model.name(),
            z.0,
            z.1,
            w.mu,
            w.end.saturating_sub(w.first)
        )
    })
}
