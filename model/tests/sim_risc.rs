//! TinyRISC: every instruction of docs/isa.md §2, its cycle cost, and the stall rules of
//! architecture.md §4.1 (taken branch, load-use, two-cycle ops, drain, halt).

mod sim_util;
use sim_util::*;

fn r(op: Opc, rd: u8, rs: u8, rt: u8) -> Instr {
    Instr::Alu { op, rd, rs, rt }
}
fn i(op: Opc, rt: u8, rs: u8, imm: u16) -> Instr {
    Instr::AluI { op, rt, rs, imm }
}

#[test]
fn alu_r_and_i_forms() {
    let a: u32 = 0x8000_00f0;
    let b: u32 = 0x0000_0024; // shift amount 4 from rt[4:0]
    let mut p = ImageBuilder::new();
    p.li(1, a).li(2, b);
    let ops = [
        (Opc::Add, a.wrapping_add(b)),
        (Opc::Sub, a.wrapping_sub(b)),
        (Opc::And, a & b),
        (Opc::Or, a | b),
        (Opc::Xor, a ^ b),
        (Opc::Nor, !(a | b)),
        (Opc::Sll, a << 4),
        (Opc::Srl, a >> 4),
        (Opc::Sra, ((a as i32) >> 4) as u32),
        (Opc::Slt, 1),
        (Opc::Sltu, 0),
        (Opc::Mul, a.wrapping_mul(b)),
    ];
    for (k, (op, _)) in ops.iter().enumerate() {
        p.op(r(*op, 3 + (k as u8 % 12), 1, 2));
        // Move the result out of the way into memory so 12 results fit.
        p.op(Instr::Sw {
            rt: 3 + (k as u8 % 12),
            rs: 0,
            imm: 0x100 + k as i16,
        });
    }
    let imms = [
        (Opc::Add, 0xfff0u16, a.wrapping_sub(16)),
        (Opc::And, 0xff00, a & 0xff00),
        (Opc::Or, 0xff00, a | 0xff00),
        (Opc::Xor, 0xffff, a ^ 0xffff),
        (Opc::Sll, 31, a << 31),
        (Opc::Srl, 31, a >> 31),
        (Opc::Sra, 31, ((a as i32) >> 31) as u32),
        (Opc::Slt, 0xffff, 1),  // a < -1 signed
        (Opc::Sltu, 0xffff, 1), // a < 0xffff_ffff unsigned (imm sign-extended)
    ];
    for (k, (op, imm, _)) in imms.iter().enumerate() {
        p.op(i(*op, 4, 1, *imm));
        p.op(Instr::Sw {
            rt: 4,
            rs: 0,
            imm: 0x200 + k as i16,
        });
    }
    p.op(Instr::Lui { rt: 5, imm: 0xbeef });
    p.op(i(Opc::Add, 0, 0, 5)); // r0 stays 0
    p.op(r(Opc::Add, 6, 0, 0));
    p.op(Instr::Halt);
    let (m, rep) = run(&p);
    for (k, (op, want)) in ops.iter().enumerate() {
        assert_eq!(m.memory().get(0x100 + k as u32), Some(*want), "{op:?}");
    }
    for (k, (op, _, want)) in imms.iter().enumerate() {
        assert_eq!(m.memory().get(0x200 + k as u32), Some(*want), "{op:?}i");
    }
    assert_eq!(rep.regs[5], 0xbeef_0000);
    assert_eq!(rep.regs[0], 0);
    assert_eq!(rep.regs[6], 0);
    // All single-cycle: no stalls at all.
    assert_eq!(rep.counters.risc.stalls.total(), 0);
    assert_eq!(rep.cycles, rep.counters.risc.instructions);
}

#[test]
fn halt_alone_is_one_cycle() {
    let mut p = ImageBuilder::new();
    p.op(Instr::Halt);
    let (_, r) = run(&p);
    assert_eq!((r.cycles, r.pc), (1, 0));
}

#[test]
fn entry_point_is_honoured() {
    let mut p = ImageBuilder::at(0x40);
    p.li(1, 7).op(Instr::Halt);
    let (_, r) = run(&p);
    assert_eq!((r.regs[1], r.pc), (7, 0x41));
}

#[test]
fn lw_sw_and_load_use() {
    // (second instruction reads the loaded register?, a nop between?) → extra cycles
    for (reads, gap, extra) in [(true, false, 1u64), (false, false, 0), (true, true, 0)] {
        let mut p = ImageBuilder::new();
        p.li(1, 0x300);
        p.op(Instr::Lw {
            rt: 2,
            rs: 1,
            imm: 4,
        });
        if gap {
            p.op(NOP);
        }
        if reads {
            p.op(r(Opc::Add, 3, 2, 2));
        } else {
            p.op(r(Opc::Add, 3, 1, 1));
        }
        p.op(Instr::Sw {
            rt: 3,
            rs: 1,
            imm: -1,
        });
        p.op(Instr::Halt);
        p.data(0x304, &[21]);
        let (m, rep) = run(&p);
        let n = 5 + gap as u64;
        assert_eq!(rep.cycles, n + extra, "reads {reads} gap {gap}");
        assert_eq!(rep.counters.risc.stalls.load_use, extra);
        let want = if reads { 42 } else { 0x600 };
        assert_eq!(m.memory().get(0x2ff), Some(want));
    }
    // lw to r0 never stalls.
    let mut p = ImageBuilder::new();
    p.op(Instr::Lw {
        rt: 0,
        rs: 0,
        imm: 0,
    });
    p.op(r(Opc::Add, 3, 0, 0));
    p.op(Instr::Halt);
    assert_eq!(run(&p).1.cycles, 3);
}

#[test]
fn branches_cost_two_when_taken() {
    // (op, rs value, rt value, taken)
    let cases = [
        (Opc::Beq, 5i32, 5i32, true),
        (Opc::Beq, 5, 6, false),
        (Opc::Bne, 5, 6, true),
        (Opc::Bne, 5, 5, false),
        (Opc::Blt, -1, 0, true),
        (Opc::Blt, 0, -1, false),
        (Opc::Bge, 0, -1, true),
        (Opc::Bge, -2, -1, false),
        (Opc::Bge, 3, 3, true),
    ];
    for (op, a, b, taken) in cases {
        let mut p = ImageBuilder::new();
        p.li(1, a as u32).li(2, b as u32);
        let n0 = p.here();
        p.op(Instr::Branch {
            op,
            rs: 1,
            rt: 2,
            off: 2,
        });
        p.li(3, 1); // skipped when taken
        p.op(NOP);
        p.op(Instr::Halt);
        let (_, rep) = run(&p);
        let setup = n0 as u64;
        let want = setup + if taken { 2 + 1 } else { 1 + 2 + 1 };
        assert_eq!(rep.cycles, want, "{op:?} {a} {b}");
        assert_eq!(rep.regs[3], !taken as u32);
        assert_eq!(rep.counters.risc.stalls.branch, taken as u64);
    }
}

#[test]
fn backward_branch_loop() {
    let mut p = ImageBuilder::new();
    p.li(1, 5);
    let top = p.here();
    p.op(addi(2, 2, 3));
    p.op(addi(1, 1, -1));
    let off = top as i32 - (p.here() as i32 + 1);
    p.op(Instr::Branch {
        op: Opc::Bne,
        rs: 1,
        rt: 0,
        off: off as i16,
    });
    p.op(Instr::Halt);
    let (_, r) = run(&p);
    assert_eq!(r.regs[2], 15);
    assert_eq!(r.cycles, 1 + 5 * 3 + 4 + 1);
}

#[test]
fn jumps_link_and_cost_two() {
    let mut p = ImageBuilder::new();
    p.op(Instr::Jal { rt: 15, target: 4 }); // 0
    p.op(Instr::Halt); // 1
    p.op(NOP); // 2
    p.op(NOP); // 3
    p.op(Instr::J { target: 6 }); // 4
    p.op(Instr::Halt); // 5 (skipped)
    p.op(Instr::Jal { rt: 7, target: 8 }); // 6
    p.op(Instr::Halt); // 7
    p.op(Instr::Jr { rs: 15 }); // 8 → 1
    let (_, r) = run(&p);
    assert_eq!(r.regs[15], 1);
    assert_eq!(r.regs[7], 7);
    assert_eq!(r.pc, 1);
    assert_eq!(r.cycles, 4 * 2 + 1);
    assert_eq!(r.counters.risc.stalls.branch, 4);
}

#[test]
fn rcrisc_and_rcawk() {
    let mut p = ImageBuilder::new();
    p.ops(&[
        Instr::Rcrisc {
            rd: 1,
            row: 6,
            col: 3,
        },
        Instr::Rcawk { rd: 2 },
        Instr::Rcrisc {
            rd: 0,
            row: 0,
            col: 0,
        },
        Instr::Halt,
    ]);
    let mut m = Machine::with_image(&small_cfg(), &p.build()).unwrap();
    let mut s = m.module().cell(51);
    s.out = 0x8765_4321;
    m.module_mut().poke_cell(51, &s);
    for k in 0..5 {
        let mut s = m.module().cell(k);
        s.awake = false;
        m.module_mut().poke_cell(k, &s);
    }
    let r = m.run(100).unwrap();
    assert_eq!(r.regs[1], 0x8765_4321);
    assert_eq!(r.regs[2], 59);
    assert_eq!(r.regs[0], 0);
    assert_eq!(r.cycles, 4);
}

#[test]
fn two_cycle_ops_and_array_drain_costs() {
    let mut p = ImageBuilder::new();
    let all = Lines {
        rc: RowCol::Row,
        only: None,
    };
    p.op(sbcb(all, 0, 0, 0, 0, Dist::All)); // 0,1
    p.op(Instr::Dbcb {
        lines: all,
        ctx: 0,
        fb: FbRef {
            set: 1,
            addr: 0,
            dist: Dist::PerCell,
        },
    }); // 2,3
        // sbcb's contexts execute in 2 (issued 0), dbcb's in 4: wfbi waits until 5.
    p.op(Instr::Wfbi {
        line: 0,
        rc: RowCol::Row,
        set: 0,
        bank: 0,
        addr: 0,
    }); // 5,6
    p.op(Instr::Wfb {
        line: 0,
        rc: RowCol::Row,
        set: 0,
        bank: 0,
        ra: 1,
    }); // 7,8
    p.op(cbcast_all(RowCol::Row, 0)); // 9
    p.op(Instr::Rcawk { rd: 3 }); // waits 10, issues 11
    p.op(Instr::Halt); // 12
    let (_, r) = run(&p);
    let s = r.counters.risc.stalls;
    assert_eq!(s.two_cycle, 4);
    assert_eq!(s.array_drain, 2);
    assert_eq!(r.cycles, 13);
    assert_eq!(r.regs[3], 64);
    assert_eq!(r.counters.module.broadcasts, 3);
    assert_eq!(r.counters.module.fb_broadcasts, 2);
    assert_eq!(r.counters.module.fb_line_writes, 2);
}

#[test]
fn halt_waits_for_broadcasts_and_dma() {
    let mut p = ImageBuilder::new();
    p.op(cbcast_all(RowCol::Row, 0)); // 0, executes 1
    p.op(Instr::Halt); // waits 1, issues 2
    let (_, r) = run(&p);
    assert_eq!(r.cycles, 3);
    assert_eq!(r.counters.risc.stalls.halt_drain, 1);
    let mut p = ImageBuilder::new();
    p.op(ldctx(0, 0, RowCol::Row, 0, 4)); // busy 1..4
    p.op(Instr::Halt); // issues 5
    let (_, r) = run(&p);
    assert_eq!(r.cycles, 6);
}
