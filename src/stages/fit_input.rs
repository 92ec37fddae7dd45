//! # The input of a fit: stored profiles, the fit window, the jackknife over blocks
//!
//! [`profiles_of`] reads a run's binned profiles back from the `profiles` table,
//! [`window`] chooses the bins a fit uses (the rules are in [`super::fit`]'s docs), and
//! [`jackknife_t`] redoes the fit with time blocks left out, the blocking check of its
//! error ([`crate::analysis::jackknife`]). Reduced units: heights in `D`, temperatures in
//! `m g D`.

use std::f64::consts::FRAC_PI_4;

use super::fit::{FitSettings, FitWindow};
use super::{f64_col, f64_list_col, run_rows, str_col, Result, StageError};
use crate::analysis::fit::{fit, BinnedProfile, FitError, FitResult, ModelSpec};
use crate::analysis::jackknife::{groups, jackknife_se};
use crate::eos::Eos;
use crate::store::Store;

/// A profile as read back from the `profiles` table.
#[derive(Debug, Clone)]
pub struct StoredProfile {
    /// Its key.
    pub key: String,
    /// Its settings id.
    pub settings_id: String,
    /// Bin edges (`D`), `n + 1`.
    pub edges: Vec<f64>,
    /// `nu` per bin.
    pub nu: Vec<f64>,
    /// Errors per bin.
    pub nu_err: Vec<f64>,
    /// Mean centres per snapshot per bin.
    pub count_mean: Vec<f64>,
    /// `nu` of each time block, `[bin][block]` (empty for profiles written before the
    /// blocks were stored: no jackknife then).
    pub nu_blocks: Vec<Vec<f64>>,
    /// Snapshots of each block (empty as `nu_blocks`).
    pub block_snapshots: Vec<f64>,
    /// Snapshots and blocks.
    pub snapshots: f64,
    /// Blocks of the errors.
    pub blocks: f64,
    /// Run kinetic temperature and error (`m g D`).
    pub t_kin: (f64, f64),
    /// Kinetic temperature per bin and its error (`m g D`; NaN in bins without disks, or
    /// empty for an in-memory estimate without them).
    pub t_kin_bin: (Vec<f64>, Vec<f64>),
    /// Whether it was binned with slice-area fractions (`bin --area`).
    pub area: bool,
}

/// The profiles of a run, one per binning key.
pub fn profiles_of(store: &Store, run: &str, area: bool) -> Result<Vec<StoredProfile>> {
    let df = run_rows(store, super::bin::TABLE, run)?;
    if df.height() == 0 {
        return Err(StageError::run(
            run,
            "profiles",
            "no profile yet; run `frostbed bin` first",
        ));
    }
    let keys = str_col(&df, "key")?;
    let sids = str_col(&df, "settings_id")?;
    let bin = f64_col(&df, "bin")?;
    let (lo, hi) = (f64_col(&df, "z_lo")?, f64_col(&df, "z_hi")?);
    let areas = f64_col(&df, "nu_area")?;
    let (nu, err) = if area {
        let a = areas.clone();
        if a.iter().all(|v| v.is_nan()) {
            return Err(StageError::run(
                run,
                "profiles",
                "no slice-area fractions: bin with `frostbed bin --area` to fit them",
            ));
        }
        (a, f64_col(&df, "nu_area_err")?)
    } else {
        (f64_col(&df, "nu")?, f64_col(&df, "nu_err")?)
    };
    let cm = f64_col(&df, "count_mean")?;
    let blocks_col = if area { "nu_area_blocks" } else { "nu_blocks" };
    let nu_blocks = f64_list_col(&df, blocks_col)?;
    let block_snaps = f64_list_col(&df, "block_snapshots")?;
    let (ns, nb) = (f64_col(&df, "n_snapshots")?, f64_col(&df, "blocks")?);
    let (tk, tke) = (f64_col(&df, "t_kin")?, f64_col(&df, "t_kin_err")?);
    let nan_col = |c: &str| f64_col(&df, c).unwrap_or_else(|_| vec![f64::NAN; df.height()]);
    let (tb, tbe) = (nan_col("t_kin_bin"), nan_col("t_kin_bin_err"));
    let mut uniq: Vec<String> = keys.clone();
    uniq.sort();
    uniq.dedup();
    let mut out = Vec::new();
    for k in uniq {
        let mut idx: Vec<usize> = (0..df.height()).filter(|&i| keys[i] == k).collect();
        idx.sort_by(|&a, &b| bin[a].total_cmp(&bin[b]));
        let i0 = idx[0];
        let mut edges: Vec<f64> = idx.iter().map(|&i| lo[i]).collect();
        edges.push(hi[*idx.last().expect("non-empty")]);
        out.push(StoredProfile {
            key: k,
            settings_id: sids[i0].clone(),
            edges,
            nu: idx.iter().map(|&i| nu[i]).collect(),
            nu_err: idx.iter().map(|&i| err[i]).collect(),
            count_mean: idx.iter().map(|&i| cm[i]).collect(),
            nu_blocks: match (&nu_blocks, &block_snaps) {
                (Some(v), Some(_)) => idx.iter().map(|&i| v[i].clone()).collect(),
                _ => Vec::new(),
            },
            block_snapshots: block_snaps
                .as_ref()
                .map_or_else(Vec::new, |b| b[i0].clone()),
            snapshots: ns[i0],
            blocks: nb[i0],
            t_kin: (tk[i0], tke[i0]),
            t_kin_bin: (
                idx.iter().map(|&i| tb[i]).collect(),
                idx.iter().map(|&i| tbe[i]).collect(),
            ),
            area: idx.iter().any(|&i| !areas[i].is_nan()),
        });
    }
    Ok(out)
}

/// The fit window of a profile: bin index range `[a, b)`, the model's base `z_b` (`D`)
/// and mass above it `mu_w` (layers).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Window {
    /// First bin.
    pub first: usize,
    /// One past the last bin.
    pub end: usize,
    /// Base of the model profile (`D`).
    pub z_base: f64,
    /// Mass above the base (layers).
    pub mu: f64,
}

/// Choose the fit window of a profile (see the module docs).
pub fn window(p: &StoredProfile, s: &FitSettings, run: &str) -> Result<Window> {
    let n = p.nu.len();
    let lo = |i: usize| p.edges[i];
    let hi = |i: usize| p.edges[i + 1];
    // Top of the ordered region (`D`), when the fluid window starts above one.
    let mut ordered_top = None;
    let mut first = match s.z_lo {
        Some(z) => (0..n).find(|&i| lo(i) >= z - 1e-12).unwrap_or(n),
        None => {
            let mut f = (0..n)
                .find(|&i| lo(i) >= s.floor_exclusion - 1e-12)
                .unwrap_or(n);
            if s.window == FitWindow::Fluid && s.ordered_nu < 1.0 {
                let mid: Vec<f64> = (0..n).map(|i| 0.5 * (lo(i) + hi(i))).collect();
                let smooth = |i: usize| {
                    let (mut a, mut w) = (0.0, 0.0);
                    for j in 0..n {
                        if (mid[j] - mid[i]).abs() <= 1.0 + 1e-12 {
                            a += p.nu[j] * (hi(j) - lo(j));
                            w += hi(j) - lo(j);
                        }
                    }
                    a / w
                };
                if let Some(k) = (0..n).rev().find(|&i| smooth(i) >= s.ordered_nu) {
                    let z = hi(k) + s.interface_exclusion;
                    ordered_top = Some(hi(k));
                    f = f.max((0..n).find(|&i| lo(i) >= z - 1e-12).unwrap_or(n));
                }
            }
            f
        }
    };
    // Skip leading bins without a usable error (e.g. an empty bin at the floor, or between
    // crystal rows below a hand-set --z-lo), before the window grows from its first bin.
    while first < n && !(p.nu_err[first].is_finite() && p.nu_err[first] > 0.0) {
        first += 1;
    }
    let min_mean = s.min_count * p.blocks / p.snapshots.max(1.0);
    let mut end = first;
    while end < n {
        let past_hi = s.z_hi.is_some_and(|z| hi(end) > z + 1e-12);
        let thin = s.z_hi.is_none() && p.count_mean[end] < min_mean;
        let bad = !(p.nu_err[end].is_finite() && p.nu_err[end] > 0.0);
        if past_hi || thin || bad {
            break;
        }
        end += 1;
    }
    if end < first + 3 {
        if let Some(top) = ordered_top {
            return Err(StageError::run(
                run,
                "fit window",
                format!(
                    "too little fluid for an honest error: the ordered region (2 D-averaged nu >= {}) \
                     reaches z = {top} D, and above it and its {} D interface exclusion only {} \
                     usable bin(s) remain (3 needed); fit the whole bed with the global EOS \
                     (--ordered-nu 1) or compare the models over it (--window bed --area)",
                    s.ordered_nu,
                    s.interface_exclusion,
                    end - first
                ),
            ));
        }
        return Err(StageError::run(
            run,
            "fit window",
            format!(
                "only {} usable bin(s) between z = {} and the top of the data; lower --floor-exclusion/--ordered-nu or set --z-lo/--z-hi",
                end.saturating_sub(first),
                p.edges[first.min(n)]
            ),
        ));
    }
    Ok(Window {
        first,
        end,
        z_base: lo(first).max(0.5),
        mu: layers_above(&p.edges, &p.nu, first),
    })
}

/// The mass (layers) of the profile `nu` on `edges` from bin `first` up:
/// `(4/pi) Σ nu_i w_i`.
pub fn layers_above(edges: &[f64], nu: &[f64], first: usize) -> f64 {
    let mass: f64 = (first..nu.len())
        .map(|i| nu[i] * (edges[i + 1] - edges[i]))
        .sum();
    mass / FRAC_PI_4
}

/// Fit the densities `nu` (the profile's own, or a leave-out pooling of its blocks) on the
/// bins of window `w`, with `p`'s errors and the model's mass `mu` (layers) above the base.
pub fn fit_window(
    p: &StoredProfile,
    nu: &[f64],
    w: &Window,
    mu: f64,
    s: &FitSettings,
    eos: &Eos,
) -> std::result::Result<FitResult, FitError> {
    let data = BinnedProfile {
        edges: &p.edges[w.first..=w.end],
        nu: &nu[w.first..w.end],
        nu_err: &p.nu_err[w.first..w.end],
    };
    let mut spec = ModelSpec::new(eos, mu, w.z_base);
    if s.free_z0 {
        spec = spec.with_free_z0(s.z0_range);
    }
    fit(&data, &spec, &s.options)
}

/// Jackknife errors of `T_fit` over the profile's time blocks (`m g D`); `None` where a
/// leave-out fit failed or the profile has too few blocks.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct JackknifeErrors {
    /// One block left out at a time.
    pub blocks: Option<f64>,
    /// A quarter of the blocks (a quarter of the production) left out at a time.
    pub quarters: Option<f64>,
}

/// The jackknife errors of the fit of profile `p` in window `w` whose full fit gave
/// `t_full` (`m g D`; none without a converged full fit: then no errors; the blocking
/// check: see [`crate::analysis::jackknife`]). Each
/// leave-out profile is fitted as the full one — same bins, base and errors, its own mass
/// above the base.
pub fn jackknife_t(
    p: &StoredProfile,
    w: &Window,
    s: &FitSettings,
    eos: &Eos,
    t_full: Option<f64>,
) -> JackknifeErrors {
    let b = p.block_snapshots.len();
    let Some(t_full) = t_full.filter(|_| p.nu_blocks.len() == p.nu.len() && b >= 4) else {
        return JackknifeErrors::default();
    };
    let est = |nu: &[f64]| {
        let r = fit_window(p, nu, w, layers_above(&p.edges, nu, w.first), s, eos).ok()?;
        r.converged.then_some(r.temperature)
    };
    let jk = |g: usize| {
        groups(b, g).and_then(|gs| jackknife_se(&p.nu_blocks, &p.block_snapshots, &gs, t_full, est))
    };
    JackknifeErrors {
        blocks: jk(b),
        quarters: jk(4),
    }
}
