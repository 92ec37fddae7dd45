//! # The hydrostatic density profile of a bed of hard disks
//!
//! Hydrostatic balance `dP/dz = -n m g` with `P = n T Z(nu)` gives, in reduced units
//! (lengths in `D`, `T* = T/(m g D)`), three exact results:
//!
//! 1. **Force balance at the floor**: the floor carries the whole weight,
//!    `nu0 Z(nu0) = (pi/4) mu / T*`. `nu0` follows from one monotone root solve.
//! 2. **Profile**: `z(nu) = z0 + T* [F(nu0) - F(nu)]` with `F = Z + ∫ Z/nu` from
//!    [`crate::eos`]. Point values `nu(z)` invert this by safeguarded Newton in the
//!    logit `y` of `nu`, warm-started by cubic Hermite extrapolation along sorted heights.
//! 3. **Mass in a slab**: `∫_a^b nu dz = T* [nu Z|_a - nu Z|_b]`, so bin averages over
//!    arbitrary edges are exact differences of the reduced pressure `Π = nu Z`.
//!
//! Below `z0` (disk centres cannot be lower than `D/2` above the floor) `nu = 0`.
//! The profile is monotone, finite, and `nu` stays in `[0, nu_top)`.
//!
//! ## Default height range
//! [`Profile::default_top`] ends the range where the mass above has fallen to
//! [`MASS_CUTOFF`] of the total, i.e. `Π(z_top) = MASS_CUTOFF · Π(z0)`; for an ideal gas
//! that is `z0 + T* ln(1/MASS_CUTOFF) ≈ z0 + 13.8 T*`.
//!
//! ## References
//! - A. E. Koser and P. V. Quinn, arXiv:1011.5213 (the seed; its Eq. 5 is replaced by the
//!   force-balance form above, see `docs/theory.md`).
//! - S. Luding, Phys. Rev. E 63, 042201 (2001).

pub mod baselines;
pub mod field;

use crate::eos::{Eos, Eval, Model, Point};
use std::f64::consts::FRAC_PI_4;

/// Fraction of the mass left above the default top of the height range.
pub const MASS_CUTOFF: f64 = 1e-6;

/// Largest floor pressure `(pi/4) mu/T*` a profile is solved at. Near close packing
/// `Z(nu0) ≈ Pi0/nu0` and `F_y ≈ Z` are of the order of the floor pressure, so they must be
/// representable; 1e307 leaves a margin below `f64::MAX` ≈ 1.8e308 and keeps the gap
/// `nu_top - nu0 ≈ 2 nu_max^2/Pi0` a normal double (> 2.2e-308). For `mu = 40` this is
/// `T* >= 3.1e-306`.
pub const MAX_FLOOR_PRESSURE: f64 = 1e307;

/// Bins holding less than this fraction of the mass above them are integrated by
/// Gauss–Legendre instead of a pressure difference (see [`Profile::bin_means`]).
pub const CANCEL_RATIO: f64 = 1e-3;

/// 5-point Gauss–Legendre nodes and weights on [-1, 1].
const GL5_X: [f64; 5] = [
    -0.906_179_845_938_664,
    -0.538_469_310_105_683,
    0.0,
    0.538_469_310_105_683,
    0.906_179_845_938_664,
];
const GL5_W: [f64; 5] = [
    0.236_926_885_056_189_1,
    0.478_628_670_499_366_5,
    0.568_888_888_888_888_9,
    0.478_628_670_499_366_5,
    0.236_926_885_056_189_1,
];

/// Default target error in `y` after the last Newton step (see [`Profile::with_target_error`]).
const TARGET_ERR: f64 = 1e-16;
/// Lower bound on the curvature estimate `|F_yy/F_y|` used to predict Newton's error.
const CURV_FLOOR: f64 = 0.05;
const MAX_ITER: usize = 200;

/// Errors of profile construction.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum ProfileError {
    /// An input out of range.
    #[error("{name} = {value}: {reason}")]
    InvalidInput {
        name: &'static str,
        value: f64,
        reason: &'static str,
    },
    /// A temperature at which the profile cannot be represented in doubles.
    #[error("temperature = {t:e}: {reason}")]
    Temperature { t: f64, reason: String },
    /// The model cannot carry the floor pressure (P4-only below its pressure maximum).
    #[error("the {model} EOS cannot carry the floor pressure nu0 Z(nu0) = {pressure:.6} (its maximum is {max:.6}); the temperature is too low for this model")]
    PressureTooHigh {
        model: Model,
        pressure: f64,
        max: f64,
    },
    /// A temperature field parameter out of range (see [`field::TemperatureField`]).
    #[error("temperature field {parameter} = {value}: {reason}")]
    Field {
        /// The parameter, e.g. `slope` or `heights[3]`.
        parameter: String,
        /// Its value (for a table length mismatch, the length).
        value: f64,
        /// Why it is refused.
        reason: String,
    },
    /// Root finding failed (should not happen inside the validated ranges).
    #[error("root solve for {what} did not converge")]
    NoConvergence { what: &'static str },
}

fn check(
    name: &'static str,
    value: f64,
    ok: bool,
    reason: &'static str,
) -> Result<(), ProfileError> {
    if value.is_finite() && ok {
        Ok(())
    } else {
        Err(ProfileError::InvalidInput {
            name,
            value,
            reason,
        })
    }
}

/// A solved state at one height.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Level {
    /// Logit of `nu` (see [`crate::eos::Point`]).
    pub y: f64,
    /// Reduced pressure `Π = nu Z` (so `T* Π` is the mass above, in layers·pi/4).
    pub pressure: f64,
}

/// The density profile of one bed: `mu` layers at reduced temperature `T*`.
#[derive(Debug, Clone)]
pub struct Profile<'a> {
    eos: &'a Eos,
    mu: f64,
    t: f64,
    z0: f64,
    bottom: Point,
    bottom_eval: Eval,
    /// `Z(nu0) = p0/nu0` as a double-double (hi, lo), from force balance.
    z0_dd: (f64, f64),
    /// `F(nu0) - Z(nu0)`: the moderate part of `F(nu0)`.
    f0_rest: f64,
    target_err: f64,
}

impl<'a> Profile<'a> {
    /// Solve force balance for `nu0`. `mu > 0` layers, `t_reduced = T/(m g D) > 0`, `z0 >= 0` (in D).
    pub fn new(eos: &'a Eos, mu: f64, t_reduced: f64, z0: f64) -> Result<Self, ProfileError> {
        check("mu", mu, mu > 0.0, "must be finite and > 0")?;
        check(
            "temperature",
            t_reduced,
            t_reduced > 0.0,
            "must be finite and > 0",
        )?;
        check("z0", z0, z0 >= 0.0, "must be finite and >= 0")?;
        let p0 = FRAC_PI_4 * mu / t_reduced;
        if !p0.is_finite() || p0 > MAX_FLOOR_PRESSURE {
            return Err(ProfileError::Temperature {
                t: t_reduced,
                reason: format!(
                    "below the smallest reduced temperature {:e} this bed of mu = {mu:?} layers can be solved at: \
                     its floor pressure (pi/4) mu/T* is {}, above the limit {MAX_FLOOR_PRESSURE:e} (Z(nu0) ~ 1/gap0 must stay representable)",
                    FRAC_PI_4 * mu / MAX_FLOOR_PRESSURE,
                    if p0.is_finite() { format!("{p0:e}") } else { "beyond f64::MAX".to_string() },
                ),
            });
        }
        if p0.is_nan() || p0 <= 0.0 {
            return Err(ProfileError::Temperature {
                t: t_reduced,
                reason: format!(
                    "too high for mu = {mu:?} layers: the floor pressure (pi/4) mu/T* underflows to 0"
                ),
            });
        }
        let bottom = solve_pressure(eos, p0)?;
        let bottom_eval = eos.eval(&bottom);
        // Near close packing F(nu0) ≈ Z(nu0) is huge and the profile lives in the small
        // difference F(nu0) - (z - z0)/T*. Z(nu0) from the root's state carries the root's
        // rounding times dZ/dnu ~ 1/gap^2; force balance gives it to an ulp instead:
        // Z(nu0) = (pi/4) mu/(T* nu0), kept as a double-double.
        let (ph, pl) = two_prod(FRAC_PI_4, mu);
        let pl = pl + PI4_LO * mu;
        let p_dd = dd_div((ph, pl), t_reduced);
        // In the dense half nu0 = nu_top - gap0 exactly as a double-double (there the gap is
        // the accurate variable); in the dilute half nu0 itself is.
        let nu0_dd = if eos.nu_top().is_finite() && bottom.gap < bottom.nu {
            two_sum(eos.nu_top(), -bottom.gap)
        } else {
            (bottom.nu, 0.0)
        };
        let z0_dd = dd_div_dd(p_dd, nu0_dd);
        let f0_rest = bottom_eval.f_rest;
        Ok(Self {
            eos,
            mu,
            t: t_reduced,
            z0,
            bottom,
            bottom_eval,
            z0_dd,
            f0_rest,
            target_err: TARGET_ERR,
        })
    }

    /// Override the target error in `y` of each point solve (default 1e-16, round-off).
    /// Newton stops when its predicted error after the current step, `|F_yy/F_y| s^2/2`
    /// (curvature from the neighbouring levels, times a safety factor), is below the
    /// target; larger targets trade accuracy for speed in the benchmark.
    pub fn with_target_error(mut self, err: f64) -> Self {
        self.target_err = err;
        self
    }

    /// Layers `mu`.
    pub fn mu(&self) -> f64 {
        self.mu
    }

    /// Reduced temperature `T*`.
    pub fn temperature(&self) -> f64 {
        self.t
    }

    /// Height of the lowest centres `z0` (in D).
    pub fn z0(&self) -> f64 {
        self.z0
    }

    /// Density at the floor `nu0`.
    pub fn nu0(&self) -> f64 {
        self.bottom.nu
    }

    /// `nu_top - nu0`, computed without cancellation.
    pub fn gap0(&self) -> f64 {
        self.bottom.gap
    }

    /// Floor state.
    pub fn bottom(&self) -> &Point {
        &self.bottom
    }

    /// The EOS.
    pub fn eos(&self) -> &Eos {
        self.eos
    }

    /// Point value `nu(z)` (0 below `z0`).
    pub fn nu_at(&self, z: f64) -> f64 {
        let mut out = [0.0];
        self.nu_at_sorted(&[z], &mut out);
        out[0]
    }

    /// Point values at ascending heights `zs` into `out`.
    pub fn nu_at_sorted(&self, zs: &[f64], out: &mut [f64]) {
        self.levels(zs, |i, lv| {
            out[i] = match lv {
                Some(l) => self.eos.point_y(l.y).nu,
                None => 0.0,
            }
        });
    }

    /// Bin means of `nu` over ascending `edges` (`edges.len() - 1` bins) into `out`,
    /// from the slab-mass identity.
    ///
    /// A bin that holds less than [`CANCEL_RATIO`] of the mass above it (the dense bottom
    /// of a tall frozen bed) would lose digits in the difference `T* (Π_a - Π_b)`; there
    /// the mass is instead a 5-point Gauss–Legendre sum of point values, which is exact to
    /// round-off because such a bin's density is nearly constant.
    pub fn bin_means(&self, edges: &[f64], out: &mut Vec<f64>) {
        out.clear();
        let t = self.t;
        // By force balance the mass above z0 is exactly (pi/4) mu (the root's state would
        // carry its rounding times the huge pressure of a frozen bed).
        let total = FRAC_PI_4 * self.mu;
        let mut above = Vec::with_capacity(edges.len());
        self.levels(edges, |_, lv| {
            above.push(match lv {
                Some(l) => t * l.pressure,
                None => total,
            })
        });
        let mut flagged = Vec::new();
        let mut nodes = Vec::new();
        for i in 0..edges.len().saturating_sub(1) {
            let (a, b) = (above[i], above[i + 1]);
            let m = a - b;
            if b > 0.0 && edges[i + 1] > self.z0 && m < CANCEL_RATIO * a {
                let (lo, hi) = (edges[i].max(self.z0), edges[i + 1]);
                let (c, h) = (0.5 * (lo + hi), 0.5 * (hi - lo));
                nodes.extend(GL5_X.iter().map(|x| c + h * x));
                flagged.push((i, h));
            }
            // Below z0 there are no centres: exactly 0, not the rounding of `total` against
            // the root's pressure at z0. Elsewhere a mass is never negative.
            let m = if edges[i + 1] <= self.z0 {
                0.0
            } else {
                m.max(0.0)
            };
            out.push(m / (edges[i + 1] - edges[i]));
        }
        if !flagged.is_empty() {
            let mut nu = vec![0.0; nodes.len()];
            self.nu_at_sorted(&nodes, &mut nu);
            for (k, (i, h)) in flagged.into_iter().enumerate() {
                let m: f64 = GL5_W
                    .iter()
                    .zip(&nu[5 * k..5 * k + 5])
                    .map(|(w, v)| w * v)
                    .sum();
                out[i] = m * h / (edges[i + 1] - edges[i]);
            }
        }
    }

    /// Mass above height `z`, `∫_z^∞ nu dz' = T* Π(z)` (in D; the total is `(pi/4) mu`).
    pub fn mass_above(&self, z: f64) -> f64 {
        let mut m = 0.0;
        self.levels(&[z], |_, lv| {
            m = match lv {
                Some(l) => self.t * l.pressure,
                None => FRAC_PI_4 * self.mu,
            }
        });
        m
    }

    /// Height where the mass above falls to `fraction` of the total (the default top uses [`MASS_CUTOFF`]).
    pub fn height_of_mass_fraction(&self, fraction: f64) -> Result<f64, ProfileError> {
        check(
            "fraction",
            fraction,
            fraction > 0.0 && fraction <= 1.0,
            "must be in (0, 1]",
        )?;
        let p = solve_pressure(self.eos, self.bottom_eval.pressure * fraction)?;
        let f = self.eos.eval(&p).f;
        self.finite_height(self.z0 + self.t * (self.f0() - f), fraction)
    }

    /// `z` if finite, else the error of a bed too hot for its heights to be doubles.
    fn finite_height(&self, z: f64, fraction: f64) -> Result<f64, ProfileError> {
        if z.is_finite() {
            return Ok(z);
        }
        Err(ProfileError::Temperature {
            t: self.t,
            reason: format!(
                "too high: the height where the mass above falls to {fraction:e} of the total, \
                 z0 + T* [F(nu0) - F(nu)], is beyond the largest double {:e} (D)",
                f64::MAX
            ),
        })
    }

    /// `F(nu0)`.
    fn f0(&self) -> f64 {
        self.z0_dd.0 + (self.z0_dd.1 + self.f0_rest)
    }

    /// The target `F(nu(z)) = F(nu0) - (z - z0)/T*`, with the large terms cancelled exactly.
    #[inline]
    fn phi(&self, z: f64) -> f64 {
        let (s, e) = two_sum(z, -self.z0);
        let (dh, dl) = dd_div((s, e), self.t);
        (self.z0_dd.0 - dh) + ((self.z0_dd.1 - dl) + self.f0_rest)
    }

    /// Default top of the height range (see the module docs); an error when that height is
    /// not a finite double (`T*` above ~1.3e307).
    pub fn default_top(&self) -> Result<f64, ProfileError> {
        match self.height_of_mass_fraction(MASS_CUTOFF) {
            Err(ProfileError::NoConvergence { .. }) => {
                self.finite_height(self.z0 + self.t * MASS_CUTOFF.recip().ln(), MASS_CUTOFF)
            }
            r => r,
        }
    }

    /// Solve the profile at ascending heights; `visit(i, None)` below `z0`.
    pub fn levels(&self, zs: &[f64], mut visit: impl FnMut(usize, Option<Level>)) {
        let f0 = self.f0();
        // History for Hermite extrapolation: (phi, y, dy/dphi).
        let mut hist: [(f64, f64, f64); 2] = [(f0, self.bottom.y, 1.0 / self.bottom_eval.f_y); 2];
        let mut have = 1usize;
        for (i, &z) in zs.iter().enumerate() {
            if z < self.z0 || z.is_nan() {
                visit(i, None);
                continue;
            }
            let phi = self.phi(z);
            let (pa, ya, da) = hist[0];
            let (pb, yb, db) = hist[1];
            // Predictor: Hermite cubic through the last two solutions, else one Newton step.
            let newton = yb + (phi - pb) * db;
            let mut y = if have >= 2 && (pb - pa).abs() > 0.0 {
                let d = pb - pa;
                let t = (phi - pa) / d;
                let (t2, t3) = (t * t, t * t * t);
                let h = (2.0 * t3 - 3.0 * t2 + 1.0) * ya
                    + (t3 - 2.0 * t2 + t) * d * da
                    + (-2.0 * t3 + 3.0 * t2) * yb
                    + (t3 - t2) * d * db;
                if h.is_finite() && h <= yb {
                    h
                } else {
                    newton
                }
            } else {
                newton
            };
            let hi_hint = if phi < pb { yb } else { f64::INFINITY };
            if phi < pb {
                y = y.min(yb);
            }
            // |F_yy/F_y| = |d ln F_y/dy| from the last two levels (dy/dphi = 1/F_y).
            let curv = if have >= 2 && (yb - ya).abs() > 0.0 {
                ((da / db).ln() / (yb - ya)).abs()
            } else {
                f64::INFINITY
            };
            let lv = self.newton(phi, y, hi_hint, curv);
            let dy = match lv.1 {
                fy if fy > 0.0 && fy.is_finite() => 1.0 / fy,
                _ => db,
            };
            // A repeated height adds no information to the extrapolation (exact test intended).
            #[allow(clippy::float_cmp)]
            let new_height = phi != pb;
            if new_height {
                hist = [hist[1], (phi, lv.0.y, dy)];
                have += 1;
            }
            visit(i, Some(lv.0));
        }
    }

    /// Safeguarded Newton for `F(y) = phi`; returns the level and `dF/dy` near it.
    fn newton(&self, phi: f64, mut y: f64, hi_hint: f64, curv_hist: f64) -> (Level, f64) {
        let eos = self.eos;
        let mut curv = curv_hist;
        let mut prev: Option<(f64, f64)> = None; // (y, F_y) of the previous iterate
        let (mut lo, mut hi) = (f64::NEG_INFINITY, f64::INFINITY);
        if hi_hint.is_finite() {
            // The root lies at or below the previous level when phi decreased.
            hi = hi_hint + 1e-12 * (1.0 + hi_hint.abs());
        }
        for _ in 0..MAX_ITER {
            let p = eos.point_y(y);
            let e = eos.eval(&p);
            let r = phi - e.f;
            if r < 0.0 {
                hi = hi.min(y);
            } else {
                lo = lo.max(y);
            }
            let s = r / e.f_y;
            if let Some((py, pfy)) = prev {
                if (y - py).abs() > 0.0 {
                    // A local curvature estimate from this solve's own iterates.
                    curv = ((e.f_y / pfy).ln() / (y - py)).abs();
                }
            }
            prev = Some((y, e.f_y));
            // Newton's error after this step is ≈ |F_yy/F_y| s^2/2; estimate it with a
            // safety factor of 4 (and a floor), or stop on a round-off-sized step.
            let c = (4.0 * curv).max(CURV_FLOOR);
            let predicted = 0.5 * c * s * s;
            if s.is_finite()
                && (predicted <= self.target_err * (1.0 + y.abs())
                    || s.abs() <= 4.0 * f64::EPSILON * (1.0 + y.abs()))
            {
                // dPi/dy = d(nu Z)/dnu · dnu/dy = nu F_y (dnu/dy = nu gap/top); F_y stays
                // finite where d(nu Z)/dnu ~ 1/gap^2 overflows.
                let pressure = e.pressure + e.f_y * p.nu * s;
                return (Level { y: y + s, pressure }, e.f_y);
            }
            let mut next = y + s;
            if !next.is_finite() || next <= lo || next >= hi {
                next = match (lo.is_finite(), hi.is_finite()) {
                    (true, true) => 0.5 * (lo + hi),
                    (true, false) => y + (1.0 + y.abs()),
                    (false, true) => y - (1.0 + y.abs()),
                    (false, false) => y,
                };
            }
            // No representable progress left (exact test intended).
            #[allow(clippy::float_cmp)]
            let stuck = next == y;
            if stuck {
                return (
                    Level {
                        y,
                        pressure: e.pressure,
                    },
                    e.f_y,
                );
            }
            y = next;
        }
        let e = eos.eval(&eos.point_y(y));
        (
            Level {
                y,
                pressure: e.pressure,
            },
            e.f_y,
        )
    }
}

/// Low part of pi/4 (`FRAC_PI_4 + PI4_LO` is pi/4 to ~1e-33).
const PI4_LO: f64 = 3.061616997868383e-17;

/// Error-free sum: `a + b = s + e` exactly.
#[inline]
fn two_sum(a: f64, b: f64) -> (f64, f64) {
    let s = a + b;
    let bb = s - a;
    (s, (a - (s - bb)) + (b - bb))
}

/// Error-free product: `a b = p + e` exactly.
#[inline]
fn two_prod(a: f64, b: f64) -> (f64, f64) {
    let p = a * b;
    (p, a.mul_add(b, -p))
}

/// Double-double divided by a double, to ~2 ulp of the double-double.
#[inline]
fn dd_div((h, l): (f64, f64), d: f64) -> (f64, f64) {
    let q = h / d;
    let r = ((-q).mul_add(d, h) + l) / d;
    two_sum(q, r)
}

/// Double-double divided by a double-double.
#[inline]
fn dd_div_dd((h, l): (f64, f64), (dh, dl): (f64, f64)) -> (f64, f64) {
    let q = h / dh;
    let r = ((-q).mul_add(dh, h) - q * dl + l) / dh;
    two_sum(q, r)
}

/// Two Newton steps on the relative residual `nu Z/p - 1`, which (unlike the log form,
/// whose `ln nu` carries an absolute rounding of ~ulp(|ln nu|)) is accurate to ~1 ulp.
fn polish_pressure(eos: &Eos, p: f64, mut y: f64) -> Point {
    for _ in 0..2 {
        let pt = eos.point_y(y);
        let e = eos.eval(&pt);
        let r = (e.pressure - p) / p;
        // d ln(nu Z)/dy = F_y/Z (F_y = (gap/top) d(nu Z)/dnu, finite where that overflows).
        let dlog = e.f_y / e.z;
        let s = -r / dlog;
        if !s.is_finite() || s.abs() > 1e-8 * (1.0 + y.abs()) {
            break;
        }
        y += s;
    }
    eos.point_y(y)
}

/// Solve `nu Z(nu) = p` (reduced pressure `p > 0`) for the state, by safeguarded Newton on `ln(nu Z)` in `y`.
pub fn solve_pressure(eos: &Eos, p: f64) -> Result<Point, ProfileError> {
    let top = eos.nu_top();
    let ln_p = p.ln();
    if eos.model() == Model::Ideal {
        return Ok(eos.point_y(ln_p));
    }
    // A model whose fluid ends at a pressure maximum cannot carry more. Which models do is
    // the EOS's finding, not the model's name: P4-only with b = 0 is Henderson, unbounded.
    if eos.pressure_is_bounded() {
        let p_top = eos.eval(&eos.point_y(60.0)).pressure;
        if p >= p_top {
            return Err(ProfileError::PressureTooHigh {
                model: eos.model(),
                pressure: p,
                max: p_top,
            });
        }
    }
    // Asymptotes: dilute nu ≈ p; dense gap ≈ 2 top^2/p (Luding) or pressure-pole forms.
    let mut y = if p < 1.0 {
        ln_p - top.ln()
    } else {
        (p / (2.0 * top)).ln().max(ln_p - top.ln())
    };
    let (mut lo, mut hi) = (f64::NEG_INFINITY, f64::INFINITY);
    let mut last_step = f64::INFINITY;
    for _ in 0..MAX_ITER {
        let pt = eos.point_y(y);
        let e = eos.eval(&pt);
        let g = pt.ln_nu + e.z.ln() - ln_p;
        if g > 0.0 {
            hi = hi.min(y);
        } else {
            lo = lo.max(y);
        }
        // d ln(nu Z)/dy = (dPi/dnu / Z) (gap/top) = F_y/Z.
        let slope = e.f_y / e.z;
        let s = -g / slope;
        let mut next = y + s;
        if !next.is_finite() || next <= lo || next >= hi {
            next = match (lo.is_finite(), hi.is_finite()) {
                (true, true) => 0.5 * (lo + hi),
                (true, false) => y + 2.0 * (1.0 + y.abs()),
                (false, true) => y - 2.0 * (1.0 + y.abs()),
                (false, false) => y,
            };
        }
        let step = (next - y).abs();
        if step <= 4.0 * f64::EPSILON * (1.0 + y.abs()) || (step < 1e-6 && step >= last_step) {
            return Ok(polish_pressure(eos, p, next));
        }
        last_step = step;
        y = next;
    }
    Err(ProfileError::NoConvergence { what: "nu0" })
}
