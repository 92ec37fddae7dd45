//! Synchronisation points and the engine's self-checks.
//!
//! At every checkpoint interval the engine brings all disks to one time, folds them back
//! into the periodic box, re-sorts the slots spatially (strips of [`STRIP`] cell columns),
//! rebuilds the cell lists and re-predicts every disk. The result depends on the disk
//! states alone, which is what makes checkpoints exact. The self-checks measure how far a
//! disk is outside its cell and how much it overlaps a neighbour (`D`), for the tests.
//!
//! ## References
//! - B. D. Lubachevsky, J. Comput. Phys. 94, 255 (1991): synchronisation of delayed states.

use super::dynamics::{Core, Disk, STRIP};
use super::grid::BLOCK;
use super::kernels::fold_periodic;

impl Core {
    /// Advance every disk to `self.t`, fold `x` back into `[0, L)` (periodic), rebuild the
    /// cell lists from the positions (in index order) and re-predict every disk. The result
    /// depends on the disk states alone, which is what makes checkpoints exact.
    pub fn synchronise(&mut self) {
        let t = self.t;
        let (l, periodic) = (self.s.l, self.s.periodic);
        for d in self.disks_mut() {
            let (x, z, vx, vz) = d.at(t);
            let x = if periodic { fold_periodic(x, l) } else { x };
            *d = Disk { x, z, vx, vz, t };
        }
        self.sort_spatially();
        let cells: Vec<(u32, u32)> = self
            .b
            .iter()
            .map(|b| self.grid.locate(b.d.x, b.d.z))
            .collect();
        for (b, &(c, r)) in self.b.iter_mut().zip(&cells) {
            b.m.cell = self.grid.cell_id(c, r);
        }
        self.grid.rebuild(&cells);
        for i in 0..self.b.len() {
            self.predict(i);
        }
    }

    /// Reorder the internal slots by strips of `STRIP` cell columns, then row, then
    /// column, then external id, so that neighbours sit close together in memory. The
    /// 3 x 3 block around a disk in a strip's middle column is one run of about ten
    /// consecutive slots; for a disk in an edge column, two of its three columns are in
    /// that run. (Sorted by column alone, two of every three columns lay a column's
    /// length away.) The order depends on the states alone, never on history, so a
    /// restored run reorders identically.
    fn sort_spatially(&mut self) {
        let n = self.b.len();
        let mut keys: Vec<(u32, u32, u32, u32, u32)> = (0..n)
            .map(|k| {
                let (c, r) = self.grid.locate(self.b[k].d.x, self.b[k].d.z);
                (c / STRIP, r, c % STRIP, self.ids[k], k as u32)
            })
            .collect();
        keys.sort_unstable();
        let order: Vec<usize> = keys.iter().map(|k| k.4 as usize).collect();
        // In place, cycle by cycle (`v[i]` becomes the old `v[order[i]]`): no second copy
        // of the arrays, so a synchronisation does not raise the peak memory.
        let mut done = vec![false; n];
        permute_in_place(&mut self.b, &order, &mut done);
        if let Some(w) = &mut self.t_last {
            permute_in_place(w, &order, &mut done);
        }
        permute_in_place(&mut self.ids, &order, &mut done);
        if let Some(w) = &mut self.omega {
            permute_in_place(w, &order, &mut done);
        }
        if let Some(w) = &mut self.next_kick {
            permute_in_place(w, &order, &mut done);
        }
        for (k, &id) in self.ids.iter().enumerate() {
            self.slot[id as usize] = k as u32;
        }
    }

    /// Distance (`D`) of disk `i` outside its assigned cell at time `self.t`.
    pub fn cell_error(&self, i: usize) -> f64 {
        let (x, z, _, _) = self.b[i].d.at(self.t);
        let (col, row) = self.grid.col_row(self.b[i].m.cell);
        let g = &self.grid;
        let (x0, x1) = (col as f64 * g.w, (col + 1) as f64 * g.w);
        let z0 = row as f64 * g.h;
        let z1 = if row >= g.nrows {
            f64::INFINITY
        } else {
            (row + 1) as f64 * g.h
        };
        let z0 = if row == 0 { f64::NEG_INFINITY } else { z0 };
        0.0f64.max(x0 - x).max(x - x1).max(z0 - z).max(z - z1)
    }

    /// Largest overlap `1 - r_ij` (`D`) of disk `i` with any neighbour at time `self.t`
    /// (0 if none overlaps).
    pub fn overlap_near(&self, i: usize) -> f64 {
        let (x, z, _, _) = self.b[i].d.at(self.t);
        let (col, row) = self.grid.col_row(self.b[i].m.cell);
        let mut cand = [0u32; BLOCK];
        let k = self.grid.gather(col, row, self.s.periodic, &mut cand);
        let mut worst = 0.0f64;
        for &j in cand[..k].iter().chain(self.grid.sky_near(row)) {
            let ju = j as usize;
            if ju == i {
                continue;
            }
            let (xj, zj, _, _) = self.b[ju].d.at(self.t);
            let mut dx = x - xj;
            if self.s.periodic {
                dx -= self.s.l * (dx / self.s.l).round();
            }
            let dz = z - zj;
            worst = worst.max(1.0 - (dx * dx + dz * dz).sqrt());
        }
        worst
    }
}

/// Reorder `v` so that `v[i]` becomes the old `v[order[i]]` (`order` a permutation), in
/// place by following its cycles; `done` is scratch of the same length.
fn permute_in_place<T>(v: &mut [T], order: &[usize], done: &mut [bool]) {
    done.iter_mut().for_each(|d| *d = false);
    for start in 0..v.len() {
        let mut i = start;
        while !done[i] {
            done[i] = true;
            let j = order[i];
            if j == start {
                break;
            }
            // `v[j]` still holds the old `v[j]`; position `j` takes over the old
            // `v[start]`, which travels along the cycle to where it belongs.
            v.swap(i, j);
            i = j;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::permute_in_place;

    #[test]
    fn in_place_permutation_matches_a_copy() {
        use crate::sim::streams::{Draws, SimRng};
        use rand::SeedableRng;
        let mut rng = SimRng::seed_from_u64(5);
        for n in [0usize, 1, 2, 7, 100, 1000] {
            // A random permutation (Fisher-Yates) and its naive application.
            let mut order: Vec<usize> = (0..n).collect();
            for i in (1..n).rev() {
                let j = ((rng.uniform() * (i + 1) as f64) as usize).min(i);
                order.swap(i, j);
            }
            let v: Vec<u64> = (0..n as u64).map(|k| k * 7 + 3).collect();
            let want: Vec<u64> = order.iter().map(|&k| v[k]).collect();
            let mut got = v.clone();
            let mut done = vec![true; n];
            permute_in_place(&mut got, &order, &mut done);
            assert_eq!(got, want, "n = {n}");
        }
    }
}
