//! Temperature fields of [`super::FieldProfile`]: constant, linear, power-law rise, or a
//! table (e.g. a measured, smoothed kinetic temperature per bin). Reduced temperatures
//! `T* = T/(m g D)` over heights in `D`.

use crate::profile::ProfileError;

// ---------------------------------------------------------------------------------------------

/// A reduced temperature field `T(z) = T/(m g D)` over heights `z` (in `D`).
///
/// `z0` below is the lowest centre height of the profile the field is used with (in `D`).
#[derive(Debug, Clone, PartialEq)]
pub enum TemperatureField {
    /// `T(z) = t` (reduced temperature, `> 0`).
    Constant(f64),
    /// `T(z) = t0 + slope (z - z0)`: `t0 > 0` reduced temperature at `z0`, `slope` in
    /// `1/D` (reduced temperature per `D`, any sign; the field must stay `> 0` up to the top).
    Linear {
        /// Reduced temperature at `z0` (`> 0`).
        t0: f64,
        /// `dT/dz`, reduced temperature per `D` (finite).
        slope: f64,
    },
    /// `T(z) = t0 (1 + (z - z0)/z_scale)^exponent`.
    Power {
        /// Reduced temperature at `z0` (`> 0`).
        t0: f64,
        /// Length scale in `D` (`> 0`).
        z_scale: f64,
        /// Dimensionless exponent (finite).
        exponent: f64,
    },
    /// Piecewise-linear between the table's points, constant beyond its ends.
    Tabulated(TemperatureTable),
}

/// Points `(z_i, T_i)` of a tabulated field: heights in `D`, strictly increasing; reduced
/// temperatures, finite and `> 0`. Built only through [`TemperatureTable::new`].
#[derive(Debug, Clone, PartialEq)]
pub struct TemperatureTable {
    heights: Vec<f64>,
    temperatures: Vec<f64>,
}

pub(super) fn field_error(
    parameter: impl Into<String>,
    value: f64,
    reason: impl Into<String>,
) -> ProfileError {
    ProfileError::Field {
        parameter: parameter.into(),
        value,
        reason: reason.into(),
    }
}

impl TemperatureTable {
    /// Validate and build a table (e.g. a measured, smoothed `t_kin` per bin centre).
    pub fn new(heights: Vec<f64>, temperatures: Vec<f64>) -> Result<Self, ProfileError> {
        if heights.is_empty() {
            return Err(field_error(
                "heights",
                0.0,
                "the table must hold at least one point",
            ));
        }
        if temperatures.len() != heights.len() {
            return Err(field_error(
                "temperatures",
                temperatures.len() as f64,
                format!(
                    "the table has {} temperatures for {} heights; the lengths must match",
                    temperatures.len(),
                    heights.len()
                ),
            ));
        }
        for (i, &h) in heights.iter().enumerate() {
            if !h.is_finite() {
                return Err(field_error(
                    format!("heights[{i}]"),
                    h,
                    "must be finite (D)",
                ));
            }
            if i > 0 && h <= heights[i - 1] {
                return Err(field_error(
                    format!("heights[{i}]"),
                    h,
                    format!(
                        "heights must be strictly increasing, but heights[{}] = {}",
                        i - 1,
                        heights[i - 1]
                    ),
                ));
            }
        }
        for (i, &t) in temperatures.iter().enumerate() {
            if !(t.is_finite() && t > 0.0) {
                return Err(field_error(
                    format!("temperatures[{i}]"),
                    t,
                    "must be finite and > 0 (reduced temperature T/(m g D))",
                ));
            }
        }
        Ok(Self {
            heights,
            temperatures,
        })
    }

    /// The heights (in `D`).
    pub fn heights(&self) -> &[f64] {
        &self.heights
    }

    /// The reduced temperatures.
    pub fn temperatures(&self) -> &[f64] {
        &self.temperatures
    }
}

impl TemperatureField {
    /// Check the parameters: temperatures finite and `> 0`, `z_scale > 0`, exponents and
    /// slopes finite. (That a falling field stays `> 0` up to the top of a profile is checked
    /// while the profile is solved.)
    pub fn validate(&self) -> Result<(), ProfileError> {
        let positive = |name: &str, v: f64, unit: &str| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(field_error(
                    name,
                    v,
                    format!("must be finite and > 0 ({unit})"),
                ))
            }
        };
        let finite = |name: &str, v: f64| {
            if v.is_finite() {
                Ok(())
            } else {
                Err(field_error(name, v, "must be finite"))
            }
        };
        match self {
            Self::Constant(t) => positive("t", *t, "reduced temperature T/(m g D)"),
            Self::Linear { t0, slope } => {
                positive("t0", *t0, "reduced temperature T/(m g D) at z0")?;
                finite("slope", *slope)
            }
            Self::Power {
                t0,
                z_scale,
                exponent,
            } => {
                positive("t0", *t0, "reduced temperature T/(m g D) at z0")?;
                positive("z_scale", *z_scale, "in D")?;
                finite("exponent", *exponent)
            }
            // Validated by `TemperatureTable::new`, the only way to build one (private fields).
            Self::Tabulated(_) => Ok(()),
        }
    }

    /// `T(z)` (reduced) for a profile whose lowest centres are at `z0` (both in `D`).
    pub fn at(&self, z: f64, z0: f64) -> f64 {
        self.eval_segment(z, z0, self.segment_of(z))
    }

    /// Heights where the field has a kink (the table's heights; none for the analytic fields).
    pub fn breakpoints(&self) -> &[f64] {
        match self {
            Self::Tabulated(tab) => &tab.heights,
            _ => &[],
        }
    }

    /// The segment holding `z`: the number of breakpoints at or below `z`.
    pub(super) fn segment_of(&self, z: f64) -> usize {
        self.breakpoints().partition_point(|&h| h <= z)
    }

    /// `T(z)` on segment `seg`, extended beyond the segment as its own smooth formula.
    pub(super) fn eval_segment(&self, z: f64, z0: f64, seg: usize) -> f64 {
        match self {
            Self::Constant(t) => *t,
            Self::Linear { t0, slope } => t0 + slope * (z - z0),
            Self::Power {
                t0,
                z_scale,
                exponent,
            } => t0 * (1.0 + (z - z0) / z_scale).powf(*exponent),
            Self::Tabulated(tab) => {
                let (h, t) = (&tab.heights, &tab.temperatures);
                let n = h.len();
                if seg == 0 {
                    t[0]
                } else if seg >= n {
                    t[n - 1]
                } else {
                    let w = (z - h[seg - 1]) / (h[seg] - h[seg - 1]);
                    t[seg - 1] + w * (t[seg] - t[seg - 1])
                }
            }
        }
    }

    /// The parameter blamed when `T(z)` leaves `(0, inf)` inside a profile.
    pub(super) fn failing_parameter(&self) -> (&'static str, f64) {
        match self {
            Self::Constant(t) => ("t", *t),
            Self::Linear { slope, .. } => ("slope", *slope),
            Self::Power { exponent, .. } => ("exponent", *exponent),
            Self::Tabulated(tab) => ("temperatures", tab.temperatures.len() as f64),
        }
    }
}
