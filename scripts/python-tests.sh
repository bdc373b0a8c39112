#!/usr/bin/env bash
# Builds the Python package into a venv of its own and runs pytest.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
cd "$root"
if [ ! -f crates/finken-py/pyproject.toml ]; then
    echo "python: crates/finken-py has no pyproject.toml yet; no Python tests to run"
    exit 0
fi
venv=${VENV:-.venv}
[ -x "$venv/bin/python" ] || python3 -m venv "$venv"
"$venv/bin/python" -m pip install -q --disable-pip-version-check -r crates/finken-py/requirements-dev.txt
"$venv/bin/maturin" develop -q --release -m crates/finken-py/Cargo.toml
set +e
"$venv/bin/python" -m pytest -q crates/finken-py/tests
rc=$?
set -e
# pytest exits 5 when it collected no test: that is a failure here, not a pass.
exit $rc
