//! # CSV input
//!
//! A header line is required. It must name the columns `t, id, x, z, vx, vz` and may
//! name `omega`; other columns are ignored, column order is free. Fields are separated
//! by commas; surrounding spaces and double quotes are stripped; blank lines are
//! skipped. Consecutive rows with the same `t` form one snapshot. Values are in the
//! units given by `--units` (reduced by default).

use std::fs::File;
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};

use super::{Convert, RowGrouper, Snapshot, SnapshotIter};
use crate::store::error::{Location, Result, StoreError};

const REQUIRED: [&str; 6] = ["t", "id", "x", "z", "vx", "vz"];

/// Open a CSV file as a stream of snapshots.
pub fn open(path: &Path, conv: Convert) -> Result<SnapshotIter> {
    let file = File::open(path).map_err(|e| StoreError::io(path, e))?;
    let mut lines = BufReader::with_capacity(1 << 20, file).split(b'\n');
    let inv = |loc, field: &str, reason: String| StoreError::invalid(path, loc, field, reason);
    // Header: first non-blank line.
    let mut line_no = 0u64;
    let header = loop {
        match lines.next() {
            None => return Err(inv(Location::File, "header", "the file is empty".into())),
            Some(Err(e)) => return Err(StoreError::io(path, e)),
            Some(Ok(bytes)) => {
                line_no += 1;
                let s = String::from_utf8(bytes).map_err(|_| {
                    inv(
                        Location::Line(line_no),
                        "header",
                        "not valid UTF-8 text".into(),
                    )
                })?;
                let s = s.trim_start_matches('\u{feff}').trim().to_string();
                if !s.is_empty() {
                    break s;
                }
            }
        }
    };
    let names: Vec<String> = header
        .split(',')
        .map(|f| clean(f).to_ascii_lowercase())
        .collect();
    if names.iter().all(|n| n.parse::<f64>().is_ok()) {
        return Err(inv(
            Location::Line(line_no),
            "header",
            "no header: the first line is numeric; a CSV needs a header naming t,id,x,z,vx,vz"
                .into(),
        ));
    }
    let mut idx = [0usize; 6];
    for (k, req) in REQUIRED.iter().enumerate() {
        idx[k] = names.iter().position(|n| n == req).ok_or_else(|| {
            inv(
                Location::Line(line_no),
                req,
                format!(
                    "required column `{req}` is missing from the header (found: {})",
                    names.join(",")
                ),
            )
        })?;
    }
    for (i, n) in names.iter().enumerate() {
        if names[..i].contains(n) {
            return Err(inv(
                Location::Line(line_no),
                n,
                "column named twice in the header".into(),
            ));
        }
    }
    let omega = names.iter().position(|n| n == "omega");
    Ok(Box::new(CsvIter {
        path: path.to_path_buf(),
        lines,
        ncols: names.len(),
        idx,
        omega,
        line_no,
        row: 0,
        grouper: RowGrouper::new(omega.is_some(), conv),
        done: false,
    }))
}

fn clean(f: &str) -> &str {
    f.trim().trim_matches('"').trim()
}

struct CsvIter {
    path: PathBuf,
    lines: std::io::Split<BufReader<File>>,
    ncols: usize,
    idx: [usize; 6],
    omega: Option<usize>,
    line_no: u64,
    row: u64,
    grouper: RowGrouper,
    done: bool,
}

impl CsvIter {
    fn next_inner(&mut self) -> Result<Option<Snapshot>> {
        loop {
            let Some(line) = self.lines.next() else {
                return Ok(self.grouper.flush());
            };
            let bytes = line.map_err(|e| StoreError::io(&self.path, e))?;
            self.line_no += 1;
            let s = std::str::from_utf8(&bytes).map_err(|_| {
                StoreError::invalid(
                    &self.path,
                    Location::Line(self.line_no),
                    "row",
                    "not valid UTF-8 text",
                )
            })?;
            let s = s.trim();
            if s.is_empty() {
                continue;
            }
            self.row += 1;
            let loc = Location::Row(self.row);
            let fields: Vec<&str> = s.split(',').map(clean).collect();
            if fields.len() != self.ncols {
                return Err(StoreError::invalid(
                    &self.path,
                    loc,
                    "row",
                    format!(
                        "has {} fields, the header has {} (line {})",
                        fields.len(),
                        self.ncols,
                        self.line_no
                    ),
                ));
            }
            let num = |k: usize, name: &str| -> Result<f64> {
                let f = fields[k];
                f.parse::<f64>().map_err(|_| {
                    StoreError::invalid(
                        &self.path,
                        Location::Row(self.row),
                        name,
                        format!("cannot parse `{f}` as a number"),
                    )
                })
            };
            let t = num(self.idx[0], "t")?;
            let idf = fields[self.idx[1]];
            let id = idf.parse::<i64>().map_err(|_| {
                StoreError::invalid(
                    &self.path,
                    Location::Row(self.row),
                    "id",
                    format!("`{idf}` is not an integer particle id"),
                )
            })?;
            let vals = [
                num(self.idx[2], "x")?,
                num(self.idx[3], "z")?,
                num(self.idx[4], "vx")?,
                num(self.idx[5], "vz")?,
            ];
            let om = match self.omega {
                Some(k) => num(k, "omega")?,
                None => 0.0,
            };
            if let Some(snap) = self.grouper.push(self.row, t, id, vals, om) {
                return Ok(Some(snap));
            }
        }
    }
}

impl Iterator for CsvIter {
    type Item = Result<Snapshot>;
    fn next(&mut self) -> Option<Self::Item> {
        if self.done {
            return None;
        }
        let r = self.next_inner();
        if !matches!(r, Ok(Some(_))) {
            self.done = true;
        }
        r.transpose()
    }
}
