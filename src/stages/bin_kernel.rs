//! # The histogram pass of `bin`: Arrow/Parquet row groups → (block, bin) sums
//!
//! The hot pass of `bin` reads `t, z, vx, vz` row group by row group with the
//! `parquet` crate's Arrow reader (projection: only those four columns) and sums
//! counts and `v^2` per `(block, bin)` in a tight loop; row groups are shared
//! round-robin between threads, each with its own dense accumulator, merged at the
//! end. Memory is one batch per thread plus the `blocks × bins` sums, whatever the
//! number of snapshots. `frostbed bench stages` compares it with the equivalent
//! polars lazy group-by (`bin`'s `polars_histogram`, the `--engine polars` path) and with DuckDB.

use std::path::{Path, PathBuf};

use arrow::array::{Array, Float64Array};
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
use parquet::arrow::ProjectionMask;

use super::{Result, StageError};

/// Rows per decoded batch (small enough to stay in cache between decode and sum).
const BATCH_ROWS: usize = 8192;

/// Blocks of (nearly) equal numbers of snapshots. Every snapshot of a run has the same
/// `N` disks (`simulate` writes them so, `append` validates it), so the global row `r`
/// belongs to snapshot `r / N`; snapshots `k0..` are used (the equilibration cut) and
/// snapshot `k0 + j` is in block `floor(j · B / n)` (see
/// [`crate::analysis::binning::block_starts`]). Both histogram engines use this
/// integer arithmetic, so they assign every row to the same block.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Blocks {
    /// Disks per snapshot.
    pub per_snapshot: u64,
    /// First snapshot used.
    pub first: u64,
    /// Snapshots used.
    pub snapshots: u64,
    /// Number of blocks.
    pub blocks: usize,
}

impl Blocks {
    /// The block of global row `r`, or `None` before the cut.
    #[inline]
    pub fn of_row(&self, r: u64) -> Option<usize> {
        let k = r / self.per_snapshot;
        (k >= self.first && k < self.first + self.snapshots)
            .then(|| ((k - self.first) * self.blocks as u64 / self.snapshots) as usize)
    }

    /// Snapshots in each block.
    pub fn snapshots_per_block(&self) -> Vec<u64> {
        let n = self.snapshots as usize;
        let st = crate::analysis::binning::block_starts(n, self.blocks);
        (0..self.blocks)
            .map(|b| (st.get(b + 1).copied().unwrap_or(n) - st[b]) as u64)
            .collect()
    }
}

/// Most bins a profile may have: `2^18`, 262 144 (a bed 131 072 D high in the default
/// 0.5 D bins; the dense sums of 16 blocks then take 67 MB per thread).
pub const MAX_BINS: usize = 1 << 18;

/// The error for a disk centre at `z` in bin `MAX_BINS` or above.
pub fn too_many_bins(run: &str, z: f64, z_origin: f64, width: f64) -> StageError {
    StageError::setting(
        "bin-width",
        format!(
            "run `{run}` has a disk at z = {z} D, {} bins of {width} D above --z-origin {z_origin}: \
             more than the {MAX_BINS} bins a profile may have; use wider bins",
            ((z - z_origin) / width).floor()
        ),
    )
}

/// Dense per-thread sums, `[bin * blocks + block]`.
#[derive(Debug, Default, Clone)]
pub struct Sums {
    /// Number of blocks.
    pub blocks: usize,
    /// Centre counts.
    pub n: Vec<f64>,
    /// Sums of `v^2`.
    pub v2: Vec<f64>,
}

impl Sums {
    fn add(&mut self, block: usize, bin: usize, v2: f64) {
        let k = bin * self.blocks + block;
        if k >= self.n.len() {
            let len = (bin + 1) * self.blocks;
            self.n.resize(len, 0.0);
            self.v2.resize(len, 0.0);
        }
        self.n[k] += 1.0;
        self.v2[k] += v2;
    }

    fn merge(&mut self, o: &Sums) {
        if o.n.len() > self.n.len() {
            self.n.resize(o.n.len(), 0.0);
            self.v2.resize(o.n.len(), 0.0);
        }
        for (k, (&a, &b)) in o.n.iter().zip(&o.v2).enumerate() {
            self.n[k] += a;
            self.v2[k] += b;
        }
    }
}

fn err(run: &str, path: &Path, e: impl std::fmt::Display) -> StageError {
    StageError::run(run, "snapshots", format!("{}: {e}", path.display()))
}

fn f64s<'a>(
    run: &str,
    path: &Path,
    b: &'a arrow::array::RecordBatch,
    name: &str,
) -> Result<&'a Float64Array> {
    b.column_by_name(name)
        .and_then(|c| c.as_any().downcast_ref::<Float64Array>())
        .ok_or_else(|| err(run, path, format!("column `{name}` missing or not f64")))
}

/// One file's row groups `groups`, summed into `out`.
#[allow(clippy::too_many_arguments)] // the pass's whole configuration
fn sum_groups(
    run: &str,
    path: &Path,
    groups: Vec<(usize, u64)>,
    blk: &Blocks,
    z_origin: f64,
    width: f64,
    out: &mut Sums,
) -> Result<()> {
    if groups.is_empty() {
        return Ok(());
    }
    let file = std::fs::File::open(path).map_err(|e| err(run, path, e))?;
    let b = ParquetRecordBatchReaderBuilder::try_new(file).map_err(|e| err(run, path, e))?;
    let schema = b.parquet_schema();
    let leaves: Vec<usize> = ["z", "vx", "vz"]
        .iter()
        .map(|n| {
            (0..schema.num_columns())
                .find(|&i| schema.column(i).name() == *n)
                .ok_or_else(|| err(run, path, format!("no column `{n}`")))
        })
        .collect::<Result<_>>()?;
    let mask = ProjectionMask::leaves(schema, leaves);
    let mut row = groups[0].1;
    let reader = b
        .with_projection(mask)
        .with_row_groups(groups.iter().map(|g| g.0).collect())
        .with_batch_size(BATCH_ROWS)
        .build()
        .map_err(|e| err(run, path, e))?;
    let inv_w = 1.0 / width;
    for batch in reader {
        let batch = batch.map_err(|e| err(run, path, e))?;
        let (z, vx, vz) = (
            f64s(run, path, &batch, "z")?,
            f64s(run, path, &batch, "vx")?,
            f64s(run, path, &batch, "vz")?,
        );
        if z.null_count() + vx.null_count() + vz.null_count() > 0 {
            return Err(err(run, path, "null values in z, vx or vz"));
        }
        let (z, vx, vz) = (z.values(), vx.values(), vz.values());
        // Rows of one snapshot are contiguous: walk snapshot by snapshot.
        let n = z.len() as u64;
        let mut i = 0u64;
        while i < n {
            let r = row + i;
            let snap_end = (r / blk.per_snapshot + 1) * blk.per_snapshot;
            let end = (snap_end - row).min(n);
            if let Some(block) = blk.of_row(r) {
                for j in i as usize..end as usize {
                    let h = (z[j] - z_origin) * inv_w;
                    if h >= 0.0 {
                        if h >= MAX_BINS as f64 {
                            return Err(too_many_bins(run, z[j], z_origin, width));
                        }
                        out.add(block, h as usize, vx[j] * vx[j] + vz[j] * vz[j]);
                    }
                }
            }
            i = end;
        }
        row += n;
    }
    Ok(())
}

/// A file (index) and its row groups with their first global row.
type FileGroups = (usize, Vec<(usize, u64)>);

/// Sum `(block, bin)` counts and `v^2` over `files` (in order), with `threads` threads,
/// in one pass that reads only `z, vx, vz`.
pub fn histogram(
    run: &str,
    files: &[PathBuf],
    blk: &Blocks,
    z_origin: f64,
    width: f64,
    threads: usize,
) -> Result<Sums> {
    let blocks = blk.blocks;
    // Row groups of every file with their first global row, dealt round-robin to the
    // threads; each reader gets one row group (its rows are then consecutive).
    let mut work: Vec<Vec<FileGroups>> = vec![Vec::new(); threads.max(1)];
    let (mut k, mut row) = (0usize, 0u64);
    for (fi, f) in files.iter().enumerate() {
        let file = std::fs::File::open(f).map_err(|e| err(run, f, e))?;
        let b = ParquetRecordBatchReaderBuilder::try_new(file).map_err(|e| err(run, f, e))?;
        for g in 0..b.metadata().num_row_groups() {
            let rows = b.metadata().row_group(g).num_rows() as u64;
            let last = (row + rows).saturating_sub(1);
            // Skip row groups wholly outside the cuts.
            let first_snap = row / blk.per_snapshot;
            let last_snap = last / blk.per_snapshot;
            if last_snap >= blk.first && first_snap < blk.first + blk.snapshots {
                work[k % threads.max(1)].push((fi, vec![(g, row)]));
                k += 1;
            }
            row += rows;
        }
    }
    let results: Vec<Result<Sums>> = std::thread::scope(|s| {
        let hs: Vec<_> = work
            .into_iter()
            .map(|items| {
                s.spawn(move || {
                    let mut sums = Sums {
                        blocks,
                        ..Default::default()
                    };
                    for (fi, gs) in items {
                        sum_groups(run, &files[fi], gs, blk, z_origin, width, &mut sums)?;
                    }
                    Ok(sums)
                })
            })
            .collect();
        hs.into_iter()
            .map(|h| {
                h.join().unwrap_or_else(|_| {
                    Err(StageError::run(
                        run,
                        "snapshots",
                        "a binning thread panicked",
                    ))
                })
            })
            .collect()
    });
    let mut total = Sums {
        blocks,
        ..Default::default()
    };
    for r in results {
        total.merge(&r?);
    }
    Ok(total)
}
