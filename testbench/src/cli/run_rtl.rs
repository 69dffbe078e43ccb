//! The RTL engine of `morpho run`: the model's TinyRISC drives the rust-hdl
//! `ReconfigurableModule` through its command bus (docs/architecture.md §4.1), and the run is
//! reported in the model engine's format.
//!
//! The module's counters are derived from what the RTL shows each cycle: commands, status,
//! the cells' context registers, awake bits and flags, and the Z-buffer's latched requests and
//! commits. Two model counters have no RTL observable and stay 0: 16-bit overflow events and
//! Z-port conflicts (arbitration happens before a request is latched).

use hdl::harness::{RtlError, RtlModule};
use hdl::RtlConfig;
use model::image::MemoryImage;
use model::isa::{Context, Instr, RcOp};
use model::sim::state::{CellState, Command, Status};
use model::sim::{Config, Counters, Memory, ModuleStats, Outcome, RiscError, RunReport, TinyRisc};
use std::path::Path;

/// Load `image`, run it on the RTL for at most `cfg.max_cycles` cycles.
#[allow(dead_code)] // the unpolled form, for harnesses that need no Ctrl-C
pub fn run_image_rtl(
    image: &MemoryImage,
    cfg: &Config,
    vcd: Option<&Path>,
) -> Result<RunReport, String> {
    run_image_rtl_until(image, cfg, vcd, &mut |_| true)
}

/// The RTL is slow (thousands of cycles per second): poll often enough for a prompt Ctrl-C.
pub const RTL_POLL_CYCLES: u64 = 64;

/// [`run_image_rtl`] calling `keep_going(cycles run)` every [`RTL_POLL_CYCLES`] cycles;
/// when it returns false the run stops at that cycle boundary ([`Outcome::Interrupted`])
/// and the VCD is closed with the state there.
pub fn run_image_rtl_until(
    image: &MemoryImage,
    cfg: &Config,
    vcd: Option<&Path>,
    keep_going: &mut dyn FnMut(u64) -> bool,
) -> Result<RunReport, String> {
    let rcfg = RtlConfig {
        zbuf_width: cfg.z_width as usize,
        zbuf_height: cfg.z_height as usize,
        fb_depth: cfg.fb_depth,
    };
    if cfg.cm_depth != 64 {
        return Err(format!(
            "the RTL has 64 contexts per set; context-memory depth {} runs on the model only",
            cfg.cm_depth
        ));
    }
    let rtl_err = |e: RtlError| format!("RTL: {e}");
    let mut rtl = RtlModule::new(rcfg).map_err(rtl_err)?;
    if let Some(p) = vcd {
        rtl.trace_to(p).map_err(rtl_err)?;
    }
    let mut mem = Memory::new(cfg.mem_words);
    mem.load(image).map_err(|(addr, len)| {
        format!(
            "image segment at {addr:#x} ({len} words) does not fit a memory of {} words (--mem-words sets the size)",
            cfg.mem_words
        )
    })?;
    let mut risc = TinyRisc::new(image.entry);
    let mut stats = ModuleStats::default();
    let mut cycle = 0u64;
    let mut interrupted = false;
    while !risc.halted() && cycle < cfg.max_cycles {
        if cycle > 0 && cycle.is_multiple_of(RTL_POLL_CYCLES) && !keep_going(cycle) {
            interrupted = true;
            break;
        }
        // Start-of-cycle status: the busy flags are registered outputs.
        let u = rtl.design();
        let pre = Status {
            dma_busy: u.dma_busy.val(),
            dma_set: u.dma_set.val() as u8,
            dma_is_fb: u.dma_is_fb.val(),
            array_busy: u.array_busy.val(),
            zclr_busy: u.zclr_busy.val(),
            ..Status::default()
        };
        let issue = risc
            .begin_cycle(&pre, &mem)
            .map_err(|e| risc_error(e, cycle))?;
        count_cells(&rtl.cells(), &mut stats);
        count_command(&issue.cmd, &mut stats);
        let mut bad_addr = None;
        let st = rtl
            .cycle(&issue.cmd, &mut |addr, we, wdata| {
                let ok = if we {
                    mem.set(addr, wdata)
                } else {
                    return mem.get(addr).unwrap_or_else(|| {
                        bad_addr = Some(("DMA read", addr));
                        0
                    });
                };
                if !ok {
                    bad_addr = Some(("DMA write", addr));
                }
                0
            })
            .map_err(rtl_err)?;
        if let Some((what, addr)) = bad_addr {
            return Err(format!(
                "cycle {cycle}, pc {:#x}: {what} at address {addr:#x} outside memory ({} words)",
                risc.dma_pc(),
                mem.len()
            ));
        }
        stats.dma.busy_cycles += st.dma_busy as u64;
        count_z(&rtl, cfg, &mut stats);
        risc.end_cycle(&issue, &st, &mut mem);
        cycle += 1;
        stats.cycles = cycle;
    }
    rtl.finish().map_err(rtl_err)?;
    Ok(RunReport {
        outcome: if risc.halted() {
            Outcome::Halted
        } else if interrupted {
            Outcome::Interrupted
        } else {
            Outcome::CycleLimit
        },
        cycles: cycle,
        max_cycles: cfg.max_cycles,
        pc: risc.pc,
        regs: *risc.regs(),
        counters: Counters {
            risc: *risc.stats(),
            module: stats,
        },
    })
}

fn risc_error(e: RiscError, cycle: u64) -> String {
    format!("cycle {cycle}: {e:?}")
}

/// Classify every cell by the context it executes this cycle, as the model counts.
fn count_cells(cells: &[CellState; 64], s: &mut ModuleStats) {
    for c in cells {
        let ctx = Context::decode(c.ctx).unwrap_or(Context::KEEPP);
        if !c.awake {
            s.cells.sleeping += 1;
            if ctx.op == RcOp::Ptarg && ctx.imm() == Some(c.tag as i16) {
                s.cells.woken += 1;
            }
            continue;
        }
        match ctx.op {
            RcOp::Keepp => s.cells.idle += 1,
            RcOp::Ptarg => s.cells.executed += 1,
            RcOp::Pbran => {
                s.cells.executed += 1;
                if ctx.cond.holds(c.z, c.n) {
                    s.cells.slept += 1;
                }
            }
            _ if ctx.cond.holds(c.z, c.n) => s.cells.executed += 1,
            _ => s.cells.predicated_off += 1,
        }
    }
}

fn count_command(cmd: &Command, s: &mut ModuleStats) {
    if !cmd.valid {
        return;
    }
    match Instr::decode(cmd.instr) {
        Ok(Instr::Cbcast { .. }) => s.broadcasts += 1,
        Ok(Instr::Sbcb { .. } | Instr::Dbcb { .. }) => {
            s.broadcasts += 1;
            s.fb_broadcasts += 1;
        }
        Ok(Instr::Wfb { .. } | Instr::Wfbi { .. }) => s.fb_line_writes += 1,
        Ok(Instr::Ldctx { count, .. }) if count > 0 => {
            s.dma.transfers += 1;
            s.dma.ldctx_words += count as u64;
        }
        Ok(Instr::Ldfb { words, .. }) if words > 0 => {
            s.dma.transfers += 1;
            s.dma.ldfb_words += words as u64;
        }
        Ok(Instr::Stfb { words, .. }) if words > 0 => {
            s.dma.transfers += 1;
            s.dma.stfb_words += words as u64;
        }
        Ok(Instr::Zclr { .. }) => s.z.clears += 1,
        _ => {}
    }
}

/// Requests latched this cycle are committed (or not) at its end.
fn count_z(rtl: &RtlModule, cfg: &Config, s: &mut ModuleStats) {
    let z = rtl.zcycle();
    for p in 0..2 {
        if let Some(r) = z.req[p] {
            s.z.requests[p] += 1;
            let (x, y) = (r.x as i16 as i64, r.y as i16 as i64);
            if x < 0 || y < 0 || x >= cfg.z_width as i64 || y >= cfg.z_height as i64 {
                s.z.clipped[p] += 1;
            } else if z.writes[p].is_some() {
                s.z.writes[p] += 1;
            } else {
                s.z.rejects[p] += 1;
            }
        }
    }
}
