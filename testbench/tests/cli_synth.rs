//! `morpho synth`: iCE40 synthesis of one RC cell reports sane figures, the frame buffer
//! and the Z-buffer become iCE40 block RAM (the context memory, read in the issue cycle,
//! ECP5 distributed RAM), and a missing Yosys is a usage error naming the install command.
//! Small configurations keep each run within seconds to a minute.

mod cli_common;
use cli_common::*;

/// `morpho synth ARGS --json --work-dir DIR`, parsed; the blocks by name.
fn synth(test: &str, args: &[&str]) -> Vec<serde_json::Value> {
    let dir = scratch(test);
    let mut all = vec!["synth", "--json", "--work-dir", s(&dir)];
    all.extend_from_slice(args);
    let r = ok(&all);
    let v: serde_json::Value = serde_json::from_str(&r.stdout).expect("JSON report");
    v["blocks"].as_array().expect("blocks").clone()
}

fn n(block: &serde_json::Value, key: &str) -> u64 {
    block["resources"][key]
        .as_u64()
        .unwrap_or_else(|| panic!("{key} in {block}"))
}

fn cell_type(block: &serde_json::Value, ty: &str) -> u64 {
    block["resources"]["by_type"][ty].as_u64().unwrap_or(0)
}

#[test]
fn rc_cell_on_ice40_reports_luts_flip_flops_and_carry() {
    let blocks = synth("synth-cell", &["--target", "ice40", "--block", "rc-cell"]);
    assert_eq!(blocks.len(), 1);
    let cell = &blocks[0];
    assert_eq!(cell["block"], "rc-cell");
    assert_eq!(cell["module"], "top$rm$array$cells$0");
    // The cell's state: 16 x 16-bit registers, the 32-bit OUT and the context register.
    let (luts, ffs) = (n(cell, "luts"), n(cell, "ffs"));
    assert!((256..20_000).contains(&ffs), "{ffs} flip-flops");
    assert!((500..20_000).contains(&luts), "{luts} LUTs");
    assert_eq!(luts, cell_type(cell, "SB_LUT4"));
    assert!(n(cell, "carry") > 0, "the adder uses SB_CARRY");
    assert_eq!(n(cell, "bram"), 0);
}

#[test]
fn frame_buffer_and_zbuffer_map_to_ice40_block_ram() {
    // 2 sets x 2 banks x 256 x 16 bits; a 16x16 Z-buffer: 4 x 128 x 16 + 2 x 128 x 24 bits.
    let blocks = synth(
        "synth-bram",
        &[
            "--target",
            "ice40",
            "--block",
            "frame-buffer,zbuffer",
            "--zbuffer",
            "16x16",
            "--fb-depth",
            "256",
        ],
    );
    let bits = [
        ("frame-buffer", 2 * 2 * 256 * 16),
        ("zbuffer", 4 * 128 * 16 + 2 * 128 * 24),
    ];
    assert_eq!(blocks.len(), bits.len());
    for (b, (name, mem_bits)) in blocks.iter().zip(bits) {
        assert_eq!(b["block"], name);
        assert!(
            cell_type(b, "SB_RAM40_4K") > 0,
            "{name}: no SB_RAM40_4K: {b}"
        );
        assert_eq!(n(b, "bram"), cell_type(b, "SB_RAM40_4K"));
        let ffs = n(b, "ffs");
        assert!(
            ffs < mem_bits / 8,
            "{name}: {ffs} flip-flops for {mem_bits} memory bits"
        );
    }
}

#[test]
fn context_memory_maps_to_ecp5_distributed_ram() {
    // 2 blocks x 8 sets x 64 x 32 bits, read asynchronously (in the issue cycle).
    let blocks = synth(
        "synth-cm",
        &["--target", "ecp5", "--block", "context-memory"],
    );
    let cm = &blocks[0];
    assert_eq!(cm["block"], "context-memory");
    assert!(cell_type(cm, "TRELLIS_DPR16X4") > 0, "{cm}");
    assert!(n(cm, "ffs") < 2 * 8 * 64 * 32 / 8, "{cm}");
}

#[test]
fn missing_yosys_is_a_usage_error_naming_the_install_command() {
    let dir = scratch("synth-missing");
    let out = std::process::Command::new(MORPHO)
        .args(["synth", "--work-dir", s(&dir)])
        .env("PATH", s(&dir))
        .current_dir(root())
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains("yosys") && stderr.contains("install-tools.sh"),
        "{stderr}"
    );
}
