//! The seeds' simulations: child `frostbed simulate` processes, at most `jobs` at once,
//! each timed from its start to its exit and the time kept beside its scene.

use std::path::{Path, PathBuf};
use std::time::Instant;

use super::{ConvergenceError, ConvergenceStudy, Result};
use crate::store::{RunStatus, Store};

/// The file of a run's wall time in the study directory `dir`.
fn wall_file(dir: &Path, id: &str) -> PathBuf {
    dir.join(format!("{id}.wall.json"))
}

/// The wall time (s) recorded for run `id`, if any and positive.
fn wall(dir: &Path, id: &str) -> Option<f64> {
    let text = std::fs::read_to_string(wall_file(dir, id)).ok()?;
    let v: serde_json::Value = serde_json::from_str(&text).ok()?;
    v["wall_s"].as_f64().filter(|w| w.is_finite() && *w > 0.0)
}

/// Simulate each `(run id, scene file)` of `pending` into `store` with the `frostbed`
/// executable `exe`, at most `jobs` at once, and write each child's own wall time, from
/// its start to its exit (`jobs` of them share the cores), beside its scene in `dir`, so
/// that a later study of the same runs has it too.
fn simulate_pending(
    (exe, store, jobs): (&Path, &Store, usize),
    dir: &Path,
    pending: Vec<(String, PathBuf)>,
    note: &mut dyn FnMut(&str),
) -> Result<()> {
    // At most `jobs` children at once; a new one starts as soon as one exits.
    let mut children = Vec::new();
    let mut pending = pending.into_iter();
    loop {
        while children.len() < jobs.max(1) {
            let Some((id, f)) = pending.next() else { break };
            note(&format!("study: simulate {id}"));
            let child = std::process::Command::new(exe)
                .arg("simulate")
                .arg(&f)
                .args(["--run", &id, "--quiet", "--store"])
                .arg(store.root())
                .stdout(std::process::Stdio::null())
                .spawn()?;
            children.push((id, child, Instant::now()));
        }
        if children.is_empty() {
            return Ok(());
        }
        std::thread::sleep(std::time::Duration::from_millis(10));
        let mut k = 0;
        while k < children.len() {
            let Some(status) = children[k].1.try_wait()? else {
                k += 1;
                continue;
            };
            let (id, _, t0) = children.swap_remove(k);
            if !status.success() {
                return Err(ConvergenceError::Simulation(format!(
                    "the simulation of {id} failed ({status})"
                )));
            }
            let w = serde_json::json!({"wall_s": t0.elapsed().as_secs_f64(), "jobs": jobs});
            let path = wall_file(dir, &id);
            std::fs::write(&path, w.to_string())
                .map_err(|source| ConvergenceError::Write { path, source })?;
        }
    }
}

impl ConvergenceStudy {
    /// The runs of the seeds, by id, and the wall times (s) recorded for them.
    pub(super) fn simulate(
        &self,
        store: &Store,
        exe: &Path,
        jobs: usize,
        note: &mut dyn FnMut(&str),
    ) -> Result<(Vec<String>, Vec<f64>)> {
        let dir = store.root().join(".study");
        std::fs::create_dir_all(&dir).map_err(|source| ConvergenceError::Write {
            path: dir.clone(),
            source,
        })?;
        let base: toml::Table = toml::from_str(&self.text)?;
        let stem = self
            .scene
            .name
            .clone()
            .unwrap_or_else(|| "scene".into())
            .replace(|c: char| !c.is_ascii_alphanumeric() && c != '-', "-");
        // Simulate the seeds (reuse complete runs).
        let mut ids = Vec::new();
        let mut pending: Vec<(String, PathBuf)> = Vec::new();
        for k in 0..self.seeds {
            let seed = self.scene.seed.wrapping_add(1000 + k);
            let id = format!("study-{stem}-seed{seed}");
            let mut t = base.clone();
            t.insert("seed".into(), toml::Value::Integer(seed as i64));
            let f = dir.join(format!("{id}.toml"));
            std::fs::write(&f, toml::to_string(&t)?)?;
            ids.push(id.clone());
            match store.run(&id) {
                Ok(e) if e.status == RunStatus::Complete => {}
                Ok(_) => return Err(ConvergenceError::Simulation(format!("run {id} exists but is not complete; resume it with `frostbed simulate --resume {id}`"))),
                Err(_) => pending.push((id, f)),
            }
        }
        simulate_pending((exe, store, jobs), &dir, pending, note)?;
        let walls = ids.iter().filter_map(|id| wall(&dir, id)).collect();
        Ok((ids, walls))
    }
}
