//! Malformed memory images (hex text and `MPHO` binary): every case's exact `file:line:col`
//! or byte-offset message and exit status 1 through `morpho run`, and the same messages
//! from `morpho disasm` (which does not load the image into a memory, so it accepts the
//! two images that are only too big for the default memory).

mod cli_common;
use cli_common::*;

const IMAGE: &[Case] = &[
    ("address_overflow.bin", &[": byte 16: segment at 0xfffffffe (3 words) runs past address 0xffffffff"]),
    ("address_overflow.hex", &[":3:1: word '00000002' past address 0xffffffff (the last word address)"]),
    ("bad_address.hex", &[":1:1: expected '@' and a hex address of 1..8 digits, found '@zz'"]),
    ("bad_entry.hex", &[":1:10: expected '// entry 0xADDR' (up to 8 hex digits), found '0xnope'"]),
    ("bad_hex_digit.hex", &[":4:1: expected a hex word of 1..8 digits, found '0000000g'"]),
    ("bad_version.bin", &[": byte 4: unsupported version 2 (expected 1)"]),
    ("forged_segment_count.bin", &[": byte 28: truncated: expected the address of segment 1, the file has 28 bytes"]),
    ("huge_segment_length.bin", &[": byte 24: truncated: segment 0 at 0x0 declares 4294967295 words, the file has 24 bytes"]),
    ("not_utf8.hex", &[": byte 12: neither a binary image (no 'MPHO' magic) nor UTF-8 hex text"]),
    ("odd_size.bin", &[": byte 28: 3 trailing bytes after the last segment"]),
    ("overlap.bin", &[": byte 40: segments 0x0..0x4 and 0x3..0x4 overlap (a word defined twice)"]),
    ("overlap.hex", &[":4:1: segments 0x0..0x4 and 0x2..0x3 overlap (a word defined twice)"]),
    ("too_big_for_memory.bin", &[": image segment at 0xffffe (4 words) does not fit a memory of 1048576 words (--mem-words sets the size)"]),
    ("too_big_for_memory.hex", &[": image segment at 0xffff0 (32 words) does not fit a memory of 1048576 words (--mem-words sets the size)"]),
    ("truncated_header.bin", &[": byte 4: truncated: expected the version, the file has 6 bytes"]),
    ("truncated_segment.bin", &[": byte 24: truncated: segment 0 at 0x0 declares 3 words, the file has 30 bytes"]),
    ("underscore_first.hex", &[":2:1: expected a hex word of 1..8 digits, found '_1234'"]),
    ("word_too_long.hex", &[":2:1: expected a hex word of 1..8 digits, found '123456789'"]),
];

#[test]
fn image_corpus_run() {
    check("image", &["run"], IMAGE);
}

#[test]
fn image_corpus_disasm() {
    for (file, lines) in IMAGE {
        let path = format!("testbench/tests/corpus/image/{file}");
        let r = morpho(&["disasm", &path]);
        if file.starts_with("too_big_for_memory") {
            assert_eq!(r.code, 0, "{path}: {}", r.stderr);
            continue;
        }
        let want: String = lines
            .iter()
            .map(|l| format!("error: {path}{l}\n"))
            .collect();
        assert_eq!((r.code, r.stderr), (1, want), "{path}");
    }
}

/// A bigger memory takes the image that did not fit; the program (zero words are `nop`s)
/// then runs into the cycle limit: exit 1 with the limit named.
#[test]
fn mem_words_makes_room_and_max_cycles_stops() {
    let path = "testbench/tests/corpus/image/too_big_for_memory.hex";
    let r = morpho(&["run", path, "--mem-words", "2097152", "--max-cycles", "10"]);
    assert_eq!(r.code, 1, "{}", r.stderr);
    assert!(
        r.stdout
            .starts_with("cycle limit reached: 10 cycles without halt, pc 0xa\n"),
        "{}",
        r.stdout
    );
    assert_eq!(
        r.stderr,
        format!(
            "error: {path}: no halt within 10 cycles (raise --max-cycles if the program is \
             meant to run longer)\n"
        )
    );
}
