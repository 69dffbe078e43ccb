//! Bad input on the all-RTL system from the command line: a program that runs off memory
//! (fetch, `lw`, `sw`), an illegal instruction and a program that does not halt give
//! `morpho run --engine rtl` (the model takes no part) and `--engine lockstep` (the system
//! lockstep) the model's error, cycle and pc, and exit status; never a hang. And `fuzz-equiv
//! --focus risc` runs TinyRISC programs under the system lockstep. Cost: about 20 s.

mod cli_common;
use cli_common::*;
use model::isa::Instr;

/// `text` assembled into DIR/NAME.hex.
fn image(d: &std::path::Path, name: &str, text: &str) -> String {
    let (src, hex) = (d.join(format!("{name}.s")), d.join(format!("{name}.hex")));
    std::fs::write(&src, text).unwrap();
    ok(&["asm", s(&src), "-o", s(&hex), "-q"]);
    s(&hex).to_string()
}

/// `morpho run IMAGE --engine E ARGS…` on the model, the all-RTL system and the system
/// lockstep: the same exit status 1 and the same error, which contains `want`.
fn same_error_everywhere(img: &str, args: &[&str], want: &str) {
    let run = |engine: &str| {
        let mut a = vec!["run", img, "--engine", engine];
        a.extend_from_slice(args);
        morpho(&a)
    };
    let m = run("model");
    assert_eq!(m.code, 1, "{}", m.stderr);
    assert!(m.stderr.contains(want), "model: {}", m.stderr);
    for engine in ["rtl", "lockstep"] {
        let r = run(engine);
        assert_eq!(r.code, 1, "{engine}: {}", r.stderr);
        assert_eq!(r.stderr, m.stderr, "{engine} differs from the model");
    }
}

#[test]
fn running_off_memory_gives_the_models_error_on_the_system() {
    let d = scratch("system-off-memory");
    let mem = ["--mem-words", "1024"];
    // The fetch: a jump past the end of a 1024-word memory.
    let img = image(
        &d,
        "fetch",
        "        addi $1, $0, 3\n        j 0x500\n        halt\n",
    );
    same_error_everywhere(
        &img,
        &mem,
        "pc 0x500: fetch at address 0x500 outside memory",
    );
    // lw and sw at 0x800.
    for (name, op) in [("lw", "lw $2, 0($1)"), ("sw", "sw $2, 0($1)")] {
        let text =
            format!("        lui $1, 0\n        ori $1, $1, 0x800\n        {op}\n        halt\n");
        let img = image(&d, name, &text);
        let want = format!("pc 0x2: {name} at address 0x800 outside");
        same_error_everywhere(&img, &mem, &want);
    }
}

#[test]
fn an_illegal_instruction_gives_the_models_error_on_the_system() {
    let d = scratch("system-illegal");
    let bad = (0u32..64)
        .map(|op| op << 26)
        .find(|w| Instr::decode(*w).is_err())
        .expect("an undecodable word");
    let text = format!("        addi $1, $0, 1\n        .word {bad:#x}\n        halt\n");
    let img = image(&d, "illegal", &text);
    same_error_everywhere(
        &img,
        &[],
        &format!("pc 0x1: invalid instruction word {bad:#010x}"),
    );
}

#[test]
fn a_program_that_does_not_halt_stops_at_the_limit_on_the_system() {
    let d = scratch("system-no-halt");
    let img = image(
        &d,
        "loop",
        "loop:   addi $1, $1, 1\n        j loop\n        halt\n",
    );
    let args = ["--max-cycles", "3000", "--json"];
    let run = |engine| {
        let mut a = vec!["run", &img, "--engine", engine];
        a.extend_from_slice(&args);
        morpho(&a)
    };
    let m = run("model");
    assert_eq!(m.code, 1, "{}", m.stderr);
    assert!(
        m.stderr.contains("no halt within 3000 cycles"),
        "{}",
        m.stderr
    );
    let report: serde_json::Value = serde_json::from_str(&m.stdout).unwrap();
    assert_eq!(report["cycles"], 3000);
    for engine in ["rtl", "lockstep"] {
        let r = run(engine);
        assert_eq!((r.code, &r.stderr), (1, &m.stderr), "{engine}");
        let j: serde_json::Value = serde_json::from_str(&r.stdout).unwrap();
        assert_eq!(
            j, report,
            "{engine}: the same report (pc, registers, counters)"
        );
    }
}

#[test]
fn fuzz_equiv_focus_risc_runs_on_the_system_lockstep() {
    let d = scratch("system-fuzz");
    let r = ok(&[
        "fuzz-equiv",
        "--cases",
        "6",
        "--seed",
        "3",
        "--focus",
        "risc",
        "--out",
        s(&d),
    ]);
    assert!(
        r.stdout.contains("fuzz-equiv: 6 programs") && r.stdout.contains("0 divergences"),
        "{}",
        r.stdout
    );
}
