//! `frostbed run PIPELINE --executor slurm`: the missing simulations as one Slurm job
//! array, then one analysis job that waits for it (`--dependency=afterok`) and runs the
//! rest of the pipeline with the local executor (which then only shares, bins, fits,
//! counts, regresses and reports). `--emit DIR` writes the scripts without submitting.
//! `--status` shows each scene as done, running, pending, failed or not submitted.
//!
//! Every task writes its own run into the shared store (one catalog file per run,
//! atomic renames: no lock, see `docs/pipelines.md` for NFS). A task whose run is
//! already complete exits at once; one whose run was killed (`running`) resumes from
//! its checkpoint. Running the same command again submits only what is missing or failed.

use std::path::{Path, PathBuf};
use std::process::Command;

use anyhow::{bail, Context, Result};
use frostbed::pipeline::{Pipeline, PlannedScene};
use frostbed::store::{RunStatus, Store};
use serde_json::{json, Value};

use super::output::{emit, Format, Table};

/// Slurm options of `run`.
#[derive(Debug, Clone, clap::Args)]
pub struct SlurmArgs {
    /// Slurm partition (sbatch --partition).
    #[arg(long)]
    pub slurm_partition: Option<String>,
    /// Time limit per task (sbatch --time), e.g. 01:00:00.
    #[arg(long)]
    pub slurm_time: Option<String>,
    /// Any other sbatch arguments, split on whitespace (e.g. "--mem=2G --qos=short").
    #[arg(long, allow_hyphen_values = true)]
    pub slurm_extra: Option<String>,
    /// Write the sbatch scripts here and do not submit them.
    #[arg(long, value_name = "DIR")]
    pub emit: Option<PathBuf>,
}

fn sbatch_header(s: &SlurmArgs, name: &str, log: &Path) -> String {
    let mut h = format!(
        "#!/bin/bash\n#SBATCH --job-name={name}\n#SBATCH --output={}\n",
        log.display()
    );
    if let Some(p) = &s.slurm_partition {
        h += &format!("#SBATCH --partition={p}\n");
    }
    if let Some(t) = &s.slurm_time {
        h += &format!("#SBATCH --time={t}\n");
    }
    for x in s.slurm_extra.iter().flat_map(|e| e.split_whitespace()) {
        h += &format!("#SBATCH {x}\n");
    }
    h
}

fn quote(p: &Path) -> String {
    format!("'{}'", p.display().to_string().replace('\'', "'\\''"))
}

/// The directory of a pipeline's Slurm files in the store.
pub fn slurm_dir(store: &Store, p: &Pipeline) -> PathBuf {
    store.root().join(".pipelines").join(&p.name).join("slurm")
}

/// Submit (or emit) the array of missing simulations and the analysis job.
///
/// `report`: the report directory the analysis job writes, or `None` for `--no-report`.
#[allow(clippy::too_many_arguments)] // the submission's whole configuration
pub fn submit(
    s: &SlurmArgs,
    pipeline_path: &Path,
    p: &Pipeline,
    store: &Store,
    todo: &[(&PlannedScene, String)],
    report: Option<&Path>,
    format: Format,
) -> Result<()> {
    let exe = std::env::current_exe()?;
    let dir = match &s.emit {
        Some(d) => d.clone(),
        None => slurm_dir(store, p),
    };
    std::fs::create_dir_all(&dir).with_context(|| format!("{}", dir.display()))?;
    // Absolute, so the scripts work from any directory they are submitted from; and
    // without whitespace, which an `#SBATCH --output=` line cannot hold.
    let dir = std::fs::canonicalize(&dir).with_context(|| format!("{}", dir.display()))?;
    if dir.display().to_string().chars().any(char::is_whitespace) {
        bail!(
            "{}: the Slurm log paths (#SBATCH --output) cannot contain whitespace; {}",
            dir.display(),
            if s.emit.is_some() {
                "give --emit a directory without it"
            } else {
                "use a --store path without it, or --emit DIR"
            }
        );
    }
    let scenes_dir = store.root().join(".pipelines").join(&p.name);
    std::fs::create_dir_all(&scenes_dir)?;
    let root = std::fs::canonicalize(store.root())?;
    let pipe = std::fs::canonicalize(pipeline_path)?;
    let mut tasks = String::new();
    for (sc, id) in todo {
        let f = scenes_dir.join(format!("{id}.toml"));
        frostbed::store::atomic::write_atomic(&f, sc.text.as_bytes())?;
        tasks += &format!(
            "{id}\t{}\t{}\n",
            sc.set,
            std::fs::canonicalize(&f)?.display()
        );
    }
    let tasks_file = dir.join("tasks.tsv");
    std::fs::write(&tasks_file, &tasks)?;
    let mut sim = sbatch_header(
        s,
        &format!("frostbed-{}-sim", p.name),
        &dir.join("sim-%A_%a.out"),
    );
    if !todo.is_empty() {
        sim += &format!("#SBATCH --array=0-{}\n", todo.len() - 1);
    }
    sim += &format!(
        r#"set -euo pipefail
# One task per missing simulation: line SLURM_ARRAY_TASK_ID+1 of tasks.tsv.
FB={exe}
STORE={root}
IFS=$'\t' read -r RUN SET SCENE < <(sed -n "$((SLURM_ARRAY_TASK_ID + 1))p" {tasks})
status() {{
  "$FB" runs show "$RUN" --store "$STORE" --format json 2>/dev/null | sed -n 's/.*"status": *"\([a-z]*\)".*/\1/p' | head -n 1 || true
}}
case "$(status)" in
  complete) echo "run $RUN is already complete"; exit 0 ;;
  failed)   echo "run $RUN failed earlier (catalog status failed): not simulated again"; exit 0 ;;
  running)  "$FB" simulate --resume "$RUN" --store "$STORE" --quiet && exit 0 ;;
  *)        "$FB" simulate "$SCENE" --run "$RUN" --param-set "$SET" --store "$STORE" --quiet && exit 0 ;;
esac
# A run the engine marked failed would stop the same way again: the task succeeds, so that
# the analysis runs (it leaves the run out and says so). Any other failure fails the task.
if [ "$(status)" = failed ]; then
  echo "run $RUN failed (catalog status failed): the analysis leaves it out"
  exit 0
fi
exit 1
"#,
        exe = quote(&exe),
        root = quote(&root),
        tasks = quote(&std::fs::canonicalize(&tasks_file)?),
    );
    let mut ana = sbatch_header(
        s,
        &format!("frostbed-{}-analysis", p.name),
        &dir.join("analysis-%j.out"),
    );
    let report_args = match report {
        Some(r) => format!("--report-dir {}", quote(&std::path::absolute(r)?)),
        None => "--no-report".into(),
    };
    ana += &format!(
        "# After every simulation task succeeded: share, bin, fit, frozen, regress, report.\n{} run {} --store {} --executor local --jobs 1 {report_args}\n",
        quote(&exe),
        quote(&pipe),
        quote(&root),
    );
    std::fs::write(dir.join("sim.sbatch"), &sim)?;
    std::fs::write(dir.join("analysis.sbatch"), &ana)?;
    if s.emit.is_some() {
        emit(
            format,
            &[
                ("emitted", Value::from(dir.display().to_string())),
                ("tasks", Value::from(todo.len())),
                (
                    "submit",
                    Value::from(if todo.is_empty() {
                        // Nothing to simulate: the analysis alone.
                        format!("sbatch {}", quote(&dir.join("analysis.sbatch")))
                    } else {
                        format!(
                            "A=$(sbatch --parsable {}) && sbatch --dependency=afterok:$A {}",
                            quote(&dir.join("sim.sbatch")),
                            quote(&dir.join("analysis.sbatch"))
                        )
                    }),
                ),
            ],
            None,
        );
        return Ok(());
    }
    let sbatch = |args: &[&str]| -> Result<String> {
        let out = Command::new("sbatch")
            .args(args)
            .output()
            .context("running sbatch (is Slurm installed and on PATH?)")?;
        if !out.status.success() {
            bail!(
                "sbatch {args:?} failed: {}",
                String::from_utf8_lossy(&out.stderr)
            );
        }
        Ok(String::from_utf8_lossy(&out.stdout)
            .trim()
            .split(';')
            .next()
            .unwrap_or("")
            .to_string())
    };
    // An analysis job of an earlier submission that is still queued waits on tasks that
    // failed or were cancelled (its dependency can never be satisfied): replace it.
    if let Some(old) = std::fs::read(dir.join("jobs.json"))
        .ok()
        .and_then(|b| serde_json::from_slice::<Value>(&b).ok())
        .and_then(|j| j["analysis"].as_str().map(String::from))
    {
        let queued = Command::new("squeue")
            .args(["-h", "-j", &old, "-o", "%T"])
            .output()
            .map(|o| !String::from_utf8_lossy(&o.stdout).trim().is_empty())
            .unwrap_or(false);
        if queued {
            diag!("run: cancelling the earlier analysis job {old} (replaced by this submission)");
            let _ = Command::new("scancel").arg(&old).status();
        }
    }
    let mut array = None;
    if !todo.is_empty() {
        array = Some(sbatch(&[
            "--parsable",
            dir.join("sim.sbatch").to_str().unwrap_or(""),
        ])?);
    }
    let dep = array.as_ref().map(|j| format!("--dependency=afterok:{j}"));
    let mut args = vec!["--parsable"];
    if let Some(d) = &dep {
        args.push(d);
    }
    let ana_path = dir.join("analysis.sbatch");
    args.push(ana_path.to_str().unwrap_or(""));
    let analysis = sbatch(&args)?;
    let jobs = json!({"array": array, "analysis": analysis,
                      "tasks": todo.iter().map(|(_, id)| id.clone()).collect::<Vec<_>>()});
    frostbed::store::atomic::write_atomic(&dir.join("jobs.json"), jobs.to_string().as_bytes())?;
    emit(
        format,
        &[
            ("pipeline", Value::from(p.name.clone())),
            ("array_job", array.map_or(Value::Null, Value::from)),
            ("analysis_job", Value::from(analysis)),
            ("tasks", Value::from(todo.len())),
        ],
        None,
    );
    Ok(())
}

/// `--status`: each scene as done, running (job id), pending, failed or not submitted.
pub fn status(p: &Pipeline, store: &Store, scenes: &[PlannedScene], format: Format) -> Result<()> {
    let runs = store.runs()?;
    let dir = slurm_dir(store, p);
    let jobs: Value = std::fs::read(dir.join("jobs.json"))
        .ok()
        .and_then(|b| serde_json::from_slice(&b).ok())
        .unwrap_or(Value::Null);
    let tasks: Vec<String> = jobs["tasks"]
        .as_array()
        .map(|a| {
            a.iter()
                .filter_map(|v| v.as_str().map(String::from))
                .collect()
        })
        .unwrap_or_default();
    let array = jobs["array"].as_str().map(String::from);
    // squeue: "<job>_<task> <STATE>" for the array's live tasks.
    let mut live: std::collections::BTreeMap<usize, (String, String)> = Default::default();
    if let Some(a) = &array {
        if let Ok(out) = Command::new("squeue")
            .args(["-h", "-r", "-j", a, "-o", "%i %T"])
            .output()
        {
            for line in String::from_utf8_lossy(&out.stdout).lines() {
                let mut it = line.split_whitespace();
                if let (Some(id), Some(state)) = (it.next(), it.next()) {
                    if let Some((_, idx)) = id.split_once('_') {
                        if let Ok(i) = idx.parse::<usize>() {
                            live.insert(i, (id.to_string(), state.to_string()));
                        }
                    }
                }
            }
        }
    }
    // Scenes whose simulation is provided by another scene (identical in reduced units).
    let provided: Vec<&str> = scenes
        .iter()
        .filter(|sc| {
            let id = sc.run_id();
            tasks.contains(&id) || runs.iter().any(|e| e.run == id)
        })
        .map(|sc| sc.sim_hash.as_str())
        .collect();
    let mut t = Table::new(&["set", "scene", "run", "state", "slurm_job"]);
    for sc in scenes {
        let id = sc.run_id();
        let entry = runs.iter().find(|e| e.run == id);
        let task = tasks.iter().position(|x| x == &id);
        let (state, job) = match (entry.map(|e| e.status), task.and_then(|i| live.get(&i))) {
            (Some(RunStatus::Complete), _) => ("done".to_string(), Value::Null),
            (Some(RunStatus::Failed), _) => (
                format!(
                    "failed: {}",
                    entry
                        .and_then(|e| e.failure.as_deref())
                        .unwrap_or("no reason recorded")
                ),
                Value::Null,
            ),
            (_, Some((j, st))) if st == "RUNNING" => ("running".into(), Value::from(j.clone())),
            (_, Some((j, _))) => ("pending".into(), Value::from(j.clone())),
            (_, None) if task.is_some() => ("failed".into(), Value::Null),
            (Some(RunStatus::Running), None) => ("failed".into(), Value::Null),
            (None, None) if provided.contains(&sc.sim_hash.as_str()) => {
                ("shared (linked by the analysis job)".into(), Value::Null)
            }
            (None, None) => ("not submitted".into(), Value::Null),
        };
        t.push(vec![
            Value::from(sc.set.clone()),
            Value::from(sc.label.clone()),
            Value::from(id),
            Value::from(state),
            job,
        ]);
    }
    emit(
        format,
        &[
            ("pipeline", Value::from(p.name.clone())),
            ("array_job", array.map_or(Value::Null, Value::from)),
            ("analysis_job", jobs["analysis"].clone()),
        ],
        Some(("scenes", &t)),
    );
    Ok(())
}
