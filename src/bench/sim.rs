//! Collisions per second of the EDMD engine ([`crate::sim::bench`]): `N = 1000`, `mu = 40`
//! at 0.5, 1 and 2 `T_c`; `N = 1e3 … 1e5` (the cost per collision against `N`, also in
//! alternating rounds); a hot driven bed whose grid grows at run time against one sized
//! for its temperature up front (`docs/sim-engine.md`).

use serde_json::Value;

use super::Result;
use crate::sim::bench::{format_table, run_bench, run_growth, run_interleaved};
use crate::sim::bench::{BenchConfig, BenchRow, Interleaved};
use crate::table::{num, Table};

/// Settings of the benchmark.
#[derive(Debug, Clone, PartialEq)]
pub struct SimOptions {
    /// A short run (fewer collisions per case, no `N = 1e5`) for smoke tests.
    pub quick: bool,
    /// Rounds of the alternating scaling comparison (`N = 1e3` against the largest `N`);
    /// 0 skips it.
    pub rounds: u32,
}

/// The figures of the benchmark; each row's units are those of [`BenchRow`].
#[derive(Debug, Clone, PartialEq)]
pub struct SimReport {
    /// One row per case.
    pub rows: Vec<BenchRow>,
    /// The alternating rounds, when measured.
    pub alternating: Option<Interleaved>,
    /// The hot driven bed: its grid grown, then sized.
    pub growth: [BenchRow; 2],
}

/// Run the benchmark.
pub fn run(o: &SimOptions) -> Result<SimReport> {
    let cfg = if o.quick {
        BenchConfig::quick()
    } else {
        BenchConfig::default()
    };
    let rows = run_bench(&cfg)?;
    let small = cfg.cases.iter().map(|c| c.n).min().unwrap_or(1000);
    let large = cfg.cases.iter().map(|c| c.n).max().unwrap_or(1000);
    let alternating = if o.rounds > 0 && large > small {
        Some(run_interleaved(&cfg, small, large, o.rounds)?)
    } else {
        None
    };
    let growth = run_growth(&cfg)?;
    Ok(SimReport {
        rows,
        alternating,
        growth,
    })
}

impl SimReport {
    /// The readable report: the rows, the cost ratio against `N = 1000`, the alternating
    /// rounds and the grown against the sized grid, each with its target.
    pub fn text(&self) -> String {
        let rows = &self.rows;
        let mut s = format_table(rows);
        let base = rows
            .iter()
            .find(|r| r.n == 1000 && (r.t_over_tc - 1.0).abs() < 1e-9);
        if let (Some(b0), Some(big)) =
            (base, rows.iter().filter(|r| r.n > 1000).max_by_key(|r| r.n))
        {
            s.push_str(&format!(
                "\ncost per collision at N = {} relative to N = 1000: {:.2}x (target <= 1.5x)\n",
                big.n,
                big.ns_per_collision / b0.ns_per_collision
            ));
        }
        if let Some(a) = &self.alternating {
            s.push_str(&format!(
                "\nthe same comparison in {} alternating rounds (T = T_c):\n{}{}",
                a.rounds.len(),
                a.format(),
                a.summary()
            ));
        }
        let [g, z] = &self.growth;
        s.push_str(&format!(
            "\na hot driven bed (kick width 1, e = 0.99), its grid grown at run time against \
             one sized for its temperature up front:\n{}collisions per CPU second, grown / \
             sized: {:.2}x (target >= 0.8x; before the grid grew, the grown bed's scene ran \
             about 12x slower, docs/sim-engine.md)\n",
            format_table(&self.growth),
            g.collisions_per_cpu_second / z.collisions_per_cpu_second
        ));
        s
    }

    /// Every row (cases, then the alternating rounds' rows, then the driven bed's) as a
    /// table: `seconds` (s), `collisions_per_second` and `collisions_per_cpu_second` (1/s),
    /// `ns_per_collision` (ns), `engine_bytes_per_disk` and `peak_rss_bytes` (bytes).
    pub fn table(&self) -> Table {
        let alt = self.alternating.iter().flat_map(|a| &a.rounds);
        let rows = self
            .rows
            .iter()
            .chain(alt.flat_map(|(x, y)| [x, y]))
            .chain(&self.growth);
        let mut t = Table::new(&[
            "label",
            "n",
            "mu",
            "t_over_tc",
            "measured_t_over_tc",
            "collisions",
            "seconds",
            "collisions_per_second",
            "collisions_per_cpu_second",
            "ns_per_collision",
            "engine_bytes_per_disk",
            "peak_rss_bytes",
        ]);
        for r in rows {
            t.push(vec![
                Value::from(r.label.clone()),
                Value::from(r.n),
                num(r.mu),
                num(r.t_over_tc),
                num(r.measured_t_over_tc),
                Value::from(r.collisions),
                num(r.seconds),
                num(r.collisions_per_second),
                num(r.collisions_per_cpu_second),
                num(r.ns_per_collision),
                num(r.engine_bytes_per_disk),
                r.peak_rss_bytes.map_or(Value::Null, Value::from),
            ]);
        }
        t
    }
}
