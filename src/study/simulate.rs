//! One scene simulated into the store: what `frostbed simulate` does ([`start`], [`resume`],
//! [`simulate`]).
//!
//! - Snapshots go to `snapshots/run=<id>/`, the per-sample summary to `summary/run=<id>/`,
//!   and a `runs` catalog entry (status `running`, then `complete` with its content hash,
//!   or `failed` with the reason when the engine stops on an error a resume would repeat:
//!   a clock that cannot advance).
//! - At every checkpoint time the writers commit (the rows up to that time become durable
//!   part files) and then the engine checkpoint, with the list of part files committed so
//!   far, is written atomically to `<store>/.checkpoints/<run>/checkpoint.json`, beside the
//!   scene. Nothing is committed between checkpoints. [`resume`] removes any part file
//!   not in that list (committed after the checkpoint, before a kill), restores the engine
//!   bit for bit and continues; it delivers only later samples, so the final rows equal an
//!   uninterrupted run's.
//! - Progress goes to a callback with a [`RunProgress`] (simulated time, events per second).
//! - The run's writer lock (`Store::lock_run`) is held from before the first write until
//!   the run is complete, for a new run and for a resume: a second simulation of the
//!   same run fails at once. A new run whose id has data but no catalog entry (orphaned,
//!   e.g. the entry was deleted) has that data and its old checkpoint removed first.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

use arrow::array::{ArrayRef, Float64Array, Int64Array};
use arrow::record_batch::RecordBatch;

use super::{io, Context, Result, StudyError};
use crate::sim::{
    Checkpoint, Engine, Observer, Progress, Scene, SimError, SinkError, Snapshot, Summary,
};
use crate::store::catalog::{RunEntry, RunStatus, Scales, SourceKind};
use crate::store::writer::{SnapshotWriter, TableWriter, WriterOptions};
use crate::store::{RunLock, Store};
use crate::version::ENGINE_CODE;

/// Only the engine that wrote a checkpoint continues its run bit for bit: refuse another;
/// a note when the checkpoint does not say.
fn check_engine_code(path: &Path, saved: Option<&str>, notes: &mut Vec<String>) -> Result<()> {
    refuse_other_engine(path, saved)?;
    if saved.is_none() {
        notes.push(format!(
            "warning: {}: the checkpoint does not record its engine build; \
             resuming it with engine {ENGINE_CODE}",
            path.display()
        ));
    }
    Ok(())
}

/// An error if the checkpoint at `path` was written by another engine build than this one.
fn refuse_other_engine(path: &Path, saved: Option<&str>) -> Result<()> {
    match saved {
        Some(c) if c != ENGINE_CODE => Err(StudyError::Refused(format!(
            "{}: field `engine_code`: the checkpoint was written by engine {c}, this frostbed \
             has engine {ENGINE_CODE}; a resumed run would match neither engine's uninterrupted \
             run. Resume with the frostbed that started the run, or simulate the scene again \
             (into a new store, or under a new `--run` id)",
            path.display()
        ))),
        _ => Ok(()),
    }
}

/// Whether run `run`'s checkpoint (if any) can be resumed by this build: an error naming
/// the run, the checkpoint file and the field if another engine wrote it. A study asks
/// before it starts anything, so that it fails at once and changes nothing.
pub fn check_resumable(store: &Store, run: &str) -> Result<()> {
    #[derive(serde::Deserialize)]
    struct Code {
        #[serde(default)]
        engine_code: Option<String>,
    }
    let path = checkpoint_dir(store, run).join("checkpoint.json");
    let Ok(bytes) = std::fs::read(&path) else {
        return Ok(()); // killed before its first checkpoint: it starts over
    };
    let c: Code = serde_json::from_slice(&bytes)
        .ctx(|| format!("run {run}: {}: checkpoint: not valid JSON", path.display()))?;
    refuse_other_engine(&path, c.engine_code.as_deref()).ctx(|| format!("run {run}"))
}

fn checkpoint_dir(store: &Store, run: &str) -> PathBuf {
    store.root().join(".checkpoints").join(run)
}

/// What a checkpoint file holds: the engine state and the part files committed with it.
#[derive(serde::Serialize, serde::Deserialize)]
struct Saved {
    files: Vec<String>,
    engine: Checkpoint,
    /// The engine build that wrote it ([`ENGINE_CODE`]); absent in checkpoints written
    /// before it was recorded.
    #[serde(default)]
    engine_code: Option<String>,
}

/// The run's partition directories that a simulation writes.
fn part_dirs(store: &Store, run: &str) -> [PathBuf; 2] {
    [
        store.run_dir("snapshots", run),
        store.run_dir("summary", run),
    ]
}

/// Visible part files of the run, as `table/name` strings.
fn list_parts(store: &Store, run: &str) -> Result<Vec<String>> {
    let mut out = Vec::new();
    for (table, dir) in ["snapshots", "summary"].iter().zip(part_dirs(store, run)) {
        let Ok(rd) = std::fs::read_dir(&dir) else {
            continue;
        };
        for e in rd {
            let name = e
                .map_err(io(&dir))?
                .file_name()
                .to_string_lossy()
                .to_string();
            if name.ends_with(".parquet") && !crate::store::atomic::is_temp_name(&name) {
                out.push(format!("{table}/{name}"));
            }
        }
    }
    out.sort();
    Ok(out)
}

fn drop_parts_except(store: &Store, run: &str, keep: &[String]) -> Result<()> {
    for name in list_parts(store, run)? {
        if !keep.contains(&name) {
            let (table, file) = name.split_once('/').expect("table/name");
            let path = store.run_dir(table, run).join(file);
            std::fs::remove_file(&path).ctx(|| format!("{}: cannot remove", path.display()))?;
        }
    }
    for dir in part_dirs(store, run) {
        if dir.exists() {
            crate::store::atomic::fsync_dir(&dir)?;
        }
    }
    Ok(())
}

/// Driven disks in a periodic bed with a smooth floor: each kick adds horizontal momentum
/// and nothing takes it away (collisions conserve it; a smooth floor exerts no horizontal
/// force), so the bed's centre of mass random-walks in `x` and its kinetic energy enters
/// the reported temperature. Side walls or a rough floor remove it.
fn drift_warning(p: &crate::sim::SimParams) -> Option<&'static str> {
    let smooth_floor = p.boundary_beta.is_none_or(|b| b <= -1.0);
    (p.driving.is_some() && p.sides == crate::sim::scene::Sides::Periodic && smooth_floor)
        .then_some(
            "[driving] with periodic sides and a smooth floor: nothing removes the kicks' \
             horizontal momentum, so the bed's centre of mass drifts in x and its kinetic \
             energy counts in the temperature; use sides = \"walls\" or a rough floor \
             (boundary.tangential_restitution)",
        )
}

/// A run ready to simulate: its id, its engine (new or restored) and its writer lock,
/// with the notes to show before it starts.
pub struct Prepared {
    /// The run id.
    pub run: String,
    /// The engine, at `t = 0` or restored from the checkpoint.
    pub engine: Engine,
    /// Warnings and notes (a drifting driven bed; a resume and its time).
    pub notes: Vec<String>,
    _lock: RunLock,
}

/// A new run of the scene `text` (read from `path`, which the catalog and messages name),
/// registered in the catalog as `running`: run id `run`, or the scene name plus a unique
/// token; `param_set` its parameter-set label.
pub fn start(
    store: &Store,
    path: &Path,
    text: &str,
    run: Option<&str>,
    param_set: Option<&str>,
) -> Result<Prepared> {
    let scene = Scene::from_toml(text).ctx(|| format!("{}", path.display()))?;
    let engine = Engine::new(&scene).ctx(|| format!("{}", path.display()))?;
    let mut notes = Vec::new();
    if let Some(w) = drift_warning(engine.params()) {
        notes.push(format!("warning: {}: {w}", path.display()));
    }
    let prefix = scene.name.clone().unwrap_or_else(|| "sim".into());
    let prefix: String = prefix
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' || c == '_' {
                c
            } else {
                '-'
            }
        })
        .collect();
    let run = run.map_or_else(|| Store::new_run_id(&prefix), str::to_string);
    let lock = register(store, &run, &scene, text, path, param_set, &engine)?;
    Ok(Prepared {
        run,
        engine,
        notes,
        _lock: lock,
    })
}

/// Run `run`, killed while `running`, restored from its last checkpoint (or started over
/// when it was killed before the first).
pub fn resume(store: &Store, run: &str) -> Result<Prepared> {
    // Held until the run is complete: no second process writes it meanwhile.
    let lock = store.lock_run(run).ctx(|| format!("--resume {run}"))?;
    // Before anything is changed: only a run still `running` continues.
    let entry = store.run(run).ctx(|| format!("--resume {run}"))?;
    match entry.status {
        RunStatus::Running => {}
        RunStatus::Complete => {
            return Err(StudyError::Refused(format!(
                "--resume {run}: the run is already complete"
            )))
        }
        RunStatus::Failed => {
            return Err(StudyError::Refused(format!(
                "--resume {run}: the run failed ({}); resuming would stop the same way",
                entry.failure.as_deref().unwrap_or("no reason recorded")
            )))
        }
    }
    let dir = checkpoint_dir(store, run);
    let scene_path = dir.join("scene.toml");
    let text = std::fs::read_to_string(&scene_path)
        .ctx(|| format!("--resume {run}: {}: no saved scene", scene_path.display()))?;
    // The saved scene passes the same checks as a new one (counts, kicks, grid), with or
    // without a checkpoint, and a checkpoint must be of that scene.
    let scene = Scene::from_toml(&text).ctx(|| format!("{}", scene_path.display()))?;
    let params = scene
        .to_params()
        .ctx(|| format!("{}", scene_path.display()))?;
    let cp_path = dir.join("checkpoint.json");
    let mut notes = Vec::new();
    let (engine, keep) = if cp_path.exists() {
        let bytes = std::fs::read(&cp_path).map_err(io(&cp_path))?;
        let saved: Saved = serde_json::from_slice(&bytes)
            .ctx(|| format!("{}: checkpoint: not valid JSON", cp_path.display()))?;
        check_engine_code(&cp_path, saved.engine_code.as_deref(), &mut notes)?;
        let engine = Engine::from_checkpoint(saved.engine)
            .ctx(|| format!("{}: checkpoint", cp_path.display()))?;
        if *engine.params() != params {
            return Err(StudyError::Refused(format!(
                "{}: field `engine.params`: the checkpoint is not of the saved scene {}; \
                 resume only with the checkpoint the run wrote",
                cp_path.display(),
                scene_path.display()
            )));
        }
        (engine, saved.files)
    } else {
        // Killed before the first checkpoint: start over.
        let engine = Engine::from_params(params).ctx(|| format!("{}", scene_path.display()))?;
        (engine, Vec::new())
    };
    // Rows committed after the checkpoint (a kill between commit and checkpoint write)
    // are dropped: the restored engine delivers them again.
    drop_parts_except(store, run, &keep)?;
    notes.push(format!(
        "resuming run {run} from its checkpoint at t = {}",
        engine.time()
    ));
    Ok(Prepared {
        run: run.to_string(),
        engine,
        notes,
        _lock: lock,
    })
}

fn register(
    store: &Store,
    run: &str,
    scene: &Scene,
    text: &str,
    path: &Path,
    param_set: Option<&str>,
    engine: &Engine,
) -> Result<RunLock> {
    let p = engine.params();
    let sc = scene.scales().ctx(|| format!("{}", path.display()))?;
    let si = matches!(scene.system.units, crate::sim::scene::UnitSystem::Si);
    let scales = if si {
        Scales {
            diameter_m: Some(sc.length),
            mass_kg: Some(sc.mass),
            gravity_m_s2: Some(sc.gravity),
        }
    } else {
        Scales::default()
    };
    let sides = format!("{:?}", p.sides).to_lowercase();
    let mut e = RunEntry::new(
        run,
        SourceKind::Simulated,
        &format!("frostbed simulate {}", path.display()),
        "frostbed-simulate",
        p.n as u64,
        p.width,
        &sides,
        scales,
    );
    e.param_set = param_set.map(str::to_string);
    e.restitution = Some(p.restitution);
    e.temperature = p.thermostat.map(|t| t.0).or(p.initial_temperature);
    e.scene_json = Some(serde_json::to_string(scene).ctx(|| "scene")?);
    e.seed = Some(p.seed);
    e.with_omega = p.record_omega && p.beta.is_some();
    e.engine_code = Some(ENGINE_CODE.to_string());
    // Takes the run's lock (held until the run is complete) and removes orphaned data
    // of the id (no catalog entry); an old checkpoint of the id goes with it.
    let lock = store.begin_run(&e).ctx(|| format!("--run {run}"))?;
    let dir = checkpoint_dir(store, run);
    std::fs::create_dir_all(&dir).map_err(io(&dir))?;
    let stale = dir.join("checkpoint.json");
    if stale.exists() {
        std::fs::remove_file(&stale).map_err(io(&stale))?;
    }
    crate::store::atomic::write_atomic(&dir.join("scene.toml"), text.as_bytes())?;
    Ok(lock)
}

/// How far a simulation is, as its progress callback sees it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RunProgress {
    /// Simulated time, in `sqrt(D/g)`.
    pub t: f64,
    /// Simulated time at which the run ends, in `sqrt(D/g)`.
    pub t_end: f64,
    /// Simulated time at which this process started (or resumed) it, in `sqrt(D/g)`.
    pub t_start: f64,
    /// Engine events since this process started it.
    pub events: u64,
    /// Wall time since this process started it (s).
    pub wall_s: f64,
}

impl RunProgress {
    /// Events per wall second (1/s).
    pub fn events_per_s(&self) -> f64 {
        self.events as f64 / self.wall_s.max(1e-9)
    }
    /// Fraction of this process's share of the run done, in [0, 1].
    pub fn fraction(&self) -> f64 {
        ((self.t - self.t_start) / (self.t_end - self.t_start).max(1e-300)).clamp(0.0, 1.0)
    }
    /// Remaining wall time at the rate so far (s); NaN before any progress.
    pub fn eta_s(&self) -> f64 {
        let f = self.fraction();
        if f > 0.0 {
            self.wall_s * (1.0 - f) / f
        } else {
            f64::NAN
        }
    }
}

/// A progress callback: an error stops the run (resumable from its last checkpoint).
pub type OnProgress<'a> = dyn FnMut(&RunProgress) -> std::result::Result<(), String> + 'a;

/// The sink: store writers plus checkpoint files and the progress callback.
struct Sink<'a, 'b> {
    store: &'a Store,
    run: &'a str,
    snaps: Option<SnapshotWriter>,
    summary: TableWriter,
    ids: Vec<i64>,
    on_progress: &'a mut OnProgress<'b>,
    started: Instant,
    events0: u64,
    t0: f64,
}

impl Observer for Sink<'_, '_> {
    fn snapshot(&mut self, s: &Snapshot<'_>) -> Result<(), SinkError> {
        if let Some(w) = self.snaps.as_mut() {
            if self.ids.len() != s.x.len() {
                self.ids = (0..s.x.len() as i64).collect();
            }
            w.push_snapshot(s.t, &self.ids, s.x, s.z, s.vx, s.vz, s.omega)?;
        }
        Ok(())
    }

    fn summary(&mut self, s: &Summary) -> Result<(), SinkError> {
        let cols: Vec<ArrayRef> = vec![
            Arc::new(Float64Array::from(vec![s.t])),
            Arc::new(Int64Array::from(vec![s.collisions as i64])),
            Arc::new(Float64Array::from(vec![
                s.kinetic_energy + s.rotational_energy,
            ])),
            Arc::new(Float64Array::from(vec![s.potential_energy])),
            Arc::new(Float64Array::from(vec![s.temperature])),
        ];
        let batch = RecordBatch::try_new(self.summary.schema().clone(), cols)?;
        self.summary.write(&batch)?;
        Ok(())
    }

    fn checkpoint(&mut self, engine: &Engine) -> Result<(), SinkError> {
        // Rows first, then the checkpoint listing exactly the files that go with it; a kill
        // in between leaves extra files, which a resume removes.
        if let Some(w) = self.snaps.as_mut() {
            w.commit()?;
        }
        self.summary.commit()?;
        let saved = Saved {
            files: list_parts(self.store, self.run)?,
            engine: engine.checkpoint()?,
            engine_code: Some(ENGINE_CODE.to_string()),
        };
        let bytes = serde_json::to_vec(&saved)?;
        crate::store::atomic::write_atomic(
            &checkpoint_dir(self.store, self.run).join("checkpoint.json"),
            &bytes,
        )?;
        Ok(())
    }

    fn progress(&mut self, p: &Progress) -> Result<(), SinkError> {
        let rp = RunProgress {
            t: p.t,
            t_end: p.t_end,
            t_start: self.t0,
            events: p.events - self.events0,
            wall_s: self.started.elapsed().as_secs_f64(),
        };
        (self.on_progress)(&rp).map_err(SinkError::from)
    }
}

/// The line that says a run is complete: its snapshots, rows and content hash.
pub fn done_line(e: &RunEntry) -> String {
    format!(
        "run {}: {} snapshots, {} rows, content hash {}",
        e.run,
        e.n_snapshots,
        e.n_rows,
        e.content_hash.as_deref().unwrap_or("-")
    )
}

/// Simulate a prepared run to its end, streaming into the store, and mark it complete:
/// its catalog entry. A run the engine stops deterministically (a clock that cannot
/// advance) is marked `failed` and returned as an error saying so; any other error leaves
/// it `running`, resumable from its last checkpoint.
pub fn simulate(
    store: &Store,
    prepared: Prepared,
    on_progress: &mut OnProgress,
) -> Result<RunEntry> {
    let Prepared {
        run,
        mut engine,
        _lock,
        ..
    } = prepared;
    let p = engine.params().clone();
    // Only checkpoints commit, so a file never becomes visible between them.
    let opts = WriterOptions {
        rows_per_file: usize::MAX,
        ..WriterOptions::from_env()
    };
    let with_omega = p.record_omega && p.beta.is_some();
    let snaps = if p.record_snapshots {
        Some(store.snapshot_writer(&run, with_omega, None, opts.clone())?)
    } else {
        None
    };
    let summary = store.summary_writer(&run, opts)?;
    let mut sink = Sink {
        store,
        run: &run,
        snaps,
        summary,
        ids: Vec::new(),
        on_progress,
        started: Instant::now(),
        events0: engine.counters().events,
        t0: engine.time(),
    };
    match engine.run(&mut sink) {
        Ok(()) => {}
        Err(e @ SimError::Stalled { .. }) => {
            // Deterministic: a resume would restore the last checkpoint and stop at the
            // same instant. The run is marked failed, with its committed rows kept.
            drop(sink);
            let reason = e.to_string();
            store.fail_run(&run, &reason)?;
            return Err(StudyError::Refused(format!(
                "simulation of run {run}: {reason}; the run is marked `failed` in the catalog \
                 (resuming would stop the same way)"
            )));
        }
        Err(e) => return Err(StudyError::Refused(format!("simulation of run {run}: {e}"))),
    }
    if let Some(w) = sink.snaps.take() {
        w.finish()?;
    }
    sink.summary.finish()?;
    Ok(store.complete_run(&run)?)
}
