//! `frostbed study convergence`: the error of `T_fit` against simulated and wall time,
//! from repeated seeds, over prefixes of the runs; scenes it cannot study are refused
//! before anything is simulated; `study calibration` refuses settings that cannot make a
//! trial.

use super::common::{frostbed, frostbed_json};
use super::pipeline::{write, BASE};

/// `frostbed study convergence`: one row per prefix, `tau` halving, with the bias (mean and
/// its standard error), the scatter and the RMS of `T_fit/T_kin - 1` over seeds, which
/// obey `RMS² = mean² + SD² (n-1)/n`; the fit's and the jackknife's mean errors; the 1%
/// time by the method it names, recomputed here from the rows; a second call reuses the
/// runs and still has each run's own wall time.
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
            (
                f(r, "tau"),
                f(r, "snapshots"),
                f(r, "n"),
                f(r, "not_converged")
            ),
            (tau, snaps, 2.0, 0.0),
            "{r}"
        );
        for k in [
            "sd_error",
            "rms_error",
            "mean_error_se",
            "mean_sigma",
            "mean_sigma_jk",
            "mean_sigma_jk4",
            "wall_s",
        ] {
            assert!(f(r, k) > 0.0 && f(r, k).is_finite(), "{k}: {r}");
        }
        let (m, sd, rms) = (f(r, "mean_error"), f(r, "sd_error"), f(r, "rms_error"));
        assert!(
            (rms * rms - m * m - sd * sd / 2.0).abs() < 1e-12 * rms * rms,
            "{r}"
        );
        assert!(
            (f(r, "mean_error_se") - sd / 2f64.sqrt()).abs() < 1e-12 * sd,
            "{r}"
        );
    }
    assert!(f(&rows[0], "wall_s") > f(&rows[1], "wall_s"));
    assert_eq!(j["timed_runs"].as_u64(), Some(2), "{j}");
    assert!(
        j["t_kin_rel_err"]
            .as_f64()
            .is_some_and(|e| e > 0.0 && e < 0.05),
        "{j}"
    );
    // The slope of ln SD against ln tau through the two lengths, and the 1% time by the
    // method named.
    let (sd0, sd1) = (f(&rows[0], "sd_error"), f(&rows[1], "sd_error"));
    let slope = (sd0 / sd1).ln() / 2f64.ln();
    let got = j["sd_slope"].as_f64().unwrap();
    assert!((got - slope).abs() < 1e-9, "{got} vs {slope}");
    let method = j["tau_for_1pct_method"].as_str().unwrap().to_string();
    let tau_1 = j["tau_for_1pct"].as_f64();
    let (r0, r1) = (f(&rows[0], "rms_error"), f(&rows[1], "rms_error"));
    if method.starts_with("interpolated") {
        assert!(r1 > 0.01 && r0 <= 0.01, "{j}");
        let t = 200.0 * 2f64.powf((0.01f64.ln() - r1.ln()) / (r0.ln() - r1.ln()));
        assert!((tau_1.unwrap() - t).abs() < 1e-9 * t, "{j}");
    } else if method.starts_with("extrapolated") {
        assert!(r0 > 0.01, "{j}");
        let (m0, se0) = (f(&rows[0], "mean_error"), f(&rows[0], "mean_error_se"));
        let bias = if m0.abs() > 2.0 * se0 { m0.abs() } else { 0.0 };
        let t = 400.0 * ((1e-4 - bias * bias).sqrt() / sd0).powf(1.0 / slope);
        assert!((tau_1.unwrap() - t).abs() < 1e-9 * t, "{j}");
    } else if method.starts_with("the shortest") {
        assert!(r1 <= 0.01 && tau_1 == Some(200.0), "{j}");
    } else {
        assert!(method.starts_with("unreachable") && tau_1.is_none(), "{j}");
    }
    // Again: the runs are reused, and their wall times with them.
    let again = frostbed_json(&args);
    assert_eq!(
        again["simulation_wall_s"], j["simulation_wall_s"],
        "{again}"
    );
    assert_eq!(again["tau_for_1pct"], j["tau_for_1pct"], "{again}");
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

/// `study calibration` refuses settings that cannot make a trial, naming the flag, before
/// it draws anything.
#[test]
fn study_calibration_refuses_impossible_settings() {
    for (args, want) in [
        (&["--n", "0"][..], "--n must be at least 1"),
        (&["--mu=0"][..], "--mu = 0: must be finite and > 0"),
        (
            &["--snapshots", "8"][..],
            "--snapshots = 8: needs at least one snapshot per block",
        ),
        (&["--trials", "1"][..], "--trials must be at least 2"),
    ] {
        let mut all = vec!["study", "calibration"];
        all.extend_from_slice(args);
        let out = crate::common::frostbed(&all);
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{args:?}: {err}");
        assert!(err.contains(want), "{args:?}: {err}");
    }
}
