//! Agreement with the independent 50-digit mpmath computation in
//! `tests/reference/reference.json` (made by `tests/reference/make_reference.py`, which
//! shares no code with frostbed; see `tests/reference/README.md`). Library and CLI
//! outputs must agree to 1e-10 relative or better; most agree to ~1e-14.

use crate::common::{frostbed_json, rel};
use frostbed::eos::{Eos, Model};
use frostbed::profile::Profile;
use frostbed::theory::Critical;
use serde_json::Value;

const REFERENCE: &str = include_str!("../reference/reference.json");
const TOL: f64 = 1e-10;

fn reference() -> Value {
    serde_json::from_str(REFERENCE).expect("reference.json parses")
}

fn f(v: &Value) -> f64 {
    v.as_f64().unwrap_or_else(|| panic!("not a number: {v}"))
}

fn model(v: &Value) -> Model {
    v.as_str().unwrap().parse().unwrap()
}

#[test]
fn eos_values_match() {
    let r = reference();
    let mut worst = 0.0f64;
    let mut n = 0;
    for e in r["eos"].as_array().unwrap() {
        let eos = Eos::with_model(model(&e["model"]));
        let nu = f(&e["nu"]);
        if nu >= eos.nu_top() {
            // P4-only beyond its pressure maximum is not a fluid state: frostbed refuses it.
            assert!(eos.z(nu).is_err());
            continue;
        }
        let p = eos.point(nu).unwrap();
        let ev = eos.eval(&p);
        // Near the pole the input nu itself (a double, vs the reference's exact decimal) is
        // amplified by the condition number of 1/gap^2, 2 nu/gap; the tolerance scales with it.
        let tol = 1e-13 * (1.0 + 2.0 * nu / p.gap);
        for (got, key) in [(ev.z, "z"), (ev.dz, "dz_dnu"), (ev.f - p.ln_nu, "g")] {
            let want = f(&e[key]);
            let d = rel(got, want);
            assert!(
                d < tol,
                "{} nu={nu} {key}: {got} vs {want} ({d:e}, tol {tol:e})",
                e["model"]
            );
            worst = worst.max(d);
        }
        if e["model"] == "luding" {
            assert!(rel(eos.p4(nu), f(&e["p4"])) < 1e-13);
            assert!(rel(eos.p_dense(nu), f(&e["p_dense"])) < 1e-13);
            assert!(rel(eos.merge(nu), f(&e["merge"])) < 1e-13);
        }
        n += 1;
    }
    assert!(n > 60, "{n} EOS values compared");
    eprintln!("EOS: {n} values, worst relative difference {worst:e}");
}

#[test]
fn nu0_and_gap_match_over_the_extreme_grid() {
    let r = reference();
    let eos = Eos::default();
    let (mut worst_nu, mut worst_gap) = (0.0f64, 0.0f64);
    for c in r["nu0"].as_array().unwrap() {
        let (mu, t) = (f(&c["mu"]), f(&c["t_reduced"]));
        let prof = Profile::new(&eos, mu, t, 0.5).unwrap();
        let (dn, dg) = (
            rel(prof.nu0(), f(&c["nu0"])),
            rel(prof.gap0(), f(&c["gap"])),
        );
        assert!(
            dn < TOL && dg < TOL,
            "mu={mu} T*={t}: nu0 {dn:e} gap {dg:e}"
        );
        worst_nu = worst_nu.max(dn);
        worst_gap = worst_gap.max(dg);
    }
    eprintln!("nu0: worst {worst_nu:e}; gap: worst {worst_gap:e}");
}

#[test]
fn profiles_points_and_bins_match() {
    let r = reference();
    let mut worst = 0.0f64;
    for c in r["profiles"].as_array().unwrap() {
        let eos = Eos::with_model(model(&c["model"]));
        let (mu, t, z0) = (f(&c["mu"]), f(&c["t_reduced"]), f(&c["z0"]));
        let prof = Profile::new(&eos, mu, t, z0).unwrap();
        let label = format!("{} mu={mu} T*={t}", c["model"]);
        assert!(rel(prof.nu0(), f(&c["nu0"])) < TOL, "{label} nu0");
        for p in c["points"].as_array().unwrap() {
            let (z, want) = (f(&p[0]), f(&p[1]));
            let d = rel(prof.nu_at(z), want);
            assert!(
                d < TOL,
                "{label} z={z}: {} vs {want} ({d:e})",
                prof.nu_at(z)
            );
            if d > 1e-12 {
                eprintln!("{label} z={z}: nu={want} rel {d:e}");
            }
            worst = worst.max(d);
        }
        let edges: Vec<f64> = c["bin_edges"].as_array().unwrap().iter().map(f).collect();
        let mut means = Vec::new();
        prof.bin_means(&edges, &mut means);
        for (i, (got, want)) in means
            .iter()
            .zip(c["bin_means"].as_array().unwrap())
            .enumerate()
        {
            let d = rel(*got, f(want));
            assert!(d < TOL, "{label} bin {i}: {got} vs {} ({d:e})", f(want));
            if d > 1e-12 {
                eprintln!(
                    "{label} bin {i} [{}, {}]: {got} rel {d:e}",
                    edges[i],
                    edges[i + 1]
                );
            }
            worst = worst.max(d);
        }
        for b in c["bins_below_z0"].as_array().unwrap() {
            let mut m = Vec::new();
            prof.bin_means(&[f(&b[0]), f(&b[1])], &mut m);
            assert!(rel(m[0], f(&b[2])) < TOL, "{label} straddling bin {b}");
        }
    }
    eprintln!("profiles: worst relative difference {worst:e}");
}

#[test]
fn theory_matches_in_reduced_and_si_units() {
    let r = reference();
    let eos = Eos::default();
    for c in r["theory"].as_array().unwrap() {
        let crit = Critical::new(&eos, f(&c["mu"]), f(&c["nu_th"])).unwrap();
        assert!(
            rel(crit.h0, f(&c["h0"])) < 1e-13 && rel(crit.tc_reduced, f(&c["tc_reduced"])) < 1e-13,
            "{c}"
        );
    }
    // Through the CLI, in SI.
    let si = &r["theory_si"];
    let out = frostbed_json(&[
        "theory",
        "--mu",
        "40",
        "--mass",
        "8.378e-9",
        "--gravity",
        "9.81",
        "--diameter",
        "2e-4",
        "--temperature",
        &format!("{}", 0.5 * f(&si["tc"])),
        "--format",
        "json",
    ]);
    for (key, want) in [
        ("tc", "tc"),
        ("slope", "slope"),
        ("h0", "h0"),
        ("tc_reduced", "tc_reduced"),
        ("zeta_f", "zeta_f_half_tc"),
    ] {
        let d = rel(f(&out[key]), f(&si[want]));
        assert!(
            d < TOL,
            "theory {key}: {} vs {} ({d:e})",
            out[key],
            si[want]
        );
    }
}

#[test]
fn profile_cli_json_matches_reference_bins() {
    let r = reference();
    for c in r["profiles"].as_array().unwrap() {
        let edges: Vec<f64> = c["bin_edges"].as_array().unwrap().iter().map(f).collect();
        let w = edges[1] - edges[0];
        let args = [
            "profile".to_string(),
            "--eos".into(),
            c["model"].as_str().unwrap().into(),
            "--mu".into(),
            format!("{}", f(&c["mu"])),
            "--temperature".into(),
            format!("{}", f(&c["t_reduced"])),
            "--z-min".into(),
            format!("{}", edges[0]),
            "--bin-width".into(),
            format!("{w}"),
            "--z-max".into(),
            format!("{}", edges[edges.len() - 1]),
            "--format".into(),
            "json".into(),
        ];
        let argv: Vec<&str> = args.iter().map(|s| s.as_str()).collect();
        let out = frostbed_json(&argv);
        assert!(rel(f(&out["nu0"]), f(&c["nu0"])) < TOL);
        let rows = out["rows"].as_array().unwrap();
        assert_eq!(rows.len(), 200, "{args:?}");
        for (i, (row, want)) in rows
            .iter()
            .zip(c["bin_means"].as_array().unwrap())
            .enumerate()
        {
            assert!(rel(f(&row["z_lo"]), edges[i]) < 1e-12);
            let d = rel(f(&row["nu_bin"]), f(want));
            assert!(d < TOL, "{args:?} bin {i}: {d:e}");
        }
    }
}
