#!/usr/bin/env bash
# The embedded check of the generated default fish controller (thumbv7em-none-eabihf):
#  1. the flash it costs (`fish-m4-size`: new + set_target + step and nothing else), for the
#     target's default CPU (Cortex-M4F: f64 in software) and for a Cortex-M7 (f64 in hardware),
#     against the goal of 64 KiB of .text at opt-level "s" (reported, not enforced: a size
#     goal is a benchmark, like the timing goals);
#  2. when qemu-system-arm is installed: the paper's 8 targets flown on an emulated Cortex-M7
#     (QEMU mps2-an500), whose transcript must equal byte for byte the one the same code prints
#     on the host, with the instruction counts per `Controller::step` (converged), then the
#     same targets under the real-time policy with the counts per `Controller::prepare` and
#     per `Controller::feedback`;
#  3. with TSOV_EMBEDDED_M4=1 also on an emulated Cortex-M4 (mps2-an386; about 5 CPU-minutes);
#     with TSOV_EMBEDDED_SPEED=1 the sizes also at opt-level 3 (profile `speed`); with
#     TSOV_EMBEDDED_FULL=1 also the sizes with the full kernels (`--no-default-features`: the
#     fused RK4 and symbolic Hessian kernels the crate's default leaves out to fit 64 KiB).
# Every build uses the crate's default features unless said otherwise, the host transcript's too,
# so the firmware and the host run the same generated kernels.
# Needs `rustup target add thumbv7em-none-eabihf`; qemu-system-arm is the Debian package of that
# name. Exits non-zero on any failure.
set -euo pipefail
cd "$(dirname "$0")"
T=thumbv7em-none-eabihf
BASE="${CARGO_TARGET_DIR:-$PWD/target}"
OUT="$BASE/embedded-check"
mkdir -p "$OUT"
: > "$OUT/sizes.txt"

# One target dir per CPU: RUSTFLAGS are part of the build, so they must not share artefacts.
# KDIR: a suffix for the full-kernel builds, so the default ones stay cached.
m4() { CARGO_TARGET_DIR="$BASE/m4${KDIR:-}" RUSTFLAGS="" cargo "$@"; }
m7() { CARGO_TARGET_DIR="$BASE/m7${KDIR:-}" RUSTFLAGS="-C target-cpu=cortex-m7" cargo "$@"; }

echo "== flash of the controller alone (fish-m4-size: new + set_target + step)"
PROFILES="release"
[ -n "${TSOV_EMBEDDED_SPEED:-}" ] && PROFILES="release speed"   # speed = opt-level 3
KERNELS="compact"
[ -n "${TSOV_EMBEDDED_FULL:-}" ] && KERNELS="compact full"
for cpu in m4 m7; do
    for k in $KERNELS; do
        flags=""
        [ "$k" = full ] && flags="--no-default-features"
        for p in $PROFILES; do
            KDIR=""
            [ "$k" = full ] && KDIR="-full"
            KDIR="$KDIR" $cpu build --locked --profile "$p" --target "$T" --bin fish-m4-size $flags
            f="$BASE/$cpu$KDIR/$T/$p/fish-m4-size"
            text=$(size -A "$f" | awk '$1 == ".text" {print $2}')
            rodata=$(size -A "$f" | awk '$1 == ".rodata" {print $2}')
            goal=""
            if [ "$p" = release ]; then
                if [ "$text" -le 65536 ]; then goal=" (goal <= 64 KiB: met)"
                else goal=" (goal <= 64 KiB: MISSED)"; fi
            fi
            echo "cpu $cpu, kernels $k, profile $p: .text $text B, .rodata $rodata B$goal"
            echo "$cpu $k $p $text $rodata" >> "$OUT/sizes.txt"
        done
    done
done
KDIR=""

if ! command -v qemu-system-arm > /dev/null; then
    echo "== QEMU runs skipped: qemu-system-arm is not installed"
    exit 0
fi

echo "== host transcript"
cargo build --locked --release --bin fish-m4
"$BASE/release/fish-m4" > "$OUT/host.txt"

run() { # cpu machine binary-dir
    echo "== $1 transcript (QEMU $2, -icount shift=0)"
    qemu-system-arm -cpu "$1" -machine "$2" -nographic -icount shift=0 \
        -semihosting-config enable=on,target=native -kernel "$3/fish-m4" > "$OUT/$1.txt"
    grep '^#' "$OUT/$1.txt"
    if ! diff <(grep -v '^#' "$OUT/$1.txt") "$OUT/host.txt" > "$OUT/$1.diff"; then
        echo "FAIL: the $1 transcript differs from the host's (first lines of $OUT/$1.diff):"
        head -20 "$OUT/$1.diff"
        exit 1
    fi
    echo "OK: $(grep -vc '^#' "$OUT/$1.txt") transcript lines identical on the $1 and the host"
}

m7 build --locked --release --target "$T" --bin fish-m4
run cortex-m7 mps2-an500 "$BASE/m7/$T/release"
grep -E '^(end|realtime)' "$OUT/host.txt"
if [ -n "${TSOV_EMBEDDED_M4:-}" ]; then
    m4 build --locked --release --target "$T" --bin fish-m4
    run cortex-m4 mps2-an386 "$BASE/m4/$T/release"
fi
