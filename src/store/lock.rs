//! # Per-run writer locks
//!
//! Every process that writes a run's data holds that run's lock for as long as it
//! writes: `append` from its conflict check through its commit, `simulate` (new run or
//! `--resume`) from before its first write until the run is complete, and
//! [`Store::link_run`](super::Store::link_run). A second writer of the same run gets
//! [`StoreError::RunLocked`] instead of writing beside the first.
//!
//! The lock is an advisory lock (`flock`, through [`std::fs::File::try_lock`]) on
//! `STORE/.locks/<run>.lock`. It is released when the [`RunLock`] is dropped and, by the
//! kernel, when its process dies, so a killed writer never leaves a run locked. Lock
//! files are never removed (removing one could race with a process locking it); they
//! are empty, and the dot-directory is ignored by every reader (`query`, the stages, and
//! polars, pyarrow and DuckDB scans of the tables). Locks protect writers on one host
//! and on file systems whose `flock` spans hosts.

use std::fs::{File, OpenOptions, TryLockError};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use super::atomic::create_dir_all_synced;
use super::catalog::check_run_id;
use super::error::{Result, StoreError};

/// Directory of the lock files under the store root.
pub const LOCKS_DIR: &str = ".locks";

/// A held writer lock on one run (or on another name, [`try_lock_name`]); released on drop.
#[derive(Debug)]
pub struct RunLock {
    run: String,
    path: PathBuf,
    _file: File,
}

impl RunLock {
    /// The locked run (or name).
    pub fn run(&self) -> &str {
        &self.run
    }
    /// The lock file.
    pub fn path(&self) -> &Path {
        &self.path
    }
}

/// Take `run`'s lock in store `root`, failing at once with [`StoreError::RunLocked`] if
/// another writer holds it.
pub fn lock_run(root: &Path, run: &str) -> Result<RunLock> {
    check_run_id(run)?;
    match try_lock_name(root, run)? {
        Some(lock) => Ok(lock),
        None => Err(StoreError::RunLocked {
            run: run.to_string(),
        }),
    }
}

/// Open (creating it) the lock file `.locks/<name>.lock`.
fn open_lock_file(root: &Path, name: &str) -> Result<(PathBuf, File)> {
    let dir = root.join(LOCKS_DIR);
    create_dir_all_synced(&dir)?;
    let path = dir.join(format!("{name}.lock"));
    let file = OpenOptions::new()
        .read(true)
        .write(true)
        .create(true)
        .truncate(false)
        .open(&path)
        .map_err(|e| StoreError::io(&path, e))?;
    Ok((path, file))
}

/// Take the lock `.locks/<name>.lock` if it is free (`Ok(None)` if another process holds
/// it). Besides run ids, the store locks names that cannot be run ids (they start with a
/// dot): the catalog's compaction ([`super::compact`]) and the content index
/// ([`super::index`]).
pub fn try_lock_name(root: &Path, name: &str) -> Result<Option<RunLock>> {
    let (path, file) = open_lock_file(root, name)?;
    match file.try_lock() {
        Ok(()) => Ok(Some(RunLock {
            run: name.to_string(),
            path,
            _file: file,
        })),
        Err(TryLockError::WouldBlock) => Ok(None),
        Err(TryLockError::Error(e)) => Err(StoreError::io(&path, e)),
    }
}

/// Take the lock `.locks/<name>.lock`, waiting for as long as another process holds it
/// (for locks held only briefly, such as the content index's).
pub fn lock_name_blocking(root: &Path, name: &str) -> Result<RunLock> {
    let (path, file) = open_lock_file(root, name)?;
    file.lock().map_err(|e| StoreError::io(&path, e))?;
    Ok(RunLock {
        run: name.to_string(),
        path,
        _file: file,
    })
}

/// Take `run`'s lock, waiting up to `wait` for another writer to release it.
pub fn lock_run_wait(root: &Path, run: &str, wait: Duration) -> Result<RunLock> {
    let start = Instant::now();
    loop {
        match lock_run(root, run) {
            Err(StoreError::RunLocked { .. }) if start.elapsed() < wait => {
                std::thread::sleep(Duration::from_millis(20));
            }
            other => return other,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_second_lock_of_a_run_fails_until_the_first_is_dropped() {
        let root = std::env::temp_dir().join(format!("frostbed-lock-{}", std::process::id()));
        let a = lock_run(&root, "sim-a").unwrap();
        let err = lock_run(&root, "sim-a").unwrap_err();
        assert!(
            err.to_string().contains("sim-a") && err.to_string().contains("another process"),
            "{err}"
        );
        let _b = lock_run(&root, "sim-b").unwrap();
        assert!(lock_run_wait(&root, "sim-a", Duration::from_millis(50)).is_err());
        drop(a);
        let again = lock_run_wait(&root, "sim-a", Duration::from_secs(5)).unwrap();
        assert_eq!(again.run(), "sim-a");
        assert!(again.path().starts_with(root.join(LOCKS_DIR)));
        std::fs::remove_dir_all(&root).ok();
    }
}
