//! # Run metadata for `append` (`--run-meta META.toml` and flags)
//!
//! ```toml
//! run = "lmp-set1-T05"        # optional run id (default: imp-<content hash>)
//! param_set = "table1-set1"   # parameter-set label
//! source_code = "LAMMPS 2Aug2023"
//! units = "si"                # units of the input values: "reduced" (default) or "si"
//! diameter_m = 2e-4           # D, m
//! mass_kg = 8.378e-9          # m, kg
//! gravity_m_s2 = 9.81         # g, m/s^2
//! width = 25.0                # L in D (or width_m = 5e-3, or mu = 40)
//! boundary = "walls"          # "periodic" (default) or "walls"
//! ceiling = 200.0             # optional ceiling height, D
//! restitution = 0.99
//! temperature = 0.5           # nominal T* = T/(m g D) (or temperature_j)
//! seed = 42
//! lammps_dt = 0.001           # time per LAMMPS step, input time units
//! tolerance = 1e-6            # box/overlap tolerance, D
//! check_overlap = false
//! [params]                    # extra parameters, reduced units, stored in params_json
//! kick_width = 0.05
//! [scene]                     # free-form scene description, stored as JSON
//! note = "imported from LAMMPS"
//! ```
//! Flags given on the command line override the file.

use std::path::Path;

use serde::Deserialize;

use super::validate::{BoxSpec, Validated};
use super::{Convert, Input, InputFormat};
use crate::store::catalog::{Param, RunEntry, Scales};
use crate::store::error::{Location, Result, StoreError};

/// Metadata describing imported runs; see the module docs for the fields and units.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunMeta {
    /// Run id.
    pub run: Option<String>,
    /// Parameter-set label.
    pub param_set: Option<String>,
    /// Producing code.
    pub source_code: Option<String>,
    /// `reduced` or `si`.
    pub units: Option<String>,
    /// D, m.
    pub diameter_m: Option<f64>,
    /// m, kg.
    pub mass_kg: Option<f64>,
    /// g, m/s².
    pub gravity_m_s2: Option<f64>,
    /// L, D.
    pub width: Option<f64>,
    /// L, m.
    pub width_m: Option<f64>,
    /// mu = N D / L.
    pub mu: Option<f64>,
    /// `periodic` or `walls`.
    pub boundary: Option<String>,
    /// Ceiling height, D.
    pub ceiling: Option<f64>,
    /// Particle restitution.
    pub restitution: Option<f64>,
    /// Nominal T*, m g D.
    pub temperature: Option<f64>,
    /// Nominal T, J.
    pub temperature_j: Option<f64>,
    /// RNG seed.
    pub seed: Option<u64>,
    /// Time per LAMMPS step, input time units.
    pub lammps_dt: Option<f64>,
    /// Box/overlap tolerance, D (default 1e-6).
    pub tolerance: Option<f64>,
    /// Run the overlap check.
    pub check_overlap: Option<bool>,
    /// Input format (else from the extension).
    pub format: Option<InputFormat>,
    /// Extra parameters, reduced units.
    pub params: Option<toml::Table>,
    /// Scene description.
    pub scene: Option<toml::Table>,
}

impl RunMeta {
    /// Read a META.toml file.
    pub fn from_file(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path).map_err(|e| StoreError::io(path, e))?;
        toml::from_str(&text).map_err(|e| StoreError::Meta(format!("{}: {e}", path.display())))
    }

    /// Overlay `other`'s set fields on `self`.
    pub fn merged(mut self, other: RunMeta) -> Self {
        macro_rules! over {
            ($($f:ident),*) => { $( if other.$f.is_some() { self.$f = other.$f; } )* };
        }
        over!(
            run,
            param_set,
            source_code,
            units,
            diameter_m,
            mass_kg,
            gravity_m_s2,
            width,
            width_m,
            mu,
            boundary,
            ceiling,
            restitution,
            temperature,
            temperature_j,
            seed,
            lammps_dt,
            tolerance,
            check_overlap,
            format,
            params,
            scene
        );
        self
    }

    /// The SI scales.
    pub fn scales(&self) -> Scales {
        Scales {
            diameter_m: self.diameter_m,
            mass_kg: self.mass_kg,
            gravity_m_s2: self.gravity_m_s2,
        }
    }

    /// Check every numeric field: finite, and in its range. Errors name `file` (the input
    /// being appended) and the field, so that nothing non-finite reaches the catalog.
    pub fn check(&self, file: &Path) -> Result<()> {
        let bad = |field: &str, reason: String| {
            Err(StoreError::invalid(file, Location::File, field, reason))
        };
        let positive = [
            ("diameter_m", "--diameter", self.diameter_m),
            ("mass_kg", "--mass", self.mass_kg),
            ("gravity_m_s2", "--gravity", self.gravity_m_s2),
            ("width", "--width", self.width),
            ("width_m", "--width-m", self.width_m),
            ("mu", "--mu", self.mu),
            ("lammps_dt", "--lammps-dt", self.lammps_dt),
        ];
        for (name, flag, v) in positive {
            if let Some(x) = v.filter(|x| !(x.is_finite() && *x > 0.0)) {
                return bad(
                    name,
                    format!("{flag} / {name} must be positive and finite, got {x}"),
                );
            }
        }
        let ranged = [
            (
                "ceiling",
                "--ceiling",
                self.ceiling,
                1.0,
                f64::MAX,
                "at least 1 D",
            ),
            (
                "restitution",
                "--restitution",
                self.restitution,
                0.0,
                1.0,
                "between 0 and 1",
            ),
            (
                "temperature",
                "--temperature",
                self.temperature,
                0.0,
                f64::MAX,
                ">= 0",
            ),
            (
                "temperature_j",
                "temperature_j",
                self.temperature_j,
                0.0,
                f64::MAX,
                ">= 0",
            ),
            (
                "tolerance",
                "--tolerance",
                self.tolerance,
                0.0,
                f64::MAX,
                ">= 0",
            ),
        ];
        for (name, flag, v, lo, hi, what) in ranged {
            if let Some(x) = v.filter(|x| !(x.is_finite() && (lo..=hi).contains(x))) {
                return bad(
                    name,
                    format!("{flag} / {name} must be finite and {what}, got {x}"),
                );
            }
        }
        for (k, v) in self.params.iter().flatten() {
            let field = format!("params.{k}");
            match v.as_float().or_else(|| v.as_integer().map(|i| i as f64)) {
                None => return bad(&field, format!("{field} must be a number (reduced units)")),
                Some(x) if !x.is_finite() => {
                    return bad(&field, format!("{field} must be finite, got {x}"))
                }
                Some(_) => {}
            }
        }
        Ok(())
    }

    /// Input → reduced conversion (the values are checked by [`RunMeta::check`]).
    pub fn convert(&self) -> Result<Convert> {
        match self.units.as_deref().unwrap_or("reduced") {
            "reduced" => Ok(Convert::REDUCED),
            "si" => match (self.diameter_m, self.gravity_m_s2) {
                (Some(d), Some(g)) => Ok(Convert::si(d, g)),
                _ => Err(StoreError::Meta(
                    "--units si needs the diameter (--diameter, m) and gravity (--gravity, m/s^2)"
                        .into(),
                )),
            },
            other => Err(StoreError::Meta(format!(
                "units must be `reduced` or `si`, not `{other}`"
            ))),
        }
    }

    /// The box to validate against.
    pub fn box_spec(&self) -> Result<BoxSpec> {
        let width = match (self.width, self.width_m) {
            (Some(w), _) => Some(w),
            (None, Some(wm)) => Some(
                wm / self
                    .diameter_m
                    .ok_or_else(|| StoreError::Meta("width_m needs diameter_m".into()))?,
            ),
            _ => None,
        };
        let periodic = match self.boundary.as_deref().unwrap_or("periodic") {
            "periodic" => true,
            "walls" => false,
            other => {
                return Err(StoreError::Meta(format!(
                    "boundary must be `periodic` or `walls`, not `{other}`"
                )))
            }
        };
        let tolerance = self.tolerance.unwrap_or(1e-6);
        Ok(BoxSpec {
            width,
            mu: self.mu,
            periodic,
            ceiling: self.ceiling,
            tolerance,
            check_overlap: self.check_overlap.unwrap_or(false),
        })
    }

    /// The scene as JSON.
    pub fn scene_json(&self) -> Option<String> {
        self.scene
            .as_ref()
            .and_then(|s| serde_json::to_string(s).ok())
    }

    /// The catalog entry for an imported run.
    pub fn entry(&self, run: &str, input: &Input, v: &Validated) -> Result<RunEntry> {
        let mut e = super::imported_entry(run, input, v, self);
        e.param_set = self.param_set.clone();
        e.restitution = self.restitution;
        e.temperature = match (self.temperature, self.temperature_j) {
            (Some(t), _) => Some(t),
            (None, Some(tj)) => Some(
                tj / e.scales.energy_j().ok_or_else(|| {
                    StoreError::Meta(
                        "temperature_j needs diameter_m, mass_kg and gravity_m_s2".into(),
                    )
                })?,
            ),
            _ => None,
        };
        e.seed = self.seed;
        e.scene_json = self.scene_json();
        if let Some(c) = self.ceiling {
            e.params
                .push(Param::reduced("ceiling", c, "D", e.scales.length_m(), "m"));
        }
        if let Some(p) = &self.params {
            for (k, v) in p {
                let x = v
                    .as_float()
                    .or_else(|| v.as_integer().map(|i| i as f64))
                    .ok_or_else(|| {
                        StoreError::Meta(format!("params.{k} must be a number (reduced units)"))
                    })?;
                e.params.push(Param::reduced(k, x, "reduced", None, "?"));
            }
        }
        Ok(e)
    }
}
