//! The RTL TinyRISC: its decoder against `Instr::decode`, and the all-RTL system
//! (`MorphoSystem` under `RtlSystem`) against the model's `Machine`, cycle for cycle: pc,
//! registers, issue, stall cause (as the model's counters), command beat.

use hdl::decode::RiscDecoder;
use hdl::system_harness::{RtlSystem, SystemError};
use hdl::RtlConfig;
use model::image::MemoryImage;
use model::isa::{Instr, Opc};
use model::sim::testkit::{addi, ImageBuilder};
use model::sim::{Config, Machine, SimError};
use rust_hdl::prelude::*;

fn xorshift(s: &mut u64) -> u32 {
    *s ^= *s << 13;
    *s ^= *s >> 7;
    *s ^= *s << 17;
    (*s >> 16) as u32
}

#[test]
fn decoder_legality_matches_the_model() {
    let mut dec = RiscDecoder::default();
    dec.connect_all();
    let mut seed = 0x1234_5678_9abc_def1u64;
    let mut words = vec![];
    // Every opcode (bit 31, op/mop and the I bit), with random and sparse operands.
    for top in 0..256u32 {
        for k in 0..64 {
            let r = xorshift(&mut seed);
            let low = match k % 4 {
                0 => r & 0x00ff_ffff,
                1 => r & xorshift(&mut seed) & 0x00ff_ffff,
                2 => 1 << (k % 24),
                _ => 0,
            };
            words.push((top << 24) | low);
        }
    }
    // Valid words with one bit flipped.
    let valid: Vec<u32> = words
        .iter()
        .copied()
        .filter(|w| Instr::decode(*w).is_ok())
        .collect();
    for w in valid {
        for b in 0..32 {
            words.push(w ^ (1 << b));
        }
    }
    let mut legal = 0;
    for w in words {
        dec.word.next = (w as u64).into();
        assert!(simulate(&mut dec, 10));
        let want = Instr::decode(w);
        assert_eq!(dec.legal.val(), want.is_ok(), "{w:#010x}: {want:?}");
        legal += want.is_ok() as u32;
    }
    assert!(legal > 3000, "{legal} legal words only");
}

/// A configuration both engines run (small Z-buffer: RTL speed).
fn cfg() -> Config {
    Config {
        mem_words: 1 << 12,
        z_width: 8,
        z_height: 8,
        fb_depth: 64,
        ..Config::default()
    }
}

fn rtl_cfg(c: &Config) -> RtlConfig {
    RtlConfig {
        zbuf_width: c.z_width as usize,
        zbuf_height: c.z_height as usize,
        fb_depth: c.fb_depth,
        arch: c.arch,
        eval_shortcuts: true,
    }
}

/// Both engines on `image`, compared after every cycle; returns the cycles run, or the
/// error both gave.
fn lockstep(image: &MemoryImage, max: u64) -> Result<u64, SimError> {
    let c = cfg();
    let mut m = Machine::with_image(&c, image).unwrap();
    let mut r = RtlSystem::new(rtl_cfg(&c), image, c.mem_words).unwrap();
    while m.cycle() < max {
        let me = m.step();
        let re = r.step();
        match (me, re) {
            (Ok(a), Ok(b)) => {
                assert_eq!(a, b, "cycle {}: halted", m.cycle());
                if !a {
                    break;
                }
            }
            (Err(a), Err(SystemError::Sim(b))) => {
                assert_eq!(a, b);
                return Err(a);
            }
            (a, b) => panic!("cycle {}: model {a:?}, RTL {b:?}", m.cycle()),
        }
        let t = m.cycle() - 1;
        assert_eq!(m.risc().pc, r.pc(), "cycle {t}: pc");
        assert_eq!(m.risc().regs(), &r.regs(), "cycle {t}: registers");
        assert_eq!(m.last_stall(), !r.last().issued, "cycle {t}: stall");
        assert_eq!(m.last_command(), r.last().cmd, "cycle {t}: command");
        assert_eq!(m.risc().stats(), r.stats(), "cycle {t}: counters");
    }
    assert_eq!(m.cycle(), r.cycles());
    for a in 0..c.mem_words as u32 {
        assert_eq!(m.memory().get(a), r.memory().get(a), "mem[{a:#x}]");
    }
    Ok(m.cycle())
}

#[test]
fn alu_branches_and_loads() {
    let mut p = ImageBuilder::new();
    p.li(1, 0x8000_00f0).li(2, 0x24).li(3, 0xffff_fff0);
    for op in [
        Opc::Add,
        Opc::Sub,
        Opc::And,
        Opc::Or,
        Opc::Xor,
        Opc::Nor,
        Opc::Sll,
        Opc::Srl,
        Opc::Sra,
        Opc::Slt,
        Opc::Sltu,
        Opc::Mul,
    ] {
        p.op(Instr::Alu {
            op,
            rd: 4,
            rs: 1,
            rt: 2,
        });
        p.op(Instr::Alu {
            op,
            rd: 5,
            rs: 3,
            rt: 4,
        });
        p.op(Instr::Sw {
            rt: 5,
            rs: 0,
            imm: 0x200 + op as i16,
        });
    }
    p.op(Instr::Lw {
        rt: 6,
        rs: 0,
        imm: 0x200,
    });
    p.op(addi(7, 6, 1)); // load-use
    p.op(Instr::Branch {
        op: Opc::Bne,
        rs: 7,
        rt: 6,
        off: 1,
    });
    p.op(addi(8, 0, 5));
    // jal to a subroutine two words on, which returns with jr.
    let here = p.here();
    p.op(Instr::Jal {
        rt: 9,
        target: here as u16 + 2,
    });
    p.op(Instr::Halt);
    p.op(addi(10, 9, 3));
    p.op(Instr::Jr { rs: 9 });
    let cycles = lockstep(&p.build(), 10_000).unwrap();
    assert!(cycles > 40);
}

/// The all-RTL system's speed on the sample kernel at the default sizes (Z-buffer 64×64,
/// FB 1024), printed; the cycle count is the model's.
#[test]
fn all_rtl_system_speed_on_the_sample_kernel() {
    let src = |n, t| Some(model::asm::Source::new(n, t));
    let k = model::asm::build_kernel(
        src("sample.s", include_str!("../../kernels/asm/sample.s")),
        src("sample.ctx", include_str!("../../kernels/asm/sample.ctx")),
        &model::asm::KernelOptions::default(),
    )
    .unwrap();
    let c = Config::default();
    let mut m = Machine::with_image(&c, &k.image).unwrap();
    let want = m.run(100_000).unwrap().cycles;
    let mut r = RtlSystem::new(RtlConfig::default(), &k.image, 1 << 16).unwrap();
    let t = std::time::Instant::now();
    r.run(100_000).unwrap();
    let s = t.elapsed().as_secs_f64();
    assert!(r.halted());
    assert_eq!(r.cycles(), want);
    // The module alone, driven by the model's TinyRISC, on the same run.
    let mut mem = model::sim::Memory::new(1 << 16);
    mem.load(&k.image).unwrap();
    let mut risc = model::sim::TinyRisc::new(k.image.entry);
    let mut rtl = hdl::harness::RtlModule::new(RtlConfig::default()).unwrap();
    let t = std::time::Instant::now();
    while !risc.halted() {
        let pre = rtl.status();
        let issue = risc.begin_cycle(&pre, &mem).unwrap();
        // The TinyRISC has read the memory (fetch, lw): the DMA's access comes next.
        let st = rtl
            .cycle(&issue.cmd, &mut |a, we, v| {
                if we {
                    mem.set(a, v);
                    0
                } else {
                    mem.get(a).unwrap_or(0)
                }
            })
            .unwrap();
        risc.end_cycle(&issue, &st, &mut mem);
    }
    let s2 = t.elapsed().as_secs_f64();
    assert_eq!(rtl.cycles(), want);
    println!(
        "sample kernel, {want} cycles: all-RTL system {:.0} cycles/s, module driven by the \
         model's TinyRISC {:.0} cycles/s",
        want as f64 / s,
        want as f64 / s2
    );
}
