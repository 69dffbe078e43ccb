//! `morpho asm`: the sample kernel, output formats, errors and exit codes.

mod cli_common;
use cli_common::*;
use model::image::MemoryImage;
use model::isa::{Context, Instr, Mop, Opc, RcOp};
use std::collections::HashSet;

#[test]
fn sample_assembles_and_covers_the_isa() {
    let d = scratch("sample");
    let hex = d.join("sample.hex");
    let r = ok(&[
        "asm",
        "kernels/asm/sample.s",
        "--contexts",
        "kernels/asm/sample.ctx",
        "-o",
        s(&hex),
    ]);
    assert!(
        r.stderr.contains("row contexts 0x0064..0x01e4"),
        "{}",
        r.stderr
    );
    let img = MemoryImage::load(&hex).unwrap();
    assert_eq!(img.entry, 0);
    // Program: words 0..0x64, every TinyRISC instruction (and so every Instr variant).
    let mut names = HashSet::new();
    let mut variants = HashSet::new();
    for a in 0..0x64 {
        let Some(w) = img.get(a) else { break };
        let i = Instr::decode(w).unwrap_or_else(|e| panic!("{a:#x}: {w:#010x}: {e}"));
        names.insert(i.mnemonic());
        variants.insert(std::mem::discriminant(&i));
    }
    let mut want: Vec<&str> = Opc::ALL.iter().map(|o| o.name()).collect();
    want.extend(Opc::ALL.iter().filter(|o| o.is_alu_i()).map(|o| o.name_i()));
    want.extend(Mop::ALL.iter().map(|m| m.name()));
    for n in want {
        assert!(names.contains(n), "sample.s does not use {n}");
    }
    assert_eq!(variants.len(), 24);
    // Contexts: 0x64 .. 0x1f4, every RC operation.
    let ops: HashSet<RcOp> = (0x64..0x1f4)
        .map(|a| Context::decode(img.get(a).unwrap()).unwrap().op)
        .collect();
    for op in RcOp::ALL {
        assert!(
            ops.contains(op),
            "sample.ctx does not use {}",
            op.mnemonic()
        );
    }
}

#[test]
fn binary_output_matches_hex() {
    let d = scratch("bin");
    let (hex, bin, forced) = (d.join("a.hex"), d.join("a.bin"), d.join("a.img"));
    let args = [
        "asm",
        "kernels/asm/sample.s",
        "-c",
        "kernels/asm/sample.ctx",
        "-q",
        "-o",
    ];
    let r = ok(&[&args[..], &[s(&hex)]].concat());
    assert_eq!(r.stderr, "", "--quiet");
    ok(&[&args[..], &[s(&bin)]].concat());
    ok(&[&args[..], &[s(&forced), "--format", "bin"]].concat());
    let bytes = std::fs::read(&bin).unwrap();
    assert_eq!(&bytes[..4], b"MPHO");
    assert_eq!(std::fs::read(&forced).unwrap(), bytes);
    assert_eq!(
        MemoryImage::load(&bin).unwrap(),
        MemoryImage::load(&hex).unwrap()
    );
}

#[test]
fn stdout_and_contexts_only() {
    let r = ok(&["asm", "--contexts-only", "kernels/asm/sample.ctx"]);
    let img = MemoryImage::from_hex(&r.stdout).unwrap();
    assert_eq!(img.segments.len(), 2);
    assert_eq!(img.segments[0].addr, 0x64);
    assert_eq!(img.segments[0].words.len(), 384);
    let r = ok(&[
        "asm",
        "--contexts-only",
        "kernels/asm/sample.ctx",
        "--ctx-base",
        "0x200",
        "--col-base",
        "1000",
    ]);
    let img = MemoryImage::from_hex(&r.stdout).unwrap();
    assert_eq!((img.segments[0].addr, img.segments[1].addr), (0x200, 1000));
}

#[test]
fn assembly_errors_exit_1_with_locations() {
    let d = scratch("errors");
    let prog = d.join("bad.s");
    std::fs::write(&prog, "main:\n  add $1, $2, $16\n  frob $1\n").unwrap();
    let ctx = d.join("bad.ctx");
    std::fs::write(&ctx, "set 1,0 ADDAB r1 r2 r3\n").unwrap();
    let r = morpho(&[
        "asm",
        s(&prog),
        "--contexts",
        s(&ctx),
        "-o",
        s(&d.join("x.hex")),
    ]);
    assert_eq!(r.code, 1);
    let p = s(&prog);
    let c = s(&ctx);
    assert_eq!(
        r.stderr,
        format!(
            "error: {c}:1:23: expected ';' to end the statement, found end of line\n\
             error: {p}:2:15: expected a register $0..$15, found '$16'\n\
             error: {p}:3:3: unknown instruction 'frob'\n"
        )
    );
    assert!(!d.join("x.hex").exists(), "no output on failure");
}

#[test]
fn listing_flag_prints_the_disassembly() {
    let d = scratch("listing-flag");
    let hex = d.join("s.hex");
    let r = ok(&[
        "asm",
        "kernels/asm/sample.s",
        "-c",
        "kernels/asm/sample.ctx",
        "-o",
        s(&hex),
        "--listing",
    ]);
    assert!(r.stdout.contains("ldctx $15,0,0,0,384"), "{}", r.stdout);
    assert!(r.stdout.contains("set 39,0 BYPAS r0 r1;"), "{}", r.stdout);
    let r2 = ok(&["disasm", s(&hex)]);
    assert_eq!(r.stdout, r2.stdout);
    // --listing needs -o: the image would otherwise share stdout with it.
    assert_eq!(
        morpho(&["asm", "kernels/asm/sample.s", "--listing"]).code,
        2
    );
}

#[test]
fn missing_files_exit_1() {
    let r = morpho(&["asm", "no/such/file.s"]);
    assert_eq!(r.code, 1);
    assert!(
        r.stderr.starts_with("error: no/such/file.s: cannot read:"),
        "{}",
        r.stderr
    );
}

#[test]
fn usage_errors_exit_2() {
    for args in [
        &["asm"][..],
        &["asm", "kernels/asm/sample.s", "--frobnicate"],
        &["asm", "kernels/asm/sample.s", "-o", "out.elf"],
        &[
            "asm",
            "kernels/asm/sample.s",
            "--contexts-only",
            "kernels/asm/sample.ctx",
        ],
        &["asm", "kernels/asm/sample.s", "--ctx-base", "0xzz"],
        &["nosuchcommand"],
    ] {
        let r = morpho(args);
        assert_eq!(r.code, 2, "{args:?}: {}", r.stderr);
        assert!(r.stderr.contains("error"), "{args:?}: {}", r.stderr);
    }
}

#[test]
fn help_everywhere() {
    for args in [
        &["--help"][..],
        &["asm", "--help"],
        &["disasm", "--help"],
        &["help", "asm"],
    ] {
        let r = ok(args);
        assert!(r.stdout.contains("Usage: morpho"), "{args:?}: {}", r.stdout);
    }
    assert!(ok(&["--help"]).stdout.contains("Exit status:"));
    assert!(ok(&["--version"]).stdout.starts_with("morpho "));
}
