//! Machine level: errors as values, the cycle-limit outcome, the report, snapshots, the
//! command trace, VCD output (architecture.md §6) and `run_image`.

mod sim_util;
use model::sim::{run_image, write_command_trace, Snapshot};
use sim_util::*;
use std::collections::HashMap;

fn kernel() -> ImageBuilder {
    // Load two contexts, broadcast them, read a result back, halt.
    let c0 = Context::db(RcOp::Bypsb, 1, imm(7));
    let c1 = Context::dab(RcOp::Addab, 2, SrcA::Reg(1), reg(1));
    let mut e = vec![];
    for s in 0..8 {
        e.push((0, s, c0));
        e.push((1, s, c1));
    }
    let mut b = ImageBuilder::new();
    b.li(1, 0x100);
    b.op(ldctx(1, 0, RowCol::Row, 0, 16));
    b.op(Instr::Dwait);
    b.op(cbcast_all(RowCol::Row, 0));
    b.op(cbcast_all(RowCol::Row, 1));
    b.op(Instr::Rcrisc {
        rd: 4,
        row: 7,
        col: 7,
    });
    b.op(Instr::Halt);
    b.contexts(0x100, &e);
    b
}

#[test]
fn kernel_runs_and_reports() {
    let (m, r) = run(&kernel());
    assert_eq!(r.regs[4], 14);
    assert!(r.halted());
    assert_eq!(r.counters.module.dma.ldctx_words, 16);
    assert_eq!(r.counters.module.cells.executed, 128);
    let json = serde_json::to_string(&r).unwrap();
    let back: RunReport = serde_json::from_str(&json).unwrap();
    assert_eq!(back, r);
    assert!(json.contains("\"outcome\":\"halted\""));
    let text = r.to_string();
    assert!(text.contains("halted after"), "{text}");
    assert!(text.contains("Z-buffer"));
    // Snapshot.
    let s = m.snapshot();
    assert_eq!(s.cycle, r.cycles);
    assert_eq!(s.cells[63].regs[2], 14);
    assert_eq!(s.cm.len(), 2 * 8 * 64);
    assert_eq!(s.fb.len(), 4 * 1024);
    assert_eq!(s.z_depth.len(), 64);
    assert_eq!(s.risc.unwrap().regs[4], 14);
    let mut s2 = Snapshot::default();
    m.snapshot_into(&mut s2);
    assert_eq!(s, s2);
}

#[test]
fn cycle_limit_is_an_outcome_not_an_error() {
    let mut b = ImageBuilder::new();
    b.op(Instr::J { target: 0 });
    let mut m = Machine::with_image(&small_cfg(), &b.build()).unwrap();
    let r = m.run(1001).unwrap();
    assert_eq!(r.outcome, Outcome::CycleLimit);
    assert_eq!((r.cycles, r.max_cycles), (1001, 1001));
    assert!(r.to_string().contains("cycle limit reached"));
    // Running on continues from where it stopped.
    let r = m.run(2000).unwrap();
    assert_eq!(r.cycles, 2000);
}

#[test]
fn invalid_instruction_is_an_error_with_cycle_and_pc() {
    let mut b = ImageBuilder::new();
    b.op(NOP).op(NOP);
    b.word(0x7e00_0001); // halt with a stray bit: not canonical
    let mut m = Machine::with_image(&small_cfg(), &b.build()).unwrap();
    match m.run(100).unwrap_err() {
        SimError::InvalidInstruction {
            cycle, pc, word, ..
        } => {
            assert_eq!((cycle, pc, word), (2, 2, 0x7e00_0001));
        }
        e => panic!("{e}"),
    }
    // Unknown MorphoSys opcode.
    let mut b = ImageBuilder::new();
    b.word(0x8000_0000 | (5 << 26));
    let mut m = Machine::with_image(&small_cfg(), &b.build()).unwrap();
    assert!(matches!(
        m.run(10),
        Err(SimError::InvalidInstruction { pc: 0, .. })
    ));
}

#[test]
fn memory_errors_fetch_load_store() {
    let size = small_cfg().mem_words as u32;
    let mut b = ImageBuilder::new();
    b.li(1, size);
    b.op(Instr::Jr { rs: 1 });
    let mut m = Machine::with_image(&small_cfg(), &b.build()).unwrap();
    let e = m.run(100).unwrap_err();
    assert!(
        matches!(e, SimError::MemoryOutOfRange { what: "fetch", pc, addr, cycle: 3, .. } if pc == size && addr == size),
        "{e}"
    );
    assert!(e.to_string().contains("cycle 3"));
    for (i, what) in [
        (
            Instr::Lw {
                rt: 2,
                rs: 1,
                imm: 0,
            },
            "lw",
        ),
        (
            Instr::Sw {
                rt: 2,
                rs: 1,
                imm: 0,
            },
            "sw",
        ),
    ] {
        let mut b = ImageBuilder::new();
        b.li(1, size + 5);
        b.op(i);
        let mut m = Machine::with_image(&small_cfg(), &b.build()).unwrap();
        let e = m.run(100).unwrap_err();
        assert!(
            matches!(e, SimError::MemoryOutOfRange { what: w, pc: 2, .. } if w == what),
            "{e}"
        );
    }
    // An image that does not fit.
    let img = model::image::MemoryImage {
        entry: 0,
        segments: vec![model::image::Segment {
            addr: size - 1,
            words: vec![0, 0],
        }],
    };
    assert!(matches!(
        Machine::with_image(&small_cfg(), &img),
        Err(SimError::ImageOutOfRange { .. })
    ));
    // A configuration outside the documented ranges.
    let bad = Config {
        fb_depth: 12,
        ..Config::default()
    };
    assert!(matches!(Machine::new(&bad), Err(SimError::Config(_))));
}

#[test]
fn invalid_context_via_ldctx_is_an_error() {
    let mut b = ImageBuilder::new();
    b.li(1, 0x100);
    b.op(ldctx(1, 0, RowCol::Row, 2, 8));
    b.op(Instr::Dwait);
    b.op(cbcast_all(RowCol::Row, 2));
    b.op(Instr::Halt);
    let mut words = vec![0u32; 8];
    words[5] = 0x0000_0001; // KEEPP with a reserved bit set
    b.data(0x100, &words);
    let mut m = Machine::with_image(&small_cfg(), &b.build()).unwrap();
    match m.run(100).unwrap_err() {
        SimError::InvalidContext { row, col, word, .. } => assert_eq!((row, col, word), (5, 0, 1)),
        e => panic!("{e}"),
    }
}

#[test]
fn command_trace_one_beat_per_cycle() {
    let mut b = ImageBuilder::new();
    b.li(1, 0x100).li(2, 33);
    let ld = Instr::Ldfb {
        rs: 1,
        set: 1,
        bank: 0,
        rfb: 2,
        words: 1,
    };
    b.op(ld);
    b.op(sbcb(
        Lines {
            rc: RowCol::Row,
            only: None,
        },
        3,
        0,
        1,
        5,
        Dist::PerLine,
    ));
    b.op(Instr::Halt);
    let mut m = Machine::with_image(&small_cfg(), &b.build()).unwrap();
    m.record_commands(true);
    let r = m.run(100).unwrap();
    let t = m.command_trace().to_vec();
    assert_eq!(t.len() as u64, r.cycles);
    assert_eq!(
        t[2],
        Command {
            valid: true,
            instr: ld.encode(),
            rs: 0x100,
            rt: 33
        }
    );
    assert!(
        t[3].valid && !t[4].valid,
        "valid only in the first issue cycle"
    );
    assert_eq!((t[3].rs, t[3].rt), (0, 0));
    let mut out = Vec::new();
    write_command_trace(&t, &mut out).unwrap();
    let text = String::from_utf8(out).unwrap();
    let line = text.lines().nth(3).unwrap();
    assert_eq!(line, format!("1_{:08x}_00000100_00000021", ld.encode()));
}

/// Parse a VCD into (name → id) and the value changes as (time, id, value).
fn parse_vcd(bytes: &[u8]) -> (vcd::Header, Vec<(u64, vcd::IdCode, u64)>) {
    let mut p = vcd::Parser::new(bytes);
    let h = p.parse_header().unwrap();
    let mut t = 0;
    let mut ch = vec![];
    for c in p {
        match c.unwrap() {
            vcd::Command::Timestamp(x) => t = x,
            vcd::Command::ChangeScalar(id, v) => ch.push((t, id, (v == vcd::Value::V1) as u64)),
            vcd::Command::ChangeVector(id, v) => {
                let x = v
                    .iter()
                    .fold(0u64, |a, b| a << 1 | (b == vcd::Value::V1) as u64);
                ch.push((t, id, x));
            }
            _ => {}
        }
    }
    (h, ch)
}

#[test]
fn vcd_names_timing_and_close() {
    let dir = std::env::temp_dir().join(format!("morpho-vcd-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("run.vcd");
    let r = run_image(&kernel().build(), &small_cfg(), Some(&path)).unwrap();
    let bytes = std::fs::read(&path).unwrap();
    let (h, ch) = parse_vcd(&bytes);
    let text = String::from_utf8_lossy(&bytes);
    assert!(text.contains("$timescale 1 ns $end"));
    let id = |p: &[&str]| h.find_var(p).unwrap_or_else(|| panic!("{p:?}")).code;
    for p in [
        &["morpho", "cycle"][..],
        &["morpho", "risc", "pc"],
        &["morpho", "risc", "r15"],
        &["morpho", "risc", "stall"],
        &["morpho", "cmd", "instr"],
        &["morpho", "array", "rc_7_7", "ctx"],
        &["morpho", "array", "rc_0_3", "r15"],
        &["morpho", "array", "rc_3_0", "dir"],
        &["morpho", "dma", "remaining"],
        &["morpho", "zbuf", "req1_colour"],
        &["morpho", "zbuf", "w0_addr"],
        &["morpho", "status", "rd_data"],
    ] {
        id(p);
    }
    assert!(
        h.find_var(&["morpho", "risc", "r0"]).is_none(),
        "r1..r15 only"
    );
    // Sample values per (time, id).
    let mut at: HashMap<(u64, vcd::IdCode), u64> = HashMap::new();
    let mut last_time = 0;
    for (t, i, v) in &ch {
        at.insert((*t, *i), *v);
        last_time = last_time.max(*t);
    }
    assert_eq!(last_time, 10 * r.cycles, "final state sample at 10·cycles");
    let value_at = |id: vcd::IdCode, t: u64| -> u64 {
        // The latest change at or before time t.
        ch.iter()
            .rev()
            .find(|(tt, i, _)| *i == id && *tt <= t)
            .map(|c| c.2)
            .unwrap()
    };
    let cyc = id(&["morpho", "cycle"]);
    for t in 0..r.cycles {
        assert_eq!(value_at(cyc, 10 * t), t);
    }
    // cycle 0: li; 1: ldctx (cmd valid, rs = 0x100); DMA busy from the start of cycle 2.
    assert_eq!(value_at(id(&["morpho", "cmd", "valid"]), 10), 1);
    assert_eq!(value_at(id(&["morpho", "cmd", "rs"]), 10), 0x100);
    assert_eq!(value_at(id(&["morpho", "dma", "busy"]), 10), 0);
    assert_eq!(value_at(id(&["morpho", "dma", "busy"]), 20), 1);
    assert_eq!(value_at(id(&["morpho", "dma", "remaining"]), 20), 16);
    assert_eq!(value_at(id(&["morpho", "risc", "pc"]), 20), 2);
    // The final register value of cell (7,7) r2.
    assert_eq!(
        value_at(id(&["morpho", "array", "rc_7_7", "r2"]), 10 * r.cycles),
        14
    );
    assert_eq!(value_at(id(&["morpho", "risc", "r4"]), 10 * r.cycles), 14);
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn vcd_is_closed_on_error_too() {
    let dir = std::env::temp_dir().join(format!("morpho-vcd-err-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("err.vcd");
    let mut b = ImageBuilder::new();
    b.op(NOP).word(0xffff_ffff);
    assert!(run_image(&b.build(), &small_cfg(), Some(&path)).is_err());
    let bytes = std::fs::read(&path).unwrap();
    let (_, ch) = parse_vcd(&bytes);
    assert_eq!(
        ch.iter().map(|c| c.0).max(),
        Some(10),
        "final sample after the one good cycle"
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn module_can_be_driven_by_an_external_command_stream() {
    // Record a run's commands, replay them into a fresh module with a copy of memory, and
    // compare the module state every cycle: the lockstep checker's setup.
    let img = kernel().build();
    let mut m = Machine::with_image(&small_cfg(), &img).unwrap();
    m.record_commands(true);
    let mut states = vec![];
    while m.step().unwrap() {
        states.push((
            m.module().cells(),
            m.module().dma(),
            m.module().last_status(),
        ));
    }
    let trace = m.take_command_trace();
    let mut module = Module::new(&small_cfg().module());
    let mut mem = Memory::new(small_cfg().mem_words);
    mem.load(&img).unwrap();
    for (k, c) in trace.iter().enumerate() {
        let st = module.cycle(c, &mut mem).unwrap();
        assert_eq!(st, states[k].2, "status at cycle {k}");
        assert_eq!(module.cells(), states[k].0, "cells after cycle {k}");
        assert_eq!(module.dma(), states[k].1);
    }
}
