//! Whether a fitted model describes its profile: a χ² goodness-of-fit test that allows for
//! errors estimated from a few time blocks.
//!
//! A bin's error `nu_err` is the standard error over `B` time blocks, itself an estimate
//! with `B - 1` degrees of freedom. So when the model holds, a residual over its error,
//! `r = (nu - model)/nu_err`, follows Student's t with `B - 1` degrees of freedom, not a
//! unit normal, and the plain `χ² = Σ r²` has a far heavier tail than the χ² distribution
//! (at 16 blocks each term is F(1, 15), mean 15/13, variance 3.4 instead of 2): a threshold
//! from the χ² distribution then rejects correct fits. The check therefore maps each
//! residual to its normal score, `u = Φ⁻¹(F_t(r; B - 1))` (computed from the smaller tail,
//! so that large residuals keep their precision), and tests `S = Σ u²` ([`score_chi2`])
//! against the χ² distribution with `dof = n_points - n_free` degrees of freedom. The
//! model is rejected (`model_ok = false`) when `S` exceeds the `1 - MODEL_CHECK_P`
//! quantile of that distribution, [`chi2_max`]: with `MODEL_CHECK_P = 1e-6` a fit of a
//! model that holds is rejected about once in a million (bins taken as independent), so a
//! rejection says that the model does not describe the data, not that the run was
//! unlucky. The fit's `T` is then
//! not a measurement of the bed's temperature (e.g. a driven bed, whose kinetic
//! temperature rises with height, fitted with an isothermal profile; or the crystal's
//! front at 0.3 `T_c`, where the local EOS stops being exact).
//!
//! The quantile is statrs's χ² inverse CDF (Press et al., *Numerical Recipes*, 3rd ed.,
//! §6.14, for the distribution).

use statrs::distribution::{ChiSquared, ContinuousCDF, Normal, StudentsT};

/// Probability that a fit of a model that holds fails the check.
pub const MODEL_CHECK_P: f64 = 1e-6;

/// The largest `χ²` a fit with `dof` degrees of freedom passes with (dimensionless): the
/// `1 - MODEL_CHECK_P` quantile of χ² with `dof` degrees of freedom. NaN for `dof = 0`
/// (nothing to test).
pub fn chi2_max(dof: usize) -> f64 {
    if dof == 0 {
        return f64::NAN;
    }
    ChiSquared::new(dof as f64).map_or(f64::NAN, |d| d.inverse_cdf(1.0 - MODEL_CHECK_P))
}

/// The check's statistic `S = Σ u_i²` (dimensionless) of data `nu` with errors `err` against
/// the model bin means `model` (equal lengths), each error estimated with `err_dof`
/// degrees of freedom (time blocks − 1; infinite, or below 1, for errors taken as exact):
/// `u_i` is the normal score of the residual's t quantile. NaN for mismatched lengths.
pub fn score_chi2(nu: &[f64], err: &[f64], model: &[f64], err_dof: f64) -> f64 {
    if nu.len() != err.len() || nu.len() != model.len() || nu.is_empty() {
        return f64::NAN;
    }
    let t = (err_dof.is_finite() && err_dof >= 1.0)
        .then(|| StudentsT::new(0.0, 1.0, err_dof).ok())
        .flatten();
    let normal = Normal::standard();
    nu.iter()
        .zip(err)
        .zip(model)
        .map(|((&y, &e), &m)| {
            let r = (y - m) / e;
            if !r.is_finite() {
                return r * r;
            }
            let u = match &t {
                // The smaller tail, F_t(-|r|), keeps its precision for large |r|; a tail
                // below the smallest double is a score of about 38.
                Some(t) => -normal.inverse_cdf(t.cdf(-r.abs()).max(f64::MIN_POSITIVE)),
                None => r.abs(),
            };
            u * u
        })
        .sum()
}

/// Whether a fit with this statistic ([`score_chi2`]) and `dof` passes: `true` also when
/// there is nothing to test (`dof = 0` or a non-finite statistic, which the fit reports
/// otherwise).
pub fn model_ok(chi2: f64, dof: usize) -> bool {
    let max = chi2_max(dof);
    !(chi2.is_finite() && max.is_finite() && chi2 > max)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_threshold_is_the_chi2_quantile() {
        // Reference quantiles of chi-square at 1 - 1e-6, by bisection on the regularized
        // upper incomplete gamma Q(k/2, x/2) = 1e-6 with mpmath at 30 digits: k = 1 gives
        // 23.9281269769 (= 4.89164^2, the two-sided normal tail), k = 10 46.8630468468,
        // k = 10 000 10686.6898299.
        let rel = |a: f64, b: f64| (a - b).abs() / b;
        for (k, want) in [
            (1, 23.928_126_976_9),
            (10, 46.863_046_846_8),
            (10_000, 10_686.689_829_9),
        ] {
            assert!(
                rel(chi2_max(k), want) < 1e-8,
                "k {k}: {} against {want}",
                chi2_max(k)
            );
        }
        assert!(chi2_max(0).is_nan());
    }

    #[test]
    fn normal_scores_undo_the_t_tail_of_block_errors() {
        // With exact errors the statistic is the plain chi-square.
        let (nu, err, model) = ([1.0, 2.0, 3.0], [0.5, 0.5, 1.0], [1.5, 1.0, 3.0]);
        let plain = 1.0 + 4.0 + 0.0;
        assert!((score_chi2(&nu, &err, &model, f64::INFINITY) - plain).abs() < 1e-12);
        // With 15-dof errors a residual of 3 sigma is a t_15 quantile, less extreme than a
        // normal one: its score is below 3, and Φ⁻¹(F_t15(-3)) = Φ⁻¹(0.0044864) = -2.6130911
        // (mpmath: betainc for the t tail, erfinv for the normal).
        let s = score_chi2(&[3.0], &[1.0], &[0.0], 15.0);
        assert!((s.sqrt() - 2.613_091_125).abs() < 1e-6, "{}", s.sqrt());
        // A huge residual still gives a huge score, and a sign does not matter.
        assert!(score_chi2(&[-1e6], &[1.0], &[0.0], 15.0) > 100.0);
        assert!(score_chi2(&[1.0, 2.0], &[1.0], &[0.0], 15.0).is_nan());
    }

    #[test]
    fn a_fit_passes_below_and_fails_above_the_threshold() {
        let max = chi2_max(40);
        assert!(model_ok(40.0, 40));
        assert!(model_ok(max * (1.0 - 1e-9), 40));
        assert!(!model_ok(max * (1.0 + 1e-9), 40));
        // The driven bed of the issue: chi2/dof 131 at dof ~ 100.
        assert!(!model_ok(131.0 * 100.0, 100));
        assert!(model_ok(f64::NAN, 40));
        assert!(model_ok(1e9, 0));
    }
}
