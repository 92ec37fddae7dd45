//! The plan of `frostbed run` ([`plan`]): what happens to each scene of a pipeline —
//! kept, simulated, resumed, sharing another scene's simulation, or failed earlier — and
//! the notes and counts about it (other engine builds, unplanned runs, failed scenes).

use std::collections::{BTreeMap, BTreeSet};

use frostbed::pipeline::PlannedScene;
use frostbed::store::{RunEntry, RunStatus, SourceKind};

use super::progress::Progress;

/// What happens to one scene.
#[derive(Debug, Clone, PartialEq)]
pub enum SimAction {
    Keep,
    Simulate,
    Resume,
    Link(String),
    /// Failed in an earlier run (catalog status `failed`): not simulated again, since it
    /// would stop the same way; left out of the analysis.
    Failed(String),
}

/// What happens to each scene, given the catalog: `(action, run id)` in scene order.
pub fn plan(
    runs: &BTreeMap<String, RunEntry>,
    scenes: &[PlannedScene],
) -> Vec<(SimAction, String)> {
    let mut out = Vec::new();
    // sim hash -> run id that provides it (complete or failed, or to be simulated in this
    // plan).
    let mut provider: BTreeMap<String, String> = BTreeMap::new();
    for s in scenes {
        if let Some(e) = runs.get(&s.run_id()) {
            // A failed simulation provides too: a scene sharing it fails with it.
            if matches!(e.status, RunStatus::Complete | RunStatus::Failed) {
                provider
                    .entry(s.sim_hash.clone())
                    .or_insert_with(|| s.run_id());
            }
        }
    }
    for s in scenes {
        let id = s.run_id();
        let action = match runs.get(&id).map(|e| e.status) {
            Some(RunStatus::Complete) => SimAction::Keep,
            Some(RunStatus::Failed) => SimAction::Failed(
                runs[&id]
                    .failure
                    .clone()
                    .unwrap_or_else(|| "no reason recorded".into()),
            ),
            Some(RunStatus::Running) => {
                provider
                    .entry(s.sim_hash.clone())
                    .or_insert_with(|| id.clone());
                SimAction::Resume
            }
            None => match provider.get(&s.sim_hash) {
                Some(src) if src != &id => SimAction::Link(src.clone()),
                _ => {
                    provider.insert(s.sim_hash.clone(), id.clone());
                    SimAction::Simulate
                }
            },
        };
        out.push((action, id));
    }
    out
}

/// A note when simulations kept by the plan were made by another engine build (or by one
/// that did not record it): they are kept, since a scene's physics is its parameters, but
/// the user should know.
pub fn other_engine_note(
    runs: &BTreeMap<String, RunEntry>,
    actions: &[(SimAction, String)],
) -> Option<String> {
    let kept: Vec<&RunEntry> = actions
        .iter()
        .filter(|(a, _)| matches!(a, SimAction::Keep))
        .filter_map(|(_, id)| runs.get(id))
        .collect();
    let other: Vec<&str> = kept
        .iter()
        .filter(|e| e.engine_code.as_deref() != Some(frostbed::version::ENGINE_CODE))
        .map(|e| e.run.as_str())
        .collect();
    other.first().map(|first| {
        format!(
            "{} of {} kept simulations ({first}{}) were made by another engine build than this \
             one ({}), or by one that did not record it (catalog column `engine_code`); they \
             are kept and analysed with this build. To simulate them again, run the pipeline \
             into a new store (`--store`)",
            other.len(),
            kept.len(),
            if other.len() > 1 { ", …" } else { "" },
            frostbed::version::ENGINE_CODE
        )
    })
}

/// Whether a run of the pipeline's sets enters its analysis: a planned scene, or a run
/// appended to a set (`frostbed append`).
pub fn in_analysis(e: &RunEntry, planned: &BTreeSet<&str>) -> bool {
    planned.contains(e.run.as_str()) || e.source_kind == SourceKind::Imported
}

/// A note naming the simulations of the pipeline's sets that it no longer plans.
pub fn unplanned_note(unplanned: &[RunEntry]) -> Option<String> {
    let first = unplanned.first()?;
    Some(format!(
        "{} simulation(s) labelled with this pipeline's sets are not in its plan ({}{}: \
         scenes it no longer has, e.g. another production or a dropped temperature); they \
         are left out of its analysis and report",
        unplanned.len(),
        first.run,
        if unplanned.len() > 1 { ", …" } else { "" }
    ))
}

/// The scenes that failed: earlier (catalog status `failed`), in this run (`new`: index
/// into `actions` and reason), and those sharing a failed simulation. Each is warned about
/// on `prog`. Returns their indices and the `simulate` stage's (computed, up to date)
/// counts for `n_sims` simulations started.
pub fn failed_scenes(
    actions: &[(SimAction, String)],
    scenes: &[PlannedScene],
    new: Vec<(usize, String)>,
    n_sims: usize,
    prog: &mut Progress,
) -> (BTreeSet<usize>, usize, usize) {
    let n_new = new.len();
    let mut failed: Vec<(usize, String)> = actions
        .iter()
        .enumerate()
        .filter_map(|(i, (act, _))| match act {
            SimAction::Failed(why) => Some((i, why.clone())),
            _ => None,
        })
        .chain(new)
        .collect();
    let failed_ids: BTreeSet<&str> = failed.iter().map(|(i, _)| actions[*i].1.as_str()).collect();
    // A scene that shares a failed simulation fails with it.
    for (i, (act, _)) in actions.iter().enumerate() {
        if let SimAction::Link(src) = act {
            if failed_ids.contains(src.as_str()) {
                failed.push((
                    i,
                    format!("it shares the simulation of {src}, which failed"),
                ));
            }
        }
    }
    for (i, why) in &failed {
        let (act, id) = &actions[*i];
        let when = if matches!(act, SimAction::Failed(_)) {
            " (in an earlier run; it is not simulated again)"
        } else {
            ""
        };
        prog.note(&format!(
            "warning: simulation of {id} (set {}, scene {}) failed{when}: {why}; it is left out \
             of the analysis",
            scenes[*i].set, scenes[*i].label
        ));
    }
    let skip: BTreeSet<usize> = failed.iter().map(|(i, _)| *i).collect();
    // Of the scenes not simulated here, those that failed (earlier, or by sharing) are not
    // up to date.
    let up_to_date = actions.len() - n_sims - (skip.len() - n_new);
    (skip, n_sims - n_new, up_to_date)
}
