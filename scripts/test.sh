#!/usr/bin/env bash
# Run every test of the workspace. Installs the EDA tools the hdl tests need (yosys,
# iverilog, verilator) when they are missing, then `cargo test --workspace` (the test
# profile is optimised in Cargo.toml, so the simulators run at speed).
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

exec cargo test --workspace "$@"
