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
//! - `d zeta_f/dT = -mu/T_c` below `T_c` (reduced: `-h0`; SI: per joule);
//! - inversely, measured frozen layers `zeta` at `T*` put the top of the crystal at the
//!   density `nu` with `nu Z(nu) = (pi/4)(mu - zeta)/T*` ([`front_density`]): the threshold
//!   that the measurement implies, to compare with `nu_th`;
//! - a measured slope `b = d zeta_f/dT*` is an **effective freezing pressure**
//!   `p_f = -b = beta P D^2` at the top of the crystal (the fluid above it holds
//!   `p_f T*` layers), compared with the hard-disk coexistence pressures
//!   ([`COEXISTENCE`]); each EOS puts it at the density [`freezing_density`].
//!
//! ## References
//! - A. E. Koser and P. V. Quinn, arXiv:1011.5213, Eqs. 13–16 (see `docs/theory.md` for
//!   why our `h0` differs from the seed's 26.8097).
//! - D. C. Hong, Physica A 271, 192 (1999).
//! - E. P. Bernard and W. Krauth, Phys. Rev. Lett. 107, 155704 (2011); M. Engel,
//!   J. A. Anderson, S. C. Glotzer, M. Isobe, E. P. Bernard and W. Krauth, Phys. Rev. E 87,
//!   042134 (2013): the hard-disk liquid–hexatic coexistence and the hexatic–solid
//!   transition ([`COEXISTENCE`]).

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
        if !tc_reduced.is_finite() {
            return Err(TheoryError::InvalidInput {
                name: "nu_threshold",
                value: nu_th,
                reason: "gives h0 = (4/pi) nu_th Z(nu_th) so small that T_c* = mu/h0 is beyond the largest double",
            });
        }
        Ok(Self {
            mu,
            nu_th,
            h0,
            tc_reduced,
            // -mu/T_c* = -h0 by definition; taken directly, not through T_c*.
            slope_reduced: -h0,
        })
    }

    /// Frozen layers `zeta_f(T*) = mu (1 - T*/T_c*)` for `0 <= T* < T_c*` (`mu` at `T* = 0`),
    /// 0 at and above `T_c`. NaN for a negative or non-finite `T*`, which has no frozen
    /// layers to give (the formula would give more than `mu`).
    pub fn zeta_f(&self, t_reduced: f64) -> f64 {
        if !(t_reduced.is_finite() && t_reduced >= 0.0) {
            f64::NAN
        } else if t_reduced >= self.tc_reduced {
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

/// The density at the top of `zeta` frozen layers measured at `T*` (`m g D`), by force
/// balance: the fluid above holds `mu - zeta` layers, so `nu Z(nu) = (pi/4) (mu - zeta) / T*`.
/// This is the threshold `nu_th` that the measured layers imply: for `zeta = zeta_f(T*)` of
/// a threshold `nu_th` it returns `nu_th`. `None` without fluid above (`zeta >= mu`), for
/// `T* <= 0` or non-finite inputs, or where the EOS cannot carry the pressure.
pub fn front_density(eos: &Eos, mu: f64, zeta: f64, t_reduced: f64) -> Option<f64> {
    let above = mu - zeta;
    if !(above.is_finite() && above > 0.0 && t_reduced.is_finite() && t_reduced > 0.0) {
        return None;
    }
    crate::profile::solve_pressure(eos, PI / 4.0 * above / t_reduced)
        .ok()
        .map(|p| p.nu)
}

/// A hard-disk phase boundary: its pressure `beta P D^2` (`D` the diameter, so the
/// literature's `beta P (2 sigma)^2` with `sigma` the radius) and its densities.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PhaseBoundary {
    /// Short name (`liquid-hexatic`, `hexatic-solid`).
    pub name: &'static str,
    /// Pressure `beta P D^2` (dimensionless).
    pub pressure: f64,
    /// Area fraction of the denser-fluid side (`nu`, dimensionless).
    pub nu_lo: f64,
    /// Area fraction of the denser side (`nu`, dimensionless; `nu_lo` for a continuous one).
    pub nu_hi: f64,
    /// Where the values come from.
    pub reference: &'static str,
}

/// The hard-disk phase boundaries, from the large-system Monte Carlo equations of state of
/// Bernard & Krauth (2011) and Engel et al. (2013) (module references):
/// - liquid–hexatic: first order, coexistence between `nu = 0.700` and `0.716`, across
///   which their tabulated pressure runs through a Mayer–Wood loop between 9.180 and 9.192
///   (N = 1024²); its plateau is `beta P D^2 = 9.185`;
/// - hexatic–solid: continuous, at `nu = 0.720`, where their pressure is 9.228 (Bernard &
///   Krauth, ± 0.0003) and 9.231 (Engel et al., MPMC, ± 0.0008).
pub const COEXISTENCE: [PhaseBoundary; 2] = [
    PhaseBoundary {
        name: "liquid-hexatic",
        pressure: 9.185,
        nu_lo: 0.700,
        nu_hi: 0.716,
        reference: "Bernard & Krauth, PRL 107, 155704 (2011); Engel et al., PRE 87, 042134 (2013)",
    },
    PhaseBoundary {
        name: "hexatic-solid",
        pressure: 9.23,
        nu_lo: 0.720,
        nu_hi: 0.720,
        reference: "Bernard & Krauth, PRL 107, 155704 (2011); Engel et al., PRE 87, 042134 (2013)",
    },
];

/// The density at which equation of state `eos` carries the pressure `p = beta P D^2`
/// (dimensionless): the solution of `nu Z(nu) = (pi/4) p`. For an effective freezing
/// pressure `p_f` this is the threshold `nu_th` that reproduces the measured slope
/// (`h0(nu_th) = p_f`). `None` for `p <= 0`, non-finite `p`, or a pressure the EOS cannot
/// carry (the P4-only model ends at a pressure maximum).
pub fn freezing_density(eos: &Eos, p: f64) -> Option<f64> {
    if !(p.is_finite() && p > 0.0) {
        return None;
    }
    crate::profile::solve_pressure(eos, PI / 4.0 * p)
        .ok()
        .map(|pt| pt.nu)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::eos::Model;

    #[test]
    fn the_front_density_of_the_theory_layers_is_the_threshold() {
        // Identity: zeta_f(T) layers of threshold nu_th give back nu_th at every T < T_c.
        let eos = Eos::default();
        for nu_th in [0.5, 0.70, 0.72, NU_TH_DEFAULT, 0.85] {
            for mu in [20.0, 40.0] {
                let c = Critical::new(&eos, mu, nu_th).unwrap();
                for f in [0.05, 0.3, 0.6, 0.9, 0.999] {
                    let t = f * c.tc_reduced;
                    let nu = front_density(&eos, mu, c.zeta_f(t), t).unwrap();
                    assert!((nu - nu_th).abs() < 1e-10, "{nu_th} {mu} {f}: {nu}");
                }
            }
        }
        assert_eq!(front_density(&eos, 40.0, 40.0, 1.0), None);
        assert_eq!(front_density(&eos, 40.0, 10.0, 0.0), None);
        assert_eq!(front_density(&eos, 40.0, f64::NAN, 1.0), None);
    }

    #[test]
    fn the_freezing_density_of_a_theory_slope_is_its_threshold() {
        // Identity: p_f = -d zeta_f/dT* = h0(nu_th) gives back nu_th, for every model.
        for model in [Model::Luding, Model::Henderson, Model::Enskog] {
            let eos = Eos::with_model(model);
            for nu_th in [0.3, 0.70, 0.72, 0.74] {
                let c = Critical::new(&eos, 20.0, nu_th).unwrap();
                let nu = freezing_density(&eos, -c.slope_reduced).unwrap();
                assert!((nu - nu_th).abs() < 1e-10, "{model:?} {nu_th}: {nu}");
            }
        }
        let eos = Eos::default();
        assert_eq!(freezing_density(&eos, 0.0), None);
        assert_eq!(freezing_density(&eos, f64::NAN), None);
        // The global EOS puts the coexistence pressures inside the transition region.
        for b in COEXISTENCE {
            let nu = freezing_density(&eos, b.pressure).unwrap();
            assert!((0.68..0.73).contains(&nu), "{}: {nu}", b.name);
        }
    }

    #[test]
    fn a_tiny_threshold_gives_slope_minus_h0_or_an_error() {
        let eos = Eos::default();
        for nu_th in [1e-300, 1e-12, 0.3, NU_TH_DEFAULT] {
            let c = Critical::new(&eos, 40.0, nu_th).unwrap();
            assert!(c.tc_reduced.is_finite() && c.h0 > 0.0, "{nu_th}: {c:?}");
            assert_eq!(c.slope_reduced.to_bits(), (-c.h0).to_bits(), "{nu_th}");
        }
        // T_c* = mu/h0 would be infinite: an error naming the threshold, not T_c = inf, slope -0.
        for (mu, nu_th) in [(40.0, 1e-320), (1e300, 1e-10)] {
            let e = Critical::new(&eos, mu, nu_th).unwrap_err();
            assert!(
                e.to_string()
                    .starts_with(&format!("nu_threshold = {nu_th}: ")),
                "{e}"
            );
        }
    }

    #[test]
    fn zeta_of_a_negative_or_non_finite_temperature_is_nan() {
        let c = Critical::new(&Eos::default(), 40.0, NU_TH_DEFAULT).unwrap();
        for t in [
            -1e-300,
            -1.0,
            -c.tc_reduced,
            f64::NEG_INFINITY,
            f64::INFINITY,
            f64::NAN,
        ] {
            assert!(c.zeta_f(t).is_nan(), "T* = {t}: {}", c.zeta_f(t));
        }
        // The valid range is untouched: mu at 0 (and -0), never more than mu.
        assert!((c.zeta_f(-0.0) - 40.0).abs() < 1e-12);
        assert!((c.zeta_f(0.5 * c.tc_reduced) - 20.0).abs() < 1e-12);
        assert!(c.zeta_f(f64::MAX).abs() < 1e-300);
    }

    #[test]
    fn zeta_is_mu_at_zero_and_zero_at_tc() {
        let c = Critical::new(&Eos::default(), 40.0, NU_TH_DEFAULT).unwrap();
        assert!((c.zeta_f(0.0) - 40.0).abs() < 1e-12);
        assert!(c.zeta_f(c.tc_reduced).abs() < 1e-300);
        assert!((c.slope_reduced + c.h0).abs() < 1e-12);
    }
}
