//! Throughput and memory of the `bin` stage, against DuckDB on the same files in the same
//! run, and the time per `fit` of a 200-bin profile.
//!
//! - Data: synthetic runs ([`crate::stages::synthetic`]) of [`StagesOptions::particles`]
//!   disks, `mu = 40`, heights drawn from the global-EOS profile at `T = T_c`, a pool of
//!   64 snapshots cycled, written through the store as `simulate` writes them.
//! - `bin`: each size (1× and [`StagesOptions::factor`]×) is binned by child processes
//!   (`frostbed bench stages --bin-only`, [`bin_child`]), one per engine (`kernel`, the
//!   default, and `polars`), so that each peak RSS (`VmHWM`) belongs to one size and
//!   engine; the child times [`crate::stages::bin::estimate`] from the files (best of
//!   [`StagesOptions::repeat`]).
//! - DuckDB: the same histogram (`block` from the row number, `bin` from `z`, `count(*)`,
//!   `sum(vx^2 + vz^2)`, `GROUP BY ALL`) over the same files, timed inside Python after
//!   import (best of [`StagesOptions::repeat`]), with DuckDB's default threads. Skipped
//!   with a note when `python3 -c 'import duckdb'` fails.
//! - `fit`: the global-EOS fit of a 200-bin profile (`mu = 40`, `T = T_c`, bins of 0.35 D
//!   from the floor, Gaussian noise of 1% + 1e-4), mean over repeated fits.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

use super::{io, peak_rss_mib, BenchError, Result, Sink};
use crate::eos::{Eos, Model};
use crate::stages::bin::{estimate, BinSettings, HistogramEngine};
use crate::stages::synthetic::{write_run, SyntheticSpec};
use crate::store::Store;

/// Settings of the benchmark.
#[derive(Debug, Clone, PartialEq)]
pub struct StagesOptions {
    /// Snapshot rows at 1× (rounded up to whole snapshots).
    pub rows: u64,
    /// Particles per snapshot.
    pub particles: usize,
    /// The larger run is this many times longer.
    pub factor: u64,
    /// Repetitions of the timed bin (the best is reported).
    pub repeat: usize,
    /// Fits to time.
    pub fits: usize,
    /// Write the 1× synthetic run into this store and stop (to bin it by hand).
    pub make: Option<PathBuf>,
}

/// The run id of the synthetic runs.
const RUN: &str = "bench";

/// One `bin` of a store's run in one process.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BinFigures {
    /// Snapshot rows binned.
    pub rows: u64,
    /// The best wall time, s.
    pub seconds: f64,
    /// Peak resident set of the process, MiB (`NaN` if unreadable).
    pub peak_rss_mib: f64,
}

impl BinFigures {
    /// The line a bin child prints: `BIN rows=… seconds=… peak_rss_mib=…`.
    pub fn line(&self) -> String {
        format!(
            "BIN rows={} seconds={:.6} peak_rss_mib={:.1}",
            self.rows, self.seconds, self.peak_rss_mib
        )
    }

    /// The figures of a bin child's [`Self::line`] (`NaN` where a field is missing).
    pub fn parse(line: &str) -> Self {
        let field = |k: &str| -> f64 {
            line.split_whitespace()
                .find_map(|w| w.strip_prefix(k))
                .and_then(|v| v.parse().ok())
                .unwrap_or(f64::NAN)
        };
        BinFigures {
            rows: field("rows=") as u64,
            seconds: field("seconds="),
            peak_rss_mib: field("peak_rss_mib="),
        }
    }
}

/// The bin child: bin the run of the store at `root` with `engine`, `repeat` times, in
/// this process.
pub fn bin_child(root: &Path, repeat: usize, engine: HistogramEngine) -> Result<BinFigures> {
    let store = Store::open(root)?;
    let entry = store.run(RUN)?;
    let s = BinSettings {
        engine,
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
    Ok(BinFigures {
        rows,
        seconds: best,
        peak_rss_mib: peak_rss_mib().unwrap_or(f64::NAN),
    })
}

/// The timing of the fits.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FitTiming {
    /// Mean wall time per fit, s.
    pub seconds_per_fit: f64,
    /// The worst `|T_fit/T - 1|` (relative).
    pub worst_rel_error: f64,
    /// Whether every fit converged.
    pub all_converged: bool,
}

fn fit_timing(fits: usize) -> Result<FitTiming> {
    use crate::analysis::fit::{fit, BinnedProfile, FitOptions, ModelSpec};
    use crate::profile::Profile;
    use crate::sim::streams::{Draws, SimRng};
    use rand::SeedableRng;
    let eos = Eos::with_model(Model::Luding);
    let tc = crate::theory::Critical::new(&eos, 40.0, crate::theory::NU_TH_DEFAULT)?.tc_reduced;
    let p = Profile::new(&eos, 40.0, tc, 0.5)?;
    let edges: Vec<f64> = (0..=200).map(|i| i as f64 * 0.35).collect();
    let mut exact = Vec::new();
    p.bin_means(&edges, &mut exact);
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
    Ok(FitTiming {
        seconds_per_fit: total / fits.max(1) as f64,
        worst_rel_error: worst_rel,
        all_converged: all_conv,
    })
}

/// One size: its rows (snapshot rows) and each engine's bin.
#[derive(Debug, Clone, PartialEq)]
pub struct SizeFigures {
    /// Times the 1× rows.
    pub factor: u64,
    /// Snapshot rows.
    pub rows: u64,
    /// `bin` with the default kernel engine.
    pub kernel: BinFigures,
    /// `bin --engine polars`.
    pub polars: BinFigures,
    /// DuckDB's best time, s, and what ran it (`None`: not measured).
    pub duckdb: Option<(f64, String)>,
}

/// The figures of the benchmark (empty with [`StagesOptions::make`]).
#[derive(Debug, Clone, PartialEq)]
pub struct StagesReport {
    /// Each size measured.
    pub sizes: Vec<SizeFigures>,
    /// The fits.
    pub fit: Option<FitTiming>,
}

/// The name of `engine` on the command line (`--engine`).
fn engine_name(engine: HistogramEngine) -> &'static str {
    match engine {
        HistogramEngine::Kernel => "kernel",
        HistogramEngine::Polars => "polars",
    }
}

/// Run the benchmark with the `frostbed` executable `exe` (for the bin children), sending
/// its lines to `sink` as it measures.
pub fn run(exe: &Path, a: &StagesOptions, sink: &mut dyn Sink) -> Result<StagesReport> {
    let eos = Eos::with_model(Model::Luding);
    let tc = crate::theory::Critical::new(&eos, 40.0, crate::theory::NU_TH_DEFAULT)?.tc_reduced;
    sink.line(&format!(
        "frostbed bench stages: synthetic runs of {} disks, mu = 40, T = T_c = {tc:.5}, 64-snapshot pool; bin width 0.5 D, 16 blocks; {} cores",
        a.particles,
        std::thread::available_parallelism().map_or(1, |n| n.get())
    ));
    let mut report = StagesReport {
        sizes: Vec::new(),
        fit: None,
    };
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
            sink.line(&format!(
                "wrote {rows} rows into {} in {write_s:.1} s",
                root.display()
            ));
            return Ok(report);
        }
        let child = |engine: HistogramEngine| -> Result<BinFigures> {
            let out = Command::new(exe)
                .args(["bench", "stages", "--repeat", &a.repeat.to_string()])
                .args(["--engine", engine_name(engine), "--bin-only"])
                .arg(&root)
                .output()
                .map_err(|source| BenchError::Start {
                    command: "the bin child".into(),
                    source,
                })?;
            if !out.status.success() {
                return Err(BenchError::ChildFailed {
                    command: "bin child".into(),
                    stderr: Some(String::from_utf8_lossy(&out.stderr).into_owned()),
                });
            }
            Ok(BinFigures::parse(&String::from_utf8_lossy(&out.stdout)))
        };
        let (k, p) = (
            child(HistogramEngine::Kernel)?,
            child(HistogramEngine::Polars)?,
        );
        let (secs, rss) = (k.seconds, k.peak_rss_mib);
        let rate = rows as f64 / secs / 1e6;
        sink.line(&format!(
            "--- {factor}x: {rows} rows ({snaps} snapshots), written in {write_s:.1} s"
        ));
        sink.line(&format!("bin (frostbed, default kernel engine): {secs:.3} s = {rate:.1} M rows/s (target >= 50), peak RSS {rss:.1} MiB"));
        sink.line(&format!(
            "bin (frostbed --engine polars, lazy group-by, streaming): {:.3} s = {:.1} M rows/s, peak RSS {:.1} MiB",
            p.seconds,
            rows as f64 / p.seconds / 1e6,
            p.peak_rss_mib
        ));
        let duckdb =
            super::duckdb::histogram_seconds(&root, RUN, a.repeat, 16, a.particles, snaps, sink);
        sink.line(&match &duckdb {
            Some((d, what)) => format!(
                "bin (same queries in {what}): {d:.3} s = {:.1} M rows/s; frostbed/duckdb speed ratio {:.2} (target >= 1)",
                rows as f64 / d / 1e6,
                d / secs
            ),
            None => "bin (duckdb): not measured (python3 with duckdb unavailable)".to_string(),
        });
        std::fs::remove_dir_all(&root).map_err(io("removing", &root))?;
        report.sizes.push(SizeFigures {
            factor,
            rows,
            kernel: k,
            polars: p,
            duckdb,
        });
    }
    if let [s1, s2] = &report.sizes[..] {
        let (r1, r2) = (s1.kernel.peak_rss_mib, s2.kernel.peak_rss_mib);
        sink.line(&format!("bin peak RSS: {r1:.1} MiB at 1x, {r2:.1} MiB at {}x (ratio {:.2}; streaming: must not grow with the data)", s2.factor, r2 / r1));
    }
    let fit = fit_timing(a.fits)?;
    sink.line(&format!(
        "fit (global EOS, 200 bins, T free): {:.2} ms per fit over {} fits (target <= 5 ms); all converged: {}; worst |T_fit/T - 1| = {:.2e} at 1% noise",
        1e3 * fit.seconds_per_fit,
        a.fits,
        fit.all_converged,
        fit.worst_rel_error
    ));
    report.fit = Some(fit);
    Ok(report)
}

#[cfg(test)]
mod tests {
    use super::BinFigures;

    #[test]
    fn a_bin_childs_line_reads_back() {
        let b = BinFigures {
            rows: 1000,
            seconds: 0.25,
            peak_rss_mib: 12.5,
        };
        assert_eq!(BinFigures::parse(&b.line()), b);
        assert!(BinFigures::parse("nothing").seconds.is_nan());
    }
}
