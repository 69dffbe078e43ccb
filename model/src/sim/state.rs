//! The architectural state of docs/architecture.md §5/§6, described once: the types both
//! engines produce and, beside each, its table of signals (§6 name, width, value). The VCD
//! writer ([`super::wave`]), lockstep's comparison and divergence report and the testbench's
//! port lists iterate these tables, so a new signal is one field and one row here
//! (docs/verification.md, "Adding a signal").

use super::TinyRisc;

/// One signal of a state type `S`: its §6 name, its width in bits and its value in `S`.
pub struct Signal<S> {
    pub name: &'static str,
    pub width: u32,
    pub get: fn(&S) -> u64,
}

impl<S> Clone for Signal<S> {
    fn clone(&self) -> Self {
        *self
    }
}
impl<S> Copy for Signal<S> {}

impl<S> Signal<S> {
    #[inline]
    pub fn value(&self, s: &S) -> u64 {
        (self.get)(s)
    }
}

/// The first signal of `table` whose values in `a` and `b` differ: (name, `a`'s, `b`'s).
pub fn first_diff<S>(table: &[Signal<S>], a: &S, b: &S) -> Option<(&'static str, u64, u64)> {
    table
        .iter()
        .map(|s| (s.name, s.value(a), s.value(b)))
        .find(|(_, x, y)| x != y)
}

/// `table` split after its signal `last` (at compile time: a table without `last` fails
/// the build).
const fn split_after<S>(table: &'static [Signal<S>], last: &str) -> SplitTable<S> {
    let mut i = 0;
    while !same(table[i].name, last) {
        i += 1;
    }
    table.split_at(i + 1)
}

/// Two parts of a table ([`split_after`]).
type SplitTable<S> = (&'static [Signal<S>], &'static [Signal<S>]);

const fn same(a: &str, b: &str) -> bool {
    let (a, b) = (a.as_bytes(), b.as_bytes());
    let mut i = 0;
    while i < a.len() && i < b.len() && a[i] == b[i] {
        i += 1;
    }
    i == a.len() && i == b.len()
}

/// A table of [`Signal`]s: `"name": width = |s| value;` for one signal and
/// `"r"[0 1 … 15]: width = |s, k| value;` for an indexed family (`r0` … `r15`).
macro_rules! signals {
    (@rows [$($row:expr,)*]) => { &[$($row,)*] };
    (@rows [$($row:expr,)*]
        $stem:literal [$($k:literal)*]: $w:literal = |$s:ident, $i:ident| $get:expr; $($rest:tt)*
    ) => {
        signals!(@rows [$($row,)* $(Signal {
            name: concat!($stem, $k),
            width: $w,
            get: |$s| {
                let $i: usize = $k;
                $get
            },
        },)*] $($rest)*)
    };
    (@rows [$($row:expr,)*] $name:literal: $w:literal = |$s:ident| $get:expr; $($rest:tt)*) => {
        signals!(@rows [$($row,)* Signal { name: $name, width: $w, get: |$s| $get },] $($rest)*)
    };
    ($($t:tt)*) => { signals!(@rows [] $($t)*) };
}

/// `morpho.cycle`: the cycle count.
pub const CYCLE: &[Signal<u64>] = signals!["cycle": 32 = |c| *c;];

/// `morpho.risc`, the TinyRISC's state (model only: the RTL has no TinyRISC yet).
pub const RISC: &[Signal<TinyRisc>] = signals![
    "pc": 32 = |r| r.pc as u64;
    "r"[1 2 3 4 5 6 7 8 9 10 11 12 13 14 15]: 32 = |r, k| r.reg(k as u8) as u64;
];

/// `morpho.risc.stall`, per cycle: no instruction issues (a stall, a bubble or a later
/// cycle of a multi-cycle op).
pub const STALL: &[Signal<bool>] = signals!["stall": 1 = |s| *s as u64;];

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
    /// `ztie` (architecture.md §7): the order key register, loaded from FBB by `ZSTOR rb #0`
    /// and sent with every Z request; 0 on a machine without the extension.
    pub key: u16,
}

impl CellState {
    pub fn reset() -> Self {
        CellState {
            awake: true,
            ..Default::default()
        }
    }
}

/// `morpho.array.rc_R_C`: one cell.
pub const CELL: &[Signal<CellState>] = signals![
    "r"[0 1 2 3 4 5 6 7 8 9 10 11 12 13 14 15]: 16 = |c, k| c.regs[k] as u64;
    "out": 32 = |c| c.out as u64;
    "z": 1 = |c| c.z as u64;
    "n": 1 = |c| c.n as u64;
    "awake": 1 = |c| c.awake as u64;
    "tag": 4 = |c| c.tag as u64;
    "ctx": 32 = |c| c.ctx as u64;
    "fba": 16 = |c| c.fba as u64;
    "fbb": 16 = |c| c.fbb as u64;
    "dir": 1 = |c| c.dir as u64;
];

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

/// `morpho.dma` (`kind`: 0 ldctx, 1 ldfb, 2 stfb).
pub const DMA: &[Signal<DmaState>] = signals![
    "busy": 1 = |d| d.busy as u64;
    "kind": 2 = |d| d.kind as u64;
    "fb_set": 1 = |d| d.fb_set as u64;
    "remaining": 32 = |d| d.remaining as u64;
];

/// One command-bus beat from TinyRISC (docs/architecture.md §4.1).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Hash)]
pub struct Command {
    pub valid: bool,
    pub instr: u32,
    pub rs: u32,
    pub rt: u32,
}

/// `morpho.cmd`, per cycle.
pub const COMMAND: &[Signal<Command>] = signals![
    "valid": 1 = |c| c.valid as u64;
    "instr": 32 = |c| c.instr as u64;
    "rs": 32 = |c| c.rs as u64;
    "rt": 32 = |c| c.rt as u64;
];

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

/// The module's outputs (§4.1) by their port names, per cycle, in this order: the
/// registered outputs up to `zclr_busy` ([`REGISTERED_OUTPUTS`]), `rd_data`, then the
/// DMA's memory port ([`MEMORY_PORT`], address first). Lockstep compares them all.
pub const STATUS: &[Signal<Status>] = signals![
    "dma_busy": 1 = |s| s.dma_busy as u64;
    "dma_set": 1 = |s| s.dma_set as u64;
    "dma_is_fb": 1 = |s| s.dma_is_fb as u64;
    "array_busy": 1 = |s| s.array_busy as u64;
    "zclr_busy": 1 = |s| s.zclr_busy as u64;
    "rd_data": 32 = |s| s.rd_data as u64;
    "mem_addr": 32 = |s| s.mem_addr as u64;
    "mem_we": 1 = |s| s.mem_we as u64;
    "mem_wdata": 32 = |s| s.mem_wdata as u64;
];
/// The registered outputs: what the stall rules read at the start of a cycle.
pub const REGISTERED_OUTPUTS: &[Signal<Status>] = split_after(STATUS, "zclr_busy").0;
/// `morpho.status` in the VCD: the registered outputs and `rd_data`.
pub const STATUS_OUTPUTS: &[Signal<Status>] = split_after(STATUS, "rd_data").0;
/// The DMA's external-memory port (not in the VCD: the memory is not dumped).
pub const MEMORY_PORT: &[Signal<Status>] = split_after(STATUS, "rd_data").1;

/// A Z-buffer request on one port (latched for commit).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Hash)]
pub struct ZRequest {
    pub x: u16,
    pub y: u16,
    pub z: u16,
    pub colour: u32,
    /// `ztie` (architecture.md §7): the requesting cell's FB bus B latch, the fragment's
    /// submission-order key (a depth tie goes to the smaller key); 0 on a machine without it.
    pub key: u16,
}

/// A Z-buffer write committed at the end of a cycle.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Hash)]
pub struct ZWrite {
    pub addr: u32,
    pub depth: u16,
    pub colour: u32,
    /// The order key stored with the pixel (`ztie`; 0 without it).
    pub key: u16,
}

/// What the Z-buffer does in one cycle: the requests latched for commit and the writes made.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Hash)]
pub struct ZCycle {
    pub req: [Option<ZRequest>; 2],
    pub writes: [Option<ZWrite>; 2],
}

fn req(z: &ZCycle, p: usize) -> ZRequest {
    z.req[p].unwrap_or_default()
}
fn write(z: &ZCycle, p: usize) -> ZWrite {
    z.writes[p].unwrap_or_default()
}

/// `morpho.zbuf`, in §6 order: the requests latched for commit ([`ZREQ`], state at the
/// start of a cycle), then the writes committed at its end ([`ZWRITE`], per cycle). A
/// field of a port without a request or write is 0.
pub const ZCYCLE: &[Signal<ZCycle>] = signals![
    "req0_valid": 1 = |z| z.req[0].is_some() as u64;
    "req1_valid": 1 = |z| z.req[1].is_some() as u64;
    "req0_x": 16 = |z| req(z, 0).x as u64;
    "req0_y": 16 = |z| req(z, 0).y as u64;
    "req0_z": 16 = |z| req(z, 0).z as u64;
    "req0_colour": 24 = |z| req(z, 0).colour as u64;
    "req1_x": 16 = |z| req(z, 1).x as u64;
    "req1_y": 16 = |z| req(z, 1).y as u64;
    "req1_z": 16 = |z| req(z, 1).z as u64;
    "req1_colour": 24 = |z| req(z, 1).colour as u64;
    "w0_en": 1 = |z| z.writes[0].is_some() as u64;
    "w1_en": 1 = |z| z.writes[1].is_some() as u64;
    "w0_addr": 32 = |z| write(z, 0).addr as u64;
    "w1_addr": 32 = |z| write(z, 1).addr as u64;
    "w0_depth": 16 = |z| write(z, 0).depth as u64;
    "w1_depth": 16 = |z| write(z, 1).depth as u64;
    "w0_colour": 24 = |z| write(z, 0).colour as u64;
    "w1_colour": 24 = |z| write(z, 1).colour as u64;
];
/// The latched requests (`req*`).
pub const ZREQ: &[Signal<ZCycle>] = split_after(ZCYCLE, "req1_colour").0;
/// The committed writes (`w*`).
pub const ZWRITE: &[Signal<ZCycle>] = split_after(ZCYCLE, "req1_colour").1;

/// The Z-buffer's clear registers at the start of a cycle (architecture.md §4.7): the
/// `fastclear` epoch (0 on the base machine) and the colour of the last `zclr`, what an
/// entry of an older epoch reads as.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Hash)]
pub struct ZState {
    pub epoch: u8,
    pub clear_colour: u32,
}

/// `morpho.zbuf`, after [`ZCYCLE`]: the clear registers (state at the start of a cycle).
pub const ZSTATE: &[Signal<ZState>] = signals![
    "epoch": 4 = |z| z.epoch as u64;
    "clear_colour": 24 = |z| z.clear_colour as u64;
];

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

#[cfg(test)]
mod tests {
    use super::*;

    fn check<S>(table: &[Signal<S>]) {
        for (k, s) in table.iter().enumerate() {
            assert!((1..=64).contains(&s.width), "{}", s.name);
            assert!(table[..k].iter().all(|t| t.name != s.name), "{}", s.name);
        }
    }

    #[test]
    fn tables_have_distinct_names_and_split_where_the_users_expect() {
        check(CYCLE);
        check(RISC);
        check(STALL);
        check(COMMAND);
        check(CELL);
        check(DMA);
        check(ZCYCLE);
        check(ZSTATE);
        assert!(ZSTATE
            .iter()
            .all(|s| ZCYCLE.iter().all(|t| t.name != s.name)));
        check(STATUS);
        assert_eq!(CELL[15].name, "r15");
        assert_eq!(RISC[1].name, "r1");
        let names = |t: &[Signal<Status>]| t.iter().map(|s| s.name).collect::<Vec<_>>();
        assert_eq!(names(REGISTERED_OUTPUTS).last(), Some(&"zclr_busy"));
        assert_eq!(names(STATUS_OUTPUTS).last(), Some(&"rd_data"));
        // threeway::OUTPUTS puts `mem_re` after the memory port's address.
        assert_eq!(names(MEMORY_PORT)[0], "mem_addr");
        assert_eq!((ZREQ.len(), ZWRITE[0].name), (10, "w0_en"));
    }

    #[test]
    fn first_diff_names_the_first_differing_signal() {
        let a = CellState::reset();
        let mut b = a;
        (b.regs[7], b.tag) = (3, 2);
        assert_eq!(first_diff(CELL, &a, &b), Some(("r7", 0, 3)));
        assert_eq!(first_diff(CELL, &a, &a), None);
    }
}
