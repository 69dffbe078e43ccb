//! The TinyRISC instruction decoder (`RiscDecoder`), generated from `model::isa::risc` like
//! the cells' and the command decoder (see build.rs): field positions, the opcode tables and
//! the legality rule. A word is legal when it has no bit set outside the bits its
//! instruction can use (the OR of the model's `Instr::encode` over the instruction with
//! every field at its extremes) and, for broadcasts, a line only with scope "single" and a
//! distribution other than the reserved one: exactly `Instr::decode`'s rules
//! (`hdl/tests/tiny_risc.rs` checks the two agree on every opcode).

use super::{emit_enum, emit_part_selects, emit_struct, emit_table, field_type, slice};
use model::isa::field::Field;
use model::isa::risc as rv;
use model::isa::{Dist, FbRef, Instr, Lines, Mop, Opc, RowCol};
use std::fmt::Write as _;

/// The instructions of an ordinary opcode with every operand at its extremes, (R form,
/// I form); `None` for a form the opcode does not have.
fn ordinary_extremes(op: Opc) -> (Vec<Instr>, Vec<Instr>) {
    let mut r = vec![];
    let mut i = vec![];
    if op.is_alu_r() {
        r.push(Instr::Alu {
            op,
            rd: 15,
            rs: 15,
            rt: 15,
        });
    }
    if op.is_alu_i() {
        let imm = if op.imm_is_shamt() { 31 } else { 0xffff };
        i.push(Instr::AluI {
            op,
            rt: 15,
            rs: 15,
            imm,
        });
    }
    if op.is_branch() {
        i.push(Instr::Branch {
            op,
            rs: 15,
            rt: 15,
            off: -1,
        });
    }
    match op {
        Opc::Lui => i.push(Instr::Lui {
            rt: 15,
            imm: 0xffff,
        }),
        Opc::Lw => i.push(Instr::Lw {
            rt: 15,
            rs: 15,
            imm: -1,
        }),
        Opc::Sw => i.push(Instr::Sw {
            rt: 15,
            rs: 15,
            imm: -1,
        }),
        Opc::J => i.push(Instr::J { target: 0xffff }),
        Opc::Jal => i.push(Instr::Jal {
            rt: 15,
            target: 0xffff,
        }),
        Opc::Jr => r.push(Instr::Jr { rs: 15 }),
        Opc::Halt => r.push(Instr::Halt),
        _ => {}
    }
    (r, i)
}

/// A MorphoSys op with every operand at its extremes (both non-reserved distributions).
fn morpho_extremes(mop: Mop) -> Vec<Instr> {
    let lines = Lines {
        rc: RowCol::Col,
        only: Some(7),
    };
    let fb = |dist| FbRef {
        set: 1,
        addr: 2047,
        dist,
    };
    let dists = [Dist::PerLine, Dist::PerCell];
    match mop {
        Mop::Ldctx => vec![Instr::Ldctx {
            rs: 15,
            set: 7,
            block: RowCol::Col,
            ctx: 63,
            count: 4095,
        }],
        Mop::Ldfb => vec![Instr::Ldfb {
            rs: 15,
            set: 1,
            bank: 1,
            rfb: 15,
            words: 0xffff,
        }],
        Mop::Stfb => vec![Instr::Stfb {
            rs: 15,
            set: 1,
            bank: 1,
            rfb: 15,
            words: 0xffff,
        }],
        Mop::Cbcast => vec![Instr::Cbcast { lines, ctx: 63 }],
        Mop::Sbcb => dists
            .map(|d| Instr::Sbcb {
                lines,
                ctx: 63,
                fb: fb(d),
                bank: 1,
            })
            .to_vec(),
        Mop::Dbcb => dists
            .map(|d| Instr::Dbcb {
                lines,
                ctx: 63,
                fb: fb(d),
            })
            .to_vec(),
        Mop::Wfbi => vec![Instr::Wfbi {
            line: 7,
            rc: RowCol::Col,
            set: 1,
            bank: 1,
            addr: 2047,
        }],
        Mop::Wfb => vec![Instr::Wfb {
            line: 7,
            rc: RowCol::Col,
            set: 1,
            bank: 1,
            ra: 15,
        }],
        Mop::Rcrisc => vec![Instr::Rcrisc {
            rd: 15,
            row: 7,
            col: 7,
        }],
        Mop::Zclr => vec![Instr::Zclr { rs: 15 }],
        Mop::Zrdz => vec![Instr::Zrdz { rd: 15, rs: 15 }],
        Mop::Zrdc => vec![Instr::Zrdc { rd: 15, rs: 15 }],
        Mop::Dwait => vec![Instr::Dwait],
        Mop::Rcawk => vec![Instr::Rcawk { rd: 15 }],
    }
}

/// The bits an instruction may use: the OR of its extreme encodings.
fn used_bits(instrs: &[Instr]) -> u32 {
    instrs.iter().fold(0, |m, i| m | i.encode())
}

/// `legal` for a word of the class whose usable bits are `used` (`extra`: a further
/// condition in hdl_gen syntax).
fn legal_expr(used: u32, extra: &str) -> String {
    // Bit 31 (MorphoSys or not) is known in each arm; hdl_gen literals are i32.
    let bare = format!("(self.word.val() & {:#010x}) == 0", !used & 0x7fff_ffff);
    if extra.is_empty() {
        bare
    } else {
        format!("({bare}){extra}")
    }
}

pub fn emit_risc_decoder(code: &mut String) {
    let mut opcs: Vec<String> = Opc::ALL.iter().map(|o| format!("{o:?}")).collect();
    opcs.push("Invalid".into());
    emit_enum(
        code,
        "TinyRISC ordinary opcode (field `op`); `Invalid` for unassigned codes.",
        "OpcCode",
        &opcs,
    );
    let plain: [(&str, Field); 11] = [
        ("rs", rv::RS),
        ("rt", rv::RT),
        ("rd", rv::RD),
        ("imm16", rv::IMM16),
        ("iform", rv::IFORM),
        ("morpho", rv::MORPHO),
        ("m_reg", rv::M_REG),
        ("m_reg2", rv::M_REG2),
        ("dma_rfb", rv::DMA_RFB),
        ("bc_areg", rv::BC_AREG),
        ("bc_fbset", rv::BC_FBSET),
    ];
    let mut ports: Vec<(String, String, String)> = vec![
        (
            "opc".into(),
            "OpcCode".into(),
            "Ordinary opcode (`Invalid` for a MorphoSys word).".into(),
        ),
        (
            "mop".into(),
            "MopCode".into(),
            "MorphoSys opcode (`Invalid` for an ordinary word).".into(),
        ),
        (
            "legal".into(),
            "Bit".into(),
            "The word is a valid instruction (`Instr::decode` accepts it).".into(),
        ),
    ];
    for (p, f) in plain {
        ports.push((p.into(), field_type(f), format!("Field `{}`.", f.name)));
    }
    // Part-selects are prefixed (`i_`) so they do not clash with `CommandFields`.
    let names: Vec<(String, Field)> = plain
        .iter()
        .map(|(p, f)| (format!("i_{p}"), *f))
        .chain([
            ("i_opc".to_string(), rv::OPC),
            ("i_mop".to_string(), rv::MOP),
            ("i_line".to_string(), rv::BC_LINE),
            ("i_dist".to_string(), rv::BC_DIST),
        ])
        .collect();
    let selects: Vec<(&str, Field)> = names.iter().map(|(n, f)| (n.as_str(), *f)).collect();
    emit_part_selects(
        code,
        "Part-selects of a TinyRISC instruction word (positions from `model::isa::risc`).",
        "RiscFields",
        &selects,
    );
    emit_struct(
        code,
        "Splits a TinyRISC instruction word into its fields and checks it is legal \
         (layout and rules: `model::isa::risc`).",
        "RiscDecoder",
        &ports,
    );

    let mut body = String::new();
    for (p, f) in plain {
        let _ = writeln!(
            body,
            "        self.{p}.next = {};",
            slice(&format!("i_{p}"), f)
        );
    }
    let morpho = slice("i_morpho", rv::MORPHO);
    // opc (ordinary words only) and mop (MorphoSys words only).
    let _ = writeln!(body, "        if {morpho} {{");
    let _ = writeln!(body, "            self.opc.next = OpcCode::Invalid;");
    let arms: Vec<_> = Mop::ALL
        .iter()
        .map(|m| (*m as u32, vec![("mop".into(), format!("MopCode::{m:?}"))]))
        .collect();
    emit_table(
        &mut body,
        ("i_mop", rv::MOP),
        &arms,
        &[("mop".into(), "MopCode::Invalid".into())],
    );
    let _ = writeln!(body, "        }} else {{");
    let _ = writeln!(body, "            self.mop.next = MopCode::Invalid;");
    let arms: Vec<_> = Opc::ALL
        .iter()
        .map(|o| (*o as u32, vec![("opc".into(), format!("OpcCode::{o:?}"))]))
        .collect();
    emit_table(
        &mut body,
        ("i_opc", rv::OPC),
        &arms,
        &[("opc".into(), "OpcCode::Invalid".into())],
    );
    let _ = writeln!(body, "        }}");
    emit_legality(&mut body, &morpho);

    let _ = writeln!(code, "impl Logic for RiscDecoder {{");
    let _ = writeln!(code, "    #[hdl_gen]");
    let _ = writeln!(code, "    fn update(&mut self) {{");
    code.push_str(&body);
    let _ = writeln!(code, "    }}");
    let _ = writeln!(code, "}}");
}

/// `legal`: one `match` over the MorphoSys opcodes, one over the ordinary ones (by form).
fn emit_legality(body: &mut String, morpho: &str) {
    let line = slice("i_line", rv::BC_LINE);
    let scope = format!("self.word.val().get_bit({})", rv::BC_SCOPE.lsb);
    let dist = slice("i_dist", rv::BC_DIST);
    let reserved = (0..1u32 << rv::BC_DIST.width)
        .find(|c| Dist::from_code(*c).is_none())
        .expect("a reserved distribution code");
    let _ = writeln!(body, "        if {morpho} {{");
    let _ = writeln!(
        body,
        "            match {}.index() {{",
        slice("i_mop", rv::MOP)
    );
    for m in Mop::ALL {
        let broadcast = matches!(m, Mop::Cbcast | Mop::Sbcb | Mop::Dbcb);
        let fb = matches!(m, Mop::Sbcb | Mop::Dbcb);
        let mut extra = String::new();
        if broadcast {
            extra.push_str(&format!(" & ({scope} | ({line} == 0))"));
        }
        if fb {
            extra.push_str(&format!(" & ({dist} != {reserved})"));
        }
        let used = used_bits(&morpho_extremes(m));
        let _ = writeln!(
            body,
            "                {} => self.legal.next = {},",
            m as u32,
            legal_expr(used, &extra)
        );
    }
    let _ = writeln!(body, "                _ => self.legal.next = false,");
    let _ = writeln!(body, "            }}");
    let _ = writeln!(body, "        }} else {{");
    let iform = slice("i_iform", rv::IFORM);
    let _ = writeln!(
        body,
        "            match {}.index() {{",
        slice("i_opc", rv::OPC)
    );
    for o in Opc::ALL {
        let (r, i) = ordinary_extremes(o);
        let form = |v: &[Instr]| {
            if v.is_empty() {
                "false".to_string()
            } else {
                legal_expr(used_bits(v), "")
            }
        };
        let _ = writeln!(
            body,
            "                {} => if {iform} {{ self.legal.next = {}; }} else {{ self.legal.next = {}; }},",
            o as u32,
            form(&i),
            form(&r)
        );
    }
    let _ = writeln!(body, "                _ => self.legal.next = false,");
    let _ = writeln!(body, "            }}");
    let _ = writeln!(body, "        }}");
}
