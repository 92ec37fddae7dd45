#!/usr/bin/env bash
# The store's Python client check: run after `cargo build --release` (or `cargo test --release`).
# Uses $CARGO_TARGET_DIR/release/frostbed (default target/release/frostbed).
set -euo pipefail
cd "$(dirname "$0")/.."
bash .ci/store-setup.sh
python3 -m pytest -q tests/python/test_clients.py
# The Python blocks of docs/tutorial.md, as written (the Rust test skips them without polars and DuckDB).
FROSTBED_DOCS_PYTHON=1 cargo test --release --test frostbed docs::
