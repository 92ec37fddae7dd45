//! `frostbed run` with a scene whose simulation fails for good (its clock stops: a floor
//! of restitution 0): the run is marked `failed`, the other scenes go on and are analysed,
//! a scene sharing the failed simulation fails with it, the report names it, and a second
//! `run` does not simulate it again but says so again.

use super::common::frostbed;
use super::pipeline::{write, BASE};

/// A pipeline of two sets identical in reduced units: the elastic point (floor restitution
/// 0, TC 0.01) stalls at t ≈ 0.0026; the driven run of set `a` (floor restitution 0.9)
/// completes.
const PIPE: &str = "name = \"pf\"\nbase = \"base.toml\"\n\
    [scene.boundary]\nfloor_restitution = 0.0\n[scene.particles]\ntc = 0.01\n\
    [[set]]\nlabel = \"a\"\nn = 200\nmu = 10\nmass = 1e-8\ngravity = 9.81\ndiameter = 2e-4\n\
    [[set]]\nlabel = \"b\"\nn = 200\nmu = 10\nmass = 4e-8\ngravity = 9.81\ndiameter = 2e-4\n\
    [sweep]\nt_over_tc = [0.9]\nseeds = [3]\n\
    driven = [{ sets = [\"a\"], restitution = 0.9, kick_interval = 0.1, kick_widths = [0.3] }]\n\
    [bin]\nblocks = 8\n[frozen]\nwindow = 20.0\n";

fn stage(j: &serde_json::Value, name: &str) -> (u64, u64, u64) {
    let r = j["stages"]
        .as_array()
        .unwrap()
        .iter()
        .find(|r| r["stage"] == name)
        .unwrap_or_else(|| panic!("no stage {name}: {j}"));
    let n = |k: &str| r[k].as_u64().unwrap();
    (n("computed"), n("up_to_date"), n("failed"))
}

/// A fresh directory holding [`PIPE`] and its base scene (production 100); the pipeline's
/// path.
fn pipeline_dir(tag: &str) -> (crate::store_support::TempDir, String) {
    let dir = crate::store_support::TempDir::new(tag);
    write(
        &dir.0,
        "base.toml",
        &BASE.replace("production = 400.0", "production = 100.0"),
    );
    let pipe = write(&dir.0, "pf.toml", PIPE);
    (dir, pipe)
}

fn query(store: &str, sql: &str) -> serde_json::Value {
    super::common::frostbed_json(&["query", sql, "--store", store, "--format", "json"])
}

#[test]
fn a_failed_simulation_is_left_out_and_not_simulated_again() {
    let (dir, pipe) = pipeline_dir("pipeline-failed");
    let store = dir.join("store");
    let st = store.to_str().unwrap();
    let rep = dir.join("report");
    let args = [
        "run",
        &pipe,
        "--store",
        st,
        "--report-dir",
        rep.to_str().unwrap(),
        "--jobs",
        "2",
        "--format",
        "json",
    ];
    let out = frostbed(&args);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    let j: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    // a's elastic point failed; b's shares it and fails with it; the driven run is done.
    assert_eq!(stage(&j, "simulate"), (1, 0, 2), "{j}");
    assert_eq!(j["failed"], 2, "{j}");
    assert!(
        err.contains("(set a, scene T0.90-s3) failed: the clock stopped"),
        "{err}"
    );
    assert!(
        err.contains("(set b, scene T0.90-s3) failed: it shares the simulation of a-T0.90-s3-"),
        "{err}"
    );
    let runs = query(st, "SELECT run, status FROM runs ORDER BY run");
    let status: Vec<(String, String)> = runs
        .as_array()
        .unwrap()
        .iter()
        .map(|r| {
            (
                r["run"].as_str().unwrap()[..10].to_string(),
                r["status"].as_str().unwrap().to_string(),
            )
        })
        .collect();
    assert_eq!(
        status,
        [
            ("a-T0.90-s3".to_string(), "failed".to_string()),
            ("a-driven-e".to_string(), "complete".to_string()),
        ],
        "{runs}"
    );
    // Only the complete run is analysed.
    let binned = query(st, "SELECT DISTINCT run FROM profiles");
    let binned = binned.as_array().unwrap();
    assert_eq!(binned.len(), 1, "{binned:?}");
    assert!(binned[0]["run"].as_str().unwrap().starts_with("a-driven-"));
    // The report names it: no table or figure would.
    let page = std::fs::read_to_string(rep.join("index.html")).unwrap();
    assert!(
        page.contains(
            "1 simulation(s) in the store failed and are in no table or figure: a-T0.90-s3-"
        ) && page.contains("(a): the clock stopped"),
        "the report's note"
    );

    // Again: nothing to do, nothing simulated, the failures said again.
    let out = frostbed(&args);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    let j: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(j["work_done"], 0, "{j}");
    assert_eq!(stage(&j, "simulate"), (0, 1, 2), "{j}");
    assert!(
        err.contains("failed (in an earlier run; it is not simulated again): the clock stopped"),
        "{err}"
    );
    assert!(err.contains("run: nothing to do"), "{err}");
}

/// The Slurm array task of a simulation that fails for good succeeds, saying so, so that
/// the analysis job (which waits for every task to succeed) runs and leaves it out. The
/// emitted scripts are run here with `bash`, as Slurm would run them.
#[test]
fn a_slurm_task_whose_run_failed_lets_the_analysis_run() {
    let (dir, pipe) = pipeline_dir("pipeline-failed-slurm");
    let store = dir.join("store");
    let emit = dir.join("emit");
    let j = super::common::frostbed_json(&[
        "run",
        &pipe,
        "--store",
        store.to_str().unwrap(),
        "--executor",
        "slurm",
        "--emit",
        emit.to_str().unwrap(),
        "--report-dir",
        dir.join("report").to_str().unwrap(),
        "--format",
        "json",
    ]);
    assert_eq!(j["tasks"].as_u64(), Some(2), "{j}");
    let tasks = std::fs::read_to_string(emit.join("tasks.tsv")).unwrap();
    let failing = tasks
        .lines()
        .position(|l| l.starts_with("a-T0.90-s3-"))
        .unwrap();
    let bash = |script: &str, task: usize| {
        let out = std::process::Command::new("bash")
            .arg(emit.join(script))
            .env("SLURM_ARRAY_TASK_ID", task.to_string())
            .output()
            .unwrap();
        let text = String::from_utf8_lossy(&out.stdout).to_string()
            + &String::from_utf8_lossy(&out.stderr);
        (out.status.success(), text)
    };
    for (task, want) in [
        (
            failing,
            "failed (catalog status failed): the analysis leaves it out",
        ),
        (1 - failing, ""),
        (
            failing,
            "failed earlier (catalog status failed): not simulated again",
        ),
    ] {
        let (ok, text) = bash("sim.sbatch", task);
        assert!(ok && text.contains(want), "task {task}: {text}");
    }
    let (ok, text) = bash("analysis.sbatch", 0);
    assert!(ok, "{text}");
    assert!(
        text.contains("(set b, scene T0.90-s3) failed: it shares the simulation of a-T0.90-s3-"),
        "{text}"
    );
    assert!(dir.join("report").join("index.html").exists());
}
