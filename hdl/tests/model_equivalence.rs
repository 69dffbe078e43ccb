//! The RTL module against the model's `Module` on random context streams: both receive the
//! same command beats and the same external memory, and every cell, the DMA state and the
//! status outputs must agree after every cycle. (The full lockstep checker with TinyRISC
//! programs is testbench work; this is the block-level check against the model.)

use hdl::harness::RtlModule;
use hdl::RtlConfig;
use model::isa::{Cond, Context, Instr, Lines, OperandB, RcOp, RowCol, Shift, SrcA, SrcB};
use model::sim::state::Command;
use model::sim::{Memory, Module, ModuleConfig};

/// xorshift64*: deterministic, no dependency.
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_f491_4f6c_dd1d)
    }
    fn below(&mut self, n: u64) -> u64 {
        self.next() % n
    }
}

/// A random valid context: a third load constants, the rest mix every op and source.
fn random_context(rng: &mut Rng) -> Context {
    loop {
        let a = SrcA::from_code(rng.below(32) as u32).unwrap();
        let b = if rng.below(3) == 0 {
            OperandB::Imm(rng.below(4096) as i16 - 2048)
        } else {
            let s = SrcB::from_code(rng.below(23) as u32).unwrap();
            let sh = match rng.below(4) {
                0 => Shift::Left(1 + rng.below(15) as u8),
                1 => Shift::Right(1 + rng.below(15) as u8),
                _ => Shift::None,
            };
            OperandB::Src(s, sh)
        };
        let rd = rng.below(16) as u8;
        let cond = Cond::from_code(rng.below(8) as u32).unwrap();
        let c = if rng.below(3) == 0 {
            Context::db(
                RcOp::Bypsb,
                rd,
                OperandB::Imm(rng.below(4096) as i16 - 2048),
            )
        } else {
            let op = RcOp::ALL[rng.below(RcOp::ALL.len() as u64) as usize];
            let mut c = match op.shape() {
                model::isa::context::Shape::DA => Context::da(op, rd, a),
                model::isa::context::Shape::DB => Context::db(op, rd, b),
                model::isa::context::Shape::DAB => Context::dab(op, rd, a, b),
                model::isa::context::Shape::AB => Context::cmp(a, b),
                model::isa::context::Shape::Branch => Context::pbran(cond, rng.below(16) as u8),
                model::isa::context::Shape::Target => Context::ptarg(rng.below(16) as u8),
                model::isa::context::Shape::Zport => Context::zstor(rd, rng.below(256) as u8),
                model::isa::context::Shape::None => Context::KEEPP,
            };
            if op.shape().predicable() && rng.below(2) == 0 {
                c = c.when(cond);
            }
            if op.shape().has_dest() && op != RcOp::Divst {
                match rng.below(4) {
                    0 => {
                        c.wr = false;
                        c.rd = 0;
                    }
                    1 => c.wo = false,
                    _ => {}
                }
            }
            c
        };
        if c.validate().is_ok() && !c.reads_fb() {
            return c;
        }
    }
}

fn cmd(i: Instr, rs: u32) -> Command {
    Command {
        valid: true,
        instr: i.encode(),
        rs,
        rt: 0,
    }
}

#[test]
fn rtl_module_equals_model_module_on_random_broadcasts() {
    for seed in [
        0x5eed_1234_abcd_0001,
        0x0000_ddc0_ffee_0002,
        0xfeed_face_0003,
    ] {
        equal_on_seed(seed);
    }
}

fn equal_on_seed(seed: u64) {
    let mut rng = Rng(seed);
    let (w, h) = (16, 16);
    let rcfg = RtlConfig {
        zbuf_width: w,
        zbuf_height: h,
        fb_depth: 64,
        ..Default::default()
    };
    let mcfg = ModuleConfig {
        z_width: w as u32,
        z_height: h as u32,
        fb_depth: 64,
        ..ModuleConfig::default()
    };
    let mut rtl = RtlModule::new(rcfg).expect("RTL");
    let mut model = Module::new(&mcfg);
    let mut mem = Memory::new(1 << 12);
    // 8 contexts x 8 sets per block, row block at 0, column block at 64.
    for i in 0..128u32 {
        mem.set(i, random_context(&mut rng).encode());
    }
    let mut script = vec![
        cmd(
            Instr::Ldctx {
                rs: 1,
                set: 0,
                block: RowCol::Row,
                ctx: 0,
                count: 64,
            },
            0,
        ),
        Command::default(),
    ];
    script.extend(std::iter::repeat_n(Command::default(), 66));
    script.push(cmd(
        Instr::Ldctx {
            rs: 1,
            set: 0,
            block: RowCol::Col,
            ctx: 0,
            count: 64,
        },
        64,
    ));
    script.extend(std::iter::repeat_n(Command::default(), 66));
    for _ in 0..1500 {
        let c = if rng.below(5) == 0 {
            Command::default()
        } else {
            let rc = if rng.below(3) == 0 {
                RowCol::Col
            } else {
                RowCol::Row
            };
            let only = (rng.below(3) == 0).then(|| rng.below(8) as u8);
            cmd(
                Instr::Cbcast {
                    lines: Lines { rc, only },
                    ctx: rng.below(8) as u8,
                },
                0,
            )
        };
        script.push(c);
    }
    script.extend(std::iter::repeat_n(Command::default(), 4));

    let mut executed = 0u64;
    for (t, c) in script.iter().enumerate() {
        let mut mem_rtl = mem.clone();
        let rs = rtl
            .cycle(c, &mut |addr, we, wdata| {
                if we {
                    mem_rtl.set(addr, wdata);
                    0
                } else {
                    mem_rtl.get(addr).unwrap_or(0)
                }
            })
            .expect("RTL cycle");
        let ms = model.cycle(c, &mut mem).expect("model cycle");
        assert_eq!(rs, ms, "cycle {t}: status differs (command {c:?})");
        assert_eq!(mem_rtl.words(), mem.words(), "cycle {t}: memory differs");
        assert_eq!(rtl.dma(), model.dma(), "cycle {t}: DMA state differs");
        assert_eq!(
            rtl.zcycle(),
            model.last_zcycle(),
            "cycle {t}: Z-buffer differs"
        );
        let (rc, mc) = (rtl.cells(), model.cells());
        for i in 0..64 {
            assert_eq!(
                rc[i],
                mc[i],
                "seed {seed:#x}, cycle {t}: cell ({},{}) differs; context {:?}",
                i / 8,
                i % 8,
                Context::decode(mc[i].ctx)
            );
        }
        executed = model.stats().cells.executed;
    }
    assert!(
        executed > 10_000,
        "the stream executed too little: {executed}"
    );
}
