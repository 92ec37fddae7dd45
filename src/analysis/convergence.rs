//! # Error against run time: statistics of repeated runs
//!
//! The numerics of `frostbed study convergence`. At each production length `tau` the study
//! has one relative error `e_i = T_fit/T_kin - 1` per seed. [`LevelStats`] gives their
//! mean (the bias) with its standard error `SD/sqrt(n)`, their sample SD (the scatter,
//! `n - 1` in the denominator) and their RMS (the accuracy of a single run, bias and
//! scatter together: `RMS² = mean² + SD² (n-1)/n` exactly). With `n` seeds the RMS is
//! itself uncertain by about `1/sqrt(2n)` relative (29% for six seeds), and a time for a
//! given accuracy, which goes as the error squared, by about twice that.
//!
//! [`tau_for`] finds the production for a target RMS error:
//! - **interpolated** when the longest length reaches the target: log-log linear between
//!   the longest length still above the target and the next longer one (or the shortest
//!   length, when every length reaches it);
//! - **extrapolated** beyond the longest length when it does not: the scatter continues with the
//!   slope `b` of `ln SD` against `ln tau` fitted over the lengths without a significant
//!   bias (all of them if fewer than two are unbiased; [`crate::analysis::ols`];
//!   `b = -1/2` for independent samples; it is printed with its error so that the user can
//!   see whether the law holds), and a bias that is significant at the longest length (more
//!   than twice its standard error) is kept as a floor: `RMS² = bias² + SD(tau)²`;
//! - **unreachable** when that bias alone reaches the target, or the scatter does not fall.
//!
//! Units: `tau` in `sqrt(D/g)`; errors relative (1).
//!
//! References: B. Efron and R. J. Tibshirani, *An Introduction to the Bootstrap*
//! (Chapman & Hall, 1993), ch. 2 (standard error of a mean); H. Flyvbjerg and
//! H. G. Petersen, J. Chem. Phys. 91, 461 (1989) (`tau^(-1/2)` for independent blocks).

use super::ols::fit_line;

/// Statistics of the relative errors of one production length over seeds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LevelStats {
    /// Seeds (errors) used.
    pub n: usize,
    /// Mean error, the bias (1).
    pub mean: f64,
    /// Its standard error, `SD/sqrt(n)` (1).
    pub mean_se: f64,
    /// Sample standard deviation, `n - 1` in the denominator (1).
    pub sd: f64,
    /// Root mean square error (1).
    pub rms: f64,
}

impl LevelStats {
    /// Statistics of `errs` (at least two finite values; `None` otherwise).
    pub fn of(errs: &[f64]) -> Option<LevelStats> {
        let n = errs.len();
        if n < 2 || errs.iter().any(|e| !e.is_finite()) {
            return None;
        }
        let nf = n as f64;
        let mean = errs.iter().sum::<f64>() / nf;
        let ss: f64 = errs.iter().map(|e| (e - mean) * (e - mean)).sum();
        let sd = (ss / (nf - 1.0)).sqrt();
        let rms = (errs.iter().map(|e| e * e).sum::<f64>() / nf).sqrt();
        Some(LevelStats {
            n,
            mean,
            mean_se: sd / nf.sqrt(),
            sd,
            rms,
        })
    }

    /// Whether the bias differs from zero by more than twice its standard error.
    pub fn biased(&self) -> bool {
        self.mean.abs() > 2.0 * self.mean_se
    }
}

/// Does an error bar match the scatter it claims? Over repeated estimates `values` with
/// reported standard errors `errors` (same length, at least two, all finite and errors
/// positive): the ratio of the sample SD of the values to the mean reported error, and the
/// ratio's standard error. Its relative variance is the sample SD's, `1/(2(n − 1))` for
/// Gaussian scatter, plus the mean error's, `CV²/n` (`CV` the errors' coefficient of
/// variation; delta method). For errors with `k` degrees of freedom the expected ratio is
/// `1/c4(k + 1)` (1.017 for `k = 15`), not 1: the mean of a sample SD is below the SD.
pub fn scatter_ratio(values: &[f64], errors: &[f64]) -> Option<(f64, f64)> {
    let n = values.len();
    let ok = |v: &[f64]| v.iter().all(|x| x.is_finite());
    if n < 2 || errors.len() != n || !ok(values) || !ok(errors) || errors.iter().any(|e| *e <= 0.0)
    {
        return None;
    }
    let v = LevelStats::of(values)?;
    let e = LevelStats::of(errors)?;
    let nf = n as f64;
    let ratio = v.sd / e.mean;
    let cv = e.sd / e.mean;
    Some((
        ratio,
        ratio * (1.0 / (2.0 * (nf - 1.0)) + cv * cv / nf).sqrt(),
    ))
}

/// How [`tau_for`] reached its answer.
#[derive(Debug, Clone, PartialEq)]
pub enum TauMethod {
    /// Between two measured lengths `(shorter, longer)` (`sqrt(D/g)`).
    Interpolated(f64, f64),
    /// Beyond the longest length `from` (`sqrt(D/g)`), with the fitted slope and, when
    /// significant, the bias of the longest length as a floor.
    Extrapolated {
        /// The longest measured length (`sqrt(D/g)`).
        from: f64,
        /// The bias kept as a floor (1; 0 when not significant).
        bias: f64,
    },
    /// Every measured length reaches the target: the shortest suffices.
    Shortest,
    /// Not reachable: the reason.
    Unreachable(String),
}

/// The production for a target error, how it was found, and the scatter's slope.
#[derive(Debug, Clone, PartialEq)]
pub struct TauFor {
    /// Production length (`sqrt(D/g)`); `None` when unreachable.
    pub tau: Option<f64>,
    /// How.
    pub method: TauMethod,
    /// Slope of `ln SD` against `ln tau` over the unbiased lengths (see the module docs),
    /// with its standard error (`None`
    /// with fewer than three lengths); `None` if it cannot be fitted.
    pub slope: Option<(f64, Option<f64>)>,
}

/// The production length at which the RMS error reaches `target` (relative), from the
/// statistics `levels` of each length `(tau, stats)` in any order (see the module docs).
pub fn tau_for(levels: &[(f64, LevelStats)], target: f64) -> TauFor {
    let mut lv: Vec<(f64, LevelStats)> = levels
        .iter()
        .copied()
        .filter(|(t, s)| *t > 0.0 && t.is_finite() && s.sd > 0.0 && s.rms > 0.0)
        .collect();
    lv.sort_by(|a, b| a.0.total_cmp(&b.0));
    // The scatter's law holds where the estimator is unbiased: lengths short enough to bias
    // the fit (the shortest, whose blocks are shorter than the correlation time) are left
    // out of the slope, unless fewer than two would remain.
    let unbiased: Vec<&(f64, LevelStats)> = lv.iter().filter(|(_, s)| !s.biased()).collect();
    let used: Vec<&(f64, LevelStats)> = if unbiased.len() >= 2 {
        unbiased
    } else {
        lv.iter().collect()
    };
    let slope = (used.len() >= 2)
        .then(|| {
            let x: Vec<f64> = used.iter().map(|(t, _)| t.ln()).collect();
            let y: Vec<f64> = used.iter().map(|(_, s)| s.sd.ln()).collect();
            fit_line(&x, &y).ok().map(|l| (l.slope, l.slope_err))
        })
        .flatten();
    let done = |tau: Option<f64>, method: TauMethod| TauFor { tau, method, slope };
    let Some(&(t_long, long)) = lv.last() else {
        return done(
            None,
            TauMethod::Unreachable("no length with two errors".into()),
        );
    };
    if target.is_nan() || target <= 0.0 {
        return done(
            None,
            TauMethod::Unreachable("the target must be positive".into()),
        );
    }
    if long.rms <= target {
        // The longest length still above the target; every longer one is at or below it.
        let Some(k) = (0..lv.len()).rev().find(|&k| lv[k].1.rms > target) else {
            return done(Some(lv[0].0), TauMethod::Shortest);
        };
        let ((t0, s0), (t1, s1)) = (lv[k], lv[k + 1]);
        let f = (target.ln() - s0.rms.ln()) / (s1.rms.ln() - s0.rms.ln());
        let tau = (t0.ln() + f * (t1.ln() - t0.ln())).exp();
        return done(Some(tau), TauMethod::Interpolated(t0, t1));
    }
    let bias = if long.biased() { long.mean.abs() } else { 0.0 };
    if bias >= target {
        return done(
            None,
            TauMethod::Unreachable(format!(
                "the bias at the longest length, {:.3e} ± {:.1e}, is at least the target",
                long.mean, long.mean_se
            )),
        );
    }
    let Some((b, _)) = slope.filter(|(b, _)| *b < 0.0) else {
        return done(
            None,
            TauMethod::Unreachable("the scatter does not fall with the length".into()),
        );
    };
    let sd_target = (target * target - bias * bias).sqrt();
    let tau = t_long * (sd_target / long.sd).powf(1.0 / b);
    done(Some(tau), TauMethod::Extrapolated { from: t_long, bias })
}

impl TauMethod {
    /// A one-line description for tables.
    pub fn describe(&self) -> String {
        match self {
            TauMethod::Interpolated(a, b) => format!("interpolated between tau = {a} and {b}"),
            TauMethod::Extrapolated { from, bias } if *bias > 0.0 => format!(
                "extrapolated from tau = {from} with the fitted slope and a bias floor of {bias:.2e}"
            ),
            TauMethod::Extrapolated { from, .. } => {
                format!("extrapolated from tau = {from} with the fitted slope")
            }
            TauMethod::Shortest => "the shortest length already reaches it".into(),
            TauMethod::Unreachable(why) => format!("unreachable: {why}"),
        }
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn the_scatter_ratio_is_the_sd_over_the_mean_error() {
        // Values 1, 2, 3 (SD 1) with errors 0.5, 1, 1.5 (mean 1, CV 0.5): ratio 1,
        // relative variance 1/4 + 0.25/3.
        let (r, se) = scatter_ratio(&[1.0, 2.0, 3.0], &[0.5, 1.0, 1.5]).unwrap();
        assert!((r - 1.0).abs() < 1e-15, "{r}");
        assert!((se - (0.25f64 + 0.25 / 3.0).sqrt()).abs() < 1e-15, "{se}");
        assert_eq!(scatter_ratio(&[1.0], &[1.0]), None);
        assert_eq!(scatter_ratio(&[1.0, 2.0], &[1.0, 0.0]), None);
        assert_eq!(scatter_ratio(&[1.0, 2.0], &[1.0]), None);
    }

    use super::*;

    fn stats(mean: f64, sd: f64) -> LevelStats {
        stats_n(mean, sd, 6)
    }

    fn stats_n(mean: f64, sd: f64, n: usize) -> LevelStats {
        let nf = n as f64;
        LevelStats {
            n,
            mean,
            mean_se: sd / nf.sqrt(),
            sd,
            rms: (mean * mean + sd * sd * (nf - 1.0) / nf).sqrt(),
        }
    }

    #[test]
    fn rms_is_bias_and_scatter() {
        let e = [0.012, -0.004, 0.007, 0.001, -0.009, 0.015];
        let s = LevelStats::of(&e).unwrap();
        let n = e.len() as f64;
        let lhs = s.rms * s.rms;
        let rhs = s.mean * s.mean + s.sd * s.sd * (n - 1.0) / n;
        assert!((lhs - rhs).abs() < 1e-15 * lhs, "{lhs} vs {rhs}");
        assert!((s.mean_se - s.sd / n.sqrt()).abs() < 1e-18);
        assert!(LevelStats::of(&[0.1]).is_none());
        assert!(LevelStats::of(&[0.1, f64::NAN]).is_none());
    }

    /// Between two measured lengths the answer is the log-log interpolation: exact for a
    /// power law through them. The slope of an exact `tau^(-1/2)` law is -1/2.
    #[test]
    fn interpolation_between_lengths() {
        let lv: Vec<(f64, LevelStats)> = [250.0, 500.0, 1000.0, 2000.0]
            .iter()
            .map(|&t: &f64| (t, stats(0.0, 0.02 * (250.0 / t).sqrt())))
            .collect();
        let target = 0.012;
        let r = tau_for(&lv, target);
        // RMS = SD sqrt(5/6) = c tau^-1/2: tau = (c/target)^2.
        let c = 0.02 * (5.0f64 / 6.0).sqrt() * 250f64.sqrt();
        let expect = (c / target).powi(2);
        let tau = r.tau.unwrap();
        assert!((tau - expect).abs() < 1e-9 * expect, "{tau} vs {expect}");
        assert_eq!(r.method, TauMethod::Interpolated(500.0, 1000.0));
        let (b, be) = r.slope.unwrap();
        assert!((b + 0.5).abs() < 1e-12 && be.unwrap() < 1e-12, "{b} {be:?}");
    }

    /// Beyond the longest length, the fitted slope carries the scatter on; a significant
    /// bias is a floor (here 0.6% of bias leaves 0.8% of scatter for 1%).
    #[test]
    fn extrapolation_with_and_without_bias() {
        let lv: Vec<(f64, LevelStats)> = [500.0, 1000.0, 2000.0]
            .iter()
            .map(|&t: &f64| (t, stats(0.0, 0.04 * (500.0 / t).sqrt())))
            .collect();
        let r = tau_for(&lv, 0.01);
        let expect = 2000.0 * (0.02f64 / 0.01).powi(2);
        assert!((r.tau.unwrap() - expect).abs() < 1e-9 * expect);
        assert!(matches!(r.method, TauMethod::Extrapolated { bias, .. } if bias.abs() < 1e-300));
        let mut biased = lv.clone();
        biased[2].1 = stats_n(0.006, 0.02, 60);
        assert!(biased[2].1.biased());
        let sd_at_2000 = 0.02;
        let r = tau_for(&biased, 0.01);
        let b = r.slope.unwrap().0;
        let expect = 2000.0 * (0.008f64 / sd_at_2000).powf(1.0 / b);
        assert!((r.tau.unwrap() - expect).abs() < 1e-9 * expect, "{r:?}");
        assert!(
            matches!(r.method, TauMethod::Extrapolated { bias, .. } if (bias - 0.006).abs() < 1e-15)
        );
        // A bias within twice its error is not a floor.
        let mut noisy = lv.clone();
        noisy[2].1 = stats(0.006, 0.02);
        assert!(!noisy[2].1.biased());
        let r = tau_for(&noisy, 0.01);
        assert!(matches!(r.method, TauMethod::Extrapolated { bias, .. } if bias.abs() < 1e-300));
        // A bias above the target makes it unreachable, as does a scatter that grows.
        let mut floor = lv.clone();
        floor[2].1 = stats_n(0.012, 0.004, 60);
        assert!(tau_for(&floor, 0.01).tau.is_none());
        let growing: Vec<(f64, LevelStats)> = [500.0, 1000.0]
            .iter()
            .map(|&t: &f64| (t, stats(0.0, 0.02 * t / 500.0)))
            .collect();
        let r = tau_for(&growing, 0.01);
        assert!(r.tau.is_none(), "{r:?}");
        assert!(matches!(r.method, TauMethod::Unreachable(_)));
    }

    /// A noisy RMS that dips below the target and rises again is not a crossing: the
    /// longest length decides.
    #[test]
    fn only_the_longest_length_decides_between_interpolation_and_extrapolation() {
        let lv = [
            (250.0, stats(0.0, 0.024)),
            (500.0, stats(0.0, 0.0105)),
            (1000.0, stats(0.0, 0.0125)),
        ];
        let r = tau_for(&lv, 0.01);
        assert!(
            matches!(r.method, TauMethod::Extrapolated { from, .. } if (from - 1000.0).abs() < 1e-9)
        );
        let lv = [
            (250.0, stats(0.0, 0.013)),
            (500.0, stats(0.0, 0.0105)),
            (1000.0, stats(0.0, 0.0125)),
            (2000.0, stats(0.0, 0.008)),
        ];
        assert_eq!(
            tau_for(&lv, 0.01).method,
            TauMethod::Interpolated(1000.0, 2000.0)
        );
    }

    /// A short length whose fit is biased (more than twice its error) is left out of the
    /// slope: here the law is exactly -1/2 over the unbiased ones.
    #[test]
    fn a_biased_short_length_is_not_in_the_slope() {
        let mut lv: Vec<(f64, LevelStats)> = [125.0, 250.0, 500.0, 1000.0]
            .iter()
            .map(|&t: &f64| (t, stats_n(0.0, 0.02 * (250.0 / t).sqrt(), 12)))
            .collect();
        lv[0].1 = stats_n(0.01, 0.009, 12);
        assert!(lv[0].1.biased());
        let (b, _) = tau_for(&lv, 0.001).slope.unwrap();
        assert!((b + 0.5).abs() < 1e-12, "{b}");
    }

    #[test]
    fn the_shortest_length_may_already_do() {
        let lv = [(100.0, stats(0.0, 0.004)), (200.0, stats(0.0, 0.003))];
        let r = tau_for(&lv, 0.01);
        assert_eq!((r.tau, r.method), (Some(100.0), TauMethod::Shortest));
    }
}
