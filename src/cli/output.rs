//! Output formats shared by every subcommand: a readable table (default), JSON or CSV.
//!
//! JSON and CSV print floats in Rust's shortest round-trip form, so no precision is lost;
//! the table rounds to 10 significant digits for reading.

use serde_json::Value;
use std::io::Write;

/// Write to stdout; a closed pipe (e.g. `| head`) ends the program quietly with success.
pub fn out(text: &str) {
    let mut lock = std::io::stdout().lock();
    if let Err(e) = lock.write_all(text.as_bytes()).and_then(|_| lock.flush()) {
        if e.kind() == std::io::ErrorKind::BrokenPipe {
            std::process::exit(0);
        }
        diag!("error: writing to stdout: {e}");
        std::process::exit(2);
    }
}

/// Output format of a command (`--format`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum, Default)]
pub enum Format {
    /// Aligned, human-readable table.
    #[default]
    Table,
    /// One JSON document.
    Json,
    /// CSV with a header row.
    Csv,
}

/// A table of named columns.
#[derive(Debug, Default)]
pub struct Table {
    pub columns: Vec<String>,
    pub rows: Vec<Vec<Value>>,
}

impl Table {
    /// New table with the given column names.
    pub fn new(columns: &[&str]) -> Self {
        Self {
            columns: columns.iter().map(|c| c.to_string()).collect(),
            rows: Vec::new(),
        }
    }

    /// Append a row (same length as the columns).
    pub fn push(&mut self, row: Vec<Value>) {
        debug_assert_eq!(row.len(), self.columns.len());
        self.rows.push(row);
    }

    /// Rows as JSON objects keyed by column.
    pub fn to_json_rows(&self) -> Value {
        Value::Array(
            self.rows
                .iter()
                .map(|r| {
                    Value::Object(
                        self.columns
                            .iter()
                            .cloned()
                            .zip(r.iter().cloned())
                            .collect(),
                    )
                })
                .collect(),
        )
    }

    /// CSV text with a header.
    pub fn to_csv(&self) -> String {
        let mut s = self.columns.join(",");
        s.push('\n');
        for r in &self.rows {
            let cells: Vec<String> = r.iter().map(csv_cell).collect();
            s.push_str(&cells.join(","));
            s.push('\n');
        }
        s
    }

    /// Aligned text.
    pub fn to_text(&self) -> String {
        let cells: Vec<Vec<String>> = self
            .rows
            .iter()
            .map(|r| r.iter().map(text_cell).collect())
            .collect();
        let mut width: Vec<usize> = self.columns.iter().map(|c| c.len()).collect();
        for r in &cells {
            for (w, c) in width.iter_mut().zip(r) {
                *w = (*w).max(c.len());
            }
        }
        let mut s = String::new();
        let line = |s: &mut String, items: &[String]| {
            let parts: Vec<String> = items
                .iter()
                .zip(&width)
                .map(|(c, w)| format!("{c:>w$}"))
                .collect();
            s.push_str(parts.join("  ").trim_end());
            s.push('\n');
        };
        line(&mut s, &self.columns);
        for r in &cells {
            line(&mut s, r);
        }
        s
    }
}

/// A float as JSON (non-finite values become `null`).
pub fn num(x: f64) -> Value {
    serde_json::Number::from_f64(x).map_or(Value::Null, Value::Number)
}

fn csv_cell(v: &Value) -> String {
    match v {
        Value::Null => String::new(),
        Value::String(s) if s.contains([',', '"', '\n']) => {
            format!("\"{}\"", s.replace('"', "\"\""))
        }
        Value::String(s) => s.clone(),
        other => other.to_string(),
    }
}

fn text_cell(v: &Value) -> String {
    match v {
        Value::Null => "-".to_string(),
        Value::String(s) => s.clone(),
        Value::Number(n) => match n.as_f64() {
            Some(x) if n.is_f64() => fmt_sig(x, 10),
            _ => n.to_string(),
        },
        other => other.to_string(),
    }
}

/// `x` to `sig` significant digits, fixed notation for moderate magnitudes.
pub fn fmt_sig(x: f64, sig: usize) -> String {
    if x == 0.0 || !x.is_finite() {
        return format!("{x}");
    }
    let e = x.abs().log10().floor() as i32;
    if (-4..9).contains(&e) {
        let decimals = (sig as i32 - 1 - e).max(0) as usize;
        let s = format!("{x:.decimals$}");
        if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            s
        }
    } else {
        format!("{x:.prec$e}", prec = sig - 1)
    }
}

/// Print a key/value summary followed by an optional table, in the chosen format.
///
/// JSON: the summary's keys plus `rows_key: [rows…]`. CSV: only the table (or the
/// summary as one row when there is no table). Table: `key: value` lines, then the table.
pub fn emit(format: Format, summary: &[(&str, Value)], table: Option<(&str, &Table)>) {
    match format {
        Format::Json => {
            let mut obj = serde_json::Map::new();
            for (k, v) in summary {
                obj.insert(k.to_string(), v.clone());
            }
            if let Some((key, t)) = table {
                obj.insert(key.to_string(), t.to_json_rows());
            }
            out(&(serde_json::to_string_pretty(&Value::Object(obj)).expect("serialisable") + "\n"));
        }
        Format::Csv => match table {
            Some((_, t)) => out(&t.to_csv()),
            None => {
                let mut t = Table::new(&summary.iter().map(|(k, _)| *k).collect::<Vec<_>>());
                t.push(summary.iter().map(|(_, v)| v.clone()).collect());
                out(&t.to_csv());
            }
        },
        Format::Table => {
            let w = summary.iter().map(|(k, _)| k.len()).max().unwrap_or(0);
            let mut s = String::new();
            for (k, v) in summary {
                s.push_str(&format!("{k:<w$}  {}\n", text_cell(v)));
            }
            if let Some((_, t)) = table {
                if !summary.is_empty() {
                    s.push('\n');
                }
                s.push_str(&t.to_text());
            }
            out(&s);
        }
    }
}
