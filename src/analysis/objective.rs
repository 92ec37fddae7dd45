//! # The χ² objective of a profile fit, in transformed parameters
//!
//! The optimiser works in unbounded internal parameters `p`:
//! - `p[0] = ln T*` (clamped to `[ln T_MIN, ln T_MAX]`, with a penalty beyond);
//! - `p[1] = u` (only when `z0` is free): `z0 = lo + (hi - lo) σ(u)` with the stable
//!   logistic `σ`, so `z0` stays inside its bounds for every finite `u`.
//!
//! The cost is the weighted `χ² = Σ ((nu_i - m_i)/err_i)²` of the exact bin-averaged
//! EOS profile `m_i` ([`crate::profile::Profile::bin_means`]). It is finite for every
//! input: where the profile does not exist (the P4-only EOS above its pressure maximum)
//! it is a penalty larger than any attainable `χ²` that grows linearly with the
//! distance into the invalid region, so a Nelder–Mead simplex is pushed back.
//!
//! Units: `T*` in `m g D`, `z0` in `D`, `nu` dimensionless.
//!
//! ## References
//! - J. A. Nelder and R. Mead, Comput. J. 7, 308 (1965).
//! - M. Newville et al., LMFIT (doi:10.5281/zenodo.11813): bounded parameters by
//!   transformation, as in MINUIT (F. James and M. Roos, Comput. Phys. Commun. 10, 343 (1975)).

use crate::eos::terms::logistic_pair;
use crate::eos::Eos;
use crate::profile::{Profile, ProfileError};
use std::cell::{Cell, RefCell};

/// Smallest reduced temperature the optimiser reaches (`m g D`); below it the cost is penalised.
pub const T_MIN: f64 = 1e-8;
/// Largest reduced temperature the optimiser reaches (`m g D`); above it the cost is penalised.
pub const T_MAX: f64 = 1e8;
/// Upper cap on every cost value (keeps sums of simplex costs finite).
pub const COST_CAP: f64 = 1e300;

/// How `z0` enters the model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Z0Map {
    /// `z0` fixed at this height (D).
    Fixed(f64),
    /// `z0 = lo + (hi - lo) σ(u)`, bounds in D.
    Free { lo: f64, hi: f64 },
}

impl Z0Map {
    /// `z0` (D) and `dz0/du` (D) for the internal variable `u` (ignored when fixed).
    pub fn z0(&self, u: f64) -> (f64, f64) {
        match *self {
            Z0Map::Fixed(z) => (z, 0.0),
            Z0Map::Free { lo, hi } => {
                let (s, c) = logistic_pair(u);
                let span = hi - lo;
                // Near the upper bound form it from hi to keep its digits.
                let z = if s <= 0.5 {
                    lo + span * s
                } else {
                    hi - span * c
                };
                (z.clamp(lo, hi), span * s * c)
            }
        }
    }

    /// Internal `u` for a height `z0` inside the bounds (the fraction is kept within
    /// `[1e-3, 1 - 1e-3]` so a start on a bound stays movable).
    pub fn u_of(&self, z0: f64) -> f64 {
        match *self {
            Z0Map::Fixed(_) => 0.0,
            Z0Map::Free { lo, hi } => {
                let f = ((z0 - lo) / (hi - lo)).clamp(1e-3, 1.0 - 1e-3);
                (f / (1.0 - f)).ln()
            }
        }
    }

    /// Internal `u` of a height strictly inside the bounds, unclamped.
    pub fn u_exact(&self, z0: f64) -> f64 {
        match *self {
            Z0Map::Fixed(_) => 0.0,
            Z0Map::Free { lo, hi } => ((z0 - lo) / (hi - z0)).ln(),
        }
    }

    /// Whether `z0` is fitted.
    pub fn is_free(&self) -> bool {
        matches!(self, Z0Map::Free { .. })
    }
}

/// The fit's objective: data, model and the transformation of the parameters.
///
/// Counts every model evaluation it makes (cost calls and [`Objective::model_into`]).
#[derive(Debug)]
pub struct Objective<'a> {
    eos: &'a Eos,
    mu: f64,
    edges: &'a [f64],
    nu: &'a [f64],
    inv_err: Vec<f64>,
    z0_map: Z0Map,
    target_error: f64,
    penalty: f64,
    evals: Cell<u64>,
    buf: RefCell<Vec<f64>>,
}

impl<'a> Objective<'a> {
    /// Build from validated inputs: `edges` (n+1, D, increasing), bin means `nu` (n),
    /// standard errors `nu_err` (n, > 0), `mu` layers, the `z0` map, and the target
    /// error of the cost's profile solves (see [`Profile::with_target_error`]).
    pub(crate) fn new(
        eos: &'a Eos,
        mu: f64,
        edges: &'a [f64],
        nu: &'a [f64],
        nu_err: &[f64],
        z0_map: Z0Map,
        target_error: f64,
    ) -> Self {
        let inv_err: Vec<f64> = nu_err.iter().map(|e| 1.0 / e).collect();
        // Every valid model has 0 <= m_i < nu_top, so (|nu_i| + nu_top)/err_i bounds each
        // residual: the penalty exceeds any attainable χ² (the ideal gas never fails).
        let top = if eos.nu_top().is_finite() {
            eos.nu_top()
        } else {
            1.0
        };
        let bound: f64 = nu
            .iter()
            .zip(&inv_err)
            .map(|(v, w)| ((v.abs() + top) * w).powi(2))
            .sum();
        let penalty = (10.0 * (1.0 + bound)).min(1e200);
        Self {
            eos,
            mu,
            edges,
            nu,
            inv_err,
            z0_map,
            target_error,
            penalty,
            evals: Cell::new(0),
            buf: RefCell::new(Vec::with_capacity(nu.len())),
        }
    }

    /// Number of free parameters (1 or 2).
    pub fn dim(&self) -> usize {
        if self.z0_map.is_free() {
            2
        } else {
            1
        }
    }

    /// The `z0` map.
    pub fn z0_map(&self) -> Z0Map {
        self.z0_map
    }

    /// Model evaluations so far (each solves one profile).
    pub fn evaluations(&self) -> u64 {
        self.evals.get()
    }

    /// The penalty level: larger than any `χ²` a valid model can reach.
    pub fn penalty_level(&self) -> f64 {
        self.penalty
    }

    /// External parameters `(T*, z0)` (m g D, D) of internal `p`, with `T*` clamped to
    /// `[T_MIN, T_MAX]`; also returns the clamp excess `|ln T - ln T_clamped|`.
    pub fn external(&self, p: &[f64]) -> (f64, f64, f64) {
        let s = p[0];
        let sc = s.clamp(T_MIN.ln(), T_MAX.ln());
        let u = p.get(1).copied().unwrap_or(0.0);
        let (z0, _) = self.z0_map.z0(u);
        (sc.exp(), z0, (s - sc).abs())
    }

    /// Internal parameters for `(T*, z0)`.
    pub fn internal(&self, t: f64, z0: f64) -> Vec<f64> {
        let mut p = vec![t.ln()];
        if self.z0_map.is_free() {
            p.push(self.z0_map.u_of(z0));
        }
        p
    }

    /// The cost at internal parameters `p`: `χ²` of the model, or the penalty where the
    /// profile does not exist, plus `penalty · excess²` beyond the `T` clamp. Always finite.
    pub fn cost(&self, p: &[f64]) -> f64 {
        if p.iter().any(|x| !x.is_finite()) {
            return COST_CAP;
        }
        let (t, z0, excess) = self.external(p);
        let base = match self.chi2_with(t, z0, self.target_error) {
            Ok(c) => c,
            Err(ProfileError::PressureTooHigh { pressure, max, .. }) => {
                // ln(p/max) = ln(T_boundary/T) > 0: linear in ln T into the invalid region.
                self.penalty * (1.0 + (pressure / max).ln().max(0.0))
            }
            Err(_) => 2.0 * self.penalty,
        };
        let c = base + self.penalty * excess * excess;
        if c.is_finite() {
            c.min(COST_CAP)
        } else {
            COST_CAP
        }
    }

    /// `χ²` at external `(T*, z0)` with the given profile target error.
    pub fn chi2_with(&self, t: f64, z0: f64, target_error: f64) -> Result<f64, ProfileError> {
        let mut buf = self.buf.borrow_mut();
        self.model_into(t, z0, target_error, &mut buf)?;
        let c: f64 = buf
            .iter()
            .zip(self.nu)
            .zip(&self.inv_err)
            .map(|((m, v), w)| ((v - m) * w).powi(2))
            .sum();
        Ok(if c.is_finite() { c } else { COST_CAP })
    }

    /// Model bin means at external `(T*, z0)` into `out` (counts as one evaluation).
    pub fn model_into(
        &self,
        t: f64,
        z0: f64,
        target_error: f64,
        out: &mut Vec<f64>,
    ) -> Result<(), ProfileError> {
        self.evals.set(self.evals.get() + 1);
        let profile = Profile::new(self.eos, self.mu, t, z0)?.with_target_error(target_error);
        profile.bin_means(self.edges, out);
        Ok(())
    }

    /// The weighted residuals' ingredients: data and inverse errors.
    pub(crate) fn data(&self) -> (&[f64], &[f64], &[f64]) {
        (self.edges, self.nu, &self.inv_err)
    }
}

/// Adapter so argmin's executor can own a borrow of the objective; with `pinned` set,
/// the problem is 1-D in `ln T*` at that fixed `u`.
pub(crate) struct Problem<'o, 'a> {
    pub obj: &'o Objective<'a>,
    pub pinned: Option<f64>,
}

impl argmin::core::CostFunction for Problem<'_, '_> {
    type Param = Vec<f64>;
    type Output = f64;

    fn cost(&self, p: &Self::Param) -> Result<f64, argmin::core::Error> {
        Ok(match self.pinned {
            Some(u) => self.obj.cost(&[p[0], u]),
            None => self.obj.cost(p),
        })
    }
}
