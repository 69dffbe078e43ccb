//! Malformed assembly (context files and TinyRISC programs): every case's exact
//! `file:line:col` messages (all of them, in order) and exit status 1 through `morpho asm`.

mod cli_common;
use cli_common::*;

const CTX: &[Case] = &[
    ("bad_block.ctx", &[":1:8: expected 'row' or 'col' after .block, found 'diagonal'"]),
    ("bad_condition.ctx", &[":1:25: expected a condition (AL, EQ, NE, LT, GE, GT, LE, NV), found 'QQ'"]),
    ("bad_constant.ctx", &[":1:22: constant out of range: expected -2048..2047, found 99999"]),
    ("bad_register.ctx", &[":1:15: expected a register r0..r15, found 'r16'"]),
    ("bad_shift.ctx", &[":1:26: shift amount out of range: expected 1..15, found 16"]),
    ("ctx_out_of_range.ctx", &[":1:5: context index out of range: expected 0..63, found 64"]),
    ("duplicate.ctx", &[":2:1: context 0, line 0 of the row block is already defined at line 1"]),
    ("labels_exhausted.ctx", &[":17:16: no pseudo-branch tag left for label 'lab16': 16 tags (L0..L15) exist, 0 used as L<n> and 16 by names"]),
    ("line_out_of_range.ctx", &[":1:7: line (set) out of range: expected 0..7, found 8"]),
    ("missing_semicolon.ctx", &[":1:23: expected ';' to end the statement, found end of line"]),
    ("not_utf8.ctx", &[":2:9: not UTF-8 text: invalid byte 0xff at byte offset 32"]),
    ("several_errors.ctx", &[
        ":1:9: unknown RC operation 'ADDXY' (did you mean 'ADDAB'?)",
        ":3:5: context index out of range: expected 0..63, found 99",
    ]),
    ("unicode_column.ctx", &[":2:16: unexpected character 'é' (U+00E9): names, mnemonics and operands are ASCII"]),
    ("unknown_op.ctx", &[":1:9: unknown RC operation 'ADDXY' (did you mean 'ADDAB'?)"]),
];

const PROGRAM: &[Case] = &[
    ("bad_mem_operand.s", &[":1:12: expected a register $0..$15, found '$x'"]),
    ("bad_number.s", &[":1:16: malformed hex number '0x1g'"]),
    ("bad_register.s", &[":1:11: expected a register $0..$15, found '$16'"]),
    ("branch_too_far.s", &[":3:14: branch target out of reach: offset -40002 outside -32768..32767 ('a')"]),
    ("division_by_zero.s", &[":1:12: division by zero"]),
    ("duplicate_label.s", &[":2:1: duplicate symbol 'a': already defined at line 1"]),
    ("entry_undefined.s", &[":1:10: unknown symbol 'start'"]),
    ("equ_forward.s", &[":1:11: unknown symbol 'B' (.org, .space and .equ may only use symbols defined above them)"]),
    ("imm_out_of_range.s", &[":1:16: immediate out of range: expected -32768..32767, found 40000"]),
    ("ldctx_count.s", &[":1:18: count out of range: expected 0..4095, found 4096"]),
    ("missing_operand.s", &[":1:13: missing operand '$rt': add takes $rd, $rs, $rt"]),
    ("not_utf8.s", &[":2:21: not UTF-8 text: invalid byte 0xe9 at byte offset 26"]),
    ("nul_byte.s", &[":2:5: unexpected character '\\u{0}' (U+0000): names, mnemonics and operands are ASCII"]),
    ("org_overflow.s", &[":2:2: the program runs past word address 0xffffffff"]),
    ("overlapping_org.s", &[":4:1: code at 0x1..0x3 overlaps code at 0x0..0x3 (check the .org directives)"]),
    ("shift_overflow.s", &[":1:18: shift count outside 0..63"]),
    ("space_huge.s", &[":1:10: .space count out of range: expected 0..16777216, found 2147483647"]),
    ("trailing_garbage.s", &[":1:18: expected ',' or the end of the line, found '$4'"]),
    ("unbalanced_paren.s", &[":1:20: expected ')', found end of line"]),
    ("undefined_symbol.s", &[":1:15: unknown symbol 'nowhere'"]),
    ("unicode_column.s", &[":2:9: unexpected character 'é' (U+00E9): names, mnemonics and operands are ASCII"]),
    ("unknown_mnemonic.s", &[":1:7: unknown instruction 'addx' (did you mean 'add'?)"]),
    ("word_out_of_range.s", &[":1:9: word out of range: expected -0x80000000..0xffffffff, found 0x100000000"]),
];

#[test]
fn context_corpus() {
    check("ctx", &["asm", "--contexts-only"], CTX);
}

#[test]
fn program_corpus() {
    check("asm", &["asm"], PROGRAM);
}
