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
    let result = cli::run(parsed);
    // Every temporary file of this process is renamed or removed by now.
    frostbed::store::session::finish();
    if let Err(err) = result {
        diag!("error: {}", chain(&err));
        std::process::exit(2);
    }
}

/// The error and its causes joined by `: `, leaving out a cause whose text the message
/// already carries (library errors often print their source in their own message).
fn chain(err: &anyhow::Error) -> String {
    let mut out = String::new();
    for cause in err.chain() {
        let c = cause.to_string();
        if out.contains(&c) {
            continue;
        }
        if !out.is_empty() {
            out.push_str(": ");
        }
        out.push_str(&c);
    }
    out
}

#[cfg(test)]
mod tests {
    #[test]
    fn an_error_chain_says_each_cause_once() {
        let io = std::io::Error::new(std::io::ErrorKind::NotFound, "No such file");
        let e = anyhow::Error::new(io).context("base.toml: No such file");
        assert_eq!(super::chain(&e), "base.toml: No such file");
        let e = anyhow::anyhow!("low").context("high");
        assert_eq!(super::chain(&e), "high: low");
    }
}
