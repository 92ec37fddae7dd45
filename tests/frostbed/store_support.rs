//! Helpers for the store tests: temporary directories, synthetic snapshot data in every
//! input format, running the binary, and hashing a store tree.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::Arc;

use arrow::array::{ArrayRef, Float64Array, Int64Array, RecordBatch};
use arrow::datatypes::{DataType, Field, Schema};
use sha2::{Digest, Sha256};

/// A directory removed on drop.
pub struct TempDir(pub PathBuf);

impl TempDir {
    pub fn new(tag: &str) -> Self {
        static N: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
        let n = N.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        let p =
            std::env::temp_dir().join(format!("frostbed-test-{tag}-{}-{n}", std::process::id()));
        let _ = std::fs::remove_dir_all(&p);
        std::fs::create_dir_all(&p).unwrap();
        TempDir(p)
    }
    pub fn join(&self, s: &str) -> PathBuf {
        self.0.join(s)
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// One particle row: `(id, x, z, vx, vz)`, reduced units.
pub type Row = (i64, f64, f64, f64, f64);

/// Snapshots `(t, rows)`.
pub type Data = Vec<(f64, Vec<Row>)>;

/// `snaps` valid, non-overlapping snapshots of `n` disks; `seed` varies the values.
pub fn make_data(snaps: usize, n: usize, seed: u64, t0: f64) -> Data {
    let mut s = seed
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407)
        | 1;
    let mut u = move || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        (s >> 11) as f64 / (1u64 << 53) as f64
    };
    (0..snaps)
        .map(|k| {
            let t = t0 + 0.25 * k as f64;
            let rows = (0..n)
                .map(|i| {
                    let x = 1.0 + 2.0 * (i % 10) as f64 + 0.4 * (u() - 0.5);
                    let z = 0.5 + 2.0 * (i / 10) as f64 + 0.4 * u();
                    (i as i64, x, z, u() - 0.5, u() - 0.5)
                })
                .collect();
            (t, rows)
        })
        .collect()
}

/// CSV with header `t,id,x,z,vx,vz`, every value scaled by the given factors.
pub fn csv_text(d: &Data, header: bool) -> String {
    let mut s = String::new();
    if header {
        s.push_str("t,id,x,z,vx,vz\n");
    }
    for (t, rows) in d {
        for (id, x, z, vx, vz) in rows {
            s.push_str(&format!("{t},{id},{x},{z},{vx},{vz}\n"));
        }
    }
    s
}

/// A LAMMPS dump (x–y plane, box [xlo, xlo+20] × [ylo, ylo+100]), with ITEM: TIME.
pub fn lammps_text(d: &Data, xlo: f64, ylo: f64) -> String {
    lammps_text_opts(d, xlo, ylo, true)
}

/// A LAMMPS dump, with or without `ITEM: TIME` (steps are 100 apart).
pub fn lammps_text_opts(d: &Data, xlo: f64, ylo: f64, with_time: bool) -> String {
    let mut s = String::new();
    for (k, (t, rows)) in d.iter().enumerate() {
        if with_time {
            s.push_str(&format!("ITEM: TIME\n{t}\n"));
        }
        s.push_str(&format!(
            "ITEM: TIMESTEP\n{}\nITEM: NUMBER OF ATOMS\n{}\n",
            k * 100,
            rows.len()
        ));
        s.push_str(&format!(
            "ITEM: BOX BOUNDS pp fm pp\n{xlo} {}\n{ylo} {}\n-0.5 0.5\n",
            xlo + 20.0,
            ylo + 100.0
        ));
        s.push_str("ITEM: ATOMS id type x y z vx vy vz\n");
        for (id, x, z, vx, vz) in rows {
            s.push_str(&format!("{id} 1 {} {} 0 {vx} {vz} 0\n", x + xlo, z + ylo));
        }
    }
    s
}

/// Parquet in our schema.
pub fn write_parquet(path: &Path, d: &Data) {
    let schema = Arc::new(Schema::new(
        ["t", "id", "x", "z", "vx", "vz"]
            .iter()
            .map(|n| {
                Field::new(
                    *n,
                    if *n == "id" {
                        DataType::Int64
                    } else {
                        DataType::Float64
                    },
                    false,
                )
            })
            .collect::<Vec<_>>(),
    ));
    let mut cols: [Vec<f64>; 5] = Default::default();
    let mut ids = Vec::new();
    for (t, rows) in d {
        for (id, x, z, vx, vz) in rows {
            cols[0].push(*t);
            ids.push(*id);
            cols[1].push(*x);
            cols[2].push(*z);
            cols[3].push(*vx);
            cols[4].push(*vz);
        }
    }
    let [t, x, z, vx, vz] = cols;
    let arrays: Vec<ArrayRef> = vec![
        Arc::new(Float64Array::from(t)),
        Arc::new(Int64Array::from(ids)),
        Arc::new(Float64Array::from(x)),
        Arc::new(Float64Array::from(z)),
        Arc::new(Float64Array::from(vx)),
        Arc::new(Float64Array::from(vz)),
    ];
    let batch = RecordBatch::try_new(schema.clone(), arrays).unwrap();
    let f = std::fs::File::create(path).unwrap();
    let mut w = parquet::arrow::ArrowWriter::try_new(f, schema, None).unwrap();
    w.write(&batch).unwrap();
    w.close().unwrap();
}

/// The binary.
pub fn frostbed() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_frostbed"));
    c.env_remove("FROSTBED_STORE");
    c
}

/// Run with `--store store` appended; returns the output.
/// Start `cmd` with slow writes (row groups of `rows` rows, 20 ms each), so that
/// concurrent writers overlap; its output piped.
pub fn spawn_slow(mut cmd: Command, rows: &str) -> std::process::Child {
    cmd.env("FROSTBED_TEST_ROW_GROUP_ROWS", rows)
        .env("FROSTBED_TEST_ROW_GROUP_DELAY_MS", "20")
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap()
}

pub fn run(store: &Path, args: &[&str]) -> Output {
    let mut c = frostbed();
    c.args(args).arg("--store").arg(store);
    c.output().expect("running frostbed")
}

/// Run and require success; returns stdout.
pub fn ok(store: &Path, args: &[&str]) -> String {
    let o = run(store, args);
    assert!(
        o.status.success(),
        "frostbed {args:?} failed: {}\n{}",
        String::from_utf8_lossy(&o.stderr),
        String::from_utf8_lossy(&o.stdout)
    );
    String::from_utf8(o.stdout).unwrap()
}

/// `SELECT …` as JSON rows.
pub fn query(store: &Path, sql: &str) -> Vec<serde_json::Value> {
    let out = ok(store, &["query", sql, "--format", "json"]);
    serde_json::from_str(&out).unwrap_or_else(|e| panic!("bad JSON from query {sql}: {e}\n{out}"))
}

/// A single integer from a query's first row and column.
pub fn scalar_i64(store: &Path, sql: &str) -> i64 {
    let rows = query(store, sql);
    let obj = rows[0].as_object().unwrap();
    obj.values().next().unwrap().as_i64().unwrap_or(0)
}

/// Hash of a directory tree: every path (dirs too) and every file's bytes.
pub fn tree_hash(dir: &Path) -> String {
    fn walk(base: &Path, dir: &Path, h: &mut Sha256) {
        let Ok(rd) = std::fs::read_dir(dir) else {
            return;
        };
        let mut entries: Vec<_> = rd.flatten().map(|e| e.path()).collect();
        entries.sort();
        for p in entries {
            let rel = p.strip_prefix(base).unwrap().to_string_lossy().into_owned();
            h.update(rel.as_bytes());
            h.update([0u8]);
            if p.is_dir() {
                h.update(b"/dir\0");
                walk(base, &p, h);
            } else {
                h.update(std::fs::read(&p).unwrap());
                h.update([1u8]);
            }
        }
    }
    let mut h = Sha256::new();
    walk(dir, dir, &mut h);
    h.finalize().iter().map(|b| format!("{b:02x}")).collect()
}

/// Temporary files and staged transactions left under `dir`.
pub fn leftovers(dir: &Path) -> Vec<String> {
    fn walk(dir: &Path, out: &mut Vec<String>) {
        let Ok(rd) = std::fs::read_dir(dir) else {
            return;
        };
        for e in rd.flatten() {
            let n = e.file_name().to_string_lossy().into_owned();
            let in_staging = dir.file_name().is_some_and(|d| d == ".staging");
            if n.contains(".tmp-") || in_staging {
                out.push(e.path().display().to_string());
            }
            if e.path().is_dir() {
                walk(&e.path(), out);
            }
        }
    }
    let mut out = Vec::new();
    walk(dir, &mut out);
    out
}

/// `append FILE --width 20 EXTRA…`, required to succeed.
pub fn append_ok(store: &Path, file: &Path, extra: &[&str]) -> String {
    let mut args = vec!["append", file.to_str().unwrap(), "--width", "20"];
    args.extend_from_slice(extra);
    ok(store, &args)
}

/// Tiny deterministic RNG for kill times (a 64-bit LCG; the tests need a reproducible
/// spread of times, not statistical quality).
pub struct Lcg(pub u64);

impl Lcg {
    /// The next value in `[0, 1)`.
    pub fn unit(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}
