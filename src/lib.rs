//! # frostbed
//!
//! A bed of hard disks under gravity, its equation of state and density profile,
//! the critical temperature `T_c` and the number of frozen layers.
//!
//! Data flow:
//! - [`eos`]: equation-of-state models `Z(nu)` (Luding's global EOS by default);
//! - [`profile`]: the exact hydrostatic density profile `nu(z)` for a bed of `mu` layers;
//! - [`theory`]: `T_c`, `h0`, `zeta_f(T)` and its slope;
//! - [`sim`]: the event-driven MD engine of the bed (scenes, engine, observer trait, checkpoints, benchmark; no storage or CLI dependencies);
//! - [`store`]: the Parquet dataset (runs catalog, snapshots, stage tables): streaming writes,
//!   validated appends, polars queries;
//! - [`analysis`]: the numerics of the analysis stages (binning, fits, frozen layers, regressions; no storage);
//! - [`report`]: the HTML report of the stage tables with SVG figures (plotters);
//! - [`stages`]: the analysis stages `bin`, `fit`, `frozen`, `regress`, reading and writing store tables;
//! - [`study`]: a pipeline run as a library (`frostbed run`: plan, executors, observers, summary) and the
//!   studies of the whole chain (`frostbed study`): convergence against run time, calibration of the error bars;
//! - [`bench`](mod@bench): the benchmarks of `frostbed bench` (profile solvers, engine, store, catalog,
//!   stages, a pipeline run), returning their figures as tables and structs;
//! - [`pipeline`]: pipeline files (scenes × stage settings) for `frostbed run`;
//! - [`hugepages`]: the binary's global allocator (2 MiB pages for the engine's large arrays);
//! - [`units`]: the one place where SI and reduced units (lengths in `D`, energies in `m g D`) meet;
//! - [`version`]: the crate version and digests of the code, which stored results name.
//!
//! The physics core (`eos`, `profile`, `theory`, `sim`) and `analysis` have no storage or CLI dependencies.
//!
//! ## References
//! - A. E. Koser and P. V. Quinn, arXiv:1011.5213; Physica A 674, 130637 (2025).
//! - S. Luding, Phys. Rev. E 63, 042201 (2001).

pub mod analysis;
pub mod bench;
pub mod eos;
pub mod hugepages;
pub mod pipeline;
pub mod profile;
pub mod report;
pub mod sim;
pub mod stages;
pub mod store;
pub mod study;
pub mod table;
pub mod theory;
pub mod units;
pub mod version;
