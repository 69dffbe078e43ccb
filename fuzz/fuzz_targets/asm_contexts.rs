//! Any text through the context assembler; what assembles must disassemble and assemble
//! back to the same images.
#![no_main]

use libfuzzer_sys::fuzz_target;
use model::asm::{assemble_contexts, disassemble_contexts};

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Ok(images) = assemble_contexts(text, "f.ctx") {
        let back = disassemble_contexts(&images.row, &images.col);
        let again = assemble_contexts(&back, "back.ctx")
            .unwrap_or_else(|e| panic!("disassembly does not assemble:\n{back}\n{e}"));
        assert_eq!(
            (&again.row, &again.col),
            (&images.row, &images.col),
            "disassembly assembles to other images:\n{back}"
        );
    }
});
