//! Any text through the TinyRISC assembler, alone and with a context file (the first NUL
//! byte splits the input into program and contexts), and the listing of what assembles.
#![no_main]

use libfuzzer_sys::fuzz_target;
use model::asm::{assemble_program, build_kernel, listing, KernelOptions, Source};

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let (prog, ctx) = text.split_once('\0').unwrap_or((text, ""));
    if let Ok(p) = assemble_program(prog, "f.s", 0, &[]) {
        let _ = p;
    }
    let opts = KernelOptions::default();
    if let Ok(k) = build_kernel(
        Some(Source::new("f.s", prog)),
        (!ctx.is_empty()).then(|| Source::new("f.ctx", ctx)),
        &opts,
    ) {
        let _ = listing(&k.image, &k.regions());
    }
});
