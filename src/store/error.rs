//! # Store errors
//!
//! One error type for the whole store. Ingest errors carry the file, the place in it
//! (row, line or snapshot), the field and the reason, so that a user can fix the input.

use std::path::PathBuf;

/// Where in an input file a problem was found.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Location {
    /// The whole file.
    File,
    /// A 1-based data row (CSV: header excluded; Parquet: row index + 1).
    Row(u64),
    /// A 1-based line of a text file.
    Line(u64),
    /// A 1-based snapshot (one time step), with the 1-based row inside it when known.
    Snapshot { index: u64, row: Option<u64> },
    /// A 1-based snapshot of a text dump, with the 1-based line.
    SnapshotLine { index: u64, line: u64 },
}

impl std::fmt::Display for Location {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Location::File => write!(f, "file"),
            Location::Row(r) => write!(f, "row {r}"),
            Location::Line(l) => write!(f, "line {l}"),
            Location::Snapshot { index, row: None } => write!(f, "snapshot {index}"),
            Location::Snapshot {
                index,
                row: Some(r),
            } => write!(f, "snapshot {index}, row {r}"),
            Location::SnapshotLine { index, line } => write!(f, "snapshot {index}, line {line}"),
        }
    }
}

/// Everything that can go wrong in the store.
#[derive(Debug, thiserror::Error)]
pub enum StoreError {
    /// An I/O error on a path.
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// Reading a Parquet file failed (not Parquet, or corrupt).
    #[error("reading {path}: {source}")]
    ParquetRead {
        path: PathBuf,
        #[source]
        source: parquet::errors::ParquetError,
    },
    /// Writing Parquet failed.
    #[error("writing {path}: {source}")]
    ParquetWrite {
        path: PathBuf,
        #[source]
        source: parquet::errors::ParquetError,
    },
    /// Building or using an Arrow batch failed.
    #[error("arrow: {0}")]
    Arrow(#[from] arrow::error::ArrowError),
    /// Polars failed to read or query a table.
    #[error("query: {0}")]
    Polars(#[from] polars::error::PolarsError),
    /// Polars rejected a SQL query: its reason, without the query plan.
    #[error("query: {0}")]
    Query(String),
    /// An input file for `append` is invalid.
    #[error("{}: {location}: field `{field}`: {reason}", path.display())]
    Invalid {
        path: PathBuf,
        location: Location,
        field: String,
        reason: String,
    },
    /// Run metadata (META.toml or flags) is missing or inconsistent.
    #[error("run metadata: {0}")]
    Meta(String),
    /// A run id was not found in the catalog.
    #[error("no run `{0}` in the catalog")]
    UnknownRun(String),
    /// A name (run id, table name, key) is not allowed.
    #[error("invalid name `{name}`: {reason}")]
    BadName { name: String, reason: String },
    /// A record batch does not match the table schema.
    #[error("table `{table}`: {reason}")]
    Schema { table: String, reason: String },
    /// The run already exists with different content.
    #[error(
        "run `{run}` already exists with different content ({existing}); choose another run id"
    )]
    RunConflict { run: String, existing: String },
    /// Another process holds the run's writer lock ([`crate::store::lock`]).
    #[error(
        "run `{run}` is being written by another process (it holds the run's lock, .locks/{run}.lock in the store); wait for it to finish, or stop it"
    )]
    RunLocked { run: String },
}

impl StoreError {
    /// Wrap an I/O error with the path it happened on.
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        StoreError::Io {
            path: path.into(),
            source,
        }
    }

    /// An input validation error.
    pub fn invalid(
        path: impl Into<PathBuf>,
        location: Location,
        field: impl Into<String>,
        reason: impl Into<String>,
    ) -> Self {
        StoreError::Invalid {
            path: path.into(),
            location,
            field: field.into(),
            reason: reason.into(),
        }
    }
}

/// Result alias for the store.
pub type Result<T, E = StoreError> = std::result::Result<T, E>;
