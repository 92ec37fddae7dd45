//! Unit tests of the field profile. Tolerances are stated per test; the worst measured
//! differences are in docs/theory.md ("The profile in a temperature field").

use super::*;
use crate::eos::{Constants, Model};

fn luding() -> Eos {
    Eos::new(Model::Luding, Constants::default()).unwrap()
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

/// `n` bins of width `w` from `z0`.
fn edges(z0: f64, n: usize, w: f64) -> Vec<f64> {
    (0..=n).map(|i| z0 + w * i as f64).collect()
}

#[test]
fn gauss_legendre_nodes_integrate_polynomials_exactly() {
    let col = collocation();
    let wsum: f64 = col.b.iter().sum();
    assert!((wsum - 1.0).abs() < 1e-15, "{wsum}");
    // ∫_0^1 t^p = 1/(p+1) for p < 2S.
    for p in 0..2 * S {
        let v: f64 = (0..S).map(|i| col.b[i] * col.c[i].powi(p as i32)).sum();
        assert!(rel(v, 1.0 / (p as f64 + 1.0)) < 1e-14, "p = {p}: {v}");
    }
    // Collocation rows: Σ_j a_ij c_j^p = c_i^(p+1)/(p+1) for p < S.
    for i in 0..S {
        for p in 0..S {
            let v: f64 = (0..S).map(|j| col.a[i][j] * col.c[j].powi(p as i32)).sum();
            let exact = col.c[i].powi(p as i32 + 1) / (p as f64 + 1.0);
            assert!(
                (v - exact).abs() < 1e-15,
                "i = {i}, p = {p}: {v} vs {exact}"
            );
        }
    }
}

#[test]
fn constant_field_equals_the_isothermal_profile() {
    let eos = luding();
    let z0 = 0.5;
    let mut worst_bin: f64 = 0.0;
    let mut worst_nu: f64 = 0.0;
    for &(mu, t) in &[
        (40.0, 0.3),
        (40.0, 1.3382),
        (40.0, 3.0),
        (20.0, 0.4),
        (40.0, 1.0),
    ] {
        let iso = Profile::new(&eos, mu, t, z0).unwrap();
        let fp = FieldProfile::new(&eos, mu, TemperatureField::Constant(t), z0).unwrap();
        let e = edges(z0, 200, 0.35);
        let (mut a, mut b) = (Vec::new(), Vec::new());
        iso.bin_means(&e, &mut a);
        fp.bin_means(&e, &mut b);
        for (i, (x, y)) in a.iter().zip(&b).enumerate() {
            let r = rel(*y, *x);
            worst_bin = worst_bin.max(r);
            assert!(r < 1e-12, "mu {mu} T {t} bin {i}: {y} vs {x} (rel {r:e})");
        }
        for k in 0..=120 {
            let z = z0 + 0.4999 * k as f64 + 1e-3;
            let (x, y) = (iso.nu_at(z), fp.nu_at(z));
            let r = rel(y, x);
            worst_nu = worst_nu.max(r);
            assert!(r < 1e-12, "mu {mu} T {t} z {z}: nu {y} vs {x} (rel {r:e})");
            let (mx, my) = (iso.mass_above(z), fp.q_at(z));
            assert!(rel(my, mx) < 1e-12, "mu {mu} T {t} z {z}: q {my} vs {mx}");
        }
        assert!(fp.nu_at(z0 - 1e-9).abs() < f64::MIN_POSITIVE);
        eprintln!("mu {mu} T {t}: {} panels", fp.panel_count());
        let top = iso.default_top().unwrap();
        assert!(
            (fp.z_top() - top).abs() < 1e-12 * top,
            "mu {mu} T {t}: top {} vs {top}",
            fp.z_top()
        );
    }
    eprintln!("isothermal limit: worst bin {worst_bin:e}, worst nu {worst_nu:e}");
}

/// Fields the mass and force-balance tests run over (Luding EOS).
fn fields() -> Vec<(f64, TemperatureField)> {
    vec![
        (
            40.0,
            TemperatureField::Linear {
                t0: 0.5,
                slope: 0.05,
            },
        ),
        (
            40.0,
            TemperatureField::Linear {
                t0: 2.0,
                slope: -0.02,
            },
        ),
        (
            20.0,
            TemperatureField::Linear {
                t0: 0.1,
                slope: 0.3,
            },
        ),
        (
            40.0,
            TemperatureField::Power {
                t0: 0.4,
                z_scale: 10.0,
                exponent: 0.7,
            },
        ),
        (
            40.0,
            TemperatureField::Power {
                t0: 3.0,
                z_scale: 5.0,
                exponent: -0.3,
            },
        ),
        (
            40.0,
            TemperatureField::Tabulated(
                TemperatureTable::new(vec![2.0, 6.0, 15.0], vec![0.4, 0.9, 1.5]).unwrap(),
            ),
        ),
    ]
}

#[test]
fn bin_masses_add_up_to_the_mass_below_the_top() {
    let eos = luding();
    let z0 = 0.5;
    let mut worst: f64 = 0.0;
    let mut gauss_bins = 0;
    for (mu, field) in fields() {
        let fp = FieldProfile::new(&eos, mu, field.clone(), z0).unwrap();
        let top = fp.z_top();
        // Fine bins at the dense bottom (some hold < CANCEL_RATIO of the mass above: the
        // Gauss–Legendre branch), then coarse bins up to the top.
        let mut e: Vec<f64> = (0..100).map(|i| z0 + 0.01 * i as f64).collect();
        let n = 200;
        e.extend((0..=n).map(|i| (z0 + 1.0) + (top - z0 - 1.0) * i as f64 / n as f64));
        *e.last_mut().unwrap() = top;
        let mut out = Vec::new();
        fp.bin_means(&e, &mut out);
        let flagged = e
            .windows(2)
            .filter(|w| fp.q_at(w[0]) - fp.q_at(w[1]) < CANCEL_RATIO * fp.q_at(w[0]))
            .count();
        gauss_bins += flagged;
        let sum: f64 = out
            .iter()
            .zip(e.windows(2))
            .map(|(m, w)| m * (w[1] - w[0]))
            .sum();
        let exact = FRAC_PI_4 * mu * (1.0 - MASS_CUTOFF);
        let r = rel(sum, exact);
        worst = worst.max(r);
        assert!(r < 1e-12, "{field:?}: {sum} vs {exact} (rel {r:e})");
    }
    // The Gauss–Legendre branch was exercised (the fine bottom bins of the cold beds).
    assert!(gauss_bins >= 100, "{gauss_bins}");
    eprintln!("mass: worst {worst:e} ({gauss_bins} Gauss–Legendre bins)");
}

#[test]
fn the_floor_carries_the_weight() {
    let eos = luding();
    for (mu, field) in fields() {
        let fp = FieldProfile::new(&eos, mu, field.clone(), 0.5).unwrap();
        let p = fp.bottom();
        let z = eos.eval(p).z;
        let lhs = p.nu * z * fp.temperature_at(0.5);
        let r = rel(lhs, FRAC_PI_4 * mu);
        assert!(r < 8.0 * EPS, "{field:?}: {lhs} (rel {r:e})");
        assert!(rel(fp.nu_at(0.5), p.nu) < 4.0 * EPS);
        assert!(rel(fp.q_at(0.5), FRAC_PI_4 * mu) < EPS);
    }
}

#[test]
fn local_force_balance_dq_dz_is_minus_nu() {
    let eos = luding();
    let field = TemperatureField::Linear {
        t0: 0.5,
        slope: 0.05,
    };
    let fp = FieldProfile::new(&eos, 40.0, field, 0.5).unwrap();
    let d = 1e-4;
    let mut worst: f64 = 0.0;
    let mut z = 0.6;
    while z < fp.z_top() - 1.0 {
        let nu = fp.nu_at(z);
        if nu > 1e-3 {
            let dq = (fp.q_at(z + d) - fp.q_at(z - d)) / (2.0 * d);
            let r = rel(-dq, nu);
            worst = worst.max(r);
            assert!(r < 1e-8, "z = {z}: dq/dz = {dq} vs -nu = {}", -nu);
        }
        z += 0.37;
    }
    assert!(worst > 0.0);
    eprintln!("local force balance: worst {worst:e}");
}

/// Ideal gas in `T = t0 + s (z - z0)`: `d ln q/dz = -1/T`, so `q = q0 (T/t0)^(-1/s)` and
/// `nu = q/T = (q0/t0) (T/t0)^(-1 - 1/s)`.
#[test]
fn ideal_gas_in_a_linear_field_is_a_power_law() {
    let eos = Eos::new(Model::Ideal, Constants::default()).unwrap();
    let (mu, z0) = (40.0, 0.5);
    let q0 = FRAC_PI_4 * mu;
    let mut worst: f64 = 0.0;
    for &(t0, s) in &[(1.0, 0.2), (2.0, -0.05), (0.3, 1.5), (0.7, 0.0)] {
        let fp =
            FieldProfile::new(&eos, mu, TemperatureField::Linear { t0, slope: s }, z0).unwrap();
        let q = |z: f64| {
            if s.abs() > 0.0 {
                q0 * ((t0 + s * (z - z0)) / t0).powf(-1.0 / s)
            } else {
                q0 * (-(z - z0) / t0).exp()
            }
        };
        let top = fp.z_top();
        for i in 1..400 {
            let z = z0 + (top - z0) * i as f64 / 400.0;
            let t = t0 + s * (z - z0);
            let (qe, ne) = (q(z), q(z) / t);
            let (rq, rn) = (rel(fp.q_at(z), qe), rel(fp.nu_at(z), ne));
            worst = worst.max(rq).max(rn);
            assert!(
                rq < 1e-12 && rn < 1e-12,
                "t0 {t0} s {s} z {z}: q rel {rq:e}, nu rel {rn:e}"
            );
        }
        // Bins from the exact slab identity.
        let e = edges(z0, 100, (top - z0) / 100.0);
        let mut out = Vec::new();
        fp.bin_means(&e, &mut out);
        for (m, w) in out.iter().zip(e.windows(2)) {
            let exact = (q(w[0]) - q(w[1])) / (w[1] - w[0]);
            assert!(rel(*m, exact) < 1e-12, "t0 {t0} s {s} bin at {}", w[0]);
        }
        // The top is where q falls to MASS_CUTOFF q0.
        assert!(rel(q(top), MASS_CUTOFF * q0) < 1e-12, "t0 {t0} s {s}");
    }
    eprintln!("ideal linear: worst {worst:e}");
}

/// Ideal gas in `T = t0 (1 + ζ/L)^a`: `ln(q/q0) = -L [(1 + ζ/L)^(1-a) - 1] / (t0 (1 - a))`.
#[test]
fn ideal_gas_in_a_power_field() {
    let eos = Eos::new(Model::Ideal, Constants::default()).unwrap();
    let (mu, z0) = (20.0, 0.5);
    let q0 = FRAC_PI_4 * mu;
    let mut worst: f64 = 0.0;
    for &(t0, l, a) in &[(1.0, 4.0, 0.5), (0.5, 2.0, -0.4), (0.8, 10.0, 0.9)] {
        let field = TemperatureField::Power {
            t0,
            z_scale: l,
            exponent: a,
        };
        let fp = FieldProfile::new(&eos, mu, field, z0).unwrap();
        let q = |z: f64| {
            let x = 1.0 + (z - z0) / l;
            q0 * (-l * (x.powf(1.0 - a) - 1.0) / (t0 * (1.0 - a))).exp()
        };
        let top = fp.z_top();
        for i in 1..300 {
            let z = z0 + (top - z0) * i as f64 / 300.0;
            let r = rel(fp.q_at(z), q(z));
            worst = worst.max(r);
            assert!(r < 1e-12, "t0 {t0} L {l} a {a} z {z}: rel {r:e}");
        }
    }
    eprintln!("ideal power: worst {worst:e}");
    // With a > 1 the integral of 1/T converges: q never falls below q0 e^(-L/(t0 (a-1)))
    // (here 3.7e-6 q0 > MASS_CUTOFF q0), so there is no top.
    let field = TemperatureField::Power {
        t0: 0.8,
        z_scale: 10.0,
        exponent: 2.0,
    };
    match FieldProfile::new(&eos, mu, field, z0) {
        Err(ProfileError::Field {
            parameter, reason, ..
        }) => {
            assert_eq!(parameter, "exponent");
            assert!(reason.contains("does not reach its top"), "{reason}");
        }
        other => panic!("expected a field error, got {other:?}"),
    }
}

/// A table `T = t1` below `h1`, linear to `t2` at `h2`, `t2` above: the ideal gas is
/// exponential, then a power law, then exponential again (the kinks are stepped onto).
#[test]
fn ideal_gas_in_a_tabulated_field_with_kinks() {
    let eos = Eos::new(Model::Ideal, Constants::default()).unwrap();
    let (mu, z0) = (40.0, 0.5);
    let q0 = FRAC_PI_4 * mu;
    let (h1, t1, h2, t2) = (2.0, 0.6, 5.0, 1.5);
    let tab = TemperatureTable::new(vec![h1, h2], vec![t1, t2]).unwrap();
    let fp = FieldProfile::new(&eos, mu, TemperatureField::Tabulated(tab), z0).unwrap();
    let s = (t2 - t1) / (h2 - h1);
    let q = |z: f64| {
        if z <= h1 {
            q0 * (-(z - z0) / t1).exp()
        } else {
            let q1 = q0 * (-(h1 - z0) / t1).exp();
            if z <= h2 {
                q1 * ((t1 + s * (z - h1)) / t1).powf(-1.0 / s)
            } else {
                let q2 = q1 * (t2 / t1).powf(-1.0 / s);
                q2 * (-(z - h2) / t2).exp()
            }
        }
    };
    let top = fp.z_top();
    // The steps end on the kinks (two table heights inside the range): without that, step
    // control alone also reaches 1e-12 here, but with ~140 panels instead of ~24.
    assert!(h2 < top);
    for h in [h1, h2] {
        assert!(
            fp.panels.iter().any(|p| (p.z.0 - h).abs() < 1e-13),
            "no panel starts at the kink {h}"
        );
    }
    assert!(fp.panel_count() <= 40, "{} panels", fp.panel_count());
    let mut worst: f64 = 0.0;
    for i in 1..500 {
        let z = z0 + (top - z0) * i as f64 / 500.0;
        let r = rel(fp.q_at(z), q(z));
        worst = worst.max(r);
        assert!(r < 1e-12, "z {z}: {} vs {} (rel {r:e})", fp.q_at(z), q(z));
    }
    eprintln!("ideal table: worst {worst:e}");
    for z in [h1, h2, h1 - 1e-9, h2 + 1e-9] {
        assert!(rel(fp.q_at(z), q(z)) < 1e-12, "z {z}");
    }
    assert!(rel(fp.temperature_at(3.5), t1 + s * 1.5) < 1e-15);
    assert!(rel(fp.temperature_at(0.0), t1) < 1e-15);
    assert!(rel(fp.temperature_at(100.0), t2) < 1e-15);
}

/// A table sampling a linear field gives the linear field's profile (Luding EOS).
#[test]
fn a_table_of_a_linear_field_is_the_linear_field() {
    let eos = luding();
    let (t0, s, z0) = (0.5, 0.05, 0.5);
    let lin = FieldProfile::new(&eos, 40.0, TemperatureField::Linear { t0, slope: s }, z0).unwrap();
    let hs: Vec<f64> = (0..30).map(|i| z0 + 3.0 * i as f64).collect();
    let ts: Vec<f64> = hs.iter().map(|h| t0 + s * (h - z0)).collect();
    assert!(*hs.last().unwrap() > lin.z_top());
    let tab = TemperatureField::Tabulated(TemperatureTable::new(hs, ts).unwrap());
    let fp = FieldProfile::new(&eos, 40.0, tab, z0).unwrap();
    let e = edges(z0, 150, 0.3);
    let (mut a, mut b) = (Vec::new(), Vec::new());
    lin.bin_means(&e, &mut a);
    fp.bin_means(&e, &mut b);
    for (i, (x, y)) in a.iter().zip(&b).enumerate() {
        assert!(rel(*y, *x) < 1e-12, "bin {i}: {y} vs {x}");
    }
}

#[test]
fn bad_fields_are_refused_with_the_parameter_named() {
    let eos = luding();
    let name = |r: Result<FieldProfile, ProfileError>| match r {
        Err(ProfileError::Field { parameter, .. }) => parameter,
        Err(e) => panic!("unexpected error {e}"),
        Ok(_) => panic!("accepted"),
    };
    let new = |f| FieldProfile::new(&eos, 40.0, f, 0.5);
    assert_eq!(name(new(TemperatureField::Constant(0.0))), "t");
    assert_eq!(name(new(TemperatureField::Constant(-1.0))), "t");
    assert_eq!(name(new(TemperatureField::Constant(f64::NAN))), "t");
    assert_eq!(
        name(new(TemperatureField::Linear {
            t0: f64::INFINITY,
            slope: 0.1
        })),
        "t0"
    );
    assert_eq!(
        name(new(TemperatureField::Linear {
            t0: 1.0,
            slope: f64::NAN
        })),
        "slope"
    );
    let power = |t0, z_scale, exponent| TemperatureField::Power {
        t0,
        z_scale,
        exponent,
    };
    assert_eq!(name(new(power(-0.5, 1.0, 1.0))), "t0");
    assert_eq!(name(new(power(0.5, 0.0, 1.0))), "z_scale");
    assert_eq!(name(new(power(0.5, 1.0, f64::INFINITY))), "exponent");
    // A falling field that reaches T = 0 inside the bed (it needs ~40 D, T = 0 at 1.5 D).
    let err = new(TemperatureField::Linear {
        t0: 1.0,
        slope: -1.0,
    })
    .unwrap_err();
    match &err {
        ProfileError::Field {
            parameter, reason, ..
        } => {
            assert_eq!(parameter, "slope");
            assert!(reason.contains("> 0 up to the top"), "{reason}");
        }
        e => panic!("unexpected error {e}"),
    }
    // Tables.
    let tab = |h: Vec<f64>, t: Vec<f64>| match TemperatureTable::new(h, t) {
        Err(ProfileError::Field { parameter, .. }) => parameter,
        other => panic!("expected a field error, got {other:?}"),
    };
    assert_eq!(tab(vec![1.0, 3.0, 2.0], vec![1.0; 3]), "heights[2]");
    assert_eq!(tab(vec![1.0, 1.0], vec![1.0; 2]), "heights[1]");
    assert_eq!(tab(vec![1.0, f64::NAN], vec![1.0; 2]), "heights[1]");
    assert_eq!(tab(vec![1.0, 2.0], vec![1.0, 0.0]), "temperatures[1]");
    assert_eq!(
        tab(vec![1.0, 2.0], vec![f64::INFINITY, 1.0]),
        "temperatures[0]"
    );
    assert_eq!(tab(vec![1.0, 2.0], vec![1.0]), "temperatures");
    assert_eq!(tab(vec![], vec![]), "heights");
    // Inputs of the profile itself.
    assert!(matches!(
        FieldProfile::new(&eos, -1.0, TemperatureField::Constant(1.0), 0.5),
        Err(ProfileError::InvalidInput { name: "mu", .. })
    ));
    assert!(matches!(
        FieldProfile::new(&eos, 40.0, TemperatureField::Constant(1.0), f64::NAN),
        Err(ProfileError::InvalidInput { name: "z0", .. })
    ));
    // The Enskog (P4-only) fluid cannot carry a cold floor: its own error passes through.
    let enskog = Eos::with_model(Model::Enskog);
    assert!(matches!(
        FieldProfile::new(&enskog, 40.0, TemperatureField::Constant(0.3), 0.5),
        Err(ProfileError::PressureTooHigh { .. })
    ));
}

/// Timing of one solve and one 200-bin evaluation (run with `--ignored --nocapture`).
#[test]
#[ignore]
fn timing() {
    let eos = luding();
    for field in [
        TemperatureField::Constant(1.0),
        TemperatureField::Linear {
            t0: 0.5,
            slope: 0.05,
        },
    ] {
        let t = std::time::Instant::now();
        let fp = FieldProfile::new(&eos, 40.0, field.clone(), 0.5).unwrap();
        let solve = t.elapsed();
        let t = std::time::Instant::now();
        let mut out = Vec::new();
        fp.bin_means(&edges(0.5, 200, 0.35), &mut out);
        eprintln!(
            "{field:?}: solve {solve:?} ({} panels), 200 bins {:?}",
            fp.panel_count(),
            t.elapsed()
        );
    }
}

/// A measured table (`t_kin_bin` of the fluid window of `set5-T0.60-s1` of the
/// koser-quinn store: 47 bins of 0.5 D from 31 D, mu 10.0568 above): its jagged steps once
/// made the step onto a table height diverge; the step is now retried shorter.
#[test]
fn a_jagged_measured_table_is_solved() {
    let heights: Vec<f64> = (0..47).map(|i| 31.25 + 0.5 * i as f64).collect();
    let temps = vec![
        1.6034418720007442,
        1.5860436946086696,
        1.5842523692333477,
        1.597649322189771,
        1.6046509440443597,
        1.5864376595924734,
        1.5825787921959422,
        1.572075739287761,
        1.574551285123872,
        1.5977222846817032,
        1.5912706917436281,
        1.5924112934559644,
        1.601042640333652,
        1.6172584684150795,
        1.577189500298631,
        1.5759338175632396,
        1.6133707017267682,
        1.5925843199295109,
        1.5897844446924663,
        1.6298273366416072,
        1.6030544740292112,
        1.5800781963910524,
        1.6103123987047898,
        1.578618105089121,
        1.6140635244902908,
        1.615133783462122,
        1.6117583870760803,
        1.5776667402802007,
        1.624359956327912,
        1.5967947114039698,
        1.574968014082155,
        1.5664760229656727,
        1.5916808482455325,
        1.5740485106239408,
        1.6637363743585785,
        1.6372149942790128,
        1.6019445651344861,
        1.5540012390324964,
        1.6480593273089623,
        1.6385547846088349,
        1.5383047387585385,
        1.4596035761486208,
        1.6649487516071988,
        1.4580269807310289,
        1.4111147093516407,
        1.4659033061589777,
        1.3423005085992366,
    ];
    let field = TemperatureField::Tabulated(TemperatureTable::new(heights, temps).unwrap());
    let eos = luding();
    let mu = 10.056_752_706_078_273;
    let fp = FieldProfile::new(&eos, mu, field, 31.0).expect("the measured field solves");
    let e = edges(31.0, 400, 0.25);
    let mut m = Vec::new();
    fp.bin_means(&e, &mut m);
    let mass: f64 = m.iter().map(|v| v * 0.25).sum::<f64>() + fp.q_at(*e.last().unwrap());
    assert!(
        rel(mass, FRAC_PI_4 * mu) < 1e-12,
        "{}",
        rel(mass, FRAC_PI_4 * mu)
    );
}

/// The inverse of the mass above: `q(z(f)) = f (pi/4) mu` to 1e-10 relative over the
/// solved range and in the isothermal continuation, and `z(1) = z0`.
#[test]
fn the_height_of_a_mass_fraction_inverts_the_mass_above() {
    let eos = luding();
    let p = FieldProfile::new(
        &eos,
        12.0,
        TemperatureField::Linear {
            t0: 1.5,
            slope: 0.04,
        },
        0.5,
    )
    .unwrap();
    let total = FRAC_PI_4 * 12.0;
    assert_eq!(
        p.height_of_mass_fraction(1.0).unwrap().to_bits(),
        0.5f64.to_bits()
    );
    let mut last = 0.5;
    for f in [
        0.999,
        0.9,
        0.5,
        0.2,
        1e-2,
        1e-4,
        0.5 * MASS_CUTOFF,
        1e-3 * MASS_CUTOFF,
    ] {
        let z = p.height_of_mass_fraction(f).unwrap();
        assert!(z > last, "{f}: {z} after {last}");
        last = z;
        let q = p.q_at(z);
        assert!(
            rel(q, f * total) < 1e-10,
            "{f}: q(z) = {q} vs {}",
            f * total
        );
    }
    assert!(p.height_of_mass_fraction(0.0).is_err());
    assert!(p.height_of_mass_fraction(1.5).is_err());
}
