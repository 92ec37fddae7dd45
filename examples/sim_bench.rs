//! The engine benchmark: `cargo run --release --example sim_bench [-- quick]`.
use frostbed::sim::bench::{format_table, run_bench, BenchConfig};

fn main() {
    let quick = std::env::args().any(|a| a == "quick");
    let cfg = if quick {
        BenchConfig::quick()
    } else {
        BenchConfig::default()
    };
    let rows = run_bench(&cfg).expect("benchmark runs");
    print!("{}", format_table(&rows));
}
