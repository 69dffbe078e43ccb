//! `morpho disasm`: listings that re-assemble, context regions, bad images.

mod cli_common;
use cli_common::*;
use model::image::{MemoryImage, Segment};

#[test]
fn listing_reassembles_to_the_same_image() {
    let d = scratch("listing");
    let hex = sample_image(&d);
    let r = ok(&["disasm", s(&hex)]);
    let text = &r.stdout;
    for needle in [
        "ldctx $15,0,0,0,384",
        "ldfb $14,0,0,$5,28",
        "cbcast 0,0,0,2",
        "sbcb 0,0,0,1,0,0,16",
        "// row contexts 0x0064..0x01e4 (384 words)",
        "set 39,0 BYPAS r0 r1;",
        "set 20,0 INCMT r11 r11;",
        "set 21,0 SUBAB r10 r6 r11;",
        "set 22,0 PBRANEQ L1;",
        "set 23,0 PTARG L1;",
        "// column contexts",
        "bne $1, $0, L_0033",
    ] {
        assert!(text.contains(needle), "listing lacks {needle:?}:\n{text}");
    }
    let listing = d.join("listing.s");
    std::fs::write(&listing, text).unwrap();
    let back = d.join("back.hex");
    ok(&["asm", s(&listing), "-q", "-o", s(&back)]);
    let (a, b) = (
        MemoryImage::load(&hex).unwrap(),
        MemoryImage::load(&back).unwrap(),
    );
    assert_eq!(a.words().collect::<Vec<_>>(), b.words().collect::<Vec<_>>());
    assert_eq!(a.entry, b.entry);
}

#[test]
fn binary_images_need_explicit_regions() {
    let d = scratch("binregions");
    let bin = d.join("s.bin");
    asm_sample(&bin);
    let plain = ok(&["disasm", s(&bin)]).stdout;
    assert!(
        !plain.contains("set 39,0"),
        "no regions recorded in a binary image"
    );
    let r = ok(&[
        "disasm",
        s(&bin),
        "--contexts",
        "0x64:384",
        "--contexts",
        "0x1e4:16:col",
    ]);
    assert!(r.stdout.contains("set 39,0 BYPAS r0 r1;"));
    assert!(r
        .stdout
        .contains("// column contexts 0x01e4..0x01f4 (16 words)"));
    let r = ok(&["disasm", s(&bin), "--contexts", "0x64:384,0x1e4:16"]);
    assert!(r.stdout.contains("// column contexts"));
    let r = morpho(&["disasm", s(&bin), "--contexts", "0x64"]);
    assert_eq!(r.code, 2);
    assert!(
        r.stderr.contains("expected ADDR:WORDS[:row|col]"),
        "{}",
        r.stderr
    );
}

#[test]
fn ctx_source_reassembles() {
    let d = scratch("ctxsrc");
    let hex = sample_image(&d);
    let ctx = d.join("back.ctx");
    ok(&["disasm", s(&hex), "--ctx-source", "-o", s(&ctx)]);
    let text = std::fs::read_to_string(&ctx).unwrap();
    assert!(text.contains(".block col"), "{text}");
    let a = ok(&["asm", "--contexts-only", "kernels/asm/sample.ctx", "-q"]).stdout;
    let b = ok(&["asm", "--contexts-only", s(&ctx), "-q"]).stdout;
    assert_eq!(a, b);
}

#[test]
fn invalid_words_are_listed_with_the_reason() {
    let d = scratch("invalid");
    let img = MemoryImage {
        entry: 0,
        segments: vec![Segment {
            addr: 0,
            words: vec![0x7e00_0000, 0x7c00_0000, 0xffff_ffff],
        }],
    };
    let hex = d.join("x.hex");
    img.save(&hex, model::image::ImageFormat::Hex).unwrap();
    let r = ok(&["disasm", s(&hex)]);
    assert!(r.stdout.contains("halt"), "{}", r.stdout);
    assert!(r.stdout.contains(".word 0x7c000000"), "{}", r.stdout);
    assert!(
        r.stdout.contains("// 0x0001: invalid: unknown opcode 0x3e"),
        "{}",
        r.stdout
    );
    assert!(r.stdout.contains(".word 0xffffffff"), "{}", r.stdout);
}

#[test]
fn bad_images_exit_1() {
    let d = scratch("badimg");
    let f = d.join("bad.hex");
    std::fs::write(&f, "@0\n12345678\nnothex\n").unwrap();
    let r = morpho(&["disasm", s(&f)]);
    assert_eq!(r.code, 1);
    assert_eq!(
        r.stderr,
        format!(
            "error: {}:3:1: expected a hex word of 1..8 digits, found 'nothex'\n",
            s(&f)
        )
    );
    let b = d.join("bad.bin");
    std::fs::write(&b, b"MPHO\x01\0\0\0\0\0\0\0\x05\0\0\0").unwrap();
    let r = morpho(&["disasm", s(&b)]);
    assert_eq!(r.code, 1);
    assert!(r.stderr.contains("byte 16: truncated"), "{}", r.stderr);
    let r = morpho(&["disasm", "no/such.hex"]);
    assert_eq!(r.code, 1);
}
