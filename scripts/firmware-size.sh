#!/usr/bin/env bash
# Builds finken-core for the Lisa/MX's STM32F4 (thumbv7em-none-eabihf) as the static library
# Paparazzi would link (features ffi + panic-handler, profile `firmware`: opt-level s, LTO) and
# prints the .text size of finken-core's own code (the archive's finken_core object files;
# libcore and compiler-builtins members that a real link would mostly drop are listed apart).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
target=${CARGO_TARGET_DIR:-$root/target}
cd "$root"
rustup target list --installed | grep -qx thumbv7em-none-eabihf || rustup target add thumbv7em-none-eabihf
cargo rustc -q -p finken-core --profile firmware --target thumbv7em-none-eabihf \
    --features ffi,panic-handler --crate-type staticlib
lib="$target/thumbv7em-none-eabihf/firmware/libfinken_core.a"
bin="$(rustc --print sysroot)/lib/rustlib/$(rustc -vV | sed -n 's/^host: //p')/bin"
if [ ! -x "$bin/llvm-size" ]; then
    rustup component add llvm-tools >/dev/null 2>&1 || true
fi
[ -x "$bin/llvm-size" ] || { echo "firmware-size: llvm-size missing (rustup component add llvm-tools)" >&2; exit 1; }
# Link every C entry point with --gc-sections, as the firmware's link would: what remains
# is finken-core's code plus the parts of libm and core that it really calls.
undef=()
for s in $(grep -o 'fn finken_[a-z0-9_]*' crates/finken-core/src/ffi.rs | sed 's/^fn //' | sort -u); do
    undef+=(-u "$s")
done
elf="$target/thumbv7em-none-eabihf/firmware/finken-core-linked.elf"
"$bin/rust-lld" -flavor gnu --gc-sections -e finken_paper_axis "${undef[@]}" "$lib" -o "$elf"
"$bin/llvm-size" -A "$elf" | awk '
    $1 == ".text" { text = $2 } $1 == ".rodata" { ro = $2 }
    END { printf "finken-core on thumbv7em-none-eabihf: .text %d bytes (%.1f KiB), .rodata %d bytes, all %s C entry points linked\n", text, text / 1024, ro, n }' n="$(( ${#undef[@]} / 2 ))"
