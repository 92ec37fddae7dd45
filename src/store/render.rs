//! # Query results as text: aligned table, CSV, JSON
//!
//! How `frostbed query` (and `frostbed runs`) print a polars frame, byte for byte:
//! - **table**: the columns left-aligned under a rule of dashes, two spaces apart, a null
//!   as `null`, then `(<n> rows)`;
//! - **CSV**: a header row, fields quoted when they hold `,`, `"` or a line break (RFC
//!   4180), a null as an empty field, lists in full as JSON arrays;
//! - **JSON**: one pretty-printed array of row objects keyed by column; non-finite floats
//!   are `null`.
//!
//! Floats in the table and CSV are Rust's shortest round-trip digits, positional from
//! `1e-5` up to `1e16` and scientific outside (JSON numbers are serde_json's shortest
//! round-trip form); values keep the units of their table (reduced units, see
//! [`super::schema`]).

use std::io::Write;

use polars::prelude::{AnyValue, DataFrame};

/// A text format of [`write_text`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TextFormat {
    /// Aligned text table.
    Table,
    /// CSV with a header.
    Csv,
    /// JSON array of row objects.
    Json,
}

/// Errors of writing a frame as text.
#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    /// Writing failed.
    #[error(transparent)]
    Io(#[from] std::io::Error),
    /// Reading a cell of the frame failed.
    #[error(transparent)]
    Polars(#[from] polars::error::PolarsError),
    /// JSON serialisation failed.
    #[error(transparent)]
    Json(#[from] serde_json::Error),
}

/// A float as text that reads back to the same value: positional from 1e-5 up to 1e16 (as
/// JSON writers do), else in scientific notation, so that SI energies (about 1e-11 J) do
/// not come out as 27 digits of zeros and figures. Both are Rust's shortest round-trip
/// digits.
fn float_text<F: std::fmt::Display + std::fmt::LowerExp + Into<f64> + Copy>(f: F) -> String {
    let a = f.into().abs();
    if !a.is_finite() || a == 0.0 || (1e-5..1e16).contains(&a) {
        f.to_string()
    } else {
        format!("{f:e}")
    }
}

fn cell(v: &AnyValue) -> String {
    match v {
        AnyValue::Null => String::new(),
        AnyValue::String(s) => s.to_string(),
        AnyValue::StringOwned(s) => s.to_string(),
        AnyValue::Boolean(b) => b.to_string(),
        AnyValue::Float64(f) => float_text(*f),
        AnyValue::Float32(f) => float_text(*f),
        AnyValue::Int64(i) => i.to_string(),
        AnyValue::Int32(i) => i.to_string(),
        AnyValue::UInt64(i) => i.to_string(),
        AnyValue::UInt32(i) => i.to_string(),
        other => other.to_string(),
    }
}

fn json_value(v: &AnyValue) -> serde_json::Value {
    use serde_json::Value;
    match v {
        AnyValue::Null => Value::Null,
        AnyValue::Boolean(b) => Value::Bool(*b),
        AnyValue::Float64(f) => serde_json::Number::from_f64(*f).map_or(Value::Null, Value::Number),
        AnyValue::Float32(f) => {
            serde_json::Number::from_f64(f64::from(*f)).map_or(Value::Null, Value::Number)
        }
        AnyValue::Int64(i) => Value::from(*i),
        AnyValue::Int32(i) => Value::from(*i),
        AnyValue::Int16(i) => Value::from(*i),
        AnyValue::Int8(i) => Value::from(*i),
        AnyValue::UInt64(i) => Value::from(*i),
        AnyValue::UInt32(i) => Value::from(*i),
        AnyValue::UInt16(i) => Value::from(*i),
        AnyValue::UInt8(i) => Value::from(*i),
        AnyValue::List(l) => Value::Array(
            (0..l.len())
                .map(|i| l.get(i).map_or(Value::Null, |x| json_value(&x)))
                .collect(),
        ),
        other => Value::String(cell(other)),
    }
}

/// A CSV cell: lists in full, as JSON arrays (polars' display elides their middle).
fn csv_cell(v: &AnyValue) -> String {
    match v {
        AnyValue::List(_) => json_value(v).to_string(),
        other => cell(other),
    }
}

fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

/// Write a frame in a text format: what `frostbed query` prints (see the module docs).
pub fn write_text(
    df: &DataFrame,
    format: TextFormat,
    w: &mut dyn Write,
) -> Result<(), RenderError> {
    let names: Vec<String> = df
        .get_column_names()
        .iter()
        .map(|s| s.to_string())
        .collect();
    let cols = df.columns();
    let rows = df.height();
    let get = |c: usize, r: usize| -> Result<AnyValue<'_>, RenderError> { Ok(cols[c].get(r)?) };
    match format {
        TextFormat::Csv => {
            let header: Vec<String> = names.iter().map(|n| csv_field(n)).collect();
            writeln!(w, "{}", header.join(","))?;
            for r in 0..rows {
                let mut line = Vec::with_capacity(names.len());
                for c in 0..names.len() {
                    line.push(csv_field(&csv_cell(&get(c, r)?)));
                }
                writeln!(w, "{}", line.join(","))?;
            }
        }
        TextFormat::Json => {
            let mut out = Vec::with_capacity(rows);
            for r in 0..rows {
                let mut obj = serde_json::Map::new();
                for (c, n) in names.iter().enumerate() {
                    obj.insert(n.clone(), json_value(&get(c, r)?));
                }
                out.push(serde_json::Value::Object(obj));
            }
            serde_json::to_writer_pretty(&mut *w, &out)?;
            writeln!(w)?;
        }
        TextFormat::Table => {
            let mut cells: Vec<Vec<String>> = vec![names.clone()];
            for r in 0..rows {
                let mut line = Vec::with_capacity(names.len());
                for c in 0..names.len() {
                    let v = get(c, r)?;
                    line.push(if matches!(v, AnyValue::Null) {
                        "null".into()
                    } else {
                        cell(&v)
                    });
                }
                cells.push(line);
            }
            let widths: Vec<usize> = (0..names.len())
                .map(|c| {
                    cells
                        .iter()
                        .map(|l| l[c].chars().count())
                        .max()
                        .unwrap_or(0)
                })
                .collect();
            for (k, line) in cells.iter().enumerate() {
                let padded: Vec<String> = line
                    .iter()
                    .zip(&widths)
                    .map(|(s, &wd)| format!("{s:<wd$}"))
                    .collect();
                writeln!(w, "{}", padded.join("  ").trim_end())?;
                if k == 0 {
                    let rule: Vec<String> = widths.iter().map(|&wd| "-".repeat(wd)).collect();
                    writeln!(w, "{}", rule.join("  "))?;
                }
            }
            writeln!(w, "({rows} rows)")?;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::float_text;

    #[test]
    fn floats_read_back_exactly_and_tiny_or_huge_ones_are_scientific() {
        let cases = [
            (2.199747075187332e-11, "2.199747075187332e-11"),
            (-1e-20, "-1e-20"),
            (1e300, "1e300"),
            (0.5, "0.5"),
            (1.338238098950075, "1.338238098950075"),
            (1e-5, "0.00001"),
            (9.5e-6, "9.5e-6"),
            (123456.0, "123456"),
            (1e16, "1e16"),
            (0.0, "0"),
            (-0.0, "-0"),
            (f64::NAN, "NaN"),
            (f64::NEG_INFINITY, "-inf"),
        ];
        for (v, text) in cases {
            assert_eq!(float_text(v), text);
            let back: f64 = text.parse().unwrap();
            if v.is_nan() {
                assert!(back.is_nan());
            } else {
                assert_eq!(back.to_bits(), v.to_bits(), "{text}");
            }
        }
        // f32 values keep their own shortest digits.
        assert_eq!(float_text(0.1f32), "0.1");
        assert_eq!(float_text(3e-7f32), "3e-7");
    }
}
