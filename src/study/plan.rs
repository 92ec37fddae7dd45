//! The plan of a study ([`plan`], [`Plan`]): what happens to each scene of a pipeline —
//! kept, simulated, resumed, sharing another scene's simulation, or failed earlier — and
//! the notes and counts about it (other engine builds, unplanned runs, failed scenes).
//!
//! A scene's run id is `<set>-<label>-<hash of its reduced parameters>`
//! ([`PlannedScene::run_id`]). A complete run is kept, a killed one (`running`) is resumed
//! from its checkpoint, and a scene identical in reduced units to one already simulated
//! (the seed's sets 1–4) shares its files instead of being simulated again.

use std::collections::{BTreeMap, BTreeSet};

use serde_json::Value;

use super::observer::Observer;
use crate::pipeline::PlannedScene;
use crate::store::{RunEntry, RunStatus, SourceKind};
use crate::table::Table;

/// What happens to one scene.
#[derive(Debug, Clone, PartialEq)]
pub enum SimAction {
    /// Complete in the store: kept.
    Keep,
    /// Not in the store: simulated.
    Simulate,
    /// Killed (`running`): resumed from its checkpoint.
    Resume,
    /// Identical in reduced units to this run, which provides its files.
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
        .filter(|e| e.engine_code.as_deref() != Some(crate::version::ENGINE_CODE))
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
            crate::version::ENGINE_CODE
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
/// on `obs`. Returns their indices and the `simulate` stage's (computed, up to date)
/// counts for `n_sims` simulations started.
pub fn failed_scenes(
    actions: &[(SimAction, String)],
    scenes: &[PlannedScene],
    new: Vec<(usize, String)>,
    n_sims: usize,
    obs: &mut dyn Observer,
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
        obs.note(&format!(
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

/// What a study will do with each scene, and what it says about it.
#[derive(Debug, Clone)]
pub struct Plan {
    /// `(action, run id)` per scene, in the pipeline's scene order.
    pub actions: Vec<(SimAction, String)>,
    /// Notes for the user before anything runs: the scenes that share a simulation, and
    /// kept simulations made by another engine build.
    pub notes: Vec<String>,
    /// The scenes that share another's simulation, one line each (also in `notes`).
    pub shared: Vec<String>,
    /// The catalog's complete runs of the pipeline's sets that it no longer plans.
    pub unplanned: Vec<RunEntry>,
}

impl Plan {
    /// The plan for `scenes` given the catalog `runs` (by id), with the pipeline's set
    /// labels `labels`.
    pub fn new(
        runs: &BTreeMap<String, RunEntry>,
        scenes: &[PlannedScene],
        labels: &[String],
    ) -> Plan {
        let actions = plan(runs, scenes);
        let shared: Vec<String> = actions
            .iter()
            .zip(scenes)
            .filter_map(|((act, id), s)| match act {
                SimAction::Link(src) => Some(format!(
                    "{id} shares the simulation of {src} (identical in reduced units, set {})",
                    s.set
                )),
                _ => None,
            })
            .collect();
        let mut notes = shared.clone();
        notes.extend(other_engine_note(runs, &actions));
        let planned: BTreeSet<&str> = actions.iter().map(|(_, id)| id.as_str()).collect();
        let unplanned = runs
            .values()
            .filter(|e| {
                e.status == RunStatus::Complete
                    && e.param_set.as_ref().is_some_and(|l| labels.contains(l))
                    && !in_analysis(e, &planned)
            })
            .cloned()
            .collect();
        Plan {
            actions,
            notes,
            shared,
            unplanned,
        }
    }

    /// The plan as a table: set, scene, run and what happens to its simulation.
    pub fn table(&self, scenes: &[PlannedScene]) -> Table {
        let mut t = Table::new(&["set", "scene", "run", "simulation"]);
        for ((act, id), s) in self.actions.iter().zip(scenes) {
            let what = match act {
                SimAction::Keep => "done".to_string(),
                SimAction::Simulate => "simulate".into(),
                SimAction::Resume => "resume from checkpoint".into(),
                SimAction::Link(src) => format!("share {src}"),
                SimAction::Failed(_) => "failed".into(),
            };
            t.push(vec![
                Value::from(s.set.clone()),
                Value::from(s.label.clone()),
                Value::from(id.clone()),
                Value::from(what),
            ]);
        }
        t
    }

    /// The scenes to simulate, by index into the scenes: `(index, fresh)`, `fresh` false
    /// for a resume.
    pub fn to_simulate(&self) -> Vec<(usize, bool)> {
        self.actions
            .iter()
            .enumerate()
            .filter_map(|(i, (act, _))| match act {
                SimAction::Simulate => Some((i, true)),
                SimAction::Resume => Some((i, false)),
                _ => None,
            })
            .collect()
    }
}
