//! # Multi-file transactions (all-or-none appends)
//!
//! An `append` may create several files in several tables (a run's snapshot partition
//! and its catalog entry, for every input file). To make it all-or-none:
//! 1. everything is written into a staging directory `STORE/.staging/txn-HOST-PID-NONCE/`
//!    (same file system, invisible to every reader), and fsynced;
//! 2. the commit point is the atomic creation of `commit.json` in that directory, which
//!    lists the moves to perform (staged path → final path), data before catalog;
//! 3. the moves are renames; then the staging directory is removed.
//!
//! A crash before step 2 leaves an ignorable staging directory, removed later by
//! [`recover`] once its owner is gone. A crash during step 3 leaves a committed
//! transaction, which [`recover`] rolls forward: every move is idempotent (a move whose
//! source is gone is done; a move whose target exists is a duplicate and is dropped).
//!
//! A move that *fails* (e.g. a read-only table directory) makes the commit roll back:
//! the moves already done are renamed back into the staging directory, `commit.json`
//! is removed (the transaction is no longer committed) and the staging directory with
//! it, so the dataset is as it was and the error is returned. If the rollback itself
//! fails, the journal is kept and the next store command rolls the transaction forward
//! with [`recover`]: either way the outcome is all-or-none and deterministic.
//!
//! Test hook: `FROSTBED_TEST_FAIL_MOVE=K` makes the K-th move (0-based) of every
//! [`Txn::commit`] fail, to test the rollback.
//! Every store command runs [`recover`] when it opens the store. The (empty) staging
//! directory itself stays once created: removing it could race with another process
//! creating its transaction inside it.

use std::fs;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::atomic::{create_dir_all_synced, fsync_dir, is_abandoned, owner_tag, write_atomic};
use super::error::{Result, StoreError};

/// Name of the staging directory under the store root.
pub const STAGING_DIR: &str = ".staging";
const COMMIT_FILE: &str = "commit.json";

/// One move of a committed transaction, paths relative to the txn dir / store root.
#[derive(Debug, Clone, Serialize, Deserialize)]
struct Move {
    staged: PathBuf,
    target: PathBuf,
}

/// What happened to one move.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MoveOutcome {
    /// The staged entry is now at its target.
    Moved,
    /// The target already existed (same content id): the staged copy was dropped.
    AlreadyPresent,
}

/// A transaction being prepared.
#[derive(Debug)]
pub struct Txn {
    root: PathBuf,
    dir: PathBuf,
    moves: Vec<Move>,
    done: bool,
}

impl Txn {
    /// Start a transaction in `root`'s staging area.
    pub fn begin(root: &Path) -> Result<Self> {
        let dir = root.join(STAGING_DIR).join(format!("txn-{}", owner_tag()));
        create_dir_all_synced(&dir)?;
        Ok(Txn {
            root: root.to_path_buf(),
            dir,
            moves: Vec::new(),
            done: false,
        })
    }

    /// The staging directory, where files are prepared.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// Register a move of `staged` (inside [`Txn::dir`]) to `target` (relative to the
    /// store root), performed in registration order at commit.
    pub fn add_move(&mut self, staged: &Path, target: &Path) -> Result<()> {
        let staged = staged
            .strip_prefix(&self.dir)
            .map_err(|_| StoreError::Meta(format!("{} is not staged", staged.display())))?
            .to_path_buf();
        self.moves.push(Move {
            staged,
            target: target.to_path_buf(),
        });
        Ok(())
    }

    /// Commit: write `commit.json` atomically (the commit point), perform the moves and
    /// remove the staging directory. Returns the outcome of each move, in order.
    pub fn commit(mut self) -> Result<Vec<MoveOutcome>> {
        sync_tree(&self.dir)?;
        let plan = serde_json::to_vec(&self.moves).map_err(|e| StoreError::Meta(e.to_string()))?;
        write_atomic(&self.dir.join(COMMIT_FILE), &plan)?;
        let fail_at = std::env::var("FROSTBED_TEST_FAIL_MOVE")
            .ok()
            .and_then(|v| v.parse::<usize>().ok());
        let mut moved = Vec::new();
        match apply_moves(&self.root, &self.dir, &self.moves, fail_at, &mut moved) {
            Ok(out) => {
                self.done = true;
                // All moves are done; a staging directory left behind is rolled forward
                // (a no-op) and removed by a later `recover`.
                let _ = fs::remove_dir_all(&self.dir);
                Ok(out)
            }
            Err(e) => {
                if self.roll_back(&moved).is_err() {
                    // Keep the journal: `recover` rolls the transaction forward.
                    self.done = true;
                }
                Err(e)
            }
        }
    }

    /// Undo the moves with indices `moved` (most recent first), then un-commit by
    /// removing `commit.json`; `Drop` then removes the staging directory.
    fn roll_back(&self, moved: &[usize]) -> Result<()> {
        for &i in moved.iter().rev() {
            let m = &self.moves[i];
            let (src, dst) = (self.dir.join(&m.staged), self.root.join(&m.target));
            fs::rename(&dst, &src).map_err(|e| StoreError::io(&dst, e))?;
            if let Some(parent) = dst.parent() {
                fsync_dir(parent)?;
            }
        }
        let commit = self.dir.join(COMMIT_FILE);
        fs::remove_file(&commit).map_err(|e| StoreError::io(&commit, e))?;
        fsync_dir(&self.dir)
    }
}

impl Drop for Txn {
    fn drop(&mut self) {
        if !self.done {
            let _ = fs::remove_dir_all(&self.dir);
        }
    }
}

/// fsync every file and directory under `dir`.
fn sync_tree(dir: &Path) -> Result<()> {
    for e in fs::read_dir(dir)
        .map_err(|e| StoreError::io(dir, e))?
        .flatten()
    {
        let p = e.path();
        if p.is_dir() {
            sync_tree(&p)?;
        } else {
            fs::File::open(&p)
                .and_then(|f| f.sync_all())
                .map_err(|e| StoreError::io(&p, e))?;
        }
    }
    fsync_dir(dir)
}

/// Perform the moves in order; `moved` collects the indices of those renamed here.
fn apply_moves(
    root: &Path,
    dir: &Path,
    moves: &[Move],
    fail_at: Option<usize>,
    moved: &mut Vec<usize>,
) -> Result<Vec<MoveOutcome>> {
    let mut out = Vec::with_capacity(moves.len());
    for (i, m) in moves.iter().enumerate() {
        let src = dir.join(&m.staged);
        let dst = root.join(&m.target);
        if fail_at == Some(i) {
            return Err(StoreError::io(
                &dst,
                std::io::Error::other("injected failure (FROSTBED_TEST_FAIL_MOVE)"),
            ));
        }
        if !src.exists() {
            out.push(MoveOutcome::Moved); // done before a crash, or by a recovering process
            continue;
        }
        if let Some(parent) = dst.parent() {
            create_dir_all_synced(parent)?;
        }
        let outcome = if dst.exists() {
            MoveOutcome::AlreadyPresent
        } else {
            match fs::rename(&src, &dst) {
                Ok(()) => {
                    moved.push(i);
                    MoveOutcome::Moved
                }
                // A concurrent identical append got there first (non-empty target dir).
                Err(_) if dst.exists() => MoveOutcome::AlreadyPresent,
                Err(e) => return Err(StoreError::io(&dst, e)),
            }
        };
        if let Some(parent) = dst.parent() {
            fsync_dir(parent)?;
        }
        out.push(outcome);
    }
    Ok(out)
}

/// Roll a committed transaction forward and remove its staging directory.
fn apply(root: &Path, dir: &Path, moves: &[Move]) -> Result<Vec<MoveOutcome>> {
    let out = apply_moves(root, dir, moves, None, &mut Vec::new())?;
    fs::remove_dir_all(dir).map_err(|e| StoreError::io(dir, e))?;
    Ok(out)
}

/// Roll forward committed transactions of dead owners and remove abandoned ones.
/// Returns `(rolled_forward, removed)`.
pub fn recover(root: &Path) -> (usize, usize) {
    let staging = root.join(STAGING_DIR);
    let (mut rolled, mut removed) = (0, 0);
    let Ok(rd) = fs::read_dir(&staging) else {
        return (0, 0);
    };
    for e in rd.flatten() {
        let path = e.path();
        let name = e.file_name().to_string_lossy().into_owned();
        if !is_abandoned(&path, &name) {
            continue;
        }
        let plan = fs::read(path.join(COMMIT_FILE))
            .ok()
            .and_then(|b| serde_json::from_slice::<Vec<Move>>(&b).ok());
        match plan {
            Some(moves) => {
                if apply(root, &path, &moves).is_ok() {
                    rolled += 1;
                }
            }
            None => {
                if fs::remove_dir_all(&path).is_ok() {
                    removed += 1;
                }
            }
        }
    }
    (rolled, removed)
}
