//! Unit tests of [`super`] (the profile fit): noise-free recovery, calibration of the error
//! bars over seeded noisy trials, a finite cost everywhere, reported non-convergence,
//! input errors, statistics, the report, and an on-demand timing measurement.
use super::*;
use crate::analysis::report;
use crate::eos::{Eos, Model};
use crate::profile::Profile;
use crate::sim::streams::{Draws, SimRng};
use crate::theory::{Critical, NU_TH_DEFAULT};
use rand::SeedableRng;
use std::f64::consts::FRAC_PI_4;

const MU: f64 = 40.0;
const Z_BASE: f64 = 0.5;

/// `T_c*` of the `mu = 40` bed (Luding, `nu_th = pi/4`).
fn tc() -> f64 {
    let tc = Critical::new(&Eos::default(), MU, NU_TH_DEFAULT)
        .unwrap()
        .tc_reduced;
    assert!((tc - 2.67648).abs() < 1e-5, "T_c* = {tc}");
    tc
}

/// 200 bins of 0.5 D from `Z_BASE`.
fn edges() -> Vec<f64> {
    (0..=200).map(|i| Z_BASE + 0.5 * i as f64).collect()
}

fn exact(eos: &Eos, t: f64, z0: f64, e: &[f64]) -> Vec<f64> {
    let mut out = Vec::new();
    Profile::new(eos, MU, t, z0).unwrap().bin_means(e, &mut out);
    out
}

/// Errors for noise-free fits: 0.1% plus a floor for the empty top.
fn tight_errors(nu: &[f64]) -> Vec<f64> {
    nu.iter().map(|v| 1e-3 * v + 1e-6).collect()
}

/// Errors of the noisy data: 0.005 absolute plus 2%.
fn noise_sigma(nu: &[f64]) -> Vec<f64> {
    nu.iter().map(|v| 0.005 + 0.02 * v).collect()
}

fn noisy(nu: &[f64], sigma: &[f64], seed: u64) -> Vec<f64> {
    let mut rng = SimRng::seed_from_u64(seed ^ 0xF17);
    nu.iter()
        .zip(sigma)
        .map(|(v, s)| v + s * rng.normal_pair().0)
        .collect()
}

#[test]
fn noise_free_data_recover_t_and_z0() {
    let tc = tc();
    let e = edges();
    let mut fitted = 0;
    for model in [Model::Luding, Model::Enskog, Model::Ideal] {
        let eos = Eos::with_model(model);
        for f in [0.3, 1.0, 3.0] {
            let t = f * tc;
            if model == Model::Enskog && f < 0.5 {
                // Above its pressure maximum: the P4-only profile does not exist.
                assert!(Profile::new(&eos, MU, t, Z_BASE).is_err());
                continue;
            }
            // z0 fixed.
            let nu = exact(&eos, t, Z_BASE, &e);
            let err = tight_errors(&nu);
            let data = BinnedProfile {
                edges: &e,
                nu: &nu,
                nu_err: &err,
            };
            let spec = ModelSpec::new(&eos, MU, Z_BASE);
            let r = fit(&data, &spec, &FitOptions::default()).unwrap();
            let rel = r.temperature / t - 1.0;
            assert!(r.converged, "{model} T={t}: {}", r.status);
            assert!(rel.abs() < 1e-8, "{model} T={t}: rel {rel:e}");
            assert!(r.chi_square < 1e-6, "{model} T={t}: chi2 {}", r.chi_square);
            assert!((r.z0 - Z_BASE).abs() < 1e-15 && r.z0_err.is_none());
            // z0 free, true z0 inside the first bin (not on an edge).
            let z0 = 0.62;
            let nu = exact(&eos, t, z0, &e);
            let data = BinnedProfile {
                edges: &e,
                nu: &nu,
                nu_err: &err,
            };
            let r = fit(&data, &spec.with_free_z0(0.5), &FitOptions::default()).unwrap();
            let rel = r.temperature / t - 1.0;
            assert!(r.converged, "{model} T={t} z0 free: {}", r.status);
            assert!(rel.abs() < 1e-8, "{model} T={t} z0 free: rel {rel:e}");
            assert!((r.z0 - z0).abs() < 1e-7, "{model} T={t}: z0 {}", r.z0);
            assert_eq!(r.z0_bounds, Some((0.0, 1.0)));
            fitted += 1;
        }
    }
    assert_eq!(fitted, 8);
}

/// Fraction of trials with `|T_fit - T| <= 1σ` and `<= 2σ`; `z0` free when `z0_true` is given.
fn coverage(eos: &Eos, t: f64, z0_true: Option<f64>, trials: u64) -> (f64, f64) {
    let e = edges();
    let z0_free = z0_true.is_some();
    let nu = exact(eos, t, z0_true.unwrap_or(Z_BASE), &e);
    let sigma = noise_sigma(&nu);
    let mut spec = ModelSpec::new(eos, MU, Z_BASE);
    if z0_free {
        spec = spec.with_free_z0(0.5);
    }
    let (mut in1, mut in2) = (0, 0);
    for seed in 0..trials {
        let data_nu = noisy(&nu, &sigma, seed);
        let data = BinnedProfile {
            edges: &e,
            nu: &data_nu,
            nu_err: &sigma,
        };
        let r = fit(&data, &spec, &FitOptions::default()).unwrap();
        assert!(r.converged, "seed {seed}: {}", r.status);
        let s = r.temperature_err.expect("error estimated");
        // The reduced χ² of a correct model is 1 ± sqrt(2/(n-k)) = 1 ± 0.1.
        assert!(
            (r.reduced_chi_square - 1.0).abs() < 0.45,
            "{}",
            r.reduced_chi_square
        );
        let d = (r.temperature - t).abs();
        in1 += (d <= s) as u32;
        in2 += (d <= 2.0 * s) as u32;
    }
    (in1 as f64 / trials as f64, in2 as f64 / trials as f64)
}

#[test]
fn error_bars_are_calibrated() {
    let tc = tc();
    // Expected 68.3% and 95.4%; with 200 (100) trials the binomial spread is 3.3% (4.7%).
    // z0 = 0.5 lies on the lowest edge, a kink of χ² where many fits end (pinned there).
    for (model, f, free, trials) in [
        (Model::Luding, 1.0, None, 200),
        (Model::Luding, 0.3, Some(0.62), 100),
        (Model::Luding, 1.0, Some(0.5), 100),
        (Model::Ideal, 3.0, None, 100),
    ] {
        let (c1, c2) = coverage(&Eos::with_model(model), f * tc, free, trials);
        println!("{model} T = {f} T_c, true free z0 {free:?}: within 1σ {c1}, within 2σ {c2}");
        assert!(
            (0.55..=0.80).contains(&c1) && c2 >= 0.90,
            "{model} T = {f} T_c, true free z0 {free:?}: within 1σ {c1}, within 2σ {c2}"
        );
    }
}

#[test]
fn cost_is_finite_everywhere_and_pushes_back_from_invalid_regions() {
    let tc = tc();
    let e = edges();
    let nu = exact(&Eos::default(), tc, Z_BASE, &e);
    let sigma = noise_sigma(&nu);
    let data_nu = noisy(&nu, &sigma, 7);
    let data = BinnedProfile {
        edges: &e,
        nu: &data_nu,
        nu_err: &sigma,
    };
    let s_grid: Vec<f64> = (0..=800).map(|i| -20.0 + 0.05 * i as f64).collect();
    for model in Model::ALL {
        let eos = Eos::with_model(model);
        for spec in [
            ModelSpec::new(&eos, MU, Z_BASE),
            ModelSpec::new(&eos, MU, Z_BASE).with_free_z0(0.5),
        ] {
            let obj = objective(&data, &spec, &FitOptions::default()).unwrap();
            for u in [-800.0, -3.0, 0.0, 2.0, 800.0] {
                let costs: Vec<f64> = s_grid
                    .iter()
                    .map(|&s| {
                        let p = if obj.dim() == 2 { vec![s, u] } else { vec![s] };
                        obj.cost(&p)
                    })
                    .collect();
                for (s, c) in s_grid.iter().zip(&costs) {
                    assert!(c.is_finite() && *c >= 0.0, "{model} ln T = {s}: {c}");
                }
                // Below the T clamp (ln 1e-8 = -18.4) the cost rises towards ln T = -20.
                let below: Vec<f64> = s_grid
                    .iter()
                    .zip(&costs)
                    .filter(|(s, _)| **s < T_MIN.ln() - 0.01)
                    .map(|(_, c)| *c)
                    .collect();
                assert!(below.len() > 20);
                assert!(
                    below.windows(2).all(|w| w[0] > w[1]),
                    "{model}: not rising below the clamp"
                );
            }
            // Non-finite parameters still give a finite cost.
            assert!(obj.cost(&vec![f64::NAN; obj.dim()]).is_finite());
        }
    }
    // P4-only: below its existence boundary the cost is the penalty, above any valid χ²,
    // and rises smoothly (linearly in ln T) into the invalid region.
    let eos = Eos::with_model(Model::Enskog);
    let spec = ModelSpec::new(&eos, MU, Z_BASE);
    let obj = objective(&data, &spec, &FitOptions::default()).unwrap();
    let t_b = FRAC_PI_4 * MU / 29.156; // floor pressure = max of nu Z
    let valid = obj.cost(&[(1.01 * t_b).ln()]);
    let invalid: Vec<f64> = (1..=50)
        .map(|i| obj.cost(&[(0.99 * t_b).ln() - 0.3 * i as f64]))
        .collect();
    assert!(valid < obj.penalty_level(), "{valid}");
    assert!(invalid[0] >= obj.penalty_level());
    assert!(invalid.windows(2).all(|w| w[1] > w[0]));
    let d: Vec<f64> = invalid.windows(2).map(|w| w[1] - w[0]).collect();
    assert!(d.windows(2).all(|w| (w[1] / w[0] - 1.0).abs() < 1e-6));
}

#[test]
fn iteration_limit_is_reported_not_an_error() {
    let tc = tc();
    let e = edges();
    let eos = Eos::default();
    let nu = exact(&eos, tc, Z_BASE, &e);
    let sigma = noise_sigma(&nu);
    let data_nu = noisy(&nu, &sigma, 3);
    let data = BinnedProfile {
        edges: &e,
        nu: &data_nu,
        nu_err: &sigma,
    };
    let opts = FitOptions {
        max_iters: 2,
        ..Default::default()
    };
    for spec in [
        ModelSpec::new(&eos, MU, Z_BASE),
        ModelSpec::new(&eos, MU, Z_BASE).with_free_z0(0.5),
    ] {
        let r = fit(&data, &spec, &opts).expect("non-convergence is not an error");
        assert!(!r.converged);
        assert_eq!(r.iterations, 2);
        assert!(
            r.status.contains("Maximum number of iterations"),
            "{}",
            r.status
        );
        assert!(r.temperature.is_finite() && r.chi_square.is_finite());
        assert_eq!(r.model.len(), 200);
        assert!(report(&r, 0.1).contains("WARNING: the fit did NOT converge"));
    }
}

#[test]
fn invalid_input_gives_distinct_errors() {
    let eos = Eos::default();
    let e = edges();
    let nu = exact(&eos, 2.0, Z_BASE, &e);
    let err = tight_errors(&nu);
    let spec = ModelSpec::new(&eos, MU, Z_BASE);
    let opts = FitOptions::default();
    let run = |e: &[f64], nu: &[f64], err: &[f64], spec: &ModelSpec| {
        let data = BinnedProfile {
            edges: e,
            nu,
            nu_err: err,
        };
        fit(&data, spec, &opts).unwrap_err()
    };
    let mut reasons = Vec::new();
    for (i, bad) in [(3, 0.0), (5, -1e-3), (7, f64::NAN), (9, f64::INFINITY)] {
        let mut err2 = err.clone();
        err2[i] = bad;
        match run(&e, &nu, &err2, &spec) {
            FitError::BadUncertainty { index, reason, .. } => {
                assert_eq!(index, i);
                reasons.push(reason);
            }
            other => panic!("{other:?}"),
        }
    }
    reasons.dedup();
    assert_eq!(reasons.len(), 4, "{reasons:?}");
    assert!(matches!(
        run(&e, &nu, &err[1..], &spec),
        FitError::LengthMismatch {
            what: "nu_err",
            expected: 200,
            got: 199
        }
    ));
    assert!(matches!(
        run(&e[1..], &nu, &err, &spec),
        FitError::LengthMismatch {
            what: "edges",
            expected: 201,
            got: 200
        }
    ));
    let mut e2 = e.clone();
    e2[17] = e2[16];
    assert!(matches!(
        run(&e2, &nu, &err, &spec),
        FitError::BadEdges { index: 17, .. }
    ));
    let mut nu2 = nu.clone();
    nu2[4] = f64::NAN;
    assert!(matches!(
        run(&e, &nu2, &err, &spec),
        FitError::BadValue { index: 4, .. }
    ));
    for mu in [0.0, -3.0, f64::NAN] {
        let bad = ModelSpec { mu, ..spec };
        assert!(matches!(
            run(&e, &nu, &err, &bad),
            FitError::BadSpec { name: "mu", .. }
        ));
    }
    assert!(matches!(
        run(&e, &nu, &err, &spec.with_free_z0(0.0)),
        FitError::BadSpec {
            name: "z0 range",
            ..
        }
    ));
    assert!(matches!(
        run(&e[..3], &nu[..2], &err[..2], &spec.with_free_z0(0.5)),
        FitError::TooFewPoints { n: 2, k: 2 }
    ));
    let data = BinnedProfile {
        edges: &e,
        nu: &nu,
        nu_err: &err,
    };
    let bad_opts = FitOptions {
        scan_points: 2,
        ..opts
    };
    assert!(matches!(
        fit(&data, &spec, &bad_opts),
        Err(FitError::BadOption {
            name: "scan_points",
            ..
        })
    ));
}

#[test]
fn statistics_match_their_definitions() {
    let tc = tc();
    let e = edges();
    let eos = Eos::default();
    let nu = exact(&eos, tc, Z_BASE, &e);
    let sigma = noise_sigma(&nu);
    let data_nu = noisy(&nu, &sigma, 11);
    let data = BinnedProfile {
        edges: &e,
        nu: &data_nu,
        nu_err: &sigma,
    };
    let spec = ModelSpec::new(&eos, MU, Z_BASE);
    let r = fit(&data, &spec, &FitOptions::default()).unwrap();
    assert!(r.converged, "{}", r.status);
    let chi2: f64 = data_nu
        .iter()
        .zip(&r.model)
        .zip(&sigma)
        .map(|((v, m), s)| ((v - m) / s).powi(2))
        .sum();
    assert!((r.chi_square / chi2 - 1.0).abs() < 1e-12);
    assert!((r.reduced_chi_square - chi2 / 199.0).abs() < 1e-12 * chi2);
    let n = 200.0f64;
    let aic = n * (chi2 / n).ln() + 2.0;
    let bic = n * (chi2 / n).ln() + n.ln();
    assert!((r.aic - aic).abs() < 1e-9 && (r.bic - bic).abs() < 1e-9);
    assert_eq!((r.n_points, r.n_free), (200, 1));
    // Scan, simplex and Jacobian all count.
    assert!(r.n_evals >= 21 + r.iterations + 3, "{} evals", r.n_evals);
    assert!(r.wall_time > 0.0);
    // The best fit is a minimum of the cost: moving T by 0.1 σ raises χ² by ≈ 0.01 redchi⁻¹.
    let s = r.temperature_err.unwrap();
    let obj = objective(&data, &spec, &FitOptions::default()).unwrap();
    let chi = |t: f64| obj.chi2_with(t, Z_BASE, ACCURATE_TARGET_ERROR).unwrap();
    let h = 0.1 * s;
    let (cm, c0, cp) = (
        chi(r.temperature - h),
        chi(r.temperature),
        chi(r.temperature + h),
    );
    assert!(cm > c0 && cp > c0);
    // Independent route to σ: the curvature of χ² (Gauss–Newton drops Σ r ∂²m, which is
    // small for a good fit): σ² = 2 redchi / χ''.
    let curv = (cp - 2.0 * c0 + cm) / (h * h);
    let s_curv = (2.0 * r.reduced_chi_square / curv).sqrt();
    assert!(
        (s_curv / s - 1.0).abs() < 0.02,
        "σ {s} vs curvature {s_curv}"
    );
    // scale_covar: a common factor on all errors scales χ² but leaves the errors alone.
    let sigma3: Vec<f64> = sigma.iter().map(|s| 3.0 * s).collect();
    let data3 = BinnedProfile {
        nu_err: &sigma3,
        ..data
    };
    let r3 = fit(&data3, &spec, &FitOptions::default()).unwrap();
    assert!((r3.reduced_chi_square * 9.0 / r.reduced_chi_square - 1.0).abs() < 1e-6);
    assert!((r3.temperature - r.temperature).abs() < 1e-3 * s);
    assert!((r3.temperature_err.unwrap() / s - 1.0).abs() < 1e-3);
}

#[test]
fn a_loose_simplex_stop_is_caught_by_the_check_and_restarted() {
    let tc = tc();
    let e = edges();
    let eos = Eos::default();
    let nu = exact(&eos, tc, 0.62, &e);
    let sigma = noise_sigma(&nu);
    let data_nu = noisy(&nu, &sigma, 21);
    let data = BinnedProfile {
        edges: &e,
        nu: &data_nu,
        nu_err: &sigma,
    };
    for spec in [
        ModelSpec::new(&eos, MU, Z_BASE),
        ModelSpec::new(&eos, MU, Z_BASE).with_free_z0(0.5),
    ] {
        let reference = fit(&data, &spec, &FitOptions::default()).unwrap();
        assert!(reference.converged && reference.restarts == 0);
        // Nelder–Mead told to stop when its χ² values agree to 0.3: far from the minimum.
        let loose = FitOptions {
            sd_tolerance: 0.3,
            ..Default::default()
        };
        let r = fit(&data, &spec, &loose).unwrap();
        assert!(
            r.converged && r.restarts >= 1,
            "{} restarts: {}",
            r.restarts,
            r.status
        );
        let s = reference.temperature_err.unwrap();
        assert!((r.temperature - reference.temperature).abs() < 0.01 * s);
        let no_restart = FitOptions {
            max_restarts: 0,
            ..loose
        };
        let r = fit(&data, &spec, &no_restart).unwrap();
        assert!(!r.converged, "{}", r.status);
        assert!(
            r.status.contains("Gauss-Newton check failed"),
            "{}",
            r.status
        );
    }
}

#[test]
fn a_minimum_on_a_bin_edge_is_found_and_verified() {
    // True z0 on the lowest edge: χ² has a kink there and many noisy fits end on it.
    let tc = tc();
    let e = edges();
    let eos = Eos::default();
    let nu = exact(&eos, tc, Z_BASE, &e);
    let sigma = noise_sigma(&nu);
    let spec = ModelSpec::new(&eos, MU, Z_BASE).with_free_z0(0.5);
    let mut on_edge = 0;
    for seed in 0..40 {
        let data_nu = noisy(&nu, &sigma, seed);
        let data = BinnedProfile {
            edges: &e,
            nu: &data_nu,
            nu_err: &sigma,
        };
        let r = fit(&data, &spec, &FitOptions::default()).unwrap();
        assert!(r.converged, "seed {seed}: {}", r.status);
        assert!(
            r.iterations < 400,
            "seed {seed}: {} iterations",
            r.iterations
        );
        if r.status.contains("bin edge") {
            on_edge += 1;
            assert!((r.z0 - Z_BASE).abs() < 1e-12, "z0 {}", r.z0);
            // χ² rises both ways across the edge, also with T* re-fitted on either side.
            let obj = objective(&data, &spec, &FitOptions::default()).unwrap();
            let chi = |t: f64, z: f64| obj.chi2_with(t, z, ACCURATE_TARGET_ERROR).unwrap();
            let c0 = chi(r.temperature, r.z0);
            for dz in [-1e-3, 1e-3] {
                let best_t = (-50..=50)
                    .map(|i| chi(r.temperature * (1.0 + 2e-4 * i as f64), r.z0 + dz))
                    .fold(f64::INFINITY, f64::min);
                assert!(best_t > c0, "seed {seed}, dz {dz}: {best_t} <= {c0}");
            }
        }
    }
    assert!(on_edge >= 3, "only {on_edge} fits on the edge");
}

#[test]
fn z0_pinned_on_its_bound_is_flagged() {
    let e = edges();
    let eos = Eos::default();
    let t = 2.0;
    // True base at 1.2, outside the allowed [0, 1.0].
    let nu = exact(&eos, t, 1.2, &e);
    let err = noise_sigma(&nu);
    let data = BinnedProfile {
        edges: &e,
        nu: &nu,
        nu_err: &err,
    };
    let spec = ModelSpec::new(&eos, MU, Z_BASE).with_free_z0(0.5);
    let r = fit(&data, &spec, &FitOptions::default()).unwrap();
    assert!(
        (r.z0 - 1.0).abs() < 1e-6,
        "z0 {} {} {} {}",
        r.z0,
        r.converged,
        r.status,
        r.iterations
    );
    assert!(r.status.contains("z0 at its bound"), "{}", r.status);
}

#[test]
fn p4_only_fit_to_a_frozen_bed_stays_on_its_valid_side() {
    // Luding data at 0.3 T_c want a floor pressure the P4-only EOS cannot carry.
    let tc = tc();
    let e = edges();
    let nu = exact(&Eos::default(), 0.3 * tc, Z_BASE, &e);
    let sigma = noise_sigma(&nu);
    let data = BinnedProfile {
        edges: &e,
        nu: &nu,
        nu_err: &sigma,
    };
    let eos = Eos::with_model(Model::Enskog);
    let r = fit(
        &data,
        &ModelSpec::new(&eos, MU, Z_BASE),
        &FitOptions::default(),
    )
    .unwrap();
    let t_b = FRAC_PI_4 * MU / 29.156;
    assert!(r.temperature > 0.999 * t_b, "{}", r.temperature);
    assert!(r.chi_square.is_finite() && r.model.len() == 200);
    assert!(Profile::new(&eos, MU, r.temperature, Z_BASE).is_ok());
}

#[test]
fn report_lists_statistics_and_variables() {
    let tc = tc();
    let e = edges();
    let eos = Eos::default();
    let nu = exact(&eos, tc, 0.62, &e);
    let sigma = noise_sigma(&nu);
    let data_nu = noisy(&nu, &sigma, 5);
    let data = BinnedProfile {
        edges: &e,
        nu: &data_nu,
        nu_err: &sigma,
    };
    let fixed = fit(
        &data,
        &ModelSpec::new(&eos, MU, Z_BASE),
        &FitOptions::default(),
    )
    .unwrap();
    let text = report(&fixed, 0.1);
    for needle in [
        "[[Model]]",
        "eos=luding",
        "[[Fit Statistics]]",
        "# fitting method   = Nelder-Mead",
        &format!("# function evals   = {}", fixed.n_evals),
        "# data points      = 200",
        "# variables        = 1",
        "chi-square         = ",
        "reduced chi-square = ",
        "Akaike info crit   = ",
        "Bayesian info crit = ",
        "[[Variables]]",
        "z0: 0.5 (fixed)",
    ] {
        assert!(text.contains(needle), "missing {needle:?} in\n{text}");
    }
    let t_line = text
        .lines()
        .find(|l| l.trim_start().starts_with("T:"))
        .unwrap();
    assert!(
        t_line.contains(" +/- ") && t_line.contains("%) (init = "),
        "{t_line}"
    );
    assert!(!text.contains("WARNING") && !text.contains("[[Correlations]]"));

    let free = fit(
        &data,
        &ModelSpec::new(&eos, MU, Z_BASE).with_free_z0(0.5),
        &FitOptions::default(),
    )
    .unwrap();
    let text = report(&free, 0.1);
    println!("{}\n{text}", report(&fixed, 0.1));
    assert!(text.contains("# variables        = 2"), "{text}");
    let z_line = text
        .lines()
        .find(|l| l.trim_start().starts_with("z0:"))
        .unwrap();
    assert!(
        z_line.contains(" +/- ") && z_line.contains("(init = 0.5)"),
        "{z_line}"
    );
    let c = free.correlation.unwrap();
    assert!(c.abs() > 0.1, "correlation {c}");
    assert!(text.contains("[[Correlations]]") && text.contains(&format!("C(T, z0) = {c:+.4}")));
    assert!(!report(&free, 1.0).contains("[[Correlations]]"));
}

/// Measure the time per 200-bin fit (T free, z0 fixed): `cargo test --release --lib
/// fit_timing -- --ignored --nocapture`.
#[test]
#[ignore = "timing measurement, run on demand"]
fn fit_timing() {
    let tc = tc();
    let e = edges();
    for (model, f, free) in [
        (Model::Luding, 0.3, false),
        (Model::Luding, 1.0, false),
        (Model::Luding, 3.0, false),
        (Model::Enskog, 1.0, false),
        (Model::Ideal, 1.0, false),
        (Model::Luding, 1.0, true),
    ] {
        let eos = Eos::with_model(model);
        let nu = exact(&eos, f * tc, Z_BASE, &e);
        let sigma = noise_sigma(&nu);
        let mut spec = ModelSpec::new(&eos, MU, Z_BASE);
        if free {
            spec = spec.with_free_z0(0.5);
        }
        let mut times = Vec::new();
        let mut evals = 0;
        let trials = 200;
        let wall = Instant::now();
        for seed in 0..trials {
            let data_nu = noisy(&nu, &sigma, seed);
            let data = BinnedProfile {
                edges: &e,
                nu: &data_nu,
                nu_err: &sigma,
            };
            let r = fit(&data, &spec, &FitOptions::default()).unwrap();
            if r.wall_time > 8e-3 {
                println!(
                    "  slow seed {seed}: {:.1} ms, {} iters, {} restarts, {} evals, T {} z0 {}: {}",
                    r.wall_time * 1e3,
                    r.iterations,
                    r.restarts,
                    r.n_evals,
                    r.temperature,
                    r.z0,
                    r.status
                );
            }
            times.push(r.wall_time);
            evals += r.n_evals;
        }
        let total = wall.elapsed().as_secs_f64();
        times.sort_by(f64::total_cmp);
        println!(
            "{model} T = {f} T_c, z0 free {free}: {:.2} ms per fit (wall over {trials}), median {:.2} ms, max {:.2} ms, {:.1} evaluations",
            1e3 * total / trials as f64,
            1e3 * times[times.len() / 2],
            1e3 * times[times.len() - 1],
            evals as f64 / trials as f64
        );
    }
}

/// A model that cannot describe the data (the ideal gas on a dense bed, χ²/dof ≫ 1):
/// convergence is judged in units of the reported standard errors, which lmfit's scaling
/// makes `sqrt(χ²/dof)` times the unscaled ones, so the fit converges — at the minimum of
/// χ² along `T`, to far better than its standard error.
#[test]
fn a_poor_model_converges_in_units_of_its_scaled_errors() {
    let tc = tc();
    let e = edges();
    let nu = exact(&Eos::default(), 0.9 * tc, Z_BASE, &e);
    let err: Vec<f64> = nu.iter().map(|v| 1e-3 * v + 1e-3).collect();
    let data = BinnedProfile {
        edges: &e,
        nu: &nu,
        nu_err: &err,
    };
    let ideal = Eos::with_model(Model::Ideal);
    let spec = ModelSpec::new(&ideal, MU, Z_BASE);
    let r = fit(&data, &spec, &FitOptions::default()).unwrap();
    assert!(r.reduced_chi_square > 1e3, "{}", r.reduced_chi_square);
    assert!(r.converged, "{}", r.status);
    assert_minimum_along_t(&r, &ideal, MU, Z_BASE, &data);
}

/// χ² rises on both sides of the fitted `T` at 1% of its standard error: the fit sits at
/// the minimum (model of `eos`, `mu` layers, base `z0`).
fn assert_minimum_along_t(r: &FitResult, eos: &Eos, mu: f64, z0: f64, data: &BinnedProfile) {
    let sd = r.temperature_err.expect("an error bar");
    let chi2 = |t: f64| -> f64 {
        let mut m = Vec::new();
        Profile::new(eos, mu, t, z0)
            .unwrap()
            .bin_means(data.edges, &mut m);
        m.iter()
            .zip(data.nu)
            .zip(data.nu_err)
            .map(|((m, v), s)| ((v - m) / s).powi(2))
            .sum()
    };
    let c0 = chi2(r.temperature);
    for side in [-1.0, 1.0] {
        let c = chi2(r.temperature + side * 1e-2 * sd);
        assert!(c > c0, "T + {side} 0.01 SE: chi2 {c} <= {c0} at the fit");
    }
}

/// The slice-area profile of a Koser–Quinn run (set 5, 0.9 `T_c`, seed 1, the bed window:
/// 4 D bins from 4 D up), whose ideal-gas fit has `χ² ≈ 4.4e6`.
const BED_NU: [f64; 16] = [
    0.7820282610806781,
    0.7699173727535094,
    0.7454044143587228,
    0.70755528896864,
    0.6706021203707857,
    0.6405733023256212,
    0.6081514100258413,
    0.5659244439073625,
    0.5118438486869866,
    0.4381895578994963,
    0.335768893667841,
    0.2054250984926858,
    0.08288208079094622,
    0.02191021869319514,
    0.004357530908613201,
    0.0009652805924954721,
];
const BED_ERR: [f64; 16] = [
    0.0002391006943179614,
    0.00018236879635990844,
    0.00034421932167587397,
    0.00032940855935049496,
    0.0003416323397584395,
    0.00030573157811177997,
    0.0004461764492206706,
    0.0006441056077634679,
    0.0005603486813628788,
    0.0006588701227393195,
    0.0005698778998162636,
    0.0008434411533429402,
    0.0005561881193340676,
    0.0004903773430341288,
    0.00020428721215373335,
    7.341710991315196e-05,
];

/// With absolute tolerances this fit sat at its minimum but never met them: a simplex
/// spread of 1e-9 in a χ² of 4.4e6 is below its round-off (it stopped after 3 restarts,
/// "Maximum number of iterations reached"). Scaled by `χ²/dof` it converges.
#[test]
fn a_huge_chi_square_converges_at_its_minimum() {
    let e: Vec<f64> = (0..=16).map(|i| 4.0 + 4.0 * i as f64).collect();
    let data = BinnedProfile {
        edges: &e,
        nu: &BED_NU,
        nu_err: &BED_ERR,
    };
    let ideal = Eos::with_model(Model::Ideal);
    let mu = 36.11781555256205;
    let spec = ModelSpec::new(&ideal, mu, 4.0);
    let r = fit(&data, &spec, &FitOptions::default()).unwrap();
    assert!(r.converged, "{}", r.status);
    assert_minimum_along_t(&r, &ideal, mu, 4.0, &data);
}
