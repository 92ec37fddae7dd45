//! The in-process executor: each simulation runs on a thread of this process
//! ([`super::simulate`]), up to `jobs` at once, with no `frostbed` binary needed. It is
//! what a library user (another program, `examples/study.rs`) runs a study with. The
//! rows are those of a `frostbed simulate` child: the same engine, seed and sink.
//!
//! Progress and notes travel to the calling thread, which alone talks to the observer. A
//! run the engine marks failed is returned, as by the local executor; any other error
//! stops the study once the running simulations have ended (they stay resumable).

use std::path::Path;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::mpsc;

use super::observer::{Observer, SimStatus};
use super::simulate;
use super::{write_scene, Executed, Executor, Result, SimTask, StageFraction, Study, StudyError};
use crate::store::RunStatus;

/// Simulations on threads of this process, `jobs` at once.
#[derive(Debug, Clone)]
pub struct ThreadExecutor {
    /// Simulations at once (at least 1).
    pub jobs: usize,
}

enum Msg {
    Started(usize, String),
    Note(String),
    At(usize, SimStatus),
    Done(usize, usize, Result<()>),
}

/// Run one task: its scene file written (as the local executor does), started or resumed,
/// simulated to its end.
fn run_task(
    study: &Study,
    dir: &Path,
    task: &SimTask,
    slot: usize,
    tx: &mpsc::Sender<Msg>,
) -> Result<()> {
    let store = &study.store;
    let prepared = if task.fresh {
        let s = &study.scenes[task.index];
        let (file, text) = write_scene(dir, s, &task.run)?;
        simulate::start(store, &file, &text, Some(&task.run), Some(&s.set))?
    } else {
        simulate::resume(store, &task.run)?
    };
    for n in &prepared.notes {
        let _ = tx.send(Msg::Note(n.clone()));
    }
    let mut on_progress = |p: &simulate::RunProgress| {
        let s = SimStatus {
            t: p.t,
            t_end: p.t_end,
            events_per_s: Some(p.events_per_s()),
        };
        let _ = tx.send(Msg::At(slot, s));
        Ok(())
    };
    let e = simulate::simulate(store, prepared, &mut on_progress)?;
    let _ = tx.send(Msg::Note(simulate::done_line(&e)));
    Ok(())
}

impl Executor for ThreadExecutor {
    fn execute(
        &mut self,
        study: &Study,
        tasks: &[SimTask],
        obs: &mut dyn Observer,
    ) -> Result<Executed> {
        let n = tasks.len();
        let dir = study.make_pipeline_dir()?;
        obs.begin(1, "simulate", n, "scenes");
        let mut frac = StageFraction::new(study, tasks);
        let next = AtomicUsize::new(0);
        let (tx, rx) = mpsc::channel::<Msg>();
        let mut failed = Vec::new();
        let mut error: Option<StudyError> = None;
        std::thread::scope(|scope| {
            for _ in 0..self.jobs.max(1).min(n) {
                let (tx, next, dir) = (tx.clone(), &next, &dir);
                scope.spawn(move || loop {
                    let slot = next.fetch_add(1, Ordering::SeqCst);
                    let Some(task) = tasks.get(slot) else { break };
                    let _ = tx.send(Msg::Started(slot, task.run.clone()));
                    let r = run_task(study, dir, task, slot, &tx);
                    let stop = r.is_err();
                    let _ = tx.send(Msg::Done(slot, task.index, r));
                    if stop {
                        // No new simulation after a failure.
                        next.store(tasks.len(), Ordering::SeqCst);
                    }
                });
            }
            drop(tx);
            let mut finished = 0;
            for msg in rx {
                match msg {
                    Msg::Started(slot, run) => {
                        obs.starting(slot + 1, &run);
                        obs.sim_started(slot, &run);
                    }
                    Msg::Note(l) => obs.note(&l),
                    Msg::At(slot, s) => {
                        frac.set(slot, s.fraction());
                        obs.sim_progress(slot, &s);
                    }
                    Msg::Done(slot, index, r) => {
                        frac.set(slot, 1.0);
                        finished += 1;
                        obs.sim_finished(slot, r.is_ok());
                        if let Err(e) = r {
                            match study.store.run(&tasks[slot].run) {
                                Ok(entry) if entry.status == RunStatus::Failed => {
                                    failed.push((index, entry.failure.unwrap_or_default()))
                                }
                                _ => {
                                    error.get_or_insert(e);
                                }
                            }
                        }
                    }
                }
                obs.fraction(finished, frac.value());
            }
        });
        if let Some(e) = error {
            return Err(e);
        }
        obs.fraction(n, 1.0);
        Ok(Executed::Finished { failed })
    }
}
