//! # Which code this is
//!
//! Stored results name the code that made them:
//! - [`VERSION`]: the crate version;
//! - [`CODE`]: a digest of every source file and `Cargo.lock`, computed by `build.rs`.
//!   Every file records it in its metadata (`frostbed.version` = [`LONG`]); the report of
//!   `frostbed run` is redrawn when it changes;
//! - [`ANALYSIS_CODE`]: the same digest without the binary (`src/main.rs`, `src/cli/`) and
//!   the report (`src/report/`), which no stage result can depend on. Every stage file
//!   records it (`frostbed.analysis_code`), and a file of other analysis code counts as
//!   missing ([`crate::stages::is_current`]), so a change to the analysis recomputes it on
//!   the next `frostbed run`, and a change to the command line or the report alone does
//!   not;
//! - [`ENGINE_CODE`]: a digest of the engine's sources (`src/sim/`). The catalog records it
//!   for each simulated run, and `simulate --resume` refuses a checkpoint written by another
//!   engine: only the same engine continues a run bit for bit.
//!
//! Digests are 16 hex digits of 64-bit FNV-1a (change detection, not security).

/// The crate version, e.g. `0.1.0`.
pub const VERSION: &str = env!("CARGO_PKG_VERSION");
/// Digest of all sources and `Cargo.lock` (16 hex digits).
pub const CODE: &str = env!("FROSTBED_CODE");
/// Digest of the sources stage results depend on: all but `src/main.rs`, `src/cli/` and
/// `src/report/` (16 hex digits).
pub const ANALYSIS_CODE: &str = env!("FROSTBED_ANALYSIS_CODE");
/// Digest of the engine's sources, `src/sim/` (16 hex digits).
pub const ENGINE_CODE: &str = env!("FROSTBED_ENGINE_CODE");
/// `VERSION (code CODE, analysis ANALYSIS_CODE, engine ENGINE_CODE)`, for `--version`,
/// file metadata and reports.
pub const LONG: &str = concat!(
    env!("CARGO_PKG_VERSION"),
    " (code ",
    env!("FROSTBED_CODE"),
    ", analysis ",
    env!("FROSTBED_ANALYSIS_CODE"),
    ", engine ",
    env!("FROSTBED_ENGINE_CODE"),
    ")"
);

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn digests_are_16_hex_digits_and_name_different_file_sets() {
        for d in [CODE, ANALYSIS_CODE, ENGINE_CODE] {
            assert_eq!(d.len(), 16, "{d}");
            assert!(d.chars().all(|c| c.is_ascii_hexdigit()), "{d}");
        }
        assert_ne!(CODE, ENGINE_CODE);
        assert_ne!(CODE, ANALYSIS_CODE);
        assert_ne!(ANALYSIS_CODE, ENGINE_CODE);
        assert!(LONG.starts_with(VERSION));
        assert!([CODE, ANALYSIS_CODE, ENGINE_CODE]
            .iter()
            .all(|d| LONG.contains(d)));
    }

    /// `ANALYSIS_CODE` leaves out `src/report/`, `src/study/` and `src/bench/` because no
    /// other library module uses them: they call the stages, never the reverse (the binary,
    /// `src/main.rs` and `src/cli/`, the library cannot use at all). If this fails, a stage
    /// result may now depend on that code: add it back to the digest in `build.rs`.
    #[test]
    fn the_analysis_digest_leaves_out_only_code_no_stage_can_call() {
        fn walk(dir: &std::path::Path, out: &mut Vec<std::path::PathBuf>) {
            for e in std::fs::read_dir(dir).unwrap().flatten() {
                let p = e.path();
                if p.is_dir() {
                    walk(&p, out);
                } else if p.extension().is_some_and(|x| x == "rs") {
                    out.push(p);
                }
            }
        }
        // The checkout as `cargo test` names it at run time (a build reused from another
        // clone through a shared target directory carries that clone's path).
        let root = std::env::var_os("CARGO_MANIFEST_DIR")
            .map(std::path::PathBuf::from)
            .unwrap_or_else(|| env!("CARGO_MANIFEST_DIR").into());
        let src = root.join("src");
        let mut files = Vec::new();
        walk(&src, &mut files);
        let outside: Vec<_> = files
            .iter()
            .filter(|p| {
                let rel = p.strip_prefix(&src).unwrap();
                !(["report", "cli", "study", "bench"]
                    .iter()
                    .any(|d| rel.starts_with(d))
                    || rel == std::path::Path::new("main.rs"))
            })
            .collect();
        assert!(outside.len() > 20, "{} library files", outside.len());
        // Spelled in two parts, so that this file does not match itself.
        for module in ["::report", "::study", "::bench"] {
            let needle = ["crate", module].concat();
            for p in &outside {
                let text = std::fs::read_to_string(p).unwrap();
                assert!(
                    !text.contains(&needle),
                    "{} uses the {module} module",
                    p.display()
                );
            }
        }
    }
}
