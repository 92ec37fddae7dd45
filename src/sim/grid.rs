//! Cell grid (cell list) for neighbour search.
//!
//! The bed `[0, L] x [0, H)` is cut into `ncols x nrows` cells of width `w = L/ncols` and
//! height `h`, both at least `1 + 1e-6` `D` (slightly above one diameter so that round-off in
//! a cell-crossing time cannot hide a contact). Above the grid lies the *sky*, one list of
//! all disks higher than `H`; a disk in the sky still tracks its column.
//!
//! A cell of side just above `D` can hold at most 4 non-overlapping disk centres (5 points
//! in a square of side `s` are always within `s / sqrt 2` of each other), so each cell is a
//! fixed array of 4 slots: 20 bytes a cell, contiguous, no pointer chasing. Moving a disk
//! between cells is `O(1)`.

/// Smallest cell edge, in `D`.
pub const MIN_CELL: f64 = 1.0 + 1e-6;

/// Slots per cell.
pub const SLOTS: usize = 4;

/// Most cells of a grid (`2^27`, 2.5 GiB of cells): a bed that needs more is refused
/// rather than aborting on a failed allocation.
pub const MAX_CELLS: u64 = 1 << 27;

/// Disks in the sky (above the cell grid, where every disk is a neighbour of every other)
/// beyond which the engine grows the grid: a bed heated far above the temperature its
/// grid was sized for (driving) would otherwise spend most of its time scanning the sky.
/// The grid then gets rows up to twice the highest disk, at least twice as many as
/// before, at most [`GRID_CELLS_PER_DISK`] cells per disk, and all disks are
/// synchronised (as at a checkpoint). The moment depends on the trajectory alone, not on
/// sampling or stops, and a checkpoint records the rows: runs stay exactly repeatable.
pub const SKY_LIMIT: usize = 32;

/// Most cells per disk that growing the grid may reach (20 bytes each).
pub const GRID_CELLS_PER_DISK: u64 = 128;

/// Most candidates a 3 x 3 block of cells can hold.
pub const BLOCK: usize = 9 * SLOTS;

#[derive(Debug, Clone, Copy, Default)]
struct Cell {
    n: u32,
    s: [u32; SLOTS],
}

/// The cell grid. Lengths in `D`.
#[derive(Debug, Clone)]
pub struct Grid {
    /// Number of columns.
    pub ncols: u32,
    /// Number of rows below the sky; row index `nrows` is the sky.
    pub nrows: u32,
    /// Cell width (`D`).
    pub w: f64,
    /// Cell height (`D`).
    pub h: f64,
    cells: Vec<Cell>,
    sky: Vec<u32>,
    /// Bits of a cell number ([`Self::cell_id`]) that hold the row (rows `0..=nrows` fit).
    row_bits: u32,
}

impl Grid {
    /// The shape `(ncols, nrows)` of the grid of width `width` (`D`) and at least `height`
    /// (`D`) of rows, or an error if it has more than [`MAX_CELLS`] cells.
    pub fn shape(width: f64, height: f64) -> Result<(u32, u32), String> {
        // In floating point, so that a huge bed cannot saturate or wrap an integer; both
        // counts are integers below 2^53 when they pass, hence exact.
        let cols = (width / MIN_CELL).floor().max(1.0);
        let rows = (height / MIN_CELL).ceil().max(1.0);
        let max = MAX_CELLS as f64;
        if cols <= max && rows <= max && cols * rows <= max {
            Ok((cols as u32, rows as u32))
        } else {
            Err(format!(
                "the bed is too large for the cell grid: {cols:e} columns of {rows:e} cells \
                 (width {width:e} D, height {height:e} D) exceed its limit of {MAX_CELLS} cells \
                 ({:.1} GB)",
                (MAX_CELLS as usize * std::mem::size_of::<Cell>()) as f64 * 1e-9
            ))
        }
    }

    /// A grid of width `width` (`D`) and at least `height` (`D`) of rows, for `n` disks;
    /// an error if it has more than [`MAX_CELLS`] cells or its cells cannot be numbered in
    /// 32 bits ([`Self::cell_id`]).
    pub fn new(n: usize, width: f64, height: f64) -> Result<Self, String> {
        let (_, nrows) = Self::shape(width, height)?;
        Self::with_rows(n, width, nrows)
    }

    /// A grid of width `width` (`D`) with `nrows` rows, for `n` disks; the same errors as
    /// [`Self::new`].
    pub fn with_rows(n: usize, width: f64, nrows: u32) -> Result<Self, String> {
        let (ncols, _) = Self::shape(width, 1.0)?;
        if nrows == 0 || u64::from(ncols) * u64::from(nrows) > MAX_CELLS {
            return Err(format!(
                "the bed is too large for the cell grid: {ncols} columns of {nrows} cells \
                 exceed its limit of {MAX_CELLS} cells"
            ));
        }
        let w = width / ncols as f64;
        let h = MIN_CELL;
        let Some(row_bits) = row_bits(ncols, nrows) else {
            return Err(format!(
                "the bed is too large for the cell grid: {ncols} columns of {nrows} cells \
                 (width {width} D) do not fit 32-bit cell numbers"
            ));
        };
        Ok(Grid {
            ncols,
            nrows,
            row_bits,
            w,
            h,
            cells: vec![Cell::default(); ncols as usize * nrows as usize],
            sky: Vec::with_capacity(n.min(64)),
        })
    }

    #[inline(always)]
    fn index(&self, col: u32, row: u32) -> usize {
        // Column-major: a column of cells is contiguous.
        col as usize * self.nrows as usize + row as usize
    }

    /// The cell that contains the point `(x, z)` (columns clamped; above the grid: sky).
    pub fn locate(&self, x: f64, z: f64) -> (u32, u32) {
        let col = ((x / self.w).floor().max(0.0) as u32).min(self.ncols - 1);
        let row = ((z / self.h).floor().max(0.0) as u32).min(self.nrows);
        (col, row)
    }

    /// Put disk `i` into cell `(col, row)` (it must not be in any cell).
    ///
    /// # Panics
    /// If a cell would hold more than 4 disks, which non-overlapping disks cannot do.
    #[inline]
    pub fn insert(&mut self, i: usize, col: u32, row: u32) {
        if row == self.nrows {
            self.sky.push(i as u32);
            return;
        }
        let idx = self.index(col, row);
        let c = &mut self.cells[idx];
        assert!(
            (c.n as usize) < SLOTS,
            "cell ({col}, {row}) overfull: disks overlap"
        );
        c.s[c.n as usize] = i as u32;
        c.n += 1;
    }

    /// Take disk `i` out of cell `(col, row)`.
    #[inline]
    pub fn remove(&mut self, i: usize, col: u32, row: u32) {
        let iu = i as u32;
        if row == self.nrows {
            if let Some(k) = self.sky.iter().position(|&j| j == iu) {
                self.sky.remove(k);
            }
            return;
        }
        let idx = self.index(col, row);
        let c = &mut self.cells[idx];
        let n = c.n as usize;
        if let Some(k) = c.s[..n].iter().position(|&j| j == iu) {
            c.s[k] = c.s[n - 1];
            c.n -= 1;
        }
    }

    /// Move disk `i` from cell `from` to cell `to` (`(column, row)` each).
    #[inline]
    pub fn relocate(&mut self, i: usize, from: (u32, u32), to: (u32, u32)) {
        self.remove(i, from.0, from.1);
        self.insert(i, to.0, to.1);
    }

    /// Empty every cell and insert disk `i` into `cells[i]`, in index order (so the cells
    /// after a rebuild depend on the assignment alone).
    pub fn rebuild(&mut self, cells: &[(u32, u32)]) {
        self.cells.iter_mut().for_each(|c| c.n = 0);
        self.sky.clear();
        for (i, &(c, r)) in cells.iter().enumerate() {
            self.insert(i, c, r);
        }
    }

    /// Disks in the 3 x 3 block of grid cells around `(col, row)` (the disk itself included)
    /// into `out`; returns how many. Columns wrap if `periodic`. The sky is not included:
    /// see [`Grid::sky_near`].
    #[inline(always)]
    pub fn gather(&self, col: u32, row: u32, periodic: bool, out: &mut [u32; BLOCK]) -> usize {
        let ncols = self.ncols;
        let r0 = row.saturating_sub(1);
        let r1 = (row + 1).min(self.nrows - 1);
        let (cols, nc): ([u32; 3], usize) = if periodic {
            (
                [
                    if col == 0 { ncols - 1 } else { col - 1 },
                    col,
                    if col + 1 == ncols { 0 } else { col + 1 },
                ],
                3,
            )
        } else {
            let c0 = col.saturating_sub(1);
            let c1 = (col + 1).min(ncols - 1);
            ([c0, c0 + 1, c0 + 2], (c1 - c0 + 1) as usize)
        };
        let mut k = 0;
        if r0 > r1 {
            return 0;
        }
        for &c in &cols[..nc] {
            let base = self.index(c, 0);
            for cell in &self.cells[base + r0 as usize..=base + r1 as usize] {
                out[k..k + SLOTS].copy_from_slice(&cell.s);
                k += cell.n as usize;
            }
        }
        k
    }

    /// A cell `(col, row)` (row `nrows`: the sky above column `col`) as one number, the
    /// row in the low bits so that [`Self::col_row`] is a shift and a mask. Exact: `new`
    /// refuses grids whose cells do not fit.
    #[inline(always)]
    pub fn cell_id(&self, col: u32, row: u32) -> u32 {
        (col << self.row_bits) | row
    }

    /// The cell `(col, row)` of a [`Self::cell_id`].
    #[inline(always)]
    pub fn col_row(&self, id: u32) -> (u32, u32) {
        (id >> self.row_bits, id & ((1 << self.row_bits) - 1))
    }

    /// Start loading the cells of the 3 x 3 block around the cell `id` ([`Self::cell_id`];
    /// a hint only: no effect on results).
    #[inline(always)]
    pub fn prefetch_block(&self, id: u32, periodic: bool) {
        if let Some((cols, r0, r1)) = self.block(id, periodic) {
            for c in cols {
                super::prefetch::prefetch(&self.cells[self.index(c, r0)]);
                super::prefetch::prefetch(&self.cells[self.index(c, r1)]);
            }
        }
    }

    /// The columns and the row range of the 3 x 3 block around the cell `id` (columns may
    /// repeat at a wall); `None` for the sky or an id outside the grid (a stale hint).
    #[inline(always)]
    fn block(&self, id: u32, periodic: bool) -> Option<([u32; 3], u32, u32)> {
        let (col, row) = self.col_row(id);
        if col >= self.ncols || row >= self.nrows {
            return None;
        }
        let r0 = row.saturating_sub(1);
        let r1 = (row + 1).min(self.nrows - 1);
        let left = if col > 0 {
            col - 1
        } else if periodic {
            self.ncols - 1
        } else {
            col
        };
        let right = if col + 1 < self.ncols {
            col + 1
        } else if periodic {
            0
        } else {
            col
        };
        Some(([left, col, right], r0, r1))
    }

    /// The sky's disks if a disk in row `row` can touch them (top grid row or sky), else
    /// an empty slice.
    #[inline(always)]
    pub fn sky_near(&self, row: u32) -> &[u32] {
        if row + 1 >= self.nrows {
            &self.sky
        } else {
            &[]
        }
    }

    /// Number of disks in the sky.
    pub fn sky_len(&self) -> usize {
        self.sky.len()
    }

    /// Most rows this grid may grow to for `n` disks ([`GRID_CELLS_PER_DISK`],
    /// [`MAX_CELLS`] and 32-bit cell numbers), never fewer than it has.
    pub fn cap_rows(&self, n: usize) -> u32 {
        let cells = GRID_CELLS_PER_DISK.saturating_mul(n as u64).min(MAX_CELLS);
        let mut rows = (cells / u64::from(self.ncols)).min(u64::from(u32::MAX >> 1)) as u32;
        while rows > self.nrows && row_bits(self.ncols, rows).is_none() {
            rows /= 2;
        }
        rows.max(self.nrows)
    }

    /// Rows of the grown grid ([`SKY_LIMIT`]) when the highest disk is at `z_max` (`D`):
    /// up to `2 z_max`, at least twice the rows it has, at most `cap` (from
    /// [`Self::cap_rows`]).
    pub fn grown_rows(&self, z_max: f64, cap: u32) -> u32 {
        let want = (2.0 * z_max / self.h)
            .ceil()
            .clamp(0.0, f64::from(u32::MAX)) as u32;
        want.max(self.nrows.saturating_mul(2)).min(cap)
    }

    /// Heap bytes used by the grid.
    pub fn bytes(&self) -> usize {
        self.cells.capacity() * std::mem::size_of::<Cell>() + 4 * self.sky.capacity()
    }
}

/// Bits of a cell number that hold the row for a grid of `ncols x nrows` cells (rows
/// `0..=nrows`, the sky included), or `None` if its cell numbers do not fit 32 bits.
fn row_bits(ncols: u32, nrows: u32) -> Option<u32> {
    let bits = u64::from(nrows)
        .checked_add(1)?
        .next_power_of_two()
        .trailing_zeros();
    (bits < 32 && u64::from(ncols) << bits <= 1 << 32).then_some(bits)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gather_finds_block_members() {
        let mut g = Grid::new(4, 10.0, 5.0).unwrap();
        g.insert(0, 0, 0);
        let last = g.ncols - 1;
        g.insert(1, last, 1);
        g.insert(2, 5, 1);
        g.insert(3, 1, g.nrows);
        let mut out = [0u32; BLOCK];
        let k = g.gather(0, 0, true, &mut out);
        let mut got = out[..k].to_vec();
        got.sort();
        assert_eq!(got, vec![0, 1]);
        assert_eq!(g.gather(0, 0, false, &mut out), 1);
        assert_eq!(g.sky_near(g.nrows - 1), &[3]);
        assert!(g.sky_near(0).is_empty());
        g.relocate(3, (1, g.nrows), (1, 0));
        assert!(g.sky_near(g.nrows - 1).is_empty());
        assert_eq!(g.gather(0, 0, false, &mut out), 2);
    }

    #[test]
    fn cell_numbers_round_trip_and_grids_that_cannot_be_numbered_are_refused() {
        let g = Grid::new(1000, 2500.0, 90.0).unwrap();
        for (c, r) in [(0, 0), (g.ncols - 1, g.nrows), (1234, 17), (7, g.nrows - 1)] {
            assert_eq!(g.col_row(g.cell_id(c, r)), (c, r));
        }
        // 2^25 columns of 127 rows (7 row bits with the sky) fit 32 bits; one more does not.
        assert_eq!(row_bits(1 << 25, 127), Some(7));
        assert_eq!(row_bits((1 << 25) + 1, 127), None);
        assert_eq!(row_bits(1 << 24, 128), Some(8));
        let e = Grid::new(1, ((1u64 << 25) + 1) as f64 * MIN_CELL, 126.5).unwrap_err();
        assert!(e.contains("too large for the cell grid"), "{e}");
    }

    #[test]
    fn grids_of_more_than_max_cells_are_refused_not_allocated() {
        // 1e8 D wide: 5e9 cells (52 GB). A height of 1e12 D used to saturate the row count
        // at u32::MAX, and `nrows + 1` wrapped to 0 so the numbering check passed.
        for (w, h) in [(1e8, 26.0), (10.0, 1e12), (10.0, 1e300), (1e300, 10.0)] {
            let e = Grid::new(200, w, h).unwrap_err();
            assert!(e.contains("134217728 cells"), "{e}");
        }
        // A 32-bit row field would leave no column bits (and overflow the row mask).
        assert_eq!(row_bits(1, u32::MAX), None);
        assert_eq!(row_bits(1, 1 << 31), None);
        // The largest allowed grid has a shape (not allocated here).
        assert!(Grid::shape(1024.5 * MIN_CELL, 131071.5 * MIN_CELL).is_ok());
        assert!(Grid::shape(1025.5 * MIN_CELL, 131071.5 * MIN_CELL).is_err());
    }

    #[test]
    fn grown_rows_double_at_least_and_stop_at_the_cap() {
        // 25 D wide (24 columns), 80 rows, 1000 disks: cap 128 000 cells = 5333 rows.
        let g = Grid::new(1000, 25.0, 80.0).unwrap();
        assert_eq!((g.ncols, g.nrows), (24, 80));
        let cap = g.cap_rows(1000);
        assert_eq!(cap, 128_000 / 24);
        assert!(u64::from(cap) * 24 <= super::GRID_CELLS_PER_DISK * 1000);
        // Just above the grid: twice the rows; far above: twice the highest disk; beyond
        // the cap: the cap.
        assert_eq!(g.grown_rows(90.0, cap), 180);
        assert_eq!(g.grown_rows(500.0, cap), (1000.0 / g.h).ceil() as u32);
        assert_eq!(g.grown_rows(1e9, cap), cap);
        assert_eq!(g.grown_rows(f64::INFINITY, cap), cap);
        // A cap below the rows it has is the rows it has.
        let few = Grid::new(2, 25.0, 80.0).unwrap();
        assert_eq!(few.cap_rows(2), 80);
        assert!(Grid::with_rows(1000, 25.0, cap).is_ok());
        assert!(Grid::with_rows(1000, 25.0, 0).is_err());
    }
}
