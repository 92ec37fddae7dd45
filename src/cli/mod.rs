//! # Command-line interface
//!
//! One file per subcommand, each with its own clap `Args` and a `run` returning
//! `anyhow::Result<()>`. `main.rs` only parses, dispatches and maps errors to exit codes.

use clap::{Parser, Subcommand};

pub mod output;

/// frostbed: vibrated hard-disk beds under gravity.
#[derive(Debug, Parser)]
#[command(name = "frostbed", version, about, long_about = None)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Debug, Subcommand)]
pub enum Command {}

/// Run the parsed command.
pub fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {}
}
