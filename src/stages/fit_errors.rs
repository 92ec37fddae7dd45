//! # Honest errors of a profile fit: model-based weights and the block sandwich
//!
//! A fit of `T*` to a binned profile ([`super::fit_input::fit_window`]) weighted by the
//! bins' block errors and with its covariance scaled by the reduced `χ²` reports errors
//! that are too small (measured on particle-level synthetic data: the scatter of `T_fit`
//! is 1.17–1.26 times the mean reported error; `docs/stages.md`, "Error bars"). Four
//! causes, each measured there:
//!
//! 1. **The mass above the base is measured.** The model is conditioned on
//!    `mu_w = (4/pi) Σ_{j>=a} nu_j w_j`, which fluctuates with the same counts as the bins
//!    fitted. Linearised, the fit is `δT = Σ_i u_i δnu_i − β δmu_w` with
//!    `u = (JᵀWJ)⁻¹ JᵀW` and `β = u·∂m/∂mu_w`: the second term (largest of the four)
//!    is missing from `(JᵀWJ)⁻¹`.
//! 2. **The weights are data.** Block errors from 16 blocks scatter by ±18% and correlate
//!    with the bin means they weigh; the fit then loses efficiency and its in-sample error
//!    is low. The weights here come from the model instead (iteratively reweighted least
//!    squares): the multinomial variance of the model's bin mean, `κ_i m_i (1 − p_i)/S`
//!    (`κ_i = nu_i / count_i`, `p_i = m_i/(κ_i N)`, `S` snapshots), times an
//!    inefficiency `g(m) = g0 + g1 m` fitted to the ratio of the measured block variances
//!    to it (`g = 1` for independent snapshots; EDMD beds measure 0.3–1.2).
//! 3. **Fixed N makes bins anticorrelated** (`cov = −N p_i p_j`): any error from the
//!    diagonal alone overstates it. The block estimate below keeps every covariance.
//! 4. **The window's top was a function of the data** (the first bin with fewer than
//!    `min_count` centres per block): a biased cut of +0.4–0.6% of `T`. It is taken from
//!    the fitted model's expected counts instead, refitted until it is stable.
//!
//! The error is then the **block sandwich**: the influence rows `U` (including the mass
//! term over every bin from the window's base up) applied to each time block's profile,
//! `x_b = U nu_b`, and the block standard error of `x` — the same estimator as the bins'
//! own errors, so time correlations longer than a snapshot are counted as in them. With
//! `B` blocks it has `B − 1` degrees of freedom: its pulls follow Student's `t_{B−1}`
//! (SD 1.07 for 16 blocks), which is reported as `t_fit_err_dof`.
//!
//! The fit statistics (`chi2`, `redchi`, `aic`, `bic`) are stated against the bins' own
//! block errors (`profiles.nu_err`) whatever the weights, so that they can be recomputed
//! from the tables and compared between models; the model weights only shape the estimate.
//!
//! Profiles without stored blocks keep the curvature error scaled by the reduced `χ²`
//! (`error_method` says which). The bed window ([`super::fit::FitWindow::Bed`], the
//! comparison of equations of state) keeps the data weights, so that its `χ²` values stay
//! comparable between models, and gets the block sandwich error.
//!
//! Reduced units: heights in `D`, temperatures in `m g D`, `nu` dimensionless.
//!
//! ## References
//! - P. J. Huber, Proc. 5th Berkeley Symp. 1, 221 (1967); H. White, Econometrica 48, 817
//!   (1980): the sandwich covariance of a misspecified-weight least-squares estimator.
//! - P. J. Green, J. R. Stat. Soc. B 46, 149 (1984): iteratively reweighted least squares.
//! - H. Flyvbjerg and H. G. Petersen, J. Chem. Phys. 91, 461 (1989): block errors.

use std::f64::consts::FRAC_PI_4;

use super::fit::{FitSettings, FitWindow};
use super::fit_input::{fit_window, jackknife_t, JackknifeErrors, StoredProfile, Window};
use crate::analysis::covariance::inverse;
use crate::analysis::fit::{fit_statistics, FitError, FitResult};
use crate::eos::Eos;
use crate::profile::Profile;

/// Reweighting passes at most (each a fit); the weights and the window settle in 2–3.
const MAX_PASSES: usize = 6;
/// Relative change of `T*` between passes below which the weights are settled.
const T_SETTLED: f64 = 1e-7;
/// Relative step of the model's derivatives in `T*` and in the mass above the base.
const H_REL: f64 = 1e-5;
/// Step (D) of the model's derivative in a free `z0`.
const H_Z0: f64 = 1e-5;
/// The inefficiency `g` is floored at this fraction of its mean over the window.
const G_FLOOR: f64 = 0.1;

/// How a fit's errors were computed (the `error_method` column).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ErrorMethod {
    /// Block sandwich with model-based weights (the fluid window).
    SandwichModelWeights,
    /// Block sandwich with the bins' block errors as weights (the bed window).
    SandwichDataWeights,
    /// No time blocks stored, or no converged fit: the curvature `(JᵀWJ)⁻¹` scaled by
    /// the reduced `χ²`, which is too small (see the module docs).
    Curvature,
    /// No free parameter (`luding-tz`): `t_fit` is the measured field at the window's
    /// base, its error the smoothed `t_kin_bin`'s ([`crate::analysis::field_fit`]).
    MeasuredField,
    /// The delete-a-block jackknife of the whole fit (`luding-tz-linear`,
    /// [`super::fit_field`]); no error without four or more stored blocks.
    JackknifeBlocks,
}

impl ErrorMethod {
    /// Its name in the `fits` table.
    pub fn name(self) -> &'static str {
        match self {
            ErrorMethod::SandwichModelWeights => "sandwich_model_weights",
            ErrorMethod::SandwichDataWeights => "sandwich_data_weights",
            ErrorMethod::Curvature => "curvature",
            ErrorMethod::MeasuredField => "measured_field",
            ErrorMethod::JackknifeBlocks => "jackknife_blocks",
        }
    }
}

/// A fit with its honest errors.
#[derive(Debug, Clone)]
pub struct FitOutcome {
    /// The fit; its `temperature_err`, `z0_err` and `correlation` are the block sandwich's.
    pub result: FitResult,
    /// The window fitted (its top may have moved to the model's).
    pub window: Window,
    /// Jackknife errors over time blocks (the blocking check).
    pub jackknife: JackknifeErrors,
    /// Degrees of freedom of the error (blocks − 1); `None` for [`ErrorMethod::Curvature`].
    pub err_dof: Option<usize>,
    /// How the errors were computed.
    pub method: ErrorMethod,
    /// The model's own part of each fitted bin's error (dimensionless): the measured
    /// field's, for `luding-tz`; empty for the isothermal fits.
    pub model_err: Vec<f64>,
    /// The fitted field's slope `dT/dz` (`m g D` per `D`) and its error, for
    /// `luding-tz-linear`; `None` for the others.
    pub slope: Option<(f64, Option<f64>)>,
}

/// Centres per snapshot and the density of one centre per snapshot in each bin.
struct Counting {
    /// `nu` of one centre per snapshot in bin `i`: `(pi/4) / (L w_i)`.
    kappa: Vec<f64>,
    /// Centres per snapshot.
    n: f64,
    /// Snapshots.
    snapshots: f64,
}

impl Counting {
    /// From the profile: `Σ nu_i w_i = (pi/4) N / L` and `Σ count_i = N` (for slice-area
    /// fractions too, whose integral is the same mass).
    fn of(p: &StoredProfile) -> Option<Counting> {
        let w = |i: usize| p.edges[i + 1] - p.edges[i];
        let mass: f64 = (0..p.nu.len())
            .filter(|&i| p.nu[i].is_finite())
            .map(|i| p.nu[i] * w(i))
            .sum();
        let n: f64 = p.count_mean.iter().filter(|c| c.is_finite()).sum();
        let k = mass / n;
        (k > 0.0 && k.is_finite() && p.snapshots > 0.0).then(|| Counting {
            kappa: (0..p.nu.len()).map(|i| k / w(i)).collect(),
            n,
            snapshots: p.snapshots,
        })
    }

    /// Multinomial variance of the mean of bin `i` over the snapshots if its mean is `m`.
    fn variance(&self, i: usize, m: f64) -> f64 {
        let k = self.kappa[i];
        let p = (m / (k * self.n)).clamp(0.0, 1.0 - 1e-9);
        k * m.max(0.0) * (1.0 - p) / self.snapshots
    }

    /// Expected centres per snapshot of bin `i` if its mean is `m`.
    fn count(&self, i: usize, m: f64) -> f64 {
        m / self.kappa[i]
    }
}

/// The model's bin means on `edges`, for `mu` layers above base `z0` at `t`.
fn model(eos: &Eos, mu: f64, t: f64, z0: f64, edges: &[f64]) -> Option<Vec<f64>> {
    let mut out = Vec::new();
    Profile::new(eos, mu, t, z0)
        .ok()?
        .bin_means(edges, &mut out);
    Some(out)
}

/// Model-based errors on window `w` from the model `m` (its bins): the multinomial
/// variance times the inefficiency `g(m)` fitted to the measured block variances.
fn model_errors(p: &StoredProfile, c: &Counting, w: &Window, m: &[f64]) -> Vec<f64> {
    let idx: Vec<usize> = (w.first..w.end).collect();
    let base: Vec<f64> = idx
        .iter()
        .zip(m)
        .map(|(&i, &mi)| c.variance(i, mi))
        .collect();
    // Ratio of measured to multinomial variance, per usable bin.
    let pts: Vec<(f64, f64)> = idx
        .iter()
        .enumerate()
        .filter(|&(k, &i)| p.nu_err[i].is_finite() && p.nu_err[i] > 0.0 && base[k] > 0.0)
        .map(|(k, &i)| (m[k], p.nu_err[i].powi(2) / base[k]))
        .collect();
    let nf = pts.len() as f64;
    let mean = pts.iter().map(|q| q.1).sum::<f64>() / nf;
    let (g0, g1) = if pts.len() >= 3 {
        let mx = pts.iter().map(|q| q.0).sum::<f64>() / nf;
        let sxx: f64 = pts.iter().map(|q| (q.0 - mx).powi(2)).sum();
        let sxy: f64 = pts.iter().map(|q| (q.0 - mx) * (q.1 - mean)).sum();
        if sxx > 1e-12 * pts.iter().map(|q| q.0 * q.0).sum::<f64>() {
            let b = sxy / sxx;
            (mean - b * mx, b)
        } else {
            (mean, 0.0)
        }
    } else {
        (mean, 0.0)
    };
    let floor = G_FLOOR * mean;
    base.iter()
        .zip(m)
        .map(|(v, &mi)| ((g0 + g1 * mi).max(floor) * v).sqrt())
        .collect()
}

/// The window's top from the model's expected counts: the first bin from `w.first` up
/// whose expected centres per block fall below `min_count` (or whose error is unusable).
fn model_top(p: &StoredProfile, c: &Counting, w: &Window, s: &FitSettings, m_all: &[f64]) -> usize {
    let min_mean = s.min_count * p.blocks / p.snapshots.max(1.0);
    let mut end = w.first;
    while end < p.nu.len() {
        let thin = c.count(end, m_all[end - w.first]) < min_mean;
        let bad = !(p.nu_err[end].is_finite() && p.nu_err[end] > 0.0);
        if thin || bad {
            break;
        }
        end += 1;
    }
    end
}

/// Fit profile `p` in window `w0` (from [`super::fit_input::window`]) with model `eos`,
/// with the errors of the module docs and the jackknife check.
pub fn fit_profile(
    p: &StoredProfile,
    w0: &Window,
    s: &FitSettings,
    eos: &Eos,
) -> Result<FitOutcome, FitError> {
    let first = fit_window(p, &p.nu, w0, w0.mu, s, eos)?;
    let curvature = |r: FitResult, w: Window, q: &StoredProfile| {
        let jackknife = jackknife_t(q, &w, s, eos, r.converged.then_some(r.temperature));
        FitOutcome {
            result: r,
            window: w,
            jackknife,
            err_dof: None,
            method: ErrorMethod::Curvature,
            model_err: Vec::new(),
            slope: None,
        }
    };
    let blocks = p.block_snapshots.len();
    let counting = Counting::of(p);
    if !first.converged || blocks < 2 || p.nu_blocks.len() != p.nu.len() {
        return Ok(curvature(first, *w0, p));
    }
    let (mut r, mut w, mut q) = (first, *w0, p.clone());
    let method = match (s.window, counting) {
        (FitWindow::Bed, _) | (_, None) => ErrorMethod::SandwichDataWeights,
        (FitWindow::Fluid, Some(c)) => {
            for _ in 0..MAX_PASSES {
                let Some(m_all) = model(eos, w.mu, r.temperature, r.z0, &p.edges[w.first..]) else {
                    break;
                };
                let mut next = w;
                if s.z_hi.is_none() {
                    next.end = model_top(p, &c, &w, s, &m_all).max(w.first + 3);
                }
                let errs = model_errors(p, &c, &next, &m_all[..next.end - next.first]);
                q.nu_err[next.first..next.end].copy_from_slice(&errs);
                let r2 = fit_window(&q, &q.nu, &next, next.mu, s, eos)?;
                if !r2.converged {
                    // Keep the data-weighted fit: its error is the curvature's.
                    return Ok(curvature(r, w, p));
                }
                let settled = next == w
                    && ((r2.temperature - r.temperature) / r.temperature).abs() < T_SETTLED;
                r = r2;
                w = next;
                if settled {
                    break;
                }
            }
            ErrorMethod::SandwichModelWeights
        }
    };
    let cov = influence(&q, &w, &r, eos, s.free_z0).and_then(|u| block_covariance(&u, &q, w.first));
    if method == ErrorMethod::SandwichModelWeights {
        restate_chi_square(&mut r, p, &w);
    }
    let Some(cov) = cov else {
        return Ok(curvature(r, w, &q));
    };
    let sd = |v: f64| (v >= 0.0 && v.is_finite()).then(|| v.sqrt());
    r.temperature_err = sd(cov[0]);
    if cov.len() == 4 {
        r.z0_err = sd(cov[3]);
        let corr = cov[1] / (cov[0] * cov[3]).sqrt();
        r.correlation = corr.is_finite().then(|| corr.clamp(-1.0, 1.0));
    }
    let jackknife = jackknife_t(&q, &w, s, eos, Some(r.temperature));
    Ok(FitOutcome {
        result: r,
        window: w,
        jackknife,
        err_dof: Some(blocks - 1),
        method,
        model_err: Vec::new(),
        slope: None,
    })
}

/// Restate `r`'s `χ²`, reduced `χ²`, AIC and BIC against the block errors of `p` over
/// window `w` (lmfit's definitions, as [`crate::analysis::fit`] computes them).
fn restate_chi_square(r: &mut FitResult, p: &StoredProfile, w: &Window) {
    if r.model.len() != w.end - w.first {
        return;
    }
    let chi2: f64 = (w.first..w.end)
        .zip(&r.model)
        .map(|(i, m)| ((p.nu[i] - m) / p.nu_err[i]).powi(2))
        .sum();
    if !chi2.is_finite() {
        return;
    }
    r.chi_square = chi2;
    (r.reduced_chi_square, r.aic, r.bic) = fit_statistics(chi2, r.n_points, r.n_free);
}

/// The influence rows of the fit `r` of `q` (whose `nu_err` are the fit's weights) in
/// window `w`: `U[k][j]` is `∂θ_k/∂nu_j` for every bin `j` from the window's base up
/// (`θ = (T*, z0)`, `z0` only when `free_z0`), the mass term included.
pub fn influence(
    q: &StoredProfile,
    w: &Window,
    r: &FitResult,
    eos: &Eos,
    free_z0: bool,
) -> Option<Vec<Vec<f64>>> {
    let edges = &q.edges[w.first..=w.end];
    let (t, z0, mu) = (r.temperature, r.z0, w.mu);
    let m = |t: f64, z0: f64, mu: f64| model(eos, mu, t, z0, edges);
    let diff = |a: Vec<f64>, b: Vec<f64>, h: f64| -> Vec<f64> {
        a.iter().zip(&b).map(|(x, y)| (x - y) / (2.0 * h)).collect()
    };
    let (ht, hm) = (H_REL * t, H_REL * mu);
    let mut jac = vec![diff(m(t + ht, z0, mu)?, m(t - ht, z0, mu)?, ht)];
    if free_z0 {
        jac.push(diff(m(t, z0 + H_Z0, mu)?, m(t, z0 - H_Z0, mu)?, H_Z0));
    }
    let dmu = diff(m(t, z0, mu + hm)?, m(t, z0, mu - hm)?, hm);
    let nw = w.end - w.first;
    let wt: Vec<f64> = (w.first..w.end).map(|i| q.nu_err[i].powi(-2)).collect();
    let k = jac.len();
    let mut a = vec![0.0; k * k];
    for x in 0..k {
        for y in 0..k {
            a[x * k + y] = (0..nw).map(|i| wt[i] * jac[x][i] * jac[y][i]).sum();
        }
    }
    let inv = inverse(&a)?;
    let nall = q.nu.len() - w.first;
    let mut u = vec![vec![0.0; nall]; k];
    for (x, row) in u.iter_mut().enumerate() {
        for (i, ui) in row.iter_mut().enumerate().take(nw) {
            *ui = (0..k).map(|y| inv[x * k + y] * jac[y][i]).sum::<f64>() * wt[i];
        }
        // δmu_w = (4/pi) Σ_j w_j δnu_j moves the model by ∂m/∂mu_w.
        let beta: f64 = (0..nw).map(|i| row[i] * dmu[i]).sum();
        for (j, uj) in row.iter_mut().enumerate() {
            let width = q.edges[w.first + j + 1] - q.edges[w.first + j];
            *uj -= beta * width / FRAC_PI_4;
        }
    }
    u.iter().flatten().all(|v| v.is_finite()).then_some(u)
}

/// The block covariance (row-major, `k × k`) of the linearised estimates `x_b = U nu_b`
/// of `q`'s time blocks: per pair, the block standard error of
/// [`crate::analysis::binning::block_mean_se`].
pub fn block_covariance(u: &[Vec<f64>], q: &StoredProfile, first: usize) -> Option<Vec<f64>> {
    let bw = &q.block_snapshots;
    let used: Vec<usize> = (0..bw.len()).filter(|&b| bw[b] > 0.0).collect();
    if used.len() < 2 {
        return None;
    }
    let x: Vec<Vec<f64>> = u
        .iter()
        .map(|row| {
            (0..bw.len())
                .map(|b| {
                    row.iter()
                        .enumerate()
                        .map(|(j, uj)| uj * q.nu_blocks[first + j][b])
                        .sum()
                })
                .collect()
        })
        .collect();
    let wsum: f64 = used.iter().map(|&b| bw[b]).sum();
    let mean: Vec<f64> = x
        .iter()
        .map(|xs| used.iter().map(|&b| xs[b] * bw[b]).sum::<f64>() / wsum)
        .collect();
    let (k, nb) = (u.len(), used.len() as f64);
    let mut cov = vec![0.0; k * k];
    for a in 0..k {
        for c in 0..k {
            let s: f64 = used
                .iter()
                .map(|&b| (bw[b] / wsum).powi(2) * (x[a][b] - mean[a]) * (x[c][b] - mean[c]))
                .sum();
            cov[a * k + c] = s * nb / (nb - 1.0);
        }
    }
    cov.iter().all(|v| v.is_finite()).then_some(cov)
}

#[cfg(test)]
mod tests;
