#!/usr/bin/env bash
# Mutation testing of the two engines (not in CI): cargo-mutants mutates hdl/src and
# model/src/sim one change at a time and runs the test command below on each mutant; a
# mutant the tests do not fail "survives". Results in target/mutants.out/ (caught.txt,
# missed.txt, timeout.txt, unviable.txt, outcomes.json).
#
#   scripts/mutants.sh [MINUTES] [cargo-mutants options...]
#
# MINUTES (default 60) bounds the whole run: at the limit cargo-mutants is interrupted and
# the mutants tested so far are in target/mutants.out. The ~3 400 mutants take days on a
# small machine, so pass a sample, e.g. `--shard 0/100 --sharding round-robin --shuffle`
# (every 100th mutant, in random order so that a run cut by the budget is still spread
# over both crates) or `--file hdl/src/zbuffer.rs`. Each mutant is built in a copy of the
# tree (with target/; do not build in the tree while it is copied);
# MORPHO_MUTANTS_IN_PLACE=1 mutates this tree instead, so that builds are incremental (do
# not edit or build it meanwhile; an interrupted run restores the file).
#
# Left out as not the engines' behaviour (the test command cannot see them; other tests
# check them): the fault injection itself; the Verilog export (export.rs, system_export.rs,
# verilog_dedup.rs, cell_fpga.rs, every block's `Logic::hdl`: hdl/tests/export.rs and the
# three-way check); the model's VCD writer (wave.rs, `Machine::*_vcd`: wave tests); report
# text (`Display` impls); the model's test kit and synthetic benchmark (testkit.rs,
# bench.rs).
set -euo pipefail
cd "$(dirname "$0")/.."

minutes=60
if [[ $# -gt 0 && $1 =~ ^[0-9]+$ ]]; then
    minutes=$1
    shift
fi

MORPHO_MUTANTS=1 MORPHO_FUZZ_SECONDS=0 bash scripts/install-tools.sh >/dev/null

# The test command (built and run for every mutant, as cargo arguments): testbench's
# mutants_quick (fixed-seed lockstep campaigns covering every op, mux source and Z-buffer
# case, the kernel in lockstep on a small ball, the bench frames' fast paths and the focused
# tests of mutants_killed.rs; not in `cargo test` by default) and the model's fast-path
# cross-checks. 27–52 s when no test fails (docs/verification.md, "Mutation score").
tests=()
for t in mutants_quick sim_fastpath sim_idle_skip; do
    tests+=("--cargo-arg=--test=$t")
done

where=(--copy-target=true)
if [[ ${MORPHO_MUTANTS_IN_PLACE:-0} == 1 ]]; then
    where=(--in-place)
fi

echo "mutants.sh: ${minutes} min budget; results in target/mutants.out" >&2
status=0
timeout --signal=INT --kill-after=60 "${minutes}m" \
    cargo mutants "${where[@]}" \
    --package hdl --package model \
    --file 'hdl/src/**/*.rs' --file 'model/src/sim/**/*.rs' \
    --exclude 'hdl/src/fault.rs' --exclude 'model/src/sim/fault.rs' \
    --exclude 'hdl/src/export.rs' --exclude 'hdl/src/system_export.rs' \
    --exclude 'hdl/src/verilog_dedup.rs' --exclude 'hdl/src/cell_fpga.rs' \
    --exclude 'model/src/sim/wave.rs' --exclude 'model/src/sim/testkit.rs' \
    --exclude 'model/src/sim/bench.rs' \
    --exclude-re 'apply_faults|arm_fault|inject|arm_due|>::hdl -> Verilog|_vcd|impl (std::)?(fmt::)?Display' \
    --test-workspace=false --test-package testbench --test-package model \
    --baseline skip --timeout 240 --build-timeout 1200 \
    "${tests[@]}" --output target "$@" || status=$?

out=target/mutants.out
count() { if [[ -f $out/$1 ]]; then grep -c . "$out/$1" || true; else echo 0; fi; }
caught=$(count caught.txt)
missed=$(count missed.txt)
timeouts=$(count timeout.txt)
unviable=$(count unviable.txt)
tested=$((caught + missed + timeouts))
echo "mutants.sh: tested $tested (caught $caught, missed $missed, timeouts $timeouts), unviable $unviable"
if ((tested > 0)); then
    echo "mutants.sh: score $(((100 * (caught + timeouts)) / tested)) % (caught or timed out / tested)"
fi
[[ -s $out/missed.txt ]] && { echo "survivors:"; cat "$out/missed.txt"; }
# 124: the time budget ran out (what was tested is reported above).
if [[ $status == 124 || $status == 130 ]]; then
    echo "mutants.sh: stopped at the ${minutes} min budget" >&2
    exit 0
fi
exit "$status"
