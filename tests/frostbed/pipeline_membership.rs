//! `frostbed run` analyses exactly its pipeline's runs, with their current labels:
//! a set's new SI scales reach every SI column and the report; scenes the pipeline no
//! longer plans (a dropped temperature) leave its regressions; a run whose frozen-layer
//! count fails is a warning, not the end of the study; a `[frozen] model` without fits is
//! an error naming the key.

use std::path::Path;

use super::common::{frostbed, frostbed_json};
use super::pipeline::BASE;

/// Set `a` of the tiny pipeline alone, at two temperatures below `T_c`.
fn pipeline(mass: &str, temps: &str, extra: &str) -> String {
    format!(
        "name = \"members\"\nbase = \"base.toml\"\n\n[[set]]\nlabel = \"a\"\nn = 200\nmu = 10\n\
         mass = {mass}\ngravity = 9.81\ndiameter = 2e-4\n\n[sweep]\nt_over_tc = {temps}\n\
         seeds = [3]\n\n[bin]\nblocks = 8\n\n[fit]\ninterface_exclusion = 3.0\n{extra}"
    )
}

fn run(dir: &Path, text: &str) -> (serde_json::Value, String) {
    let pipe = dir.join("p.toml");
    std::fs::write(&pipe, text).unwrap();
    let out = frostbed(&[
        "run",
        pipe.to_str().unwrap(),
        "--store",
        dir.join("store").to_str().unwrap(),
        "--report-dir",
        dir.join("report").to_str().unwrap(),
        "--format",
        "json",
    ]);
    let err = String::from_utf8_lossy(&out.stderr).to_string();
    assert!(out.status.success(), "{err}");
    (serde_json::from_slice(&out.stdout).unwrap(), err)
}

/// `run --dry-run` of pipeline `text` on `dir`'s store: exit code and stderr.
fn dry_run(dir: &Path, text: &str) -> (Option<i32>, String) {
    let pipe = dir.join("dry.toml");
    std::fs::write(&pipe, text).unwrap();
    let st = dir.join("store");
    let out = frostbed(&[
        "run",
        pipe.to_str().unwrap(),
        "--store",
        st.to_str().unwrap(),
        "--dry-run",
    ]);
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn computed(j: &serde_json::Value, stage: &str) -> u64 {
    j["stages"]
        .as_array()
        .unwrap()
        .iter()
        .find(|r| r["stage"] == stage)
        .map_or(0, |r| r["computed"].as_u64().unwrap())
}

fn query(dir: &Path, sql: &str) -> serde_json::Value {
    let st = dir.join("store");
    frostbed_json(&[
        "query",
        sql,
        "--store",
        st.to_str().unwrap(),
        "--format",
        "json",
    ])
}

#[test]
fn run_analyses_its_own_runs_with_their_current_labels() {
    let dir = std::env::temp_dir().join(format!("frostbed-members-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("base.toml"), BASE).unwrap();
    let (first, _) = run(&dir, &pipeline("1e-8", "[0.6, 0.75]", ""));
    assert_eq!(first["failed"].as_u64(), Some(0), "{first}");
    let si = "SELECT run, tc_j FROM frozen ORDER BY run";
    let before = query(&dir, si);
    let reg = "SELECT runs, energy_unit_j FROM regressions WHERE measure = 'mobility' AND t_source = 'fit'";
    let e0 = query(&dir, reg)[0]["energy_unit_j"].as_f64().unwrap();

    // Twice the mass: m g D doubles, and so does every SI temperature, from bin on.
    let (second, _) = run(&dir, &pipeline("2e-8", "[0.6, 0.75]", ""));
    assert_eq!(computed(&second, "simulate"), 0, "{second}");
    assert_eq!(computed(&second, "bin"), 2, "{second}");
    assert_eq!(computed(&second, "frozen"), 2, "{second}");
    assert_eq!(computed(&second, "regress"), 1, "{second}");
    assert_eq!(computed(&second, "report"), 1, "{second}");
    let after = query(&dir, si);
    for (b, a) in before
        .as_array()
        .unwrap()
        .iter()
        .zip(after.as_array().unwrap())
    {
        let (tb, ta) = (b["tc_j"].as_f64().unwrap(), a["tc_j"].as_f64().unwrap());
        assert!((ta / tb - 2.0).abs() < 1e-12, "{b} -> {a}");
    }
    let e1 = query(&dir, reg)[0]["energy_unit_j"].as_f64().unwrap();
    assert!((e1 / e0 - 2.0).abs() < 1e-12, "{e0} -> {e1}");
    // The superseded rows are gone: one file per run and settings in each table.
    for table in ["profiles", "fits", "frozen"] {
        for run in std::fs::read_dir(dir.join("store").join(table)).unwrap() {
            let run = run.unwrap().path();
            let files: Vec<_> = std::fs::read_dir(&run).unwrap().collect();
            let want = if table == "fits" { 3 } else { 1 }; // fits: one per model
            assert_eq!(files.len(), want, "{}", run.display());
        }
    }

    // Drop a temperature: its run stays in the store but leaves the analysis; the dry
    // run says so before anything is done.
    let (code, err) = dry_run(&dir, &pipeline("2e-8", "[0.6]", ""));
    assert_eq!(code, Some(0), "{err}");
    assert!(
        err.contains("1 simulation(s) labelled with this pipeline's sets are not in its plan"),
        "{err}"
    );
    let (third, err) = run(&dir, &pipeline("2e-8", "[0.6]", ""));
    assert!(
        err.contains("1 simulation(s) labelled with this pipeline's sets are not in its plan"),
        "{err}"
    );
    assert_eq!(computed(&third, "regress"), 1, "{third}");
    assert_eq!(computed(&third, "report"), 1, "{third}");
    let runs = query(&dir, reg)[0]["runs"].as_str().unwrap().to_string();
    assert!(!runs.contains(','), "one run left: {runs}");
    assert!(runs.contains("T0.60"), "{runs}");
    let page = std::fs::read_to_string(dir.join("report").join("index.html")).unwrap();
    assert!(
        !page.contains("T0.75"),
        "the report still shows the dropped run"
    );

    // A frozen-layer count that fails for a run is a warning; the run still ends.
    let (fourth, err) = run(
        &dir,
        &pipeline("2e-8", "[0.6]", "\n[frozen]\nwindow = 1e9\n"),
    );
    assert_eq!(fourth["failed"].as_u64(), Some(1), "{fourth}");
    assert!(err.contains("warning:") && err.contains("window"), "{err}");

    // Fits of the frozen-layer model are needed.
    for (extra, key, model) in [
        ("models = [\"enskog\"]\n", "fit.models", "luding"),
        (
            "\n[frozen]\nmodel = \"henderson\"\n",
            "frozen.model",
            "henderson",
        ),
    ] {
        let (code, err) = dry_run(&dir, &pipeline("2e-8", "[0.6]", extra));
        assert_eq!(code, Some(2), "{err}");
        assert!(err.contains(key) && err.contains(model), "{err}");
    }
    std::fs::remove_dir_all(&dir).ok();
}
