//! # The hydrostatic profile in a height-dependent temperature field (issue 29)
//!
//! Units are the reduced units of [`crate::profile`]: heights `z` in disk diameters `D`,
//! temperatures `T* = T/(m g D)` (written `T` below), area fractions `nu` dimensionless, and
//! masses per unit width in `D` (`∫ nu dz`; a bed of `mu` layers holds `(pi/4) mu`).
//!
//! ## Force balance with `T(z)`
//! Hydrostatic balance `dP/dz = -n m g` with `P = n T(z) Z(nu)` reads, in reduced units,
//!
//! `d(nu Z(nu) T(z))/dz = -nu`.
//!
//! Let `q(z) = T(z) nu Z(nu)`. Then `dq/dz = -nu`, and since `q` vanishes far above the bed,
//! `q(z) = ∫_z^∞ nu dz'` is the **mass above** `z` (the quantity the isothermal code writes
//! `T* Π`). Three consequences hold for *any* field:
//!
//! 1. **Floor force balance.** `q(z0) = (pi/4) mu`: `nu0 Z(nu0) = (pi/4) mu / T(z0)`, where `z0` is
//!    the lowest centre height (below it `nu = 0`).
//! 2. **Slab identity.** The mass in `[a, b]` is exactly `q(a) - q(b)`, and the mean `nu` of the
//!    bin is `(q(a) - q(b))/(b - a)`.
//! 3. **Isothermal limit.** With a constant field this is [`super::Profile`] exactly.
//!
//! ## Why `u = ln q`
//! The profile is solved as `z(u)` with the independent variable `u = ln q`, from
//! `u0 = ln((pi/4) mu)` at `z0` down to `u_top = u0 + ln(MASS_CUTOFF)`:
//!
//! `dz/du = -q/nu = -e^u / nu`, where `nu` solves `nu Z(nu) = e^u / T(z)`
//!
//! (by [`super::solve_pressure`], which works in the logit of `nu`). The right-hand side is
//! bounded everywhere: near close packing `nu ≈ nu_max`, and in the dilute tail
//! `nu ≈ q/T` so `dz/du → -T`. In `z` as the variable instead, `d ln q/dz = -nu/q` spans many
//! decades and the frozen bottom of a cold bed (`dnu/dz ≈ 0` while `Z ~ 1/gap` explodes) is
//! badly conditioned; in `u` the ODE is smooth and not stiff (`∂(dz/du)/∂z` is of the order of
//! `dT/dz`). For a constant field `dz/du` does not depend on `z` at all and the ODE is a
//! quadrature.
//!
//! ## Integrator
//! Gauss–Legendre collocation with [`STAGES`] = 8 stages (order 16 at step ends, stage order
//! 8), nodes and weights computed at run time by Newton on the Legendre polynomial, stage
//! values by fixed-point iteration, step control by comparing one step with two half steps
//! (the two half steps are kept, a local extrapolation of ~2^16 in accuracy). The tolerance
//! on that difference is `16 ε max(1, |z|)`, so heights are accurate to round-off
//! (`~1e-15` relative). Heights are accumulated as double-doubles.
//!
//! Each accepted half step is kept as a **panel** with its stage derivatives (the collocation
//! polynomial is the dense output). A height is inverted (`z -> u`, hence
//! [`FieldProfile::q_at`]) by solving the collocation polynomial of the panel containing it
//! (safeguarded Newton/bisection) and then refining by Newton on the length `h'` of a fresh
//! two-half-step solve from the panel start, so that point values have the order-16 accuracy
//! of step ends, not the order-9 accuracy of the polynomial.
//!
//! A [`TemperatureField::Tabulated`] field is piecewise linear, so `dz/du` has kinks where `z`
//! crosses a table height. Within a step the field is evaluated on one segment (extended
//! linearly), and a step that would cross a table height is shortened by Newton on its length
//! to end on it; the collocation polynomial never straddles a kink.
//!
//! Why by hand: the maintained Rust ODE crate with dense output, `ode_solvers`, is built on
//! `nalgebra`, which the project keeps out of the build; the dependency-free crates found
//! offer low-order Runge–Kutta (order 5) only, short of the `~1e-14` this needs. The
//! scalar ODE keeps a collocation method short (a few hundred lines with its step control).
//!
//! ## Above the top
//! The range ends at `z_top`, where the mass above has fallen to [`MASS_CUTOFF`] of the
//! total. Above it the field is frozen at `T(z_top)` and the profile continues as the exact
//! isothermal [`super::Profile`] of the remaining mass `q(z_top)` at that temperature, with its
//! floor at `z_top`. For a constant field this is exact; for any other field it is an
//! approximation that concerns only that last `1e-6` of the mass.
//!
//! ## The temperature field
//! The field is an input: a model ([`TemperatureField::Linear`], [`TemperatureField::Power`])
//! or a measured, smoothed kinetic temperature per bin ([`TemperatureField::Tabulated`]).
//! No granular kinetic-theory field is built in.
//!
//! ## References
//! - A. E. Koser and P. V. Quinn, arXiv:1011.5213 (the seed; isothermal hydrostatics with
//!   Luding's EOS, see `docs/theory.md`).
//! - S. Luding, Phys. Rev. E 63, 042201 (2001) (the global EOS).

use super::{
    check, solve_pressure, two_sum, Profile, ProfileError, CANCEL_RATIO, MASS_CUTOFF,
    MAX_FLOOR_PRESSURE,
};
use crate::eos::{Eos, Point};
use std::f64::consts::FRAC_PI_4;

mod collocation;
mod temperature;
#[cfg(test)]
mod tests;

use collocation::{collocation, Collocation};
use temperature::field_error;
pub use temperature::{TemperatureField, TemperatureTable};

/// Stages of the Gauss–Legendre collocation (order `2 STAGES` at step ends).
pub const STAGES: usize = 8;
const S: usize = STAGES;
const EPS: f64 = f64::EPSILON;
/// First step in `u = ln q` (negative: `u` decreases upwards).
const H_INIT: f64 = -0.25;
/// Largest step in `u`.
const H_MAX: f64 = 2.0;
/// Smallest step in `u` before a failing step is reported as an error.
const H_MIN: f64 = 1e-10;
const MAX_FIXED_POINT: usize = 100;
const MAX_STEPS: usize = 200_000;

// ---------------------------------------------------------------------------------------------
// The ODE dz/du = -e^u / nu(e^u / T(z))
// ---------------------------------------------------------------------------------------------

/// Why a step failed.
enum Fail {
    /// Fixed-point iteration for the stages did not converge (step too long).
    Diverged,
    /// The right-hand side could not be evaluated (field or pressure out of range).
    Eval(ProfileError),
}

impl From<ProfileError> for Fail {
    fn from(e: ProfileError) -> Self {
        Fail::Eval(e)
    }
}

/// One collocation step: stage derivatives and the height increment.
#[derive(Clone, Copy)]
struct StepOut {
    k: [f64; S],
    dz: f64,
}

struct Rhs<'a> {
    eos: &'a Eos,
    field: &'a TemperatureField,
    z0: f64,
    total: f64,
}

impl Rhs<'_> {
    /// `T(z)` on segment `seg`, checked finite and `> 0`.
    fn temperature(&self, u: f64, z: f64, seg: usize) -> Result<f64, ProfileError> {
        let t = self.field.eval_segment(z, self.z0, seg);
        if t.is_finite() && t > 0.0 {
            return Ok(t);
        }
        let (name, value) = self.field.failing_parameter();
        Err(field_error(
            name,
            value,
            format!(
                "the field gives T(z) = {t:e} at z = {z} D, where the mass above is still {:e} of \
                 the total; T must stay finite and > 0 up to the top of the profile",
                u.exp() / self.total
            ),
        ))
    }

    /// `dz/du = -q/nu` at `u = ln q`, height `z` (segment `seg`).
    fn slope(&self, u: f64, z: f64, seg: usize) -> Result<f64, ProfileError> {
        let q = u.exp();
        let t = self.temperature(u, z, seg)?;
        let p = q / t;
        if !(p > 0.0 && p <= MAX_FLOOR_PRESSURE) {
            return Err(ProfileError::Temperature {
                t,
                reason: format!(
                    "at z = {z} D the reduced pressure q/T = {p:e} is outside (0, {MAX_FLOOR_PRESSURE:e}]"
                ),
            });
        }
        Ok(-q / solve_pressure(self.eos, p)?.nu)
    }

    /// Stage guesses for a step of length `len` starting `offset` into a reference step of
    /// length `h_ref` with stage derivatives `k_ref`.
    fn guess(k_ref: &[f64; S], h_ref: f64, offset: f64, len: f64) -> [f64; S] {
        let col = collocation();
        col.c
            .map(|c| col.derivative(k_ref, (offset + c * len) / h_ref))
    }

    /// One collocation step of length `h` from `(u, z)` on segment `seg`.
    fn step(
        &self,
        u: f64,
        z: (f64, f64),
        h: f64,
        seg: usize,
        guess: [f64; S],
    ) -> Result<StepOut, Fail> {
        let col = collocation();
        let independent = matches!(self.field, TemperatureField::Constant(_));
        let mut k = guess;
        let mut prev = f64::INFINITY;
        for it in 0..MAX_FIXED_POINT {
            let mut next = [0.0; S];
            for (i, ki) in next.iter_mut().enumerate() {
                let d: f64 = h * (0..S).map(|j| col.a[i][j] * k[j]).sum::<f64>();
                *ki = self.slope(u + col.c[i] * h, z.0 + (z.1 + d), seg)?;
            }
            let change = (0..S).map(|i| (next[i] - k[i]).abs()).fold(0.0, f64::max);
            let scale = next.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
            k = next;
            if !change.is_finite() {
                return Err(Fail::Diverged);
            }
            // A constant field makes dz/du independent of z: one pass is exact.
            if independent
                || change <= 2.0 * EPS * scale
                || (change >= prev && change <= 1e-12 * scale)
            {
                let dz = h * (0..S).map(|i| col.b[i] * k[i]).sum::<f64>();
                return Ok(StepOut { k, dz });
            }
            if it >= 3 && change > prev {
                return Err(Fail::Diverged);
            }
            prev = change;
        }
        Err(Fail::Diverged)
    }

    /// Two half steps of `h` (the accurate value), with guesses from a reference step.
    fn halves(
        &self,
        u: f64,
        z: (f64, f64),
        h: f64,
        seg: usize,
        k_ref: &[f64; S],
        h_ref: f64,
    ) -> Result<(StepOut, StepOut), Fail> {
        let hh = 0.5 * h;
        let a = self.step(u, z, hh, seg, Self::guess(k_ref, h_ref, 0.0, hh))?;
        let zm = dd_add(z, a.dz);
        let b = self.step(u + hh, zm, hh, seg, Self::guess(k_ref, h_ref, hh, hh))?;
        Ok((a, b))
    }
}

/// `z + d` as a double-double.
fn dd_add(z: (f64, f64), d: f64) -> (f64, f64) {
    let (s, e) = two_sum(z.0, d);
    two_sum(s, e + z.1)
}

/// One accepted half step: the dense output of the profile from `z` to the next panel.
#[derive(Debug, Clone)]
struct Panel {
    /// `u = ln q` at the start (bottom) of the panel.
    u: f64,
    /// Step in `u` (negative).
    h: f64,
    /// Height at the start, double-double (in `D`).
    z: (f64, f64),
    /// Stage derivatives `dz/du` of the collocation polynomial.
    k: [f64; S],
    /// Field segment the panel was solved on.
    seg: usize,
}

// ---------------------------------------------------------------------------------------------
// The profile
// ---------------------------------------------------------------------------------------------

/// The density profile of a bed of `mu` layers in a temperature field `T(z)`.
#[derive(Debug, Clone)]
pub struct FieldProfile<'a> {
    eos: &'a Eos,
    mu: f64,
    field: TemperatureField,
    z0: f64,
    total: f64,
    bottom: Point,
    panels: Vec<Panel>,
    z_top: f64,
    q_top: f64,
    /// The isothermal continuation above `z_top` (see the module docs).
    tail: Profile<'a>,
}

impl<'a> FieldProfile<'a> {
    /// Solve the profile of `mu > 0` layers (a mass of `(pi/4) mu` in `D`) in the reduced
    /// temperature field `field`, with the lowest centres at `z0 >= 0` (in `D`), from `z0` up to
    /// the height where the mass above falls to [`MASS_CUTOFF`] of the total.
    pub fn new(
        eos: &'a Eos,
        mu: f64,
        field: TemperatureField,
        z0: f64,
    ) -> Result<Self, ProfileError> {
        check("mu", mu, mu > 0.0, "must be finite and > 0")?;
        check("z0", z0, z0 >= 0.0, "must be finite and >= 0")?;
        field.validate()?;
        let total = FRAC_PI_4 * mu;
        let u0 = total.ln();
        let u_top = u0 + MASS_CUTOFF.ln();
        if !(total.is_finite() && total > 0.0 && u_top.is_finite()) {
            return Err(ProfileError::InvalidInput {
                name: "mu",
                value: mu,
                reason: "the mass (pi/4) mu must be a positive normal double",
            });
        }
        let rhs = Rhs {
            eos,
            field: &field,
            z0,
            total,
        };
        // Floor force balance: nu0 Z(nu0) = (pi/4) mu / T(z0).
        let t0 = rhs.temperature(u0, z0, field.segment_of(z0))?;
        let p0 = total / t0;
        if !(p0 > 0.0 && p0 <= MAX_FLOOR_PRESSURE) {
            return Err(ProfileError::Temperature {
                t: t0,
                reason: format!(
                    "T(z0) gives the floor pressure (pi/4) mu/T(z0) = {p0:e}, outside (0, {MAX_FLOOR_PRESSURE:e}]"
                ),
            });
        }
        let bottom = solve_pressure(eos, p0)?;
        let breaks = field.breakpoints().to_vec();

        let mut panels: Vec<Panel> = Vec::new();
        let mut u = u0;
        let mut z = (z0, 0.0);
        let mut seg = field.segment_of(z0);
        let mut h = H_INIT;
        let mut k_prev = [-total / bottom.nu; S];
        let mut grow = 2.0;
        let mut last_err: Option<ProfileError> = None;
        let mut steps = 0usize;
        'steps: while u > u_top {
            steps += 1;
            if steps > MAX_STEPS {
                return Err(ProfileError::NoConvergence {
                    what: "field profile (too many steps)",
                });
            }
            let last = u + h <= u_top;
            if last {
                h = u_top - u;
            }
            let start = [collocation().derivative(&k_prev, 1.0); S];
            let tried = rhs.step(u, z, h, seg, start).and_then(|full| {
                rhs.halves(u, z, h, seg, &full.k, h)
                    .map(|halves| (full, halves))
            });
            let (full, (a, b)) = match tried {
                Ok(r) => r,
                Err(f) => {
                    if let Fail::Eval(e) = f {
                        last_err = Some(e);
                    }
                    h *= 0.5;
                    grow = 1.0;
                    if h.abs() < H_MIN {
                        return Err(last_err.unwrap_or(ProfileError::NoConvergence {
                            what: "field profile step (stage iteration)",
                        }));
                    }
                    continue;
                }
            };
            let err = (full.dz - (a.dz + b.dz)).abs();
            let tol = 16.0 * EPS * z.0.abs().max(1.0);
            let factor = if err > 0.0 {
                (0.9 * (tol / err).powf(1.0 / (2.0 * S as f64 + 1.0))).clamp(0.2, grow)
            } else {
                grow
            };
            if err > tol {
                h *= factor.min(0.9);
                if h.abs() < H_MIN {
                    return Err(stalled(&field, z.0, u.exp() / total));
                }
                continue;
            }
            let (mut h_acc, mut a, mut b) = (h, a, b);
            let mut z_end = dd_add(dd_add(z, a.dz), b.dz);
            let mut crossed = false;
            if seg < breaks.len() && z_end.0 >= breaks[seg] {
                // Shorten the step to end on the kink at breaks[seg] (Newton on its length).
                let target = breaks[seg];
                let col = collocation();
                let mut hp = h * invert_poly(col, &full.k, h, z, target);
                for _ in 0..12 {
                    let (a2, b2) = match rhs.halves(u, z, hp, seg, &full.k, h) {
                        Ok(r) => r,
                        Err(Fail::Eval(e)) => return Err(e),
                        Err(Fail::Diverged) => {
                            // The stage iteration of the shortened step diverged (a
                            // steep table segment): retry the whole step shorter.
                            h *= 0.5;
                            grow = 1.0;
                            if h.abs() < H_MIN {
                                return Err(ProfileError::NoConvergence {
                                    what: "field profile step onto a table height",
                                });
                            }
                            continue 'steps;
                        }
                    };
                    let end = dd_add(dd_add(z, a2.dz), b2.dz);
                    let r = (end.0 - target) + end.1;
                    let g = rhs.slope(u + hp, end.0, seg)?;
                    let dh = -r / g;
                    (h_acc, a, b, z_end) = (hp, a2, b2, end);
                    if dh.abs() <= 4.0 * EPS * u.abs().max(1.0) {
                        break;
                    }
                    hp += dh;
                }
                crossed = true;
            }
            let hh = 0.5 * h_acc;
            let z_mid = dd_add(z, a.dz);
            panels.push(Panel {
                u,
                h: hh,
                z,
                k: a.k,
                seg,
            });
            panels.push(Panel {
                u: u + hh,
                h: hh,
                z: z_mid,
                k: b.k,
                seg,
            });
            u = if last && !crossed { u_top } else { u + h_acc };
            z = z_end;
            if crossed {
                seg += 1;
            }
            k_prev = b.k;
            h = (h * factor).max(-H_MAX);
            grow = 2.0;
        }
        let z_top = z.0 + z.1;
        let q_top = u_top.exp();
        let t_top = rhs.temperature(u_top, z_top, seg)?;
        let tail = Profile::new(eos, q_top / FRAC_PI_4, t_top, z_top)?;
        Ok(Self {
            eos,
            mu,
            field,
            z0,
            total,
            bottom,
            panels,
            z_top,
            q_top,
            tail,
        })
    }

    /// Layers `mu` (the total mass is `(pi/4) mu`, in `D`).
    pub fn mu(&self) -> f64 {
        self.mu
    }

    /// Height of the lowest centres `z0` (in `D`).
    pub fn z0(&self) -> f64 {
        self.z0
    }

    /// Top of the solved range (in `D`): the mass above it is [`MASS_CUTOFF`] of the total.
    pub fn z_top(&self) -> f64 {
        self.z_top
    }

    /// Mass above [`Self::z_top`] (in `D`), `MASS_CUTOFF (pi/4) mu`.
    pub fn q_top(&self) -> f64 {
        self.q_top
    }

    /// The temperature field.
    pub fn field(&self) -> &TemperatureField {
        &self.field
    }

    /// The EOS.
    pub fn eos(&self) -> &Eos {
        self.eos
    }

    /// Floor state: `nu0 Z(nu0) T(z0) = (pi/4) mu`.
    pub fn bottom(&self) -> &Point {
        &self.bottom
    }

    /// Density at the floor `nu0`.
    pub fn nu0(&self) -> f64 {
        self.bottom.nu
    }

    /// Panels of the dense output (two per accepted step); a diagnostic.
    pub fn panel_count(&self) -> usize {
        self.panels.len()
    }

    /// Reduced temperature `T(z)` of the field at height `z` (in `D`). Above [`Self::z_top`]
    /// the profile uses `T(z_top)` instead (see the module docs).
    pub fn temperature_at(&self, z: f64) -> f64 {
        self.field.at(z, self.z0)
    }

    /// Mass above height `z`, `q(z) = ∫_z^∞ nu dz'` (in `D`; `(pi/4) mu` at and below `z0`).
    pub fn q_at(&self, z: f64) -> f64 {
        if z.is_nan() {
            return f64::NAN;
        }
        if z <= self.z0 {
            return self.total;
        }
        if z >= self.z_top {
            return self.tail.mass_above(z);
        }
        self.u_at(z).exp()
    }

    /// The same as [`Self::q_at`] (the name of [`Profile::mass_above`]).
    pub fn mass_above(&self, z: f64) -> f64 {
        self.q_at(z)
    }

    /// Height (in `D`) where the mass above falls to `fraction` (in `(0, 1]`) of the total:
    /// the inverse of [`Self::q_at`], read off the dense output `z(u)` at `u = ln q` (the
    /// variable the profile is solved in), and from the isothermal continuation above
    /// [`Self::z_top`]. For drawing disk heights (`frostbed`'s synthetic beds).
    pub fn height_of_mass_fraction(&self, fraction: f64) -> Result<f64, ProfileError> {
        check(
            "fraction",
            fraction,
            fraction > 0.0 && fraction <= 1.0,
            "must be in (0, 1]",
        )?;
        let q = fraction * self.total;
        if q <= self.q_top {
            return self.tail.height_of_mass_fraction((q / self.q_top).min(1.0));
        }
        if fraction >= 1.0 || self.panels.is_empty() {
            return Ok(self.z0);
        }
        let u = self.total.ln() + fraction.ln();
        // Panels run down in u from ln(total): the last one starting at or above u holds it.
        let i = self
            .panels
            .partition_point(|p| p.u >= u)
            .clamp(1, self.panels.len())
            - 1;
        let p = &self.panels[i];
        let rhs = Rhs {
            eos: self.eos,
            field: &self.field,
            z0: self.z0,
            total: self.total,
        };
        // A fresh sub-step from the panel's start (as [`Self::q_at`] refines); where its
        // stage iteration fails, the panel's collocation polynomial (the dense output).
        match rhs.halves(p.u, p.z, u - p.u, p.seg, &p.k, p.h) {
            Ok((a, b)) => {
                let z = dd_add(dd_add(p.z, a.dz), b.dz);
                Ok(z.0 + z.1)
            }
            Err(Fail::Eval(e)) => Err(e),
            Err(Fail::Diverged) => {
                let theta = ((u - p.u) / p.h).clamp(0.0, 1.0);
                Ok(p.z.0 + (p.z.1 + p.h * collocation().integral(&p.k, theta)))
            }
        }
    }

    /// Point value `nu(z)`: 0 below `z0`; above [`Self::z_top`] the isothermal continuation.
    pub fn nu_at(&self, z: f64) -> f64 {
        if z.is_nan() {
            return f64::NAN;
        }
        if z < self.z0 {
            return 0.0;
        }
        if z >= self.z_top {
            return self.tail.nu_at(z);
        }
        let p = self.q_at(z) / self.temperature_at(z);
        solve_pressure(self.eos, p).map_or(f64::NAN, |pt| pt.nu)
    }

    /// Bin means of `nu` over ascending `edges` (`edges.len() - 1` bins) into `out`, from the
    /// slab identity `(q(a) - q(b))/(b - a)`. A bin holding less than [`CANCEL_RATIO`] of
    /// the mass above it is integrated instead by 8-point Gauss–Legendre of [`Self::nu_at`]
    /// (split at the field's kinks and at `z_top`), as [`Profile::bin_means`] does.
    pub fn bin_means(&self, edges: &[f64], out: &mut Vec<f64>) {
        out.clear();
        let above: Vec<f64> = edges.iter().map(|&z| self.q_at(z)).collect();
        for i in 0..edges.len().saturating_sub(1) {
            let (a, b) = (edges[i], edges[i + 1]);
            let (qa, qb) = (above[i], above[i + 1]);
            let mut m = qa - qb;
            if b <= self.z0 {
                m = 0.0;
            } else if qb > 0.0 && m < CANCEL_RATIO * qa {
                m = self.gauss_mass(a.max(self.z0), b);
            }
            out.push(m.max(0.0) / (b - a));
        }
    }

    /// `∫_lo^hi nu dz` by 8-point Gauss–Legendre on the smooth pieces of `[lo, hi]`.
    fn gauss_mass(&self, lo: f64, hi: f64) -> f64 {
        let col = collocation();
        let mut cuts = vec![lo];
        cuts.extend(
            self.field
                .breakpoints()
                .iter()
                .copied()
                .chain(std::iter::once(self.z_top))
                .filter(|&c| c > lo && c < hi),
        );
        cuts.sort_by(f64::total_cmp);
        cuts.push(hi);
        cuts.windows(2)
            .map(|w| {
                let len = w[1] - w[0];
                len * (0..S)
                    .map(|i| col.b[i] * self.nu_at(w[0] + col.c[i] * len))
                    .sum::<f64>()
            })
            .sum()
    }

    /// `u = ln q` at a height strictly inside `(z0, z_top)`.
    fn u_at(&self, z: f64) -> f64 {
        let i = self
            .panels
            .partition_point(|p| p.z.0 <= z)
            .clamp(1, self.panels.len())
            - 1;
        let p = &self.panels[i];
        let col = collocation();
        let rhs = Rhs {
            eos: self.eos,
            field: &self.field,
            z0: self.z0,
            total: self.total,
        };
        let mut hp = p.h * invert_poly(col, &p.k, p.h, p.z, z);
        for _ in 0..8 {
            let Ok((a, b)) = rhs.halves(p.u, p.z, hp, p.seg, &p.k, p.h) else {
                break;
            };
            let end = dd_add(dd_add(p.z, a.dz), b.dz);
            let r = (end.0 - z) + end.1;
            let Ok(g) = rhs.slope(p.u + hp, end.0, p.seg) else {
                break;
            };
            let dh = -r / g;
            hp += dh;
            if dh.abs() <= 4.0 * EPS * p.u.abs().max(1.0) {
                break;
            }
        }
        p.u + hp
    }
}

/// The error of a solve whose steps shrank to nothing before the top.
fn stalled(field: &TemperatureField, z: f64, fraction: f64) -> ProfileError {
    if matches!(field, TemperatureField::Constant(_)) {
        return ProfileError::NoConvergence {
            what: "field profile step (error control)",
        };
    }
    let (name, value) = field.failing_parameter();
    field_error(
        name,
        value,
        format!(
            "the profile does not reach its top: the steps stalled at z = {z:e} D with the mass \
             above still {fraction:e} of the total (in a field that grows faster than linearly \
             with height the mass above need not fall to MASS_CUTOFF at any finite height)"
        ),
    )
}

/// `θ ∈ [0, 1]` where the collocation polynomial of a step (`k`, length `h`, start `z`)
/// reaches `target`, by safeguarded Newton/bisection (the polynomial increases with `θ`).
fn invert_poly(col: &Collocation, k: &[f64; S], h: f64, z: (f64, f64), target: f64) -> f64 {
    let (mut lo, mut hi) = (0.0, 1.0);
    let end = z.0 + (z.1 + h * col.integral(k, 1.0));
    let mut theta = ((target - z.0) / (end - z.0)).clamp(0.0, 1.0);
    if !theta.is_finite() {
        theta = 0.5;
    }
    for _ in 0..100 {
        let r = (z.0 - target) + (z.1 + h * col.integral(k, theta));
        if r < 0.0 {
            lo = theta;
        } else {
            hi = theta;
        }
        let d = h * col.derivative(k, theta);
        let mut next = theta - r / d;
        if !(next > lo && next < hi) {
            next = 0.5 * (lo + hi);
        }
        if (next - theta).abs() <= 4.0 * EPS {
            return next;
        }
        theta = next;
    }
    theta
}
