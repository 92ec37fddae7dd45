//! # Analysis numerics (no storage, no CLI)
//!
//! Pure numerical cores of the analysis stages in [`crate::stages`]:
//! - [`binning`]: density profiles and kinetic temperatures from disk heights, with
//!   block-averaged standard errors, and exact disk-slice areas;
//! - [`mod@fit`]: the temperature (and optionally base height) of a measured, binned density
//!   profile, by Nelder–Mead on the weighted `χ²` of the exact bin-averaged EOS profile,
//!   with lmfit-style errors and statistics;
//! - [`objective`]: that fit's `χ²` in transformed parameters, finite everywhere;
//! - [`mod@report`]: an lmfit-style text report of a fit;
//! - [`frozen`]: frozen layers by mobility (cage test) and by density;
//! - [`jackknife`]: the jackknife over time blocks, the blocking check of a fit's error;
//! - [`ols`]: straight-line least squares with standard errors (frozen layers against T);
//! - [`convergence`]: bias, scatter and RMS of repeated runs, and the run length for a
//!   target error (error against run time).
//!
//! Units as everywhere in frostbed: lengths in `D`, temperatures in `m g D`.
//!
//! ## References
//! - J. A. Nelder and R. Mead, Comput. J. 7, 308 (1965).
//! - M. Newville et al., LMFIT: Non-Linear Least-Squares Minimization and Curve-Fitting
//!   for Python, doi:10.5281/zenodo.11813.
//! - H. Flyvbjerg and H. G. Petersen, J. Chem. Phys. 91, 461 (1989).
//! - S. Luding, Phys. Rev. E 63, 042201 (2001).

pub mod binning;
pub mod convergence;
pub mod covariance;
pub mod field_fit;
pub mod field_linear;
pub mod fit;
pub mod frozen;
pub mod jackknife;
pub mod model_check;
pub mod objective;
pub mod ols;
pub mod report;
pub mod spec;

pub use fit::{fit, BinnedProfile, FitError, FitOptions, FitResult, ModelSpec, Z0Fit};
pub use report::report;
