//! `frostbed run [PIPELINE]`: simulate → bin → fit → frozen → regress (→ report), computing
//! only what is missing or stale (see `docs/pipelines.md`).
//!
//! - Simulations: a scene's run id is `<set>-<label>-<hash of its reduced parameters>`; a
//!   complete run is kept, a killed one (`running`) is resumed from its checkpoint, and a
//!   scene identical in reduced units to one already simulated (the seed's sets 1–4)
//!   shares its files (`Store::link_run`) instead of being simulated again. Up to
//!   `--jobs` simulations run at once, each as a `frostbed simulate` child process.
//! - Stages: each output file is named by a hash of its inputs and settings; existing
//!   files are skipped. A set's regression is redone only when the keys of its `frozen`
//!   rows changed (new runs, appended runs).
//! - Every finished step is durable, so after Ctrl-C or a crash the next `run` continues.

use std::collections::{BTreeMap, BTreeSet};
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::mpsc;
use std::time::Duration;

use anyhow::{bail, Context, Result};
use clap::Args;
use frostbed::pipeline::{Pipeline, PlannedScene};
use frostbed::stages::shared::SharedPasses;
use frostbed::stages::{self, Selection};
use frostbed::store::{RunEntry, RunStatus, Scales, Store};
use serde_json::{json, Value};

use super::output::{emit, Format, Table};
use super::progress::{self, Mode, Progress};
use super::run_plan::{self, in_analysis, other_engine_note, plan, unplanned_note, SimAction};
use super::store_args::StoreArgs;

/// Run a pipeline.
#[derive(Debug, Args)]
pub struct RunArgs {
    /// Pipeline file.
    #[arg(default_value = "pipelines/quickstart.toml")]
    pub pipeline: PathBuf,
    /// Print the plan and do nothing.
    #[arg(long)]
    pub dry_run: bool,
    /// Simulations at once [default: the number of cores].
    #[arg(long)]
    pub jobs: Option<usize>,
    /// Where simulations run: child processes here, or Slurm job arrays.
    #[arg(long, value_enum, default_value_t = Executor::Local)]
    pub executor: Executor,
    #[command(flatten)]
    pub slurm: super::slurm::SlurmArgs,
    /// Show each scene as done, running, pending, failed or not submitted, and stop.
    #[arg(long)]
    pub status: bool,
    /// Directory of the report (index.html and figures).
    #[arg(long, default_value = "report", value_name = "DIR")]
    pub report_dir: PathBuf,
    /// Skip the report.
    #[arg(long)]
    pub no_report: bool,
    /// Output format of the summary.
    #[arg(long, value_enum, default_value_t = Format::Table)]
    pub format: Format,
    #[command(flatten)]
    pub store: StoreArgs,
}

/// Bin run `e` with settings `s` unless its profile exists (item `index` of the stage):
/// the profile's key, and whether it was computed now.
fn bin_if_missing(
    store: &Store,
    e: &RunEntry,
    s: &stages::bin::BinSettings,
    prog: &mut Progress,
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
    prog.starting(index, &e.run);
    stages::bin::bin_run_shared(store, e, s, shared)?;
    Ok((key, true))
}

/// Stage 4, the model comparison (`[compare]`): bin each run's slice areas in wide bins
/// and fit them in the bed window, skipping what exists. A run whose comparison fails is
/// warned about and counted; nothing downstream uses these fits but the report.
fn compare_pass<'a>(
    store: &Store,
    p: &Pipeline,
    runs: &[RunEntry],
    prog: &mut Progress,
    counts: &mut BTreeMap<&'a str, (usize, usize)>,
    failed: &mut BTreeMap<&'a str, usize>,
    shared: &mut SharedPasses,
) -> Result<()> {
    let Some(c) = &p.compare else {
        prog.begin(4, "compare (off)", 0, "runs");
        prog.item(0, None);
        return Ok(());
    };
    let (mut done, mut skip) = (0, 0);
    prog.begin(4, "compare", runs.len(), "runs");
    for (i, e) in runs.iter().enumerate() {
        let (key, computed) = bin_if_missing(store, e, &c.bin, prog, i + 1, shared)?;
        if computed {
            done += 1;
        } else {
            skip += 1;
        }
        match stages::fit::fit_run_shared(store, e, &c.fit, Some(&key), true, shared) {
            Ok((rows, skipped)) => {
                for w in rows.iter().filter_map(|r| r.not_converged()) {
                    prog.note(&w);
                }
                done += rows.len();
                skip += skipped;
            }
            Err(err) => {
                prog.note(&format!("warning: model comparison: {err}"));
                *failed.entry("compare").or_default() += 1;
            }
        }
        prog.item(i + 1, None);
    }
    counts.insert("compare", (done, skip));
    Ok(())
}

/// Where simulations run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Executor {
    /// `frostbed simulate` child processes on this machine, `--jobs` at once.
    Local,
    /// Slurm job arrays for the simulations (within MaxArraySize), then an analysis job (`afterok` on all of them).
    Slurm,
}

fn scales_of(p: &Pipeline, set: &str) -> Scales {
    let s = p.sets.iter().find(|s| s.label == set).expect("planned set");
    Scales {
        diameter_m: s.diameter,
        mass_kg: s.mass,
        gravity_m_s2: s.gravity,
    }
}

/// What a simulation child says on stderr: a progress report, or any other line.
enum ChildMsg {
    /// `(t, t_end)` in `sqrt(D/g)`.
    At(f64, f64),
    Line(String),
}

/// Start `frostbed simulate` for one scene (or `--resume`), its stderr read line by line
/// into `tx` as `(slot, message)`.
fn spawn(
    exe: &Path,
    store: &Store,
    scene_file: Option<&Path>,
    run: &str,
    set: &str,
    slot: usize,
    tx: &mpsc::Sender<(usize, ChildMsg)>,
) -> Result<Child> {
    let mut c = Command::new(exe);
    c.arg("simulate");
    match scene_file {
        Some(f) => {
            c.arg(f).args(["--run", run, "--param-set", set]);
        }
        None => {
            c.args(["--resume", run]);
        }
    }
    c.arg("--progress-lines").arg("--store").arg(store.root());
    c.stdout(Stdio::null()).stderr(Stdio::piped());
    let mut child = c.spawn().context("starting `frostbed simulate`")?;
    if let Some(err) = child.stderr.take() {
        let tx = tx.clone();
        std::thread::spawn(move || {
            for line in BufReader::new(err).lines().map_while(Result::ok) {
                let msg = match progress::parse_report(&line) {
                    Some((t, t_end)) => ChildMsg::At(t, t_end),
                    None => ChildMsg::Line(line),
                };
                if tx.send((slot, msg)).is_err() {
                    break;
                }
            }
        });
    }
    Ok(child)
}

/// Run `run`.
pub fn run(a: RunArgs) -> Result<()> {
    // Checked before anything is read or written.
    let mode = Mode::from_env().map_err(anyhow::Error::msg)?;
    let p = Pipeline::parse(&a.pipeline)?;
    let scenes = p.scenes()?;
    let store = a.store.open()?;
    let runs: BTreeMap<String, RunEntry> = store
        .runs()?
        .into_iter()
        .map(|e| (e.run.clone(), e))
        .collect();
    let actions = plan(&runs, &scenes);
    let shared: Vec<String> = actions
        .iter()
        .zip(&scenes)
        .filter_map(|((act, id), s)| match act {
            SimAction::Link(src) => Some(format!(
                "{id} shares the simulation of {src} (identical in reduced units, set {})",
                s.set
            )),
            _ => None,
        })
        .collect();
    let mut t = Table::new(&["set", "scene", "run", "simulation"]);
    for ((act, id), s) in actions.iter().zip(&scenes) {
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
    for line in &shared {
        diag!("run: {line}");
    }
    if let Some(line) = other_engine_note(&runs, &actions) {
        diag!("run: {line}");
    }
    if a.dry_run {
        // What the stages will leave out (said again when they run).
        let labels = p.labels();
        let planned: BTreeSet<&str> = actions.iter().map(|(_, id)| id.as_str()).collect();
        let unplanned: Vec<RunEntry> = runs
            .values()
            .filter(|e| {
                e.status == RunStatus::Complete
                    && e.param_set.as_ref().is_some_and(|l| labels.contains(l))
                    && !in_analysis(e, &planned)
            })
            .cloned()
            .collect();
        if let Some(line) = unplanned_note(&unplanned) {
            diag!("run: {line}");
        }
    }
    if !a.dry_run && !a.status {
        for (act, id) in &actions {
            if matches!(act, SimAction::Resume) {
                super::simulate::check_resumable(&store, id)?;
            }
        }
    }
    if a.status {
        return super::slurm::status(&p, &store, &scenes, a.format);
    }
    if a.executor == Executor::Slurm && !a.dry_run {
        let todo: Vec<(&PlannedScene, String)> = actions
            .iter()
            .zip(&scenes)
            .filter(|((act, _), _)| matches!(act, SimAction::Simulate | SimAction::Resume))
            .map(|((_, id), s)| (s, id.clone()))
            .collect();
        let report = (!a.no_report).then_some(a.report_dir.as_path());
        return super::slurm::submit(&a.slurm, &a.pipeline, &p, &store, &todo, report, a.format);
    }
    if a.dry_run {
        emit(
            a.format,
            &[
                ("pipeline", Value::from(p.name.clone())),
                ("dry_run", Value::from(true)),
                ("store", Value::from(store.root().display().to_string())),
                (
                    "compare",
                    Value::from(p.compare.as_ref().map_or("off".to_string(), |c| {
                        format!("slice areas in {} D bins, bed window", c.bin.width)
                    })),
                ),
            ],
            Some(("scenes", &t)),
        );
        return Ok(());
    }
    let mut counts: BTreeMap<&str, (usize, usize)> = BTreeMap::new();
    let mut failed: BTreeMap<&str, usize> = BTreeMap::new();
    // 1. Simulations (child processes, up to --jobs at once), then links.
    let exe = std::env::current_exe()?;
    let jobs = a
        .jobs
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()))
        .max(1);
    let scene_dir = store.root().join(".pipelines").join(&p.name);
    std::fs::create_dir_all(&scene_dir).with_context(|| format!("{}", scene_dir.display()))?;
    let todo: Vec<(usize, bool)> = actions
        .iter()
        .enumerate()
        .filter_map(|(i, (act, _))| match act {
            SimAction::Simulate => Some((i, true)),
            SimAction::Resume => Some((i, false)),
            _ => None,
        })
        .collect();
    let n_sims = todo.len();
    let mut prog = Progress::new(mode);
    prog.begin(1, "simulate", n_sims, "scenes");
    // Each scene's share of the stage: N (t_eq + t_prod).
    let weight: Vec<f64> = todo
        .iter()
        .map(|&(i, _)| {
            let sc = &scenes[i].scene;
            (sc.system.n as f64 * (sc.run.equilibration + sc.run.production)).max(1e-300)
        })
        .collect();
    let w_total: f64 = weight.iter().sum();
    let mut frac = vec![0.0f64; n_sims];
    let (tx, rx) = mpsc::channel::<(usize, ChildMsg)>();
    let mut running: Vec<(usize, usize, Child)> = Vec::new();
    let mut queue = todo.into_iter().enumerate();
    let mut finished = 0;
    // Scenes whose simulation failed in this run: (index, reason).
    let mut sim_failed: Vec<(usize, String)> = Vec::new();
    loop {
        while running.len() < jobs {
            let Some((slot, (i, fresh))) = queue.next() else {
                break;
            };
            let s = &scenes[i];
            let id = &actions[i].1;
            let file = scene_dir.join(format!("{id}.toml"));
            if fresh {
                frostbed::store::atomic::write_atomic(&file, s.text().as_bytes())?;
            }
            prog.starting(slot + 1, id);
            let child = spawn(
                &exe,
                &store,
                fresh.then_some(file.as_path()),
                id,
                &s.set,
                slot,
                &tx,
            )?;
            running.push((slot, i, child));
        }
        if running.is_empty() {
            break;
        }
        // Progress reports and other lines from the children, then who has finished.
        let mut failure = None;
        if let Ok(first) = rx.recv_timeout(Duration::from_millis(100)) {
            for (slot, msg) in std::iter::once(first).chain(rx.try_iter()) {
                match msg {
                    ChildMsg::At(t, t_end) => frac[slot] = (t / t_end).clamp(0.0, 1.0),
                    ChildMsg::Line(l) => prog.note(&l),
                }
            }
        }
        let mut k = 0;
        while k < running.len() {
            match running[k].2.try_wait()? {
                Some(status) => {
                    let (slot, i, _) = running.remove(k);
                    frac[slot] = 1.0;
                    finished += 1;
                    if !status.success() {
                        // A run the child marked failed stops the same way every time:
                        // said, counted, and the other scenes go on. Any other exit (a
                        // crash, a kill, a full disk) stops the pipeline for a resume.
                        match store.run(&actions[i].1) {
                            Ok(e) if e.status == RunStatus::Failed => {
                                sim_failed.push((i, e.failure.unwrap_or_default()));
                            }
                            _ => {
                                failure = Some((i, status));
                                break;
                            }
                        }
                    }
                }
                None => k += 1,
            }
        }
        if let Some((i, status)) = failure {
            for (_, _, mut c) in running {
                let _ = c.kill();
            }
            // The failed child's last words (its error) before ours.
            std::thread::sleep(Duration::from_millis(200));
            for (_, msg) in rx.try_iter() {
                if let ChildMsg::Line(l) = msg {
                    prog.note(&l);
                }
            }
            prog.finish();
            bail!(
                "simulation of {} failed ({status}); its checkpoint is kept, run again to resume",
                actions[i].1
            );
        }
        let done: f64 = frac.iter().zip(&weight).map(|(f, w)| f * w).sum();
        prog.fraction(finished, if w_total > 0.0 { done / w_total } else { 1.0 });
    }
    prog.fraction(n_sims, 1.0);
    let (skip, computed, up_to_date) =
        run_plan::failed_scenes(&actions, &scenes, sim_failed, n_sims, &mut prog);
    counts.insert("simulate", (computed, up_to_date));
    if !skip.is_empty() {
        failed.insert("simulate", skip.len());
    }
    let mut linked = 0;
    for (i, ((act, id), s)) in actions.iter().zip(&scenes).enumerate() {
        if skip.contains(&i) {
            continue;
        }
        if let SimAction::Link(src) = act {
            let mut e = store.run(src)?;
            e.run = id.clone();
            e.param_set = Some(s.set.clone());
            e.scales = scales_of(&p, &s.base_set);
            store.link_run(src, &e)?;
            linked += 1;
        }
    }
    if linked > 0 {
        counts.insert("share", (linked, 0));
    }
    // SI scales of each set on its runs' catalog entries (idempotent).
    for (i, ((_, id), s)) in actions.iter().zip(&scenes).enumerate() {
        if skip.contains(&i) {
            continue;
        }
        let mut e = store.run(id)?;
        let sc = scales_of(&p, &s.base_set);
        if e.scales != sc || e.param_set.as_deref() != Some(&s.set) {
            e.scales = sc;
            e.param_set = Some(s.set.clone());
            store.put_run(&e)?;
        }
    }
    // 2. Stages over the pipeline's runs: its planned scenes, and the runs appended to its
    // sets (`frostbed append`). Other simulations labelled with its sets are scenes it no
    // longer plans (another production, a temperature dropped): left out, and said.
    let labels = p.labels();
    let planned: BTreeSet<&str> = actions.iter().map(|(_, id)| id.as_str()).collect();
    // The complete runs of its sets, by id (a set may have none: its scenes failed).
    let mut in_sets: Vec<RunEntry> = store
        .runs()?
        .into_iter()
        .filter(|e| {
            e.status == RunStatus::Complete
                && e.param_set.as_ref().is_some_and(|l| labels.contains(l))
        })
        .collect();
    in_sets.sort_by(|a, b| a.run.cmp(&b.run));
    let (runs, superseded): (Vec<RunEntry>, Vec<RunEntry>) =
        in_sets.into_iter().partition(|e| in_analysis(e, &planned));
    if let Some(line) = unplanned_note(&superseded) {
        diag!("run: {line}");
    }
    let run_ids: BTreeSet<String> = runs.iter().map(|e| e.run.clone()).collect();
    let (mut b_done, mut b_skip) = (0, 0);
    let mut profile_keys = Vec::new();
    let mut passes = SharedPasses::default();
    let n_runs = runs.len();
    prog.begin(2, "bin", n_runs, "runs");
    for (i, e) in runs.iter().enumerate() {
        let (key, computed) = bin_if_missing(&store, e, &p.bin, &mut prog, i + 1, &mut passes)?;
        if computed {
            b_done += 1;
        } else {
            b_skip += 1;
        }
        prog.item(i + 1, None);
        profile_keys.push(key);
    }
    counts.insert("bin", (b_done, b_skip));
    let (mut f_done, mut f_skip) = (0, 0);
    let mut fit_keys = Vec::new();
    prog.begin(3, "fit", n_runs, "runs");
    for (i, (e, pk)) in runs.iter().zip(&profile_keys).enumerate() {
        let (rows, skipped) =
            match stages::fit::fit_run_shared(&store, e, &p.fit, Some(pk), true, &mut passes) {
                Ok(x) => x,
                Err(err) => {
                    // One run's failure must not stop the study: report it and go on.
                    prog.note(&format!("warning: {err}"));
                    *failed.entry("fit").or_default() += 1;
                    fit_keys.push(None);
                    prog.item(i + 1, None);
                    continue;
                }
            };
        let what = format!("{} ({} model(s))", e.run, rows.len());
        prog.item(i + 1, (!rows.is_empty()).then_some(what.as_str()));
        for w in rows.iter().flat_map(|r| {
            r.not_converged()
                .into_iter()
                .chain(r.thin_window())
                .chain(r.error_too_small())
        }) {
            prog.note(&w);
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
    compare_pass(
        &store,
        &p,
        &runs,
        &mut prog,
        &mut counts,
        &mut failed,
        &mut passes,
    )?;
    let (mut z_done, mut z_skip) = (0, 0);
    prog.begin(5, "frozen", n_runs, "runs");
    for (i, (e, fk)) in runs.iter().zip(&fit_keys).enumerate() {
        let Some(fk) = fk else {
            prog.item(i + 1, None);
            continue;
        };
        let (rows, skipped) = match stages::frozen::frozen_run_shared(
            &store,
            e,
            &p.frozen,
            Some(fk),
            true,
            &mut passes,
        ) {
            Ok(x) => x,
            Err(err) => {
                // As for fits: one run's failure is a warning, the others go on.
                prog.note(&format!("warning: {err}"));
                *failed.entry("frozen").or_default() += 1;
                prog.item(i + 1, None);
                continue;
            }
        };
        prog.item(i + 1, (!rows.is_empty()).then_some(e.run.as_str()));
        z_done += rows.len();
        z_skip += skipped;
    }
    counts.insert("frozen", (z_done, z_skip));
    if passes.reused > 0 {
        prog.note(&format!(
            "run: {} pass(es) (binning, fit, cage test) reused from another run of the same simulation",
            passes.reused
        ));
    }
    // Regressions: per set, when its frozen inputs changed.
    let bin_id = p.bin.settings_id();
    let fit_id = stages::fit::fit_settings_id(&bin_id, &p.fit, p.frozen.model);
    let frozen_id = stages::frozen::frozen_settings_id(&fit_id, &p.frozen);
    let (mut r_done, mut r_skip) = (0, 0);
    prog.begin(6, "regress", labels.len(), "sets");
    for (i, label) in labels.iter().enumerate() {
        let (now, stored) = stages::regress::staleness(&store, label, &frozen_id, &run_ids)?;
        if now.is_none() {
            prog.item(i + 1, None);
            continue;
        }
        if now == stored {
            r_skip += 1;
            prog.item(i + 1, None);
            continue;
        }
        prog.starting(i + 1, label);
        let sel = Selection {
            runs: vec![],
            sets: vec![label.clone()],
        };
        if let Err(err) = stages::regress::regress_runs(&store, &sel, &run_ids) {
            prog.note(&format!("warning: set {label}: {err}"));
            *failed.entry("regress").or_default() += 1;
            prog.item(i + 1, None);
            continue;
        }
        r_done += 1;
        prog.item(i + 1, None);
    }
    counts.insert("regress", (r_done, r_skip));
    // 3. The report, when its inputs changed.
    if !a.no_report {
        let mut shown = vec![bin_id.clone(), fit_id.clone(), frozen_id.clone()];
        if let Some(c) = &p.compare {
            let cb = c.bin.settings_id();
            shown.extend(
                c.fit
                    .models
                    .iter()
                    .map(|&m| stages::fit::fit_settings_id(&cb, &c.fit, m)),
            );
        }
        let stamp = super::run_report::report_stamp(&store, &shown, &run_ids)?;
        let stamp_file = a.report_dir.join(".frostbed-stamp");
        let index = a.report_dir.join("index.html");
        let fresh =
            index.exists() && std::fs::read_to_string(&stamp_file).is_ok_and(|s| s.trim() == stamp);
        prog.begin(7, "report", 1, "pages");
        if fresh {
            counts.insert("report", (0, 1));
        } else {
            prog.starting(1, &index.display().to_string());
            let opts = frostbed::report::ReportOptions {
                settings: shown,
                runs: run_ids.iter().cloned().collect(),
                docs_href: super::run_report::docs_href(&a.pipeline, &a.report_dir),
                ..Default::default()
            };
            let r = frostbed::report::write_report(&store, &a.report_dir, &opts)?;
            for n in &r.notes {
                prog.note(&format!("report: {n}"));
            }
            frostbed::store::atomic::write_atomic(&stamp_file, stamp.as_bytes())?;
            counts.insert("report", (1, 0));
        }
        prog.item(1, None);
    } else {
        prog.begin(7, "report (off)", 0, "pages");
        prog.item(0, None);
    }
    prog.finish();
    for line in super::run_result::result_lines(&store, &labels, &frozen_id) {
        diag!("run: {line}");
    }
    let work: usize = counts.values().map(|c| c.0).sum();
    let mut ct = Table::new(&["stage", "computed", "up_to_date", "failed"]);
    for (k, (d, s)) in &counts {
        let f = failed.get(k).copied().unwrap_or(0);
        ct.push(vec![
            Value::from(*k),
            Value::from(*d),
            Value::from(*s),
            Value::from(f),
        ]);
    }
    if work == 0 {
        diag!(
            "run: nothing to do: every output of {} is up to date",
            p.name
        );
    }
    let n_failed: usize = failed.values().sum();
    if n_failed > 0 {
        diag!(
            "run: {n_failed} step(s) failed (warnings above); their runs are left out downstream"
        );
    }
    let summary = [
        ("pipeline", Value::from(p.name.clone())),
        (
            "report",
            Value::from(if a.no_report {
                String::new()
            } else {
                a.report_dir.join("index.html").display().to_string()
            }),
        ),
        ("failed", Value::from(n_failed)),
        ("store", Value::from(store.root().display().to_string())),
        ("work_done", Value::from(work)),
        ("shared_simulations", json!(shared)),
        ("shared_passes", Value::from(passes.reused)),
        ("settings_id", Value::from(frozen_id)),
    ];
    emit(a.format, &summary, Some(("stages", &ct)));
    Ok(())
}
