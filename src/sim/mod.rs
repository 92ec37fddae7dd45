//! # Event-driven molecular dynamics of a vibrated bed of hard disks
//!
//! `N` hard disks (diameter `D`, mass `m`) in a bed of width `L` above a floor, under
//! gravity `g` along `-z`, with periodic sides or walls, an optional ceiling, restitution
//! (normal `eps`, optional tangential `beta` for rough disks), the TC model against
//! inelastic collapse, and optional white-noise driving.
//!
//! Inside the engine everything is reduced: lengths in `D`, masses in `m`, `g = 1`, times
//! in `sqrt(D/g)`, velocities in `sqrt(g D)`, energies and temperatures in `m g D`
//! (`T = (1/2) m <v^2>` in 2D, which is `k_B T`). Disk centres bounce on the floor at
//! `z = 1/2`.
//!
//! - [`scene`]: the TOML scene and its reduced form [`SimParams`];
//! - [`Engine`]: construction, [`Engine::run`], observables, exact [`Checkpoint`]s;
//! - [`observer`]: the [`Observer`] trait through which all output leaves the engine;
//! - [`mod@bench`]: the collisions-per-second benchmark;
//! - internal: `kernels` (free flight, stable roots, collision rules), `body` (a disk's
//!   state and bookkeeping line), `dynamics`
//!   (prediction and processing), `sync` (synchronisation points, self-checks), `tree` (event queue), `grid` (cell lists), `prefetch` (cache hints for large beds),
//!   `init`;
//! - [`streams`]: the generator (rand_xoshiro's xoshiro256++), a seed's independent
//!   streams, and the draws of tests and synthetic data.
//!
//! The engine has no storage or CLI dependencies and never touches files.
//!
//! ## References
//! - B. D. Lubachevsky, J. Comput. Phys. 94, 255 (1991): delayed state update, one event
//!   per particle.
//! - S. Luding, Phys. Rev. E 52, 4442 (1995): EDMD of vibrated granular beds, rough disks.
//! - S. Luding and S. McNamara, Granular Matter 1, 113 (1998): the TC model.
//! - D. R. M. Williams and F. C. MacKintosh, Phys. Rev. E 54, R9 (1996): white-noise driving.

pub mod bench;
mod body;
mod dynamics;
mod engine;
mod grid;
mod init;
pub mod kernels;
pub mod observer;
mod prefetch;
pub mod scene;
mod scene_check;
pub mod streams;
mod sync;
mod tree;

pub use body::{Disk, EventKind};
pub use dynamics::{Counters, EventInfo};
pub use engine::{Checkpoint, Engine, Schedule, SimError, CHECKPOINT_FORMAT};
pub use grid::{GRID_CELLS_PER_DISK, SKY_LIMIT};
pub use observer::{
    NullObserver, Observer, OwnedSnapshot, Phase, Progress, Recorder, SinkError, Snapshot, Summary,
};
pub use scene::{Scene, SceneError, SimParams};
