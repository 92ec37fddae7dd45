//! Helpers shared by the integration tests.
#![allow(dead_code)]

use std::process::{Command, Output};

/// The checkout under test: `CARGO_MANIFEST_DIR` as `cargo test` sets it when the tests
/// run, else as it was at build time. The two differ when clones share a target directory
/// and cargo reuses a build made from another clone.
pub fn repo() -> std::path::PathBuf {
    std::env::var_os("CARGO_MANIFEST_DIR")
        .map(std::path::PathBuf::from)
        .unwrap_or_else(|| env!("CARGO_MANIFEST_DIR").into())
}

/// Run the `frostbed` binary with `args`.
pub fn frostbed(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_frostbed"))
        .args(args)
        .output()
        .expect("run frostbed")
}

/// Run and parse stdout as JSON, asserting success.
pub fn frostbed_json(args: &[&str]) -> serde_json::Value {
    let out = frostbed(args);
    assert!(
        out.status.success(),
        "frostbed {args:?} failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("valid JSON")
}

/// Relative difference `|a/b - 1|` (absolute when `b == 0`).
pub fn rel(a: f64, b: f64) -> f64 {
    if b == 0.0 {
        a.abs()
    } else {
        ((a - b) / b).abs()
    }
}

/// Adaptive Gauss–Kronrod (7–15) quadrature of `f` on `[a, b]` to absolute tolerance `tol`.
// The nodes are quoted as published (33 digits).
#[allow(clippy::excessive_precision)]
pub fn integrate(f: &dyn Fn(f64) -> f64, a: f64, b: f64, tol: f64) -> f64 {
    const XK: [f64; 8] = [
        0.991455371120812639206854697526329,
        0.949107912342758524526189684047851,
        0.864864423359769072789712788640926,
        0.741531185599394439863864773280788,
        0.586087235467691130294144845693013,
        0.405845151377397166906606412076961,
        0.207784955007898467600689403773245,
        0.000000000000000000000000000000000,
    ];
    const WK: [f64; 8] = [
        0.022935322010529224963732008058970,
        0.063092092629978553290700663189204,
        0.104790010322250183839876322541518,
        0.140653259715525918745189590510238,
        0.169004726639267902826583426598550,
        0.190350578064785409913256402421014,
        0.204432940075298892414161999234649,
        0.209482141084727828012999174891714,
    ];
    const WG: [f64; 4] = [
        0.129484966168869693270611432679082,
        0.279705391489276667901467771423780,
        0.381830050505118944950369775488975,
        0.417959183673469387755102040816327,
    ];
    fn gk(f: &dyn Fn(f64) -> f64, a: f64, b: f64) -> (f64, f64) {
        let (c, h) = (0.5 * (a + b), 0.5 * (b - a));
        let fc = f(c);
        let (mut k, mut g) = (WK[7] * fc, WG[3] * fc);
        for j in 0..7 {
            let x = h * XK[j];
            let s = f(c - x) + f(c + x);
            k += WK[j] * s;
            if j % 2 == 1 {
                g += WG[j / 2] * s;
            }
        }
        (k * h, ((k - g) * h).abs())
    }
    let mut total = 0.0;
    let mut stack = vec![(a, b, tol)];
    while let Some((lo, hi, t)) = stack.pop() {
        let (v, err) = gk(f, lo, hi);
        if err <= t || (hi - lo) <= 1e-15 * (1.0 + lo.abs()) {
            total += v;
        } else {
            let mid = 0.5 * (lo + hi);
            stack.push((lo, mid, 0.5 * t));
            stack.push((mid, hi, 0.5 * t));
        }
    }
    total
}

/// Rewrite a Parquet file in place after `edit` has changed its key-value metadata and
/// its record batches (to make files as another build, or an older one, wrote them).
pub fn rewrite_parquet(
    path: &std::path::Path,
    edit: impl FnOnce(
        &mut Vec<parquet::file::metadata::KeyValue>,
        &mut Vec<arrow::record_batch::RecordBatch>,
    ),
) {
    use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
    let b = ParquetRecordBatchReaderBuilder::try_new(std::fs::File::open(path).unwrap()).unwrap();
    let mut kv = b
        .metadata()
        .file_metadata()
        .key_value_metadata()
        .cloned()
        .unwrap_or_default();
    let mut batches: Vec<_> = b.build().unwrap().map(|r| r.unwrap()).collect();
    edit(&mut kv, &mut batches);
    let props = parquet::file::properties::WriterProperties::builder()
        .set_key_value_metadata(Some(kv))
        .build();
    let tmp = path.with_extension("rewrite");
    write_batches(&tmp, &batches, props);
    std::fs::rename(&tmp, path).unwrap();
}

/// Write record `batches` (at least one) to a new Parquet file at `path` with `props`.
pub fn write_batches(
    path: &std::path::Path,
    batches: &[arrow::record_batch::RecordBatch],
    props: parquet::file::properties::WriterProperties,
) {
    let mut w = parquet::arrow::ArrowWriter::try_new(
        std::fs::File::create(path).unwrap(),
        batches[0].schema(),
        Some(props),
    )
    .unwrap();
    for batch in batches {
        w.write(batch).unwrap();
    }
    w.close().unwrap();
}

/// Every Parquet file under `root`: no column's statistics are declared in the IEEE 754
/// total order, which pyarrow ignores (`frostbed::store::footer`), and every float column
/// has min/max statistics unless all its values are null. Returns how many files were checked.
pub fn assert_float_statistics_readable(root: &std::path::Path) -> usize {
    use parquet::basic::{ColumnOrder, SortOrder, Type};
    use parquet::file::reader::{FileReader, SerializedFileReader};
    fn walk(dir: &std::path::Path, out: &mut Vec<std::path::PathBuf>) {
        for e in std::fs::read_dir(dir).unwrap().flatten() {
            let p = e.path();
            if p.is_dir() {
                walk(&p, out);
            } else if p.extension().is_some_and(|x| x == "parquet") {
                out.push(p);
            }
        }
    }
    let mut files = Vec::new();
    walk(root, &mut files);
    for f in &files {
        let r = SerializedFileReader::new(std::fs::File::open(f).unwrap()).unwrap();
        let md = r.metadata();
        let schema = md.file_metadata().schema_descr();
        let orders = md.file_metadata().column_orders().unwrap();
        for (j, o) in orders.iter().enumerate() {
            let col = schema.column(j);
            if matches!(col.physical_type(), Type::DOUBLE | Type::FLOAT) {
                assert_eq!(
                    *o,
                    ColumnOrder::TYPE_DEFINED_ORDER(SortOrder::SIGNED),
                    "{}: column {}",
                    f.display(),
                    col.name()
                );
                for rg in md.row_groups() {
                    let s = rg.column(j).statistics().unwrap();
                    let all_null = s.null_count_opt() == Some(rg.num_rows() as u64);
                    assert!(
                        s.min_bytes_opt().is_some() || all_null,
                        "{}: column {} has no min",
                        f.display(),
                        col.name()
                    );
                }
            }
        }
    }
    files.len()
}
