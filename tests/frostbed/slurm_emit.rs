//! `frostbed run --executor slurm --emit DIR` writes the sbatch scripts without submitting
//! (no Slurm needed): absolute, quoted paths in the printed command; the analysis job
//! writes the report where `--report-dir` says (or none with `--no-report`); with
//! nothing left to simulate, the command submits the analysis alone. A sweep larger than
//! `MaxArraySize` is split into arrays (against stand-ins for `sbatch`, `squeue` and
//! `scontrol`; `.ci/slurm-check.sh` does it against a real one-node Slurm).

use super::common::frostbed_json;
use super::pipeline::one_scene_pipeline;

#[test]
fn emitted_scripts_follow_the_run_options_and_what_is_left() {
    let dir = std::env::temp_dir().join(format!("frostbed-emit-{}", std::process::id()));
    let pipe = one_scene_pipeline(&dir, "production = 400.0");
    let st = dir.join("store");
    let (st, emit) = (st.to_str().unwrap(), dir.join("emit"));
    let rep = dir.join("my report");
    let args = |extra: &[&str]| {
        let mut a = vec!["run", pipe.as_str(), "--store", st, "--executor", "slurm"];
        a.extend(["--emit", emit.to_str().unwrap(), "--format", "json"]);
        a.extend(extra);
        a.iter().map(|s| s.to_string()).collect::<Vec<_>>()
    };
    let call = |a: Vec<String>| {
        let refs: Vec<&str> = a.iter().map(String::as_str).collect();
        frostbed_json(&refs)
    };
    let j = call(args(&["--report-dir", rep.to_str().unwrap()]));
    assert_eq!(j["tasks"].as_u64(), Some(1), "{j}");
    let abs = std::fs::canonicalize(&emit).unwrap();
    let submit = j["submit"].as_str().unwrap();
    assert!(
        submit.starts_with(&format!(
            "A=$(sbatch --parsable '{}/sim.sbatch')",
            abs.display()
        )),
        "{submit}"
    );
    let ana = std::fs::read_to_string(emit.join("analysis.sbatch")).unwrap();
    assert!(
        ana.contains(&format!("--report-dir '{}'", rep.display())),
        "{ana}"
    );
    let sim = std::fs::read_to_string(emit.join("sim.sbatch")).unwrap();
    assert!(
        sim.contains(&format!("#SBATCH --output={}/sim-", abs.display())),
        "{sim}"
    );
    let ana = {
        call(args(&["--no-report"]));
        std::fs::read_to_string(emit.join("analysis.sbatch")).unwrap()
    };
    assert!(
        ana.contains("--no-report") && !ana.contains("--report-dir"),
        "{ana}"
    );
    // Simulate the one scene here; then only the analysis is left to submit.
    let local = frostbed_json(&[
        "run",
        &pipe,
        "--store",
        st,
        "--no-report",
        "--format",
        "json",
    ]);
    assert_eq!(local["failed"].as_u64(), Some(0), "{local}");
    let j = call(args(&[]));
    assert_eq!(j["tasks"].as_u64(), Some(0), "{j}");
    assert_eq!(
        j["submit"].as_str().unwrap(),
        format!("sbatch '{}/analysis.sbatch'", abs.display())
    );
    std::fs::remove_dir_all(&dir).ok();
}

/// A stand-in for Slurm's commands in `dir`: `scontrol show config` says
/// `MaxArraySize = 5`; `sbatch` logs its arguments and answers job ids 1001, 1002, …;
/// `squeue -r` prints `dir/squeue.txt`; `scancel` logs its arguments.
fn fake_slurm(dir: &std::path::Path) -> String {
    use std::os::unix::fs::PermissionsExt;
    std::fs::create_dir_all(dir).unwrap();
    let d = dir.display();
    let scripts = [
        (
            "scontrol",
            "printf 'Configuration data as of now\\nMaxArraySize            = 5\\nMaxJobCount             = 10000\\n'\n".to_string(),
        ),
        (
            "sbatch",
            format!(
                "n=$(( $(cat {d}/n 2>/dev/null || echo 1000) + 1 ))\necho $n > {d}/n\necho \"$*\" >> {d}/sbatch.log\necho \"$n;frostbed\"\n"
            ),
        ),
        (
            "squeue",
            format!("case \" $* \" in *' -r '*) cat {d}/squeue.txt 2>/dev/null ;; esac\nexit 0\n"),
        ),
        ("scancel", format!("echo \"$*\" >> {d}/scancel.log\n")),
    ];
    for (name, body) in scripts {
        let p = dir.join(name);
        std::fs::write(&p, format!("#!/bin/sh\n{body}")).unwrap();
        std::fs::set_permissions(&p, std::fs::Permissions::from_mode(0o755)).unwrap();
    }
    format!(
        "{}:{}",
        dir.display(),
        std::env::var("PATH").unwrap_or_default()
    )
}

/// 12 scenes (one set, 4 temperatures, 3 seeds) with `MaxArraySize = 5`: three arrays of
/// 5, 5 and 2 tasks whose scripts pick each line of `tasks.tsv` once, an analysis job
/// after all three, and `--status` across them; `--slurm-max-array` overrides the limit.
#[test]
fn a_sweep_larger_than_max_array_size_is_split_into_arrays() {
    let dir = std::env::temp_dir().join(format!("frostbed-split-{}", std::process::id()));
    let one = super::pipeline::one_scene_pipeline(&dir, "production = 400.0");
    let text = std::fs::read_to_string(&one)
        .unwrap()
        .replace("t_over_tc = [0.9]", "t_over_tc = [0.6, 0.75, 0.9, 1.3]")
        .replace("seeds = [3]", "seeds = [3, 4, 5]");
    assert!(text.contains("seeds = [3, 4, 5]"), "{text}");
    let pipe = super::pipeline::write(&dir, "sweep.toml", &text);
    let path = fake_slurm(&dir.join("bin"));
    let st = dir.join("store");
    let st = st.to_str().unwrap();
    let call = |extra: &[&str]| {
        let mut c = std::process::Command::new(env!("CARGO_BIN_EXE_frostbed"));
        c.args(["run", &pipe, "--store", st, "--format", "json"])
            .args(extra)
            .env("PATH", &path);
        let o = c.output().unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        serde_json::from_slice::<serde_json::Value>(&o.stdout).unwrap()
    };
    let j = call(&["--executor", "slurm", "--no-report"]);
    assert_eq!(j["tasks"].as_u64(), Some(12), "{j}");
    assert_eq!(j["max_array"].as_u64(), Some(5), "{j}");
    assert_eq!(
        j["max_array_from"].as_str(),
        Some("MaxArraySize of scontrol show config")
    );
    assert_eq!(j["array_jobs"], serde_json::json!(["1001", "1002", "1003"]));
    assert_eq!(j["array_job"].as_str(), Some("1001"));
    assert_eq!(j["analysis_job"].as_str(), Some("1004"));
    let slurm = std::fs::canonicalize(st)
        .unwrap()
        .join(".pipelines/tiny/slurm");
    let log = std::fs::read_to_string(dir.join("bin/sbatch.log")).unwrap();
    let lines: Vec<&str> = log.lines().collect();
    assert_eq!(lines.len(), 4, "{log}");
    for (k, line) in lines.iter().take(3).enumerate() {
        assert!(line.ends_with(&format!("/sim-{k}.sbatch")), "{line}");
    }
    assert!(
        lines[3].contains("--dependency=afterok:1001:1002:1003 ")
            && lines[3].ends_with("/analysis.sbatch"),
        "{}",
        lines[3]
    );
    // Each array's indices stay below 5, and its tasks read their own lines of tasks.tsv.
    let tasks: Vec<String> = std::fs::read_to_string(slurm.join("tasks.tsv"))
        .unwrap()
        .lines()
        .map(|l| l.split('\t').next().unwrap().to_string())
        .collect();
    assert_eq!(tasks.len(), 12);
    let mut picked = Vec::new();
    for (k, n) in [(0, 5), (1, 5), (2, 2)] {
        let script = std::fs::read_to_string(slurm.join(format!("sim-{k}.sbatch"))).unwrap();
        assert!(
            script.contains(&format!("#SBATCH --array=0-{}\n", n - 1)),
            "{script}"
        );
        let select: Vec<&str> = script
            .lines()
            .filter(|l| l.starts_with("OFFSET=") || l.starts_with("IFS="))
            .collect();
        assert_eq!(select.len(), 2, "{script}");
        for i in 0..n {
            let o = std::process::Command::new("bash")
                .arg("-c")
                .arg(format!("{}\necho \"$RUN\"", select.join("\n")))
                .env("SLURM_ARRAY_TASK_ID", i.to_string())
                .output()
                .unwrap();
            assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
            picked.push(String::from_utf8_lossy(&o.stdout).trim().to_string());
        }
    }
    assert_eq!(
        picked, tasks,
        "the arrays' tasks do not cover tasks.tsv once each"
    );
    assert!(!slurm.join("sim.sbatch").exists());
    // --status: task 1 of the second array is task 6, task 0 of the third is task 10.
    std::fs::write(
        dir.join("bin/squeue.txt"),
        "1002_1 RUNNING\n1003_0 PENDING\n",
    )
    .unwrap();
    let s = call(&["--status"]);
    assert_eq!(s["array_jobs"], serde_json::json!(["1001", "1002", "1003"]));
    let rows = s["scenes"].as_array().unwrap();
    assert_eq!(rows.len(), 12);
    let row = |run: &str| rows.iter().find(|r| r["run"] == run).unwrap();
    assert_eq!(row(&tasks[6])["state"], "running");
    assert_eq!(row(&tasks[6])["slurm_job"], "1002_1");
    assert_eq!(row(&tasks[10])["state"], "pending");
    assert_eq!(row(&tasks[10])["slurm_job"], "1003_0");
    // The others were submitted and are neither queued nor complete.
    let failed = rows.iter().filter(|r| r["state"] == "failed").count();
    assert_eq!(failed, 10, "{s}");
    // --slurm-max-array overrides the cluster's limit (here with --emit).
    let emit = dir.join("emit");
    let e = call(&[
        "--executor",
        "slurm",
        "--slurm-max-array",
        "12",
        "--emit",
        emit.to_str().unwrap(),
    ]);
    assert_eq!(e["arrays"].as_u64(), Some(1), "{e}");
    assert_eq!(e["max_array_from"].as_str(), Some("--slurm-max-array"));
    assert!(e["submit"]
        .as_str()
        .unwrap()
        .starts_with("A=$(sbatch --parsable "));
    let e = call(&[
        "--executor",
        "slurm",
        "--slurm-max-array",
        "4",
        "--emit",
        emit.to_str().unwrap(),
    ]);
    assert_eq!(e["arrays"].as_u64(), Some(3), "{e}");
    let submit = e["submit"].as_str().unwrap();
    assert!(
        submit.contains("A2=$(sbatch --parsable ")
            && submit.contains("--dependency=afterok:$A0:$A1:$A2 "),
        "{submit}"
    );
    // Only this emission's scripts are left in the directory.
    let mut sims: Vec<String> = std::fs::read_dir(&emit)
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with("sim") && n.ends_with(".sbatch"))
        .collect();
    sims.sort();
    assert_eq!(sims, ["sim-0.sbatch", "sim-1.sbatch", "sim-2.sbatch"]);
    let o = super::common::frostbed(&[
        "run",
        &pipe,
        "--store",
        st,
        "--executor",
        "slurm",
        "--slurm-max-array",
        "0",
    ]);
    assert!(!o.status.success());
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("--slurm-max-array"),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    std::fs::remove_dir_all(&dir).ok();
}
