//! The engine benchmark.
//!
//! - `cargo run --release --example sim_bench` runs the full table of the issue, then
//!   N = 1000 against N = 1e5 in 5 alternating rounds (as `frostbed bench sim`);
//! - `... -- quick` a quick variant;
//! - `... -- N T_OVER_TC` one case (mu = 40).
use frostbed::sim::bench::{format_table, run_bench, run_interleaved, BenchCase, BenchConfig};

#[global_allocator]
static ALLOC: frostbed::hugepages::HugePages = frostbed::hugepages::HugePages;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let cfg = match args.as_slice() {
        [q] if q == "quick" => BenchConfig::quick(),
        [n, f] => BenchConfig {
            cases: vec![BenchCase {
                label: "custom".into(),
                n: n.parse().expect("N"),
                mu: 40.0,
                t_over_tc: f.parse().expect("T/Tc"),
            }],
            ..BenchConfig::default()
        },
        _ => BenchConfig::default(),
    };
    let rows = run_bench(&cfg).expect("benchmark runs");
    print!("{}", format_table(&rows));
    if args.is_empty() {
        let alt = run_interleaved(&cfg, 1000, 100_000, 5).expect("benchmark runs");
        print!("{}{}", alt.format(), alt.summary());
    }
}
