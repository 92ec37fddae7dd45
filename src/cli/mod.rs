//! # Command-line interface
//!
//! One file per subcommand, each with its own clap `Args` and a `run` returning
//! `anyhow::Result<()>`. `main.rs` only parses, dispatches and maps errors to exit codes.

use clap::{Parser, Subcommand};

pub mod append;
pub mod bench_store;
pub mod output;
pub mod query;
pub mod runs;
pub mod store_args;

/// frostbed: vibrated hard-disk beds under gravity.
#[derive(Debug, Parser)]
#[command(name = "frostbed", version, about, long_about = None)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Append snapshot files (Parquet, CSV, LAMMPS dumps) to the store as runs.
    Append(Box<append::AppendArgs>),
    /// Run polars SQL over every table of the store.
    Query(query::QueryArgs),
    /// List the run catalog, or show one run.
    Runs(runs::RunsArgs),
    /// Benchmark the store (to become `bench store` once `bench` is merged).
    BenchStore(bench_store::BenchStoreArgs),
}

/// Run the parsed command.
pub fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Append(a) => append::run(*a),
        Command::Query(a) => query::run(a),
        Command::Runs(a) => runs::run(a),
        Command::BenchStore(a) => bench_store::run(a),
    }
}
