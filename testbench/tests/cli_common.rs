//! Helpers shared by the CLI tests (included with `mod`); not a test crate of its own.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

pub const MORPHO: &str = env!("CARGO_BIN_EXE_morpho");

/// The repository root (tests run from the crate directory).
pub fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// A fresh scratch directory for one test.
pub fn scratch(test: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("cli-{test}"));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

pub struct Run {
    pub code: i32,
    pub stdout: String,
    pub stderr: String,
}

/// Run `morpho` from the repository root; never lets a panic go unnoticed.
pub fn morpho(args: &[&str]) -> Run {
    let out: Output = Command::new(MORPHO)
        .args(args)
        .current_dir(root())
        .output()
        .expect("run morpho");
    let r = Run {
        code: out.status.code().unwrap_or(-1),
        stdout: String::from_utf8_lossy(&out.stdout).into_owned(),
        stderr: String::from_utf8_lossy(&out.stderr).into_owned(),
    };
    assert!(
        !r.stderr.contains("panicked"),
        "morpho panicked: {}",
        r.stderr
    );
    assert_ne!(r.code, 3, "internal error: {}", r.stderr);
    r
}

pub fn ok(args: &[&str]) -> Run {
    let r = morpho(args);
    assert_eq!(r.code, 0, "morpho {args:?} failed:\n{}", r.stderr);
    r
}

pub fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// Assembles the sample kernel (`kernels/asm/sample.s` with `sample.ctx`) quietly into
/// `out` (the format follows the extension).
pub fn asm_sample(out: &Path) {
    ok(&[
        "asm",
        "kernels/asm/sample.s",
        "--contexts",
        "kernels/asm/sample.ctx",
        "-o",
        s(out),
        "-q",
    ]);
}

/// The sample kernel assembled into `D/sample.hex`; returns that path.
pub fn sample_image(d: &Path) -> PathBuf {
    let hex = d.join("sample.hex");
    asm_sample(&hex);
    hex
}

/// A corpus case: the file under `testbench/tests/corpus/READER/` and every line `morpho`
/// must print on stderr, each after `error: PATH` (so `:LINE:COL: …` or `: byte N: …`).
pub type Case = (&'static str, &'static [&'static str]);

/// Runs `morpho ARGS… PATH` on every case: exit 1, nothing on stdout, exactly the expected
/// stderr, and no panic (checked by [`morpho`]). Every corpus file must be listed.
pub fn check(reader: &str, args: &[&str], cases: &[Case]) {
    let dir = root().join("testbench/tests/corpus").join(reader);
    let mut listed: Vec<&str> = cases.iter().map(|c| c.0).collect();
    listed.sort();
    let mut files: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    files.sort();
    assert_eq!(files, listed, "corpus/{reader}: files and table differ");
    let mut failures = Vec::new();
    for (file, lines) in cases {
        let path = format!("testbench/tests/corpus/{reader}/{file}");
        let r = morpho(&[args, &[path.as_str()]].concat());
        let want: String = lines
            .iter()
            .map(|l| format!("error: {path}{l}\n"))
            .collect();
        if r.code != 1 || r.stderr != want || !r.stdout.is_empty() {
            failures.push(format!(
                "{path}: exit {} (want 1)\n  got:  {}  want: {}",
                r.code, r.stderr, want
            ));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
