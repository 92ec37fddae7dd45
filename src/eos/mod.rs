//! # Equations of state for hard disks
//!
//! Each model gives the compressibility factor `Z(nu) = P/(n T)` of hard disks at area
//! fraction `nu`, its derivative `dZ/dnu`, and the profile function
//! `F(nu) = Z(nu) + ∫ Z(s)/s ds` that the hydrostatic profile needs
//! (see [`crate::profile`]). The additive constant of `F` is fixed by
//! `F(nu) = Z(nu) + ln(nu) + ∫_0^nu (Z(s) - 1)/s ds`, so `F - ln nu` is finite as `nu -> 0`.
//!
//! Models ([`Model`]):
//! - `Luding` (default): `Z = 1 + P4 + m(nu) [P_dense - P4]`, Luding's global EOS;
//! - `Henderson`: `Z = 1 + 2 nu (1 - 7nu/16)/(1-nu)^2`;
//! - `Enskog`: `Z = 1 + P4` (the seed's "Enskog" curve, no merging);
//! - `Ideal`: `Z = 1` (barometric profile).
//!
//! ## Numerics
//! - Everything except the merged term has a closed form ([`terms`]).
//! - The merged term `∫ m (P_dense - P4)/s ds` is tabulated once per [`Eos`] as an adaptive
//!   piecewise-Chebyshev antiderivative in the logit variable `y = ln(nu/(nu_top - nu))`.
//!   In `y` the integrand is bounded at both ends (the `1/(nu_max - nu)` singularity of
//!   `P_dense` becomes linear growth in `y`), so the table covers `|y| ≤ 37` and exact
//!   linear asymptotes take over beyond.
//! - States are carried as [`Point`]s holding `nu`, the gap `nu_top - nu` and `ln nu`,
//!   each computed from `y` without cancellation: near close packing the gap is never
//!   formed by subtraction, and the dilute tail lives in log space.
//! - `nu_top` is where the model stops being a valid fluid: `nu_max = pi/(2 sqrt 3)` for
//!   Luding, the pole `nu = 1` for Henderson, the pressure maximum for P4-only (whose
//!   pressure turns over near `nu ≈ 0.87`), and infinity for the ideal gas.
//!
//! All quantities here are dimensionless (reduced units).
//!
//! ## References
//! - S. Luding, "Global equation of state of two-dimensional hard sphere systems",
//!   Phys. Rev. E 63, 042201 (2001).
//! - D. Henderson, Mol. Phys. 30, 971 (1975).
//! - A. E. Koser and P. V. Quinn, arXiv:1011.5213, Eqs. 2–3 (typos fixed as in
//!   `docs/theory.md`).

pub mod cheb;
pub mod terms;

use serde::{Deserialize, Serialize};
use std::f64::consts::PI;
use std::fmt;
use std::str::FromStr;
use terms::{logistic, logistic_pair};

/// The logit range covered by the merged-term table; beyond it exact asymptotes apply.
const Y_TABLE: f64 = 37.0;

/// An equation-of-state model.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Model {
    /// Luding's global EOS (default).
    #[default]
    Luding,
    /// Henderson's EOS.
    Henderson,
    /// `Z = 1 + P4` only (the seed's "Enskog" profile).
    Enskog,
    /// The ideal gas, `Z = 1`.
    Ideal,
}

impl Model {
    /// All models, in the order reports list them.
    pub const ALL: [Model; 4] = [Model::Luding, Model::Henderson, Model::Enskog, Model::Ideal];

    /// Lower-case name used on the command line and in tables.
    pub fn name(self) -> &'static str {
        match self {
            Model::Luding => "luding",
            Model::Henderson => "henderson",
            Model::Enskog => "enskog",
            Model::Ideal => "ideal",
        }
    }
}

impl fmt::Display for Model {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Model {
    type Err = EosError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.to_ascii_lowercase().as_str() {
            "luding" | "global" => Ok(Model::Luding),
            "henderson" => Ok(Model::Henderson),
            "enskog" | "p4" => Ok(Model::Enskog),
            "ideal" | "ideal-gas" => Ok(Model::Ideal),
            _ => Err(EosError::UnknownModel(s.to_string())),
        }
    }
}

/// The constants of the EOS models; every one is configurable. Defaults as in
/// Luding (2001) and `../shared/notes/reading-the-seed.md`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Constants {
    /// `a` in Henderson's `(1 - a nu)` (default 7/16).
    pub a: f64,
    /// `b` in `g4`'s correction `b nu^3/(1-nu)^4` (default 1/128 = (1/16)/8).
    pub b: f64,
    /// `c1` in `h(x) = 1 + c1 x + c3 x^3` (default -0.04).
    pub c1: f64,
    /// `c3` in `h(x)` (default 3.25).
    pub c3: f64,
    /// Close packing `nu_max` where `P_dense` diverges (default `pi/(2 sqrt 3)`).
    pub nu_max: f64,
    /// Width `m0` of the merging function (default 0.0111).
    pub m0: f64,
    /// Centre `nu_c` of the merging function, Luding's freezing point (default 0.699).
    pub nu_c: f64,
}

impl Default for Constants {
    fn default() -> Self {
        Self {
            a: 7.0 / 16.0,
            b: 1.0 / 128.0,
            c1: -0.04,
            c3: 3.25,
            nu_max: PI / (2.0 * 3f64.sqrt()),
            m0: 0.0111,
            nu_c: 0.699,
        }
    }
}

/// Errors of EOS construction and evaluation.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum EosError {
    /// The model name is not known.
    #[error("unknown EOS model '{0}' (expected luding, henderson, enskog or ideal)")]
    UnknownModel(String),
    /// A constant is out of its valid range.
    #[error("EOS constant {name} = {value}: {reason}")]
    InvalidConstant {
        name: &'static str,
        value: f64,
        reason: &'static str,
    },
    /// The pressure `nu Z` is not increasing below `nu_max` (a van der Waals loop).
    #[error("the {model} EOS with these constants has a non-increasing pressure near nu = {nu:.6}; a hydrostatic profile is undefined")]
    NonMonotone { model: Model, nu: f64 },
    /// An area fraction outside the model's fluid range `[0, nu_top)`.
    #[error("area fraction nu = {nu} is outside the {model} EOS range [0, {top})")]
    OutOfRange { model: Model, nu: f64, top: f64 },
}

/// A state on the EOS, carried in three cancellation-free forms.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Point {
    /// Logit `y = ln(nu/(nu_top - nu))` (for the ideal gas, `y = ln nu`).
    pub y: f64,
    /// Area fraction `nu` (dimensionless).
    pub nu: f64,
    /// Gap `nu_top - nu` (infinite for the ideal gas).
    pub gap: f64,
    /// `ln nu`.
    pub ln_nu: f64,
}

/// Everything the profile needs at one state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Eval {
    /// Compressibility factor `Z`.
    pub z: f64,
    /// `dZ/dnu` (`~ 1/gap^2` near a pole: infinite once the gap is below ~1e-154, where
    /// `Z`, `F` and `f_y` are still finite; use `f_y` for steps in `y`).
    pub dz: f64,
    /// Profile function `F(nu)`.
    pub f: f64,
    /// `F - Z` (`ln nu` plus the integrals), summed without forming `F` first.
    pub f_rest: f64,
    /// `dF/dy = (gap/nu_top) d(nu Z)/dnu` along the logit variable (always > 0 inside the
    /// range), formed from `gap dZ/dnu` so that it is finite wherever `Z` is.
    pub f_y: f64,
    /// Reduced pressure `nu Z` (equals `P pi D^2/(4 T)`).
    pub pressure: f64,
    /// `d(nu Z)/dnu = Z + nu dZ/dnu` (infinite where `dz` is).
    pub dpressure: f64,
}

/// The merged-term table of Luding's EOS.
#[derive(Debug, Clone)]
struct Merged {
    table: cheb::Antiderivative,
    /// `lim_{nu->0} m (P_dense - P4)`: coefficient of the `ln nu` part (≈ 1e-27 by default).
    c0: f64,
    /// `lim_{y->inf}` of the integrand in `y`: `2 m(nu_max)`.
    w_inf: f64,
    /// Below `y_flat_lo` the integrand is < 1e-18: the table is constant `t_flat_lo` there.
    y_flat_lo: f64,
    t_flat_lo: f64,
    /// Above `y_flat_hi` the integrand equals `w_inf` to 1e-18: the table is linear there.
    y_flat_hi: f64,
    t_flat_hi: f64,
}

/// A configured equation of state (cheap to clone; build once and reuse).
#[derive(Debug, Clone)]
pub struct Eos {
    model: Model,
    k: Constants,
    /// Upper end of the fluid range, `nu_top`.
    top: f64,
    ln_top: f64,
    /// `1/m0`.
    inv_m0: f64,
    /// The fluid ends at a pressure maximum (`nu_top` is where `d(nu Z)/dnu` turns), so the
    /// pressure is bounded; otherwise it diverges at `nu_top`.
    bounded: bool,
    merged: Option<Merged>,
}

impl Default for Eos {
    fn default() -> Self {
        Self::new(Model::Luding, Constants::default()).expect("default constants are valid")
    }
}

impl Eos {
    /// Build a model with the given constants (validated).
    pub fn new(model: Model, k: Constants) -> Result<Self, EosError> {
        validate(&k)?;
        let mut eos = Self {
            model,
            k,
            top: match model {
                Model::Luding => k.nu_max,
                Model::Henderson | Model::Enskog => 1.0,
                Model::Ideal => f64::INFINITY,
            },
            ln_top: 0.0,
            inv_m0: 1.0 / k.m0,
            bounded: false,
            merged: None,
        };
        eos.ln_top = eos.top.ln();
        if model == Model::Luding {
            eos.merged = Some(eos.build_merged());
        }
        if model != Model::Ideal {
            if let Some(nu) = eos.first_pressure_turn() {
                if model == Model::Luding {
                    return Err(EosError::NonMonotone { model, nu });
                }
                // P4-only (and Henderson with odd constants): the fluid ends at the pressure maximum.
                eos.top = nu;
                eos.ln_top = nu.ln();
                eos.bounded = true;
            }
        }
        Ok(eos)
    }

    /// Build a model with default constants.
    pub fn with_model(model: Model) -> Self {
        Self::new(model, Constants::default()).expect("default constants are valid")
    }

    /// The model.
    pub fn model(&self) -> Model {
        self.model
    }

    /// The constants.
    pub fn constants(&self) -> &Constants {
        &self.k
    }

    /// Panels of the merged-term table (0 for models without one); a diagnostic.
    pub fn table_panels(&self) -> usize {
        self.merged.as_ref().map_or(0, |m| m.table.panel_count())
    }

    /// Whether the pressure `nu Z` is bounded on the fluid range: true when the range ends at
    /// a pressure maximum (P4-only with `b > 0`), false when it diverges at `nu_top`
    /// (Luding, Henderson, P4-only with `b = 0`, which is Henderson) or for the ideal gas.
    pub fn pressure_is_bounded(&self) -> bool {
        self.bounded
    }

    /// Upper end `nu_top` of the fluid range (infinite for the ideal gas).
    pub fn nu_top(&self) -> f64 {
        self.top
    }

    /// The state at logit `y` (any finite `y`).
    #[inline]
    pub fn point_y(&self, y: f64) -> Point {
        if self.top.is_infinite() {
            return Point {
                y,
                nu: y.exp(),
                gap: f64::INFINITY,
                ln_nu: y,
            };
        }
        // One exp: e = e^{-|y|}; nu = top σ(y), gap = top σ(-y), ln nu = ln top - ln(1 + e^{-y}).
        let e = (-y.abs()).exp();
        let d = 1.0 / (1.0 + e);
        let l = e.ln_1p();
        let (s_pos, s_neg, soft) = if y >= 0.0 {
            (d, e * d, l)
        } else {
            (e * d, d, l - y)
        };
        Point {
            y,
            nu: self.top * s_pos,
            gap: self.top * s_neg,
            ln_nu: self.ln_top - soft,
        }
    }

    /// The state at area fraction `nu`, `0 < nu < nu_top`.
    pub fn point(&self, nu: f64) -> Result<Point, EosError> {
        if !(nu > 0.0 && nu < self.top) {
            return Err(EosError::OutOfRange {
                model: self.model,
                nu,
                top: self.top,
            });
        }
        Ok(self.point_gap(nu, self.top - nu))
    }

    /// The state given `nu` and an accurately known gap `nu_top - nu`.
    pub fn point_gap(&self, nu: f64, gap: f64) -> Point {
        let ln_nu = nu.ln();
        let y = if self.top.is_infinite() {
            ln_nu
        } else {
            ln_nu - gap.ln()
        };
        Point { y, nu, gap, ln_nu }
    }

    /// `1 - nu`, formed from the gap where that is more accurate.
    #[inline]
    fn one_minus(&self, p: &Point) -> (f64, f64) {
        if p.nu < 0.5 {
            (1.0 - p.nu, (-p.nu).ln_1p())
        } else {
            let u = (1.0 - self.top) + p.gap;
            (u, u.ln())
        }
    }

    /// `P4`, `dP4/dnu`, `∫_0^nu P4/s ds`, `(1 - nu) dP4/dnu` (finite where `P4` is) and `1/(1 - nu)`.
    #[inline]
    fn p4_parts(&self, p: &Point, with_integral: bool) -> (f64, f64, f64, f64, f64) {
        let (u, ln_u) = self.one_minus(p);
        let iu = 1.0 / u;
        let (hv, hd) = terms::henderson_inv(p.nu, iu, self.k.a);
        // With b = 0 the quartic is exactly 0; skip it, since near the pole nu = 1 (reached
        // only then: b > 0 ends the fluid at a pressure maximum) its (nu/u)^4 overflows and
        // 0 · inf would be NaN.
        let quartic = self.k.b > 0.0;
        let (qv, qd) = if quartic {
            terms::quartic_inv(p.nu, iu, self.k.b)
        } else {
            (0.0, 0.0)
        };
        let int = if with_integral {
            let x = p.nu * iu;
            let q = if quartic {
                terms::quartic_integral(x, ln_u, self.k.b)
            } else {
                0.0
            };
            terms::henderson_integral(x, ln_u, self.k.a) - q
        } else {
            0.0
        };
        let qdu = if quartic {
            terms::quartic_du(p.nu, iu, self.k.b)
        } else {
            0.0
        };
        let du = terms::henderson_du(p.nu, iu, self.k.a) - qdu;
        (hv - qv, hd - qd, int, du, iu)
    }

    /// Full evaluation at a state (the profile's inner loop).
    #[inline]
    pub fn eval(&self, p: &Point) -> Eval {
        let k = &self.k;
        // `gdz = gap dZ/dnu`, formed without `dZ/dnu` itself: near a pole `dZ/dnu ~ 1/gap^2`
        // overflows (gap below ~1e-154, T* below ~1e-153) long before `Z ~ 1/gap` does, and
        // `f_y` needs only the product.
        let (z, dz, integral, gdz) = match self.model {
            Model::Ideal => (1.0, 0.0, 0.0, 0.0),
            Model::Henderson => {
                let (u, ln_u) = self.one_minus(p);
                let iu = 1.0 / u;
                let (hv, hd) = terms::henderson(p.nu, u, k.a);
                let gdz = (p.gap * iu) * terms::henderson_du(p.nu, iu, k.a);
                (
                    1.0 + hv,
                    hd,
                    terms::henderson_integral(p.nu / u, ln_u, k.a),
                    gdz,
                )
            }
            Model::Enskog => {
                let (p4, dp4, int, du, iu) = self.p4_parts(p, true);
                (1.0 + p4, dp4, int, (p.gap * iu) * du)
            }
            Model::Luding => {
                let (p4, dp4, int, du, iu) = self.p4_parts(p, true);
                let x = (p.nu - k.nu_c) * self.inv_m0;
                let (m, mc) = logistic_pair(x);
                let dm = m * mc * self.inv_m0;
                let (pg, dpd) = terms::dense_times_gap(p.gap, k.nu_max, k.c1, k.c3);
                let pd = pg / p.gap;
                let z = 1.0 + mc * p4 + m * pd;
                let dz = mc * dp4 + m * dpd + dm * (pd - p4);
                // gap dZ = mc gap dP4 + m gap dP_dense + dm (gap P_dense - gap P4).
                let gdpd = terms::dense_deriv_times_gap(p.gap, k.nu_max, k.c1, k.c3);
                let gdz = mc * ((p.gap * iu) * du) + m * gdpd + dm * (pg - p.gap * p4);
                (z, dz, int + self.merged_integral(p), gdz)
            }
        };
        let dpressure = z + p.nu * dz;
        // f_y = (gap/top) d(nu Z)/dnu = (gap/top) Z + (nu/top) gap dZ/dnu.
        let f_y = if self.top.is_infinite() {
            dpressure
        } else {
            (p.gap / self.top) * z + (p.nu / self.top) * gdz
        };
        let f_rest = p.ln_nu + integral;
        Eval {
            z,
            dz,
            f: z + f_rest,
            f_rest,
            f_y,
            pressure: p.nu * z,
            dpressure,
        }
    }

    /// `M(nu) = c0 ln nu + ∫_0^nu [m (P_dense - P4)/s - c0/s] ds`.
    #[inline]
    fn merged_integral(&self, p: &Point) -> f64 {
        let mg = self.merged.as_ref().expect("Luding EOS has its table");
        let t = if p.y >= mg.y_flat_hi {
            mg.t_flat_hi + mg.w_inf * (p.y - mg.y_flat_hi)
        } else if p.y <= mg.y_flat_lo {
            mg.t_flat_lo
        } else {
            mg.table.eval(p.y)
        };
        mg.c0 * p.ln_nu + t
    }

    /// Integrand of the merged table in `y` (bounded at both ends).
    fn merged_integrand(&self, y: f64, c0: f64) -> f64 {
        let k = &self.k;
        let p = self.point_y(y);
        let (p4, _, _, _, _) = self.p4_parts(&p, false);
        let m = logistic((p.nu - k.nu_c) / k.m0);
        let (h, _) = terms::h_poly(p.gap, k.c1, k.c3);
        let s = p.gap / k.nu_max;
        // (gap/nu_max) [m (P_dense - P4) - c0] with gap P_dense = 2 nu_max h - gap.
        m * (2.0 * h - s) - s * (m * p4 + c0)
    }

    fn build_merged(&self) -> Merged {
        let k = &self.k;
        let (h_at_0, _) = terms::h_poly(k.nu_max, k.c1, k.c3);
        let c0 = logistic(-k.nu_c / k.m0) * (2.0 * h_at_0 - 1.0);
        let w_inf = 2.0 * logistic((k.nu_max - k.nu_c) / k.m0);
        let w = |y: f64| self.merged_integrand(y, c0);
        let table = cheb::Antiderivative::build(&w, -Y_TABLE, Y_TABLE, 1e-15, 1e-3);
        // Flat ends: scan in steps of 1/64 for where the integrand stops mattering.
        let step = 1.0 / 64.0;
        let mut y_flat_lo = -Y_TABLE;
        while y_flat_lo < Y_TABLE && w(y_flat_lo + step).abs() < 1e-18 {
            y_flat_lo += step;
        }
        let mut y_flat_hi = Y_TABLE;
        while y_flat_hi > y_flat_lo && (w(y_flat_hi - step) - w_inf).abs() < 1e-18 {
            y_flat_hi -= step;
        }
        Merged {
            t_flat_lo: table.eval(y_flat_lo),
            t_flat_hi: table.eval(y_flat_hi),
            table,
            c0,
            w_inf,
            y_flat_lo,
            y_flat_hi,
        }
    }

    /// First `nu` where `d(nu Z)/dnu <= 0`, scanning the logit range, refined by bisection.
    ///
    /// The logit scan steps 49/4000 ≈ 0.012 in `y`. Luding's merging can dip the pressure
    /// over a width of a few `m0` in `nu` around `nu_c` (~6 `m0` in `y`), which that step
    /// misses for `m0` below ~1.3e-4; so `nu_c ± 40 m0` is also scanned in `nu` at `m0/10`.
    fn first_pressure_turn(&self) -> Option<f64> {
        let dp = |y: f64| self.eval(&self.point_y(y)).dpressure;
        let (mut y0, steps) = (-12.0, 4000);
        let dy = (Y_TABLE + 12.0) / steps as f64;
        let mut coarse = None;
        for _ in 0..steps {
            let y1 = y0 + dy;
            if dp(y1) <= 0.0 {
                coarse = Some(self.point_y(bisect_turn(&dp, y0, y1)).nu);
                break;
            }
            y0 = y1;
        }
        let dense = if self.model == Model::Luding {
            self.merging_turn()
        } else {
            None
        };
        match (coarse, dense) {
            (Some(a), Some(b)) => Some(a.min(b)),
            (a, b) => a.or(b),
        }
    }

    /// First `nu` in `nu_c ± 40 m0` (within the range) where `d(nu Z)/dnu <= 0`, sampled in
    /// `nu` at `m0/10` (801 samples) and refined by bisection.
    fn merging_turn(&self) -> Option<f64> {
        let k = &self.k;
        let dp = |nu: f64| self.eval(&self.point_gap(nu, self.top - nu)).dpressure;
        let step = 0.1 * k.m0;
        let mut prev: Option<f64> = None;
        for i in -400..=400 {
            let nu = k.nu_c + f64::from(i) * step;
            if !(nu > 0.0 && nu < self.top) {
                continue;
            }
            if dp(nu) <= 0.0 {
                let lo = prev.unwrap_or((nu - step).max(0.5 * nu));
                return Some(bisect_turn(&dp, lo, nu));
            }
            prev = Some(nu);
        }
        None
    }

    /// Compressibility factor `Z(nu)`.
    pub fn z(&self, nu: f64) -> Result<f64, EosError> {
        Ok(self.eval(&self.point(nu)?).z)
    }

    /// `dZ/dnu`.
    pub fn dz_dnu(&self, nu: f64) -> Result<f64, EosError> {
        Ok(self.eval(&self.point(nu)?).dz)
    }

    /// Profile function `F(nu)` (see the module docs for its constant).
    pub fn f(&self, nu: f64) -> Result<f64, EosError> {
        Ok(self.eval(&self.point(nu)?).f)
    }

    /// `G(nu) = F(nu) - ln nu = Z + ∫_0^nu (Z - 1)/s ds` (finite as `nu -> 0`).
    pub fn g(&self, nu: f64) -> Result<f64, EosError> {
        let p = self.point(nu)?;
        Ok(self.eval(&p).f - p.ln_nu)
    }

    /// `P4 = 2 nu g4(nu)` (independent of the model).
    pub fn p4(&self, nu: f64) -> f64 {
        let u = 1.0 - nu;
        terms::henderson(nu, u, self.k.a).0 - terms::quartic(nu, u, self.k.b).0
    }

    /// `P_dense(nu)`, infinite at and above `nu_max`.
    pub fn p_dense(&self, nu: f64) -> f64 {
        let gap = self.k.nu_max - nu;
        if gap <= 0.0 {
            return f64::INFINITY;
        }
        terms::dense_times_gap(gap, self.k.nu_max, self.k.c1, self.k.c3).0 / gap
    }

    /// Merging function `m(nu)`.
    pub fn merge(&self, nu: f64) -> f64 {
        logistic((nu - self.k.nu_c) / self.k.m0)
    }
}

/// Bisect `[lo, hi]` (`f(lo) > 0 >= f(hi)`) to the last point where `f > 0`.
fn bisect_turn(f: &dyn Fn(f64) -> f64, mut lo: f64, mut hi: f64) -> f64 {
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if f(mid) > 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    lo
}

/// Smallest merging width `m0`: the pressure-dip scan steps `m0/10` in `nu`, which must be
/// far above the spacing of doubles near `nu_c` (~1.1e-16): at 1e-10 a step is ~1e5 ulp.
/// (With the other constants at their defaults the pressure is non-monotone for every
/// `m0` below ~8.5e-3, so narrower merging is rejected as [`EosError::NonMonotone`] anyway.)
pub const M0_MIN: f64 = 1e-10;

fn validate(k: &Constants) -> Result<(), EosError> {
    let check = |name: &'static str, value: f64, ok: bool, reason: &'static str| {
        if value.is_finite() && ok {
            Ok(())
        } else {
            Err(EosError::InvalidConstant {
                name,
                value,
                reason,
            })
        }
    };
    check(
        "a",
        k.a,
        (0.0..1.0).contains(&k.a),
        "must be finite and in [0, 1)",
    )?;
    check("b", k.b, k.b >= 0.0, "must be finite and >= 0")?;
    check("c1", k.c1, true, "must be finite")?;
    check("c3", k.c3, true, "must be finite")?;
    check(
        "nu_max",
        k.nu_max,
        k.nu_max > 0.0 && k.nu_max < 1.0,
        "must be in (0, 1)",
    )?;
    check(
        "m0",
        k.m0,
        k.m0 >= M0_MIN,
        "must be finite and >= 1e-10 (a narrower merging cannot be resolved in doubles)",
    )?;
    check(
        "nu_c",
        k.nu_c,
        k.nu_c > 0.0 && k.nu_c < k.nu_max,
        "must be in (0, nu_max)",
    )?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn f_derivative_matches_z_over_nu_plus_dz() {
        for model in Model::ALL {
            let eos = Eos::with_model(model);
            for &nu in &[1e-6, 0.05, 0.3, 0.6, 0.69, 0.7, 0.75, 0.8, 0.85] {
                if nu >= eos.nu_top() {
                    continue;
                }
                let h = 1e-6 * nu.min(eos.nu_top() - nu);
                let num = (eos.f(nu + h).unwrap() - eos.f(nu - h).unwrap()) / (2.0 * h);
                let e = eos.eval(&eos.point(nu).unwrap());
                let exact = e.z / nu + e.dz;
                assert!(
                    (num / exact - 1.0).abs() < 1e-6,
                    "{model} nu={nu}: {num} vs {exact}"
                );
            }
        }
    }

    #[test]
    fn a_sharp_merging_dip_is_found_and_m0_is_bounded_below() {
        // The pressure dip near nu_c is a few m0 wide: the logit scan alone (step 0.012 in y)
        // stepped over it for m0 below ~1.3e-4 and accepted a falling pressure.
        for m0 in [8e-3, 1.5e-4, 1e-4, 3e-5, 1e-6, 1e-9, M0_MIN] {
            let k = Constants {
                m0,
                ..Constants::default()
            };
            match Eos::new(Model::Luding, k) {
                Err(EosError::NonMonotone { nu, .. }) => {
                    assert!((nu - k.nu_c).abs() < 0.01, "m0 = {m0}: turn at {nu}");
                    // The reported point is a real turn: the pressure falls just above it
                    // (an unvalidated copy of the model evaluates there).
                    let mut eos = Eos {
                        model: Model::Luding,
                        k,
                        top: k.nu_max,
                        ln_top: k.nu_max.ln(),
                        inv_m0: 1.0 / m0,
                        bounded: false,
                        merged: None,
                    };
                    eos.merged = Some(eos.build_merged());
                    let dp = |x: f64| eos.eval(&eos.point(x).unwrap()).dpressure;
                    let above = nu + 1e-3 * m0;
                    assert!(
                        dp(above) <= 0.0,
                        "m0 = {m0}: d(nu Z)/dnu {} at {above}",
                        dp(above)
                    );
                }
                other => panic!("m0 = {m0}: expected NonMonotone, got {other:?}"),
            }
        }
        assert!(Eos::new(Model::Luding, Constants::default()).is_ok());
        // Below the bound (and 1/m0 = inf): an error naming m0.
        for m0 in [0.5 * M0_MIN, 1e-200, 1e-310, f64::MIN_POSITIVE] {
            let k = Constants {
                m0,
                ..Constants::default()
            };
            assert!(
                matches!(
                    Eos::new(Model::Luding, k),
                    Err(EosError::InvalidConstant { name: "m0", .. })
                ),
                "m0 = {m0}"
            );
        }
    }

    #[test]
    fn enskog_ends_at_its_pressure_maximum() {
        let eos = Eos::with_model(Model::Enskog);
        assert!(eos.nu_top() > 0.8 && eos.nu_top() < 0.9, "{}", eos.nu_top());
        assert!((Eos::with_model(Model::Henderson).nu_top() - 1.0).abs() < 1e-15);
    }
}
