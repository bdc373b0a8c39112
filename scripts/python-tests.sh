#!/usr/bin/env bash
# Builds the Python package into a venv of its own (.venv) and runs pytest against it and
# against the `finken` program.
set -euo pipefail
source "$(dirname "$0")/venv.sh"
# maturin develop installs the extension into the venv. The dev profile (opt-level 1,
# dependencies at 2) shares its build with `cargo test`, so CI compiles rapier once.
VIRTUAL_ENV="$venv" PATH="$venv/bin:$PATH" CARGO_TARGET_DIR="$target" \
    "$venv/bin/maturin" develop -q -m crates/finken-py/Cargo.toml
cargo build -q -p finken-sim --bin finken
FINKEN_BIN="$target/debug/finken" "$venv/bin/python" -m pytest -q crates/finken-py/tests
