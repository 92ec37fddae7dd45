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

use crate::eos::Eos;
use crate::profile::Profile;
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

fn draw(p: &Profile, rng: &mut Rng, n: usize, width: f64, t: f64) -> Result<Snap> {
    let sd = t.sqrt();
    let mut s = Snap {
        x: Vec::with_capacity(n),
        z: Vec::with_capacity(n),
        vx: Vec::with_capacity(n),
        vz: Vec::with_capacity(n),
    };
    for _ in 0..n {
        let u = 1.0 - rng.uniform(); // (0, 1]
        let z = p
            .height_of_mass_fraction(u)
            .map_err(|e| StageError::setting("synthetic", e.to_string()))?;
        s.z.push(z);
        s.x.push(rng.uniform() * width);
        let (a, b) = rng.normal_pair();
        s.vx.push(sd * a);
        s.vz.push(sd * b);
    }
    Ok(s)
}

/// Write a complete synthetic run with id `run` into `store`; returns its catalog entry.
pub fn write_run(store: &Store, run: &str, spec: &SyntheticSpec, eos: &Eos) -> Result<RunEntry> {
    let width = spec.n as f64 / spec.mu;
    let p = Profile::new(eos, spec.mu, spec.t, 0.5)
        .map_err(|e| StageError::setting("synthetic", e.to_string()))?;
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
    entry.temperature = Some(spec.t);
    entry.seed = Some(spec.seed);
    entry.param_set = spec.param_set.clone();
    entry.scene_json = Some(format!(
        "{{\"synthetic\":true,\"eos\":\"{}\",\"mu\":{},\"t\":{},\"n\":{},\"snapshots\":{}}}",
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
                    pool.push(draw(&p, &mut rng, spec.n, width, spec.t)?);
                }
                let s = &pool[k % m];
                w.push_snapshot(t, &ids, &s.x, &s.z, &s.vx, &s.vz, None)?;
            }
            _ => {
                let s = draw(&p, &mut rng, spec.n, width, spec.t)?;
                w.push_snapshot(t, &ids, &s.x, &s.z, &s.vx, &s.vz, None)?;
            }
        }
    }
    w.commit()?;
    w.finish()?;
    Ok(store.complete_run(run)?)
}
