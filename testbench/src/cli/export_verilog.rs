//! `morpho export-verilog`: the whole MorphoSys (TinyRISC + reconfigurable module) or, with
//! --module, the reconfigurable module alone as Verilog, optionally checked by Yosys,
//! Verilator and Icarus and, for the system, replayed against rust-hdl.

use super::{run::parse_size, write_output, CliError};
use hdl::system_export::{self, Simulator};
use hdl::{export_and_check, export_verilog, ExportError, RtlConfig};
use std::path::{Path, PathBuf};

/// Export the RTL as Verilog, optionally checked by Yosys, Verilator and Icarus.
///
/// The whole MorphoSys (TinyRISC, RC array, context memory, frame buffer, DMA, Z-buffer;
/// the external memory on ports: fetch, lw/sw, DMA) as one Verilog file with top module
/// `top`; the TinyRISC starts at pc 0 after reset (the file's header comment says so).
/// --module: the reconfigurable module alone, its command bus as ports.
///
/// --check then runs Yosys (`read_verilog -noautowire; hierarchy -check -top top; proc;
/// check -assert; synth`; fails on latches, undriven or implicit nets; prints cells per
/// block), `verilator --lint-only -Wall` (only WIDTH and DECLFILENAME, which rust-hdl's
/// output always triggers, are waived) and an `iverilog
/// -g2005` compile; for the system, the sample kernel run on rust-hdl is then replayed
/// into the Verilog under Icarus and Verilator, every port compared every cycle. The tools
/// are the Debian packages yosys, verilator and iverilog (scripts/install-tools.sh
/// installs them).
#[derive(clap::Args, Debug)]
#[command(after_help = "Examples:
  morpho export-verilog -o build/morphosys.v
  morpho export-verilog --module -o build/module.v
  morpho export-verilog --zbuffer 32x32 --fb-depth 256 --check
  morpho export-verilog --scene scene.tri -o build/scene.v     # Z-buffer = the scene's viewport
  morpho export-verilog --scene builtin:cube --size 48x32 --check")]
pub struct Args {
    /// Output file (`-`: stdout, the summary then on stderr)
    #[arg(short, long, value_name = "FILE", default_value = "build/morphosys.v")]
    output: PathBuf,

    /// Z-buffer size WxH (each 1..=4096); Yosys maps every memory bit to a flip-flop, so
    /// large sizes synthesise slowly
    #[arg(long, value_name = "WxH", value_parser = parse_size, conflicts_with = "scene")]
    zbuffer: Option<(u32, u32)>,

    /// Size the Z-buffer to this scene's viewport (as `morpho render SCENE` would render
    /// it), and the frame buffer to the rendering kernel's need (1024) unless --fb-depth
    #[arg(long, value_name = "SCENE")]
    scene: Option<String>,

    /// With --scene: the image size WxH (default: the scene's viewport, else 1024x1024)
    #[arg(long, value_name = "WxH", value_parser = parse_size, requires = "scene")]
    size: Option<(u32, u32)>,

    /// Frame-buffer entries per bank (a power of two, 8..=2048; default 1024, with --scene
    /// the kernel's need)
    #[arg(long, value_name = "N")]
    fb_depth: Option<usize>,

    /// The reconfigurable module alone (no TinyRISC; the command bus as ports)
    #[arg(long)]
    module: bool,

    /// Run Yosys, Verilator lint and Icarus on the export (and, for the system, replay the
    /// sample kernel under Icarus and Verilator against rust-hdl)
    #[arg(long)]
    check: bool,

    /// Machine variant: base (the source's machine) or extensions joined by + (fastclear, ztie);
    /// docs/architecture.md §7
    #[arg(long, value_name = "VARIANT", default_value = "base", value_parser = super::parse_arch)]
    arch: model::arch::Arch,
}

pub fn run(args: Args) -> Result<(), CliError> {
    let (zbuffer, fb_default) = match &args.scene {
        Some(spec) => (
            kernels::specialise::scene_size(spec, args.size)
                .map_err(|e| CliError::input(e.to_string()))?,
            kernels::gen::FB_DEPTH,
        ),
        None => (args.zbuffer.unwrap_or((64, 64)), 1024),
    };
    let cfg = RtlConfig {
        zbuf_width: zbuffer.0 as usize,
        zbuf_height: zbuffer.1 as usize,
        fb_depth: args.fb_depth.unwrap_or(fb_default),
        arch: args.arch,
        ..Default::default()
    };
    cfg.validate().map_err(|e| CliError::Usage(e.to_string()))?;
    let tool = |e: ExportError| match e {
        ExportError::Config(c) => CliError::Usage(c.to_string()),
        ExportError::Write { .. } => CliError::input(e.to_string()),
        other => CliError::Internal(other.to_string()),
    };
    if args.check && super::is_stdout(&args.output) {
        return Err(CliError::Usage(
            "--check runs the tools on a file: name one with -o".into(),
        ));
    }
    if args.check {
        let report = match args.module {
            true => export_and_check(&args.output, &cfg),
            false => system_export::export_system_and_check(&args.output, &cfg),
        }
        .map_err(tool)?;
        write_output(None, report.summary().as_bytes())?;
        if !args.module {
            replay(&args.output, &cfg).map_err(tool)?;
        }
        Ok(())
    } else {
        let v = match args.module {
            true => export_verilog(&cfg),
            false => system_export::export_system_verilog(&cfg),
        }
        .map_err(tool)?;
        write_output(Some(&args.output), v.as_bytes())?;
        let lines = v.lines().count();
        let what = match args.module {
            true => "the reconfigurable module",
            false => "the system, TinyRISC reset pc 0",
        };
        let msg = format!(
            "{}: {} bytes, {} lines of Verilog ({what}; Z-buffer {}x{}, FB depth {})\n",
            args.output.display(),
            v.len(),
            lines,
            cfg.zbuf_width,
            cfg.zbuf_height,
            cfg.fb_depth
        );
        super::write_summary(super::is_stdout(&args.output), &msg)
    }
}

/// The sample kernel on rust-hdl, replayed into the system's Verilog at `verilog` under
/// Icarus and Verilator; prints one line per simulator.
fn replay(verilog: &Path, cfg: &RtlConfig) -> Result<(), ExportError> {
    let image = system_export::sample_image().map_err(ExportError::Check)?;
    let dir = verilog.with_extension("replay");
    std::fs::create_dir_all(&dir).map_err(|source| ExportError::Write {
        path: dir.clone(),
        source,
    })?;
    let quick: &'static [&'static str] = &testbench::threeway::VERILATOR_QUICK_BUILD;
    for (name, sim) in [
        ("Icarus", Simulator::Icarus),
        ("Verilator", Simulator::Verilator(quick)),
    ] {
        let r = system_export::replay_system(verilog, cfg, &image, 1 << 16, 1 << 20, sim, &dir)?;
        let line = format!(
            "replay ({name}): the sample kernel, {} cycles, every port as rust-hdl's \
             (build {:.1} s, run {:.1} s)\n",
            r.cycles,
            r.build_time.as_secs_f64(),
            r.run_time.as_secs_f64()
        );
        write_output(None, line.as_bytes()).map_err(|_| ExportError::Check("stdout".into()))?;
    }
    let _ = std::fs::remove_dir_all(&dir);
    Ok(())
}

#[cfg(test)]
mod tests {
    /// The help states the limit as a number; it must be the model's one constant.
    #[test]
    fn zbuffer_help_states_the_model_limit() {
        let cmd = <super::Args as clap::Args>::augment_args(clap::Command::new("export-verilog"));
        let arg = cmd.get_arguments().find(|a| a.get_id() == "zbuffer");
        let help = arg.and_then(|a| a.get_help()).map(|h| h.to_string());
        let limit = format!("1..={}", model::sim::ModuleConfig::MAX_Z_SIDE);
        assert!(
            help.is_some_and(|h| h.contains(&limit)),
            "--zbuffer help must say {limit}"
        );
    }
}
