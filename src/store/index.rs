//! # The content-hash index
//!
//! `append` skips a file whose content is already in the store, and a simulation's content
//! hash is checked the same way. Looking through the catalog for a hash costs a read of
//! every entry; this index answers with one read of a small file, at any catalog size.
//!
//! ```text
//! .index/content/VERSION     "1": the index is complete (built from the catalog, or grown with it)
//! .index/content/<hh>.idx    one bucket per first byte `hh` of the hash: sorted lines
//!                            "<content hash> <run>", then "#sha256:<hex>" of those lines
//! ```
//!
//! - **Writers** add their pair (hash, run) *before* the run's entry with that hash becomes
//!   visible ([`add`]: under the index lock `.locks/.content-index.lock`, held for one
//!   small read and write, read the bucket, insert, write a new file and rename it over
//!   the bucket, so readers need no lock). Every visible
//!   entry with a content hash is therefore in the index. A pair can name a run that never
//!   became visible (a writer killed, a commit rolled back) or that no longer has that hash;
//!   callers check each candidate against the catalog ([`crate::store::Store::find_content`]),
//!   and such pairs are ignored.
//! - **Missing or damaged** (no `VERSION`, a bucket that fails its checksum or does not
//!   parse): the index is rebuilt from the catalog ([`rebuild`]) under the index lock,
//!   keeping every readable pair already there. A store written before the
//!   index existed is indexed this way by its first append.
//! - **Concurrency**: several writers at once each add their own pair under the lock; a
//!   rebuild reads the catalog first and then merges under the lock, so a pair added
//!   meanwhile is kept.
//!
//! Cost: a bucket holds 1/256 of the hashes (about 40 lines per 10 000 runs).

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

use sha2::{Digest, Sha256};

use super::atomic::{create_dir_all_synced, write_atomic};
use super::error::{Result, StoreError};
use super::lock::lock_name_blocking;

/// Directory of the index under the store root.
pub const INDEX_DIR: &str = ".index/content";
const VERSION_FILE: &str = "VERSION";
const VERSION: &str = "1";
/// Name of the index lock (`.locks/.content-index.lock`; not a run id).
const LOCK: &str = ".content-index";

fn dir(root: &Path) -> PathBuf {
    root.join(INDEX_DIR)
}

/// The bucket of a content hash `sha256:<hex>`: its first byte, two hex digits.
fn bucket_of(hash: &str) -> Result<String> {
    let hex = hash.strip_prefix("sha256:").unwrap_or("");
    if hex.len() != 64 || !hex.bytes().all(|b| b.is_ascii_hexdigit()) {
        return Err(StoreError::Meta(format!(
            "content hash `{hash}` is not `sha256:` and 64 hex digits"
        )));
    }
    Ok(hex[..2].to_ascii_lowercase())
}

fn bucket_path(root: &Path, bucket: &str) -> PathBuf {
    dir(root).join(format!("{bucket}.idx"))
}

/// The pairs of a bucket file: `Ok(None)` if it is missing, `Err` if damaged.
fn read_bucket(path: &Path) -> std::result::Result<Option<BTreeSet<(String, String)>>, String> {
    let text = match std::fs::read_to_string(path) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(e) => return Err(e.to_string()),
    };
    let body_end = text.trim_end_matches('\n').rfind('\n').map_or(0, |k| k + 1);
    let (body, tail) = text.split_at(body_end);
    if tail.trim_end() != checksum_line(body) {
        return Err("checksum mismatch".into());
    }
    let mut out = BTreeSet::new();
    for line in body.lines() {
        let Some((h, r)) = line.split_once(' ') else {
            return Err(format!("bad line `{line}`"));
        };
        out.insert((h.to_string(), r.to_string()));
    }
    Ok(Some(out))
}

fn checksum_line(body: &str) -> String {
    let d = Sha256::digest(body.as_bytes());
    let hex: String = d.iter().map(|b| format!("{b:02x}")).collect();
    format!("#sha256:{hex}")
}

fn write_bucket(path: &Path, pairs: &BTreeSet<(String, String)>) -> Result<()> {
    let mut body = String::new();
    for (h, r) in pairs {
        body.push_str(h);
        body.push(' ');
        body.push_str(r);
        body.push('\n');
    }
    let line = checksum_line(&body);
    body.push_str(&line);
    body.push('\n');
    write_atomic(path, body.as_bytes())
}

/// Add the pair `(hash, run)` (idempotent). A damaged bucket is replaced by this pair and
/// the readable rest, and the index is marked for a rebuild.
pub fn add(root: &Path, hash: &str, run: &str) -> Result<()> {
    let bucket = bucket_of(hash)?;
    create_dir_all_synced(&dir(root))?;
    let _lock = lock_name_blocking(root, LOCK)?;
    let path = bucket_path(root, &bucket);
    let mut pairs = match read_bucket(&path) {
        Ok(p) => p.unwrap_or_default(),
        Err(_) => {
            // Damaged: the next lookup rebuilds the index from the catalog.
            let _ = std::fs::remove_file(dir(root).join(VERSION_FILE));
            BTreeSet::new()
        }
    };
    if pairs.insert((hash.to_string(), run.to_string())) {
        write_bucket(&path, &pairs)?;
    }
    Ok(())
}

/// The runs the index names for `hash` (candidates, to be checked against the catalog).
/// Rebuilds the index from `catalog` (every `(content hash, run)` of the catalog) first
/// if it is missing or damaged.
pub fn candidates(
    root: &Path,
    hash: &str,
    catalog: &dyn Fn() -> Result<Vec<(String, String)>>,
) -> Result<Vec<String>> {
    let bucket = bucket_of(hash)?;
    let path = bucket_path(root, &bucket);
    let complete = dir(root).join(VERSION_FILE).is_file();
    let pairs = match (complete, read_bucket(&path)) {
        (true, Ok(p)) => p.unwrap_or_default(),
        _ => {
            rebuild(root, &catalog()?)?;
            read_bucket(&path)
                .map_err(|e| StoreError::Meta(format!("content index {}: {e}", path.display())))?
                .unwrap_or_default()
        }
    };
    Ok(pairs
        .into_iter()
        .filter(|(h, _)| h == hash)
        .map(|(_, r)| r)
        .collect())
}

/// Rebuild the index from `catalog` (`(content hash, run)` pairs), keeping the readable
/// pairs already there, then mark it complete.
pub fn rebuild(root: &Path, catalog: &[(String, String)]) -> Result<()> {
    create_dir_all_synced(&dir(root))?;
    let mut by_bucket: std::collections::BTreeMap<String, BTreeSet<(String, String)>> =
        Default::default();
    for (h, r) in catalog {
        by_bucket
            .entry(bucket_of(h)?)
            .or_default()
            .insert((h.clone(), r.clone()));
    }
    let _lock = lock_name_blocking(root, LOCK)?;
    for b in 0..=255u8 {
        let bucket = format!("{b:02x}");
        let path = bucket_path(root, &bucket);
        // A missing bucket is an empty one; a damaged one is replaced.
        let old = read_bucket(&path);
        let damaged = old.is_err();
        let mut pairs = old.ok().flatten().unwrap_or_default();
        let before = pairs.len();
        pairs.extend(by_bucket.remove(&bucket).unwrap_or_default());
        if pairs.len() != before || damaged {
            write_bucket(&path, &pairs)?;
        }
    }
    write_atomic(
        &dir(root).join(VERSION_FILE),
        format!("{VERSION}\n").as_bytes(),
    )
}
