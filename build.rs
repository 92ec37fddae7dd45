//! Build script: digests of the source code, so that stored results can name the code
//! that made them (`frostbed::version`).
//!
//! - `FROSTBED_CODE`: every file under `src/` and `Cargo.lock` (the dependencies' exact
//!   versions). Files record it (`frostbed.version`), and the report is redrawn when it
//!   changes.
//! - `FROSTBED_ANALYSIS_CODE`: the same without the code no stage result can depend on: the
//!   binary (`src/main.rs`, `src/cli/`, which the library cannot call), the report
//!   (`src/report/`), the study orchestration (`src/study/`) and the benchmarks
//!   (`src/bench/`), which call the stages and which no stage calls. Stage files record it, and a
//!   file of other analysis code is recomputed: a change to the library's analysis
//!   recomputes the analysis (it is cheap), and none can be missed; a change to the command
//!   line or the report alone recomputes nothing.
//! - `FROSTBED_ENGINE_CODE`: the files under `src/sim/`, the engine. Simulations are not
//!   re-run when it changes (they are expensive, and a scene's physics is its parameters);
//!   the catalog records it, and `simulate --resume` refuses a checkpoint of another engine.
//!
//!   It also covers the `Cargo.lock` entries of the crates the engine draws its random
//!   numbers through (`ENGINE_CRATES`): a new version of one may change the streams.
//!
//! Digest: 64-bit FNV-1a over `path \0 contents \0` of the files in sorted path order
//! (change detection, not security), printed as 16 hex digits.

use std::path::{Path, PathBuf};

fn files(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(rd) = std::fs::read_dir(dir) else {
        return;
    };
    for e in rd.flatten() {
        let p = e.path();
        if p.is_dir() {
            files(&p, out);
        } else {
            out.push(p);
        }
    }
}

/// Crates whose code the engine's random draws run through (src/sim/streams.rs; the
/// ziggurat's `exp` and `ln` go through num-traits).
const ENGINE_CRATES: &[&str] = &[
    "rand",
    "rand_core",
    "rand_distr",
    "rand_xoshiro",
    "num-traits",
];

/// The `[[package]]` entries of `names` in `Cargo.lock` (name, version, checksum), in file
/// order.
fn lock_entries(names: &[&str]) -> Vec<u8> {
    let lock = std::fs::read_to_string("Cargo.lock").unwrap_or_default();
    let mut out = Vec::new();
    for entry in lock.split("[[package]]\n") {
        let name = entry
            .lines()
            .next()
            .and_then(|l| l.strip_prefix("name = \""))
            .and_then(|l| l.strip_suffix('"'));
        if name.is_some_and(|n| names.contains(&n)) {
            out.extend_from_slice(entry.as_bytes());
        }
    }
    out
}

fn digest(paths: &[PathBuf], extra: &[u8]) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    let mut eat = |bytes: &[u8]| {
        for &b in bytes {
            h ^= u64::from(b);
            h = h.wrapping_mul(0x0000_0100_0000_01b3);
        }
    };
    for p in paths {
        // Paths relative to the crate root, with `/`, so clones anywhere agree.
        let rel = p.to_string_lossy().replace('\\', "/");
        eat(rel.as_bytes());
        eat(&[0]);
        eat(&std::fs::read(p).unwrap_or_else(|e| panic!("{}: {e}", p.display())));
        eat(&[0]);
    }
    eat(extra);
    format!("{h:016x}")
}

fn main() {
    println!("cargo:rerun-if-changed=src");
    println!("cargo:rerun-if-changed=Cargo.lock");
    let mut all = Vec::new();
    files(Path::new("src"), &mut all);
    all.push(PathBuf::from("Cargo.lock"));
    all.retain(|p| p.exists());
    all.sort();
    let engine: Vec<PathBuf> = all
        .iter()
        .filter(|p| p.starts_with("src/sim"))
        .cloned()
        .collect();
    let analysis: Vec<PathBuf> = all
        .iter()
        .filter(|p| {
            !(p.starts_with("src/cli")
                || p.starts_with("src/report")
                || p.starts_with("src/study")
                || p.starts_with("src/bench")
                || *p == Path::new("src/main.rs"))
        })
        .cloned()
        .collect();
    println!("cargo:rustc-env=FROSTBED_CODE={}", digest(&all, &[]));
    println!(
        "cargo:rustc-env=FROSTBED_ANALYSIS_CODE={}",
        digest(&analysis, &[])
    );
    println!(
        "cargo:rustc-env=FROSTBED_ENGINE_CODE={}",
        digest(&engine, &lock_entries(ENGINE_CRATES))
    );
}
