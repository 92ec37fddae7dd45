use super::*;
use crate::eos::Model;

const MU: f64 = 20.0;
const WIDTH: f64 = 20.0;
const BIN: f64 = 0.5;

fn edges() -> Vec<f64> {
    (0..=160).map(|i| i as f64 * BIN).collect()
}

/// The exact bin means of the whole bed (`MU` layers above the floor's `D/2`) at `t`.
fn bed(eos: &Eos, t: f64, mu: f64) -> Vec<f64> {
    model(eos, mu, t, 0.5, &edges()).expect("a profile")
}

/// A profile whose bins are the exact model at `t`, one block per temperature of `ts`.
fn exact_profile(eos: &Eos, t: f64, ts: &[f64]) -> StoredProfile {
    let e = edges();
    let nu = bed(eos, t, MU);
    let kappa = FRAC_PI_4 / (WIDTH * BIN);
    let blocks: Vec<Vec<f64>> = ts.iter().map(|&tb| bed(eos, tb, MU)).collect();
    let n = nu.len();
    StoredProfile {
        key: String::new(),
        settings_id: String::new(),
        edges: e,
        nu_err: nu.iter().map(|v| 1e-3 * (v + 1e-3).sqrt()).collect(),
        count_mean: nu.iter().map(|v| v / kappa).collect(),
        nu_blocks: (0..n)
            .map(|i| blocks.iter().map(|b| b[i]).collect())
            .collect(),
        block_snapshots: vec![4.0; ts.len()],
        snapshots: 4.0 * ts.len() as f64,
        blocks: ts.len() as f64,
        t_kin: (t, 0.0),
        t_kin_bin: (vec![t; n], vec![0.01 * t; n]),
        nu,
        area: false,
    }
}

fn window_of(p: &StoredProfile) -> Window {
    let first = 6; // z = 3 D
    Window {
        first,
        end: 60,
        z_base: p.edges[first],
        mu: (first..p.nu.len())
            .map(|i| p.nu[i] * (p.edges[i + 1] - p.edges[i]))
            .sum::<f64>()
            / FRAC_PI_4,
    }
}

fn settings() -> FitSettings {
    FitSettings {
        models: vec![Model::Luding],
        ..Default::default()
    }
}

#[test]
fn the_counting_model_recovers_the_bins_density_per_centre_and_the_centres() {
    let eos = Eos::with_model(Model::Luding);
    let p = exact_profile(&eos, 2.0, &[2.0, 2.0]);
    let c = Counting::of(&p).expect("counts");
    let kappa = FRAC_PI_4 / (WIDTH * BIN);
    assert!((c.kappa[10] / kappa - 1.0).abs() < 1e-9, "{}", c.kappa[10]);
    assert!((c.n / (MU * WIDTH) - 1.0).abs() < 1e-6, "N = {}", c.n);
    // Multinomial variance of a bin's mean: κ m (1 − p) / S.
    let m = 0.3;
    let pr = m / (kappa * c.n);
    let v = kappa * m * (1.0 - pr) / p.snapshots;
    assert!((c.variance(10, m) / v - 1.0).abs() < 1e-9);
}

/// Exact identities of the linearised fit: data that are the whole bed's exact profile at
/// `T + δ` fit to `T + δ` (so `U ∂m/∂T = 1` over every bin from the base up), and a change
/// of the bed's mass at fixed `T` leaves `T` unchanged (`U ∂m/∂mu = 0`), which holds only
/// with the mass term: hydrostatics makes the profile above the base depend on the mass
/// above it alone.
#[test]
fn the_influence_rows_reproduce_the_temperature_and_ignore_the_mass() {
    let eos = Eos::with_model(Model::Luding);
    let t = 2.0;
    let p = exact_profile(&eos, t, &[t, t]);
    let w = window_of(&p);
    let s = settings();
    let r = fit_window(&p, &p.nu, &w, w.mu, &s, &eos).expect("a fit");
    assert!(r.converged, "{}", r.status);
    assert!(
        (r.temperature / t - 1.0).abs() < 1e-7,
        "T = {}",
        r.temperature
    );
    let u = influence(&p, &w, &r, &eos, false).expect("influence rows");
    let dot = |d: &[f64]| -> f64 { u[0].iter().zip(&d[w.first..]).map(|(a, b)| a * b).sum() };
    let h = 1e-4;
    let dt: Vec<f64> = bed(&eos, t + h, MU)
        .iter()
        .zip(bed(&eos, t - h, MU))
        .map(|(a, b)| (a - b) / (2.0 * h))
        .collect();
    let dmu: Vec<f64> = bed(&eos, t, MU + h)
        .iter()
        .zip(bed(&eos, t, MU - h))
        .map(|(a, b)| (a - b) / (2.0 * h))
        .collect();
    assert!((dot(&dt) - 1.0).abs() < 1e-5, "U dm/dT = {}", dot(&dt));
    assert!(dot(&dmu).abs() < 1e-5, "U dm/dmu = {}", dot(&dmu));
    // Without the mass term the second identity fails by far more than that. Above the
    // window the rows are the mass term alone, `−β w_j (4/pi)` (all bins of one width).
    let c = BIN / FRAC_PI_4;
    let beta = -u[0][u[0].len() - 1] / c;
    let window_only: Vec<f64> = u[0].iter().map(|uj| uj + beta * c).collect();
    assert!(window_only[window_only.len() - 1].abs() < 1e-12);
    let dot_w: f64 = window_only
        .iter()
        .zip(&dmu[w.first..])
        .map(|(a, b)| a * b)
        .sum();
    assert!(dot_w.abs() > 1e-2, "window-only U dm/dmu = {dot_w}");
}

/// Blocks that are exact profiles at temperatures `T_b`: the block covariance of the
/// linearised estimates is the block variance of the `T_b` to first order.
#[test]
fn the_block_covariance_is_the_block_variance_of_the_temperatures() {
    let eos = Eos::with_model(Model::Luding);
    let t = 2.0;
    let ts: Vec<f64> = (0..16)
        .map(|b| t * (1.0 + 1e-4 * ((b * 7 % 16) as f64 - 7.5)))
        .collect();
    let p = exact_profile(&eos, t, &ts);
    let w = window_of(&p);
    let r = fit_window(&p, &p.nu, &w, w.mu, &settings(), &eos).expect("a fit");
    let u = influence(&p, &w, &r, &eos, false).expect("influence rows");
    let cov = block_covariance(&u, &p, w.first).expect("a covariance");
    let mean = ts.iter().sum::<f64>() / 16.0;
    let var = ts.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (16.0 * 15.0);
    assert!(
        (cov[0] / var - 1.0).abs() < 1e-3,
        "block variance {} against {var}",
        cov[0]
    );
}

#[test]
fn the_window_top_is_where_the_model_expects_too_few_centres() {
    let eos = Eos::with_model(Model::Luding);
    let p = exact_profile(&eos, 2.0, &[2.0; 16]);
    let c = Counting::of(&p).expect("counts");
    let w = window_of(&p);
    let s = settings();
    let m_all = model(&eos, w.mu, 2.0, w.z_base, &p.edges[w.first..]).expect("model");
    let end = model_top(&p, &c, &w, &s, &m_all);
    let min_mean = s.min_count * p.blocks / p.snapshots;
    assert!(c.count(end, m_all[end - w.first]) < min_mean);
    assert!(c.count(end - 1, m_all[end - 1 - w.first]) >= min_mean);
}
