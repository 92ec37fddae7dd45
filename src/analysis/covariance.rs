//! # Jacobian, Gauss–Newton check and covariance of a profile fit
//!
//! At the best point, with the accurate model: `J = ∂m_i/∂θ` in the external parameters
//! `θ = (T*, z0)` by central differences (second-order one-sided where one side is not a
//! valid model), `A = Jᵀ W J` and `g = Jᵀ W r` with `W = diag(1/err²)` and `r = nu - m`.
//! The Gauss–Newton step `δ = A⁻¹ g` predicts the `χ²` still to gain, `gᵀ A⁻¹ g`; the
//! covariance is `A⁻¹` (times the reduced `χ²` in [`mod@super::fit`]).
//!
//! Units: `T*` in `m g D`, `z0` in `D`.
//!
//! ## References
//! - W. H. Press et al., *Numerical Recipes*, 3rd ed., §15.5 (covariance of a least-squares
//!   fit) and §5.7 (finite-difference steps).

use super::fit::ACCURATE_TARGET_ERROR;
use super::objective::Objective;

/// Step in `ln T*` of the Jacobian's central differences: the model is accurate to ~1e-13,
/// so `(3·1e-13)^(1/3) ≈ 7e-5` balances round-off and truncation (both ~1e-9 relative).
const H_LN_T: f64 = 1e-4;
/// Step in `z0` (D, times `min(T*, 1)`) of the Jacobian's differences; kept inside the bin
/// that holds `z0`, since the model has a kink where `z0` crosses a bin edge.
const H_Z0: f64 = 1e-5;
/// Closer than this (D) to a bin edge, `z0` sits on a kink of `χ²` and the check ignores it.
pub(crate) const EDGE_KINK: f64 = 1e-7;

/// The accurate model and its Jacobian at the external parameters.
pub(crate) struct Local {
    pub model: Vec<f64>,
    pub chi2: f64,
    /// Columns `∂m/∂T*` and (if free) `∂m/∂z0`; `None` where no difference could be formed.
    pub jac: Vec<Option<Vec<f64>>>,
}

/// `dm/dx` by differences of `eval(offset)` with step `h`: central when both sides
/// are allowed, else second-order one-sided.
fn derivative(
    eval: impl Fn(f64) -> Option<Vec<f64>>,
    m0: &[f64],
    h: f64,
    down_ok: bool,
) -> Option<Vec<f64>> {
    if down_ok {
        if let (Some(p), Some(m)) = (eval(h), eval(-h)) {
            return Some(p.iter().zip(&m).map(|(a, b)| (a - b) / (2.0 * h)).collect());
        }
    }
    let (p1, p2) = (eval(h)?, eval(2.0 * h)?);
    Some(
        m0.iter()
            .zip(p1.iter().zip(&p2))
            .map(|(a, (b, c))| (-3.0 * a + 4.0 * b - c) / (2.0 * h))
            .collect(),
    )
}

pub(crate) fn local(obj: &Objective, t: f64, z0: f64) -> Option<Local> {
    let eval = |t: f64, z: f64| {
        let mut out = Vec::new();
        obj.model_into(t, z, ACCURATE_TARGET_ERROR, &mut out)
            .ok()
            .map(|_| out)
    };
    let model = eval(t, z0)?;
    let (edges, nu, w) = obj.data();
    let chi2: f64 = model
        .iter()
        .zip(nu)
        .zip(w)
        .map(|((m, v), w)| ((v - m) * w).powi(2))
        .sum();
    let mut jac = Vec::new();
    // T*: steps in ln T*, so T* e^{±h} stays positive; dm/dT = (dm/d ln T)/T.
    let dt = derivative(|d| eval(t * d.exp(), z0), &model, H_LN_T, true)
        .map(|c| c.into_iter().map(|x| x / t).collect());
    jac.push(dt);
    if obj.z0_map().is_free() {
        // Stay inside the bin holding z0 (and above the floor z = 0).
        let below = edges
            .iter()
            .copied()
            .filter(|&e| e <= z0)
            .fold(0.0f64, f64::max);
        let above = edges
            .iter()
            .copied()
            .filter(|&e| e > z0)
            .fold(f64::INFINITY, f64::min);
        let (dlo, dhi) = (z0 - below, above - z0);
        let h0 = H_Z0 * t.clamp(1e-2, 1.0);
        let dz = if dlo.min(dhi) >= 2.0 * EDGE_KINK {
            let h = h0.min(0.5 * dlo).min(0.5 * dhi);
            derivative(|d| eval(t, z0 + d), &model, h, true)
        } else if dhi >= dlo {
            derivative(|d| eval(t, z0 + d), &model, h0.min(0.25 * dhi), false)
        } else {
            derivative(|d| eval(t, z0 - d), &model, h0.min(0.25 * dlo), false)
                .map(|c| c.into_iter().map(|x| -x).collect())
        };
        jac.push(dz);
    }
    Some(Local { model, chi2, jac })
}

/// `A = Jᵀ W J` and `g = Jᵀ W r` over the columns in `cols`.
pub(crate) fn normal_equations(
    obj: &Objective,
    loc: &Local,
    cols: &[usize],
) -> Option<(Vec<f64>, Vec<f64>)> {
    let (_, nu, w) = obj.data();
    let k = cols.len();
    let mut a = vec![0.0; k * k];
    let mut g = vec![0.0; k];
    for (ia, &ca) in cols.iter().enumerate() {
        let ja = loc.jac[ca].as_ref()?;
        for i in 0..nu.len() {
            let wi = w[i] * w[i];
            g[ia] += ja[i] * wi * (nu[i] - loc.model[i]);
        }
        for (ib, &cb) in cols.iter().enumerate() {
            let jb = loc.jac[cb].as_ref()?;
            a[ia * k + ib] = (0..nu.len()).map(|i| ja[i] * jb[i] * w[i] * w[i]).sum();
        }
    }
    Some((a, g))
}

/// Inverse of a symmetric positive-definite 1×1 or 2×2 matrix (row-major).
pub(crate) fn inverse(a: &[f64]) -> Option<Vec<f64>> {
    match a.len() {
        1 if a[0] > 0.0 && a[0].is_finite() => Some(vec![1.0 / a[0]]),
        4 => {
            let det = a[0] * a[3] - a[1] * a[2];
            // Singular to working precision (parameters not separately determined).
            let regular = det > 1e-12 * a[0] * a[3] && det.is_finite();
            regular.then(|| vec![a[3] / det, -a[1] / det, -a[2] / det, a[0] / det])
        }
        _ => None,
    }
}

/// Gauss–Newton verdict at the best point: predicted `χ²` decrease and the step
/// (external units, per column of `cols`).
pub(crate) fn gauss_newton(
    obj: &Objective,
    loc: &Local,
    cols: &[usize],
) -> Option<(f64, Vec<f64>)> {
    let (a, g) = normal_equations(obj, loc, cols)?;
    let inv = inverse(&a)?;
    let k = cols.len();
    let step: Vec<f64> = (0..k)
        .map(|i| (0..k).map(|j| inv[i * k + j] * g[j]).sum())
        .collect();
    let gain: f64 = step.iter().zip(&g).map(|(s, g)| s * g).sum();
    Some((gain.max(0.0), step))
}
