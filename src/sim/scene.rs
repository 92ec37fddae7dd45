//! Scenes: one simulation run, as written in TOML, and its reduced-unit form.
//!
//! A [`Scene`] is what a user writes (see `docs/scenes.md`, examples in `data/scenes/`).
//! [`Scene::to_params`] validates it and converts it to [`SimParams`], the reduced-unit
//! description the engine runs on (lengths in `D`, masses in `m`, `g = 1`, times in
//! `sqrt(D/g)`, velocities in `sqrt(g D)`, energies and temperatures in `m g D`).
//!
//! Units. With `system.units = "reduced"` (the default) every quantity is already reduced.
//! With `system.units = "si"`, `diameter` (m), `mass` (kg) and `gravity` (m/s^2) are required
//! and every dimensional field is in SI: lengths in m, times in s, velocities in m/s,
//! temperatures as energies `k_B T` in J. The conversion is local to this file and uses
//! only the scales `D`, `sqrt(D/g)`, `sqrt(g D)` and `m g D`.

use serde::{Deserialize, Serialize};
use thiserror::Error;

/// Errors from reading or validating a scene.
#[derive(Debug, Error)]
pub enum SceneError {
    /// The TOML text did not parse into a scene. The TOML error is part of the message
    /// and deliberately not the error's `source`, so a printed error chain shows it once.
    #[error("scene does not parse: {0}")]
    Parse(toml::de::Error),
    /// A field has an invalid value.
    #[error("scene field `{field}`: {reason}")]
    Invalid {
        /// Dotted path of the field, e.g. `boundary.floor_restitution`.
        field: &'static str,
        /// Why it is invalid.
        reason: String,
    },
}

pub(super) fn invalid(field: &'static str, reason: impl Into<String>) -> SceneError {
    SceneError::Invalid {
        field,
        reason: reason.into(),
    }
}

/// Unit system of a scene's dimensional fields.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum UnitSystem {
    /// Lengths in `D`, times in `sqrt(D/g)`, energies in `m g D`.
    #[default]
    Reduced,
    /// Metres, seconds, kilograms; temperatures as `k_B T` in joules.
    Si,
}

/// The side boundary.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Sides {
    /// Periodic in `x` with period `L`.
    #[default]
    Periodic,
    /// Hard walls at `x = 0` and `x = L` (disk centres bounce at `D/2` and `L - D/2`).
    Walls,
}

/// Initial placement of the disks.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Placement {
    /// A square lattice (spacing 1.01 D) filling the bottom layers row by row.
    #[default]
    Lattice,
    /// Random non-overlapping positions (random sequential addition) at area fraction
    /// about 0.35 above the floor.
    Random,
}

/// `[system]`: the bed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct System {
    /// Unit system of all dimensional fields of the scene.
    #[serde(default)]
    pub units: UnitSystem,
    /// Number of disks `N`.
    pub n: usize,
    /// Layers `mu = N D / L` (dimensionless); sets the width. Give `mu` or `width`.
    pub mu: Option<f64>,
    /// Bed width `L` (`D`, or m in SI). Give `mu` or `width`.
    pub width: Option<f64>,
    /// Disk diameter `D` (m; SI only, must be omitted or 1 in reduced units).
    pub diameter: Option<f64>,
    /// Disk mass `m` (kg; SI only, must be omitted or 1 in reduced units).
    pub mass: Option<f64>,
    /// Gravity `g` (m/s^2; SI only, must be omitted or 1 in reduced units).
    pub gravity: Option<f64>,
}

/// `[boundary.ceiling]`: an optional lid.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Ceiling {
    /// Height of the lid above the floor (`D`, or m in SI); centres bounce at `height - D/2`.
    pub height: f64,
    /// Normal restitution of the lid, in `[0, 1]`.
    #[serde(default = "one")]
    pub restitution: f64,
}

fn one() -> f64 {
    1.0
}

/// `[boundary]`: floor, sides and lid.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Boundary {
    /// Side boundary: `"periodic"` (default) or `"walls"`.
    #[serde(default)]
    pub sides: Sides,
    /// Normal restitution of the floor at `z = 0`, in `[0, 1]`.
    #[serde(default = "one")]
    pub floor_restitution: f64,
    /// Normal restitution of the side walls, in `[0, 1]` (walls only: an error with
    /// periodic sides); default 1.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub wall_restitution: Option<f64>,
    /// Optional ceiling.
    #[serde(default)]
    pub ceiling: Option<Ceiling>,
    /// Tangential restitution `beta_b` in `[-1, 1]` of the floor, the side walls and the
    /// lid, for rough disks (Luding 1995 gives walls their own roughness). Omit for smooth
    /// boundaries, which act on the normal velocity alone.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tangential_restitution: Option<f64>,
}

impl Default for Boundary {
    fn default() -> Self {
        Boundary {
            sides: Sides::Periodic,
            floor_restitution: 1.0,
            wall_restitution: None,
            ceiling: None,
            tangential_restitution: None,
        }
    }
}

/// `[particles]`: disk–disk collisions.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Particles {
    /// Normal restitution `eps` of disk–disk collisions, in `[0, 1]`.
    #[serde(default = "one")]
    pub restitution: f64,
    /// TC duration `t_c` (`sqrt(D/g)`, or s in SI): a collision of a disk that collided less
    /// than `t_c` ago is elastic (Luding & McNamara 1998). Required `> 0` when any
    /// restitution is below 1.
    #[serde(default)]
    pub tc: f64,
    /// Tangential restitution `beta` in `[-1, 1]`. Omit for smooth disks (no rotation is
    /// stored or computed); `-1` is also smooth but stores spins.
    #[serde(default)]
    pub tangential_restitution: Option<f64>,
}

impl Default for Particles {
    fn default() -> Self {
        Particles {
            restitution: 1.0,
            tc: 0.0,
            tangential_restitution: None,
        }
    }
}

/// `[initial]`: the starting state.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Initial {
    /// `"lattice"` (default) or `"random"`.
    #[serde(default)]
    pub placement: Placement,
    /// Initial burst: Maxwellian velocities rescaled to exactly this kinetic temperature
    /// `T = (1/2) m <v^2>` (`m g D`, or J in SI). Omit to start at rest.
    pub temperature: Option<f64>,
}

/// `[thermostat]`: velocity rescaling during equilibration only.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Thermostat {
    /// Target kinetic temperature (`m g D`, or J in SI).
    pub temperature: f64,
    /// Rescaling interval (`sqrt(D/g)`, or s in SI). It is switched off at the end of
    /// equilibration.
    pub interval: f64,
}

/// `[driving]`: white-noise kicks (Williams & MacKintosh, Phys. Rev. E 54, R9 (1996)).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Driving {
    /// Interval between two kicks of the same disk (`sqrt(D/g)`, or s in SI). Each disk has
    /// its own phase, drawn uniformly in `[0, kick_interval)`.
    pub kick_interval: f64,
    /// Standard deviation of each velocity component of a kick (`sqrt(g D)`, or m/s in SI).
    pub kick_width: f64,
}

/// `[run]`: times.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Run {
    /// Equilibration time before production (`sqrt(D/g)`, or s in SI); no samples unless
    /// `record.equilibration`.
    #[serde(default)]
    pub equilibration: f64,
    /// Production time (`sqrt(D/g)`, or s in SI).
    pub production: f64,
    /// Sampling interval (`sqrt(D/g)`, or s in SI); samples at `equilibration + k interval`.
    pub sample_interval: f64,
    /// Checkpoint interval (`sqrt(D/g)`, or s in SI). At every multiple of it the engine
    /// synchronises all disks and rebuilds its event queue, whether or not the checkpoint is
    /// saved, so it is part of the trajectory's definition. Default: 100 time units.
    pub checkpoint_interval: Option<f64>,
}

/// `[record]`: what the observer receives.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Record {
    /// Per-disk snapshots at every sample (`false`: per-sample summary only).
    #[serde(default = "yes")]
    pub snapshots: bool,
    /// Include spins in snapshots (rough disks only; default true for rough disks).
    pub omega: Option<bool>,
    /// Also sample during equilibration (default false).
    #[serde(default)]
    pub equilibration: bool,
}

fn yes() -> bool {
    true
}

impl Default for Record {
    fn default() -> Self {
        Record {
            snapshots: true,
            omega: None,
            equilibration: false,
        }
    }
}

/// A simulation run as written by a user (TOML).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scene {
    /// Optional free-text name.
    #[serde(default)]
    pub name: Option<String>,
    /// Seed of all random draws (initial state and kicks).
    pub seed: u64,
    /// The bed.
    pub system: System,
    /// Floor, sides, lid.
    #[serde(default)]
    pub boundary: Boundary,
    /// Disk–disk collisions.
    #[serde(default)]
    pub particles: Particles,
    /// Starting state.
    #[serde(default)]
    pub initial: Initial,
    /// Equilibration thermostat (elastic runs).
    #[serde(default)]
    pub thermostat: Option<Thermostat>,
    /// White-noise driving.
    #[serde(default)]
    pub driving: Option<Driving>,
    /// Times.
    pub run: Run,
    /// What to record.
    #[serde(default)]
    pub record: Record,
}

/// The validated, reduced-unit form of a scene that the engine runs on. All lengths in `D`,
/// times in `sqrt(D/g)`, velocities in `sqrt(g D)`, temperatures in `m g D`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SimParams {
    /// Number of disks.
    pub n: usize,
    /// Bed width `L` (`D`).
    pub width: f64,
    /// Side boundary.
    pub sides: Sides,
    /// Floor restitution.
    pub floor_restitution: f64,
    /// Side-wall restitution.
    pub wall_restitution: f64,
    /// Ceiling `(height in D, restitution)`.
    pub ceiling: Option<(f64, f64)>,
    /// Disk–disk normal restitution.
    pub restitution: f64,
    /// TC duration (`sqrt(D/g)`).
    pub tc: f64,
    /// Tangential restitution (rough disks) or `None` (smooth, no spins).
    pub beta: Option<f64>,
    /// Tangential restitution of floor, walls and lid (rough disks only) or `None`
    /// (smooth boundaries). Absent from the serialised form when `None`, so scenes written
    /// before it keep their hash.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub boundary_beta: Option<f64>,
    /// Initial placement.
    pub placement: Placement,
    /// Initial burst temperature (`m g D`).
    pub initial_temperature: Option<f64>,
    /// Thermostat `(temperature in m g D, interval in sqrt(D/g))`.
    pub thermostat: Option<(f64, f64)>,
    /// Driving `(kick interval in sqrt(D/g), kick width in sqrt(g D))`.
    pub driving: Option<(f64, f64)>,
    /// Seed.
    pub seed: u64,
    /// Equilibration time.
    pub equilibration: f64,
    /// Production time.
    pub production: f64,
    /// Sampling interval.
    pub sample_interval: f64,
    /// Checkpoint (synchronisation) interval.
    pub checkpoint_interval: f64,
    /// Deliver per-disk snapshots.
    pub record_snapshots: bool,
    /// Include spins in snapshots.
    pub record_omega: bool,
    /// Sample during equilibration too.
    pub record_equilibration: bool,
}

impl SimParams {
    /// Layers `mu = N D / L`.
    pub fn mu(&self) -> f64 {
        self.n as f64 / self.width
    }
    /// End of the run (`sqrt(D/g)`).
    pub fn t_end(&self) -> f64 {
        self.equilibration + self.production
    }
}

/// Scales of a scene: `D` (m), `m` (kg), `g` (m/s^2), or all 1 in reduced units.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Scales {
    /// Length scale `D`.
    pub length: f64,
    /// Mass scale `m`.
    pub mass: f64,
    /// Gravity `g`.
    pub gravity: f64,
}

impl Scales {
    /// Time scale `sqrt(D/g)`.
    pub fn time(&self) -> f64 {
        (self.length / self.gravity).sqrt()
    }
    /// Velocity scale `sqrt(g D)`.
    pub fn velocity(&self) -> f64 {
        (self.length * self.gravity).sqrt()
    }
    /// Energy scale `m g D`.
    pub fn energy(&self) -> f64 {
        self.mass * self.gravity * self.length
    }
}

fn finite_pos(field: &'static str, v: f64) -> Result<f64, SceneError> {
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err(invalid(
            field,
            format!("must be a finite number > 0, got {v}"),
        ))
    }
}

fn unit_interval(field: &'static str, v: f64) -> Result<f64, SceneError> {
    if (0.0..=1.0).contains(&v) {
        Ok(v)
    } else {
        Err(invalid(field, format!("must lie in [0, 1], got {v}")))
    }
}

impl Scene {
    /// Parse a scene from TOML text (no validation; see [`Scene::to_params`]).
    pub fn from_toml(text: &str) -> Result<Scene, SceneError> {
        toml::from_str(text).map_err(SceneError::Parse)
    }

    /// The unit scales of this scene (validated).
    pub fn scales(&self) -> Result<Scales, SceneError> {
        let s = &self.system;
        match s.units {
            UnitSystem::Reduced => {
                for (field, v) in [
                    ("system.diameter", s.diameter),
                    ("system.mass", s.mass),
                    ("system.gravity", s.gravity),
                ] {
                    if let Some(v) = v {
                        if !v.is_finite() || (v - 1.0).abs() > 1e-12 {
                            return Err(invalid(
                                field,
                                format!(
                                    "is {v}, but reduced units fix it to 1 (use units = \"si\")"
                                ),
                            ));
                        }
                    }
                }
                Ok(Scales {
                    length: 1.0,
                    mass: 1.0,
                    gravity: 1.0,
                })
            }
            UnitSystem::Si => {
                let get = |field: &'static str, v: Option<f64>| {
                    v.ok_or_else(|| invalid(field, "is required with units = \"si\""))
                        .and_then(|v| finite_pos(field, v))
                };
                Ok(Scales {
                    length: get("system.diameter", s.diameter)?,
                    mass: get("system.mass", s.mass)?,
                    gravity: get("system.gravity", s.gravity)?,
                })
            }
        }
    }

    /// Validate and convert to reduced units.
    pub fn to_params(&self) -> Result<SimParams, SceneError> {
        let sc = self.scales()?;
        let (l0, t0, v0, e0) = (sc.length, sc.time(), sc.velocity(), sc.energy());
        let n = self.system.n;
        if n == 0 {
            return Err(invalid("system.n", "must be at least 1"));
        }
        if n >= 1 << super::body::PARTNER_BITS {
            return Err(invalid(
                "system.n",
                format!(
                    "is too large (at most {})",
                    (1u32 << super::body::PARTNER_BITS) - 1
                ),
            ));
        }
        let width = match (self.system.mu, self.system.width) {
            (Some(mu), None) => n as f64 / finite_pos("system.mu", mu)?,
            (None, Some(w)) => finite_pos("system.width", w)? / l0,
            (Some(_), Some(_)) => {
                return Err(invalid(
                    "system.mu",
                    "give either `mu` or `width`, not both",
                ))
            }
            (None, None) => return Err(invalid("system.mu", "give `mu` or `width`")),
        };
        // The key the user wrote that sets the width.
        let width_key = if self.system.width.is_some() {
            "system.width"
        } else {
            "system.mu"
        };
        let sides = self.boundary.sides;
        match sides {
            Sides::Periodic if width < 3.0 => {
                return Err(invalid(
                    width_key,
                    format!("periodic sides need L >= 3 D (three cells), got L = {width} D"),
                ))
            }
            // At L = D a disk touches both walls at once: zero-time wall events forever.
            Sides::Walls if width <= 1.0 => {
                return Err(invalid(
                    width_key,
                    format!("walls need L > 1 D (room for a disk between them), got L = {width} D"),
                ))
            }
            _ => {}
        }
        let b = &self.boundary;
        let floor_restitution = unit_interval("boundary.floor_restitution", b.floor_restitution)?;
        let wall_restitution = match (b.wall_restitution, sides) {
            (None, _) => 1.0,
            (Some(_), Sides::Periodic) => {
                return Err(invalid(
                    "boundary.wall_restitution",
                    "only applies to sides = \"walls\" (these sides are periodic)",
                ))
            }
            (Some(e), Sides::Walls) => unit_interval("boundary.wall_restitution", e)?,
        };
        let ceiling = match &b.ceiling {
            None => None,
            Some(c) => {
                let h = finite_pos("boundary.ceiling.height", c.height)? / l0;
                if h <= 1.0 {
                    // At 1 D floor and lid both hold every centre at z = D/2: the bounces
                    // between them come at zero intervals and the clock cannot advance.
                    return Err(invalid(
                        "boundary.ceiling.height",
                        "must exceed 1 D (at 1 D the disks have no room to move vertically)",
                    ));
                }
                let e = unit_interval("boundary.ceiling.restitution", c.restitution)?;
                Some((h, e))
            }
        };
        let p = &self.particles;
        let restitution = unit_interval("particles.restitution", p.restitution)?;
        if !(p.tc.is_finite() && p.tc >= 0.0) {
            return Err(invalid(
                "particles.tc",
                format!("must be >= 0, got {}", p.tc),
            ));
        }
        let tc = p.tc / t0;
        let beta = match p.tangential_restitution {
            None => None,
            Some(beta) if (-1.0..=1.0).contains(&beta) => Some(beta),
            Some(beta) => {
                return Err(invalid(
                    "particles.tangential_restitution",
                    format!("must lie in [-1, 1], got {beta}"),
                ))
            }
        };
        let boundary_beta = match b.tangential_restitution {
            None => None,
            Some(_) if beta.is_none() => {
                return Err(invalid(
                    "boundary.tangential_restitution",
                    "rough boundaries need rough disks: set particles.tangential_restitution \
                     too (smooth disks carry no spin)",
                ))
            }
            Some(bb) if (-1.0..=1.0).contains(&bb) => Some(bb),
            Some(bb) => {
                return Err(invalid(
                    "boundary.tangential_restitution",
                    format!("must lie in [-1, 1], got {bb}"),
                ))
            }
        };
        let mut inelastic = restitution < 1.0 || floor_restitution < 1.0;
        inelastic |= boundary_beta.is_some_and(|b| b.abs() < 1.0);
        inelastic |= sides == Sides::Walls && wall_restitution < 1.0;
        inelastic |= ceiling.is_some_and(|c| c.1 < 1.0);
        inelastic |= beta.is_some_and(|b| b.abs() < 1.0);
        if inelastic && tc <= 0.0 {
            return Err(invalid(
                "particles.tc",
                "must be > 0 when any restitution is below 1: the TC model is what prevents \
                 inelastic collapse (infinitely many collisions in finite time)",
            ));
        }
        let initial_temperature = match self.initial.temperature {
            None => None,
            Some(t) => Some(finite_pos("initial.temperature", t)? / e0),
        };
        let thermostat = match &self.thermostat {
            None => None,
            Some(th) => Some((
                finite_pos("thermostat.temperature", th.temperature)? / e0,
                finite_pos("thermostat.interval", th.interval)? / t0,
            )),
        };
        let driving = match &self.driving {
            None => None,
            Some(d) => Some((
                finite_pos("driving.kick_interval", d.kick_interval)? / t0,
                finite_pos("driving.kick_width", d.kick_width)? / v0,
            )),
        };
        let r = &self.run;
        if !(r.equilibration.is_finite() && r.equilibration >= 0.0) {
            return Err(invalid("run.equilibration", "must be a finite number >= 0"));
        }
        if !(r.production.is_finite() && r.production >= 0.0) {
            return Err(invalid("run.production", "must be a finite number >= 0"));
        }
        let sample_interval = finite_pos("run.sample_interval", r.sample_interval)? / t0;
        let checkpoint_interval = match r.checkpoint_interval {
            None => 100.0,
            Some(c) => finite_pos("run.checkpoint_interval", c)? / t0,
        };
        let record_omega =
            match self.record.omega {
                Some(true) if beta.is_none() => return Err(invalid(
                    "record.omega",
                    "smooth disks (no particles.tangential_restitution) have no spins to record",
                )),
                Some(v) => v,
                None => beta.is_some(),
            };
        let params = SimParams {
            n,
            width,
            sides,
            floor_restitution,
            wall_restitution,
            ceiling,
            restitution,
            tc,
            beta,
            boundary_beta,
            placement: self.initial.placement,
            initial_temperature,
            thermostat,
            driving,
            seed: self.seed,
            equilibration: r.equilibration / t0,
            production: r.production / t0,
            sample_interval,
            checkpoint_interval,
            record_snapshots: self.record.snapshots,
            record_omega,
            record_equilibration: self.record.equilibration,
        };
        super::scene_check::check(self, &params)?;
        Ok(params)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MIN: &str = r#"
seed = 1
[system]
n = 100
mu = 10
[run]
production = 10
sample_interval = 1
"#;

    #[test]
    fn minimal_scene_parses_with_defaults() {
        let p = Scene::from_toml(MIN).unwrap().to_params().unwrap();
        assert_eq!(p.n, 100);
        assert!((p.width - 10.0).abs() < 1e-15);
        assert_eq!(p.sides, Sides::Periodic);
        assert!(p.beta.is_none() && !p.record_omega);
    }

    #[test]
    fn errors_name_the_field() {
        let text = MIN.replace("mu = 10", "mu = 10\nwidth = 3");
        let e = Scene::from_toml(&text).unwrap().to_params().unwrap_err();
        assert!(e.to_string().contains("system.mu"), "{e}");
        let text = format!("{MIN}\n[particles]\nrestitution = 0.9\n");
        let e = Scene::from_toml(&text).unwrap().to_params().unwrap_err();
        assert!(e.to_string().contains("particles.tc"), "{e}");
        let text = MIN.replace("n = 100", "n = 100\nbogus = 3");
        assert!(Scene::from_toml(&text).is_err());
        // The engine packs a partner's index in 28 bits.
        let text = MIN.replace("n = 100", "n = 268435456");
        let e = Scene::from_toml(&text).unwrap().to_params().unwrap_err();
        assert!(
            e.to_string().contains("system.n") && e.to_string().contains("268435455"),
            "{e}"
        );
    }

    #[test]
    fn si_scene_converts_to_reduced_units() {
        let text = r#"
seed = 1
[system]
units = "si"
n = 100
mu = 10
diameter = 2e-4
mass = 8.378e-9
gravity = 9.81
[initial]
temperature = 4.11e-11
[run]
production = 0.5
sample_interval = 0.01
"#;
        let p = Scene::from_toml(text).unwrap().to_params().unwrap();
        let e0 = 8.378e-9 * 9.81 * 2e-4;
        assert!((p.initial_temperature.unwrap() - 4.11e-11 / e0).abs() < 1e-12);
        let t0 = (2e-4f64 / 9.81).sqrt();
        assert!((p.production - 0.5 / t0).abs() < 1e-9);
    }
}
