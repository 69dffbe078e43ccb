//! Architectural state shared by the model and the RTL harness: lockstep compares these
//! structures cycle by cycle (docs/architecture.md §5), so both engines produce them.

/// One RC cell at the start of a cycle.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Hash)]
pub struct CellState {
    pub regs: [u16; 16],
    pub out: u32,
    pub z: bool,
    pub n: bool,
    pub awake: bool,
    pub tag: u8,
    /// Context register: the context this cell executes in the current cycle.
    pub ctx: u32,
    pub fba: u16,
    pub fbb: u16,
    /// Direction of the broadcast that delivered `ctx`: false = row, true = column.
    pub dir: bool,
}

impl CellState {
    pub fn reset() -> Self {
        CellState {
            awake: true,
            ..Default::default()
        }
    }
}

/// Kind of DMA transfer.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Hash)]
pub enum DmaKind {
    #[default]
    Ldctx = 0,
    Ldfb = 1,
    Stfb = 2,
}

/// DMA controller state at the start of a cycle.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Hash)]
pub struct DmaState {
    pub busy: bool,
    /// Meaningful while busy.
    pub kind: DmaKind,
    /// FB set of an ldfb/stfb (0 otherwise).
    pub fb_set: u8,
    /// Busy cycles left, counting the current one (0 when idle).
    pub remaining: u32,
}

/// One command-bus beat from TinyRISC (docs/architecture.md §4.1).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Hash)]
pub struct Command {
    pub valid: bool,
    pub instr: u32,
    pub rs: u32,
    pub rt: u32,
}

/// The module's status outputs in a cycle.
// Aligned so that the per-cycle copy into `Module::last_status` moves whole words (with
// byte alignment it stalled on store forwarding after the fields were built one by one).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Hash)]
#[repr(align(8))]
pub struct Status {
    pub dma_busy: bool,
    pub dma_set: u8,
    pub dma_is_fb: bool,
    pub array_busy: bool,
    pub zclr_busy: bool,
    pub rd_data: u32,
    /// DMA external-memory port (architecture.md §4.1): address, write enable and write data
    /// of this cycle's access; all 0 when the DMA makes no access.
    pub mem_addr: u32,
    pub mem_we: bool,
    pub mem_wdata: u32,
}

/// A Z-buffer request on one port (latched for commit).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Hash)]
pub struct ZRequest {
    pub x: u16,
    pub y: u16,
    pub z: u16,
    pub colour: u32,
}

/// A Z-buffer write committed at the end of a cycle.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Hash)]
pub struct ZWrite {
    pub addr: u32,
    pub depth: u16,
    pub colour: u32,
}

/// What the Z-buffer does in one cycle: the requests latched for commit and the writes made.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Hash)]
pub struct ZCycle {
    pub req: [Option<ZRequest>; 2],
    pub writes: [Option<ZWrite>; 2],
}

/// A TinyRISC stall that lasts, unchanged, for as long as one module condition holds, with
/// nothing else going on (docs/architecture.md §4.1): what lets [`crate::sim::Machine::run`]
/// run such stretches in one go ([`crate::sim::module::Module::run_idle`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Hold {
    /// `zclr` waits for the Z clear to finish.
    Zclr,
    /// `ldctx`/`ldfb`/`stfb`/`dwait` wait for the DMA.
    Dma,
    /// An FB broadcast or write to this set waits for the DMA transfer into it.
    Fb(u8),
    /// `halt` waits for the DMA.
    Halt,
}

impl Hold {
    /// Whether the stall goes on in a cycle whose start-of-cycle status is `s`.
    #[inline]
    pub fn holds(self, s: &Status) -> bool {
        match self {
            Hold::Zclr => s.zclr_busy,
            Hold::Dma | Hold::Halt => s.dma_busy,
            Hold::Fb(set) => s.dma_busy && s.dma_is_fb && s.dma_set == set,
        }
    }
}
