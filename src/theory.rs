//! # Critical temperature and frozen layers
//!
//! From force balance at the floor, `nu0 Z(nu0) = (pi/4) mu / T*`. The critical
//! temperature is where the floor density reaches the threshold `nu_th` (default square
//! packing `pi/4`, as in the seed):
//!
//! - `h0 = (4/pi) nu_th Z(nu_th)` (dimensionless),
//! - `T_c* = mu / h0`, i.e. `T_c = m g D mu / h0`,
//! - `zeta_f(T) = mu (1 - T/T_c)` for `T < T_c`, else 0 (exact: the fluid above the height
//!   where `nu = nu_th` holds `mu T/T_c` layers),
//! - `d zeta_f/dT = -mu/T_c` below `T_c` (reduced: `-h0`; SI: per joule).
//!
//! ## References
//! - A. E. Koser and P. V. Quinn, arXiv:1011.5213, Eqs. 13–16 (see `docs/theory.md` for
//!   why our `h0` differs from the seed's 26.8097).
//! - D. C. Hong, Physica A 271, 192 (1999).

use crate::eos::{Eos, EosError};
use crate::units::SiScale;
use std::f64::consts::PI;

/// Default threshold density: square packing `pi/4`.
pub const NU_TH_DEFAULT: f64 = PI / 4.0;

/// Errors of the theory functions.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum TheoryError {
    /// An input out of range.
    #[error("{name} = {value}: {reason}")]
    InvalidInput {
        name: &'static str,
        value: f64,
        reason: &'static str,
    },
    /// The EOS cannot be evaluated at the threshold.
    #[error("nu_threshold: {0}")]
    Eos(#[from] EosError),
}

/// `T_c`, `h0` and the frozen-layer slope of one bed (reduced units).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Critical {
    /// Layers `mu`.
    pub mu: f64,
    /// Threshold density `nu_th`.
    pub nu_th: f64,
    /// `h0 = (4/pi) nu_th Z(nu_th)` (dimensionless).
    pub h0: f64,
    /// Reduced critical temperature `T_c* = mu/h0`.
    pub tc_reduced: f64,
    /// Slope `d zeta_f / dT*` below `T_c` (= `-h0`, layers per unit of `m g D`).
    pub slope_reduced: f64,
}

impl Critical {
    /// Compute for `mu > 0` layers and threshold `0 < nu_th < nu_top`.
    pub fn new(eos: &Eos, mu: f64, nu_th: f64) -> Result<Self, TheoryError> {
        if !(mu.is_finite() && mu > 0.0) {
            return Err(TheoryError::InvalidInput {
                name: "mu",
                value: mu,
                reason: "must be finite and > 0",
            });
        }
        let z = eos.z(nu_th)?;
        let h0 = 4.0 / PI * nu_th * z;
        let tc_reduced = mu / h0;
        Ok(Self {
            mu,
            nu_th,
            h0,
            tc_reduced,
            slope_reduced: -mu / tc_reduced,
        })
    }

    /// Frozen layers `zeta_f(T*) = mu (1 - T*/T_c*)`, 0 at and above `T_c`.
    pub fn zeta_f(&self, t_reduced: f64) -> f64 {
        if t_reduced >= self.tc_reduced {
            0.0
        } else {
            // mu (T_c - T)/T_c keeps full relative accuracy near T_c.
            self.mu * ((self.tc_reduced - t_reduced) / self.tc_reduced)
        }
    }

    /// `T_c` in J.
    pub fn tc_si(&self, s: &SiScale) -> f64 {
        s.temperature_to_si(self.tc_reduced)
    }

    /// Slope `d zeta_f/dT` in 1/J.
    pub fn slope_si(&self, s: &SiScale) -> f64 {
        -self.mu / self.tc_si(s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn zeta_is_mu_at_zero_and_zero_at_tc() {
        let c = Critical::new(&Eos::default(), 40.0, NU_TH_DEFAULT).unwrap();
        assert!((c.zeta_f(0.0) - 40.0).abs() < 1e-12);
        assert!(c.zeta_f(c.tc_reduced).abs() < 1e-300);
        assert!((c.slope_reduced + c.h0).abs() < 1e-12);
    }
}
