//! Which analysis outputs of a study are stale ([`Study::stale`]): per stage, the outputs
//! its next run would compute (missing, or written by other analysis code) and those it
//! would keep. The same keys and files as the run itself (`stages::bin::key_for`,
//! `stages::fit::fit_keys`, `stages::frozen::frozen_key`, `stages::regress::staleness`),
//! read without computing anything. The outputs of a scene still to simulate are all
//! stale.

use std::collections::{BTreeMap, BTreeSet};

use super::plan::{Plan, SimAction};
use super::{Result, Study};
use crate::stages;
use crate::store::Store;

/// Per stage (`bin`, `fit`, `compare`, `frozen`, `regress`): (stale, up to date).
pub type Staleness = BTreeMap<&'static str, (usize, usize)>;

fn exists(store: &Store, table: &str, run: &str, key: &str) -> bool {
    stages::is_current(&store.run_dir(table, run).join(format!("{key}.parquet")))
}

fn count(s: &mut Staleness, stage: &'static str, current: bool) {
    let e = s.entry(stage).or_default();
    if current {
        e.1 += 1;
    } else {
        e.0 += 1;
    }
}

impl Study {
    /// What the next [`Study::run`] of `plan` would compute and keep, per analysis stage.
    pub fn stale(&self, plan: &Plan) -> Result<Staleness> {
        let (store, p) = (&self.store, &self.pipeline);
        let labels = p.labels();
        let runs = self.analysed_runs(plan)?.0;
        let mut s = Staleness::new();
        let n_models = p.fit.models.len() + p.fit.field_models().len();
        let n_compare = p.compare.as_ref().map_or(0, |c| 1 + c.fit.models.len());
        // Scenes to simulate (or to share, or to resume): nothing of theirs exists yet.
        let todo = plan
            .actions
            .iter()
            .filter(|(a, id)| {
                !matches!(a, SimAction::Keep | SimAction::Failed(_))
                    && !runs.iter().any(|e| &e.run == id)
            })
            .count();
        for (stage, n) in [
            ("bin", 1),
            ("fit", n_models),
            ("compare", n_compare),
            ("frozen", 1),
        ] {
            s.entry(stage).or_default().0 += todo * n;
        }
        for e in &runs {
            let pk = stages::bin::key_for(e, &p.bin);
            count(
                &mut s,
                "bin",
                exists(store, stages::bin::TABLE, &e.run, &pk),
            );
            let fits = stages::fit::fit_keys(&pk, &p.fit);
            let field = stages::fit::field_keys(&pk, &p.fit);
            for k in fits.iter().map(|(_, k)| k).chain(&field) {
                count(&mut s, "fit", exists(store, stages::fit::TABLE, &e.run, k));
            }
            if let Some(c) = &p.compare {
                let ck = stages::bin::key_for(e, &c.bin);
                count(
                    &mut s,
                    "compare",
                    exists(store, stages::bin::TABLE, &e.run, &ck),
                );
                for (_, k) in stages::fit::fit_keys(&ck, &c.fit) {
                    count(
                        &mut s,
                        "compare",
                        exists(store, stages::fit::TABLE, &e.run, &k),
                    );
                }
            }
            if let Some((_, fk)) = fits.iter().find(|(m, _)| *m == p.frozen.model) {
                let zk = stages::frozen::frozen_key(&e.run, fk, &p.frozen);
                count(
                    &mut s,
                    "frozen",
                    exists(store, stages::frozen::TABLE, &e.run, &zk),
                );
            }
        }
        let bin_id = p.bin.settings_id();
        let fit_id = stages::fit::fit_settings_id(&bin_id, &p.fit, p.frozen.model);
        let frozen_id = stages::frozen::frozen_settings_id(&fit_id, &p.frozen);
        let run_ids: BTreeSet<String> = runs.iter().map(|e| e.run.clone()).collect();
        for label in &labels {
            let (now, stored) = stages::regress::staleness(store, label, &frozen_id, &run_ids)?;
            match now {
                // No frozen rows yet: a set the run skips, unless scenes are still to come.
                None if todo == 0 => {}
                None => count(&mut s, "regress", false),
                Some(_) => count(&mut s, "regress", todo == 0 && now == stored),
            }
        }
        Ok(s)
    }
}
