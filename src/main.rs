//! The `frostbed` binary: parse, run, map errors to exit codes.
//! All command code lives in `cli/` (binary-only, so `anyhow` stays out of the library).
// The doc comments of `cli/`'s argument structs are the `--help` text (docs/cli-help.txt),
// where `<...>` is a placeholder for the user to fill in, not an HTML tag.
#![allow(rustdoc::invalid_html_tags)]
use clap::Parser;

/// `eprintln!` that never panics. A diagnostic must not stop a computation when stderr is a
/// closed pipe (`frostbed run … 2>&1 | head`); write errors are ignored.
macro_rules! diag {
    () => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stderr());
    }};
    ($($t:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stderr(), $($t)*);
    }};
}

mod cli;

/// Large buffers on transparent huge pages (see `frostbed::hugepages`).
#[global_allocator]
static ALLOC: frostbed::hugepages::HugePages = frostbed::hugepages::HugePages;

fn main() {
    let parsed = cli::Cli::parse();
    if let Err(err) = cli::run(parsed) {
        diag!("error: {err:#}");
        std::process::exit(2);
    }
}
