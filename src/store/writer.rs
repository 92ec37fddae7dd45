//! # Streaming Parquet writers
//!
//! [`TableWriter`] streams Arrow [`RecordBatch`]es of one schema into a directory
//! (usually one hive partition such as `snapshots/run=<id>/`) as a sequence of part files
//! `part-<seq>-<token>.parquet`. Each file is built under a temporary name
//! ([`super::atomic`]) and becomes visible, complete, on [`TableWriter::commit`] or when
//! it reaches [`WriterOptions::rows_per_file`]. A killed writer loses only the rows of
//! its uncommitted file; committed files are never rewritten.
//!
//! Design trade-offs:
//! - zstd (level 1 by default) on every column: fast, and float data still compresses;
//! - floats are `PLAIN`: measured here, `BYTE_STREAM_SPLIT` saved 7% of disk but cost
//!   ~30% of write and read throughput; integer ids use `DELTA_BINARY_PACKED` (ids
//!   repeat in order, so deltas are tiny);
//!   `t`, constant over a snapshot, is dictionary-encoded;
//! - row groups of [`WriterOptions::row_group_rows`] rows (default 262 144): big enough
//!   for fast scans, small enough that peak memory is a few tens of MB whatever the run
//!   length — memory is bounded by one row group, not by the run;
//! - chunk-level statistics only (min/max per row group, used for predicate pushdown on `t`).
//!
//! [`SnapshotWriter`] adds a row/snapshot-oriented front end for the `snapshots` table.
//!
//! Test hooks (used by the crash tests; no other effect):
//! - `FROSTBED_TEST_ROW_GROUP_DELAY_MS=N`: writers sleep N ms after each row group, so
//!   a test can SIGKILL a process in the middle of a write;
//! - `FROSTBED_TEST_ROW_GROUP_ROWS=N`: [`WriterOptions::from_env`] (used by `append`)
//!   uses row groups of N rows, so a small file still has many row groups.

use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use arrow::array::{ArrayRef, Float64Array, Int64Array, RecordBatch};
use arrow::datatypes::{DataType, SchemaRef};
use parquet::arrow::ArrowWriter;
use parquet::basic::{Compression, Encoding, ZstdLevel};
use parquet::file::metadata::KeyValue;
use parquet::file::properties::{EnabledStatistics, WriterProperties};
use parquet::schema::types::ColumnPath;

use super::atomic::{create_dir_all_synced, unique_token, AtomicFile};
use super::error::{Result, StoreError};
use super::schema::snapshot_schema;

/// Tuning of a [`TableWriter`].
#[derive(Debug, Clone)]
pub struct WriterOptions {
    /// Rows per Parquet row group (default 262 144). Bounds the writer's memory.
    pub row_group_rows: usize,
    /// Rows per part file before it is committed automatically (default 16 Mi rows).
    pub rows_per_file: usize,
    /// zstd level, 1..=22 (default 1).
    pub zstd_level: i32,
}

impl Default for WriterOptions {
    fn default() -> Self {
        WriterOptions {
            row_group_rows: 262_144,
            rows_per_file: 16 * 1024 * 1024,
            zstd_level: 1,
        }
    }
}

impl WriterOptions {
    /// The defaults, with `row_group_rows` overridden by `FROSTBED_TEST_ROW_GROUP_ROWS`.
    pub fn from_env() -> Self {
        let mut o = WriterOptions::default();
        if let Some(n) = std::env::var("FROSTBED_TEST_ROW_GROUP_ROWS")
            .ok()
            .and_then(|s| s.parse::<usize>().ok())
        {
            o.row_group_rows = n.max(1);
        }
        o
    }
}

/// Writer properties for a schema: see the module docs for the choices.
pub fn writer_properties(
    schema: &SchemaRef,
    options: &WriterOptions,
    metadata: &[(String, String)],
) -> Result<WriterProperties> {
    let level = ZstdLevel::try_new(options.zstd_level).map_err(|e| StoreError::Schema {
        table: String::new(),
        reason: format!("zstd level {}: {e}", options.zstd_level),
    })?;
    let mut b = WriterProperties::builder()
        .set_compression(Compression::ZSTD(level))
        .set_dictionary_enabled(false)
        .set_statistics_enabled(EnabledStatistics::Chunk)
        .set_max_row_group_row_count(Some(options.row_group_rows.max(1)))
        .set_created_by(format!("frostbed {}", super::schema::FROSTBED_VERSION))
        .set_key_value_metadata(Some(
            metadata
                .iter()
                .map(|(k, v)| KeyValue::new(k.clone(), v.clone()))
                .collect(),
        ));
    for f in schema.fields() {
        let path = ColumnPath::from(f.name().as_str());
        b = match (f.name().as_str(), f.data_type()) {
            ("t", _) => b.set_column_dictionary_enabled(path, true),
            (_, DataType::Float64) => b.set_column_encoding(path, Encoding::PLAIN),
            (_, DataType::Int64) => b.set_column_encoding(path, Encoding::DELTA_BINARY_PACKED),
            _ => b.set_column_dictionary_enabled(path, true),
        };
    }
    Ok(b.build())
}

fn slow_hook() -> Option<std::time::Duration> {
    std::env::var("FROSTBED_TEST_ROW_GROUP_DELAY_MS")
        .ok()
        .and_then(|s| s.parse::<u64>().ok())
        .map(std::time::Duration::from_millis)
}

struct OpenFile {
    atomic: AtomicFile,
    writer: ArrowWriter<BufWriter<File>>,
    rows: usize,
}

/// Streams record batches of one schema into part files in one directory.
pub struct TableWriter {
    dir: PathBuf,
    table: String,
    schema: SchemaRef,
    props: WriterProperties,
    options: WriterOptions,
    token: String,
    seq: u64,
    open: Option<OpenFile>,
    committed_rows: u64,
    committed_files: Vec<PathBuf>,
    delay: Option<std::time::Duration>,
}

impl std::fmt::Debug for TableWriter {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("TableWriter")
            .field("dir", &self.dir)
            .field("table", &self.table)
            .field("committed_rows", &self.committed_rows)
            .finish()
    }
}

impl TableWriter {
    /// A writer into `dir` (created if needed) for `table` rows of `schema`, with the
    /// key-value `metadata` in every file.
    pub fn new(
        dir: &Path,
        table: &str,
        schema: SchemaRef,
        metadata: &[(String, String)],
        options: WriterOptions,
    ) -> Result<Self> {
        create_dir_all_synced(dir)?;
        let props = writer_properties(&schema, &options, metadata)?;
        // Continue the sequence after existing part files (e.g. a resumed run).
        let seq = std::fs::read_dir(dir)
            .map_err(|e| StoreError::io(dir, e))?
            .flatten()
            .filter_map(|e| {
                let n = e.file_name().to_string_lossy().into_owned();
                n.strip_prefix("part-")
                    .and_then(|r| r.split('-').next().and_then(|s| s.parse::<u64>().ok()))
            })
            .max()
            .map_or(0, |m| m + 1);
        Ok(TableWriter {
            dir: dir.to_path_buf(),
            table: table.to_string(),
            schema,
            props,
            options,
            token: unique_token(),
            seq,
            open: None,
            committed_rows: 0,
            committed_files: Vec::new(),
            delay: slow_hook(),
        })
    }

    /// The schema batches must have.
    pub fn schema(&self) -> &SchemaRef {
        &self.schema
    }

    /// Rows made visible so far by this writer.
    pub fn committed_rows(&self) -> u64 {
        self.committed_rows
    }

    /// Files made visible so far by this writer.
    pub fn committed_files(&self) -> &[PathBuf] {
        &self.committed_files
    }

    fn open_file(&mut self) -> Result<&mut OpenFile> {
        if self.open.is_none() {
            let name = format!("part-{:06}-{}.parquet", self.seq, self.token);
            self.seq += 1;
            let mut atomic = AtomicFile::create(&self.dir.join(name))?;
            let w = atomic.take_writer();
            let writer = ArrowWriter::try_new(w, self.schema.clone(), Some(self.props.clone()))
                .map_err(|e| StoreError::ParquetWrite {
                    path: atomic.temp_path().to_path_buf(),
                    source: e,
                })?;
            self.open = Some(OpenFile {
                atomic,
                writer,
                rows: 0,
            });
        }
        Ok(self.open.as_mut().expect("just opened"))
    }

    /// Append one batch. It must have exactly the writer's schema.
    pub fn write(&mut self, batch: &RecordBatch) -> Result<()> {
        if batch.schema().fields() != self.schema.fields() {
            return Err(StoreError::Schema {
                table: self.table.clone(),
                reason: format!(
                    "batch schema {:?} differs from table schema {:?}",
                    batch.schema().fields(),
                    self.schema.fields()
                ),
            });
        }
        let group = self.options.row_group_rows.max(1);
        let per_file = self.options.rows_per_file.max(group);
        let delay = self.delay;
        let mut offset = 0;
        while offset < batch.num_rows() {
            let f = self.open_file()?;
            let room = per_file - f.rows;
            let take = room.min(batch.num_rows() - offset);
            let slice = batch.slice(offset, take);
            let before = f.writer.flushed_row_groups().len();
            f.writer
                .write(&slice)
                .map_err(|e| StoreError::ParquetWrite {
                    path: f.atomic.temp_path().to_path_buf(),
                    source: e,
                })?;
            f.rows += take;
            offset += take;
            let flushed = f.writer.flushed_row_groups().len() > before;
            let full = f.rows >= per_file;
            if flushed {
                if let Some(d) = delay {
                    std::thread::sleep(d);
                }
            }
            if full {
                self.commit()?;
            }
        }
        Ok(())
    }

    /// Close the current part file (if any) and make it visible. Returns the total rows
    /// committed by this writer. Rows written before a successful `commit` survive a crash.
    pub fn commit(&mut self) -> Result<u64> {
        let Some(f) = self.open.take() else {
            return Ok(self.committed_rows);
        };
        let temp = f.atomic.temp_path().to_path_buf();
        let w = super::footer::close(f.writer, &temp)?;
        let path = f.atomic.commit_with(w, true)?;
        self.committed_rows += f.rows as u64;
        self.committed_files.push(path);
        Ok(self.committed_rows)
    }

    /// Commit and return the files written.
    pub fn finish(mut self) -> Result<Vec<PathBuf>> {
        self.commit()?;
        Ok(std::mem::take(&mut self.committed_files))
    }
}

/// Streams snapshot rows (`t, id, x, z, vx, vz [, omega]`, reduced units, see
/// [`super::schema::snapshot_schema`]) into a run's partition, buffering at most one
/// row group.
#[derive(Debug)]
pub struct SnapshotWriter {
    inner: TableWriter,
    with_omega: bool,
    cap: usize,
    t: Vec<f64>,
    id: Vec<i64>,
    x: Vec<f64>,
    z: Vec<f64>,
    vx: Vec<f64>,
    vz: Vec<f64>,
    omega: Vec<f64>,
    rows: u64,
    snapshots: u64,
}

impl SnapshotWriter {
    /// Wrap a [`TableWriter`] whose schema is the snapshot schema.
    pub fn new(inner: TableWriter, with_omega: bool) -> Result<Self> {
        if inner.schema().fields() != snapshot_schema(with_omega).fields() {
            return Err(StoreError::Schema {
                table: "snapshots".into(),
                reason: "writer schema is not the snapshot schema".into(),
            });
        }
        let cap = inner.options.row_group_rows.max(1);
        Ok(SnapshotWriter {
            inner,
            with_omega,
            cap,
            t: Vec::with_capacity(cap),
            id: Vec::with_capacity(cap),
            x: Vec::with_capacity(cap),
            z: Vec::with_capacity(cap),
            vx: Vec::with_capacity(cap),
            vz: Vec::with_capacity(cap),
            omega: Vec::with_capacity(if with_omega { cap } else { 0 }),
            rows: 0,
            snapshots: 0,
        })
    }

    /// Whether rows carry `omega`.
    pub fn with_omega(&self) -> bool {
        self.with_omega
    }

    /// Rows pushed so far (committed or not).
    pub fn rows(&self) -> u64 {
        self.rows
    }

    /// Snapshots pushed so far.
    pub fn snapshots(&self) -> u64 {
        self.snapshots
    }

    /// Push one particle row (reduced units). `omega` is ignored for smooth disks.
    #[allow(clippy::too_many_arguments)] // one argument per column, in schema order
    #[inline]
    pub fn push_row(
        &mut self,
        t: f64,
        id: i64,
        x: f64,
        z: f64,
        vx: f64,
        vz: f64,
        omega: f64,
    ) -> Result<()> {
        self.t.push(t);
        self.id.push(id);
        self.x.push(x);
        self.z.push(z);
        self.vx.push(vx);
        self.vz.push(vz);
        if self.with_omega {
            self.omega.push(omega);
        }
        self.rows += 1;
        if self.t.len() >= self.cap {
            self.flush_buffer()?;
        }
        Ok(())
    }

    /// Push a whole snapshot at time `t` (all slices of equal length).
    #[allow(clippy::too_many_arguments)] // one argument per column, in schema order
    pub fn push_snapshot(
        &mut self,
        t: f64,
        id: &[i64],
        x: &[f64],
        z: &[f64],
        vx: &[f64],
        vz: &[f64],
        omega: Option<&[f64]>,
    ) -> Result<()> {
        let n = id.len();
        if [x.len(), z.len(), vx.len(), vz.len()]
            .iter()
            .any(|&l| l != n)
            || omega.is_some_and(|o| o.len() != n)
            || (self.with_omega && omega.is_none())
        {
            return Err(StoreError::Schema {
                table: "snapshots".into(),
                reason: "snapshot columns have different lengths or omega is missing".into(),
            });
        }
        let mut i = 0;
        while i < n {
            let take = (self.cap - self.t.len()).min(n - i);
            let r = i..i + take;
            self.t.extend(std::iter::repeat_n(t, take));
            self.id.extend_from_slice(&id[r.clone()]);
            self.x.extend_from_slice(&x[r.clone()]);
            self.z.extend_from_slice(&z[r.clone()]);
            self.vx.extend_from_slice(&vx[r.clone()]);
            self.vz.extend_from_slice(&vz[r.clone()]);
            if self.with_omega {
                if let Some(o) = omega {
                    self.omega.extend_from_slice(&o[r]);
                }
            }
            i += take;
            if self.t.len() >= self.cap {
                self.flush_buffer()?;
            }
        }
        self.rows += n as u64;
        self.snapshots += 1;
        Ok(())
    }

    fn flush_buffer(&mut self) -> Result<()> {
        if self.t.is_empty() {
            return Ok(());
        }
        let take = |v: &mut Vec<f64>, cap| std::mem::replace(v, Vec::with_capacity(cap));
        let cap = self.cap;
        let mut cols: Vec<ArrayRef> = vec![
            Arc::new(Float64Array::from(take(&mut self.t, cap))),
            Arc::new(Int64Array::from(std::mem::replace(
                &mut self.id,
                Vec::with_capacity(cap),
            ))),
            Arc::new(Float64Array::from(take(&mut self.x, cap))),
            Arc::new(Float64Array::from(take(&mut self.z, cap))),
            Arc::new(Float64Array::from(take(&mut self.vx, cap))),
            Arc::new(Float64Array::from(take(&mut self.vz, cap))),
        ];
        if self.with_omega {
            cols.push(Arc::new(Float64Array::from(take(&mut self.omega, cap))));
        }
        let batch = RecordBatch::try_new(self.inner.schema().clone(), cols)?;
        self.inner.write(&batch)
    }

    /// Make every row pushed so far visible (flushes the buffer and closes the part
    /// file). Returns the rows committed. Call it before a checkpoint.
    pub fn commit(&mut self) -> Result<u64> {
        self.flush_buffer()?;
        self.inner.commit()
    }

    /// Commit and return the files written.
    pub fn finish(mut self) -> Result<Vec<PathBuf>> {
        self.flush_buffer()?;
        self.inner.finish()
    }
}
