//! # Reading and querying tables with polars
//!
//! Every table is a directory under the store root. Its files are found with a glob
//! (`snapshots/*/*.parquet`, …: the depth is that of the table's partition
//! directories), so temporary files (`.name.tmp-…`) are never read. Hive partitions
//! (`run=<id>`) become string columns. Tables without files yet are registered as empty
//! frames with their schema, so queries on them return no rows rather than failing. The
//! catalog `runs` is read by its own rule ([`catalog_frame`], [`super::checkpoint`]).
//! A query registers only the tables it names, so its cost does not grow with the
//! tables it does not read.

use std::path::{Path, PathBuf};

use polars::prelude::*;
use polars::sql::SQLContext;

use super::catalog::{entries_batch, runs_schema, RunEntry};
use super::checkpoint::{checkpoint_path, read_entry_files};
use super::error::{Result, StoreError};
use super::schema::{snapshot_schema, summary_schema, RUNS, SNAPSHOTS, SUMMARY};

/// Tables frostbed always registers, even when empty.
pub const BUILTIN_TABLES: &[&str] = &[RUNS, SNAPSHOTS, SUMMARY];

/// Parquet files of a table: `(path, hive depth)`, skipping hidden and temporary files.
pub fn table_files(dir: &Path) -> Result<Vec<(PathBuf, usize)>> {
    fn walk(dir: &Path, depth: usize, out: &mut Vec<(PathBuf, usize)>) -> Result<()> {
        let rd = match std::fs::read_dir(dir) {
            Ok(rd) => rd,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(()),
            Err(e) => return Err(StoreError::io(dir, e)),
        };
        for e in rd.flatten() {
            let name = e.file_name().to_string_lossy().into_owned();
            if name.starts_with('.') || name.starts_with('_') {
                continue;
            }
            let p = e.path();
            if p.is_dir() {
                walk(&p, depth + 1, out)?;
            } else if name.ends_with(".parquet") {
                out.push((p, depth));
            }
        }
        Ok(())
    }
    let mut out = Vec::new();
    walk(dir, 0, &mut out)?;
    out.sort();
    Ok(out)
}

fn utf8(p: &Path) -> Result<&str> {
    p.to_str().ok_or_else(|| StoreError::BadName {
        name: p.to_string_lossy().into_owned(),
        reason: "the store path must be valid UTF-8 to be queried".into(),
    })
}

fn empty_frame(table: &str) -> Option<DataFrame> {
    let arrow_schema = match table {
        SNAPSHOTS => snapshot_schema(true),
        SUMMARY => summary_schema(),
        RUNS => super::catalog::runs_schema(),
        _ => return None,
    };
    let mut cols: Vec<Column> = Vec::new();
    if table != RUNS {
        cols.push(Column::new_empty("run".into(), &DataType::String));
    }
    for f in arrow_schema.fields() {
        let dt = match f.data_type() {
            arrow::datatypes::DataType::Float64 => DataType::Float64,
            arrow::datatypes::DataType::Int64 => DataType::Int64,
            arrow::datatypes::DataType::UInt64 => DataType::UInt64,
            arrow::datatypes::DataType::Boolean => DataType::Boolean,
            _ => DataType::String,
        };
        cols.push(Column::new_empty(f.name().as_str().into(), &dt));
    }
    DataFrame::new_infer_height(cols).ok()
}

/// Lazily scan table `name` in directory `dir`. `Ok(None)` if it has no files and no
/// known schema.
pub fn scan_table(dir: &Path, name: &str) -> Result<Option<LazyFrame>> {
    let files = table_files(dir)?;
    let Some(depth) = files.first().map(|f| f.1) else {
        return Ok(empty_frame(name).map(IntoLazy::lazy));
    };
    if files.iter().any(|f| f.1 != depth) {
        return Err(StoreError::Schema {
            table: name.into(),
            reason: "files at different partition depths".into(),
        });
    }
    let mut pattern = utf8(dir)?.trim_end_matches('/').to_string();
    for _ in 0..depth {
        pattern.push_str("/*");
    }
    pattern.push_str("/*.parquet");
    // Hive keys from the first file's directories; all strings.
    let rel = files[0]
        .0
        .strip_prefix(dir)
        .unwrap_or(&files[0].0)
        .to_path_buf();
    let keys: Vec<String> = rel
        .components()
        .filter_map(|c| c.as_os_str().to_str())
        .filter_map(|c| c.split_once('=').map(|(k, _)| k.to_string()))
        .collect();
    let mut hive = HiveOptions::new_enabled();
    hive.try_parse_dates = false;
    if depth > 0 && !keys.is_empty() {
        let schema: Schema = keys
            .iter()
            .map(|k| Field::new(k.as_str().into(), DataType::String))
            .collect();
        hive.schema = Some(Arc::new(schema));
    } else {
        hive.enabled = Some(false);
    }
    // Snapshots of smooth disks have no `omega`: read every file against the full
    // schema, so smooth and rough runs scan together (`omega` null for smooth ones).
    let file_schema = if name == SNAPSHOTS {
        None
    } else {
        // Tables gain columns as frostbed evolves: read every file against the union of
        // their schemas (missing columns are null).
        let paths: Vec<PathBuf> = files.iter().map(|f| f.0.clone()).collect();
        Some(Arc::new(union_schema(&paths)?))
    };
    let file_schema = file_schema.or_else(|| {
        (name == SNAPSHOTS).then(|| {
            let mut s = Schema::default();
            for (n, dt) in [
                ("t", DataType::Float64),
                ("id", DataType::Int64),
                ("x", DataType::Float64),
                ("z", DataType::Float64),
                ("vx", DataType::Float64),
                ("vz", DataType::Float64),
                ("omega", DataType::Float64),
            ] {
                s.insert(n.into(), dt);
            }
            Arc::new(s)
        })
    });
    let args = ScanArgsParquet {
        hive_options: hive,
        schema: file_schema,
        allow_missing_columns: true,
        ..Default::default()
    };
    let lf = LazyFrame::scan_parquet(PlRefPath::new(pattern.as_str()), args)?;
    Ok(Some(lf))
}

/// The union of the schemas of Parquet files, in order of first appearance (metadata
/// only; the data are not read).
pub fn union_schema(files: &[PathBuf]) -> Result<Schema> {
    let mut out = Schema::default();
    for f in files {
        let mut hive = HiveOptions::new_enabled();
        hive.enabled = Some(false);
        hive.try_parse_dates = false;
        let args = ScanArgsParquet {
            hive_options: hive,
            ..Default::default()
        };
        let mut lf = LazyFrame::scan_parquet(PlRefPath::new(utf8(f)?), args)?;
        add_missing(&mut out, lf.collect_schema()?.as_ref());
    }
    Ok(out)
}

/// Append to `into` the columns of `from` it lacks, in `from`'s order.
fn add_missing(into: &mut Schema, from: &Schema) {
    for (name, dt) in from.iter() {
        if into.get(name).is_none() {
            into.insert(name.clone(), dt.clone());
        }
    }
}

/// Table names present under `root` (directories not starting with `.`), plus the
/// built-in ones, sorted.
pub fn table_names(root: &Path) -> Vec<String> {
    let mut names: Vec<String> = BUILTIN_TABLES.iter().map(|s| s.to_string()).collect();
    if let Ok(rd) = std::fs::read_dir(root) {
        for e in rd.flatten() {
            let n = e.file_name().to_string_lossy().into_owned();
            if e.path().is_dir()
                && !n.starts_with('.')
                && n.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
                && !names.contains(&n)
            {
                names.push(n);
            }
        }
    }
    names.sort();
    names
}

/// The catalog as one frame with the columns of [`runs_schema`]: the entry files, read
/// first, then the checkpoint's rows of the other runs (see [`super::checkpoint`] for why
/// this order gives the same answer beside a compaction). The checkpoint is opened once
/// and read from that open file, so a compaction that renames a new one in meanwhile
/// does not change what is read.
pub fn catalog_frame(runs_dir: &Path) -> Result<LazyFrame> {
    let own: Vec<RunEntry> = read_entry_files(runs_dir)?.into_values().collect();
    let own_frame = polars_frame(&entries_batch(&own)?)?;
    let ck = checkpoint_path(runs_dir);
    let file = match std::fs::File::open(&ck) {
        Ok(f) => f,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(own_frame.lazy()),
        Err(e) => return Err(StoreError::io(&ck, e)),
    };
    let names: Vec<String> = runs_schema()
        .fields()
        .iter()
        .map(|f| f.name().to_string())
        .collect();
    let mut reader = ParquetReader::new(file);
    let has_all = {
        let schema = reader.schema()?;
        names.iter().all(|n| schema.contains(n.as_str()))
    };
    let older = if has_all {
        reader.with_columns(Some(names.clone())).finish()?
    } else {
        // Written by another build with other columns: from its entries.
        let cache = std::sync::Mutex::default();
        let all = super::checkpoint::checkpoint_entries(runs_dir, &cache)?;
        polars_frame(&entries_batch(&all)?)?
    };
    // One in-memory frame (polars' streaming engine mishandles `count(*)` over a
    // concatenation): the checkpoint's rows of runs without an entry file, after those.
    let own_runs: std::collections::BTreeSet<&str> = own.iter().map(|e| e.run.as_str()).collect();
    let keep: BooleanChunked = older
        .column("run")?
        .str()?
        .iter()
        .map(|r| Some(!r.is_some_and(|r| own_runs.contains(r))))
        .collect();
    let mut older = older
        .filter(&keep)?
        .select(names.iter().map(|n| n.as_str()))?;
    for c in own_frame.columns() {
        let want = c.dtype();
        if older.column(c.name())?.dtype() != want {
            let cast = older.column(c.name())?.cast(want)?;
            older.with_column(cast)?;
        }
    }
    let mut all = own_frame;
    all.vstack_mut(&older)?;
    Ok(all.lazy())
}

/// An Arrow batch of string, float, integer and boolean columns as a polars frame.
fn polars_frame(b: &arrow::array::RecordBatch) -> Result<DataFrame> {
    use arrow::array::{Array, BooleanArray, Float64Array, Int64Array, StringArray, UInt64Array};
    use arrow::datatypes::DataType as A;
    fn down<'a, T: 'static>(a: &'a dyn Array, name: &str) -> Result<&'a T> {
        a.as_any()
            .downcast_ref::<T>()
            .ok_or_else(|| StoreError::Schema {
                table: RUNS.into(),
                reason: format!("column `{name}`: unexpected array type"),
            })
    }
    let mut cols = Vec::with_capacity(b.num_columns());
    for (f, a) in b.schema().fields().iter().zip(b.columns()) {
        let (n, a) = (f.name().as_str(), a.as_ref());
        let c = match f.data_type() {
            A::Utf8 => Column::new(
                n.into(),
                down::<StringArray>(a, n)?.iter().collect::<Vec<_>>(),
            ),
            A::Float64 => Column::new(
                n.into(),
                down::<Float64Array>(a, n)?.iter().collect::<Vec<_>>(),
            ),
            A::Int64 => Column::new(
                n.into(),
                down::<Int64Array>(a, n)?.iter().collect::<Vec<_>>(),
            ),
            A::UInt64 => Column::new(
                n.into(),
                down::<UInt64Array>(a, n)?.iter().collect::<Vec<_>>(),
            ),
            A::Boolean => Column::new(
                n.into(),
                down::<BooleanArray>(a, n)?.iter().collect::<Vec<_>>(),
            ),
            other => {
                return Err(StoreError::Schema {
                    table: RUNS.into(),
                    reason: format!("column `{n}`: type {other} has no polars conversion here"),
                })
            }
        };
        cols.push(c);
    }
    Ok(DataFrame::new_infer_height(cols)?)
}

/// A polars SQL context with the tables that `sql` names registered, each by its name
/// (`scan` gives a table's frame), or every table of the store if `sql` does not parse
/// (polars then reports why).
pub fn sql_context(
    root: &Path,
    sql: &str,
    scan: &dyn Fn(&str) -> Result<Option<LazyFrame>>,
) -> Result<SQLContext> {
    let ctx = SQLContext::new();
    let known = table_names(root);
    let names = match polars::sql::extract_table_identifiers(sql, false, true) {
        Ok(named) => known.into_iter().filter(|t| named.contains(t)).collect(),
        Err(_) => known,
    };
    for name in names {
        if let Some(lf) = scan(&name)? {
            ctx.register(&name, lf);
        }
    }
    Ok(ctx)
}

/// Run a SQL query over the store and collect the result (`scan` gives a table's frame,
/// [`crate::store::Store::scan`]). A query polars rejects is a [`StoreError::Query`] with
/// polars' reason alone (not its query plan), plus a hint for the common mistakes.
pub fn query(
    root: &Path,
    sql: &str,
    scan: &dyn Fn(&str) -> Result<Option<LazyFrame>>,
) -> Result<DataFrame> {
    let mut ctx = sql_context(root, sql, scan)?;
    // The streaming engine keeps memory bounded on full scans of large tables.
    ctx.execute(sql)
        .and_then(|lf| lf.collect_with_engine(Engine::Streaming))
        .map(|r| r.unwrap_single())
        .map_err(|e| StoreError::Query(query_reason(&e.to_string())))
}

/// Polars' reason for rejecting a query, without the query plan it appends and without the
/// repetitions of its error context; with a hint where one helps.
fn query_reason(text: &str) -> String {
    let head = text
        .split("\n\nResolved plan")
        .next()
        .unwrap_or(text)
        .trim();
    // Polars wraps an error in contexts that repeat it: "A: A" keeps "A".
    let mut reason = head.to_string();
    for (k, _) in head.match_indices(": ") {
        let (a, b) = (&head[..k], &head[k + 2..]);
        if !a.is_empty() && (b == a || b.strip_prefix(a).is_some_and(|r| r.starts_with(": "))) {
            reason = a.to_string();
            break;
        }
    }
    if reason.contains("duplicate output name") {
        reason.push_str(
            "\nhint: name every computed column, e.g. \
             SELECT min(t_ratio) AS lo, max(t_ratio) AS hi FROM fits",
        );
    }
    reason
}

#[cfg(test)]
mod tests {
    use super::query_reason;

    #[test]
    fn query_errors_keep_the_reason_and_drop_the_plan() {
        let polars = "duplicate: projections contained duplicate output name 't'. Try alias\n\n\
                      Resolved plan until failure:\n\n\t---> FAILED HERE\nFROM x";
        let r = query_reason(polars);
        assert!(r.starts_with("duplicate: projections contained duplicate output name 't'"));
        assert!(!r.contains("Resolved plan") && r.contains("hint: name every computed column"));
        let nested = "not found: unable to find column \"z\"; valid columns: [\"t\"]: \
                      not found: unable to find column \"z\"; valid columns: [\"t\"]";
        let r = query_reason(nested);
        assert_eq!(r.matches("unable to find column").count(), 1, "{r}");
        assert!(r.contains("valid columns: [\"t\"]"), "{r}");
        // Anything else passes through, also a reason that merely starts like its context.
        assert_eq!(query_reason("sql parser error: x"), "sql parser error: x");
        assert_eq!(
            query_reason("column: column x is missing"),
            "column: column x is missing"
        );
    }
}
