//! # Frozen layers: by mobility and by density
//!
//! Two measurements of the number of frozen layers `zeta_f` (in layers of `L/D` disks):
//!
//! - **Mobility** ([`CageTracker`]): the seed's criterion, "frozen particles never exchange
//!   positions with their neighbours", made operational as a cage test. Time is cut into
//!   consecutive observation windows of length `tau` (default [`DEFAULT_WINDOW`]
//!   `sqrt(D/g)`); a disk is frozen in a window if its displacement from its position at
//!   the start of the window stays below `delta` (default [`DEFAULT_THRESHOLD`] `= D/2`)
//!   at every snapshot of the window. To swap places with a neighbour a disk must move by
//!   about one diameter, so `D/2` separates rattling in a cage (amplitude of the order of
//!   the free gap, `≲ 0.1 D` in the crystal) from escape. The displacement is
//!   **cage-relative**: the disk's displacement minus the mean displacement of its
//!   neighbours (centres within [`CAGE_RADIUS`] at the start of the window), which
//!   removes collective motions that keep every neighbour — a crystal row sliding
//!   along a periodic bed, long-wavelength fluctuations of 2D crystals (B. Illing et al.,
//!   PNAS 114, 1856 (2017); S. Vivek et al., PNAS 114, 1850 (2017)).
//!   `zeta_mob = N_frozen D / L`, averaged over windows, with the window-to-window
//!   standard error. With periodic sides a horizontal displacement is accumulated from
//!   snapshot to snapshot, each step by the minimum image: exact while no disk moves
//!   `L/2` between two snapshots, so a bed drifting sideways by more than `L/2` within a
//!   window (driven beds have no momentum sink in `x`) keeps its cages intact.
//! - **Density** ([`density_layers`]): the particles in the region where `nu > nu_th`
//!   (default `pi/4`, the threshold of `T_c`). The measured profile is first averaged
//!   over a running window of `smooth` (default 2 D) to remove the aliasing of crystal
//!   rows with the bins, the height `z_th` where it last crosses `nu_th` (from below,
//!   scanning upward) is interpolated linearly, and `zeta_den = (4/pi) ∫_0^{z_th} nu dz`.
//!
//! Reduced units: lengths in `D`, times in `sqrt(D/g)`.
//!
//! References: A. E. Koser and P. V. Quinn, arXiv:1011.5213 (Fig. 8, frozen particles);
//! the cage picture of dense hard disks: B. J. Alder and T. E. Wainwright,
//! Phys. Rev. 127, 359 (1962).

use std::collections::HashMap;
use std::f64::consts::FRAC_1_PI;

/// Default observation window `tau` (`sqrt(D/g)`).
pub const DEFAULT_WINDOW: f64 = 50.0;
/// Default cage threshold `delta` (`D`).
pub const DEFAULT_THRESHOLD: f64 = 0.5;
/// Neighbours of the cage-relative displacement: centres closer than this (`D`) at
/// the start of a window (the first minimum of `g(r)` of dense hard disks is near 1.4 D).
pub const CAGE_RADIUS: f64 = 1.5;
/// Default smoothing width of the density method (`D`).
pub const DEFAULT_SMOOTH: f64 = 2.0;

/// Result of the mobility measurement.
#[derive(Debug, Clone, PartialEq)]
pub struct Mobility {
    /// Frozen layers, mean over complete windows (layers of `L/D` disks).
    pub zeta: f64,
    /// Its standard error over windows; `None` with fewer than two windows.
    pub zeta_err: Option<f64>,
    /// Complete windows used.
    pub windows: usize,
    /// Frozen flags of the last complete window, by particle id (for pictures).
    pub last_frozen: Vec<(i64, bool)>,
    /// Mean height of the highest frozen disk over windows (`D`); `None` if none froze.
    pub front: Option<f64>,
}

/// Streams snapshots (in time order) and applies the cage test per window.
#[derive(Debug)]
pub struct CageTracker {
    window: f64,
    threshold2: f64,
    period: Option<f64>,
    bed_width: f64,
    index: HashMap<i64, usize>,
    ids: Vec<i64>,
    start_t: Option<f64>,
    last_t: f64,
    snaps_in_window: usize,
    ref_x: Vec<f64>,
    ref_z: Vec<f64>,
    /// Each disk's `x` at its previous snapshot and its unwrapped `x` displacement since
    /// the start of the window.
    prev_x: Vec<f64>,
    acc_x: Vec<f64>,
    escaped: Vec<bool>,
    seen: Vec<bool>,
    /// Neighbour lists (CSR) of the current window: `nb[nb_start[i]..nb_start[i+1]]`.
    nb_start: Vec<usize>,
    nb: Vec<u32>,
    dx: Vec<f64>,
    dz: Vec<f64>,
    zetas: Vec<f64>,
    fronts: Vec<f64>,
    last_frozen: Vec<(i64, bool)>,
}

/// Errors of the cage test.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FrozenError {
    /// Snapshots are not in time order.
    #[error("snapshot at t = {t} comes after t = {prev}: snapshots must be in time order")]
    TimeOrder {
        /// This snapshot's time.
        t: f64,
        /// The previous time.
        prev: f64,
    },
    /// A particle id appears that was not in the first snapshot.
    #[error("particle id {0} is not in the first snapshot; the cage test needs the same disks in every snapshot")]
    UnknownId(i64),
    /// A setting is invalid.
    #[error("{0}")]
    Setting(String),
}

impl CageTracker {
    /// A tracker with window `tau` (`sqrt(D/g)`), threshold `delta` (`D`), bed width `L`
    /// (`D`), and periodic sides or not.
    pub fn new(tau: f64, delta: f64, bed_width: f64, periodic: bool) -> Result<Self, FrozenError> {
        for (name, v) in [
            ("window", tau),
            ("threshold", delta),
            ("bed width", bed_width),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(FrozenError::Setting(format!(
                    "{name} must be finite and > 0, got {v}"
                )));
            }
        }
        Ok(CageTracker {
            window: tau,
            threshold2: delta * delta,
            period: periodic.then_some(bed_width),
            bed_width,
            index: HashMap::new(),
            ids: Vec::new(),
            start_t: None,
            last_t: f64::NEG_INFINITY,
            snaps_in_window: 0,
            ref_x: Vec::new(),
            ref_z: Vec::new(),
            prev_x: Vec::new(),
            acc_x: Vec::new(),
            escaped: Vec::new(),
            seen: Vec::new(),
            nb_start: Vec::new(),
            nb: Vec::new(),
            dx: Vec::new(),
            dz: Vec::new(),
            zetas: Vec::new(),
            fronts: Vec::new(),
            last_frozen: Vec::new(),
        })
    }

    fn close_window(&mut self) {
        // Only particles present at the start and never escaped are frozen.
        let mut n = 0usize;
        let mut front = f64::NEG_INFINITY;
        self.last_frozen.clear();
        for i in 0..self.ids.len() {
            let f = self.seen[i] && !self.escaped[i];
            if f {
                n += 1;
                front = front.max(self.ref_z[i]);
            }
            self.last_frozen.push((self.ids[i], f));
        }
        self.zetas.push(n as f64 / self.bed_width);
        if n > 0 {
            self.fronts.push(front);
        }
    }

    /// Feed one snapshot: time `t` and the particles' ids and positions (`D`).
    pub fn push(&mut self, t: f64, id: &[i64], x: &[f64], z: &[f64]) -> Result<(), FrozenError> {
        if t < self.last_t {
            return Err(FrozenError::TimeOrder {
                t,
                prev: self.last_t,
            });
        }
        self.last_t = t;
        if self.ids.is_empty() {
            for (i, &k) in id.iter().enumerate() {
                self.index.insert(k, i);
            }
            self.ids = id.to_vec();
            let n = id.len();
            self.ref_x = vec![0.0; n];
            self.ref_z = vec![0.0; n];
            self.prev_x = vec![0.0; n];
            self.acc_x = vec![0.0; n];
            self.escaped = vec![false; n];
            self.seen = vec![false; n];
            self.dx = vec![0.0; n];
            self.dz = vec![0.0; n];
        }
        // Check this snapshot against the current window's references (a snapshot at
        // the end of a window belongs to it), close the window if it is complete, and
        // start the next one from this snapshot.
        let closing = match self.start_t {
            Some(s) => t - s >= self.window,
            None => false,
        };
        if self.start_t.is_some() {
            self.dx.iter_mut().for_each(|d| *d = f64::NAN);
            for ((&k, &xi), &zi) in id.iter().zip(x).zip(z) {
                let i = *self.index.get(&k).ok_or(FrozenError::UnknownId(k))?;
                if !self.seen[i] {
                    continue;
                }
                let dx = match self.period {
                    Some(l) => {
                        let mut step = xi - self.prev_x[i];
                        step -= l * (step / l).round();
                        self.prev_x[i] = xi;
                        self.acc_x[i] += step;
                        self.acc_x[i]
                    }
                    None => xi - self.ref_x[i],
                };
                self.dx[i] = dx;
                self.dz[i] = zi - self.ref_z[i];
            }
            for i in 0..self.ids.len() {
                if self.dx[i].is_nan() {
                    continue;
                }
                // Cage-relative displacement: minus the neighbours' mean displacement.
                let (mut sx, mut sz, mut m) = (0.0, 0.0, 0usize);
                for &j in &self.nb[self.nb_start[i]..self.nb_start[i + 1]] {
                    let j = j as usize;
                    if !self.dx[j].is_nan() {
                        sx += self.dx[j];
                        sz += self.dz[j];
                        m += 1;
                    }
                }
                let (mut rx, mut rz) = (self.dx[i], self.dz[i]);
                if m > 0 {
                    rx -= sx / m as f64;
                    rz -= sz / m as f64;
                }
                if rx * rx + rz * rz >= self.threshold2 {
                    self.escaped[i] = true;
                }
            }
            self.snaps_in_window += 1;
        }
        if closing {
            self.close_window();
        }
        if closing || self.start_t.is_none() {
            self.start_t = Some(t);
            self.snaps_in_window = 1;
            self.seen.iter_mut().for_each(|s| *s = false);
            self.escaped.iter_mut().for_each(|e| *e = false);
            for ((&k, &xi), &zi) in id.iter().zip(x).zip(z) {
                let i = *self.index.get(&k).ok_or(FrozenError::UnknownId(k))?;
                self.ref_x[i] = xi;
                self.ref_z[i] = zi;
                self.prev_x[i] = xi;
                self.acc_x[i] = 0.0;
                self.seen[i] = true;
            }
            self.build_neighbours();
        }
        Ok(())
    }

    /// Neighbour lists of the window's reference positions, by a cell grid of
    /// [`CAGE_RADIUS`] (periodic in `x` when the sides are).
    fn build_neighbours(&mut self) {
        let n = self.ids.len();
        let rc = CAGE_RADIUS;
        let zmin = self.ref_z.iter().copied().fold(f64::INFINITY, f64::min);
        let zmax = self.ref_z.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let ncx = ((self.bed_width / rc).floor() as usize).max(1);
        let ncz = (((zmax - zmin) / rc).floor() as usize + 1).max(1);
        let cw = self.bed_width / ncx as f64;
        let cell_of = |x: f64, z: f64| -> (usize, usize) {
            let cx = ((x.rem_euclid(self.bed_width) / cw) as usize).min(ncx - 1);
            let cz = (((z - zmin) / rc) as usize).min(ncz - 1);
            (cx, cz)
        };
        let mut heads: Vec<Vec<u32>> = vec![Vec::new(); ncx * ncz];
        for i in 0..n {
            if self.seen[i] {
                let (cx, cz) = cell_of(self.ref_x[i], self.ref_z[i]);
                heads[cz * ncx + cx].push(i as u32);
            }
        }
        self.nb_start.clear();
        self.nb.clear();
        let rc2 = rc * rc;
        for i in 0..n {
            self.nb_start.push(self.nb.len());
            if !self.seen[i] {
                continue;
            }
            let (cx, cz) = cell_of(self.ref_x[i], self.ref_z[i]);
            let xs: Vec<usize> = if ncx >= 3 {
                let l = if self.period.is_some() || cx > 0 {
                    Some((cx + ncx - 1) % ncx)
                } else {
                    None
                };
                let r = if self.period.is_some() || cx + 1 < ncx {
                    Some((cx + 1) % ncx)
                } else {
                    None
                };
                [l, Some(cx), r].into_iter().flatten().collect()
            } else {
                (0..ncx).collect()
            };
            for dzc in [-1i64, 0, 1] {
                let c = cz as i64 + dzc;
                if c < 0 || c >= ncz as i64 {
                    continue;
                }
                for &ccx in &xs {
                    for &j in &heads[c as usize * ncx + ccx] {
                        let j = j as usize;
                        if j == i {
                            continue;
                        }
                        let mut dx = self.ref_x[j] - self.ref_x[i];
                        if let Some(l) = self.period {
                            dx -= l * (dx / l).round();
                        }
                        let dz = self.ref_z[j] - self.ref_z[i];
                        if dx * dx + dz * dz < rc2 {
                            self.nb.push(j as u32);
                        }
                    }
                }
            }
        }
        self.nb_start.push(self.nb.len());
    }

    /// The result over the complete windows seen so far (a window is complete when a
    /// snapshot at or after its end has arrived; that snapshot starts the next window).
    pub fn finish(&self) -> Mobility {
        let w = self.zetas.len();
        let mean = if w > 0 {
            self.zetas.iter().sum::<f64>() / w as f64
        } else {
            f64::NAN
        };
        let err = (w >= 2).then(|| {
            let v = self.zetas.iter().map(|z| (z - mean).powi(2)).sum::<f64>() / (w - 1) as f64;
            (v / w as f64).sqrt()
        });
        let front = (!self.fronts.is_empty())
            .then(|| self.fronts.iter().sum::<f64>() / self.fronts.len() as f64);
        Mobility {
            zeta: mean,
            zeta_err: err,
            windows: w,
            last_frozen: self.last_frozen.clone(),
            front,
        }
    }
}

/// Result of the density measurement.
#[derive(Debug, Clone, PartialEq)]
pub struct DensityLayers {
    /// Frozen layers (layers of `L/D` disks): `(4/pi) ∫_0^{z_th} nu dz`.
    pub zeta: f64,
    /// The height `z_th` (`D`) where the smoothed profile crosses `nu_th`; `None` if it
    /// never exceeds it (then `zeta = 0`).
    pub z_th: Option<f64>,
}

/// Running mean of `nu` over the bins whose centres lie within `smooth/2` of each bin's
/// centre `mid_i`, weighted by bin width: one sweep of two pointers over prefix sums, so
/// linear in the bins (centres increase with the contiguous bins).
fn running_mean(z_lo: &[f64], z_hi: &[f64], mid: &[f64], nu: &[f64], smooth: f64) -> Vec<f64> {
    let n = nu.len();
    let (mut sw, mut s) = (vec![0.0; n + 1], vec![0.0; n + 1]);
    for j in 0..n {
        let wj = z_hi[j] - z_lo[j];
        sw[j + 1] = sw[j] + wj;
        s[j + 1] = s[j] + nu[j] * wj;
    }
    let half = 0.5 * smooth + 1e-12;
    let (mut lo, mut hi) = (0, 0);
    (0..n)
        .map(|i| {
            while mid[i] - mid[lo] > half {
                lo += 1;
            }
            hi = hi.max(i);
            while hi + 1 < n && mid[hi + 1] - mid[i] <= half {
                hi += 1;
            }
            let w = sw[hi + 1] - sw[lo];
            if w > 0.0 {
                (s[hi + 1] - s[lo]) / w
            } else {
                nu[i]
            }
        })
        .collect()
}

/// Frozen layers from a profile: bins `[z_lo_i, z_hi_i)` (contiguous, increasing, `D`)
/// with mean area fractions `nu_i`; threshold `nu_th`; running-mean width `smooth`
/// (`D`; `0` disables smoothing).
pub fn density_layers(
    z_lo: &[f64],
    z_hi: &[f64],
    nu: &[f64],
    nu_th: f64,
    smooth: f64,
) -> DensityLayers {
    let n = nu.len();
    let mid: Vec<f64> = (0..n).map(|i| 0.5 * (z_lo[i] + z_hi[i])).collect();
    let sm = running_mean(z_lo, z_hi, &mid, nu, smooth);
    // Highest bin whose smoothed density exceeds the threshold.
    let Some(k) = (0..n).rev().find(|&i| sm[i] > nu_th) else {
        return DensityLayers {
            zeta: 0.0,
            z_th: None,
        };
    };
    let z_th = if k + 1 < n {
        // Linear interpolation between bin centres k and k+1.
        let f = (sm[k] - nu_th) / (sm[k] - sm[k + 1]);
        mid[k] + f * (mid[k + 1] - mid[k])
    } else {
        z_hi[k]
    };
    let mut mass = 0.0;
    for i in 0..n {
        let a = z_lo[i];
        let b = z_hi[i].min(z_th);
        if b > a {
            mass += nu[i] * (b - a);
        }
    }
    DensityLayers {
        zeta: 4.0 * FRAC_1_PI * mass,
        z_th: Some(z_th),
    }
}

/// Half-width of the slab around a front over which [`front_temperature`] averages (`D`).
pub const FRONT_HALF_WIDTH: f64 = 1.0;

/// The kinetic temperature at a front at height `front` (`D`): the mean of the bins'
/// `t_kin` (`m g D`, with errors `t_err`) whose centres lie within [`FRONT_HALF_WIDTH`]
/// of it, and the error of that mean (bins taken as independent). By force balance the
/// top of the crystal carries the weight of the fluid above it whatever the field is,
/// `(pi/4)(mu - zeta_f) = nu_f Z(nu_f) T_front`, so this, not a global temperature, is
/// the one the frozen layers follow in a bed whose temperature varies with height
/// (docs/driven-beds.md). `None` when no usable bin is in reach.
pub fn front_temperature(
    z_lo: &[f64],
    z_hi: &[f64],
    t: &[f64],
    t_err: &[f64],
    front: f64,
) -> Option<(f64, f64)> {
    let mut n = 0usize;
    let (mut sum, mut var) = (0.0, 0.0);
    for i in 0..z_lo.len().min(z_hi.len()).min(t.len()).min(t_err.len()) {
        let mid = 0.5 * (z_lo[i] + z_hi[i]);
        if (mid - front).abs() <= FRONT_HALF_WIDTH + 1e-12 && t[i].is_finite() && t[i] > 0.0 {
            n += 1;
            sum += t[i];
            var += if t_err[i].is_finite() {
                t_err[i] * t_err[i]
            } else {
                0.0
            };
        }
    }
    (front.is_finite() && n > 0).then(|| (sum / n as f64, var.sqrt() / n as f64))
}

/// A fitted linear field `T(z) = t0 + slope (z - z_base)` at height `z` (`D`), with the
/// error from `t0`'s and the slope's (`m g D`, `m g D` per `D`) and their correlation
/// `corr`: `var = σ_t² + d² σ_s² + 2 d corr σ_t σ_s`, `d = z - z_base`. The value is `None`
/// when not finite, the error when any input to it is not.
pub fn field_at(
    (t0, t0_err): (f64, f64),
    (slope, slope_err): (f64, f64),
    corr: f64,
    z_base: f64,
    z: f64,
) -> (Option<f64>, Option<f64>) {
    let d = z - z_base;
    let t = t0 + slope * d;
    let var = t0_err * t0_err + d * d * slope_err * slope_err + 2.0 * d * corr * t0_err * slope_err;
    (
        t.is_finite().then_some(t),
        (var >= 0.0 && var.is_finite()).then(|| var.sqrt()),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The error of the field at a height is that of the linear combination: exact for
    /// perfectly correlated and anticorrelated parameters, and the quadrature sum without
    /// correlation.
    #[test]
    fn the_field_at_a_front_carries_the_parameters_errors() {
        let (t, e) = field_at((2.0, 0.1), (0.05, 0.01), 0.0, 10.0, 6.0);
        assert!((t.unwrap() - 1.8).abs() < 1e-15);
        assert!((e.unwrap() - (0.01f64 + 16.0 * 1e-4).sqrt()).abs() < 1e-15);
        // d = -4: corr +1 gives |0.1 - 0.04|, corr -1 gives 0.1 + 0.04.
        let (_, e) = field_at((2.0, 0.1), (0.05, 0.01), 1.0, 10.0, 6.0);
        assert!((e.unwrap() - 0.06).abs() < 1e-12, "{e:?}");
        let (_, e) = field_at((2.0, 0.1), (0.05, 0.01), -1.0, 10.0, 6.0);
        assert!((e.unwrap() - 0.14).abs() < 1e-12, "{e:?}");
        assert_eq!(
            field_at((2.0, 0.1), (0.05, 0.01), f64::NAN, 10.0, 6.0).1,
            None
        );
        assert_eq!(
            field_at((2.0, 0.1), (0.05, f64::NAN), 0.0, 10.0, 10.0).1,
            None
        );
        assert_eq!(
            field_at((2.0, 0.1), (0.05, 0.01), 0.0, 10.0, 10.0).1,
            Some(0.1)
        );
    }

    #[test]
    fn cage_counts_still_disks_as_frozen() {
        // Disks 0..4 rattle by 0.1 D; disks 5..9 move 0.2 D per unit time.
        let l = 5.0;
        let mut c = CageTracker::new(10.0, 0.5, l, true).unwrap();
        let ids: Vec<i64> = (0..10).collect();
        for k in 0..=40 {
            let t = k as f64;
            let x: Vec<f64> = (0..10)
                .map(|i| {
                    if i < 5 {
                        i as f64 + 0.1 * (t * 1.3).sin()
                    } else {
                        (i as f64 * 0.5 + 0.2 * t).rem_euclid(l)
                    }
                })
                .collect();
            // The moving disks are far from the still ones and from each other (no
            // neighbours, so their displacement counts in full).
            let z: Vec<f64> = (0..10)
                .map(|i| {
                    if i < 5 {
                        0.5
                    } else {
                        5.5 + 3.0 * (i - 5) as f64
                    }
                })
                .collect();
            c.push(t, &ids, &x, &z).unwrap();
        }
        let m = c.finish();
        assert_eq!(m.windows, 4);
        assert!((m.zeta - 1.0).abs() < 1e-12, "{}", m.zeta);
        assert!(m.zeta_err.unwrap() < 1e-12);
        assert!((m.front.unwrap() - 0.5).abs() < 1e-12);
        assert!(m.last_frozen.iter().filter(|f| f.1).count() == 5);
    }

    #[test]
    fn a_crystal_drifting_past_half_the_period_in_a_window_stays_frozen() {
        // 4 touching rows of 10 disks in L = 10 rattle by 0.05 D and drift as a whole by
        // 0.25 D per unit time: 12.5 D (more than L/2) per window of 50. Snapshot to
        // snapshot a disk moves 0.3 D at most, so the accumulated displacement is exact;
        // the net displacement's minimum image would put a cage on both sides of the wrap.
        let l = 10.0;
        let mut c = CageTracker::new(50.0, 0.5, l, true).unwrap();
        let ids: Vec<i64> = (0..40).collect();
        for k in 0..=100 {
            let t = k as f64;
            let x: Vec<f64> = (0..40)
                .map(|i| {
                    let rattle = 0.05 * (t * 1.7 + i as f64).sin();
                    ((i % 10) as f64 + 0.5 * (i / 10 % 2) as f64 + 0.25 * t + rattle).rem_euclid(l)
                })
                .collect();
            let z: Vec<f64> = (0..40).map(|i| 0.5 + 0.87 * (i / 10) as f64).collect();
            c.push(t, &ids, &x, &z).unwrap();
        }
        let m = c.finish();
        assert_eq!(m.windows, 2);
        assert!((m.zeta - 4.0).abs() < 1e-12, "{}", m.zeta);
    }

    #[test]
    fn a_sliding_crystal_row_stays_frozen() {
        // A row of 10 touching disks in L = 12 slides by 3 D over the window as a whole;
        // a lone disk above it moves the same way. Only the row is caged.
        let l = 12.0;
        let mut c = CageTracker::new(10.0, 0.5, l, true).unwrap();
        let mut ids: Vec<i64> = (0..10).collect();
        ids.push(99);
        for k in 0..=10 {
            let t = k as f64;
            let shift = 0.3 * t;
            let mut x: Vec<f64> = (0..10).map(|i| (i as f64 + shift).rem_euclid(l)).collect();
            x.push((5.0 + shift).rem_euclid(l));
            let mut z = vec![0.5; 10];
            z.push(8.0);
            c.push(t, &ids, &x, &z).unwrap();
        }
        let m = c.finish();
        assert_eq!(m.windows, 1);
        assert!((m.zeta - 10.0 / l).abs() < 1e-12, "{}", m.zeta);
    }

    #[test]
    fn periodic_wrap_is_not_an_escape() {
        let mut c = CageTracker::new(2.0, 0.5, 4.0, true).unwrap();
        c.push(0.0, &[7], &[3.95], &[0.5]).unwrap();
        c.push(1.0, &[7], &[0.05], &[0.5]).unwrap(); // moved 0.1 D across the boundary
        c.push(2.0, &[7], &[0.0], &[0.5]).unwrap();
        let m = c.finish();
        assert_eq!(m.windows, 1);
        assert!((m.zeta - 0.25).abs() < 1e-15);
        // With walls the same jump is an escape.
        let mut c = CageTracker::new(2.0, 0.5, 4.0, false).unwrap();
        c.push(0.0, &[7], &[3.95], &[0.5]).unwrap();
        c.push(1.0, &[7], &[0.05], &[0.5]).unwrap();
        c.push(2.0, &[7], &[0.0], &[0.5]).unwrap();
        assert!(c.finish().zeta.abs() < 1e-15);
    }

    #[test]
    fn cage_errors() {
        let mut c = CageTracker::new(2.0, 0.5, 4.0, true).unwrap();
        c.push(1.0, &[1], &[0.0], &[0.5]).unwrap();
        assert!(matches!(
            c.push(0.5, &[1], &[0.0], &[0.5]),
            Err(FrozenError::TimeOrder { .. })
        ));
        assert_eq!(
            c.push(1.5, &[2], &[0.0], &[0.5]),
            Err(FrozenError::UnknownId(2))
        );
        assert!(CageTracker::new(0.0, 0.5, 4.0, true).is_err());
    }

    #[test]
    fn the_running_mean_is_the_windowed_mean() {
        // Bins of uneven widths: the sweep must agree with the mean over every bin whose
        // centre is within smooth/2, computed directly.
        use crate::sim::streams::{Draws, SimRng};
        use rand::SeedableRng;
        let mut rng = SimRng::seed_from_u64(3);
        let mut edges = vec![0.0];
        for _ in 0..300 {
            let last = *edges.last().unwrap();
            edges.push(last + 0.05 + 0.5 * rng.uniform());
        }
        let (lo, hi) = (&edges[..300], &edges[1..]);
        let nu: Vec<f64> = (0..300).map(|_| 0.9 * rng.uniform()).collect();
        let mid: Vec<f64> = (0..300).map(|i| 0.5 * (lo[i] + hi[i])).collect();
        for smooth in [0.0, 0.3, 2.0, 7.5, 1e3] {
            let sm = running_mean(lo, hi, &mid, &nu, smooth);
            for i in 0..300 {
                let (mut s, mut w) = (0.0, 0.0);
                for j in 0..300 {
                    if (mid[j] - mid[i]).abs() <= 0.5 * smooth + 1e-12 {
                        s += nu[j] * (hi[j] - lo[j]);
                        w += hi[j] - lo[j];
                    }
                }
                assert!(
                    (sm[i] - s / w).abs() < 1e-12,
                    "{smooth} {i}: {} vs {}",
                    sm[i],
                    s / w
                );
            }
        }
    }

    #[test]
    fn density_layers_of_a_step() {
        // nu = 0.9 up to z = 10, then 0.3 up to 20: threshold crossing between the bin
        // centres around 10; with no smoothing z_th is interpolated between 9.75 and 10.25.
        let w = 0.5;
        let lo: Vec<f64> = (0..40).map(|i| i as f64 * w).collect();
        let hi: Vec<f64> = lo.iter().map(|a| a + w).collect();
        let nu: Vec<f64> = lo
            .iter()
            .map(|&a| if a < 10.0 { 0.9 } else { 0.3 })
            .collect();
        let d = density_layers(&lo, &hi, &nu, 0.6, 0.0);
        let zt = d.z_th.unwrap();
        assert!((zt - 10.0).abs() < 1e-12, "{zt}");
        assert!((d.zeta - 4.0 / std::f64::consts::PI * 0.9 * 10.0).abs() < 1e-12);
        // A profile below the threshold has no frozen layers.
        let low = vec![0.3; 40];
        assert_eq!(density_layers(&lo, &hi, &low, 0.6, 2.0).z_th, None);
    }

    #[test]
    fn the_front_temperature_is_the_mean_of_the_bins_within_a_diameter() {
        let z_lo: Vec<f64> = (0..10).map(|i| 0.5 * i as f64).collect();
        let z_hi: Vec<f64> = z_lo.iter().map(|z| z + 0.5).collect();
        let t: Vec<f64> = (0..10).map(|i| 1.0 + i as f64).collect();
        let e = vec![0.2; 10];
        // Front at 2.0 D: bin centres 1.25, 1.75, 2.25, 2.75 (t = 3, 4, 5, 6).
        let (m, s) = front_temperature(&z_lo, &z_hi, &t, &e, 2.0).unwrap();
        assert_eq!(m.to_bits(), 4.5f64.to_bits());
        assert!((s - 0.2 * 2.0 / 4.0).abs() < 1e-15, "{s}");
        assert!(front_temperature(&z_lo, &z_hi, &t, &e, 20.0).is_none());
        assert!(front_temperature(&z_lo, &z_hi, &t, &e, f64::NAN).is_none());
    }
}
