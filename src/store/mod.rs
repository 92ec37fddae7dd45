//! # The columnar store
//!
//! An embedded dataset: one root directory of Parquet files, written with the `arrow`
//! and `parquet` crates and read and queried with polars. Nothing needs to be running.
//!
//! ```text
//! STORE/                         --store DIR, else $FROSTBED_STORE, else ./frostbed-data
//!   runs/<run>.parquet           catalog: one file (one row) per run
//!   snapshots/run=<run>/part-<seq>-<token>.parquet
//!   summary/run=<run>/part-…     per-sample summary of simulated runs
//!   <stage table>/<k>=<v>/<key>.parquet   e.g. profiles/run=<run>/<settings>.parquet
//!   .staging/                    in-flight appends (ignored by every reader)
//!   .locks/<run>.lock            per-run writer locks (ignored by every reader)
//! ```
//!
//! Guarantees:
//! - **Atomic visibility** ([`atomic`]): a file appears only complete (temporary name
//!   in the same directory, fsync, rename, fsync of the directory).
//! - **All-or-none appends** ([`txn`]): an append stages everything and commits with one
//!   atomic marker; a crash leaves the dataset as it was, or is rolled forward.
//! - **One writer per run** ([`lock`]): a process writes a run only while it holds the
//!   run's lock ([`Store::lock_run`]); a second writer of the same run gets a clear
//!   error (`append` waits briefly, since it holds a lock only while it commits).
//!   Readers take no lock. Catalog entries are one file per run ([`catalog`]), so
//!   writers of different runs never touch the same path.
//! - **No orphans**: a new run whose id has data but no catalog entry (left by an
//!   interrupted write, or a deleted catalog entry) has that data removed first, under
//!   the run's lock ([`Store::begin_run`]).
//! - **Cleanup**: [`Store::open`] removes temporary files and staging directories
//!   whose owner process is gone (same host) or that are older than 24 h.
//!
//! Units: data tables are in reduced units (see [`schema`]); the catalog holds the
//! SI scales and every parameter in both systems.
//!
//! ## Streaming a run (what `simulate` does)
//!
//! ```
//! use frostbed::store::{RunEntry, Scales, SourceKind, Store, WriterOptions};
//!
//! # fn main() -> Result<(), frostbed::store::StoreError> {
//! # let dir = std::env::temp_dir().join(format!("frostbed-doc-{}", std::process::id()));
//! let store = Store::open(&dir)?;
//! let run = Store::new_run_id("sim");
//! // N = 2 disks in a bed of width L = 10 D, periodic; SI scales unknown here.
//! let entry = RunEntry::new(&run, SourceKind::Simulated, "frostbed simulate scene.toml",
//!                           "frostbed-simulate", 2, 10.0, "periodic", Scales::default());
//! let _lock = store.begin_run(&entry)?; // catalog entry, status `running`; holds the run's lock
//! let mut w = store.snapshot_writer(&run, false, None, WriterOptions::default())?;
//! for k in 0..3 {
//!     let t = 0.5 * k as f64; // sqrt(D/g)
//!     w.push_snapshot(t, &[0, 1], &[1.0, 3.0], &[0.5, 0.7], &[0.1, -0.1], &[0.0, 0.2], None)?;
//! }
//! w.commit()?; // everything pushed so far is now visible and survives a crash
//! w.finish()?;
//! let done = store.complete_run(&run)?; // content hash, counts, status `complete`
//! assert_eq!(done.n_rows, 6);
//! let df = store.query("SELECT count(*) AS n FROM snapshots")?;
//! assert_eq!(df.height(), 1);
//! # std::fs::remove_dir_all(&dir).ok();
//! # Ok(())
//! # }
//! ```

pub mod atomic;
pub mod catalog;
pub mod error;
pub mod footer;
pub mod hash;
pub mod ingest;
pub mod lock;
pub mod read;
pub mod schema;
pub mod txn;
pub mod writer;

use std::path::{Path, PathBuf};

use arrow::array::RecordBatch;
use arrow::datatypes::SchemaRef;
use polars::prelude::{DataFrame, LazyFrame};

pub use catalog::{Param, RunEntry, RunStatus, Scales, SourceKind};
pub use error::{Location, Result, StoreError};
pub use hash::ContentHasher;
pub use lock::RunLock;
pub use writer::{SnapshotWriter, TableWriter, WriterOptions};

/// Environment variable naming the store root.
pub const STORE_ENV: &str = "FROSTBED_STORE";
/// Default store root, relative to the working directory.
pub const DEFAULT_STORE: &str = "frostbed-data";

/// Statistics of a run's committed snapshots.
#[derive(Debug, Clone, PartialEq)]
pub struct RunStats {
    /// Content hash ([`hash`]).
    pub content_hash: String,
    /// Rows.
    pub rows: u64,
    /// Snapshots (distinct consecutive times).
    pub snapshots: u64,
    /// First and last time, `sqrt(D/g)`.
    pub t_range: Option<(f64, f64)>,
}

/// A store rooted at one directory.
#[derive(Debug, Clone)]
pub struct Store {
    root: PathBuf,
}

fn check_name(kind: &str, s: &str) -> Result<()> {
    if s.is_empty()
        || s.starts_with('.')
        || !s
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || "_.-".contains(c))
    {
        return Err(StoreError::BadName {
            name: s.to_string(),
            reason: format!(
                "{kind} names use letters, digits, `_`, `.`, `-` and do not start with `.`"
            ),
        });
    }
    Ok(())
}

impl Store {
    /// The root to use: `cli` if given, else `$FROSTBED_STORE`, else `./frostbed-data`.
    pub fn resolve_root(cli: Option<&Path>) -> PathBuf {
        if let Some(p) = cli {
            return p.to_path_buf();
        }
        match std::env::var_os(STORE_ENV) {
            Some(v) if !v.is_empty() => PathBuf::from(v),
            _ => PathBuf::from(DEFAULT_STORE),
        }
    }

    /// Open a store (the directory need not exist yet: it is created on first write).
    /// Recovers interrupted appends and removes abandoned temporary files.
    pub fn open(root: impl Into<PathBuf>) -> Result<Self> {
        let store = Store { root: root.into() };
        if store.root.is_dir() {
            store.cleanup();
        }
        Ok(store)
    }

    /// Roll forward/remove interrupted transactions and remove abandoned temporary
    /// files. Returns `(transactions rolled forward, staging dirs removed, temp files removed)`.
    pub fn cleanup(&self) -> (usize, usize, usize) {
        let (rolled, removed) = txn::recover(&self.root);
        let temps = atomic::cleanup_stale(&self.root);
        (rolled, removed, temps)
    }

    /// The root directory.
    pub fn root(&self) -> &Path {
        &self.root
    }

    /// Directory of a table.
    pub fn table_dir(&self, table: &str) -> PathBuf {
        self.root.join(table)
    }

    /// Directory of a run's partition in a table (`table/run=<run>`).
    pub fn run_dir(&self, table: &str, run: &str) -> PathBuf {
        self.table_dir(table).join(format!("run={run}"))
    }

    /// Every catalog entry, oldest first.
    pub fn runs(&self) -> Result<Vec<RunEntry>> {
        catalog::read_all(&self.table_dir(schema::RUNS))
    }

    /// One catalog entry.
    pub fn run(&self, run: &str) -> Result<RunEntry> {
        catalog::check_run_id(run)?;
        let p = catalog::entry_path(&self.table_dir(schema::RUNS), run);
        if !p.exists() {
            return Err(StoreError::UnknownRun(run.to_string()));
        }
        catalog::read_entry(&p)
    }

    /// Write or replace a run's catalog entry (atomically).
    pub fn put_run(&self, entry: &RunEntry) -> Result<()> {
        catalog::write_entry(&self.table_dir(schema::RUNS), entry).map(|_| ())
    }

    /// A fresh run id `PREFIX-<unique>` (e.g. `sim-…`).
    pub fn new_run_id(prefix: &str) -> String {
        format!("{prefix}-{}", atomic::unique_token())
    }

    /// Take `run`'s writer lock ([`lock`]), failing at once if another process holds it.
    pub fn lock_run(&self, run: &str) -> Result<RunLock> {
        lock::lock_run(&self.root, run)
    }

    /// Take `run`'s writer lock, waiting up to `wait` for another writer to release it.
    pub fn lock_run_wait(&self, run: &str, wait: std::time::Duration) -> Result<RunLock> {
        lock::lock_run_wait(&self.root, run, wait)
    }

    /// Remove the data of a run that has no catalog entry: every `TABLE/run=<run>/`
    /// partition. Such data is orphaned (left by an interrupted write, or by a deleted
    /// catalog entry): nobody else writes it while `lock` is held, and interrupted
    /// appends were rolled forward when the store was opened. Returns whether anything
    /// was removed. Fails if the run has a catalog entry.
    pub fn remove_orphan_data(&self, lock: &RunLock) -> Result<bool> {
        let run = lock.run();
        if catalog::entry_path(&self.table_dir(schema::RUNS), run).exists() {
            return Err(StoreError::RunConflict {
                run: run.to_string(),
                existing: "a catalog entry exists".into(),
            });
        }
        let mut removed = false;
        for table in self.tables() {
            let dir = self.run_dir(&table, run);
            if table != schema::RUNS && dir.exists() {
                std::fs::remove_dir_all(&dir).map_err(|e| StoreError::io(&dir, e))?;
                atomic::fsync_dir(&self.table_dir(&table))?;
                removed = true;
            }
        }
        Ok(removed)
    }

    /// Register a new run (status `running`) before streaming its data, and return its
    /// writer lock: hold it for as long as the run is written. Fails if the run already
    /// has a catalog entry or another process holds its lock; data of the id without a
    /// catalog entry is orphaned and removed first ([`Store::remove_orphan_data`]).
    pub fn begin_run(&self, entry: &RunEntry) -> Result<RunLock> {
        let lock = self.lock_run(&entry.run)?;
        self.remove_orphan_data(&lock)?;
        let dir = self.table_dir(schema::RUNS);
        let path = catalog::entry_path(&dir, &entry.run);
        let mut e = entry.clone();
        e.status = RunStatus::Running;
        let (atomic, w) = catalog::stage_entry(&path, &e)?;
        atomic
            .commit_with(w, false)
            .map(|_| lock)
            .map_err(|err| match err {
                StoreError::Io { source, .. }
                    if source.kind() == std::io::ErrorKind::AlreadyExists =>
                {
                    StoreError::RunConflict {
                        run: entry.run.clone(),
                        existing: "a catalog entry exists".into(),
                    }
                }
                other => other,
            })
    }

    /// A streaming writer into `snapshots/run=<run>/` (reduced units).
    pub fn snapshot_writer(
        &self,
        run: &str,
        with_omega: bool,
        scene_json: Option<&str>,
        options: WriterOptions,
    ) -> Result<SnapshotWriter> {
        catalog::check_run_id(run)?;
        let schema = schema::snapshot_schema(with_omega);
        let units = schema::units_for(&schema, schema::SNAPSHOT_UNITS);
        let meta = schema::file_metadata(schema::SNAPSHOTS, Some(run), &units, scene_json);
        let tw = TableWriter::new(
            &self.run_dir(schema::SNAPSHOTS, run),
            schema::SNAPSHOTS,
            schema,
            &meta,
            options,
        )?;
        SnapshotWriter::new(tw, with_omega)
    }

    /// A streaming writer into `table/run=<run>/` for any schema (e.g. `summary`).
    /// `units` maps column names to units, recorded in the file metadata.
    pub fn table_writer(
        &self,
        table: &str,
        run: &str,
        schema: SchemaRef,
        units: &[(&str, &str)],
        options: WriterOptions,
    ) -> Result<TableWriter> {
        check_name("table", table)?;
        catalog::check_run_id(run)?;
        let u = schema::units_for(&schema, units);
        let meta = schema::file_metadata(table, Some(run), &u, None);
        TableWriter::new(&self.run_dir(table, run), table, schema, &meta, options)
    }

    /// A streaming writer into `summary/run=<run>/` (schema [`schema::summary_schema`]).
    pub fn summary_writer(&self, run: &str, options: WriterOptions) -> Result<TableWriter> {
        self.table_writer(
            schema::SUMMARY,
            run,
            schema::summary_schema(),
            schema::SUMMARY_UNITS,
            options,
        )
    }

    /// Committed snapshot part files of a run, in write order.
    pub fn snapshot_files(&self, run: &str) -> Result<Vec<PathBuf>> {
        Ok(read::table_files(&self.run_dir(schema::SNAPSHOTS, run))?
            .into_iter()
            .filter(|(_, d)| *d == 0)
            .map(|(p, _)| p)
            .collect())
    }

    /// Hash and count a run's committed snapshots.
    pub fn run_stats(&self, run: &str, with_omega: bool) -> Result<RunStats> {
        hash::snapshot_stats(&self.snapshot_files(run)?, with_omega)
    }

    /// Mark a run complete: hash its committed snapshots and update its catalog entry.
    pub fn complete_run(&self, run: &str) -> Result<RunEntry> {
        let (mut e, s) = self.counted_entry(run)?;
        e.status = RunStatus::Complete;
        e.content_hash = Some(s.content_hash);
        self.put_run(&e)?;
        Ok(e)
    }

    /// A run's entry with the counts and time range of its committed snapshots, and those
    /// snapshots' stats.
    fn counted_entry(&self, run: &str) -> Result<(RunEntry, RunStats)> {
        let mut e = self.run(run)?;
        let s = self.run_stats(run, e.with_omega)?;
        e.n_rows = s.rows;
        e.n_snapshots = s.snapshots;
        e.t_first = s.t_range.map(|r| r.0);
        e.t_last = s.t_range.map(|r| r.1);
        Ok((e, s))
    }

    /// Mark a run failed with `reason` (status `failed`): a simulation that stopped on an
    /// error resuming would repeat. Its committed snapshots are counted (not hashed: they
    /// are not a finished run), and no stage reads them.
    pub fn fail_run(&self, run: &str, reason: &str) -> Result<RunEntry> {
        let (mut e, _) = self.counted_entry(run)?;
        e.status = RunStatus::Failed;
        e.failure = Some(reason.to_string());
        e.content_hash = None;
        self.put_run(&e)?;
        Ok(e)
    }

    /// Write the rows of a stage table for one key, replacing any earlier output for
    /// the same key: `table/<k1>=<v1>/…/<key>.parquet`, written atomically (a reader
    /// sees the old file or the new one, never a mix). Use a key that encodes the
    /// inputs and settings (e.g. a hash of them), and put the settings in the rows.
    pub fn replace_rows(
        &self,
        table: &str,
        partition: &[(&str, &str)],
        key: &str,
        schema: SchemaRef,
        batches: &[RecordBatch],
        units: &[(&str, &str)],
    ) -> Result<PathBuf> {
        check_name("table", table)?;
        check_name("key", key)?;
        let mut dir = self.table_dir(table);
        let mut run = None;
        for (k, v) in partition {
            check_name("partition key", k)?;
            check_name("partition value", v)?;
            if *k == "run" {
                run = Some(*v);
            }
            dir.push(format!("{k}={v}"));
        }
        atomic::create_dir_all_synced(&dir)?;
        let u = schema::units_for(&schema, units);
        let meta = schema::file_metadata(table, run, &u, None);
        let props = writer::writer_properties(&schema, &WriterOptions::default(), &meta)?;
        let final_path = dir.join(format!("{key}.parquet"));
        let mut file = atomic::AtomicFile::create(&final_path)?;
        let temp = file.temp_path().to_path_buf();
        let pw = |e| StoreError::ParquetWrite {
            path: temp.clone(),
            source: e,
        };
        let mut w =
            parquet::arrow::ArrowWriter::try_new(file.take_writer(), schema.clone(), Some(props))
                .map_err(pw)?;
        for b in batches {
            if b.schema().fields() != schema.fields() {
                return Err(StoreError::Schema {
                    table: table.into(),
                    reason: "batch schema differs from the given schema".into(),
                });
            }
            w.write(b).map_err(pw)?;
        }
        let inner = footer::close(w, &temp)?;
        file.commit_with(inner, true)
    }

    /// Make a new run share the committed snapshot and summary files of the complete run
    /// `src` (hard links, or copies where links are not possible), then write `entry`
    /// (the new run's catalog entry: its id, parameter set and SI scales; counts and
    /// content hash as `src`'s). Used when scenes are identical in reduced units. The
    /// catalog entry is written last, so a crash leaves no visible half-linked run, and
    /// linking again completes it.
    pub fn link_run(&self, src: &str, entry: &RunEntry) -> Result<()> {
        let _lock = self.lock_run(&entry.run)?;
        for table in [schema::SNAPSHOTS, schema::SUMMARY] {
            let from = self.run_dir(table, src);
            if !from.exists() {
                continue;
            }
            let to = self.run_dir(table, &entry.run);
            atomic::create_dir_all_synced(&to)?;
            for (f, depth) in read::table_files(&from)? {
                if depth != 0 {
                    continue;
                }
                let Some(name) = f.file_name() else { continue };
                let dst = to.join(name);
                if dst.exists() {
                    continue;
                }
                if std::fs::hard_link(&f, &dst).is_err() {
                    let bytes = std::fs::read(&f).map_err(|e| StoreError::io(&f, e))?;
                    atomic::write_atomic(&dst, &bytes)?;
                }
            }
            atomic::fsync_dir(&to)?;
        }
        self.put_run(entry)
    }

    /// Names of the tables present (plus the built-in ones).
    pub fn tables(&self) -> Vec<String> {
        read::table_names(&self.root)
    }

    /// Lazily scan one table (hive partitions become columns).
    pub fn scan(&self, table: &str) -> Result<Option<LazyFrame>> {
        read::scan_table(&self.table_dir(table), table)
    }

    /// Run polars SQL over every table, registered by name.
    pub fn query(&self, sql: &str) -> Result<DataFrame> {
        read::query(&self.root, sql)
    }
}
