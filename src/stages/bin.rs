//! # `bin`: snapshots → density profiles (`profiles` table)
//!
//! Every snapshot of a run holds the same `N` disks, so row `r` of the run's files (in
//! part order) belongs to snapshot `r / N`. The equilibration cut is a polars lazy
//! count of the rows with `t < t_min` (row groups pruned by their `t` statistics);
//! the snapshots after it are split in order into `blocks` blocks of nearly equal size
//! ([`super::bin_kernel::Blocks`]). The histogram pass then sums, per `(block, bin)`,
//! the centre counts and `v^2`, with one of two engines that give identical sums:
//! - `kernel` (default): the Parquet row groups, projected to `z, vx, vz`, decoded by
//!   the Arrow reader and summed by a Rust loop on all cores ([`super::bin_kernel`]);
//!   memory is one batch per thread;
//! - `polars`: one polars lazy group-by over a row index, collected by the streaming
//!   engine. `frostbed bench stages` measured it 2.2× slower with 18× the peak memory
//!   (10 M rows: 0.49 s, 348 MiB against 0.21 s, 20 MiB), hence not the default.
//!
//! With `--area`, the exact slice areas are summed by a Rust kernel over the `z`
//! column, read with polars in slices of [`AREA_SLICE_ROWS`] rows (bounded memory).
//! Estimators and errors: [`crate::analysis::binning`].
//!
//! Output: `profiles/run=<id>/<key>.parquet`, one row per bin from the lowest up to the
//! highest occupied one; columns in `docs/stages.md`.

use std::path::PathBuf;

use polars::prelude::*;
use serde_json::json;

use super::bin_kernel::{Blocks, Sums};
use super::shared::SharedPasses;
use super::table::{write, TableBuilder};
use super::{positive, settings_key, Result, StageError};
use crate::analysis::binning::{Accumulator, BinSpec, ProfileEstimate};
use crate::store::{RunEntry, Store};

/// Name of the table written by this stage.
pub const TABLE: &str = "profiles";

/// Rows per slice of the exact-area kernel.
pub const AREA_SLICE_ROWS: usize = 1 << 20;

/// Settings of `bin`.
#[derive(Debug, Clone, PartialEq)]
pub struct BinSettings {
    /// Bin width (`D`), default 0.5.
    pub width: f64,
    /// Lower edge of the lowest bin (`D`), default 0 (the floor).
    pub z_origin: f64,
    /// Equilibration cut: snapshots with `t < t_min` (`sqrt(D/g)`) are skipped. Default
    /// none (simulated runs record production only, unless their scene asks otherwise).
    pub t_min: Option<f64>,
    /// End of the data used: snapshots with `t > t_max` (`sqrt(D/g)`) are skipped. Default
    /// none (all); the convergence study bins prefixes of runs with it.
    pub t_max: Option<f64>,
    /// Blocks for the error estimate, default 16.
    pub blocks: usize,
    /// Also compute the exact area fraction of disk slices, default false.
    pub area: bool,
    /// Engine of the histogram pass (same result; a performance choice).
    pub engine: HistogramEngine,
}

/// Engine of `bin`'s histogram pass; both give the same sums.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum HistogramEngine {
    /// Parquet row groups (Arrow reader, four columns) summed by a Rust kernel on all
    /// cores ([`super::bin_kernel`]); the default, measured faster.
    #[default]
    Kernel,
    /// One polars lazy group-by, collected by the streaming engine.
    Polars,
}

impl Default for BinSettings {
    fn default() -> Self {
        BinSettings {
            width: 0.5,
            z_origin: 0.0,
            t_min: None,
            t_max: None,
            blocks: 16,
            area: false,
            engine: HistogramEngine::Kernel,
        }
    }
}

impl BinSettings {
    /// Validate; errors name the setting.
    pub fn check(&self) -> Result<()> {
        positive("bin-width", self.width)?;
        if !self.z_origin.is_finite() {
            return Err(StageError::setting("z-origin", "must be finite"));
        }
        if let Some(t) = self.t_min {
            if !t.is_finite() {
                return Err(StageError::setting("t-min", "must be finite"));
            }
        }
        if let Some(t) = self.t_max {
            if !t.is_finite() || self.t_min.is_some_and(|a| t <= a) {
                return Err(StageError::setting(
                    "t-max",
                    format!("must be finite and above --t-min, got {t}"),
                ));
            }
        }
        if self.blocks < 2 {
            return Err(StageError::setting(
                "blocks",
                format!("needs at least 2 blocks for an error, got {}", self.blocks),
            ));
        }
        Ok(())
    }

    /// The settings as JSON (recorded in keys).
    pub fn to_json(&self) -> serde_json::Value {
        json!({"width": self.width, "z_origin": self.z_origin, "t_min": self.t_min, "t_max": self.t_max,
               "blocks": self.blocks, "area": self.area})
    }

    /// The settings id: a hash of the settings alone (the same for every run).
    pub fn settings_id(&self) -> String {
        settings_key("bin", &self.to_json())
    }
}

/// One binned run.
#[derive(Debug, Clone)]
pub struct Binned {
    /// The run.
    pub run: String,
    /// File key.
    pub key: String,
    /// The estimate.
    pub estimate: ProfileEstimate,
    /// Where it was written.
    pub path: PathBuf,
    /// Snapshot rows read (1).
    pub rows: u64,
}

fn scan_run(store: &Store, run: &str) -> Result<LazyFrame> {
    let files = store.snapshot_files(run)?;
    if files.is_empty() {
        return Err(StageError::run(
            run,
            "snapshots",
            "the run has no snapshot files",
        ));
    }
    scan_files(run, &files)
}

/// Lazily scan the given snapshot files of a run.
pub fn scan_files(run: &str, files: &[PathBuf]) -> Result<LazyFrame> {
    let paths = super::pl_paths(run, "snapshots", files)?;
    Ok(LazyFrame::scan_parquet_files(
        paths.into_iter().collect(),
        super::no_hive_args(),
    )?)
}

fn collect(lf: LazyFrame) -> Result<DataFrame> {
    Ok(lf.collect_with_engine(Engine::Streaming)?.unwrap_single())
}

/// Sorted distinct snapshot times with `t >= t_min` and their row counts.
pub fn snapshot_times(lf: &LazyFrame, t_min: Option<f64>) -> Result<Vec<(f64, u64)>> {
    let mut q = lf.clone().select([col("t")]);
    if let Some(t0) = t_min {
        q = q.filter(col("t").gt_eq(lit(t0)));
    }
    let df = collect(q.group_by([col("t")]).agg([len().alias("n")]))?;
    let t = df.column("t")?.f64()?;
    let n = df.column("n")?.cast(&DataType::UInt64)?;
    let n = n.u64()?;
    let mut v: Vec<(f64, u64)> = t
        .iter()
        .zip(n.iter())
        .filter_map(|(a, b)| Some((a?, b?)))
        .collect();
    v.sort_by(|a, b| a.0.total_cmp(&b.0));
    Ok(v)
}

/// Bin one run (no writing).
pub fn estimate(
    store: &Store,
    entry: &RunEntry,
    s: &BinSettings,
) -> Result<(ProfileEstimate, u64)> {
    s.check()?;
    let run = entry.run.as_str();
    let lf = scan_run(store, run)?;
    // Snapshot-index blocks (every snapshot has N rows); the cut from a count of the
    // rows before t_min (polars prunes row groups by their `t` statistics).
    let n = entry.n_particles.max(1);
    if !entry.n_rows.is_multiple_of(n) {
        return Err(StageError::run(
            run,
            "snapshots",
            format!(
                "{} rows is not a whole number of snapshots of {n} disks",
                entry.n_rows
            ),
        ));
    }
    let count = |cond: Expr| -> Result<u64> {
        let df = collect(lf.clone().filter(cond).select([len().alias("n")]))?;
        let c = df.column("n")?.cast(&DataType::UInt64)?;
        Ok(c.u64()?.get(0).unwrap_or(0))
    };
    let before = match s.t_min {
        None => 0,
        Some(t0) => count(col("t").lt(lit(t0)))?,
    };
    if !before.is_multiple_of(n) {
        return Err(StageError::run(
            run,
            "t",
            format!("the cut t_min splits a snapshot ({before} rows before it)"),
        ));
    }
    let after = match s.t_max {
        None => 0,
        Some(t1) => count(col("t").gt(lit(t1)))?,
    };
    if !after.is_multiple_of(n) {
        return Err(StageError::run(
            run,
            "t",
            format!("the cut t_max splits a snapshot ({after} rows after it)"),
        ));
    }
    let total = (entry.n_rows - after.min(entry.n_rows)) / n;
    let first = (before / n).min(total);
    let n_snap = total - first;
    if n_snap < s.blocks as u64 {
        return Err(StageError::run(
            run,
            "snapshots",
            format!(
                "{n_snap} snapshot(s) after the equilibration cut, fewer than the {} blocks of the error estimate (lower --blocks or --t-min)",
                s.blocks
            ),
        ));
    }
    let blk = Blocks {
        per_snapshot: n,
        first,
        snapshots: n_snap,
        blocks: s.blocks,
    };
    let mut sums = match s.engine {
        HistogramEngine::Polars => polars_histogram(run, lf, s, &blk)?,
        HistogramEngine::Kernel => {
            let files = store.snapshot_files(run)?;
            let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
            super::bin_kernel::histogram(run, &files, &blk, s.z_origin, s.width, threads)?
        }
    };
    let snaps = blk.snapshots_per_block();
    let spec = BinSpec {
        width: s.width,
        z_origin: s.z_origin,
        bed_width: entry.width_d,
        blocks: s.blocks,
        area: s.area,
    };
    let mut acc = Accumulator::new(spec, snaps);
    let mut rows = 0.0;
    for (k, (&n, &v2)) in sums.n.iter().zip(&sums.v2).enumerate() {
        if n > 0.0 {
            acc.add_counts(k % s.blocks, k / s.blocks, n, v2);
            rows += n;
        }
    }
    sums.n.clear();
    if rows == 0.0 {
        return Err(StageError::setting(
            "z-origin",
            format!(
                "run `{}` has no disk centre at or above --z-origin {} D in the snapshots used",
                entry.run, s.z_origin
            ),
        ));
    }
    let rows = rows.round() as u64;
    if s.area {
        area_pass(store, run, &blk, &mut acc)?;
    }
    Ok((acc.finish(), rows))
}

/// The histogram pass as one polars lazy group-by over `(block, bin)` (blocks from a
/// row index), collected by the streaming engine.
fn polars_histogram(run: &str, lf: LazyFrame, s: &BinSettings, blk: &Blocks) -> Result<Sums> {
    let k = (col("r").cast(DataType::Float64) / lit(blk.per_snapshot as f64)).floor();
    let base = lf
        .with_row_index("r", None)
        .select([col("r"), col("z"), col("vx"), col("vz")])
        .with_column(k.alias("k"))
        .filter(
            col("k")
                .gt_eq(lit(blk.first as f64))
                .and(col("k").lt(lit((blk.first + blk.snapshots) as f64))),
        );
    let block = ((col("k") - lit(blk.first as f64)) * lit(blk.blocks as f64)
        / lit(blk.snapshots as f64))
    .floor()
    .cast(DataType::Int32)
    .alias("block");
    let q = base
        .filter(col("z").gt_eq(lit(s.z_origin)))
        .select([
            block,
            ((col("z") - lit(s.z_origin)) / lit(s.width))
                .floor()
                .alias("bin"),
            (col("vx") * col("vx") + col("vz") * col("vz")).alias("v2"),
        ])
        .group_by([col("block"), col("bin")])
        .agg([len().alias("n"), col("v2").sum().alias("v2")]);
    let df = collect(q)?;
    let mut sums = Sums {
        blocks: blk.blocks,
        ..Default::default()
    };
    let block = df.column("block")?.i32()?;
    let bin = df.column("bin")?.f64()?;
    let n = df.column("n")?.cast(&DataType::Float64)?;
    let n = n.f64()?;
    let v2 = df.column("v2")?.f64()?;
    for (((b, k), c), e) in block.iter().zip(bin.iter()).zip(n.iter()).zip(v2.iter()) {
        let (Some(b), Some(k), Some(c), Some(e)) = (b, k, c, e) else {
            continue;
        };
        if b < 0 || k < 0.0 {
            continue;
        }
        if k >= super::bin_kernel::MAX_BINS as f64 {
            let z = s.z_origin + k * s.width;
            return Err(super::bin_kernel::too_many_bins(
                run, z, s.z_origin, s.width,
            ));
        }
        let k = k as usize;
        let idx = k * blk.blocks + b as usize;
        if idx >= sums.n.len() {
            sums.n.resize((k + 1) * blk.blocks, 0.0);
            sums.v2.resize((k + 1) * blk.blocks, 0.0);
        }
        sums.n[idx] += c;
        sums.v2[idx] += e;
    }
    Ok(sums)
}

/// Sum exact slice areas by a Rust kernel over slices of `t, z`, file by file (the
/// slice is pushed down to the Parquet reader, so each slice reads only its row groups).
fn area_pass(store: &Store, run: &str, blk: &Blocks, acc: &mut Accumulator) -> Result<()> {
    let mut row = 0u64;
    for f in store.snapshot_files(run)? {
        let lf = scan_files(run, std::slice::from_ref(&f))?.select([col("z")]);
        let mut offset: i64 = 0;
        loop {
            let df = collect(lf.clone().slice(offset, AREA_SLICE_ROWS as IdxSize))?;
            let z = df.column("z")?.f64()?;
            for z in z.iter() {
                let r = row;
                row += 1;
                let (Some(z), Some(b)) = (z, blk.of_row(r)) else {
                    continue;
                };
                acc.add_disk_area(b, z);
            }
            offset += df.height() as i64;
            if df.height() < AREA_SLICE_ROWS {
                break;
            }
        }
    }
    Ok(())
}

/// The file key of a run's profile: hash of the run's content, the catalog labels every
/// downstream row carries (parameter set and SI scales: `fits` and `frozen` have SI
/// columns, `regress` groups by set), the settings and the frostbed version. A change to
/// any of them gives the run new keys from `bin` on, so nothing downstream stays stale.
pub fn key_for(entry: &RunEntry, s: &BinSettings) -> String {
    settings_key(
        "bin",
        &json!({"run": entry.run, "content": entry.content_hash, "rows": entry.n_rows,
                "param_set": entry.param_set, "scales": entry.scales,
                "settings": s.to_json()}),
    )
}

/// Bin one run and write its profile.
pub fn bin_run(store: &Store, entry: &RunEntry, s: &BinSettings) -> Result<Binned> {
    bin_run_shared(store, entry, s, &mut SharedPasses::default())
}

/// Like [`bin_run`], with the estimate taken from `shared` when another run of the same
/// simulation was binned with the same settings.
pub fn bin_run_shared(
    store: &Store,
    entry: &RunEntry,
    s: &BinSettings,
    shared: &mut SharedPasses,
) -> Result<Binned> {
    let (est, rows) = shared.profile(entry, s.to_json(), || estimate(store, entry, s))?;
    let key = key_for(entry, s);
    let path = write_profile(store, entry, s, &key, &est)?;
    Ok(Binned {
        run: entry.run.clone(),
        key,
        estimate: est,
        path,
        rows,
    })
}

fn write_profile(
    store: &Store,
    entry: &RunEntry,
    s: &BinSettings,
    key: &str,
    est: &ProfileEstimate,
) -> Result<PathBuf> {
    let n = est.bins.len();
    let rep_f = |v: f64| vec![v; n];
    let bins = &est.bins;
    let mut b = TableBuilder::new();
    b.str("key", vec![key.to_string(); n])
        .str("settings_id", vec![s.settings_id(); n])
        .i64("bin", "1", bins.iter().map(|x| x.index as i64).collect())
        .f64("z_lo", "D", bins.iter().map(|x| x.z_lo).collect())
        .f64("z_hi", "D", bins.iter().map(|x| x.z_hi).collect())
        .f64(
            "z_mid",
            "D",
            bins.iter().map(|x| 0.5 * (x.z_lo + x.z_hi)).collect(),
        )
        .f64("nu", "1", bins.iter().map(|x| x.nu).collect())
        .f64_opt("nu_err", "1", bins.iter().map(|x| Some(x.nu_err)).collect())
        .f64_opt("nu_area", "1", bins.iter().map(|x| x.nu_area).collect())
        .f64_opt(
            "nu_area_err",
            "1",
            bins.iter().map(|x| x.nu_area_err).collect(),
        )
        .f64_list(
            "nu_area_blocks",
            "1",
            bins.iter()
                .map(|x| x.nu_area_blocks.clone().unwrap_or_default())
                .collect(),
        )
        .f64_list(
            "nu_blocks",
            "1",
            bins.iter().map(|x| x.nu_blocks.clone()).collect(),
        )
        .f64(
            "count_mean",
            "1",
            bins.iter().map(|x| x.count_mean).collect(),
        )
        .i64(
            "samples",
            "1",
            bins.iter().map(|x| x.samples as i64).collect(),
        )
        .f64_opt("t_kin_bin", "m g D", bins.iter().map(|x| x.t_kin).collect())
        .f64_opt(
            "t_kin_bin_err",
            "m g D",
            bins.iter().map(|x| x.t_kin_err).collect(),
        )
        .f64("t_kin", "m g D", rep_f(est.t_kin))
        .f64_opt("t_kin_err", "m g D", vec![Some(est.t_kin_err); n])
        .i64("n_snapshots", "1", vec![est.snapshots as i64; n])
        .f64_list(
            "block_snapshots",
            "1",
            vec![est.block_snapshots.iter().map(|&b| b as f64).collect(); n],
        )
        .f64("disks_mean", "1", rep_f(est.disks_mean))
        .i64("n_particles", "1", vec![entry.n_particles as i64; n])
        .f64("mu", "1", rep_f(entry.mu))
        .f64("width_d", "D", rep_f(entry.width_d))
        .str_opt("param_set", vec![entry.param_set.clone(); n])
        .f64("bin_width", "D", rep_f(s.width))
        .f64("z_origin", "D", rep_f(s.z_origin))
        .f64_opt("t_min", "sqrt(D/g)", vec![s.t_min; n])
        .f64_opt("t_max", "sqrt(D/g)", vec![s.t_max; n])
        .i64("blocks", "1", vec![s.blocks as i64; n])
        .bool("area", vec![s.area; n]);
    write(store, TABLE, &[("run", entry.run.as_str())], key, &b)
}
