//! `frostbed bench …`: the benchmarks of [`frostbed::bench`] (what each measures is said
//! there), their flags, and their output: tables through [`super::output::emit`], and the
//! lines of the long ones as they are measured.

use super::output::{emit, out, Format};
use anyhow::Result;
use clap::{Args, Subcommand};
use frostbed::bench::{self, Sink};
use frostbed::store::WriterOptions;
use std::path::PathBuf;

#[derive(Debug, Args)]
pub struct BenchCmd {
    #[command(subcommand)]
    pub what: BenchWhat,
}

#[derive(Debug, Subcommand)]
pub enum BenchWhat {
    /// Work-precision of profile solvers: Riemann sums, adaptive ODE, frostbed.
    Profile(ProfileBench),
    /// Streaming write and full-scan read throughput of the Parquet store.
    Store(BenchStoreArgs),
    /// Growth of append, runs, a query and run --dry-run with the number of runs (100 and 10 000).
    Catalog(BenchCatalogArgs),
    /// Collisions per second of the EDMD engine (N = 1000, mu = 40 at 0.5, 1, 2 T_c; N = 1e3..1e5; a hot driven bed, grid grown or sized).
    Sim(SimBench),
    /// Analysis stages: bin throughput against DuckDB, bin memory at 1x and 10x, time per fit.
    Stages(BenchStagesArgs),
    /// A pipeline from nothing with --jobs 1 and --jobs N (fresh stores): wall times and speed-up.
    Run(RunBench),
}

#[derive(Debug, Args)]
pub struct RunBench {
    /// Pipeline.
    #[arg(default_value = "pipelines/quickstart.toml")]
    pub pipeline: std::path::PathBuf,
    /// Parallel jobs compared with one.
    #[arg(long, default_value_t = 2)]
    pub jobs: usize,
}

#[derive(Debug, Args)]
pub struct SimBench {
    /// A short run (fewer collisions per case, no N = 1e5) for smoke tests.
    #[arg(long)]
    pub quick: bool,
    /// Rounds of the alternating scaling comparison (N = 1e3 against the largest N, each
    /// measured in turn; the median round ratio is the figure for the target); 0 skips it.
    #[arg(long, default_value_t = 5)]
    pub rounds: u32,
    /// Output format.
    #[arg(long, value_enum, default_value_t)]
    pub format: Format,
}

#[derive(Debug, Args)]
pub struct ProfileBench {
    /// Reference case: layers mu.
    #[arg(long, default_value_t = 40.0)]
    pub mu: f64,
    /// Reference case: T/T_c.
    #[arg(long = "t-over-tc", default_value_t = 1.0)]
    pub t_over_tc: f64,
    /// Minimum wall time per setting, in s.
    #[arg(long = "min-seconds", default_value_t = 0.2)]
    pub min_seconds: f64,
    /// Budget per profile, in s: a baseline stops after a setting that takes longer, and the
    /// comparison uses each baseline's best error within it.
    #[arg(long = "max-seconds", default_value_t = 1.0)]
    pub max_seconds: f64,
    /// Output format.
    #[arg(long, value_enum, default_value_t)]
    pub format: Format,
}

/// Benchmark the catalog's growth.
#[derive(Debug, Args)]
pub struct BenchCatalogArgs {
    /// Store sizes, in runs (comma-separated).
    #[arg(long, value_delimiter = ',', default_values_t = [100usize, 10_000])]
    pub runs: Vec<usize>,
    /// Timed appends at each size.
    #[arg(long, default_value_t = 10, value_parser = super::args::at_least_one())]
    pub appends: usize,
    /// Repeats of `runs`, the query and `run --dry-run` at each size (the median is shown).
    #[arg(long, default_value_t = 3, value_parser = super::args::at_least_one())]
    pub repeats: usize,
    /// Base scene of the generated pipeline.
    #[arg(long, default_value = "data/scenes/elastic-mu40.toml")]
    pub scene: PathBuf,
    /// Keep the stores in this directory [default: a temporary directory, removed].
    #[arg(long, value_name = "DIR")]
    pub dir: Option<PathBuf>,
    /// Time again the stores a previous `--dir DIR` run kept, instead of making them (a
    /// store of 100 000 runs takes most of an hour to make here). A store is reused only
    /// when it holds every run of its pipeline.
    #[arg(long, requires = "dir")]
    pub reuse: bool,
}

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

/// Prints a benchmark's lines to stdout and its notes to stderr, as they come.
struct Print;

impl Sink for Print {
    fn line(&mut self, text: &str) {
        println!("{text}");
    }
    fn note(&mut self, text: &str) {
        diag!("{text}");
    }
}

/// Run `bench …`.
pub fn run(cmd: BenchCmd) -> Result<()> {
    let exe = std::env::current_exe;
    match cmd.what {
        BenchWhat::Profile(b) => {
            let r = bench::profile::run(&bench::profile::ProfileOptions {
                mu: b.mu,
                t_over_tc: b.t_over_tc,
                min_seconds: b.min_seconds,
                max_seconds: b.max_seconds,
            })?;
            match b.format {
                Format::Json => out(&(serde_json::to_string_pretty(&r.to_json())? + "\n")),
                f => {
                    emit(f, &r.summary, Some(("rows", &r.rows)));
                    if f == Format::Table {
                        out(&r.comparison_text());
                    }
                }
            }
        }
        BenchWhat::Sim(b) => {
            let r = bench::sim::run(&bench::sim::SimOptions {
                quick: b.quick,
                rounds: b.rounds,
            })?;
            match b.format {
                Format::Table => out(&r.text()),
                f => emit(f, &[], Some(("rows", &r.table()))),
            }
        }
        BenchWhat::Store(a) => {
            let o = bench::store::StoreOptions {
                rows: a.rows,
                particles: a.particles,
                factor: a.factor,
                rows_only: a.rows_only,
                row_group_rows: a.row_group_rows,
                store: a.store,
                run: a.run,
                commit_every: a.commit_every,
                no_read: a.no_read,
            };
            bench::store::run(&exe()?, &o, &mut Print)?;
        }
        BenchWhat::Catalog(a) => {
            let o = bench::catalog::CatalogOptions {
                runs: a.runs,
                appends: a.appends,
                repeats: a.repeats,
                scene: a.scene,
                dir: a.dir,
                reuse: a.reuse,
            };
            bench::catalog::run(&exe()?, &o, &mut Print)?;
        }
        BenchWhat::Stages(a) => match a.bin_only {
            Some(root) => {
                let b = bench::stages::bin_child(&root, a.repeat, a.engine.engine())?;
                println!("{}", b.line());
            }
            None => {
                let o = bench::stages::StagesOptions {
                    rows: a.rows,
                    particles: a.particles,
                    factor: a.factor,
                    repeat: a.repeat,
                    fits: a.fits,
                    make: a.make,
                };
                bench::stages::run(&exe()?, &o, &mut Print)?;
            }
        },
        BenchWhat::Run(b) => {
            let o = bench::run::RunOptions {
                pipeline: b.pipeline,
                jobs: b.jobs,
            };
            bench::run::run(&exe()?, &o, &mut Print)?;
        }
    }
    Ok(())
}
