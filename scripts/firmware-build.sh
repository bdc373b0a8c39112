#!/usr/bin/env bash
# The firmware build: finken-core for the Lisa/MX's STM32F4 (thumbv7em-none-eabihf), checked
# with clippy -D warnings, then linked as Paparazzi would link it and its size printed.
# If the target cannot be installed, says so loudly and still builds the no_std crate for
# the host (without std), so the no_std discipline is checked either way.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
cd "$root"
target=thumbv7em-none-eabihf
if ! rustup target list --installed 2>/dev/null | grep -qx "$target"; then
    rustup target add "$target" || true
fi
if rustup target list --installed 2>/dev/null | grep -qx "$target"; then
    cargo clippy -q -p finken-core --target "$target" --features ffi,serde,panic-handler -- -D warnings
    "$root/scripts/firmware-size.sh"
else
    echo "################################################################################" >&2
    echo "# WARNING: the Rust target $target could not be installed."                        >&2
    echo "# The firmware build was NOT checked; building the no_std crate for the host only." >&2
    echo "################################################################################" >&2
    cargo build -q -p finken-core --features ffi,serde
fi
