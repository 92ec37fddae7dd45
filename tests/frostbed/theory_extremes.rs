//! Stiff and extreme cases of the EOS and the profile: T*/T_c* from 1e-6 to 1e6, mu from
//! 0.1 to 1e5, every model and perturbed constants. Each case checks finiteness,
//! monotonicity and the exact identities (force balance, mass by independent quadrature
//! over z, the ideal gas's exponential, Henderson at low density).

use crate::common::{integrate, rel};
use frostbed::eos::{Constants, Eos, Model};
use frostbed::profile::Profile;
use frostbed::theory::{Critical, NU_TH_DEFAULT};
use std::f64::consts::FRAC_PI_4;

const MUS: [f64; 6] = [0.1, 1.0, 20.0, 40.0, 1e3, 1e5];

fn ratios() -> Vec<f64> {
    // 1e-6 .. 1e6 in quarter decades.
    (-24..=24).map(|k| 10f64.powf(k as f64 / 4.0)).collect()
}

fn perturbed() -> Vec<(&'static str, Constants)> {
    let d = Constants::default();
    vec![
        ("default", d),
        (
            "m0+20%",
            Constants {
                m0: d.m0 * 1.2,
                ..d
            },
        ),
        (
            "m0-20%",
            Constants {
                m0: d.m0 * 0.8,
                ..d
            },
        ),
        ("nu_c=0.70", Constants { nu_c: 0.70, ..d }),
        (
            "c1,c3+10%",
            Constants {
                c1: d.c1 * 1.1,
                c3: d.c3 * 1.1,
                ..d
            },
        ),
        (
            "nu_max-1e-3",
            Constants {
                nu_max: d.nu_max - 1e-3,
                ..d
            },
        ),
    ]
}

/// All invariants of one profile.
fn check_profile(label: &str, eos: &Eos, mu: f64, t: f64) {
    let prof = Profile::new(eos, mu, t, 0.5).unwrap_or_else(|e| panic!("{label}: {e}"));
    let (nu0, gap0) = (prof.nu0(), prof.gap0());
    assert!(
        nu0 > 0.0 && nu0 < eos.nu_top() && gap0 > 0.0,
        "{label}: nu0 {nu0} gap0 {gap0}"
    );
    // Force balance, exactly: nu0 Z(nu0) = (pi/4) mu / T*.
    let e = eos.eval(prof.bottom());
    assert!(
        rel(e.pressure, FRAC_PI_4 * mu / t) < 1e-13,
        "{label}: force balance {} vs {}",
        e.pressure,
        FRAC_PI_4 * mu / t
    );
    // Bins and points over the default range: finite, in range, monotone.
    let top = prof.default_top().unwrap();
    assert!(top.is_finite() && top > 0.5, "{label}: top {top}");
    let n = 200;
    let edges: Vec<f64> = (0..=n)
        .map(|i| 0.5 + (top - 0.5) * i as f64 / n as f64)
        .collect();
    let mut means = Vec::new();
    prof.bin_means(&edges, &mut means);
    let mut pts = vec![0.0; edges.len()];
    prof.nu_at_sorted(&edges, &mut pts);
    for w in means.windows(2).chain(pts.windows(2)) {
        assert!(w[0].is_finite() && w[1].is_finite(), "{label}: non-finite");
        assert!(
            w[1] <= w[0] * (1.0 + 1e-14),
            "{label}: not monotone {} -> {}",
            w[0],
            w[1]
        );
    }
    for &v in means.iter().chain(&pts) {
        assert!(
            (0.0..eos.nu_top()).contains(&v),
            "{label}: nu {v} out of range"
        );
    }
    assert!(
        rel(pts[0], nu0) < 1e-14,
        "{label}: nu(z0) {} vs nu0 {nu0}",
        pts[0]
    );
    // Slab identity summed: bins hold the mass below the top.
    let mass_bins: f64 = means
        .iter()
        .zip(edges.windows(2))
        .map(|(m, w)| m * (w[1] - w[0]))
        .sum();
    let expect = FRAC_PI_4 * mu * (1.0 - prof.mass_above(top) / (FRAC_PI_4 * mu));
    assert!(
        rel(mass_bins, expect) < 1e-10,
        "{label}: binned mass {mass_bins} vs {expect}"
    );
}

/// Mass by adaptive quadrature of point values over z (independent of the slab identity).
fn check_mass_by_quadrature(label: &str, eos: &Eos, mu: f64, t: f64) {
    let prof = Profile::new(eos, mu, t, 0.5).unwrap();
    let total = FRAC_PI_4 * mu;
    // Integrate to where the mass above is 1e-14 of the total, then add that tail (tiny).
    let top = prof.height_of_mass_fraction(1e-14).unwrap();
    let f = |z: f64| prof.nu_at(z);
    // Split at the dense-fluid interface scale so the quadrature sees both regions.
    let knee = prof.height_of_mass_fraction(0.5).unwrap();
    let q = integrate(&f, 0.5, knee, 1e-13 * total) + integrate(&f, knee, top, 1e-13 * total);
    let got = q + 1e-14 * total;
    assert!(
        rel(got, total) < 1e-10,
        "{label}: ∫nu dz = {got} vs (pi/4) mu = {total} (rel {:e})",
        rel(got, total)
    );
}

#[test]
fn extreme_sweep_every_model_and_perturbation() {
    let mut cases = 0;
    for (name, k) in perturbed() {
        let eos = Eos::new(Model::Luding, k).unwrap();
        for &mu in &MUS {
            let tc = Critical::new(&eos, mu, NU_TH_DEFAULT).unwrap().tc_reduced;
            for r in ratios() {
                check_profile(
                    &format!("luding[{name}] mu={mu} T/Tc={r:e}"),
                    &eos,
                    mu,
                    r * tc,
                );
                cases += 1;
            }
        }
    }
    for model in [Model::Henderson, Model::Ideal, Model::Enskog] {
        let eos = Eos::with_model(model);
        for &mu in &MUS {
            let tc = Critical::new(&Eos::default(), mu, NU_TH_DEFAULT)
                .unwrap()
                .tc_reduced;
            for r in ratios() {
                let t = r * tc;
                if model == Model::Enskog && Profile::new(&eos, mu, t, 0.5).is_err() {
                    // Below its pressure maximum P4-only has no fluid state: that must be an error, not a NaN.
                    assert!(r < 1.0, "enskog fails above T_c at mu={mu} T/Tc={r}");
                    continue;
                }
                check_profile(&format!("{model} mu={mu} T/Tc={r:e}"), &eos, mu, t);
                cases += 1;
            }
        }
    }
    assert!(cases > 1500, "{cases} cases");
}

#[test]
fn mass_by_quadrature_over_z() {
    let eos = Eos::default();
    for &mu in &MUS {
        let tc = Critical::new(&eos, mu, NU_TH_DEFAULT).unwrap().tc_reduced;
        for r in [1e-6, 1e-2, 0.5, 1.0, 2.0, 1e3, 1e6] {
            check_mass_by_quadrature(&format!("mu={mu} T/Tc={r:e}"), &eos, mu, r * tc);
        }
    }
    let h = Eos::with_model(Model::Henderson);
    check_mass_by_quadrature("henderson mu=40 T*=1", &h, 40.0, 1.0);
}

#[test]
fn ideal_gas_is_exactly_exponential() {
    let eos = Eos::with_model(Model::Ideal);
    for &(mu, t) in &[(40.0, 2.0), (0.1, 1e-3), (1e5, 1e4), (1.0, 1e6)] {
        let prof = Profile::new(&eos, mu, t, 0.5).unwrap();
        let nu0 = FRAC_PI_4 * mu / t;
        assert!(rel(prof.nu0(), nu0) < 1e-15);
        for k in 0..40 {
            let dz = t * k as f64 * 0.7;
            let want = nu0 * (-dz / t).exp();
            let got = prof.nu_at(0.5 + dz);
            assert!(
                rel(got, want) < 1e-13,
                "mu={mu} t={t} k={k}: {got} vs {want}"
            );
        }
    }
}

#[test]
fn luding_agrees_with_henderson_at_low_density() {
    let (l, h) = (Eos::default(), Eos::with_model(Model::Henderson));
    for &nu in &[1e-8, 1e-4, 1e-2, 0.05, 0.1, 0.2] {
        let (zl, zh) = (l.z(nu).unwrap(), h.z(nu).unwrap());
        // Luding = Henderson - 2 b nu^4/(1-nu)^4 + m(nu)(...): the gap is the quartic term to within m(nu).
        let quartic = nu.powi(4) / (64.0 * (1.0 - nu).powi(4));
        assert!(
            (zh - zl - quartic).abs() <= 1e-15 * zh + 10.0 * l.merge(nu),
            "nu={nu}: {zl} vs {zh}"
        );
    }
    // Dilute profiles (hot beds) coincide.
    for &mu in &[1.0, 40.0] {
        let t = 1e4 * Critical::new(&l, mu, NU_TH_DEFAULT).unwrap().tc_reduced;
        let (pl, ph) = (
            Profile::new(&l, mu, t, 0.5).unwrap(),
            Profile::new(&h, mu, t, 0.5).unwrap(),
        );
        for k in 0..20 {
            let z = 0.5 + t * k as f64;
            assert!(rel(pl.nu_at(z), ph.nu_at(z)) < 1e-12, "mu={mu} z={z}");
        }
    }
}

#[test]
fn nu0_approaches_close_packing_without_cancellation() {
    let eos = Eos::default();
    let k = eos.constants();
    for &mu in &[1.0, 40.0, 1e5] {
        let tc = Critical::new(&eos, mu, NU_TH_DEFAULT).unwrap().tc_reduced;
        let mut last = f64::INFINITY;
        for r in [1e-4, 1e-6, 1e-8, 1e-10, 1e-12] {
            let prof = Profile::new(&eos, mu, r * tc, 0.5).unwrap();
            let p = FRAC_PI_4 * mu / (r * tc);
            // Leading order: Z ≈ m(nu_max) 2 nu_max h(gap)/gap, so gap ≈ 2 m(nu_max) nu_max^2 / p,
            // with relative corrections O(gap).
            let lead = 2.0 * eos.merge(k.nu_max) * k.nu_max * k.nu_max / p;
            let dev = rel(prof.gap0(), lead);
            assert!(
                prof.gap0() > 0.0 && dev < 20.0 * prof.gap0() + 1e-12,
                "mu={mu} r={r}: gap {} vs {lead}",
                prof.gap0()
            );
            assert!(prof.gap0() < last, "gap must shrink as T falls");
            last = prof.gap0();
            // Force balance evaluated from the gap holds to round-off even when nu0 rounds to nu_max.
            let e = eos.eval(prof.bottom());
            assert!(rel(e.pressure, p) < 1e-13);
        }
    }
}

#[test]
fn invalid_inputs_are_errors_not_nans() {
    let eos = Eos::default();
    for (mu, t, z0) in [
        (0.0, 1.0, 0.5),
        (-1.0, 1.0, 0.5),
        (f64::NAN, 1.0, 0.5),
        (40.0, 0.0, 0.5),
        (40.0, f64::INFINITY, 0.5),
        (40.0, 1.0, -0.1),
        (1e300, 1e-300, 0.5),
    ] {
        assert!(
            Profile::new(&eos, mu, t, z0).is_err(),
            "mu={mu} t={t} z0={z0}"
        );
    }
    let bad = [
        Constants {
            m0: 0.0,
            ..Constants::default()
        },
        Constants {
            nu_max: 1.2,
            ..Constants::default()
        },
        Constants {
            nu_c: 0.95,
            ..Constants::default()
        },
        Constants {
            a: f64::NAN,
            ..Constants::default()
        },
    ];
    for k in bad {
        assert!(Eos::new(Model::Luding, k).is_err(), "{k:?}");
    }
    assert!(eos.z(0.95).is_err() && eos.z(-0.1).is_err() && eos.z(f64::NAN).is_err());
}

#[test]
fn frozen_beds_stay_finite_down_to_the_smallest_representable_temperature() {
    // dZ/dnu ~ 1/gap^2 overflows below T* ~ 1e-153 (Luding) and ~1e-204 (Henderson); the
    // profile must not: every bin finite, force balance, and the bins hold (pi/4) mu.
    let (l, h) = (Eos::default(), Eos::with_model(Model::Henderson));
    for t in [1e-153, 1e-200, 1e-300, 4e-306] {
        for eos in [&l, &h] {
            let label = format!("{} T*={t:e}", eos.model());
            let prof = Profile::new(eos, 40.0, t, 0.5).unwrap();
            // nu0 rounds to nu_top here; the gap carries it.
            assert!(
                prof.gap0() > 0.0 && prof.gap0() < 1e-50,
                "{label}: gap0 {}",
                prof.gap0()
            );
            let e = eos.eval(prof.bottom());
            assert!(
                rel(e.pressure, FRAC_PI_4 * 40.0 / t) < 1e-13 && e.f_y.is_finite() && e.f_y > 0.0,
                "{label}: force balance {} F_y {}",
                e.pressure,
                e.f_y
            );
            // Bins from the floor, as the CLI makes them: finite, monotone, and they hold
            // the whole mass.
            let top = prof.default_top().unwrap();
            assert!(
                top.is_finite() && top > 30.0 && top < 40.0,
                "{label}: top {top}"
            );
            let n = 176;
            let edges: Vec<f64> = (0..=n).map(|i| top * i as f64 / n as f64).collect();
            let mut means = Vec::new();
            prof.bin_means(&edges, &mut means);
            let mut pts = vec![0.0; edges.len()];
            prof.nu_at_sorted(&edges, &mut pts);
            for v in &pts {
                assert!(
                    v.is_finite() && (0.0..=eos.nu_top()).contains(v),
                    "{label}: nu {v}"
                );
            }
            // A bin mean is a pressure difference over the bin: its rounding is ~ulp((pi/4) mu)
            // over the bin width, ~1e-14 of nu here.
            for v in &means {
                assert!(
                    v.is_finite() && *v >= 0.0 && *v <= eos.nu_top() * (1.0 + 1e-13),
                    "{label}: bin mean {v}"
                );
            }
            for (w, tol) in means[3..]
                .windows(2)
                .map(|w| (w, 1e-13))
                .chain(pts[3..].windows(2).map(|w| (w, 1e-14)))
            {
                assert!(w[1] <= w[0] * (1.0 + tol), "{label}: {} -> {}", w[0], w[1]);
            }
            let mass: f64 = means.iter().map(|m| m * top / n as f64).sum();
            let total = FRAC_PI_4 * 40.0;
            assert!(
                rel(mass + prof.mass_above(top), total) < 1e-12,
                "{label}: binned mass {mass} vs {total}"
            );
        }
    }
    // Too hot for a small bed: the floor pressure underflows, an error naming temperature.
    let e = Profile::new(&l, 1e-300, 1e300, 0.5)
        .unwrap_err()
        .to_string();
    assert!(
        e.starts_with("temperature = 1e300: too high for mu = 1e-300"),
        "{e}"
    );
    // Below the representable range: a clear error naming the temperature and the limit.
    for t in [3e-306, 1e-307, 1e-320] {
        let e = Profile::new(&l, 40.0, t, 0.5).unwrap_err().to_string();
        assert!(
            e.starts_with("temperature = ") && e.contains("smallest reduced temperature 3.14"),
            "{e}"
        );
    }
}

#[test]
fn hot_beds_have_finite_heights_or_an_error_naming_the_temperature() {
    for eos in [Eos::default(), Eos::with_model(Model::Ideal)] {
        // At T* = 1e307 the default top, ~13.8 T*, is still a double: bins finite, mass exact.
        let prof = Profile::new(&eos, 40.0, 1e307, 0.5).unwrap();
        let top = prof.default_top().unwrap();
        assert!(top.is_finite() && top > 1e308, "{}: top {top}", eos.model());
        let n = 100;
        let edges: Vec<f64> = (0..=n).map(|i| top / n as f64 * i as f64).collect();
        let mut means = Vec::new();
        prof.bin_means(&edges, &mut means);
        let mass: f64 = means.iter().map(|m| m * (top / n as f64)).sum();
        let total = FRAC_PI_4 * 40.0;
        assert!(
            rel(mass + prof.mass_above(top), total) < 1e-12,
            "{}: mass {mass}",
            eos.model()
        );
        // At T* = 1.7e308 it is not: an error, never an infinite height.
        let prof = Profile::new(&eos, 40.0, 1.7e308, 0.5).unwrap();
        let e = prof.default_top().unwrap_err().to_string();
        assert!(e.starts_with("temperature = 1.7e308: too high"), "{e}");
        assert!(prof.height_of_mass_fraction(1e-6).is_err());
        // Heights that are doubles still are.
        let half = prof.height_of_mass_fraction(0.5).unwrap();
        assert!(rel(half - 0.5, 1.7e308 * 2f64.ln()) < 1e-6, "{half}");
    }
}

#[test]
fn p4_only_with_b_zero_is_henderson_and_carries_any_pressure() {
    // b = 0 removes the quartic term, leaving Henderson's pole at nu = 1: no pressure maximum.
    let k = Constants {
        b: 0.0,
        ..Constants::default()
    };
    let (e, h) = (
        Eos::new(Model::Enskog, k).unwrap(),
        Eos::with_model(Model::Henderson),
    );
    assert!(!e.pressure_is_bounded() && Eos::with_model(Model::Enskog).pressure_is_bounded());
    assert!((e.nu_top() - 1.0).abs() < 1e-15);
    for t in [1.0, 1e-6, 1e-60, 1e-200] {
        let (pe, ph) = (
            Profile::new(&e, 40.0, t, 0.5).unwrap_or_else(|err| panic!("T*={t:e}: {err}")),
            Profile::new(&h, 40.0, t, 0.5).unwrap(),
        );
        assert!(
            rel(pe.gap0(), ph.gap0()) < 1e-14,
            "T*={t:e}: {} vs {}",
            pe.gap0(),
            ph.gap0()
        );
        for z in [0.5, 1.0, 10.0, 30.0] {
            let (a, b) = (pe.nu_at(z), ph.nu_at(z));
            assert!(
                rel(a, b) < 1e-13 || (a - b).abs() < 1e-300,
                "T*={t:e} z={z}: {a} vs {b}"
            );
        }
    }
    // With the default b the P4-only pressure is bounded: still an error, naming its maximum.
    let err = Profile::new(&Eos::with_model(Model::Enskog), 40.0, 1e-60, 0.5).unwrap_err();
    assert!(
        matches!(err, frostbed::profile::ProfileError::PressureTooHigh { .. }),
        "{err}"
    );
}

/// Bins wholly below the lowest centres (`z0 = D/2`) hold exactly nothing, and no bin mean
/// is negative: the slab-mass difference there used to give -7e-15 (`profile --mu 40
/// --t-over-tc 0.5`, bin [0, 0.5]) from the rounding of the total against the floor
/// pressure.
#[test]
fn bins_below_the_lowest_centres_are_exactly_empty() {
    let eos = Eos::with_model(Model::Luding);
    for (t, width) in [
        (0.5 * 2.6765, 0.5),
        (0.5 * 2.6765, 0.1),
        (0.4, 0.05),
        (30.0, 0.25),
    ] {
        let prof = Profile::new(&eos, 40.0, t, 0.5).unwrap();
        let edges: Vec<f64> = (0..=400).map(|k| k as f64 * width).collect();
        let mut means = Vec::new();
        prof.bin_means(&edges, &mut means);
        for (i, m) in means.iter().enumerate() {
            if edges[i + 1] <= 0.5 {
                assert_eq!(m.to_bits(), 0f64.to_bits(), "T* {t}, bin {i}: {m}");
            }
            assert!(*m >= 0.0, "T* {t}, bin {i}: {m}");
        }
    }
}
