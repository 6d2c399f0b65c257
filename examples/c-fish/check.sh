#!/usr/bin/env bash
# The C check of the generated default fish controller:
#  1. builds libtsov_fish.a and its headers (cargo) and two C programs with the system C
#     compiler (make): `fish` (main.c) and `errors` (errors.c);
#  2. runs `errors`, the test of the error codes (NULL and misaligned pointers, short
#     buffers, overlapping outputs, uninitialised handles, NaN states, bad settings);
#  3. flies the paper's 8 targets from C and requires the transcript to equal, byte for
#     byte, the converged flights the Rust firmware's host build prints (examples/embedded,
#     `fish-m4`, the same host transcript its QEMU runs are compared with, up to its
#     `realtime` section: the C layer's `_step` runs the converged policy);
#  4. when the thumbv7em-none-eabihf target is installed: builds the library for a
#     Cortex-M4F and reports the flash a firmware that calls init, the settings, set_target
#     and step pays (linked with --gc-sections by the toolchain's rust-lld), and, when
#     arm-none-eabi-objdump is there, how many panic call sites that code keeps and where.
# Exits non-zero on any failure.
set -euo pipefail
cd "$(dirname "$0")"
BASE="${CARGO_TARGET_DIR:-$PWD/target}"
EMBEDDED_BASE="${CARGO_TARGET_DIR:-$PWD/../embedded/target}"
BUILD="$BASE/c-fish-check"
mkdir -p "$BUILD"

echo "== C programs (cc $(cc -dumpversion)) against libtsov_fish.a"
make -s CARGO_TARGET_DIR="$BASE" BUILD="$BUILD" all

echo "== error codes (errors.c)"
"$BUILD/errors" > "$BUILD/errors.txt" || { cat "$BUILD/errors.txt"; echo "FAIL: errors.c"; exit 1; }
grep -v '^ok' "$BUILD/errors.txt"

echo "== the paper's 8 targets from C"
"$BUILD/fish" > "$BUILD/fish.txt"
(cd ../embedded && CARGO_TARGET_DIR="$EMBEDDED_BASE" cargo build --locked --release --bin fish-m4)
"$EMBEDDED_BASE/release/fish-m4" | sed '/^realtime /,$d' > "$BUILD/rust-host.txt"
if ! diff "$BUILD/fish.txt" "$BUILD/rust-host.txt" > "$BUILD/fish.diff"; then
    echo "FAIL: the C transcript differs from the Rust host's (first lines of $BUILD/fish.diff):"
    head -20 "$BUILD/fish.diff"
    exit 1
fi
echo "OK: $(wc -l < "$BUILD/fish.txt") transcript lines identical from C and from Rust"
grep '^end' "$BUILD/fish.txt"

T=thumbv7em-none-eabihf
if ! rustup target list --installed 2>/dev/null | grep -qx "$T"; then
    echo "== $T not installed: the bare-metal build is skipped"
    exit 0
fi
echo "== libtsov_fish.a for $T (Cortex-M4F, opt-level s)"
CARGO_TARGET_DIR="$BASE" cargo build --locked --release --target "$T"
LIB="$BASE/$T/release/libtsov_fish.a"
echo "archive: $(stat -c %s "$LIB") B (every object; a link keeps what it calls)"
LLD=$(find "$(rustc --print sysroot)" -name rust-lld -type f | head -1)
if [ -z "$LLD" ]; then
    echo "rust-lld not found: the linked size is not measured"
    exit 0
fi
P=tsov_robotic_fish_default
"$LLD" -flavor gnu --gc-sections -e ${P}_step -u ${P}_init -u ${P}_check_abi \
    -u ${P}_spec_sha256 -u ${P}_default_settings -u ${P}_set_settings -u ${P}_set_target \
    -o "$BUILD/fish-c-m4.elf" "$LIB"
text=$(size -A "$BUILD/fish-c-m4.elf" | awk '$1 == ".text" {print $2}')
rodata=$(size -A "$BUILD/fish-c-m4.elf" | awk '$1 == ".rodata" {print $2}')
echo "linked (init, check_header, settings, set_target, step): .text $text B, .rodata $rodata B"
if command -v arm-none-eabi-objdump > /dev/null; then
    arm-none-eabi-objdump -d --no-show-raw-insn -C "$BUILD/fish-c-m4.elf" > "$BUILD/fish-c-m4.dis"
    echo "panic call sites in the linked code, by function (none may be in the C layer):"
    awk '/^[0-9a-f]+ <.*>:$/ {fn = substr($0, index($0, "<"))} /<core::(panicking|slice::index)[^>]*>$/ && !/^[0-9a-f]+ </ {print fn}' \
        "$BUILD/fish-c-m4.dis" | sort | uniq -c | sort -rn | grep -v '<core::' || echo "      0"
fi
