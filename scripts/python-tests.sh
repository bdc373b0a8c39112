#!/usr/bin/env bash
# Builds the Python package into a venv of its own (.venv) and runs pytest against it and
# against the `finken` program.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
cd "$root"
target=${CARGO_TARGET_DIR:-$root/target}
venv=${VENV:-$root/.venv}
[ -x "$venv/bin/python" ] || python3 -m venv "$venv"
"$venv/bin/python" -m pip install -q --disable-pip-version-check -r crates/finken-py/requirements-dev.txt
# maturin develop installs the extension into the venv (release: the tests run simulations)
VIRTUAL_ENV="$venv" PATH="$venv/bin:$PATH" CARGO_TARGET_DIR="$target" \
    "$venv/bin/maturin" develop -q --release -m crates/finken-py/Cargo.toml
cargo build -q --release -p finken-sim --bin finken
FINKEN_BIN="$target/release/finken" "$venv/bin/python" -m pytest -q crates/finken-py/tests
