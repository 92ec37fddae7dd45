//! # Jackknife over time blocks: the blocking check of a fit's error
//!
//! A fit's reported error ([`mod@super::covariance`]) assumes that the bins' block errors are
//! right and the bins independent. Both fail when the profile fluctuates on times longer
//! than a block — at low temperature the few disks above the crystal do — and then the
//! error is too small. The jackknife over time blocks tests this without either
//! assumption: the whole estimator (window mass, fit) is redone on the profile of all
//! blocks but one group of contiguous blocks, and
//! `SE² = (G - 1)/G · Σ_g (θ_(-g) - θ̄)²` over the `G` groups (B. Efron and C. Stein,
//! Ann. Stat. 9, 586 (1981); for time series, H. Flyvbjerg and H. G. Petersen,
//! J. Chem. Phys. 91, 461 (1989), whose blocking check this is: the error should not grow
//! when the groups get longer).
//!
//! The blocks of a binning differ by at most one snapshot, so the equal-weight formula is
//! used; the leave-out profiles pool the remaining blocks weighted by their snapshots,
//! exactly as the full profile does. Units are the estimator's.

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

/// Delete-a-group jackknife standard error of `estimate` over `groups` of the blocks of
/// `values[bin][block]` (block weights `w`). `estimate` gets the pooled profile without
/// one group; `None` if it fails for any group, or with fewer than two groups.
pub fn jackknife_se(
    values: &[Vec<f64>],
    w: &[f64],
    groups: &[Range<usize>],
    mut estimate: impl FnMut(&[f64]) -> Option<f64>,
) -> Option<f64> {
    if groups.len() < 2 || values.iter().any(|v| v.len() != w.len()) {
        return None;
    }
    let mut th = Vec::with_capacity(groups.len());
    for g in groups {
        th.push(estimate(&pooled_without(values, w, g)).filter(|t| t.is_finite())?);
    }
    let n = th.len() as f64;
    let mean = th.iter().sum::<f64>() / n;
    let ss: f64 = th.iter().map(|t| (t - mean) * (t - mean)).sum();
    Some((ss * (n - 1.0) / n).sqrt())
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
        let jk = jackknife_se(&x, &w, &gs, |p| Some(p[0])).unwrap();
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
        let fine = jackknife_se(&x, &w, &groups(16, 16).unwrap(), est).unwrap();
        let coarse = jackknife_se(&x, &w, &groups(16, 8).unwrap(), est).unwrap();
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
        let r = jackknife_se(&x, &[1.0; 4], &gs, |p| {
            calls += 1;
            (p[0] < 2.6).then_some(p[0])
        });
        assert!(r.is_none());
        assert!(calls <= 4);
        assert!(jackknife_se(&x, &[1.0; 3], &gs, |p| Some(p[0])).is_none());
    }
}
