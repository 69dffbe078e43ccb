//! The Verilator harness against the rust-hdl system harness, port by port: the first
//! kernel run of the ball at 32×32 on both, every cycle's memory answers and output ports
//! compared (the harness's trace against `RtlSystem::record_ports`); the first differing
//! cycle names the port.

use kernels::engine::{EngineSetup, KernelEngine};
use kernels::{KernelError, RenderOptions};
use std::cell::RefCell;
use std::rc::Rc;
use testbench::verilator_engine::{build, flags, SimEnd, VerilatorSim};

type Slot = Rc<RefCell<Option<(EngineSetup, Vec<u32>)>>>;

struct Capture(Slot, EngineSetup);

impl KernelEngine for Capture {
    fn run_chunk(
        &mut self,
        data: &[u32],
        _: &mut kernels::engine::Poll,
    ) -> Result<u64, KernelError> {
        let s = &self.1;
        let copy = EngineSetup {
            cfg: s.cfg,
            kernel: s.kernel.clone(),
            vcd: None,
            profile: false,
        };
        *self.0.borrow_mut() = Some((copy, data.to_vec()));
        Err(KernelError::Interrupted(0))
    }
    fn finish(&mut self) -> Result<kernels::engine::EngineOutput, KernelError> {
        Err(KernelError::Interrupted(0))
    }
}

#[test]
fn first_ball_run_has_the_rust_hdl_ports_every_cycle() {
    let cell: Slot = Rc::new(RefCell::new(None));
    let mut opts = RenderOptions::default();
    opts.front.size = Some((32, 32));
    opts.report.compare = false;
    let mut factory = |s: &EngineSetup| -> Result<Box<dyn KernelEngine>, KernelError> {
        let copy = EngineSetup {
            cfg: s.cfg,
            kernel: s.kernel.clone(),
            vcd: None,
            profile: false,
        };
        Ok(Box::new(Capture(cell.clone(), copy)))
    };
    let _ = kernels::render::render_with(
        "builtin:icosphere:2",
        &opts,
        &mut factory,
        &mut |_, _, _| true,
    );
    let (setup, data) = cell.borrow_mut().take().expect("a chunk");
    let mut image = setup.kernel.image.clone();
    image.segments.push(model::image::Segment {
        addr: setup.kernel.data_base,
        words: data,
    });
    let cfg = setup.cfg;
    let rcfg = testbench::drive::rtl_config(&cfg).unwrap();
    let max = std::env::var("PORTS_CYCLES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(30_000u64);
    // rust-hdl
    let mut sys = hdl::system_harness::RtlSystem::new(rcfg, &image, cfg.mem_words).unwrap();
    sys.record_ports();
    sys.run(max).unwrap();
    let ports = sys.take_ports();
    // Verilator
    let b = build(&rcfg, &flags()).unwrap_or_else(|e| panic!("{e}"));
    let mut v = VerilatorSim::start(&b, &image, cfg.mem_words).unwrap();
    let dir = std::env::temp_dir().join(format!("morpho-ports-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let trace = dir.join("trace.txt");
    v.trace_to(&trace).unwrap();
    let end = v.run(max).unwrap();
    drop(v);
    let text = std::fs::read_to_string(&trace).unwrap();
    let names = [
        "imem_rdata",
        "dmem_rdata",
        "mem_rdata",
        "imem_addr",
        "dmem_addr",
        "dmem_re",
        "dmem_we",
        "dmem_wdata",
        "mem_addr",
        "mem_re",
        "mem_we",
        "mem_wdata",
        "halted",
        "trap",
    ];
    for (c, (line, (ins, outs))) in text.lines().zip(&ports).enumerate() {
        let got: Vec<u128> = line
            .split(' ')
            .filter(|w| *w != "in" && *w != "out")
            .skip(1)
            .map(|w| u128::from_str_radix(w, 16).unwrap())
            .collect();
        let want: Vec<u128> = ins.iter().chain(outs).copied().collect();
        if got != want {
            let diff: Vec<String> = names
                .iter()
                .zip(got.iter().zip(&want))
                .filter(|(_, (g, w))| g != w)
                .map(|(n, (g, w))| format!("{n}: Verilator {g:#x}, rust-hdl {w:#x}"))
                .collect();
            panic!("cycle {c} (pc {:#x}): {}", want[3], diff.join(", "));
        }
    }
    assert_eq!(text.lines().count(), ports.len(), "cycles traced ({end:?})");
    assert!(sys.halted(), "rust-hdl halts within {max} cycles");
    assert_eq!(end, SimEnd::Halted(sys.cycles()));
    let _ = std::fs::remove_dir_all(&dir);
}
