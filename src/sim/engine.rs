//! The public engine: construction from a scene, the run loop with its global events
//! (samples, thermostat, checkpoints), observables and exact checkpoints.
//!
//! Global events happen at fixed times: samples at `start + k * sample_interval`
//! (`start` = equilibration end, or 0 with `record.equilibration`), thermostat rescalings at
//! `k * interval < equilibration` (`k >= 1`), checkpoints at `k * checkpoint_interval`
//! (`k >= 1`, before the end). At equal times the order is sample, thermostat, checkpoint.
//! Samples read the disks without writing back. Thermostat and checkpoint times
//! *synchronise* the engine (advance every disk, rebuild cells and queue from the states);
//! since they do so in every run, a run restored from a [`Checkpoint`] continues bit for bit
//! like the uninterrupted run.
//!
//! Units: reduced (`D`, `m`, `g = 1`, times `sqrt(D/g)`, energies `m g D`).

use rand_distr::{Distribution, StandardNormal, Uniform};
use serde::{Deserialize, Serialize};
use thiserror::Error;

use super::dynamics::{Body, Core, Counters, Disk, Meta, Setup};
use super::grid::{Grid, SKY_LIMIT};
use super::init;
use super::kernels::{fold_periodic, Q_DISK};
use super::observer::{Observer, Phase, Progress, SinkError, Snapshot, Summary};
use super::scene::{Scene, SceneError, SimParams};
use super::streams::{stream, SimRng, Stream};
use super::tree::EventTree;

/// Errors of the engine.
#[derive(Debug, Error)]
pub enum SimError {
    /// The scene is invalid.
    #[error(transparent)]
    Scene(#[from] SceneError),
    /// The initial state could not be built.
    #[error("initial state: {0}")]
    Init(String),
    /// A checkpoint is inconsistent.
    #[error("checkpoint: {0}")]
    Checkpoint(String),
    /// [`Engine::checkpoint`] was called between synchronisation points.
    #[error("checkpoint requested away from a synchronisation point (use Observer::checkpoint)")]
    NotAtSyncPoint,
    /// The observer failed.
    #[error("observer: {0}")]
    Sink(SinkError),
    /// Events keep coming at one instant: the clock cannot advance.
    #[error(
        "the clock stopped at t = {t:e} sqrt(D/g): {events} events in a row at that instant (the \
         last: {kind} of disk {disk}); a restitution too small for the clock to resolve the \
         next flight, or a box with no room to move, does this"
    )]
    Stalled {
        /// The instant (`sqrt(D/g)`).
        t: f64,
        /// Events at it in a row.
        events: u64,
        /// The last event's kind.
        kind: String,
        /// The disk (its id) that owned the last event.
        disk: i64,
    },
}

/// Events in a row at one instant after which [`Engine::run_until`] gives up with
/// [`SimError::Stalled`] instead of spinning forever. A healthy run has almost never two.
pub const STALL_EVENTS: u64 = 1 << 20;

/// Progress of the global schedule (which sample, thermostat and checkpoint come next).
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Schedule {
    /// Index of the next sample.
    pub sample: u64,
    /// Index of the next thermostat rescaling.
    pub thermostat: u64,
    /// Index of the next checkpoint.
    pub checkpoint: u64,
}

/// Everything needed to continue a run exactly: taken at a synchronisation point.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Checkpoint {
    /// Format version.
    pub format: u32,
    /// The run's parameters (reduced units).
    pub params: SimParams,
    /// Time of the checkpoint (`sqrt(D/g)`); all disks are at this time.
    pub t: f64,
    /// Disk states.
    pub disks: Vec<Disk>,
    /// Collision counters.
    pub count: Vec<u32>,
    /// Time of each disk's last collision (`sqrt(D/g)`), for the TC model.
    pub t_last: Vec<f64>,
    /// Spins (`sqrt(g/D)`), rough disks only.
    pub omega: Option<Vec<f64>>,
    /// Next kick time of each disk (`sqrt(D/g)`), driven runs only.
    pub next_kick: Option<Vec<f64>>,
    /// Kick random-number generator ([`Stream::Kicks`]), its exact state.
    pub rng: SimRng,
    /// Event counters.
    pub counters: Counters,
    /// Global schedule.
    pub schedule: Schedule,
    /// Rows of the cell grid when the run has grown it ([`SKY_LIMIT`]); absent while it
    /// has the rows its parameters give.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub grid_rows: Option<u32>,
}

/// Current checkpoint format.
pub const CHECKPOINT_FORMAT: u32 = 1;

/// "Never collided" time for the TC model (finite so checkpoints stay valid JSON).
const LONG_AGO: f64 = -1e300;

const PROGRESS_MASK: u64 = (1 << 18) - 1;

/// The event-driven MD engine.
#[derive(Debug, Clone)]
pub struct Engine {
    params: SimParams,
    core: Core,
    schedule: Schedule,
    sync_mark: (u64, u64),
    buf: [Vec<f64>; 4],
    buf_omega: Vec<f64>,
    /// The instant of the last event and how many events in a row came at it.
    stall: (f64, u64),
    /// Rows of the grid its parameters give, and the most it may grow to.
    grid_rows: (u32, u32),
}

impl Engine {
    /// Validate a scene and build its initial state at `t = 0`.
    pub fn new(scene: &Scene) -> Result<Engine, SimError> {
        Self::from_params(scene.to_params()?)
    }

    /// Build the initial state for validated reduced parameters.
    pub fn from_params(params: SimParams) -> Result<Engine, SimError> {
        let n = params.n;
        let mut rng0 = stream(params.seed, Stream::Initial);
        let pos = init::place(&params, &mut rng0).map_err(SimError::Init)?;
        let periodic = params.sides == super::scene::Sides::Periodic;
        let burst_t = params
            .initial_temperature
            .or(params.thermostat.map(|t| t.0));
        let vel = match burst_t {
            Some(t) => init::burst(n, t, periodic, &mut rng0),
            None => vec![(0.0, 0.0); n],
        };
        let disks = pos
            .iter()
            .zip(&vel)
            .map(|(&(x, z), &(vx, vz))| Disk {
                x,
                z,
                vx,
                vz,
                t: 0.0,
            })
            .collect();
        let omega = params.beta.map(|_| match burst_t {
            Some(t) => {
                // Equipartition: I w^2 / 2 = T / 2 per disk, I = q (D/2)^2 m.
                let sd = (t / (Q_DISK * 0.25)).sqrt();
                (0..n)
                    .map(|_| {
                        let a: f64 = StandardNormal.sample(&mut rng0);
                        sd * a
                    })
                    .collect()
            }
            None => vec![0.0; n],
        });
        let next_kick = match params.driving {
            Some((dt, _)) => {
                let phase = Uniform::new(0.0, dt)
                    .map_err(|e| SimError::Init(format!("driving.kick_interval = {dt}: {e}")))?;
                Some((0..n).map(|_| phase.sample(&mut rng0)).collect())
            }
            None => None,
        };
        let cp = Checkpoint {
            format: CHECKPOINT_FORMAT,
            t: 0.0,
            disks,
            count: vec![0; n],
            t_last: vec![LONG_AGO; n],
            omega,
            next_kick,
            rng: stream(params.seed, Stream::Kicks),
            counters: Counters::default(),
            schedule: Schedule {
                sample: 0,
                thermostat: 1,
                checkpoint: 1,
            },
            params,
            grid_rows: None,
        };
        Self::from_checkpoint(cp)
    }

    /// Restore an engine from a checkpoint; it continues exactly like the run that wrote it.
    pub fn from_checkpoint(cp: Checkpoint) -> Result<Engine, SimError> {
        let p = cp.params;
        let n = p.n;
        let bad = |what: &str| Err(SimError::Checkpoint(what.to_string()));
        if cp.format != CHECKPOINT_FORMAT {
            return bad("unknown format version");
        }
        if cp.disks.len() != n || cp.count.len() != n || cp.t_last.len() != n {
            return bad("array lengths differ from params.n");
        }
        if cp.omega.is_some() != p.beta.is_some() || cp.omega.as_ref().is_some_and(|w| w.len() != n)
        {
            return bad("spins do not match the rotation setting");
        }
        if cp.next_kick.is_some() != p.driving.is_some()
            || cp.next_kick.as_ref().is_some_and(|w| w.len() != n)
        {
            return bad("kick times do not match the driving setting");
        }
        if !cp.disks.iter().all(|d| d.t.to_bits() == cp.t.to_bits()) {
            return bad("disks are not synchronised to the checkpoint time");
        }
        let grid = Grid::new(n, p.width, init::grid_height(&p)).map_err(SimError::Init)?;
        let base_rows = grid.nrows;
        let cap_rows = grid.cap_rows(n);
        let grid = match cp.grid_rows {
            None => grid,
            Some(r) if r > base_rows && r <= cap_rows => {
                Grid::with_rows(n, p.width, r).map_err(SimError::Checkpoint)?
            }
            Some(_) => return bad("grid_rows is outside the rows the run can have"),
        };
        // Disks must be finite, inside the box and not crowd a cell (which only overlapping
        // disks can): a corrupt checkpoint is an error here, not a panic later.
        let z_top = p.ceiling.map_or(f64::INFINITY, |c| c.0 - 0.5);
        let mut fill = std::collections::HashMap::new();
        for (k, d) in cp.disks.iter().enumerate() {
            let finite = [d.x, d.z, d.vx, d.vz].iter().all(|v| v.is_finite());
            if !finite
                || d.z < 0.5 - 1e-6
                || d.z > z_top + 1e-6
                || d.x < -1e-6
                || d.x > p.width + 1e-6
            {
                return Err(SimError::Checkpoint(format!(
                    "disk {k} is outside the bed or not finite"
                )));
            }
            let cell = grid.locate(d.x, d.z);
            if cell.1 < grid.nrows {
                let c = fill.entry(cell).or_insert(0usize);
                *c += 1;
                if *c > super::grid::SLOTS {
                    return Err(SimError::Checkpoint(format!("disks overlap near disk {k}")));
                }
            }
        }
        let core = Core {
            s: Setup::new(&p),
            b: cp
                .disks
                .iter()
                .zip(&cp.count)
                .map(|(&d, &count)| Body {
                    d,
                    m: Meta::idle(count),
                })
                .collect(),
            t_last: Setup::tc_active(&p).then_some(cp.t_last),
            omega: cp.omega,
            next_kick: cp.next_kick,
            tree: EventTree::new(n),
            grid,
            rng: cp.rng,
            t: cp.t,
            counters: cp.counters,
            ids: (0..n as u32).collect(),
            slot: (0..n as u32).collect(),
            scratch: Box::default(),
        };
        let mut e = Engine {
            params: p,
            core,
            schedule: cp.schedule,
            sync_mark: (0, 0),
            buf: Default::default(),
            buf_omega: Vec::new(),
            stall: (f64::NAN, 0),
            grid_rows: (base_rows, cap_rows),
        };
        e.synchronise();
        Ok(e)
    }

    fn synchronise(&mut self) {
        self.core.synchronise();
        self.sync_mark = (self.core.counters.events, self.core.t.to_bits());
    }

    /// An exact restart point. Only valid at a synchronisation point: at construction, or
    /// inside [`Observer::checkpoint`].
    pub fn checkpoint(&self) -> Result<Checkpoint, SimError> {
        if self.sync_mark != (self.core.counters.events, self.core.t.to_bits()) {
            return Err(SimError::NotAtSyncPoint);
        }
        let c = &self.core;
        // Canonical (external id) order.
        let ext = |v: &[f64]| -> Vec<f64> { c.slot.iter().map(|&k| v[k as usize]).collect() };
        Ok(Checkpoint {
            format: CHECKPOINT_FORMAT,
            params: self.params.clone(),
            t: c.t,
            disks: c.slot.iter().map(|&k| c.b[k as usize].d).collect(),
            count: c.slot.iter().map(|&k| c.b[k as usize].m.count).collect(),
            t_last: match &c.t_last {
                Some(tl) => ext(tl),
                None => vec![LONG_AGO; c.b.len()],
            },
            omega: c.omega.as_deref().map(ext),
            next_kick: c.next_kick.as_deref().map(ext),
            rng: c.rng.clone(),
            counters: c.counters.clone(),
            schedule: self.schedule.clone(),
            grid_rows: (c.grid.nrows != self.grid_rows.0).then_some(c.grid.nrows),
        })
    }

    /// The run's parameters (reduced units).
    pub fn params(&self) -> &SimParams {
        &self.params
    }

    /// Current simulated time (`sqrt(D/g)`).
    pub fn time(&self) -> f64 {
        self.core.t
    }

    /// Rows of the cell grid (each `1 + 1e-6` `D` high) and the disks above it, in the
    /// sky ([`SKY_LIMIT`]).
    pub fn grid_rows_and_sky(&self) -> (u32, usize) {
        (self.core.grid.nrows, self.core.grid.sky_len())
    }

    /// Event counters.
    pub fn counters(&self) -> &Counters {
        &self.core.counters
    }

    /// Whether the run has reached its end time.
    pub fn finished(&self) -> bool {
        self.core.t >= self.params.t_end()
    }

    fn sample_start(&self) -> f64 {
        if self.params.record_equilibration {
            0.0
        } else {
            self.params.equilibration
        }
    }

    /// Number of samples the whole run delivers.
    pub fn n_samples(&self) -> u64 {
        let span = self.params.t_end() - self.sample_start();
        // `Scene::to_params` bounds the count by 1e9; saturate rather than wrap regardless.
        ((span / self.params.sample_interval * (1.0 + 1e-12) + 1e-9).floor() as u64)
            .saturating_add(1)
    }

    /// Time of sample `k` (`sqrt(D/g)`), `k < n_samples()`. The last one can round to just
    /// above the end time (`n_samples` admits it within 1e-12 relative): it is taken at the
    /// end time, so that every counted sample is delivered.
    pub fn sample_time(&self, k: u64) -> f64 {
        (self.sample_start() + k as f64 * self.params.sample_interval).min(self.params.t_end())
    }

    /// Index of the next sample to be delivered (after a restore: the first one the resumed
    /// run delivers; samples at the checkpoint time itself were delivered before it).
    pub fn next_sample_index(&self) -> u64 {
        self.schedule.sample
    }

    fn next_sample_time(&self) -> f64 {
        if self.schedule.sample < self.n_samples() {
            self.sample_time(self.schedule.sample)
        } else {
            f64::INFINITY
        }
    }

    fn next_thermostat_time(&self) -> f64 {
        match self.params.thermostat {
            Some((_, dt)) => {
                let t = self.schedule.thermostat as f64 * dt;
                if t < self.params.equilibration {
                    t
                } else {
                    f64::INFINITY
                }
            }
            None => f64::INFINITY,
        }
    }

    fn next_checkpoint_time(&self) -> f64 {
        let t = self.schedule.checkpoint as f64 * self.params.checkpoint_interval;
        if t < self.params.t_end() {
            t
        } else {
            f64::INFINITY
        }
    }

    /// Run to the end of production.
    pub fn run(&mut self, obs: &mut dyn Observer) -> Result<(), SimError> {
        self.run_until(self.params.t_end(), obs)
    }

    /// Run until time `t_stop` (`sqrt(D/g)`, clamped to the end of the run). Stopping and
    /// continuing does not change the trajectory.
    pub fn run_until(&mut self, t_stop: f64, obs: &mut dyn Observer) -> Result<(), SimError> {
        let t_stop = t_stop.min(self.params.t_end());
        let want_events = obs.wants_events();
        loop {
            let ts = self.next_sample_time();
            let th = self.next_thermostat_time();
            let tk = self.next_checkpoint_time();
            let tg = ts.min(th).min(tk).min(t_stop);
            if tg < self.core.t {
                // Only possible for a stop time in the past.
                return Ok(());
            }
            while self.core.next_event_time() < tg {
                let info = self.core.step();
                if info.t.to_bits() == self.stall.0.to_bits() {
                    self.stall.1 += 1;
                    if self.stall.1 >= STALL_EVENTS {
                        return Err(SimError::Stalled {
                            t: info.t,
                            events: self.stall.1,
                            kind: format!("{:?}", info.kind),
                            disk: i64::from(self.core.ids[info.i]),
                        });
                    }
                } else {
                    self.stall = (info.t, 1);
                }
                if want_events {
                    let mut info = info;
                    info.i = self.core.ids[info.i] as usize;
                    info.j = info.j.map(|j| self.core.ids[j] as usize);
                    obs.event(self, &info).map_err(SimError::Sink)?;
                }
                if self.core.counters.events & PROGRESS_MASK == 0 {
                    let pr = Progress {
                        t: self.core.t,
                        t_end: self.params.t_end(),
                        events: self.core.counters.events,
                        collisions: self.core.counters.collisions,
                    };
                    obs.progress(&pr).map_err(SimError::Sink)?;
                }
                if self.core.grid.sky_len() > SKY_LIMIT && self.core.grid.nrows < self.grid_rows.1 {
                    self.grow_grid();
                }
            }
            self.core.t = tg;
            if ts <= tg {
                self.emit_sample(ts, obs)?;
                self.schedule.sample += 1;
            }
            if th <= tg {
                self.apply_thermostat();
                self.schedule.thermostat += 1;
            }
            if tk <= tg {
                self.synchronise();
                self.schedule.checkpoint += 1;
                obs.checkpoint(self).map_err(SimError::Sink)?;
            }
            if t_stop <= tg {
                return Ok(());
            }
        }
    }

    /// Grow the grid ([`SKY_LIMIT`]) and synchronise every disk into it.
    fn grow_grid(&mut self) {
        let t = self.core.t;
        let z_max = self.core.disks().map(|d| d.at(t).1).fold(0.0, f64::max);
        let rows = self.core.grid.grown_rows(z_max, self.grid_rows.1);
        match Grid::with_rows(self.params.n, self.params.width, rows) {
            Ok(grid) => {
                self.core.grid = grid;
                self.core.counters.regrids += 1;
                self.synchronise();
            }
            // Cannot happen below the cap; stop trying rather than retry every event.
            Err(_) => self.grid_rows.1 = self.core.grid.nrows,
        }
    }

    fn apply_thermostat(&mut self) {
        let Some((target, _)) = self.params.thermostat else {
            return;
        };
        let t = self.core.t;
        let n = self.params.n as f64;
        for d in self.core.disks_mut() {
            let (x, z, vx, vz) = d.at(t);
            *d = Disk { x, z, vx, vz, t };
        }
        let ke: f64 = self
            .core
            .disks()
            .map(|d| 0.5 * (d.vx * d.vx + d.vz * d.vz))
            .sum();
        if ke > 0.0 {
            let f = (n * target / ke).sqrt();
            for d in self.core.disks_mut() {
                d.vx *= f;
                d.vz *= f;
            }
            if let Some(w) = &mut self.core.omega {
                w.iter_mut().for_each(|w| *w *= f);
            }
        }
        self.synchronise();
    }

    /// Energies at the current time: `(translational kinetic, rotational, potential)`, each
    /// summed over disks (`m g D`).
    pub fn energies(&self) -> (f64, f64, f64) {
        let t = self.core.t;
        let (mut ke, mut pe) = (0.0, 0.0);
        for d in self.core.disks() {
            let (_, z, vx, vz) = d.at(t);
            ke += 0.5 * (vx * vx + vz * vz);
            pe += z;
        }
        let rot = self
            .core
            .omega
            .as_ref()
            .map_or(0.0, |w| w.iter().map(|w| 0.5 * Q_DISK * 0.25 * w * w).sum());
        (ke, rot, pe)
    }

    fn emit_sample(&mut self, t: f64, obs: &mut dyn Observer) -> Result<(), SimError> {
        let (ke, rot, pe) = self.energies();
        let n = self.params.n;
        let phase = if t < self.params.equilibration {
            Phase::Equilibration
        } else {
            Phase::Production
        };
        let index = self.schedule.sample;
        if self.params.record_snapshots {
            let l = self.params.width;
            let periodic = self.core.s.periodic;
            for b in &mut self.buf {
                b.resize(n, 0.0);
            }
            let [bx, bz, bvx, bvz] = &mut self.buf;
            for (d, &id) in self.core.disks().zip(&self.core.ids) {
                let i = id as usize;
                let (x, z, vx, vz) = d.at(t);
                bx[i] = if periodic { fold_periodic(x, l) } else { x };
                bz[i] = z;
                bvx[i] = vx;
                bvz[i] = vz;
            }
            let omega = match (&self.core.omega, self.params.record_omega) {
                (Some(w), true) => {
                    self.buf_omega.clear();
                    let slot = &self.core.slot;
                    self.buf_omega.extend(slot.iter().map(|&k| w[k as usize]));
                    Some(&self.buf_omega[..])
                }
                _ => None,
            };
            let snap = Snapshot {
                t,
                index,
                phase,
                x: bx,
                z: bz,
                vx: bvx,
                vz: bvz,
                omega,
            };
            obs.snapshot(&snap).map_err(SimError::Sink)?;
        }
        let s = Summary {
            t,
            index,
            phase,
            collisions: self.core.counters.collisions,
            events: self.core.counters.events,
            kinetic_energy: ke,
            rotational_energy: rot,
            potential_energy: pe,
            temperature: ke / n as f64,
        };
        obs.summary(&s).map_err(SimError::Sink)
    }

    /// Positions and velocities of all disks at the current time: `(x, z, vx, vz)` each.
    pub fn state_now(&self) -> Vec<(f64, f64, f64, f64)> {
        let c = &self.core;
        c.slot.iter().map(|&k| c.b[k as usize].d.at(c.t)).collect()
    }

    /// Largest overlap `1 - r_ij` (`D`) of disk `i` with its neighbours now (0 if none).
    pub fn overlap_near(&self, i: usize) -> f64 {
        self.core.overlap_near(self.core.slot[i] as usize)
    }

    /// How far (`D`) disk `i` lies outside the cell the engine files it under, now (0 when
    /// inside; a consistency check for tests).
    pub fn cell_error(&self, i: usize) -> f64 {
        self.core.cell_error(self.core.slot[i] as usize)
    }

    #[doc(hidden)]
    pub fn debug_cell(&self, i: usize) -> String {
        let g = &self.core.grid;
        format!(
            "cell {:?} w {} h {} ncols {} nrows {}",
            g.col_row(self.core.b[i].m.cell),
            g.w,
            g.h,
            g.ncols,
            g.nrows
        )
    }

    /// Largest overlap `1 - r_ij` (`D`) of any pair now (0 if none).
    pub fn max_overlap(&self) -> f64 {
        (0..self.params.n)
            .map(|i| self.core.overlap_near(i))
            .fold(0.0, f64::max)
    }

    /// Largest penetration (`D`) of any disk into the floor, the walls or the ceiling now.
    pub fn max_boundary_penetration(&self) -> f64 {
        let s = &self.core.s;
        let mut worst = 0.0f64;
        for d in self.core.disks() {
            let (x, z, _, _) = d.at(self.core.t);
            worst = worst.max(0.5 - z).max(z - s.z_ceil);
            if !s.periodic {
                worst = worst.max(s.x_lo - x).max(x - s.x_hi);
            }
        }
        worst
    }

    /// Heap bytes the engine holds (disks, counters, events, tree, cells, spins, kicks),
    /// excluding the sample output buffers.
    pub fn heap_bytes(&self) -> usize {
        let c = &self.core;
        c.b.capacity() * std::mem::size_of::<Body>()
            + c.t_last.as_ref().map_or(0, |v| v.capacity() * 8)
            + c.omega.as_ref().map_or(0, |w| w.capacity() * 8)
            + c.next_kick.as_ref().map_or(0, |w| w.capacity() * 8)
            + c.tree.bytes()
            + c.grid.bytes()
            + 4 * (c.ids.capacity() + c.slot.capacity())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::observer::NullObserver;

    /// The large-bed prefetch hints change no result: the same bed with and without them
    /// ends in bitwise the same state after the same events.
    #[test]
    fn prefetching_changes_no_result() {
        let text = "seed = 7\n[system]\nn = 20000\nmu = 40\n[boundary]\nsides = \"periodic\"\n\
                    [initial]\nplacement = \"lattice\"\ntemperature = 2.7\n\
                    [run]\nequilibration = 0.0\nproduction = 1.0\nsample_interval = 1.0\n\
                    [record]\nsnapshots = false\n";
        let scene = Scene::from_toml(text).expect("scene");
        let mut with = Engine::new(&scene).expect("engine");
        assert!(with.core.s.prefetch, "N = 20000 is a large bed");
        let mut without = Engine::new(&scene).expect("engine");
        without.core.s.prefetch = false;
        with.run_until(0.5, &mut NullObserver).expect("runs");
        without.run_until(0.5, &mut NullObserver).expect("runs");
        assert!(with.counters().collisions > 100_000);
        assert_eq!(with.counters().events, without.counters().events);
        let bits = |e: &Engine| -> Vec<u64> {
            e.state_now()
                .iter()
                .flat_map(|s| [s.0, s.1, s.2, s.3])
                .map(f64::to_bits)
                .collect()
        };
        assert_eq!(bits(&with), bits(&without));
    }

    /// Last-collision times are kept only when the TC model can act: some restitution
    /// below 1 (which requires `t_c > 0`). A `t_c` on an elastic bed stores nothing.
    #[test]
    fn last_collision_times_only_when_tc_can_act() {
        let scene = |particles: &str, floor: &str| {
            let text = format!(
                "seed = 3\n[system]\nn = 200\nmu = 10\n[boundary]\nsides = \"walls\"\n{floor}\n\
                 [particles]\n{particles}\n[initial]\nplacement = \"lattice\"\ntemperature = 2.0\n\
                 [run]\nequilibration = 0.0\nproduction = 1.0\nsample_interval = 1.0\n"
            );
            Engine::new(&Scene::from_toml(&text).expect("scene")).expect("engine")
        };
        assert!(scene("", "").core.t_last.is_none());
        assert!(scene("tc = 0.01", "").core.t_last.is_none());
        assert!(scene("restitution = 0.9\ntc = 0.01", "")
            .core
            .t_last
            .is_some());
        assert!(scene("tc = 0.01", "floor_restitution = 0.8")
            .core
            .t_last
            .is_some());
        let mut e = scene("restitution = 0.9\ntc = 0.01", "");
        e.run_until(0.5, &mut NullObserver).expect("runs");
        let t = e.core.t;
        let tl = e.core.t_last.as_ref().expect("kept");
        assert!(
            tl.iter().any(|&x| x > 0.0 && x <= t),
            "collision times are recorded"
        );
    }
}
