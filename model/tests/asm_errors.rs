//! Malformed sources: every diagnostic names file:line:col, the token and what was expected.

use model::asm::{assemble_contexts, assemble_kernel, assemble_program, Source};

/// The first diagnostic of a failing program, as printed.
fn prog_err(src: &str) -> String {
    match assemble_program(src, "k.s", 0, &[]) {
        Ok(p) => panic!("assembled: {p:?}"),
        Err(e) => e.first().to_string(),
    }
}

fn ctx_err(src: &str) -> String {
    match assemble_contexts(src, "kernel.ctx") {
        Ok(c) => panic!("assembled: {:?}", c.defs),
        Err(e) => e.first().to_string(),
    }
}

#[test]
fn context_bad_register() {
    assert_eq!(
        ctx_err("// header\nset 1,0 ADDAB r1 r2 r3;\nset 2,0 SUBAB r1 r2 r16;"),
        "kernel.ctx:3:21: expected a register r0..r15, found 'r16'"
    );
    let e = assemble_contexts("set 2,0 SUBAB r1 r2 r16;", "kernel.ctx").unwrap_err();
    assert_eq!(e.first().token, "r16");
}

#[test]
fn context_bad_mnemonic_suggests() {
    assert_eq!(
        ctx_err("set 0,0 SUBBB r1 r2 r3;"),
        "kernel.ctx:1:9: unknown RC operation 'SUBBB' (did you mean 'SUBAB'?)"
    );
}

#[test]
fn context_missing_semicolon() {
    assert_eq!(
        ctx_err("set 0,0 BYPAS r0 r1\nset 0,1 KEEPP;"),
        "kernel.ctx:1:20: expected ';' to end the statement, found end of line"
    );
    assert_eq!(
        ctx_err("set 0,0 BYPAS r0 r1 set 0,1 KEEPP;"),
        "kernel.ctx:1:21: expected '<<n', '>>n', 'nout', '?CC', ';', found 'set'"
    );
}

#[test]
fn context_ranges() {
    assert_eq!(
        ctx_err("set 64,0 KEEPP;"),
        "kernel.ctx:1:5: context index out of range: expected 0..63, found 64"
    );
    assert_eq!(
        ctx_err("set 1,8 KEEPP;"),
        "kernel.ctx:1:7: line (set) out of range: expected 0..7, found 8"
    );
    assert_eq!(
        ctx_err("set 1,0 ADDAB r1 r2 #2048;"),
        "kernel.ctx:1:22: constant out of range: expected -2048..2047, found 2048"
    );
    assert_eq!(
        ctx_err("set 1,0 MULAB r1 r2 r3 >>16;"),
        "kernel.ctx:1:26: shift amount out of range: expected 1..15, found 16"
    );
    assert_eq!(
        ctx_err("set 1,0 PTARG L16;"),
        "kernel.ctx:1:15: pseudo-branch label out of range: expected L0..L15, found 'L16'"
    );
    assert_eq!(
        ctx_err("set 1,0 ZSTOR r10 #256;"),
        "kernel.ctx:1:20: position mask out of range: expected 0..255, found 256"
    );
}

#[test]
fn context_operand_kinds() {
    assert_eq!(
        ctx_err("set 1,0 ADDAB r1 FBB r2;"),
        "kernel.ctx:1:18: 'FBB' is not an A source; expected an A source (r0..r15, N, S, E, W, \
         QR0..QR3, QC0..QC3, XR, XC, FBA, OUT)"
    );
    assert_eq!(
        ctx_err("set 1,0 ADDAB r1 r2 QR0;"),
        "kernel.ctx:1:21: 'QR0' is not a B source; expected a B operand (r0..r15, N, S, E, W, \
         FBA, FBB, OUT or #k)"
    );
    assert_eq!(
        ctx_err("set 1,0 ADDAB r1 r2 #3 <<2;"),
        "kernel.ctx:1:24: a constant B operand (#k) takes no output shift"
    );
    assert_eq!(
        ctx_err("set 1,0 ADDAB out r2 r3 nout;"),
        "kernel.ctx:1:25: 'nout' needs a register destination (with 'out' nothing would be written)"
    );
    assert_eq!(
        ctx_err("set 1,0 DIVST r1 r2 nout;"),
        "kernel.ctx:1:9: invalid context: DIVST: DIVST keeps its state in the output register: wo must be set"
    );
    assert_eq!(
        ctx_err("set 1,0 PBRANEQ L1 ?NE;"),
        "kernel.ctx:1:20: PBRAN takes its condition in the mnemonic (e.g. PBRANEQ L1), not as ?CC"
    );
    assert_eq!(
        ctx_err("set 1,0 KEEPP ?EQ;"),
        "kernel.ctx:1:15: KEEPP cannot be predicated"
    );
    assert_eq!(
        ctx_err("set 1,0 CMPAB r1 r2 <<1;"),
        "kernel.ctx:1:21: CMPAB has no output shift"
    );
}

#[test]
fn context_duplicates_and_directives() {
    assert_eq!(
        ctx_err("set 3,1 KEEPP;\n\nset 3,1 INCMT r1 r1;"),
        "kernel.ctx:3:1: context 3, line 1 of the row block is already defined at line 1"
    );
    // The same slot in the other block is fine.
    assert!(assemble_contexts("set 3,1 KEEPP;\n.block col\nset 3,1 KEEPP;", "k.ctx").is_ok());
    assert_eq!(
        ctx_err(".blok row"),
        "kernel.ctx:1:1: unknown directive '.blok' (expected .block row|col)"
    );
    assert_eq!(
        ctx_err(".block diagonal"),
        "kernel.ctx:1:8: expected 'row' or 'col' after .block, found 'diagonal'"
    );
    assert_eq!(
        ctx_err("BYPAS r0 r1;"),
        "kernel.ctx:1:1: expected 'set CTX,LINE CONTEXT;' or a .block directive, found 'BYPAS'"
    );
}

#[test]
fn context_too_many_symbolic_labels() {
    let mut src = String::new();
    for k in 0..17 {
        src.push_str(&format!("set {k},0 PTARG name{k};\n"));
    }
    let e = assemble_contexts(&src, "kernel.ctx").unwrap_err();
    let d = e.first();
    assert_eq!((d.line, d.col, d.token.as_str()), (17, 16, "name16"));
    assert!(
        d.message
            .starts_with("no pseudo-branch tag left for label 'name16'"),
        "{d}"
    );
}

#[test]
fn context_reports_every_bad_line() {
    let e = assemble_contexts("set 0,0 FOO;\nset 1,0 KEEPP;\nset 2,0 BAR;", "k.ctx").unwrap_err();
    let lines: Vec<usize> = e.diagnostics.iter().map(|d| d.line).collect();
    assert_eq!(lines, [1, 3]);
    assert_eq!(e.to_string().lines().count(), 2);
}

#[test]
fn program_bad_register() {
    assert_eq!(
        prog_err("main:\n    add $1, $2, $16\n"),
        "k.s:2:17: expected a register $0..$15, found '$16'"
    );
    assert_eq!(
        prog_err("    add $1, $2, 5"),
        "k.s:1:17: expected a register $0..$15 for $rt, found '5'"
    );
}

#[test]
fn program_bad_mnemonic() {
    assert_eq!(
        prog_err("  addd $1, $2, $3"),
        "k.s:1:3: unknown instruction 'addd' (did you mean 'add'?)"
    );
}

#[test]
fn program_ranges() {
    assert_eq!(
        prog_err("  addi $1, $0, 40000"),
        "k.s:1:16: immediate out of range: expected -32768..32767, found 40000"
    );
    assert_eq!(
        prog_err("  ori $1, $0, -1"),
        "k.s:1:15: immediate out of range: expected 0x0..0xffff, found -1"
    );
    assert_eq!(
        prog_err("  slli $1, $1, 32"),
        "k.s:1:16: shift amount out of range: expected 0..31, found 32"
    );
    assert_eq!(
        prog_err("  ldctx $15,8,0,0,384"),
        "k.s:1:13: set out of range: expected 0..7, found 8"
    );
    assert_eq!(
        prog_err("  cbcast 0,0,0,64"),
        "k.s:1:16: ctx out of range: expected 0..63, found 64"
    );
    assert_eq!(
        prog_err("  sbcb 0,0,0,1,0,0,2048"),
        "k.s:1:20: addr out of range: expected 0..2047, found 2048"
    );
    assert_eq!(
        prog_err("  cbcast 3,0,0,2"),
        "k.s:1:10: with scope 0 (all lines) the line must be 0, found 3 (use scope 1 for one line)"
    );
    assert_eq!(
        prog_err("  .equ BIG, 0x10000\n  j BIG"),
        "k.s:2:5: jump target out of range: expected 0x0..0xffff, found 0x10000 ('BIG')"
    );
}

#[test]
fn program_operand_counts() {
    assert_eq!(
        prog_err("  ldctx $15,0,0,0"),
        "k.s:1:18: missing operand 'count': ldctx takes $rs, set, block, ctx, count"
    );
    assert_eq!(
        prog_err("  halt $1"),
        "k.s:1:8: unexpected operand '$1': halt takes no operands"
    );
}

#[test]
fn program_labels() {
    assert_eq!(
        prog_err("loop: nop\n  j lop\n"),
        "k.s:2:5: unknown symbol 'lop' (did you mean 'loop'?)"
    );
    assert_eq!(
        prog_err("a: nop\na: nop\n"),
        "k.s:2:1: duplicate symbol 'a': already defined at line 1"
    );
    assert_eq!(
        prog_err("  addi $15, $0, __ctx_row_base"),
        "k.s:1:17: unknown symbol '__ctx_row_base' (the context layout symbols exist only when \
         a context file is assembled with the program)"
    );
    assert_eq!(
        prog_err("r3: nop"),
        "k.s:1:1: 'r3' cannot be a label (it reads as a register)"
    );
}

#[test]
fn program_directives_and_syntax() {
    assert_eq!(
        prog_err("  .wrod 1"),
        "k.s:1:3: unknown directive '.wrod' (did you mean '.word'?) (expected .org, .word, \
         .space, .entry or .equ)"
    );
    assert_eq!(
        prog_err("  .equ X, Y + 1\n  .equ Y, 2"),
        "k.s:1:11: unknown symbol 'Y' (.org, .space and .equ may only use symbols defined above them)"
    );
    assert_eq!(
        prog_err("  add $1 $2, $3"),
        "k.s:1:10: expected ',' or the end of the line, found '$2'"
    );
    assert_eq!(
        prog_err("  # comment?"),
        "k.s:1:3: expected a label, instruction or directive, found '#' ('#' does not start a \
         comment: use // or ;)"
    );
    assert_eq!(prog_err("  .word 1 / 0"), "k.s:1:11: division by zero");
    assert_eq!(
        prog_err("  .word 0x1_0000_0000"),
        "k.s:1:9: word out of range: expected -0x80000000..0xffffffff, found 0x1_0000_0000"
    );
    assert_eq!(
        prog_err("  .org 0x10\n  nop\n  .org 0x10\n  nop"),
        "k.s:4:1: code at 0x10..0x11 overlaps code at 0x10..0x11 (check the .org directives)"
    );
    assert_eq!(
        prog_err("  .entry 5\n  nop"),
        "k.s:1:10: entry 0x5 is not inside the program"
    );
}

#[test]
fn branches_out_of_reach() {
    let e = prog_err("  beq $1, $2, far\n  .org 0x9000\nfar: halt");
    assert_eq!(
        e,
        "k.s:1:15: branch target out of reach: offset 36863 outside -32768..32767 ('far')"
    );
}

#[test]
fn kernel_overlap_names_both() {
    let mut prog = String::new();
    for _ in 0..0x70 {
        prog.push_str("  nop\n");
    }
    let e =
        assemble_kernel(&prog, "big.s", Some(Source::new("k.ctx", "set 0,0 KEEPP;"))).unwrap_err();
    assert_eq!(
        e.first().to_string(),
        "big.s:101:1: program 'big.s' at 0x0000..0x0070 overlaps row contexts of 'k.ctx' at \
         0x0064..0x006c (move the code with .org or the contexts with the context base option)"
    );
}

#[test]
fn kernel_reports_both_files() {
    let e =
        assemble_kernel("  foo", "p.s", Some(Source::new("c.ctx", "set 0,0 BAR;"))).unwrap_err();
    let files: Vec<&str> = e.diagnostics.iter().map(|d| d.file.as_str()).collect();
    assert_eq!(files, ["c.ctx", "p.s"]);
}

#[test]
fn crlf_and_byte_order_mark_are_accepted() {
    assert!(assemble_contexts("\u{feff}set 0,0 KEEPP;\r\nset 0,1 INC r1 r1;\r\n", "w.ctx").is_ok());
    let p = assemble_program("\u{feff}main: nop\r\n  j main\r\n", "w.s", 0, &[]).unwrap();
    assert_eq!(p.segments[0].words.len(), 2);
    assert_eq!(
        prog_err("  nop\r\n  add $1, $2\r\n"),
        "k.s:2:13: missing operand '$rt': add takes $rd, $rs, $rt"
    );
}
