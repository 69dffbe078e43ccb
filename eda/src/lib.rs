//! Yosys, Verilator and Icarus Verilog, run as processes on rust-hdl's Verilog: synthesis
//! checks and cell counts, lint with only rust-hdl's own noise waived, and a [`Testbench`]
//! that replays per-cycle stimulus and prints the outputs. Used by `hdl::export_and_check`,
//! the Verilog equivalence tests, the three-way comparison and the bench; a crate of its
//! own because it needs nothing from the RTL.
//!
//! Failures are [`EdaError`] values carrying the tool's output, never panics; a missing tool
//! names `scripts/install-tools.sh`. Tested with Debian 12's Yosys 0.23, Icarus Verilog 11.0
//! and Verilator 5.006.
pub mod synth;

use bitvec::prelude::*;
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The script that installs every tool used here.
pub const INSTALL_SCRIPT: &str = "scripts/install-tools.sh";

/// Verilator configuration that waives only what rust-hdl's generator always produces:
/// - `WIDTH`: hdl_gen literals are 32-bit (`32'h1`) and `bit_cast` becomes a mask
///   (`(x) & 16'hffff`), so nearly every assignment mixes widths. The Rust type checker
///   already forces equal widths in hdl_gen code, so these are noise. (Hand-written
///   `Verilog::Custom` code is *not* width-checked by Rust: lint it on its own.)
/// - `DECLFILENAME`: module names are instance paths (`top$cells$0`), never the file name.
/// - `UNUSEDPARAM`: a module holding a signal of an enum type declares a `localparam` for
///   every variant, and a flip-flop of an enum type (`DFF<OpKind>`) only copies d to q, so
///   it uses none of them.
///
/// A narrower form also works on 5.006:
/// `lint_off -rule WIDTH -file "*" -match "*CONST '32'h*"` (only literal widths).
pub const RUST_HDL_LINT_WAIVERS: &str = "`verilator_config\n\
lint_off -rule WIDTH -file \"*\"\n\
lint_off -rule DECLFILENAME -file \"*\"\n\
lint_off -rule UNUSEDPARAM -file \"*\"\n";

#[derive(Debug, thiserror::Error)]
pub enum EdaError {
    #[error("`{tool}` is not installed or not runnable ({source}); run {INSTALL_SCRIPT}")]
    Missing {
        tool: String,
        #[source]
        source: std::io::Error,
    },
    #[error("`{tool}` failed ({status}):\n{stderr}\n{stdout}")]
    Failed {
        tool: String,
        status: String,
        stdout: String,
        stderr: String,
    },
    #[error("`{tool}` reported problems:\n{}", problems.join("\n"))]
    Problems {
        tool: String,
        problems: Vec<String>,
        log: String,
    },
    #[error("{0}")]
    Io(#[from] std::io::Error),
    #[error("bad testbench or stimulus: {0}")]
    Stimulus(String),
}

pub type Result<T> = std::result::Result<T, EdaError>;

fn run(tool: &str, cmd: &mut Command) -> Result<Output> {
    let out = cmd.output().map_err(|source| EdaError::Missing {
        tool: tool.to_string(),
        source,
    })?;
    if out.status.success() {
        Ok(out)
    } else {
        Err(EdaError::Failed {
            tool: tool.to_string(),
            status: out.status.to_string(),
            stdout: String::from_utf8_lossy(&out.stdout).into_owned(),
            stderr: String::from_utf8_lossy(&out.stderr).into_owned(),
        })
    }
}

fn text(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes).into_owned()
}

/// First line of `tool --version` style output (`yosys -V`, `iverilog -V`, `verilator --version`).
pub fn tool_version(tool: &str) -> Result<String> {
    let flag = match tool {
        "yosys" | "iverilog" | "vvp" => "-V",
        _ => "--version",
    };
    let out = run(tool, Command::new(tool).arg(flag))?;
    let all = text(&out.stdout) + &text(&out.stderr);
    Ok(all.lines().next().unwrap_or("").trim().to_string())
}

/// True when `tool` can be started.
pub fn tool_available(tool: &str) -> bool {
    tool_version(tool).is_ok()
}

/// Runs `scripts/install-tools.sh` (found from `workspace_root`) unless all tools are present.
pub fn ensure_tools(workspace_root: &Path) -> Result<()> {
    if ["yosys", "iverilog", "vvp", "verilator"]
        .iter()
        .all(|t| tool_available(t))
    {
        return Ok(());
    }
    let script = workspace_root.join(INSTALL_SCRIPT);
    run("bash", Command::new("bash").arg(&script)).map(|_| ())
}

// ---------------------------------------------------------------------------------------
// Yosys
// ---------------------------------------------------------------------------------------

/// Statistics of one module after `synth`.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ModuleStats {
    pub cells: usize,
    /// Cell type -> count; sub-module instances appear under the child module's name.
    pub cells_by_type: BTreeMap<String, usize>,
}

#[derive(Clone, Debug, Default)]
pub struct YosysReport {
    pub version: String,
    /// Per module (names as in the Verilog, e.g. `top$cells$0`).
    pub modules: BTreeMap<String, ModuleStats>,
    /// Every `Warning:` line (unique).
    pub warnings: Vec<String>,
    pub log: String,
}

impl YosysReport {
    /// Sum of one cell type over all modules (e.g. `$_DFF_P_`), each module counted once.
    pub fn count(&self, cell_type: &str) -> usize {
        self.modules
            .values()
            .map(|m| m.cells_by_type.get(cell_type).copied().unwrap_or(0))
            .sum()
    }

    /// Human-readable cell counts per module.
    pub fn summary(&self) -> String {
        let mut s = String::new();
        for (name, m) in &self.modules {
            let _ = writeln!(s, "{name}: {} cells", m.cells);
            for (t, n) in &m.cells_by_type {
                let _ = writeln!(s, "    {t:<24} {n}");
            }
        }
        s
    }
}

/// The script [`run_yosys`] runs. `-noautowire` turns implicitly declared nets into errors;
/// `check -assert` fails on undriven wires, multiple drivers and logic loops.
pub fn yosys_script(path: &Path, top: &str) -> String {
    format!(
        "read_verilog -noautowire {}; hierarchy -check -top {top}; proc; check -assert; \
         synth -top {top}; stat",
        path.display()
    )
}

/// Reads, checks and synthesises `path` with top module `top` (generic gates, `synth`).
/// Errors: the tool's failure (syntax, implicit net, undriven wire, missing module) or
/// [`EdaError::Problems`] when a latch was inferred.
pub fn run_yosys(path: &Path, top: &str) -> Result<YosysReport> {
    let out = run(
        "yosys",
        Command::new("yosys").arg("-p").arg(yosys_script(path, top)),
    )?;
    let log = text(&out.stdout) + &text(&out.stderr);
    let report = parse_yosys_log(&log);
    let mut latches: Vec<String> = log
        .lines()
        .filter(|l| l.trim_start().starts_with("Latch inferred")) // not "No latch inferred"
        .map(|l| l.trim().to_string())
        .collect();
    for (name, m) in &report.modules {
        for (t, n) in &m.cells_by_type {
            if t.contains("DLATCH") || t.contains("dlatch") {
                latches.push(format!("{name}: {n} x {t}"));
            }
        }
    }
    if latches.is_empty() {
        Ok(report)
    } else {
        Err(EdaError::Problems {
            tool: "yosys".into(),
            problems: latches,
            log,
        })
    }
}

/// Parses the `stat` section (the last one) and the warnings of a Yosys log.
pub fn parse_yosys_log(log: &str) -> YosysReport {
    let mut report = YosysReport {
        version: log
            .lines()
            .find(|l| l.contains("Yosys ") && l.contains("git sha1"))
            .map(|l| {
                l.trim_matches(|c: char| c == '|' || c.is_whitespace())
                    .to_string()
            })
            .unwrap_or_default(),
        log: log.to_string(),
        ..Default::default()
    };
    for l in log.lines() {
        let l = l.trim();
        if l.starts_with("Warning:") || l.contains(": Warning:") {
            let l = l.to_string();
            if !report.warnings.contains(&l) {
                report.warnings.push(l);
            }
        }
    }
    let stats = match log.rfind("Printing statistics.") {
        Some(i) => &log[i..],
        None => return report,
    };
    let mut current: Option<String> = None;
    let mut in_cells = false;
    for line in stats.lines() {
        let t = line.trim();
        if let Some(name) = t.strip_prefix("=== ").and_then(|s| s.strip_suffix(" ===")) {
            if name == "design hierarchy" {
                // The hierarchy summary repeats cell counts; stop before it.
                break;
            }
            current = Some(name.to_string());
            in_cells = false;
            report.modules.entry(name.to_string()).or_default();
            continue;
        }
        let Some(module) = &current else { continue };
        if let Some(n) = t.strip_prefix("Number of cells:") {
            let m = report.modules.entry(module.clone()).or_default();
            m.cells = n.trim().parse().unwrap_or(0);
            in_cells = true;
            continue;
        }
        if in_cells {
            let mut parts = t.split_whitespace();
            match (
                parts.next(),
                parts.next().map(str::parse::<usize>),
                parts.next(),
            ) {
                (Some(ty), Some(Ok(n)), None) => {
                    let m = report.modules.entry(module.clone()).or_default();
                    m.cells_by_type.insert(ty.to_string(), n);
                }
                _ => in_cells = false,
            }
        }
    }
    report
}

// ---------------------------------------------------------------------------------------
// Verilator lint
// ---------------------------------------------------------------------------------------

#[derive(Clone, Debug, Default)]
pub struct LintReport {
    pub version: String,
    /// `%Warning-RULE: ...` first lines that were not waived.
    pub warnings: Vec<String>,
    pub log: String,
}

impl LintReport {
    /// Distinct warning rules, e.g. `["UNUSEDSIGNAL"]`.
    pub fn rules(&self) -> Vec<String> {
        let mut r: Vec<String> = self
            .warnings
            .iter()
            .filter_map(|w| w.strip_prefix("%Warning-"))
            .filter_map(|w| w.split(':').next())
            .map(str::to_string)
            .collect();
        r.sort();
        r.dedup();
        r
    }

    /// `Err(Problems)` if any warning is left.
    pub fn into_result(self) -> Result<LintReport> {
        if self.warnings.is_empty() {
            Ok(self)
        } else {
            Err(EdaError::Problems {
                tool: "verilator --lint-only".into(),
                problems: self.warnings,
                log: self.log,
            })
        }
    }
}

/// `verilator --lint-only -Wall` with [`RUST_HDL_LINT_WAIVERS`]. Errors (`%Error`) and tool
/// failures give `Err`; warnings land in the report (use [`LintReport::into_result`]).
pub fn run_verilator_lint(path: &Path, top: &str) -> Result<LintReport> {
    run_verilator_lint_with(path, top, RUST_HDL_LINT_WAIVERS)
}

/// As [`run_verilator_lint`] with your own `` `verilator_config `` text (may be empty).
pub fn run_verilator_lint_with(path: &Path, top: &str, config: &str) -> Result<LintReport> {
    let dir = scratch_dir("lint")?;
    let mut cmd = Command::new("verilator");
    cmd.args(["--lint-only", "-Wall", "-Wno-fatal", "--top-module", top]);
    if !config.trim().is_empty() {
        let vlt = dir.join("waivers.vlt");
        std::fs::write(&vlt, config)?;
        cmd.arg(vlt);
    }
    cmd.arg(path);
    let result = run("verilator", &mut cmd);
    let _ = std::fs::remove_dir_all(&dir);
    let out = result?;
    let log = text(&out.stdout) + &text(&out.stderr);
    let warnings = log
        .lines()
        .filter(|l| l.starts_with("%Warning-"))
        .map(str::to_string)
        .collect();
    Ok(LintReport {
        version: tool_version("verilator").unwrap_or_default(),
        warnings,
        log,
    })
}

// ---------------------------------------------------------------------------------------
// Icarus compile
// ---------------------------------------------------------------------------------------

/// `iverilog -g2005 -Wall -s top -o <out> files...`; returns the tool's warnings.
pub fn run_iverilog_compile(files: &[&Path], top: &str, out: &Path) -> Result<Vec<String>> {
    let o = run(
        "iverilog",
        Command::new("iverilog")
            .args(["-g2005", "-Wall", "-s", top, "-o"])
            .arg(out)
            .args(files),
    )?;
    Ok((text(&o.stdout) + &text(&o.stderr))
        .lines()
        .filter(|l| !l.trim().is_empty())
        .map(str::to_string)
        .collect())
}

// ---------------------------------------------------------------------------------------
// Testbench + simulation
// ---------------------------------------------------------------------------------------

/// A testbench that drives the DUT from a stimulus file, one line per clock cycle.
///
/// Per cycle `c`: inputs are set from vector `c` while the clock is low, then `#5` rising
/// edge, `#5` falling edge, then `OUT c <outputs in hex>` is printed — the same order as
/// "set inputs; simulate; clock high; simulate; clock low; simulate; read outputs" in
/// rust-hdl (the first `simulate` matters: see hdl/NOTES-rust-hdl.md, direct stepping).
#[derive(Clone, Debug)]
pub struct Testbench {
    pub dut: String,
    pub clock: String,
    pub inputs: Vec<(String, usize)>,
    pub outputs: Vec<(String, usize)>,
    /// `$dumpfile` name (relative to the run directory), `None` for no VCD.
    pub vcd: Option<String>,
    /// Print the outputs 4 ns into the cycle, before the rising edge (what the cycle shows,
    /// as the RTL harness reads its status), instead of after the falling edge.
    pub sample_before_edge: bool,
    /// The cycle count is the `+cycles=N` plusarg at run time (default: the build's
    /// capacity), so one build replays stimuli of any length up to it.
    pub cycles_at_run_time: bool,
    /// Stimulus lines keep their leading zeros (every line the full width).
    pub padded_hex: bool,
}

/// Result of a simulation run.
#[derive(Clone, Debug)]
pub struct SimRun {
    /// `outputs[cycle][k]` = value of output `k` after cycle `cycle`.
    pub outputs: Vec<Vec<u128>>,
    pub vcd: Option<PathBuf>,
    pub stdout: String,
    /// Wall time of compiling (iverilog / verilator + C++) and of running the simulation.
    pub build_time: std::time::Duration,
    pub run_time: std::time::Duration,
}

impl Testbench {
    pub fn new(dut: &str, clock: &str) -> Self {
        Testbench {
            dut: dut.into(),
            clock: clock.into(),
            inputs: vec![],
            outputs: vec![],
            vcd: Some("tb.vcd".into()),
            sample_before_edge: false,
            cycles_at_run_time: false,
            padded_hex: false,
        }
    }

    pub fn input(mut self, name: &str, width: usize) -> Self {
        self.inputs.push((name.into(), width));
        self
    }

    pub fn output(mut self, name: &str, width: usize) -> Self {
        self.outputs.push((name.into(), width));
        self
    }

    pub fn without_vcd(mut self) -> Self {
        self.vcd = None;
        self
    }

    /// See [`Testbench::sample_before_edge`].
    pub fn sampled_before_edge(mut self) -> Self {
        self.sample_before_edge = true;
        self
    }

    /// See [`Testbench::cycles_at_run_time`].
    pub fn with_cycles_at_run_time(mut self) -> Self {
        self.cycles_at_run_time = true;
        self
    }

    /// See [`Testbench::padded_hex`].
    pub fn with_padded_hex(mut self) -> Self {
        self.padded_hex = true;
        self
    }

    fn stim_width(&self) -> usize {
        self.inputs.iter().map(|x| x.1).sum::<usize>().max(1)
    }

    /// The testbench module `tb` (Verilog-2005; runs under Icarus and Verilator --binary) for
    /// `cycles` cycles (with [`Testbench::cycles_at_run_time`]: at most `cycles`).
    pub fn verilog(&self, cycles: usize) -> String {
        let mut v = String::new();
        let w = self.stim_width();
        let _ = writeln!(v, "`timescale 1ns/1ps\nmodule tb;");
        let _ = writeln!(v, "  reg {} = 1'b0;", self.clock);
        for (i, (_, width)) in self.inputs.iter().enumerate() {
            let _ = writeln!(v, "  reg [{}:0] in_{i} = 0;", width - 1);
        }
        for (i, (_, width)) in self.outputs.iter().enumerate() {
            let _ = writeln!(v, "  wire [{}:0] out_{i};", width - 1);
        }
        let _ = writeln!(v, "  reg [{}:0] stim [0:{}];", w - 1, cycles.max(1) - 1);
        let _ = writeln!(
            v,
            "  integer c{};",
            if self.cycles_at_run_time { ", n" } else { "" }
        );
        let mut ports = vec![format!(".{0}({0})", self.clock)];
        for (i, (name, _)) in self.inputs.iter().enumerate() {
            ports.push(format!(".{name}(in_{i})"));
        }
        for (i, (name, _)) in self.outputs.iter().enumerate() {
            ports.push(format!(".{name}(out_{i})"));
        }
        let _ = writeln!(
            v,
            "  {} dut(\n    {}\n  );",
            self.dut,
            ports.join(",\n    ")
        );
        let _ = writeln!(v, "  initial begin");
        if let Some(vcd) = &self.vcd {
            let _ = writeln!(v, "    $dumpfile(\"{vcd}\");\n    $dumpvars(0, tb);");
        }
        if self.cycles_at_run_time {
            let _ = writeln!(
                v,
                "    if (!$value$plusargs(\"cycles=%d\", n)) n = {cycles};\n    \
                 if (n > 0) $readmemh(\"stim.hex\", stim, 0, n - 1);\n    \
                 for (c = 0; c < n; c = c + 1) begin"
            );
        } else {
            let _ = writeln!(v, "    $readmemh(\"stim.hex\", stim);");
            let _ = writeln!(v, "    for (c = 0; c < {cycles}; c = c + 1) begin");
        }
        if !self.inputs.is_empty() {
            let lhs: Vec<String> = (0..self.inputs.len()).map(|i| format!("in_{i}")).collect();
            let _ = writeln!(v, "      {{{}}} = stim[c];", lhs.join(", "));
        }
        let fmt: String = self.outputs.iter().map(|_| " %h").collect();
        let args: String = (0..self.outputs.len())
            .map(|i| format!(", out_{i}"))
            .collect();
        let display = format!("$display(\"OUT %0d{fmt}\", c{args});");
        let clk = &self.clock;
        if self.sample_before_edge {
            let _ = writeln!(
                v,
                "      #4 {display}\n      #1 {clk} = 1'b1;\n      #5 {clk} = 1'b0;"
            );
        } else {
            let _ = writeln!(v, "      #5 {clk} = 1'b1;\n      #5 {clk} = 1'b0;");
            let _ = writeln!(v, "      {display}");
        }
        let _ = writeln!(v, "    end\n    $finish;\n  end\nendmodule");
        v
    }

    /// `$readmemh` text: one line per cycle, inputs concatenated in declaration order (MSB
    /// first). Each input is at most 128 bits; the concatenation may be wider.
    pub fn stimulus_hex(&self, vectors: &[Vec<u128>]) -> Result<String> {
        let w = self.stim_width();
        let mut s = String::new();
        // The line is one bit vector of the total input width (129 bits for the module).
        let mut bits: BitVec<u8, Msb0> = BitVec::with_capacity(w);
        for (c, vec) in vectors.iter().enumerate() {
            if vec.len() != self.inputs.len() {
                return Err(EdaError::Stimulus(format!(
                    "cycle {c}: {} values for {} inputs",
                    vec.len(),
                    self.inputs.len()
                )));
            }
            bits.clear();
            for (val, (name, width)) in vec.iter().zip(&self.inputs) {
                if *width > 128 {
                    return Err(EdaError::Stimulus(format!(
                        "input {name} is {width} bits wide; at most 128 are supported"
                    )));
                }
                if *width < 128 && *val >> width != 0 {
                    return Err(EdaError::Stimulus(format!(
                        "cycle {c}: {name} = {val:#x} does not fit {width} bits"
                    )));
                }
                bits.extend_from_bitslice(&val.to_be_bytes().view_bits::<Msb0>()[128 - width..]);
            }
            if bits.is_empty() {
                bits.push(false);
            }
            // Hex digits from the LSB end; the top digit may be partial.
            let digits: Vec<char> = bits
                .rchunks(4)
                .rev()
                .map(|ch| {
                    let d = ch
                        .iter()
                        .by_vals()
                        .fold(0u32, |acc, b| (acc << 1) | b as u32);
                    char::from_digit(d, 16).unwrap_or('0')
                })
                .collect();
            let text: String = digits.into_iter().collect();
            let trimmed = text.trim_start_matches('0');
            let line = if self.padded_hex {
                &text
            } else if trimmed.is_empty() {
                "0"
            } else {
                trimmed
            };
            let _ = writeln!(s, "{line}");
        }
        if vectors.is_empty() {
            s.push_str("0\n");
        }
        Ok(s)
    }

    fn write_verilog(&self, cycles: usize, dir: &Path) -> Result<PathBuf> {
        std::fs::create_dir_all(dir)?;
        let tb = dir.join("tb.v");
        std::fs::write(&tb, self.verilog(cycles))?;
        Ok(tb)
    }

    fn parse(&self, stdout: &str, cycles: usize, dir: &Path) -> Result<SimRun> {
        let mut outputs = vec![];
        for line in stdout.lines().filter(|l| l.starts_with("OUT ")) {
            let vals: std::result::Result<Vec<u128>, _> = line
                .split_whitespace()
                .skip(2)
                .map(|h| u128::from_str_radix(h, 16))
                .collect();
            outputs.push(vals.map_err(|e| {
                EdaError::Stimulus(format!("unparsable output line `{line}` ({e}): X or Z?"))
            })?);
        }
        if outputs.len() != cycles {
            return Err(EdaError::Stimulus(format!(
                "expected {cycles} OUT lines, got {}:\n{stdout}",
                outputs.len()
            )));
        }
        Ok(SimRun {
            outputs,
            vcd: self.vcd.as_ref().map(|v| dir.join(v)),
            stdout: stdout.to_string(),
            build_time: Default::default(),
            run_time: Default::default(),
        })
    }
}

/// A simulator built for a testbench (by [`build_icarus`] or [`build_verilator`]): runs it
/// on stimuli of its capacity in any directory.
#[derive(Clone, Debug)]
pub struct SimBuild {
    tb: Testbench,
    tool: &'static str,
    program: PathBuf,
    args: Vec<PathBuf>,
    /// Cycles the build holds (with [`Testbench::cycles_at_run_time`]: at most).
    pub capacity: usize,
    /// Wall time of compiling (iverilog / verilator + C++).
    pub build_time: std::time::Duration,
}

impl SimBuild {
    /// Writes `vectors` to `dir/stim.hex` and runs the simulation in `dir` (which receives
    /// the VCD); `run_time` is the simulator process's wall time.
    pub fn run(&self, vectors: &[Vec<u128>], dir: &Path) -> Result<SimRun> {
        let n = vectors.len();
        let fits = if self.tb.cycles_at_run_time {
            n <= self.capacity
        } else {
            n == self.capacity
        };
        if !fits {
            return Err(EdaError::Stimulus(format!(
                "{n} cycles of stimulus for a build of {} cycles",
                self.capacity
            )));
        }
        std::fs::create_dir_all(dir)?;
        std::fs::write(dir.join("stim.hex"), self.tb.stimulus_hex(vectors)?)?;
        let mut cmd = Command::new(&self.program);
        cmd.args(&self.args).current_dir(dir);
        if self.tb.cycles_at_run_time {
            cmd.arg(format!("+cycles={n}"));
        }
        let t0 = std::time::Instant::now();
        let out = run(self.tool, &mut cmd)?;
        let run_time = t0.elapsed();
        let mut r = self.tb.parse(&text(&out.stdout), n, dir)?;
        (r.build_time, r.run_time) = (self.build_time, run_time);
        Ok(r)
    }
}

/// Compiles `dut_files` + the testbench for `cycles` cycles with Icarus (`iverilog -g2005
/// -s tb`) in `dir` (which receives tb.v and sim.vvp); runs with `vvp -n`.
pub fn build_icarus(
    dut_files: &[&Path],
    tb: &Testbench,
    cycles: usize,
    dir: &Path,
) -> Result<SimBuild> {
    let tb_file = tb.write_verilog(cycles, dir)?;
    let vvp = std::path::absolute(dir.join("sim.vvp"))?;
    let mut files: Vec<&Path> = vec![&tb_file];
    files.extend_from_slice(dut_files);
    let t0 = std::time::Instant::now();
    run_iverilog_compile(&files, "tb", &vvp)?;
    Ok(SimBuild {
        tb: tb.clone(),
        tool: "vvp",
        program: "vvp".into(),
        args: vec!["-n".into(), vvp],
        capacity: cycles,
        build_time: t0.elapsed(),
    })
}

/// Compiles the testbench + DUT for `cycles` cycles with `verilator --binary` (Verilator 5
/// timing mode: `#` delays work; with `--trace` when the testbench has a VCD, so that
/// `$dumpfile`/`$dumpvars` write it) in `dir` (build in `dir/obj_dir`). Takes a few seconds
/// even for tiny designs (C++ compile). `extra_args` go to verilator (e.g. `-fno-gate`).
pub fn build_verilator(
    dut_files: &[&Path],
    tb: &Testbench,
    cycles: usize,
    dir: &Path,
    extra_args: &[&str],
) -> Result<SimBuild> {
    let tb_file = tb.write_verilog(cycles, dir)?;
    let mdir = dir.join("obj_dir");
    let mut cmd = Command::new("verilator");
    cmd.args([
        "--binary",
        "-j",
        "1",
        "-Wno-fatal",
        "-Wno-lint",
        "-Wno-style",
    ]);
    if tb.vcd.is_some() {
        cmd.arg("--trace");
    }
    cmd.args(["--top-module", "tb", "-o", "simv", "--Mdir"])
        .arg(&mdir)
        .args(extra_args)
        .arg(&tb_file)
        .args(dut_files)
        .current_dir(dir);
    let t0 = std::time::Instant::now();
    run("verilator", &mut cmd)?;
    Ok(SimBuild {
        tb: tb.clone(),
        tool: "simv",
        program: std::path::absolute(mdir.join("simv"))?,
        args: vec![],
        capacity: cycles,
        build_time: t0.elapsed(),
    })
}

/// [`build_icarus`] for `vectors` and one [`SimBuild::run`] of them, in `dir`.
pub fn run_icarus_sim(
    dut_files: &[&Path],
    tb: &Testbench,
    vectors: &[Vec<u128>],
    dir: &Path,
) -> Result<SimRun> {
    // Bad stimulus fails before the compile.
    tb.stimulus_hex(vectors)?;
    build_icarus(dut_files, tb, vectors.len(), dir)?.run(vectors, dir)
}

/// [`build_verilator`] for `vectors` and one [`SimBuild::run`] of them, in `dir`.
pub fn run_verilator_sim(
    dut_files: &[&Path],
    tb: &Testbench,
    vectors: &[Vec<u128>],
    dir: &Path,
    extra_args: &[&str],
) -> Result<SimRun> {
    tb.stimulus_hex(vectors)?;
    build_verilator(dut_files, tb, vectors.len(), dir, extra_args)?.run(vectors, dir)
}

fn scratch_dir(what: &str) -> Result<PathBuf> {
    use std::sync::atomic::{AtomicUsize, Ordering};
    static N: AtomicUsize = AtomicUsize::new(0);
    let dir = std::env::temp_dir().join(format!(
        "morpho-eda-{what}-{}-{}",
        std::process::id(),
        N.fetch_add(1, Ordering::SeqCst)
    ));
    std::fs::create_dir_all(&dir)?;
    Ok(dir)
}

/// `(scope path, variable name)` pairs declared in a VCD file, scopes joined with `.`.
/// Handy to check what names a simulator produced.
pub fn vcd_variables(vcd_text: &str) -> Vec<(String, String)> {
    let mut scopes: Vec<String> = vec![];
    let mut vars = vec![];
    let mut tokens = vcd_text.split_whitespace();
    while let Some(t) = tokens.next() {
        match t {
            "$scope" => {
                let _kind = tokens.next();
                if let Some(name) = tokens.next() {
                    scopes.push(name.to_string());
                }
            }
            "$upscope" => {
                scopes.pop();
            }
            "$var" => {
                let _kind = tokens.next();
                let _width = tokens.next();
                let _id = tokens.next();
                if let Some(name) = tokens.next() {
                    vars.push((scopes.join("."), name.to_string()));
                }
            }
            "$enddefinitions" => break,
            _ => {}
        }
    }
    vars
}
