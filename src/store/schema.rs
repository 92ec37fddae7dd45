//! # Table schemas, units and file metadata
//!
//! All quantities in data tables are in **reduced units**: lengths in `D` (disk
//! diameter), times in `sqrt(D/g)`, velocities in `sqrt(g D)`, angular velocities in
//! `sqrt(g/D)`, energies and temperatures in `m g D`. The `runs` catalog holds the
//! scales (`D`, `m`, `g`) in SI, so every quantity can be converted back.
//!
//! Arrow ↔ Parquet mapping: `Float64` → `DOUBLE`, `Int64` → `INT64`, `UInt64` →
//! `INT64 (UINT_64)`, `Utf8` → `BYTE_ARRAY (STRING)`. Partition columns (`run`) live in
//! the directory names (`run=<id>`), hive style, and not inside the files.
//!
//! Every file carries key-value metadata ([`file_metadata`]): `frostbed.schema_version`,
//! `frostbed.table`, `frostbed.units` (JSON: column → unit), `frostbed.run` and, where
//! known, `frostbed.scene` (the scene as JSON).

use std::sync::Arc;

use arrow::datatypes::{DataType, Field, Schema, SchemaRef};

/// Version of the on-disk layout and schemas. Bump on incompatible change.
pub const SCHEMA_VERSION: u32 = 1;

/// Key-value metadata keys written into every Parquet file.
pub mod keys {
    /// Layout/schema version, [`super::SCHEMA_VERSION`].
    pub const SCHEMA_VERSION: &str = "frostbed.schema_version";
    /// Table name, e.g. `snapshots`.
    pub const TABLE: &str = "frostbed.table";
    /// JSON object: column name → unit string.
    pub const UNITS: &str = "frostbed.units";
    /// The run id, for files inside a run partition or catalog entries.
    pub const RUN: &str = "frostbed.run";
    /// The scene description as JSON, when known.
    pub const SCENE: &str = "frostbed.scene";
    /// frostbed version that wrote the file.
    pub const VERSION: &str = "frostbed.version";
    /// Digest of the analysis code that wrote the file ([`crate::version::ANALYSIS_CODE`]).
    pub const ANALYSIS_CODE: &str = "frostbed.analysis_code";
}

/// The frostbed build writing files: `VERSION (code …, engine …)` ([`crate::version::LONG`]).
pub const FROSTBED_VERSION: &str = crate::version::LONG;

/// Name of the snapshots table.
pub const SNAPSHOTS: &str = "snapshots";
/// Name of the per-sample summary table.
pub const SUMMARY: &str = "summary";
/// Name of the run catalog table.
pub const RUNS: &str = "runs";

/// Units of the snapshot columns (reduced).
pub const SNAPSHOT_UNITS: &[(&str, &str)] = &[
    ("t", "sqrt(D/g)"),
    ("id", "1"),
    ("x", "D"),
    ("z", "D"),
    ("vx", "sqrt(g D)"),
    ("vz", "sqrt(g D)"),
    ("omega", "sqrt(g/D)"),
];

/// Units of the summary columns (reduced).
pub const SUMMARY_UNITS: &[(&str, &str)] = &[
    ("t", "sqrt(D/g)"),
    ("collisions", "1"),
    ("kinetic_energy", "m g D"),
    ("potential_energy", "m g D"),
    ("kinetic_temperature", "m g D"),
];

/// Schema of a snapshot file: `t, id, x, z, vx, vz` and, for rough disks, `omega`.
///
/// - `t` (f64, `sqrt(D/g)`): simulation time of the snapshot;
/// - `id` (i64): particle id, unique within a snapshot;
/// - `x` (f64, `D`): horizontal centre position, `0 <= x <= L`;
/// - `z` (f64, `D`): height of the centre above the floor, `z >= 1/2`;
/// - `vx`, `vz` (f64, `sqrt(g D)`): velocity;
/// - `omega` (f64, `sqrt(g/D)`): angular velocity, only for rough disks.
pub fn snapshot_schema(with_omega: bool) -> SchemaRef {
    let mut fields = vec![
        Field::new("t", DataType::Float64, false),
        Field::new("id", DataType::Int64, false),
        Field::new("x", DataType::Float64, false),
        Field::new("z", DataType::Float64, false),
        Field::new("vx", DataType::Float64, false),
        Field::new("vz", DataType::Float64, false),
    ];
    if with_omega {
        fields.push(Field::new("omega", DataType::Float64, false));
    }
    Arc::new(Schema::new(fields))
}

/// Schema of the per-sample summary written by `simulate`.
///
/// - `t` (f64, `sqrt(D/g)`); `collisions` (i64): pair collisions so far;
/// - `kinetic_energy`, `potential_energy` (f64, `m g D`): totals over the bed;
/// - `kinetic_temperature` (f64, `m g D`): `(1/2) m <v^2>` per particle (2D).
pub fn summary_schema() -> SchemaRef {
    Arc::new(Schema::new(vec![
        Field::new("t", DataType::Float64, false),
        Field::new("collisions", DataType::Int64, false),
        Field::new("kinetic_energy", DataType::Float64, false),
        Field::new("potential_energy", DataType::Float64, false),
        Field::new("kinetic_temperature", DataType::Float64, false),
    ]))
}

/// Units JSON for a set of `(column, unit)` pairs.
pub fn units_json(units: &[(&str, &str)]) -> String {
    let map: serde_json::Map<String, serde_json::Value> = units
        .iter()
        .map(|(k, v)| {
            (
                (*k).to_string(),
                serde_json::Value::String((*v).to_string()),
            )
        })
        .collect();
    serde_json::Value::Object(map).to_string()
}

/// Units for the columns of `schema`, looked up in `units` (unknown columns get "?").
pub fn units_for(schema: &Schema, units: &[(&str, &str)]) -> Vec<(String, String)> {
    schema
        .fields()
        .iter()
        .map(|f| {
            let u = units
                .iter()
                .find(|(k, _)| *k == f.name())
                .map(|(_, u)| (*u).to_string())
                .unwrap_or_else(|| "?".to_string());
            (f.name().clone(), u)
        })
        .collect()
}

/// The key-value metadata for one file.
pub fn file_metadata(
    table: &str,
    run: Option<&str>,
    units: &[(String, String)],
    scene_json: Option<&str>,
) -> Vec<(String, String)> {
    let pairs: Vec<(&str, &str)> = units
        .iter()
        .map(|(a, b)| (a.as_str(), b.as_str()))
        .collect();
    let mut kv = vec![
        (keys::SCHEMA_VERSION.to_string(), SCHEMA_VERSION.to_string()),
        (keys::TABLE.to_string(), table.to_string()),
        (keys::UNITS.to_string(), units_json(&pairs)),
        (keys::VERSION.to_string(), FROSTBED_VERSION.to_string()),
        (
            keys::ANALYSIS_CODE.to_string(),
            crate::version::ANALYSIS_CODE.to_string(),
        ),
    ];
    if let Some(r) = run {
        kv.push((keys::RUN.to_string(), r.to_string()));
    }
    if let Some(s) = scene_json {
        kv.push((keys::SCENE.to_string(), s.to_string()));
    }
    kv
}

/// The value of key `key` in the key-value metadata of the Parquet file at `path`:
/// `Ok(None)` if the file has no such key, an error if it cannot be opened or parsed.
pub fn metadata_value(path: &std::path::Path, key: &str) -> crate::store::Result<Option<String>> {
    use crate::store::StoreError;
    use parquet::file::reader::{FileReader, SerializedFileReader};
    let file = std::fs::File::open(path).map_err(|e| StoreError::io(path, e))?;
    let reader = SerializedFileReader::new(file).map_err(|e| StoreError::ParquetRead {
        path: path.to_path_buf(),
        source: e,
    })?;
    Ok(reader
        .metadata()
        .file_metadata()
        .key_value_metadata()
        .and_then(|kv| kv.iter().find(|k| k.key == key))
        .and_then(|k| k.value.clone()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_file_that_is_not_parquet_is_a_read_error_naming_it() {
        let dir = std::env::temp_dir().join(format!("frostbed-schema-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("bogus.parquet");
        std::fs::write(&path, b"not parquet at all").unwrap();
        let e = metadata_value(&path, keys::VERSION).unwrap_err();
        assert!(
            matches!(e, crate::store::StoreError::ParquetRead { .. }),
            "{e:?}"
        );
        let msg = e.to_string();
        assert!(
            msg.starts_with("reading ") && msg.contains("bogus.parquet"),
            "{msg}"
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
