#!/usr/bin/env bash
# Python clients for the store's client test (tests/python/test_clients.py).
# Called by .ci/run before the Python checks; the Rust test suite does not need them.
set -euo pipefail
python3 -m pip install --quiet --disable-pip-version-check polars pandas pyarrow duckdb pytest
