//! Shared helpers for the sim_* tests: programs from ISA types, module-level rigs.
#![allow(dead_code, unused_imports)]

pub use model::isa::{
    Cond, Context, Dist, FbRef, Instr, Lines, Mop, Opc, OperandB, RcOp, RowCol, Shift, SrcA, SrcB,
};
pub use model::sim::testkit::{
    addi, cbcast_all, cbcast_line, context_image, ldctx, ldfb, sbcb, ImageBuilder, NOP,
};
pub use model::sim::{
    CellState, Command, Config, Machine, Memory, Module, ModuleConfig, Outcome, RunReport,
    SimError, Status,
};

pub fn small_cfg() -> Config {
    Config {
        mem_words: 1 << 16,
        z_width: 8,
        z_height: 8,
        ..Config::default()
    }
}

/// Build, run to halt (at most 100 000 cycles), return the machine and report.
pub fn run_cfg(b: &ImageBuilder, cfg: &Config) -> (Machine, RunReport) {
    let mut m = Machine::with_image(cfg, &b.build()).expect("image loads");
    let r = m.run(100_000).expect("runs");
    assert_eq!(r.outcome, Outcome::Halted, "program did not halt: {r}");
    // Every cycle is an issue or a counted stall.
    assert_eq!(
        r.cycles,
        r.counters.risc.instructions + r.counters.risc.stalls.total(),
        "{r:?}"
    );
    // Every cell-cycle is classified once.
    let c = &r.counters.module.cells;
    assert_eq!(
        c.executed + c.predicated_off + c.idle + c.sleeping,
        64 * r.cycles
    );
    (m, r)
}

pub fn run(b: &ImageBuilder) -> (Machine, RunReport) {
    run_cfg(b, &small_cfg())
}

pub fn reg(r: u8) -> OperandB {
    OperandB::Src(SrcB::Reg(r), Shift::None)
}
pub fn src(s: SrcB) -> OperandB {
    OperandB::Src(s, Shift::None)
}
pub fn imm(k: i16) -> OperandB {
    OperandB::Imm(k)
}

/// Module rig: a module and a memory, driven by command beats directly.
pub struct Rig {
    pub m: Module,
    pub mem: Memory,
}

impl Rig {
    pub fn new() -> Rig {
        Rig::with(ModuleConfig {
            z_width: 8,
            z_height: 8,
            ..ModuleConfig::default()
        })
    }
    pub fn with(cfg: ModuleConfig) -> Rig {
        Rig {
            m: Module::new(&cfg),
            mem: Memory::new(4096),
        }
    }
    /// One cycle with `cmd`.
    pub fn cycle(&mut self, cmd: Command) -> Status {
        self.m.cycle(&cmd, &mut self.mem).expect("module cycle")
    }
    pub fn idle(&mut self, n: usize) -> Status {
        let mut s = Status::default();
        for _ in 0..n {
            s = self.cycle(Command::default());
        }
        s
    }
    pub fn issue(&mut self, i: Instr, rs: u32, rt: u32) -> Status {
        self.cycle(cmd(i, rs, rt))
    }
    /// Put `c` at context 0 of every set of the row block, cbcast it to all rows and let it
    /// execute (2 cycles).
    pub fn exec_rows(&mut self, c: Context) {
        for s in 0..8 {
            self.m.poke_cm(0, s, 0, c.encode());
        }
        self.issue(cbcast_all(RowCol::Row, 0), 0, 0);
        self.idle(1);
    }
    pub fn set_reg(&mut self, cell: usize, r: usize, v: u16) {
        let mut s = self.m.cell(cell);
        s.regs[r] = v;
        self.m.poke_cell(cell, &s);
    }
    pub fn set_out(&mut self, cell: usize, v: u32) {
        let mut s = self.m.cell(cell);
        s.out = v;
        self.m.poke_cell(cell, &s);
    }
    pub fn cell(&self, i: usize) -> CellState {
        self.m.cell(i)
    }
}

pub fn cmd(i: Instr, rs: u32, rt: u32) -> Command {
    Command {
        valid: true,
        instr: i.encode(),
        rs,
        rt,
    }
}
