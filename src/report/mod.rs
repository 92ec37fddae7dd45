//! # The report: the store's stage tables as an HTML page with SVG figures
//!
//! [`write_report`] reads the store (catalog, `profiles`, `fits`, `frozen`,
//! `regressions`, and one run's `snapshots`) and writes `OUT/index.html` plus one SVG per
//! figure, drawn with plotters' SVG backend (no bitmap backend, no font files):
//!
//! The page answers first: the summary panel ([`summary`]: per parameter set `T_c`, the
//! slopes against theory, `T_fit/T_kin`, the runs; one line per criterion of the seed),
//! then the figures, then the provenance (settings ids, versions, the store) collapsed.
//!
//! | section | figures | from |
//! | --- | --- | --- |
//! | the whole bed and three EOS (seed's Fig. 1) | one per run with bed-window fits ([`whole_bed`]; a spread of [`ReportOptions::max_profile_runs`] inline, the others collapsed) | `profiles`, `fits` (`window = "bed"`) |
//! | temperature fits (seed's Figs. 2–6) | one per run (at most [`ReportOptions::max_profile_runs`], spread over `T`) | `profiles`, `fits` |
//! | frozen layers against `T` (Fig. 7) | one per parameter set | `frozen`, `regressions` |
//! | the bed with its frozen disks (Fig. 8) | one run below `T_c` | `snapshots`, `frozen` |
//! | `T_fit` against `T_kin` | one | `fits` |
//! | `T_c` in J against `m g D` | one | `regressions` |
//! | details: regressions, where the beds freeze, the seed's figures beside ours | – | `regressions`, `frozen`, theory |
//!
//! Units: reduced (lengths in `D`, temperatures in `m g D`), SI in J; every axis says which.
//! A missing, empty or unreadable table skips its figures with a note in the page; only
//! a missing store directory and failures to write the output are errors.
//!
//! Writing is atomic per file (temporary name in the same directory, fsync, rename): the
//! figures first, then `index.html`, so a crash leaves the previous `index.html` or the
//! new one, never a part of one. Figures of an earlier report (`fig-*.svg`) that the new
//! page does not reference are removed afterwards.

pub mod bed;
pub mod compare;
pub mod data;
pub mod field;
pub mod figures;
mod freeze;
pub mod html;
pub mod plot;
mod sections;
mod seed;
pub mod summary;
pub mod whole_bed;

use std::path::{Path, PathBuf};

use crate::store::atomic::write_atomic;
use crate::store::Store;

pub use data::SettingsShown;
pub use figures::Density;

/// What the report shows.
#[derive(Debug, Clone, PartialEq)]
pub struct ReportOptions {
    /// At most this many profile-fit figures, spread over temperature (0: none).
    pub max_profile_runs: usize,
    /// Settings ids to show where a table holds several (else the one with most rows).
    pub settings: Vec<String>,
    /// The run of the bed figure (default: the coldest run below `T_c`).
    pub snapshot_run: Option<String>,
    /// The runs whose fits and frozen layers are shown (empty: every run in the store;
    /// `frostbed run` gives its pipeline's runs).
    pub runs: Vec<String>,
    /// Where the repository's `docs/` is, as a link from the page (default `../docs`,
    /// right for a report written to `report/` at the repository root).
    pub docs_href: String,
    /// The density the profile figures draw (default: slice-area fractions).
    pub density: Density,
}

impl Default for ReportOptions {
    fn default() -> Self {
        ReportOptions {
            max_profile_runs: 12,
            settings: Vec::new(),
            snapshot_run: None,
            runs: Vec::new(),
            docs_href: "../docs".into(),
            density: Density::Area,
        }
    }
}

/// One figure written.
#[derive(Debug, Clone, PartialEq)]
pub struct FigureInfo {
    /// File name in the output directory.
    pub file: String,
    /// Kind: `whole-bed`, `profile-fit`, `zeta-vs-t`, `bed`, `tfit-vs-tkin`, `tc-vs-energy`.
    pub kind: String,
    /// What it shows (a run, a parameter set, or empty).
    pub subject: String,
}

/// What [`write_report`] wrote.
#[derive(Debug, Clone, PartialEq)]
pub struct ReportSummary {
    /// The page.
    pub index: PathBuf,
    /// The store read.
    pub store: PathBuf,
    /// Figures written, in page order.
    pub figures: Vec<FigureInfo>,
    /// Notes in the page: what is not shown and why.
    pub notes: Vec<String>,
    /// Settings ids shown per table.
    pub settings: Vec<SettingsShown>,
}

/// Errors of the report.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    /// The store directory does not exist.
    #[error("store {0}: no such directory (give the store with --store DIR)")]
    NoStore(PathBuf),
    /// Writing an output file failed.
    #[error("writing {path}: {reason}")]
    Write {
        /// The file or directory.
        path: PathBuf,
        /// Why.
        reason: String,
    },
}

/// A figure made by a section: file name, kind, subject and SVG text.
pub(crate) struct Rendered {
    pub file: String,
    pub kind: &'static str,
    pub subject: String,
    pub svg: String,
}

/// Write `out_dir/index.html` and its figures from the store (see the module docs).
pub fn write_report(
    store: &Store,
    out_dir: &Path,
    opts: &ReportOptions,
) -> Result<ReportSummary, ReportError> {
    if !store.root().is_dir() {
        return Err(ReportError::NoStore(store.root().to_path_buf()));
    }
    let werr = |path: &Path, reason: String| ReportError::Write {
        path: path.to_path_buf(),
        reason,
    };
    std::fs::create_dir_all(out_dir).map_err(|e| werr(out_dir, e.to_string()))?;
    let built = sections::build(store, opts);
    let mut figures = Vec::new();
    for r in &built.rendered {
        let path = out_dir.join(&r.file);
        write_atomic(&path, r.svg.as_bytes()).map_err(|e| werr(&path, e.to_string()))?;
        figures.push(FigureInfo {
            file: r.file.clone(),
            kind: r.kind.to_string(),
            subject: r.subject.clone(),
        });
    }
    let store_path =
        std::fs::canonicalize(store.root()).unwrap_or_else(|_| store.root().to_path_buf());
    let page = html::page(
        &store_path.display().to_string(),
        crate::store::schema::FROSTBED_VERSION,
        &built.lede,
        &built.settings,
        &built.summary,
        &built.sections,
    );
    let index = out_dir.join("index.html");
    write_atomic(&index, page.as_bytes()).map_err(|e| werr(&index, e.to_string()))?;
    remove_stale(out_dir, &figures);
    Ok(ReportSummary {
        index,
        store: store_path,
        figures,
        notes: std::iter::once(&built.summary)
            .chain(&built.sections)
            .flat_map(|s| s.notes.iter().cloned())
            .collect(),
        settings: built.settings,
    })
}

/// A note naming the store's failed simulations (catalog status `failed`): no table and
/// no figure holds them.
pub(crate) fn failed_note(runs: &[crate::store::RunEntry]) -> Option<String> {
    let failed: Vec<String> = runs
        .iter()
        .filter(|e| e.status == crate::store::RunStatus::Failed)
        .map(|e| {
            let set = e.param_set.as_deref().unwrap_or("no set");
            let why = e.failure.as_deref().unwrap_or("no reason recorded");
            format!("{} ({set}): {why}", e.run)
        })
        .collect();
    (!failed.is_empty()).then(|| {
        format!(
            "{} simulation(s) in the store failed and are in no table or figure: {}.",
            failed.len(),
            failed.join("; ")
        )
    })
}

/// Remove `fig-*.svg` files of earlier reports that the page no longer references.
fn remove_stale(out_dir: &Path, figures: &[FigureInfo]) {
    let Ok(rd) = std::fs::read_dir(out_dir) else {
        return;
    };
    for e in rd.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        if name.starts_with("fig-")
            && name.ends_with(".svg")
            && !figures.iter().any(|f| f.file == name)
        {
            let _ = std::fs::remove_file(e.path());
        }
    }
}

/// A file-name-safe form of a run id or set label.
pub(crate) fn slug(s: &str) -> String {
    s.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || "-_.".contains(c) {
                c
            } else {
                '_'
            }
        })
        .collect()
}

/// Indices of `cap` of `n` items sorted by temperature, spread evenly (all if `n <= cap`).
pub fn spread(n: usize, cap: usize) -> Vec<usize> {
    if n <= cap {
        return (0..n).collect();
    }
    if cap == 0 {
        return Vec::new();
    }
    if cap == 1 {
        return vec![n / 2];
    }
    let mut v: Vec<usize> = (0..cap)
        .map(|i| (2 * i * (n - 1) + (cap - 1)) / (2 * (cap - 1)))
        .collect();
    v.dedup();
    v
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spread_keeps_the_ends_and_is_even() {
        assert_eq!(spread(5, 12), vec![0, 1, 2, 3, 4]);
        assert_eq!(spread(30, 4), vec![0, 10, 19, 29]);
        assert_eq!(spread(13, 12).len(), 12);
        assert_eq!(spread(7, 0), Vec::<usize>::new());
        assert_eq!(spread(7, 1), vec![3]);
        assert_eq!(slug("a b/c"), "a_b_c");
    }
}
