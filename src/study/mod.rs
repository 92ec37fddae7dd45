//! # Studies: the accuracy of the whole chain, simulation to fit
//!
//! What `frostbed study` runs, as library functions that return their results as values
//! ([`crate::table::Table`] and small structs) and report their progress through a
//! callback; the command line only parses its flags and prints.
//!
//! - [`convergence`]: the error of the fitted temperature against simulated time and
//!   wall time, from repeated seeds of an elastic scene;
//! - [`calibration`]: whether `fit`'s error bars match their scatter, on particle-level
//!   synthetic runs of known temperature ([`crate::stages::calibration`]).

pub mod calibration;
pub mod convergence;
