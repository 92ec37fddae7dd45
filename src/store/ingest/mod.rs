//! # Ingest: `append` of snapshot data from other codes
//!
//! Formats ([`InputFormat`], chosen by extension or `--format`): Parquet in our schema
//! ([`parquet_in`]), CSV with a header ([`csv`]), LAMMPS text dumps ([`lammps`]).
//!
//! Units: input values are in reduced units (`--units reduced`, the default) or SI
//! (`--units si`, which needs `D` and `g`: lengths are divided by `D`, times by
//! `sqrt(D/g)`, velocities by `sqrt(g D)`, angular velocities multiplied by `sqrt(D/g)`).
//!
//! An append has two passes over every input, so that **everything is validated
//! before anything is written** and memory stays bounded by one snapshot:
//! 1. parse + [`validate`] + content hash; any error aborts with nothing written;
//! 2. parse again, stream into a staged partition ([`crate::store::txn`]), check the
//!    hash again (the file must not change in between), commit all runs at once.
//!
//! Each input file becomes one imported run, with id `imp-<first 16 hex digits of the
//! content hash>` unless `--run` names it. A file whose content hash is already in the
//! catalog is skipped and reported as already present.
//!
//! Before committing, `append` takes the writer lock of every run it writes
//! ([`crate::store::lock`]; waiting up to 30 s, or `FROSTBED_TEST_LOCK_WAIT_MS`, for
//! another append to finish) and checks the catalog again under the locks: a run that
//! another process committed meanwhile is already present (same content hash) or a
//! conflict (different content), and data of a run id without a catalog entry is
//! orphaned and removed ([`Store::remove_orphan_data`]). "Already present" thus always
//! means that the catalog entry and the data are the file's.

pub mod csv;
pub mod lammps;
pub mod meta;
pub mod parquet_in;
pub mod validate;

use std::path::{Path, PathBuf};

pub use meta::RunMeta;
pub use validate::{BoxSpec, Validated, Validator};

use super::catalog::{RunEntry, RunStatus, SourceKind};
use super::error::{Location, Result, StoreError};
use super::hash::ContentHasher;
use super::schema::SNAPSHOTS;
use super::txn::{MoveOutcome, Txn};
use super::writer::{SnapshotWriter, TableWriter, WriterOptions};
use super::Store;

/// How the 1-based locations of a snapshot's rows are counted.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RowKind {
    /// Data rows (CSV without header, Parquet).
    Row,
    /// Lines of a text file (LAMMPS).
    Line,
}

/// One snapshot in reduced units, with where it came from.
#[derive(Debug, Clone)]
pub struct Snapshot {
    /// Time, `sqrt(D/g)`.
    pub t: f64,
    /// Particle ids.
    pub id: Vec<i64>,
    /// Positions, `D`.
    pub x: Vec<f64>,
    /// Heights above the floor, `D`.
    pub z: Vec<f64>,
    /// Velocities, `sqrt(g D)`.
    pub vx: Vec<f64>,
    /// Velocities, `sqrt(g D)`.
    pub vz: Vec<f64>,
    /// Angular velocities, `sqrt(g/D)`, for rough disks.
    pub omega: Option<Vec<f64>>,
    /// 1-based index of the snapshot in its file.
    pub index: u64,
    /// 1-based row or line of its first particle.
    pub first_loc: u64,
    /// Whether `first_loc` counts rows or lines.
    pub row_kind: RowKind,
}

impl Snapshot {
    fn with_capacity(n: usize, omega: bool) -> Self {
        Snapshot {
            t: 0.0,
            id: Vec::with_capacity(n),
            x: Vec::with_capacity(n),
            z: Vec::with_capacity(n),
            vx: Vec::with_capacity(n),
            vz: Vec::with_capacity(n),
            omega: omega.then(|| Vec::with_capacity(n)),
            index: 0,
            first_loc: 0,
            row_kind: RowKind::Row,
        }
    }
}

/// A stream of snapshots from one input.
pub type SnapshotIter = Box<dyn Iterator<Item = Result<Snapshot>>>;

/// Input-unit → reduced-unit conversion (reduced = input / scale).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Convert {
    /// Length scale `D` in input units.
    pub length: f64,
    /// Time scale `sqrt(D/g)` in input units.
    pub time: f64,
    /// Velocity scale `sqrt(g D)` in input units.
    pub velocity: f64,
    /// Angular-velocity scale `sqrt(g/D)` in input units.
    pub omega: f64,
}

impl Convert {
    /// Identity (input already reduced).
    pub const REDUCED: Convert = Convert {
        length: 1.0,
        time: 1.0,
        velocity: 1.0,
        omega: 1.0,
    };
    /// From SI with `D` in m and `g` in m/s².
    pub fn si(d: f64, g: f64) -> Self {
        Convert {
            length: d,
            time: (d / g).sqrt(),
            velocity: (g * d).sqrt(),
            omega: (g / d).sqrt(),
        }
    }
    fn length(&self, v: f64) -> f64 {
        v / self.length
    }
    fn time(&self, v: f64) -> f64 {
        v / self.time
    }
    fn velocity(&self, v: f64) -> f64 {
        v / self.velocity
    }
    fn omega(&self, v: f64) -> f64 {
        v / self.omega
    }
}

/// Groups consecutive rows with the same `t` into snapshots.
#[derive(Debug)]
pub struct RowGrouper {
    cur: Option<Snapshot>,
    omega: bool,
    conv: Convert,
    index: u64,
}

impl RowGrouper {
    fn new(omega: bool, conv: Convert) -> Self {
        RowGrouper {
            cur: None,
            omega,
            conv,
            index: 0,
        }
    }

    /// Add a row (input units); returns the previous snapshot when `t` changes.
    fn push(&mut self, row: u64, t: f64, id: i64, v: [f64; 4], omega: f64) -> Option<Snapshot> {
        // `+ 0.0` stores -0 as +0, so equal times have equal bits and are compared by
        // them (NaN, rejected by the validator, groups by bits too).
        let t = self.conv.time(t) + 0.0;
        let mut done = None;
        if self
            .cur
            .as_ref()
            .is_some_and(|c| c.t.to_bits() != t.to_bits())
        {
            done = self.cur.take();
        }
        let c = self.conv;
        let cur = self.cur.get_or_insert_with(|| {
            self.index += 1;
            let mut s = Snapshot::with_capacity(1024, self.omega);
            s.t = t;
            s.index = self.index;
            s.first_loc = row;
            s
        });
        cur.id.push(id);
        cur.x.push(c.length(v[0]));
        cur.z.push(c.length(v[1]));
        cur.vx.push(c.velocity(v[2]));
        cur.vz.push(c.velocity(v[3]));
        if let Some(o) = cur.omega.as_mut() {
            o.push(c.omega(omega));
        }
        done
    }

    fn flush(&mut self) -> Option<Snapshot> {
        self.cur.take()
    }
}

/// Input formats.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum InputFormat {
    /// Parquet in our snapshot schema.
    Parquet,
    /// CSV with a header.
    Csv,
    /// LAMMPS text dump.
    Lammps,
}

impl InputFormat {
    /// Guess from the extension: `.parquet`/`.pq`, `.csv`, `.dump`/`.lammpstrj`/`.lammps`/`.lmp`.
    pub fn from_path(path: &Path) -> Option<Self> {
        let ext = path.extension()?.to_str()?.to_ascii_lowercase();
        match ext.as_str() {
            "parquet" | "pq" => Some(InputFormat::Parquet),
            "csv" => Some(InputFormat::Csv),
            "dump" | "lammpstrj" | "lammps" | "lmp" => Some(InputFormat::Lammps),
            _ => None,
        }
    }
    /// Lower-case name.
    pub fn name(&self) -> &'static str {
        match self {
            InputFormat::Parquet => "parquet",
            InputFormat::Csv => "csv",
            InputFormat::Lammps => "lammps",
        }
    }
}

/// One input file, resolved: format, conversion, box.
#[derive(Debug, Clone)]
pub struct Input {
    /// The file.
    pub path: PathBuf,
    /// Its format.
    pub format: InputFormat,
    conv: Convert,
    dt: Option<f64>,
    spec: BoxSpec,
}

impl Input {
    /// Resolve a file against the metadata: check the path, pick the format, the unit
    /// conversion and the box (LAMMPS boxes fill in what the metadata leaves out).
    pub fn resolve(path: &Path, meta: &RunMeta) -> Result<Self> {
        if path.to_str().is_none() {
            return Err(StoreError::invalid(
                path,
                Location::File,
                "path",
                "the file name is not valid UTF-8 (it could not be recorded in the catalog); rename the file",
            ));
        }
        if !path.is_file() {
            let reason = if path.exists() {
                "not a regular file"
            } else {
                "no such file"
            };
            return Err(StoreError::invalid(path, Location::File, "path", reason));
        }
        let format = match meta.format {
            Some(f) => f,
            None => InputFormat::from_path(path).ok_or_else(|| {
                StoreError::invalid(
                    path,
                    Location::File,
                    "format",
                    "unknown extension: use .parquet, .csv, .dump/.lammpstrj, or --format",
                )
            })?,
        };
        meta.check(path)?;
        let conv = meta.convert()?;
        let mut spec = meta.box_spec()?;
        if format == InputFormat::Lammps {
            if let Some(b) = lammps::probe_box(path)? {
                if spec.width.is_none() && spec.mu.is_none() {
                    spec.width = Some(b.width / conv.length);
                }
                if meta.boundary.is_none() {
                    if let Some(p) = b.periodic_x {
                        spec.periodic = p;
                    }
                }
            }
        }
        Ok(Input {
            path: path.to_path_buf(),
            format,
            conv,
            dt: meta.lammps_dt,
            spec,
        })
    }

    /// Open the file as a stream of snapshots.
    pub fn open(&self) -> Result<SnapshotIter> {
        match self.format {
            InputFormat::Parquet => parquet_in::open(&self.path, self.conv),
            InputFormat::Csv => csv::open(&self.path, self.conv),
            InputFormat::Lammps => lammps::open(&self.path, self.conv, self.dt),
        }
    }

    /// Pass 1: validate every snapshot and hash the content.
    pub fn validate(&self) -> Result<Validated> {
        let mut v = Validator::new(&self.path, self.spec.clone());
        for s in self.open()? {
            v.push(&s?)?;
        }
        v.finish()
    }

    /// Whether the side boundary is periodic.
    pub fn periodic(&self) -> bool {
        self.spec.periodic
    }
}

/// The result of appending one file.
#[derive(Debug, Clone)]
pub struct AppendOutcome {
    /// The input file.
    pub path: PathBuf,
    /// The run it became (or already was).
    pub run: String,
    /// Rows in the file.
    pub rows: u64,
    /// Snapshots in the file.
    pub snapshots: u64,
    /// True if the content was already in the store (nothing written).
    pub already_present: bool,
    /// Content hash.
    pub content_hash: String,
}

/// Append `files` to `store` as imported runs described by `meta`: all are validated
/// first, then written in one all-or-none transaction. See the module docs.
pub fn append(
    store: &Store,
    files: &[PathBuf],
    meta: &RunMeta,
    options: WriterOptions,
) -> Result<Vec<AppendOutcome>> {
    if files.is_empty() {
        return Err(StoreError::Meta("no input files".into()));
    }
    if meta.run.is_some() && files.len() > 1 {
        return Err(StoreError::Meta(
            "--run names one run: give one file, or no --run".into(),
        ));
    }
    if let Some(r) = &meta.run {
        super::catalog::check_run_id(r)?;
    }
    // Pass 1.
    let mut checked = Vec::new();
    for f in files {
        let input = Input::resolve(f, meta)?;
        let v = input.validate()?;
        checked.push((input, v));
    }
    let mut outcomes = Vec::new();
    let mut todo = Vec::new();
    for (input, v) in checked {
        let run = meta
            .run
            .clone()
            .unwrap_or_else(|| format!("imp-{}", &v.content_hash[7..23]));
        // Already in the store (the content-hash index, checked against the catalog), or
        // earlier in this append.
        let dup = match store.find_content(&v.content_hash)? {
            Some(e) => Some(e.run),
            None => outcomes
                .iter()
                .chain(
                    todo.iter()
                        .map(|(_, _, o): &(Input, Validated, AppendOutcome)| o),
                )
                .find(|o| o.content_hash == v.content_hash)
                .map(|o| o.run.clone()),
        };
        let dup = match dup {
            Some(d) => Some(d),
            None => match store.find_run(&run)? {
                Some(e) if e.content_hash.as_deref() == Some(v.content_hash.as_str()) => {
                    Some(e.run)
                }
                Some(e) => {
                    return Err(StoreError::RunConflict {
                        run,
                        existing: format!(
                            "its content hash is {}",
                            e.content_hash.as_deref().unwrap_or("unknown")
                        ),
                    })
                }
                None => None,
            },
        };
        let o = AppendOutcome {
            path: input.path.clone(),
            run: dup.clone().unwrap_or(run),
            rows: v.rows,
            snapshots: v.snapshots,
            already_present: dup.is_some(),
            content_hash: v.content_hash.clone(),
        };
        if dup.is_some() {
            outcomes.push(o);
        } else {
            todo.push((input, v, o));
        }
    }
    if todo.is_empty() {
        return Ok(outcomes);
    }
    // Pass 2, staged.
    let mut txn = Txn::begin(store.root())?;
    for (input, v, o) in &todo {
        let staged = txn.dir().join(SNAPSHOTS).join(format!("run={}", o.run));
        let schema = super::schema::snapshot_schema(v.with_omega);
        let units = super::schema::units_for(&schema, super::schema::SNAPSHOT_UNITS);
        let scene = meta.scene_json();
        let kv = super::schema::file_metadata(SNAPSHOTS, Some(&o.run), &units, scene.as_deref());
        let mut opts = options.clone();
        opts.rows_per_file = usize::MAX / 2;
        let tw = TableWriter::new(&staged, SNAPSHOTS, schema, &kv, opts)?;
        let mut w = SnapshotWriter::new(tw, v.with_omega)?;
        let mut h = ContentHasher::new(v.with_omega);
        for s in input.open()? {
            let s = s?;
            let n = s.id.len();
            h.push_columns(
                &vec![s.t; n],
                &s.id,
                &s.x,
                &s.z,
                &s.vx,
                &s.vz,
                s.omega.as_deref(),
            );
            w.push_snapshot(s.t, &s.id, &s.x, &s.z, &s.vx, &s.vz, s.omega.as_deref())?;
        }
        if h.finish() != v.content_hash {
            return Err(StoreError::invalid(
                &input.path,
                Location::File,
                "file",
                "the file changed while it was being appended",
            ));
        }
        w.finish()?;
        let entry = meta.entry(&o.run, input, v)?;
        debug_assert_eq!(entry.status, RunStatus::Complete);
        let cat = txn
            .dir()
            .join(super::schema::RUNS)
            .join(format!("{}.parquet", o.run));
        super::catalog::write_entry(cat.parent().unwrap_or(txn.dir()), &entry)?;
        txn.add_move(
            &staged,
            &Path::new(SNAPSHOTS).join(format!("run={}", o.run)),
        )?;
        txn.add_move(
            &cat,
            &Path::new(super::schema::RUNS).join(format!("{}.parquet", o.run)),
        )?;
    }
    let locks = lock_and_recheck(store, &todo)?;
    // Indexed before the entries become visible ([`crate::store::index`]).
    for (_, _, o) in &todo {
        store.index_content(&o.content_hash, &o.run)?;
    }
    let moved = txn.commit()?;
    for (k, (_, _, mut o)) in todo.into_iter().enumerate() {
        let present = |i: usize| moved.get(i) == Some(&MoveOutcome::AlreadyPresent);
        if present(2 * k) && present(2 * k + 1) {
            o.already_present = true;
        }
        outcomes.push(o);
    }
    drop(locks);
    super::compact::maybe_compact(store.root(), None);
    Ok(outcomes)
}

/// Take the writer lock of every run to be written and check the catalog again under
/// them; see the module docs.
fn lock_and_recheck(
    store: &Store,
    todo: &[(Input, Validated, AppendOutcome)],
) -> Result<Vec<super::RunLock>> {
    let wait = std::env::var("FROSTBED_TEST_LOCK_WAIT_MS")
        .ok()
        .and_then(|v| v.parse().ok())
        .map_or(
            std::time::Duration::from_secs(30),
            std::time::Duration::from_millis,
        );
    let mut runs: Vec<&AppendOutcome> = todo.iter().map(|(_, _, o)| o).collect();
    runs.sort_by(|a, b| a.run.cmp(&b.run));
    let mut locks = Vec::new();
    for o in runs {
        let lock = store.lock_run_wait(&o.run, wait)?;
        match store.find_run(&o.run)? {
            Some(e) if e.content_hash.as_deref() == Some(o.content_hash.as_str()) => {}
            Some(e) => {
                return Err(StoreError::RunConflict {
                    run: o.run.clone(),
                    existing: format!(
                        "its content hash is {}",
                        e.content_hash.as_deref().unwrap_or("unknown")
                    ),
                })
            }
            None => {
                store.remove_orphan_data(&lock)?;
            }
        }
        locks.push(lock);
    }
    Ok(locks)
}

/// Build the catalog entry of an imported run.
pub(crate) fn imported_entry(run: &str, input: &Input, v: &Validated, meta: &RunMeta) -> RunEntry {
    let source = match &meta.source_code {
        Some(code) => format!("{code}: {}", input.path.display()),
        None => input.path.display().to_string(),
    };
    let boundary = if input.periodic() {
        "periodic"
    } else {
        "walls"
    };
    let mut e = RunEntry::new(
        run,
        SourceKind::Imported,
        &source,
        input.format.name(),
        v.n_particles,
        v.width,
        boundary,
        meta.scales(),
    );
    e.status = RunStatus::Complete;
    e.content_hash = Some(v.content_hash.clone());
    e.with_omega = v.with_omega;
    e.n_rows = v.rows;
    e.n_snapshots = v.snapshots;
    e.t_first = Some(v.t_range.0);
    e.t_last = Some(v.t_range.1);
    e
}
