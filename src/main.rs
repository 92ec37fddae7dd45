//! The `frostbed` binary: parse, run, map errors to exit codes.
//! All command code lives in `cli/` (binary-only, so `anyhow` stays out of the library).
use clap::Parser;

mod cli;

/// Large buffers on transparent huge pages (see `frostbed::hugepages`).
#[global_allocator]
static ALLOC: frostbed::hugepages::HugePages = frostbed::hugepages::HugePages;

fn main() {
    let parsed = cli::Cli::parse();
    if let Err(err) = cli::run(parsed) {
        eprintln!("error: {err:#}");
        std::process::exit(2);
    }
}
