//! # lmfit-style fit reports
//!
//! [`report`] renders a [`FitResult`] in the layout of lmfit's `fit_report`:
//! `[[Model]]`, `[[Fit Statistics]]`, `[[Variables]]` (`value +/- err (pct%) (init = …)`,
//! `(fixed)` for fixed parameters) and `[[Correlations]]`, with a WARNING line when the fit
//! did not converge or its uncertainties could not be estimated.
//!
//! Units: `T` in `m g D`, `z0` in `D`.
//!
//! ## References
//! - M. Newville et al., LMFIT (doi:10.5281/zenodo.11813), `fit_report`.

use super::fit::FitResult;
use std::fmt::Write;

/// `v` to `digits` significant digits, `%g`-like (trailing zeros trimmed).
fn sig(v: f64, digits: usize) -> String {
    if !v.is_finite() || v == 0.0 {
        return format!("{v}");
    }
    let e = v.abs().log10().floor() as i32;
    if (-4..7).contains(&e) {
        let dec = (digits as i32 - 1 - e).max(0) as usize;
        let s = format!("{v:.dec$}");
        if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            s
        }
    } else {
        let s = format!("{v:.prec$e}", prec = digits - 1);
        match s.split_once('e') {
            Some((m, x)) if m.contains('.') => {
                format!("{}e{x}", m.trim_end_matches('0').trim_end_matches('.'))
            }
            _ => s,
        }
    }
}

/// A statistic with lmfit's precision (about 9 significant digits).
fn stat(v: f64) -> String {
    sig(v, 9)
}

/// The lmfit-style report of a fit. Correlations smaller than `min_correl` in magnitude
/// are not listed (lmfit's default is 0.1).
pub fn report(r: &FitResult, min_correl: f64) -> String {
    let mut s = String::new();
    let w = &mut s;
    // Writing into a String cannot fail.
    let _ = writeln!(w, "[[Model]]");
    let z0_desc = match r.z0_bounds {
        Some((lo, hi)) => format!("z0 free in [{}, {}] D", sig(lo, 7), sig(hi, 7)),
        None => format!("z0 = {} D fixed", sig(r.z0, 7)),
    };
    let _ = writeln!(
        w,
        "    Model(eos_profile_bin_means, eos={}, mu={} layers, z_base={} D, {z0_desc})",
        r.eos_model,
        sig(r.mu, 7),
        sig(r.z_base, 7)
    );
    let _ = writeln!(w, "[[Fit Statistics]]");
    let _ = writeln!(w, "    # fitting method   = Nelder-Mead (argmin)");
    let _ = writeln!(w, "    # function evals   = {}", r.n_evals);
    let _ = writeln!(w, "    # data points      = {}", r.n_points);
    let _ = writeln!(w, "    # variables        = {}", r.n_free);
    let _ = writeln!(w, "    chi-square         = {}", stat(r.chi_square));
    let _ = writeln!(w, "    reduced chi-square = {}", stat(r.reduced_chi_square));
    let _ = writeln!(w, "    Akaike info crit   = {}", stat(r.aic));
    let _ = writeln!(w, "    Bayesian info crit = {}", stat(r.bic));
    let _ = writeln!(
        w,
        "    # iterations       = {} ({} restarts)",
        r.iterations, r.restarts
    );
    let _ = writeln!(w, "    status             = {}", r.status);
    let _ = writeln!(w, "    wall time          = {} s", sig(r.wall_time, 3));
    if !r.converged {
        let _ = writeln!(
            w,
            "##  WARNING: the fit did NOT converge ({}); the values below are the best point found",
            r.status
        );
    }
    let errs_missing = r.temperature_err.is_none() || (r.z0_bounds.is_some() && r.z0_err.is_none());
    if errs_missing {
        let _ = writeln!(w, "##  Warning: uncertainties could not be estimated");
    }
    let _ = writeln!(w, "[[Variables]]");
    let var = |name: &str, value: f64, err: Option<f64>, init: f64| {
        let mut line = format!("    {name:<3} {}", sig(value, 9));
        if let Some(e) = err {
            let _ = write!(line, " +/- {}", sig(e, 8));
            if value != 0.0 {
                let _ = write!(line, " ({:.2}%)", (e / value).abs() * 100.0);
            }
        }
        let _ = write!(line, " (init = {})", sig(init, 7));
        line
    };
    let _ = writeln!(
        w,
        "{}",
        var("T:", r.temperature, r.temperature_err, r.t_init)
    );
    if r.z0_bounds.is_some() {
        let _ = writeln!(w, "{}", var("z0:", r.z0, r.z0_err, r.z0_init));
    } else {
        let _ = writeln!(w, "    {:<3} {} (fixed)", "z0:", sig(r.z0, 7));
    }
    if let Some(c) = r.correlation {
        if c.abs() >= min_correl {
            let _ = writeln!(
                w,
                "[[Correlations]] (unreported correlations are < {min_correl:.3})"
            );
            let _ = writeln!(w, "    C(T, z0) = {c:+.4}");
        }
    }
    s
}
