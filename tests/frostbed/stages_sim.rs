//! The stages on `simulate` output: elastic N = 1000, mu = 40 beds at 0.5, 0.8 and
//! 1.2 T_c, through the CLI (simulate → bin → fit → frozen → regress, then the model
//! comparison over the whole bed). Prints the figures quoted in the notes.

use std::path::PathBuf;

use super::common::{frostbed, frostbed_json};

const SCENE: &str = r#"
name = "NAME"
seed = SEED

[system]
n = 1000
mu = 40

[boundary]
sides = "periodic"

[initial]
placement = "lattice"
temperature = TEMP

[thermostat]
temperature = TEMP
interval = 5.0

[run]
equilibration = 500.0
production = 1000.0
sample_interval = 5.0
checkpoint_interval = 500.0
"#;

#[test]
fn stages_on_simulated_elastic_beds() {
    let dir = std::env::temp_dir().join(format!("frostbed-stages-sim-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let root = dir.join("store");
    let root_s = root.to_str().unwrap().to_string();
    let tc = 2.676_476_198;
    let cases = [
        ("el-050", 0.5, 11),
        ("el-080", 0.8, 12),
        ("el-120", 1.2, 13),
    ];
    // Simulate concurrently (each run is one thread of the engine).
    let handles: Vec<_> = cases
        .iter()
        .map(|&(name, f, seed)| {
            let scene: PathBuf = dir.join(format!("{name}.toml"));
            let text = SCENE
                .replace("NAME", name)
                .replace("SEED", &seed.to_string())
                .replace("TEMP", &format!("{}", f * tc));
            std::fs::write(&scene, text).unwrap();
            let root_s = root_s.clone();
            std::thread::spawn(move || {
                let out = frostbed(&[
                    "simulate",
                    scene.to_str().unwrap(),
                    "--store",
                    &root_s,
                    "--run",
                    name,
                    "--param-set",
                    "test-mu40",
                    "--quiet",
                ]);
                assert!(
                    out.status.success(),
                    "{}",
                    String::from_utf8_lossy(&out.stderr)
                );
            })
        })
        .collect();
    for h in handles {
        h.join().unwrap();
    }
    frostbed_json(&["bin", "--store", &root_s, "--format", "json"]);
    let fits = frostbed_json(&["fit", "--store", &root_s, "--format", "json"]);
    assert_eq!(fits["not_converged"].as_u64(), Some(0));
    let rows = fits["fits"].as_array().unwrap();
    let get = |run: &str, model: &str, k: &str| -> f64 {
        rows.iter()
            .find(|r| r["run"] == run && r["model"] == model)
            .unwrap_or_else(|| panic!("no fit {run} {model}"))[k]
            .as_f64()
            .unwrap()
    };
    for &(run, f, _) in &cases {
        let ratio = get(run, "luding", "t_ratio");
        let (cg, ce, ci) = (
            get(run, "luding", "chi2"),
            get(run, "enskog", "chi2"),
            get(run, "ideal", "chi2"),
        );
        eprintln!(
            "{run} (T ≈ {f} T_c): T_kin {:.4}, T_fit {:.4} ± {:.4}, T_fit/T_kin - 1 = {:+.4}; chi2 (n = {}): global {cg:.2}, enskog {ce:.2}, ideal {ci:.1}; redchi global {:.3}",
            get(run, "luding", "t_kin"),
            get(run, "luding", "t_fit"),
            get(run, "luding", "t_fit_err"),
            ratio - 1.0,
            get(run, "luding", "n_points"),
            get(run, "luding", "redchi"),
        );
        assert!((ratio - 1.0).abs() <= 0.02, "{run}: T_fit/T_kin = {ratio}");
        // The ideal gas cannot describe the dense fluid at all.
        assert!(cg < ci / 10.0, "{run}: global {cg} vs ideal {ci}");
    }
    let frozen = frostbed_json(&["frozen", "--store", &root_s, "--format", "json"]);
    for r in frozen["frozen"].as_array().unwrap() {
        let (m, d, th) = (
            r["zeta_mobility"].as_f64().unwrap(),
            r["zeta_density"].as_f64().unwrap(),
            r["zeta_theory_fit"].as_f64().unwrap(),
        );
        eprintln!(
            "{}: zeta mobility {m:.2} ± {:.2}, density {d:.2}, theory (T_fit) {th:.2}",
            r["run"], r["zeta_mobility_err"]
        );
        // Two independent measurements of the same crystal agree to a few layers.
        assert!(
            (m - d).abs() < 3.0,
            "{}: mobility {m} vs density {d}",
            r["run"]
        );
    }
    let reg = frostbed_json(&["regress", "--store", &root_s, "--format", "json"]);
    for r in reg["regressions"].as_array().unwrap() {
        eprintln!(
            "regress {} {} {}: n {}, slope {:.3} ± {}, theory {:.3}, diff {}%, T_c est {}",
            r["set"],
            r["measure"],
            r["t_source"],
            r["n"],
            r["slope"].as_f64().unwrap_or(f64::NAN),
            r["slope_err"],
            r["slope_theory"].as_f64().unwrap(),
            r["pct_diff"],
            r["tc_est"]
        );
        // No field model was fitted, so the fitted field at the front has no runs.
        let want = if r["t_source"] == "field" { 0 } else { 2 };
        assert_eq!(r["n"].as_u64(), Some(want), "runs below T_c: {r}");
    }
    // The model comparison over the whole bed (the seed's Fig. 1): slice-area fractions
    // in 4 D bins from the floor layering up, crystal included. Below T_c the global EOS
    // fits better than P4 alone and than the ideal gas.
    frostbed_json(&[
        "bin",
        "--store",
        &root_s,
        "--area",
        "--bin-width",
        "4",
        "--format",
        "json",
    ]);
    let bed = frostbed_json(&[
        "fit", "--store", &root_s, "--window", "bed", "--format", "json",
    ]);
    let bed_rows = bed["fits"].as_array().unwrap();
    assert_eq!(
        bed_rows.len(),
        3 * cases.len(),
        "one bed fit per run and model"
    );
    let chi2 = |run: &str, model: &str| -> f64 {
        let r = bed_rows
            .iter()
            .find(|r| r["run"] == run && r["model"] == model)
            .unwrap_or_else(|| panic!("no bed fit {run} {model}"));
        assert_eq!(r["window"], "bed");
        r["chi2"].as_f64().unwrap()
    };
    for &(run, f, _) in &cases {
        let (cg, ce, ci) = (chi2(run, "luding"), chi2(run, "enskog"), chi2(run, "ideal"));
        eprintln!(
            "{run} (T ≈ {f} T_c), whole bed: chi2 global {cg:.1}, enskog {ce:.1}, ideal {ci:.1}"
        );
        if f < 1.0 {
            assert!(
                cg < ce && cg < ci,
                "{run}: global {cg}, enskog {ce}, ideal {ci}"
            );
        }
    }
    // A plain `fit` fits the centre counts of the binning without `--area` only (the
    // 4 D slice-area binning has no fluid window at 0.5 T_c): one fit per run and model.
    let again = frostbed_json(&["fit", "--store", &root_s, "--format", "json"]);
    let again = again["fits"].as_array().unwrap();
    assert_eq!(again.len(), 3 * cases.len());
    assert!(again.iter().all(|r| r["window"] == "fluid"));
    // The bed-window fits are not temperature estimates: `frozen` leaves them alone.
    let frozen = frostbed_json(&["frozen", "--store", &root_s, "--format", "json"]);
    assert_eq!(frozen["frozen"].as_array().unwrap().len(), cases.len());
    std::fs::remove_dir_all(&dir).ok();
}
