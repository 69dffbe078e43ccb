#!/usr/bin/env bash
# Install the EDA tools the hdl export-check pipeline needs (Debian packages):
#   yosys      -> yosys
#   iverilog   -> iverilog, vvp
#   verilator  -> verilator
#   nextpnr-ice40 -> nextpnr-ice40 (place and route: `morpho synth --pnr`, scripts/cell-fmax.sh)
#   chromium   -> chromium (the studio's browser test, studio/tests/browser.rs)
# cargo-fuzz (cargo install) for scripts/fuzz.sh, and cargo-mutants for scripts/mutants.sh
# when MORPHO_MUTANTS=1 (that script sets it; CI does not run it).
# Idempotent: only installs what is missing; runs `apt-get update` at most once.
# Works as root (no sudo needed) or as a user with sudo.
set -euo pipefail

declare -A PKG_FOR=([yosys]=yosys [iverilog]=iverilog [vvp]=iverilog [verilator]=verilator
    [nextpnr-ice40]=nextpnr-ice40 [chromium]=chromium)

missing=()
for cmd in yosys iverilog vvp verilator nextpnr-ice40 chromium; do
    if ! command -v "$cmd" >/dev/null 2>&1; then
        pkg="${PKG_FOR[$cmd]}"
        [[ " ${missing[*]-} " == *" $pkg "* ]] || missing+=("$pkg")
    fi
done

if ((${#missing[@]})); then
    if [[ $(id -u) -eq 0 ]]; then
        SUDO=()
    elif command -v sudo >/dev/null 2>&1; then
        SUDO=(sudo)
    else
        echo "install-tools.sh: need root or sudo to install: ${missing[*]}" >&2
        exit 1
    fi
    echo "install-tools.sh: installing ${missing[*]}" >&2
    export DEBIAN_FRONTEND=noninteractive
    "${SUDO[@]}" apt-get update
    "${SUDO[@]}" apt-get install -y --no-install-recommends "${missing[@]}"
fi

# cargo-fuzz for scripts/fuzz.sh (crates.io; the stable toolchain runs it with
# RUSTC_BOOTSTRAP=1). Set MORPHO_FUZZ_SECONDS=0 to skip fuzzing and this install.
if [[ ${MORPHO_FUZZ_SECONDS:-15} != 0 ]] && ! cargo fuzz --version >/dev/null 2>&1; then
    echo "install-tools.sh: installing cargo-fuzz" >&2
    cargo install cargo-fuzz --locked
fi

# cargo-mutants for scripts/mutants.sh (crates.io), only when asked: CI never runs it.
if [[ ${MORPHO_MUTANTS:-0} == 1 ]] && ! cargo mutants --version >/dev/null 2>&1; then
    echo "install-tools.sh: installing cargo-mutants" >&2
    cargo install cargo-mutants --locked
fi

echo "yosys:     $(yosys -V 2>&1 | head -n1)"
echo "iverilog:  $(iverilog -V 2>&1 | head -n1)"
echo "verilator: $(verilator --version 2>&1 | head -n1)"
echo "nextpnr-ice40: $(nextpnr-ice40 --version 2>&1 | head -n1)"
echo "chromium:  $(chromium --version 2>/dev/null | head -n1)"
if cargo fuzz --version >/dev/null 2>&1; then echo "cargo-fuzz: $(cargo fuzz --version 2>&1)"; fi
if cargo mutants --version >/dev/null 2>&1; then echo "cargo-mutants: $(cargo mutants --version 2>&1)"; fi
