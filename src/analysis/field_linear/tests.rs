use super::*;
use crate::eos::Model;
use crate::profile::Profile;

/// Bins of 0.5 D from `z0` over `height` D.
fn edges(z0: f64, height: f64) -> Vec<f64> {
    (0..=(2.0 * height) as usize)
        .map(|i| z0 + 0.5 * i as f64)
        .collect()
}

fn model_means(eos: &Eos, mu: f64, field: TemperatureField, z0: f64, e: &[f64]) -> Vec<f64> {
    let p = FieldProfile::new(eos, mu, field, z0).unwrap();
    let mut m = Vec::new();
    p.bin_means(e, &mut m);
    m
}

/// Noiseless bin means of a known linear field are recovered to ~1e-6 relative, from the
/// isothermal start, with the fit converged and `χ²` at round-off.
#[test]
fn a_noiseless_linear_field_is_recovered() {
    let eos = Eos::with_model(Model::Luding);
    let (mu, z0) = (12.0, 4.0);
    let e = edges(z0, 30.0);
    for (t0, slope) in [(2.0, 0.05), (3.0, -0.03), (1.2, 0.2)] {
        let nu = model_means(&eos, mu, TemperatureField::Linear { t0, slope }, z0, &e);
        let err: Vec<f64> = nu.iter().map(|v| 1e-3 * (v.sqrt() + 1e-2)).collect();
        let data = BinnedProfile {
            edges: &e,
            nu: &nu,
            nu_err: &err,
        };
        let f = fit_linear_field(&eos, &data, mu, z0, None, &FitOptions::default()).unwrap();
        assert!(f.converged, "{}", f.status);
        assert!((f.t0 / t0 - 1.0).abs() < 1e-6, "t0 {} vs {t0}", f.t0);
        assert!(
            (f.slope - slope).abs() < 1e-6 * slope.abs().max(t0 / 30.0),
            "slope {} vs {slope}",
            f.slope
        );
        assert!(f.chi2 < 1e-6, "{}", f.chi2);
        assert_eq!(f.n_points, e.len() - 1);
    }
}

/// Isothermal data give `slope = 0` and the isothermal `T`.
#[test]
fn isothermal_data_recover_the_isothermal_temperature() {
    let eos = Eos::with_model(Model::Luding);
    let (mu, z0, t) = (10.0, 3.0, 1.7);
    let e = edges(z0, 25.0);
    let iso = Profile::new(&eos, mu, t, z0).unwrap();
    let mut nu = Vec::new();
    iso.bin_means(&e, &mut nu);
    let err = vec![2e-3; nu.len()];
    let data = BinnedProfile {
        edges: &e,
        nu: &nu,
        nu_err: &err,
    };
    let f = fit_linear_field(&eos, &data, mu, z0, None, &FitOptions::default()).unwrap();
    assert!(f.converged, "{}", f.status);
    assert!((f.t0 / t - 1.0).abs() < 1e-6, "{}", f.t0);
    assert!(f.slope.abs() < 1e-6 * t, "{}", f.slope);
    assert!((f.t_start / t - 1.0).abs() < 1e-4, "{}", f.t_start);
}

/// Bad input is refused with the input named.
#[test]
fn bad_input_names_the_input() {
    let eos = Eos::with_model(Model::Luding);
    let e = edges(3.0, 5.0);
    let nu = vec![0.3; 10];
    let mut err = vec![0.01; 10];
    let run = |e: &[f64], nu: &[f64], err: &[f64], mu: f64, z: f64| {
        let data = BinnedProfile {
            edges: e,
            nu,
            nu_err: err,
        };
        fit_linear_field(&eos, &data, mu, z, None, &FitOptions::default())
            .unwrap_err()
            .to_string()
    };
    assert!(run(&e[..3], &nu[..2], &err[..2], 5.0, 3.0).contains("window"));
    assert!(run(&e, &nu, &err, -1.0, 3.0).contains("mu_window"));
    assert!(run(&e, &nu, &err, 5.0, 3.5).contains("z_base"));
    err[4] = 0.0;
    let m = run(&e, &nu, &err, 5.0, 3.0);
    assert!(m.starts_with("nu_err[4]"), "{m}");
    err[4] = 0.01;
    let mut bad = nu.clone();
    bad[2] = f64::NAN;
    assert!(run(&e, &bad, &err, 5.0, 3.0).starts_with("nu[2]"));
    let data = BinnedProfile {
        edges: &e,
        nu: &nu,
        nu_err: &err,
    };
    let m = fit_linear_field(
        &eos,
        &data,
        5.0,
        3.0,
        Some((-1.0, 0.0)),
        &FitOptions::default(),
    )
    .unwrap_err()
    .to_string();
    assert!(m.starts_with("start"), "{m}");
}

/// A falling field whose start would reach `T = 0` below the profile's top is penalised,
/// not an error: the fit still finds the data's (rising) field.
#[test]
fn a_start_in_a_field_without_profile_is_pushed_back() {
    let eos = Eos::with_model(Model::Luding);
    let (mu, z0) = (8.0, 3.0);
    let e = edges(z0, 20.0);
    let nu = model_means(
        &eos,
        mu,
        TemperatureField::Linear {
            t0: 1.5,
            slope: 0.02,
        },
        z0,
        &e,
    );
    let err = vec![1e-3; nu.len()];
    let data = BinnedProfile {
        edges: &e,
        nu: &nu,
        nu_err: &err,
    };
    let f = fit_linear_field(
        &eos,
        &data,
        mu,
        z0,
        Some((1.5, -0.07)),
        &FitOptions::default(),
    )
    .unwrap();
    assert!(f.converged, "{}", f.status);
    assert!(
        (f.t0 / 1.5 - 1.0).abs() < 1e-6 && (f.slope - 0.02).abs() < 1e-6,
        "{f:?}"
    );
}
