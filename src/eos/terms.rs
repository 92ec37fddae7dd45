//! # Closed-form terms of the hard-disk equations of state
//!
//! All functions are of the area fraction `nu` (dimensionless) and take the
//! complements they need (`1 - nu`, `nu_max - nu`) as separate arguments, so that
//! callers holding an accurate gap never lose it to cancellation.
//!
//! - `P4 = 2 nu g4(nu)`, `g4 = (1 - a nu)/(1-nu)^2 - b nu^3/(1-nu)^4` with `a = 7/16`,
//!   `b = 1/128` (Luding 2001, Eq. 3 of the seed with its typo fixed). The first
//!   term alone is Henderson's contact value.
//! - `P_dense = [2 nu_max/(nu_max - nu)] h(nu_max - nu) - 1`, `h(x) = 1 + c1 x + c3 x^3`.
//! - `m(nu) = 1/(1 + exp((nu_c - nu)/m0))`, evaluated as a stable logistic.
//!
//! ## References
//! - S. Luding, Phys. Rev. E 63, 042201 (2001).
//! - D. Henderson, Mol. Phys. 30, 971 (1975).

/// Stable logistic `1/(1 + e^{-x})`: never overflows, exact limits 0 and 1.
pub fn logistic(x: f64) -> f64 {
    if x >= 0.0 {
        1.0 / (1.0 + (-x).exp())
    } else {
        let e = x.exp();
        e / (1.0 + e)
    }
}

/// `(σ(x), σ(-x))` from one `exp` and one division, both without cancellation.
#[inline]
pub fn logistic_pair(x: f64) -> (f64, f64) {
    let e = (-x.abs()).exp();
    let d = 1.0 / (1.0 + e);
    if x >= 0.0 {
        (d, e * d)
    } else {
        (e * d, d)
    }
}

/// Henderson part `2 nu (1 - a nu)/(1-nu)^2` and its derivative in `nu`.
#[inline]
pub fn henderson(nu: f64, u: f64, a: f64) -> (f64, f64) {
    henderson_inv(nu, 1.0 / u, a)
}

/// [`henderson`] given `1/u`.
#[inline]
pub fn henderson_inv(nu: f64, iu: f64, a: f64) -> (f64, f64) {
    let iu2 = iu * iu;
    let q = 1.0 - a * nu;
    let v = 2.0 * nu * q * iu2;
    // d/dnu [2 nu q / u^2] = 2 q/u^2 - 2 a nu/u^2 + 4 nu q/u^3.
    let dv = (2.0 * q - 2.0 * a * nu) * iu2 + 4.0 * nu * q * iu2 * iu;
    (v, dv)
}

/// `u dv/dnu` of [`henderson`] given `1/u` (`u = 1 - nu`): finite wherever the value is,
/// although `dv/dnu ~ 1/u^3` overflows once `u` is below ~1e-103.
#[inline]
pub fn henderson_du(nu: f64, iu: f64, a: f64) -> f64 {
    let q = 1.0 - a * nu;
    (2.0 * q - 2.0 * a * nu) * iu + 4.0 * nu * q * iu * iu
}

/// The quartic correction `2 b nu^4/(1-nu)^4` (subtracted from Henderson to give P4) and its derivative.
#[inline]
pub fn quartic(nu: f64, u: f64, b: f64) -> (f64, f64) {
    quartic_inv(nu, 1.0 / u, b)
}

/// [`quartic`] given `1/u`.
#[inline]
pub fn quartic_inv(nu: f64, iu: f64, b: f64) -> (f64, f64) {
    let r = nu * iu;
    let r2 = r * r;
    let v = 2.0 * b * r2 * r2;
    // d/dnu (nu/u)^4 = 4 (nu/u)^3 / u^2.
    let dv = 8.0 * b * r2 * r * iu * iu;
    (v, dv)
}

/// `u dv/dnu` of [`quartic`] given `1/u`: `8 b (nu/u)^3 / u`.
#[inline]
pub fn quartic_du(nu: f64, iu: f64, b: f64) -> f64 {
    let r = nu * iu;
    8.0 * b * r * r * r * iu
}

/// `∫_0^nu 2(1 - a s)/(1-s)^2 ds = 2(1-a) X - 2a ln(1-nu)` with `X = nu/(1-nu)`.
#[inline]
pub fn henderson_integral(x: f64, ln_u: f64, a: f64) -> f64 {
    2.0 * (1.0 - a) * x - 2.0 * a * ln_u
}

/// `∫_0^nu 2b s^3/(1-s)^4 ds = 2b [X^3/3 - X^2/2 + X - ln(1+X)]`, `X = nu/(1-nu)`,
/// with a series for small `X` (the bracket is `X^4/4 - X^5/5 + …`) so that it keeps its
/// relative accuracy; elsewhere the closed form's error is ~1e-16 X absolute.
#[inline]
pub fn quartic_integral(x: f64, ln_u: f64, b: f64) -> f64 {
    let bracket = if x < 0.01 {
        // Σ_{k≥4} (-1)^k X^k / k; 8 terms leave an error below X^12/12 < 1e-24 X^4.
        let x2 = x * x;
        let x4 = x2 * x2;
        x4 * (1.0 / 4.0
            + x * (-1.0 / 5.0
                + x * (1.0 / 6.0
                    + x * (-1.0 / 7.0
                        + x * (1.0 / 8.0 + x * (-1.0 / 9.0 + x * (0.1 - x / 11.0)))))))
    } else {
        // ln(1+X) = -ln(1-nu).
        x * x * x / 3.0 - x * x / 2.0 + x + ln_u
    };
    2.0 * b * bracket
}

/// `h(x) = 1 + c1 x + c3 x^3` and `h'(x)`.
#[inline]
pub fn h_poly(x: f64, c1: f64, c3: f64) -> (f64, f64) {
    (1.0 + c1 * x + c3 * x * x * x, c1 + 3.0 * c3 * x * x)
}

/// `gap * P_dense = 2 nu_max h(gap) - gap` (finite as `gap -> 0`), and `dP_dense/dnu`.
#[inline]
pub fn dense_times_gap(gap: f64, nu_max: f64, c1: f64, c3: f64) -> (f64, f64) {
    let (h, dh) = h_poly(gap, c1, c3);
    let pg = 2.0 * nu_max * h - gap;
    // P_dense = 2 nu_max h/gap - 1; d/dnu = -d/dgap = 2 nu_max (h/gap^2 - h'/gap).
    let ig = 1.0 / gap;
    let dp = 2.0 * nu_max * ig * (h * ig - dh);
    (pg, dp)
}

/// `gap dP_dense/dnu = 2 nu_max (h(gap)/gap - h'(gap))`: finite wherever `P_dense` is,
/// although `dP_dense/dnu ~ 1/gap^2` itself overflows once `gap` is below ~1e-154.
#[inline]
pub fn dense_deriv_times_gap(gap: f64, nu_max: f64, c1: f64, c3: f64) -> f64 {
    let (h, dh) = h_poly(gap, c1, c3);
    2.0 * nu_max * (h / gap - dh)
}
