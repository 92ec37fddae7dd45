//! # Validation of imported snapshots
//!
//! Checked for every snapshot, before anything is written:
//! - every value is finite (no NaN, no ±inf);
//! - times increase from one snapshot to the next (rows within a snapshot share `t`;
//!   times are compared by value, so `0` and `-0` are the same time, stored as `0`);
//! - `--width` (or `--width-m`) and `--mu`, when both are given, agree with `N`;
//! - particle ids are unique within a snapshot, and every snapshot has the same
//!   particles (same count, same id set) as the first;
//! - centres are inside the box: `0 <= x <= L` (periodic) or `1/2 <= x <= L - 1/2`
//!   (walls), `z >= 1/2`, and `z <= H - 1/2` under a ceiling at `H`, all within the
//!   tolerance (default `1e-6 D`);
//! - optionally (`--check-overlap`), no two disks overlap by more than the tolerance.
//!
//! All quantities here are already converted to reduced units.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use super::Snapshot;
use crate::store::error::{Location, Result, StoreError};
use crate::store::hash::ContentHasher;

/// The box and the checks to run.
#[derive(Debug, Clone)]
pub struct BoxSpec {
    /// Width `L` in `D`; `None` = derive from `mu` and `N` at the first snapshot.
    pub width: Option<f64>,
    /// Layers `mu`, used when `width` is `None`.
    pub mu: Option<f64>,
    /// Periodic side boundary (else walls).
    pub periodic: bool,
    /// Ceiling height `H` in `D`, if any.
    pub ceiling: Option<f64>,
    /// Tolerance in `D` for the box and overlap checks.
    pub tolerance: f64,
    /// Run the O(N) overlap check on every snapshot.
    pub check_overlap: bool,
}

/// What validation learned about one input file.
#[derive(Debug, Clone)]
pub struct Validated {
    /// The file.
    pub path: PathBuf,
    /// Particles per snapshot.
    pub n_particles: u64,
    /// Bed width `L` in `D` used for the checks.
    pub width: f64,
    /// Whether rows carry `omega`.
    pub with_omega: bool,
    /// Rows and snapshots.
    pub rows: u64,
    /// Snapshots.
    pub snapshots: u64,
    /// First and last time.
    pub t_range: (f64, f64),
    /// Content hash ([`crate::store::hash`]).
    pub content_hash: String,
}

/// Streaming validator: feed snapshots in order, then [`Validator::finish`].
#[derive(Debug)]
pub struct Validator {
    path: PathBuf,
    spec: BoxSpec,
    width: Option<f64>,
    first_ids: Vec<i64>,
    last_t: Option<f64>,
    first_t: f64,
    with_omega: Option<bool>,
    rows: u64,
    snapshots: u64,
    hasher: Option<ContentHasher>,
    order: Vec<usize>,
}

impl Validator {
    /// A validator for `path` with the given box.
    pub fn new(path: &Path, spec: BoxSpec) -> Self {
        Validator {
            path: path.to_path_buf(),
            width: spec.width,
            spec,
            first_ids: Vec::new(),
            last_t: None,
            first_t: 0.0,
            with_omega: None,
            rows: 0,
            snapshots: 0,
            hasher: None,
            order: Vec::new(),
        }
    }

    fn err(&self, s: &Snapshot, i: Option<usize>, field: &str, reason: String) -> StoreError {
        let at = s.first_loc + i.unwrap_or(0) as u64;
        let location = match s.row_kind {
            super::RowKind::Line => Location::SnapshotLine {
                index: s.index,
                line: at,
            },
            super::RowKind::Row => Location::Snapshot {
                index: s.index,
                row: Some(at),
            },
        };
        StoreError::invalid(&self.path, location, field, reason)
    }

    /// Check one snapshot (and add it to the content hash).
    pub fn push(&mut self, s: &Snapshot) -> Result<()> {
        let n = s.id.len();
        if n == 0 {
            return Err(self.err(s, None, "id", "snapshot has no particles".into()));
        }
        if !s.t.is_finite() {
            return Err(self.err(s, Some(0), "t", format!("time is not finite ({})", s.t)));
        }
        if let Some(prev) = self.last_t {
            if s.t < prev {
                return Err(self.err(s, Some(0), "t", format!("time {} is before the previous snapshot's time {prev}: times must not decrease", s.t)));
            }
            if s.t <= prev {
                // (equal: the case above took the earlier times)
                return Err(self.err(
                    s,
                    Some(0),
                    "t",
                    format!(
                        "time {} repeats the previous snapshot's time (duplicate snapshot)",
                        s.t
                    ),
                ));
            }
        }
        let omega = s.omega.is_some();
        match self.with_omega {
            None => self.with_omega = Some(omega),
            Some(w) if w != omega => {
                return Err(self.err(
                    s,
                    None,
                    "omega",
                    "some snapshots have omega and others do not".into(),
                ))
            }
            _ => {}
        }
        let cols: [(&str, &[f64]); 4] = [("x", &s.x), ("z", &s.z), ("vx", &s.vx), ("vz", &s.vz)];
        for (name, col) in cols
            .iter()
            .chain(s.omega.as_ref().map(|o| ("omega", o.as_slice())).iter())
        {
            if let Some(i) = col.iter().position(|v| !v.is_finite()) {
                return Err(self.err(
                    s,
                    Some(i),
                    name,
                    format!("value is not finite ({})", col[i]),
                ));
            }
        }
        // Duplicate ids.
        self.order.clear();
        self.order.extend(0..n);
        let ids = &s.id;
        self.order.sort_unstable_by_key(|&i| ids[i]);
        for w in self.order.windows(2) {
            if ids[w[0]] == ids[w[1]] {
                let (a, b) = (w[0].min(w[1]), w[0].max(w[1]));
                return Err(self.err(
                    s,
                    Some(b),
                    "id",
                    format!(
                        "duplicate particle id {} (also at {} {})",
                        ids[b],
                        if s.row_kind == super::RowKind::Line {
                            "line"
                        } else {
                            "row"
                        },
                        s.first_loc + a as u64
                    ),
                ));
            }
        }
        if self.snapshots == 0 {
            self.first_ids = self.order.iter().map(|&i| ids[i]).collect();
            self.first_t = s.t;
            if self.width.is_none() {
                self.width = self.spec.mu.map(|mu| n as f64 / mu);
            }
            if let (Some(l), Some(mu)) = (self.spec.width, self.spec.mu) {
                let derived = n as f64 / l;
                if (derived - mu).abs() > 1e-9 * mu {
                    return Err(StoreError::invalid(
                        &self.path,
                        Location::File,
                        "mu",
                        format!(
                            "--mu {mu} disagrees with the width L = {l} D and the {n} particles of \
                             the file (mu = N D / L = {derived}): give the width or mu, or values \
                             that agree"
                        ),
                    ));
                }
            }
            if let Some(l) = self.width.filter(|l| !(l.is_finite() && *l > 0.0)) {
                return Err(StoreError::invalid(
                    &self.path,
                    Location::File,
                    "width",
                    format!("the bed width L = {l} D is not positive and finite"),
                ));
            }
        } else {
            if n != self.first_ids.len() {
                return Err(self.err(
                    s,
                    None,
                    "id",
                    format!(
                        "snapshot has {n} particles but the first snapshot has {}",
                        self.first_ids.len()
                    ),
                ));
            }
            if let Some(k) = (0..n).find(|&k| ids[self.order[k]] != self.first_ids[k]) {
                let i = self.order[k];
                return Err(self.err(
                    s,
                    Some(i),
                    "id",
                    format!("particle id {} is not in the first snapshot", ids[i]),
                ));
            }
        }
        self.check_box(s)?;
        if self.spec.check_overlap {
            self.check_overlap(s)?;
        }
        let h = self.hasher.get_or_insert_with(|| ContentHasher::new(omega));
        h.push_columns(
            &vec![s.t; n],
            &s.id,
            &s.x,
            &s.z,
            &s.vx,
            &s.vz,
            s.omega.as_deref(),
        );
        self.last_t = Some(s.t);
        self.rows += n as u64;
        self.snapshots += 1;
        Ok(())
    }

    fn check_box(&self, s: &Snapshot) -> Result<()> {
        let tol = self.spec.tolerance;
        let Some(l) = self.width else {
            return Err(StoreError::invalid(
                &self.path,
                Location::File,
                "width",
                "the bed width is unknown: give --width, --width-m or --mu (or a LAMMPS box)",
            ));
        };
        let (xlo, xhi) = if self.spec.periodic {
            (0.0, l)
        } else {
            (0.5, l - 0.5)
        };
        for i in 0..s.x.len() {
            let x = s.x[i];
            if x < xlo - tol || x > xhi + tol {
                let side = if self.spec.periodic {
                    "periodic box"
                } else {
                    "walls"
                };
                return Err(self.err(s, Some(i), "x", format!("x = {x} is outside the box: [{xlo}, {xhi}] D for {side} of width L = {l} D")));
            }
            let z = s.z[i];
            if z < 0.5 - tol {
                return Err(self.err(
                    s,
                    Some(i),
                    "z",
                    format!("z = {z} is below the floor: disk centres have z >= 0.5 D"),
                ));
            }
            if let Some(h) = self.spec.ceiling {
                // A NaN ceiling fails the check instead of disabling it.
                if h.is_nan() || z > h - 0.5 + tol {
                    return Err(self.err(
                        s,
                        Some(i),
                        "z",
                        format!("z = {z} is above the ceiling at {h} D"),
                    ));
                }
            }
        }
        Ok(())
    }

    fn check_overlap(&self, s: &Snapshot) -> Result<()> {
        let l = self.width.unwrap_or(1.0);
        // Cells at least 1 D wide, in a hash map of the occupied ones: memory is O(N)
        // whatever the extent of the data (a disk at z = 1e18, a width of 1e17 D).
        let nxf = l.floor().clamp(1.0, (i64::MAX / 2) as f64);
        let cell_w = l / nxf;
        let nx = nxf as i64;
        let cx = |x: f64| ((x / cell_w).floor() as i64).clamp(0, nx - 1);
        let cz = |z: f64| z.floor() as i64; // saturating
        let mut cells: HashMap<(i64, i64), Vec<usize>> = HashMap::with_capacity(s.x.len());
        for i in 0..s.x.len() {
            cells.entry((cx(s.x[i]), cz(s.z[i]))).or_default().push(i);
        }
        let min2 = (1.0 - self.spec.tolerance).powi(2);
        for i in 0..s.x.len() {
            let (ix, iz) = (cx(s.x[i]), cz(s.z[i]));
            for dz in -1..=1i64 {
                let jz = iz.saturating_add(dz);
                for dx in -1..=1i64 {
                    let mut jx = ix + dx;
                    if self.spec.periodic {
                        jx = jx.rem_euclid(nx);
                    } else if !(0..nx).contains(&jx) {
                        continue;
                    }
                    let Some(cell) = cells.get(&(jx, jz)) else {
                        continue;
                    };
                    for &j in cell {
                        if j <= i {
                            continue;
                        }
                        let mut ddx = (s.x[i] - s.x[j]).abs();
                        if self.spec.periodic {
                            ddx = ddx.min(l - ddx);
                        }
                        let ddz = s.z[i] - s.z[j];
                        let d2 = ddx * ddx + ddz * ddz;
                        if d2 < min2 {
                            return Err(self.err(
                                s,
                                Some(j),
                                "x",
                                format!(
                                    "particles {} and {} overlap: centre distance {:.6} D < D",
                                    s.id[i],
                                    s.id[j],
                                    d2.sqrt()
                                ),
                            ));
                        }
                    }
                }
            }
        }
        Ok(())
    }

    /// Finish: the file's summary, or an error if it held no snapshot.
    pub fn finish(self) -> Result<Validated> {
        let Some(h) = self.hasher else {
            return Err(StoreError::invalid(
                &self.path,
                Location::File,
                "t",
                "no snapshot rows in the file",
            ));
        };
        Ok(Validated {
            path: self.path,
            n_particles: self.first_ids.len() as u64,
            width: self.width.unwrap_or(f64::NAN),
            with_omega: self.with_omega.unwrap_or(false),
            rows: self.rows,
            snapshots: self.snapshots,
            t_range: (self.first_t, self.last_t.unwrap_or(self.first_t)),
            content_hash: h.finish(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec(width: f64) -> BoxSpec {
        BoxSpec {
            width: Some(width),
            mu: None,
            periodic: true,
            ceiling: None,
            tolerance: 1e-6,
            check_overlap: true,
        }
    }

    fn snap(x: &[f64], z: &[f64]) -> Snapshot {
        let mut s = Snapshot::with_capacity(x.len(), false);
        s.id = (0..x.len() as i64).collect();
        s.x = x.to_vec();
        s.z = z.to_vec();
        s.vx = vec![0.0; x.len()];
        s.vz = vec![0.0; x.len()];
        s.index = 1;
        s.first_loc = 1;
        s
    }

    #[test]
    fn the_overlap_grid_is_sparse_for_huge_extents() {
        // A dense grid over these extents would need ~1e18 cells.
        let p = Path::new("huge.csv");
        let mut v = Validator::new(p, spec(20.0));
        v.push(&snap(&[1.0], &[1e18])).unwrap();
        let mut v = Validator::new(p, spec(1e17));
        v.push(&snap(&[1.0, 5e16], &[0.5, 1e300])).unwrap();
        // Overlaps are still found, across the periodic seam and far up.
        let mut v = Validator::new(p, spec(1e17));
        let e = v.push(&snap(&[0.2, 1e17 - 0.2], &[1e6, 1e6])).unwrap_err();
        assert!(e.to_string().contains("overlap"), "{e}");
        let mut v = Validator::new(p, spec(20.0));
        let e = v.push(&snap(&[3.0, 3.5], &[1e9, 1e9 + 0.5])).unwrap_err();
        assert!(e.to_string().contains("overlap"), "{e}");
    }
}
