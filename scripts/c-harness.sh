#!/usr/bin/env bash
# Builds finken-core as a C static library, links tests/c/harness.c against it with gcc
# through the generated header, and runs it.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
target=${CARGO_TARGET_DIR:-$root/target}
cd "$root"
cargo rustc -q -p finken-core --release --features ffi,std --crate-type staticlib
out="$target/c-harness"
mkdir -p "$out"
gcc -std=c11 -Wall -Wextra -Werror -O2 -I crates/finken-core/include tests/c/harness.c \
    "$target/release/libfinken_core.a" -lm -lpthread -ldl -o "$out/harness"
"$out/harness"
