//! Cell grid (cell list) for neighbour search.
//!
//! The bed `[0, L] x [0, inf)` is cut into `ncols x nrows` cells of width `w = L/ncols` and
//! height `h`, both at least `1 + 1e-6` `D` (slightly above one diameter so round-off in a
//! cell-crossing time cannot hide a contact). The top row is open upwards: every disk above
//! the grid lives in it. Each cell keeps an intrusive doubly linked list of its disks
//! (`head`, `next`, `prev`), so moving a disk between cells is `O(1)` and costs 8 bytes per
//! disk plus 4 per cell.

/// Sentinel "no disk".
pub const NONE: u32 = u32::MAX;

/// Smallest cell edge, in `D`.
pub const MIN_CELL: f64 = 1.0 + 1e-6;

/// The cell grid. Lengths in `D`.
#[derive(Debug, Clone)]
pub struct Grid {
    /// Number of columns.
    pub ncols: u32,
    /// Number of rows (the top one open upwards).
    pub nrows: u32,
    /// Cell width (`D`).
    pub w: f64,
    /// Cell height (`D`).
    pub h: f64,
    head: Vec<u32>,
    /// Next disk in the same cell.
    pub next: Vec<u32>,
    prev: Vec<u32>,
    /// `(column, row)` of each disk.
    pub cell: Vec<(u32, u32)>,
}

impl Grid {
    /// A grid of width `width` (`D`) and at least `height` (`D`) of rows, for `n` disks.
    pub fn new(n: usize, width: f64, height: f64) -> Self {
        let ncols = ((width / MIN_CELL).floor() as u32).max(1);
        let w = width / ncols as f64;
        let h = MIN_CELL;
        let nrows = ((height / h).ceil() as u32).max(1);
        Grid {
            ncols,
            nrows,
            w,
            h,
            head: vec![NONE; ncols as usize * nrows as usize],
            next: vec![NONE; n],
            prev: vec![NONE; n],
            cell: vec![(0, 0); n],
        }
    }

    /// Linear index of a cell.
    #[inline(always)]
    pub fn index(&self, col: u32, row: u32) -> usize {
        row as usize * self.ncols as usize + col as usize
    }

    /// First disk of cell `idx`, or [`NONE`].
    #[inline(always)]
    pub fn head(&self, idx: usize) -> u32 {
        self.head[idx]
    }

    /// The cell that contains the point `(x, z)` (clamped to the grid).
    pub fn locate(&self, x: f64, z: f64) -> (u32, u32) {
        let col = ((x / self.w).floor().max(0.0) as u32).min(self.ncols - 1);
        let row = ((z / self.h).floor().max(0.0) as u32).min(self.nrows - 1);
        (col, row)
    }

    /// Put disk `i` into cell `(col, row)` (it must not be in any list).
    #[inline]
    pub fn insert(&mut self, i: usize, col: u32, row: u32) {
        let idx = self.index(col, row);
        let h = self.head[idx];
        self.next[i] = h;
        self.prev[i] = NONE;
        if h != NONE {
            self.prev[h as usize] = i as u32;
        }
        self.head[idx] = i as u32;
        self.cell[i] = (col, row);
    }

    /// Take disk `i` out of its cell's list.
    #[inline]
    pub fn remove(&mut self, i: usize) {
        let (col, row) = self.cell[i];
        let (p, nx) = (self.prev[i], self.next[i]);
        if p != NONE {
            self.next[p as usize] = nx;
        } else {
            let idx = self.index(col, row);
            self.head[idx] = nx;
        }
        if nx != NONE {
            self.prev[nx as usize] = p;
        }
    }

    /// Move disk `i` to cell `(col, row)`.
    #[inline]
    pub fn relocate(&mut self, i: usize, col: u32, row: u32) {
        self.remove(i);
        self.insert(i, col, row);
    }

    /// Empty every list and insert all disks from their positions, in index order (so the
    /// lists after a rebuild depend on the positions alone).
    pub fn rebuild(&mut self, positions: impl Iterator<Item = (f64, f64)>) {
        self.head.iter_mut().for_each(|h| *h = NONE);
        let mut placed = Vec::new();
        for (i, (x, z)) in positions.enumerate() {
            placed.push((i, self.locate(x, z)));
        }
        // Insert in reverse so that each list runs in increasing index order.
        for &(i, (c, r)) in placed.iter().rev() {
            self.insert(i, c, r);
        }
    }

    /// Heap bytes used by the grid.
    pub fn bytes(&self) -> usize {
        4 * (self.head.capacity() + self.next.capacity() + self.prev.capacity())
            + 8 * self.cell.capacity()
    }
}
