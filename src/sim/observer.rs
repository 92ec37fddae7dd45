//! The observer (sink) interface through which the engine reports, and two simple
//! observers.
//!
//! The engine never touches files: storage, progress bars and tests implement
//! [`Observer`]. Every method has a do-nothing default. Observing never changes the
//! trajectory: snapshots are computed from each disk's stored state by free flight to the
//! sample time, without writing anything back.
//!
//! Units: times `sqrt(D/g)`, lengths `D`, velocities `sqrt(g D)`, spins `sqrt(g/D)`,
//! energies and temperatures `m g D`.

use super::dynamics::EventInfo;
use super::Engine;

/// Error type an observer may return to stop the run (e.g. an I/O failure in a store).
pub type SinkError = Box<dyn std::error::Error + Send + Sync>;

/// Run phase.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Phase {
    /// Before `equilibration` time has elapsed (thermostat may be on).
    Equilibration,
    /// Production.
    Production,
}

/// Per-disk state at a sample time. Disk `id` is the index into each slice.
#[derive(Debug, Clone, Copy)]
pub struct Snapshot<'a> {
    /// Sample time (`sqrt(D/g)`).
    pub t: f64,
    /// Index of this sample (0, 1, ...; counts samples of the whole run).
    pub index: u64,
    /// Phase of the run.
    pub phase: Phase,
    /// Horizontal positions (`D`), in `[0, L)` for periodic sides.
    pub x: &'a [f64],
    /// Heights of the centres above the floor (`D`).
    pub z: &'a [f64],
    /// Horizontal velocities (`sqrt(g D)`).
    pub vx: &'a [f64],
    /// Vertical velocities (`sqrt(g D)`).
    pub vz: &'a [f64],
    /// Spins (`sqrt(g/D)`), counter-clockwise in the `(x, z)` plane; only for rough disks
    /// whose scene records them.
    pub omega: Option<&'a [f64]>,
}

/// Per-sample summary.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Summary {
    /// Sample time (`sqrt(D/g)`).
    pub t: f64,
    /// Index of this sample.
    pub index: u64,
    /// Phase of the run.
    pub phase: Phase,
    /// Disk–disk collisions so far.
    pub collisions: u64,
    /// All processed events so far (collisions, bounces, cell crossings, kicks, stale).
    pub events: u64,
    /// Translational kinetic energy `sum m v^2 / 2` (`m g D`).
    pub kinetic_energy: f64,
    /// Rotational kinetic energy `sum I w^2 / 2` (`m g D`; 0 for smooth disks).
    pub rotational_energy: f64,
    /// Potential energy `sum m g z` of the centres (`m g D`).
    pub potential_energy: f64,
    /// Kinetic temperature `T = (1/2) m <v^2>` (translational, 2D; `m g D`).
    pub temperature: f64,
}

/// Progress report, delivered every 2^18 events (about 0.1 s of engine time).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Progress {
    /// Simulated time (`sqrt(D/g)`).
    pub t: f64,
    /// End time of the run (`sqrt(D/g)`).
    pub t_end: f64,
    /// Events so far.
    pub events: u64,
    /// Disk–disk collisions so far.
    pub collisions: u64,
}

/// Receives the engine's output. All methods default to doing nothing.
pub trait Observer {
    /// A snapshot at a sample time (only if the scene records snapshots).
    fn snapshot(&mut self, _s: &Snapshot<'_>) -> Result<(), SinkError> {
        Ok(())
    }
    /// The summary at a sample time (always delivered).
    fn summary(&mut self, _s: &Summary) -> Result<(), SinkError> {
        Ok(())
    }
    /// Progress, every 2^18 events.
    fn progress(&mut self, _p: &Progress) -> Result<(), SinkError> {
        Ok(())
    }
    /// Called at every checkpoint time, right after the engine synchronised; call
    /// [`Engine::checkpoint`] here to save an exact restart point.
    fn checkpoint(&mut self, _engine: &Engine) -> Result<(), SinkError> {
        Ok(())
    }
    /// Return true to receive [`Observer::event`] after every event (testing; slow).
    fn wants_events(&self) -> bool {
        false
    }
    /// Called after every processed event if [`Observer::wants_events`].
    fn event(&mut self, _engine: &Engine, _info: &EventInfo) -> Result<(), SinkError> {
        Ok(())
    }
}

/// An observer that ignores everything.
#[derive(Debug, Clone, Copy, Default)]
pub struct NullObserver;

impl Observer for NullObserver {}

/// A snapshot with owned data.
#[derive(Debug, Clone, PartialEq)]
pub struct OwnedSnapshot {
    /// Sample time (`sqrt(D/g)`).
    pub t: f64,
    /// Sample index.
    pub index: u64,
    /// Horizontal positions (`D`).
    pub x: Vec<f64>,
    /// Heights (`D`).
    pub z: Vec<f64>,
    /// Horizontal velocities (`sqrt(g D)`).
    pub vx: Vec<f64>,
    /// Vertical velocities (`sqrt(g D)`).
    pub vz: Vec<f64>,
    /// Spins (`sqrt(g/D)`).
    pub omega: Option<Vec<f64>>,
}

/// Keeps every snapshot and summary in memory (tests and small analyses; memory grows
/// with the number of samples).
#[derive(Debug, Clone, Default)]
pub struct Recorder {
    /// Snapshots, in order.
    pub snapshots: Vec<OwnedSnapshot>,
    /// Summaries, in order.
    pub summaries: Vec<Summary>,
}

impl Observer for Recorder {
    fn snapshot(&mut self, s: &Snapshot<'_>) -> Result<(), SinkError> {
        self.snapshots.push(OwnedSnapshot {
            t: s.t,
            index: s.index,
            x: s.x.to_vec(),
            z: s.z.to_vec(),
            vx: s.vx.to_vec(),
            vz: s.vz.to_vec(),
            omega: s.omega.map(<[f64]>::to_vec),
        });
        Ok(())
    }
    fn summary(&mut self, s: &Summary) -> Result<(), SinkError> {
        self.summaries.push(*s);
        Ok(())
    }
}
