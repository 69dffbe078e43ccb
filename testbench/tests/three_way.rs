//! The three-way check: one run of the sample kernel on the rust-hdl RTL, its per-cycle
//! inputs replayed into the exported Verilog under Icarus and under Verilator (`-fno-gate`),
//! and each simulator's VCD diffed against rust-hdl's own on the architectural signals
//! (every cell's registers and flags, the DMA and Z-buffer registers, the module's ports).
//! And the whole system (TinyRISC + module): the sample on rust-hdl's `RtlSystem`, the
//! memory's answers replayed into the exported system under Icarus and Verilator, every
//! port compared every cycle (`hdl::system_export::replay_system`, what `export-verilog
//! --check` runs). Needs iverilog/vvp and verilator (scripts/install-tools.sh).

use std::path::Path;
use testbench::threeway;
use testbench::wavediff::{self, DiffOptions, Glob};

const CYCLES: u64 = 700;

/// The architectural signals (each must be in both dumps), or every signal under `uut`
/// declared in both.
fn options(map: (&str, &str), everything: bool) -> DiffOptions {
    let globs: Vec<&str> = if everything {
        vec!["uut.*"]
    } else {
        threeway::ARCHITECTURAL.to_vec()
    };
    DiffOptions {
        maps: vec![(map.0.into(), map.1.into())],
        signals: globs.iter().map(|g| Glob::new(g).unwrap()).collect(),
        exclude: if everything {
            vec![]
        } else {
            threeway::ENUM_VALUED
                .iter()
                .map(|g| Glob::new(g).unwrap())
                .collect()
        },
        common_only: everything,
        ..Default::default()
    }
}

/// Diffs `sim` against rust-hdl's dump on the architectural signals and on everything
/// common; returns the number of common signals.
fn check(sim: &wavediff::Wave, hdl: &wavediff::Wave, map: (&str, &str), who: &str) -> usize {
    let r = wavediff::diff(sim, hdl, &options(map, false)).unwrap();
    eprintln!(
        "{who} vs rust-hdl, architectural: {}",
        r.to_string().lines().last().unwrap()
    );
    assert!(r.is_clean(), "{who} vs rust-hdl:\n{r}");
    // 64 cells x 25 registers, DMA, Z-buffer, ports.
    assert!(r.compared > 64 * 25 + 30, "{r}");
    let r = wavediff::diff(sim, hdl, &options(map, true)).unwrap();
    eprintln!(
        "{who} vs rust-hdl, all common: {}",
        r.to_string().lines().last().unwrap()
    );
    assert!(r.is_clean(), "{who} vs rust-hdl:\n{r}");
    r.compared
}

#[test]
fn rust_hdl_icarus_and_verilator_agree_on_the_sample() {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("three-way");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let src = std::fs::read_to_string("../kernels/asm/sample.s").unwrap();
    let ctx = std::fs::read_to_string("../kernels/asm/sample.ctx").unwrap();
    let image = model::asm::assemble_kernel(
        &src,
        "sample.s",
        Some(model::asm::Source::new("sample.ctx", &ctx)),
    )
    .unwrap();
    let cfg = hdl::RtlConfig {
        zbuf_width: 16,
        zbuf_height: 8,
        fb_depth: 128,
        ..Default::default()
    };
    let hdl_vcd = dir.join("rust-hdl.vcd");
    let rec = threeway::record_stimulus(&image, cfg, 1 << 16, CYCLES, Some(&hdl_vcd)).unwrap();
    eprintln!("rust-hdl: {} cycles in {:?}", rec.cycles, rec.wall);
    let hdl_wave = wavediff::read_vcd_file(&hdl_vcd).unwrap();

    let tb = threeway::testbench(true);
    let icarus_dir = dir.join("icarus");
    let verilog = threeway::write_testbench(&icarus_dir, &cfg, &tb, &rec.vectors).unwrap();
    let ic = threeway::run_icarus(&verilog, &tb, &rec.vectors, &icarus_dir)
        .unwrap_or_else(|e| panic!("Icarus: {e}"));
    eprintln!("icarus: build {:?}, run {:?}", ic.build_time, ic.run_time);
    let ic_wave = wavediff::read_vcd_file(ic.vcd.as_ref().unwrap()).unwrap();
    let n_icarus = check(&ic_wave, &hdl_wave, threeway::ICARUS_MAP, "Icarus");

    let ver_dir = dir.join("verilator");
    std::fs::create_dir_all(&ver_dir).unwrap();
    let vr = threeway::run_verilator(
        &verilog,
        &tb,
        &rec.vectors,
        &ver_dir,
        &threeway::VERILATOR_QUICK_BUILD,
    )
    .unwrap_or_else(|e| panic!("Verilator: {e}"));
    eprintln!(
        "verilator: build {:?}, run {:?}",
        vr.build_time, vr.run_time
    );
    let vr_wave = wavediff::read_vcd_file(vr.vcd.as_ref().unwrap()).unwrap();
    let n_verilator = check(&vr_wave, &hdl_wave, threeway::VERILATOR_MAP, "Verilator");
    eprintln!("common signals: Icarus {n_icarus}, Verilator {n_verilator}");
    assert_eq!(ic.outputs, vr.outputs);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn rust_hdl_icarus_and_verilator_agree_on_the_whole_system() {
    use hdl::system_export::{export_system_verilog, replay_system, sample_image, Simulator};
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("three-way-system");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let cfg = hdl::RtlConfig {
        zbuf_width: 8,
        zbuf_height: 8,
        fb_depth: 64,
        ..Default::default()
    };
    let verilog = dir.join("system.v");
    std::fs::write(&verilog, export_system_verilog(&cfg).unwrap()).unwrap();
    let image = sample_image().unwrap();
    let quick: &'static [&'static str] = &threeway::VERILATOR_QUICK_BUILD;
    let mut cycles = vec![];
    for (name, sim) in [
        ("icarus", Simulator::Icarus),
        ("verilator", Simulator::Verilator(quick)),
    ] {
        let d = dir.join(name);
        std::fs::create_dir_all(&d).unwrap();
        let r = replay_system(&verilog, &cfg, &image, 1 << 12, 100_000, sim, &d)
            .unwrap_or_else(|e| panic!("{name}: {e}"));
        eprintln!(
            "{name}: {} cycles, build {:?}, run {:?}",
            r.cycles, r.build_time, r.run_time
        );
        cycles.push(r.cycles);
    }
    assert_eq!(cycles[0], cycles[1]);
    assert!(cycles[0] > 100, "the sample runs {} cycles", cycles[0]);
    let _ = std::fs::remove_dir_all(&dir);
}

/// Regression: rust-hdl's dump used 10 ps per cycle (the Verilog testbench runs 10 ns) and
/// ended with the clock high, while the simulators' dumps end after the last falling edge.
#[test]
fn rust_hdl_dump_has_the_testbench_timing() {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("three-way-timing");
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("dump.vcd");
    let cfg = hdl::RtlConfig {
        zbuf_width: 8,
        zbuf_height: 8,
        fb_depth: 64,
        ..Default::default()
    };
    let mut rtl = hdl::harness::RtlModule::new(cfg).unwrap();
    rtl.dump_to(&path).unwrap();
    for _ in 0..3 {
        rtl.idle(&mut |_, _, _| 0).unwrap();
    }
    rtl.finish().unwrap();
    let w = wavediff::read_vcd_file(&path).unwrap();
    assert_eq!(w.timescale_fs, Some(1_000));
    assert_eq!(w.end_fs, 30_000_000, "3 cycles of 10 ns");
    let clock: Vec<(u64, u128)> = w
        .trace("uut.clock")
        .unwrap()
        .iter()
        .map(|(t, v)| match v {
            wavediff::Val::Bits(b) => (*t, *b),
            v => panic!("{v:?}"),
        })
        .collect();
    let ns = 1_000_000;
    assert_eq!(
        clock,
        vec![
            (0, 0),
            (5 * ns, 1),
            (10 * ns, 0),
            (15 * ns, 1),
            (20 * ns, 0),
            (25 * ns, 1),
            (30 * ns, 0)
        ]
    );
}

/// The module's stimulus is 129 bits a cycle: `eda::Testbench` packs inputs of any total
/// width (each ≤ 128 bits), MSB first.
#[test]
fn stimulus_lines_are_wider_than_128_bits() {
    let tb = threeway::testbench(false);
    let hex = tb
        .stimulus_hex(&[
            vec![1, 0x8000_0001, 0xdead_beef, 2, 0xffff_ffff],
            vec![0, 0, 0, 0, 5],
            vec![0; 5],
        ])
        .unwrap();
    assert_eq!(
        hex, "180000001deadbeef00000002ffffffff\n5\n0\n",
        "valid + instr + rs + rt + mem_rdata"
    );
    assert!(
        tb.stimulus_hex(&[vec![2, 0, 0, 0, 0]]).is_err(),
        "2 in 1 bit"
    );
    assert!(tb.stimulus_hex(&[vec![0, 0]]).is_err(), "too few values");
}
