//! `frostbed simulate SCENE.toml`: run the EDMD engine and stream its output into the store.
//!
//! - Snapshots go to `snapshots/run=<id>/`, the per-sample summary to `summary/run=<id>/`,
//!   and a `runs` catalog entry (status `running`, then `complete` with its content hash,
//!   or `failed` with the reason when the engine stops on an error a resume would repeat:
//!   a clock that cannot advance).
//! - At every checkpoint time the writers commit (the rows up to that time become durable
//!   part files) and then the engine checkpoint, with the list of part files committed so
//!   far, is written atomically to `<store>/.checkpoints/<run>/checkpoint.json`, beside the
//!   scene. Nothing is committed between checkpoints. `--resume RUN` removes any part file
//!   not in that list (committed after the checkpoint, before a kill), restores the engine
//!   bit for bit and continues; it delivers only later samples, so the final rows equal an
//!   uninterrupted run's.
//! - A progress line on stderr shows simulated time, events per second and the ETA.
//! - The run's writer lock (`Store::lock_run`) is held from before the first write until
//!   the run is complete, for a new run and for `--resume`: a second `simulate` of the
//!   same run fails at once. A new run whose id has data but no catalog entry (orphaned,
//!   e.g. the entry was deleted) has that data and its old checkpoint removed first.

use super::store_args::StoreArgs;
use anyhow::{bail, Context, Result};
use arrow::array::{ArrayRef, Float64Array, Int64Array};
use arrow::record_batch::RecordBatch;
use clap::Args;
use frostbed::sim::{
    Checkpoint, Engine, Observer, Progress, Scene, SimError, SinkError, Snapshot, Summary,
};
use frostbed::store::catalog::{RunEntry, RunStatus, Scales, SourceKind};
use frostbed::store::writer::{SnapshotWriter, TableWriter, WriterOptions};
use frostbed::store::{RunLock, Store};
use frostbed::version::ENGINE_CODE;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

/// Run a simulation scene into the store.
#[derive(Debug, Args)]
pub struct SimulateCmd {
    /// Scene file (TOML, see docs/scenes.md). Not needed with --resume.
    #[arg(required_unless_present = "resume")]
    pub scene: Option<PathBuf>,
    /// Run id [default: the scene name plus a unique token].
    #[arg(long)]
    pub run: Option<String>,
    /// Parameter-set label recorded in the catalog (e.g. table1-set5).
    #[arg(long = "param-set")]
    pub param_set: Option<String>,
    /// Continue a killed run from its last checkpoint.
    #[arg(long, conflicts_with_all = ["scene", "run"])]
    pub resume: Option<String>,
    /// No progress line on stderr.
    #[arg(long)]
    pub quiet: bool,
    /// Progress as machine-readable lines on stderr, `frostbed-progress T T_END` (times in
    /// sqrt(D/g)), instead of the progress bar (`frostbed run` reads them).
    #[arg(long, conflicts_with = "quiet")]
    pub progress_lines: bool,
    #[command(flatten)]
    pub store: StoreArgs,
}

/// Only the engine that wrote a checkpoint continues its run bit for bit: refuse another.
fn check_engine_code(path: &Path, saved: Option<&str>) -> Result<()> {
    refuse_other_engine(path, saved)?;
    if saved.is_none() {
        diag!(
            "warning: {}: the checkpoint does not record its engine build; \
             resuming it with engine {ENGINE_CODE}",
            path.display()
        );
    }
    Ok(())
}

/// An error if the checkpoint at `path` was written by another engine build than this one.
fn refuse_other_engine(path: &Path, saved: Option<&str>) -> Result<()> {
    match saved {
        Some(c) if c != ENGINE_CODE => bail!(
            "{}: field `engine_code`: the checkpoint was written by engine {c}, this frostbed \
             has engine {ENGINE_CODE}; a resumed run would match neither engine's uninterrupted \
             run. Resume with the frostbed that started the run, or simulate the scene again \
             (into a new store, or under a new `--run` id)",
            path.display()
        ),
        _ => Ok(()),
    }
}

/// Whether run `run`'s checkpoint (if any) can be resumed by this build: an error naming
/// the run, the checkpoint file and the field if another engine wrote it. `frostbed run`
/// asks before it starts anything, so that it fails at once and changes nothing.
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
        .with_context(|| format!("run {run}: {}: checkpoint: not valid JSON", path.display()))?;
    refuse_other_engine(&path, c.engine_code.as_deref()).with_context(|| format!("run {run}"))
}

fn checkpoint_dir(store: &Store, run: &str) -> PathBuf {
    store.root().join(".checkpoints").join(run)
}

/// What a checkpoint file holds: the engine state and the part files committed with it.
#[derive(serde::Serialize, serde::Deserialize)]
struct Saved {
    files: Vec<String>,
    engine: Checkpoint,
    /// The engine build that wrote it ([`frostbed::version::ENGINE_CODE`]); absent in
    /// checkpoints written before it was recorded.
    #[serde(default)]
    engine_code: Option<String>,
}

/// The run's partition directories that `simulate` writes.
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
                .with_context(|| format!("{}", dir.display()))?
                .file_name()
                .to_string_lossy()
                .to_string();
            if name.ends_with(".parquet") && !frostbed::store::atomic::is_temp_name(&name) {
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
            std::fs::remove_file(&path)
                .with_context(|| format!("{}: cannot remove", path.display()))?;
        }
    }
    for dir in part_dirs(store, run) {
        if dir.exists() {
            frostbed::store::atomic::fsync_dir(&dir)?;
        }
    }
    Ok(())
}

/// Driven disks in a periodic bed with a smooth floor: each kick adds horizontal momentum
/// and nothing takes it away (collisions conserve it; a smooth floor exerts no horizontal
/// force), so the bed's centre of mass random-walks in `x` and its kinetic energy enters
/// the reported temperature. Side walls or a rough floor remove it.
fn drift_warning(p: &frostbed::sim::SimParams) -> Option<&'static str> {
    let smooth_floor = p.boundary_beta.is_none_or(|b| b <= -1.0);
    (p.driving.is_some() && p.sides == frostbed::sim::scene::Sides::Periodic && smooth_floor)
        .then_some(
            "[driving] with periodic sides and a smooth floor: nothing removes the kicks' \
             horizontal momentum, so the bed's centre of mass drifts in x and its kinetic \
             energy counts in the temperature; use sides = \"walls\" or a rough floor \
             (boundary.tangential_restitution)",
        )
}

pub fn run(cmd: SimulateCmd) -> Result<()> {
    let store = cmd.store.open()?;
    let (run, engine, _lock) = match &cmd.resume {
        Some(run) => {
            // Held until the run is complete: no second process writes it meanwhile.
            let lock = store
                .lock_run(run)
                .with_context(|| format!("--resume {run}"))?;
            // Before anything is changed: only a run still `running` continues.
            let entry = store.run(run).with_context(|| format!("--resume {run}"))?;
            match entry.status {
                RunStatus::Running => {}
                RunStatus::Complete => bail!("--resume {run}: the run is already complete"),
                RunStatus::Failed => bail!(
                    "--resume {run}: the run failed ({}); resuming would stop the same way",
                    entry.failure.as_deref().unwrap_or("no reason recorded")
                ),
            }
            let dir = checkpoint_dir(&store, run);
            let scene_path = dir.join("scene.toml");
            let text = std::fs::read_to_string(&scene_path).with_context(|| {
                format!("--resume {run}: {}: no saved scene", scene_path.display())
            })?;
            // The saved scene passes the same checks as a new one (counts, kicks, grid),
            // with or without a checkpoint, and a checkpoint must be of that scene.
            let scene =
                Scene::from_toml(&text).with_context(|| format!("{}", scene_path.display()))?;
            let params = scene
                .to_params()
                .with_context(|| format!("{}", scene_path.display()))?;
            let cp_path = dir.join("checkpoint.json");
            let (engine, keep) = if cp_path.exists() {
                let bytes =
                    std::fs::read(&cp_path).with_context(|| format!("{}", cp_path.display()))?;
                let saved: Saved = serde_json::from_slice(&bytes).with_context(|| {
                    format!("{}: checkpoint: not valid JSON", cp_path.display())
                })?;
                check_engine_code(&cp_path, saved.engine_code.as_deref())?;
                let engine = Engine::from_checkpoint(saved.engine)
                    .with_context(|| format!("{}: checkpoint", cp_path.display()))?;
                if *engine.params() != params {
                    bail!(
                        "{}: field `engine.params`: the checkpoint is not of the saved scene {}; \
                         resume only with the checkpoint the run wrote",
                        cp_path.display(),
                        scene_path.display()
                    );
                }
                (engine, saved.files)
            } else {
                // Killed before the first checkpoint: start over.
                (
                    Engine::from_params(params)
                        .with_context(|| format!("{}", scene_path.display()))?,
                    Vec::new(),
                )
            };
            // Rows committed after the checkpoint (a kill between commit and checkpoint
            // write) are dropped: the restored engine delivers them again.
            drop_parts_except(&store, run, &keep)?;
            diag!(
                "resuming run {run} from its checkpoint at t = {}",
                engine.time()
            );
            (run.clone(), engine, lock)
        }
        None => {
            let path = cmd.scene.as_ref().expect("clap requires a scene");
            let text = std::fs::read_to_string(path)
                .with_context(|| format!("{}: cannot read scene", path.display()))?;
            let scene = Scene::from_toml(&text).with_context(|| format!("{}", path.display()))?;
            let engine = Engine::new(&scene).with_context(|| format!("{}", path.display()))?;
            if let Some(w) = drift_warning(engine.params()) {
                diag!("warning: {}: {w}", path.display());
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
            let run = cmd
                .run
                .clone()
                .unwrap_or_else(|| Store::new_run_id(&prefix));
            let lock = register(
                &store,
                &run,
                &scene,
                &text,
                path,
                cmd.param_set.as_deref(),
                &engine,
            )?;
            (run, engine, lock)
        }
    };
    let show = if cmd.quiet {
        Show::Quiet
    } else if cmd.progress_lines {
        Show::Lines
    } else {
        Show::Bar
    };
    simulate(&store, &run, engine, show)?;
    let e = store.complete_run(&run)?;
    diag!(
        "run {run}: {} snapshots, {} rows, content hash {}",
        e.n_snapshots,
        e.n_rows,
        e.content_hash.as_deref().unwrap_or("-")
    );
    println!("{run}");
    Ok(())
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
    let sc = scene
        .scales()
        .with_context(|| format!("{}", path.display()))?;
    let si = matches!(scene.system.units, frostbed::sim::scene::UnitSystem::Si);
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
    e.scene_json = Some(serde_json::to_string(scene)?);
    e.seed = Some(p.seed);
    e.with_omega = p.record_omega && p.beta.is_some();
    e.engine_code = Some(ENGINE_CODE.to_string());
    // Takes the run's lock (held until the run is complete) and removes orphaned data
    // of the id (no catalog entry); an old checkpoint of the id goes with it.
    let lock = store
        .begin_run(&e)
        .with_context(|| format!("--run {run}"))?;
    let dir = checkpoint_dir(store, run);
    std::fs::create_dir_all(&dir).with_context(|| format!("{}", dir.display()))?;
    let stale = dir.join("checkpoint.json");
    if stale.exists() {
        std::fs::remove_file(&stale).with_context(|| format!("{}", stale.display()))?;
    }
    frostbed::store::atomic::write_atomic(&dir.join("scene.toml"), text.as_bytes())?;
    Ok(lock)
}

/// The sink: store writers plus checkpoint files and a progress line.
struct Sink<'a> {
    store: &'a Store,
    run: &'a str,
    snaps: Option<SnapshotWriter>,
    summary: TableWriter,
    ids: Vec<i64>,
    show: Show,
    started: Instant,
    events0: u64,
    t0: f64,
}

impl Observer for Sink<'_> {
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
        // in between leaves extra files, which `--resume` removes.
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
        frostbed::store::atomic::write_atomic(
            &checkpoint_dir(self.store, self.run).join("checkpoint.json"),
            &bytes,
        )?;
        Ok(())
    }

    fn progress(&mut self, p: &Progress) -> Result<(), SinkError> {
        match self.show {
            Show::Quiet => return Ok(()),
            Show::Lines => {
                // `frostbed run` reads these lines. When it is gone (killed), the pipe is
                // broken: stop here, resumable from the last checkpoint, rather than write
                // on as an orphan beside the next `run`'s writers.
                let line = format!("{} {} {}", super::progress::REPORT_PREFIX, p.t, p.t_end);
                return match writeln!(std::io::stderr(), "{line}") {
                    Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Err(format!(
                        "the reader of --progress-lines is gone (broken pipe); stopped at t = {}, \
                         resumable with `frostbed simulate --resume`",
                        p.t
                    )
                    .into()),
                    _ => Ok(()),
                };
            }
            Show::Bar => {}
        }
        let wall = self.started.elapsed().as_secs_f64().max(1e-9);
        let rate = (p.events - self.events0) as f64 / wall;
        let frac = ((p.t - self.t0) / (p.t_end - self.t0).max(1e-300)).clamp(0.0, 1.0);
        let eta = if frac > 0.0 {
            wall * (1.0 - frac) / frac
        } else {
            f64::NAN
        };
        let mut err = std::io::stderr().lock();
        let _ = write!(
            err,
            "\r  t = {:.1}/{:.1}  {:5.1}%  {:.2} M events/s  ETA {:.0} s   ",
            p.t,
            p.t_end,
            100.0 * frac,
            rate / 1e6,
            eta
        );
        let _ = err.flush();
        Ok(())
    }
}

/// How `simulate` shows its progress on stderr.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Show {
    Bar,
    Lines,
    Quiet,
}

fn simulate(store: &Store, run: &str, mut engine: Engine, show: Show) -> Result<()> {
    let p = engine.params().clone();
    // Only checkpoints commit, so a file never becomes visible between them.
    let opts = WriterOptions {
        rows_per_file: usize::MAX,
        ..WriterOptions::from_env()
    };
    let with_omega = p.record_omega && p.beta.is_some();
    let snaps = if p.record_snapshots {
        Some(store.snapshot_writer(run, with_omega, None, opts.clone())?)
    } else {
        None
    };
    let summary = store.summary_writer(run, opts)?;
    let mut sink = Sink {
        store,
        run,
        snaps,
        summary,
        ids: Vec::new(),
        show,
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
            store.fail_run(run, &reason)?;
            bail!(
                "simulation of run {run}: {reason}; the run is marked `failed` in the catalog \
                 (resuming would stop the same way)"
            );
        }
        Err(e) => bail!("simulation of run {run}: {e}"),
    }
    if show == Show::Bar {
        diag!();
    }
    if let Some(w) = sink.snaps.take() {
        w.finish()?;
    }
    sink.summary.finish()?;
    Ok(())
}
