//! MorphoSys behavioural model. It owns the ISA (`isa`), the assemblers (`asm`), memory
//! images (`image`) and the cycle-level machine (`sim`), and is the executable spec
//! (docs/architecture.md, docs/isa.md).
pub mod arch;
pub mod asm;
pub mod image;
pub mod isa;
pub mod sim;
