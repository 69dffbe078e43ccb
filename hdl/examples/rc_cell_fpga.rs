//! Writes one RC cell's Verilog (`rc_cell`) and its shift-register IO wrapper (`rc_cell_wrap`)
//! into one file, for `scripts/cell-fmax.sh` and hand runs of Yosys / nextpnr.
//! Usage: `cargo run -p hdl --example rc_cell_fpga -- OUT.v`

use hdl::cell_fpga::{io_wrapper, rc_cell_verilog};

fn main() {
    let Some(out) = std::env::args().nth(1) else {
        eprintln!("usage: rc_cell_fpga OUT.v");
        std::process::exit(2);
    };
    let cell = rc_cell_verilog();
    let text = format!("{cell}\n{}", io_wrapper(&cell));
    if let Err(e) = std::fs::write(&out, text) {
        eprintln!("rc_cell_fpga: writing {out}: {e}");
        std::process::exit(1);
    }
}
