//! Streaming write throughput of snapshot rows, full-scan read throughput with polars, and
//! peak memory (`VmHWM`) at 1× and N× the data.
//!
//! The data are synthetic snapshots of [`StoreOptions::particles`] disks in a bed of
//! `mu = 40`, with full-precision positions and velocities (a pool of 64 distinct snapshots
//! is cycled, more than zstd's window, so compression sees realistic data). The timed write
//! covers `push_snapshot`, encoding, compression, fsync and rename; the timed read is
//! `SELECT count(*), sum(x), sum(vz) …` over the run's files, which decodes every value.
//! Without [`StoreOptions::rows_only`], the benchmark runs itself twice as child processes
//! (1× and [`StoreOptions::factor`]×, `frostbed` [`INVOCATION`]) so that each peak-RSS
//! figure belongs to one size.
//!
//! With [`StoreOptions::store`], [`StoreOptions::run`] and [`StoreOptions::commit_every`]
//! it streams into a real store and sends `committed ROWS` after every commit; the crash
//! tests use this to kill a streaming writer at random points.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::Arc;
use std::time::Instant;

use arrow::array::{ArrayRef, Float64Array, Int64Array, RecordBatch};

use super::{io, peak_rss_mib, BenchError, Result, Sink, XorShift};
use crate::store::{schema, RunEntry, Scales, SourceKind, Store, TableWriter, WriterOptions};

/// Settings of the benchmark.
#[derive(Debug, Clone, PartialEq)]
pub struct StoreOptions {
    /// Snapshot rows to write at 1× (rounded up to whole snapshots).
    pub rows: u64,
    /// Particles per snapshot.
    pub particles: usize,
    /// The larger run is this many times longer (peak memory must not grow with it).
    pub factor: u64,
    /// Measure one size only, in this process.
    pub rows_only: bool,
    /// Rows per row group.
    pub row_group_rows: usize,
    /// Write into this store (kept) instead of a temporary one; measures in this process.
    pub store: Option<PathBuf>,
    /// Run id when writing into [`Self::store`] (`None`: a new one).
    pub run: Option<String>,
    /// Commit every K snapshots and send `committed ROWS` (0: only at the end).
    pub commit_every: u64,
    /// Skip the read benchmark.
    pub no_read: bool,
}

/// The subcommand of this benchmark, after the executable, for its child processes.
pub const INVOCATION: &[&str] = &["bench", "store"];

struct Pool {
    x: Vec<Vec<f64>>,
    z: Vec<Vec<f64>>,
    vx: Vec<Vec<f64>>,
    vz: Vec<Vec<f64>>,
}

fn pool(n: usize, width: f64) -> Pool {
    let mut rng = XorShift(0x9E37_79B9_7F4A_7C15);
    let mut u = move || rng.unit();
    let mut p = Pool {
        x: vec![],
        z: vec![],
        vx: vec![],
        vz: vec![],
    };
    for _ in 0..64 {
        p.x.push((0..n).map(|_| u() * width).collect());
        p.z.push((0..n).map(|_| 0.5 + 60.0 * u() * u()).collect());
        p.vx.push((0..n).map(|_| (u() - 0.5) * 2.0).collect());
        p.vz.push((0..n).map(|_| (u() - 0.5) * 2.0).collect());
    }
    p
}

/// Write the pending per-sample summary rows `(t, kinetic energy, sum of z)` of `n` disks.
fn flush_summary(sw: &mut TableWriter, rows: &mut Vec<(f64, f64, f64)>, n: usize) -> Result<()> {
    if rows.is_empty() {
        return Ok(());
    }
    let col = |f: &dyn Fn(&(f64, f64, f64)) -> f64| -> ArrayRef {
        Arc::new(Float64Array::from(rows.iter().map(f).collect::<Vec<_>>()))
    };
    let cols: Vec<ArrayRef> = vec![
        col(&|r| r.0),
        Arc::new(Int64Array::from(vec![0i64; rows.len()])),
        col(&|r| r.1),
        col(&|r| r.2),
        col(&|r| r.1 / n as f64),
    ];
    sw.write(&RecordBatch::try_new(schema::summary_schema(), cols)?)?;
    rows.clear();
    Ok(())
}

/// One measurement (write, then read) in this process, its lines sent to `sink`.
fn measure(args: &StoreOptions, sink: &mut dyn Sink) -> Result<()> {
    let n = args.particles.max(1);
    let snaps = args.rows.div_ceil(n as u64);
    let width = n as f64 / 40.0;
    let (root, keep) = match &args.store {
        Some(d) => (d.clone(), true),
        None => (
            std::env::temp_dir().join(format!("frostbed-bench-{}", std::process::id())),
            false,
        ),
    };
    let store = Store::open(&root)?;
    let run = args
        .run
        .clone()
        .unwrap_or_else(|| Store::new_run_id("bench"));
    let mut entry = RunEntry::new(
        &run,
        SourceKind::Simulated,
        "frostbed bench store",
        "frostbed-simulate",
        n as u64,
        width,
        "periodic",
        Scales::default(),
    );
    entry.scene_json = Some(format!("{{\"bench\":true,\"particles\":{n}}}"));
    let _lock = store.begin_run(&entry)?;
    let p = pool(n, width);
    let ids: Vec<i64> = (0..n as i64).collect();
    let opts = WriterOptions {
        row_group_rows: args.row_group_rows,
        ..WriterOptions::default()
    };
    let mut w = store.snapshot_writer(&run, false, entry.scene_json.as_deref(), opts.clone())?;
    // The per-sample summary (reduced units, m = g = D = 1): energies of the pool's
    // snapshots; collisions are 0 (these are not simulated).
    let mut sw = store.table_writer(
        schema::SUMMARY,
        &run,
        schema::summary_schema(),
        schema::SUMMARY_UNITS,
        opts,
    )?;
    let energies: Vec<(f64, f64)> = (0..64)
        .map(|j| {
            let ke: f64 = p.vx[j]
                .iter()
                .zip(&p.vz[j])
                .map(|(a, b)| 0.5 * (a * a + b * b))
                .sum();
            (ke, p.z[j].iter().sum())
        })
        .collect();
    let mut summary: Vec<(f64, f64, f64)> = Vec::with_capacity(4096);
    let start = Instant::now();
    for k in 0..snaps {
        let j = (k % 64) as usize;
        let t = k as f64 * 0.01;
        w.push_snapshot(t, &ids, &p.x[j], &p.z[j], &p.vx[j], &p.vz[j], None)?;
        summary.push((t, energies[j].0, energies[j].1));
        if summary.len() >= 4096 {
            flush_summary(&mut sw, &mut summary, n)?;
        }
        if args.commit_every > 0 && (k + 1) % args.commit_every == 0 {
            flush_summary(&mut sw, &mut summary, n)?;
            sw.commit()?;
            let c = w.commit()?;
            sink.line(&format!("committed {c}"));
        }
    }
    flush_summary(&mut sw, &mut summary, n)?;
    sw.finish()?;
    let files = w.finish()?;
    let write_s = start.elapsed().as_secs_f64();
    let rows = snaps * n as u64;
    if args.commit_every > 0 {
        sink.line(&format!("committed {rows}"));
    }
    let bytes: u64 = files
        .iter()
        .filter_map(|f| std::fs::metadata(f).ok())
        .map(|m| m.len())
        .sum();
    let rss_write = peak_rss_mib().unwrap_or(f64::NAN);
    sink.line(&format!(
        "write: {rows} rows ({snaps} snapshots x {n}) in {write_s:.3} s = {:.2} M rows/s, {:.1} MB on disk ({:.2} B/row), peak RSS {rss_write:.1} MiB",
        rows as f64 / write_s / 1e6,
        bytes as f64 / 1e6,
        bytes as f64 / rows as f64
    ));
    store.complete_run(&run)?;
    if !args.no_read {
        let start = Instant::now();
        let df = store.query(&format!(
            "SELECT count(*) AS n, sum(x) AS sx, sum(z) AS sz, sum(vx) AS svx, sum(vz) AS svz, max(t) AS tmax FROM snapshots WHERE run = '{run}'"
        ))?;
        let read_s = start.elapsed().as_secs_f64();
        let got = df.column("n")?.get(0)?.extract::<u64>().unwrap_or(0);
        if got != rows {
            return Err(BenchError::Check(format!(
                "read back {got} rows, wrote {rows}"
            )));
        }
        sink.line(&format!(
            "read:  {rows} rows, full scan of t,x,z,vx,vz with polars in {read_s:.3} s = {:.2} M rows/s, peak RSS {:.1} MiB",
            rows as f64 / read_s / 1e6,
            peak_rss_mib().unwrap_or(f64::NAN)
        ));
    }
    if !keep {
        std::fs::remove_dir_all(&root).map_err(io("removing", &root))?;
    }
    Ok(())
}

/// Run the benchmark: in this process with [`StoreOptions::rows_only`] or
/// [`StoreOptions::store`], else as two children of the `frostbed` executable `exe` (which
/// print their own lines); its own lines go to `sink`.
pub fn run(exe: &Path, args: &StoreOptions, sink: &mut dyn Sink) -> Result<()> {
    if args.rows_only || args.store.is_some() {
        return measure(args, sink);
    }
    sink.line(&format!(
        "frostbed bench store: {} particles/snapshot, row groups of {} rows, zstd(1), one writer thread",
        args.particles, args.row_group_rows
    ));
    for (label, rows) in [
        ("1x".to_string(), args.rows),
        (format!("{}x", args.factor), args.rows * args.factor),
    ] {
        sink.line(&format!("--- {label}: {rows} rows"));
        let mut cmd = Command::new(exe);
        cmd.args(INVOCATION)
            .args(["--rows-only", "--rows", &rows.to_string()])
            .args(["--particles", &args.particles.to_string()])
            .args(["--row-group-rows", &args.row_group_rows.to_string()])
            .args(if args.no_read {
                vec!["--no-read"]
            } else {
                vec![]
            });
        let status = cmd.status().map_err(|e| super::spawn_error(&cmd, e))?;
        if !status.success() {
            return Err(BenchError::ChildFailed {
                command: "benchmark child".into(),
                stderr: None,
            });
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::{run, StoreOptions};
    use crate::bench::Collect;

    #[test]
    fn one_size_in_this_process_reports_its_write_and_read() {
        let dir = std::env::temp_dir().join(format!("frostbed-bench-test-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let o = StoreOptions {
            rows: 1950,
            particles: 100,
            factor: 10,
            rows_only: true,
            row_group_rows: 1000,
            store: Some(dir.clone()),
            run: Some("r1".into()),
            commit_every: 10,
            no_read: false,
        };
        let mut sink = Collect::default();
        // In this process: the executable is not run.
        run(std::path::Path::new("/nonexistent"), &o, &mut sink).unwrap();
        let l = &sink.lines;
        assert_eq!(
            l[..3],
            ["committed 1000", "committed 2000", "committed 2000"]
        );
        assert!(
            l[3].starts_with("write: 2000 rows (20 snapshots x 100) in "),
            "{l:?}"
        );
        assert!(l[4].starts_with("read:  2000 rows, full scan"), "{l:?}");
        assert_eq!((l.len(), sink.notes.len()), (5, 0));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
