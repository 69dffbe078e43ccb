#!/usr/bin/env bash
# Mutation testing of the two engines (not in CI): cargo-mutants mutates hdl/src and
# model/src/sim one change at a time and runs the lockstep and fast-path tests on each
# mutant; a mutant those tests do not fail "survives". Results in target/mutants.out/
# (caught.txt, missed.txt, timeout.txt, unviable.txt, outcomes.json).
#
#   scripts/mutants.sh [MINUTES] [cargo-mutants options...]
#
# MINUTES (default 60) bounds the whole run: at the limit cargo-mutants is interrupted and
# the mutants tested so far are in target/mutants.out. The ~3 000 mutants take days on a
# small machine, so pass a sample, e.g. `--shard 0/100 --sharding round-robin` (every
# 100th mutant) or `--file hdl/src/zbuffer.rs`. Each mutant is built in a copy of the tree
# (with target/; do not build in the tree while it is copied), whose first build rebuilds
# the dependencies for this package selection; MORPHO_MUTANTS_IN_PLACE=1 mutates this tree
# instead (do not edit or build it meanwhile; an interrupted run restores the file).
set -euo pipefail
cd "$(dirname "$0")/.."

minutes=60
if [[ $# -gt 0 && $1 =~ ^[0-9]+$ ]]; then
    minutes=$1
    shift
fi

MORPHO_MUTANTS=1 MORPHO_FUZZ_SECONDS=0 bash scripts/install-tools.sh >/dev/null

# The test command (built and run for every mutant, as cargo arguments): the lockstep tests
# (random programs, the mutation suite) and the fast-path cross-checks of the model.
tests=()
for t in lockstep_campaign lockstep_mutation bench_fastpath sim_fastpath sim_idle_skip; do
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
    --exclude-re 'apply_faults|arm_fault|inject|arm_due' \
    --test-workspace=false --test-package testbench --test-package model \
    --baseline skip --timeout 600 --build-timeout 1800 \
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
