//! # Ordinary least squares of a straight line, with standard errors
//!
//! `y = a + b x` fitted to `n` points by OLS, in the numerically stable centred form
//! (`S_xx = Σ (x - x̄)^2`, `S_xy = Σ (x - x̄)(y - ȳ)`; no `Σx^2 - n x̄^2` cancellation):
//! `b = S_xy / S_xx`, `a = ȳ - b x̄`, residual variance `s^2 = RSS/(n-2)`,
//! `SE(b)^2 = s^2 / S_xx`, `SE(a)^2 = s^2 (1/n + x̄^2/S_xx)`, `cov(a, b) = -x̄ s^2/S_xx`,
//! `R^2 = 1 - RSS/S_yy`. The root `x_0 = -a/b` (for frozen layers against temperature, the
//! critical temperature) has the delta-method error
//! `SE(x_0)^2 = (SE(a)^2 + x_0^2 SE(b)^2 + 2 x_0 cov(a, b)) / b^2`.
//!
//! Reference: N. R. Draper and H. Smith, *Applied Regression Analysis*, 3rd ed. (Wiley,
//! 1998), ch. 1 and 3.

/// The fitted line.
#[derive(Debug, Clone, PartialEq)]
pub struct Line {
    /// Points used.
    pub n: usize,
    /// Slope `b` (units of y per unit of x).
    pub slope: f64,
    /// Its standard error; `None` for `n < 3`.
    pub slope_err: Option<f64>,
    /// Intercept `a` (units of y).
    pub intercept: f64,
    /// Its standard error; `None` for `n < 3`.
    pub intercept_err: Option<f64>,
    /// Covariance of intercept and slope; `None` for `n < 3`.
    pub cov: Option<f64>,
    /// Coefficient of determination (1).
    pub r2: f64,
    /// Root `x_0 = -a/b` (units of x).
    pub root: f64,
    /// Its delta-method standard error; `None` for `n < 3`.
    pub root_err: Option<f64>,
}

/// Errors of the line fit.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum OlsError {
    /// Too few points.
    #[error("a line needs at least 2 points, got {0}")]
    TooFew(usize),
    /// All x equal.
    #[error("all x values are equal ({0}); the slope is undefined")]
    Degenerate(f64),
    /// A value is not finite.
    #[error("point {index}: {what} = {value} is not finite")]
    NotFinite {
        /// 0-based point index.
        index: usize,
        /// `x` or `y`.
        what: &'static str,
        /// The value.
        value: f64,
    },
    /// Lengths differ.
    #[error("x has {0} values but y has {1}")]
    Lengths(usize, usize),
}

/// Fit `y = a + b x` by OLS.
pub fn fit_line(x: &[f64], y: &[f64]) -> Result<Line, OlsError> {
    if x.len() != y.len() {
        return Err(OlsError::Lengths(x.len(), y.len()));
    }
    let n = x.len();
    if n < 2 {
        return Err(OlsError::TooFew(n));
    }
    for (i, (&a, &b)) in x.iter().zip(y).enumerate() {
        if !a.is_finite() {
            return Err(OlsError::NotFinite {
                index: i,
                what: "x",
                value: a,
            });
        }
        if !b.is_finite() {
            return Err(OlsError::NotFinite {
                index: i,
                what: "y",
                value: b,
            });
        }
    }
    let nf = n as f64;
    let xm = x.iter().sum::<f64>() / nf;
    let ym = y.iter().sum::<f64>() / nf;
    let (mut sxx, mut sxy, mut syy) = (0.0, 0.0, 0.0);
    for (&a, &b) in x.iter().zip(y) {
        let (dx, dy) = (a - xm, b - ym);
        sxx += dx * dx;
        sxy += dx * dy;
        syy += dy * dy;
    }
    if sxx <= f64::MIN_POSITIVE * nf {
        return Err(OlsError::Degenerate(xm));
    }
    let slope = sxy / sxx;
    let intercept = ym - slope * xm;
    let rss: f64 = x
        .iter()
        .zip(y)
        .map(|(&a, &b)| {
            let r = b - (intercept + slope * a);
            r * r
        })
        .sum();
    let r2 = if syy > 0.0 { 1.0 - rss / syy } else { 1.0 };
    let root = -intercept / slope;
    let (slope_err, intercept_err, cov, root_err) = if n >= 3 {
        let s2 = rss / (nf - 2.0);
        let vb = s2 / sxx;
        let va = s2 * (1.0 / nf + xm * xm / sxx);
        let c = -xm * s2 / sxx;
        let vr = (va + root * root * vb + 2.0 * root * c) / (slope * slope);
        (
            Some(vb.sqrt()),
            Some(va.sqrt()),
            Some(c),
            Some(vr.max(0.0).sqrt()),
        )
    } else {
        (None, None, None, None)
    };
    Ok(Line {
        n,
        slope,
        slope_err,
        intercept,
        intercept_err,
        cov,
        r2,
        root,
        root_err,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exact_line_is_recovered() {
        let x = [0.5, 1.0, 1.5, 2.0, 2.5];
        let y: Vec<f64> = x.iter().map(|v| 40.0 - 14.9 * v).collect();
        let l = fit_line(&x, &y).unwrap();
        assert!((l.slope + 14.9).abs() < 1e-12 && (l.intercept - 40.0).abs() < 1e-12);
        assert!(l.slope_err.unwrap() < 1e-12 && (l.r2 - 1.0).abs() < 1e-12);
        assert!((l.root - 40.0 / 14.9).abs() < 1e-12);
    }

    #[test]
    fn textbook_errors() {
        // x = 1..5, y = (1, 2, 1.3, 3.75, 2.25): S_xx = 10, S_xy = 4.25, b = 0.425,
        // a = 2.06 - 0.425·3 = 0.785, RSS = S_yy - b S_xy = 4.597 - 1.80625 = 2.79075.
        let x = [1.0, 2.0, 3.0, 4.0, 5.0];
        let y = [1.0, 2.0, 1.3, 3.75, 2.25];
        let l = fit_line(&x, &y).unwrap();
        assert!((l.slope - 0.425).abs() < 1e-12);
        assert!((l.intercept - 0.785).abs() < 1e-12);
        let s2: f64 = 2.790_75 / 3.0;
        assert!((l.slope_err.unwrap() - (s2 / 10.0).sqrt()).abs() < 1e-12);
        assert!((l.intercept_err.unwrap() - (s2 * (0.2 + 0.9)).sqrt()).abs() < 1e-12);
        assert!((l.r2 - (1.0 - 2.790_75 / 4.597)).abs() < 1e-12);
    }

    #[test]
    fn bad_input() {
        assert_eq!(fit_line(&[1.0], &[2.0]), Err(OlsError::TooFew(1)));
        assert!(matches!(
            fit_line(&[1.0, 1.0, 1.0], &[1.0, 2.0, 3.0]),
            Err(OlsError::Degenerate(_))
        ));
        assert!(matches!(
            fit_line(&[1.0, f64::NAN], &[1.0, 2.0]),
            Err(OlsError::NotFinite { index: 1, .. })
        ));
        assert_eq!(fit_line(&[1.0, 2.0], &[1.0]), Err(OlsError::Lengths(2, 1)));
        // Two points: a line, but no errors.
        let l = fit_line(&[1.0, 2.0], &[1.0, 3.0]).unwrap();
        assert!(l.slope_err.is_none() && (l.slope - 2.0).abs() < 1e-15);
    }
}
