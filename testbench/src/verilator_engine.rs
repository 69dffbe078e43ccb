//! The kernel on the exported Verilog of the whole system (`morpho render --engine
//! verilator|both-verilator`): [`build`] verilates `hdl::system_export`'s Verilog with a
//! wrapper of back-door functions and our C++ harness (testbench/verilator/harness.cpp,
//! `--cc --exe`, no timing mode), cached by a hash of every input under
//! `target/verilator-cache/HASH`; [`VerilatorSim`] drives the harness process; and
//! [`VerilatorEngine`] plugs it into `kernels::render_with` as the rust-hdl system engine
//! does (`render_system::SystemEngine`): the same memory image per chunk, the same
//! TinyRISC restart, the same read-back (memory, frame buffer, context memory, registers,
//! Z-buffer), so `--engine both-verilator` compares it with the model by the same code.
//!
//! The harness serves memory with the rules of `hdl::system_harness` (combinational reads
//! from the memory as at the start of the cycle, writes after the edge, the DMA's last)
//! and counts the TinyRISC's counters from its ports; the module's counters are not
//! computed (the report shows them as 0).
//!
//! The process protocol ([`HarnessSim`]) and the engine ([`HarnessEngine`]) are shared with
//! the Icarus testbench (`crate::icarus_engine`): a [`Simulator`] only builds and starts
//! its process; bulk words go over the pipe ([`Wire::Pipe`], Verilator) or through hex
//! files ([`Wire::Files`], Icarus' `$readmemh` / `$writememh`).

use crate::render_rtl::{chunk_result, EndState, RtlSide, RunEnd};
use hdl::reconfigurable_module::ReconfigurableModule;
use hdl::system_export::export_system_verilog;
use hdl::RtlConfig;
use kernels::engine::{add_risc_counters, EngineOutput, EngineSetup, KernelEngine, Poll};
use kernels::KernelError;
use model::image::MemoryImage;
use model::isa::Instr;
use model::sim::{Config, Counters, Memory, ModuleStats, Outcome, RiscCounters, RunReport};
use model::sim::{SimError, StallCounters};
use std::io::{BufRead, BufReader, BufWriter, Read, Write};
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdin, ChildStdout, Command, Stdio};

/// The harness's C++ source.
pub const HARNESS_CPP: &str = include_str!("../verilator/harness.cpp");

/// Verilator's options besides the fixed `--cc --exe --build` set (measured in
/// docs/performance.md). `-fno-gate`: Debian's 5.006 miscompiles rust-hdl exports with
/// gate optimisation (the system replay of `morpho export-verilog --check` fails).
pub const DEFAULT_FLAGS: &[&str] = &["-fno-gate"];

/// The flags builds use: `$MORPHO_VERILATOR_FLAGS` (split at spaces; for measuring
/// options, docs/performance.md) or [`DEFAULT_FLAGS`].
pub fn flags() -> Vec<String> {
    match std::env::var("MORPHO_VERILATOR_FLAGS") {
        Ok(f) => f.split_whitespace().map(String::from).collect(),
        Err(_) => DEFAULT_FLAGS.iter().map(|s| s.to_string()).collect(),
    }
}

/// Cycles between two polls of the poll hook (a second or so of Verilator).
pub const VERILATOR_POLL_CYCLES: u64 = 1 << 16;

/// A missing tool or a failed build: the CLI exits 2 with it.
#[derive(Debug, thiserror::Error)]
pub enum BuildError {
    #[error(
        "`verilator` is not installed or not runnable ({0}); install it with \
         scripts/install-tools.sh or `apt-get install verilator`"
    )]
    Missing(String),
    #[error("the Verilator build failed ({status}); its last lines:\n{tail}")]
    Failed { status: String, tail: String },
    #[error("Verilog export: {0}")]
    Export(String),
    #[error("Verilator build cache: {0}")]
    Io(#[from] std::io::Error),
}

/// One memory of the module, as the wrapper's `h_peek` numbers them.
pub(crate) struct Ram {
    /// Hierarchical path below the wrapper's instance `u`.
    pub(crate) path: String,
    pub(crate) depth: usize,
}

/// Every memory [`read_back`] restores: frame-buffer sub-banks, context-memory sets, the
/// Z-buffer's RAMs, in this order.
pub(crate) fn rams(rm: &ReconfigurableModule) -> Vec<Ram> {
    let mut v = Vec::new();
    let mut add = |name: &str, depths: Vec<usize>| {
        for (k, depth) in depths.into_iter().enumerate() {
            v.push(Ram {
                path: format!("u.rm.{name}${k}.mem"),
                depth,
            });
        }
    };
    add("fb.subs", rm.fb.subs.iter().map(|r| r.depth()).collect());
    add(
        "cm.row_sets",
        rm.cm.row_sets.iter().map(|r| r.depth()).collect(),
    );
    add(
        "cm.col_sets",
        rm.cm.col_sets.iter().map(|r| r.depth()).collect(),
    );
    let z = &rm.zbuf;
    add("zbuf.d0", z.d0.iter().map(|r| r.depth()).collect());
    add("zbuf.d1", z.d1.iter().map(|r| r.depth()).collect());
    add("zbuf.c0", z.c0.iter().map(|r| r.depth()).collect());
    add("zbuf.c1", z.c1.iter().map(|r| r.depth()).collect());
    v
}

/// Writes `words` into memory `k` of [`rams`] of the shadow module.
fn poke_ram(rm: &mut ReconfigurableModule, mut k: usize, words: &[u32]) {
    let w = |v: &u32| -> u64 { *v as u64 };
    macro_rules! fill {
        ($vec:expr) => {
            if k < $vec.len() {
                for (a, v) in words.iter().enumerate() {
                    $vec[k].poke(a, w(v).into());
                }
                return;
            }
            k -= $vec.len();
        };
    }
    fill!(rm.fb.subs);
    fill!(rm.cm.row_sets);
    fill!(rm.cm.col_sets);
    fill!(rm.zbuf.d0);
    fill!(rm.zbuf.d1);
    fill!(rm.zbuf.c0);
    fill!(rm.zbuf.c1);
    let _ = k;
}

/// The TinyRISC's registers a restart clears (every flip-flop of `hdl::tiny_risc`).
pub(crate) const RISC_FLOPS: [&str; 10] = [
    "halted",
    "trap",
    "bubble",
    "lw_valid",
    "lw_rd",
    "second",
    "second_wr",
    "second_rd",
    "zclr_wait",
    "pc",
];

/// The wrapper `harness_top`: the system's ports through, the bubble register out (for the
/// taken-branch count), and the DPI back doors `h_restart` / `h_release` (a fresh TinyRISC
/// at an entry: every register of it as at reset), `h_reg` (pc, r0..r15) and `h_peek` (memory words).
/// The system's memory answers (inputs besides the clock).
pub(crate) const PORT_INS: [&str; 3] = ["imem_rdata", "dmem_rdata", "mem_rdata"];

/// The system's outputs and their widths.
pub(crate) const PORT_OUTS: [(&str, usize); 16] = [
    ("imem_addr", 32),
    ("imem_re", 1),
    ("dmem_addr", 32),
    ("dmem_re", 1),
    ("dmem_we", 1),
    ("dmem_wdata", 32),
    ("dmem_store", 1),
    ("mem_addr", 32),
    ("mem_re", 1),
    ("mem_we", 1),
    ("mem_wdata", 32),
    ("halted", 1),
    ("trap", 1),
    ("illegal", 1),
    ("issued", 1),
    ("stall_cause", 4),
];

fn wrapper_verilog(rams: &[Ram]) -> String {
    let (ins, outs) = (PORT_INS, PORT_OUTS);
    let width = |w: usize| match w {
        1 => String::new(),
        w => format!("[{}:0] ", w - 1),
    };
    let mut v =
        String::from("// The Verilator harness's wrapper around `top` (written by morpho).\n");
    v += "module harness_top(input clock";
    for n in ins {
        v += &format!(", input [31:0] {n}");
    }
    for (n, w) in outs {
        v += &format!(", output {}{n}", width(w));
    }
    v += ", output bubble);\n  top u(.clock(clock)";
    for n in ins.iter().copied().chain(outs.iter().map(|o| o.0)) {
        v += &format!(", .{n}({n})");
    }
    v += ");\n  assign bubble = u.risc.bubble.q;\n";
    // A forced register keeps the forced value after its release until its next edge
    // (Verilator rejects a blocking write next to the flip-flop's non-blocking one).
    let flops: Vec<String> = RISC_FLOPS
        .iter()
        .map(|f| f.to_string())
        .chain((0..16).map(|k| format!("regs${k}")))
        .collect();
    v += "  export \"DPI-C\" function h_restart;\n  function void h_restart(input int entry);\n";
    for f in &flops {
        let val = if f == "pc" { "entry" } else { "0" };
        v += &format!("    force u.risc.{f}.q = {val};\n");
    }
    v += "  endfunction\n";
    v += "  export \"DPI-C\" function h_release;\n  function void h_release();\n";
    for f in &flops {
        v += &format!("    release u.risc.{f}.q;\n");
    }
    v += "  endfunction\n";
    v += "  export \"DPI-C\" function h_reg;\n  function int h_reg(input int k);\n    case (k)\n";
    v += "      0: h_reg = u.risc.pc.q;\n";
    for k in 0..16 {
        v += &format!("      {}: h_reg = u.risc.regs${k}.q;\n", k + 1);
    }
    v += "      default: h_reg = 0;\n    endcase\n  endfunction\n";
    v += "  export \"DPI-C\" function h_peek;\n";
    v += "  function int h_peek(input int ram, input int addr);\n    case (ram)\n";
    for (k, r) in rams.iter().enumerate() {
        v += &format!("      {k}: h_peek = {{8'h0, {}[addr]}};\n", r.path);
    }
    v += "      default: h_peek = 0;\n    endcase\n  endfunction\nendmodule\n";
    v
}

/// FNV-1a over every part (lengths included), for the cache key.
pub(crate) fn fnv(parts: &[&[u8]]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for p in parts {
        for b in (p.len() as u64).to_le_bytes().iter().chain(p.iter()) {
            h ^= *b as u64;
            h = h.wrapping_mul(0x0000_0100_0000_01b3);
        }
    }
    h
}

/// `$MORPHO_VERILATOR_CACHE`, else `verilator-cache` in the cargo target directory the
/// running binary is in, else in the system's temporary directory.
pub fn cache_root() -> PathBuf {
    named_cache_root("MORPHO_VERILATOR_CACHE", "verilator-cache")
}

/// `$env`, else `dir` in the cargo target directory the running binary is in, else
/// `morpho-dir` in the system's temporary directory.
pub(crate) fn named_cache_root(env: &str, dir: &str) -> PathBuf {
    if let Some(p) = std::env::var_os(env) {
        return PathBuf::from(p);
    }
    let exe = std::env::current_exe().ok();
    let target = exe.as_deref().and_then(|e| {
        e.ancestors()
            .find(|a| a.file_name().is_some_and(|n| n == "target"))
    });
    match target {
        Some(t) => t.join(dir),
        None => std::env::temp_dir().join(format!("morpho-{dir}")),
    }
}

/// A built harness.
#[derive(Clone, Debug)]
pub struct VerilatorBuild {
    pub exe: PathBuf,
    /// Whether this call compiled it (else it came from the cache).
    pub compiled: bool,
    pub build_time: std::time::Duration,
}

/// The harness for `cfg` built with `flags` (Verilator options), from the cache when an
/// identical build exists.
pub fn build(cfg: &RtlConfig, flags: &[String]) -> Result<VerilatorBuild, BuildError> {
    let t0 = std::time::Instant::now();
    let version = eda::tool_version("verilator").map_err(|e| {
        BuildError::Missing(match e {
            eda::EdaError::Missing { source, .. } => source.to_string(),
            e => e.to_string(),
        })
    })?;
    let verilog = export_system_verilog(cfg).map_err(|e| BuildError::Export(e.to_string()))?;
    let wrapper = wrapper_verilog(&rams(&ReconfigurableModule::new(cfg)));
    let joined = flags.join("\n");
    let key = fnv(&[
        verilog.as_bytes(),
        wrapper.as_bytes(),
        HARNESS_CPP.as_bytes(),
        joined.as_bytes(),
        version.as_bytes(),
    ]);
    let artifact = Path::new("obj_dir").join("harness");
    let (exe, compiled) = cached_build(&cache_root(), key, &artifact, |tmp| {
        std::fs::write(tmp.join("system.v"), &verilog)?;
        std::fs::write(tmp.join("harness_top.v"), &wrapper)?;
        std::fs::write(tmp.join("harness.cpp"), HARNESS_CPP)?;
        std::fs::write(tmp.join("flags.txt"), &joined)?;
        compile(tmp, flags)
    })?;
    Ok(VerilatorBuild {
        exe,
        compiled,
        build_time: t0.elapsed(),
    })
}

/// A build cached in `root/KEY`: the path of its file `artifact` (relative to the build's
/// directory) and whether this call built it. Without one, `populate` writes the sources
/// into a fresh temporary directory and runs the tool there, and the directory is renamed
/// into place (another process may have finished the same build first: either is kept).
pub(crate) fn cached_build<E: From<std::io::Error>>(
    root: &Path,
    key: u64,
    artifact: &Path,
    populate: impl FnOnce(&Path) -> Result<(), E>,
) -> Result<(PathBuf, bool), E> {
    let dir = root.join(format!("{key:016x}"));
    let out = dir.join(artifact);
    if out.is_file() {
        return Ok((out, false));
    }
    std::fs::create_dir_all(root)?;
    let tmp = root.join(format!("{key:016x}.tmp-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&tmp);
    std::fs::create_dir_all(&tmp)?;
    populate(&tmp)?;
    if std::fs::rename(&tmp, &dir).is_err() {
        let _ = std::fs::remove_dir_all(&tmp);
    }
    Ok((out, true))
}

/// `verilator --cc --exe --build` in `dir`.
fn compile(dir: &Path, flags: &[String]) -> Result<(), BuildError> {
    let mut cmd = Command::new("verilator");
    cmd.args([
        "--cc",
        "--exe",
        "--build",
        "-j",
        "2",
        "-Wno-fatal",
        "-Wno-lint",
        "-Wno-style",
        "--top-module",
        "harness_top",
        "--prefix",
        "Vharness",
        "-o",
        "harness",
        "--Mdir",
        "obj_dir",
    ])
    .args(flags)
    .args(["system.v", "harness_top.v", "harness.cpp"])
    .current_dir(dir);
    let out = cmd
        .output()
        .map_err(|e| BuildError::Missing(e.to_string()))?;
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

/// How a [`VerilatorSim::run`] ended.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum SimEnd {
    Halted(u64),
    Limit(u64),
    /// A program fault, worded as the model's `SimError`.
    Fault(String),
}

/// The TinyRISC's state and counters as the harness reports them.
#[derive(Clone, Debug, Default)]
pub struct SimState {
    pub cycles: u64,
    pub halted: bool,
    pub pc: u32,
    pub regs: [u32; 16],
    pub counters: RiscCounters,
}

/// How bulk words (memory image, chunks, read-back) travel between the engine and the
/// harness process.
#[derive(Clone, Debug)]
pub enum Wire {
    /// Little-endian u32 on the pipes, after the command line / before the answer.
    Pipe,
    /// Hex files, one word a line: the engine writes `to` before a command with data
    /// (`$readmemh`), the harness answers `ok` once it has written `from` (`$writememh`).
    /// The directory of both is removed with the process.
    Files { to: PathBuf, from: PathBuf },
}

/// The harness process (Verilator's C++ harness or the Icarus testbench): the command
/// protocol of testbench/verilator/harness.cpp.
pub struct HarnessSim {
    child: Child,
    tx: BufWriter<ChildStdin>,
    rx: BufReader<ChildStdout>,
    mem_words: usize,
    wire: Wire,
    /// "Verilator" or "Icarus", for the messages.
    name: &'static str,
    /// Wall time spent in [`HarnessSim::run`] (the simulation alone).
    pub run_time: std::time::Duration,
}

/// The Verilator harness process (the name the tests and tools use).
pub type VerilatorSim = HarnessSim;

impl HarnessSim {
    /// Starts `build`'s harness with `image` in a memory of `mem_words`, the TinyRISC at
    /// the image's entry.
    pub fn start(
        build: &VerilatorBuild,
        image: &MemoryImage,
        mem_words: usize,
    ) -> Result<Self, String> {
        let mut cmd = Command::new(&build.exe);
        cmd.arg(image.entry.to_string());
        Self::spawn(cmd, Wire::Pipe, "Verilator", image, mem_words)
    }

    /// Starts `cmd` (a harness speaking the protocol over `wire`) and loads `image` into a
    /// memory of `mem_words`; the harness has put the TinyRISC at the image's entry.
    pub fn spawn(
        mut cmd: Command,
        wire: Wire,
        name: &'static str,
        image: &MemoryImage,
        mem_words: usize,
    ) -> Result<Self, String> {
        let mut mem = Memory::new(mem_words);
        mem.load(image).map_err(|(addr, len)| {
            SimError::ImageOutOfRange {
                addr,
                len,
                size: mem_words,
            }
            .to_string()
        })?;
        let program = cmd.get_program().to_string_lossy().into_owned();
        let mut child = cmd
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .spawn()
            .map_err(|e| format!("{program}: {e}"))?;
        let tx = BufWriter::new(child.stdin.take().ok_or("no stdin")?);
        let rx = BufReader::new(child.stdout.take().ok_or("no stdout")?);
        let mut s = HarnessSim {
            child,
            tx,
            rx,
            mem_words,
            wire,
            name,
            run_time: Default::default(),
        };
        s.expect("ready")?;
        s.send(&format!("mem {mem_words}"), mem.words())?;
        s.expect("ok")?;
        Ok(s)
    }

    fn io_err(&self, e: std::io::Error) -> String {
        format!("{} harness: {e}", self.name)
    }

    fn send(&mut self, line: &str, words: &[u32]) -> Result<(), String> {
        match &self.wire {
            Wire::Files { to, .. } if !words.is_empty() => {
                let mut text = String::with_capacity(9 * words.len());
                for w in words {
                    text += &format!("{w:08x}\n");
                }
                std::fs::write(to, text).map_err(|e| self.io_err(e))?;
            }
            _ => {}
        }
        writeln!(self.tx, "{line}").map_err(|e| self.io_err(e))?;
        if let Wire::Pipe = self.wire {
            let bytes: Vec<u8> = words.iter().flat_map(|w| w.to_le_bytes()).collect();
            self.tx.write_all(&bytes).map_err(|e| self.io_err(e))?;
        }
        self.tx.flush().map_err(|e| self.io_err(e))
    }

    fn line(&mut self) -> Result<String, String> {
        let mut s = String::new();
        if self.rx.read_line(&mut s).map_err(|e| self.io_err(e))? == 0 {
            let status = self.child.wait().map(|s| s.to_string()).unwrap_or_default();
            return Err(format!("{} harness exited ({status})", self.name));
        }
        Ok(s.trim_end().to_string())
    }

    fn expect(&mut self, what: &str) -> Result<(), String> {
        match self.line()? {
            l if l == what => Ok(()),
            l => Err(format!(
                "{} harness: expected `{what}`, got `{l}`",
                self.name
            )),
        }
    }

    fn words(&mut self, n: usize) -> Result<Vec<u32>, String> {
        let from = match &self.wire {
            Wire::Files { from, .. } => from.clone(),
            Wire::Pipe => {
                let mut b = vec![0u8; 4 * n];
                self.rx.read_exact(&mut b).map_err(|e| self.io_err(e))?;
                return Ok(b
                    .chunks_exact(4)
                    .map(|c| u32::from_le_bytes([c[0], c[1], c[2], c[3]]))
                    .collect());
            }
        };
        self.expect("ok")?;
        let text = std::fs::read_to_string(&from).map_err(|e| self.io_err(e))?;
        let words = parse_hex_words(&text)
            .map_err(|t| format!("{} harness: `{t}` in {}", self.name, from.display()))?;
        if words.len() != n {
            return Err(format!(
                "{} harness: {} words in {}, expected {n}",
                self.name,
                words.len(),
                from.display()
            ));
        }
        Ok(words)
    }

    /// Writes `data` at `base` (the caller checked it fits).
    pub fn write(&mut self, base: u32, data: &[u32]) -> Result<(), String> {
        self.send(&format!("write {base} {}", data.len()), data)?;
        self.expect("ok")
    }

    /// A fresh TinyRISC at `entry`; module, memory and cycle count carry on (the counters
    /// restart from 0).
    pub fn restart(&mut self, entry: u32) -> Result<(), String> {
        self.send(&format!("restart {entry}"), &[])?;
        self.expect("ok")
    }

    /// Runs until halt or `until` cycles in total.
    pub fn run(&mut self, until: u64) -> Result<SimEnd, String> {
        let t0 = std::time::Instant::now();
        self.send(&format!("run {until}"), &[])?;
        let l = self.line()?;
        self.run_time += t0.elapsed();
        let f: Vec<&str> = l.split(' ').collect();
        let num = |i: usize| f.get(i).and_then(|s| s.parse::<u64>().ok()).unwrap_or(0);
        match f[0] {
            "halted" => Ok(SimEnd::Halted(num(1))),
            "limit" => Ok(SimEnd::Limit(num(1))),
            "fault" => Ok(SimEnd::Fault(self.fault_message(
                f.get(1).copied().unwrap_or(""),
                num(2),
                num(3) as u32,
                num(4) as u32,
                num(5) as u32,
            ))),
            _ => Err(format!("{} harness: unexpected answer `{l}`", self.name)),
        }
    }

    fn fault_message(&self, what: &str, cycle: u64, pc: u32, addr: u32, word: u32) -> String {
        let what = match what {
            "illegal" => {
                return match Instr::decode(word) {
                    Err(reason) => SimError::InvalidInstruction {
                        cycle,
                        pc,
                        word,
                        reason,
                    }
                    .to_string(),
                    Ok(_) => format!(
                        "cycle {cycle}, pc {pc:#x}: the Verilog trapped on the legal word \
                         {word:#010x}"
                    ),
                };
            }
            "dma-write" => "DMA write",
            "dma-read" => "DMA read",
            "fetch" => "fetch",
            "lw" => "lw",
            _ => "sw",
        };
        SimError::MemoryOutOfRange {
            cycle,
            pc,
            addr,
            what,
            size: self.mem_words,
        }
        .to_string()
    }

    /// Cycles, halt, pc, registers and the TinyRISC's counters since the last restart.
    pub fn state(&mut self) -> Result<SimState, String> {
        self.send("state", &[])?;
        let l = self.line()?;
        let n: Vec<u64> = l
            .split(' ')
            .skip(1)
            .filter_map(|s| s.parse().ok())
            .collect();
        if n.len() != 2 + 17 + 5 + 16 {
            return Err(format!("{} harness: bad state `{l}`", self.name));
        }
        let s = &n[24..];
        let stalls = StallCounters {
            branch: s[1],
            load_use: s[2],
            two_cycle: s[3],
            dma_busy: s[4],
            fb_interlock: s[5],
            array_drain: s[6],
            zclr: s[7],
            halt_drain: s[8],
        };
        Ok(SimState {
            cycles: n[0],
            halted: n[1] != 0,
            pc: n[2] as u32,
            regs: std::array::from_fn(|i| n[3 + i] as u32),
            counters: RiscCounters {
                instructions: n[19],
                loads: n[20],
                stores: n[21],
                morpho_instructions: n[22],
                taken_branches: n[23],
                stalls,
            },
        })
    }

    /// Words `start..start + n` of memory `ram` of [`rams`].
    fn peek(&mut self, ram: usize, n: usize) -> Result<Vec<u32>, String> {
        self.send(&format!("peek {ram} 0 {n}"), &[])?;
        self.words(n)
    }

    /// The whole external memory.
    pub fn memory(&mut self) -> Result<Memory, String> {
        self.send(&format!("dump 0 {}", self.mem_words), &[])?;
        let words = self.words(self.mem_words)?;
        let mut m = Memory::new(self.mem_words);
        for (a, w) in (0u32..).zip(&words) {
            m.set(a, *w);
        }
        Ok(m)
    }

    /// Starts the per-cycle port trace (one line per cycle) into `path`.
    pub fn trace_to(&mut self, path: &Path) -> Result<(), String> {
        self.send(&format!("trace {}", path.display()), &[])?;
        self.expect("ok")
    }
}

impl Drop for HarnessSim {
    fn drop(&mut self) {
        let _ = writeln!(self.tx, "quit");
        let _ = self.tx.flush();
        let _ = self.child.wait();
        if let Wire::Files { to, .. } = &self.wire {
            if let Some(dir) = to.parent() {
                let _ = std::fs::remove_dir_all(dir);
            }
        }
    }
}

/// The words of a `$writememh` file (`//` comments skipped); the first bad token as error.
fn parse_hex_words(text: &str) -> Result<Vec<u32>, String> {
    let mut v = Vec::new();
    for line in text.lines() {
        let line = line.split("//").next().unwrap_or("");
        for t in line.split_whitespace() {
            v.push(u32::from_str_radix(t, 16).map_err(|_| t.to_string())?);
        }
    }
    Ok(v)
}

/// Restores the shadow module's memories from the harness: the frame buffer and context
/// memory, and the Z-buffer when `zbuffer`.
fn read_back(
    sim: &mut VerilatorSim,
    rm: &mut ReconfigurableModule,
    zbuffer: bool,
) -> Result<(), String> {
    let list = rams(rm);
    let first_z = rm.fb.subs.len() + rm.cm.row_sets.len() + rm.cm.col_sets.len();
    for (k, r) in list.iter().enumerate() {
        if k >= first_z && !zbuffer {
            break;
        }
        let words = sim.peek(k, r.depth)?;
        poke_ram(rm, k, &words);
    }
    Ok(())
}

/// A simulator of the exported system behind [`HarnessSim`]'s protocol: builds (or takes
/// from its cache) its harness for a configuration and starts it.
pub trait Simulator {
    /// Lower-case name, for the poll hook ("verilator").
    const NAME: &'static str;
    /// The name in messages ("Verilator").
    const TITLE: &'static str;
    /// Cycles between two polls of the poll hook (a second or so of simulation).
    const POLL_CYCLES: u64;
    /// The harness for `rcfg` running `image` in a memory of `mem_words`; a missing tool
    /// or a failed build is [`KernelError::Tool`].
    fn launch(
        rcfg: &RtlConfig,
        image: &MemoryImage,
        mem_words: usize,
    ) -> Result<HarnessSim, KernelError>;
}

/// Verilator's C++ harness ([`build`], [`HarnessSim::start`]).
pub struct Verilator;

impl Simulator for Verilator {
    const NAME: &'static str = "verilator";
    const TITLE: &'static str = "Verilator";
    const POLL_CYCLES: u64 = VERILATOR_POLL_CYCLES;
    fn launch(
        rcfg: &RtlConfig,
        image: &MemoryImage,
        mem_words: usize,
    ) -> Result<HarnessSim, KernelError> {
        let b = build(rcfg, &flags()).map_err(|e| KernelError::Tool(e.to_string()))?;
        HarnessSim::start(&b, image, mem_words).map_err(KernelError::Engine)
    }
}

/// The kernel on the Verilated system.
pub type VerilatorEngine = HarnessEngine<Verilator>;

/// The kernel on a simulator of the exported system.
pub struct HarnessEngine<S: Simulator> {
    sim: HarnessSim,
    cfg: Config,
    entry: u32,
    data_base: u32,
    started: bool,
    /// Read the end state back after every chunk (for `both-verilator`).
    readback: bool,
    /// The read-back state: memory, and the module whose memories hold the harness's.
    memory: Memory,
    shadow: Box<ReconfigurableModule>,
    state: SimState,
    risc_sum: RiscCounters,
    outcome: Outcome,
    _sim: std::marker::PhantomData<S>,
}

impl<S: Simulator> HarnessEngine<S> {
    /// Builds (or takes from the cache) the harness for `setup`'s configuration and starts
    /// it; `readback`: keep the end state of every chunk for [`RtlSide::end_state`].
    pub fn with_readback(setup: &EngineSetup, readback: bool) -> Result<Self, KernelError> {
        if setup.vcd.is_some() {
            return Err(KernelError::Unsupported(format!(
                "--vcd is not available with the {} engine",
                S::TITLE
            )));
        }
        let rcfg = crate::drive::rtl_config(&setup.cfg).map_err(KernelError::Unsupported)?;
        let image = &setup.kernel.image;
        let sim = S::launch(&rcfg, image, setup.cfg.mem_words)?;
        Ok(HarnessEngine {
            sim,
            cfg: setup.cfg,
            entry: image.entry,
            data_base: setup.kernel.data_base,
            started: false,
            readback,
            memory: Memory::new(1),
            shadow: Box::new(ReconfigurableModule::new(&rcfg)),
            state: SimState::default(),
            risc_sum: RiscCounters::default(),
            outcome: Outcome::CycleLimit,
            _sim: std::marker::PhantomData,
        })
    }

    /// Runs to halt or `max_cycles` in total, polling every [`Simulator::POLL_CYCLES`].
    fn run_to(&mut self, max_cycles: u64, poll: &mut Poll) -> Result<RunEnd, String> {
        loop {
            let c = self.state.cycles;
            let until = max_cycles.min((c / S::POLL_CYCLES + 1) * S::POLL_CYCLES);
            let end = self.sim.run(until)?;
            self.state.cycles = match &end {
                SimEnd::Halted(c) | SimEnd::Limit(c) => *c,
                SimEnd::Fault(m) => return Err(m.clone()),
            };
            match end {
                SimEnd::Halted(_) => return Ok(RunEnd::Halted),
                _ if self.state.cycles >= max_cycles => return Ok(RunEnd::CycleLimit),
                _ if !poll(S::NAME, self.state.cycles) => return Ok(RunEnd::Interrupted),
                _ => {}
            }
        }
    }
}

impl<S: Simulator> HarnessEngine<S> {
    /// Wall time the harness spent simulating so far.
    pub fn run_time(&self) -> std::time::Duration {
        self.sim.run_time
    }
    /// Cycles run so far (all chunks).
    pub fn cycles(&self) -> u64 {
        self.state.cycles
    }
}

impl<S: Simulator> RtlSide for HarnessEngine<S> {
    fn new(setup: &EngineSetup) -> Result<Self, KernelError> {
        Self::with_readback(setup, true)
    }

    fn run_chunk_to(
        &mut self,
        data: &[u32],
        max_cycles: u64,
        poll: &mut Poll,
    ) -> Result<u64, KernelError> {
        if self.started {
            add_risc_counters(&mut self.risc_sum, &self.state.counters);
            self.sim.restart(self.entry).map_err(KernelError::Engine)?;
        }
        self.started = true;
        let fits = (self.data_base as usize)
            .checked_add(data.len())
            .is_some_and(|e| e <= self.cfg.mem_words);
        if !fits {
            return Err(KernelError::Unsupported(format!(
                "chunk of {} words at {:#x} does not fit the memory ({} words)",
                data.len(),
                self.data_base,
                self.cfg.mem_words
            )));
        }
        self.sim
            .write(self.data_base, data)
            .map_err(KernelError::Engine)?;
        let end = self.run_to(max_cycles, poll);
        let st = self.sim.state().map_err(KernelError::Engine)?;
        self.outcome = match end {
            Ok(RunEnd::Halted) => Outcome::Halted,
            Ok(RunEnd::Interrupted) => Outcome::Interrupted,
            _ => Outcome::CycleLimit,
        };
        self.state = st;
        if self.readback {
            self.memory = self.sim.memory().map_err(KernelError::Engine)?;
            read_back(&mut self.sim, &mut self.shadow, false).map_err(KernelError::Engine)?;
        }
        chunk_result(end, self.state.cycles)
    }

    fn end_state(&self) -> EndState<'_> {
        EndState {
            pc: self.state.pc,
            regs: self.state.regs,
            memory: &self.memory,
            module: &self.shadow,
        }
    }
}

impl<S: Simulator> KernelEngine for HarnessEngine<S> {
    fn run_chunk(&mut self, data: &[u32], poll: &mut Poll) -> Result<u64, KernelError> {
        self.run_chunk_to(data, self.cfg.max_cycles, poll)
    }

    fn finish(&mut self) -> Result<EngineOutput, KernelError> {
        let secs = self.sim.run_time.as_secs_f64();
        eprintln!(
            "note: {} harness: {} cycles simulated in {secs:.2} s ({:.0} cycles/s)",
            S::TITLE,
            self.state.cycles,
            self.state.cycles as f64 / secs.max(1e-9)
        );
        read_back(&mut self.sim, &mut self.shadow, true).map_err(KernelError::Engine)?;
        let mut risc = self.risc_sum;
        add_risc_counters(&mut risc, &self.state.counters);
        let cycles = self.state.cycles;
        let run = RunReport {
            outcome: self.outcome,
            cycles,
            max_cycles: self.cfg.max_cycles,
            pc: self.state.pc,
            regs: self.state.regs,
            counters: Counters {
                risc,
                module: ModuleStats {
                    cycles,
                    ..Default::default()
                },
            },
        };
        let n = (self.cfg.z_width * self.cfg.z_height) as usize;
        let (depth, colour) = (0..n).map(|a| self.shadow.zbuf.peek(a)).unzip();
        Ok(EngineOutput {
            run,
            depth,
            colour,
            profile: Vec::new(),
        })
    }
}

/// `morpho run --engine verilator`: `image` on the Verilated system for at most
/// `cfg.max_cycles` cycles, `keep_going(cycles)` polled every [`VERILATOR_POLL_CYCLES`].
/// A missing tool or failed build is [`KernelError::Tool`], a program fault
/// [`KernelError::Engine`] with the model's words.
pub fn run_image_verilator_until(
    image: &MemoryImage,
    cfg: &Config,
    keep_going: &mut dyn FnMut(u64) -> bool,
) -> Result<RunReport, KernelError> {
    let rcfg = crate::drive::rtl_config(cfg).map_err(KernelError::Unsupported)?;
    let b = build(&rcfg, &flags()).map_err(|e| KernelError::Tool(e.to_string()))?;
    let mut sim = VerilatorSim::start(&b, image, cfg.mem_words).map_err(KernelError::Engine)?;
    let (mut cycles, mut outcome) = (0, Outcome::CycleLimit);
    while cycles < cfg.max_cycles {
        let until = cfg.max_cycles.min(cycles + VERILATOR_POLL_CYCLES);
        match sim.run(until).map_err(KernelError::Engine)? {
            SimEnd::Halted(_) => {
                outcome = Outcome::Halted;
                break;
            }
            SimEnd::Limit(c) => cycles = c,
            SimEnd::Fault(m) => return Err(KernelError::Engine(m)),
        }
        if cycles < cfg.max_cycles && !keep_going(cycles) {
            outcome = Outcome::Interrupted;
            break;
        }
    }
    let st = sim.state().map_err(KernelError::Engine)?;
    Ok(RunReport {
        outcome,
        cycles: st.cycles,
        max_cycles: cfg.max_cycles,
        pc: st.pc,
        regs: st.regs,
        counters: Counters {
            risc: st.counters,
            module: ModuleStats {
                cycles: st.cycles,
                ..Default::default()
            },
        },
    })
}
