//! Assemblers and disassemblers for contexts and TinyRISC programs (see docs/isa.md).
//!
//! - [`context`]: `set CTX,LINE TEXT;` files → two context-major block images, and back.
//! - [`risc`]: TinyRISC source → memory segments; [`parse_instr`] for one instruction.
//! - [`kernel`]: program + contexts → one [`MemoryImage`](crate::image::MemoryImage), with the
//!   context layout symbols predefined and overlap checks.
//! - [`disasm`]: a memory image → a listing that assembles back to the same image.
//!
//! Errors are values ([`AsmError`]), each diagnostic located `file:line:col`; no input
//! makes these functions panic.
pub mod context;
pub mod disasm;
pub mod error;
pub mod kernel;
mod lex;
pub mod risc;

pub use context::{
    assemble_contexts, context_line, disassemble_contexts, parse_context, ContextImages,
    ContextLayout, CtxDef, DEFAULT_CTX_BASE,
};
pub use disasm::{disassemble_word, listing, CtxRegion};
pub use error::{AsmError, Diagnostic};
pub use kernel::{assemble_kernel, build_kernel, Kernel, KernelOptions, Source};
pub use risc::{assemble_program, parse_instr, Program, Symbol};
