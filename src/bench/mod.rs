//! # Benchmarks: what each part of frostbed costs, measured here
//!
//! Each benchmark takes an options struct and returns its figures as values; those that
//! take minutes also send their lines of results, as they are measured, to a [`Sink`]
//! (the CLI, `frostbed bench …`, prints them). Those that run `frostbed` child processes
//! take the path of the `frostbed` executable. Times are in seconds, memory in MiB
//! (2^20 bytes), throughputs in rows (or collisions) per second, unless a name says
//! otherwise.
//!
//! - [`profile`]: work-precision of the profile solvers. Each method is swept over its
//!   resolution or tolerance: the max relative error of 200 bin means against the
//!   committed mpmath reference (`tests/reference/reference.json`, 50 digits), and the
//!   wall time per profile (including the force-balance solve for `nu0`; the one-off EOS
//!   table build is reported separately). Timings repeat each setting for at least a
//!   minimum time.
//! - [`sim`]: collisions per second of the EDMD engine ([`crate::sim::bench`]): `N = 1000`,
//!   `mu = 40` at 0.5, 1 and 2 `T_c`, `N = 1e3 … 1e5`, the scaling measured in alternating
//!   rounds, and a hot driven bed whose grid grows at run time against one sized up front.
//! - [`store`]: streaming write throughput of snapshot rows into the Parquet store,
//!   full-scan read throughput with polars, and peak memory (`VmHWM`) at 1× and N× the
//!   data; also the streaming writer that the crash tests kill at random points.
//! - [`catalog`]: how the store's bookkeeping (`append`, `runs`, a query, `run --dry-run`,
//!   compaction) grows with the number of runs.
//! - [`stages`]: throughput and memory of the `bin` stage against DuckDB on the same files,
//!   and the time per `fit` of a 200-bin profile.
//! - [`run`]: a pipeline from nothing with one job and with several (fresh stores): wall
//!   times and speed-up.
//!
//! ## References
//! - S. Luding, Phys. Rev. E 63, 042201 (2001) (the global EOS of the profiles and fits).
//! - DuckDB, <https://duckdb.org> (the comparison of `bench stages`, through its Python
//!   package).
//! - `docs/sim-engine.md` (the engine's figures), `docs/stages.md` (the stages).

use std::path::PathBuf;

use crate::store::StoreError;

pub mod catalog;
mod catalog_data;
mod duckdb;
pub mod profile;
pub mod run;
pub mod sim;
pub mod stages;
pub mod store;

/// Errors of the benchmarks. Each says what failed: the file or command, the setting, the
/// reason; errors of the parts measured are passed through unchanged.
#[derive(Debug, thiserror::Error)]
pub enum BenchError {
    /// The store failed.
    #[error(transparent)]
    Store(#[from] StoreError),
    /// An analysis stage failed.
    #[error(transparent)]
    Stage(#[from] crate::stages::StageError),
    /// The engine failed.
    #[error(transparent)]
    Sim(#[from] crate::sim::SimError),
    /// An EOS could not be built.
    #[error(transparent)]
    Eos(#[from] crate::eos::EosError),
    /// The theory (`T_c`) rejected its input.
    #[error(transparent)]
    Theory(#[from] crate::theory::TheoryError),
    /// A profile could not be solved.
    #[error(transparent)]
    Profile(#[from] crate::profile::ProfileError),
    /// A fit rejected its input.
    #[error(transparent)]
    Fit(#[from] crate::analysis::FitError),
    /// A generated pipeline could not be read.
    #[error(transparent)]
    Pipeline(#[from] crate::pipeline::PipelineError),
    /// Polars failed on a query result.
    #[error(transparent)]
    Polars(#[from] polars::error::PolarsError),
    /// An Arrow batch could not be built.
    #[error(transparent)]
    Arrow(#[from] arrow::error::ArrowError),
    /// A file or directory could not be read, written, made or removed.
    #[error("{action} {}", .path.display())]
    Io {
        /// What was being done (`writing`, `removing`, …, or the flag that named the path).
        action: &'static str,
        /// The file or directory.
        path: PathBuf,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
    /// A command could not be started; the message names it.
    #[error("running {command}")]
    Start {
        /// The command.
        command: String,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
    /// A `frostbed` child process could not be started; the message is the system's.
    #[error("{source}")]
    Spawn {
        /// The command line, after the executable.
        command: String,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
    /// A child process ended with an error.
    #[error("{command} failed{}", .stderr.as_ref().map_or(String::new(), |s| format!(": {s}")))]
    ChildFailed {
        /// The command.
        command: String,
        /// What it wrote to stderr, when it was captured.
        stderr: Option<String>,
    },
    /// A timed `frostbed` command ended with an error.
    #[error("{command}: {stderr}")]
    Command {
        /// The command line (`frostbed ARGS`).
        command: String,
        /// What it wrote to stderr.
        stderr: String,
    },
    /// A setting cannot be used: the flag and why.
    #[error("{setting}: {reason}")]
    Setting {
        /// The setting, as its CLI flag (`--runs`).
        setting: &'static str,
        /// Why.
        reason: String,
    },
    /// The reference data (`tests/reference/reference.json`) could not be parsed.
    #[error("reference.json")]
    ReferenceParse(#[source] serde_json::Error),
    /// The reference data lack a field, or it has the wrong type.
    #[error("reference.json: {field}")]
    Reference {
        /// The field (`profiles`, `bin_means`, …, or `number`).
        field: String,
    },
    /// The reference data have no profile for the case asked for.
    #[error("--mu {mu} --t-over-tc {t_over_tc}: no such profile in the reference data")]
    NoReferenceCase {
        /// Layers `mu`.
        mu: f64,
        /// `T/T_c`.
        t_over_tc: f64,
    },
    /// A measurement contradicts what was done (rows read back, entries compacted).
    #[error("{0}")]
    Check(String),
}

/// Result of the benchmarks.
pub type Result<T, E = BenchError> = std::result::Result<T, E>;

/// Where a long benchmark sends its lines as it measures.
pub trait Sink {
    /// One line of results (without its newline); the CLI prints it to stdout.
    fn line(&mut self, text: &str);
    /// A note on a measurement that could not be made (why); the CLI prints it to stderr.
    fn note(&mut self, text: &str);
}

/// A [`Sink`] that keeps the lines and notes, in order.
#[derive(Debug, Default)]
pub struct Collect {
    /// The lines of results.
    pub lines: Vec<String>,
    /// The notes.
    pub notes: Vec<String>,
}

impl Sink for Collect {
    fn line(&mut self, text: &str) {
        self.lines.push(text.to_string());
    }
    fn note(&mut self, text: &str) {
        self.notes.push(text.to_string());
    }
}

/// Peak resident set size of this process (`VmHWM` of `/proc/self/status`), MiB.
pub fn peak_rss_mib() -> Option<f64> {
    crate::sim::bench::peak_rss_bytes().map(|b| b as f64 / 1_048_576.0)
}

/// `Command::output` of a `frostbed` child, its start failure as [`BenchError::Spawn`].
fn output(cmd: &mut std::process::Command) -> Result<std::process::Output> {
    cmd.output().map_err(|source| spawn_error(cmd, source))
}

/// A start failure of `cmd`.
fn spawn_error(cmd: &std::process::Command, source: std::io::Error) -> BenchError {
    let args: Vec<String> = cmd
        .get_args()
        .map(|a| a.to_string_lossy().into_owned())
        .collect();
    BenchError::Spawn {
        command: args.join(" "),
        source,
    }
}

/// An I/O error of `action` on `path`.
fn io(action: &'static str, path: impl Into<PathBuf>) -> impl FnOnce(std::io::Error) -> BenchError {
    let path = path.into();
    move |source| BenchError::Io {
        action,
        path,
        source,
    }
}

/// xorshift64: reproducible numbers for the synthetic data of the benchmarks.
struct XorShift(u64);

impl XorShift {
    /// A uniform deviate in `[0, 1)`.
    fn unit(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// The median of `v` (`NaN` when empty).
fn median(v: &[f64]) -> f64 {
    let mut v = v.to_vec();
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n == 0 {
        f64::NAN
    } else if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn median_of_odd_even_and_no_values() {
        assert!((super::median(&[3.0, 1.0, 2.0]) - 2.0).abs() < 1e-15);
        assert!((super::median(&[4.0, 1.0, 2.0, 3.0]) - 2.5).abs() < 1e-15);
        assert!(super::median(&[]).is_nan());
    }

    #[test]
    fn errors_say_what_failed() {
        let e = super::BenchError::ChildFailed {
            command: "`sync`".into(),
            stderr: None,
        };
        assert_eq!(e.to_string(), "`sync` failed");
        let e = super::BenchError::ChildFailed {
            command: "bin child".into(),
            stderr: Some("boom".into()),
        };
        assert_eq!(e.to_string(), "bin child failed: boom");
    }
}
