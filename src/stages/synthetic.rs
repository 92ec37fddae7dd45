//! # Synthetic runs drawn from a known EOS profile
//!
//! For calibrating the stages against a known truth and for benchmarks: every disk
//! height is an independent draw from the hydrostatic profile `nu(z)` of `mu` layers at
//! temperature `T*` (inverse CDF: the height where the mass above is a uniform fraction
//! `u` of the total, [`crate::profile::Profile::height_of_mass_fraction`]); `x` is uniform
//! on `[0, L)` and the velocity components are normal with variance `T*` (so the kinetic
//! temperature `<v^2>/2` is `T*`). Snapshots are independent, so block errors are exact
//! up to their own sampling noise. Reduced units: `D`, `sqrt(D/g)`, `m g D`.
//!
//! With `pool = Some(k)`, only `k` distinct snapshots are drawn and then cycled (with
//! new times): the data volume of a long run at a fraction of the cost, for benchmarks.
//!
//! [`write_field_run`] draws the same way from the profile in a linear temperature field
//! `T(z) = T* + slope (z - z0)` ([`crate::profile::field::FieldProfile`]), each disk's
//! velocity with the variance `T(z)` at its height (the field's value at the top of the
//! solved range above it, where the profile continues isothermally): a bed with a known
//! temperature profile, for calibrating `luding-tz` and `luding-tz-linear`.

use crate::eos::Eos;
use crate::profile::field::{FieldProfile, TemperatureField};
use crate::profile::{Profile, ProfileError};
use crate::sim::streams::{Draws, SimRng as Rng};
use crate::store::{RunEntry, Scales, SourceKind, Store, WriterOptions};
use rand::SeedableRng;

use super::{Result, StageError};

/// What to draw.
#[derive(Debug, Clone, PartialEq)]
pub struct SyntheticSpec {
    /// Disks per snapshot.
    pub n: usize,
    /// Layers `mu = N D / L`.
    pub mu: f64,
    /// Temperature `T*` (`m g D`).
    pub t: f64,
    /// Snapshots.
    pub snapshots: usize,
    /// Time between snapshots (`sqrt(D/g)`).
    pub dt: f64,
    /// RNG seed.
    pub seed: u64,
    /// Cycle this many distinct snapshots (benchmarks); `None`: all independent.
    pub pool: Option<usize>,
    /// Parameter-set label for the catalog.
    pub param_set: Option<String>,
}

/// One snapshot's columns.
struct Snap {
    x: Vec<f64>,
    z: Vec<f64>,
    vx: Vec<f64>,
    vz: Vec<f64>,
}

/// The profile drawn from: isothermal, or in a field.
enum Source<'a> {
    Isothermal(Profile<'a>, f64),
    Field(FieldProfile<'a>),
}

impl Source<'_> {
    fn height(&self, u: f64) -> std::result::Result<f64, ProfileError> {
        match self {
            Source::Isothermal(p, _) => p.height_of_mass_fraction(u),
            Source::Field(p) => p.height_of_mass_fraction(u),
        }
    }

    /// The velocity SD at height `z` (`sqrt(m g D / m)`).
    fn sd(&self, z: f64) -> f64 {
        match self {
            Source::Isothermal(_, t) => t.sqrt(),
            Source::Field(p) => p.temperature_at(z.min(p.z_top())).sqrt(),
        }
    }
}

fn draw(p: &Source, rng: &mut Rng, n: usize, width: f64) -> Result<Snap> {
    let mut s = Snap {
        x: Vec::with_capacity(n),
        z: Vec::with_capacity(n),
        vx: Vec::with_capacity(n),
        vz: Vec::with_capacity(n),
    };
    for _ in 0..n {
        let u = 1.0 - rng.uniform(); // (0, 1]
        let z = p
            .height(u)
            .map_err(|e| StageError::setting("synthetic", e.to_string()))?;
        s.z.push(z);
        s.x.push(rng.uniform() * width);
        let sd = p.sd(z);
        let (a, b) = rng.normal_pair();
        s.vx.push(sd * a);
        s.vz.push(sd * b);
    }
    Ok(s)
}

/// Write a complete synthetic run with id `run` into `store`; returns its catalog entry.
pub fn write_run(store: &Store, run: &str, spec: &SyntheticSpec, eos: &Eos) -> Result<RunEntry> {
    write_field_run(store, run, spec, 0.0, eos)
}

/// [`write_run`] in the linear field `T(z) = spec.t + slope (z - z0)` (`slope` in `m g D`
/// per `D`; 0 draws from the isothermal profile exactly as [`write_run`]).
pub fn write_field_run(
    store: &Store,
    run: &str,
    spec: &SyntheticSpec,
    slope: f64,
    eos: &Eos,
) -> Result<RunEntry> {
    let width = spec.n as f64 / spec.mu;
    let bad = |e: ProfileError| StageError::setting("synthetic", e.to_string());
    let p = if slope == 0.0 {
        Source::Isothermal(
            Profile::new(eos, spec.mu, spec.t, 0.5).map_err(bad)?,
            spec.t,
        )
    } else {
        let field = TemperatureField::Linear { t0: spec.t, slope };
        Source::Field(FieldProfile::new(eos, spec.mu, field, 0.5).map_err(bad)?)
    };
    let mut entry = RunEntry::new(
        run,
        SourceKind::Simulated,
        "frostbed synthetic (heights drawn from the EOS profile)",
        "frostbed-synthetic",
        spec.n as u64,
        width,
        "periodic",
        Scales::default(),
    );
    entry.temperature = (slope == 0.0).then_some(spec.t);
    entry.seed = Some(spec.seed);
    entry.param_set = spec.param_set.clone();
    let field = if slope == 0.0 {
        String::new()
    } else {
        format!(",\"t_slope\":{slope}")
    };
    entry.scene_json = Some(format!(
        "{{\"synthetic\":true,\"eos\":\"{}\",\"mu\":{},\"t\":{}{field},\"n\":{},\"snapshots\":{}}}",
        eos.model().name(),
        spec.mu,
        spec.t,
        spec.n,
        spec.snapshots
    ));
    let _lock = store.begin_run(&entry)?;
    let mut w = store.snapshot_writer(run, false, None, WriterOptions::default())?;
    let ids: Vec<i64> = (0..spec.n as i64).collect();
    let mut rng = Rng::seed_from_u64(spec.seed ^ 0x5157);
    let mut pool = Vec::new();
    for k in 0..spec.snapshots {
        let t = k as f64 * spec.dt;
        match spec.pool {
            Some(m) if m > 0 => {
                if pool.len() < m {
                    pool.push(draw(&p, &mut rng, spec.n, width)?);
                }
                let s = &pool[k % m];
                w.push_snapshot(t, &ids, &s.x, &s.z, &s.vx, &s.vz, None)?;
            }
            _ => {
                let s = draw(&p, &mut rng, spec.n, width)?;
                w.push_snapshot(t, &ids, &s.x, &s.z, &s.vx, &s.vz, None)?;
            }
        }
    }
    w.commit()?;
    w.finish()?;
    Ok(store.complete_run(run)?)
}
