#!/usr/bin/env bash
# The Python overhead benchmark (benches/python_overhead.py): builds the `finken` program and
# the extension in release into the test venv (.venv, made by scripts/python-tests.sh if
# missing), then times simulation experiment 2 both ways.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
cd "$root"
target=${CARGO_TARGET_DIR:-$root/target}
venv=${VENV:-$root/.venv}
[ -x "$venv/bin/python" ] || python3 -m venv "$venv"
"$venv/bin/python" -m pip install -q --disable-pip-version-check -r crates/finken-py/requirements-dev.txt
cargo build -q --release -p finken-sim --bin finken
VIRTUAL_ENV="$venv" PATH="$venv/bin:$PATH" CARGO_TARGET_DIR="$target" \
    "$venv/bin/maturin" develop -q --release -m crates/finken-py/Cargo.toml
"$venv/bin/python" benches/python_overhead.py --bin "$target/release/finken" "$@"
# leave the dev extension the tests use in place again
VIRTUAL_ENV="$venv" PATH="$venv/bin:$PATH" CARGO_TARGET_DIR="$target" \
    "$venv/bin/maturin" develop -q -m crates/finken-py/Cargo.toml
