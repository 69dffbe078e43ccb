//! Test-only design bugs (feature `fault-injection`): one realistic one-line bug per kind,
//! in the block it names, armed per [`crate::harness::RtlModule`] or
//! [`crate::system_harness::RtlSystem`] from a cycle on (`inject`) to check that lockstep
//! catches it.
//!
//! Each block applies its armed faults on the Rust side right after its `#[hdl_gen]` logic,
//! by rewriting what the buggy line would have driven (a flip-flop input, a RAM port, a
//! decoder input); the logic itself, and so the exported Verilog, is always the correct one.

/// A simulated one-line bug.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Fault {
    /// ZBuffer: the port-0 depth test `z > stored` written `z >= stored`.
    ZCompareGe,
    /// ZBuffer: the forwarding register of the last port-1 write is never enabled.
    ZForwardPort1Dropped,
    /// ZBuffer: `zclr` stops one row (two entries) short of the end.
    ZclrShort,
    /// FrameBuffer: the DMA's sub-bank index uses the set and bank strides swapped.
    FbDmaStridesSwapped,
    /// FrameBuffer: the wfb write enable ignores the set (both sets' bank written).
    FbWriteIgnoresSet,
    /// Dma: `ldfb` busy for 2n - 1 cycles instead of 2n.
    LdfbCountShort,
    /// Dma: `stfb` advances the memory address by 2 per word.
    StfbAddrStep2,
    /// RcCell: predicate GT evaluated as GE.
    PredGtAsGe,
    /// RcCell: mux B's North and South inputs swapped.
    MuxBNorthSouth,
    /// RcCell: the N flag of an ALU result taken from bit 15 instead of bit 31.
    FlagNFromBit15,
    /// RcCell: PTARG compares only 3 of the 4 tag bits.
    WakeTagThreeBits,
    /// ContextMemory: the read address is the context index + 1.
    CmReadCtxPlusOne,
    /// TinyRisc: the `beq` condition `a == b` written `a != b`.
    BeqInverted,
    /// TinyRisc: the load-use register is never set after a `lw` (no load-use stall).
    LoadUseDropped,
    /// TinyRisc: the register file's write loop starts at r0 (a write to r0 is kept).
    R0Written,
}

impl Fault {
    /// The faults of the reconfigurable module (armed on [`crate::harness::RtlModule`] or
    /// the module inside [`crate::system_harness::RtlSystem`]).
    pub const ALL: [Fault; 12] = [
        Fault::ZCompareGe,
        Fault::ZForwardPort1Dropped,
        Fault::ZclrShort,
        Fault::FbDmaStridesSwapped,
        Fault::FbWriteIgnoresSet,
        Fault::LdfbCountShort,
        Fault::StfbAddrStep2,
        Fault::PredGtAsGe,
        Fault::MuxBNorthSouth,
        Fault::FlagNFromBit15,
        Fault::WakeTagThreeBits,
        Fault::CmReadCtxPlusOne,
    ];

    /// The TinyRISC's faults (armed on [`crate::system_harness::RtlSystem`] only: the
    /// module alone has no TinyRISC).
    pub const RISC: [Fault; 3] = [Fault::BeqInverted, Fault::LoadUseDropped, Fault::R0Written];

    /// The RTL block (its docs/architecture.md name) the bug is in.
    pub fn block(self) -> &'static str {
        match self {
            Fault::ZCompareGe | Fault::ZForwardPort1Dropped | Fault::ZclrShort => "ZBuffer",
            Fault::FbDmaStridesSwapped | Fault::FbWriteIgnoresSet => "FrameBuffer",
            Fault::LdfbCountShort | Fault::StfbAddrStep2 => "Dma",
            Fault::PredGtAsGe
            | Fault::MuxBNorthSouth
            | Fault::FlagNFromBit15
            | Fault::WakeTagThreeBits => "RcCell",
            Fault::CmReadCtxPlusOne => "ContextMemory",
            Fault::BeqInverted | Fault::LoadUseDropped | Fault::R0Written => "TinyRisc",
        }
    }

    /// The bug as a reader of the source would see it.
    pub fn description(self) -> &'static str {
        match self {
            Fault::ZCompareGe => "port-0 depth compare `>` -> `>=`",
            Fault::ZForwardPort1Dropped => "forwarding of the last port-1 write dropped",
            Fault::ZclrShort => "zclr extent one row (2 entries) short",
            Fault::FbDmaStridesSwapped => "DMA sub-bank index: set/bank strides swapped",
            Fault::FbWriteIgnoresSet => "wfb write enable ignores the set",
            Fault::LdfbCountShort => "ldfb busy count 2n -> 2n-1",
            Fault::StfbAddrStep2 => "stfb memory address increment 1 -> 2",
            Fault::PredGtAsGe => "predicate GT evaluated as GE",
            Fault::MuxBNorthSouth => "mux B North <-> South",
            Fault::FlagNFromBit15 => "N flag from bit 15 instead of 31",
            Fault::WakeTagThreeBits => "PTARG tag compare on 3 of 4 bits",
            Fault::CmReadCtxPlusOne => "context-memory read address + 1",
            Fault::BeqInverted => "beq condition `==` -> `!=`",
            Fault::LoadUseDropped => "load-use register never set (no load-use stall)",
            Fault::R0Written => "register write to r0 not suppressed",
        }
    }
}

impl std::fmt::Display for Fault {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{:?}", self)
    }
}

/// The faults armed in one block instance.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct FaultSet(u16);

impl FaultSet {
    pub fn has(self, f: Fault) -> bool {
        self.0 & (1 << f as u16) != 0
    }
    pub fn insert(&mut self, f: Fault) {
        self.0 |= 1 << f as u16;
    }
    pub fn is_empty(self) -> bool {
        self.0 == 0
    }
}
