//! # Which code this is
//!
//! Stored results name the code that made them:
//! - [`VERSION`]: the crate version;
//! - [`CODE`]: a digest of every source file and `Cargo.lock`, computed by `build.rs`.
//!   Every stage file records it in its metadata (`frostbed.version` = [`LONG`]), and a
//!   file of another build counts as missing ([`crate::stages::is_current`]), so any code
//!   change recomputes the analysis on the next `frostbed run`;
//! - [`ENGINE_CODE`]: a digest of the engine's sources (`src/sim/`). The catalog records it
//!   for each simulated run, and `simulate --resume` refuses a checkpoint written by another
//!   engine: only the same engine continues a run bit for bit.
//!
//! Digests are 16 hex digits of 64-bit FNV-1a (change detection, not security).

/// The crate version, e.g. `0.1.0`.
pub const VERSION: &str = env!("CARGO_PKG_VERSION");
/// Digest of all sources and `Cargo.lock` (16 hex digits).
pub const CODE: &str = env!("FROSTBED_CODE");
/// Digest of the engine's sources, `src/sim/` (16 hex digits).
pub const ENGINE_CODE: &str = env!("FROSTBED_ENGINE_CODE");
/// `VERSION (code CODE, engine ENGINE_CODE)`, for `--version`, file metadata and reports.
pub const LONG: &str = concat!(
    env!("CARGO_PKG_VERSION"),
    " (code ",
    env!("FROSTBED_CODE"),
    ", engine ",
    env!("FROSTBED_ENGINE_CODE"),
    ")"
);

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn digests_are_16_hex_digits_and_name_different_file_sets() {
        for d in [CODE, ENGINE_CODE] {
            assert_eq!(d.len(), 16, "{d}");
            assert!(d.chars().all(|c| c.is_ascii_hexdigit()), "{d}");
        }
        assert_ne!(CODE, ENGINE_CODE);
        assert!(LONG.starts_with(VERSION) && LONG.contains(CODE) && LONG.contains(ENGINE_CODE));
    }
}
