//! # The columnar store
//!
//! An embedded dataset: one root directory of Parquet files, written with the `arrow`
//! and `parquet` crates and read and queried with polars. Nothing needs to be running.
//!
//! ```text
//! STORE/                         --store DIR, else $FROSTBED_STORE, else ./frostbed-data
//!   runs/0-checkpoint.parquet    catalog: the compacted entries, one row per run ([`checkpoint`])
//!   runs/<run>.parquet           catalog: entries written since, one file (one row) per run
//!   snapshots/run=<run>/part-<seq>-<token>.parquet
//!   summary/run=<run>/part-…     per-sample summary of simulated runs
//!   <stage table>/<k>=<v>/<key>.parquet   e.g. profiles/run=<run>/<settings>.parquet
//!   .staging/                    in-flight appends (ignored by every reader)
//!   .locks/<run>.lock            per-run writer locks (ignored by every reader)
//!   .locks/sessions/             processes that may leave temporary files ([`session`])
//!   .index/content/              content-hash index ([`index`])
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
//!   writers of different runs never touch the same path; [`compact`] folds them into the
//!   checkpoint, taking the lock of each run it folds.
//! - **Sizes**: appending a run, and looking up one run or one content hash, cost the same
//!   at any number of runs ([`index`], [`checkpoint`]); reading the whole catalog costs
//!   one columnar file plus at most a few hundred entries ([`compact`]).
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
pub mod checkpoint;
pub mod compact;
pub mod error;
pub mod footer;
pub mod hash;
pub mod index;
pub mod ingest;
pub mod lock;
pub mod read;
pub mod render;
pub mod schema;
pub mod session;
pub mod txn;
pub mod writer;

use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};
use std::time::Duration;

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

/// How long [`Store::put_run`] waits for another writer of the run to release its lock.
pub const PUT_RUN_WAIT: Duration = Duration::from_secs(30);

/// A store rooted at one directory.
#[derive(Debug, Clone)]
pub struct Store {
    root: PathBuf,
    /// The catalog checkpoint last read (shared by clones; see [`checkpoint`]).
    checkpoint: Arc<Mutex<checkpoint::CheckpointCache>>,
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
    /// Recovers interrupted appends and removes abandoned temporary files (searching the
    /// store for them only when a process may have left some, [`session`]).
    pub fn open(root: impl Into<PathBuf>) -> Result<Self> {
        let store = Store {
            root: root.into(),
            checkpoint: Arc::default(),
        };
        let clean = if store.root.is_dir() {
            store.cleanup().3
        } else {
            true
        };
        session::register(&store.root, clean);
        Ok(store)
    }

    /// Roll forward/remove interrupted transactions and remove abandoned temporary
    /// files, searching the whole store for them when [`session::search_due`] says so.
    /// Returns `(transactions rolled forward, staging dirs removed, temp files removed,
    /// whether the store was searched)`.
    pub fn cleanup(&self) -> (usize, usize, usize, bool) {
        let (rolled, removed) = txn::recover(&self.root);
        let (temps, searched) = match session::search_due(&self.root) {
            Some(gone) => {
                let n = atomic::cleanup_stale(&self.root);
                session::swept(&self.root, &gone);
                (n, true)
            }
            None => (0, false),
        };
        (rolled, removed, temps, searched)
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

    /// Every catalog entry, oldest first (compacting the catalog first if it has many
    /// entry files, [`compact`]).
    pub fn runs(&self) -> Result<Vec<RunEntry>> {
        compact::maybe_compact(&self.root, None);
        checkpoint::read_catalog(&self.table_dir(schema::RUNS), &self.checkpoint)
    }

    /// One catalog entry.
    pub fn run(&self, run: &str) -> Result<RunEntry> {
        self.find_run(run)?
            .ok_or_else(|| StoreError::UnknownRun(run.to_string()))
    }

    /// One catalog entry, `None` if the catalog has no such run.
    pub fn find_run(&self, run: &str) -> Result<Option<RunEntry>> {
        catalog::check_run_id(run)?;
        checkpoint::lookup_run(&self.table_dir(schema::RUNS), &self.checkpoint, run)
    }

    /// Write or replace a run's catalog entry (atomically), under the run's writer lock
    /// (waiting up to [`PUT_RUN_WAIT`] for another writer). A caller that holds the lock
    /// uses [`Store::put_run_locked`].
    pub fn put_run(&self, entry: &RunEntry) -> Result<()> {
        let lock = self.lock_run_wait(&entry.run, PUT_RUN_WAIT)?;
        self.put_run_locked(&lock, entry)
    }

    /// Write or replace a run's catalog entry (atomically); `lock` is the run's writer lock.
    pub fn put_run_locked(&self, lock: &RunLock, entry: &RunEntry) -> Result<()> {
        if lock.run() != entry.run {
            return Err(StoreError::Meta(format!(
                "the catalog entry of `{}` is written under the lock of `{}`",
                entry.run,
                lock.run()
            )));
        }
        self.write_entry(entry)
    }

    /// Write an entry (the caller holds its run's lock), then compact if due.
    fn write_entry(&self, entry: &RunEntry) -> Result<()> {
        catalog::write_entry(&self.table_dir(schema::RUNS), entry)?;
        compact::maybe_compact(&self.root, None);
        Ok(())
    }

    /// Fold every catalog entry whose run is not being written into the checkpoint now
    /// ([`compact`]). `Ok(None)` when there is nothing to fold or another process is
    /// compacting.
    pub fn compact(&self) -> Result<Option<compact::Compaction>> {
        compact::compact(&self.root, 1)
    }

    /// The complete run whose snapshots have content hash `hash`, if any: the content-hash
    /// index's candidates ([`index`]), checked against the catalog.
    pub fn find_content(&self, hash: &str) -> Result<Option<RunEntry>> {
        let catalog = || -> Result<Vec<(String, String)>> {
            Ok(self
                .runs()?
                .into_iter()
                .filter_map(|e| e.content_hash.map(|h| (h, e.run)))
                .collect())
        };
        for run in index::candidates(&self.root, hash, &catalog)? {
            if let Some(e) = self.find_run(&run)? {
                if e.status == RunStatus::Complete && e.content_hash.as_deref() == Some(hash) {
                    return Ok(Some(e));
                }
            }
        }
        Ok(None)
    }

    /// Record in the content-hash index that `run` has (or is about to have) content
    /// `hash`: before its catalog entry with that hash is written ([`index`]).
    pub fn index_content(&self, hash: &str, run: &str) -> Result<()> {
        index::add(&self.root, hash, run)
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
        if self.find_run(run)?.is_some() {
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
        let committed = atomic.commit_with(w, false);
        if committed.is_ok() {
            compact::maybe_compact(&self.root, None);
        }
        committed.map(|_| lock).map_err(|err| match err {
            StoreError::Io { source, .. } if source.kind() == std::io::ErrorKind::AlreadyExists => {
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

    /// Mark a run complete: hash its committed snapshots, index the hash ([`index`]) and
    /// update its catalog entry. The caller holds the run's lock.
    pub fn complete_run(&self, run: &str) -> Result<RunEntry> {
        let (mut e, s) = self.counted_entry(run)?;
        e.status = RunStatus::Complete;
        self.index_content(&s.content_hash, run)?;
        e.content_hash = Some(s.content_hash);
        self.write_entry(&e)?;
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
    /// are not a finished run), and no stage reads them. The caller holds the run's lock.
    pub fn fail_run(&self, run: &str, reason: &str) -> Result<RunEntry> {
        let (mut e, _) = self.counted_entry(run)?;
        e.status = RunStatus::Failed;
        e.failure = Some(reason.to_string());
        e.content_hash = None;
        self.write_entry(&e)?;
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
        let lock = self.lock_run(&entry.run)?;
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
        if let Some(h) = &entry.content_hash {
            self.index_content(h, &entry.run)?;
        }
        self.put_run_locked(&lock, entry)
    }

    /// Names of the tables present (plus the built-in ones).
    pub fn tables(&self) -> Vec<String> {
        read::table_names(&self.root)
    }

    /// Lazily scan one table (hive partitions become columns; `runs` is the catalog,
    /// [`checkpoint`]).
    pub fn scan(&self, table: &str) -> Result<Option<LazyFrame>> {
        if table == schema::RUNS {
            return read::catalog_frame(&self.table_dir(table)).map(Some);
        }
        read::scan_table(&self.table_dir(table), table)
    }

    /// Run polars SQL over the tables it names, each registered by its name.
    pub fn query(&self, sql: &str) -> Result<DataFrame> {
        read::query(&self.root, sql, &|t| self.scan(t))
    }
}
