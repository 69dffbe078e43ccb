//! The sample kernel (kernels/asm/sample.s + sample.ctx) assembles, covers the whole ISA,
//! and survives every round trip: listing → source, contexts → source, image → hex/bin.

use model::asm::{
    assemble_contexts, assemble_program, build_kernel, disassemble_contexts, listing, CtxRegion,
    Kernel, KernelOptions, Source, DEFAULT_CTX_BASE,
};
use model::image::MemoryImage;
use model::isa::context::Shape;
use model::isa::{Cond, Context, Instr, Mop, Opc, OperandB, RcOp, RowCol, Shift, SrcA, SrcB};
use std::collections::HashSet;

const SAMPLE_S: &str = include_str!("../../kernels/asm/sample.s");
const SAMPLE_CTX: &str = include_str!("../../kernels/asm/sample.ctx");

fn kernel() -> Kernel {
    build_kernel(
        Some(Source::new("sample.s", SAMPLE_S)),
        Some(Source::new("sample.ctx", SAMPLE_CTX)),
        &KernelOptions::default(),
    )
    .unwrap_or_else(|e| panic!("{e}"))
}

#[test]
fn layout_is_mulates() {
    let k = kernel();
    let l = k.layout.unwrap();
    assert_eq!(l.row_base, DEFAULT_CTX_BASE);
    assert_eq!(
        l.row_words, 384,
        "48 contexts x 8 rows, as `ldctx $15,0,0,0,384` loads"
    );
    assert_eq!(l.col_base, 0x64 + 384);
    assert_eq!(l.col_words, 16);
    let p = k.program.as_ref().unwrap();
    assert_eq!(p.segments[0].addr, 0);
    assert!(
        p.segments[0].words.len() <= 0x64,
        "program must end before the contexts"
    );
    assert_eq!(k.image.entry, p.symbols["main"].value as u32);
    assert_eq!(p.symbols["data"].value, 0x1f4);
}

#[test]
fn program_uses_every_instruction() {
    let k = kernel();
    let p = k.program.as_ref().unwrap();
    let code = &p.segments[0];
    let mut names: HashSet<&'static str> = HashSet::new();
    let mut variants: HashSet<std::mem::Discriminant<Instr>> = HashSet::new();
    for w in &code.words {
        let i = Instr::decode(*w).unwrap_or_else(|e| panic!("{w:#010x}: {e}"));
        names.insert(i.mnemonic());
        variants.insert(std::mem::discriminant(&i));
    }
    let mut want: Vec<&str> = Opc::ALL.iter().map(|o| o.name()).collect();
    want.extend(Opc::ALL.iter().filter(|o| o.is_alu_i()).map(|o| o.name_i()));
    want.extend(Mop::ALL.iter().map(|m| m.name()));
    let missing: Vec<&&str> = want.iter().filter(|n| !names.contains(**n)).collect();
    assert!(missing.is_empty(), "sample.s does not use {missing:?}");
    assert_eq!(variants.len(), 24, "every Instr variant");
    // The source's snippets are there verbatim.
    let texts: Vec<String> = code
        .words
        .iter()
        .map(|w| Instr::decode(*w).unwrap().to_string())
        .collect();
    for s in [
        "ldctx $15,0,0,0,384",
        "ldfb $14,0,0,$5,28",
        "cbcast 0,0,0,2",
        "sbcb 0,0,0,1,0,0,16",
    ] {
        assert!(texts.iter().any(|t| t == s), "missing {s}");
    }
}

#[test]
fn contexts_use_every_op_source_shift_and_condition() {
    let c = assemble_contexts(SAMPLE_CTX, "sample.ctx").unwrap();
    let ctxs: Vec<(RowCol, Context)> = c.defs.iter().map(|d| (d.block, d.context)).collect();
    let ops: HashSet<RcOp> = ctxs.iter().map(|(_, c)| c.op).collect();
    for op in RcOp::ALL {
        assert!(ops.contains(op), "no {}", op.mnemonic());
    }
    let a: HashSet<u32> = ctxs
        .iter()
        .filter(|(_, c)| c.op.shape().uses_a())
        .map(|(_, c)| c.a.code())
        .collect();
    for s in SrcA::all() {
        assert!(a.contains(&s.code()), "no A source {s}");
    }
    let b: HashSet<u32> = ctxs
        .iter()
        .filter(|(_, c)| c.op.shape().uses_b())
        .filter_map(|(_, c)| match c.b {
            OperandB::Src(s, _) => Some(s.code()),
            OperandB::Imm(_) => None,
        })
        .collect();
    for s in SrcB::all() {
        assert!(b.contains(&s.code()), "no B source {s}");
    }
    let has = |f: &dyn Fn(&Context) -> bool| ctxs.iter().any(|(_, c)| f(c));
    assert!(has(
        &|c| matches!(c.b, OperandB::Imm(_)) && c.op.shape().uses_b()
    ));
    assert!(has(&|c| matches!(c.b, OperandB::Src(_, Shift::Left(_)))));
    assert!(has(&|c| matches!(c.b, OperandB::Src(_, Shift::Right(_)))));
    assert!(has(
        &|c| c.op.shape() == Shape::DA && matches!(c.b, OperandB::Src(_, Shift::Right(_)))
    ));
    assert!(has(&|c| c.op.shape().has_dest() && c.wr && !c.wo), "nout");
    assert!(has(&|c| c.op.shape().has_dest() && !c.wr && c.wo), "out");
    for cond in Cond::ALL {
        assert!(
            has(&|c| c.op == RcOp::Pbran && c.cond == cond),
            "no PBRAN{}",
            cond.name()
        );
        if cond != Cond::Al {
            assert!(
                has(&|c| c.op.shape().predicable() && c.cond == cond),
                "no ?{}",
                cond.name()
            );
        }
    }
    assert!(has(&|c| c.op == RcOp::Zstor && c.cond != Cond::Al));
    assert!(ctxs.iter().any(|(b, _)| *b == RowCol::Col), "column block");
    assert_eq!(c.tags, vec![("span_done".to_string(), 8)]);
    // The source's snippets.
    let at = |k: usize, s: usize| Context::decode(c.row[8 * k + s]).unwrap().to_string();
    assert_eq!(at(39, 0), "BYPAS r0 r1");
    assert_eq!(at(39, 7), "KEEPP");
    assert_eq!(at(20, 0), "INCMT r11 r11");
    assert_eq!(at(21, 0), "SUBAB r10 r6 r11");
    assert_eq!(at(22, 0), "PBRANEQ L1");
    assert_eq!(at(23, 0), "PTARG L1");
}

#[test]
fn listing_reassembles_to_the_image() {
    let k = kernel();
    let text = listing(&k.image, &k.regions());
    assert!(text.contains("ldctx $15,0,0,0,384"), "{text}");
    assert!(text.contains("set 39,0 BYPAS r0 r1;"), "{text}");
    assert!(
        text.contains("bne $1, $0, L_"),
        "branch targets get labels:\n{text}"
    );
    let back =
        assemble_program(&text, "listing.s", 0, &[]).unwrap_or_else(|e| panic!("{e}\n{text}"));
    let got: Vec<(u32, u32)> = MemoryImage {
        entry: back.entry,
        segments: back.segments.clone(),
    }
    .words()
    .collect();
    let want: Vec<(u32, u32)> = k.image.words().collect();
    assert_eq!(got, want);
    assert_eq!(back.entry, k.image.entry);
}

#[test]
fn context_disassembly_reassembles() {
    let c = assemble_contexts(SAMPLE_CTX, "sample.ctx").unwrap();
    let text = disassemble_contexts(&c.row, &c.col);
    let back = assemble_contexts(&text, "back.ctx").unwrap_or_else(|e| panic!("{e}\n{text}"));
    assert_eq!(back.row, c.row);
    assert_eq!(back.col, c.col);
    // Every defined, non-KEEPP slot prints as `set k,s TEXT;` with the canonical text.
    for d in c.defs.iter().filter(|d| d.context != Context::KEEPP) {
        let line = format!("set {},{} {};", d.ctx, d.set, d.context);
        assert!(text.contains(&line), "missing {line}");
    }
}

#[test]
fn image_files_round_trip() {
    let k = kernel();
    let hex = k.to_hex();
    assert!(
        hex.starts_with("// entry 0x0\n// contexts row 0x64 384\n// contexts col 0x1e4 16\n"),
        "{hex}"
    );
    let back = MemoryImage::from_hex(&hex).unwrap();
    assert_eq!(back, k.image);
    let regions = CtxRegion::from_hex_comments(&MemoryImage::hex_comments(&hex));
    assert_eq!(regions, k.regions());
    assert_eq!(MemoryImage::from_bin(&k.image.to_bin()).unwrap(), k.image);
}

#[test]
fn symbols_see_the_layout() {
    let src = "  addi $1, $0, __ctx_row_base\n  addi $2, $0, __ctx_row_words\n  \
               addi $3, $0, __ctx_col_base\n  addi $4, $0, __ctx_col_words\n  \
               ldctx $1,0,0,0,__ctx_row_words\n  halt";
    let k = build_kernel(
        Some(Source::new("p.s", src)),
        Some(Source::new(
            "c.ctx",
            "set 1,0 KEEPP;\n.block col\nset 0,3 INC r1 r1;",
        )),
        &KernelOptions {
            ctx_base: 0x200,
            ..KernelOptions::default()
        },
    )
    .unwrap();
    let p = &k.image.segments[0].words;
    let imm = |i: usize| p[i] & 0xffff;
    assert_eq!([imm(0), imm(1), imm(2), imm(3)], [0x200, 16, 0x210, 8]);
    assert_eq!(
        Instr::decode(p[4]).unwrap().to_string(),
        "ldctx $1,0,0,0,16"
    );
    assert_eq!(
        k.image.get(0x210 + 3),
        Some(Context::da(RcOp::Incmt, 1, SrcA::Reg(1)).encode())
    );
}
