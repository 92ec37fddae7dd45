//! # Building stage-table record batches
//!
//! A column-wise builder: each column has a name, an Arrow type, nullability and a unit
//! (written into the file's `frostbed.units` metadata by [`crate::store::Store::replace_rows`]).

use std::sync::Arc;

use arrow::array::{
    Array, ArrayRef, BooleanArray, Float64Array, Int64Array, ListArray, RecordBatch, StringArray,
};
use arrow::datatypes::{DataType, Field, Float64Type, Schema, SchemaRef};

/// Column data.
#[derive(Debug, Clone)]
pub enum Col {
    /// `Float64`, nullable.
    F64(Vec<Option<f64>>),
    /// `Int64`, nullable.
    I64(Vec<Option<i64>>),
    /// `Utf8`, nullable.
    Str(Vec<Option<String>>),
    /// `Boolean`, nullable.
    Bool(Vec<Option<bool>>),
    /// `List<Float64>`, one list per row.
    F64List(Vec<Vec<f64>>),
}

/// A finished table: schema, one batch, and `(column, unit)` pairs.
pub type Built = (SchemaRef, RecordBatch, Vec<(String, String)>);

/// A table being built, one column at a time.
#[derive(Debug, Default)]
pub struct TableBuilder {
    cols: Vec<(String, Col, String, bool)>,
}

impl TableBuilder {
    /// An empty builder.
    pub fn new() -> Self {
        Self::default()
    }

    fn push(&mut self, name: &str, c: Col, unit: &str, nullable: bool) -> &mut Self {
        self.cols.push((name.into(), c, unit.into(), nullable));
        self
    }

    /// A non-null float column.
    pub fn f64(&mut self, name: &str, unit: &str, v: Vec<f64>) -> &mut Self {
        self.push(
            name,
            Col::F64(v.into_iter().map(Some).collect()),
            unit,
            false,
        )
    }
    /// A nullable float column (NaN is stored as null).
    pub fn f64_opt(&mut self, name: &str, unit: &str, v: Vec<Option<f64>>) -> &mut Self {
        let v = v.into_iter().map(|x| x.filter(|y| !y.is_nan())).collect();
        self.push(name, Col::F64(v), unit, true)
    }
    /// A non-null integer column.
    pub fn i64(&mut self, name: &str, unit: &str, v: Vec<i64>) -> &mut Self {
        self.push(
            name,
            Col::I64(v.into_iter().map(Some).collect()),
            unit,
            false,
        )
    }
    /// A nullable integer column.
    pub fn i64_opt(&mut self, name: &str, unit: &str, v: Vec<Option<i64>>) -> &mut Self {
        self.push(name, Col::I64(v), unit, true)
    }
    /// A non-null string column.
    pub fn str(&mut self, name: &str, v: Vec<String>) -> &mut Self {
        self.push(name, Col::Str(v.into_iter().map(Some).collect()), "", false)
    }
    /// A nullable string column.
    pub fn str_opt(&mut self, name: &str, v: Vec<Option<String>>) -> &mut Self {
        self.push(name, Col::Str(v), "", true)
    }
    /// A non-null boolean column.
    pub fn bool(&mut self, name: &str, v: Vec<bool>) -> &mut Self {
        self.push(
            name,
            Col::Bool(v.into_iter().map(Some).collect()),
            "",
            false,
        )
    }

    /// A nullable boolean column.
    pub fn bool_opt(&mut self, name: &str, v: Vec<Option<bool>>) -> &mut Self {
        self.push(name, Col::Bool(v), "", true)
    }

    /// A non-null column of float lists (one list per row; every element in `unit`).
    pub fn f64_list(&mut self, name: &str, unit: &str, v: Vec<Vec<f64>>) -> &mut Self {
        self.push(name, Col::F64List(v), unit, false)
    }

    /// The first value of string column `name`, if there is one.
    pub fn first_str(&self, name: &str) -> Option<&str> {
        self.cols
            .iter()
            .find(|c| c.0 == name)
            .and_then(|c| match &c.1 {
                Col::Str(v) => v.first()?.as_deref(),
                _ => None,
            })
    }

    /// The schema, the batch and the units (`column → unit`, for columns with one).
    pub fn finish(&self) -> Result<Built, arrow::error::ArrowError> {
        let mut fields = Vec::new();
        let mut arrays: Vec<ArrayRef> = Vec::new();
        let mut units = Vec::new();
        for (name, c, unit, nullable) in &self.cols {
            let (dt, a): (DataType, ArrayRef) = match c {
                Col::F64(v) => (DataType::Float64, Arc::new(Float64Array::from(v.clone()))),
                Col::I64(v) => (DataType::Int64, Arc::new(Int64Array::from(v.clone()))),
                Col::Str(v) => (DataType::Utf8, Arc::new(StringArray::from(v.clone()))),
                Col::Bool(v) => (DataType::Boolean, Arc::new(BooleanArray::from(v.clone()))),
                Col::F64List(v) => {
                    let a = ListArray::from_iter_primitive::<Float64Type, _, _>(
                        v.iter().map(|l| Some(l.iter().map(|&x| Some(x)))),
                    );
                    (a.data_type().clone(), Arc::new(a))
                }
            };
            fields.push(Field::new(name, dt, *nullable));
            arrays.push(a);
            if !unit.is_empty() {
                units.push((name.clone(), unit.clone()));
            }
        }
        let schema = Arc::new(Schema::new(fields));
        let batch = RecordBatch::try_new(schema.clone(), arrays)?;
        Ok((schema, batch, units))
    }
}

/// Write a built table with [`crate::store::Store::replace_rows`].
///
/// In a run's partition (`partition` = `[("run", id)]`) the new file supersedes the
/// partition's other files with the same `settings_id`: they hold the same stage and
/// settings for an earlier state of the run's inputs (its data replaced under the same
/// id, its set's label or SI scales changed), and are removed once the new file is in
/// place, so a table holds at most one current file per run and settings.
pub fn write(
    store: &crate::store::Store,
    table: &str,
    partition: &[(&str, &str)],
    key: &str,
    b: &TableBuilder,
) -> super::Result<std::path::PathBuf> {
    let (schema, batch, units) = b.finish()?;
    let u: Vec<(&str, &str)> = units
        .iter()
        .map(|(a, b)| (a.as_str(), b.as_str()))
        .collect();
    let path = store.replace_rows(table, partition, key, schema, &[batch], &u)?;
    if let ([("run", _)], Some(sid)) = (partition, b.first_str("settings_id")) {
        remove_superseded(&path, sid)?;
    }
    Ok(path)
}

/// Remove the Parquet files beside `kept` whose rows have settings id `sid`.
fn remove_superseded(kept: &std::path::Path, sid: &str) -> super::Result<()> {
    let Some(dir) = kept.parent() else {
        return Ok(());
    };
    let io = |e| crate::store::StoreError::io(dir, e);
    for f in std::fs::read_dir(dir).map_err(io)? {
        let f = f.map_err(io)?.path();
        if f == kept || f.extension().is_none_or(|x| x != "parquet") {
            continue;
        }
        let df = super::read_file(&f)?;
        if super::str_col(&df, "settings_id").is_ok_and(|ids| ids.iter().any(|i| i == sid)) {
            std::fs::remove_file(&f).map_err(|e| crate::store::StoreError::io(&f, e))?;
        }
    }
    Ok(())
}
