//! Golden encodings of the source's snippets, derived by hand from the field tables in
//! docs/isa.md (context: op 31..27, muxA 26..22, rd 21..18, wr 17, wo 16, cond 15..13,
//! I 12, imm12 11..0 | muxB 11..7, shift-left 6, amount 5..2; TinyRISC: bit 31 MorphoSys,
//! mop 30..26, …).

use model::asm::{assemble_contexts, parse_context, parse_instr};
use model::isa::{Context, Instr};

fn ctx_word(text: &str) -> u32 {
    parse_context(text).unwrap().encode()
}

fn instr_word(text: &str) -> u32 {
    parse_instr(text).unwrap().encode()
}

#[test]
fn source_context_snippets() {
    // BYPAS r0 r1: op 1 << 27 = 0x0800_0000, muxA r1 = 1 << 22 = 0x0040_0000,
    // rd 0, wr (bit 17) + wo (bit 16) = 0x0003_0000  =>  0x0843_0000.
    assert_eq!(ctx_word("BYPAS r0 r1"), 0x0843_0000);
    // KEEPP is all zeros.
    assert_eq!(ctx_word("KEEPP"), 0x0000_0000);
    // INCMT r11 r11: op 3 << 27 = 0x1800_0000, muxA 11 << 22 = 0x02c0_0000,
    // rd 11 << 18 = 0x002c_0000, wr|wo = 0x0003_0000  =>  0x1aef_0000.
    assert_eq!(ctx_word("INCMT r11 r11"), 0x1aef_0000);
    // SUBAB r10 r6 r11: op 6 << 27 = 0x3000_0000, muxA 6 << 22 = 0x0180_0000,
    // rd 10 << 18 = 0x0028_0000, wr|wo = 0x0003_0000, muxB 11 << 7 = 0x580  =>  0x31ab_0580.
    assert_eq!(ctx_word("SUBAB r10 r6 r11"), 0x31ab_0580);
    // PBRANEQ L1: op 24 << 27 = 0xc000_0000, cond EQ 1 << 13 = 0x2000, I = 0x1000, imm 1
    //  =>  0xc000_3001.
    assert_eq!(ctx_word("PBRANEQ L1"), 0xc000_3001);
    // PTARG L1: op 25 << 27 = 0xc800_0000, I = 0x1000, imm 1  =>  0xc800_1001.
    assert_eq!(ctx_word("PTARG L1"), 0xc800_1001);
    // ZSTOR r10 #0x03: op 26 << 27 = 0xd000_0000, rd 10 << 18 = 0x0028_0000, I, mask 3
    //  =>  0xd028_1003.
    assert_eq!(ctx_word("ZSTOR r10 #0x03"), 0xd028_1003);
    // MULAB r3 r1 FBA >>12: op 15 << 27 = 0x7800_0000, muxA 1 << 22, rd 3 << 18 = 0x000c_0000,
    // wr|wo, muxB FBA 20 << 7 = 0xa00, right (bit 6 = 0) amount 12 << 2 = 0x30  =>  0x784f_0a30.
    assert_eq!(ctx_word("MULAB r3 r1 FBA >>12"), 0x784f_0a30);
    // ADDAB out r1 #5 ?EQ: op 5 << 27 = 0x2800_0000, muxA 1 << 22, wo only 0x0001_0000,
    // EQ 0x2000, I 0x1000, imm 5  =>  0x2841_3005.
    assert_eq!(ctx_word("ADDAB out r1 #5 ?EQ"), 0x2841_3005);
}

#[test]
fn source_set_statements_place_context_major() {
    let src = "set 39,0 BYPAS r0 r1;\nset 39,1 KEEPP;\nset 39,2 KEEPP;\nset 39,3 KEEPP;\n\
               set 39,4 KEEPP;\nset 39,5 KEEPP;\nset 39,6 KEEPP;\nset 39,7 KEEPP;\n";
    let c = assemble_contexts(src, "snippet.ctx").unwrap();
    // 40 contexts x 8 sets; (ctx 39, set 0) is word 8 * 39 + 0 = 312.
    assert_eq!(c.row.len(), 320);
    assert!(c.col.is_empty());
    assert_eq!(c.row[312], 0x0843_0000);
    assert!(c.row.iter().enumerate().all(|(i, w)| i == 312 || *w == 0));
    assert_eq!(c.layout(0x64).col_base, 0x64 + 320);
}

#[test]
fn source_tinyrisc_snippets() {
    // ldctx $15,0,0,0,384: bit 31, mop 0, rs 15 << 22 = 0x03c0_0000, count 384 = 0x180
    //  =>  0x83c0_0180.
    assert_eq!(instr_word("ldctx $15,0,0,0,384"), 0x83c0_0180);
    // ldfb $14,0,0,$5,28: bit 31 | mop 1 << 26 = 0x8400_0000, rs 14 << 22 = 0x0380_0000,
    // rfb 5 << 16 = 0x0005_0000, words 28 = 0x1c  =>  0x8785_001c.
    assert_eq!(instr_word("ldfb $14,0,0,$5,28"), 0x8785_001c);
    // cbcast 0,0,0,2: bit 31 | mop 16 << 26 = 0xc000_0000, ctx 2 << 15 = 0x0001_0000
    //  =>  0xc001_0000.
    assert_eq!(instr_word("cbcast 0,0,0,2"), 0xc001_0000);
    // sbcb 0,0,0,1,0,0,16: bit 31 | mop 17 << 26 = 0xc400_0000, ctx 1 << 15 = 0x8000,
    // addr 16 = 0x10  =>  0xc400_8010.
    assert_eq!(instr_word("sbcb 0,0,0,1,0,0,16"), 0xc400_8010);
    // nop = add $0,$0,$0 = 0; halt: op 63 << 25 = 0x7e00_0000.
    assert_eq!(instr_word("nop"), 0);
    assert_eq!(instr_word("halt"), 0x7e00_0000);
    // addi $1, $2, -5: I (bit 24) 0x0100_0000, rs 2 << 20, rt 1 << 16, imm 0xfffb
    //  =>  0x0121_fffb.
    assert_eq!(instr_word("addi $1, $2, -5"), 0x0121_fffb);
    // lw $1, 4($2): op 13 << 25 = 0x1a00_0000, I, rs 2 << 20, rt 1 << 16, imm 4
    //  =>  0x1b21_0004.
    assert_eq!(instr_word("lw $1, 4($2)"), 0x1b21_0004);
    // add $3, $1, $2: rs 1 << 20, rt 2 << 16, rd 3 << 12  =>  0x0012_3000.
    assert_eq!(instr_word("add $3, $1, $2"), 0x0012_3000);
    // Both register spellings.
    assert_eq!(instr_word("add r3, r1, r2"), 0x0012_3000);
}

#[test]
fn snippets_decode_back_to_the_source_text() {
    for t in [
        "ldctx $15,0,0,0,384",
        "ldfb $14,0,0,$5,28",
        "cbcast 0,0,0,2",
        "sbcb 0,0,0,1,0,0,16",
    ] {
        assert_eq!(Instr::decode(instr_word(t)).unwrap().to_string(), t);
    }
    for t in [
        "BYPAS r0 r1",
        "KEEPP",
        "INCMT r11 r11",
        "SUBAB r10 r6 r11",
        "PBRANEQ L1",
        "PTARG L1",
    ] {
        assert_eq!(Context::decode(ctx_word(t)).unwrap().to_string(), t);
    }
}
