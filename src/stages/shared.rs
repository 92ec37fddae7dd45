//! # Passes shared by runs of one simulation
//!
//! Scenes identical in reduced units share one simulation (the seed's sets 1–4:
//! `Store::link_run`), each under its own run id, set label and SI scales. Their stage
//! files differ in those labels, but the expensive passes over the snapshots — the binned
//! profile ([`super::bin`]) and the cage test ([`super::frozen`]) — and the fits of those
//! profiles ([`super::fit`], in reduced units) are functions of the snapshots and the
//! settings alone. [`SharedPasses`] keeps their results for the length
//! of one `frostbed run`, keyed by the run's content hash (SHA-256 of its snapshot rows,
//! [`crate::store::hash`]), its size and geometry, and the settings; a run without a
//! content hash is never shared.

use std::collections::HashMap;

use serde_json::json;

use super::fit_errors::FitOutcome;
use crate::analysis::binning::ProfileEstimate;
use crate::analysis::frozen::Mobility;
use crate::store::RunEntry;

/// Results of snapshot passes, by the identity of their inputs.
#[derive(Debug, Default)]
pub struct SharedPasses {
    profiles: HashMap<String, (ProfileEstimate, u64)>,
    mobility: HashMap<String, Mobility>,
    fits: HashMap<String, FitOutcome>,
    /// Passes (and fits) answered from the memo.
    pub reused: usize,
}

/// The identity of `entry`'s snapshots and geometry with `settings`, if it has a content hash.
fn identity(entry: &RunEntry, settings: serde_json::Value) -> Option<String> {
    let c = entry.content_hash.as_ref()?;
    Some(
        json!({"content": c, "rows": entry.n_rows, "n": entry.n_particles,
               "width": entry.width_d.to_bits(), "boundary": entry.boundary,
               "settings": settings})
        .to_string(),
    )
}

impl SharedPasses {
    /// The profile estimate of `entry` with `settings` (JSON), computed by `f` once per
    /// simulation.
    pub fn profile<E>(
        &mut self,
        entry: &RunEntry,
        settings: serde_json::Value,
        f: impl FnOnce() -> Result<(ProfileEstimate, u64), E>,
    ) -> Result<(ProfileEstimate, u64), E> {
        memo(
            &mut self.profiles,
            &mut self.reused,
            identity(entry, settings),
            f,
        )
    }

    /// The cage-test result of `entry` from `t_min` with `settings`, computed by `f` once
    /// per simulation.
    pub fn mobility<E>(
        &mut self,
        entry: &RunEntry,
        t_min: Option<f64>,
        settings: serde_json::Value,
        f: impl FnOnce() -> Result<Mobility, E>,
    ) -> Result<Mobility, E> {
        let id = identity(
            entry,
            json!({"t_min": t_min.map(f64::to_bits), "s": settings}),
        );
        memo(&mut self.mobility, &mut self.reused, id, f)
    }
}

impl SharedPasses {
    /// The fit of `entry`'s profile binned with `profile_settings` (its settings id), with
    /// `settings` (the fit's JSON, model included): result, window and errors, computed by
    /// `f` once per simulation.
    pub fn fit<E>(
        &mut self,
        entry: &RunEntry,
        profile_settings: &str,
        settings: serde_json::Value,
        f: impl FnOnce() -> Result<FitOutcome, E>,
    ) -> Result<FitOutcome, E> {
        let id = identity(entry, json!({"profile": profile_settings, "fit": settings}));
        memo(&mut self.fits, &mut self.reused, id, f)
    }
}

fn memo<T: Clone, E>(
    map: &mut HashMap<String, T>,
    reused: &mut usize,
    id: Option<String>,
    f: impl FnOnce() -> Result<T, E>,
) -> Result<T, E> {
    let Some(id) = id else {
        return f();
    };
    if let Some(v) = map.get(&id) {
        *reused += 1;
        return Ok(v.clone());
    }
    let v = f()?;
    map.insert(id, v.clone());
    Ok(v)
}
