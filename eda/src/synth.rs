//! FPGA synthesis of exported Verilog: Yosys `synth_<target>` on one top module, its `stat`
//! folded into device resources ([`Resources`]: LUTs, flip-flops, carry cells, DSP
//! multipliers, block and distributed RAM), and for iCE40 place and route with
//! nextpnr-ice40 for the clock ([`Timing`]: fmax and the critical path).
//!
//! A block's ports rarely fit a package (an RC cell has ~420), so [`io_wrapper`] puts any
//! top inside registered shift registers: one serial input, one serial output, a load pin,
//! every port of the block registered, so the timing measured is register to register
//! inside the block. Tool runs carry a memory and a time limit ([`Limits`]); a failed run is
//! an [`EdaError`] with the tool's own last lines.

use crate::{parse_yosys_log, EdaError, ModuleStats, Result, INSTALL_SCRIPT};
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// A Yosys synthesis target (`synth` or `synth_<name>`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Target {
    Generic,
    Ice40,
    Ecp5,
    Xilinx,
    Gowin,
}

impl Target {
    pub const ALL: [Target; 5] = [
        Target::Generic,
        Target::Ice40,
        Target::Ecp5,
        Target::Xilinx,
        Target::Gowin,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Target::Generic => "generic",
            Target::Ice40 => "ice40",
            Target::Ecp5 => "ecp5",
            Target::Xilinx => "xilinx",
            Target::Gowin => "gowin",
        }
    }

    pub fn parse(s: &str) -> Option<Target> {
        Target::ALL.into_iter().find(|t| t.name() == s)
    }

    /// The Yosys pass that synthesises for this target.
    pub fn pass(self) -> &'static str {
        match self {
            Target::Generic => "synth",
            Target::Ice40 => "synth_ice40",
            Target::Ecp5 => "synth_ecp5",
            Target::Xilinx => "synth_xilinx",
            Target::Gowin => "synth_gowin",
        }
    }

    /// The resource class of a primitive cell type of this target.
    pub fn class(self, cell: &str) -> Class {
        use Class::*;
        let starts = |p: &[&str]| p.iter().any(|p| cell.starts_with(p));
        match self {
            Target::Generic => {
                if cell.contains("DFF") || cell.contains("DLATCH") {
                    Ff
                } else if starts(&["$mem"]) {
                    Bram
                } else if cell.starts_with("$_") || cell.starts_with("$lut") {
                    Lut
                } else {
                    Other
                }
            }
            Target::Ice40 => match cell {
                "SB_LUT4" => Lut,
                "SB_CARRY" => Carry,
                "SB_MAC16" => Dsp,
                _ if cell.starts_with("SB_RAM40") || cell == "SB_SPRAM256KA" => Bram,
                _ if cell.starts_with("SB_DFF") => Ff,
                _ => Other,
            },
            Target::Ecp5 => match cell {
                "LUT4" => Lut,
                "CCU2C" => Carry,
                "TRELLIS_FF" => Ff,
                "DP16KD" | "PDPW16KD" => Bram,
                "TRELLIS_DPR16X4" => DistRam,
                _ if starts(&["MULT18X18", "MULT9X9", "ALU54", "ALU24"]) => Dsp,
                _ => Other,
            },
            Target::Xilinx => {
                if starts(&["LUT"]) {
                    Lut
                } else if starts(&["CARRY"]) {
                    Carry
                } else if starts(&["FD"]) {
                    Ff
                } else if starts(&["RAMB"]) {
                    Bram
                } else if starts(&["RAM", "SRL"]) {
                    DistRam
                } else if starts(&["DSP"]) {
                    Dsp
                } else {
                    Other
                }
            }
            Target::Gowin => {
                if starts(&["LUT"]) {
                    Lut
                } else if cell == "ALU" {
                    Carry
                } else if starts(&["DFF"]) {
                    Ff
                } else if starts(&["RAM16"]) {
                    DistRam
                } else if starts(&["SP", "SDP", "DP", "DPB", "SDPB", "ROM"]) {
                    Bram
                } else if starts(&["MULT"]) {
                    Dsp
                } else {
                    Other
                }
            }
        }
    }
}

/// What a primitive cell is, for [`Resources`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Class {
    Lut,
    Ff,
    Carry,
    Dsp,
    Bram,
    DistRam,
    Other,
}

/// Device resources of a design (a module with everything it instantiates).
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Resources {
    /// Logic: LUTs (generic `synth`: gates).
    pub luts: usize,
    pub ffs: usize,
    pub carry: usize,
    pub dsp: usize,
    pub bram: usize,
    pub dist_ram: usize,
    pub other: usize,
    /// Primitive cell type -> count.
    pub by_type: BTreeMap<String, usize>,
}

impl Resources {
    fn add(&mut self, target: Target, cell: &str, n: usize) {
        *self.by_type.entry(cell.to_string()).or_default() += n;
        let slot = match target.class(cell) {
            Class::Lut => &mut self.luts,
            Class::Ff => &mut self.ffs,
            Class::Carry => &mut self.carry,
            Class::Dsp => &mut self.dsp,
            Class::Bram => &mut self.bram,
            Class::DistRam => &mut self.dist_ram,
            Class::Other => &mut self.other,
        };
        *slot += n;
    }

    /// Count of one primitive type (e.g. `SB_RAM40_4K`).
    pub fn count(&self, cell: &str) -> usize {
        self.by_type.get(cell).copied().unwrap_or(0)
    }
}

/// Resources of `module` with its sub-modules expanded (each instance counted), and of
/// `module` alone (its own primitives, sub-module instances left out).
pub fn resources(
    target: Target,
    modules: &BTreeMap<String, ModuleStats>,
    module: &str,
) -> (Resources, Resources) {
    fn walk(
        t: Target,
        modules: &BTreeMap<String, ModuleStats>,
        m: &str,
        times: usize,
        out: &mut Resources,
        depth: usize,
    ) {
        let Some(stats) = modules.get(m) else { return };
        for (ty, n) in &stats.cells_by_type {
            let name = ty.trim_start_matches('\\');
            if modules.contains_key(name) && depth < 64 {
                walk(t, modules, name, times * n, out, depth + 1);
            } else {
                out.add(t, name, times * n);
            }
        }
    }
    let mut total = Resources::default();
    walk(target, modules, module, 1, &mut total, 0);
    let mut own = Resources::default();
    if let Some(stats) = modules.get(module) {
        for (ty, n) in &stats.cells_by_type {
            let name = ty.trim_start_matches('\\');
            if !modules.contains_key(name) {
                own.add(target, name, *n);
            }
        }
    }
    (total, own)
}

/// Memory (virtual, `ulimit -v`) and wall-clock limits of one tool run.
#[derive(Clone, Copy, Debug)]
pub struct Limits {
    pub memory_kib: u64,
    pub time: Duration,
}

impl Default for Limits {
    /// 8 GB and 20 minutes.
    fn default() -> Self {
        Limits {
            memory_kib: 8_000_000,
            time: Duration::from_secs(20 * 60),
        }
    }
}

/// The last `n` lines of `log`.
pub fn last_lines(log: &str, n: usize) -> String {
    let lines: Vec<&str> = log.lines().collect();
    lines[lines.len().saturating_sub(n)..].join("\n")
}

/// Runs `tool args` in `dir` under `limits` (`ulimit -v` through `sh`, and a kill at the
/// time limit), its output to `log`; returns the output. A failure carries the last lines.
pub fn run_limited(
    tool: &str,
    args: &[&str],
    dir: &Path,
    log: &Path,
    limits: Limits,
) -> Result<String> {
    if which(tool).is_none() {
        return Err(EdaError::Missing {
            tool: tool.to_string(),
            source: std::io::Error::new(
                std::io::ErrorKind::NotFound,
                format!("not on PATH; run {INSTALL_SCRIPT} or apt-get install {tool}"),
            ),
        });
    }
    let file = std::fs::File::create(log)?;
    let mut child = Command::new("sh")
        .arg("-c")
        .arg(format!(
            "ulimit -v {} && exec \"$0\" \"$@\"",
            limits.memory_kib
        ))
        .arg(tool)
        .args(args)
        .current_dir(dir)
        .stdin(Stdio::null())
        .stdout(file.try_clone()?)
        .stderr(file)
        .spawn()?;
    let start = Instant::now();
    let status = loop {
        if let Some(s) = child.try_wait()? {
            break Some(s);
        }
        if start.elapsed() > limits.time {
            let _ = child.kill();
            let _ = child.wait();
            break None;
        }
        std::thread::sleep(Duration::from_millis(100));
    };
    let out = std::fs::read_to_string(log).unwrap_or_default();
    let status = match status {
        Some(s) if s.success() => return Ok(out),
        Some(s) => format!(
            "{s} (memory limit {} MB: an allocation failure at the limit ends it too)",
            limits.memory_kib / 1000
        ),
        None => format!("killed at the time limit of {} s", limits.time.as_secs()),
    };
    Err(EdaError::Failed {
        tool: tool.to_string(),
        status,
        stdout: format!("last lines of {}:\n{}", log.display(), last_lines(&out, 25)),
        stderr: String::new(),
    })
}

/// The path of `tool` on `PATH`.
pub fn which(tool: &str) -> Option<PathBuf> {
    let path = std::env::var_os("PATH")?;
    std::env::split_paths(&path)
        .map(|d| d.join(tool))
        .find(|p| p.is_file())
}

/// One synthesis run.
#[derive(Clone, Debug)]
pub struct SynthJob {
    /// Verilog files read (the export, and the wrapper if any).
    pub sources: Vec<PathBuf>,
    pub top: String,
    pub target: Target,
    /// Modules kept as their own modules (`keep_hierarchy`); the rest is flattened. With
    /// `flatten` false nothing is flattened (`-noflatten`).
    pub keep: Vec<String>,
    pub flatten: bool,
    /// Also write the netlist as JSON (for nextpnr) to this file.
    pub json: Option<PathBuf>,
    /// Work directory: the script and the log go here.
    pub dir: PathBuf,
    pub limits: Limits,
}

/// What a synthesis run gave.
#[derive(Clone, Debug)]
pub struct SynthRun {
    pub version: String,
    /// Per-module `stat`.
    pub modules: BTreeMap<String, ModuleStats>,
    pub seconds: f64,
    pub log: PathBuf,
}

impl SynthRun {
    /// [`resources`] of `module` for `target`.
    pub fn resources(&self, target: Target, module: &str) -> (Resources, Resources) {
        resources(target, &self.modules, module)
    }
}

impl SynthJob {
    /// The Yosys script.
    pub fn script(&self) -> String {
        let mut s = String::new();
        for src in &self.sources {
            let _ = writeln!(s, "read_verilog -noautowire {}", src.display());
        }
        let _ = writeln!(s, "hierarchy -check -top {}", self.top);
        for k in &self.keep {
            let _ = writeln!(s, "setattr -mod -set keep_hierarchy 1 {k}");
        }
        let flat = if self.flatten { "" } else { " -noflatten" };
        let json = match (&self.json, self.target) {
            (Some(j), t) if t != Target::Generic => format!(" -json {}", j.display()),
            _ => String::new(),
        };
        let _ = writeln!(s, "{} -top {}{flat}{json}", self.target.pass(), self.top);
        let _ = writeln!(s, "stat");
        s
    }

    /// Runs Yosys on the job.
    pub fn run(&self) -> Result<SynthRun> {
        std::fs::create_dir_all(&self.dir)?;
        // The tool runs in `dir`: every path it reads or writes is made absolute.
        let dir = std::fs::canonicalize(&self.dir)?;
        let abs = |p: &Path| -> Result<PathBuf> {
            Ok(match (p.is_absolute(), p.parent(), p.file_name()) {
                (true, _, _) => p.to_path_buf(),
                (false, Some(d), Some(f)) if !d.as_os_str().is_empty() => {
                    std::fs::canonicalize(d)?.join(f)
                }
                _ => std::env::current_dir()?.join(p),
            })
        };
        let job = SynthJob {
            sources: self.sources.iter().map(|p| abs(p)).collect::<Result<_>>()?,
            json: self.json.as_deref().map(abs).transpose()?,
            dir: dir.clone(),
            ..self.clone()
        };
        let script = dir.join("synth.ys");
        std::fs::write(&script, job.script())?;
        let log = dir.join("yosys.log");
        let start = Instant::now();
        let script_s = script.display().to_string();
        let text = run_limited("yosys", &["-s", &script_s], &dir, &log, self.limits)?;
        let report = parse_yosys_log(&text);
        Ok(SynthRun {
            version: report.version,
            modules: report.modules,
            seconds: start.elapsed().as_secs_f64(),
            log,
        })
    }
}

// ---------------------------------------------------------------------------------------
// Ports and the IO wrapper
// ---------------------------------------------------------------------------------------

/// A port of a Verilog module.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Port {
    pub name: String,
    pub input: bool,
    pub width: usize,
}

/// The ports of `module` in `verilog`, in declaration order: ANSI headers
/// (`module m(input wire [7:0] a, ...)`) or a name list with `input wire [7:0] a;` lines.
pub fn module_ports(verilog: &str, module: &str) -> Option<Vec<Port>> {
    let start = verilog.find(&format!("module {module}("))?;
    let body = &verilog[start..];
    let body = &body[..body.find("endmodule")?];
    let mut ports = vec![];
    for decl in body.split([',', ';', '(', ')', '\n']) {
        let mut words = decl.split_whitespace();
        let input = match words.next() {
            Some("input") => true,
            Some("output") => false,
            _ => continue,
        };
        let rest: Vec<&str> = words
            .filter(|w| !matches!(*w, "wire" | "reg" | "signed"))
            .collect();
        let (width, name) = match rest.as_slice() {
            [range, name] if range.starts_with('[') => (range_width(range)?, *name),
            [name] => (1, *name),
            _ => return None,
        };
        ports.push(Port {
            name: name.to_string(),
            input,
            width,
        });
    }
    (!ports.is_empty()).then_some(ports)
}

/// Width of `[msb:lsb]`.
fn range_width(r: &str) -> Option<usize> {
    let inner = r.strip_prefix('[')?.strip_suffix(']')?;
    let (a, b) = inner.split_once(':')?;
    let (a, b): (i64, i64) = (a.trim().parse().ok()?, b.trim().parse().ok()?);
    Some((a - b).unsigned_abs() as usize + 1)
}

/// Name of the wrapper module [`io_wrapper`] writes.
pub const WRAPPER_TOP: &str = "synth_io_wrapper";

/// A wrapper around `module` (ports `ports`, the 1-bit input `clock` driven by the
/// wrapper's clock) that fits any package: every input bit comes from a shift register fed
/// by `sin`, every output bit is registered, and the outputs load (`ld`) into a shift
/// register read at `sout`. The block's logic stays observable, so synthesis keeps it, and
/// every path into and out of the block starts or ends at a flip-flop.
pub fn io_wrapper(module: &str, ports: &[Port], clock: &str) -> String {
    let ins: usize = ports
        .iter()
        .filter(|p| p.input && p.name != clock)
        .map(|p| p.width)
        .sum();
    let outs: usize = ports.iter().filter(|p| !p.input).map(|p| p.width).sum();
    let (ni, no) = (ins.max(1), outs.max(1));
    let mut v = String::new();
    let _ = writeln!(
        v,
        "// Registered shift-register IO around {module}: {ins} input and {outs} output bits.\n\
         module {WRAPPER_TOP}(input wire clk, input wire sin, input wire ld, output wire sout);\n\
         reg [{a}:0] in_sr;\n\
         reg [{b}:0] out_q;\n\
         reg [{b}:0] out_sr;\n\
         wire [{b}:0] out_w;\n\
         always @(posedge clk) in_sr <= {{in_sr[{a}:0], sin}};",
        a = ni - 1,
        b = no - 1,
    );
    if ni == 1 {
        v = v.replace("{in_sr[0:0], sin}", "sin");
    }
    let _ = writeln!(
        v,
        "always @(posedge clk) out_q <= out_w;\n\
         always @(posedge clk) out_sr <= ld ? out_q : {};\n\
         assign sout = out_sr[{}];",
        if no == 1 {
            "1'b0".to_string()
        } else {
            format!("{{out_sr[{}:0], 1'b0}}", no - 2)
        },
        no - 1
    );
    if outs == 0 {
        let _ = writeln!(v, "assign out_w = 1'b0;");
    }
    let _ = writeln!(v, "{module} dut(");
    let (mut i, mut o) = (0, 0);
    let mut conns = vec![];
    for p in ports {
        let (lo, src) = if p.name == clock && p.input {
            conns.push(format!("    .{}(clk)", p.name));
            continue;
        } else if p.input {
            i += p.width;
            (i - p.width, "in_sr")
        } else {
            o += p.width;
            (o - p.width, "out_w")
        };
        conns.push(format!("    .{}({src}[{}:{lo}])", p.name, lo + p.width - 1));
    }
    let _ = writeln!(v, "{}\n);\nendmodule", conns.join(",\n"));
    v
}

// ---------------------------------------------------------------------------------------
// nextpnr-ice40
// ---------------------------------------------------------------------------------------

/// Place-and-route result.
#[derive(Clone, Debug, Default)]
pub struct Timing {
    pub device: String,
    /// Max frequency after routing (the clock with the lowest one), MHz.
    pub fmax_mhz: f64,
    /// The critical path (register to register): each step's cumulative ns and its cell.
    pub critical_path: Vec<(f64, String)>,
    /// "x ns logic, y ns routing".
    pub split: String,
    /// Logic cells used / available (`ICESTORM_LC`).
    pub lc_used: usize,
    pub lc_total: usize,
    pub seconds: f64,
}

impl Timing {
    /// The critical path by signal: consecutive steps through the cells of one signal (the
    /// name before Yosys' `_SB_…`/`_DFF…` suffixes) merged, each with the ns where it ends.
    pub fn path_by_signal(&self) -> Vec<(f64, String)> {
        let mut out: Vec<(f64, String)> = vec![];
        for (ns, cell) in &self.critical_path {
            let base = cell
                .split("_SB_")
                .next()
                .unwrap_or(cell)
                .trim_end_matches("_LC.O")
                .to_string();
            match out.last_mut() {
                Some((end, b)) if *b == base => *end = *ns,
                _ => out.push((*ns, base)),
            }
        }
        out
    }
}

/// The iCE40 device and package used for place and route.
pub const ICE40_DEVICE: (&str, &str) = ("hx8k", "ct256");

/// Places and routes the JSON netlist `json` on an iCE40 HX8K (ct256), unconstrained pins.
/// With `promote_globals` false nextpnr puts no logic-driven net on a global buffer
/// (`--no-promote-globals`): on the DMA, three promoted reset / clock-enable nets made
/// nextpnr 0.4's router retry the same arcs until the time limit, and without promotion it
/// routes in seconds (docs/synthesis.md).
pub fn run_nextpnr_ice40(
    json: &Path,
    dir: &Path,
    limits: Limits,
    promote_globals: bool,
) -> Result<Timing> {
    let dir = std::fs::canonicalize(dir)?;
    let log = dir.join(if promote_globals {
        "nextpnr.log"
    } else {
        "nextpnr-no-promote.log"
    });
    let json_s = std::fs::canonicalize(json)?.display().to_string();
    let start = Instant::now();
    let device = format!("--{}", ICE40_DEVICE.0);
    let mut args = vec![
        device.as_str(),
        "--package",
        ICE40_DEVICE.1,
        "--json",
        &json_s,
        "--pcf-allow-unconstrained",
        "--timing-allow-fail",
        "--freq",
        "100",
        "--seed",
        "1",
    ];
    if !promote_globals {
        args.push("--no-promote-globals");
    }
    let out = run_limited("nextpnr-ice40", &args, &dir, &log, limits)?;
    let mut t = parse_nextpnr_log(&out);
    t.device = format!(
        "iCE40 {} ({})",
        ICE40_DEVICE.0.to_uppercase(),
        ICE40_DEVICE.1
    );
    t.seconds = start.elapsed().as_secs_f64();
    Ok(t)
}

/// Fmax, critical path and utilisation from a nextpnr log (the last report: after routing).
pub fn parse_nextpnr_log(log: &str) -> Timing {
    let mut t = Timing::default();
    for l in log.lines() {
        let l = l.trim_start_matches("Info:").trim();
        if let Some((_, rest)) = l.split_once("Max frequency for clock") {
            if let Some(mhz) = rest
                .split("': ")
                .nth(1)
                .and_then(|r| r.split_whitespace().next())
                .and_then(|n| n.parse::<f64>().ok())
            {
                t.fmax_mhz = mhz;
            }
        }
        if let Some(rest) = l.strip_prefix("ICESTORM_LC:") {
            let nums: Vec<usize> = rest
                .split(|c: char| !c.is_ascii_digit())
                .filter_map(|n| n.parse().ok())
                .collect();
            if nums.len() >= 2 {
                (t.lc_used, t.lc_total) = (nums[0], nums[1]);
            }
        }
    }
    // The last register-to-register report.
    if let Some(i) = log.rfind("Critical path report for clock") {
        t.critical_path.clear();
        for l in log[i..].lines().skip(1) {
            let l = l.trim_start_matches("Info:").trim();
            if l.is_empty() || l.starts_with("Critical path report") {
                break;
            }
            if l.contains("ns logic") {
                t.split = l.to_string();
                break;
            }
            let w: Vec<&str> = l.split_whitespace().collect();
            if let [_, total, kind, cell, ..] = w.as_slice() {
                if matches!(*kind, "Source" | "Setup") {
                    if let Ok(total) = total.parse() {
                        t.critical_path.push((total, cell.to_string()));
                    }
                }
            }
        }
    }
    t
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ports_and_wrapper() {
        let v = "module top$x(\n    input wire clock,\n    input wire [3:0] a,\n    output reg [1:0] q,\n    output wire z\n);\nendmodule\n";
        let ports = module_ports(v, "top$x").unwrap();
        assert_eq!(ports.len(), 4);
        assert_eq!(
            ports[1],
            Port {
                name: "a".into(),
                input: true,
                width: 4
            }
        );
        let w = io_wrapper("top$x", &ports, "clock");
        assert!(w.contains(".a(in_sr[3:0])"), "{w}");
        assert!(
            w.contains(".q(out_w[1:0])") && w.contains(".z(out_w[2:2])"),
            "{w}"
        );
        assert!(w.contains(".clock(clk)"), "{w}");
        let v = "module m(clock,a,q);\n    input wire  clock;\n    input wire  [31:0] a;\n    output reg  [1:0] q;\nendmodule\n";
        let ports = module_ports(v, "m").unwrap();
        assert_eq!(
            ports[1],
            Port {
                name: "a".into(),
                input: true,
                width: 32
            }
        );
        assert_eq!(
            ports[2],
            Port {
                name: "q".into(),
                input: false,
                width: 2
            }
        );
    }

    #[test]
    fn nextpnr_log() {
        let log = "Info: Max frequency for clock 'c': 50.00 MHz (PASS at 12.00 MHz)\n\
Info: \tICESTORM_LC:   120/ 7680     1%\n\
Info: Critical path report for clock 'c' (posedge -> posedge):\n\
Info: curr total\n\
Info:  0.5  0.5  Source a_DFFLC.O\n\
Info:  0.6  1.1    Net n budget 1 ns (1,1) -> (1,2)\n\
Info:  0.3  3.4  Setup b_LC.I3\n\
Info: 1.7 ns logic, 1.8 ns routing\n\
Info: Max frequency for clock 'c': 40.00 MHz (PASS at 12.00 MHz)\n";
        let t = parse_nextpnr_log(log);
        assert_eq!(t.fmax_mhz, 40.0);
        assert_eq!((t.lc_used, t.lc_total), (120, 7680));
        assert_eq!(t.critical_path.len(), 2);
        assert_eq!(t.critical_path[1], (3.4, "b_LC.I3".to_string()));
        assert_eq!(t.split, "1.7 ns logic, 1.8 ns routing");
    }

    #[test]
    fn hierarchy_totals() {
        let mut m = BTreeMap::new();
        let mut top = ModuleStats::default();
        top.cells_by_type.insert("cell".into(), 4);
        top.cells_by_type.insert("SB_LUT4".into(), 10);
        m.insert("top".to_string(), top);
        let mut cell = ModuleStats::default();
        cell.cells_by_type.insert("SB_LUT4".into(), 3);
        cell.cells_by_type.insert("SB_DFF".into(), 2);
        cell.cells_by_type.insert("SB_RAM40_4K".into(), 1);
        m.insert("cell".to_string(), cell);
        let (total, own) = resources(Target::Ice40, &m, "top");
        assert_eq!((total.luts, total.ffs, total.bram), (22, 8, 4));
        assert_eq!((own.luts, own.ffs), (10, 0));
    }
}
