//! # Jackknife over time blocks: the blocking check of a fit's error
//!
//! A fit's reported error ([`mod@super::covariance`]) assumes that the bins' block errors are
//! right and the bins independent. Both fail when the profile fluctuates on times longer
//! than a block — at low temperature the few disks above the crystal do — and then the
//! error is too small. The jackknife over time blocks tests this without either
//! assumption: the whole estimator (window mass, fit) is redone on the profile of all
//! blocks but one group of contiguous blocks. With `n` snapshots in all, `m_g` in group
//! `g`, `h_g = n/m_g`, the full estimate `θ` and the leave-out estimates `θ_(-g)`, the
//! weighted delete-a-group jackknife (L. Busing, E. Meijer and R. van der Leeden,
//! Stat. Comput. 9, 3 (1999)) has pseudovalues `θ~_g = h_g θ - (h_g - 1) θ_(-g)`, the
//! estimate `θ_J = G θ - Σ_g (1 - m_g/n) θ_(-g)` and
//! `SE² = (1/G) Σ_g (θ~_g - θ_J)² / (h_g - 1)` over the `G` groups. For equal groups it is
//! the usual `(G - 1)/G · Σ_g (θ_(-g) - θ̄)²` (B. Efron and C. Stein, Ann. Stat. 9, 586
//! (1981)); for unequal ones (blocks not a multiple of the groups, blocks of unequal
//! snapshots) it stays unbiased for a weighted mean, where the equal-weight formula is not.
//! For time series this is the blocking check of H. Flyvbjerg and H. G. Petersen,
//! J. Chem. Phys. 91, 461 (1989): the error should not grow when the groups get longer.
//!
//! The leave-out profiles pool the remaining blocks weighted by their snapshots, exactly
//! as the full profile does. Units are the estimator's.

use std::ops::Range;

/// `groups` contiguous groups of `blocks` blocks, of sizes differing by at most one
/// (`None` unless `2 <= groups <= blocks`).
pub fn groups(blocks: usize, groups: usize) -> Option<Vec<Range<usize>>> {
    (groups >= 2 && groups <= blocks).then(|| {
        (0..groups)
            .map(|g| (g * blocks / groups)..((g + 1) * blocks / groups))
            .collect()
    })
}

/// Per bin, the mean over the blocks outside `skip` of `values[bin][block]`, weighted by
/// the blocks' snapshots `w` (NaN for a bin when the remaining blocks have no snapshots).
pub fn pooled_without(values: &[Vec<f64>], w: &[f64], skip: &Range<usize>) -> Vec<f64> {
    let wsum: f64 = (0..w.len())
        .filter(|b| !skip.contains(b))
        .map(|b| w[b])
        .sum();
    values
        .iter()
        .map(|v| {
            let s: f64 = (0..w.len())
                .filter(|b| !skip.contains(b))
                .map(|b| w[b] * v[b])
                .sum();
            s / wsum
        })
        .collect()
}

/// Weighted delete-a-group jackknife standard error of `estimate` over `groups` of the
/// blocks of `values[bin][block]` (block weights `w`, e.g. their snapshots), around the
/// full estimate `full` (`estimate` of the profile of all blocks). `estimate` gets the
/// pooled profile without one group. The groups must partition the blocks in order (as
/// [`groups`] gives them). `None` if `estimate` fails for any group, with fewer than two
/// groups, groups that do not partition the blocks, or a group with no weight or all of it.
pub fn jackknife_se(
    values: &[Vec<f64>],
    w: &[f64],
    groups: &[Range<usize>],
    full: f64,
    mut estimate: impl FnMut(&[f64]) -> Option<f64>,
) -> Option<f64> {
    let cov = jackknife_cov(values, w, groups, &[full], |p| estimate(p).map(|t| vec![t]))?;
    Some(cov[0].sqrt())
}

/// The same jackknife for an estimator of several parameters: their covariance matrix
/// (`k × k`, row-major, `k = full.len()`; the units of the parameters' products), from the
/// same pseudovalues. `None` as for [`jackknife_se`], or when `estimate` returns another
/// number of parameters or a non-finite one.
pub fn jackknife_cov(
    values: &[Vec<f64>],
    w: &[f64],
    groups: &[Range<usize>],
    full: &[f64],
    mut estimate: impl FnMut(&[f64]) -> Option<Vec<f64>>,
) -> Option<Vec<f64>> {
    jackknife_cov_by_group(values, w, groups, full, |p, _| estimate(p))
}

/// [`jackknife_cov`] with `estimate` also told which group is left out (for an estimator
/// that uses more of the blocks than their pooled mean, e.g. their standard errors as
/// weights: the leave-out must recompute them).
pub fn jackknife_cov_by_group(
    values: &[Vec<f64>],
    w: &[f64],
    groups: &[Range<usize>],
    full: &[f64],
    mut estimate: impl FnMut(&[f64], &Range<usize>) -> Option<Vec<f64>>,
) -> Option<Vec<f64>> {
    let partition = groups.first().is_some_and(|g| g.start == 0)
        && groups.windows(2).all(|p| p[0].end == p[1].start)
        && groups.last().is_some_and(|g| g.end == w.len());
    let k = full.len();
    if groups.len() < 2
        || !partition
        || k == 0
        || full.iter().any(|f| !f.is_finite())
        || values.iter().any(|v| v.len() != w.len())
    {
        return None;
    }
    let n: f64 = w.iter().sum();
    let mut parts = Vec::with_capacity(groups.len());
    for g in groups {
        let m: f64 = w[g.clone()].iter().sum();
        if !(m > 0.0 && m < n) {
            return None;
        }
        let t = estimate(&pooled_without(values, w, g), g)
            .filter(|t| t.len() == k && t.iter().all(|v| v.is_finite()))?;
        parts.push((n / m, t));
    }
    let gn = parts.len() as f64;
    // θ_J and the pseudovalues, written around `full` so that nothing cancels:
    // θ~_g - θ_J = (h_g - 1)(full - θ_(-g)) - Σ_k (1 - 1/h_k)(full - θ_(-k)).
    let shift: Vec<f64> = (0..k)
        .map(|a| {
            parts
                .iter()
                .map(|(h, t)| (1.0 - 1.0 / h) * (full[a] - t[a]))
                .sum()
        })
        .collect();
    let mut cov = vec![0.0; k * k];
    for (h, t) in &parts {
        let d: Vec<f64> = (0..k)
            .map(|a| (h - 1.0) * (full[a] - t[a]) - shift[a])
            .collect();
        for a in 0..k {
            for b in 0..k {
                cov[a * k + b] += d[a] * d[b] / (h - 1.0) / gn;
            }
        }
    }
    Some(cov)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::binning::block_mean_se;

    #[test]
    fn groups_cover_the_blocks_in_order() {
        assert_eq!(groups(16, 4).unwrap(), vec![0..4, 4..8, 8..12, 12..16]);
        assert_eq!(groups(10, 4).unwrap(), vec![0..2, 2..5, 5..7, 7..10]);
        assert_eq!(groups(5, 5).unwrap().len(), 5);
        assert!(groups(3, 4).is_none() && groups(8, 1).is_none());
    }

    /// For the mean of equal blocks the jackknife is exactly the block standard error.
    #[test]
    fn the_jackknife_of_a_mean_is_its_block_error() {
        let x = vec![vec![1.0, 2.5, 0.5, 4.0, 3.0, 2.0]];
        let w = vec![10.0; 6];
        let gs = groups(6, 6).unwrap();
        let full = pooled_without(&x, &w, &(0..0))[0];
        let jk = jackknife_se(&x, &w, &gs, full, |p| Some(p[0])).unwrap();
        let se = block_mean_se(&x[0], &w).1.unwrap();
        assert!((jk - se).abs() < 1e-14 * se, "{jk} vs {se}");
        // Leaving a block out pools the others with their weights.
        let p = pooled_without(&x, &[1.0, 1.0, 2.0, 0.0, 0.0, 0.0], &(0..1));
        assert!((p[0] - (2.5 + 2.0 * 0.5) / 3.0).abs() < 1e-15);
    }

    /// Blocks that repeat in pairs (a correlation longer than one block): one-block
    /// groups see half as many independent values, and give a smaller error than groups
    /// of two, which are independent; the ratio is exact here.
    #[test]
    fn pairs_of_equal_blocks_show_in_the_longer_groups() {
        let pairs = [1.0, 4.0, 2.0, 7.0, 3.0, 5.0, 6.0, 0.0];
        let x = vec![pairs.iter().flat_map(|&v| [v, v]).collect::<Vec<f64>>()];
        let w = vec![1.0; 16];
        let est = |p: &[f64]| Some(p[0]);
        let full = pooled_without(&x, &w, &(0..0))[0];
        let fine = jackknife_se(&x, &w, &groups(16, 16).unwrap(), full, est).unwrap();
        let coarse = jackknife_se(&x, &w, &groups(16, 8).unwrap(), full, est).unwrap();
        // Block SE of 16 values, each pair counted twice: sqrt(S/(16·15)) with S twice the
        // pairs' sum of squares; of the 8 pairs: sqrt(S/2/(8·7)).
        let ratio = coarse / fine;
        let expect = ((16.0 * 15.0) / (2.0 * 8.0 * 7.0_f64)).sqrt();
        assert!((ratio - expect).abs() < 1e-12, "{ratio} vs {expect}");
        assert!(ratio > 1.4);
    }

    #[test]
    fn a_failed_estimate_gives_no_error() {
        let x = vec![vec![1.0, 2.0, 3.0, 4.0]];
        let gs = groups(4, 4).unwrap();
        let mut calls = 0;
        let r = jackknife_se(&x, &[1.0; 4], &gs, 2.5, |p| {
            calls += 1;
            (p[0] < 2.6).then_some(p[0])
        });
        assert!(r.is_none());
        assert!(calls <= 4);
        assert!(jackknife_se(&x, &[1.0; 3], &gs, 2.5, |p| Some(p[0])).is_none());
        // Groups that leave a block out, or overlap, are no partition.
        let ok = |p: &[f64]| Some(p[0]);
        assert!(jackknife_se(&x, &[1.0; 4], &[0..2, 2..3], 2.5, ok).is_none());
        assert!(jackknife_se(&x, &[1.0; 4], &[0..3, 2..4], 2.5, ok).is_none());
        assert!(jackknife_se(&x, &[1.0; 4], &[0..2, 2..4], 2.5, ok).is_some());
        // A group of no weight has no pseudovalue.
        assert!(jackknife_se(&x, &[0.0, 0.0, 1.0, 1.0], &[0..2, 2..4], 3.5, ok).is_none());
        assert!(jackknife_se(&x, &[1.0; 4], &gs, f64::NAN, ok).is_none());
    }

    /// For a weighted mean over unequal groups the pseudovalues are the groups' own means,
    /// and the weighted jackknife is exactly `(1/G) Σ_g m_g (x_g - x̄)² / (n - m_g)`, whose
    /// expectation for independent snapshots of variance `σ²` is the true `σ²/n`. The
    /// equal-weight formula gives a different, biased value on the same groups.
    #[test]
    fn unequal_groups_of_a_weighted_mean() {
        let x = vec![vec![1.0, 2.5, 0.5, 4.0, 3.0, 2.0, 5.5, 1.5, 3.5, 0.0]];
        let w = vec![9.0, 10.0, 10.0, 9.0, 10.0, 11.0, 10.0, 10.0, 9.0, 10.0];
        let gs = groups(10, 4).unwrap();
        let n: f64 = w.iter().sum();
        let full = pooled_without(&x, &w, &(0..0))[0];
        let jk = jackknife_se(&x, &w, &gs, full, |p| Some(p[0])).unwrap();
        let mut ss = 0.0;
        let mut loo = Vec::new();
        for g in &gs {
            let m: f64 = w[g.clone()].iter().sum();
            let xg: f64 = g.clone().map(|b| w[b] * x[0][b]).sum::<f64>() / m;
            ss += m * (xg - full).powi(2) / (n - m);
            loo.push(pooled_without(&x, &w, g)[0]);
        }
        let expect = (ss / gs.len() as f64).sqrt();
        assert!((jk - expect).abs() < 1e-13 * expect, "{jk} vs {expect}");
        let mean = loo.iter().sum::<f64>() / 4.0;
        let equal = (0.75 * loo.iter().map(|t| (t - mean).powi(2)).sum::<f64>()).sqrt();
        assert!((equal - jk).abs() > 1e-3 * jk, "{equal} vs {jk}");
    }

    /// Over many independent samples of unit variance, `n SE²` of the mean averages 1 with
    /// the weighted formula; the equal-weight one is 4% high for 6 blocks in 4 groups of
    /// 1, 2, 1, 2 (the mean of `n SE²` over 100 000 trials scatters by about 0.3%).
    #[test]
    fn the_weighted_jackknife_of_a_mean_is_unbiased() {
        use crate::sim::streams::{Draws, SimRng};
        use rand::SeedableRng;
        let mut rng = SimRng::seed_from_u64(7);
        let w = vec![1.0; 6];
        let gs = groups(6, 4).unwrap();
        let (trials, mut weighted, mut equal) = (100_000, 0.0, 0.0);
        for _ in 0..trials {
            let x = vec![(0..6).map(|_| rng.normal_pair().0).collect::<Vec<f64>>()];
            let full = pooled_without(&x, &w, &(0..0))[0];
            let jk = jackknife_se(&x, &w, &gs, full, |p| Some(p[0])).unwrap();
            weighted += 6.0 * jk * jk;
            let loo: Vec<f64> = gs.iter().map(|g| pooled_without(&x, &w, g)[0]).collect();
            let mean = loo.iter().sum::<f64>() / 4.0;
            equal += 6.0 * 0.75 * loo.iter().map(|t| (t - mean).powi(2)).sum::<f64>();
        }
        let (weighted, equal) = (weighted / trials as f64, equal / trials as f64);
        assert!((weighted - 1.0).abs() < 0.015, "weighted {weighted}");
        assert!(equal > 1.025, "equal-weight {equal}");
    }

    /// For equal groups the weighted formula is the usual one, whatever the estimator.
    #[test]
    fn equal_groups_give_the_usual_jackknife() {
        let x = vec![vec![1.0, 2.5, 0.5, 4.0, 3.0, 2.0, 5.5, 1.5]];
        let w = vec![3.0; 8];
        let gs = groups(8, 4).unwrap();
        let est = |p: &[f64]| Some(p[0].exp());
        let full = pooled_without(&x, &w, &(0..0))[0].exp();
        let jk = jackknife_se(&x, &w, &gs, full, est).unwrap();
        let loo: Vec<f64> = gs
            .iter()
            .map(|g| pooled_without(&x, &w, g)[0].exp())
            .collect();
        let mean = loo.iter().sum::<f64>() / 4.0;
        let usual = (0.75 * loo.iter().map(|t| (t - mean).powi(2)).sum::<f64>()).sqrt();
        assert!((jk - usual).abs() < 1e-12 * usual, "{jk} vs {usual}");
    }

    /// The covariance's diagonal is the scalar jackknife of each parameter; the
    /// off-diagonal of two copies of one estimate is its variance.
    #[test]
    fn the_covariance_jackknife_agrees_with_the_scalar_one() {
        let x = vec![vec![1.0, 2.5, 0.5, 4.0, 3.0, 2.0, 5.5, 1.5, 3.5, 0.0]];
        let w = vec![9.0, 10.0, 10.0, 9.0, 10.0, 11.0, 10.0, 10.0, 9.0, 10.0];
        let gs = groups(10, 4).unwrap();
        let full = pooled_without(&x, &w, &(0..0))[0];
        let se = jackknife_se(&x, &w, &gs, full, |p| Some(p[0])).unwrap();
        let se2 = jackknife_se(&x, &w, &gs, full.exp(), |p| Some(p[0].exp())).unwrap();
        let c = jackknife_cov(&x, &w, &gs, &[full, full.exp()], |p| {
            Some(vec![p[0], p[0].exp()])
        })
        .unwrap();
        assert!((c[0].sqrt() - se).abs() < 1e-14 * se);
        assert!((c[3].sqrt() - se2).abs() < 1e-13 * se2);
        assert_eq!(c[1].to_bits(), c[2].to_bits());
        assert!(c[1] > 0.0 && c[1] <= (c[0] * c[3]).sqrt() * (1.0 + 1e-12));
        assert!(jackknife_cov(&x, &w, &gs, &[full], |p| Some(vec![p[0], 1.0])).is_none());
    }
}
