//! A study after its simulations: shares, catalog scales, the analysis stages and the
//! report ([`analyse`]), each computed only when its output is missing or stale.
//!
//! The stages run over the pipeline's runs: its planned scenes, and the runs appended to
//! its sets (`frostbed append`). Other simulations labelled with its sets are scenes it no
//! longer plans (another production, a dropped temperature): left out, and said. One run's
//! failed fit or count is a warning, and the study goes on without it.

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

use serde_json::json;

use super::observer::Observer;
use super::plan::{failed_scenes, unplanned_note, Plan, SimAction};
use super::summary::{result_table, RunSummary};
use super::{Result, RunOptions, Study};
use crate::pipeline::Pipeline;
use crate::stages::shared::SharedPasses;
use crate::stages::{self, Selection};
use crate::store::{RunEntry, Scales, Store};

/// Per stage: (computed now, up to date).
type Counts = BTreeMap<&'static str, (usize, usize)>;

fn scales_of(p: &Pipeline, set: &str) -> Scales {
    let s = p.sets.iter().find(|s| s.label == set).expect("planned set");
    Scales {
        diameter_m: s.diameter,
        mass_kg: s.mass,
        gravity_m_s2: s.gravity,
    }
}

/// Bin run `e` with settings `s` unless its profile exists (item `index` of the stage):
/// the profile's key, and whether it was computed now.
fn bin_if_missing(
    store: &Store,
    e: &RunEntry,
    s: &stages::bin::BinSettings,
    obs: &mut dyn Observer,
    index: usize,
    shared: &mut SharedPasses,
) -> Result<(String, bool)> {
    let key = stages::bin::key_for(e, s);
    let path = store
        .run_dir(stages::bin::TABLE, &e.run)
        .join(format!("{key}.parquet"));
    if stages::is_current(&path) {
        return Ok((key, false));
    }
    obs.starting(index, &e.run);
    stages::bin::bin_run_shared(store, e, s, shared)?;
    Ok((key, true))
}

/// Stage 4, the model comparison (`[compare]`): bin each run's slice areas in wide bins
/// and fit them in the bed window, skipping what exists. A run whose comparison fails is
/// warned about and counted; nothing downstream uses these fits but the report.
fn compare_pass(
    store: &Store,
    p: &Pipeline,
    runs: &[RunEntry],
    obs: &mut dyn Observer,
    counts: &mut Counts,
    failed: &mut Counts,
    shared: &mut SharedPasses,
) -> Result<()> {
    let Some(c) = &p.compare else {
        obs.begin(4, "compare (off)", 0, "runs");
        obs.item(0, None);
        return Ok(());
    };
    let (mut done, mut skip) = (0, 0);
    obs.begin(4, "compare", runs.len(), "runs");
    for (i, e) in runs.iter().enumerate() {
        let (key, computed) = bin_if_missing(store, e, &c.bin, obs, i + 1, shared)?;
        *if computed { &mut done } else { &mut skip } += 1;
        match stages::fit::fit_run_shared(store, e, &c.fit, Some(&key), true, shared) {
            Ok((rows, skipped)) => {
                for w in rows.iter().filter_map(|r| r.not_converged()) {
                    obs.note(&w);
                }
                done += rows.len();
                skip += skipped;
            }
            Err(err) => {
                obs.note(&format!("warning: model comparison: {err}"));
                failed.entry("compare").or_default().0 += 1;
            }
        }
        obs.item(i + 1, None);
    }
    counts.insert("compare", (done, skip));
    Ok(())
}

/// Link shared simulations and set each run's SI scales and set label (idempotent), for
/// the scenes not in `skip`: the number linked.
fn link_and_label(study: &Study, plan: &Plan, skip: &BTreeSet<usize>) -> Result<usize> {
    let (store, p) = (&study.store, &study.pipeline);
    let mut linked = 0;
    for (i, ((act, id), s)) in plan.actions.iter().zip(&study.scenes).enumerate() {
        if skip.contains(&i) {
            continue;
        }
        if let SimAction::Link(src) = act {
            let mut e = store.run(src)?;
            e.run = id.clone();
            e.param_set = Some(s.set.clone());
            e.scales = scales_of(p, &s.base_set);
            store.link_run(src, &e)?;
            linked += 1;
        }
    }
    // SI scales of each set on its runs' catalog entries (idempotent).
    for (i, ((_, id), s)) in plan.actions.iter().zip(&study.scenes).enumerate() {
        if skip.contains(&i) {
            continue;
        }
        let mut e = store.run(id)?;
        let sc = scales_of(p, &s.base_set);
        if e.scales != sc || e.param_set.as_deref() != Some(&s.set) {
            e.scales = sc;
            e.param_set = Some(s.set.clone());
            store.put_run(&e)?;
        }
    }
    Ok(linked)
}

/// Everything after the simulations: `sim_failed` are the scenes whose run the engine
/// marked failed now, of `n_sims` simulated.
pub fn analyse(
    study: &Study,
    plan: &Plan,
    sim_failed: Vec<(usize, String)>,
    n_sims: usize,
    opts: &RunOptions,
    obs: &mut dyn Observer,
) -> Result<RunSummary> {
    let (store, p) = (&study.store, &study.pipeline);
    let mut counts = Counts::new();
    // Failures per stage (in `.0`).
    let mut failed = Counts::new();
    let (skip, computed, up_to_date) =
        failed_scenes(&plan.actions, &study.scenes, sim_failed, n_sims, obs);
    counts.insert("simulate", (computed, up_to_date));
    if !skip.is_empty() {
        failed.insert("simulate", (skip.len(), 0));
    }
    let linked = link_and_label(study, plan, &skip)?;
    if linked > 0 {
        counts.insert("share", (linked, 0));
    }
    let labels = p.labels();
    let (runs, superseded) = study.analysed_runs(plan)?;
    if let Some(line) = unplanned_note(&superseded) {
        obs.note(&format!("run: {line}"));
    }
    let run_ids: BTreeSet<String> = runs.iter().map(|e| e.run.clone()).collect();
    let mut passes = SharedPasses::default();
    let fit_keys = bin_and_fit(store, p, &runs, obs, &mut counts, &mut failed, &mut passes)?;
    compare_pass(store, p, &runs, obs, &mut counts, &mut failed, &mut passes)?;
    let (mut z_done, mut z_skip) = (0, 0);
    obs.begin(5, "frozen", runs.len(), "runs");
    for (i, (e, fk)) in runs.iter().zip(&fit_keys).enumerate() {
        let Some(fk) = fk else {
            obs.item(i + 1, None);
            continue;
        };
        let r = stages::frozen::frozen_run_shared(store, e, &p.frozen, Some(fk), true, &mut passes);
        let (rows, skipped) = match r {
            Ok(x) => x,
            Err(err) => {
                // As for fits: one run's failure is a warning, the others go on.
                obs.note(&format!("warning: {err}"));
                failed.entry("frozen").or_default().0 += 1;
                obs.item(i + 1, None);
                continue;
            }
        };
        obs.item(i + 1, (!rows.is_empty()).then_some(e.run.as_str()));
        z_done += rows.len();
        z_skip += skipped;
    }
    counts.insert("frozen", (z_done, z_skip));
    if passes.reused > 0 {
        obs.note(&format!(
            "run: {} pass(es) (binning, fit, cage test) reused from another run of the same simulation",
            passes.reused
        ));
    }
    // Regressions: per set, when its frozen inputs changed.
    let bin_id = p.bin.settings_id();
    let fit_id = stages::fit::fit_settings_id(&bin_id, &p.fit, p.frozen.model);
    let frozen_id = stages::frozen::frozen_settings_id(&fit_id, &p.frozen);
    let (mut r_done, mut r_skip) = (0, 0);
    obs.begin(6, "regress", labels.len(), "sets");
    for (i, label) in labels.iter().enumerate() {
        let (now, stored) = stages::regress::staleness(store, label, &frozen_id, &run_ids)?;
        if now.is_none() || now == stored {
            r_skip += usize::from(now.is_some());
            obs.item(i + 1, None);
            continue;
        }
        obs.starting(i + 1, label);
        let sel = Selection {
            runs: vec![],
            sets: vec![label.clone()],
        };
        if let Err(err) = stages::regress::regress_runs(store, &sel, &run_ids) {
            obs.note(&format!("warning: set {label}: {err}"));
            failed.entry("regress").or_default().0 += 1;
            obs.item(i + 1, None);
            continue;
        }
        r_done += 1;
        obs.item(i + 1, None);
    }
    counts.insert("regress", (r_done, r_skip));
    // The report, when its inputs changed.
    let report = match &opts.report_dir {
        Some(dir) => {
            let mut shown = vec![bin_id.clone(), fit_id.clone(), frozen_id.clone()];
            if let Some(c) = &p.compare {
                let cb = c.bin.settings_id();
                let ids = c.fit.models.iter();
                shown.extend(ids.map(|&m| stages::fit::fit_settings_id(&cb, &c.fit, m)));
            }
            let r = report_step(study, dir, shown, &run_ids, obs)?;
            counts.insert("report", r);
            Some(dir.join("index.html"))
        }
        None => {
            obs.begin(7, "report (off)", 0, "pages");
            obs.item(0, None);
            None
        }
    };
    Ok(RunSummary {
        pipeline: p.name.clone(),
        store: store.root().to_path_buf(),
        report,
        failed: failed.into_iter().map(|(k, (n, _))| (k, n)).collect(),
        work_done: counts.values().map(|c| c.0).sum(),
        counts,
        shared_simulations: plan.shared.clone(),
        shared_passes: passes.reused,
        result: result_table(store, &labels, &frozen_id),
        settings_id: frozen_id,
    })
}

/// Stages 2 and 3: bin and fit each run (skipping what exists); the fit key of the frozen
/// stage's model per run (`None`: its fit failed).
fn bin_and_fit(
    store: &Store,
    p: &Pipeline,
    runs: &[RunEntry],
    obs: &mut dyn Observer,
    counts: &mut Counts,
    failed: &mut Counts,
    passes: &mut SharedPasses,
) -> Result<Vec<Option<String>>> {
    let (mut b_done, mut b_skip) = (0, 0);
    let mut profile_keys = Vec::new();
    obs.begin(2, "bin", runs.len(), "runs");
    for (i, e) in runs.iter().enumerate() {
        let (key, computed) = bin_if_missing(store, e, &p.bin, obs, i + 1, passes)?;
        *if computed { &mut b_done } else { &mut b_skip } += 1;
        obs.item(i + 1, None);
        profile_keys.push(key);
    }
    counts.insert("bin", (b_done, b_skip));
    let (mut f_done, mut f_skip) = (0, 0);
    let mut fit_keys = Vec::new();
    obs.begin(3, "fit", runs.len(), "runs");
    for (i, (e, pk)) in runs.iter().zip(&profile_keys).enumerate() {
        let (rows, skipped) =
            match stages::fit::fit_run_shared(store, e, &p.fit, Some(pk), true, passes) {
                Ok(x) => x,
                Err(err) => {
                    // One run's failure must not stop the study: report it and go on.
                    obs.note(&format!("warning: {err}"));
                    failed.entry("fit").or_default().0 += 1;
                    fit_keys.push(None);
                    obs.item(i + 1, None);
                    continue;
                }
            };
        let what = format!("{} ({} model(s))", e.run, rows.len());
        obs.item(i + 1, (!rows.is_empty()).then_some(what.as_str()));
        // The model check is said for the model the study counts with (the others are
        // comparisons, and the ideal gas fails it by design); the table has it for all.
        // The field models are said too: they are the model check of a driven bed.
        let counted = |r: &&stages::fit::FitRow| {
            r.fit_model == stages::fit::FitModel::Eos(p.frozen.model) || r.fit_model.is_field()
        };
        for w in rows.iter().flat_map(|r| {
            r.not_converged()
                .into_iter()
                .chain(Some(r).filter(counted).and_then(|r| r.model_mismatch()))
                .chain(r.thin_window())
                .chain(r.error_too_small())
        }) {
            obs.note(&w);
        }
        f_done += rows.len();
        f_skip += skipped;
        let key = stages::fit::fit_keys(pk, &p.fit)
            .into_iter()
            .find(|(m, _)| *m == p.frozen.model)
            .map(|(_, k)| k);
        fit_keys.push(key);
    }
    counts.insert("fit", (f_done, f_skip));
    Ok(fit_keys)
}

/// Stage 7: write the report into `dir` unless its stamp says its inputs are unchanged:
/// (computed, up to date).
fn report_step(
    study: &Study,
    dir: &Path,
    shown: Vec<String>,
    run_ids: &BTreeSet<String>,
    obs: &mut dyn Observer,
) -> Result<(usize, usize)> {
    let store = &study.store;
    let stamp = report_stamp(store, &shown, run_ids)?;
    let stamp_file = dir.join(".frostbed-stamp");
    let index = dir.join("index.html");
    let fresh =
        index.exists() && std::fs::read_to_string(&stamp_file).is_ok_and(|s| s.trim() == stamp);
    obs.begin(7, "report", 1, "pages");
    let counts = if fresh {
        (0, 1)
    } else {
        obs.starting(1, &index.display().to_string());
        let opts = crate::report::ReportOptions {
            settings: shown,
            runs: run_ids.iter().cloned().collect(),
            docs_href: docs_href(&study.pipeline_path, dir),
            ..Default::default()
        };
        let r = crate::report::write_report(store, dir, &opts)?;
        for n in &r.notes {
            obs.note(&format!("report: {n}"));
        }
        crate::store::atomic::write_atomic(&stamp_file, stamp.as_bytes())?;
        (1, 0)
    };
    obs.item(1, None);
    Ok(counts)
}
/// Identity of the report's inputs: every stage-table file name, the settings shown and the
/// runs it covers.
pub fn report_stamp(store: &Store, settings: &[String], runs: &BTreeSet<String>) -> Result<String> {
    let mut names = Vec::new();
    for t in ["profiles", "fits", "frozen", "regressions"] {
        for (f, _) in crate::store::read::table_files(&store.table_dir(t))? {
            names.push(
                f.strip_prefix(store.root())
                    .unwrap_or(&f)
                    .display()
                    .to_string(),
            );
        }
    }
    names.sort();
    Ok(stages::settings_key(
        "report",
        &json!({"files": names, "settings": settings, "runs": runs,
                "code": crate::version::CODE}),
    ))
}

/// Where the report links the project's docs: `../docs` for a report beside them (the
/// README's `report/`), else the absolute path of the `docs/` beside the pipeline's
/// `pipelines/` folder, if there is one.
pub fn docs_href(pipeline: &Path, report_dir: &Path) -> String {
    let docs = std::fs::canonicalize(pipeline)
        .ok()
        .and_then(|p| Some(p.parent()?.parent()?.join("docs")))
        .filter(|d| d.is_dir());
    // The report directory's parent, resolved as the docs are (it need not exist yet).
    let parent = std::path::absolute(report_dir)
        .ok()
        .and_then(|r| std::fs::canonicalize(r.parent()?).ok());
    match (docs, parent) {
        (Some(d), Some(p)) if Some(p.as_path()) != d.parent() => d.display().to_string(),
        _ => "../docs".into(),
    }
}

#[cfg(test)]
mod tests {
    use super::docs_href;

    #[test]
    fn the_report_links_the_docs_beside_the_pipelines_from_anywhere() {
        let root = std::env::temp_dir().join(format!("frostbed-docs-href-{}", std::process::id()));
        let repo = root.join("repo");
        std::fs::create_dir_all(repo.join("pipelines")).unwrap();
        std::fs::create_dir_all(repo.join("docs")).unwrap();
        std::fs::create_dir_all(root.join("elsewhere")).unwrap();
        let pipe = repo.join("pipelines").join("p.toml");
        std::fs::write(&pipe, "").unwrap();
        assert_eq!(docs_href(&pipe, &repo.join("report")), "../docs");
        let docs = std::fs::canonicalize(repo.join("docs")).unwrap();
        assert_eq!(
            docs_href(&pipe, &root.join("elsewhere").join("report")),
            docs.display().to_string()
        );
        // Without a docs/ beside the pipelines, the default.
        std::fs::remove_dir_all(repo.join("docs")).unwrap();
        assert_eq!(
            docs_href(&pipe, &root.join("elsewhere").join("r")),
            "../docs"
        );
        std::fs::remove_dir_all(&root).ok();
    }
}
