//! # Compaction of the catalog
//!
//! Folds the per-run entries `runs/<run>.parquet` into a new checkpoint
//! ([`super::checkpoint`]) and removes them, so that reading the catalog costs one
//! columnar file plus at most a few hundred small ones, whatever the number of runs.
//!
//! Steps, under the compaction lock `.locks/.compact.lock` (one compaction at a time;
//! another process finding it held skips its own):
//! 1. list the entry files and take the writer lock of each one's run without waiting
//!    ([`super::lock`]): a run being written (a simulation streaming, an append
//!    committing) keeps its entry for a later compaction;
//! 2. read the locked entries, and stream the old checkpoint (sorted by run id) into a
//!    new one under a temporary name, merging the entries in order (an entry replaces
//!    its run's old row);
//! 3. fsync, rename over `runs/0-checkpoint.parquet` (the commit point), fsync the directory;
//! 4. remove the folded entry files (each holds what its row in the new checkpoint
//!    holds), fsync the directory, release the locks.
//!
//! A kill before 3 leaves the old checkpoint and every entry (and a temporary file that
//! the next store command removes); a kill during 4 leaves the new checkpoint and some
//! entries equal to their rows. Readers get the same catalog in every case (the rule of
//! [`super::checkpoint`]). Since every writer of an entry holds its run's lock, an entry
//! cannot change between being read in 2 and removed in 4.
//!
//! When: after every write of an entry ([`super::Store::put_run`], `begin_run`,
//! `complete_run`, `append`) and every full read of the catalog, once there are
//! [`COMPACT_AT`] entry files; a compaction then folds whatever it can lock, if that is
//! at least half of [`COMPACT_AT`] (so that runs held by long simulations do not make
//! every write rewrite the checkpoint). `frostbed runs compact` folds every free entry.
//!
//! Test hooks: `FROSTBED_TEST_COMPACT_AT=N` replaces [`COMPACT_AT`];
//! `FROSTBED_TEST_COMPACT_DELAY_MS=N` sleeps before the rename of step 3 and after each
//! removal of step 4, so that tests can kill a compaction or read beside one.

use std::collections::BTreeSet;
use std::path::Path;
use std::time::Duration;

use arrow::array::{Array, BooleanArray, RecordBatch, StringArray};
use arrow::compute::{concat_batches, filter_record_batch, sort_to_indices, take_record_batch};

use super::atomic::fsync_dir;
use super::catalog::{check_run_id, read_entry, RunEntry};
use super::checkpoint::{
    checkpoint_batch, checkpoint_schema, entry_files, for_each_checkpoint_batch, is_not_found,
    CheckpointWriter,
};
use super::error::{Result, StoreError};
use super::lock::{try_lock_name, RunLock};
use super::schema::RUNS;

/// Name of the compaction lock (`.locks/.compact.lock`; not a run id).
pub const COMPACT_LOCK: &str = ".compact";
/// Entry files at which writers and readers compact the catalog.
pub const COMPACT_AT: usize = 256;

/// What a compaction did.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Compaction {
    /// Entries folded into the new checkpoint (and removed).
    pub folded: usize,
    /// Entry files left as they were: their runs were being written.
    pub kept: usize,
    /// Rows of the new checkpoint (runs in it).
    pub rows: usize,
}

/// The entry count that triggers a compaction ([`COMPACT_AT`], or the test hook's value).
pub fn compact_at() -> usize {
    std::env::var("FROSTBED_TEST_COMPACT_AT")
        .ok()
        .and_then(|v| v.parse::<usize>().ok())
        .map_or(COMPACT_AT, |n| n.max(1))
}

fn pause() {
    if let Some(ms) = std::env::var("FROSTBED_TEST_COMPACT_DELAY_MS")
        .ok()
        .and_then(|v| v.parse::<u64>().ok())
    {
        std::thread::sleep(Duration::from_millis(ms));
    }
}

/// Compact if `runs/` holds at least [`compact_at`] entry files (`entries`, when the
/// caller has just counted them). Errors are not the caller's: the catalog reads the same
/// without a compaction, so they are dropped.
pub fn maybe_compact(root: &Path, entries: Option<usize>) {
    let at = compact_at();
    let n = match entries {
        Some(n) => n,
        None => entry_files(&root.join(RUNS)).map_or(0, |f| f.len()),
    };
    if n >= at {
        let _ = compact(root, at.div_ceil(2));
    }
}

/// Fold every entry whose run is free into a new checkpoint, if there are at least `min`
/// of them (`Ok(None)`: too few, or another process is compacting). See the module docs.
pub fn compact(root: &Path, min: usize) -> Result<Option<Compaction>> {
    let runs_dir = root.join(RUNS);
    let Some(_guard) = try_lock_name(root, COMPACT_LOCK)? else {
        return Ok(None);
    };
    let mut kept = 0;
    let mut locked: Vec<(RunLock, std::path::PathBuf)> = Vec::new();
    for (run, path) in entry_files(&runs_dir)? {
        // A file that is not a run's entry (its name is no run id) is left alone.
        if check_run_id(&run).is_err() {
            kept += 1;
            continue;
        }
        match try_lock_name(root, &run)? {
            Some(l) => locked.push((l, path)),
            None => kept += 1,
        }
    }
    if locked.len() < min.max(1) {
        return Ok(None);
    }
    let mut entries: Vec<RunEntry> = Vec::new();
    let mut folded_paths = Vec::new();
    for (lock, path) in &locked {
        match read_entry(path) {
            // A file whose entry names another run is left for a reader to report.
            Ok(e) if e.run == lock.run() => {
                entries.push(e);
                folded_paths.push(path.clone());
            }
            Ok(_) => kept += 1,
            Err(e) if is_not_found(&e) => {}
            Err(e) => return Err(e),
        }
    }
    entries.sort_by(|a, b| a.run.cmp(&b.run));
    let new_rows = checkpoint_batch(&entries)?;
    let folded: BTreeSet<&str> = entries.iter().map(|e| e.run.as_str()).collect();
    let mut w = CheckpointWriter::new(&runs_dir)?;
    let mut next = 0; // first row of `new_rows` not written yet
    for_each_checkpoint_batch(&runs_dir, &mut |old| {
        let runs = run_column(&old)?;
        let keep: BooleanArray = (0..runs.len())
            .map(|k| Some(!folded.contains(runs.value(k))))
            .collect();
        let old = filter_record_batch(&old, &keep)?;
        let last = run_column(&old)?;
        if last.is_empty() {
            return Ok(());
        }
        // The new rows sorting before this batch's last run go in with it.
        let hi = last.value(last.len() - 1);
        let new_runs = run_column(&new_rows)?;
        let mut end = next;
        while end < new_rows.num_rows() && new_runs.value(end) < hi {
            end += 1;
        }
        let part = new_rows.slice(next, end - next);
        next = end;
        w.write(&sorted(&[old, part])?)
    })?;
    w.write(&new_rows.slice(next, new_rows.num_rows() - next))?;
    let rows = w.rows();
    w.commit(&pause)?;
    for p in &folded_paths {
        std::fs::remove_file(p)
            .or_else(|e| {
                if e.kind() == std::io::ErrorKind::NotFound {
                    Ok(())
                } else {
                    Err(e)
                }
            })
            .map_err(|e| StoreError::io(p, e))?;
        pause();
    }
    fsync_dir(&runs_dir)?;
    Ok(Some(Compaction {
        folded: folded_paths.len(),
        kept,
        rows,
    }))
}

fn run_column(b: &RecordBatch) -> Result<&StringArray> {
    b.column(0)
        .as_any()
        .downcast_ref::<StringArray>()
        .ok_or_else(|| StoreError::Schema {
            table: RUNS.into(),
            reason: "checkpoint column `run` is not a string column".into(),
        })
}

/// `parts` concatenated and sorted by run id.
fn sorted(parts: &[RecordBatch]) -> Result<RecordBatch> {
    let all = concat_batches(&checkpoint_schema(), parts)?;
    let idx = sort_to_indices(all.column(0), None, None)?;
    Ok(take_record_batch(&all, &idx)?)
}
