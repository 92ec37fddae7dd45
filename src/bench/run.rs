//! A pipeline from nothing (`frostbed run PIPELINE`, each in a fresh store: simulate, bin,
//! fit, frozen, regress, report) with `--jobs 1` and `--jobs N`, as child processes: wall
//! times and the speed-up.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

use super::{BenchError, Result, Sink};

/// Settings of the benchmark.
#[derive(Debug, Clone, PartialEq)]
pub struct RunOptions {
    /// The pipeline file.
    pub pipeline: PathBuf,
    /// Parallel jobs compared with one.
    pub jobs: usize,
}

/// The figures of the benchmark.
#[derive(Debug, Clone, PartialEq)]
pub struct RunReport {
    /// Per run: its `--jobs` and its wall time, s.
    pub seconds: Vec<(usize, f64)>,
    /// Wall time with one job over wall time with [`RunOptions::jobs`] (ratio).
    pub speedup: f64,
    /// Cores available to this process.
    pub cores: usize,
}

/// Run the benchmark with the `frostbed` executable `exe`, sending a line per run and one
/// of the speed-up to `sink`.
pub fn run(exe: &Path, o: &RunOptions, sink: &mut dyn Sink) -> Result<RunReport> {
    let mut seconds = Vec::new();
    for jobs in [1, o.jobs] {
        let dir =
            std::env::temp_dir().join(format!("frostbed-bench-run-{}-{jobs}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let t0 = Instant::now();
        let out = super::output(
            Command::new(exe)
                .arg("run")
                .arg(&o.pipeline)
                .args(["--jobs", &jobs.to_string(), "--format", "json", "--store"])
                .arg(&dir)
                .arg("--report-dir")
                .arg(dir.join("report")),
        )?;
        let secs = t0.elapsed().as_secs_f64();
        if !out.status.success() {
            return Err(BenchError::ChildFailed {
                command: format!("frostbed run --jobs {jobs}"),
                stderr: Some(String::from_utf8_lossy(&out.stderr).into_owned()),
            });
        }
        sink.line(&format!("{}: --jobs {jobs}: {secs:.2} s (simulate, bin, fit, frozen, regress, report from an empty store)", o.pipeline.display()));
        seconds.push((jobs, secs));
        let _ = std::fs::remove_dir_all(&dir);
    }
    let report = RunReport {
        speedup: seconds[0].1 / seconds[1].1,
        seconds,
        cores: std::thread::available_parallelism().map_or(1, |n| n.get()),
    };
    sink.line(&format!(
        "speed-up --jobs {} over --jobs 1: {:.2}x (target >= 1.7 on 2 cores); {} cores available",
        o.jobs, report.speedup, report.cores
    ));
    Ok(report)
}
