//! The `eos`, `profile` and `theory` commands: output shapes, units and error handling.

use crate::common::{frostbed, frostbed_json, rel};

#[test]
fn theory_json_has_documented_keys_and_si_scaling() {
    let r = frostbed_json(&["theory", "--mu", "40", "--format", "json"]);
    for k in [
        "tc_reduced",
        "h0",
        "slope",
        "slope_reduced",
        "mu",
        "nu_threshold",
    ] {
        assert!(r.get(k).is_some(), "missing {k}");
    }
    assert!(r.get("tc").is_none(), "tc only with SI flags");
    let s = frostbed_json(&[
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
        "1e-11",
        "--format",
        "json",
    ]);
    let mgd = 8.378e-9 * 9.81 * 2e-4;
    let (tc, tcr) = (s["tc"].as_f64().unwrap(), s["tc_reduced"].as_f64().unwrap());
    assert!(rel(tc, tcr * mgd) < 1e-15);
    assert!(rel(s["slope"].as_f64().unwrap(), -40.0 / tc) < 1e-15);
    let zeta = s["zeta_f"].as_f64().unwrap();
    assert!(rel(zeta, 40.0 * (1.0 - 1e-11 / tc)) < 1e-13);
    // Above T_c nothing is frozen.
    let hot = frostbed_json(&[
        "theory",
        "--mu",
        "40",
        "--temperature",
        "100",
        "--format",
        "json",
    ]);
    assert!(hot["zeta_f"].as_f64().unwrap().abs() < 1e-300);
}

#[test]
fn profile_json_rows_and_bins_are_consistent() {
    let r = frostbed_json(&[
        "profile",
        "--mu",
        "40",
        "--temperature",
        "2.0",
        "--format",
        "json",
    ]);
    for k in ["nu0", "z0", "temperature_reduced", "rows"] {
        assert!(r.get(k).is_some(), "missing {k}");
    }
    let rows = r["rows"].as_array().unwrap();
    assert!(rows.len() >= 20 && rows.len() <= 250, "{} rows", rows.len());
    let mut mass = 0.0;
    for row in rows {
        let (lo, hi) = (row["z_lo"].as_f64().unwrap(), row["z_hi"].as_f64().unwrap());
        let (z, nu) = (row["z"].as_f64().unwrap(), row["nu"].as_f64().unwrap());
        assert!(lo < z && z < hi && nu >= 0.0);
        mass += row["nu_bin"].as_f64().unwrap() * (hi - lo);
    }
    // The default range (rounded up to whole bins) holds all but at most 1e-6 of the mass (pi/4) mu.
    let total = std::f64::consts::FRAC_PI_4 * 40.0;
    assert!(
        mass >= total * (1.0 - 1e-6) * (1.0 - 1e-13) && mass < total,
        "{mass}"
    );
}

#[test]
fn hot_tall_bed_prints_a_sensible_number_of_rows() {
    let r = frostbed_json(&[
        "profile",
        "--mu",
        "40",
        "--t-over-tc",
        "1e6",
        "--format",
        "json",
    ]);
    let n = r["rows"].as_array().unwrap().len();
    assert!((100..=250).contains(&n), "{n} rows");
}

#[test]
fn csv_and_table_formats() {
    let out = frostbed(&[
        "profile",
        "--mu",
        "20",
        "--temperature",
        "1",
        "--format",
        "csv",
    ]);
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    assert_eq!(text.lines().next().unwrap(), "z,nu,z_lo,z_hi,nu_bin");
    let out = frostbed(&["eos", "--nu", "0.5,0.7"]);
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(text.contains("P_dense") && text.contains("0.7"));
}

#[test]
fn bad_input_names_the_flag_and_exits_nonzero() {
    let cases: &[(&[&str], &str)] = &[
        (&["profile", "--mu", "-1", "--temperature", "2"], "--mu"),
        (
            &["profile", "--mu", "40", "--temperature", "0"],
            "--temperature",
        ),
        (
            &["profile", "--mu", "40", "--temperature", "nan"],
            "--temperature",
        ),
        (
            &["profile", "--mu", "40", "--temperature", "abc"],
            "--temperature",
        ),
        (
            &["profile", "--mu", "40", "--temperature", "2", "--mass", "1"],
            "--gravity",
        ),
        (
            &[
                "profile",
                "--mu",
                "40",
                "--temperature",
                "2",
                "--bin-width",
                "0",
            ],
            "--bin-width",
        ),
        (
            &[
                "profile",
                "--mu",
                "40",
                "--temperature",
                "2",
                "--bin-width",
                "1e-9",
            ],
            "--bin-width",
        ),
        (
            &["profile", "--mu", "40", "--temperature", "2", "--z0", "-1"],
            "--z0",
        ),
        (
            &[
                "profile",
                "--mu",
                "40",
                "--temperature",
                "0.5",
                "--eos",
                "enskog",
            ],
            "--temperature",
        ),
        (
            &[
                "profile",
                "--mu",
                "40",
                "--temperature",
                "2",
                "--eos",
                "vdw",
            ],
            "--eos",
        ),
        (
            &["theory", "--mu", "40", "--nu-threshold", "0.95"],
            "--nu-threshold",
        ),
        (&["theory", "--mu", "40", "--eos-m0", "-1"], "--eos-m0"),
        (&["theory", "--mu", "0"], "--mu"),
        (
            &[
                "theory",
                "--mu",
                "40",
                "--mass",
                "0",
                "--gravity",
                "9.81",
                "--diameter",
                "2e-4",
            ],
            "--mass",
        ),
        (&["eos", "--nu", "0.95"], "--nu"),
        (&["eos", "--nu", "0"], "--nu"),
        (&["eos", "--nu", "0.5", "--eos-nu-c", "0.95"], "--eos-nu-c"),
    ];
    for (args, flag) in cases {
        let out = frostbed(args);
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{args:?} should fail");
        assert!(
            err.contains(flag),
            "{args:?}: error should name {flag}: {err}"
        );
        assert!(out.stdout.is_empty(), "{args:?}: no partial output");
    }
}

#[test]
fn profile_of_a_bed_colder_than_1e_153_has_no_nulls() {
    // dZ/dnu overflows below T* ~ 1e-153; the bins must not (and hold (pi/4) mu).
    for t in ["1e-153", "1e-300"] {
        let r = frostbed_json(&[
            "profile",
            "--mu",
            "40",
            "--temperature",
            t,
            "--format",
            "json",
        ]);
        let rows = r["rows"].as_array().unwrap();
        let mut mass = 0.0;
        for row in rows {
            let (m, lo, hi) = (
                row["nu_bin"].as_f64(),
                row["z_lo"].as_f64().unwrap(),
                row["z_hi"].as_f64().unwrap(),
            );
            let m = m.unwrap_or_else(|| panic!("T*={t}: null bin at {lo}"));
            mass += m * (hi - lo);
        }
        // The default range leaves 1e-6 of the mass above its top.
        assert!(
            rel(mass, std::f64::consts::FRAC_PI_4 * 40.0) < 1.1e-6,
            "T*={t}: {mass}"
        );
    }
    let out = frostbed(&["profile", "--mu", "40", "--temperature", "1e-307"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success() && out.stdout.is_empty());
    assert!(
        err.contains("temperature = 1e-307") && err.contains("smallest reduced temperature"),
        "{err}"
    );
}

#[test]
fn profile_of_a_bed_too_hot_for_its_heights_is_an_error() {
    let out = frostbed(&[
        "profile",
        "--mu",
        "40",
        "--temperature",
        "1.7e308",
        "--format",
        "json",
    ]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success() && out.stdout.is_empty(), "{err}");
    assert!(err.contains("temperature = 1.7e308: too high"), "{err}");
    // Just below, every number is finite.
    let r = frostbed_json(&[
        "profile",
        "--mu",
        "40",
        "--temperature",
        "1e307",
        "--format",
        "json",
    ]);
    assert!(r["z_max"].as_f64().is_some_and(f64::is_finite), "{r}");
    for row in r["rows"].as_array().unwrap() {
        for k in ["z", "nu", "z_lo", "z_hi", "nu_bin"] {
            assert!(row[k].as_f64().is_some_and(f64::is_finite), "{k}: {row}");
        }
    }
}

#[test]
fn theory_with_a_threshold_too_small_for_a_finite_tc_is_an_error() {
    let out = frostbed(&["theory", "--mu", "40", "--nu-threshold", "1e-320"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success() && out.stdout.is_empty(), "{err}");
    assert!(
        err.contains("--nu-threshold: nu_threshold = 0.0000")
            && err.contains("T_c* = mu/h0 is beyond"),
        "{err}"
    );
    // A small threshold that still has a finite T_c keeps slope = -h0 exactly.
    let r = frostbed_json(&[
        "theory",
        "--mu",
        "40",
        "--nu-threshold",
        "1e-300",
        "--format",
        "json",
    ]);
    let (h0, slope) = (
        r["h0"].as_f64().unwrap(),
        r["slope_reduced"].as_f64().unwrap(),
    );
    assert!(r["tc_reduced"].as_f64().is_some_and(f64::is_finite), "{r}");
    assert_eq!(slope.to_bits(), (-h0).to_bits(), "{r}");
}

#[test]
fn profile_of_p4_only_with_b_zero_is_henderson_at_any_temperature() {
    let args = |eos: &'static [&'static str]| {
        let mut a = vec![
            "profile",
            "--mu",
            "40",
            "--temperature",
            "1e-60",
            "--format",
            "json",
        ];
        a.extend_from_slice(eos);
        frostbed_json(&a)
    };
    let (e, h) = (
        args(&["--eos", "enskog", "--eos-b", "0"]),
        args(&["--eos", "henderson"]),
    );
    let (ge, gh) = (e["gap0"].as_f64().unwrap(), h["gap0"].as_f64().unwrap());
    assert!(rel(ge, gh) < 1e-14, "{ge} vs {gh}");
    assert_eq!(
        e["rows"].as_array().unwrap().len(),
        h["rows"].as_array().unwrap().len()
    );
}

#[test]
fn a_sharp_merging_with_a_falling_pressure_is_refused() {
    // m0 = 1e-4 dips the pressure over ~m0 near nu_c (7.827 -> 7.047 -> 6.255 at these nu).
    let cases: [(&[&str], &str); 4] = [
        (
            &["eos", "--eos-m0", "1e-4", "--nu", "0.6985,0.699,0.6995"],
            "non-increasing pressure",
        ),
        (
            &[
                "profile",
                "--mu",
                "40",
                "--temperature",
                "4.488",
                "--eos-m0",
                "1e-4",
                "--bin-width",
                "2",
            ],
            "non-increasing pressure",
        ),
        (&["eos", "--eos-m0", "1e-310", "--nu", "0.5"], "--eos-m0"),
        (&["theory", "--mu", "40", "--eos-m0", "1e-11"], "--eos-m0"),
    ];
    for (args, want) in cases {
        let out = frostbed(args);
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            !out.status.success() && out.stdout.is_empty(),
            "{args:?}: {err}"
        );
        assert!(err.contains(want), "{args:?}: {err}");
    }
}
