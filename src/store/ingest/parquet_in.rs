//! # Parquet input (our schema)
//!
//! Columns `t, x, z, vx, vz` (and optionally `omega`) must be floating point (f64 or
//! f32), `id` an integer type; nulls are rejected; other columns (e.g. a `run` column
//! of an export) are ignored. Rows are read in file order; consecutive rows with the
//! same `t` form one snapshot. Values are in the units given by `--units`. Integer ids
//! must fit in an `i64` (a larger `uint64` is out of range). Compression: uncompressed,
//! snappy (pyarrow's, pandas' and DuckDB's default) and zstd; another codec is reported
//! by name before anything is read.

use std::fs::File;
use std::path::{Path, PathBuf};

use arrow::array::{Array, ArrayRef, RecordBatch};
use arrow::compute::cast;
use arrow::datatypes::DataType;
use parquet::arrow::arrow_reader::{ParquetRecordBatchReader, ParquetRecordBatchReaderBuilder};
use parquet::basic::Compression;

use super::{Convert, RowGrouper, Snapshot, SnapshotIter};
use crate::store::error::{Location, Result, StoreError};

const FLOATS: [&str; 5] = ["t", "x", "z", "vx", "vz"];

/// Open a Parquet file as a stream of snapshots.
pub fn open(path: &Path, conv: Convert) -> Result<SnapshotIter> {
    let file = File::open(path).map_err(|e| StoreError::io(path, e))?;
    let len = file.metadata().map_err(|e| StoreError::io(path, e))?.len();
    if len == 0 {
        return Err(StoreError::invalid(
            path,
            Location::File,
            "file",
            "the file is empty",
        ));
    }
    let builder = ParquetRecordBatchReaderBuilder::try_new(file).map_err(|e| {
        StoreError::invalid(
            path,
            Location::File,
            "file",
            format!("not a readable Parquet file (truncated or corrupt?): {e}"),
        )
    })?;
    let schema = builder.schema().clone();
    let inv =
        |field: &str, reason: String| StoreError::invalid(path, Location::File, field, reason);
    for rg in builder.metadata().row_groups() {
        for c in rg.columns() {
            let codec = c.compression();
            if !matches!(
                codec,
                Compression::UNCOMPRESSED | Compression::SNAPPY | Compression::ZSTD(_)
            ) {
                return Err(inv(
                    "file",
                    format!(
                        "column `{}` is compressed with {codec}, which this build cannot read; \
                         supported: uncompressed, snappy, zstd (write the file with one of them)",
                        c.column_path()
                    ),
                ));
            }
        }
    }
    for name in FLOATS.iter().chain(["id"].iter()) {
        let Ok(f) = schema.field_with_name(name) else {
            let found: Vec<String> = schema.fields().iter().map(|f| f.name().clone()).collect();
            return Err(inv(
                name,
                format!(
                    "required column `{name}` is missing (found: {})",
                    found.join(",")
                ),
            ));
        };
        let ok = if *name == "id" {
            f.data_type().is_integer()
        } else {
            matches!(f.data_type(), DataType::Float64 | DataType::Float32)
        };
        if !ok {
            let want = if *name == "id" {
                "an integer"
            } else {
                "a floating-point"
            };
            return Err(inv(
                name,
                format!("expected {want} column, found {}", f.data_type()),
            ));
        }
    }
    // An omega column with no values (a smooth run exported by `query`, or by a DataFrame
    // tool's union of smooth and rough runs) is no spin data: the run is smooth. Known
    // from the row groups' null counts, or from a column of the null type.
    let groups = builder.metadata().row_groups();
    let omega_all_null = !groups.is_empty()
        && groups.iter().all(|rg| {
            rg.columns().iter().any(|c| {
                c.column_path().string() == "omega"
                    && c.statistics()
                        .and_then(|st| st.null_count_opt())
                        .is_some_and(|n| i64::try_from(n).is_ok_and(|n| n == rg.num_rows()))
            })
        });
    let omega = match schema.field_with_name("omega") {
        Ok(f) if matches!(f.data_type(), DataType::Null) => false,
        Ok(_) if omega_all_null => false,
        Ok(f) if matches!(f.data_type(), DataType::Float64 | DataType::Float32) => true,
        Ok(f) => {
            return Err(inv(
                "omega",
                format!("expected a floating-point column, found {}", f.data_type()),
            ))
        }
        Err(_) => false,
    };
    let reader = builder
        .with_batch_size(65_536)
        .build()
        .map_err(|e| inv("file", e.to_string()))?;
    Ok(Box::new(ParquetIter {
        path: path.to_path_buf(),
        reader,
        grouper: RowGrouper::new(omega, conv),
        omega,
        row: 0,
        pending: std::collections::VecDeque::new(),
        done: false,
    }))
}

struct ParquetIter {
    path: PathBuf,
    reader: ParquetRecordBatchReader,
    grouper: RowGrouper,
    omega: bool,
    row: u64,
    pending: std::collections::VecDeque<Snapshot>,
    done: bool,
}

/// The column `name` of `b` cast to `to`, and the column as stored.
fn col(b: &RecordBatch, name: &str, to: &DataType, path: &Path) -> Result<(ArrayRef, ArrayRef)> {
    let c = b
        .column_by_name(name)
        .ok_or_else(|| StoreError::invalid(path, Location::File, name, "column missing"))?;
    let a =
        cast(c, to).map_err(|e| StoreError::invalid(path, Location::File, name, e.to_string()))?;
    Ok((a, c.clone()))
}

impl ParquetIter {
    fn batch(&mut self, b: RecordBatch) -> Result<()> {
        let mut names: Vec<&str> = vec!["t", "id", "x", "z", "vx", "vz"];
        if self.omega {
            names.push("omega");
        }
        let mut arrays = Vec::new();
        for n in &names {
            let to = if *n == "id" {
                DataType::Int64
            } else {
                DataType::Float64
            };
            let (a, stored) = col(&b, n, &to, &self.path)?;
            if a.null_count() > 0 {
                let i = (0..a.len()).find(|&i| a.is_null(i)).unwrap_or(0);
                // A cast yields null for a value it cannot represent (a uint64 id above
                // i64::MAX): that is out of range, not missing.
                let reason = if stored.is_null(i) {
                    "null value".to_string()
                } else {
                    let v =
                        arrow::util::display::array_value_to_string(&stored, i).unwrap_or_default();
                    format!(
                        "value {v} ({}) is out of range: it must fit in a signed 64-bit \
                         integer (at most {})",
                        stored.data_type(),
                        i64::MAX
                    )
                };
                return Err(StoreError::invalid(
                    &self.path,
                    Location::Row(self.row + i as u64 + 1),
                    *n,
                    reason,
                ));
            }
            arrays.push(a);
        }
        let path = self.path.clone();
        let f = |k: usize| -> Result<arrow::buffer::ScalarBuffer<f64>> {
            arrays[k]
                .as_any()
                .downcast_ref::<arrow::array::Float64Array>()
                .map(|a| a.values().clone())
                .ok_or_else(|| {
                    StoreError::invalid(&path, Location::File, names[k], "not a float column")
                })
        };
        let ids = arrays[1]
            .as_any()
            .downcast_ref::<arrow::array::Int64Array>()
            .map(|a| a.values().clone())
            .ok_or_else(|| {
                StoreError::invalid(&path, Location::File, "id", "not an integer column")
            })?;
        let (t, x, z, vx, vz) = (f(0)?, f(2)?, f(3)?, f(4)?, f(5)?);
        let om = if self.omega { Some(f(6)?) } else { None };
        for i in 0..b.num_rows() {
            self.row += 1;
            let o = om.as_ref().map_or(0.0, |o| o[i]);
            if let Some(s) =
                self.grouper
                    .push(self.row, t[i], ids[i], [x[i], z[i], vx[i], vz[i]], o)
            {
                self.pending.push_back(s);
            }
        }
        Ok(())
    }
}

impl Iterator for ParquetIter {
    type Item = Result<Snapshot>;
    fn next(&mut self) -> Option<Self::Item> {
        loop {
            if let Some(s) = self.pending.pop_front() {
                return Some(Ok(s));
            }
            if self.done {
                return None;
            }
            match self.reader.next() {
                Some(Ok(b)) => {
                    if let Err(e) = self.batch(b) {
                        self.done = true;
                        return Some(Err(e));
                    }
                }
                Some(Err(e)) => {
                    self.done = true;
                    return Some(Err(StoreError::invalid(
                        &self.path,
                        Location::Row(self.row + 1),
                        "file",
                        format!("cannot decode Parquet data (truncated or corrupt?): {e}"),
                    )));
                }
                None => {
                    self.done = true;
                    return self.grouper.flush().map(Ok);
                }
            }
        }
    }
}
