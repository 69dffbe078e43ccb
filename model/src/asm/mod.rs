//! Assemblers and disassemblers for contexts and TinyRISC programs (see docs/isa.md).
