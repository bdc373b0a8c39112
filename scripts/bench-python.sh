#!/usr/bin/env bash
# The Python overhead benchmark (benches/python_overhead.py): builds the `finken` program and
# the extension in release into the test venv (.venv, made by scripts/python-tests.sh if
# missing), then times simulation experiment 2 both ways.
set -euo pipefail
source "$(dirname "$0")/venv.sh"
cargo build -q --release -p finken-sim --bin finken
VIRTUAL_ENV="$venv" PATH="$venv/bin:$PATH" CARGO_TARGET_DIR="$target" \
    "$venv/bin/maturin" develop -q --release -m crates/finken-py/Cargo.toml
"$venv/bin/python" benches/python_overhead.py --bin "$target/release/finken" "$@"
# leave the dev extension the tests use in place again
VIRTUAL_ENV="$venv" PATH="$venv/bin:$PATH" CARGO_TARGET_DIR="$target" \
    "$venv/bin/maturin" develop -q -m crates/finken-py/Cargo.toml
