//! `morpho synth`: FPGA synthesis of the exported whole system, block by block (Yosys
//! `synth_<target>`), and for iCE40 place and route with nextpnr-ice40 for the clock. The
//! blocks are modules of one export (`hdl::system_export`), found by their instance path.

use super::{run::parse_size, write_output, CliError};
use eda::synth::{self as syn, Limits, Resources, SynthJob, Target, Timing};
use hdl::RtlConfig;
use std::fmt::Write as _;
use std::path::PathBuf;

/// Synthesise the exported Verilog for an FPGA: per block LUTs, FFs, carry, DSP, BRAM.
///
/// Exports the whole system (TinyRISC and the reconfigurable module) and runs Yosys
/// `synth_<target>` (generic: `synth`) with each block's module as the top, then `stat`.
/// The RC array and the system keep the RC cell (and the system every block) as its own
/// module, synthesised once and counted per instance: flattening the 64 cells does not fit
/// 8 GB. --pnr (iCE40) places and routes each block that fits an HX8K inside a registered
/// shift-register IO wrapper and reports its fmax and critical path. Every tool run is
/// limited to 8 GB and 20 minutes. The tools are the Debian packages yosys and
/// nextpnr-ice40 (scripts/install-tools.sh).
#[derive(clap::Args, Debug)]
#[command(after_help = "Examples:
  morpho synth --target ice40 --block rc-cell --pnr
  morpho synth --target ecp5 --block all --zbuffer 64x64 --fb-depth 1024
  morpho synth --target ice40 --block frame-buffer --fb-depth 256 --json")]
pub struct Args {
    /// Yosys target
    #[arg(long, value_enum, default_value = "ice40")]
    target: TargetArg,

    /// Block to synthesise (repeatable, comma-separated; `all`: every block and the system)
    #[arg(long, value_enum, value_delimiter = ',', default_value = "rc-cell")]
    block: Vec<Block>,

    /// Z-buffer size WxH of the export
    #[arg(long, value_name = "WxH", value_parser = parse_size, default_value = "64x64")]
    zbuffer: (u32, u32),

    /// Frame-buffer entries per bank (a power of two, 8..=2048)
    #[arg(long, value_name = "N", default_value_t = 1024)]
    fb_depth: usize,

    /// Place and route with nextpnr-ice40 (iCE40 HX8K, ct256) for fmax
    #[arg(long)]
    pnr: bool,

    /// The system flat (every block flattened into one module) instead of by block; falls
    /// back to by-block synthesis when it exceeds 8 GB or 20 minutes
    #[arg(long)]
    flat: bool,

    /// Where the export, scripts, logs and netlists go
    #[arg(long, value_name = "DIR", default_value = "build/synth")]
    work_dir: PathBuf,

    /// JSON report on stdout instead of the table
    #[arg(long)]
    json: bool,
}

#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
enum TargetArg {
    Generic,
    Ice40,
    Ecp5,
    Xilinx,
    Gowin,
}

impl TargetArg {
    fn target(self) -> Target {
        match self {
            TargetArg::Generic => Target::Generic,
            TargetArg::Ice40 => Target::Ice40,
            TargetArg::Ecp5 => Target::Ecp5,
            TargetArg::Xilinx => Target::Xilinx,
            TargetArg::Gowin => Target::Gowin,
        }
    }
}

#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum Block {
    RcCell,
    RcArray,
    ContextMemory,
    FrameBuffer,
    Dma,
    Zbuffer,
    TinyRisc,
    System,
    All,
}

impl Block {
    const EACH: [Block; 8] = [
        Block::RcCell,
        Block::RcArray,
        Block::ContextMemory,
        Block::FrameBuffer,
        Block::Dma,
        Block::Zbuffer,
        Block::TinyRisc,
        Block::System,
    ];

    fn name(self) -> &'static str {
        match self {
            Block::RcCell => "rc-cell",
            Block::RcArray => "rc-array",
            Block::ContextMemory => "context-memory",
            Block::FrameBuffer => "frame-buffer",
            Block::Dma => "dma",
            Block::Zbuffer => "zbuffer",
            Block::TinyRisc => "tiny-risc",
            Block::System => "system",
            Block::All => "all",
        }
    }

    /// Instance path of the block in the system export.
    fn path(self) -> &'static str {
        match self {
            Block::RcCell => "top$rm$array$cells$0",
            Block::RcArray => "top$rm$array",
            Block::ContextMemory => "top$rm$cm",
            Block::FrameBuffer => "top$rm$fb",
            Block::Dma => "top$rm$dma",
            Block::Zbuffer => "top$rm$zbuf",
            Block::TinyRisc => "top$risc",
            Block::System | Block::All => "top",
        }
    }
}

/// One block's result.
struct Row {
    block: Block,
    module: String,
    total: Resources,
    /// The block's own cells (without the kept sub-modules): the glue of the array.
    own: Resources,
    seconds: f64,
    timing: Option<Timing>,
    notes: Vec<String>,
}

/// Why the system is synthesised by block unless --flat succeeds.
const HIER_REASON: &str = "the system is synthesised by block (every block, and the RC \
cell once for its 64 instances, kept as its own module): flat, the 64 cells are flattened \
into one netlist and Yosys needs more than 8 GB (the flat ECP5 run was killed by the \
out-of-memory killer at 24 GB after 45 min)";

pub fn run(args: Args) -> Result<(), CliError> {
    let target = args.target.target();
    let cfg = RtlConfig {
        zbuf_width: args.zbuffer.0 as usize,
        zbuf_height: args.zbuffer.1 as usize,
        fb_depth: args.fb_depth,
        ..Default::default()
    };
    cfg.validate().map_err(|e| CliError::Usage(e.to_string()))?;
    need_tool("yosys", "yosys")?;
    let pnr = args.pnr && target == Target::Ice40;
    if pnr {
        need_tool("nextpnr-ice40", "nextpnr-ice40")?;
    }
    let blocks: Vec<Block> = if args.block.contains(&Block::All) {
        Block::EACH.to_vec()
    } else {
        Block::EACH
            .into_iter()
            .filter(|b| args.block.contains(b))
            .collect()
    };
    let dir = args.work_dir.join(target.name());
    std::fs::create_dir_all(&dir)
        .map_err(|e| CliError::input(format!("{}: {e}", dir.display())))?;
    let v = hdl::system_export::export_system_verilog(&cfg)
        .map_err(|e| CliError::Internal(e.to_string()))?;
    let verilog = dir.join("system.v");
    write_output(Some(&verilog), v.as_bytes())?;
    let instances = hdl::verilog_dedup::instances(&v, "top");
    let module_of = |path: &str| {
        instances
            .iter()
            .find(|(p, _)| p == path)
            .map(|(_, m)| m.clone())
            .ok_or_else(|| CliError::Internal(format!("no instance {path} in the export")))
    };
    let cell = module_of(Block::RcCell.path())?;
    let mut rows = vec![];
    let mut notes = vec![];
    for b in &blocks {
        let module = module_of(b.path())?;
        let keep: Vec<String> = match b {
            Block::RcArray => vec![cell.clone()],
            Block::System => Block::EACH[..7]
                .iter()
                .map(|k| module_of(k.path()))
                .collect::<Result<_, _>>()?,
            _ => vec![],
        };
        let job = |keep: Vec<String>| SynthJob {
            sources: vec![verilog.clone()],
            top: module.clone(),
            target,
            keep,
            flatten: true,
            json: None,
            dir: dir.join(b.name()),
            limits: Limits::default(),
        };
        if *b == Block::System {
            if args.flat {
                eprintln!("note: trying flat synthesis of the system (limits 8 GB, 20 min)");
                match synth_row(*b, &module, job(vec![]), &v, false) {
                    Ok(r) => {
                        rows.push(r);
                        continue;
                    }
                    Err(e) => notes.push(format!("flat synthesis failed, by block instead: {e:?}")),
                }
            }
            notes.push(HIER_REASON.to_string());
            eprintln!("note: {HIER_REASON}");
        }
        eprintln!("synth: {} ({module}) for {} ...", b.name(), target.name());
        rows.push(synth_row(*b, &module, job(keep), &v, pnr)?);
    }
    let text = if args.json {
        json_report(target, &cfg, &rows, &notes)
    } else {
        table(target, &cfg, &rows, &notes)
    };
    write_output(None, text.as_bytes())
}

/// A missing tool: its name and the install command, exit 2.
fn need_tool(tool: &str, package: &str) -> Result<(), CliError> {
    if syn::which(tool).is_some() {
        return Ok(());
    }
    Err(CliError::Usage(format!(
        "`{tool}` is not installed: run scripts/install-tools.sh (or apt-get install {package})"
    )))
}

fn tool_error(e: eda::EdaError) -> CliError {
    match e {
        eda::EdaError::Missing { tool, .. } => CliError::Usage(format!(
            "`{tool}` is not installed: run scripts/install-tools.sh (or apt-get install {tool})"
        )),
        other => CliError::Internal(other.to_string()),
    }
}

/// Places and routes with nextpnr's global promotion, and when that fails (nextpnr 0.4's
/// router can retry the same arcs until the limit: the DMA did), once more without it. The
/// first run's time limit grows with the block (a quarter second a logic cell, 3 to 20
/// minutes), so a small block that hangs costs minutes, not the full limit.
fn place_and_route(
    json: &std::path::Path,
    dir: &std::path::Path,
    cells: usize,
    notes: &mut Vec<String>,
) -> Result<Timing, CliError> {
    let full = Limits::default();
    let first = Limits {
        time: std::time::Duration::from_secs((cells as u64 / 4).clamp(180, 1200)).min(full.time),
        ..full
    };
    match syn::run_nextpnr_ice40(json, dir, first, true) {
        Ok(t) => Ok(t),
        Err(e) => {
            let why = e.to_string();
            let why = why.lines().next().unwrap_or("").to_string();
            let t = syn::run_nextpnr_ice40(json, dir, full, false).map_err(tool_error)?;
            notes.push(format!(
                "routed without global promotion (--no-promote-globals): with it, {why}"
            ));
            Ok(t)
        }
    }
}

/// Synthesises one block (inside the IO wrapper and placed and routed when `pnr`).
fn synth_row(
    block: Block,
    module: &str,
    mut job: SynthJob,
    verilog: &str,
    pnr: bool,
) -> Result<Row, CliError> {
    let mut notes = vec![];
    let mut wrapped = false;
    if pnr && block != Block::System && block != Block::RcArray {
        let ports = syn::module_ports(verilog, module)
            .ok_or_else(|| CliError::Internal(format!("ports of {module} not found")))?;
        std::fs::create_dir_all(&job.dir).map_err(|e| CliError::input(e.to_string()))?;
        let wrapper = job.dir.join("wrapper.v");
        std::fs::write(&wrapper, syn::io_wrapper(module, &ports, "clock"))
            .map_err(|e| CliError::input(format!("{}: {e}", wrapper.display())))?;
        job.sources.push(wrapper);
        job.top = syn::WRAPPER_TOP.to_string();
        job.keep.push(module.to_string());
        job.json = Some(job.dir.join("netlist.json"));
        wrapped = true;
    } else if pnr {
        notes.push("not placed: larger than an iCE40 HX8K".to_string());
    }
    let run = job.run().map_err(tool_error)?;
    let (total, own) = run.resources(job.target, module);
    let mut timing = None;
    if wrapped {
        if total.luts + total.ffs / 2 > 7680 || total.bram > 32 {
            notes.push(format!(
                "not placed: {} LUTs and {} BRAM do not fit an iCE40 HX8K (7 680 LCs, 32 BRAM)",
                total.luts, total.bram
            ));
        } else {
            let json = job.json.as_ref().expect("wrapped run writes JSON");
            timing = Some(place_and_route(
                json,
                &job.dir,
                total.luts + total.ffs / 2,
                &mut notes,
            )?);
        }
    }
    Ok(Row {
        block,
        module: module.to_string(),
        total,
        own,
        seconds: run.seconds,
        timing,
        notes,
    })
}

fn table(target: Target, cfg: &RtlConfig, rows: &[Row], notes: &[String]) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "morpho synth: {} ({}), Z-buffer {}x{}, FB depth {}",
        target.name(),
        target.pass(),
        cfg.zbuf_width,
        cfg.zbuf_height,
        cfg.fb_depth
    );
    let _ = writeln!(
        s,
        "{:<16} {:>8} {:>7} {:>6} {:>4} {:>5} {:>7} {:>7} {:>9} {:>7}",
        "block", "LUT", "FF", "carry", "DSP", "BRAM", "distRAM", "other", "fmax MHz", "time s"
    );
    let line = |s: &mut String, name: &str, r: &Resources, fmax: String, secs: String| {
        let _ = writeln!(
            s,
            "{name:<16} {:>8} {:>7} {:>6} {:>4} {:>5} {:>7} {:>7} {fmax:>9} {secs:>7}",
            r.luts, r.ffs, r.carry, r.dsp, r.bram, r.dist_ram, r.other
        );
    };
    for r in rows {
        let fmax = r
            .timing
            .as_ref()
            .map_or("-".to_string(), |t| format!("{:.1}", t.fmax_mhz));
        line(
            &mut s,
            r.block.name(),
            &r.total,
            fmax,
            format!("{:.0}", r.seconds),
        );
        if r.block == Block::RcArray {
            line(&mut s, "  (glue)", &r.own, "-".into(), String::new());
        }
    }
    if target == Target::Generic {
        let _ = writeln!(
            s,
            "generic: LUT = logic gates; memories become flip-flops (no block RAM)"
        );
    }
    for r in rows {
        if let Some(t) = &r.timing {
            let _ = writeln!(
                s,
                "{}: {:.1} MHz on {} ({}/{} LCs, inside the IO wrapper), the source quotes \
                 100 MHz (M1) and 450 MHz; critical path ({}):",
                r.block.name(),
                t.fmax_mhz,
                t.device,
                t.lc_used,
                t.lc_total,
                t.split
            );
            for (ns, signal) in t.path_by_signal() {
                let _ = writeln!(s, "    {ns:>6.1} ns  {signal}");
            }
        }
        for n in &r.notes {
            let _ = writeln!(s, "{}: {n}", r.block.name());
        }
    }
    for n in notes {
        let _ = writeln!(s, "note: {n}");
    }
    s
}

fn resources_json(r: &Resources) -> serde_json::Value {
    serde_json::json!({
        "luts": r.luts, "ffs": r.ffs, "carry": r.carry, "dsp": r.dsp, "bram": r.bram,
        "dist_ram": r.dist_ram, "other": r.other, "by_type": r.by_type,
    })
}

fn json_report(target: Target, cfg: &RtlConfig, rows: &[Row], notes: &[String]) -> String {
    let blocks: Vec<serde_json::Value> = rows
        .iter()
        .map(|r| {
            serde_json::json!({
                "block": r.block.name(),
                "module": r.module,
                "resources": resources_json(&r.total),
                "own": resources_json(&r.own),
                "seconds": r.seconds,
                "pnr": r.timing.as_ref().map(|t| serde_json::json!({
                    "device": t.device, "fmax_mhz": t.fmax_mhz, "lc_used": t.lc_used,
                    "lc_total": t.lc_total, "split": t.split,
                    "critical_path": t.critical_path.iter()
                        .map(|(ns, c)| serde_json::json!({"ns": ns, "cell": c}))
                        .collect::<Vec<_>>(),
                })),
                "notes": r.notes,
            })
        })
        .collect();
    let v = serde_json::json!({
        "target": target.name(),
        "pass": target.pass(),
        "zbuffer": [cfg.zbuf_width, cfg.zbuf_height],
        "fb_depth": cfg.fb_depth,
        "blocks": blocks,
        "notes": notes,
    });
    serde_json::to_string_pretty(&v).unwrap_or_default() + "\n"
}
