//! # The EOS in the bed's measured temperature field (`luding-tz`)
//!
//! A driven bed is not isothermal: its kinetic temperature per bin, `t_kin_bin`, rises with
//! height. Force balance with a height-dependent temperature,
//! `d(nu Z(nu) T*(z))/dz = -nu` ([`crate::profile::field`]), then gives the model profile
//! of an equation of state in that field, with **no free parameter**: the field is the
//! measured one, the mass above the window's base is the measured one. The comparison with
//! the measured `nu` tests whether the EOS holds in the bed (docs/driven-beds.md).
//!
//! ## The field
//! The raw `t_kin_bin` of the window's bins is smoothed by a running mean over the bins
//! whose centres lie within `±width/2` of each bin's centre (truncated at the window's
//! ends), and tabulated at the bin centres ([`TemperatureTable`]: piecewise linear,
//! constant beyond its ends). The smoothed value's error is the running mean's, from the
//! bins' block errors `t_kin_bin_err` taken as independent.
//!
//! ## Its errors, and χ²
//! The model bin means depend on the field, so the field's errors enter the residuals. With
//! `J_ij = ∂m_i/∂T_j` (forward differences in each raw bin temperature `T_j`, through the
//! smoothing), the residuals' covariance is
//! `C = diag(σ_nu²) + J diag(σ_T²) Jᵀ`, and `χ² = rᵀ C⁻¹ r` (Cholesky). `model_err` is
//! `sqrt((J diag(σ_T²) Jᵀ)_ii)`, the field's part of each bin's error.
//!
//! The Cholesky factorisation is written here (about 20 lines): the matrices have at most a
//! few hundred rows, and the linear-algebra crates (nalgebra, faer) would each add more
//! build time than the rest of the analysis for this one use.
//!
//! Units: heights in `D`, temperatures in `m g D`, `nu` dimensionless, `mu` in layers.
//!
//! ## References
//! - D. R. M. Williams and F. C. MacKintosh, Phys. Rev. E 54, R9 (1996): the white-noise
//!   driving, which heats the bed where it is dilute.
//! - S. Luding, Phys. Rev. E 63, 042201 (2001): the global EOS.
//! - G. H. Golub and C. F. Van Loan, *Matrix Computations*, 4th ed., §4.2 (Cholesky).

use crate::eos::Eos;
use crate::profile::field::{FieldProfile, TemperatureField, TemperatureTable};
use crate::profile::ProfileError;

/// Default width of the running mean of `t_kin_bin` (`D`): 5 bins of 0.5 D.
pub const DEFAULT_SMOOTH: f64 = 2.5;

/// Relative step of the finite differences `∂m_i/∂T_j`.
const REL_STEP: f64 = 1e-4;

/// Invalid input, or a field the profile cannot be solved in.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum FieldFitError {
    /// An input out of range, naming it.
    #[error("{what}: {reason}")]
    Input {
        /// The input, e.g. `t_kin_bin[3]`.
        what: String,
        /// Why it is refused.
        reason: String,
    },
    /// The profile in the field could not be solved.
    #[error("the profile in the measured field: {0}")]
    Profile(#[from] ProfileError),
    /// `C` is not positive definite (should not happen with positive errors).
    #[error("the residuals' covariance is not positive definite")]
    Covariance,
}

fn input(what: impl Into<String>, reason: impl Into<String>) -> FieldFitError {
    FieldFitError::Input {
        what: what.into(),
        reason: reason.into(),
    }
}

/// A smoothed, measured temperature field at the bin centres of a window.
#[derive(Debug, Clone, PartialEq)]
pub struct MeasuredField {
    /// Bin centres (`D`).
    pub z: Vec<f64>,
    /// Smoothed temperature (`m g D`).
    pub t: Vec<f64>,
    /// Its standard error (`m g D`).
    pub t_err: Vec<f64>,
    /// Running-mean weights: `t[i] = Σ_j weights[i][j] t_raw[j]` (dimensionless).
    weights: Vec<Vec<(usize, f64)>>,
}

impl MeasuredField {
    /// Smooth the raw temperatures `t` (`m g D`, with errors `t_err`) at bin centres `z`
    /// (`D`, increasing) by a running mean of full width `width` (`D`, `>= 0`; 0 keeps
    /// them raw). Bins with a non-finite or non-positive temperature or error are left
    /// out of the means; every bin needs at least one usable bin within its reach.
    pub fn smooth(z: &[f64], t: &[f64], t_err: &[f64], width: f64) -> Result<Self, FieldFitError> {
        if z.is_empty() || z.len() != t.len() || z.len() != t_err.len() {
            return Err(input(
                "t_kin_bin",
                format!(
                    "{} heights, {} temperatures and {} errors: need equal, non-zero lengths",
                    z.len(),
                    t.len(),
                    t_err.len()
                ),
            ));
        }
        if !(width.is_finite() && width >= 0.0) {
            return Err(input("smooth", format!("{width}: must be finite and >= 0")));
        }
        let usable =
            |j: usize| t[j].is_finite() && t[j] > 0.0 && t_err[j].is_finite() && t_err[j] > 0.0;
        let reach = 0.5 * width * (1.0 + 1e-9) + 1e-12;
        let mut out = MeasuredField {
            z: z.to_vec(),
            t: Vec::with_capacity(z.len()),
            t_err: Vec::with_capacity(z.len()),
            weights: Vec::with_capacity(z.len()),
        };
        for i in 0..z.len() {
            let js: Vec<usize> = (0..z.len())
                .filter(|&j| (z[j] - z[i]).abs() <= reach && usable(j))
                .collect();
            if js.is_empty() {
                return Err(input(
                    format!("t_kin_bin at z = {:.3} D", z[i]),
                    format!(
                        "no bin within {:.3} D has a positive temperature with a positive error",
                        0.5 * width
                    ),
                ));
            }
            let w = 1.0 / js.len() as f64;
            out.t.push(w * js.iter().map(|&j| t[j]).sum::<f64>());
            out.t_err
                .push(w * js.iter().map(|&j| t_err[j] * t_err[j]).sum::<f64>().sqrt());
            out.weights.push(js.into_iter().map(|j| (j, w)).collect());
        }
        Ok(out)
    }

    /// The field as a [`TemperatureField`] (piecewise linear between the centres).
    pub fn field(&self) -> Result<TemperatureField, FieldFitError> {
        Ok(TemperatureField::Tabulated(TemperatureTable::new(
            self.z.clone(),
            self.t.clone(),
        )?))
    }

    /// The smoothed field from raw temperatures `t_raw` with the same weights.
    fn resmooth(&self, t_raw: &[f64]) -> Result<TemperatureField, FieldFitError> {
        let t: Vec<f64> = self
            .weights
            .iter()
            .map(|ws| ws.iter().map(|&(j, w)| w * t_raw[j]).sum())
            .collect();
        Ok(TemperatureField::Tabulated(TemperatureTable::new(
            self.z.clone(),
            t,
        )?))
    }
}

/// The global EOS (or any) in the measured field of a window, against its data.
#[derive(Debug, Clone)]
pub struct FieldFit {
    /// The smoothed field.
    pub field: MeasuredField,
    /// Model bin means over the window (dimensionless).
    pub model: Vec<f64>,
    /// The field's part of each bin's error, `sqrt((J Σ_T Jᵀ)_ii)` (dimensionless).
    pub model_err: Vec<f64>,
    /// `χ² = rᵀ C⁻¹ r` with the full covariance (module docs).
    pub chi2: f64,
    /// Bins compared (all degrees of freedom: nothing is fitted).
    pub n_points: usize,
    /// The model's floor density at the window's base (dimensionless).
    pub nu0: f64,
}

impl FieldFit {
    /// Each bin's total error, `sqrt(σ_nu² + model_err²)` (dimensionless).
    pub fn total_err(&self, nu_err: &[f64]) -> Vec<f64> {
        nu_err
            .iter()
            .zip(&self.model_err)
            .map(|(a, b)| a.hypot(*b))
            .collect()
    }
}

/// The profile of `mu_w` layers (`> 0`) based at `z_base` (`D`) in the field smoothed from
/// the window's `t_kin_bin`, compared with its bin means `nu` (errors `nu_err`) over
/// `edges` (`n + 1` increasing heights in `D`, `edges[0] = z_base` or above it).
#[allow(clippy::too_many_arguments)] // the window's data, its field and its mass
pub fn fit_measured_field(
    eos: &Eos,
    edges: &[f64],
    nu: &[f64],
    nu_err: &[f64],
    t_raw: &[f64],
    t_raw_err: &[f64],
    mu_w: f64,
    z_base: f64,
    smooth: f64,
) -> Result<FieldFit, FieldFitError> {
    let n = nu.len();
    if n == 0 || edges.len() != n + 1 || nu_err.len() != n {
        return Err(input(
            "window",
            format!(
                "{} edges for {n} bins and {} errors",
                edges.len(),
                nu_err.len()
            ),
        ));
    }
    if let Some(i) =
        (0..n).find(|&i| !(nu_err[i].is_finite() && nu_err[i] > 0.0 && nu[i].is_finite()))
    {
        return Err(input(
            format!("nu_err[{i}]"),
            "every bin needs a finite nu and an error > 0",
        ));
    }
    let z: Vec<f64> = edges.windows(2).map(|w| 0.5 * (w[0] + w[1])).collect();
    let field = MeasuredField::smooth(&z, t_raw, t_raw_err, smooth)?;
    let solve = |f: TemperatureField| -> Result<Vec<f64>, FieldFitError> {
        let p = FieldProfile::new(eos, mu_w, f, z_base)?;
        let mut m = Vec::with_capacity(n);
        p.bin_means(edges, &mut m);
        Ok(m)
    };
    let base = FieldProfile::new(eos, mu_w, field.field()?, z_base)?;
    let nu0 = base.nu0();
    let mut model = Vec::with_capacity(n);
    base.bin_means(edges, &mut model);
    // C = diag(σ_nu²) + Σ_j σ_j² J_j J_jᵀ over the raw bins that enter the field.
    let mut c = vec![0.0; n * n];
    for i in 0..n {
        c[i * n + i] = nu_err[i] * nu_err[i];
    }
    let mut used = vec![false; n];
    for ws in &field.weights {
        for &(j, _) in ws {
            used[j] = true;
        }
    }
    let mut raw = t_raw.to_vec();
    for j in (0..n).filter(|&j| used[j]) {
        let h = REL_STEP * t_raw[j];
        raw[j] = t_raw[j] + h;
        let m = solve(field.resmooth(&raw)?)?;
        raw[j] = t_raw[j];
        let col: Vec<f64> = m.iter().zip(&model).map(|(a, b)| (a - b) / h).collect();
        let s2 = t_raw_err[j] * t_raw_err[j];
        for a in 0..n {
            if col[a] == 0.0 {
                continue;
            }
            for b in 0..n {
                c[a * n + b] += s2 * col[a] * col[b];
            }
        }
    }
    let model_err: Vec<f64> = (0..n)
        .map(|i| (c[i * n + i] - nu_err[i] * nu_err[i]).max(0.0).sqrt())
        .collect();
    let r: Vec<f64> = nu.iter().zip(&model).map(|(a, b)| a - b).collect();
    let chi2 = quadratic_form(c, n, &r).ok_or(FieldFitError::Covariance)?;
    Ok(FieldFit {
        field,
        model,
        model_err,
        chi2,
        n_points: n,
        nu0,
    })
}

/// `rᵀ C⁻¹ r` for a symmetric positive definite `C` (`n × n`, row-major), by Cholesky
/// `C = L Lᵀ` and `|L⁻¹ r|²`; `None` if `C` is not positive definite.
pub fn quadratic_form(mut c: Vec<f64>, n: usize, r: &[f64]) -> Option<f64> {
    // In place: the lower triangle becomes L.
    for j in 0..n {
        let mut d = c[j * n + j];
        for k in 0..j {
            d -= c[j * n + k] * c[j * n + k];
        }
        if !(d > 0.0 && d.is_finite()) {
            return None;
        }
        let d = d.sqrt();
        c[j * n + j] = d;
        for i in j + 1..n {
            let mut s = c[i * n + j];
            for k in 0..j {
                s -= c[i * n + k] * c[j * n + k];
            }
            c[i * n + j] = s / d;
        }
    }
    // Forward substitution L y = r.
    let mut y = vec![0.0; n];
    for i in 0..n {
        let mut s = r[i];
        for k in 0..i {
            s -= c[i * n + k] * y[k];
        }
        y[i] = s / c[i * n + i];
    }
    Some(y.iter().map(|v| v * v).sum())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::eos::Model;
    use crate::profile::Profile;

    #[test]
    fn the_quadratic_form_matches_a_hand_inverse() {
        // C = [[4, 2], [2, 3]]: C⁻¹ = [[3, -2], [-2, 4]] / 8.
        let c = vec![4.0, 2.0, 2.0, 3.0];
        let r = [1.0, 2.0];
        let want = (3.0 * 1.0 - 2.0 * 2.0 * 1.0 * 2.0 + 4.0 * 4.0) / 8.0;
        let got = quadratic_form(c, 2, &r).unwrap();
        assert!((got - want).abs() < 1e-15, "{got} {want}");
        assert!(quadratic_form(vec![1.0, 2.0, 2.0, 1.0], 2, &r).is_none());
    }

    #[test]
    fn smoothing_is_a_running_mean_that_skips_unusable_bins() {
        let z = [0.25, 0.75, 1.25, 1.75, 2.25];
        let t = [1.0, 2.0, f64::NAN, 4.0, 5.0];
        let e = [0.1, 0.1, 0.1, 0.1, 0.1];
        let f = MeasuredField::smooth(&z, &t, &e, 1.0).unwrap();
        assert_eq!(f.t[0].to_bits(), 1.5f64.to_bits());
        assert_eq!(
            f.t[1].to_bits(),
            1.5f64.to_bits(),
            "the NaN bin is left out"
        );
        assert_eq!(f.t[2].to_bits(), 3.0f64.to_bits());
        assert!((f.t_err[2] - (0.02f64).sqrt() / 2.0).abs() < 1e-15);
        let raw = MeasuredField::smooth(&z, &[1.0, 2.0, 3.0, 4.0, 5.0], &e, 0.0).unwrap();
        assert_eq!(raw.t, vec![1.0, 2.0, 3.0, 4.0, 5.0]);
        let e = MeasuredField::smooth(&z, &[f64::NAN; 5], &e, 1.0).unwrap_err();
        assert!(e.to_string().contains("t_kin_bin at z = 0.250 D"), "{e}");
    }

    /// In a uniform measured field, the model is the isothermal profile, and data drawn
    /// from it with its own errors give χ² = Σ (r/σ_tot)² computed by hand only when the
    /// field error vanishes.
    #[test]
    fn a_uniform_field_gives_the_isothermal_profile_and_its_chi2() {
        let eos = Eos::with_model(Model::Luding);
        let (t, mu, z0) = (2.0, 10.0, 3.0);
        let edges: Vec<f64> = (0..=60).map(|i| z0 + 0.5 * i as f64).collect();
        let iso = Profile::new(&eos, mu, t, z0).unwrap();
        let mut want = Vec::new();
        iso.bin_means(&edges, &mut want);
        let n = want.len();
        let nu_err = vec![1e-3; n];
        let nu: Vec<f64> = want
            .iter()
            .enumerate()
            .map(|(i, m)| m + if i % 2 == 0 { 1e-3 } else { -1e-3 })
            .collect();
        let tiny = vec![1e-9; n];
        let f = fit_measured_field(&eos, &edges, &nu, &nu_err, &vec![t; n], &tiny, mu, z0, 2.5)
            .unwrap();
        let worst = f
            .model
            .iter()
            .zip(&want)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(worst < 1e-12, "{worst}");
        assert!((f.chi2 - n as f64).abs() < 1e-6 * n as f64, "{}", f.chi2);
        // A real field error lowers χ² and shows in model_err.
        let f2 = fit_measured_field(
            &eos,
            &edges,
            &nu,
            &nu_err,
            &vec![t; n],
            &vec![0.05; n],
            mu,
            z0,
            2.5,
        )
        .unwrap();
        assert!(
            f2.chi2 < f.chi2 && f2.model_err.iter().any(|&e| e > 1e-4),
            "{}",
            f2.chi2
        );
        // The floor force balance of the window's base: nu0 Z(nu0) T(z0) = (pi/4) mu.
        let lhs = f.nu0 * eos.z(f.nu0).unwrap() * t;
        assert!(
            (lhs - std::f64::consts::FRAC_PI_4 * mu).abs() < 1e-10 * lhs,
            "{lhs}"
        );
    }
}
