//! `frostbed bench store`: streaming write throughput of snapshot rows, full-scan read
//! throughput with polars, and peak memory (VmHWM) at 1× and N× the data.
//!
//! The data are synthetic snapshots of `--particles` disks in a bed of `mu = 40`,
//! with full-precision positions and velocities (a pool of 64 distinct snapshots is
//! cycled, more than zstd's window, so compression sees realistic data). The timed
//! write covers `push_snapshot`, encoding, compression, fsync and rename; the timed read
//! is `SELECT count(*), sum(x), sum(vz) …` over the run's files, which decodes every
//! value. Without `--rows-only`, the command runs itself twice as child processes (1×
//! and `--factor`×) so that each peak-RSS figure belongs to one size.
//!
//! With `--store DIR --run ID --commit-every K` it streams into a real store and prints
//! `committed ROWS` after every commit; the crash tests use this to kill a streaming
//! writer at random points.

use std::io::Write;
use std::path::PathBuf;
use std::time::Instant;

use std::sync::Arc;

use anyhow::Context;
use arrow::array::{ArrayRef, Float64Array, Int64Array, RecordBatch};
use clap::Args;
use frostbed::store::{schema, RunEntry, Scales, SourceKind, Store, WriterOptions};

/// Benchmark the store.
#[derive(Debug, Args)]
pub struct BenchStoreArgs {
    /// Snapshot rows to write at 1× (rounded up to whole snapshots).
    #[arg(long, default_value_t = 5_000_000, value_parser = clap::value_parser!(u64).range(1..))]
    pub rows: u64,
    /// Particles per snapshot.
    #[arg(long, default_value_t = 1000, value_parser = super::args::at_least_one())]
    pub particles: usize,
    /// The larger run is this many times longer (peak memory must not grow with it).
    #[arg(long, default_value_t = 10, value_parser = clap::value_parser!(u64).range(1..))]
    pub factor: u64,
    /// Measure one size only, in this process.
    #[arg(long)]
    pub rows_only: bool,
    /// Rows per row group.
    #[arg(long, default_value_t = WriterOptions::default().row_group_rows,
          value_parser = super::args::at_least_one())]
    pub row_group_rows: usize,
    /// Write into this store (kept) instead of a temporary one.
    #[arg(long, value_name = "DIR")]
    pub store: Option<PathBuf>,
    /// Run id when writing into --store.
    #[arg(long)]
    pub run: Option<String>,
    /// Commit every K snapshots and print `committed ROWS` (0: only at the end).
    #[arg(long, default_value_t = 0)]
    pub commit_every: u64,
    /// Skip the read benchmark.
    #[arg(long)]
    pub no_read: bool,
}

/// How this benchmark is invoked, for its child processes. Change to `["bench", "store"]`
/// when it moves under the shared `bench` subcommand.
pub const INVOCATION: &[&str] = &["bench", "store"];

/// Peak resident set size (VmHWM) in MiB, from /proc/self/status.
pub fn peak_rss_mib() -> Option<f64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = s.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb / 1024.0)
}

struct Pool {
    x: Vec<Vec<f64>>,
    z: Vec<Vec<f64>>,
    vx: Vec<Vec<f64>>,
    vz: Vec<Vec<f64>>,
}

fn pool(n: usize, width: f64) -> Pool {
    let mut s: u64 = 0x9E37_79B9_7F4A_7C15;
    let mut u = move || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        (s >> 11) as f64 / (1u64 << 53) as f64
    };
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

/// One measurement (write, then read) in this process.
fn measure(args: &BenchStoreArgs) -> anyhow::Result<()> {
    let n = args.particles.max(1);
    let snaps = args.rows.div_ceil(n as u64);
    let width = n as f64 / 40.0;
    let tmp;
    let (root, keep) = match &args.store {
        Some(d) => (d.clone(), true),
        None => {
            tmp = std::env::temp_dir().join(format!("frostbed-bench-{}", std::process::id()));
            (tmp, false)
        }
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
    let flush_summary = |sw: &mut frostbed::store::TableWriter,
                         rows: &mut Vec<(f64, f64, f64)>|
     -> anyhow::Result<()> {
        if rows.is_empty() {
            return Ok(());
        }
        let cols: Vec<ArrayRef> = vec![
            Arc::new(Float64Array::from(
                rows.iter().map(|r| r.0).collect::<Vec<_>>(),
            )),
            Arc::new(Int64Array::from(vec![0i64; rows.len()])),
            Arc::new(Float64Array::from(
                rows.iter().map(|r| r.1).collect::<Vec<_>>(),
            )),
            Arc::new(Float64Array::from(
                rows.iter().map(|r| r.2).collect::<Vec<_>>(),
            )),
            Arc::new(Float64Array::from(
                rows.iter().map(|r| r.1 / n as f64).collect::<Vec<_>>(),
            )),
        ];
        sw.write(&RecordBatch::try_new(schema::summary_schema(), cols)?)?;
        rows.clear();
        Ok(())
    };
    let stdout = std::io::stdout();
    let start = Instant::now();
    for k in 0..snaps {
        let j = (k % 64) as usize;
        let t = k as f64 * 0.01;
        w.push_snapshot(t, &ids, &p.x[j], &p.z[j], &p.vx[j], &p.vz[j], None)?;
        summary.push((t, energies[j].0, energies[j].1));
        if summary.len() >= 4096 {
            flush_summary(&mut sw, &mut summary)?;
        }
        if args.commit_every > 0 && (k + 1) % args.commit_every == 0 {
            flush_summary(&mut sw, &mut summary)?;
            sw.commit()?;
            let c = w.commit()?;
            let mut o = stdout.lock();
            writeln!(o, "committed {c}")?;
            o.flush()?;
        }
    }
    flush_summary(&mut sw, &mut summary)?;
    sw.finish()?;
    let files = w.finish()?;
    let write_s = start.elapsed().as_secs_f64();
    let rows = snaps * n as u64;
    if args.commit_every > 0 {
        println!("committed {rows}");
    }
    let bytes: u64 = files
        .iter()
        .filter_map(|f| std::fs::metadata(f).ok())
        .map(|m| m.len())
        .sum();
    let rss_write = peak_rss_mib().unwrap_or(f64::NAN);
    println!(
        "write: {rows} rows ({snaps} snapshots x {n}) in {write_s:.3} s = {:.2} M rows/s, {:.1} MB on disk ({:.2} B/row), peak RSS {rss_write:.1} MiB",
        rows as f64 / write_s / 1e6,
        bytes as f64 / 1e6,
        bytes as f64 / rows as f64
    );
    store.complete_run(&run)?;
    if !args.no_read {
        let start = Instant::now();
        let df = store.query(&format!(
            "SELECT count(*) AS n, sum(x) AS sx, sum(z) AS sz, sum(vx) AS svx, sum(vz) AS svz, max(t) AS tmax FROM snapshots WHERE run = '{run}'"
        ))?;
        let read_s = start.elapsed().as_secs_f64();
        let got = df.column("n")?.get(0)?.extract::<u64>().unwrap_or(0);
        anyhow::ensure!(got == rows, "read back {got} rows, wrote {rows}");
        println!(
            "read:  {rows} rows, full scan of t,x,z,vx,vz with polars in {read_s:.3} s = {:.2} M rows/s, peak RSS {:.1} MiB",
            rows as f64 / read_s / 1e6,
            peak_rss_mib().unwrap_or(f64::NAN)
        );
    }
    if !keep {
        std::fs::remove_dir_all(&root).with_context(|| format!("removing {}", root.display()))?;
    }
    Ok(())
}

/// Run `bench store`.
pub fn run(args: BenchStoreArgs) -> anyhow::Result<()> {
    if args.rows_only || args.store.is_some() {
        return measure(&args);
    }
    let exe = std::env::current_exe()?;
    println!(
        "frostbed bench store: {} particles/snapshot, row groups of {} rows, zstd(1), one writer thread",
        args.particles, args.row_group_rows
    );
    for (label, rows) in [
        ("1x", args.rows),
        (
            &format!("{}x", args.factor) as &str,
            args.rows * args.factor,
        ),
    ] {
        println!("--- {label}: {rows} rows");
        let status = std::process::Command::new(&exe)
            .args(INVOCATION)
            .args(["--rows-only", "--rows", &rows.to_string()])
            .args(["--particles", &args.particles.to_string()])
            .args(["--row-group-rows", &args.row_group_rows.to_string()])
            .args(if args.no_read {
                vec!["--no-read"]
            } else {
                vec![]
            })
            .status()?;
        anyhow::ensure!(status.success(), "benchmark child failed");
    }
    Ok(())
}
