//! The kernel on the exported Verilog of the whole system under Icarus Verilog (`morpho
//! render --engine icarus|both-icarus`): [`testbench_verilog`] writes a Verilog testbench
//! that models the external memory and speaks the Verilator harness's command protocol
//! (testbench/verilator/harness.cpp) on stdin/stdout, [`build`] compiles it with the export
//! by `iverilog` (cached by a hash under `target/icarus-cache/HASH`), and [`Icarus`] starts
//! `vvp` on it for the shared engine (`verilator_engine::HarnessEngine`): same chunks,
//! restarts, read-back and report as `--engine verilator`.
//!
//! Bulk words travel through hex files (`$readmemh` / `$writememh`), commands and answers
//! through the pipes. One cycle is the harness's (docs/architecture.md §4.6): the fetch and
//! the DMA's read served from the memory as at the start of the cycle, clock low and
//! settle; a lw served and settled; the program's faults in the model's order; clock high;
//! then the sw and the DMA's write (the DMA's last). Icarus is slow (docs/performance.md):
//! small frames only.
//!
//! The export is compiled with one textual change, [`hoist_clock_copies`]: rust-hdl copies
//! the clock into every sub-module's clock inside the parent's `always @(*)` block, so
//! Icarus re-runs every combinational block of the design on both clock edges (about 60
//! cycles/s on the system); as continuous assignments the blocks run only when their
//! inputs change (the same netlist: Yosys sees the same design either way).

use crate::verilator_engine::{
    cached_build, fnv, named_cache_root, rams, HarnessEngine, HarnessSim, Ram, Simulator, Wire,
    PORT_INS, PORT_OUTS, RISC_FLOPS,
};
use hdl::reconfigurable_module::ReconfigurableModule;
use hdl::system_export::export_system_verilog;
use hdl::RtlConfig;
use kernels::KernelError;
use model::image::MemoryImage;
use std::path::{Path, PathBuf};
use std::process::Command;

/// `iverilog`'s options besides `-o` and the files.
pub const IVERILOG_FLAGS: &[&str] = &["-g2005", "-s", "icarus_tb"];

/// Cycles between two polls of the poll hook (a second or two: Icarus runs a few hundred
/// cycles a second on the system).
pub const ICARUS_POLL_CYCLES: u64 = 1 << 8;

/// A missing tool or a failed compile: the CLI exits 2 with it.
#[derive(Debug, thiserror::Error)]
pub enum BuildError {
    #[error(
        "`{0}` is not installed or not runnable ({1}); install it with \
         scripts/install-tools.sh or `apt-get install iverilog`"
    )]
    Missing(&'static str, String),
    #[error("the iverilog compile failed ({status}); its last lines:\n{tail}")]
    Failed { status: String, tail: String },
    #[error("Verilog export: {0}")]
    Export(String),
    #[error("Icarus build cache: {0}")]
    Io(#[from] std::io::Error),
}

/// A compiled testbench.
#[derive(Clone, Debug)]
pub struct IcarusBuild {
    pub vvp: PathBuf,
    /// Whether this call compiled it (else it came from the cache).
    pub compiled: bool,
    pub build_time: std::time::Duration,
}

fn version(tool: &'static str) -> Result<String, BuildError> {
    eda::tool_version(tool).map_err(|e| {
        BuildError::Missing(
            tool,
            match e {
                eda::EdaError::Missing { source, .. } => source.to_string(),
                e => e.to_string(),
            },
        )
    })
}

/// `$MORPHO_ICARUS_CACHE`, else `icarus-cache` in the cargo target directory.
pub fn cache_root() -> PathBuf {
    named_cache_root("MORPHO_ICARUS_CACHE", "icarus-cache")
}

/// The testbench for `cfg` with a memory of `mem_words`, compiled with the export, from
/// the cache when an identical build exists.
pub fn build(cfg: &RtlConfig, mem_words: usize) -> Result<IcarusBuild, BuildError> {
    let t0 = std::time::Instant::now();
    let versions = version("iverilog")? + &version("vvp")?;
    let verilog = export_system_verilog(cfg).map_err(|e| BuildError::Export(e.to_string()))?;
    let verilog = hoist_clock_copies(&verilog);
    let tb = testbench_verilog(&rams(&ReconfigurableModule::new(cfg)), mem_words);
    let flags = IVERILOG_FLAGS.join("\n");
    let key = fnv(&[
        verilog.as_bytes(),
        tb.as_bytes(),
        flags.as_bytes(),
        versions.as_bytes(),
    ]);
    let (vvp, compiled) = cached_build(&cache_root(), key, Path::new("sim.vvp"), |tmp| {
        std::fs::write(tmp.join("system.v"), &verilog)?;
        std::fs::write(tmp.join("icarus_tb.v"), &tb)?;
        compile(tmp)
    })?;
    Ok(IcarusBuild {
        vvp,
        compiled,
        build_time: t0.elapsed(),
    })
}

/// `iverilog -o sim.vvp system.v icarus_tb.v` in `dir`.
fn compile(dir: &Path) -> Result<(), BuildError> {
    let out = Command::new("iverilog")
        .args(IVERILOG_FLAGS)
        .args(["-o", "sim.vvp", "system.v", "icarus_tb.v"])
        .current_dir(dir)
        .output()
        .map_err(|e| BuildError::Missing("iverilog", e.to_string()))?;
    if out.status.success() {
        return Ok(());
    }
    let all =
        String::from_utf8_lossy(&out.stderr).into_owned() + &String::from_utf8_lossy(&out.stdout);
    let lines: Vec<&str> = all.lines().collect();
    Err(BuildError::Failed {
        status: out.status.to_string(),
        tail: lines[lines.len().saturating_sub(25)..].join("\n"),
    })
}

/// Moves every `NAME$clock = clock;` out of the `always @(*)` blocks of its module: the
/// `reg NAME$clock;` becomes `wire NAME$clock;` with `assign NAME$clock = clock;`. A copy
/// whose declaration is not that single-line `reg` is left where it is.
pub fn hoist_clock_copies(verilog: &str) -> String {
    let mut out = String::with_capacity(verilog.len() + verilog.len() / 32);
    let mut module: Vec<&str> = Vec::new();
    for line in verilog.split_inclusive('\n') {
        module.push(line);
        if line.trim_start().starts_with("endmodule") {
            hoist_in_module(&module, &mut out);
            module.clear();
        }
    }
    hoist_in_module(&module, &mut out);
    out
}

/// [`hoist_clock_copies`] on one module's lines.
fn hoist_in_module(lines: &[&str], out: &mut String) {
    let copy = |l: &str| -> Option<String> {
        let name = l.trim().strip_suffix(" = clock;")?;
        (name.ends_with("$clock") && !name.contains(char::is_whitespace)).then(|| name.to_string())
    };
    let decl = |l: &str| -> Option<String> {
        let rest = l.trim().strip_prefix("reg")?.strip_suffix(';')?;
        let name = rest.trim();
        (rest.starts_with(char::is_whitespace) && !name.contains(char::is_whitespace))
            .then(|| name.to_string())
    };
    let copies: std::collections::HashSet<String> = lines.iter().filter_map(|l| copy(l)).collect();
    let declared: std::collections::HashSet<String> = lines
        .iter()
        .filter_map(|l| decl(l))
        .filter(|n| copies.contains(n))
        .collect();
    for l in lines {
        match (copy(l), decl(l)) {
            (Some(n), _) if declared.contains(&n) => {}
            (_, Some(n)) if declared.contains(&n) => {
                let indent = &l[..l.len() - l.trim_start().len()];
                *out += &format!("{indent}wire {n};\n{indent}assign {n} = clock;\n");
            }
            _ => *out += l,
        }
    }
}

/// A fresh directory for one process's transfer files.
fn transfer_dir() -> std::io::Result<PathBuf> {
    use std::sync::atomic::{AtomicU64, Ordering};
    static N: AtomicU64 = AtomicU64::new(0);
    let n = N.fetch_add(1, Ordering::Relaxed);
    let dir = std::env::temp_dir().join(format!("morpho-icarus-{}-{n}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir)?;
    Ok(dir)
}

/// Starts `vvp` on `build` with `image` in a memory of `mem_words` (the size it was built
/// for), the TinyRISC at the image's entry.
pub fn start(
    build: &IcarusBuild,
    image: &MemoryImage,
    mem_words: usize,
) -> Result<HarnessSim, String> {
    let dir = transfer_dir().map_err(|e| format!("Icarus transfer directory: {e}"))?;
    let (to, from) = (dir.join("in.hex"), dir.join("out.hex"));
    let mut cmd = Command::new("vvp");
    cmd.arg("-n")
        .arg(&build.vvp)
        .arg(format!("+xin={}", to.display()))
        .arg(format!("+xout={}", from.display()))
        .arg(format!("+entry={}", image.entry));
    let wire = Wire::Files { to, from };
    HarnessSim::spawn(cmd, wire, "Icarus", image, mem_words)
}

/// Icarus Verilog (`iverilog` + `vvp`).
pub struct Icarus;

impl Simulator for Icarus {
    const NAME: &'static str = "icarus";
    const TITLE: &'static str = "Icarus";
    const POLL_CYCLES: u64 = ICARUS_POLL_CYCLES;
    fn launch(
        rcfg: &RtlConfig,
        image: &MemoryImage,
        mem_words: usize,
    ) -> Result<HarnessSim, KernelError> {
        let b = build(rcfg, mem_words).map_err(|e| KernelError::Tool(e.to_string()))?;
        start(&b, image, mem_words).map_err(KernelError::Engine)
    }
}

/// The kernel on the exported system under Icarus.
pub type IcarusEngine = HarnessEngine<Icarus>;

/// The testbench module `icarus_tb`: `top` on the memory ports, the memory, the counters,
/// the restart (every TinyRISC flip-flop forced for a settle, then released: a released
/// register keeps the value to its next edge) and the command loop.
pub(crate) fn testbench_verilog(rams: &[Ram], mem_words: usize) -> String {
    let width = |w: usize| match w {
        1 => String::new(),
        w => format!("[{}:0] ", w - 1),
    };
    let mut v = String::from(
        "// The Icarus testbench around the exported `top` (written by morpho): the external\n\
         // memory and the Verilator harness's command protocol.\n\
         module icarus_tb;\n",
    );
    v += &format!("  localparam N = {mem_words};\n  reg clock = 0;\n");
    for n in PORT_INS {
        v += &format!("  reg [31:0] {n} = 0;\n");
    }
    for (n, w) in PORT_OUTS {
        v += &format!("  wire {}{n};\n", width(w));
    }
    v += "  top u(.clock(clock)";
    for n in PORT_INS
        .iter()
        .copied()
        .chain(PORT_OUTS.iter().map(|o| o.0))
    {
        v += &format!(", .{n}({n})");
    }
    v += ");\n  wire bubble = u.risc.bubble.q;\n";
    v += TB_STATE;
    v += &restart_task();
    v += TB_STEP;
    v += &state_task();
    v += &peek_task(rams);
    v += TB_MAIN;
    v
}

fn risc_flops() -> Vec<String> {
    RISC_FLOPS
        .iter()
        .map(|f| f.to_string())
        .chain((0..16).map(|k| format!("regs${k}")))
        .collect()
}

fn restart_task() -> String {
    let mut v = String::from(
        "  task restart(input [31:0] e);\n    begin\n      clock = 0;\n      #1;\n      entry = e;\n",
    );
    for f in risc_flops() {
        let val = if f == "pc" { "entry" } else { "0" };
        v += &format!("      force u.risc.{f}.q = {val};\n");
    }
    v += "      #1;\n";
    for f in risc_flops() {
        v += &format!("      release u.risc.{f}.q;\n");
    }
    v += "      #1;\n      clear_counters;\n    end\n  endtask\n";
    v
}

fn state_task() -> String {
    let mut fmt = String::from("state %0d %0d %0d");
    let mut args = String::from("cycle, halted, u.risc.pc.q");
    for k in 0..16 {
        fmt += " %0d";
        args += &format!(", u.risc.regs${k}.q");
    }
    for c in ["n_instr", "n_loads", "n_stores", "n_morpho", "n_taken"] {
        fmt += " %0d";
        args += &format!(", {c}");
    }
    for k in 0..16 {
        fmt += " %0d";
        args += &format!(", stalls[{k}]");
    }
    format!("  task show_state;\n    $display(\"{fmt}\", {args});\n  endtask\n")
}

fn peek_task(rams: &[Ram]) -> String {
    let mut v = String::from("  task peek(input [31:0] k);\n    case (k)\n");
    for (k, r) in rams.iter().enumerate() {
        v += &format!(
            "      {k}: $writememh(xout, {}, 0, {});\n",
            r.path,
            r.depth - 1
        );
    }
    v += "      default: ;\n    endcase\n  endtask\n";
    v
}

/// The testbench's registers and the counter reset.
const TB_STATE: &str = r#"  localparam STDIN = 32'h8000_0000;
  reg [31:0] mem [0:N-1];
  reg [63:0] cycle = 0, n_instr = 0, n_loads = 0, n_stores = 0, n_morpho = 0, n_taken = 0;
  reg [63:0] stalls [0:15];
  reg [31:0] dma_pc = 0, entry = 0;
  reg [8*4096-1:0] xin, xout;
  reg [8*32-1:0] cmd;
  reg [63:0] a, b, c;
  integer r, k;
  reg ok;
  reg [8*16-1:0] f_what;
  reg [63:0] f_cycle;
  reg [31:0] f_pc, f_addr, f_word;
  task clear_counters;
    begin
      n_instr = 0; n_loads = 0; n_stores = 0; n_morpho = 0; n_taken = 0;
      for (k = 0; k < 16; k = k + 1) stalls[k] = 0;
    end
  endtask
  task fault(input [8*16-1:0] what, input [31:0] pc, input [31:0] addr, input [31:0] word);
    begin
      f_what = what; f_cycle = cycle; f_pc = pc; f_addr = addr; f_word = word; ok = 0;
    end
  endtask
"#;

/// One cycle (the harness's `Harness::step`); `ok` = 0 with the fault set instead.
const TB_STEP: &str = r#"  reg [31:0] s_addr, s_wdata, s_pc, s_word, s_a, s_st_addr, s_sw_data;
  reg s_re, s_we, s_fetch_ok, s_issued, s_store, s_sw;
  task step;
    begin : body
      ok = 1;
      s_addr = mem_addr; s_wdata = mem_wdata; s_re = mem_re; s_we = mem_we; s_pc = imem_addr;
      s_fetch_ok = s_pc < N;
      s_word = s_fetch_ok ? mem[s_pc] : 32'h0;
      imem_rdata = s_word;
      mem_rdata = (s_re && !s_we && s_addr < N) ? mem[s_addr] : 32'h0;
      clock = 0;
      #1;
      if (dmem_re) begin
        s_a = dmem_addr;
        if (s_a >= N) begin fault("lw", s_pc, s_a, 0); disable body; end
        if (dmem_rdata !== mem[s_a]) begin dmem_rdata = mem[s_a]; #1; end
      end
      if (imem_re && !s_fetch_ok) begin fault("fetch", s_pc, s_pc, 0); disable body; end
      if (illegal) begin fault("illegal", s_pc, s_pc, s_word); disable body; end
      s_store = dmem_store; s_st_addr = dmem_addr;
      if (s_store && s_st_addr >= N) begin fault("sw", s_pc, s_st_addr, 0); disable body; end
      if ((s_we || s_re) && s_addr >= N) begin
        fault(s_we ? "dma-write" : "dma-read", dma_pc, s_addr, 0); disable body;
      end
      s_issued = issued;
      if (s_issued) begin
        n_instr = n_instr + 1;
        if (!s_word[31] && s_word[30:25] == 13) n_loads = n_loads + 1;
        if (!s_word[31] && s_word[30:25] == 14) n_stores = n_stores + 1;
        n_morpho = n_morpho + s_word[31];
        if (s_word[31] && s_word[30:26] <= 2) dma_pc = s_pc;
      end
      stalls[stall_cause] = stalls[stall_cause] + 1;
      s_sw = dmem_we; s_sw_data = dmem_wdata;
      clock = 1;
      #1;
      if (s_issued && bubble && !s_word[31] && s_word[30:25] >= 15 && s_word[30:25] <= 18)
        n_taken = n_taken + 1;
      if (s_sw) mem[s_st_addr] = s_sw_data;
      if (s_we) mem[s_addr] = s_wdata;
      cycle = cycle + 1;
    end
  endtask
"#;

/// The command loop: one command a line on stdin, one answer a line on stdout.
const TB_MAIN: &str = r#"  initial begin : main
    if (!$value$plusargs("xin=%s", xin) || !$value$plusargs("xout=%s", xout)) begin
      $display("error +xin= and +xout= are required");
      $finish;
    end
    if (!$value$plusargs("entry=%d", a)) a = 0;
    #1;
    restart(a);
    $display("ready");
    $fflush();
    forever begin
      cmd = 0;
      r = $fscanf(STDIN, "%s", cmd);
      if (r != 1) $finish;
      if (cmd == "mem") begin
        r = $fscanf(STDIN, "%d", a);
        if (a != N) $display("error the testbench was built for %0d words", N);
        else begin $readmemh(xin, mem, 0, N - 1); $display("ok"); end
      end else if (cmd == "write") begin
        r = $fscanf(STDIN, "%d %d", a, b);
        if (a + b > N) $display("error write outside memory");
        else begin
          if (b > 0) $readmemh(xin, mem, a, a + b - 1);
          $display("ok");
        end
      end else if (cmd == "restart") begin
        r = $fscanf(STDIN, "%d", a);
        restart(a);
        $display("ok");
      end else if (cmd == "run") begin
        r = $fscanf(STDIN, "%d", a);
        ok = 1;
        while (!halted && cycle < a && ok) step;
        if (!ok)
          $display("fault %0s %0d %0d %0d %0d", f_what, f_cycle, f_pc, f_addr, f_word);
        else if (halted) $display("halted %0d", cycle);
        else $display("limit %0d", cycle);
      end else if (cmd == "state") begin
        show_state;
      end else if (cmd == "peek") begin
        r = $fscanf(STDIN, "%d %d %d", a, b, c);
        peek(a);
        $display("ok");
      end else if (cmd == "dump") begin
        r = $fscanf(STDIN, "%d %d", a, b);
        if (a + b > N) b = a < N ? N - a : 0;
        if (b > 0) $writememh(xout, mem, a, a + b - 1);
        $display("ok");
      end else if (cmd == "quit") begin
        $finish;
      end else begin
        $display("error unknown or unsupported command %0s", cmd);
      end
      $fflush();
    end
  end
endmodule
"#;

#[cfg(test)]
mod tests {
    use super::hoist_clock_copies;

    #[test]
    fn clock_copies_become_continuous_assignments() {
        let v = "module m(clock);\n    input wire clock;\n    reg  r$clock;\n    reg  x;\n    \
                 always @(*) begin\n        r$clock = clock;\n        x = 1;\n    end\n\
                 endmodule\nmodule n(clock);\n    always @(*) begin\n        s$clock = clock;\n    \
                 end\nendmodule\n";
        let h = hoist_clock_copies(v);
        assert!(
            h.contains("    wire r$clock;\n    assign r$clock = clock;\n"),
            "{h}"
        );
        assert!(!h.contains("        r$clock = clock;"), "{h}");
        assert!(h.contains("    reg  x;\n"), "{h}");
        // Undeclared in its module: left alone.
        assert!(h.contains("        s$clock = clock;"), "{h}");
    }
}
