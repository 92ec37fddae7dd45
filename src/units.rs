//! # Units: the one place where SI and reduced units meet
//!
//! Inside frostbed lengths are in disk diameters `D`, masses in `m`, energies in `m g D`
//! and times in `sqrt(D/g)`. Temperature is `T = (1/2) m <v^2>` in 2D (equal to `k_B T`,
//! in joules), and the reduced temperature is `T* = T/(m g D)`.

use serde::{Deserialize, Serialize};

/// Errors of unit conversion.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum UnitsError {
    /// A scale is not a finite positive number.
    #[error("{name} = {value}: must be a finite number > 0")]
    NotPositive { name: &'static str, value: f64 },
}

/// The SI scales of one bed: particle mass, gravity and diameter.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SiScale {
    /// Particle mass `m` in kg.
    pub mass_kg: f64,
    /// Gravitational acceleration `g` in m/s².
    pub gravity_m_s2: f64,
    /// Disk diameter `D` in m.
    pub diameter_m: f64,
}

impl SiScale {
    /// Validated scales.
    pub fn new(mass_kg: f64, gravity_m_s2: f64, diameter_m: f64) -> Result<Self, UnitsError> {
        for (name, value) in [
            ("mass", mass_kg),
            ("gravity", gravity_m_s2),
            ("diameter", diameter_m),
        ] {
            if !(value.is_finite() && value > 0.0) {
                return Err(UnitsError::NotPositive { name, value });
            }
        }
        Ok(Self {
            mass_kg,
            gravity_m_s2,
            diameter_m,
        })
    }

    /// Energy unit `m g D` in J.
    pub fn energy_j(&self) -> f64 {
        self.mass_kg * self.gravity_m_s2 * self.diameter_m
    }

    /// Time unit `sqrt(D/g)` in s.
    pub fn time_s(&self) -> f64 {
        (self.diameter_m / self.gravity_m_s2).sqrt()
    }

    /// Velocity unit `sqrt(g D)` in m/s.
    pub fn velocity_m_s(&self) -> f64 {
        (self.diameter_m * self.gravity_m_s2).sqrt()
    }

    /// Reduced temperature `T* = T/(m g D)` from `T` in J.
    pub fn temperature_to_reduced(&self, t_j: f64) -> f64 {
        t_j / self.energy_j()
    }

    /// Temperature in J from reduced `T*`.
    pub fn temperature_to_si(&self, t_reduced: f64) -> f64 {
        t_reduced * self.energy_j()
    }

    /// Length in m from a length in `D`.
    pub fn length_to_si(&self, l_d: f64) -> f64 {
        l_d * self.diameter_m
    }
}

/// The seed's parameter set 5 (Table 1): `m = 8.378e-9 kg`, `g = 9.81 m/s²`, `D = 2e-4 m`, `mu = 40`.
pub const SEED_SET5: (f64, f64, f64, f64) = (8.378e-9, 9.81, 2e-4, 40.0);

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trips_and_rejects() {
        let s = SiScale::new(8.378e-9, 9.81, 2e-4).unwrap();
        let t = 3.3e-11;
        assert!((s.temperature_to_si(s.temperature_to_reduced(t)) / t - 1.0).abs() < 1e-15);
        assert!(SiScale::new(0.0, 9.81, 2e-4).is_err());
        assert!(SiScale::new(1.0, f64::NAN, 2e-4).is_err());
    }
}
