//! Shared by the fuzz targets: a per-process scratch directory (in memory where the
//! machine has `/dev/shm`) for inputs that the library reads from a file.

use std::path::PathBuf;
use std::sync::OnceLock;

/// `DIR/name` in this process's scratch directory, created on first use.
pub fn scratch(name: &str) -> PathBuf {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let base = std::env::var_os("FROSTBED_FUZZ_TMP")
            .map(PathBuf::from)
            .unwrap_or_else(|| {
                let shm = PathBuf::from("/dev/shm");
                if shm.is_dir() {
                    shm
                } else {
                    std::env::temp_dir()
                }
            });
        let d = base.join(format!("frostbed-fuzz-{}", std::process::id()));
        std::fs::create_dir_all(&d).expect("scratch directory");
        d
    })
    .join(name)
}

/// Write `data` to `name` in the scratch directory and return its path.
pub fn input_file(name: &str, data: &[u8]) -> PathBuf {
    let p = scratch(name);
    std::fs::write(&p, data).expect("write fuzz input");
    p
}
