//! Nothing panics, whatever the input: random text, random bytes, and valid sources with
//! random edits, through every assembler, reader and disassembler.

use model::asm::{
    assemble_contexts, assemble_program, build_kernel, listing, parse_context, parse_instr,
    CtxRegion, KernelOptions, Source,
};
use model::image::MemoryImage;
use proptest::prelude::*;

const SAMPLE_S: &str = include_str!("../../kernels/asm/sample.s");
const SAMPLE_CTX: &str = include_str!("../../kernels/asm/sample.ctx");

/// Characters that matter to the lexers, plus a little of everything else.
fn source_text() -> impl Strategy<Value = String> {
    prop_oneof![
        any::<String>(),
        "[ -~\\n\\té$#;:,()<>?]{0,200}",
        prop::collection::vec(
            prop_oneof![
                Just("set "),
                Just("39,0 "),
                Just("BYPAS "),
                Just("r1 "),
                Just("#-5 "),
                Just(";"),
                Just("\n"),
                Just("PBRANEQ "),
                Just("L1 "),
                Just("name "),
                Just("?EQ "),
                Just("<<3 "),
                Just(".block col\n"),
                Just("nout "),
                Just("out "),
                Just("add "),
                Just("$1, "),
                Just("lab: "),
                Just(".org 0x10\n"),
                Just(".word "),
                Just("lab"),
                Just("("),
                Just(")"),
                Just("-"),
                Just("0x"),
                Just("99999999999999999999"),
                Just(".equ X, "),
                Just("X"),
                Just(".space 3\n"),
                Just(".entry lab\n"),
                Just("li $2, "),
                Just("beq $1, $2, "),
                Just("sbcb 0,0,0,1,0,0,16"),
                Just("//"),
                Just("~"),
                Just("*"),
                Just("<<"),
            ],
            0..60,
        )
        .prop_map(|v| v.concat()),
    ]
}

#[derive(Clone, Debug)]
enum Edit {
    Delete(usize, usize),
    Insert(usize, char),
    DupLine(usize),
    Swap(usize, usize),
}

fn edits() -> impl Strategy<Value = Vec<Edit>> {
    prop::collection::vec(
        prop_oneof![
            (any::<usize>(), 0usize..20).prop_map(|(a, n)| Edit::Delete(a, n)),
            (
                any::<usize>(),
                prop_oneof![
                    any::<char>(),
                    "[ -~]".prop_map(|s| s.chars().next().unwrap_or(' '))
                ]
            )
                .prop_map(|(a, c)| Edit::Insert(a, c)),
            any::<usize>().prop_map(Edit::DupLine),
            (any::<usize>(), any::<usize>()).prop_map(|(a, b)| Edit::Swap(a, b)),
        ],
        1..6,
    )
}

fn mutate(src: &str, edits: &[Edit]) -> String {
    let mut chars: Vec<char> = src.chars().collect();
    for e in edits {
        let n = chars.len().max(1);
        match *e {
            Edit::Delete(a, len) => {
                let a = a % n;
                let b = (a + len).min(chars.len());
                if a < b {
                    chars.drain(a..b);
                }
            }
            Edit::Insert(a, c) => chars.insert(a % (chars.len() + 1), c),
            Edit::DupLine(a) => {
                let s: String = chars.iter().collect();
                let lines: Vec<&str> = s.lines().collect();
                if !lines.is_empty() {
                    let k = a % lines.len();
                    let mut v: Vec<&str> = lines.clone();
                    v.insert(k, lines[k]);
                    chars = v.join("\n").chars().collect();
                }
            }
            Edit::Swap(a, b) => {
                if !chars.is_empty() {
                    let (a, b) = (a % chars.len(), b % chars.len());
                    chars.swap(a, b);
                }
            }
        }
    }
    chars.into_iter().collect()
}

fn exercise(prog: &str, ctx: &str) {
    let _ = assemble_contexts(ctx, "f.ctx");
    let _ = assemble_program(prog, "f.s", 0, &[("__ctx_row_base", 0x64)]);
    let _ = parse_context(prog.lines().next().unwrap_or(""));
    let _ = parse_instr(prog.lines().next().unwrap_or(""));
    if let Ok(k) = build_kernel(
        Some(Source::new("f.s", prog)),
        Some(Source::new("f.ctx", ctx)),
        &KernelOptions::default(),
    ) {
        let text = listing(&k.image, &k.regions());
        // A listing always re-assembles to the same words.
        let back = assemble_program(&text, "listing.s", 0, &[]).expect("listing re-assembles");
        let img = MemoryImage {
            entry: back.entry,
            segments: back.segments,
        };
        let got: Vec<(u32, u32)> = img.words().collect();
        let want: Vec<(u32, u32)> = k.image.words().collect();
        assert!(
            got == want,
            "listing does not re-assemble to the image:\n{text}"
        );
        assert_eq!(img.entry, k.image.entry);
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(1500))]

    #[test]
    fn random_text_never_panics(a in source_text(), b in source_text()) {
        exercise(&a, &b);
        exercise(&b, &a);
    }

    #[test]
    fn mutated_samples_never_panic(e1 in edits(), e2 in edits()) {
        exercise(&mutate(SAMPLE_S, &e1), &mutate(SAMPLE_CTX, &e2));
    }

    #[test]
    fn image_readers_never_panic(bytes in prop::collection::vec(any::<u8>(), 0..200), text in source_text()) {
        let _ = MemoryImage::from_bytes(&bytes);
        let _ = MemoryImage::from_hex(&text);
        let mut magic = b"MPHO\x01\0\0\0".to_vec();
        magic.extend_from_slice(&bytes);
        let _ = MemoryImage::from_bytes(&magic);
        let _ = CtxRegion::parse(&text, model::isa::RowCol::Row);
    }

    #[test]
    fn listing_of_random_images_reassembles(words in prop::collection::vec(any::<u32>(), 0..64), addr in 0u32..0x1000, rlen in 0u32..40) {
        let image = MemoryImage { entry: addr, segments: vec![model::image::Segment { addr, words }] };
        let regions = [CtxRegion { block: model::isa::RowCol::Row, addr: addr + 8, words: rlen }];
        let text = listing(&image, &regions);
        let back = assemble_program(&text, "l.s", 0, &[]).map_err(|e| e.to_string());
        prop_assert!(back.is_ok(), "{}\n{}", text, back.unwrap_err());
        let back = back.unwrap();
        let got: Vec<u32> = back.segments.iter().flat_map(|s| s.words.clone()).collect();
        let want: Vec<u32> = image.segments.iter().flat_map(|s| s.words.clone()).collect();
        prop_assert_eq!(got, want);
    }
}

/// A large `.space` (found by the fuzzer: 8 Mi words listed a line each took longer than its
/// time limit) lists as one `.space N` line and still re-assembles to the same words.
#[test]
fn a_large_space_lists_as_one_line() {
    let prog = "  .space 0x7fffff\n halt\n";
    let k = build_kernel(
        Some(Source::new("f.s", prog)),
        None,
        &KernelOptions::default(),
    )
    .expect("assembles");
    let text = listing(&k.image, &k.regions());
    assert!(text.lines().count() < 10, "{text}");
    assert!(text.contains(".space 8388607"), "{text}");
    exercise(prog, "");
    // Short runs of zeros stay word by word, and a label inside a run splits it.
    exercise("  .space 3\n halt\n", "");
    exercise("  .space 40\nx: .space 40\n beq $0, $0, x\n halt\n", "");
}
