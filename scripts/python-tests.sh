#!/usr/bin/env bash
# Builds the Python package into a venv of its own (.venv) and runs pytest against it and
# against the `finken` program.
set -euo pipefail
source "$(dirname "$0")/venv.sh"
# maturin develop installs the extension into the venv. The dev profile (opt-level 1,
# dependencies at 2) shares its build with `cargo test`, so CI compiles rapier once.
VIRTUAL_ENV="$venv" PATH="$venv/bin:$PATH" CARGO_TARGET_DIR="$target" \
    "$venv/bin/maturin" develop -q -m crates/finken-py/Cargo.toml
# the `finken` program as `cargo test --workspace --all-features` builds it (features are
# unified with the dev-dependencies there): after `make test-rust` nothing is left to build,
# where `cargo build -p finken-sim` compiled finken-sim again (90 s of a cold CI run)
cargo test -q --workspace --all-features --no-run
FINKEN_BIN="$target/debug/finken" "$venv/bin/python" -m pytest -q crates/finken-py/tests
