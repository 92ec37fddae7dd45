//! Whether a fitted model describes its profile: the χ² goodness-of-fit test.
//!
//! A fit of `n_points` bins with `n_free` parameters, weighted by the bins' own errors, has
//! `dof = n_points - n_free` degrees of freedom; when the model holds, its `χ²` follows
//! the χ² distribution with `dof` degrees of freedom (mean `dof`, SD `sqrt(2 dof)`). The
//! model is rejected (`model_ok = false`) when `χ²` exceeds the `1 - MODEL_CHECK_P`
//! quantile of that distribution, [`chi2_max`]: with `MODEL_CHECK_P = 1e-6` a fit of a
//! model that holds is rejected about once in a million, so a rejection says that the
//! model does not describe the data, not that the run was unlucky. The fit's `T` is then
//! not a measurement of the bed's temperature (e.g. a driven bed, whose kinetic
//! temperature rises with height, fitted with an isothermal profile; or the crystal's
//! front at 0.3 `T_c`, where the local EOS stops being exact).
//!
//! The quantile is statrs's χ² inverse CDF (Press et al., *Numerical Recipes*, 3rd ed.,
//! §6.14, for the distribution).

use statrs::distribution::{ChiSquared, ContinuousCDF};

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

/// Whether a fit with this `χ²` and `dof` passes: `true` also when there is nothing to
/// test (`dof = 0` or a non-finite `χ²`, which the fit reports otherwise).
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
