//! The command line as a user meets it: camera and light options (against the reference),
//! outputs (`-` is stdout, image names, created folders), usage exit codes, warnings for
//! empty or stretched renders, help, version, completions and the man page. ~15 s.

mod cli_common;
use cli_common::*;

fn json(text: &str) -> serde_json::Value {
    serde_json::from_str(text).unwrap_or_else(|e| panic!("{e}: {text}"))
}

fn ball(extra: &[&str]) -> Run {
    let mut a = vec!["render", "builtin:icosphere:2", "--size", "48x48"];
    a.extend_from_slice(extra);
    morpho(&a)
}

#[test]
fn usage_errors_exit_2_and_name_the_option_and_range() {
    for (args, want) in [
        (
            &["--subpixel-bits", "20"][..],
            "'--subpixel-bits <S>': 20 is not in 1..=16",
        ),
        (
            &["--subpixel-bits", "9"],
            "--subpixel-bits 9: sub-pixel bits S = 9 is outside the safe range",
        ),
        (
            &["--frac-bits", "-6"],
            "'--frac-bits <F>': -6 is not in 1..=10",
        ),
        (
            &["--frac-bits", "0"],
            "'--frac-bits <F>': 0 is not in 1..=10",
        ),
        (
            &["--shading", "phong"],
            "--shading phong: per-pixel lighting is the reference's alone",
        ),
        (
            &["--shading", "toon"],
            "unknown shading 'toon' (gouraud, flat; phong with --engine reference)",
        ),
        (
            &["--fov", "30"],
            "--fov 30: the projection 'front' is parallel",
        ),
        (
            &["--fov", "180", "--projection", "perspective"],
            "field of view 180 must be in (0, 180) degrees",
        ),
        (&["--margin", "-1"], "margin -1 must be in [0, 10)"),
        (&["--ambient", "-0.5"], "ambient -0.5 must be ≥ 0"),
        (
            &["--background", "300,0,0"],
            "expected R,G,B (0..=255 each) or #RRGGBB",
        ),
        (
            &["--light", "0,0,0"],
            "light direction 0,0,0 has no direction",
        ),
        (&["--look-at", "0,0,5"], "expected EYE:TARGET[:UP]"),
        (
            &["--look-at", "0,0,5:0,0,0", "--margin", "0.1"],
            "--margin fits a projection",
        ),
        (&["--max-cycles", "-5"], "'--max-cycles <N>'"),
    ] {
        let r = ball(args);
        assert_eq!(r.code, 2, "{args:?}: {}", r.stderr);
        assert!(
            r.stderr.contains(want),
            "{args:?}: want {want:?}:\n{}",
            r.stderr
        );
    }
    for (args, want) in [
        (
            &["convert", "builtin:cube", "x.tri", "--width", "-5"][..],
            "'--width <PIXELS>': -5 is not in 1..=32768",
        ),
        (
            &["fuzz-equiv", "--cases", "0"],
            "'--cases <N>': 0 is not in 1..",
        ),
        (
            &["stats", "--shard", "0/4"],
            "'--shard <K/N>': expected K/N with 1 ≤ K ≤ N",
        ),
    ] {
        let r = morpho(args);
        assert_eq!(r.code, 2, "{args:?}: {}", r.stderr);
        assert!(
            r.stderr.contains(want),
            "{args:?}: want {want:?}:\n{}",
            r.stderr
        );
    }
    // Phong is the reference engine's, and negative values reach the parsers that take them.
    let r = ball(&["--shading", "phong", "--engine", "reference"]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    let r = ball(&[
        "--rotate",
        "-30,10,0",
        "--light",
        "-1,1,1:0.5",
        "--no-compare",
    ]);
    assert_eq!(r.code, 0, "{}", r.stderr);
}

#[test]
fn dash_is_stdout_for_every_output_and_only_one_may_take_it() {
    let out = std::process::Command::new(MORPHO)
        .args([
            "render",
            "builtin:triangle",
            "--size",
            "16x16",
            "--png",
            "-",
        ])
        .current_dir(root())
        .output()
        .unwrap();
    assert!(out.status.success());
    assert!(
        out.stdout.starts_with(b"\x89PNG"),
        "--png -: PNG bytes on stdout"
    );
    assert!(
        !std::path::Path::new(&root().join("-")).exists(),
        "no file named -"
    );
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("16x16"), "the summary moves to stderr: {err}");
    let out = std::process::Command::new(MORPHO)
        .args([
            "render",
            "builtin:triangle",
            "--size",
            "16x16",
            "--depth-png",
            "-",
        ])
        .current_dir(root())
        .output()
        .unwrap();
    assert!(out.status.success() && out.stdout.starts_with(b"\x89PNG"));
    let r = morpho(&["render", "builtin:triangle", "--png", "-", "--json", "-"]);
    assert_eq!(r.code, 2);
    assert!(
        r.stderr.contains("--png, --json all write to stdout"),
        "{}",
        r.stderr
    );
    let r = morpho(&["render", "builtin:triangle", "--vcd", "-"]);
    assert_eq!(r.code, 2, "{}", r.stderr);
    // The studies' JSON to stdout, the table to stderr.
    let r = ok(&[
        "stats",
        "--levels",
        "1",
        "--size",
        "32x32",
        "--strategies",
        "2",
        "--json",
        "-",
    ]);
    assert_eq!(json(&r.stdout).as_array().unwrap().len(), 1);
    assert!(r.stderr.contains("Source (SOURCE.md"), "{}", r.stderr);
    let r = ok(&[
        "accuracy",
        "builtin:triangle",
        "--size",
        "24x24",
        "--strategies",
        "2",
        "--subpixel-drops",
        "0",
        "--frac-bits",
        "10",
        "--shading",
        "gouraud",
        "--json",
        "-",
    ]);
    assert_eq!(json(&r.stdout)["rows"].as_array().unwrap().len(), 1);
    let r = ok(&[
        "export-verilog",
        "--zbuffer",
        "8x8",
        "--fb-depth",
        "8",
        "-o",
        "-",
    ]);
    assert!(r.stdout.contains("module top"), "Verilog on stdout");
    let r = morpho(&["convert", "builtin:cube", "-"]);
    assert_eq!(r.code, 2, "{}", r.stderr);
}

#[test]
fn image_names_must_be_png_and_created_folders_are_reported() {
    let d = scratch("opt-names");
    let jpg = d.join("x.jpg");
    let r = morpho(&[
        "render",
        "builtin:triangle",
        "--size",
        "16x16",
        "--png",
        s(&jpg),
    ]);
    assert_eq!(r.code, 2);
    assert!(
        r.stderr
            .contains("writes PNG images only, but the name ends in .jpg"),
        "{}",
        r.stderr
    );
    assert!(!jpg.exists());
    let png = d.join("new/deeper/x.png");
    let r = ok(&[
        "render",
        "builtin:triangle",
        "--size",
        "16x16",
        "--png",
        s(&png),
    ]);
    assert!(png.exists());
    assert!(
        r.stderr.contains(&format!(
            "note: created directory {}",
            s(&d.join("new/deeper"))
        )),
        "{}",
        r.stderr
    );
    // An existing folder is not mentioned.
    let r = ok(&[
        "render",
        "builtin:triangle",
        "--size",
        "16x16",
        "--png",
        s(&png),
    ]);
    assert!(!r.stderr.contains("created directory"), "{}", r.stderr);
}

#[test]
fn convert_to_tri_says_what_it_drops() {
    let d = scratch("opt-convert");
    let r = ok(&["convert", "builtin:icosphere:1", s(&d.join("b.tri"))]);
    assert!(
        r.stdout.contains("note: shared vertices dropped: .tri gives each triangle its own three, so 42 vertices became 240"),
        "{}",
        r.stdout
    );
    assert!(r
        .stdout
        .contains("note: kept exactly: positions, normals and colours"));
    let r = ok(&[
        "convert",
        s(&d.join("b.tri")),
        s(&d.join("b.ply")),
        "--json",
    ]);
    let notes = json(&r.stdout)["notes"].to_string();
    assert!(
        notes.contains("float32") && notes.contains("8-bit"),
        "{notes}"
    );
}

#[test]
fn the_default_light_and_camera_spelled_out_are_the_defaults() {
    let d = scratch("opt-default");
    let png = |name: &str, extra: &[&str]| {
        let p = d.join(name);
        let mut a = vec!["--png", s(&p), "--no-compare"];
        a.extend_from_slice(extra);
        let r = ball(&a);
        assert_eq!(r.code, 0, "{extra:?}: {}", r.stderr);
        std::fs::read(&p).unwrap()
    };
    let default = png("default.png", &[]);
    let spelled = png(
        "spelled.png",
        &[
            "--light",
            "-0.5,0.5,1:0.8",
            "--ambient",
            "0.1",
            "--margin",
            "0.05",
            "--background",
            "0,0,0",
        ],
    );
    assert_eq!(
        default, spelled,
        "docs/scene.md's default light is the default"
    );
    assert_eq!(
        default,
        png("rot0.png", &["--rotate", "0,0,0"]),
        "a zero rotation"
    );
    assert_ne!(default, png("rot.png", &["--rotate", "0,90,0"]));
    assert_ne!(default, png("bg.png", &["--background", "#102030"]));
    assert_ne!(default, png("dark.png", &["--light", "none"]));
}

#[test]
fn look_at_and_lights_render_as_the_reference_does() {
    // The kernel's image against the reference renderer with the same free camera and
    // lights (the accuracy tests' measure), and the reference engine's own image equal to
    // the reference the kernel run compared against.
    let d = scratch("opt-lookat");
    let (refp, refe) = (d.join("ref.png"), d.join("refengine.png"));
    let view = [
        "--look-at",
        "1.5,1.2,2.5:0,0,0:0,1,0",
        "--fov",
        "50",
        "--light",
        "1,1,1:0.7",
        "--light",
        "-1,0,0.5:0.3",
        "--ambient",
        "0.15",
        "--background",
        "20,20,40",
        "--two-sided",
    ];
    for scene in ["builtin:icosphere:2", "builtin:cube"] {
        let mut a = vec![
            "render",
            scene,
            "--size",
            "64x48",
            "--json",
            "-",
            "--reference-png",
            s(&refp),
        ];
        a.extend_from_slice(&view);
        let rep = json(&ok(&a).stdout);
        let e = &rep["error"];
        assert_eq!(e["coverage_mismatches"], 0, "{scene}: {e}");
        // JSON has no ∞: an identical image's PSNR is null.
        assert!(
            e["psnr_db"].as_f64().is_none_or(|p| p > 40.0),
            "{scene}: {e}"
        );
        assert!(e["max_abs_error"].as_u64().unwrap() <= 2, "{scene}: {e}");
        assert!(
            rep["kernel"]["fragments"].as_u64().unwrap() > 300,
            "{scene} is drawn"
        );
        let mut a = vec![
            "render",
            scene,
            "--size",
            "64x48",
            "--engine",
            "reference",
            "--png",
            s(&refe),
        ];
        a.extend_from_slice(&view);
        ok(&a);
        assert_eq!(
            std::fs::read(&refp).unwrap(),
            std::fs::read(&refe).unwrap(),
            "{scene}"
        );
    }
    // Culling halves a closed ball, and a rotated perspective view is drawn too.
    let r = ok(&[
        "render",
        "builtin:icosphere:2",
        "--size",
        "48x48",
        "--cull-backfaces",
        "--json",
        "-",
    ]);
    let rep = json(&r.stdout);
    assert!(
        rep["skipped"]["culled"].as_u64().unwrap() >= 150,
        "{}",
        rep["skipped"]
    );
    assert_eq!(rep["error"]["coverage_mismatches"], 0);
    let r = ok(&[
        "render",
        "builtin:cube",
        "--size",
        "48x48",
        "--projection",
        "perspective",
        "--fov",
        "60",
        "--rotate",
        "20,30,0",
        "--json",
        "-",
    ]);
    assert_eq!(json(&r.stdout)["error"]["coverage_mismatches"], 0);
}

#[test]
fn the_depth_png_is_the_z_buffer_in_grey() {
    let d = scratch("opt-depth");
    let p = d.join("z.png");
    ok(&[
        "render",
        "builtin:triangle",
        "--size",
        "16x16",
        "--depth-png",
        s(&p),
    ]);
    let dec = png::Decoder::new(std::fs::File::open(&p).unwrap());
    let mut reader = dec.read_info().unwrap();
    let info = reader.info();
    assert_eq!((info.width, info.height), (16, 16));
    assert_eq!(info.color_type, png::ColorType::Grayscale);
    assert_eq!(info.bit_depth, png::BitDepth::Sixteen);
    let mut buf = vec![0; reader.output_buffer_size()];
    reader.next_frame(&mut buf).unwrap();
    let values: Vec<u16> = buf
        .chunks(2)
        .map(|c| u16::from_be_bytes([c[0], c[1]]))
        .collect();
    assert!(values.contains(&0), "background black");
    assert!(values.iter().any(|v| *v > 0), "the triangle brighter");
}

#[test]
fn nothing_drawn_is_a_warning_and_with_strict_an_error() {
    let d = scratch("opt-empty");
    let cloud = d.join("cloud.ply");
    std::fs::write(
        &cloud,
        "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n\
         property float z\nend_header\n0 0 0\n1 0 0\n0 1 0\n",
    )
    .unwrap();
    let r = ok(&["render", s(&cloud), "--size", "16x16"]);
    assert!(
        r.stderr
            .contains("warning: nothing was drawn: the scene has no triangles"),
        "{}",
        r.stderr
    );
    let r = morpho(&["render", s(&cloud), "--size", "16x16", "--strict"]);
    assert_eq!(r.code, 1, "{}", r.stderr);
    assert!(
        r.stderr.contains("error: --strict: nothing was drawn"),
        "{}",
        r.stderr
    );
    // Looking away from the scene: every triangle behind the eye.
    let away = [
        "render",
        "builtin:cube",
        "--size",
        "16x16",
        "--look-at",
        "0,0,5:0,0,10",
        "--json",
        "-",
    ];
    let r = ok(&away);
    assert!(
        r.stderr
            .contains("warning: nothing was drawn: 12 triangles read, 0 on screen"),
        "{}",
        r.stderr
    );
    let rep = json(&r.stdout);
    assert_eq!(rep["warnings"].as_array().unwrap().len(), 1);
    // A drawn image has no warnings (and no key in the JSON).
    let rep = json(
        &ok(&[
            "render",
            "builtin:cube",
            "--size",
            "16x16",
            "--json",
            "-",
            "--strict",
        ])
        .stdout,
    );
    assert!(rep.get("warnings").is_none(), "{rep}");
}

#[test]
fn zero_area_triangles_are_counted_apart_from_off_screen_ones() {
    let r = ok(&[
        "render",
        "builtin:icosphere:2",
        "--size",
        "64x64",
        "--json",
        "-",
    ]);
    let rep = json(&r.stdout);
    let zero = rep["skipped"]["zero_area"].as_u64().unwrap();
    assert!(zero > 0, "{}", rep["skipped"]);
    assert_eq!(rep["skipped"]["off_screen"], 0);
    assert_eq!(rep["triangles_rasterized"].as_u64().unwrap() + zero, 320);
    let r = ok(&[
        "render",
        "builtin:icosphere:2",
        "--size",
        "64x64",
        "--no-compare",
    ]);
    assert!(
        r.stdout.contains(&format!(
            "320 triangles ({} on screen, {zero} zero-area)",
            320 - zero
        )),
        "{}",
        r.stdout
    );
}

#[test]
fn a_stretched_tri_window_is_told_and_fit_keeps_the_aspect_ratio() {
    let d = scratch("opt-aspect");
    let tri = d.join("t.tri");
    let v = |x: f64, y: f64| format!("{x} {y} 0 0 0 1 0.8 0.8 0.8");
    std::fs::write(
        &tri,
        format!(
            "Coordenadas 0 1 0 1 32 32\nnumTriangulos 1\nTriangulo {} {} {}\n",
            v(0.1, 0.1),
            v(0.9, 0.1),
            v(0.5, 0.9)
        ),
    )
    .unwrap();
    let r = ok(&["render", s(&tri)]);
    assert!(!r.stderr.contains("warning"), "{}", r.stderr);
    let r = ok(&["render", s(&tri), "--size", "64x32"]);
    assert!(
        r.stderr
            .contains("warning: the scene's .tri window is shown at 64x32"),
        "{}",
        r.stderr
    );
    assert!(r.stderr.contains("--fit keeps the aspect ratio"));
    let r = ok(&["render", s(&tri), "--size", "64x32", "--fit", "--json", "-"]);
    assert!(!r.stderr.contains("warning"), "{}", r.stderr);
    assert_eq!(json(&r.stdout)["error"]["coverage_mismatches"], 0);
}

#[test]
fn help_version_completions_and_man_page() {
    let r = ok(&["--help"]);
    assert!(r.stdout.contains("render scenes"), "{}", r.stdout);
    let commands = r
        .stdout
        .split("Commands:")
        .nth(1)
        .unwrap()
        .split("Options:")
        .next()
        .unwrap();
    for line in commands.lines().filter(|l| !l.trim().is_empty()) {
        assert!(line.len() <= 110, "one line per command: {line}");
    }
    for c in ["accuracy", "stiff", "completions", "man"] {
        assert!(commands.contains(&format!("  {c} ")), "{c}: {commands}");
    }
    let r = ok(&["--version"]);
    assert!(r.stdout.starts_with("morpho 0.1.0 (git "), "{}", r.stdout);
    for (shell, marker) in [
        ("bash", "_morpho()"),
        ("zsh", "#compdef morpho"),
        ("fish", "complete -c morpho"),
    ] {
        let r = ok(&["completions", shell]);
        assert!(
            r.stdout.contains(marker),
            "{shell}: {}",
            &r.stdout[..200.min(r.stdout.len())]
        );
        assert!(
            r.stdout.contains("look-at"),
            "{shell} completes the render options"
        );
    }
    let r = ok(&["man"]);
    assert!(r.stdout.contains(".TH morpho 1"), "{}", &r.stdout[..200]);
    let d = scratch("opt-man");
    ok(&["man", "--dir", s(&d)]);
    assert!(std::fs::read_to_string(d.join("morpho-render.1"))
        .unwrap()
        .contains("look\\-at"));
    let r = ok(&["render", "--help"]);
    assert!(r
        .stdout
        .contains("phong (per-pixel lighting) with --engine reference only"));
}

#[test]
fn a_render_stopped_at_the_cycle_limit_writes_its_partial_image_and_report() {
    let d = scratch("opt-partial");
    let (png, j) = (d.join("p.png"), d.join("p.json"));
    let r = morpho(&[
        "render",
        "builtin:icosphere:2",
        "--size",
        "48x48",
        "--max-cycles",
        "9000",
        "--png",
        s(&png),
        "--json",
        s(&j),
    ]);
    assert_eq!(r.code, 1, "{}", r.stderr);
    assert!(
        r.stderr.contains("error: the kernel did not halt within 9000 cycles (raise --max-cycles): the image and the report written are partial"),
        "{}",
        r.stderr
    );
    assert!(
        r.stdout
            .starts_with("PARTIAL: the kernel stopped at the cycle limit (9000 cycles)"),
        "{}",
        r.stdout
    );
    assert!(png.exists(), "the partial image");
    let rep = json(&std::fs::read_to_string(&j).unwrap());
    assert_eq!(rep["partial"]["cycle_limit"], 9000, "{}", rep["partial"]);
    let k = &rep["kernel"];
    assert!(k["cycles"].as_u64().unwrap() >= 9000, "{k}");
    let full = json(
        &ok(&[
            "render",
            "builtin:icosphere:2",
            "--size",
            "48x48",
            "--json",
            "-",
        ])
        .stdout,
    );
    assert!(full.get("partial").is_none());
    assert!(
        k["fragments"].as_u64().unwrap() < full["kernel"]["fragments"].as_u64().unwrap(),
        "part of the frame: {} of {}",
        k["fragments"],
        full["kernel"]["fragments"]
    );
}
