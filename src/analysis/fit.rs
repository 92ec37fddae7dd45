//! # Fitting the temperature of a binned density profile
//!
//! Given measured bin means `nu_i ± err_i` over contiguous bins (the fit window), find the
//! reduced temperature `T*` (and optionally the base height `z0`) whose exact bin-averaged
//! EOS profile ([`crate::profile::Profile::bin_means`]) minimises the weighted
//! `χ² = Σ ((nu_i - m_i)/err_i)²`.
//!
//! Method:
//! 1. **Scan**: `χ²` on a geometric grid of `T*` (default `1e-4 … 1e2` times a guess, the
//!    user's or the data's mean height above `z_base`, which equals `T*` for an ideal gas
//!    and exceeds it for hard disks); a parabola through the best grid point and its
//!    neighbours gives the start. The wide grid also avoids local minima.
//! 2. **Nelder–Mead** (argmin) in the internal parameters `ln T*` and, if `z0` is free, the
//!    logistic variable of `z0` (see [`super::objective`]), stopped when the simplex's cost
//!    values agree to `sd_tolerance`.
//! 3. **Check and errors** at the best point, with the accurate model: the Jacobian
//!    `J = ∂m_i/∂θ` in the external parameters `θ = (T*, z0)` by central differences,
//!    `A = Jᵀ W J` (`W = diag(1/err²)`). The Gauss–Newton step `δ = A⁻¹ Jᵀ W r` predicts the
//!    `χ²` still to gain, `gᵀ A⁻¹ g`; if that exceeds `chi2_tolerance` times
//!    `max(1, χ²/dof)` (e.g. a 1-D simplex that straddled the minimum), Nelder–Mead
//!    restarts from the best point (with a simplex of twice that step and `sd_tolerance`
//!    at most 1e-3 of the gain). The factor keeps the criterion in units of the reported
//!    errors, which are scaled by the reduced `χ²`. The check also runs when a run of
//!    Nelder–Mead ends on its iteration cap: the simplex of a large `χ²` cannot shrink
//!    below its round-off. The covariance is `A⁻¹` times the reduced `χ²`, as lmfit's
//!    `scale_covar=True`.
//! 4. **Kinks**: the model has a kink in `z0` at every bin edge (`nu = 0` below `z0`), and a
//!    minimum on an edge (common when the true base coincides with the lowest edge) is
//!    resolved by the simplex only very slowly. A free `z0` that ends within 1e-6 D of an
//!    interior edge is pinned there and `T*` refined alone; if `χ²` then rises on both sides
//!    of the edge the kink is the minimum (reported in the status; the `z0` error then comes
//!    from a one-sided derivative and is approximate), else `z0` is freed again.
//!
//! A fit that runs out of iterations or fails the check is reported with
//! `converged = false` and a status; only invalid input is an error.
//!
//! Units: `T*` in `m g D`, heights in `D`, `nu` dimensionless.
//!
//! ## References
//! - J. A. Nelder and R. Mead, Comput. J. 7, 308 (1965).
//! - M. Newville et al., LMFIT (doi:10.5281/zenodo.11813): covariance scaling and the
//!   definitions of AIC and BIC.
//! - W. H. Press et al., *Numerical Recipes*, 3rd ed., §15.5 (covariance of a
//!   least-squares fit) and §5.7 (finite-difference steps).
//! - S. Luding, Phys. Rev. E 63, 042201 (2001) (the model's EOS).

use super::covariance::{gauss_newton, inverse, local, normal_equations, Local, EDGE_KINK};
use super::objective::{Objective, Problem, Z0Map, COST_CAP, T_MAX, T_MIN};
use super::spec::validate;
pub use super::spec::{BinnedProfile, FitError, FitOptions, FitResult, ModelSpec, Z0Fit};
use argmin::core::{Executor, State, TerminationReason};
use argmin::solver::neldermead::NelderMead;
use std::time::Instant;

/// Target error in `y` of the profile solves inside the cost. Measured on 200 bins of
/// 0.5 D (`mu = 40`, Luding and P4-only, `T* = 0.3 … 3 T_c`): the bin means then deviate
/// from the round-off profile by <= 4e-10 relative, each evaluation takes 25–27 µs instead
/// of 37–39 µs, and over 100 noisy fits the fitted `T*` moved by < 1e-4 standard errors
/// (the spread of Nelder–Mead's own stopping point) at 2.0 instead of 2.7 ms per fit. The
/// statistical precision of a fit (`σ_T/T ~ 1e-3`) needs nowhere near round-off; the
/// Jacobian and the reported `χ²` and model use [`ACCURATE_TARGET_ERROR`].
pub const COST_TARGET_ERROR: f64 = 1e-10;
/// Target error of the accurate model used for the Jacobian, the final `χ²` and the model
/// bin means (the profile's default: round-off).
pub const ACCURATE_TARGET_ERROR: f64 = 1e-16;
/// `σ(u)(1 - σ(u))` below this: `z0` is on its bound and the check ignores it.
const BOUND_SLOPE: f64 = 1e-6;
/// Nelder–Mead iterations per run; a run that ends there continues as a restart.
const STAGE_ITERS: u64 = 80;
/// A `z0` this close (D) to an interior bin edge is tried pinned on the edge.
const KINK_SNAP: f64 = 1e-6;
/// Probe (D) of the one-sided `χ²` differences that verify a kink minimum in `z0`.
const KINK_PROBE: f64 = 1e-6;
/// Initial simplex step in `ln T*` of the pinned 1-D refinement.
const KINK_STEP: f64 = 0.01;

/// Validate the inputs and build the fit's objective, e.g. to evaluate `χ²` on a grid.
/// Internal parameters: `[ln T*]`, plus the logistic variable of `z0` when free.
pub fn objective<'a>(
    data: &BinnedProfile<'a>,
    spec: &ModelSpec<'a>,
    opts: &FitOptions,
) -> Result<Objective<'a>, FitError> {
    validate(data, spec, opts)?;
    let z0_map = match spec.z0 {
        Z0Fit::Fixed => Z0Map::Fixed(spec.z_base),
        Z0Fit::Free { range } => Z0Map::Free {
            lo: (spec.z_base - range).max(0.0),
            hi: spec.z_base + range,
        },
    };
    Ok(Objective::new(
        spec.eos,
        spec.mu,
        data.edges,
        data.nu,
        data.nu_err,
        z0_map,
        opts.target_error,
    ))
}

/// The data's mean height above `z_base` (D), weighting bins by their mass; the ideal
/// gas's `T*`. Falls back to 1 when the data carry no mass above `z_base`.
fn mean_height(data: &BinnedProfile, z_base: f64) -> f64 {
    let (mut m, mut mz) = (0.0, 0.0);
    for (w, &v) in data.edges.windows(2).zip(data.nu) {
        let mid = 0.5 * (w[0] + w[1]);
        if mid > z_base && v > 0.0 {
            let mass = v * (w[1] - w[0]);
            m += mass;
            mz += mass * (mid - z_base);
        }
    }
    let h = mz / m;
    if h.is_finite() && h > 0.0 {
        h.clamp(T_MIN, T_MAX)
    } else {
        1.0
    }
}

/// Scan `χ²` over `ln T` at `u0`; returns the start `ln T`, the simplex step and the
/// scanned range of `ln T`.
fn scan(obj: &Objective, t_guess: f64, u0: f64, opts: &FitOptions) -> (f64, f64, (f64, f64)) {
    let (a, b) = (
        (t_guess * opts.scan_low).ln(),
        (t_guess * opts.scan_high).ln(),
    );
    let np = opts.scan_points;
    let ds = (b - a) / (np - 1) as f64;
    let mut p = vec![0.0; obj.dim()];
    if p.len() > 1 {
        p[1] = u0;
    }
    let costs: Vec<f64> = (0..np)
        .map(|j| {
            p[0] = a + ds * j as f64;
            obj.cost(&p)
        })
        .collect();
    let jb = (0..np)
        .min_by(|&i, &j| costs[i].total_cmp(&costs[j]))
        .unwrap_or(0);
    let sb = a + ds * jb as f64;
    if jb == 0 || jb == np - 1 {
        return (sb, ds, (a, b));
    }
    let (cm, c0, cp) = (costs[jb - 1], costs[jb], costs[jb + 1]);
    let curv = cp - 2.0 * c0 + cm;
    if curv > 0.0 && curv.is_finite() {
        let off = (0.5 * ds * (cm - cp) / curv).clamp(-ds, ds);
        (sb + off, 0.25 * ds, (a, b))
    } else {
        (sb, 0.5 * ds, (a, b))
    }
}

/// The parameters the Gauss–Newton check covers (0 = `T*`, 1 = `z0`) and a note on
/// those it leaves out: a `z0` on its bound or on a bin edge (a kink of `χ²`).
fn check_columns(map: Z0Map, u: f64, edges: &[f64], clamped: bool) -> (Vec<usize>, String) {
    let mut cols = vec![0];
    let mut notes = Vec::new();
    if let Z0Map::Free { lo, hi } = map {
        let (z0, slope) = map.z0(u);
        if slope < BOUND_SLOPE * (hi - lo) {
            notes.push("z0 at its bound");
        } else if edges.iter().any(|e| (e - z0).abs() < EDGE_KINK) {
            notes.push("z0 on a bin edge (a kink of chi-square)");
        } else {
            cols.push(1);
        }
    }
    if clamped {
        notes.push("T* at the clamp of the transformation");
    }
    let note = notes.iter().map(|n| format!("; {n}")).collect();
    (cols, note)
}

/// The interior bin edge (strictly inside the bounds of `z0`) within [`KINK_SNAP`] of `z0`.
fn edge_near(map: Z0Map, edges: &[f64], z0: f64) -> Option<f64> {
    let Z0Map::Free { lo, hi } = map else {
        return None;
    };
    edges
        .iter()
        .copied()
        .find(|&e| (e - z0).abs() < KINK_SNAP && e - lo > KINK_PROBE && hi - e > KINK_PROBE)
}

/// Whether `χ²` rises on both sides of `z0` (an edge) at fixed `T*`: with `∂χ²/∂T* = 0`
/// there, the one-sided directional derivatives are then >= 0 in every direction.
fn kink_is_minimum(obj: &Objective, map: Z0Map, t: f64, z0: f64) -> bool {
    let chi = |z: f64| {
        obj.chi2_with(t, z, ACCURATE_TARGET_ERROR)
            .unwrap_or(f64::INFINITY)
    };
    let (lo, hi) = match map {
        Z0Map::Free { lo, hi } => (lo, hi),
        Z0Map::Fixed(_) => return false,
    };
    let c0 = chi(z0);
    let below = z0 - KINK_PROBE < lo || chi(z0 - KINK_PROBE) >= c0;
    let above = z0 + KINK_PROBE > hi || chi(z0 + KINK_PROBE) >= c0;
    below && above
}

/// Internal simplex steps for a restart: twice the Gauss–Newton step (`ln T`: `δT/T`;
/// `u`: `δz0/(dz0/du)`), non-degenerate and no wider than the first simplex.
fn restart_steps(step: &[f64], x: &[f64], t: f64, map: Z0Map, caps: &[f64]) -> Vec<f64> {
    let mut steps = vec![2.0 * step[0] / t];
    if x.len() == 2 {
        let (_, slope) = map.z0(x[1]);
        steps.push(2.0 * step.get(1).map_or(0.0, |d| d / slope));
    }
    for ((h, &cap), xi) in steps.iter_mut().zip(caps).zip(x) {
        let floor = 1e-12 * (1.0 + xi.abs());
        if !h.is_finite() || h.abs() < floor {
            *h = floor;
        }
        *h = h.clamp(-cap, cap);
    }
    steps
}

/// Standard errors of `T*` and `z0` and their correlation from `A⁻¹ · redchi`.
/// The reduced `χ²`, AIC and BIC of a fit with `χ² = chi2` over `n` points and `k` free
/// parameters, by lmfit's definitions: `χ²/max(1, n − k)`, and `−2 ln L = n ln(χ²/n)` (with
/// `χ²` floored at `1e-250 n`) plus `2k` and `ln(n) k`.
pub(crate) fn fit_statistics(chi2: f64, n: usize, k: usize) -> (f64, f64, f64) {
    let (nf, kf) = (n as f64, k as f64);
    let neg2ll = nf * (chi2.max(1e-250 * nf) / nf).ln();
    (
        chi2 / (n.saturating_sub(k)).max(1) as f64,
        neg2ll + 2.0 * kf,
        neg2ll + nf.ln() * kf,
    )
}

fn uncertainties(
    obj: &Objective,
    loc: &Local,
    redchi: f64,
) -> (Option<f64>, Option<f64>, Option<f64>) {
    let k = obj.dim();
    let cols: Vec<usize> = (0..k).collect();
    let Some(inv) = normal_equations(obj, loc, &cols).and_then(|(a, _)| inverse(&a)) else {
        return (None, None, None);
    };
    let sd = |c: f64| {
        let v = c * redchi;
        (v >= 0.0 && v.is_finite()).then(|| v.sqrt())
    };
    if k == 1 {
        return (sd(inv[0]), None, None);
    }
    let (st, sz) = (sd(inv[0]), sd(inv[3]));
    // The correlation does not depend on the scaling.
    let corr = (inv[1] / (inv[0] * inv[3]).sqrt()).clamp(-1.0, 1.0);
    (st, sz, corr.is_finite().then_some(corr))
}

/// The factor on the convergence check's tolerance at a minimum of cost `chi2`:
/// `max(1, χ²/dof)`. The reported errors are scaled by the reduced `χ²` (lmfit's
/// `scale_covar`), so a standard error spans `Δχ² = max(1, χ²/dof)` rather than 1; scaled
/// alike, the tolerance keeps its meaning in standard errors (and stays above the
/// round-off of a large `χ²`). Fits with `χ²/dof <= 1` are unaffected.
fn tolerance_scale(chi2: f64, dof: f64) -> f64 {
    let r = chi2 / dof;
    if r.is_finite() && r > 1.0 {
        r
    } else {
        1.0
    }
}

/// Fit `T*` (and `z0` if free) to a binned profile. See the module docs.
///
/// Errors only for invalid input; a fit that does not converge is returned with
/// `converged = false` and its status.
pub fn fit(
    data: &BinnedProfile,
    spec: &ModelSpec,
    opts: &FitOptions,
) -> Result<FitResult, FitError> {
    let start = Instant::now();
    let obj = objective(data, spec, opts)?;
    let k = obj.dim();
    let n = data.nu.len();
    let map = obj.z0_map();
    let t_guess = spec
        .t_init
        .unwrap_or_else(|| mean_height(data, spec.z_base));
    let u0 = map.u_of(spec.z_base);
    let (s0, ds, scanned) = scan(&obj, t_guess, u0, opts);
    let caps = [ds, 0.5];
    let mut x = vec![s0];
    x.extend((k == 2).then_some(u0));
    let mut steps = caps[..k].to_vec();
    let (t_init, z0_init, _) = obj.external(&x);

    let mut iterations = 0u64;
    let mut restarts = 0u32;
    let mut sd_tolerance = opts.sd_tolerance;
    // The check's tolerance is in units of the reported (scaled) errors: see
    // `tolerance_scale`.
    let dof = (n - k).max(1) as f64;
    // While set, z0 is pinned on a bin edge (its `u`) and T* is refined alone.
    let mut pinned: Option<f64> = None;
    let mut kink_tried = false;
    let (converged, mut status, loc) = loop {
        let dim = if pinned.is_some() { 1 } else { k };
        let mut simplex = vec![x[..dim].to_vec()];
        for (i, &h) in steps.iter().enumerate() {
            let mut v = x[..dim].to_vec();
            v[i] += h;
            simplex.push(v);
        }
        let solver = NelderMead::new(simplex)
            .with_sd_tolerance(sd_tolerance)
            .map_err(|e| FitError::Optimizer(e.to_string()))?;
        let cap = (opts.max_iters - iterations).min(STAGE_ITERS);
        let problem = Problem { obj: &obj, pinned };
        let res = Executor::new(problem, solver)
            .configure(|s| s.max_iters(cap))
            .run()
            .map_err(|e| FitError::Optimizer(e.to_string()))?;
        let state = res.state();
        iterations += state.get_iter();
        if let Some(best) = state.get_best_param() {
            x[..dim].copy_from_slice(best);
        }
        let reason = state.get_termination_reason();
        let nm_ok = reason == Some(&TerminationReason::SolverConverged);
        // Out of iterations for this run only: Nelder–Mead may go on from its best point.
        let stage_capped =
            reason == Some(&TerminationReason::MaxItersReached) && iterations < opts.max_iters;
        let reason = reason.map_or("not terminated", |r| r.text()).to_string();
        let (t, z0, excess) = obj.external(&x);
        // A minimum on a bin edge is a kink of χ² that the simplex resolves only very
        // slowly: pin z0 there and refine T* alone (once), then verify the kink.
        if pinned.is_none() && !kink_tried && iterations < opts.max_iters {
            if let Some(e) = edge_near(map, data.edges, z0) {
                kink_tried = true;
                let u = map.u_exact(e);
                x[1] = u;
                pinned = Some(u);
                steps = vec![KINK_STEP];
                continue;
            }
        }
        let Some(loc) = local(&obj, t, z0) else {
            let status = format!("{reason}; no valid model at the best point");
            break (false, status, None);
        };
        if pinned.is_some() && !kink_is_minimum(&obj, map, t, z0) {
            // Not a kink minimum after all: free z0 again.
            pinned = None;
            steps = caps[..k].iter().map(|c| 0.1 * c).collect();
            continue;
        }
        let clamped = excess > 0.0;
        let (cols, note) =
            check_columns(map, x.get(1).copied().unwrap_or(0.0), data.edges, clamped);
        let verdict = gauss_newton(&obj, &loc, &cols);
        let gain = verdict.as_ref().map(|v| v.0);
        let chi2_tolerance = opts.chi2_tolerance * tolerance_scale(loc.chi2, dof);
        if (nm_ok || stage_capped) && !clamped && gain.is_some_and(|g| g <= chi2_tolerance) {
            // The check is the criterion. A simplex that ran out of its stage's
            // iterations can be at the minimum all the same: its spread cannot fall
            // below `sd_tolerance` when that is under the round-off of a large χ².
            let status = if nm_ok {
                format!("{reason}{note}")
            } else {
                format!("Gauss-Newton check passed at the simplex's stage limit{note}")
            };
            break (true, status, Some(loc));
        }
        let can_restart = (nm_ok || stage_capped)
            && !clamped
            && restarts < opts.max_restarts
            && iterations < opts.max_iters;
        if !can_restart {
            let status = match gain {
                _ if !nm_ok => format!("{reason}{note}"),
                None => format!("{reason}; Jacobian singular, check not possible{note}"),
                Some(g) => format!(
                    "{reason}; Gauss-Newton check failed after {restarts} restarts: \
                     predicted chi-square decrease {g:.3e} > {chi2_tolerance:.1e}{note}"
                ),
            };
            break (false, status, Some(loc));
        }
        restarts += 1;
        steps = match verdict {
            Some((g, step)) => {
                // The restarted simplex must resolve the gain it is sent to find.
                sd_tolerance = sd_tolerance.min(1e-3 * g);
                restart_steps(&step, &x[..dim], t, map, &caps)
            }
            None => caps[..dim].iter().map(|c| 0.1 * c).collect(),
        };
    };

    let (t, z0, _) = obj.external(&x);
    if !(scanned.0..=scanned.1).contains(&x[0]) {
        // E.g. a model that cannot match the data, whose χ² flattens out as T* grows.
        status.push_str(&format!(
            "; T* = {t:.4e} outside the scanned range [{:.3e}, {:.3e}]",
            scanned.0.exp(),
            scanned.1.exp()
        ));
    }
    let dof = (n - k).max(1) as f64;
    let (chi2, model, (temperature_err, z0_err, correlation)) = match loc {
        Some(loc) => {
            let errs = uncertainties(&obj, &loc, loc.chi2 / dof);
            (loc.chi2, loc.model, errs)
        }
        None => (obj.cost(&x).min(COST_CAP), Vec::new(), (None, None, None)),
    };
    let (reduced_chi_square, aic, bic) = fit_statistics(chi2, n, k);
    Ok(FitResult {
        eos_model: spec.eos.model(),
        mu: spec.mu,
        z_base: spec.z_base,
        z0_bounds: match map {
            Z0Map::Free { lo, hi } => Some((lo, hi)),
            Z0Map::Fixed(_) => None,
        },
        temperature: t,
        temperature_err,
        z0,
        z0_err,
        correlation,
        chi_square: chi2,
        reduced_chi_square,
        n_points: n,
        n_free: k,
        n_evals: obj.evaluations(),
        iterations,
        restarts,
        converged,
        status,
        wall_time: start.elapsed().as_secs_f64(),
        aic,
        bic,
        t_guess,
        t_init,
        z0_init,
        model,
    })
}

#[cfg(test)]
mod tests;
