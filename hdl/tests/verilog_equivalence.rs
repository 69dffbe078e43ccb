//! The exported Verilog simulates like the rust-hdl model of the same design.
//!
//! A mixed command stream (DMA loads, FB broadcasts with every distribution, every RC op,
//! wfb/stfb, ZSTOR, zclr, read-backs, rcrisc of every cell) runs on the rust-hdl design
//! through the harness; its per-cycle inputs are replayed on the Verilog under Icarus and
//! every module output is compared after every cycle. The state ends up on the outputs
//! (rcrisc of all 64 cells, zrdz/zrdc, stfb), so a Verilog/Rust divergence anywhere in the
//! datapath shows. Needs `iverilog`/`vvp` (scripts/install-tools.sh).

mod common;
use common::*;
use model::isa::*;
use model::sim::state::Command;

const OUTPUTS: [(&str, usize); 10] = [
    ("dma_busy", 1),
    ("dma_set", 1),
    ("dma_is_fb", 1),
    ("array_busy", 1),
    ("zclr_busy", 1),
    ("rd_data", 32),
    ("mem_addr", 32),
    ("mem_re", 1),
    ("mem_we", 1),
    ("mem_wdata", 32),
];

fn outputs(r: &hdl::harness::RtlModule) -> Vec<u128> {
    let u = r.design();
    vec![
        u.dma_busy.val() as u128,
        u.dma_set.val() as u128,
        u.dma_is_fb.val() as u128,
        u.array_busy.val() as u128,
        u.zclr_busy.val() as u128,
        u.rd_data.val().to_u64() as u128,
        u.mem_addr.val().to_u64() as u128,
        u.mem_re.val() as u128,
        u.mem_we.val() as u128,
        u.mem_wdata.val().to_u64() as u128,
    ]
}

/// Contexts covering every op, several sources, constants and shifts.
fn contexts() -> Vec<Context> {
    let r = |n| OperandB::Src(SrcB::Reg(n), Shift::None);
    let mut v = vec![
        Context::da(RcOp::Bypas, 1, SrcA::FbA),
        Context::db(RcOp::Bypsb, 2, OperandB::Src(SrcB::FbB, Shift::None)),
        Context::dab(RcOp::Addab, 3, SrcA::Reg(1), r(2)),
        Context::dab(
            RcOp::Mulab,
            4,
            SrcA::Reg(3),
            OperandB::Src(SrcB::North, Shift::Right(5)),
        ),
        Context::dab(RcOp::Macab, 5, SrcA::West, OperandB::Imm(-1234)),
        Context::dab(
            RcOp::Subab,
            6,
            SrcA::QRow(2),
            OperandB::Src(SrcB::East, Shift::Left(3)),
        ),
        Context::dab(RcOp::Subba, 7, SrcA::QCol(1), r(4)),
        Context::dab(RcOp::Andab, 8, SrcA::XRow, r(5)),
        Context::dab(
            RcOp::Orrab,
            9,
            SrcA::XCol,
            OperandB::Src(SrcB::South, Shift::Right(15)),
        ),
        Context::dab(RcOp::Xorab, 10, SrcA::Out, r(6)),
        Context::da(RcOp::Notaa, 11, SrcA::Reg(7)),
        Context::dab(RcOp::Shlab, 12, SrcA::Reg(8), r(3)),
        Context::dab(RcOp::Shrab, 13, SrcA::Reg(9), r(1)),
        Context::dab(RcOp::Sraab, 14, SrcA::Reg(10), r(2)),
        Context::da(RcOp::Absaa, 15, SrcA::Reg(11)),
        Context::dab(RcOp::Absdf, 1, SrcA::Reg(12), r(13)),
        Context::dab(RcOp::Minab, 2, SrcA::Reg(14), r(15)),
        Context::dab(RcOp::Maxab, 3, SrcA::Reg(1), r(12)),
        Context::da(RcOp::Negaa, 4, SrcA::Reg(5)),
        Context::da(RcOp::Incmt, 5, SrcA::Reg(5)),
        Context::da(RcOp::Decmt, 6, SrcA::Out),
        Context::db(RcOp::Divst, 7, r(2)),
        Context::cmp(SrcA::Reg(3), r(4)),
        Context::db(RcOp::Bypsb, 8, OperandB::Imm(5)).when(Cond::Gt),
        Context::pbran(Cond::Lt, 3),
        Context::ptarg(3),
        Context::zstor(1, 0b0101_1010),
    ];
    v.push(Context {
        wo: false,
        ..Context::dab(
            RcOp::Addab,
            9,
            SrcA::Reg(9),
            OperandB::Src(SrcB::Out, Shift::Left(7)),
        )
    });
    v
}

#[test]
fn verilog_matches_the_rust_hdl_simulation() {
    let cfg = small();
    let mut r = rtl(cfg);
    let mut mem = Mem::new(4096);
    let ctxs = contexts();
    // Row block: context k on set s is ctxs[(k + s) % n] (MIMD across rows); column block
    // the same list reversed.
    let n = ctxs.len();
    let row: Vec<u32> = (0..n * 8)
        .map(|i| ctxs[(i / 8 + i % 8) % n].encode())
        .collect();
    let colb: Vec<u32> = (0..n * 8)
        .map(|i| ctxs[n - 1 - (i / 8 + i % 8) % n].encode())
        .collect();
    mem.words[1000..1000 + row.len()].copy_from_slice(&row);
    mem.words[2000..2000 + colb.len()].copy_from_slice(&colb);
    for i in 0..64 {
        mem.words[3000 + i] = (i as u32).wrapping_mul(0x9e37_79b9);
    }
    let mut prog: Vec<Command> = vec![];
    let c = |i: Instr, rs: u32, rt: u32| cmd(i, rs, rt);
    let ldctx = |block, count: u16| Instr::Ldctx {
        rs: 1,
        set: 0,
        block,
        ctx: 0,
        count,
    };
    prog.push(c(ldctx(RowCol::Row, row.len() as u16), 1000, 0));
    prog.extend(std::iter::repeat_n(nop(), row.len()));
    prog.push(c(ldctx(RowCol::Col, colb.len() as u16), 2000, 0));
    prog.extend(std::iter::repeat_n(nop(), colb.len()));
    for (set, bank) in [(0u8, 0u8), (0, 1), (1, 0), (1, 1)] {
        let ldfb = Instr::Ldfb {
            rs: 1,
            set,
            bank,
            rfb: 2,
            words: 32,
        };
        prog.push(c(
            ldfb,
            3000 + 16 * set as u32 + 8 * bank as u32,
            3 * bank as u32,
        ));
        prog.extend(std::iter::repeat_n(nop(), 64));
    }
    let fbr = |set, addr, dist| FbRef { set, addr, dist };
    let all = |rc| Lines { rc, only: None };
    for round in 0..3u16 {
        for (i, dist) in [Dist::All, Dist::PerLine, Dist::PerCell]
            .into_iter()
            .enumerate()
        {
            let lines = if i == 1 {
                all(RowCol::Col)
            } else {
                all(RowCol::Row)
            };
            prog.push(c(
                Instr::Dbcb {
                    lines,
                    ctx: 0,
                    fb: fbr(i as u8 & 1, 5 + 9 * round, dist),
                },
                0,
                0,
            ));
            prog.push(nop());
            prog.push(c(
                Instr::Sbcb {
                    lines,
                    ctx: 1,
                    fb: fbr(1, 60 - round, dist),
                    bank: 1,
                },
                0,
                0,
            ));
            prog.push(nop());
        }
        for k in 0..n as u8 {
            let rc = if (k + round as u8).is_multiple_of(3) {
                RowCol::Col
            } else {
                RowCol::Row
            };
            let only = (k % 4 == 1).then_some(k % 8);
            prog.push(cbcast(Lines { rc, only }, k));
        }
        prog.push(nop());
        prog.push(nop());
        prog.push(c(
            Instr::Wfbi {
                line: round as u8,
                rc: RowCol::Row,
                set: 0,
                bank: 0,
                addr: 7 * round,
            },
            0,
            0,
        ));
        prog.push(nop());
        prog.push(c(
            Instr::Wfb {
                line: 5,
                rc: RowCol::Col,
                set: 1,
                bank: 1,
                ra: 4,
            },
            0,
            40 + round as u32,
        ));
        prog.push(nop());
    }
    prog.push(c(
        Instr::Stfb {
            rs: 1,
            set: 0,
            bank: 0,
            rfb: 2,
            words: 6,
        },
        3500,
        1,
    ));
    prog.extend(std::iter::repeat_n(nop(), 14));
    for i in 0..64u8 {
        prog.push(c(
            Instr::Rcrisc {
                rd: 1,
                row: i / 8,
                col: i % 8,
            },
            0,
            0,
        ));
    }
    prog.push(c(Instr::Rcawk { rd: 1 }, 0, 0));
    for a in [0u32, 1, 2, 9, 17, 40, 127, 128] {
        prog.push(c(Instr::Zrdz { rd: 1, rs: 2 }, 0, a));
        prog.push(nop());
        prog.push(c(Instr::Zrdc { rd: 1, rs: 2 }, 0, a));
        prog.push(nop());
    }
    prog.push(c(Instr::Zclr { rs: 1 }, 0x00abcdef, 0));
    prog.extend(std::iter::repeat_n(nop(), 70));
    prog.push(c(Instr::Zrdc { rd: 1, rs: 2 }, 0, 77));
    prog.push(nop());

    // Run on rust-hdl, recording inputs and the outputs after each cycle.
    let mut vectors = vec![];
    let mut expected = vec![];
    for command in &prog {
        let u = r.design();
        let (addr, re, we) = (u.mem_addr.val().to_u32(), u.mem_re.val(), u.mem_we.val());
        let rdata = if re && !we {
            mem.words[addr as usize]
        } else {
            0
        };
        step(&mut r, command, &mut mem);
        vectors.push(vec![
            command.valid as u128,
            command.instr as u128,
            command.rs as u128,
            command.rt as u128,
            rdata as u128,
        ]);
        expected.push(outputs(&r));
    }
    assert!(expected.iter().any(|o| o[5] != 0), "rd_data carries state");

    // Replay on the Verilog.
    let dir = std::env::temp_dir().join(format!("morpho-hdl-equiv-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("morphosys.v");
    std::fs::write(&path, hdl::export_verilog(&cfg).unwrap()).unwrap();
    // The testbench packs all inputs into 128 bits: a shim narrows cmd_rs / cmd_rt (this
    // stream's register values fit 24 / 16 bits).
    let shim = dir.join("shim.v");
    let mut ports = String::from(
        ".clock(clock), .cmd_valid(cmd_valid), .cmd_instr(cmd_instr), \
        .cmd_rs({8'b0, cmd_rs}), .cmd_rt({16'b0, cmd_rt}), .mem_rdata(mem_rdata)",
    );
    let mut decl = String::new();
    for (name, w) in OUTPUTS {
        ports += &format!(", .{name}({name})");
        decl += &format!("  output [{}:0] {name};\n", w - 1);
    }
    let names: Vec<&str> = OUTPUTS.iter().map(|(n, _)| *n).collect();
    std::fs::write(
        &shim,
        format!(
            "module shim(clock, cmd_valid, cmd_instr, cmd_rs, cmd_rt, mem_rdata, {});\n\
             input clock; input cmd_valid; input [31:0] cmd_instr; input [23:0] cmd_rs;\n\
             input [15:0] cmd_rt; input [31:0] mem_rdata;\n{decl}  top dut({ports});\nendmodule\n",
            names.join(", ")
        ),
    )
    .unwrap();
    assert!(prog.iter().all(|c| c.rs < 1 << 24 && c.rt < 1 << 16));
    let mut tb = eda::Testbench::new("shim", "clock").without_vcd();
    for (name, w) in [
        ("cmd_valid", 1),
        ("cmd_instr", 32),
        ("cmd_rs", 24),
        ("cmd_rt", 16),
        ("mem_rdata", 32),
    ] {
        tb = tb.input(name, w);
    }
    for (name, w) in OUTPUTS {
        tb = tb.output(name, w);
    }
    let run = eda::run_icarus_sim(&[&shim, &path], &tb, &vectors, &dir)
        .unwrap_or_else(|e| panic!("Icarus simulation failed ({}): {e}", eda::INSTALL_SCRIPT));
    assert_eq!(run.outputs.len(), expected.len());
    for (c, (got, want)) in run.outputs.iter().zip(&expected).enumerate() {
        if got != want {
            let diff: Vec<String> = OUTPUTS
                .iter()
                .zip(got.iter().zip(want))
                .filter(|(_, (g, w))| g != w)
                .map(|((n, _), (g, w))| format!("{n}: verilog {g:#x}, rust-hdl {w:#x}"))
                .collect();
            panic!("cycle {c} ({:?}): {}", prog[c], diff.join(", "));
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}
