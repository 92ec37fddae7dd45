//! The `--store DIR` option shared by every store subcommand.

use std::path::PathBuf;

use clap::Args;
use frostbed::store::Store;

/// Where the store is.
#[derive(Debug, Clone, Args)]
pub struct StoreArgs {
    /// Store root directory [default: $FROSTBED_STORE, else ./frostbed-data].
    #[arg(long, value_name = "DIR", global = true)]
    pub store: Option<PathBuf>,
}

impl StoreArgs {
    /// Open the store (runs crash recovery and cleans abandoned temporary files).
    pub fn open(&self) -> anyhow::Result<Store> {
        Ok(Store::open(Store::resolve_root(self.store.as_deref()))?)
    }

    /// Open a store that must already exist: for the commands that read one (a mistyped
    /// `--store` is an error, not an empty store). Nothing is created.
    pub fn open_existing(&self) -> anyhow::Result<Store> {
        let root = Store::resolve_root(self.store.as_deref());
        if !root.is_dir() {
            anyhow::bail!(
                "store {}: no such directory (give the store with --store DIR or $FROSTBED_STORE)",
                root.display()
            );
        }
        self.open()
    }
}
