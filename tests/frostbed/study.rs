//! `frostbed study convergence`: the error of `T_fit` against simulated and wall time,
//! from repeated seeds, over prefixes of the runs; scenes it cannot study are refused
//! before anything is simulated.

use super::common::{frostbed, frostbed_json};
use super::pipeline::{write, BASE};

/// `frostbed study convergence`: one row per prefix, `tau` halving; the fit's and the
/// jackknife's mean errors; the 1% time from the `tau^(-1/2)` law through the two longest
/// prefixes; a second call reuses the runs and measures no wall time.
#[test]
fn study_convergence_reports_every_prefix() {
    let dir = std::env::temp_dir().join(format!("frostbed-study-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let scene = write(&dir, "base.toml", BASE);
    let st = dir.join("store");
    let st = st.to_str().unwrap();
    let args = [
        "study",
        "convergence",
        &scene,
        "--store",
        st,
        "--seeds",
        "2",
        "--levels",
        "2",
        "--jobs",
        "2",
        "--format",
        "json",
    ];
    let j = frostbed_json(&args);
    let rows = j["prefixes"].as_array().unwrap();
    assert_eq!(rows.len(), 2, "{j}");
    let f = |r: &serde_json::Value, k: &str| r[k].as_f64().unwrap_or(f64::NAN);
    for (r, (tau, snaps)) in rows.iter().zip([(400.0, 201.0), (200.0, 101.0)]) {
        assert_eq!(
            (f(r, "tau"), f(r, "snapshots"), f(r, "n")),
            (tau, snaps, 2.0),
            "{r}"
        );
        for k in [
            "rms_error",
            "mean_sigma",
            "mean_sigma_jk",
            "mean_sigma_jk4",
            "wall_s",
        ] {
            assert!(f(r, k) > 0.0 && f(r, k).is_finite(), "{k}: {r}");
        }
    }
    assert!(f(&rows[0], "wall_s") > f(&rows[1], "wall_s"));
    let law: f64 = rows
        .iter()
        .map(|r| f(r, "tau") * (f(r, "rms_error") / 0.01).powi(2))
        .sum::<f64>()
        / 2.0;
    let tau_1 = j["tau_for_1pct"].as_f64().unwrap();
    assert!((tau_1 - law).abs() <= 1e-12 * law, "{tau_1} vs {law}");
    // Again: the runs are reused, so there is no simulation wall time to scale.
    let again = frostbed_json(&args);
    assert!(again["simulation_wall_s"].is_null(), "{again}");
    let r0 = &again["prefixes"][0];
    assert_eq!(
        f(r0, "rms_error").to_bits(),
        f(&rows[0], "rms_error").to_bits()
    );
    // A lossy floor is not elastic; too many levels leave the shortest prefix fewer
    // snapshots than blocks. Both are refused before anything is simulated.
    let lossy = write(
        &dir,
        "lossy.toml",
        &BASE.replace(
            "sides = \"periodic\"",
            "sides = \"periodic\"\nfloor_restitution = 0.99\n\n[particles]\ntc = 1e-4",
        ),
    );
    let fresh = dir.join("fresh");
    for (scene, levels, needle) in [
        (lossy.as_str(), "2", "boundary.floor_restitution = 0.99"),
        (scene.as_str(), "6", "lower --levels"),
    ] {
        let mut a = args;
        a[2] = scene;
        a[4] = fresh.to_str().unwrap();
        a[8] = levels;
        let out = frostbed(&a);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{err}");
        assert!(err.contains(needle), "{err}");
        assert!(!fresh.exists(), "a refused study wrote a store");
    }
    std::fs::remove_dir_all(&dir).ok();
}
