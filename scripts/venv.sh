# Sourced by the Python scripts: the repository root, the shared target dir, and the test
# venv (.venv) with crates/finken-py/requirements-dev.txt installed.
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$root"
target=${CARGO_TARGET_DIR:-$root/target}
venv=${VENV:-$root/.venv}
[ -x "$venv/bin/python" ] || python3 -m venv "$venv"
"$venv/bin/python" -m pip install -q --disable-pip-version-check -r crates/finken-py/requirements-dev.txt
