//! # `bin`: snapshots → density profiles (`profiles` table)
//!
//! Two polars lazy queries per run, both collected by polars' streaming engine so that
//! memory stays bounded by the aggregate, not by the number of snapshots:
//! 1. `SELECT t, count(*) FROM snapshots WHERE t >= t_min GROUP BY t`: the snapshot
//!    times, which are split in time order into `blocks` blocks of nearly equal size;
//! 2. `SELECT block(t), floor((z - z_origin)/w), count(*), sum(vx^2 + vz^2) … GROUP BY 1, 2`,
//!    with `block(t)` a sum of comparisons against the block boundaries.
//!
//! With `--area`, the exact slice areas are summed by a Rust kernel over the `t, z`
//! columns, read in slices of [`AREA_SLICE_ROWS`] rows (again bounded memory).
//! Estimators and errors: [`crate::analysis::binning`].
//!
//! Output: `profiles/run=<id>/<key>.parquet`, one row per bin from the lowest up to the
//! highest occupied one; columns in `docs/stages.md`.

use std::path::PathBuf;

use polars::prelude::*;
use serde_json::json;

use super::table::{write, TableBuilder};
use super::{positive, settings_key, Result, StageError};
use crate::analysis::binning::{block_starts, Accumulator, BinSpec, ProfileEstimate};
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
    /// Blocks for the error estimate, default 16.
    pub blocks: usize,
    /// Also compute the exact area fraction of disk slices, default false.
    pub area: bool,
}

impl Default for BinSettings {
    fn default() -> Self {
        BinSettings {
            width: 0.5,
            z_origin: 0.0,
            t_min: None,
            blocks: 16,
            area: false,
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
        json!({"width": self.width, "z_origin": self.z_origin, "t_min": self.t_min,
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
    let mut paths = Vec::with_capacity(files.len());
    for f in files {
        let s = f.to_str().ok_or_else(|| {
            StageError::run(
                run,
                "snapshots",
                format!("{} is not valid UTF-8", f.display()),
            )
        })?;
        paths.push(PlRefPath::new(s));
    }
    let mut hive = HiveOptions::new_enabled();
    hive.enabled = Some(false);
    let args = ScanArgsParquet {
        hive_options: hive,
        ..Default::default()
    };
    Ok(LazyFrame::scan_parquet_files(
        paths.into_iter().collect(),
        args,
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

/// Block expression: `Σ_b [t >= boundary_b]`, as Int32.
fn block_expr(bounds: &[f64]) -> Expr {
    let mut e = lit(0i32);
    for &b in bounds {
        e = e + col("t").gt_eq(lit(b)).cast(DataType::Int32);
    }
    e.alias("block")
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
    let times = snapshot_times(&lf, s.t_min)?;
    if times.len() < s.blocks {
        return Err(StageError::run(
            run,
            "snapshots",
            format!(
                "{} snapshot(s) after the equilibration cut, fewer than the {} blocks of the error estimate (lower --blocks or --t-min)",
                times.len(),
                s.blocks
            ),
        ));
    }
    let starts = block_starts(times.len(), s.blocks);
    let bounds: Vec<f64> = starts[1..].iter().map(|&k| times[k].0).collect();
    let mut snaps = vec![0u64; s.blocks];
    for (b, w) in starts.iter().enumerate() {
        let end = starts.get(b + 1).copied().unwrap_or(times.len());
        snaps[b] = (end - w) as u64;
    }
    let rows: u64 = times.iter().map(|x| x.1).sum();
    let spec = BinSpec {
        width: s.width,
        z_origin: s.z_origin,
        bed_width: entry.width_d,
        blocks: s.blocks,
        area: s.area,
    };
    let mut acc = Accumulator::new(spec, snaps);
    let mut base = lf.select([col("t"), col("z"), col("vx"), col("vz")]);
    if let Some(t0) = s.t_min {
        base = base.filter(col("t").gt_eq(lit(t0)));
    }
    let q = base
        .filter(col("z").gt_eq(lit(s.z_origin)))
        .select([
            block_expr(&bounds),
            ((col("z") - lit(s.z_origin)) / lit(s.width))
                .floor()
                .cast(DataType::Int32)
                .alias("bin"),
            (col("vx") * col("vx") + col("vz") * col("vz")).alias("v2"),
        ])
        .group_by([col("block"), col("bin")])
        .agg([len().alias("n"), col("v2").sum().alias("v2")]);
    let df = collect(q)?;
    let block = df.column("block")?.i32()?;
    let bin = df.column("bin")?.i32()?;
    let n = df.column("n")?.cast(&DataType::Float64)?;
    let n = n.f64()?;
    let v2 = df.column("v2")?.f64()?;
    for (((b, k), c), e) in block.iter().zip(bin.iter()).zip(n.iter()).zip(v2.iter()) {
        let (Some(b), Some(k), Some(c), Some(e)) = (b, k, c, e) else {
            continue;
        };
        if b < 0 || k < 0 || b as usize >= s.blocks {
            continue;
        }
        acc.add_counts(b as usize, k as usize, c, e);
    }
    if s.area {
        area_pass(store, run, s.t_min, &bounds, &mut acc)?;
    }
    Ok((acc.finish(), rows))
}

/// Sum exact slice areas by a Rust kernel over slices of `t, z`, file by file (the
/// slice is pushed down to the Parquet reader, so each slice reads only its row groups).
fn area_pass(
    store: &Store,
    run: &str,
    t_min: Option<f64>,
    bounds: &[f64],
    acc: &mut Accumulator,
) -> Result<()> {
    for f in store.snapshot_files(run)? {
        let lf = scan_files(run, std::slice::from_ref(&f))?.select([col("t"), col("z")]);
        let mut offset: i64 = 0;
        loop {
            let df = collect(lf.clone().slice(offset, AREA_SLICE_ROWS as IdxSize))?;
            let t = df.column("t")?.f64()?;
            let z = df.column("z")?.f64()?;
            for (t, z) in t.iter().zip(z.iter()) {
                let (Some(t), Some(z)) = (t, z) else { continue };
                if t_min.is_some_and(|t0| t < t0) {
                    continue;
                }
                let b = bounds.partition_point(|&x| x <= t);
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

/// The file key of a run's profile: hash of the run's content, the settings and the
/// frostbed version.
pub fn key_for(entry: &RunEntry, s: &BinSettings) -> String {
    settings_key(
        "bin",
        &json!({"run": entry.run, "content": entry.content_hash, "rows": entry.n_rows,
                "settings": s.to_json()}),
    )
}

/// Bin one run and write its profile.
pub fn bin_run(store: &Store, entry: &RunEntry, s: &BinSettings) -> Result<Binned> {
    let (est, rows) = estimate(store, entry, s)?;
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
        .f64("disks_mean", "1", rep_f(est.disks_mean))
        .i64("n_particles", "1", vec![entry.n_particles as i64; n])
        .f64("mu", "1", rep_f(entry.mu))
        .f64("width_d", "D", rep_f(entry.width_d))
        .str_opt("param_set", vec![entry.param_set.clone(); n])
        .f64("bin_width", "D", rep_f(s.width))
        .f64("z_origin", "D", rep_f(s.z_origin))
        .f64_opt("t_min", "sqrt(D/g)", vec![s.t_min; n])
        .i64("blocks", "1", vec![s.blocks as i64; n])
        .bool("area", vec![s.area; n]);
    write(store, TABLE, &[("run", entry.run.as_str())], key, &b)
}
