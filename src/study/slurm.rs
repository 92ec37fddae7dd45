//! The Slurm executor (`frostbed run PIPELINE --executor slurm`): the missing simulations as Slurm job arrays
//! (as few as the cluster's `MaxArraySize` allows, [`array_chunks`]), then one analysis
//! job that waits for all of them (`--dependency=afterok:A0:A1:…`) and runs the
//! rest of the pipeline with the local executor (which then only shares, bins, fits,
//! counts, regresses and reports). `--emit DIR` writes the scripts without submitting.
//! `--status` shows each scene as done, running, pending, failed or not submitted,
//! across all the arrays.
//!
//! Slurm refuses an array whose task index reaches `MaxArraySize` (default 1001; see
//! `man slurm.conf`, MaxArraySize), so array `k` runs tasks `0..len_k` and adds its
//! offset to find its line of `tasks.tsv`.
//!
//! Every task writes its own run into the shared store (one catalog file per run,
//! atomic renames: no lock, see `docs/pipelines.md` for NFS). A task whose run is
//! already complete exits at once; one whose run was killed (`running`) resumes from
//! its checkpoint. Running the same command again submits only what is missing or failed.

use std::collections::BTreeMap;
use std::ops::Range;
use std::path::{Path, PathBuf};
use std::process::Command;

use serde_json::{json, Value};

use super::observer::Observer;
use super::{io, write_scene, Context, Executed, Executor, Result, SimTask, Study, StudyError};
use crate::pipeline::{Pipeline, PlannedScene};
use crate::store::{RunStatus, Store};
use crate::table::Table;

/// Slurm options of a submission.
#[derive(Debug, Clone, Default)]
pub struct SlurmOptions {
    /// Slurm partition (sbatch --partition).
    pub partition: Option<String>,
    /// Time limit per task (sbatch --time), e.g. 01:00:00.
    pub time: Option<String>,
    /// Any other sbatch arguments, split on whitespace.
    pub extra: Option<String>,
    /// Tasks per job array at most [default: MaxArraySize of `scontrol show config`, else 1001].
    pub max_array: Option<usize>,
    /// Write the sbatch scripts here and do not submit them.
    pub emit: Option<PathBuf>,
}

/// Slurm job arrays for the simulations, then an analysis job: what `run --executor slurm`
/// submits ([`Executor::execute`] returns [`Executed::Submitted`]).
#[derive(Debug, Clone)]
pub struct SlurmExecutor {
    /// The sbatch options.
    pub opts: SlurmOptions,
    /// The `frostbed` executable the jobs run.
    pub exe: PathBuf,
    /// The report directory the analysis job writes (`None`: `--no-report`).
    pub report: Option<PathBuf>,
}

/// What a submission (or `--emit`) did, as key/value pairs for the CLI to print.
#[derive(Debug, Clone)]
pub struct Submission {
    /// E.g. `array_jobs`, `analysis_job`, `tasks`, `max_array`; or `emitted` and `submit`.
    pub fields: Vec<(&'static str, Value)>,
}

impl Executor for SlurmExecutor {
    fn execute(
        &mut self,
        study: &Study,
        tasks: &[SimTask],
        obs: &mut dyn Observer,
    ) -> Result<Executed> {
        let todo: Vec<(&PlannedScene, String)> = tasks
            .iter()
            .map(|t| (&study.scenes[t.index], t.run.clone()))
            .collect();
        submit(self, study, &todo, obs).map(Executed::Submitted)
    }
}

/// Slurm's default `MaxArraySize`.
pub const DEFAULT_MAX_ARRAY: usize = 1001;

/// `MaxArraySize` from the text of `scontrol show config` (a line `MaxArraySize = N`).
pub fn parse_max_array_size(config: &str) -> Option<usize> {
    config.lines().find_map(|l| {
        let (k, v) = l.split_once('=')?;
        (k.trim() == "MaxArraySize")
            .then(|| v.trim().parse().ok())
            .flatten()
    })
}

/// Tasks per array: `--slurm-max-array`, else the cluster's `MaxArraySize`, else
/// [`DEFAULT_MAX_ARRAY`]; and where the figure came from.
fn max_array(s: &SlurmOptions) -> Result<(usize, &'static str)> {
    if let Some(n) = s.max_array {
        return Ok((n, "--slurm-max-array"));
    }
    let config = Command::new("scontrol")
        .args(["show", "config"])
        .output()
        .ok()
        .filter(|o| o.status.success())
        .and_then(|o| parse_max_array_size(&String::from_utf8_lossy(&o.stdout)));
    match config {
        Some(0) => Err(StudyError::Refused(
            "scontrol show config: MaxArraySize = 0, job arrays are disabled on this cluster"
                .into(),
        )),
        Some(n) => Ok((n, "MaxArraySize of scontrol show config")),
        None => Ok((DEFAULT_MAX_ARRAY, "Slurm's default MaxArraySize")),
    }
}

/// The arrays of `tasks` tasks, at most `max` each (`max` >= 1): consecutive ranges of
/// task numbers, all full but the last.
pub fn array_chunks(tasks: usize, max: usize) -> Vec<Range<usize>> {
    let max = max.max(1);
    (0..tasks.div_ceil(max))
        .map(|k| k * max..((k + 1) * max).min(tasks))
        .collect()
}

/// The sbatch script of array `k` of `n` (`sim.sbatch` when there is one).
fn sim_script_name(k: usize, n: usize) -> String {
    if n == 1 {
        "sim.sbatch".into()
    } else {
        format!("sim-{k}.sbatch")
    }
}

fn sbatch_header(s: &SlurmOptions, name: &str, log: &Path) -> String {
    let mut h = format!(
        "#!/bin/bash\n#SBATCH --job-name={name}\n#SBATCH --output={}\n",
        log.display()
    );
    if let Some(p) = &s.partition {
        h += &format!("#SBATCH --partition={p}\n");
    }
    if let Some(t) = &s.time {
        h += &format!("#SBATCH --time={t}\n");
    }
    for x in s.extra.iter().flat_map(|e| e.split_whitespace()) {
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

/// Submit (or emit) the arrays of missing simulations `todo` and the analysis job.
fn submit(
    x: &SlurmExecutor,
    study: &Study,
    todo: &[(&PlannedScene, String)],
    obs: &mut dyn Observer,
) -> Result<Submission> {
    let (s, p, store) = (&x.opts, &study.pipeline, &study.store);
    let exe = &x.exe;
    let dir = match &s.emit {
        Some(d) => d.clone(),
        None => slurm_dir(store, p),
    };
    std::fs::create_dir_all(&dir).map_err(io(&dir))?;
    // Absolute, so the scripts work from any directory they are submitted from; and
    // without whitespace, which an `#SBATCH --output=` line cannot hold.
    let dir = std::fs::canonicalize(&dir).map_err(io(&dir))?;
    if dir.display().to_string().chars().any(char::is_whitespace) {
        return Err(StudyError::Refused(format!(
            "{}: the Slurm log paths (#SBATCH --output) cannot contain whitespace; {}",
            dir.display(),
            if s.emit.is_some() {
                "give --emit a directory without it"
            } else {
                "use a --store path without it, or --emit DIR"
            }
        )));
    }
    let scenes_dir = study.make_pipeline_dir()?;
    let root = std::fs::canonicalize(store.root()).map_err(io(store.root()))?;
    let pipe = std::fs::canonicalize(&study.pipeline_path).map_err(io(&study.pipeline_path))?;
    let mut tasks = String::new();
    for (sc, id) in todo {
        let f = write_scene(&scenes_dir, sc, id)?.0;
        tasks += &format!(
            "{id}\t{}\t{}\n",
            sc.set,
            std::fs::canonicalize(&f).map_err(io(&f))?.display()
        );
    }
    let tasks_file = dir.join("tasks.tsv");
    std::fs::write(&tasks_file, &tasks).map_err(io(&tasks_file))?;
    let (max, max_from) = max_array(s)?;
    let chunks = array_chunks(todo.len(), max);
    // Scripts of an earlier submission with more arrays must not be mistaken for these.
    if let Ok(rd) = std::fs::read_dir(&dir) {
        for e in rd.flatten() {
            let name = e.file_name().to_string_lossy().into_owned();
            if name.starts_with("sim") && name.ends_with(".sbatch") {
                std::fs::remove_file(e.path()).map_err(io(&e.path()))?;
            }
        }
    }
    let tasks_path = std::fs::canonicalize(&tasks_file).map_err(io(&tasks_file))?;
    // One script per array (at least one, as before: `sim.sbatch` with no `--array` when
    // nothing is left, never submitted).
    let mut sims = Vec::new();
    for (k, r) in chunks
        .iter()
        .cloned()
        .chain(chunks.is_empty().then_some(0..0))
        .enumerate()
    {
        let path = dir.join(sim_script_name(k, chunks.len().max(1)));
        let script = sim_script(s, p, &dir, exe, &root, &tasks_path, &r);
        std::fs::write(&path, script).map_err(io(&path))?;
        sims.push(path);
    }
    let mut ana = sbatch_header(
        s,
        &format!("frostbed-{}-analysis", p.name),
        &dir.join("analysis-%j.out"),
    );
    let report_args = match &x.report {
        Some(r) => format!(
            "--report-dir {}",
            quote(&std::path::absolute(r).map_err(io(r))?)
        ),
        None => "--no-report".into(),
    };
    ana += &format!(
        "# After every simulation task succeeded: share, bin, fit, frozen, regress, report.\n{} run {} --store {} --executor local --jobs 1 {report_args}\n",
        quote(exe),
        quote(&pipe),
        quote(&root),
    );
    let ana_path = dir.join("analysis.sbatch");
    std::fs::write(&ana_path, &ana).map_err(io(&ana_path))?;
    if s.emit.is_some() {
        // `A0=$(sbatch --parsable sim-0) && … && sbatch --dependency=afterok:$A0:… analysis`
        let vars: Vec<String> = (0..chunks.len())
            .map(|k| {
                if chunks.len() == 1 {
                    "A".to_string()
                } else {
                    format!("A{k}")
                }
            })
            .collect();
        let mut line: Vec<String> = vars
            .iter()
            .zip(&sims)
            .map(|(v, f)| format!("{v}=$(sbatch --parsable {})", quote(f)))
            .collect();
        line.push(if chunks.is_empty() {
            // Nothing to simulate: the analysis alone.
            format!("sbatch {}", quote(&ana_path))
        } else {
            let deps: Vec<String> = vars.iter().map(|v| format!("${v}")).collect();
            format!(
                "sbatch --dependency=afterok:{} {}",
                deps.join(":"),
                quote(&ana_path)
            )
        });
        return Ok(Submission {
            fields: vec![
                ("emitted", Value::from(dir.display().to_string())),
                ("tasks", Value::from(todo.len())),
                ("arrays", Value::from(chunks.len())),
                ("max_array", Value::from(max)),
                ("max_array_from", Value::from(max_from)),
                ("submit", Value::from(line.join(" && "))),
            ],
        });
    }
    let sbatch = |args: &[&str]| -> Result<String> {
        let out = Command::new("sbatch")
            .args(args)
            .output()
            .ctx(|| "running sbatch (is Slurm installed and on PATH?)")?;
        if !out.status.success() {
            return Err(StudyError::Refused(format!(
                "sbatch {args:?} failed: {}",
                String::from_utf8_lossy(&out.stderr)
            )));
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
            obs.note(&format!(
                "run: cancelling the earlier analysis job {old} (replaced by this submission)"
            ));
            let _ = Command::new("scancel").arg(&old).status();
        }
    }
    let mut arrays: Vec<String> = Vec::new();
    for f in sims.iter().take(chunks.len()) {
        match sbatch(&["--parsable", f.to_str().unwrap_or("")]) {
            Ok(id) => arrays.push(id),
            Err(e) => {
                // No analysis job would wait for the arrays already queued: cancel them.
                if !arrays.is_empty() {
                    let _ = Command::new("scancel").args(&arrays).status();
                }
                return Err(e).ctx(|| {
                    format!(
                        "submitting array {} of {} (the {} submitted before it were cancelled)",
                        arrays.len() + 1,
                        chunks.len(),
                        arrays.len()
                    )
                });
            }
        }
    }
    let dep = (!arrays.is_empty()).then(|| format!("--dependency=afterok:{}", arrays.join(":")));
    let mut args = vec!["--parsable"];
    if let Some(d) = &dep {
        args.push(d);
    }
    args.push(ana_path.to_str().unwrap_or(""));
    let analysis = match sbatch(&args) {
        Ok(a) => a,
        Err(e) => {
            if !arrays.is_empty() {
                let _ = Command::new("scancel").args(&arrays).status();
            }
            return Err(e).ctx(|| "submitting the analysis job (the arrays were cancelled)");
        }
    };
    let listed: Vec<Value> = arrays
        .iter()
        .zip(&chunks)
        .map(|(j, r)| json!({"job": j, "offset": r.start, "tasks": r.len()}))
        .collect();
    let jobs = json!({"array": arrays.first(), "arrays": listed, "analysis": analysis,
                      "tasks": todo.iter().map(|(_, id)| id.clone()).collect::<Vec<_>>()});
    crate::store::atomic::write_atomic(&dir.join("jobs.json"), jobs.to_string().as_bytes())?;
    Ok(Submission {
        fields: vec![
            ("pipeline", Value::from(p.name.clone())),
            (
                "array_job",
                arrays
                    .first()
                    .map_or(Value::Null, |j| Value::from(j.clone())),
            ),
            ("array_jobs", Value::from(arrays.clone())),
            ("analysis_job", Value::from(analysis)),
            ("tasks", Value::from(todo.len())),
            ("max_array", Value::from(max)),
            ("max_array_from", Value::from(max_from)),
        ],
    })
}

/// The sbatch script of the array running tasks `r` of `tasks.tsv`.
fn sim_script(
    s: &SlurmOptions,
    p: &Pipeline,
    dir: &Path,
    exe: &Path,
    root: &Path,
    tasks: &Path,
    r: &Range<usize>,
) -> String {
    let mut sim = sbatch_header(
        s,
        &format!("frostbed-{}-sim", p.name),
        &dir.join("sim-%A_%a.out"),
    );
    if !r.is_empty() {
        sim += &format!("#SBATCH --array=0-{}\n", r.len() - 1);
    }
    sim += &format!(
        r#"set -euo pipefail
# One task per missing simulation: line OFFSET+SLURM_ARRAY_TASK_ID+1 of tasks.tsv.
FB={exe}
STORE={root}
OFFSET={offset}
IFS=$'\t' read -r RUN SET SCENE < <(sed -n "$((OFFSET + SLURM_ARRAY_TASK_ID + 1))p" {tasks})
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
        exe = quote(exe),
        root = quote(root),
        offset = r.start,
        tasks = quote(tasks),
    );
    sim
}

/// The arrays of a submission's `jobs.json`: `(job id, offset of its task 0)` (one
/// array at offset 0 in a file written before arrays were split).
fn submitted_arrays(jobs: &Value) -> Vec<(String, usize)> {
    match jobs["arrays"].as_array() {
        Some(a) => a
            .iter()
            .filter_map(|x| {
                Some((
                    x["job"].as_str()?.to_string(),
                    x["offset"].as_u64()? as usize,
                ))
            })
            .collect(),
        None => jobs["array"]
            .as_str()
            .map(|j| vec![(j.to_string(), 0)])
            .unwrap_or_default(),
    }
}

/// `--status`: each scene as done, running (job id), pending, failed or not submitted,
/// with the submission's job ids.
pub fn status(study: &Study) -> Result<(Submission, Table)> {
    let (p, store, scenes) = (&study.pipeline, &study.store, &study.scenes);
    let runs = study.catalog()?;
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
    let arrays = submitted_arrays(&jobs);
    // squeue: "<job>_<task> <STATE>" for the arrays' live tasks, by task of `tasks`.
    let offsets: BTreeMap<&str, usize> = arrays.iter().map(|(j, o)| (j.as_str(), *o)).collect();
    let mut live: BTreeMap<usize, (String, String)> = Default::default();
    if !arrays.is_empty() {
        let ids: Vec<&str> = arrays.iter().map(|(j, _)| j.as_str()).collect();
        if let Ok(out) = Command::new("squeue")
            .args(["-h", "-r", "-j", &ids.join(","), "-o", "%i %T"])
            .output()
        {
            for line in String::from_utf8_lossy(&out.stdout).lines() {
                let mut it = line.split_whitespace();
                if let (Some(id), Some(state)) = (it.next(), it.next()) {
                    if let Some((job, idx)) = id.split_once('_') {
                        if let (Some(o), Ok(i)) = (offsets.get(job), idx.parse::<usize>()) {
                            live.insert(o + i, (id.to_string(), state.to_string()));
                        }
                    }
                }
            }
        }
    }
    let task_of: BTreeMap<String, usize> = tasks
        .iter()
        .enumerate()
        .map(|(i, id)| (id.clone(), i))
        .collect();
    // Scenes whose simulation is provided by another scene (identical in reduced units).
    let provided: std::collections::BTreeSet<&str> = scenes
        .iter()
        .filter(|sc| {
            let id = sc.run_id();
            task_of.contains_key(&id) || runs.contains_key(&id)
        })
        .map(|sc| sc.sim_hash.as_str())
        .collect();
    let mut t = Table::new(&["set", "scene", "run", "state", "slurm_job"]);
    for sc in scenes {
        let id = sc.run_id();
        let entry = runs.get(&id);
        let task = task_of.get(&id).copied();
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
    Ok((
        Submission {
            fields: vec![
                ("pipeline", Value::from(p.name.clone())),
                (
                    "array_job",
                    arrays
                        .first()
                        .map_or(Value::Null, |(j, _)| Value::from(j.clone())),
                ),
                (
                    "array_jobs",
                    Value::from(arrays.iter().map(|(j, _)| j.clone()).collect::<Vec<_>>()),
                ),
                ("analysis_job", jobs["analysis"].clone()),
            ],
        },
        t,
    ))
}

#[cfg(test)]
mod tests {
    use super::{array_chunks, parse_max_array_size};

    #[test]
    fn a_sweep_is_split_into_arrays_within_the_limit() {
        assert_eq!(array_chunks(12, 5), vec![0..5, 5..10, 10..12]);
        assert_eq!(array_chunks(10, 5), vec![0..5, 5..10]);
        assert_eq!(array_chunks(3, 1001), vec![0..3]);
        assert_eq!(array_chunks(0, 5), Vec::<std::ops::Range<usize>>::new());
        assert_eq!(array_chunks(2, 1), vec![0..1, 1..2]);
        // Every task once, in order, no array larger than the limit.
        for (n, max) in [(1, 1), (1001, 1001), (1002, 1001), (100_000, 1001), (7, 3)] {
            let c = array_chunks(n, max);
            assert!(
                c.iter().all(|r| !r.is_empty() && r.len() <= max),
                "{n} {max}"
            );
            let all: Vec<usize> = c.into_iter().flatten().collect();
            assert_eq!(all, (0..n).collect::<Vec<_>>());
        }
    }

    #[test]
    fn max_array_size_is_read_from_scontrol_show_config() {
        let text = "Configuration data as of 2026-12-23T21:00:00\n\
                    MailProg                = /bin/mail\n\
                    MaxArraySize            = 5\n\
                    MaxJobCount             = 10000\n";
        assert_eq!(parse_max_array_size(text), Some(5));
        assert_eq!(parse_max_array_size("MaxJobCount = 10000\n"), None);
        assert_eq!(parse_max_array_size("MaxArraySize = lots\n"), None);
    }
}
