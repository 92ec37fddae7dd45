//! # LAMMPS text dumps
//!
//! Each snapshot is a block of sections:
//! ```text
//! ITEM: TIME                 (optional; written with `dump_modify time yes`)
//! 0.5
//! ITEM: TIMESTEP
//! 1000
//! ITEM: NUMBER OF ATOMS
//! 1000
//! ITEM: BOX BOUNDS pp ff pp  (orthogonal boxes only)
//! 0 25
//! 0 80
//! -0.5 0.5
//! ITEM: ATOMS id type x y vx vy omegaz
//! 1 1 0.5 0.5 0.1 -0.2 0.0
//! …
//! ```
//! Mapping (LAMMPS's 2D plane is x–y, ours x–z): `id → id`; `x`/`xu` → `x`; `y`/`yu`
//! → `z`; scaled `xs`/`ys` → `xlo + xs (xhi - xlo)`, likewise for `y`; `vx → vx`;
//! `vy → vz`; `omegaz → omega`. Other columns (`type`, LAMMPS's out-of-plane `z`,
//! `vz`, …) are ignored. Positions are shifted so that the box starts at `x = 0` and the
//! floor (`ylo`) is `z = 0`. Time is `ITEM: TIME` when present, else
//! `TIMESTEP × --lammps-dt`. The box width `xhi - xlo` gives `L` unless the metadata
//! gives it, and the first boundary flag (`pp` periodic, else walls) the side boundary.

use std::fs::File;
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};

use super::{Convert, RowKind, Snapshot, SnapshotIter};
use crate::store::error::{Location, Result, StoreError};

/// What the first block of a dump says about the box.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LammpsBox {
    /// `xhi - xlo`, in the input's length unit.
    pub width: f64,
    /// Whether the x boundary is periodic (`pp`).
    pub periodic_x: Option<bool>,
}

struct Reader {
    path: PathBuf,
    lines: std::io::Lines<BufReader<File>>,
    line: u64,
    peeked: Option<String>,
}

impl Reader {
    fn next_line(&mut self) -> Result<Option<String>> {
        if let Some(l) = self.peeked.take() {
            return Ok(Some(l));
        }
        loop {
            match self.lines.next() {
                None => return Ok(None),
                Some(Err(e)) if e.kind() == std::io::ErrorKind::InvalidData => {
                    return Err(StoreError::invalid(
                        &self.path,
                        Location::Line(self.line + 1),
                        "line",
                        "not valid UTF-8 text",
                    ))
                }
                Some(Err(e)) => return Err(StoreError::io(&self.path, e)),
                Some(Ok(l)) => {
                    self.line += 1;
                    if !l.trim().is_empty() {
                        return Ok(Some(l));
                    }
                }
            }
        }
    }
    fn err(&self, field: &str, reason: impl Into<String>) -> StoreError {
        StoreError::invalid(&self.path, Location::Line(self.line), field, reason)
    }
    fn expect_value<T: std::str::FromStr>(&mut self, item: &str) -> Result<T> {
        let l = self
            .next_line()?
            .ok_or_else(|| self.err(item, format!("file ends after `ITEM: {item}`")))?;
        l.trim().parse::<T>().map_err(|_| {
            self.err(
                item,
                format!("cannot parse `{}` as the value of ITEM: {item}", l.trim()),
            )
        })
    }
}

/// Read the box of the first block (to learn `L` and the boundary before validating).
pub fn probe_box(path: &Path) -> Result<Option<LammpsBox>> {
    let file = File::open(path).map_err(|e| StoreError::io(path, e))?;
    let mut r = Reader {
        path: path.to_path_buf(),
        lines: BufReader::new(file).lines(),
        line: 0,
        peeked: None,
    };
    while let Some(l) = r.next_line()? {
        if let Some(rest) = l.trim().strip_prefix("ITEM: BOX BOUNDS") {
            let flags: Vec<&str> = rest.split_whitespace().collect();
            let periodic_x = flags
                .iter()
                .find(|f| f.len() == 2 && !["xy", "xz", "yz"].contains(f))
                .map(|f| *f == "pp");
            let b = r.next_line()?.unwrap_or_default();
            let v: Vec<f64> = b
                .split_whitespace()
                .filter_map(|s| s.parse().ok())
                .collect();
            if v.len() >= 2 {
                if !(v[0].is_finite() && v[1].is_finite() && v[1] > v[0]) {
                    return Err(r.err(
                        "BOX BOUNDS",
                        format!("the x bounds `{}` are not finite with lo < hi", trunc(&b)),
                    ));
                }
                return Ok(Some(LammpsBox {
                    width: v[1] - v[0],
                    periodic_x,
                }));
            }
            return Ok(None);
        }
        if l.starts_with("ITEM: ATOMS") {
            break;
        }
    }
    Ok(None)
}

/// Open a dump as a stream of snapshots. `dt` is the time per step (input units),
/// needed when the dump has no `ITEM: TIME`.
pub fn open(path: &Path, conv: Convert, dt: Option<f64>) -> Result<SnapshotIter> {
    let file = File::open(path).map_err(|e| StoreError::io(path, e))?;
    if file.metadata().map(|m| m.len()).unwrap_or(0) == 0 {
        return Err(StoreError::invalid(
            path,
            Location::File,
            "file",
            "the file is empty",
        ));
    }
    Ok(Box::new(DumpIter {
        r: Reader {
            path: path.to_path_buf(),
            lines: BufReader::with_capacity(1 << 20, file).lines(),
            line: 0,
            peeked: None,
        },
        conv,
        dt,
        index: 0,
        done: false,
    }))
}

struct DumpIter {
    r: Reader,
    conv: Convert,
    dt: Option<f64>,
    index: u64,
    done: bool,
}

impl DumpIter {
    fn block(&mut self) -> Result<Option<Snapshot>> {
        let mut time: Option<f64> = None;
        let mut step: Option<i64> = None;
        let mut natoms: Option<usize> = None;
        let mut lo = (0.0, 0.0);
        let mut hi = (0.0, 0.0);
        let mut have_box = false;
        loop {
            let Some(l) = self.r.next_line()? else {
                if time.is_none() && step.is_none() && natoms.is_none() {
                    if self.index == 0 {
                        return Err(self
                            .r
                            .err("ITEM", "no `ITEM: TIMESTEP` section in the file"));
                    }
                    return Ok(None);
                }
                return Err(self
                    .r
                    .err("ITEM: ATOMS", "file ends before the `ITEM: ATOMS` section"));
            };
            let t = l.trim();
            let Some(item) = t.strip_prefix("ITEM:") else {
                return Err(self.r.err(
                    "ITEM",
                    format!("expected an `ITEM:` line, found `{}`", trunc(t)),
                ));
            };
            let item = item.trim();
            if item == "TIME" {
                time = Some(self.r.expect_value("TIME")?);
            } else if item == "TIMESTEP" {
                step = Some(self.r.expect_value("TIMESTEP")?);
            } else if item == "NUMBER OF ATOMS" {
                natoms = Some(self.r.expect_value("NUMBER OF ATOMS")?);
            } else if let Some(flags) = item.strip_prefix("BOX BOUNDS") {
                if flags
                    .split_whitespace()
                    .any(|f| ["xy", "xz", "yz"].contains(&f))
                {
                    return Err(self
                        .r
                        .err("BOX BOUNDS", "triclinic boxes are not supported"));
                }
                let mut b = [(0.0, 0.0); 3];
                for bi in b.iter_mut() {
                    let line = self
                        .r
                        .next_line()?
                        .ok_or_else(|| self.r.err("BOX BOUNDS", "file ends inside BOX BOUNDS"))?;
                    let v: Vec<f64> = line
                        .split_whitespace()
                        .map(|s| s.parse::<f64>())
                        .collect::<std::result::Result<_, _>>()
                        .map_err(|_| {
                            self.r.err(
                                "BOX BOUNDS",
                                format!("cannot parse `{}` as `lo hi`", trunc(&line)),
                            )
                        })?;
                    if v.len() != 2 {
                        return Err(self.r.err(
                            "BOX BOUNDS",
                            format!("expected `lo hi`, found `{}`", trunc(&line)),
                        ));
                    }
                    if !(v[0].is_finite() && v[1].is_finite() && v[1] > v[0]) {
                        return Err(self.r.err(
                            "BOX BOUNDS",
                            format!("the bounds `{}` are not finite with lo < hi", trunc(&line)),
                        ));
                    }
                    *bi = (v[0], v[1]);
                }
                lo = (b[0].0, b[1].0);
                hi = (b[0].1, b[1].1);
                have_box = true;
            } else if let Some(cols) = item.strip_prefix("ATOMS") {
                let Some(step) = step else {
                    return Err(self
                        .r
                        .err("TIMESTEP", "ATOMS section before any `ITEM: TIMESTEP`"));
                };
                let Some(n) = natoms else {
                    return Err(self.r.err(
                        "NUMBER OF ATOMS",
                        "ATOMS section before `ITEM: NUMBER OF ATOMS`",
                    ));
                };
                if !have_box {
                    return Err(self
                        .r
                        .err("BOX BOUNDS", "ATOMS section before `ITEM: BOX BOUNDS`"));
                }
                let t_in = match (time, self.dt) {
                    (Some(t), _) => t,
                    (None, Some(dt)) => step as f64 * dt,
                    (None, None) => return Err(self.r.err("TIMESTEP", "the dump has no `ITEM: TIME`: give --lammps-dt (time per step) to convert TIMESTEP to time")),
                };
                return self.atoms(cols, n, t_in, lo, hi).map(Some);
            } else {
                return Err(self
                    .r
                    .err("ITEM", format!("unknown section `ITEM: {}`", trunc(item))));
            }
        }
    }

    fn atoms(
        &mut self,
        cols: &str,
        n: usize,
        t_in: f64,
        lo: (f64, f64),
        hi: (f64, f64),
    ) -> Result<Snapshot> {
        let names: Vec<&str> = cols.split_whitespace().collect();
        let find = |alts: &[&'static str]| {
            alts.iter()
                .find_map(|a| names.iter().position(|n| n == a).map(|i| (i, *a)))
        };
        let need = |alts: &[&'static str], ours: &str| {
            find(alts).ok_or_else(|| {
                self.r.err(
                    "ATOMS",
                    format!(
                        "no column for `{ours}`: expected one of {alts:?} in `ITEM: ATOMS{cols}`"
                    ),
                )
            })
        };
        let id = need(&["id"], "id")?;
        let x = need(&["x", "xu", "xs", "xsu"], "x")?;
        let y = need(&["y", "yu", "ys", "ysu"], "z")?;
        let vx = need(&["vx"], "vx")?;
        let vy = need(&["vy"], "vz")?;
        let om = find(&["omegaz"]);
        self.index += 1;
        let c = self.conv;
        // The header's count is not trusted for memory: a short section fails below.
        let mut s = Snapshot::with_capacity(n.min(1 << 16), om.is_some());
        s.t = c.time(t_in) + 0.0; // -0 is stored as +0
        s.index = self.index;
        s.row_kind = RowKind::Line;
        s.first_loc = self.r.line + 1;
        let (lx, ly) = (hi.0 - lo.0, hi.1 - lo.1);
        for k in 0..n {
            let Some(line) = self.r.next_line()? else {
                return Err(self.r.err(
                    "ATOMS",
                    format!("NUMBER OF ATOMS is {n} but the file ends after {k} atom lines"),
                ));
            };
            if line.trim_start().starts_with("ITEM:") {
                return Err(self.r.err(
                    "ATOMS",
                    format!("NUMBER OF ATOMS is {n} but the ATOMS section has {k} lines"),
                ));
            }
            let f: Vec<&str> = line.split_whitespace().collect();
            if f.len() != names.len() {
                return Err(self.r.err(
                    "ATOMS",
                    format!(
                        "atom line has {} fields, the ATOMS header has {}",
                        f.len(),
                        names.len()
                    ),
                ));
            }
            let num = |(i, name): (usize, &str)| -> Result<f64> {
                f[i].parse::<f64>().map_err(|_| {
                    self.r
                        .err(name, format!("cannot parse `{}` as a number", trunc(f[i])))
                })
            };
            let idv = f[id.0].parse::<i64>().map_err(|_| {
                self.r
                    .err("id", format!("`{}` is not an integer id", trunc(f[id.0])))
            })?;
            let mut xv = num(x)?;
            if x.1.starts_with("xs") {
                xv = lo.0 + xv * lx;
            }
            let mut yv = num(y)?;
            if y.1.starts_with("ys") {
                yv = lo.1 + yv * ly;
            }
            s.id.push(idv);
            s.x.push(c.length(xv - lo.0));
            s.z.push(c.length(yv - lo.1));
            s.vx.push(c.velocity(num(vx)?));
            s.vz.push(c.velocity(num(vy)?));
            if let (Some(o), Some(om)) = (s.omega.as_mut(), om) {
                o.push(c.omega(num(om)?));
            }
        }
        Ok(s)
    }
}

fn trunc(s: &str) -> String {
    if s.chars().count() > 60 {
        format!("{}…", s.chars().take(60).collect::<String>())
    } else {
        s.to_string()
    }
}

impl Iterator for DumpIter {
    type Item = Result<Snapshot>;
    fn next(&mut self) -> Option<Self::Item> {
        if self.done {
            return None;
        }
        let r = self.block();
        if !matches!(r, Ok(Some(_))) {
            self.done = true;
        }
        r.transpose()
    }
}
