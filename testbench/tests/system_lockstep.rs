//! System lockstep: the model's machine against the all-RTL system (RTL TinyRISC + RTL
//! module), every cycle: the sample kernel, random programs (the fuzz-equiv generators) and
//! bad input (the model's errors, at the same cycle and pc, on the RTL system).

use hdl::system_harness::RtlSystem;
use model::asm::{build_kernel, KernelOptions, Source};
use model::image::MemoryImage;
use model::isa::{Instr, Opc};
use model::sim::testkit::ImageBuilder;
use model::sim::Config;
use proptest::strategy::{Strategy, ValueTree};
use proptest::test_runner::{Config as PtConfig, RngAlgorithm, TestRng, TestRunner};
use testbench::lockstep::{LockstepError, Verdict};
use testbench::system_lockstep::run_system_lockstep;
use testbench::{drive, randprog, wavediff};

fn agree(image: &MemoryImage, cfg: &Config) -> u64 {
    match run_system_lockstep(image, cfg) {
        Ok(Verdict::Agree(r)) => {
            assert!(r.halted(), "{r}");
            r.cycles
        }
        Ok(Verdict::Diverged(d)) => panic!("{d}"),
        Err(e) => panic!("{e}"),
    }
}

fn sample_kernel() -> MemoryImage {
    let src = |n, t| Some(Source::new(n, t));
    build_kernel(
        src("sample.s", include_str!("../../kernels/asm/sample.s")),
        src("sample.ctx", include_str!("../../kernels/asm/sample.ctx")),
        &KernelOptions::default(),
    )
    .unwrap()
    .image
}

fn sample_cfg() -> Config {
    Config {
        mem_words: 1 << 12,
        ..randprog::config()
    }
}

#[test]
fn sample_kernel_on_the_all_rtl_system() {
    let cycles = agree(&sample_kernel(), &sample_cfg());
    assert!(cycles > 100, "{cycles}");
}

/// The model's VCD and the all-RTL system's diff clean on every §6 signal, the TinyRISC's
/// (`morpho.risc.*`) included: no exclusion.
#[test]
fn model_and_system_waves_diff_clean() {
    let d = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("system-waves");
    std::fs::create_dir_all(&d).unwrap();
    let (mp, rp) = (d.join("model.vcd"), d.join("system.vcd"));
    let (image, cfg) = (sample_kernel(), sample_cfg());
    let mut m = model::sim::Machine::with_image(&cfg, &image).unwrap();
    m.open_vcd(&mp).unwrap();
    let r = m.run(cfg.max_cycles).unwrap();
    assert!(r.halted());
    let rcfg = drive::rtl_config(&cfg).unwrap();
    let mut sys = RtlSystem::new(rcfg, &image, cfg.mem_words).unwrap();
    sys.trace_to(&rp).unwrap();
    sys.run(cfg.max_cycles).unwrap();
    sys.finish().unwrap();
    assert_eq!(sys.cycles(), r.cycles);
    let rep = wavediff::diff_files(&mp, &rp, &wavediff::DiffOptions::default()).unwrap();
    let all = 1 + 16 + 1 + 4 + 64 * 25 + 4 + 18 + 2 + 6;
    assert_eq!(
        (rep.compared, rep.equal),
        (all, all),
        "{:?}",
        rep.differences
    );
    assert!(rep.is_clean());
}

#[test]
fn random_programs_on_the_all_rtl_system() {
    let mut seed = [0u8; 32];
    seed[0] = 23;
    let mut runner = TestRunner::new_with_rng(
        PtConfig::default(),
        TestRng::from_seed(RngAlgorithm::ChaCha, &seed),
    );
    let strategy = randprog::focused_program(randprog::Focus::Mixed, 10..40);
    let mut cycles = 0;
    for _ in 0..6 {
        let p = strategy.new_tree(&mut runner).unwrap().current();
        let image = p.image().unwrap();
        cycles += agree(&image, &randprog::config());
    }
    assert!(cycles > 1000, "{cycles}");
}

/// The TinyRISC-focused programs (`Focus::Risc`): ALU chains, branches taken and not,
/// calls, load-use and sw/lw beside the DMA, all on the RTL TinyRISC.
#[test]
fn tinyrisc_programs_on_the_all_rtl_system() {
    let mut seed = [0u8; 32];
    seed[0] = 5;
    let mut runner = TestRunner::new_with_rng(
        PtConfig::default(),
        TestRng::from_seed(RngAlgorithm::ChaCha, &seed),
    );
    let strategy = randprog::focused_program(randprog::Focus::Risc, 20..60);
    let mut sum = model::sim::RiscCounters::default();
    let mut not_taken = 0;
    for _ in 0..8 {
        let p = strategy.new_tree(&mut runner).unwrap().current();
        let image = p.image().unwrap();
        match run_system_lockstep(&image, &randprog::config()) {
            Ok(Verdict::Agree(r)) => {
                assert!(r.halted(), "{r}");
                let c = r.counters.risc;
                let branches = p
                    .instructions()
                    .iter()
                    .filter(|i| matches!(i, Instr::Branch { .. }))
                    .count();
                not_taken += (branches as u64).saturating_sub(c.taken_branches).min(1);
                sum.loads += c.loads;
                sum.stores += c.stores;
                sum.taken_branches += c.taken_branches;
                sum.stalls.load_use += c.stalls.load_use;
                sum.stalls.branch += c.stalls.branch;
                sum.stalls.dma_busy += c.stalls.dma_busy;
            }
            Ok(Verdict::Diverged(d)) => panic!("{d}"),
            Err(e) => panic!("{e}"),
        }
    }
    let s = &sum.stalls;
    assert!(sum.loads > 0 && sum.stores > 0 && s.load_use > 0, "{sum:?}");
    assert!(
        sum.taken_branches > 0 && s.branch > sum.taken_branches,
        "jumps: {sum:?}"
    );
    assert!(not_taken > 0 && s.dma_busy > 0, "{sum:?}");
}

fn error_of(image: &MemoryImage) -> String {
    let cfg = Config {
        max_cycles: 2000,
        ..randprog::config()
    };
    match run_system_lockstep(image, &cfg) {
        Err(LockstepError::Input(e)) => e,
        other => panic!("expected the same error on both engines, got {other:?}"),
    }
}

#[test]
fn bad_input_gives_the_models_errors() {
    // An illegal word after a taken branch.
    let mut p = ImageBuilder::new();
    p.li(1, 7).op(Instr::Branch {
        op: Opc::Beq,
        rs: 0,
        rt: 0,
        off: 0,
    });
    p.word(0x7e00_0001);
    let e = error_of(&p.build());
    assert!(e.contains("invalid instruction word 0x7e000001"), "{e}");
    // Running off the end of memory.
    let mut p = ImageBuilder::at(4090);
    p.li(1, 1);
    let mut img = p.build();
    img.entry = 4090;
    let e = error_of(&img);
    assert!(e.contains("fetch at address 0x1000 outside memory"), "{e}");
    // lw and sw outside memory.
    for op in [Opc::Lw, Opc::Sw] {
        let mut p = ImageBuilder::new();
        p.li(2, 0x7fff_0000);
        p.op(if op == Opc::Lw {
            Instr::Lw {
                rt: 3,
                rs: 2,
                imm: 4,
            }
        } else {
            Instr::Sw {
                rt: 3,
                rs: 2,
                imm: 4,
            }
        });
        let e = error_of(&p.build());
        assert!(e.contains("at address 0x7fff0004 outside memory"), "{e}");
    }
    // A program that never halts reaches the cycle limit on both.
    let mut p = ImageBuilder::new();
    p.op(Instr::J { target: 0 });
    let cfg = Config {
        max_cycles: 500,
        ..randprog::config()
    };
    match run_system_lockstep(&p.build(), &cfg) {
        Ok(Verdict::Agree(r)) => assert_eq!((r.halted(), r.cycles), (false, 500)),
        other => panic!("{other:?}"),
    }
}
