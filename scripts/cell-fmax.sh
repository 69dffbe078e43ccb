#!/usr/bin/env bash
# Area and clock of one RC cell on an iCE40 HX8K (docs/synthesis.md, "RC cell"):
# exports the cell and its registered shift-register IO wrapper (hdl/examples/rc_cell_fpga.rs),
# synthesises the wrapper with Yosys `synth_ice40`, places and routes it with nextpnr-ice40
# (--hx8k --package ct256) and prints the cell's LUT/carry/FF counts, the fmax and the
# critical path. Tools: scripts/install-tools.sh. Not run in CI (a few minutes).
# Usage: [SEED=n] scripts/cell-fmax.sh [OUT_DIR]   (default target/cell-fmax; nextpnr seed 1)
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-target/cell-fmax}
mkdir -p "$out"
for t in yosys nextpnr-ice40; do
    command -v "$t" >/dev/null 2>&1 || { echo "cell-fmax.sh: $t is missing; run scripts/install-tools.sh" >&2; exit 2; }
done
ulimit -v 8000000
cargo run --quiet -p hdl --example rc_cell_fpga -- "$out/rc_cell.v"
yosys -q -l "$out/yosys.log" -p "read_verilog $out/rc_cell.v; synth_ice40 -top rc_cell_wrap -json $out/wrap.json; \
    tee -o $out/stat.txt stat"
nextpnr-ice40 --hx8k --package ct256 --json "$out/wrap.json" --freq 35 --timing-allow-fail --seed "${SEED:-1}" \
    --log "$out/nextpnr.log" >/dev/null 2>&1 || { tail -20 "$out/nextpnr.log" >&2; exit 1; }
echo "yosys: $(yosys -V)"
echo "nextpnr-ice40: $(nextpnr-ice40 --version 2>&1 | head -n1)"
echo "wrapper (cell + $(grep -o '[0-9]* input and [0-9]* output bits' "$out/rc_cell.v")):"
grep -E 'SB_LUT4|SB_CARRY|SB_DFF' "$out/stat.txt" | sed 's/^ */    /'
# After routing: the fmax, and the critical path as the cell signals it goes through
# (consecutive hops through the same signal counted once, with their number).
sed -n '/Routing complete/,$p' "$out/nextpnr.log" \
    | awk '/Critical path report for clock/{f=1} /cross-domain/{f=0} f' > "$out/critical.txt"
grep -E "Max frequency for clock" "$out/nextpnr.log" | tail -n1 | sed 's/^[A-Za-z]*: /fmax: /'
echo "critical path: $(grep -E 'ns logic' "$out/critical.txt" | sed 's/^Info: //')"
grep -E "Source" "$out/critical.txt" \
    | sed -E 's/.*Source //; s/_SB_(LUT4|CARRY|DFF).*//; s/\.(d|q)$//' | uniq -c \
    | awk '{printf "    %s (%d)\n", $2, $1}'
