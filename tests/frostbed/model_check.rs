//! The model check of a fit (`fits.model_ok`, `analysis::model_check`): the isothermal
//! global-EOS fit of a driven inelastic bed, whose kinetic temperature rises with height,
//! fails it and `fit` says so; the same fit of an elastic bed passes, and so does the
//! driven bed in its own measured temperature field (`luding-tz`).

use super::common::{frostbed, frostbed_json, repo};

/// `scene` from data/scenes with a shorter run, simulated into `store` as run `run`, binned
/// and fitted: `fit`'s JSON rows and its stderr.
fn simulate_and_fit(
    scene: &str,
    eq: (&str, &str),
    run: &str,
    store: &str,
) -> (Vec<serde_json::Value>, String) {
    let dir = std::path::Path::new(store).parent().unwrap();
    let text = std::fs::read_to_string(repo().join("data/scenes").join(scene)).unwrap();
    let text = text
        .replace(eq.0, "equilibration = 100.0")
        .replace(eq.1, "production = 300.0");
    let file = dir.join(format!("{run}.toml"));
    std::fs::write(&file, text).unwrap();
    let out = frostbed(&[
        "simulate",
        file.to_str().unwrap(),
        "--run",
        run,
        "--store",
        store,
        "--quiet",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let out = frostbed(&["bin", "--run", run, "--store", store]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let out = frostbed(&["fit", "--run", run, "--store", store, "--format", "json"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let json: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let rows = json["fits"].as_array().expect("fits rows").clone();
    (rows, String::from_utf8_lossy(&out.stderr).into_owned())
}

#[test]
fn a_driven_bed_fails_the_isothermal_model_check_and_an_elastic_bed_passes() {
    let dir = std::env::temp_dir().join(format!("frostbed-model-check-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let store = dir.join("store");
    let store = store.to_str().unwrap();
    let luding = |rows: &[serde_json::Value]| {
        rows.iter()
            .find(|r| r["model"] == "luding")
            .cloned()
            .expect("a luding fit")
    };
    // Driven: restitution 0.99, side walls, white-noise kicks of width 0.3.
    let eq = ("equilibration = 200.0", "production = 1000.0");
    let (rows, err) = simulate_and_fit("driven-inelastic-mu40.toml", eq, "driven", store);
    let l = luding(&rows);
    assert_eq!(l["model_ok"], false, "{l}");
    assert!(l["redchi"].as_f64().unwrap() > 5.0, "{l}");
    assert!(
        err.contains("warning: run driven: the luding model does not describe this profile"),
        "{err}"
    );
    // Elastic, at its thermostat's 2.7 m g D (above T_c): the same model holds.
    let eq = ("equilibration = 500.0", "production = 2000.0");
    let (rows, err) = simulate_and_fit("elastic-mu40.toml", eq, "elastic", store);
    let l = luding(&rows);
    assert_eq!(l["model_ok"], true, "{l}");
    assert!(!err.contains("the luding model does not describe"), "{err}");
    // The table carries the check and its threshold for every fit.
    let q = frostbed_json(&[
        "query",
        "SELECT run, model, model_ok, model_stat, chi2_max FROM fits WHERE model = 'luding' ORDER BY run",
        "--store",
        store,
        "--format",
        "json",
    ]);
    let rows = q
        .as_array()
        .or_else(|| q["rows"].as_array())
        .expect("rows")
        .clone();
    assert_eq!(rows.len(), 2, "{q}");
    for r in &rows {
        let (stat, max) = (
            r["model_stat"].as_f64().unwrap(),
            r["chi2_max"].as_f64().unwrap(),
        );
        assert_eq!(r["model_ok"].as_bool().unwrap(), stat <= max, "{r}");
    }
    // The same driven run in its own measured temperature field (luding-tz, nothing
    // fitted) passes the check, and fit warns for the isothermal model only.
    let out = frostbed(&[
        "fit",
        "--run",
        "driven",
        "--store",
        store,
        "--model",
        "luding,luding-tz",
        "--format",
        "json",
    ]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    let json: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let rows = json["fits"].as_array().expect("fits rows");
    let tz = rows
        .iter()
        .find(|r| r["model"] == "luding-tz")
        .expect("a luding-tz fit");
    let l = luding(rows);
    eprintln!(
        "driven: luding {} per bin, luding-tz {}",
        l["redchi"], tz["redchi"]
    );
    assert_eq!(tz["model_ok"], true, "{tz}");
    assert!(tz["redchi"].as_f64().unwrap() < 3.0, "{tz}");
    assert_eq!(l["model_ok"], false, "{l}");
    assert!(err.contains("the luding model does not describe"), "{err}");
    assert!(
        !err.contains("the luding-tz model does not describe"),
        "{err}"
    );
    std::fs::remove_dir_all(&dir).ok();
}
