//! The DuckDB side of [`super::stages`]: the `bin` histogram as one DuckDB query over the
//! same Parquet files (<https://duckdb.org>, through its Python package, `python3 -c
//! 'import duckdb'`), timed inside Python after import, with DuckDB's default threads.

use std::path::Path;
use std::process::Command;

use super::Sink;

/// The DuckDB histogram's best time (s) and what ran it, or `None` (with a note) when
/// `python3` with `duckdb` is unavailable.
pub(super) fn histogram_seconds(
    root: &Path,
    run: &str,
    repeat: usize,
    blocks: usize,
    per: usize,
    snaps: usize,
    sink: &mut dyn Sink,
) -> Option<(f64, String)> {
    let glob = root
        .join("snapshots")
        .join(format!("run={run}"))
        .join("*.parquet");
    // The same histogram as the kernel: block from the row number (N rows per
    // snapshot, all snapshots used), bin from z, counts and sum of v^2.
    let script = format!(
        r#"
import time, duckdb
con = duckdb.connect()
con.execute("SET enable_progress_bar = false")
g = {glob:?}
N = {per}; n = {snaps}; B = {blocks}
best = 1e300
for _ in range({repeat}):
    t0 = time.perf_counter()
    # Global row numbers: per-file offsets from the Parquet metadata (files in order).
    files = con.execute(f"SELECT file_name, sum(num_rows) FROM parquet_file_metadata('{{g}}') GROUP BY 1 ORDER BY 1").fetchall()
    off, cases = 0, []
    for name, rows in files:
        cases.append(f"WHEN '{{name}}' THEN {{off}}")
        off += int(rows)
    offset = "CASE filename " + " ".join(cases) + " END"
    q = f"SELECT ((file_row_number + {{offset}}) // {{N}}) * {{B}} // {{n}} AS block, CAST(floor(z / 0.5) AS INTEGER) AS bin, count(*) AS n, sum(vx*vx + vz*vz) AS v2 FROM read_parquet('{{g}}', file_row_number=true, filename=true) WHERE z >= 0 GROUP BY ALL"
    rows = con.execute(q).fetchall()
    best = min(best, time.perf_counter() - t0)
print(best, duckdb.__version__, con.execute("SELECT current_setting('threads')").fetchone()[0])
"#
    );
    let out = Command::new("python3")
        .args(["-c", &script])
        .output()
        .ok()?;
    if !out.status.success() {
        sink.note(&format!(
            "duckdb: {}",
            String::from_utf8_lossy(&out.stderr)
                .lines()
                .last()
                .unwrap_or("failed")
        ));
        return None;
    }
    let s = String::from_utf8_lossy(&out.stdout);
    let mut it = s.split_whitespace();
    let secs: f64 = it.next()?.parse().ok()?;
    let ver = it.next().unwrap_or("?").to_string();
    let threads = it.next().unwrap_or("?").to_string();
    Some((secs, format!("duckdb {ver}, {threads} threads")))
}
