//! # The `runs` catalog
//!
//! The catalog is a checkpoint of compacted entries plus one Parquet file per run written
//! since, `runs/<run>.parquet`, holding one row ([`RunEntry`]); [`super::checkpoint`]
//! reads them together and [`super::compact`] folds the files into the checkpoint. Each
//! file is written atomically (temporary name, fsync, rename) by the process holding the
//! run's writer lock ([`super::lock`]): two processes writing different runs never touch
//! the same file, and a run's own entry is replaced whole (e.g. `running` → `complete`).
//! This works on NFS too, as it relies only on rename within one directory.
//!
//! The columns are fixed (so every client can scan `runs/*.parquet` as one table; the
//! checkpoint has one more, `entry_json`); all
//! parameters, including those without a column of their own, are in `params_json`
//! with their reduced value and unit and, when the scales are known, SI value and unit.
//! The full entry is also stored as JSON under the file key `frostbed.entry`, which is
//! how frostbed reads it back without a query engine.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use arrow::array::{
    ArrayRef, BooleanArray, Float64Array, Int64Array, RecordBatch, StringArray, UInt64Array,
};
use arrow::datatypes::{DataType, Field, Schema, SchemaRef};
use parquet::arrow::ArrowWriter;
use serde::{Deserialize, Serialize};

use super::atomic::{create_dir_all_synced, AtomicFile};
use super::error::{Result, StoreError};
use super::schema::{file_metadata, metadata_value, FROSTBED_VERSION, RUNS};
use super::writer::{writer_properties, WriterOptions};

/// Key under which the full entry is stored as JSON.
pub const ENTRY_KEY: &str = "frostbed.entry";

/// Where a run's data came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SourceKind {
    /// Produced by `frostbed simulate`.
    Simulated,
    /// Imported by `frostbed append` from another code's output.
    Imported,
}

/// Whether a run's data is complete.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum RunStatus {
    /// Still being written (a simulation streaming its output).
    Running,
    /// All data present; `content_hash` is final.
    Complete,
    /// The simulation stopped on an error that resuming would repeat (e.g. a clock that
    /// cannot advance, [`crate::sim::SimError::Stalled`]); `failure` says why. The rows
    /// committed before it are kept, but no stage reads them.
    Failed,
}

/// The SI scales of a run: with them, reduced quantities convert to SI.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Scales {
    /// Disk diameter `D` in m.
    pub diameter_m: Option<f64>,
    /// Disk mass `m` in kg.
    pub mass_kg: Option<f64>,
    /// Gravity `g` in m/s².
    pub gravity_m_s2: Option<f64>,
}

impl Scales {
    /// Length unit `D` in m.
    pub fn length_m(&self) -> Option<f64> {
        self.diameter_m
    }
    /// Time unit `sqrt(D/g)` in s.
    pub fn time_s(&self) -> Option<f64> {
        Some((self.diameter_m? / self.gravity_m_s2?).sqrt())
    }
    /// Velocity unit `sqrt(g D)` in m/s.
    pub fn velocity_m_s(&self) -> Option<f64> {
        Some((self.diameter_m? * self.gravity_m_s2?).sqrt())
    }
    /// Angular-velocity unit `sqrt(g/D)` in 1/s.
    pub fn omega_per_s(&self) -> Option<f64> {
        Some((self.gravity_m_s2? / self.diameter_m?).sqrt())
    }
    /// Energy (and temperature) unit `m g D` in J.
    pub fn energy_j(&self) -> Option<f64> {
        Some(self.mass_kg? * self.gravity_m_s2? * self.diameter_m?)
    }
}

/// One physical parameter, in reduced and (when the scales are known) SI units.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Param {
    /// Name, e.g. `restitution`, `kick_width`.
    pub name: String,
    /// Value in reduced units.
    pub reduced: f64,
    /// Reduced unit, e.g. `D`, `sqrt(D/g)`, `m g D`, `1`.
    pub reduced_unit: String,
    /// Value in SI, when known.
    pub si: Option<f64>,
    /// SI unit, e.g. `m`, `s`, `J`, `1`.
    pub si_unit: String,
}

impl Param {
    /// A parameter given in reduced units, converted with `factor` (SI per reduced unit).
    pub fn reduced(
        name: &str,
        value: f64,
        reduced_unit: &str,
        factor: Option<f64>,
        si_unit: &str,
    ) -> Self {
        Param {
            name: name.to_string(),
            reduced: value,
            reduced_unit: reduced_unit.to_string(),
            si: factor.map(|f| value * f),
            si_unit: si_unit.to_string(),
        }
    }
}

/// One row of the `runs` catalog. Reduced units unless a field name says `_m`, `_kg`,
/// `_s`, `_j` (SI).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunEntry {
    /// Run id: `[A-Za-z][A-Za-z0-9_.-]*`, at most 100 characters.
    pub run: String,
    /// `running`, `complete` or `failed`.
    pub status: RunStatus,
    /// Why the run failed (status `failed`), else `None`.
    #[serde(default)]
    pub failure: Option<String>,
    /// Simulated or imported.
    pub source_kind: SourceKind,
    /// The input file(s) or the producing code, e.g. `LAMMPS 2Aug2023: dump.bed`.
    pub source: String,
    /// Input format: `frostbed-simulate`, `parquet`, `csv` or `lammps`.
    pub source_format: String,
    /// Parameter-set label, e.g. `table1-set1`.
    pub param_set: Option<String>,
    /// Number of disks `N`.
    pub n_particles: u64,
    /// SI scales `D`, `m`, `g`.
    pub scales: Scales,
    /// Bed width `L` in `D`.
    pub width_d: f64,
    /// Layers `mu = N D / L`.
    pub mu: f64,
    /// Side boundary: `periodic` or `walls`.
    pub boundary: String,
    /// Particle restitution `epsilon` (1 for elastic), when known.
    pub restitution: Option<f64>,
    /// Target or nominal temperature `T*` in `m g D`, when known.
    pub temperature: Option<f64>,
    /// Every parameter, reduced and SI.
    pub params: Vec<Param>,
    /// The scene description as JSON, when known.
    pub scene_json: Option<String>,
    /// RNG seed, when known.
    pub seed: Option<u64>,
    /// frostbed build that created the entry: `VERSION (code …, engine …)`.
    pub frostbed_version: String,
    /// Digest of the engine's sources ([`crate::version::ENGINE_CODE`]) that simulated the
    /// run; `None` for imported runs and for entries written before it was recorded.
    #[serde(default)]
    pub engine_code: Option<String>,
    /// Creation time, RFC 3339 UTC.
    pub created_at: String,
    /// Creation time, ms since the Unix epoch.
    pub created_unix_ms: i64,
    /// Content hash of the snapshots ([`super::hash`]), once complete.
    pub content_hash: Option<String>,
    /// Whether snapshots carry `omega`.
    pub with_omega: bool,
    /// Number of snapshots.
    pub n_snapshots: u64,
    /// Number of snapshot rows.
    pub n_rows: u64,
    /// First snapshot time, `sqrt(D/g)`.
    pub t_first: Option<f64>,
    /// Last snapshot time, `sqrt(D/g)`.
    pub t_last: Option<f64>,
}

/// Current UTC time as (RFC 3339 string, ms since epoch).
pub fn now_utc() -> (String, i64) {
    let d = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap_or_default();
    let ms = d.as_millis() as i64;
    let secs = d.as_secs() as i64;
    let (days, rem) = (secs.div_euclid(86_400), secs.rem_euclid(86_400));
    // Civil-from-days (H. Hinnant).
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = yoe + era * 400 + i64::from(month <= 2);
    let s = format!(
        "{year:04}-{month:02}-{day:02}T{:02}:{:02}:{:02}.{:03}Z",
        rem / 3600,
        (rem / 60) % 60,
        rem % 60,
        ms.rem_euclid(1000)
    );
    (s, ms)
}

impl RunEntry {
    /// A new entry with the frostbed version and creation time filled in.
    #[allow(clippy::too_many_arguments)] // the fields every run must have
    pub fn new(
        run: &str,
        source_kind: SourceKind,
        source: &str,
        source_format: &str,
        n_particles: u64,
        width_d: f64,
        boundary: &str,
        scales: Scales,
    ) -> Self {
        let (created_at, created_unix_ms) = now_utc();
        RunEntry {
            run: run.to_string(),
            status: RunStatus::Running,
            failure: None,
            source_kind,
            source: source.to_string(),
            source_format: source_format.to_string(),
            param_set: None,
            n_particles,
            scales,
            width_d,
            mu: n_particles as f64 / width_d,
            boundary: boundary.to_string(),
            restitution: None,
            temperature: None,
            params: Vec::new(),
            scene_json: None,
            seed: None,
            frostbed_version: FROSTBED_VERSION.to_string(),
            engine_code: None,
            created_at,
            created_unix_ms,
            content_hash: None,
            with_omega: false,
            n_snapshots: 0,
            n_rows: 0,
            t_first: None,
            t_last: None,
        }
    }

    /// The standard parameters (N, D, m, g, L, mu, units, restitution, T) plus `params`.
    pub fn all_params(&self) -> Vec<Param> {
        let s = &self.scales;
        let mut p = vec![
            Param::reduced("n_particles", self.n_particles as f64, "1", Some(1.0), "1"),
            Param::reduced("diameter", 1.0, "D", s.length_m(), "m"),
            Param::reduced("mass", 1.0, "m", s.mass_kg, "kg"),
            Param::reduced("gravity", 1.0, "g", s.gravity_m_s2, "m/s^2"),
            Param::reduced("width", self.width_d, "D", s.length_m(), "m"),
            Param::reduced("mu", self.mu, "1", Some(1.0), "1"),
            Param::reduced("time_unit", 1.0, "sqrt(D/g)", s.time_s(), "s"),
            Param::reduced("velocity_unit", 1.0, "sqrt(g D)", s.velocity_m_s(), "m/s"),
            Param::reduced("energy_unit", 1.0, "m g D", s.energy_j(), "J"),
        ];
        if let Some(e) = self.restitution {
            p.push(Param::reduced("restitution", e, "1", Some(1.0), "1"));
        }
        if let Some(t) = self.temperature {
            p.push(Param::reduced("temperature", t, "m g D", s.energy_j(), "J"));
        }
        for q in &self.params {
            if !p.iter().any(|x| x.name == q.name) {
                p.push(q.clone());
            }
        }
        p
    }
}

/// Arrow schema of the `runs` table (see `docs/data-model.md`).
pub fn runs_schema() -> SchemaRef {
    let f = |n: &str, t: DataType, null: bool| Field::new(n, t, null);
    use DataType::{Boolean, Float64, Int64, UInt64, Utf8};
    Arc::new(Schema::new(vec![
        f("run", Utf8, false),
        f("status", Utf8, false),
        f("source_kind", Utf8, false),
        f("source", Utf8, false),
        f("source_format", Utf8, false),
        f("param_set", Utf8, true),
        f("n_particles", Int64, false),
        f("diameter_m", Float64, true),
        f("mass_kg", Float64, true),
        f("gravity_m_s2", Float64, true),
        f("width_d", Float64, false),
        f("width_m", Float64, true),
        f("mu", Float64, false),
        f("boundary", Utf8, false),
        f("restitution", Float64, true),
        f("temperature", Float64, true),
        f("temperature_j", Float64, true),
        f("time_unit_s", Float64, true),
        f("energy_unit_j", Float64, true),
        f("params_json", Utf8, false),
        f("scene_json", Utf8, true),
        f("seed", UInt64, true),
        f("frostbed_version", Utf8, false),
        f("engine_code", Utf8, true),
        f("created_at", Utf8, false),
        f("created_unix_ms", Int64, false),
        f("content_hash", Utf8, true),
        f("with_omega", Boolean, false),
        f("n_snapshots", Int64, false),
        f("n_rows", Int64, false),
        f("t_first", Float64, true),
        f("t_last", Float64, true),
    ]))
}

/// Units of the `runs` columns.
pub const RUNS_UNITS: &[(&str, &str)] = &[
    ("n_particles", "1"),
    ("diameter_m", "m"),
    ("mass_kg", "kg"),
    ("gravity_m_s2", "m/s^2"),
    ("width_d", "D"),
    ("width_m", "m"),
    ("mu", "1"),
    ("restitution", "1"),
    ("temperature", "m g D"),
    ("temperature_j", "J"),
    ("time_unit_s", "s"),
    ("energy_unit_j", "J"),
    ("created_unix_ms", "ms"),
    ("t_first", "sqrt(D/g)"),
    ("t_last", "sqrt(D/g)"),
];

/// Refuse an entry with a non-finite number: JSON (`params_json`) has no NaN or
/// infinity, and such an entry could not be read back.
fn check_finite(e: &RunEntry) -> Result<()> {
    let mut nums: Vec<(String, Option<f64>)> = vec![
        ("t_first".into(), e.t_first),
        ("t_last".into(), e.t_last),
        ("time_unit_s".into(), e.scales.time_s()),
        ("energy_unit_j".into(), e.scales.energy_j()),
    ];
    for p in e.all_params() {
        nums.push((p.name.clone(), Some(p.reduced)));
        nums.push((format!("{} (SI)", p.name), p.si));
    }
    match nums
        .into_iter()
        .find(|(_, v)| v.is_some_and(|x| !x.is_finite()))
    {
        Some((name, Some(v))) => Err(StoreError::Meta(format!(
            "run `{}`: field `{name}` is not finite ({v}); the catalog holds finite numbers only",
            e.run
        ))),
        _ => Ok(()),
    }
}

/// The `runs` rows of `entries`, in order (schema [`runs_schema`]).
pub fn entries_batch(entries: &[RunEntry]) -> Result<RecordBatch> {
    for e in entries {
        check_finite(e)?;
    }
    let s = |f: &dyn Fn(&RunEntry) -> String| -> ArrayRef {
        Arc::new(StringArray::from_iter_values(entries.iter().map(f)))
    };
    let os = |f: &dyn Fn(&RunEntry) -> Option<&str>| -> ArrayRef {
        Arc::new(entries.iter().map(f).collect::<StringArray>())
    };
    let f = |f: &dyn Fn(&RunEntry) -> Option<f64>| -> ArrayRef {
        Arc::new(entries.iter().map(f).collect::<Float64Array>())
    };
    let i = |f: &dyn Fn(&RunEntry) -> i64| -> ArrayRef {
        Arc::new(Int64Array::from_iter_values(entries.iter().map(f)))
    };
    let name = |v: serde_json::Result<serde_json::Value>| {
        v.ok()
            .and_then(|v| v.as_str().map(str::to_string))
            .unwrap_or_default()
    };
    let cols: Vec<ArrayRef> = vec![
        s(&|e| e.run.clone()),
        s(&|e| name(serde_json::to_value(e.status))),
        s(&|e| name(serde_json::to_value(e.source_kind))),
        s(&|e| e.source.clone()),
        s(&|e| e.source_format.clone()),
        os(&|e| e.param_set.as_deref()),
        i(&|e| e.n_particles as i64),
        f(&|e| e.scales.diameter_m),
        f(&|e| e.scales.mass_kg),
        f(&|e| e.scales.gravity_m_s2),
        f(&|e| Some(e.width_d)),
        f(&|e| e.scales.length_m().map(|d| d * e.width_d)),
        f(&|e| Some(e.mu)),
        s(&|e| e.boundary.clone()),
        f(&|e| e.restitution),
        f(&|e| e.temperature),
        f(&|e| {
            e.temperature
                .and_then(|t| e.scales.energy_j().map(|u| t * u))
        }),
        f(&|e| e.scales.time_s()),
        f(&|e| e.scales.energy_j()),
        s(&|e| serde_json::to_string(&e.all_params()).unwrap_or_else(|_| "[]".into())),
        os(&|e| e.scene_json.as_deref()),
        Arc::new(entries.iter().map(|e| e.seed).collect::<UInt64Array>()),
        s(&|e| e.frostbed_version.clone()),
        os(&|e| e.engine_code.as_deref()),
        s(&|e| e.created_at.clone()),
        i(&|e| e.created_unix_ms),
        os(&|e| e.content_hash.as_deref()),
        Arc::new(
            entries
                .iter()
                .map(|e| Some(e.with_omega))
                .collect::<BooleanArray>(),
        ),
        i(&|e| e.n_snapshots as i64),
        i(&|e| e.n_rows as i64),
        f(&|e| e.t_first),
        f(&|e| e.t_last),
    ];
    Ok(RecordBatch::try_new(runs_schema(), cols)?)
}

/// Check a run id: `[A-Za-z][A-Za-z0-9_.-]*`, at most 100 characters. A leading letter
/// keeps hive-partition type inference from reading ids as numbers.
pub fn check_run_id(run: &str) -> Result<()> {
    let bad = |reason: &str| {
        Err(StoreError::BadName {
            name: run.to_string(),
            reason: reason.to_string(),
        })
    };
    if run.is_empty() || run.len() > 100 {
        return bad("run ids have 1 to 100 characters");
    }
    if !run.starts_with(|c: char| c.is_ascii_alphabetic()) {
        return bad("run ids start with a letter");
    }
    if !run
        .chars()
        .all(|c| c.is_ascii_alphanumeric() || "_.-".contains(c))
    {
        return bad("run ids use only letters, digits, `_`, `.` and `-`");
    }
    Ok(())
}

/// Path of a run's catalog file.
pub fn entry_path(runs_dir: &Path, run: &str) -> PathBuf {
    runs_dir.join(format!("{run}.parquet"))
}

/// Build the catalog file for `e` under a temporary name next to `final_path`.
/// Commit it with [`AtomicFile::commit`] (replace) or `commit_with(.., false)`.
pub fn stage_entry(
    final_path: &Path,
    e: &RunEntry,
) -> Result<(AtomicFile, std::io::BufWriter<std::fs::File>)> {
    check_run_id(&e.run)?;
    if let Some(dir) = final_path.parent() {
        create_dir_all_synced(dir)?;
    }
    let schema = runs_schema();
    let units = super::schema::units_for(&schema, RUNS_UNITS);
    let mut meta = file_metadata(RUNS, Some(&e.run), &units, e.scene_json.as_deref());
    meta.push((
        ENTRY_KEY.to_string(),
        serde_json::to_string(e).map_err(|err| StoreError::Meta(err.to_string()))?,
    ));
    let props = writer_properties(&schema, &WriterOptions::default(), &meta)?;
    let mut atomic = AtomicFile::create(final_path)?;
    let temp = atomic.temp_path().to_path_buf();
    let pw = |err| StoreError::ParquetWrite {
        path: temp.clone(),
        source: err,
    };
    let mut w = ArrowWriter::try_new(atomic.take_writer(), schema, Some(props)).map_err(pw)?;
    w.write(&entries_batch(std::slice::from_ref(e))?)
        .map_err(pw)?;
    let inner = super::footer::close(w, &temp)?;
    Ok((atomic, inner))
}

/// Write (or replace) a run's catalog entry atomically.
pub fn write_entry(runs_dir: &Path, e: &RunEntry) -> Result<PathBuf> {
    let (atomic, w) = stage_entry(&entry_path(runs_dir, &e.run), e)?;
    atomic.commit_with(w, true)
}

/// Read one catalog file.
pub fn read_entry(path: &Path) -> Result<RunEntry> {
    let json = metadata_value(path, ENTRY_KEY)?.ok_or_else(|| StoreError::Schema {
        table: RUNS.into(),
        reason: format!("{}: no `{ENTRY_KEY}` metadata", path.display()),
    })?;
    serde_json::from_str(&json).map_err(|e| StoreError::Schema {
        table: RUNS.into(),
        reason: format!("{}: {e}", path.display()),
    })
}
