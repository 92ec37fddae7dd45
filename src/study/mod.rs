//! # Studies: a pipeline run as a library
//!
//! What `frostbed run PIPELINE` does, callable from any Rust program (another binary, a
//! notebook kernel, a test): simulate → bin → fit → compare → frozen → regress → report,
//! computing only what is missing or stale (docs/pipelines.md).
//!
//! ```text
//! Pipeline file + Store ──Study::open──▶ Study ──Study::plan──▶ Plan (plan.rs)
//!   Study::stale(plan): per stage, the outputs the run would compute and keep (stale.rs)
//!   Plan ──Study::run(executor, observer)──▶ Executor::execute (simulations)
//!        ├─ LocalExecutor (local.rs): `frostbed simulate` child processes, --jobs at once
//!        ├─ ThreadExecutor (threads.rs): threads of this process (no binary needed)
//!        └─ SlurmExecutor (slurm.rs): job arrays + an analysis job; returns Submitted
//!   then (local) shares, catalog scales, stages and report (analysis.rs)
//!   ──▶ Outcome::Done(RunSummary) (summary.rs), Outcome::Submitted(Submission)
//! ```
//!
//! Progress and notes go to an [`Observer`] (observer.rs); the library never prints. The
//! simulation of one scene into the store (`frostbed simulate`) is [`simulate`].
//!
//! `frostbed study` runs two studies of the accuracy of the whole chain, simulation to
//! fit, which return their results as values ([`crate::table::Table`] and small structs)
//! and report progress through a callback:
//!
//! - [`convergence`]: the error of the fitted temperature against simulated time and
//!   wall time, from repeated seeds of an elastic scene;
//! - [`calibration`]: whether `fit`'s error bars match their scatter, on particle-level
//!   synthetic runs of known temperature ([`crate::stages::calibration`]).
//!
//! - Stage outputs are named by a hash of their inputs and settings; existing files are
//!   skipped. A set's regression is redone only when the keys of its `frozen` rows changed.
//! - Every finished step is durable, so after Ctrl-C or a crash the next run continues.
//!
//! The design follows the libraries whose command-line tools stay thin: ripgrep (the CLI
//! turns arguments into a validated configuration), argmin and rapier (the work is in the
//! library, observers report progress).

pub mod analysis;
pub mod calibration;
pub mod convergence;
pub mod local;
pub mod observer;
pub mod plan;
pub mod simulate;
pub mod slurm;
pub mod stale;
pub mod summary;
pub mod threads;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

pub use local::LocalExecutor;
pub use observer::{Observer, Silent, SimStatus, STAGES};
pub use plan::{Plan, SimAction};
pub use slurm::{SlurmExecutor, SlurmOptions, Submission};
pub use summary::RunSummary;
pub use threads::ThreadExecutor;

use crate::pipeline::{Pipeline, PipelineError, PlannedScene};
use crate::store::{RunEntry, Store, StoreError};

/// Why a study (or one simulation) could not go on.
#[derive(Debug, thiserror::Error)]
pub enum StudyError {
    /// The store failed or refused.
    #[error(transparent)]
    Store(#[from] StoreError),
    /// The pipeline file is invalid.
    #[error(transparent)]
    Pipeline(#[from] PipelineError),
    /// An analysis stage failed.
    #[error(transparent)]
    Stage(#[from] crate::stages::StageError),
    /// The report could not be written.
    #[error(transparent)]
    Report(#[from] crate::report::ReportError),
    /// Reading or writing a file failed.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file or directory.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// A cause, with what was being done (a file, a run, a field).
    #[error("{context}: {source}")]
    Context {
        /// What was being done, e.g. the file and field.
        context: String,
        /// The cause.
        source: Box<dyn std::error::Error + Send + Sync>,
    },
    /// A refusal whose message names the file, field and reason.
    #[error("{0}")]
    Refused(String),
}

/// `Result` with a [`StudyError`].
pub type Result<T, E = StudyError> = std::result::Result<T, E>;

/// Adds what was being done to an error (as `anyhow`'s `with_context`, in the library).
pub trait Context<T> {
    /// The error, as a [`StudyError::Context`] with `context()`.
    fn ctx<S: Into<String>>(self, context: impl FnOnce() -> S) -> Result<T>;
}

impl<T, E: Into<Box<dyn std::error::Error + Send + Sync>>> Context<T>
    for std::result::Result<T, E>
{
    fn ctx<S: Into<String>>(self, context: impl FnOnce() -> S) -> Result<T> {
        self.map_err(|e| StudyError::Context {
            context: context().into(),
            source: e.into(),
        })
    }
}

/// An I/O error on `path`.
pub fn io(path: &Path) -> impl FnOnce(std::io::Error) -> StudyError + '_ {
    move |source| StudyError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// A pipeline and the store it runs in.
#[derive(Debug, Clone)]
pub struct Study {
    /// The pipeline file as given.
    pub pipeline_path: PathBuf,
    /// The parsed pipeline.
    pub pipeline: Pipeline,
    /// Its scenes: sets × sweep × seeds.
    pub scenes: Vec<PlannedScene>,
    /// The store.
    pub store: Store,
}

/// How a study ended.
#[derive(Debug)]
pub enum Outcome {
    /// Simulated here and analysed: the summary.
    Done(Box<RunSummary>),
    /// The simulations (and the analysis after them) were handed to a scheduler.
    Submitted(Submission),
}

/// What [`Study::run`] does besides simulating.
#[derive(Debug, Clone, Default)]
pub struct RunOptions {
    /// Directory of the report (index.html and figures); `None`: no report.
    pub report_dir: Option<PathBuf>,
}

impl Study {
    /// Parse the pipeline at `pipeline` and expand its scenes, to run in `store`.
    pub fn open(pipeline: &Path, store: Store) -> Result<Study> {
        let p = Pipeline::parse(pipeline)?;
        let scenes = p.scenes()?;
        Ok(Study {
            pipeline_path: pipeline.to_path_buf(),
            pipeline: p,
            scenes,
            store,
        })
    }

    /// The catalog's runs by id.
    pub fn catalog(&self) -> Result<BTreeMap<String, RunEntry>> {
        Ok(self
            .store
            .runs()?
            .into_iter()
            .map(|e| (e.run.clone(), e))
            .collect())
    }

    /// What happens to each scene, given the store's catalog now.
    pub fn plan(&self) -> Result<Plan> {
        Ok(Plan::new(
            &self.catalog()?,
            &self.scenes,
            &self.pipeline.labels(),
        ))
    }

    /// Refuse before anything starts if a run to resume has a checkpoint of another engine
    /// build (the error names the run, the file and the field).
    pub fn check_resumable(&self, plan: &Plan) -> Result<()> {
        for (act, id) in &plan.actions {
            if matches!(act, SimAction::Resume) {
                simulate::check_resumable(&self.store, id)?;
            }
        }
        Ok(())
    }

    /// The directory of the pipeline's files in the store (scene files, Slurm scripts).
    pub fn pipeline_dir(&self) -> PathBuf {
        self.store
            .root()
            .join(".pipelines")
            .join(&self.pipeline.name)
    }

    /// [`Study::pipeline_dir`], created if missing.
    pub fn make_pipeline_dir(&self) -> Result<PathBuf> {
        let dir = self.pipeline_dir();
        std::fs::create_dir_all(&dir).map_err(io(&dir))?;
        Ok(dir)
    }

    /// The analysis set of `plan`, from the catalog now: the complete runs of the
    /// pipeline's sets that it analyses (its planned scenes and the runs appended to its
    /// sets), and those it no longer plans (left out, and said), each sorted by id.
    pub fn analysed_runs(&self, plan: &Plan) -> Result<(Vec<RunEntry>, Vec<RunEntry>)> {
        let labels = self.pipeline.labels();
        let planned: std::collections::BTreeSet<&str> =
            plan.actions.iter().map(|(_, id)| id.as_str()).collect();
        let mut in_sets: Vec<RunEntry> = self
            .store
            .runs()?
            .into_iter()
            .filter(|e| {
                e.status == crate::store::RunStatus::Complete
                    && e.param_set.as_ref().is_some_and(|l| labels.contains(l))
            })
            .collect();
        in_sets.sort_by(|a, b| a.run.cmp(&b.run));
        Ok(in_sets
            .into_iter()
            .partition(|e| plan::in_analysis(e, &planned)))
    }

    /// Run the plan: its simulations through `exec`, then (unless they were submitted
    /// elsewhere) the shares, the analysis stages and the report, with progress on `obs`.
    pub fn run(
        &self,
        plan: &Plan,
        exec: &mut dyn Executor,
        opts: &RunOptions,
        obs: &mut dyn Observer,
    ) -> Result<Outcome> {
        let tasks: Vec<SimTask> = plan
            .to_simulate()
            .into_iter()
            .map(|(i, fresh)| SimTask {
                index: i,
                run: plan.actions[i].1.clone(),
                fresh,
            })
            .collect();
        let failed = match exec.execute(self, &tasks, obs) {
            Ok(Executed::Finished { failed }) => failed,
            Ok(Executed::Submitted(s)) => return Ok(Outcome::Submitted(s)),
            Err(e) => {
                obs.finish();
                return Err(e);
            }
        };
        let r = analysis::analyse(self, plan, failed, tasks.len(), opts, obs);
        obs.finish();
        r.map(|s| Outcome::Done(Box::new(s)))
    }
}

/// Write the scene file of `scene` as run `run` into `dir` (atomically): its path and text.
fn write_scene(dir: &Path, scene: &PlannedScene, run: &str) -> Result<(PathBuf, String)> {
    let file = dir.join(format!("{run}.toml"));
    let text = scene.text();
    crate::store::atomic::write_atomic(&file, text.as_bytes())?;
    Ok((file, text))
}

/// One simulation to run: scene `index` of the study, as run `run`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SimTask {
    /// Index into [`Study::scenes`] and [`Plan::actions`].
    pub index: usize,
    /// Its run id.
    pub run: String,
    /// A new simulation (`true`) or a resume from its checkpoint.
    pub fresh: bool,
}

/// What an executor did with the simulations.
#[derive(Debug)]
pub enum Executed {
    /// All ran here. `failed`: the tasks whose run the engine marked failed
    /// (index into the scenes, reason); the others are complete.
    Finished {
        /// `(scene index, reason)` of the runs marked failed.
        failed: Vec<(usize, String)>,
    },
    /// Handed to a scheduler, which also runs the analysis.
    Submitted(Submission),
}

/// Where a study's simulations run.
pub trait Executor {
    /// Run (or submit) `tasks` of `study`, reporting on `obs`. A run the engine marks
    /// failed is returned in [`Executed::Finished`]; any other failure (a crash, a kill)
    /// is an error, leaving the run resumable.
    fn execute(
        &mut self,
        study: &Study,
        tasks: &[SimTask],
        obs: &mut dyn Observer,
    ) -> Result<Executed>;
}

/// The simulation stage's fraction done: each task's fraction of its simulated time,
/// weighted by its scene's `N (t_eq + t_prod)`.
#[derive(Debug, Clone)]
pub struct StageFraction {
    weight: Vec<f64>,
    total: f64,
    done: Vec<f64>,
}

impl StageFraction {
    /// Nothing done yet of `tasks` of `study`.
    pub fn new(study: &Study, tasks: &[SimTask]) -> StageFraction {
        let weight: Vec<f64> = tasks
            .iter()
            .map(|t| {
                let sc = &study.scenes[t.index].scene;
                (sc.system.n as f64 * (sc.run.equilibration + sc.run.production)).max(1e-300)
            })
            .collect();
        StageFraction {
            total: weight.iter().sum(),
            done: vec![0.0; weight.len()],
            weight,
        }
    }

    /// Task `slot` is at fraction `f` of its run.
    pub fn set(&mut self, slot: usize, f: f64) {
        self.done[slot] = f.clamp(0.0, 1.0);
    }

    /// The stage's fraction, in [0, 1].
    pub fn value(&self) -> f64 {
        let done: f64 = self.done.iter().zip(&self.weight).map(|(f, w)| f * w).sum();
        if self.total > 0.0 {
            done / self.total
        } else {
            1.0
        }
    }
}
