//! # Analysis stages: snapshots → profiles → fits → frozen layers → regressions
//!
//! Each stage reads store tables and writes one store table (see `docs/stages.md`):
//!
//! | stage | reads | writes | partition |
//! | --- | --- | --- | --- |
//! | [`bin`] | `snapshots`, `runs` | `profiles` (one row per bin) | `run=<id>` |
//! | [`fit`] | `profiles` | `fits` (one row per profile × model) | `run=<id>` |
//! | [`frozen`] | `snapshots`, `profiles`, `fits` | `frozen` (one row per fit) | `run=<id>` |
//! | [`regress`] | `frozen`, `runs` | `regressions` (one row per set × measure × T source) | `set=<label>` |
//!
//! Rules shared by every stage:
//! - it works on all complete runs, or on those selected by run id or parameter set
//!   ([`Selection`]);
//! - its output file is named by a key hashed from its inputs, its settings and the
//!   frostbed version ([`settings_key`]), and is replaced atomically, so re-running with
//!   the same inputs and settings replaces the earlier output, and different settings
//!   coexist;
//! - its rows carry the settings they were computed with, and their key.
//!
//! The numerics live in [`crate::analysis`] (no storage); this module only moves data.

pub mod batch;
pub mod bin;
pub mod bin_kernel;
pub mod calibration;
pub mod calibration_field;
pub mod fit;
pub mod fit_errors;
pub mod fit_field;
pub mod fit_input;
pub mod fit_warnings;
pub mod frozen;
pub mod regress;
pub mod shared;
pub mod synthetic;
pub mod table;

use sha2::{Digest, Sha256};

use crate::store::{RunEntry, RunStatus, Store, StoreError};

/// Errors of the analysis stages.
#[derive(Debug, thiserror::Error)]
pub enum StageError {
    /// The store failed.
    #[error(transparent)]
    Store(#[from] StoreError),
    /// Polars failed.
    #[error("query: {0}")]
    Polars(#[from] polars::error::PolarsError),
    /// Arrow failed.
    #[error("arrow: {0}")]
    Arrow(#[from] arrow::error::ArrowError),
    /// A setting is invalid: names the setting and the reason.
    #[error("setting `{setting}`: {reason}")]
    Setting {
        /// The setting (CLI flag name without dashes).
        setting: String,
        /// Why it is invalid.
        reason: String,
    },
    /// A run cannot be processed: names the run, the input and the reason.
    #[error("run `{run}`: {what}: {reason}")]
    Run {
        /// The run id.
        run: String,
        /// Which input or quantity.
        what: String,
        /// Why.
        reason: String,
    },
    /// The selection matched no run.
    #[error("{0}")]
    Selection(String),
}

impl StageError {
    /// A setting error.
    pub fn setting(setting: &str, reason: impl Into<String>) -> Self {
        StageError::Setting {
            setting: setting.into(),
            reason: reason.into(),
        }
    }
    /// A run error.
    pub fn run(run: &str, what: &str, reason: impl Into<String>) -> Self {
        StageError::Run {
            run: run.into(),
            what: what.into(),
            reason: reason.into(),
        }
    }
}

/// Result of a stage.
pub type Result<T> = std::result::Result<T, StageError>;

/// Which runs a stage works on: all complete runs when both lists are empty, otherwise
/// the union of the named runs and of the runs of the named parameter sets.
#[derive(Debug, Clone, Default)]
pub struct Selection {
    /// Run ids.
    pub runs: Vec<String>,
    /// Parameter-set labels.
    pub sets: Vec<String>,
}

impl Selection {
    /// The selected catalog entries, sorted by run id. Unknown run ids, sets without
    /// runs and runs that are not complete are errors.
    pub fn resolve(&self, store: &Store) -> Result<Vec<RunEntry>> {
        let all = store.runs()?;
        let mut out: Vec<RunEntry> = Vec::new();
        if self.runs.is_empty() && self.sets.is_empty() {
            out = all
                .into_iter()
                .filter(|e| e.status == RunStatus::Complete)
                .collect();
            if out.is_empty() {
                return Err(StageError::Selection(format!(
                    "the store {} holds no complete run; add one with `frostbed simulate` or `frostbed append`",
                    store.root().display()
                )));
            }
        } else {
            for r in &self.runs {
                let e = all
                    .iter()
                    .find(|e| &e.run == r)
                    .ok_or_else(|| StoreError::UnknownRun(r.clone()))?;
                match e.status {
                    RunStatus::Complete => {}
                    RunStatus::Running => {
                        return Err(StageError::run(
                            r,
                            "status",
                            "the run is not complete (still running, or killed: resume it with `frostbed simulate --resume`)",
                        ))
                    }
                    RunStatus::Failed => {
                        return Err(StageError::run(
                            r,
                            "status",
                            format!(
                                "the run failed ({}); its data is not analysed",
                                e.failure.as_deref().unwrap_or("no reason recorded")
                            ),
                        ))
                    }
                }
                out.push(e.clone());
            }
            for s in &self.sets {
                let n0 = out.len();
                for e in all.iter().filter(|e| e.param_set.as_deref() == Some(s)) {
                    if e.status == RunStatus::Complete && !out.iter().any(|o| o.run == e.run) {
                        out.push(e.clone());
                    }
                }
                if out.len() == n0 && !all.iter().any(|e| e.param_set.as_deref() == Some(s)) {
                    return Err(StageError::Selection(format!(
                        "--set {s}: no run in the catalog has parameter set `{s}`"
                    )));
                }
            }
        }
        out.sort_by(|a, b| a.run.cmp(&b.run));
        out.dedup_by(|a, b| a.run == b.run);
        Ok(out)
    }
}

/// A file key for stage output: `<prefix>-<16 hex>` of the SHA-256 of the frostbed
/// version and `parts` (the inputs' identities and the settings, as canonical JSON).
///
/// The code that computed a file is recorded in its metadata instead
/// (`frostbed.analysis_code`, the digest [`crate::version::ANALYSIS_CODE`]; and
/// `frostbed.version`, the whole build); [`is_current`] treats a file of other analysis
/// code as missing, so a new build of the analysis recomputes it and replaces it under the
/// same name, instead of leaving rows of two builds side by side.
pub fn settings_key(prefix: &str, parts: &serde_json::Value) -> String {
    let mut h = Sha256::new();
    h.update(crate::version::VERSION.as_bytes());
    h.update([0u8]);
    h.update(parts.to_string().as_bytes());
    let d = h.finalize();
    let hex: String = d.iter().take(8).map(|b| format!("{b:02x}")).collect();
    format!("{prefix}-{hex}")
}

/// Whether a stage output file exists and was written by this analysis code (its
/// `frostbed.analysis_code` metadata is [`crate::version::ANALYSIS_CODE`]; builds that
/// differ only in the command line or the report share it). A file that cannot be read,
/// or that has no such record (written before it existed), counts as not current, so it
/// is recomputed.
pub fn is_current(path: &std::path::Path) -> bool {
    use crate::store::schema::{keys, metadata_value};
    metadata_value(path, keys::ANALYSIS_CODE)
        .is_ok_and(|v| v.as_deref() == Some(crate::version::ANALYSIS_CODE))
}

/// Check that a setting is finite and positive.
pub fn positive(setting: &str, v: f64) -> Result<f64> {
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err(StageError::setting(
            setting,
            format!("must be a finite number > 0, got {v}"),
        ))
    }
}

/// Parquet scan options without hive partitioning (files are read one run at a time).
pub fn no_hive_args() -> polars::prelude::ScanArgsParquet {
    let mut hive = polars::prelude::HiveOptions::new_enabled();
    hive.enabled = Some(false);
    polars::prelude::ScanArgsParquet {
        hive_options: hive,
        ..Default::default()
    }
}

/// Paths of `files` for polars, each checked to be UTF-8 (errors name the run and table).
pub fn pl_paths(
    run: &str,
    table: &str,
    files: &[std::path::PathBuf],
) -> Result<Vec<polars::prelude::PlRefPath>> {
    files
        .iter()
        .map(|f| {
            f.to_str()
                .map(polars::prelude::PlRefPath::new)
                .ok_or_else(|| {
                    StageError::run(run, table, format!("{} is not valid UTF-8", f.display()))
                })
        })
        .collect()
}

/// The rows of a run-partitioned stage table for one run (empty if none).
pub fn run_rows(store: &Store, table: &str, run: &str) -> Result<polars::prelude::DataFrame> {
    use polars::prelude::*;
    let dir = store.run_dir(table, run);
    let files: Vec<_> = crate::store::read::table_files(&dir)?
        .into_iter()
        .map(|(p, _)| p)
        .collect();
    if files.is_empty() {
        return Ok(DataFrame::empty());
    }
    let paths = pl_paths(run, table, &files)?;
    let args = ScanArgsParquet {
        // Files written by other frostbed versions may lack newer columns.
        schema: Some(std::sync::Arc::new(crate::store::read::union_schema(
            &files,
        )?)),
        allow_missing_columns: true,
        ..no_hive_args()
    };
    Ok(LazyFrame::scan_parquet_files(paths.into_iter().collect(), args)?.collect()?)
}

/// A float column as a vector (nulls as NaN).
pub fn f64_col(df: &polars::prelude::DataFrame, name: &str) -> Result<Vec<f64>> {
    let c = df.column(name)?.cast(&polars::prelude::DataType::Float64)?;
    Ok(c.f64()?.iter().map(|v| v.unwrap_or(f64::NAN)).collect())
}

/// A column of float lists as vectors, `None` when the table has no such column (files
/// written before it existed); null lists and elements are empty and NaN.
pub fn f64_list_col(df: &polars::prelude::DataFrame, name: &str) -> Result<Option<Vec<Vec<f64>>>> {
    use polars::prelude::DataType;
    let Ok(c) = df.column(name) else {
        return Ok(None);
    };
    let c = c.cast(&DataType::List(Box::new(DataType::Float64)))?;
    let mut out = Vec::with_capacity(c.len());
    for v in c.list()?.series_iter() {
        out.push(match v {
            Some(s) => s.f64()?.iter().map(|x| x.unwrap_or(f64::NAN)).collect(),
            None => Vec::new(),
        });
    }
    Ok(Some(out))
}

/// A string column as a vector (nulls as empty strings).
pub fn str_col(df: &polars::prelude::DataFrame, name: &str) -> Result<Vec<String>> {
    let c = df.column(name)?;
    Ok(c.str()?
        .iter()
        .map(|v| v.unwrap_or("").to_string())
        .collect())
}

/// Read one Parquet file of a stage table (no hive columns).
pub fn read_file(path: &std::path::Path) -> Result<polars::prelude::DataFrame> {
    use polars::prelude::*;
    let s = path
        .to_str()
        .ok_or_else(|| StageError::Selection(format!("{} is not valid UTF-8", path.display())))?;
    Ok(LazyFrame::scan_parquet(PlRefPath::new(s), no_hive_args())?.collect()?)
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    #[test]
    fn stage_keys_name_inputs_and_settings() {
        let parts = json!({"profile_key": "bin-0123456789abcdef", "settings": {"width": 0.5}});
        let k = settings_key("fit", &parts);
        assert_eq!(
            k,
            settings_key("fit", &parts.clone()),
            "keys are deterministic"
        );
        assert!(k.starts_with("fit-") && k.len() == 4 + 16, "{k}");
        let wider = json!({"profile_key": "bin-0123456789abcdef", "settings": {"width": 1.0}});
        assert_ne!(k, settings_key("fit", &wider));
        let other = json!({"profile_key": "bin-fedcba9876543210", "settings": {"width": 0.5}});
        assert_ne!(k, settings_key("fit", &other));
    }

    /// A one-row Parquet file whose `frostbed.version` and `frostbed.analysis_code`
    /// metadata are `version` and `analysis` (each left out when `None`).
    fn file_by(path: &std::path::Path, version: Option<&str>, analysis: Option<&str>) {
        use arrow::array::Float64Array;
        use arrow::datatypes::{DataType, Field, Schema};
        use parquet::file::metadata::KeyValue;
        use parquet::file::properties::WriterProperties;
        let schema =
            std::sync::Arc::new(Schema::new(vec![Field::new("x", DataType::Float64, false)]));
        let batch = arrow::record_batch::RecordBatch::try_new(
            schema.clone(),
            vec![std::sync::Arc::new(Float64Array::from(vec![1.0]))],
        )
        .unwrap();
        use crate::store::schema::keys;
        let kv: Vec<KeyValue> = [(keys::VERSION, version), (keys::ANALYSIS_CODE, analysis)]
            .into_iter()
            .filter_map(|(k, v)| v.map(|v| KeyValue::new(k.into(), v.to_string())))
            .collect();
        let kv = (!kv.is_empty()).then_some(kv);
        let props = WriterProperties::builder()
            .set_key_value_metadata(kv)
            .build();
        let f = std::fs::File::create(path).unwrap();
        let mut w = parquet::arrow::ArrowWriter::try_new(f, schema, Some(props)).unwrap();
        w.write(&batch).unwrap();
        w.close().unwrap();
    }

    #[test]
    fn only_files_of_this_analysis_code_are_current() {
        use crate::version::ANALYSIS_CODE;
        let dir = std::env::temp_dir().join(format!("frostbed-current-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let this = dir.join("this.parquet");
        file_by(
            &this,
            Some(crate::store::schema::FROSTBED_VERSION),
            Some(ANALYSIS_CODE),
        );
        assert!(is_current(&this));
        // A build that differs only in the command line or the report: same analysis.
        let other_cli = format!(
            "{} (code 0123456789abcdef, analysis {ANALYSIS_CODE}, engine 0123456789abcdef)",
            crate::version::VERSION
        );
        let sibling = dir.join("sibling.parquet");
        file_by(&sibling, Some(&other_cli), Some(ANALYSIS_CODE));
        assert!(is_current(&sibling));
        // Other analysis code, a file of a build before the record existed (this build's
        // version string but no analysis digest), no record, no file, not Parquet: all
        // recomputed.
        let other = dir.join("other.parquet");
        file_by(&other, Some(&other_cli), Some("0123456789abcdef"));
        assert!(!is_current(&other));
        let old = dir.join("old.parquet");
        file_by(&old, Some(crate::store::schema::FROSTBED_VERSION), None);
        assert!(!is_current(&old));
        let bare = dir.join("bare.parquet");
        file_by(&bare, None, None);
        assert!(!is_current(&bare));
        assert!(!is_current(&dir.join("missing.parquet")));
        let junk = dir.join("junk.parquet");
        std::fs::write(&junk, b"not parquet").unwrap();
        assert!(!is_current(&junk));
        std::fs::remove_dir_all(&dir).ok();
    }
}
