//! The RC context word: the 32-bit control word a reconfigurable cell executes (layout in
//! docs/isa.md §1). Words are canonical: bits an op does not use are zero, so every valid
//! word has exactly one text form and `decode(encode(c)) == c`.

use super::field::Field;
use std::fmt;

pub const OP: Field = Field::new("op", 27, 5);
pub const MUX_A: Field = Field::new("mux_a", 22, 5);
pub const RD: Field = Field::new("rd", 18, 4);
pub const WR: Field = Field::new("wr", 17, 1);
pub const WO: Field = Field::new("wo", 16, 1);
pub const COND: Field = Field::new("cond", 13, 3);
pub const IMM_SEL: Field = Field::new("i", 12, 1);
pub const IMM: Field = Field::new("imm12", 0, 12);
pub const MUX_B: Field = Field::new("mux_b", 7, 5);
pub const SHIFT_LEFT: Field = Field::new("shift_left", 6, 1);
pub const SHIFT_AMT: Field = Field::new("shift_amount", 2, 4);
pub const RESERVED: Field = Field::new("reserved", 0, 2);

/// All fields of the I=0 form, for layout checks.
pub const FIELDS_REG_FORM: [Field; 11] = [
    OP, MUX_A, RD, WR, WO, COND, IMM_SEL, MUX_B, SHIFT_LEFT, SHIFT_AMT, RESERVED,
];
/// All fields of the I=1 form.
pub const FIELDS_IMM_FORM: [Field; 8] = [OP, MUX_A, RD, WR, WO, COND, IMM_SEL, IMM];

/// Number of sleep tags (labels) a PBRAN/PTARG pair can use.
pub const TAGS: u32 = 16;

macro_rules! rc_ops {
    ($( $v:ident = $n:expr, $m:literal, $alias:literal, $shape:ident, $doc:literal; )*) => {
        /// RC ALU operations. Numbers are the `op` field.
        #[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
        #[repr(u8)]
        pub enum RcOp { $( #[doc = $doc] $v = $n, )* }

        impl RcOp {
            pub const ALL: &'static [RcOp] = &[$(RcOp::$v),*];
            /// Canonical (M1-style, five-letter) mnemonic.
            pub fn mnemonic(self) -> &'static str { match self { $(RcOp::$v => $m,)* } }
            /// Short alias accepted by the assembler.
            pub fn alias(self) -> &'static str { match self { $(RcOp::$v => $alias,)* } }
            pub fn shape(self) -> Shape { match self { $(RcOp::$v => Shape::$shape,)* } }
            pub fn from_code(code: u32) -> Option<RcOp> {
                match code { $( $n => Some(RcOp::$v), )* _ => None }
            }
            pub fn doc(self) -> &'static str { match self { $(RcOp::$v => $doc,)* } }
        }
    };
}

rc_ops! {
    Keepp = 0,  "KEEPP", "NOP",  None,    "No operation: the cell keeps all state.";
    Bypas = 1,  "BYPAS", "MOV",  DA,      "d = A (bypass A).";
    Bypsb = 2,  "BYPSB", "LDC",  DB,      "d = B (bypass B; with #k this loads a constant).";
    Incmt = 3,  "INCMT", "INC",  DA,      "d = A + 1.";
    Decmt = 4,  "DECMT", "DEC",  DA,      "d = A - 1.";
    Addab = 5,  "ADDAB", "ADD",  DAB,     "d = A + B.";
    Subab = 6,  "SUBAB", "SUB",  DAB,     "d = A - B.";
    Subba = 7,  "SUBBA", "RSB",  DAB,     "d = B - A.";
    Andab = 8,  "ANDAB", "AND",  DAB,     "d = A & B.";
    Orrab = 9,  "ORRAB", "OR",   DAB,     "d = A | B.";
    Xorab = 10, "XORAB", "XOR",  DAB,     "d = A ^ B.";
    Notaa = 11, "NOTAA", "NOT",  DA,      "d = !A.";
    Shlab = 12, "SHLAB", "SHL",  DAB,     "d = A << B[3:0].";
    Shrab = 13, "SHRAB", "SHR",  DAB,     "d = A(unsigned 16) >> B[3:0] (logical).";
    Sraab = 14, "SRAAB", "SRA",  DAB,     "d = A >> B[3:0] (arithmetic).";
    Mulab = 15, "MULAB", "MUL",  DAB,     "d = A * B[11:0] (signed 16 x 12, 28-bit product).";
    Macab = 16, "MACAB", "MAC",  DAB,     "d = OUT + A * B[11:0] (multiply-accumulate into the output register).";
    Absaa = 17, "ABSAA", "ABS",  DA,      "d = |A|.";
    Absdf = 18, "ABSDF", "ABSD", DAB,     "d = |A - B|.";
    Minab = 19, "MINAB", "MIN",  DAB,     "d = min(A, B) (signed).";
    Maxab = 20, "MAXAB", "MAX",  DAB,     "d = max(A, B) (signed).";
    Cmpab = 21, "CMPAB", "CMP",  AB,      "flags = A - B; nothing else is written (compare to flags).";
    Negaa = 22, "NEGAA", "NEG",  DA,      "d = -A.";
    Divst = 23, "DIVST", "DIV",  DB,      "One restoring-division step on OUT by B (unsigned); 16 steps give quotient in OUT[15:0], remainder in OUT[31:16].";
    Pbran = 24, "PBRAN", "PBR",  Branch,  "Pseudo-branch: awake cells whose condition holds go to sleep on the label.";
    Ptarg = 25, "PTARG", "PTG",  Target,  "Pseudo-branch target: cells sleeping on the label wake up.";
    Zstor = 26, "ZSTOR", "ZST",  Zport,   "Send the pixel in r[b..b+5] (x, y, z, R, G, B) to the Z-buffer port of this cell's position parity, if its position is in the mask.";
}

/// Operand shape of an op: which fields it uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Shape {
    /// No operands (KEEPP).
    None,
    /// Destination and A.
    DA,
    /// Destination and B.
    DB,
    /// Destination, A and B.
    DAB,
    /// A and B, no destination (CMPAB).
    AB,
    /// Condition and label (PBRAN).
    Branch,
    /// Label (PTARG).
    Target,
    /// Base register and position mask (ZSTOR).
    Zport,
}

impl Shape {
    pub fn uses_a(self) -> bool {
        matches!(self, Shape::DA | Shape::DAB | Shape::AB)
    }
    pub fn uses_b(self) -> bool {
        matches!(self, Shape::DB | Shape::DAB | Shape::AB)
    }
    pub fn has_dest(self) -> bool {
        matches!(self, Shape::DA | Shape::DB | Shape::DAB)
    }
    /// Ops whose execution may be predicated by `cond`.
    pub fn predicable(self) -> bool {
        !matches!(self, Shape::None | Shape::Target | Shape::Branch)
    }
}

/// Mux A sources (the `mux_a` field).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum SrcA {
    Reg(u8),
    North,
    South,
    East,
    West,
    /// Output of the cell at quadrant-row position k (same row, column = quadrant base + k).
    QRow(u8),
    /// Output of the cell at quadrant-column position k (same column, row = quadrant base + k).
    QCol(u8),
    /// Express lane: same row, column c ^ 4 (the neighbouring quadrant).
    XRow,
    /// Express lane: same column, row r ^ 4.
    XCol,
    /// Frame-buffer bus A (bank 0).
    FbA,
    /// Own output register (feedback).
    Out,
}

impl SrcA {
    pub fn code(self) -> u32 {
        match self {
            SrcA::Reg(r) => r as u32,
            SrcA::North => 16,
            SrcA::South => 17,
            SrcA::East => 18,
            SrcA::West => 19,
            SrcA::QRow(k) => 20 + k as u32,
            SrcA::QCol(k) => 24 + k as u32,
            SrcA::XRow => 28,
            SrcA::XCol => 29,
            SrcA::FbA => 30,
            SrcA::Out => 31,
        }
    }
    pub fn from_code(c: u32) -> Option<SrcA> {
        Some(match c {
            0..=15 => SrcA::Reg(c as u8),
            16 => SrcA::North,
            17 => SrcA::South,
            18 => SrcA::East,
            19 => SrcA::West,
            20..=23 => SrcA::QRow((c - 20) as u8),
            24..=27 => SrcA::QCol((c - 24) as u8),
            28 => SrcA::XRow,
            29 => SrcA::XCol,
            30 => SrcA::FbA,
            31 => SrcA::Out,
            _ => return None,
        })
    }
    /// Every valid source, for generators and tables.
    pub fn all() -> impl Iterator<Item = SrcA> {
        (0..32).filter_map(SrcA::from_code)
    }
    pub fn is_fb(self) -> bool {
        matches!(self, SrcA::FbA)
    }
}

/// Mux B sources when `I = 0` (the `mux_b` field). With `I = 1`, B is the constant.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum SrcB {
    Reg(u8),
    North,
    South,
    East,
    West,
    FbA,
    FbB,
    Out,
}

impl SrcB {
    pub fn code(self) -> u32 {
        match self {
            SrcB::Reg(r) => r as u32,
            SrcB::North => 16,
            SrcB::South => 17,
            SrcB::East => 18,
            SrcB::West => 19,
            SrcB::FbA => 20,
            SrcB::FbB => 21,
            SrcB::Out => 22,
        }
    }
    pub fn from_code(c: u32) -> Option<SrcB> {
        Some(match c {
            0..=15 => SrcB::Reg(c as u8),
            16 => SrcB::North,
            17 => SrcB::South,
            18 => SrcB::East,
            19 => SrcB::West,
            20 => SrcB::FbA,
            21 => SrcB::FbB,
            22 => SrcB::Out,
            _ => return None,
        })
    }
    pub fn all() -> impl Iterator<Item = SrcB> {
        (0..32).filter_map(SrcB::from_code)
    }
    pub fn is_fb(self) -> bool {
        matches!(self, SrcB::FbA | SrcB::FbB)
    }
}

/// Operand B: a mux source with an output shift, or the 12-bit constant (no shift).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum OperandB {
    Src(SrcB, Shift),
    /// Signed 12-bit constant, -2048..=2047. For PBRAN/PTARG it is the label, for ZSTOR the mask.
    Imm(i16),
}

/// The output shifter applied to the 32-bit ALU result before it is written.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default)]
pub enum Shift {
    #[default]
    None,
    /// Left by 1..=15.
    Left(u8),
    /// Arithmetic right by 1..=15.
    Right(u8),
}

/// Condition codes on the cell flags Z (zero) and N (negative).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default)]
pub enum Cond {
    #[default]
    Al = 0,
    Eq = 1,
    Ne = 2,
    Lt = 3,
    Ge = 4,
    Gt = 5,
    Le = 6,
    Nv = 7,
}

impl Cond {
    pub const ALL: [Cond; 8] = [
        Cond::Al,
        Cond::Eq,
        Cond::Ne,
        Cond::Lt,
        Cond::Ge,
        Cond::Gt,
        Cond::Le,
        Cond::Nv,
    ];
    pub fn from_code(c: u32) -> Option<Cond> {
        Cond::ALL.get(c as usize).copied()
    }
    pub fn name(self) -> &'static str {
        ["AL", "EQ", "NE", "LT", "GE", "GT", "LE", "NV"][self as usize]
    }
    pub fn from_name(s: &str) -> Option<Cond> {
        Cond::ALL
            .iter()
            .copied()
            .find(|c| c.name().eq_ignore_ascii_case(s))
    }
    /// Evaluate on the flags.
    pub const fn holds(self, z: bool, n: bool) -> bool {
        match self {
            Cond::Al => true,
            Cond::Eq => z,
            Cond::Ne => !z,
            Cond::Lt => n,
            Cond::Ge => !n,
            Cond::Gt => !z && !n,
            Cond::Le => z || n,
            Cond::Nv => false,
        }
    }
}

/// One decoded context word.
///
/// Fields an op does not use hold their defaults (`SrcA::Reg(0)`, `rd = 0`, …), which
/// encode as zero bits.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Context {
    pub op: RcOp,
    pub a: SrcA,
    pub b: OperandB,
    pub rd: u8,
    /// Write the low 16 bits of the result to register `rd`.
    pub wr: bool,
    /// Load the output register (and the flags) with the result.
    pub wo: bool,
    /// Predicate for ordinary ops; branch condition for PBRAN.
    pub cond: Cond,
}

impl Default for Context {
    fn default() -> Self {
        Context::KEEPP
    }
}

/// Why a word is not a valid context.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum ContextError {
    #[error("unknown RC op code {0}")]
    BadOp(u32),
    #[error("mux B code {0} is reserved")]
    BadMuxB(u32),
    #[error("{op}: field {field} must be zero/default for this op")]
    UnusedField {
        op: &'static str,
        field: &'static str,
    },
    #[error("{op}: {what}")]
    Invalid { op: &'static str, what: String },
}

impl Context {
    pub const KEEPP: Context = Context {
        op: RcOp::Keepp,
        a: SrcA::Reg(0),
        b: OperandB::Src(SrcB::Reg(0), Shift::None),
        rd: 0,
        wr: false,
        wo: false,
        cond: Cond::Al,
    };

    fn base(op: RcOp) -> Context {
        Context {
            op,
            ..Context::KEEPP
        }
    }

    /// An op with destination register `rd` (written to the register and the output register).
    pub fn dab(op: RcOp, rd: u8, a: SrcA, b: OperandB) -> Context {
        Context {
            op,
            a,
            b,
            rd,
            wr: true,
            wo: true,
            ..Context::KEEPP
        }
    }
    pub fn da(op: RcOp, rd: u8, a: SrcA) -> Context {
        Context {
            op,
            a,
            rd,
            wr: true,
            wo: true,
            ..Context::KEEPP
        }
    }
    pub fn db(op: RcOp, rd: u8, b: OperandB) -> Context {
        Context {
            op,
            b,
            rd,
            wr: true,
            wo: true,
            ..Context::KEEPP
        }
    }
    pub fn cmp(a: SrcA, b: OperandB) -> Context {
        Context {
            a,
            b,
            ..Context::base(RcOp::Cmpab)
        }
    }
    pub fn pbran(cond: Cond, tag: u8) -> Context {
        Context {
            cond,
            b: OperandB::Imm(tag as i16),
            ..Context::base(RcOp::Pbran)
        }
    }
    pub fn ptarg(tag: u8) -> Context {
        Context {
            b: OperandB::Imm(tag as i16),
            ..Context::base(RcOp::Ptarg)
        }
    }
    pub fn zstor(base: u8, mask: u8) -> Context {
        Context {
            rd: base,
            b: OperandB::Imm(mask as i16),
            ..Context::base(RcOp::Zstor)
        }
    }
    pub fn when(mut self, cond: Cond) -> Context {
        self.cond = cond;
        self
    }

    /// The label of PBRAN/PTARG, or the mask of ZSTOR.
    pub fn imm(&self) -> Option<i16> {
        match self.b {
            OperandB::Imm(k) => Some(k),
            _ => None,
        }
    }

    /// Does executing this context read a frame-buffer bus (an M2 two-cycle context)?
    pub fn reads_fb(&self) -> bool {
        let shape = self.op.shape();
        (shape.uses_a() && self.a.is_fb())
            || (shape.uses_b() && matches!(self.b, OperandB::Src(s, _) if s.is_fb()))
    }

    /// Check the canonical-form rules; `encode` of a context that fails this is not decodable.
    pub fn validate(&self) -> Result<(), ContextError> {
        let op = self.op.mnemonic();
        let shape = self.op.shape();
        let unused = |field: &'static str| Err(ContextError::UnusedField { op, field });
        let invalid = |what: &str| {
            Err(ContextError::Invalid {
                op,
                what: what.to_string(),
            })
        };
        if let SrcA::Reg(r) = self.a {
            if r > 15 {
                return invalid("register above r15");
            }
        }
        if let SrcA::QRow(k) | SrcA::QCol(k) = self.a {
            if k > 3 {
                return invalid("quadrant position above 3");
            }
        }
        if self.rd > 15 {
            return invalid("register above r15");
        }
        match self.b {
            OperandB::Imm(k) => {
                if !(-2048..=2047).contains(&k) {
                    return invalid("constant outside -2048..=2047");
                }
            }
            OperandB::Src(s, sh) => {
                if let SrcB::Reg(r) = s {
                    if r > 15 {
                        return invalid("register above r15");
                    }
                }
                match sh {
                    Shift::Left(n) | Shift::Right(n) if !(1..=15).contains(&n) => {
                        return invalid("shift amount outside 1..=15")
                    }
                    _ => {}
                }
            }
        }
        if !shape.uses_a() && self.a != SrcA::Reg(0) {
            return unused("mux_a");
        }
        let default_b = OperandB::Src(SrcB::Reg(0), Shift::None);
        match shape {
            Shape::None | Shape::Target if self.cond != Cond::Al => {
                return unused("cond");
            }
            _ => {}
        }
        if !shape.has_dest() {
            if self.wr || self.wo {
                return unused("wr/wo");
            }
            if shape != Shape::Zport && self.rd != 0 {
                return unused("rd");
            }
        } else {
            if !self.wr && self.rd != 0 {
                return unused("rd");
            }
            if !self.wr && !self.wo {
                return invalid("writes neither a register nor the output register");
            }
            if self.op == RcOp::Divst && !self.wo {
                return invalid("DIVST keeps its state in the output register: wo must be set");
            }
        }
        match shape {
            Shape::None => {
                if self.b != default_b {
                    return unused("mux_b");
                }
            }
            Shape::DA => match self.b {
                OperandB::Src(SrcB::Reg(0), _) => {}
                _ => return unused("mux_b"),
            },
            Shape::Branch | Shape::Target => match self.b {
                OperandB::Imm(k) if (0..TAGS as i16).contains(&k) => {}
                _ => return invalid("label must be a constant 0..=15"),
            },
            Shape::Zport => match self.b {
                OperandB::Imm(k) if (0..=255).contains(&k) => {}
                _ => return invalid("position mask must be a constant 0..=255"),
            },
            Shape::AB => {
                if let OperandB::Src(_, sh) = self.b {
                    if sh != Shift::None {
                        return unused("shift");
                    }
                }
            }
            Shape::DB | Shape::DAB => {}
        }
        Ok(())
    }

    /// Encode to a 32-bit word. The context should satisfy [`Context::validate`].
    pub fn encode(&self) -> u32 {
        let mut w = 0;
        w = OP.put(w, self.op as u32);
        w = MUX_A.put(w, self.a.code());
        w = RD.put(w, self.rd as u32);
        w = WR.put(w, self.wr as u32);
        w = WO.put(w, self.wo as u32);
        w = COND.put(w, self.cond as u32);
        match self.b {
            OperandB::Imm(k) => {
                w = IMM_SEL.put(w, 1);
                w = IMM.put(w, (k as u32) & IMM.max());
            }
            OperandB::Src(s, sh) => {
                w = MUX_B.put(w, s.code());
                let (left, amt) = match sh {
                    Shift::None => (0, 0),
                    Shift::Left(n) => (1, n),
                    Shift::Right(n) => (0, n),
                };
                w = SHIFT_LEFT.put(w, left);
                w = SHIFT_AMT.put(w, amt as u32 & SHIFT_AMT.max());
            }
        }
        w
    }

    /// Decode a word; rejects unknown codes and non-canonical words.
    pub fn decode(w: u32) -> Result<Context, ContextError> {
        let op = RcOp::from_code(OP.get(w)).ok_or(ContextError::BadOp(OP.get(w)))?;
        let a = SrcA::from_code(MUX_A.get(w)).expect("5-bit mux A codes are all valid");
        let b = if IMM_SEL.get(w) == 1 {
            OperandB::Imm(IMM.get_signed(w) as i16)
        } else {
            if RESERVED.get(w) != 0 {
                return Err(ContextError::UnusedField {
                    op: op.mnemonic(),
                    field: "reserved",
                });
            }
            let s = SrcB::from_code(MUX_B.get(w)).ok_or(ContextError::BadMuxB(MUX_B.get(w)))?;
            let amt = SHIFT_AMT.get(w) as u8;
            let sh = match (SHIFT_LEFT.get(w), amt) {
                (0, 0) => Shift::None,
                (0, n) => Shift::Right(n),
                (_, 0) => {
                    return Err(ContextError::Invalid {
                        op: op.mnemonic(),
                        what: "left shift by 0 is not canonical".into(),
                    })
                }
                (_, n) => Shift::Left(n),
            };
            OperandB::Src(s, sh)
        };
        let c = Context {
            op,
            a,
            b,
            rd: RD.get(w) as u8,
            wr: WR.get(w) == 1,
            wo: WO.get(w) == 1,
            cond: Cond::from_code(COND.get(w)).expect("3-bit cond codes are all valid"),
        };
        c.validate()?;
        Ok(c)
    }
}

impl fmt::Display for SrcA {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SrcA::Reg(r) => write!(f, "r{r}"),
            SrcA::North => f.write_str("N"),
            SrcA::South => f.write_str("S"),
            SrcA::East => f.write_str("E"),
            SrcA::West => f.write_str("W"),
            SrcA::QRow(k) => write!(f, "QR{k}"),
            SrcA::QCol(k) => write!(f, "QC{k}"),
            SrcA::XRow => f.write_str("XR"),
            SrcA::XCol => f.write_str("XC"),
            SrcA::FbA => f.write_str("FBA"),
            SrcA::Out => f.write_str("OUT"),
        }
    }
}

impl fmt::Display for SrcB {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SrcB::Reg(r) => write!(f, "r{r}"),
            SrcB::North => f.write_str("N"),
            SrcB::South => f.write_str("S"),
            SrcB::East => f.write_str("E"),
            SrcB::West => f.write_str("W"),
            SrcB::FbA => f.write_str("FBA"),
            SrcB::FbB => f.write_str("FBB"),
            SrcB::Out => f.write_str("OUT"),
        }
    }
}

/// Canonical text of a context, e.g. `SUBAB r10 r6 r11`, `ADDAB out r1 #5 ?EQ`,
/// `MULAB r3 r1 r2 >>12`, `PBRANEQ L1`, `ZSTOR r10 #0x03`.
/// The assembler parses exactly this (plus aliases and the `set ctx,line` prefix).
impl fmt::Display for Context {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let shape = self.op.shape();
        match shape {
            Shape::Branch => {
                let cc = if self.cond == Cond::Al {
                    ""
                } else {
                    self.cond.name()
                };
                return write!(f, "PBRAN{cc} L{}", self.imm().unwrap_or(0));
            }
            Shape::Target => return write!(f, "PTARG L{}", self.imm().unwrap_or(0)),
            Shape::None => return f.write_str(self.op.mnemonic()),
            _ => {}
        }
        f.write_str(self.op.mnemonic())?;
        if shape == Shape::Zport {
            write!(f, " r{} #0x{:02x}", self.rd, self.imm().unwrap_or(0))?;
        } else {
            if shape.has_dest() {
                if self.wr {
                    write!(f, " r{}", self.rd)?;
                } else {
                    f.write_str(" out")?;
                }
            }
            if shape.uses_a() {
                write!(f, " {}", self.a)?;
            }
            let mut shift = Shift::None;
            if shape.uses_b() {
                match self.b {
                    OperandB::Imm(k) => write!(f, " #{k}")?,
                    OperandB::Src(s, sh) => {
                        write!(f, " {s}")?;
                        shift = sh;
                    }
                }
            } else if let OperandB::Src(_, sh) = self.b {
                shift = sh;
            }
            match shift {
                Shift::None => {}
                Shift::Left(n) => write!(f, " <<{n}")?,
                Shift::Right(n) => write!(f, " >>{n}")?,
            }
            if shape.has_dest() && self.wr && !self.wo {
                f.write_str(" nout")?;
            }
        }
        if shape.predicable() && self.cond != Cond::Al {
            write!(f, " ?{}", self.cond.name())?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn layouts_tile_the_word() {
        assert_eq!(super::super::field::overlaps(&FIELDS_REG_FORM), None);
        assert_eq!(super::super::field::overlaps(&FIELDS_IMM_FORM), None);
        let reg: u32 = FIELDS_REG_FORM
            .iter()
            .map(|f| f.mask())
            .fold(0, |a, b| a | b);
        let imm: u32 = FIELDS_IMM_FORM
            .iter()
            .map(|f| f.mask())
            .fold(0, |a, b| a | b);
        assert_eq!(reg, u32::MAX);
        assert_eq!(imm, u32::MAX);
    }

    #[test]
    fn keepp_is_zero() {
        assert_eq!(Context::KEEPP.encode(), 0);
        assert_eq!(Context::decode(0), Ok(Context::KEEPP));
    }

    #[test]
    fn source_end_of_span_texts() {
        let inc = Context::da(RcOp::Incmt, 11, SrcA::Reg(11));
        assert_eq!(inc.to_string(), "INCMT r11 r11");
        let sub = Context::dab(
            RcOp::Subab,
            10,
            SrcA::Reg(6),
            OperandB::Src(SrcB::Reg(11), Shift::None),
        );
        assert_eq!(sub.to_string(), "SUBAB r10 r6 r11");
        assert_eq!(Context::pbran(Cond::Eq, 1).to_string(), "PBRANEQ L1");
        for c in [inc, sub, Context::pbran(Cond::Eq, 1), Context::ptarg(1)] {
            assert_eq!(Context::decode(c.encode()), Ok(c));
        }
    }
}
