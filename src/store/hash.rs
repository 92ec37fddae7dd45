//! # Content hash of a run's snapshots
//!
//! `sha256` over the rows in order, each row as the little-endian bytes of
//! `t, id, x, z, vx, vz [, omega]` (reduced units, exactly as stored), after a header
//! naming the layout. The hash depends only on the data, not on the input format,
//! batching or file boundaries, so appending the same data twice (even from a CSV and
//! then from a Parquet copy) is recognised.

use std::path::Path;

use arrow::array::{Array, Float64Array, Int64Array};
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
use sha2::{Digest, Sha256};

use super::error::{Result, StoreError};

/// Incremental content hash; see the module docs.
#[derive(Debug, Clone)]
pub struct ContentHasher {
    sha: Sha256,
    with_omega: bool,
    buf: Vec<u8>,
}

impl ContentHasher {
    /// A hasher for rows with or without `omega`.
    pub fn new(with_omega: bool) -> Self {
        let mut sha = Sha256::new();
        sha.update(if with_omega {
            b"frostbed-snapshots-v1:t,id,x,z,vx,vz,omega\n".as_slice()
        } else {
            b"frostbed-snapshots-v1:t,id,x,z,vx,vz\n".as_slice()
        });
        ContentHasher {
            sha,
            with_omega,
            buf: Vec::with_capacity(64 * 1024),
        }
    }

    /// Add rows given as columns (all of equal length; `omega` when the layout has it).
    #[allow(clippy::too_many_arguments)] // one argument per column
    pub fn push_columns(
        &mut self,
        t: &[f64],
        id: &[i64],
        x: &[f64],
        z: &[f64],
        vx: &[f64],
        vz: &[f64],
        omega: Option<&[f64]>,
    ) {
        for i in 0..t.len() {
            self.buf.extend_from_slice(&t[i].to_le_bytes());
            self.buf.extend_from_slice(&id[i].to_le_bytes());
            self.buf.extend_from_slice(&x[i].to_le_bytes());
            self.buf.extend_from_slice(&z[i].to_le_bytes());
            self.buf.extend_from_slice(&vx[i].to_le_bytes());
            self.buf.extend_from_slice(&vz[i].to_le_bytes());
            if self.with_omega {
                if let Some(o) = omega {
                    self.buf.extend_from_slice(&o[i].to_le_bytes());
                }
            }
            if self.buf.len() >= 60 * 1024 {
                self.sha.update(&self.buf);
                self.buf.clear();
            }
        }
    }

    /// The final hash, `sha256:<hex>`.
    pub fn finish(mut self) -> String {
        self.sha.update(&self.buf);
        let digest = self.sha.finalize();
        let mut s = String::with_capacity(7 + 64);
        s.push_str("sha256:");
        for b in digest.iter() {
            s.push_str(&format!("{b:02x}"));
        }
        s
    }
}

fn f64_col<'a>(b: &'a arrow::array::RecordBatch, name: &str, path: &Path) -> Result<&'a [f64]> {
    b.column_by_name(name)
        .and_then(|c| c.as_any().downcast_ref::<Float64Array>())
        .map(|a| a.values().as_ref())
        .ok_or_else(|| StoreError::Schema {
            table: path.display().to_string(),
            reason: format!("column `{name}` missing or not f64"),
        })
}

/// Hash and count the snapshot part files of one run, in the order given.
pub fn snapshot_stats(files: &[impl AsRef<Path>], with_omega: bool) -> Result<super::RunStats> {
    let mut h = ContentHasher::new(with_omega);
    let (mut rows, mut snapshots) = (0u64, 0u64);
    let mut range: Option<(f64, f64)> = None;
    for f in files {
        let path = f.as_ref();
        let file = std::fs::File::open(path).map_err(|e| StoreError::io(path, e))?;
        let reader = ParquetRecordBatchReaderBuilder::try_new(file)
            .and_then(|b| b.with_batch_size(65_536).build())
            .map_err(|e| StoreError::ParquetRead {
                path: path.to_path_buf(),
                source: e,
            })?;
        for batch in reader {
            let b = batch?;
            let id = b
                .column_by_name("id")
                .and_then(|c| c.as_any().downcast_ref::<Int64Array>())
                .ok_or_else(|| StoreError::Schema {
                    table: path.display().to_string(),
                    reason: "column `id` missing or not i64".into(),
                })?;
            let omega = if with_omega {
                Some(f64_col(&b, "omega", path)?)
            } else {
                None
            };
            if id.null_count() > 0 {
                return Err(StoreError::Schema {
                    table: path.display().to_string(),
                    reason: "null ids".into(),
                });
            }
            let t = f64_col(&b, "t", path)?;
            for &ti in t {
                match range {
                    None => {
                        range = Some((ti, ti));
                        snapshots = 1;
                    }
                    Some((a, last)) => {
                        if ti.to_bits() != last.to_bits() {
                            snapshots += 1;
                        }
                        range = Some((a, ti));
                    }
                }
            }
            rows += t.len() as u64;
            h.push_columns(
                t,
                id.values(),
                f64_col(&b, "x", path)?,
                f64_col(&b, "z", path)?,
                f64_col(&b, "vx", path)?,
                f64_col(&b, "vz", path)?,
                omega,
            );
        }
    }
    Ok(super::RunStats {
        content_hash: h.finish(),
        rows,
        snapshots,
        t_range: range,
    })
}
