//! # Inputs, options, errors and result of a profile fit
//!
//! [`BinnedProfile`] (the data in the fit window), [`ModelSpec`] (EOS, mass, base and
//! whether `z0` is free), [`FitOptions`], the input errors [`FitError`] and the
//! [`FitResult`]; see [`mod@super::fit`] for the method.
//!
//! Units: `T*` in `m g D`, heights in `D`, `nu` dimensionless, `mu` in layers.
//!
//! ## References
//! - M. Newville et al., LMFIT (doi:10.5281/zenodo.11813): the result's statistics.

use super::fit::COST_TARGET_ERROR;
use super::objective::{T_MAX, T_MIN};
use crate::eos::{Eos, Model};

/// A binned profile restricted to the fit window.
#[derive(Debug, Clone, Copy)]
pub struct BinnedProfile<'a> {
    /// Contiguous bin edges, `n + 1` strictly increasing heights (D).
    pub edges: &'a [f64],
    /// Measured bin means of the area fraction `nu` (`n`, dimensionless).
    pub nu: &'a [f64],
    /// Standard errors of `nu` (`n`, finite and > 0).
    pub nu_err: &'a [f64],
}

/// Whether the base height `z0` of the model profile is fitted.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum Z0Fit {
    /// `z0 = z_base`.
    #[default]
    Fixed,
    /// `z0` free within `[max(0, z_base - range), z_base + range]` (range in D, > 0).
    Free { range: f64 },
}

/// The model: EOS, mass and base of the profile.
#[derive(Debug, Clone, Copy)]
pub struct ModelSpec<'e> {
    /// The equation of state (any model).
    pub eos: &'e Eos,
    /// Mass carried by the model profile, in layers (`∫ nu dz = (pi/4) mu`), > 0.
    pub mu: f64,
    /// Base height of the model profile (D, >= 0): `z0` when fixed, the centre of its range when free.
    pub z_base: f64,
    /// Whether `z0` is fitted.
    pub z0: Z0Fit,
    /// Initial guess of `T*` (m g D): the centre of the scan; `None` takes the data's mean height above `z_base`.
    pub t_init: Option<f64>,
}

impl<'e> ModelSpec<'e> {
    /// `mu` layers on a base at `z_base` (D), `z0` fixed, no initial guess.
    pub fn new(eos: &'e Eos, mu: f64, z_base: f64) -> Self {
        Self {
            eos,
            mu,
            z_base,
            z0: Z0Fit::Fixed,
            t_init: None,
        }
    }

    /// Fit `z0` within `z_base ± range` (D).
    pub fn with_free_z0(mut self, range: f64) -> Self {
        self.z0 = Z0Fit::Free { range };
        self
    }

    /// Centre the scan on `t` (m g D).
    pub fn with_t_init(mut self, t: f64) -> Self {
        self.t_init = Some(t);
        self
    }
}

/// Optimiser settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FitOptions {
    /// Maximum Nelder–Mead iterations, summed over restarts (default 1000).
    pub max_iters: u64,
    /// Nelder–Mead stops when the sample standard deviation of the simplex's `χ²` values
    /// is below this (default 1e-9, i.e. vertices within ~3e-5 standard errors of the minimum).
    /// A run that ends on its iteration cap instead is checked all the same.
    pub sd_tolerance: f64,
    /// Converged when the Gauss–Newton step predicts a further `χ²` decrease below this
    /// times `max(1, χ²/dof)` (default 1e-6: the parameters are within 1e-3 of their
    /// reported, scaled standard errors of the minimum).
    pub chi2_tolerance: f64,
    /// Nelder–Mead restarts allowed when the check fails or a run of 80 iterations ends
    /// unconverged (default 3).
    pub max_restarts: u32,
    /// Target error of the cost's profile solves (default [`COST_TARGET_ERROR`]).
    pub target_error: f64,
    /// Lower end of the `T*` scan, as a factor on the guess (default 1e-4).
    pub scan_low: f64,
    /// Upper end of the `T*` scan, as a factor on the guess (default 1e2).
    pub scan_high: f64,
    /// Geometrically spaced scan points (default 21, a factor 2 apart; >= 3).
    pub scan_points: usize,
}

impl Default for FitOptions {
    fn default() -> Self {
        Self {
            max_iters: 1000,
            sd_tolerance: 1e-9,
            chi2_tolerance: 1e-6,
            max_restarts: 3,
            target_error: COST_TARGET_ERROR,
            scan_low: 1e-4,
            scan_high: 1e2,
            scan_points: 21,
        }
    }
}

/// Invalid input to a fit.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum FitError {
    /// Array lengths do not match (`edges` must have one more entry than `nu` and `nu_err`).
    #[error("{what} has {got} entries, expected {expected}")]
    LengthMismatch {
        what: &'static str,
        expected: usize,
        got: usize,
    },
    /// Not enough bins for the free parameters.
    #[error("{n} bins cannot constrain {k} free parameters (need at least {})", k + 1)]
    TooFewPoints { n: usize, k: usize },
    /// Bin edges not finite or not strictly increasing.
    #[error(
        "bin edges must be finite and strictly increasing: edges[{index}] = {value} follows {prev}"
    )]
    BadEdges { index: usize, value: f64, prev: f64 },
    /// A measured bin mean is not finite.
    #[error("nu[{index}] = {value}: bin means must be finite")]
    BadValue { index: usize, value: f64 },
    /// A standard error is zero, negative or not finite.
    #[error("nu_err[{index}] = {value}: {reason}")]
    BadUncertainty {
        index: usize,
        value: f64,
        reason: &'static str,
    },
    /// A model parameter out of range (`mu`, `z_base`, `z0 range`, `t_init`).
    #[error("{name} = {value}: {reason}")]
    BadSpec {
        name: &'static str,
        value: f64,
        reason: &'static str,
    },
    /// An optimiser option out of range.
    #[error("fit option {name} = {value}: {reason}")]
    BadOption {
        name: &'static str,
        value: f64,
        reason: &'static str,
    },
    /// argmin reported an error (should not happen with validated options).
    #[error("Nelder-Mead failed: {0}")]
    Optimizer(String),
}

/// The result of one fit. Not converging is reported here, not as an error.
#[derive(Debug, Clone, PartialEq)]
pub struct FitResult {
    /// The EOS model of the fit.
    pub eos_model: Model,
    /// Mass of the model profile (layers).
    pub mu: f64,
    /// Base height of the model (D).
    pub z_base: f64,
    /// Bounds of `z0` (D) when free.
    pub z0_bounds: Option<(f64, f64)>,
    /// Best-fit reduced temperature `T*` (m g D).
    pub temperature: f64,
    /// Standard error of `T*` (m g D), scaled by the reduced `χ²`; `None` if it could not be estimated.
    pub temperature_err: Option<f64>,
    /// Base height `z0` (D): best fit when free, `z_base` when fixed.
    pub z0: f64,
    /// Standard error of `z0` (D); `None` when fixed or not estimated.
    pub z0_err: Option<f64>,
    /// Correlation of `T*` and `z0` (dimensionless, in [-1, 1]); `None` when `z0` is fixed or not estimated.
    pub correlation: Option<f64>,
    /// `χ²` of the accurate model at the best fit (dimensionless).
    pub chi_square: f64,
    /// `χ² / max(1, n - k)`.
    pub reduced_chi_square: f64,
    /// Number of bins `n`.
    pub n_points: usize,
    /// Number of free parameters `k` (1 or 2).
    pub n_free: usize,
    /// Model evaluations (profile solves): scan, simplex, Jacobian and final model.
    pub n_evals: u64,
    /// Nelder–Mead iterations, summed over restarts.
    pub iterations: u64,
    /// Nelder–Mead restarts after a failed check.
    pub restarts: u32,
    /// Whether Nelder–Mead converged and the Gauss–Newton check passed.
    pub converged: bool,
    /// argmin's termination status, with the check's verdict.
    pub status: String,
    /// Wall time of the fit (s).
    pub wall_time: f64,
    /// Akaike information criterion `n ln(χ²/n) + 2k` (lmfit's definition).
    pub aic: f64,
    /// Bayesian information criterion `n ln(χ²/n) + ln(n) k`.
    pub bic: f64,
    /// Centre of the scan: the user's guess or the data's mean height (m g D).
    pub t_guess: f64,
    /// Nelder–Mead's starting `T*`, from the scan (m g D).
    pub t_init: f64,
    /// Nelder–Mead's starting `z0` (D).
    pub z0_init: f64,
    /// Best-fit model bin means (dimensionless, `n`; empty if no valid model was found).
    pub model: Vec<f64>,
}

fn spec_err(name: &'static str, value: f64, reason: &'static str) -> FitError {
    FitError::BadSpec {
        name,
        value,
        reason,
    }
}

fn opt_err(name: &'static str, value: f64, reason: &'static str) -> FitError {
    FitError::BadOption {
        name,
        value,
        reason,
    }
}

pub(crate) fn validate(
    data: &BinnedProfile,
    spec: &ModelSpec,
    opts: &FitOptions,
) -> Result<(), FitError> {
    let n = data.nu.len();
    if data.nu_err.len() != n {
        return Err(FitError::LengthMismatch {
            what: "nu_err",
            expected: n,
            got: data.nu_err.len(),
        });
    }
    if data.edges.len() != n + 1 {
        return Err(FitError::LengthMismatch {
            what: "edges",
            expected: n + 1,
            got: data.edges.len(),
        });
    }
    let k = if matches!(spec.z0, Z0Fit::Free { .. }) {
        2
    } else {
        1
    };
    if n <= k {
        return Err(FitError::TooFewPoints { n, k });
    }
    for (i, w) in data.edges.windows(2).enumerate() {
        if !(w[0].is_finite() && w[1].is_finite() && w[1] > w[0]) {
            return Err(FitError::BadEdges {
                index: i + 1,
                value: w[1],
                prev: w[0],
            });
        }
    }
    if let Some((i, &v)) = data.nu.iter().enumerate().find(|(_, v)| !v.is_finite()) {
        return Err(FitError::BadValue { index: i, value: v });
    }
    for (i, &e) in data.nu_err.iter().enumerate() {
        let reason = if e.is_nan() {
            "is NaN"
        } else if e.is_infinite() {
            "is infinite"
        } else if e < 0.0 {
            "is negative"
        } else if e.classify() == std::num::FpCategory::Zero {
            "is zero"
        } else if !e.is_normal() {
            "is subnormal (its weight would overflow)"
        } else {
            continue;
        };
        return Err(FitError::BadUncertainty {
            index: i,
            value: e,
            reason,
        });
    }
    if !(spec.mu.is_finite() && spec.mu > 0.0) {
        return Err(spec_err("mu", spec.mu, "must be finite and > 0 (layers)"));
    }
    if !(spec.z_base.is_finite() && spec.z_base >= 0.0) {
        return Err(spec_err(
            "z_base",
            spec.z_base,
            "must be finite and >= 0 (D)",
        ));
    }
    if let Z0Fit::Free { range } = spec.z0 {
        if !(range.is_finite() && range > 0.0) {
            return Err(spec_err("z0 range", range, "must be finite and > 0 (D)"));
        }
    }
    if let Some(t) = spec.t_init {
        if !(t.is_finite() && (T_MIN..=T_MAX).contains(&t)) {
            return Err(spec_err("t_init", t, "must be in [1e-8, 1e8] (m g D)"));
        }
    }
    if opts.max_iters == 0 {
        return Err(opt_err("max_iters", 0.0, "must be >= 1"));
    }
    for (name, v) in [
        ("sd_tolerance", opts.sd_tolerance),
        ("chi2_tolerance", opts.chi2_tolerance),
        ("target_error", opts.target_error),
    ] {
        if !(v.is_finite() && v > 0.0) {
            return Err(opt_err(name, v, "must be finite and > 0"));
        }
    }
    if !(opts.scan_low.is_finite()
        && opts.scan_high.is_finite()
        && opts.scan_low > 0.0
        && opts.scan_high > opts.scan_low)
    {
        return Err(opt_err(
            "scan_low",
            opts.scan_low,
            "need 0 < scan_low < scan_high, both finite",
        ));
    }
    if opts.scan_points < 3 {
        return Err(opt_err(
            "scan_points",
            opts.scan_points as f64,
            "must be >= 3",
        ));
    }
    Ok(())
}
