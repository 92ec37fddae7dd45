//! # Density profiles from disk heights, with block-averaged errors
//!
//! The `bin` stage turns snapshots into a time-averaged density profile. This module is
//! its numerical core; it never touches files. Reduced units throughout: heights in `D`,
//! velocities in `sqrt(g D)`, temperatures in `m g D`.
//!
//! ## Estimators
//! For a bed of width `L` and bins `[z_lo + k w, z_lo + (k+1) w)`:
//! - **centre counts**: `nu_k = (pi/4) <n_k> / (L w)`, with `n_k` the number of disk
//!   centres in bin `k` of one snapshot;
//! - **exact slice area** (optional): `nu_k = <A_k> / (L w)`, with `A_k` the summed area
//!   of the disk slices inside the slab (a disk of diameter 1 spans up to
//!   `ceil(1/w) + 1` bins; see [`slice_area_below`]);
//! - **kinetic temperature** of a bin: `T_k = <v^2>/2` over the disks whose centre is in
//!   the bin (translational, 2D, `m = 1`), and of the run: the same over all disks.
//!
//! ## Errors: block averaging
//! Successive snapshots are correlated, so the standard error comes from block
//! averaging (H. Flyvbjerg and H. G. Petersen, J. Chem. Phys. 91, 461 (1989)): the
//! snapshots are split in time order into `B` contiguous blocks of (nearly) equal size,
//! each block gives its own estimate `x_b` with weight `w_b` (its share of snapshots or,
//! for ratio estimators such as `T_k`, of samples), and
//! `SE^2 = B/(B-1) · Σ_b w_b^2 (x_b - x̄)^2` (for equal weights, the familiar
//! `Σ (x_b - x̄)^2 / (B (B-1))`). Blocks must be longer than the correlation time for
//! this to be unbiased; the default `B = 16` leaves blocks of many correlation times in
//! production runs of the shipped scenes.

use std::f64::consts::FRAC_PI_4;

/// Area (in `D^2`) of the part of a disk of diameter 1 lying below height `h` measured
/// from its centre: `0` for `h <= -1/2`, `pi/4` for `h >= 1/2`.
///
/// The smaller side is a circular segment of height `d = r - |h|` (`r = 1/2`):
/// `r^2 θ - (r - d) sqrt(d (2r - d))` with `θ = acos(1 - d/r) = 2 asin(sqrt(d/(2r)))`
/// (the `asin` form avoids `acos` near 1); the larger side is `pi/4` minus it. The
/// absolute error is a few ulp of `pi/4`, which is what matters when slice areas are
/// summed into bins.
pub fn slice_area_below(h: f64) -> f64 {
    const R: f64 = 0.5;
    if h <= -R {
        return 0.0;
    }
    if h >= R {
        return FRAC_PI_4;
    }
    let d = R - h.abs(); // segment height, in (0, r]
    let half_chord = (d * (2.0 * R - d)).max(0.0).sqrt();
    let theta = 2.0 * (d / (2.0 * R)).sqrt().min(1.0).asin();
    let seg = R * R * theta - (R - d) * half_chord;
    if h > 0.0 {
        FRAC_PI_4 - seg
    } else {
        seg
    }
}

/// Settings of a binning (all recorded with the result).
#[derive(Debug, Clone, PartialEq)]
pub struct BinSpec {
    /// Bin width `w` (`D`), > 0.
    pub width: f64,
    /// Height of the lower edge of bin 0 (`D`); the floor is at 0.
    pub z_origin: f64,
    /// Bed width `L` (`D`), > 0.
    pub bed_width: f64,
    /// Number of blocks for the error estimate, >= 2.
    pub blocks: usize,
    /// Also accumulate the exact area fraction of disk slices.
    pub area: bool,
}

/// Per-(block, bin) sums, grown as bins appear.
#[derive(Debug, Clone)]
pub struct Accumulator {
    spec: BinSpec,
    /// Snapshots per block.
    snaps: Vec<u64>,
    /// Centre counts, `[bin][block]`.
    counts: Vec<Vec<f64>>,
    /// Sum of `v^2` of centres in the bin, `[bin][block]`.
    v2: Vec<Vec<f64>>,
    /// Sum of slice areas in the bin (`D^2`), `[bin][block]`, when `spec.area`.
    areas: Vec<Vec<f64>>,
}

/// One bin of an estimated profile.
#[derive(Debug, Clone, PartialEq)]
pub struct BinEstimate {
    /// Bin index (0 = lowest).
    pub index: usize,
    /// Lower and upper edge (`D`).
    pub z_lo: f64,
    /// Upper edge (`D`).
    pub z_hi: f64,
    /// Area fraction from centre counts (1).
    pub nu: f64,
    /// Its block standard error (1).
    pub nu_err: f64,
    /// Area fraction from exact slice areas (1), when requested.
    pub nu_area: Option<f64>,
    /// Its block standard error (1).
    pub nu_area_err: Option<f64>,
    /// `nu` of each block (1): the time blocks of the error, for the jackknife of a fit
    /// (`0` in a block without snapshots).
    pub nu_blocks: Vec<f64>,
    /// Slice-area `nu` of each block (1), when requested.
    pub nu_area_blocks: Option<Vec<f64>>,
    /// Mean number of centres in the bin per snapshot (1).
    pub count_mean: f64,
    /// Total number of centre samples in the bin over all snapshots (1).
    pub samples: u64,
    /// Kinetic temperature of the disks in the bin, `<v^2>/2` (`m g D`); `None` if empty.
    pub t_kin: Option<f64>,
    /// Its block standard error (`m g D`); `None` with fewer than two non-empty blocks.
    pub t_kin_err: Option<f64>,
}

/// The estimated profile of one run.
#[derive(Debug, Clone, PartialEq)]
pub struct ProfileEstimate {
    /// Bins from the lowest up to the highest occupied one.
    pub bins: Vec<BinEstimate>,
    /// Snapshots used (1).
    pub snapshots: u64,
    /// Snapshots in each time block (1).
    pub block_snapshots: Vec<u64>,
    /// Kinetic temperature of the run, `<v^2>/2` over all disks and snapshots (`m g D`).
    pub t_kin: f64,
    /// Its block standard error (`m g D`).
    pub t_kin_err: f64,
    /// Mean number of disks per snapshot (1).
    pub disks_mean: f64,
}

/// Weighted mean and block standard error of block estimates `x_b` with weights `w_b`
/// (not necessarily normalised). Blocks with zero weight are skipped. `None` for the
/// error with fewer than two non-empty blocks.
pub fn block_mean_se(x: &[f64], w: &[f64]) -> (f64, Option<f64>) {
    let wsum: f64 = w.iter().sum();
    if wsum <= 0.0 {
        return (f64::NAN, None);
    }
    let mean = x
        .iter()
        .zip(w)
        .filter(|(_, &wb)| wb > 0.0)
        .map(|(&xb, &wb)| xb * wb)
        .sum::<f64>()
        / wsum;
    let used = w.iter().filter(|&&wb| wb > 0.0).count();
    if used < 2 {
        return (mean, None);
    }
    let s: f64 = x
        .iter()
        .zip(w)
        .filter(|(_, &wb)| wb > 0.0)
        .map(|(&xb, &wb)| {
            let f = wb / wsum;
            f * f * (xb - mean) * (xb - mean)
        })
        .sum();
    let b = used as f64;
    (mean, Some((s * b / (b - 1.0)).sqrt()))
}

impl Accumulator {
    /// An empty accumulator; `snaps_per_block[b]` is the number of snapshots in block `b`.
    pub fn new(spec: BinSpec, snaps_per_block: Vec<u64>) -> Self {
        Accumulator {
            spec,
            snaps: snaps_per_block,
            counts: Vec::new(),
            v2: Vec::new(),
            areas: Vec::new(),
        }
    }

    /// The settings.
    pub fn spec(&self) -> &BinSpec {
        &self.spec
    }

    fn grow(&mut self, bin: usize) {
        let nb = self.snaps.len();
        while self.counts.len() <= bin {
            self.counts.push(vec![0.0; nb]);
            self.v2.push(vec![0.0; nb]);
            if self.spec.area {
                self.areas.push(vec![0.0; nb]);
            }
        }
    }

    /// Add pre-aggregated centre counts: `n` centres with summed `v^2` in `(block, bin)`.
    pub fn add_counts(&mut self, block: usize, bin: usize, n: f64, v2: f64) {
        self.grow(bin);
        self.counts[bin][block] += n;
        self.v2[bin][block] += v2;
    }

    /// Add the slice areas of one disk with centre height `z` (`D`) in `block`.
    pub fn add_disk_area(&mut self, block: usize, z: f64) {
        let (w, z0) = (self.spec.width, self.spec.z_origin);
        let lo = ((z - 0.5 - z0) / w).floor().max(0.0) as usize;
        let hi = ((z + 0.5 - z0) / w).floor();
        if hi < 0.0 {
            return;
        }
        let hi = hi as usize;
        self.grow(hi);
        for k in lo..=hi {
            let a = z0 + k as f64 * w - z;
            let b = a + w;
            let area = slice_area_below(b) - slice_area_below(a);
            self.areas[k][block] += area;
        }
    }

    /// The profile estimate.
    // The loops run over blocks and index several per-block arrays at once.
    #[allow(clippy::needless_range_loop)]
    pub fn finish(&self) -> ProfileEstimate {
        let spec = &self.spec;
        let nb = self.snaps.len();
        let n_snap: u64 = self.snaps.iter().sum();
        let snaps_f: Vec<f64> = self.snaps.iter().map(|&s| s as f64).collect();
        let scale = FRAC_PI_4 / (spec.bed_width * spec.width);
        let area_scale = 1.0 / (spec.bed_width * spec.width);
        // Highest occupied bin (counts or areas).
        let top = (0..self.counts.len())
            .rev()
            .find(|&k| {
                self.counts[k].iter().any(|&c| c > 0.0)
                    || (spec.area && self.areas[k].iter().any(|&a| a > 0.0))
            })
            .map_or(0, |k| k + 1);
        let mut bins = Vec::with_capacity(top);
        let mut xb = vec![0.0; nb];
        for k in 0..top {
            let per_snap = |sums: &[f64], xb: &mut [f64]| {
                for b in 0..nb {
                    xb[b] = if self.snaps[b] > 0 {
                        sums[b] / snaps_f[b]
                    } else {
                        0.0
                    };
                }
            };
            per_snap(&self.counts[k], &mut xb);
            let (c_mean, c_se) = block_mean_se(&xb, &snaps_f);
            let nu_blocks = xb.iter().map(|x| x * scale).collect();
            let (nu_area, nu_area_err, nu_area_blocks) = if spec.area {
                per_snap(&self.areas[k], &mut xb);
                let (a, se) = block_mean_se(&xb, &snaps_f);
                let blocks = xb.iter().map(|x| x * area_scale).collect();
                (
                    Some(a * area_scale),
                    se.map(|s| s * area_scale),
                    Some(blocks),
                )
            } else {
                (None, None, None)
            };
            let samples: f64 = self.counts[k].iter().sum();
            let (t_kin, t_kin_err) = if samples > 0.0 {
                for b in 0..nb {
                    let c = self.counts[k][b];
                    xb[b] = if c > 0.0 {
                        0.5 * self.v2[k][b] / c
                    } else {
                        0.0
                    };
                }
                let (t, se) = block_mean_se(&xb, &self.counts[k]);
                (Some(t), se)
            } else {
                (None, None)
            };
            bins.push(BinEstimate {
                index: k,
                z_lo: spec.z_origin + k as f64 * spec.width,
                z_hi: spec.z_origin + (k + 1) as f64 * spec.width,
                nu: c_mean * scale,
                nu_err: c_se.unwrap_or(f64::NAN) * scale,
                nu_area,
                nu_area_err,
                nu_blocks,
                nu_area_blocks,
                count_mean: c_mean,
                samples: samples.round() as u64,
                t_kin,
                t_kin_err,
            });
        }
        // Run-level kinetic temperature: all disks, per block.
        let mut cnt = vec![0.0; nb];
        let mut v2 = vec![0.0; nb];
        for k in 0..self.counts.len() {
            for b in 0..nb {
                cnt[b] += self.counts[k][b];
                v2[b] += self.v2[k][b];
            }
        }
        for b in 0..nb {
            xb[b] = if cnt[b] > 0.0 {
                0.5 * v2[b] / cnt[b]
            } else {
                0.0
            };
        }
        let (t_kin, t_se) = block_mean_se(&xb, &cnt);
        let disks: f64 = cnt.iter().sum();
        ProfileEstimate {
            bins,
            snapshots: n_snap,
            block_snapshots: self.snaps.clone(),
            t_kin,
            t_kin_err: t_se.unwrap_or(f64::NAN),
            disks_mean: if n_snap > 0 {
                disks / n_snap as f64
            } else {
                0.0
            },
        }
    }
}

/// Block index of each of `n` time-ordered snapshots split into `blocks` contiguous
/// blocks of nearly equal size: snapshot `k` is in block `floor(k · blocks / n)`.
/// Returns the first snapshot index of every block (length `blocks`).
pub fn block_starts(n: usize, blocks: usize) -> Vec<usize> {
    (0..blocks).map(|b| (b * n).div_ceil(blocks)).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn slice_area_limits_and_symmetry() {
        assert!(slice_area_below(-0.5).abs() < 1e-300);
        assert!((slice_area_below(0.5) - FRAC_PI_4).abs() < 1e-15);
        assert!((slice_area_below(0.0) - FRAC_PI_4 / 2.0).abs() < 1e-15);
        for i in 0..=100 {
            let h = -0.5 + i as f64 / 100.0;
            let s = slice_area_below(h) + slice_area_below(-h);
            assert!((s - FRAC_PI_4).abs() < 1e-15, "h={h}");
        }
        // Small segment: area ≈ (4/3) sqrt(2 r) d^{3/2} = (4/3) d^{3/2} for r = 1/2.
        let d: f64 = 1e-8;
        let a = slice_area_below(-0.5 + d);
        let approx = 4.0 / 3.0 * d.powf(1.5);
        assert!((a - approx).abs() < 1e-15, "{a} vs {approx}");
    }

    #[test]
    fn slice_area_matches_quadrature() {
        // ∫_{-r}^{h} 2 sqrt(r^2 - y^2) dy by composite Simpson on a fine grid.
        for &h in &[-0.4, -0.1, 0.05, 0.3, 0.49] {
            let n = 200_000;
            let a = -0.5f64;
            let step = (h - a) / n as f64;
            let f = |y: f64| 2.0 * (0.25 - y * y).max(0.0).sqrt();
            let mut s = f(a) + f(h);
            for i in 1..n {
                let y = a + i as f64 * step;
                s += if i % 2 == 1 { 4.0 } else { 2.0 } * f(y);
            }
            s *= step / 3.0;
            assert!((s - slice_area_below(h)).abs() < 1e-8, "h={h}");
        }
    }

    #[test]
    fn disk_areas_sum_to_the_disk() {
        for &w in &[0.13, 0.5, 1.0, 2.7] {
            let spec = BinSpec {
                width: w,
                z_origin: 0.0,
                bed_width: 10.0,
                blocks: 2,
                area: true,
            };
            let mut acc = Accumulator::new(spec, vec![1, 1]);
            for &z in &[0.5, 0.77, 3.3, 7.0 + 1e-12] {
                acc.add_disk_area(0, z);
            }
            let total: f64 = acc.areas.iter().map(|b| b[0]).sum();
            assert!((total - 4.0 * FRAC_PI_4).abs() < 1e-13, "w={w}: {total}");
        }
    }

    #[test]
    fn block_se_equal_weights() {
        let x = [1.0, 2.0, 3.0, 4.0];
        let (m, se) = block_mean_se(&x, &[1.0; 4]);
        assert!((m - 2.5).abs() < 1e-15);
        // Σ (x - 2.5)^2 = 5; SE^2 = 5 / (4·3).
        assert!((se.unwrap() - (5.0f64 / 12.0).sqrt()).abs() < 1e-15);
        assert!(block_mean_se(&x, &[0.0, 0.0, 1.0, 0.0]).1.is_none());
    }

    #[test]
    fn counts_give_density_and_temperature() {
        // L = 4, w = 0.5, one disk per snapshot in bin 1 with v^2 = 2 → T = 1,
        // nu = (pi/4) · 1 / (4 · 0.5).
        let spec = BinSpec {
            width: 0.5,
            z_origin: 0.0,
            bed_width: 4.0,
            blocks: 2,
            area: false,
        };
        let mut acc = Accumulator::new(spec, vec![3, 3]);
        acc.add_counts(0, 1, 3.0, 6.0);
        acc.add_counts(1, 1, 3.0, 6.0);
        let p = acc.finish();
        assert_eq!(p.bins.len(), 2);
        assert!(p.bins[0].nu.abs() < 1e-300 && p.bins[0].t_kin.is_none());
        assert!((p.bins[1].nu - FRAC_PI_4 / 2.0).abs() < 1e-15);
        assert!(p.bins[1].nu_err.abs() < 1e-15);
        assert!((p.bins[1].t_kin.unwrap() - 1.0).abs() < 1e-15);
        assert!((p.t_kin - 1.0).abs() < 1e-15 && (p.disks_mean - 1.0).abs() < 1e-15);
    }

    #[test]
    fn block_starts_cover_evenly() {
        assert_eq!(block_starts(10, 4), vec![0, 3, 5, 8]);
        assert_eq!(block_starts(16, 16), (0..16).collect::<Vec<_>>());
    }
}
