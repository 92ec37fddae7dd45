//! The local executor: each simulation is a `frostbed simulate` child process on this
//! machine, up to `jobs` at once. Each child reports its progress on stderr
//! (`--progress-lines`, [`super::observer::parse_report`]); any other line it writes is
//! passed on as a note. A run the child marked failed (catalog status `failed`) stops the
//! same way every time: it is returned, and the other scenes go on. Any other exit (a
//! crash, a kill, a full disk) stops the study, the other children are killed and the
//! run stays resumable from its checkpoint.

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::mpsc;
use std::time::Duration;

use super::observer::{parse_report, Observer, SimStatus};
use super::{
    write_scene, Context, Executed, Executor, Result, SimTask, StageFraction, Study, StudyError,
};
use crate::store::{RunStatus, Store};

/// `frostbed simulate` child processes, `jobs` at once.
#[derive(Debug, Clone)]
pub struct LocalExecutor {
    /// The `frostbed` executable the children run.
    pub exe: PathBuf,
    /// Simulations at once (at least 1).
    pub jobs: usize,
}

impl LocalExecutor {
    /// Children of `exe`, `jobs` at once (`None`: the number of cores).
    pub fn new(exe: PathBuf, jobs: Option<usize>) -> LocalExecutor {
        let jobs = jobs
            .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()))
            .max(1);
        LocalExecutor { exe, jobs }
    }
}

/// What a simulation child says on stderr: a progress report, or any other line.
enum ChildMsg {
    At(SimStatus),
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
    let mut child = c.spawn().ctx(|| "starting `frostbed simulate`")?;
    if let Some(err) = child.stderr.take() {
        let tx = tx.clone();
        std::thread::spawn(move || {
            for line in BufReader::new(err).lines().map_while(Result::ok) {
                let msg = match parse_report(&line) {
                    Some(s) => ChildMsg::At(s),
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

impl Executor for LocalExecutor {
    fn execute(
        &mut self,
        study: &Study,
        tasks: &[SimTask],
        obs: &mut dyn Observer,
    ) -> Result<Executed> {
        let store = &study.store;
        let scene_dir = study.make_pipeline_dir()?;
        let n_sims = tasks.len();
        obs.begin(1, "simulate", n_sims, "scenes");
        let mut frac = StageFraction::new(study, tasks);
        let (tx, rx) = mpsc::channel::<(usize, ChildMsg)>();
        let mut running: Vec<(usize, &SimTask, Child)> = Vec::new();
        let mut queue = tasks.iter().enumerate();
        let mut finished = 0;
        // Scenes whose simulation failed in this run: (index, reason).
        let mut failed: Vec<(usize, String)> = Vec::new();
        loop {
            while running.len() < self.jobs {
                let Some((slot, task)) = queue.next() else {
                    break;
                };
                let s = &study.scenes[task.index];
                let file = match task.fresh {
                    true => Some(write_scene(&scene_dir, s, &task.run)?.0),
                    false => None,
                };
                obs.starting(slot + 1, &task.run);
                obs.sim_started(slot, &task.run);
                let child = spawn(
                    &self.exe,
                    store,
                    file.as_deref(),
                    &task.run,
                    &s.set,
                    slot,
                    &tx,
                )?;
                running.push((slot, task, child));
            }
            if running.is_empty() {
                break;
            }
            // Progress reports and other lines from the children, then who has finished.
            let mut failure = None;
            if let Ok(first) = rx.recv_timeout(Duration::from_millis(100)) {
                for (slot, msg) in std::iter::once(first).chain(rx.try_iter()) {
                    match msg {
                        ChildMsg::At(s) => {
                            frac.set(slot, s.fraction());
                            obs.sim_progress(slot, &s);
                        }
                        ChildMsg::Line(l) => obs.note(&l),
                    }
                }
            }
            let mut k = 0;
            while k < running.len() {
                let status = running[k]
                    .2
                    .try_wait()
                    .ctx(|| "waiting for `frostbed simulate`")?;
                let Some(status) = status else {
                    k += 1;
                    continue;
                };
                let (slot, task, _) = running.remove(k);
                frac.set(slot, 1.0);
                finished += 1;
                obs.sim_finished(slot, status.success());
                if !status.success() {
                    // A run the child marked failed stops the same way every time: said,
                    // counted, and the other scenes go on. Any other exit (a crash, a
                    // kill, a full disk) stops the pipeline for a resume.
                    match store.run(&task.run) {
                        Ok(e) if e.status == RunStatus::Failed => {
                            failed.push((task.index, e.failure.unwrap_or_default()));
                        }
                        _ => {
                            failure = Some((&task.run, status));
                            break;
                        }
                    }
                }
            }
            if let Some((run, status)) = failure {
                for (_, _, mut c) in running {
                    let _ = c.kill();
                }
                // The failed child's last words (its error) before ours.
                std::thread::sleep(Duration::from_millis(200));
                for (_, msg) in rx.try_iter() {
                    if let ChildMsg::Line(l) = msg {
                        obs.note(&l);
                    }
                }
                return Err(StudyError::Refused(format!(
                    "simulation of {run} failed ({status}); its checkpoint is kept, run again to resume"
                )));
            }
            obs.fraction(finished, frac.value());
        }
        obs.fraction(n_sims, 1.0);
        Ok(Executed::Finished { failed })
    }
}
