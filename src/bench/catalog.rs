//! How the store's bookkeeping grows with the number of runs.
//!
//! For each size in [`CatalogOptions::runs`] (by default 100 and 10 000 runs), a fresh
//! store is filled in this process with that many small complete runs (100 disks, 5
//! snapshots, distinct content, written through the store's own API: `begin_run`, the
//! snapshot writer, `complete_run`), whose ids are the scenes of a generated pipeline (one
//! set, one temperature, one seed per run). They are written without fsync
//! ([`crate::store::atomic::set_durable`]), then `sync` flushes them once. Then, each as a
//! new `frostbed` process, as a user would run it (with every fsync):
//!
//! - `append` of a small run (100 disks, 5 snapshots of CSV, distinct content),
//!   [`CatalogOptions::appends`] times: median and slowest;
//! - `runs` (the catalog listing);
//! - `query` counting the rows of every run (`SELECT run, count(*) … GROUP BY run`);
//! - `run PIPELINE --dry-run`, whose pipeline names every run of the store.
//!
//! and, in this process, one compaction of the catalog (the cost that writers share once
//! per [`crate::store::compact::COMPACT_AT`]/2 entries or more). Each figure is the time
//! per operation; the last column of the report is its ratio between the largest and the
//! smallest size.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::Instant;

use super::catalog_data::{make, write_csv, Sized, N, SNAPSHOTS, WIDTH};
use super::{io, median, BenchError, Result, Sink};
use crate::store::Store;

/// Settings of the benchmark.
#[derive(Debug, Clone, PartialEq)]
pub struct CatalogOptions {
    /// Store sizes, in runs.
    pub runs: Vec<usize>,
    /// Timed appends at each size.
    pub appends: usize,
    /// Repeats of `runs`, the query and `run --dry-run` at each size (the median is shown).
    pub repeats: usize,
    /// Base scene of the generated pipeline.
    pub scene: PathBuf,
    /// Keep the stores in this directory (`None`: a temporary directory, removed).
    pub dir: Option<PathBuf>,
    /// Time again the stores that an earlier run kept in [`Self::dir`], instead of making
    /// them. A store is reused only when it holds every run of its pipeline.
    pub reuse: bool,
}

/// The figures at one size; times in s per operation.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Figures {
    /// Runs in the store (before the appends).
    pub runs: usize,
    /// Making the store in this process, s (`NaN` when reused).
    pub fill_s: f64,
    /// Each timed `append`, s.
    pub appends: Vec<f64>,
    /// Each timed `runs`, s.
    pub list: Vec<f64>,
    /// Each timed query, s.
    pub query: Vec<f64>,
    /// Each timed `run --dry-run`, s.
    pub dry_run: Vec<f64>,
    /// The compaction after the appends, s.
    pub compact: f64,
    /// Appends made into this store by earlier timings (reused stores): this one's CSV runs
    /// are numbered after them, so that their content is new.
    pub first_append: usize,
}

/// The figures of the benchmark, one entry per size.
#[derive(Debug, Clone, PartialEq)]
pub struct CatalogReport {
    /// The figures of each size, in the order of [`CatalogOptions::runs`].
    pub sizes: Vec<Figures>,
}

/// Wall time of one `frostbed ARGS --store STORE` (which must succeed), s.
fn timed(exe: &Path, args: &[&str], store: &Path) -> Result<f64> {
    let t0 = Instant::now();
    let o = super::output(
        Command::new(exe)
            .args(args)
            .arg("--store")
            .arg(store)
            .env_remove("FROSTBED_STORE")
            .stdout(Stdio::null())
            .stderr(Stdio::piped()),
    )?;
    let s = t0.elapsed().as_secs_f64();
    if !o.status.success() {
        return Err(BenchError::Command {
            command: format!("frostbed {}", args.join(" ")),
            stderr: String::from_utf8_lossy(&o.stderr).into_owned(),
        });
    }
    Ok(s)
}

/// Time every operation, the sizes taking turns at each repetition (so that they share
/// the machine's load alike), then one compaction of each.
fn measure(exe: &Path, a: &CatalogOptions, dir: &Path, sizes: &mut [Sized]) -> Result<()> {
    let sql = "SELECT run, count(*) AS n FROM snapshots GROUP BY run";
    for _ in 0..a.repeats {
        for s in sizes.iter_mut() {
            let f = &mut s.figures;
            f.list.push(timed(exe, &["runs"], &s.root)?);
            f.query
                .push(timed(exe, &["query", sql, "--format", "csv"], &s.root)?);
            f.dry_run
                .push(timed(exe, &["run", &s.pipeline, "--dry-run"], &s.root)?);
        }
    }
    let w = format!("{WIDTH}");
    // Distinct content in every store, also after the appends of earlier timings.
    let after = sizes
        .iter()
        .map(|s| s.figures.first_append)
        .max()
        .unwrap_or(0);
    for k in 0..a.appends {
        let f = dir.join(format!("append-{}.csv", after + k));
        write_csv(&f, 1_000_000 + (after + k) as u64)?;
        let f = f.to_string_lossy().into_owned();
        for s in sizes.iter_mut() {
            let t = timed(exe, &["append", &f, "--width", &w], &s.root)?;
            s.figures.appends.push(t);
        }
    }
    for s in sizes.iter_mut() {
        let store = Store::open(&s.root)?;
        let t0 = Instant::now();
        let c = store.compact()?;
        s.figures.compact = t0.elapsed().as_secs_f64();
        if c.is_none_or(|c| c.folded != a.appends) {
            return Err(BenchError::Check(format!(
                "the compaction after the appends folded {:?} entries, expected {}",
                c.map(|c| c.folded),
                a.appends
            )));
        }
    }
    Ok(())
}

/// Run the benchmark with the `frostbed` executable `exe`, sending to `sink` a heading,
/// a line per size as it is made, then the table of times.
pub fn run(exe: &Path, a: &CatalogOptions, sink: &mut dyn Sink) -> Result<CatalogReport> {
    if a.runs.is_empty() {
        return Err(BenchError::Setting {
            setting: "--runs",
            reason: "give at least one size".into(),
        });
    }
    let (dir, keep) = match &a.dir {
        Some(d) => (d.clone(), true),
        None => (
            std::env::temp_dir().join(format!("frostbed-bench-catalog-{}", std::process::id())),
            false,
        ),
    };
    std::fs::create_dir_all(&dir).map_err(io("creating", &dir))?;
    sink.line(&format!(
        "frostbed bench catalog: runs of {N} disks x {SNAPSHOTS} snapshots; each timed command a new process, the sizes taking turns"
    ));
    let mut sizes = Vec::new();
    for &size in &a.runs {
        let s = make(a, &dir, size)?;
        sink.line(&if a.reuse {
            format!(
                "--- {} runs (kept from an earlier run, with {} appended runs)",
                s.figures.runs, s.figures.first_append
            )
        } else {
            format!(
                "--- {} runs (made in-process in {:.1} s)",
                s.figures.runs, s.figures.fill_s
            )
        });
        sizes.push(s);
    }
    measure(exe, a, &dir, &mut sizes)?;
    if !keep {
        let _ = std::fs::remove_dir_all(&dir);
    }
    let report = CatalogReport {
        sizes: sizes.into_iter().map(|s| s.figures).collect(),
    };
    for line in report.table_lines() {
        sink.line(&line);
    }
    Ok(report)
}

/// One figure of a size, s.
type Figure = &'static dyn Fn(&Figures) -> f64;

impl CatalogReport {
    /// The table of times: a header, then one line per operation with its time at each
    /// size and the ratio of the largest size's to the smallest's.
    pub fn table_lines(&self) -> Vec<String> {
        let all = &self.sizes;
        let (first, last) = (&all[0], &all[all.len() - 1]);
        let mut head = format!("{:<44}", "operation (time per operation)");
        for f in all {
            head.push_str(&format!("{:>14}", format!("{} runs", f.runs)));
        }
        head.push_str(&format!("{:>9}", "ratio"));
        let mut lines = vec![head];
        let rows: [(&str, Figure); 7] = [
            ("append, one small run (median)", &|f| median(&f.appends)),
            ("append, one small run (slowest)", &|f| {
                f.appends.iter().copied().fold(0.0, f64::max)
            }),
            ("runs (median)", &|f| median(&f.list)),
            ("query: rows of every run (median)", &|f| median(&f.query)),
            ("run --dry-run, naming every run (median)", &|f| {
                median(&f.dry_run)
            }),
            ("compaction of the catalog (in-process)", &|f| f.compact),
            ("making one run (in-process)", &|f| f.fill_s / f.runs as f64),
        ];
        for (name, get) in rows {
            let mut line = format!("{name:<44}");
            for f in all {
                line.push_str(&format!("{:>14}", format_secs(get(f))));
            }
            let ratio = get(last) / get(first);
            if ratio.is_finite() {
                line.push_str(&format!("{ratio:>8.2}x"));
            } else {
                line.push_str(&format!("{:>9}", "-"));
            }
            lines.push(line);
        }
        lines
    }
}

/// `12.3 ms` or `1.23 s`.
fn format_secs(s: f64) -> String {
    if !s.is_finite() {
        "-".into()
    } else if s < 1.0 {
        format!("{:.1} ms", s * 1e3)
    } else {
        format!("{s:.2} s")
    }
}

#[cfg(test)]
mod tests {
    use super::{CatalogReport, Figures};

    #[test]
    fn seconds_read_as_ms_or_s() {
        assert_eq!(super::format_secs(0.0123), "12.3 ms");
        assert_eq!(super::format_secs(1.234), "1.23 s");
        assert_eq!(super::format_secs(f64::NAN), "-");
    }

    #[test]
    fn the_table_has_a_column_per_size_and_the_ratio() {
        let size = |runs: usize, s: f64| Figures {
            runs,
            fill_s: if runs > 10 { f64::NAN } else { 0.5 },
            appends: vec![s, 3.0 * s],
            list: vec![s],
            query: vec![s],
            dry_run: vec![s],
            compact: s,
            first_append: 0,
        };
        let r = CatalogReport {
            sizes: vec![size(10, 0.01), size(100, 0.02)],
        };
        let lines = r.table_lines();
        assert_eq!(lines.len(), 8);
        assert_eq!(
            lines[0],
            format!(
                "{:<44}{:>14}{:>14}{:>9}",
                "operation (time per operation)", "10 runs", "100 runs", "ratio"
            )
        );
        assert!(
            lines[1].ends_with("       40.0 ms    2.00x"),
            "{}",
            lines[1]
        );
        assert!(
            lines[2].ends_with("       60.0 ms    2.00x"),
            "{}",
            lines[2]
        );
        assert!(
            lines[7].ends_with("50.0 ms             -        -"),
            "{}",
            lines[7]
        );
    }
}
