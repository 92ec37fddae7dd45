//! # Atomic files and crash cleanup
//!
//! Every file of the store becomes visible only once it is complete:
//! 1. it is written under a temporary name in the *same directory* as its final name,
//!    `.NAME.tmp-HOST-PID-NONCE`, which no reader picks up (Parquet globs ask for
//!    `*.parquet`; pyarrow, polars' hive scan and DuckDB skip dot-files too);
//! 2. the file is fsynced, renamed to its final name (or hard-linked, when an existing
//!    file must not be replaced), and the directory is fsynced.
//!
//! A process killed at any point leaves the dataset as it was plus, at most, such a
//! temporary file. [`cleanup_stale`] (run when a store command opens the store and
//! [`super::session`] says a process may have left one) removes temporary files whose
//! owner is gone: same host and the process no
//! longer exists, or, from any host, older than [`STALE_AFTER`]. A live writer's
//! temporary files are never touched, so cleanup is safe while other processes write.

use std::fs::{self, File};
use std::io::{self, BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::{Duration, SystemTime, UNIX_EPOCH};

use super::error::{Result, StoreError};

/// A temporary file older than this is removed whatever its owner (24 h).
pub const STALE_AFTER: Duration = Duration::from_secs(24 * 3600);

/// The marker inside temporary names.
const TMP_MARK: &str = ".tmp-";

static NONCE: AtomicU64 = AtomicU64::new(0);

/// This machine's host name (from `/proc/sys/kernel/hostname`), sanitised for file names.
pub fn host_name() -> String {
    let raw = fs::read_to_string("/proc/sys/kernel/hostname")
        .or_else(|_| fs::read_to_string("/etc/hostname"))
        .unwrap_or_else(|_| "localhost".to_string());
    let clean: String = raw
        .trim()
        .chars()
        .map(|c| if c.is_ascii_alphanumeric() { c } else { '_' })
        .collect();
    if clean.is_empty() {
        "localhost".into()
    } else {
        clean
    }
}

/// A process-unique token: nanoseconds since the epoch mixed with a counter.
pub fn unique_token() -> String {
    let nanos = SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map(|d| d.as_nanos())
        .unwrap_or(0);
    let n = NONCE.fetch_add(1, Ordering::Relaxed);
    format!("{:x}{:x}{:04x}", nanos, std::process::id(), n)
}

/// The owner tag used in temporary names: `HOST-PID-NONCE`.
pub fn owner_tag() -> String {
    format!("{}-{}-{}", host_name(), std::process::id(), unique_token())
}

/// Temporary name for `final_name` in the same directory.
fn temp_path(final_path: &Path) -> PathBuf {
    let name = final_path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    final_path.with_file_name(format!(".{name}{TMP_MARK}{}", owner_tag()))
}

/// Whether a file name is one of our temporary names.
pub fn is_temp_name(name: &str) -> bool {
    name.starts_with('.') && name.contains(TMP_MARK)
}

/// Create `dir` and its parents, fsyncing every directory created (and its parent).
pub fn create_dir_all_synced(dir: &Path) -> Result<()> {
    if dir.is_dir() {
        return Ok(());
    }
    if let Some(parent) = dir.parent() {
        if !parent.as_os_str().is_empty() {
            create_dir_all_synced(parent)?;
        }
    }
    match fs::create_dir(dir) {
        Ok(()) => {}
        Err(e) if e.kind() == io::ErrorKind::AlreadyExists => return Ok(()),
        Err(e) => return Err(StoreError::io(dir, e)),
    }
    if let Some(parent) = dir.parent() {
        if !parent.as_os_str().is_empty() {
            fsync_dir(parent)?;
        }
    }
    Ok(())
}

/// Whether this process fsyncs what it writes (see [`set_durable`]).
static DURABLE: AtomicBool = AtomicBool::new(true);

/// Turn this process's fsyncs of files and directories off (or on again). Only for
/// generating throw-away stores fast (`frostbed bench catalog` fills its stores so): a
/// crash of the machine can then lose or tear what was written. Renames stay atomic.
pub fn set_durable(on: bool) {
    DURABLE.store(on, Ordering::Relaxed);
}

fn durable() -> bool {
    DURABLE.load(Ordering::Relaxed)
}

/// fsync a directory, making renames and creations inside it durable.
pub fn fsync_dir(dir: &Path) -> Result<()> {
    if !durable() {
        return Ok(());
    }
    let f = File::open(dir).map_err(|e| StoreError::io(dir, e))?;
    f.sync_all().map_err(|e| StoreError::io(dir, e))
}

/// A file being written under a temporary name; see the module docs.
///
/// Dropping it without [`AtomicFile::commit`] removes the temporary file.
#[derive(Debug)]
pub struct AtomicFile {
    final_path: PathBuf,
    temp_path: PathBuf,
    file: Option<BufWriter<File>>,
}

impl AtomicFile {
    /// Start a file that will appear as `final_path`. The directory must exist.
    pub fn create(final_path: &Path) -> Result<Self> {
        let temp_path = temp_path(final_path);
        // Marked first, so that a kill from here on is found ([`super::session`]).
        super::session::note_temp(&temp_path).map_err(|e| StoreError::io(&temp_path, e))?;
        // Readable too: a Parquet footer is checked and amended in place (`footer`).
        let file = File::options()
            .read(true)
            .write(true)
            .create_new(true)
            .open(&temp_path)
            .map_err(|e| StoreError::io(&temp_path, e))?;
        Ok(AtomicFile {
            final_path: final_path.to_path_buf(),
            temp_path,
            file: Some(BufWriter::with_capacity(1 << 20, file)),
        })
    }

    /// The name the file will have once committed.
    pub fn final_path(&self) -> &Path {
        &self.final_path
    }

    /// The temporary name it has now.
    pub fn temp_path(&self) -> &Path {
        &self.temp_path
    }

    /// The writer (buffered).
    pub fn writer(&mut self) -> &mut BufWriter<File> {
        self.file.as_mut().expect("AtomicFile used after commit")
    }

    /// Take the buffered writer, e.g. to hand it to a Parquet writer; give it back
    /// with [`AtomicFile::commit_with`].
    pub fn take_writer(&mut self) -> BufWriter<File> {
        self.file.take().expect("AtomicFile writer already taken")
    }

    fn sync(&self, w: BufWriter<File>) -> Result<()> {
        let f = w
            .into_inner()
            .map_err(|e| StoreError::io(&self.temp_path, e.into_error()))?;
        if !durable() {
            return Ok(());
        }
        f.sync_all().map_err(|e| StoreError::io(&self.temp_path, e))
    }

    /// fsync, rename over the final name (replacing any file there), fsync the directory.
    pub fn commit(mut self) -> Result<PathBuf> {
        let w = self.take_writer();
        self.commit_with(w, true)
    }

    /// Like [`AtomicFile::commit`], with the writer given back; `replace = false` refuses
    /// to replace an existing final file and returns `Ok(None)`-like
    /// [`io::ErrorKind::AlreadyExists`] as `StoreError::Io`.
    pub fn commit_with(mut self, mut w: BufWriter<File>, replace: bool) -> Result<PathBuf> {
        w.flush().map_err(|e| StoreError::io(&self.temp_path, e))?;
        self.sync(w)?;
        if replace {
            fs::rename(&self.temp_path, &self.final_path)
                .map_err(|e| StoreError::io(&self.final_path, e))?;
        } else {
            // A hard link fails atomically if the target exists (also on NFS).
            let linked = fs::hard_link(&self.temp_path, &self.final_path);
            let _ = fs::remove_file(&self.temp_path);
            linked.map_err(|e| StoreError::io(&self.final_path, e))?;
        }
        let dir = self.final_path.parent().unwrap_or(Path::new("."));
        fsync_dir(dir)?;
        self.temp_path = PathBuf::new();
        Ok(self.final_path.clone())
    }
}

impl Drop for AtomicFile {
    fn drop(&mut self) {
        if !self.temp_path.as_os_str().is_empty() {
            self.file.take();
            let _ = fs::remove_file(&self.temp_path);
        }
    }
}

/// Write `bytes` atomically to `path` (replacing it).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let mut f = AtomicFile::create(path)?;
    f.writer()
        .write_all(bytes)
        .map_err(|e| StoreError::io(path, e))?;
    f.commit().map(|_| ())
}

/// Parse the owner `(host, pid)` out of a temporary or staging name `…HOST-PID-NONCE`.
pub fn parse_owner(name: &str) -> Option<(String, u32)> {
    let tail = match name.find(TMP_MARK) {
        Some(i) => &name[i + TMP_MARK.len()..],
        None => name,
    };
    let mut parts = tail.rsplitn(3, '-');
    let _nonce = parts.next()?;
    let pid = parts.next()?.parse().ok()?;
    let host = parts.next()?;
    let host = host.rsplit('-').next().unwrap_or(host);
    Some((host.to_string(), pid))
}

/// Whether the owner of a temporary name is gone, or the path is older than [`STALE_AFTER`].
pub fn is_abandoned(path: &Path, name: &str) -> bool {
    if let Some((host, pid)) = parse_owner(name) {
        if host == host_name() && !Path::new(&format!("/proc/{pid}")).exists() {
            return true;
        }
    }
    fs::symlink_metadata(path)
        .and_then(|m| m.modified())
        .ok()
        .and_then(|t| SystemTime::now().duration_since(t).ok())
        .is_some_and(|age| age > STALE_AFTER)
}

/// Remove abandoned temporary files under `dir` (recursively, skipping `.staging`,
/// which [`super::txn`] handles). Returns how many were removed.
pub fn cleanup_stale(dir: &Path) -> usize {
    let mut removed = 0;
    let Ok(entries) = fs::read_dir(dir) else {
        return 0;
    };
    for entry in entries.flatten() {
        let path = entry.path();
        let name = entry.file_name().to_string_lossy().into_owned();
        let Ok(ft) = entry.file_type() else { continue };
        if ft.is_dir() {
            if name != super::txn::STAGING_DIR {
                removed += cleanup_stale(&path);
            }
        } else if is_temp_name(&name)
            && is_abandoned(&path, &name)
            && fs::remove_file(&path).is_ok()
        {
            removed += 1;
        }
    }
    removed
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn owner_round_trip() {
        let name = format!(".part-1.parquet{TMP_MARK}{}", owner_tag());
        let (host, pid) = parse_owner(&name).unwrap();
        assert_eq!(host, host_name());
        assert_eq!(pid, std::process::id());
        assert!(is_temp_name(&name));
        assert!(!is_temp_name("part-1.parquet"));
    }
}
