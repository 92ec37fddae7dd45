//! # Command-line interface
//!
//! One file per subcommand, each with its own clap `Args` and a `run` returning
//! `anyhow::Result<()>`. `main.rs` only parses, dispatches and maps errors to exit codes.

use clap::{Parser, Subcommand};

pub mod append;
pub mod args;
pub mod bench;
pub mod eos;
pub mod output;
pub mod profile;
pub mod progress;
pub mod query;
pub mod report;
pub mod run;
pub mod runs;
pub mod simulate;
pub mod stages;
pub mod store_args;
pub mod study;
pub mod summary;
pub mod theory;

/// frostbed: vibrated hard-disk beds under gravity — EOS, density profiles, T_c and frozen layers.
#[derive(Debug, Parser)]
#[command(name = "frostbed", version = frostbed::version::LONG, about, long_about = None)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Evaluate an equation of state: Z, P4, P_dense, m(nu).
    Eos(eos::EosCmd),
    /// Density profile nu(z): point values and exact bin means.
    Profile(profile::ProfileCmd),
    /// Critical temperature, h0, frozen layers and their slope.
    Theory(theory::TheoryCmd),
    /// Benchmarks: error against run time.
    Bench(bench::BenchCmd),
    /// The default job: theory and profile of the seed's mu = 40 bed.
    Summary(summary::SummaryCmd),
    /// Run an EDMD scene and stream snapshots and summaries into the store.
    Simulate(Box<simulate::SimulateCmd>),
    /// Append snapshot files (Parquet, CSV, LAMMPS dumps) to the store as runs.
    Append(Box<append::AppendArgs>),
    /// Run polars SQL over every table of the store.
    Query(query::QueryArgs),
    /// List the run catalog, or show one run.
    Runs(runs::RunsArgs),
    /// Run a pipeline: simulate, bin, fit, frozen, regress; only what is missing or stale.
    Run(Box<run::RunArgs>),
    /// Studies: `study convergence SCENE` (T_fit error against run time), `study calibration` (fit error bars on synthetic runs).
    Study(study::StudyCmd),
    /// Stage: bin snapshot heights into density profiles (table `profiles`).
    Bin(Box<stages::BinArgs>),
    /// Stage: fit T of each profile by Nelder–Mead, per EOS model (table `fits`).
    Fit(Box<stages::FitArgs>),
    /// Stage: frozen layers by mobility and density, beside theory (table `frozen`).
    Frozen(Box<stages::FrozenArgs>),
    /// Stage: frozen layers against T per parameter set, OLS (table `regressions`).
    Regress(Box<stages::RegressArgs>),
    /// HTML report with SVG figures of the stage tables (profiles, fits, frozen layers, regressions).
    Report(Box<report::ReportArgs>),
}

/// Run the parsed command.
pub fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Eos(c) => eos::run(c),
        Command::Profile(c) => profile::run(c),
        Command::Theory(c) => theory::run(c),
        Command::Bench(c) => bench::run(c),
        Command::Summary(c) => summary::run(c),
        Command::Simulate(c) => simulate::run(*c),
        Command::Append(a) => append::run(*a),
        Command::Query(a) => query::run(a),
        Command::Runs(a) => runs::run(a),
        Command::Run(a) => run::run(*a),
        Command::Study(c) => study::run(c),
        Command::Bin(a) => stages::run_bin(*a),
        Command::Fit(a) => stages::run_fit(*a),
        Command::Frozen(a) => stages::run_frozen(*a),
        Command::Regress(a) => stages::run_regress(*a),
        Command::Report(a) => report::run(*a),
    }
}
