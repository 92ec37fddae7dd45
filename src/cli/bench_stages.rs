//! `frostbed bench stages`: throughput and memory of `bin`, against DuckDB on the same
//! files in the same run, and the time per `fit` of a 200-bin profile.
//!
//! - Data: synthetic runs (`frostbed::stages::synthetic`) of `--particles` disks,
//!   `mu = 40`, heights drawn from the global-EOS profile at `T = T_c`, a pool of 64
//!   snapshots cycled, written through the store as `simulate` writes them.
//! - `bin`: each size (1× and `--factor`×) is binned by child processes
//!   (`bench stages --bin-only`), one per engine (`kernel`, the default, and
//!   `polars`), so that each peak RSS (`VmHWM`) belongs to one size and engine; the
//!   child times `frostbed::stages::bin::estimate` from the files (best of `--repeat`).
//! - DuckDB: the same histogram (`block` from the row number, `bin` from `z`,
//!   `count(*)`, `sum(vx^2 + vz^2)`, `GROUP BY ALL`) over the same files, timed inside
//!   Python after import (best of `--repeat`), with DuckDB's default threads. Skipped
//!   with a note when `python3 -c 'import duckdb'` fails.
//! - `fit`: the global-EOS fit of a 200-bin profile (`mu = 40`, `T = T_c`, bins of
//!   0.35 D from the floor, Gaussian noise of 1% + 1e-4), mean over repeated fits.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::Context;
use clap::Args;
use frostbed::eos::{Eos, Model};
use frostbed::stages::bin::{estimate, BinSettings};
use frostbed::stages::synthetic::{write_run, SyntheticSpec};
use frostbed::store::Store;

use super::bench_store::peak_rss_mib;

/// Benchmark the analysis stages.
#[derive(Debug, Args)]
pub struct BenchStagesArgs {
    /// Snapshot rows at 1× (rounded up to whole snapshots).
    #[arg(long, default_value_t = 10_000_000, value_parser = clap::value_parser!(u64).range(1..))]
    pub rows: u64,
    /// Particles per snapshot.
    #[arg(long, default_value_t = 1000, value_parser = super::args::at_least_one())]
    pub particles: usize,
    /// The larger run is this many times longer.
    #[arg(long, default_value_t = 10, value_parser = clap::value_parser!(u64).range(1..))]
    pub factor: u64,
    /// Repetitions of the timed bin (best is reported).
    #[arg(long, default_value_t = 3, value_parser = super::args::at_least_one())]
    pub repeat: usize,
    /// Fits to time.
    #[arg(long, default_value_t = 50, value_parser = super::args::at_least_one())]
    pub fits: usize,
    /// Write the 1× synthetic run into this store and stop (to bin it by hand).
    #[arg(long, value_name = "DIR")]
    pub make: Option<PathBuf>,
    /// Internal: the engine of the bin child.
    #[arg(long, hide = true, value_enum, default_value_t = super::stages::EngineArg::Kernel)]
    pub engine: super::stages::EngineArg,
    /// Internal: bin the run of this store in this process and print one line.
    #[arg(long, hide = true, value_name = "DIR")]
    pub bin_only: Option<PathBuf>,
}

const RUN: &str = "bench";

fn bin_child(root: &Path, repeat: usize, engine: super::stages::EngineArg) -> anyhow::Result<()> {
    let store = Store::open(root)?;
    let entry = store.run(RUN)?;
    let s = BinSettings {
        engine: engine.engine(),
        ..Default::default()
    };
    let mut best = f64::INFINITY;
    let mut rows = 0;
    for _ in 0..repeat.max(1) {
        let t0 = Instant::now();
        let (_, r) = estimate(&store, &entry, &s)?;
        best = best.min(t0.elapsed().as_secs_f64());
        rows = r;
    }
    println!(
        "BIN rows={rows} seconds={best:.6} peak_rss_mib={:.1}",
        peak_rss_mib().unwrap_or(f64::NAN)
    );
    Ok(())
}

fn duckdb_seconds(
    root: &Path,
    repeat: usize,
    blocks: usize,
    per: usize,
    snaps: usize,
) -> Option<(f64, String)> {
    let glob = root
        .join("snapshots")
        .join(format!("run={RUN}"))
        .join("*.parquet");
    // The same histogram as the kernel: block from the row number (N rows per
    // snapshot, all snapshots used), bin from z, counts and sum of v^2.
    let script = format!(
        r#"
import time, duckdb
con = duckdb.connect()
con.execute("SET enable_progress_bar = false")
g = {glob:?}
N = {per}; n = {snaps}; B = {blocks}
best = 1e300
for _ in range({repeat}):
    t0 = time.perf_counter()
    # Global row numbers: per-file offsets from the Parquet metadata (files in order).
    files = con.execute(f"SELECT file_name, sum(num_rows) FROM parquet_file_metadata('{{g}}') GROUP BY 1 ORDER BY 1").fetchall()
    off, cases = 0, []
    for name, rows in files:
        cases.append(f"WHEN '{{name}}' THEN {{off}}")
        off += int(rows)
    offset = "CASE filename " + " ".join(cases) + " END"
    q = f"SELECT ((file_row_number + {{offset}}) // {{N}}) * {{B}} // {{n}} AS block, CAST(floor(z / 0.5) AS INTEGER) AS bin, count(*) AS n, sum(vx*vx + vz*vz) AS v2 FROM read_parquet('{{g}}', file_row_number=true, filename=true) WHERE z >= 0 GROUP BY ALL"
    rows = con.execute(q).fetchall()
    best = min(best, time.perf_counter() - t0)
print(best, duckdb.__version__, con.execute("SELECT current_setting('threads')").fetchone()[0])
"#
    );
    let out = std::process::Command::new("python3")
        .args(["-c", &script])
        .output()
        .ok()?;
    if !out.status.success() {
        diag!(
            "duckdb: {}",
            String::from_utf8_lossy(&out.stderr)
                .lines()
                .last()
                .unwrap_or("failed")
        );
        return None;
    }
    let s = String::from_utf8_lossy(&out.stdout);
    let mut it = s.split_whitespace();
    let secs: f64 = it.next()?.parse().ok()?;
    let ver = it.next().unwrap_or("?").to_string();
    let threads = it.next().unwrap_or("?").to_string();
    Some((secs, format!("duckdb {ver}, {threads} threads")))
}

fn fit_timing(fits: usize) -> anyhow::Result<(f64, f64, bool)> {
    use frostbed::analysis::fit::{fit, BinnedProfile, FitOptions, ModelSpec};
    use frostbed::profile::Profile;
    let eos = Eos::with_model(Model::Luding);
    let tc =
        frostbed::theory::Critical::new(&eos, 40.0, frostbed::theory::NU_TH_DEFAULT)?.tc_reduced;
    let p = Profile::new(&eos, 40.0, tc, 0.5)?;
    let edges: Vec<f64> = (0..=200).map(|i| i as f64 * 0.35).collect();
    let mut exact = Vec::new();
    p.bin_means(&edges, &mut exact);
    use frostbed::sim::streams::{Draws, SimRng};
    use rand::SeedableRng;
    let mut rng = SimRng::seed_from_u64(11);
    let mut total = 0.0;
    let mut worst_rel: f64 = 0.0;
    let mut all_conv = true;
    for _ in 0..fits.max(1) {
        let err: Vec<f64> = exact.iter().map(|v| 0.01 * v + 1e-4).collect();
        let nu: Vec<f64> = exact
            .iter()
            .zip(&err)
            .map(|(v, e)| v + e * rng.normal_pair().0)
            .collect();
        let data = BinnedProfile {
            edges: &edges,
            nu: &nu,
            nu_err: &err,
        };
        let spec = ModelSpec::new(&eos, 40.0, 0.5);
        let t0 = Instant::now();
        let r = fit(&data, &spec, &FitOptions::default())?;
        total += t0.elapsed().as_secs_f64();
        worst_rel = worst_rel.max((r.temperature / tc - 1.0).abs());
        all_conv &= r.converged;
    }
    Ok((total / fits.max(1) as f64, worst_rel, all_conv))
}

/// Run `bench stages`.
pub fn run(a: BenchStagesArgs) -> anyhow::Result<()> {
    if let Some(root) = &a.bin_only {
        return bin_child(root, a.repeat, a.engine);
    }
    let exe = std::env::current_exe()?;
    let eos = Eos::with_model(Model::Luding);
    let tc =
        frostbed::theory::Critical::new(&eos, 40.0, frostbed::theory::NU_TH_DEFAULT)?.tc_reduced;
    println!(
        "frostbed bench stages: synthetic runs of {} disks, mu = 40, T = T_c = {tc:.5}, 64-snapshot pool; bin width 0.5 D, 16 blocks; {} cores",
        a.particles,
        std::thread::available_parallelism().map_or(1, |n| n.get())
    );
    let mut bin_rates = Vec::new();
    for factor in [1, a.factor] {
        let rows = a.rows * factor;
        let snaps = rows.div_ceil(a.particles as u64) as usize;
        let root = match &a.make {
            Some(d) => d.clone(),
            None => std::env::temp_dir().join(format!(
                "frostbed-bench-stages-{}-{factor}",
                std::process::id()
            )),
        };
        let _ = std::fs::remove_dir_all(&root);
        let store = Store::open(&root)?;
        let t0 = Instant::now();
        let spec = SyntheticSpec {
            n: a.particles,
            mu: 40.0,
            t: tc,
            snapshots: snaps,
            dt: 1.0,
            seed: 1,
            pool: Some(64),
            param_set: None,
        };
        write_run(&store, RUN, &spec, &eos)?;
        let write_s = t0.elapsed().as_secs_f64();
        if a.make.is_some() {
            println!(
                "wrote {rows} rows into {} in {write_s:.1} s",
                root.display()
            );
            return Ok(());
        }
        let child = |engine: &str| -> anyhow::Result<String> {
            let out = std::process::Command::new(&exe)
                .args(["bench", "stages", "--repeat", &a.repeat.to_string()])
                .args(["--engine", engine, "--bin-only"])
                .arg(&root)
                .output()
                .context("running the bin child")?;
            anyhow::ensure!(
                out.status.success(),
                "bin child failed: {}",
                String::from_utf8_lossy(&out.stderr)
            );
            Ok(String::from_utf8_lossy(&out.stdout).to_string())
        };
        let line = child("kernel")?;
        let pline = child("polars")?;
        let field_of = |line: &str, k: &str| -> f64 {
            line.split_whitespace()
                .find_map(|w| w.strip_prefix(k))
                .and_then(|v| v.parse().ok())
                .unwrap_or(f64::NAN)
        };
        let (secs, rss) = (
            field_of(&line, "seconds="),
            field_of(&line, "peak_rss_mib="),
        );
        let (psecs, prss) = (
            field_of(&pline, "seconds="),
            field_of(&pline, "peak_rss_mib="),
        );
        let rate = rows as f64 / secs / 1e6;
        bin_rates.push((factor, rate, rss));
        println!("--- {factor}x: {rows} rows ({snaps} snapshots), written in {write_s:.1} s",);
        println!("bin (frostbed, default kernel engine): {secs:.3} s = {rate:.1} M rows/s (target >= 50), peak RSS {rss:.1} MiB");
        println!(
            "bin (frostbed --engine polars, lazy group-by, streaming): {psecs:.3} s = {:.1} M rows/s, peak RSS {prss:.1} MiB",
            rows as f64 / psecs / 1e6
        );
        match duckdb_seconds(&root, a.repeat, 16, a.particles, snaps) {
            Some((d, what)) => println!(
                "bin (same queries in {what}): {d:.3} s = {:.1} M rows/s; frostbed/duckdb speed ratio {:.2} (target >= 1)",
                rows as f64 / d / 1e6,
                d / secs
            ),
            None => println!("bin (duckdb): not measured (python3 with duckdb unavailable)"),
        }
        std::fs::remove_dir_all(&root).with_context(|| format!("removing {}", root.display()))?;
    }
    if let [(_, _, r1), (f, _, r2)] = bin_rates[..] {
        println!("bin peak RSS: {r1:.1} MiB at 1x, {r2:.1} MiB at {f}x (ratio {:.2}; streaming: must not grow with the data)", r2 / r1);
    }
    let (per_fit, worst, conv) = fit_timing(a.fits)?;
    println!(
        "fit (global EOS, 200 bins, T free): {:.2} ms per fit over {} fits (target <= 5 ms); all converged: {conv}; worst |T_fit/T - 1| = {worst:.2e} at 1% noise",
        1e3 * per_fit,
        a.fits
    );
    Ok(())
}
