//! # The EOS in a fitted linear temperature field (`luding-tz-linear`)
//!
//! The parametric counterpart of [`super::field_fit`]: instead of the measured `t_kin_bin`,
//! the field is `T(z) = t0 + slope (z - z_base)` with **both parameters fitted** to the
//! window's bin means. The model is the profile of the measured mass `mu_w` above the
//! window's base `z_base` in that field ([`crate::profile::field::FieldProfile`], which solves
//! `d(nu Z(nu) T(z))/dz = -nu` exactly), bin-averaged over the window's bins; the cost is
//! the weighted `χ² = Σ ((nu_i - m_i)/err_i)²` with the bins' errors.
//!
//! ## Method
//! 1. **Start**: the isothermal fit of the same window ([`super::fit()`]: its scan over
//!    `T` and Nelder–Mead), at `slope = 0`.
//! 2. **Nelder–Mead** (argmin) in the transformed parameters `x = (ln t0, s)` with
//!    `s = slope H / t0` (`H` the window's height): `t0 > 0` for every `x`, and `s` is the
//!    relative rise of the field over the window, so both parameters are of order one. A
//!    field that does not stay positive up to the profile's top (where the mass above falls
//!    to [`crate::profile::MASS_CUTOFF`]) has no profile: its cost is a penalty above any
//!    attainable `χ²`, growing with `-s`, so the simplex is pushed back.
//! 3. **Gauss–Newton polish and check**: with `J = ∂m/∂(t0, slope)` (central differences),
//!    `A = Jᵀ W J`, the step `δ = A⁻¹ Jᵀ W r` is taken while it lowers `χ²`; the fit is
//!    converged when the `χ²` still to gain, `gᵀ A⁻¹ g`, is below `chi2_tolerance` times
//!    `max(1, χ²/dof)` (the criterion of [`super::fit()`]).
//!
//! Given a start (the full fit, for a jackknife leave-out), step 3 alone is tried first: so
//! close to the minimum Gauss–Newton converges in two or three steps (about 15 profile
//! solves, against about 100 for the simplex); steps 1–2 follow only if it does not.
//!
//! The errors are not computed here: the stage ([`crate::stages::fit_field`]) takes them from
//! the jackknife over time blocks, checked on particle-level synthetic data
//! (docs/driven-beds.md, "Calibration": not yet calibrated).
//!
//! Units: heights in `D`, `t0` in `m g D`, `slope` in `m g D` per `D`, `nu` dimensionless,
//! `mu` in layers.
//!
//! ## References
//! - J. A. Nelder and R. Mead, Comput. J. 7, 308 (1965).
//! - W. H. Press et al., *Numerical Recipes*, 3rd ed., §15.5 (Gauss–Newton normal equations).
//! - S. Luding, Phys. Rev. E 63, 042201 (2001): the global EOS.

use std::cell::Cell;
use std::time::Instant;

use argmin::core::{CostFunction, Executor, State, TerminationReason};
use argmin::solver::neldermead::NelderMead;

use super::field_fit::FieldFitError;
use super::fit::{fit, fit_statistics, BinnedProfile, FitOptions, ModelSpec};
use crate::eos::Eos;
use crate::profile::field::{FieldProfile, TemperatureField};

/// Cost of a field with no profile (above any attainable `χ²`).
const PENALTY: f64 = 1e200;
/// Relative step of the central differences in `t0` and in `slope` (the latter relative to
/// `t0 / H`).
const H_REL: f64 = 1e-5;
/// Gauss–Newton polishing steps at most.
const MAX_POLISH: usize = 8;
/// Initial simplex steps in `ln t0` and in `s`.
const STEPS: [f64; 2] = [0.05, 0.1];

/// A fit of `(t0, slope)`.
#[derive(Debug, Clone, PartialEq)]
pub struct LinearFieldFit {
    /// Temperature at the window's base (`m g D`).
    pub t0: f64,
    /// `dT/dz` (`m g D` per `D`).
    pub slope: f64,
    /// Weighted `χ²` with the bins' errors (dimensionless).
    pub chi2: f64,
    /// `χ²/(n − 2)`, AIC and BIC (lmfit's definitions).
    pub redchi: f64,
    /// Akaike information criterion (dimensionless).
    pub aic: f64,
    /// Bayesian information criterion (dimensionless).
    pub bic: f64,
    /// Model bin means over the window (dimensionless).
    pub model: Vec<f64>,
    /// Bins fitted.
    pub n_points: usize,
    /// Profile solves.
    pub n_evals: u64,
    /// Nelder–Mead iterations.
    pub iterations: u64,
    /// Whether the Gauss–Newton check passed.
    pub converged: bool,
    /// How the fit ended.
    pub status: String,
    /// The isothermal start (`m g D`).
    pub t_start: f64,
    /// The model's floor density at the base (dimensionless).
    pub nu0: f64,
    /// Wall time (s).
    pub wall_time: f64,
}

/// The data and model of one fit.
#[derive(Clone, Copy)]
struct Problem<'a> {
    eos: &'a Eos,
    data: &'a BinnedProfile<'a>,
    mu: f64,
    z_base: f64,
    /// Window height `H` (`D`).
    height: f64,
    evals: &'a Cell<u64>,
}

impl Problem<'_> {
    /// `(t0, slope)` of the internal parameters.
    fn external(&self, x: &[f64]) -> (f64, f64) {
        let t0 = x[0].exp();
        (t0, x[1] * t0 / self.height)
    }

    /// The model bin means of `(t0, slope)`, with its floor density; `None` without a profile.
    fn model(&self, t0: f64, slope: f64) -> Option<(Vec<f64>, f64)> {
        self.evals.set(self.evals.get() + 1);
        let field = TemperatureField::Linear { t0, slope };
        let p = FieldProfile::new(self.eos, self.mu, field, self.z_base).ok()?;
        let mut m = Vec::with_capacity(self.data.nu.len());
        p.bin_means(self.data.edges, &mut m);
        m.iter().all(|v| v.is_finite()).then(|| (m, p.nu0()))
    }

    fn chi2(&self, m: &[f64]) -> f64 {
        let d = self.data;
        (0..m.len())
            .map(|i| ((d.nu[i] - m[i]) / d.nu_err[i]).powi(2))
            .sum()
    }

    fn cost_of(&self, x: &[f64]) -> f64 {
        let (t0, slope) = self.external(x);
        if !(t0.is_finite() && t0 > 0.0 && slope.is_finite()) {
            return PENALTY * (1.0 + x[0].abs() + x[1].abs());
        }
        match self.model(t0, slope) {
            Some((m, _)) => self.chi2(&m).min(PENALTY),
            None => PENALTY * (1.0 + (-x[1]).max(0.0)),
        }
    }

    /// `J` (`n × 2`, columns `∂m/∂t0`, `∂m/∂slope`) at `(t0, slope)` by central differences.
    fn jacobian(&self, t0: f64, slope: f64) -> Option<[Vec<f64>; 2]> {
        let ht = H_REL * t0;
        let hs = H_REL * t0 / self.height;
        let col = |a: (f64, f64), b: (f64, f64), h: f64| -> Option<Vec<f64>> {
            let (ma, _) = self.model(a.0, a.1)?;
            let (mb, _) = self.model(b.0, b.1)?;
            Some(
                ma.iter()
                    .zip(&mb)
                    .map(|(x, y)| (x - y) / (2.0 * h))
                    .collect(),
            )
        };
        Some([
            col((t0 + ht, slope), (t0 - ht, slope), ht)?,
            col((t0, slope + hs), (t0, slope - hs), hs)?,
        ])
    }

    /// The Gauss–Newton step `(δt0, δslope)` and the `χ²` it predicts to gain.
    fn gauss_newton(&self, t0: f64, slope: f64, m: &[f64]) -> Option<([f64; 2], f64)> {
        let j = self.jacobian(t0, slope)?;
        let d = self.data;
        let (mut a, mut g) = ([0.0; 3], [0.0; 2]);
        for i in 0..m.len() {
            let w = 1.0 / (d.nu_err[i] * d.nu_err[i]);
            let r = d.nu[i] - m[i];
            a[0] += w * j[0][i] * j[0][i];
            a[1] += w * j[0][i] * j[1][i];
            a[2] += w * j[1][i] * j[1][i];
            g[0] += w * j[0][i] * r;
            g[1] += w * j[1][i] * r;
        }
        let det = a[0] * a[2] - a[1] * a[1];
        if !(det > 0.0 && det.is_finite()) {
            return None;
        }
        let step = [
            (a[2] * g[0] - a[1] * g[1]) / det,
            (a[0] * g[1] - a[1] * g[0]) / det,
        ];
        Some((step, step[0] * g[0] + step[1] * g[1]))
    }
}

impl CostFunction for Problem<'_> {
    type Param = Vec<f64>;
    type Output = f64;

    fn cost(&self, x: &Self::Param) -> Result<f64, argmin::core::Error> {
        Ok(self.cost_of(x))
    }
}

fn input(what: impl Into<String>, reason: impl Into<String>) -> FieldFitError {
    FieldFitError::Input {
        what: what.into(),
        reason: reason.into(),
    }
}

/// Fit `T(z) = t0 + slope (z - z_base)` to the window `data` (its edges in `D`, starting at
/// `z_base` or above it), the model carrying `mu` layers (`> 0`) above `z_base` (`D`,
/// `>= 0`). `start`: `(t0, slope)` to start from (e.g. the full fit, for a jackknife
/// leave-out), else the isothermal fit. `opts`: Nelder–Mead's `max_iters`, `sd_tolerance`
/// and `chi2_tolerance`. Errors name the input; a fit that does not converge is returned
/// with `converged = false` and its status.
pub fn fit_linear_field(
    eos: &Eos,
    data: &BinnedProfile,
    mu: f64,
    z_base: f64,
    start: Option<(f64, f64)>,
    opts: &FitOptions,
) -> Result<LinearFieldFit, FieldFitError> {
    let clock = Instant::now();
    let n = data.nu.len();
    if n < 3 || data.edges.len() != n + 1 || data.nu_err.len() != n {
        return Err(input(
            "window",
            format!(
                "{} edges, {n} bins and {} errors: need n + 1 edges, n errors and n >= 3 bins \
                 for two parameters",
                data.edges.len(),
                data.nu_err.len()
            ),
        ));
    }
    if let Some(i) = (0..n).find(|&i| !(data.nu_err[i].is_finite() && data.nu_err[i] > 0.0)) {
        return Err(input(
            format!("nu_err[{i}]"),
            format!("{}: must be finite and > 0", data.nu_err[i]),
        ));
    }
    if let Some(i) = (0..n).find(|&i| !data.nu[i].is_finite()) {
        return Err(input(format!("nu[{i}]"), "must be finite"));
    }
    if let Some(i) = (1..=n).find(|&i| {
        data.edges[i].partial_cmp(&data.edges[i - 1]) != Some(std::cmp::Ordering::Greater)
    }) {
        return Err(input(
            format!("edges[{i}]"),
            "the edges must be finite and increasing",
        ));
    }
    if !(mu.is_finite() && mu > 0.0) {
        return Err(input(
            "mu_window",
            format!("{mu}: must be finite and > 0 (layers)"),
        ));
    }
    if !(z_base.is_finite() && z_base >= 0.0 && z_base <= data.edges[0] + 1e-12) {
        return Err(input(
            "z_base",
            format!(
                "{z_base}: must be finite, >= 0 and at or below the window's first edge {}",
                data.edges[0]
            ),
        ));
    }
    if let Some((t, s)) = start {
        if !(t.is_finite() && t > 0.0 && s.is_finite()) {
            return Err(input(
                "start",
                format!("({t}, {s}): t0 must be > 0, the slope finite"),
            ));
        }
    }
    let height = data.edges[n] - z_base;
    let evals = Cell::new(0);
    let prob = Problem {
        eos,
        data,
        mu,
        z_base,
        height,
        evals: &evals,
    };
    let dof = (n - 2).max(1) as f64;
    let finish = |p: Polished, iterations: u64, reason: String, nm_ok: bool, t_start: f64| {
        let converged = p.gain.is_some_and(|g| g <= p.tol);
        let status = match p.gain {
            Some(g) if g <= p.tol => reason,
            Some(g) => format!(
                "{reason}; Gauss-Newton check failed: predicted chi-square decrease {g:.3e} > {:.1e}",
                p.tol
            ),
            None => format!("{reason}; Jacobian singular, check not possible"),
        };
        let status = if nm_ok || converged {
            status
        } else {
            format!("{status} (Nelder-Mead did not converge)")
        };
        let (redchi, aic, bic) = fit_statistics(p.chi2, n, 2);
        LinearFieldFit {
            t0: p.t0,
            slope: p.slope,
            chi2: p.chi2,
            redchi,
            aic,
            bic,
            model: p.model,
            n_points: n,
            n_evals: evals.get(),
            iterations,
            converged,
            status,
            t_start,
            nu0: p.nu0,
            wall_time: clock.elapsed().as_secs_f64(),
        }
    };
    // From a given start (a jackknife leave-out starts at the full fit): Gauss–Newton
    // alone, which converges in a few steps from so close; Nelder–Mead if it does not.
    if let Some((t, s)) = start {
        if let Some(p) = polish(&prob, t, s, opts.chi2_tolerance, dof) {
            if p.gain.is_some_and(|g| g <= p.tol) {
                return Ok(finish(p, 0, "Gauss-Newton from the start".into(), true, t));
            }
        }
    }
    let (t_start, s_start, steps) = match start {
        Some((t, s)) => (t, s, [0.2 * STEPS[0], 0.2 * STEPS[1]]),
        None => {
            let iso = fit(data, &ModelSpec::new(eos, mu, z_base), opts)
                .map_err(|e| input("window", format!("the isothermal start: {e}")))?;
            (iso.temperature, 0.0, STEPS)
        }
    };
    let x0 = vec![t_start.ln(), s_start * height / t_start];
    let mut simplex = vec![x0.clone()];
    for (i, h) in steps.iter().enumerate() {
        let mut v = x0.clone();
        v[i] += h;
        simplex.push(v);
    }
    let solver = NelderMead::new(simplex)
        .with_sd_tolerance(opts.sd_tolerance)
        .map_err(|e| input("options", e.to_string()))?;
    let res = Executor::new(prob, solver)
        .configure(|s| s.max_iters(opts.max_iters))
        .run()
        .map_err(|e| input("options", e.to_string()))?;
    let state = res.state();
    let iterations = state.get_iter();
    let reason = state
        .get_termination_reason()
        .map_or("not terminated", |r| r.text())
        .to_string();
    let nm_ok = state.get_termination_reason() == Some(&TerminationReason::SolverConverged);
    let x = state.get_best_param().cloned().unwrap_or(x0);
    let (t0, slope) = prob.external(&x);
    let Some(p) = polish(&prob, t0, slope, opts.chi2_tolerance, dof) else {
        return Err(input(
            "window",
            format!("no linear field with a profile fits it (best t0 = {t0:e}, slope = {slope:e}; {reason})"),
        ));
    };
    Ok(finish(p, iterations, reason, nm_ok, t_start))
}

/// A fit after the Gauss–Newton polish: its parameters, `χ²`, model, floor density, the
/// `χ²` still to gain (`None`: singular Jacobian) and the tolerance it is held to.
struct Polished {
    t0: f64,
    slope: f64,
    chi2: f64,
    model: Vec<f64>,
    nu0: f64,
    gain: Option<f64>,
    tol: f64,
}

/// Gauss–Newton steps from `(t0, slope)` while they lower `χ²`, until the `χ²` still to
/// gain is below `chi2_tolerance max(1, χ²/dof)` ([`MAX_POLISH`] steps at most); `None`
/// when the start has no profile.
fn polish(
    prob: &Problem,
    mut t0: f64,
    mut slope: f64,
    chi2_tolerance: f64,
    dof: f64,
) -> Option<Polished> {
    let (mut model, mut nu0) = prob.model(t0, slope)?;
    let mut chi2 = prob.chi2(&model);
    let tol = chi2_tolerance * (chi2 / dof).max(1.0);
    let mut gain = None;
    for _ in 0..MAX_POLISH {
        let Some((step, g)) = prob.gauss_newton(t0, slope, &model) else {
            gain = None;
            break;
        };
        gain = Some(g);
        if g <= tol {
            break;
        }
        let (t1, s1) = (t0 + step[0], slope + step[1]);
        match prob.model(t1, s1).filter(|_| t1 > 0.0) {
            Some((m, n0)) if prob.chi2(&m) < chi2 => {
                (t0, slope, chi2, model, nu0) = (t1, s1, prob.chi2(&m), m, n0);
            }
            _ => break,
        }
    }
    Some(Polished {
        t0,
        slope,
        chi2,
        model,
        nu0,
        gain,
        tol,
    })
}

#[cfg(test)]
mod tests;
