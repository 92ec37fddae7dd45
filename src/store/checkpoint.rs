//! # The catalog: a compacted checkpoint plus the entries written since
//!
//! The `runs` catalog is kept the way Delta Lake keeps its log (\[1\]): a checkpoint (one
//! Parquet file holding every compacted entry) plus the per-run entries written since
//! it, which [`super::compact`] folds into a new checkpoint from time to time.
//!
//! ```text
//! runs/0-checkpoint.parquet   compacted entries: one row per run, sorted by run id,
//!                             the full entry as JSON in column `entry_json`
//! runs/<run>.parquet          entries written since (one row each, as before compaction)
//! ```
//!
//! **The rule:** a run's own file `runs/<run>.parquet` supersedes its row in the
//! checkpoint. The checkpoint's name starts with a digit, so it is never a run's
//! file (run ids start with a letter), and no dot or underscore hides it from Parquet
//! clients.
//!
//! **Reading** ([`read_catalog`], [`lookup_run`]): the entry files are listed (and read)
//! *before* the checkpoint is opened. A compaction replaces the checkpoint atomically
//! (rename) before it removes the entries it folded, so whatever the reader meets — a
//! compaction not started, half done or finished — the checkpoint it opens holds every
//! entry that vanished since its listing, with the same content, and the answer is the
//! same. A store written before checkpoints existed is a catalog without a checkpoint
//! and reads as such; its first compaction upgrades it.
//!
//! **Lookups of one run** cost the same at any catalog size: the entry file, else the
//! `run` column of the checkpoint's row groups (1024 rows) whose min/max statistics of
//! `run` cover the id, then that one row's entry.
//! The decoded checkpoint and its footer are cached per [`Store`](super::Store) for as
//! long as the file is the same (device, inode, length and modification time).
//!
//! \[1\] Delta Lake transaction protocol, "Checkpoints",
//! <https://github.com/delta-io/delta/blob/master/PROTOCOL.md#checkpoints>

use std::collections::BTreeMap;
use std::fs::File;
use std::os::unix::fs::MetadataExt;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

use arrow::array::{Array, ArrayRef, RecordBatch, StringArray};
use arrow::datatypes::{DataType, Field, Schema, SchemaRef};
use parquet::arrow::arrow_reader::{
    ArrowReaderMetadata, ArrowReaderOptions, ParquetRecordBatchReaderBuilder, RowSelection,
    RowSelector,
};
use parquet::arrow::{ArrowWriter, ProjectionMask};
use parquet::file::properties::EnabledStatistics;
use parquet::schema::types::ColumnPath;

use super::atomic::AtomicFile;
use super::catalog::{entries_batch, entry_path, read_entry, runs_schema, RunEntry, RUNS_UNITS};
use super::error::{Result, StoreError};
use super::schema::{file_metadata, units_for, RUNS};
use super::writer::{writer_properties, WriterOptions};

/// File name of the checkpoint in `runs/`.
pub const CHECKPOINT_FILE: &str = "0-checkpoint.parquet";
/// Column of the checkpoint holding each full entry as JSON (as the `frostbed.entry`
/// metadata of a run's own file).
pub const ENTRY_JSON: &str = "entry_json";
/// Metadata key marking a checkpoint file; its value is the checkpoint format version.
pub const CHECKPOINT_KEY: &str = "frostbed.checkpoint";
/// Rows per row group of the checkpoint: a lookup of one run reads one row group.
pub const ROW_GROUP_ROWS: usize = 1024;

/// Path of the checkpoint in `runs_dir`.
pub fn checkpoint_path(runs_dir: &Path) -> PathBuf {
    runs_dir.join(CHECKPOINT_FILE)
}

/// Schema of the checkpoint: the `runs` columns plus [`ENTRY_JSON`].
pub fn checkpoint_schema() -> SchemaRef {
    let mut fields: Vec<Field> = runs_schema()
        .fields()
        .iter()
        .map(|f| f.as_ref().clone())
        .collect();
    fields.push(Field::new(ENTRY_JSON, DataType::Utf8, false));
    Arc::new(Schema::new(fields))
}

/// Identity of a file version: a replaced checkpoint has another inode (or length or time).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FileIdent {
    dev: u64,
    ino: u64,
    len: u64,
    mtime_ns: i128,
}

impl FileIdent {
    fn of(file: &File, path: &Path) -> Result<Self> {
        let m = file.metadata().map_err(|e| StoreError::io(path, e))?;
        Ok(FileIdent {
            dev: m.dev(),
            ino: m.ino(),
            len: m.len(),
            mtime_ns: i128::from(m.mtime()) * 1_000_000_000 + i128::from(m.mtime_nsec()),
        })
    }
}

/// What a [`Store`](super::Store) keeps of the checkpoint it read last.
#[derive(Debug, Default)]
pub struct CheckpointCache {
    ident: Option<FileIdent>,
    /// The footer, for lookups of one run.
    meta: Option<ArrowReaderMetadata>,
    /// Every entry, sorted by run id, once read whole.
    entries: Option<Arc<Vec<RunEntry>>>,
}

/// Whether an error is "the file is gone" (an entry folded by a compaction meanwhile).
pub fn is_not_found(e: &StoreError) -> bool {
    matches!(e, StoreError::Io { source, .. } if source.kind() == std::io::ErrorKind::NotFound)
}

/// The entry files of `runs_dir`: `(run, path)`, sorted by run (the checkpoint and
/// hidden or temporary files excluded).
pub fn entry_files(runs_dir: &Path) -> Result<Vec<(String, PathBuf)>> {
    let rd = match std::fs::read_dir(runs_dir) {
        Ok(rd) => rd,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Vec::new()),
        Err(e) => return Err(StoreError::io(runs_dir, e)),
    };
    let mut out = Vec::new();
    for e in rd {
        let e = e.map_err(|e| StoreError::io(runs_dir, e))?;
        let name = e.file_name().to_string_lossy().into_owned();
        if name.starts_with('.') || name == CHECKPOINT_FILE {
            continue;
        }
        if let Some(run) = name.strip_suffix(".parquet") {
            out.push((run.to_string(), e.path()));
        }
    }
    out.sort();
    Ok(out)
}

fn open_checkpoint(runs_dir: &Path) -> Result<Option<(File, PathBuf, FileIdent)>> {
    let path = checkpoint_path(runs_dir);
    match File::open(&path) {
        Ok(f) => {
            let id = FileIdent::of(&f, &path)?;
            Ok(Some((f, path, id)))
        }
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
        Err(e) => Err(StoreError::io(&path, e)),
    }
}

fn read_err(path: &Path) -> impl Fn(parquet::errors::ParquetError) -> StoreError + '_ {
    move |source| StoreError::ParquetRead {
        path: path.to_path_buf(),
        source,
    }
}

fn parse_entry(json: &str, path: &Path) -> Result<RunEntry> {
    serde_json::from_str(json).map_err(|e| StoreError::Schema {
        table: RUNS.into(),
        reason: format!("{}: column `{ENTRY_JSON}`: {e}", path.display()),
    })
}

/// The entries of the checkpoint rows in `batches` whose run passes `keep`.
fn entries_of(
    batches: impl Iterator<Item = std::result::Result<RecordBatch, arrow::error::ArrowError>>,
    path: &Path,
    keep: &dyn Fn(&str) -> bool,
) -> Result<Vec<RunEntry>> {
    let mut out = Vec::new();
    for b in batches {
        let b = b?;
        let (Some(run), Some(json)) = (
            string_column(&b, "run", path)?,
            string_column(&b, ENTRY_JSON, path)?,
        ) else {
            return Err(StoreError::Schema {
                table: RUNS.into(),
                reason: format!(
                    "{}: a checkpoint needs columns `run` and `{ENTRY_JSON}`",
                    path.display()
                ),
            });
        };
        for k in 0..b.num_rows() {
            if keep(run.value(k)) {
                out.push(parse_entry(json.value(k), path)?);
            }
        }
    }
    Ok(out)
}

fn string_column<'a>(
    b: &'a RecordBatch,
    name: &str,
    path: &Path,
) -> Result<Option<&'a StringArray>> {
    let Some(col) = b.column_by_name(name) else {
        return Ok(None);
    };
    match col.as_any().downcast_ref::<StringArray>() {
        Some(s) if s.null_count() == 0 => Ok(Some(s)),
        _ => Err(StoreError::Schema {
            table: RUNS.into(),
            reason: format!(
                "{}: checkpoint column `{name}` is not a string column without nulls",
                path.display()
            ),
        }),
    }
}

fn projection(meta: &ArrowReaderMetadata, names: &[&str]) -> ProjectionMask {
    ProjectionMask::columns(
        meta.metadata().file_metadata().schema_descr(),
        names.iter().copied(),
    )
}

/// Every entry of the checkpoint (sorted by run id), from the cache when the file is
/// the one read last. Empty when there is no checkpoint.
pub fn checkpoint_entries(
    runs_dir: &Path,
    cache: &Mutex<CheckpointCache>,
) -> Result<Arc<Vec<RunEntry>>> {
    let Some((file, path, id)) = open_checkpoint(runs_dir)? else {
        return Ok(Arc::new(Vec::new()));
    };
    let mut c = cache.lock().unwrap_or_else(|p| p.into_inner());
    if c.ident == Some(id) {
        if let Some(e) = &c.entries {
            return Ok(e.clone());
        }
    }
    let meta =
        ArrowReaderMetadata::load(&file, ArrowReaderOptions::new()).map_err(read_err(&path))?;
    let mask = projection(&meta, &["run", ENTRY_JSON]);
    let reader = ParquetRecordBatchReaderBuilder::new_with_metadata(file, meta.clone())
        .with_projection(mask)
        .with_batch_size(ROW_GROUP_ROWS)
        .build()
        .map_err(read_err(&path))?;
    let entries = Arc::new(entries_of(reader, &path, &|_| true)?);
    *c = CheckpointCache {
        ident: Some(id),
        meta: Some(meta),
        entries: Some(entries.clone()),
    };
    Ok(entries)
}

/// Run `run`'s row of the checkpoint, reading only the row groups whose statistics of
/// `run` cover it.
pub fn checkpoint_lookup(
    runs_dir: &Path,
    cache: &Mutex<CheckpointCache>,
    run: &str,
) -> Result<Option<RunEntry>> {
    let Some((file, path, id)) = open_checkpoint(runs_dir)? else {
        return Ok(None);
    };
    let mut c = cache.lock().unwrap_or_else(|p| p.into_inner());
    if c.ident != Some(id) {
        *c = CheckpointCache {
            ident: Some(id),
            ..Default::default()
        };
    }
    if let Some(all) = &c.entries {
        return Ok(all
            .binary_search_by(|e| e.run.as_str().cmp(run))
            .ok()
            .map(|k| all[k].clone()));
    }
    let meta = match &c.meta {
        Some(m) => m.clone(),
        None => {
            let m = ArrowReaderMetadata::load(&file, ArrowReaderOptions::new())
                .map_err(read_err(&path))?;
            c.meta = Some(m.clone());
            m
        }
    };
    drop(c);
    let groups = covering_row_groups(&meta, run);
    if groups.is_empty() {
        return Ok(None);
    }
    // The `run` column alone first: a run that is not in the checkpoint (the lookup of
    // every new run) decodes no entry.
    let ids = ParquetRecordBatchReaderBuilder::new_with_metadata(
        file.try_clone().map_err(|e| StoreError::io(&path, e))?,
        meta.clone(),
    )
    .with_row_groups(groups.clone())
    .with_projection(projection(&meta, &["run"]))
    .with_batch_size(ROW_GROUP_ROWS)
    .build()
    .map_err(read_err(&path))?;
    let mut at = None;
    let mut offset = 0;
    for b in ids {
        let b = b?;
        let Some(runs) = string_column(&b, "run", &path)? else {
            break;
        };
        if let Some(k) = (0..b.num_rows()).find(|&k| runs.value(k) == run) {
            at = Some(offset + k);
            break;
        }
        offset += b.num_rows();
    }
    let Some(at) = at else {
        return Ok(None);
    };
    let row = RowSelection::from(vec![RowSelector::skip(at), RowSelector::select(1)]);
    let reader = ParquetRecordBatchReaderBuilder::new_with_metadata(file, meta.clone())
        .with_row_groups(groups)
        .with_projection(projection(&meta, &["run", ENTRY_JSON]))
        .with_row_selection(row)
        .build()
        .map_err(read_err(&path))?;
    Ok(entries_of(reader, &path, &|r| r == run)?.pop())
}

/// Row groups whose min/max of column `run` may hold `run` (all of them without statistics).
fn covering_row_groups(meta: &ArrowReaderMetadata, run: &str) -> Vec<usize> {
    let md = meta.metadata();
    let Some(col) = md
        .file_metadata()
        .schema_descr()
        .columns()
        .iter()
        .position(|c| c.name() == "run")
    else {
        return (0..md.num_row_groups()).collect();
    };
    let key = run.as_bytes();
    (0..md.num_row_groups())
        .filter(|&g| {
            let Some(st) = md.row_group(g).column(col).statistics() else {
                return true;
            };
            // Truncated statistics stay bounds: a shortened min is a prefix (<=), a
            // shortened max is rounded up (>=).
            st.min_bytes_opt().is_none_or(|lo| lo <= key)
                && st.max_bytes_opt().is_none_or(|hi| key <= hi)
        })
        .collect()
}

/// One run's entry: its own file, else its checkpoint row (see the module docs for why the
/// file is read first). `Ok(None)` if the catalog has no such run.
pub fn lookup_run(
    runs_dir: &Path,
    cache: &Mutex<CheckpointCache>,
    run: &str,
) -> Result<Option<RunEntry>> {
    match read_entry(&entry_path(runs_dir, run)) {
        Ok(e) => Ok(Some(e)),
        Err(e) if is_not_found(&e) => checkpoint_lookup(runs_dir, cache, run),
        Err(e) => Err(e),
    }
}

/// The entries of the entry files (not the checkpoint), keyed by run. Files removed by a
/// compaction between the listing and their reading are skipped: a checkpoint opened
/// after this call holds them.
pub fn read_entry_files(runs_dir: &Path) -> Result<BTreeMap<String, RunEntry>> {
    let mut own = BTreeMap::new();
    for (run, path) in entry_files(runs_dir)? {
        match read_entry(&path) {
            Ok(e) => {
                own.insert(run, e);
            }
            Err(e) if is_not_found(&e) => {}
            Err(e) => return Err(e),
        }
    }
    Ok(own)
}

/// Every catalog entry: the entry files (read first), then the checkpoint's rows of the
/// other runs; sorted by creation time, then id.
pub fn read_catalog(runs_dir: &Path, cache: &Mutex<CheckpointCache>) -> Result<Vec<RunEntry>> {
    let own = read_entry_files(runs_dir)?;
    let ck = checkpoint_entries(runs_dir, cache)?;
    let older: Vec<RunEntry> = ck
        .iter()
        .filter(|e| !own.contains_key(&e.run))
        .cloned()
        .collect();
    let mut out: Vec<RunEntry> = own.into_values().chain(older).collect();
    out.sort_by(|a, b| (a.created_unix_ms, &a.run).cmp(&(b.created_unix_ms, &b.run)));
    Ok(out)
}

/// The checkpoint rows of `entries` (schema [`checkpoint_schema`]), in the given order.
pub fn checkpoint_batch(entries: &[RunEntry]) -> Result<RecordBatch> {
    let base = entries_batch(entries)?;
    let json: Vec<String> = entries
        .iter()
        .map(|e| serde_json::to_string(e).map_err(|err| StoreError::Meta(err.to_string())))
        .collect::<Result<_>>()?;
    let mut cols: Vec<ArrayRef> = base.columns().to_vec();
    cols.push(Arc::new(StringArray::from(json)));
    Ok(RecordBatch::try_new(checkpoint_schema(), cols)?)
}

/// Call `f` with every row of the checkpoint, in order, as batches of
/// [`checkpoint_schema`] (nothing without a checkpoint). A checkpoint written with other
/// columns (by another build) is rebuilt from its `entry_json`.
pub fn for_each_checkpoint_batch(
    runs_dir: &Path,
    f: &mut dyn FnMut(RecordBatch) -> Result<()>,
) -> Result<()> {
    let Some((file, path, _)) = open_checkpoint(runs_dir)? else {
        return Ok(());
    };
    let reader = ParquetRecordBatchReaderBuilder::try_new(file)
        .map_err(read_err(&path))?
        .with_batch_size(8 * ROW_GROUP_ROWS)
        .build()
        .map_err(read_err(&path))?;
    let schema = checkpoint_schema();
    for b in reader {
        let b = b?;
        if b.schema().fields() == schema.fields() {
            f(b)?;
        } else {
            let es = entries_of(std::iter::once(Ok(b)), &path, &|_| true)?;
            f(checkpoint_batch(&es)?)?;
        }
    }
    Ok(())
}

/// A new checkpoint being written: rows in run-id order, in row groups of
/// [`ROW_GROUP_ROWS`]; it replaces the old one atomically on [`CheckpointWriter::commit`].
pub struct CheckpointWriter {
    atomic: AtomicFile,
    temp: PathBuf,
    writer: ArrowWriter<std::io::BufWriter<File>>,
    rows: usize,
}

impl std::fmt::Debug for CheckpointWriter {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("CheckpointWriter")
            .field("temp", &self.temp)
            .field("rows", &self.rows)
            .finish()
    }
}

impl CheckpointWriter {
    /// Start the next checkpoint of `runs_dir` (under a temporary name).
    pub fn new(runs_dir: &Path) -> Result<Self> {
        super::atomic::create_dir_all_synced(runs_dir)?;
        let schema = checkpoint_schema();
        let units = units_for(&schema, RUNS_UNITS);
        let mut meta = file_metadata(RUNS, None, &units, None);
        meta.push((CHECKPOINT_KEY.to_string(), "1".to_string()));
        let options = WriterOptions {
            row_group_rows: ROW_GROUP_ROWS,
            ..WriterOptions::default()
        };
        // Statistics of `run` only: they are what lookups use, and the footer stays small.
        let props = writer_properties(&schema, &options, &meta)?
            .into_builder()
            .set_statistics_enabled(EnabledStatistics::None)
            .set_column_statistics_enabled(ColumnPath::from("run"), EnabledStatistics::Chunk)
            .build();
        let mut atomic = AtomicFile::create(&checkpoint_path(runs_dir))?;
        let temp = atomic.temp_path().to_path_buf();
        let writer =
            ArrowWriter::try_new(atomic.take_writer(), schema, Some(props)).map_err(|e| {
                StoreError::ParquetWrite {
                    path: temp.clone(),
                    source: e,
                }
            })?;
        Ok(CheckpointWriter {
            atomic,
            temp,
            writer,
            rows: 0,
        })
    }

    /// Append rows (schema [`checkpoint_schema`]; after every row written so far in run-id
    /// order).
    pub fn write(&mut self, batch: &RecordBatch) -> Result<()> {
        self.rows += batch.num_rows();
        self.writer
            .write(batch)
            .map_err(|e| StoreError::ParquetWrite {
                path: self.temp.clone(),
                source: e,
            })
    }

    /// Rows written.
    pub fn rows(&self) -> usize {
        self.rows
    }

    /// Finish the file, call `pause` (a test hook: the file is complete under its
    /// temporary name), then rename it over the checkpoint and fsync the directory.
    pub fn commit(self, pause: &dyn Fn()) -> Result<PathBuf> {
        let inner = super::footer::close(self.writer, &self.temp)?;
        pause();
        self.atomic.commit_with(inner, true)
    }
}
