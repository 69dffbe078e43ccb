#!/usr/bin/env bash
# Run every test of the workspace. Installs the EDA tools the hdl and eda tests need (yosys,
# iverilog, verilator) and cargo-fuzz when they are missing, then `cargo test --workspace`
# (the test profile is optimised in Cargo.toml, so the simulators run at speed), then
# scripts/fuzz.sh with a short budget per target.
# Extra arguments go to cargo test, e.g. `scripts/test.sh -p model asm`.
set -euo pipefail
cd "$(dirname "$0")/.."

if [ -x scripts/install-tools.sh ]; then
    scripts/install-tools.sh
elif [ -f scripts/install-tools.sh ]; then
    bash scripts/install-tools.sh
else
    echo "test.sh: scripts/install-tools.sh not found; not installing tools" >&2
fi

cargo test --workspace "$@"

# Fuzz every reader briefly (MORPHO_FUZZ_SECONDS per target, default 15; 0 skips): about
# 2 min after a first build of the fuzz crate (~2 CPU-min), see scripts/fuzz.sh.
if [[ $# -eq 0 && ${MORPHO_FUZZ_SECONDS:-15} != 0 ]]; then
    scripts/fuzz.sh "${MORPHO_FUZZ_SECONDS:-15}"
fi
