//! Analysis stages on synthetic data with a known truth: mass conservation of `bin`,
//! the calibration of `fit`'s error bars over 300 seeded trials, `regress` on known
//! lines, and the stage rules (re-runs replace, settings coexist, clear errors).

use std::f64::consts::FRAC_PI_4;
use std::path::PathBuf;

use frostbed::eos::{Eos, Model};
use frostbed::stages::bin::{bin_run, BinSettings};
use frostbed::stages::fit::{profiles_of, FitSettings};
use frostbed::stages::synthetic::{write_run, SyntheticSpec};
use frostbed::stages::table::{write, TableBuilder};
use frostbed::stages::{regress, Selection};
use frostbed::store::{RunEntry, RunStatus, Scales, SourceKind, Store};
use frostbed::theory::{Critical, NU_TH_DEFAULT};

use super::common::{frostbed, frostbed_json};

fn temp_store(tag: &str) -> (PathBuf, Store) {
    let dir = std::env::temp_dir().join(format!("frostbed-stages-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let s = Store::open(&dir).expect("store");
    (dir, s)
}

fn tc40() -> f64 {
    Critical::new(&Eos::with_model(Model::Luding), 40.0, NU_TH_DEFAULT)
        .unwrap()
        .tc_reduced
}

fn spec(t: f64, snapshots: usize, seed: u64) -> SyntheticSpec {
    SyntheticSpec {
        n: 1000,
        mu: 40.0,
        t,
        snapshots,
        dt: 1.0,
        seed,
        pool: None,
        param_set: None,
    }
}

#[test]
fn bin_conserves_mass_and_area() {
    let (dir, store) = temp_store("mass");
    let eos = Eos::with_model(Model::Luding);
    let e = write_run(&store, "syn-mass", &spec(tc40(), 32, 3), &eos).unwrap();
    for &w in &[0.5, 0.37, 1.0] {
        let s = BinSettings {
            width: w,
            area: true,
            ..Default::default()
        };
        let b = bin_run(&store, &e, &s).unwrap();
        let p = &b.estimate;
        assert_eq!(p.snapshots, 32);
        // Every centre is in exactly one bin: Σ count_mean = N, Σ nu w = (pi/4) N / L.
        let n: f64 = p.bins.iter().map(|x| x.count_mean).sum();
        assert!((n - 1000.0).abs() < 1e-9, "w={w}: {n}");
        let mass: f64 = p.bins.iter().map(|x| x.nu * (x.z_hi - x.z_lo)).sum();
        assert!((mass - FRAC_PI_4 * 40.0).abs() < 1e-9, "w={w}: {mass}");
        // Slice areas add up to the same disks (all lie above the floor at 0).
        let area: f64 = p
            .bins
            .iter()
            .map(|x| x.nu_area.unwrap() * (x.z_hi - x.z_lo))
            .sum();
        assert!((area - FRAC_PI_4 * 40.0).abs() < 1e-9, "w={w}: {area}");
        // The blocks pool back into the profile, weighted by their snapshots.
        let snaps: Vec<f64> = p.block_snapshots.iter().map(|&b| b as f64).collect();
        assert_eq!(p.block_snapshots.iter().sum::<u64>(), p.snapshots);
        let pool = |v: &[f64]| v.iter().zip(&snaps).map(|(x, w)| x * w).sum::<f64>() / 32.0;
        for x in &p.bins {
            assert!((pool(&x.nu_blocks) - x.nu).abs() <= 1e-14 * x.nu.max(1e-3));
            let a = x.nu_area.unwrap();
            assert!((pool(x.nu_area_blocks.as_ref().unwrap()) - a).abs() <= 1e-14 * a.max(1e-3));
        }
        // And they are stored as written.
        let stored = profiles_of(&store, "syn-mass", true).unwrap();
        let sp = stored.iter().find(|q| q.key == b.key).unwrap();
        assert_eq!(sp.block_snapshots, snaps);
        for (x, v) in p.bins.iter().zip(&sp.nu_blocks) {
            assert_eq!(x.nu_area_blocks.as_ref().unwrap(), v);
        }
        // The kinetic temperature of Gaussian velocities of variance T: within 5 SE.
        assert!(
            (p.t_kin - tc40()).abs() < 5.0 * p.t_kin_err,
            "{} ± {}",
            p.t_kin,
            p.t_kin_err
        );
    }
    std::fs::remove_dir_all(dir).ok();
}

#[test]
fn bin_engines_agree_and_the_cut_drops_whole_snapshots() {
    use frostbed::stages::bin::{estimate, HistogramEngine};
    let (dir, store) = temp_store("engines");
    let eos = Eos::with_model(Model::Luding);
    let e = write_run(&store, "syn-eng", &spec(tc40(), 40, 4), &eos).unwrap();
    for (t_min, t_max) in [
        (None, None),
        (Some(7.5), None),
        (Some(12.0), None),
        (Some(2.0), Some(30.5)),
    ] {
        let run = |engine| {
            let s = BinSettings {
                t_min,
                t_max,
                blocks: 8,
                engine,
                ..Default::default()
            };
            estimate(&store, &e, &s).unwrap()
        };
        let (a, ra) = run(HistogramEngine::Kernel);
        let (b, rb) = run(HistogramEngine::Polars);
        // Snapshots at t = 0, 1, …, 39: the cut t_min = 7.5 keeps t = 8..39; t_max = 30.5
        // drops t = 31..39.
        let kept = 40
            - t_min.map_or(0, |t: f64| t.ceil() as u64)
            - t_max.map_or(0, |t: f64| 39 - t.floor() as u64);
        assert_eq!(a.snapshots, kept);
        assert_eq!((ra, rb), (kept * 1000, kept * 1000));
        // Counts are integers, so densities agree exactly; sums of v^2 are added in a
        // different order, so temperatures agree to rounding.
        assert_eq!(a.bins.len(), b.bins.len());
        for (x, y) in a.bins.iter().zip(&b.bins) {
            assert_eq!(
                (x.samples, x.count_mean.to_bits()),
                (y.samples, y.count_mean.to_bits())
            );
            assert_eq!(
                (x.nu.to_bits(), x.nu_err.to_bits()),
                (y.nu.to_bits(), y.nu_err.to_bits())
            );
            if let (Some(p), Some(q)) = (x.t_kin, y.t_kin) {
                assert!((p - q).abs() <= 1e-12 * p, "bin {}: {p} vs {q}", x.index);
            }
        }
        assert!((a.t_kin - b.t_kin).abs() <= 1e-12 * a.t_kin);
    }
    std::fs::remove_dir_all(dir).ok();
}

/// The error bars of `fit` match the scatter they claim, on particle-level synthetic runs
/// through store → `bin` → `fit` (the small version of `frostbed study calibration`):
/// `TRIALS` trials at `T_c` (default window) and as many at 0.3 `T_c` (whole bed), pooled.
///
/// Bounds. With errors from `B = 16` blocks the pulls follow Student's `t_15` (SD
/// `σ0 = sqrt(15/13)`, `P(|t| <= 1) = 0.6669`, `P(|t| <= 2) = 0.9361`). Each of five
/// statistics gets a two-sided tail of 2e-4 (`z = 3.72`), so the test flakes less than
/// once in 1000 runs:
/// - the pull SD: `s²/σ0²` has mean 1 and variance `2/(n−1) + κ/n` (κ = 6/(ν−4), the
///   excess kurtosis of `t_15`, which widens the χ² bound);
/// - the mean pull: `|mean| <= z σ0/sqrt(n)`;
/// - the 1σ and 2σ coverage: binomial, `p ± z sqrt(p(1−p)/n)`;
/// - and a fifth at the same `z`, the scatter of `T_fit` over its mean error (see below).
///
/// With the former errors (the curvature scaled by the reduced χ², forced in
/// `fit_profile`) this test fails only on its last check, the errors' degrees of freedom:
/// its pooled pulls (SD 1.209, scatter over mean error 1.181 ± 0.051) stay inside the
/// five statistical bounds, which at 300 trials cannot tell an SD of 1.21 from 1.07 at a
/// flake rate below 1e-3. `frostbed study calibration` (200 trials per temperature) is
/// the measurement; this test guards the method.
#[test]
fn fit_error_bars_are_calibrated() {
    use frostbed::stages::calibration::{calibrate, default_cases, CalibrationSpec};
    const TRIALS: usize = 150;
    let dir = std::env::temp_dir().join(format!("frostbed-calib-{}", std::process::id()));
    let eos = Eos::with_model(Model::Luding);
    let spec = CalibrationSpec {
        trials: TRIALS,
        seed: 7000,
        ..Default::default()
    };
    let settings = FitSettings {
        models: vec![Model::Luding],
        ..Default::default()
    };
    let (mut n, mut sum, mut sum2, mut in1, mut in2) = (0.0, 0.0, 0.0, 0.0, 0.0);
    let (mut dofs, mut ratios) = (Vec::new(), Vec::new());
    for case in &default_cases(&settings)[1..] {
        let r = calibrate(&dir, &spec, case, &eos, |_| {}).unwrap();
        eprintln!("calibration at {} T_c: {r:?}", case.t_over_tc);
        assert_eq!(r.fitted, TRIALS, "{:?}", r.first_failure);
        dofs.push(r.err_dof);
        ratios.push(r.scatter_ratio);
        let k = r.fitted as f64;
        // Pool: the per-case pulls have (mean, sd) = r.mean_pull.0, r.pull_sd.
        sum += k * r.mean_pull.0;
        sum2 += (k - 1.0) * r.pull_sd.powi(2) + k * r.mean_pull.0.powi(2);
        in1 += k * r.coverage.0;
        in2 += k * r.coverage.1;
        n += k;
    }
    let _ = std::fs::remove_dir_all(&dir);
    let z = 3.72;
    let (nu, sigma0) = (15.0, (15.0f64 / 13.0).sqrt());
    let mean = sum / n;
    let sd = ((sum2 - n * mean * mean) / (n - 1.0)).sqrt();
    let kurt = 6.0 / (nu - 4.0);
    let spread = z * (2.0 / (n - 1.0) + kurt / n).sqrt();
    let (lo, hi) = (
        sigma0 * (1.0 - spread).sqrt(),
        sigma0 * (1.0 + spread).sqrt(),
    );
    eprintln!(
        "pooled over {n} trials: pull mean {mean:+.3}, SD {sd:.3} (bounds {lo:.3}–{hi:.3}), \
         within 1σ {:.3}, within 2σ {:.3}",
        in1 / n,
        in2 / n
    );
    assert!((lo..=hi).contains(&sd), "pull SD {sd} outside [{lo}, {hi}]");
    let m_bound = z * sigma0 / n.sqrt();
    assert!(mean.abs() <= m_bound, "mean pull {mean} beyond ±{m_bound}");
    for (got, p) in [(in1 / n, 0.6669), (in2 / n, 0.9361)] {
        let b = z * (p * (1.0 - p) / n).sqrt();
        assert!((got - p).abs() <= b, "coverage {got} outside {p} ± {b}");
    }
    // The scatter of T_fit over its mean error, averaged over the two cases: the most
    // sensitive statistic (the mean error does not carry the error's own sampling noise).
    // Its expectation is E[σ]/E[SE] ≈ 1/0.983 for 15 degrees of freedom, and its standard
    // error is the cases' own, combined.
    let ratio = ratios.iter().map(|r| r.0).sum::<f64>() / ratios.len() as f64;
    let se = ratios.iter().map(|r| r.1 * r.1).sum::<f64>().sqrt() / ratios.len() as f64;
    let expect = 1.0 / 0.983;
    eprintln!("scatter / mean error {ratio:.3} ± {se:.3} (expected {expect:.3})");
    assert!(
        (ratio - expect).abs() <= z * se,
        "scatter / mean error {ratio} outside {expect} ± {}",
        z * se
    );
    // The bounds above are those of 16-block errors.
    assert_eq!(dofs, [Some(15), Some(15)]);
}

/// At 0.3 `T_c` of a `mu = 20` bed the default fluid window leaves too few bins above the
/// ordered region: `fit` says so, names the alternatives and writes nothing; the whole bed
/// (`--ordered-nu 1`, the window the calibration covers there) fits, with a block error.
#[test]
fn fit_says_when_the_fluid_is_too_thin_for_an_honest_error() {
    let (dir, store) = temp_store("thin");
    let eos = Eos::with_model(Model::Luding);
    let tc = Critical::new(&eos, 20.0, NU_TH_DEFAULT).unwrap().tc_reduced;
    let syn = SyntheticSpec {
        n: 400,
        mu: 20.0,
        t: 0.3 * tc,
        snapshots: 64,
        dt: 1.0,
        seed: 3,
        pool: None,
        param_set: None,
    };
    write_run(&store, "syn-cold", &syn, &eos).unwrap();
    let d = dir.to_str().unwrap();
    let out = frostbed(&["bin", "--store", d]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let out = frostbed(&["fit", "--store", d, "--model", "luding"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "{err}");
    for want in [
        "syn-cold",
        "too little fluid for an honest error",
        "--ordered-nu 1",
        "--window bed --area",
    ] {
        assert!(err.contains(want), "missing {want:?} in: {err}");
    }
    assert!(!store.table_dir("fits").exists(), "a failed fit wrote rows");
    let v = frostbed_json(&[
        "fit",
        "--store",
        d,
        "--model",
        "luding",
        "--ordered-nu",
        "1",
        "--format",
        "json",
    ]);
    let row = &v["fits"][0];
    let t = row["t_fit"].as_f64().unwrap();
    let e = row["t_fit_err"].as_f64().unwrap();
    assert!(e > 0.0 && (t - syn.t).abs() < 5.0 * e, "{row}");
    let _ = std::fs::remove_dir_all(&dir);
}

fn fake_run(store: &Store, run: &str, set: &str, energy: Option<f64>) -> RunEntry {
    let mut scales = Scales::default();
    if let Some(e) = energy {
        // m g D = e: D = 1e-4 m, g = 10 m/s², m = e / (g D).
        scales.diameter_m = Some(1e-4);
        scales.gravity_m_s2 = Some(10.0);
        scales.mass_kg = Some(e / 1e-3);
    }
    let mut e = RunEntry::new(
        run,
        SourceKind::Imported,
        "test",
        "parquet",
        1000,
        25.0,
        "periodic",
        scales,
    );
    e.param_set = Some(set.into());
    e.status = RunStatus::Complete;
    store.put_run(&e).unwrap();
    e
}

/// A `frozen` row with `T_kin = 1.01 T_fit` and the theory columns `40 (1 - T/T_c)^+`.
fn frozen_row(store: &Store, run: &str, set: &str, t: f64, zeta: f64, tc: f64) {
    let theory = |t: f64| 40.0 * (1.0 - t / tc).max(0.0);
    let mut b = TableBuilder::new();
    b.str("key", vec![format!("k-{run}")])
        .str("settings_id", vec!["s-test".into()])
        .str_opt("param_set", vec![Some(set.into())])
        .f64("mu", "1", vec![40.0])
        .f64("tc", "m g D", vec![tc])
        .f64("t_fit", "m g D", vec![t])
        .f64("t_kin", "m g D", vec![t * 1.01])
        .f64("zeta_mobility", "layers", vec![zeta])
        .f64("zeta_density", "layers", vec![zeta + 0.5])
        .f64("zeta_theory_fit", "layers", vec![theory(t)])
        .f64("zeta_theory_kin", "layers", vec![theory(t * 1.01)]);
    write(store, "frozen", &[("run", run)], &format!("k-{run}"), &b).unwrap();
}

/// A set with fewer than two runs below `T_c` gets rows without a line, and the command
/// says so instead of printing nulls in silence.
#[test]
fn regress_warns_about_sets_without_a_line() {
    let (dir, store) = temp_store("regress-one");
    for (run, t) in [("c0", 1.0), ("c1", 3.0)] {
        fake_run(&store, run, "setC", None);
        frozen_row(&store, run, "setC", t, 40.0 - 16.0 * t, 2.5);
    }
    let out = crate::common::frostbed(&["regress", "--store", dir.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(
        err.contains("warning: set setC: no line for mobility/fit (n 1)")
            && err.contains("at least 2 runs below T_c"),
        "{err}"
    );
    std::fs::remove_dir_all(dir).ok();
}

#[test]
fn regress_recovers_a_known_line() {
    let (dir, store) = temp_store("regress");
    let tc = 2.5;
    // zeta = 40 - 16 T exactly for T < T_c; runs above T_c are ignored.
    let temps = [0.5, 0.9, 1.3, 1.7, 2.1, 2.9, 3.4];
    for (i, &t) in temps.iter().enumerate() {
        let run = format!("r{i}");
        fake_run(&store, &run, "setA", Some(2e-9));
        frozen_row(&store, &run, "setA", t, 40.0 - 16.0 * t, tc);
    }
    let rs = regress::regress(&store, &Selection::default()).unwrap();
    let mob_fit = rs
        .iter()
        .find(|r| r.measure == "mobility" && r.t_source == "fit")
        .unwrap();
    let l = mob_fit.line.as_ref().unwrap();
    assert_eq!(l.n, 5);
    assert!((l.slope + 16.0).abs() < 1e-10 && (l.intercept - 40.0).abs() < 1e-10);
    assert!((l.root - 2.5).abs() < 1e-10 && l.slope_err.unwrap() < 1e-9);
    assert!((mob_fit.slope_theory + 16.0).abs() < 1e-12);
    assert!(mob_fit.pct_diff().unwrap().abs() < 1e-8);
    // Density rows are shifted by 0.5: same slope, intercept 40.5.
    let den = rs
        .iter()
        .find(|r| r.measure == "density" && r.t_source == "fit")
        .unwrap();
    let l = den.line.as_ref().unwrap();
    assert!((l.slope + 16.0).abs() < 1e-10 && (l.intercept - 40.5).abs() < 1e-10);
    // The seed's procedure: Eq. 16 at the other temperature. With T_kin = 1.01 T_fit,
    // against T_fit the slope is -40 (1.01)/T_c, i.e. 1% steeper than theory, and against
    // T_kin it is -40/(1.01 T_c): exactly, whatever the counted layers do.
    let eq16 = |src: &str| {
        rs.iter()
            .find(|r| r.measure == "eq16" && r.t_source == src)
            .unwrap()
    };
    let (fit, kin) = (eq16("fit"), eq16("kin"));
    let (lf, lk) = (fit.line.as_ref().unwrap(), kin.line.as_ref().unwrap());
    assert_eq!((lf.n, lk.n), (5, 5));
    assert!(
        (lf.slope / (-16.0 * 1.01) - 1.0).abs() < 1e-12,
        "{}",
        lf.slope
    );
    assert!((fit.pct_diff().unwrap() + 1.0).abs() < 1e-9);
    assert!(
        (lk.slope / (-16.0 / 1.01) - 1.0).abs() < 1e-12,
        "{}",
        lk.slope
    );
    assert!((lk.intercept - 40.0).abs() < 1e-10 && (lk.root - 2.5 * 1.01).abs() < 1e-10);
    // The table holds the SI slope: per J = per (m g D) / (m g D in J).
    let df = store
        .query("SELECT slope, slope_si, tc_est_j FROM regressions WHERE measure = 'mobility' AND t_source = 'fit'")
        .unwrap();
    let slope_si = df
        .column("slope_si")
        .unwrap()
        .f64()
        .unwrap()
        .get(0)
        .unwrap();
    assert!((slope_si / (-16.0 / 2e-9) - 1.0).abs() < 1e-12);
    let tc_j = df
        .column("tc_est_j")
        .unwrap()
        .f64()
        .unwrap()
        .get(0)
        .unwrap();
    assert!((tc_j / (2.5 * 2e-9) - 1.0).abs() < 1e-10);

    // With noise of known size σ = 0.3: the slope's true standard error is
    // σ/sqrt(S_xx). Over 30 noisy lines the slopes scatter with it (pulls of unit
    // variance) and the reported standard errors estimate it (their mean is c4(6)·σ_b,
    // c4(6) = 0.9594 for 6 degrees of freedom).
    use frostbed::sim::streams::{Draws, SimRng};
    use rand::SeedableRng;
    let mut rng = SimRng::seed_from_u64(5);
    let xs: Vec<f64> = (0..8).map(|i| 0.2 + 0.25 * i as f64).collect();
    let xm = xs.iter().sum::<f64>() / 8.0;
    let sb = 0.3 / xs.iter().map(|x| (x - xm).powi(2)).sum::<f64>().sqrt();
    let (mut pull2, mut se_sum, trials) = (0.0, 0.0, 30);
    for trial in 0..trials {
        let (d2, s2) = temp_store(&format!("regress-noise-{trial}"));
        for (i, &t) in xs.iter().enumerate() {
            let run = format!("n{i}");
            fake_run(&s2, &run, "setB", None);
            frozen_row(
                &s2,
                &run,
                "setB",
                t,
                40.0 - 16.0 * t + 0.3 * rng.normal_pair().0,
                tc,
            );
        }
        let rs = regress::regress(&s2, &Selection::default()).unwrap();
        let l = rs[0].line.as_ref().unwrap();
        assert_eq!(l.n, 8);
        let p = (l.slope + 16.0) / sb;
        assert!(p.abs() < 4.0, "trial {trial}: pull {p}");
        pull2 += p * p;
        se_sum += l.slope_err.unwrap();
        assert!(rs[0].energy_j.is_none());
        std::fs::remove_dir_all(d2).ok();
    }
    let var = pull2 / trials as f64;
    let se_ratio = se_sum / trials as f64 / (0.9594 * sb);
    eprintln!("regress over {trials} noisy lines: pull variance {var:.3}, mean SE / expected {se_ratio:.3}");
    // 30 pulls: the variance has a standard error of sqrt(2/30) = 0.26; the mean SE
    // of about 0.29/sqrt(30) = 0.05 relative.
    assert!((var - 1.0).abs() < 0.6, "pull variance {var}");
    assert!((se_ratio - 1.0).abs() < 0.2, "SE ratio {se_ratio}");
    std::fs::remove_dir_all(dir).ok();
}

#[test]
fn stage_rules_rerun_replaces_and_errors_name_their_cause() {
    let (dir, store) = temp_store("rules");
    let root = dir.to_str().unwrap().to_string();
    let eos = Eos::with_model(Model::Luding);
    write_run(&store, "syn-a", &spec(tc40(), 32, 9), &eos).unwrap();
    let count = |table: &str| -> usize {
        frostbed::store::read::table_files(&dir.join(table))
            .unwrap()
            .len()
    };
    let j = frostbed_json(&["bin", "--store", &root, "--format", "json"]);
    assert_eq!(j["runs"].as_array().unwrap().len(), 1);
    assert_eq!(count("profiles"), 1);
    // Same settings again: replaced, not duplicated.
    frostbed_json(&["bin", "--store", &root, "--format", "json"]);
    assert_eq!(count("profiles"), 1);
    // Other settings coexist.
    frostbed_json(&[
        "bin",
        "--store",
        &root,
        "--bin-width",
        "1",
        "--format",
        "json",
    ]);
    assert_eq!(count("profiles"), 2);
    let j = frostbed_json(&["fit", "--store", &root, "--format", "json"]);
    assert_eq!(
        j["fits"].as_array().unwrap().len(),
        6,
        "2 profiles × 3 models"
    );
    frostbed_json(&["fit", "--store", &root, "--format", "json"]);
    assert_eq!(count("fits"), 6);
    // Errors: unknown run, bad setting, missing upstream stage. Each names its cause,
    // exits non-zero and writes nothing.
    for (args, needle) in [
        (vec!["bin", "--run", "nope"], "nope"),
        (vec!["bin", "--bin-width=-1"], "bin-width"),
        (vec!["bin", "--blocks", "1"], "blocks"),
        (
            vec!["bin", "--bin-width", "1e-300"],
            "more than the 262144 bins",
        ),
        (
            vec!["bin", "--bin-width", "1e-300", "--engine", "polars"],
            "more than the 262144 bins",
        ),
        (
            vec!["bin", "--z-origin", "1e6"],
            "no disk centre at or above --z-origin",
        ),
        (vec!["fit", "--z-lo", "5", "--z-hi", "4"], "z-hi"),
        (vec!["fit", "--z-hi", "nan"], "z-hi"),
        (vec!["frozen", "--window", "0"], "window"),
        (vec!["frozen", "--window", "1e-9"], "snapshot interval"),
        (vec!["regress", "--set", "nothing"], "nothing"),
    ] {
        let mut a = args.clone();
        a.extend(["--store", &root]);
        let out = frostbed(&a);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(needle), "{args:?}: {err}");
    }
    assert_eq!(count("profiles"), 2);
    assert_eq!(count("fits"), 6);
    assert_eq!(count("frozen"), 0);
    // A run that cannot be fitted (never binned) is reported and fails the command,
    // but does not stop the other runs.
    write_run(&store, "syn-b", &spec(tc40(), 8, 10), &eos).unwrap();
    let out = frostbed(&["fit", "--store", &root, "--format", "json"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains("syn-b") && err.contains("frostbed bin"),
        "{err}"
    );
    assert!(err.contains("1 run(s) could not be fitted"), "{err}");
    let j: serde_json::Value = serde_json::from_slice(&out.stdout).expect("the table of syn-a");
    let rows = j["fits"].as_array().unwrap();
    assert_eq!(rows.len(), 6);
    assert!(rows.iter().all(|r| r["run"] == "syn-a"));
    assert_eq!(count("fits"), 6);
    // When every run fails, stdout stays empty (no table header before the error).
    let out = frostbed(&["fit", "--store", &root, "--run", "syn-b"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("no run could be fitted"), "{err}");
    assert!(
        out.stdout.is_empty(),
        "{}",
        String::from_utf8_lossy(&out.stdout)
    );
    std::fs::remove_dir_all(dir).ok();
}

/// `bench stages` and `bench store` counts of 0 are refused by the parser, naming the flag
/// (they divided by zero, or timed nothing and printed 1e300 s or NaN B/row).
#[test]
fn bench_stage_counts_must_be_at_least_one() {
    for (bench, flag) in [
        ("stages", "--particles"),
        ("stages", "--repeat"),
        ("stages", "--fits"),
        ("stages", "--rows"),
        ("stages", "--factor"),
        ("store", "--rows"),
        ("store", "--particles"),
        ("store", "--factor"),
        ("store", "--row-group-rows"),
    ] {
        let out = crate::common::frostbed(&["bench", bench, flag, "0"]);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{flag}: {err}");
        assert!(
            err.contains(flag) && err.contains("not in 1.."),
            "{flag}: {err}"
        );
    }
}
