//! # Sessions: when the store must be searched for abandoned temporary files
//!
//! A process killed while writing leaves a temporary file ([`super::atomic`]) somewhere in
//! the store, e.g. in `snapshots/run=<run>/`. Finding it means reading every directory of
//! the store, a cost that grows with the number of runs; so it is done only when some
//! process may have left one:
//!
//! ```text
//! .locks/sessions/HOST-PID-NONCE   a process that has written temporary files here
//! .locks/sessions/.swept           its modification time: the last full search
//! ```
//!
//! - A process creates its marker before its first temporary file in a store
//!   ([`note_temp`], called by [`super::atomic::AtomicFile::create`]) and removes it when
//!   it exits normally ([`finish`], called at the end of `main`). By then every temporary
//!   file it made has been renamed or removed (they are removed when dropped).
//! - [`super::Store::open`] searches the whole store ([`super::atomic::cleanup_stale`])
//!   when a marker's owner is gone (same host and no such process, or older than
//!   [`STALE_AFTER`] from any host), when the last search is older than [`STALE_AFTER`]
//!   or was never made (a store written before sessions existed is searched once this
//!   way); then it removes the markers of the owners it found gone. Otherwise it does
//!   not read the store's partitions at all.
//!
//! A library user that never calls [`finish`] leaves its marker, so the next opener
//! searches: slower, never wrong.

use std::fs;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::time::SystemTime;

use super::atomic::{
    create_dir_all_synced, fsync_dir, host_name, owner_tag, parse_owner, STALE_AFTER,
};
use super::lock::LOCKS_DIR;

/// Directory of the session markers, under `.locks/`.
pub const SESSIONS: &str = "sessions";
/// File whose modification time is the last full search.
const SWEPT: &str = ".swept";

/// A store opened by this process.
struct Opened {
    root: PathBuf,
    /// No temporary file could be abandoned in it when it was opened (it did not exist,
    /// or it had just been searched).
    clean: bool,
    /// This process's marker, once made.
    marker: Option<PathBuf>,
}

/// Stores opened by this process.
static OPENED: Mutex<Vec<Opened>> = Mutex::new(Vec::new());

fn sessions_dir(root: &Path) -> PathBuf {
    root.join(LOCKS_DIR).join(SESSIONS)
}

/// Remember that this process uses the store at `root` (its marker is made lazily);
/// `clean`: no abandoned temporary file can be in it now (it did not exist, or it was
/// just searched).
pub fn register(root: &Path, clean: bool) {
    let mut o = OPENED.lock().unwrap_or_else(|p| p.into_inner());
    match o.iter_mut().find(|s| s.root == root) {
        Some(s) => s.clean |= clean,
        None => o.push(Opened {
            root: root.to_path_buf(),
            clean,
            marker: None,
        }),
    }
}

/// A temporary file is about to be created at `path`: make this process's marker in the
/// store holding `path`, if it has none yet. A failure to make it is returned: the
/// temporary file must not be created unmarked.
pub fn note_temp(path: &Path) -> std::io::Result<()> {
    let mut o = OPENED.lock().unwrap_or_else(|p| p.into_inner());
    for s in o.iter_mut() {
        if s.marker.is_some() || !path.starts_with(&s.root) {
            continue;
        }
        let dir = sessions_dir(&s.root);
        let first = !dir.is_dir();
        create_dir_all_synced(&dir).map_err(std::io::Error::other)?;
        if first && s.clean {
            // A new store: nothing to search for yet.
            fs::File::create(dir.join(SWEPT))?;
        }
        let m = dir.join(owner_tag());
        fs::File::create_new(&m)?;
        fsync_dir(&dir).map_err(std::io::Error::other)?;
        s.marker = Some(m);
    }
    Ok(())
}

/// Remove this process's markers: call when every temporary file it made is gone (at
/// the end of `main`).
pub fn finish() {
    let mut o = OPENED.lock().unwrap_or_else(|p| p.into_inner());
    for s in o.iter_mut() {
        if let Some(m) = s.marker.take() {
            let _ = fs::remove_file(m);
        }
    }
}

fn older_than_stale(path: &Path) -> bool {
    fs::symlink_metadata(path)
        .and_then(|m| m.modified())
        .ok()
        .and_then(|t| SystemTime::now().duration_since(t).ok())
        .is_none_or(|age| age > STALE_AFTER)
}

/// Whether the store at `root` must be searched for abandoned temporary files, and the
/// markers of owners found gone (to remove after the search with [`swept`]).
pub fn search_due(root: &Path) -> Option<Vec<PathBuf>> {
    let dir = sessions_dir(root);
    let mut gone = Vec::new();
    let Ok(rd) = fs::read_dir(&dir) else {
        return Some(gone);
    };
    let host = host_name();
    for e in rd.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        if name.starts_with('.') {
            continue;
        }
        let dead = match parse_owner(&name) {
            Some((h, pid)) if h == host => !Path::new(&format!("/proc/{pid}")).exists(),
            _ => false,
        };
        if dead || older_than_stale(&e.path()) {
            gone.push(e.path());
        }
    }
    (!gone.is_empty() || older_than_stale(&dir.join(SWEPT))).then_some(gone)
}

/// After a full search: record its time and remove the markers in `gone`.
pub fn swept(root: &Path, gone: &[PathBuf]) {
    let dir = sessions_dir(root);
    if create_dir_all_synced(&dir).is_err() {
        return;
    }
    let stamp = dir.join(SWEPT);
    let _ = fs::File::create(&stamp).and_then(|f| f.set_modified(SystemTime::now()));
    for m in gone {
        let _ = fs::remove_file(m);
    }
}
