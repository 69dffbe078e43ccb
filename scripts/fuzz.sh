#!/usr/bin/env bash
# Run every cargo-fuzz target (fuzz/fuzz_targets/) for a bounded time and print the
# executions per target. Usage: scripts/fuzz.sh [SECONDS_PER_TARGET] [TARGET...]
#   default 15 s per target, all targets.
# The toolchain is stable: RUSTC_BOOTSTRAP=1 lets cargo-fuzz pass its nightly-only flags.
# Seeds: the malformed-input corpus (testbench/tests/corpus/), valid files (fuzz/seeds/,
# kernels/asm/) and what earlier runs found (a working corpus under the target dir, not in
# git). A crash, or an input running over 30 s (a hang), fails the script; libFuzzer leaves the input in fuzz/artifacts/TARGET/ —
# fix the reader, then add the input to testbench/tests/corpus/ with its expected message.
#
# The VCD reader's target compiles testbench/src/wavediff.rs on its own (#[path]), so the
# fuzz build does not pull in the RTL.
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$PWD

SECONDS_PER_TARGET=${1:-15}
shift || true
ALL=(ply tri asm_contexts asm_program image_hex vcd)
TARGETS=("${@:-${ALL[@]}}")

export RUSTC_BOOTSTRAP=1
# A target dir of its own: the sanitizer flags would rebuild the workspace's artefacts.
export CARGO_TARGET_DIR=${FUZZ_TARGET_DIR:-${CARGO_TARGET_DIR:-$ROOT/target}/fuzz}
WORK=$CARGO_TARGET_DIR/corpus

if ! cargo fuzz --version >/dev/null 2>&1; then
    echo "fuzz.sh: cargo-fuzz is missing (scripts/install-tools.sh installs it)" >&2
    exit 1
fi

seeds_for() {
    case $1 in
        ply) echo testbench/tests/corpus/ply fuzz/seeds/ply ;;
        tri) echo testbench/tests/corpus/tri fuzz/seeds/tri ;;
        asm_contexts) echo testbench/tests/corpus/ctx kernels/asm/sample.ctx ;;
        asm_program) echo testbench/tests/corpus/asm kernels/asm/sample.s ;;
        image_hex) echo testbench/tests/corpus/image ;;
        vcd) echo fuzz/seeds/vcd ;;
        *) echo "fuzz.sh: unknown target $1" >&2; exit 2 ;;
    esac
}

cd fuzz
start=$(date +%s)
# -a: debug assertions and overflow checks, so arithmetic overflow is a crash too.
mkdir -p "$CARGO_TARGET_DIR"
if ! cargo fuzz build -a -O >"$CARGO_TARGET_DIR/fuzz-build.log" 2>&1; then
    cat "$CARGO_TARGET_DIR/fuzz-build.log" >&2
    exit 3
fi
built=$(date +%s)
echo "fuzz.sh: build $((built - start)) s"

status=0
summary=()
for t in "${TARGETS[@]}"; do
    corpus=$WORK/$t
    mkdir -p "$corpus"
    for s in $(seeds_for "$t"); do
        if [ -d "$ROOT/$s" ]; then cp -n "$ROOT/$s"/* "$corpus"/ 2>/dev/null || true
        else cp -n "$ROOT/$s" "$corpus"/ 2>/dev/null || true; fi
    done
    log=$CARGO_TARGET_DIR/fuzz-$t.log
    if cargo fuzz run -a -O "$t" "$corpus" -- \
        -max_total_time="$SECONDS_PER_TARGET" -max_len=16384 -rss_limit_mb=2048 -timeout=30 \
        -print_final_stats=1 >"$log" 2>&1; then
        result=ok
    else
        result="FAILED (see $log; input in fuzz/artifacts/$t/)"
        status=1
    fi
    # (|| true: no match is not an error under pipefail, e.g. after a crash)
    runs=$(grep -o 'Done [0-9]* runs' "$log" | grep -o '[0-9]*' | tail -n1 || true)
    runs=${runs:-$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$log" | grep -o '[0-9]*$' | tail -n1 || true)}
    summary+=("$(printf '%-14s %10s executions in %3s s  %s' "$t" "${runs:-?}" "$SECONDS_PER_TARGET" "$result")")
    echo "${summary[-1]}"
done
echo "fuzz.sh: total $(($(date +%s) - start)) s"
exit $status
