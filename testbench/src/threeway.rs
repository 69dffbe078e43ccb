//! The three-way check: one run of the RTL under rust-hdl, Icarus and Verilator.
//!
//! [`record_stimulus`] runs a memory image on the rust-hdl `ReconfigurableModule`, driven by
//! the model's TinyRISC (as `morpho run --engine rtl`), and records what the module receives
//! every cycle: the command bus and the memory read data (`mem_rdata`, served from the
//! DMA's registered address). Optionally it writes rust-hdl's full-hierarchy VCD
//! ([`hdl::harness::RtlModule::dump_to`], 10 ns per cycle).
//!
//! [`write_testbench`] exports the Verilog and an [`eda::Testbench`] that replays that
//! stimulus, one line per cycle, with the same clock phases (inputs at 10t ns with the clock
//! low, rising edge at 10t+5); [`run_icarus`] and [`run_verilator`] (`-fno-gate`, `--trace`)
//! simulate it and dump VCD. The dumps' `tb.dut` / `TOP.tb.dut` scope is rust-hdl's `uut`
//! ([`ICARUS_MAP`], [`VERILATOR_MAP`]); [`ARCHITECTURAL`] selects the architectural signals
//! for `wavediff`.

use crate::drive::{Beat, Driven, Driver, Fault};
use eda::{SimRun, Testbench};
use hdl::harness::RtlModule;
use hdl::RtlConfig;
use model::image::MemoryImage;
use model::sim::state::{self, STATUS};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// The module's inputs, in stimulus order (after the clock).
pub const INPUTS: [(&str, usize); 5] = [
    ("cmd_valid", 1),
    ("cmd_instr", 32),
    ("cmd_rs", 32),
    ("cmd_rt", 32),
    ("mem_rdata", 32),
];

/// The module's outputs, printed by the testbench every cycle: the status outputs of
/// [`state::STATUS`] by their port names, with the memory port's read enable `mem_re` after
/// `mem_addr` (the first of [`state::MEMORY_PORT`]). `mem_re` is an RTL port the model does
/// not keep: there a read is an access that does not write.
pub const OUTPUTS: [(&str, usize); STATUS.len() + 1] = output_ports();

const fn output_ports() -> [(&'static str, usize); STATUS.len() + 1] {
    let mut ports = [("mem_re", 1); STATUS.len() + 1];
    let (mut i, mut k) = (0, 0);
    while i < STATUS.len() {
        ports[k] = (STATUS[i].name, STATUS[i].width as usize);
        // Leave `mem_re` after the memory port's address.
        k += if i == STATUS.len() - state::MEMORY_PORT.len() {
            2
        } else {
            1
        };
        i += 1;
    }
    ports
}

/// `--map` for an Icarus dump of the testbench against rust-hdl's dump.
pub const ICARUS_MAP: (&str, &str) = ("tb.dut", "uut");
/// `--map` for a Verilator dump (Verilator adds a `TOP` scope).
pub const VERILATOR_MAP: (&str, &str) = ("TOP.tb.dut", "uut");

/// Architectural signals in rust-hdl's names: the module's ports, every cell's registers,
/// output register, flags, sleep bit, tag, context register and latched buses, the DMA's
/// and the Z-buffer's registers and the Z write enables.
pub const ARCHITECTURAL: [&str; 17] = [
    "uut.clock",
    "uut.cmd_*",
    "uut.mem_*",
    "uut.dma_busy",
    "uut.dma_set",
    "uut.dma_is_fb",
    "uut.array_busy",
    "uut.zclr_busy",
    "uut.rd_data",
    "uut.array.cells$*.regs$*.q",
    "uut.array.cells$*.out_reg.q",
    "uut.array.cells$*.flag_[zn].q",
    "uut.array.cells$*.[a-z]*.q",
    "uut.dma.*.q",
    "uut.zbuf.req*.q",
    "uut.zbuf.we[01]",
    "uut.zbuf.*.q",
];

/// Flip-flops of [`ARCHITECTURAL`] that rust-hdl dumps as enum names (strings, width 0)
/// where the simulators dump bits: the RC cell's decoded context. They are a function of
/// the cell's `ctx` register, which is compared, as is everything they select.
pub const ENUM_VALUED: [&str; 5] = [
    "uut.array.cells$*.a_src.q",
    "uut.array.cells$*.b_src.q",
    "uut.array.cells$*.cond.q",
    "uut.array.cells$*.kind.q",
    "uut.array.cells$*.rsel.q",
];

/// What one rust-hdl run received and how long it took.
#[derive(Clone, Debug)]
pub struct Recorded {
    /// Per cycle: `cmd_valid, cmd_instr, cmd_rs, cmd_rt, mem_rdata` ([`INPUTS`]).
    pub vectors: Vec<Vec<u128>>,
    /// The TinyRISC reached `halt` (else the cycle limit stopped the run).
    pub halted: bool,
    pub cycles: u64,
    pub wall: Duration,
}

/// Runs `image` on the rust-hdl RTL for at most `max_cycles` cycles, recording the per-cycle
/// inputs; `dump` receives rust-hdl's full VCD. `mem_words` sizes the external memory.
pub fn record_stimulus(
    image: &MemoryImage,
    cfg: RtlConfig,
    mem_words: usize,
    max_cycles: u64,
    dump: Option<&Path>,
) -> Result<Recorded, String> {
    let t0 = Instant::now();
    let rtl_err = |e: hdl::harness::RtlError| format!("RTL: {e}");
    let mut rtl = RtlModule::new(cfg).map_err(rtl_err)?;
    if let Some(p) = dump {
        rtl.dump_to(p).map_err(rtl_err)?;
    }
    let (beats, halted) = record_beats(image, mem_words, &mut rtl, max_cycles)?;
    rtl.finish().map_err(rtl_err)?;
    Ok(Recorded {
        vectors: stimulus_vectors(&beats),
        halted,
        cycles: beats.len() as u64,
        wall: t0.elapsed(),
    })
}

/// Runs `image` (in a memory of `mem_words`) on `module`, driven by the model's TinyRISC,
/// until halt or `max_cycles` cycles: every cycle's beat, and whether it halted.
pub fn record_beats<D: Driven + ?Sized>(
    image: &MemoryImage,
    mem_words: usize,
    module: &mut D,
    max_cycles: u64,
) -> Result<(Vec<Beat>, bool), String>
where
    D::Error: std::fmt::Debug,
{
    let mut drv = Driver::new(image, mem_words)?;
    let beats = drv.record(module, max_cycles).map_err(|f| {
        let cycle = drv.cycle();
        match f {
            Fault::Risc(e) => format!("cycle {cycle}: {e:?}"),
            Fault::Module(e) => format!("cycle {cycle}: {e:?}"),
            Fault::Memory { addr, .. } => {
                format!("cycle {cycle}: DMA access at {addr:#x} outside memory")
            }
        }
    })?;
    Ok((beats, drv.risc.halted()))
}

/// Per cycle the module's [`INPUTS`]: `cmd_valid, cmd_instr, cmd_rs, cmd_rt, mem_rdata`.
pub fn stimulus_vectors(beats: &[Beat]) -> Vec<Vec<u128>> {
    beats
        .iter()
        .map(|b| {
            let c = &b.cmd;
            vec![
                c.valid as u128,
                c.instr as u128,
                c.rs as u128,
                c.rt as u128,
                b.rdata() as u128,
            ]
        })
        .collect()
}

/// The testbench for the exported module `top` (VCD `tb.vcd` when `vcd`).
pub fn testbench(vcd: bool) -> Testbench {
    testbench_of(&OUTPUTS, vcd)
}

/// [`testbench`] printing only `outputs` (of [`OUTPUTS`]).
pub fn testbench_of(outputs: &[(&str, usize)], vcd: bool) -> Testbench {
    let mut tb = Testbench::new("top", "clock");
    for (name, w) in INPUTS {
        tb = tb.input(name, w);
    }
    for &(name, w) in outputs {
        tb = tb.output(name, w);
    }
    if vcd {
        tb
    } else {
        tb.without_vcd()
    }
}

/// Writes the Verilog export of `cfg` to `dir/morphosys.v` (and the testbench `dir/tb.v`
/// with `dir/stim.hex` for `vectors`); returns the export's path.
pub fn write_testbench(
    dir: &Path,
    cfg: &RtlConfig,
    tb: &Testbench,
    vectors: &[Vec<u128>],
) -> Result<PathBuf, String> {
    let path = write_export(dir, cfg)?;
    let hex = tb.stimulus_hex(vectors).map_err(|e| e.to_string())?;
    std::fs::write(dir.join("stim.hex"), hex).map_err(|e| e.to_string())?;
    std::fs::write(dir.join("tb.v"), tb.verilog(vectors.len())).map_err(|e| e.to_string())?;
    Ok(path)
}

/// Writes the Verilog export of `cfg` to `dir/morphosys.v`; returns its path.
pub fn write_export(dir: &Path, cfg: &RtlConfig) -> Result<PathBuf, String> {
    std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let v = hdl::export_verilog(cfg).map_err(|e| e.to_string())?;
    let path = dir.join("morphosys.v");
    std::fs::write(&path, v).map_err(|e| format!("{}: {e}", path.display()))?;
    Ok(path)
}

/// A simulator run: cycles replayed, build and run wall times, the VCD.
#[derive(Clone, Debug)]
pub struct SimResult {
    pub cycles: usize,
    pub build_time: Duration,
    pub run_time: Duration,
    pub vcd: Option<PathBuf>,
    /// Module outputs after every cycle ([`OUTPUTS`] order).
    pub outputs: Vec<Vec<u128>>,
}

impl From<SimRun> for SimResult {
    fn from(r: SimRun) -> Self {
        SimResult {
            cycles: r.outputs.len(),
            build_time: r.build_time,
            run_time: r.run_time,
            vcd: r.vcd,
            outputs: r.outputs,
        }
    }
}

/// Replays `vectors` on the Verilog `verilog` under Icarus in `dir`.
pub fn run_icarus(
    verilog: &Path,
    tb: &Testbench,
    vectors: &[Vec<u128>],
    dir: &Path,
) -> Result<SimResult, eda::EdaError> {
    eda::run_icarus_sim(&[verilog], tb, vectors, dir).map(SimResult::from)
}

/// Verilator arguments that build the C++ model at `-O0`: about 40 % less compile CPU
/// for the whole module (measured 56 s vs 89 s user), for checks that replay a few hundred
/// cycles. Leave them out to time the simulation.
pub const VERILATOR_QUICK_BUILD: [&str; 2] =
    ["-MAKEFLAGS", "OPT_FAST=-O0 OPT_SLOW=-O0 OPT_GLOBAL=-O0"];

/// Replays `vectors` under Verilator (always `-fno-gate`: Debian's 5.006 miscompiles
/// rust-hdl exports with gate optimisation; `extra` e.g. [`VERILATOR_QUICK_BUILD`]) in `dir`
/// (build in `dir/obj_dir`).
pub fn run_verilator(
    verilog: &Path,
    tb: &Testbench,
    vectors: &[Vec<u128>],
    dir: &Path,
    extra: &[&str],
) -> Result<SimResult, eda::EdaError> {
    eda::run_verilator_sim(&[verilog], tb, vectors, dir, &verilator_args(extra))
        .map(SimResult::from)
}

/// [`run_verilator`]'s build alone, for `cycles` cycles: run it with [`eda::SimBuild::run`].
pub fn build_verilator(
    verilog: &Path,
    tb: &Testbench,
    cycles: usize,
    dir: &Path,
    extra: &[&str],
) -> Result<eda::SimBuild, eda::EdaError> {
    eda::build_verilator(&[verilog], tb, cycles, dir, &verilator_args(extra))
}

fn verilator_args<'a>(extra: &[&'a str]) -> Vec<&'a str> {
    let mut args = vec!["-fno-gate"];
    args.extend_from_slice(extra);
    args
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn outputs_are_the_status_ports_with_the_read_enable_after_the_address() {
        let names: Vec<&str> = OUTPUTS.iter().map(|o| o.0).collect();
        let at = names.iter().position(|n| *n == "mem_addr").unwrap();
        assert_eq!(names[at + 1], "mem_re");
        let mut rest = names.clone();
        rest.remove(at + 1);
        assert_eq!(rest, STATUS.iter().map(|s| s.name).collect::<Vec<_>>());
    }
}
