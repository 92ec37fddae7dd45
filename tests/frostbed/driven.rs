//! Driven beds (docs/driven-beds.md): the temperature-field models on a bed drawn particle
//! by particle in a known linear field, a guard on `luding-tz-linear`'s errors,
//! and `regress` against the temperature at the front.

use frostbed::eos::{Eos, Model};
use frostbed::stages::bin::{bin_run, BinSettings};
use frostbed::stages::calibration::CalibrationSpec;
use frostbed::stages::calibration_field::{calibrate_field, FieldCase};
use frostbed::stages::fit::{fit_run, FitModel, FitSettings};
use frostbed::stages::synthetic::{write_field_run, SyntheticSpec};
use frostbed::stages::table::{write, TableBuilder};
use frostbed::stages::{regress, Selection};
use frostbed::store::{RunEntry, RunStatus, Scales, SourceKind, Store};
use frostbed::theory::{Critical, NU_TH_DEFAULT};

fn temp_dir(tag: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("frostbed-driven-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn tc(mu: f64) -> f64 {
    Critical::new(&Eos::with_model(Model::Luding), mu, NU_TH_DEFAULT)
        .unwrap()
        .tc_reduced
}

/// A bed of 20 layers drawn in `T(z) = 0.6 T_c + 0.1 (z - z0)`: the isothermal fit fails
/// the model check (and `fit` would say so), both field models pass it, and
/// `luding-tz-linear` recovers the field within its errors.
#[test]
fn a_bed_in_a_linear_field_is_described_by_the_field_models_only() {
    let dir = temp_dir("linear");
    let store = Store::open(&dir).unwrap();
    let eos = Eos::with_model(Model::Luding);
    let (t0, slope) = (0.6 * tc(20.0), 0.1);
    let syn = SyntheticSpec {
        n: 400,
        mu: 20.0,
        t: t0,
        snapshots: 256,
        dt: 1.0,
        seed: 11,
        pool: None,
        param_set: None,
    };
    let entry = write_field_run(&store, "field", &syn, slope, &eos).unwrap();
    bin_run(&store, &entry, &BinSettings::default()).unwrap();
    let mut s = FitSettings::default();
    s.set_models(&[
        FitModel::Eos(Model::Luding),
        FitModel::MeasuredField,
        FitModel::LinearField,
    ]);
    let rows = fit_run(&store, &entry, &s).unwrap();
    let row = |m: FitModel| rows.iter().find(|r| r.fit_model == m).unwrap();
    let iso = row(FitModel::Eos(Model::Luding));
    let tz = row(FitModel::MeasuredField);
    let lin = row(FitModel::LinearField);
    for r in &rows {
        eprintln!(
            "{}: t_fit {:.4} ± {:?}, chi2/dof {:.2}, model_stat {:.1}, n {}",
            r.fit_model.name(),
            r.result.temperature,
            r.result.temperature_err,
            r.result.reduced_chi_square,
            r.model_stat,
            r.result.n_points
        );
    }
    assert!(
        iso.model_mismatch().is_some(),
        "the isothermal fit should fail"
    );
    assert!(tz.model_mismatch().is_none(), "luding-tz should pass");
    assert!(
        lin.model_mismatch().is_none(),
        "luding-tz-linear should pass"
    );
    assert!(lin.result.converged, "{}", lin.result.status);
    let (s_fit, s_err) = lin.slope.unwrap();
    let s_err = s_err.unwrap();
    assert!(
        (s_fit - slope).abs() < 4.0 * s_err,
        "slope {s_fit} ± {s_err} vs {slope}"
    );
    let truth = t0 + slope * (lin.result.z_base - 0.5);
    let t_err = lin.result.temperature_err.unwrap();
    assert!(
        (lin.result.temperature - truth).abs() < 4.0 * t_err,
        "t0 {} ± {t_err} vs {truth}",
        lin.result.temperature
    );
    assert_eq!(lin.t_err_dof, Some(15));
    // luding-tz has no free parameter: every bin is a degree of freedom.
    assert_eq!(tz.result.n_free, 0);
    assert_eq!(lin.result.n_free, 2);
    let _ = std::fs::remove_dir_all(&dir);
}

/// The errors of `luding-tz-linear` against their scatter over `TRIALS` beds drawn in one
/// linear field below `T_c` (the small version of `frostbed study calibration --field`).
///
/// They are not calibrated yet: over 60 trials per field the study measures the scatter
/// at 0.86–1.12 times the mean reported error, but the slope biased high by 6–8% and, above
/// `T_c`, a pull SD of 1.48 for `t0` (docs/driven-beds.md, "Calibration"). What
/// this test holds is weaker and says so: every trial fits with a 15-degree-of-freedom
/// error, the scatter is within a factor 1.5 of the mean error either way, the 2σ
/// coverage is above 80%, and `luding-tz`, the right model of these beds, passes its
/// check in every trial with a median `χ²/dof` near 1. It fails when the errors are
/// grossly wrong or the field models stop describing a bed drawn in a field.
#[test]
fn linear_field_errors_are_within_a_factor_of_their_scatter() {
    const TRIALS: usize = 60;
    let dir = temp_dir("calib");
    let eos = Eos::with_model(Model::Luding);
    let spec = CalibrationSpec {
        trials: TRIALS,
        seed: 9000,
        ..Default::default()
    };
    let case = FieldCase {
        t_over_tc: 0.6,
        slope: 0.1,
    };
    let c = calibrate_field(&dir, &spec, &case, &eos, |_| {}).unwrap();
    let _ = std::fs::remove_dir_all(&dir);
    eprintln!("{c:#?}");
    for r in [&c.t_base, &c.slope] {
        assert_eq!(r.fitted, TRIALS, "{:?}", r.first_failure);
        assert_eq!(r.err_dof, Some(15));
        let ratio = r.scatter_ratio.0;
        assert!(
            (1.0 / 1.5..1.5).contains(&ratio),
            "scatter / mean error {ratio}"
        );
        assert!(r.coverage.1 > 0.8, "2σ coverage {}", r.coverage.1);
    }
    // At p = 1e-6 a failure of luding-tz's check in 60 trials would be a bug, not chance.
    assert!(c.tz_pass > 1.0 - 0.5 / TRIALS as f64, "{c:?}");
    assert!((0.7..1.4).contains(&c.tz_redchi), "{}", c.tz_redchi);
}

fn fake_run(store: &Store, run: &str) -> RunEntry {
    let mut e = RunEntry::new(
        run,
        SourceKind::Imported,
        "test",
        "parquet",
        1000,
        25.0,
        "periodic",
        Scales::default(),
    );
    e.param_set = Some("driven".into());
    e.status = RunStatus::Complete;
    store.put_run(&e).unwrap();
    e
}

/// `regress` fits the layers against the front's measured temperature (`front`) and the
/// fitted field there (`field`) as it does against `T_fit`: an exact line is recovered,
/// and a line through a field fit that fails its model check is marked.
#[test]
fn regress_fits_the_layers_against_the_front_temperature() {
    let dir = temp_dir("regress");
    let store = Store::open(&dir).unwrap();
    let tc = 2.5;
    // zeta = 40 - 16 T_front exactly; T_fit is off by a run-dependent factor.
    for (i, &t) in [0.6, 0.9, 1.2, 1.5, 1.8, 3.0].iter().enumerate() {
        let run = format!("d{i}");
        fake_run(&store, &run);
        let mut b = TableBuilder::new();
        b.str("key", vec![format!("k-{run}")])
            .str("settings_id", vec!["s-test".into()])
            .str_opt("param_set", vec![Some("driven".into())])
            .f64("mu", "1", vec![40.0])
            .f64("tc", "m g D", vec![tc])
            .f64("t_fit", "m g D", vec![t * (1.0 + 0.3 * i as f64)])
            .f64("t_kin", "m g D", vec![2.0 * t])
            .f64("zeta_mobility", "layers", vec![(40.0 - 16.0 * t).max(0.0)])
            .f64("zeta_density", "layers", vec![(40.5 - 16.0 * t).max(0.0)])
            .f64("zeta_theory_fit", "layers", vec![0.0])
            .f64("zeta_theory_kin", "layers", vec![0.0])
            .f64_opt("t_front", "m g D", vec![Some(t)])
            .f64_opt("t_front_density", "m g D", vec![Some(t)])
            .f64_opt("t_front_field", "m g D", vec![Some(t)])
            .f64_opt("t_front_field_density", "m g D", vec![Some(t)])
            .bool("fit_model_ok", vec![false])
            .bool_opt("field_model_ok", vec![Some(i != 2)]);
        write(
            &store,
            "frozen",
            &[("run", run.as_str())],
            &format!("k-{run}"),
            &b,
        )
        .unwrap();
    }
    let rs = regress::regress(&store, &Selection::default()).unwrap();
    let get = |m: &str, src: &str| {
        rs.iter()
            .find(|r| r.measure == m && r.t_source == src)
            .unwrap_or_else(|| panic!("no {m}/{src}"))
    };
    for (m, a) in [("mobility", 40.0), ("density", 40.5)] {
        for src in ["front", "field"] {
            let r = get(m, src);
            let l = r.line.as_ref().unwrap();
            assert_eq!(l.n, 5, "{m}/{src}");
            assert!((l.slope + 16.0).abs() < 1e-10 && (l.intercept - a).abs() < 1e-10);
            assert!((r.slope_theory + 16.0).abs() < 1e-12);
        }
        // The measured front temperature comes from no fit; the field from one that
        // fails its check in run d2.
        assert!(get(m, "front").failing_fits.is_empty());
        assert_eq!(get(m, "field").failing_fits, vec!["d2".to_string()]);
        assert_eq!(get(m, "fit").failing_fits.len(), get(m, "fit").runs.len());
    }
    let _ = std::fs::remove_dir_all(&dir);
}
