//! `frostbed run --executor slurm --emit DIR` writes the sbatch scripts without submitting
//! (no Slurm needed): absolute, quoted paths in the printed command; the analysis job
//! writes the report where `--report-dir` says (or none with `--no-report`); with
//! nothing left to simulate, the command submits the analysis alone.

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
