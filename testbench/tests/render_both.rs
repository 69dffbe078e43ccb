//! `morpho render --engine both`: the RTL stops one cycle after the model's halt (a hanging
//! RTL is reported, naming it and the cycles), a model that does not halt is named, a
//! difference in the end state (here the frame buffer) is named with both values, and the
//! end states agree on a real render in chunks. The RTL bugs are hdl's `fault-injection`
//! faults. Cost: about 25 s.

mod cli_common;
use cli_common::*;
use hdl::fault::Fault;
use kernels::engine::{EngineSetup, KernelEngine};
use kernels::{KernelError, RenderOptions};
use testbench::render_rtl::{BothEngine, RtlEngine};

/// The ball at 32×32 on `--engine both` with `fault` armed in the RTL from cycle `at`.
fn both_with_fault(fault: Fault, at: u64) -> KernelError {
    let mut opts = RenderOptions::default();
    opts.front.size = Some((32, 32));
    opts.report.compare = false;
    let mut factory = |s: &EngineSetup| -> Result<Box<dyn KernelEngine>, KernelError> {
        let mut e = BothEngine::<RtlEngine>::new(s, None, None)?;
        e.rtl_mut().driver_mut().rtl_mut().inject(fault, at);
        Ok(Box::new(e))
    };
    let r = kernels::render::render_with(
        "builtin:icosphere:2",
        &opts,
        &mut factory,
        &mut |_, _, _| true,
    );
    match r {
        Ok(_) => panic!("{fault:?} was not caught"),
        Err(e) => e,
    }
}

/// The ball's cycles on the model.
fn model_cycles() -> u64 {
    let r = ok(&[
        "render",
        "builtin:icosphere:2",
        "--size",
        "32x32",
        "--no-compare",
        "--json",
        "-",
    ]);
    let j: serde_json::Value = serde_json::from_str(&r.stdout).unwrap();
    j["kernel"]["cycles"].as_u64().unwrap()
}

#[test]
fn a_hanging_rtl_is_stopped_one_cycle_after_the_model() {
    // The hang: with the FB DMA's strides swapped the RTL never halts.
    let m = model_cycles();
    let e = both_with_fault(Fault::FbDmaStridesSwapped, 0);
    let KernelError::Mismatch(text) = e else {
        panic!("not a mismatch: {e}");
    };
    let want = format!(
        "the RTL did not halt: the model halted after {m} cycles, the RTL was still running \
         after {} (pc 0x",
        m + 1
    );
    assert!(text.starts_with(&want), "{text}");
}

#[test]
fn a_shorter_rtl_run_names_both_cycle_counts() {
    let m = model_cycles();
    let e = both_with_fault(Fault::PredGtAsGe, 0);
    let KernelError::Mismatch(text) = e else {
        panic!("not a mismatch: {e}");
    };
    let prefix = format!("cycle count: model halted after {m} cycles, RTL after ");
    let r: u64 = text
        .strip_prefix(&prefix)
        .and_then(|t| t.parse().ok())
        .unwrap_or_else(|| panic!("{text}"));
    assert!(r < m, "{text}");
}

#[test]
fn a_frame_buffer_difference_is_named_at_the_end_of_the_run() {
    // Both writes of a wfb land in each set: image, Z-buffer and cycles are the model's, only
    // the end state (the frame buffer) tells.
    let m = model_cycles();
    let e = both_with_fault(Fault::FbWriteIgnoresSet, 0);
    let KernelError::Mismatch(text) = e else {
        panic!("not a mismatch: {e}");
    };
    let want = format!("after {m} cycles: frame buffer fb[");
    assert!(text.starts_with(&want), "{text}");
    assert!(
        text.contains("]: model 0x") && text.contains(", RTL 0x"),
        "{text}"
    );
}

#[test]
fn a_model_that_does_not_halt_is_named() {
    let r = morpho(&[
        "render",
        "builtin:triangle",
        "--size",
        "16x16",
        "--engine",
        "both",
        "--max-cycles",
        "50",
    ]);
    assert_eq!(r.code, 1, "{}", r.stderr);
    assert!(
        r.stderr.contains(
            "error: the model did not halt within 50 cycles (raise --max-cycles); the RTL was \
             not run"
        ),
        "{}",
        r.stderr
    );
}

#[test]
fn both_engines_agree_on_the_end_state_in_chunks() {
    let r = ok(&[
        "render",
        "builtin:icosphere:2",
        "--size",
        "32x32",
        "--engine",
        "both",
        "--chunk-batches",
        "2",
        "--no-compare",
    ]);
    assert!(
        r.stdout.contains(
            "the same TinyRISC registers, memory, context memory and frame buffer at the end \
             of every kernel run"
        ),
        "{}",
        r.stdout
    );
}
