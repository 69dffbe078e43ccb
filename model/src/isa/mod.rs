//! The one definition of the machine's instruction sets: RC context words and TinyRISC
//! instructions. The assembler, the model and the RTL decoders all read these.
pub mod context;
pub mod field;
pub mod risc;

pub use context::{Cond, Context, ContextError, OperandB, RcOp, Shift, SrcA, SrcB};
pub use field::Field;
pub use risc::{Dist, FbRef, Instr, InstrError, Lines, Mop, Opc, RowCol};
