//! Output formats shared by every subcommand: a readable table (default), JSON or CSV.
//!
//! JSON and CSV print floats in Rust's shortest round-trip form, so no precision is lost;
//! the table rounds to 10 significant digits for reading.

use serde_json::Value;
use std::io::Write;

pub use frostbed::table::{num, text_cell, Table};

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
