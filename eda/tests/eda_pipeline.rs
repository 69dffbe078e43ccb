//! The EDA driver on small real blocks: rust-hdl simulation vs
//! Yosys / Verilator lint / Icarus / Verilator simulation of the exported Verilog.
//! Needs yosys, iverilog and verilator: missing tools are installed with
//! `scripts/install-tools.sh` (root + Debian packages), or the test fails naming it.
use eda::{EdaError, Testbench};
use rust_hdl::prelude::*;
use std::path::{Path, PathBuf};

fn tools() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    if let Err(e) = eda::ensure_tools(&root) {
        panic!("EDA tools missing and {} failed: {e}", eda::INSTALL_SCRIPT);
    }
}

fn workdir(name: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join("eda_pipeline")
        .join(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Signed 16 x 12 -> 32 multiply using only `Bits` (fast in simulation, see
/// hdl/NOTES-rust-hdl.md): unsigned product minus the two's-complement corrections.
#[derive(LogicBlock, Default)]
pub struct MulS16x12 {
    pub a: Signal<In, Bits<16>>,
    pub b: Signal<In, Bits<12>>,
    pub p: Signal<Out, Bits<32>>,
    b16: Signal<Local, Bits<16>>,
    prod: Signal<Local, Bits<32>>,
}

impl Logic for MulS16x12 {
    #[hdl_gen]
    fn update(&mut self) {
        self.b16.next = bit_cast::<16, 12>(self.b.val());
        if self.b.val().get_bit(11) {
            self.b16.next = bit_cast::<16, 12>(self.b.val()) | 0xf000;
        }
        self.prod.next = self.a.val() * self.b16.val();
        if self.a.val().get_bit(15) {
            self.prod.next = self.prod.val() - (bit_cast::<32, 16>(self.b16.val()) << 16);
        }
        if self.b16.val().get_bit(15) {
            self.prod.next = self.prod.val() - (bit_cast::<32, 16>(self.a.val()) << 16);
        }
        self.p.next = self.prod.val();
    }
}

/// Multiply-accumulate with enable and clear: 32-bit accumulator register, plus the low 16
/// bits as a second output.
#[derive(LogicBlock, Default)]
pub struct Mac {
    pub clock: Signal<In, Clock>,
    pub enable: Signal<In, Bit>,
    pub clear: Signal<In, Bit>,
    pub a: Signal<In, Bits<16>>,
    pub b: Signal<In, Bits<12>>,
    pub acc: Signal<Out, Bits<32>>,
    pub lo: Signal<Out, Bits<16>>,
    mul: MulS16x12,
    acc_reg: DFF<Bits<32>>,
}

impl Logic for Mac {
    #[hdl_gen]
    fn update(&mut self) {
        dff_setup!(self, clock, acc_reg);
        self.mul.a.next = self.a.val();
        self.mul.b.next = self.b.val();
        if self.clear.val() {
            self.acc_reg.d.next = 0.into();
        } else if self.enable.val() {
            self.acc_reg.d.next = self.acc_reg.q.val() + self.mul.p.val();
        }
        self.acc.next = self.acc_reg.q.val();
        self.lo.next = bit_cast::<16, 32>(self.acc_reg.q.val());
    }
}

/// Stimulus `[enable, clear, a, b]` per cycle and the rust-hdl outputs `[acc, lo]`.
fn mac_reference(cycles: usize) -> (Vec<Vec<u128>>, Vec<Vec<u128>>) {
    let mut uut = Mac::default();
    uut.connect_all();
    let mut x = 0x2545_f491u32;
    let (mut stim, mut outs) = (vec![], vec![]);
    for c in 0..cycles {
        x ^= x << 13;
        x ^= x >> 17;
        x ^= x << 5;
        let enable = (x & 3 != 0) as u128;
        let clear = (c % 97 == 50) as u128;
        let a = ((x >> 2) & 0xffff) as u128;
        let b = ((x >> 18) & 0xfff) as u128;
        uut.enable.next = enable == 1;
        uut.clear.next = clear == 1;
        uut.a.next = (a as u64).into();
        uut.b.next = (b as u64).into();
        // settle the inputs before the edge (as the testbench does)
        assert!(simulate(&mut uut, 100));
        uut.clock.next = true.into();
        assert!(simulate(&mut uut, 100));
        uut.clock.next = false.into();
        assert!(simulate(&mut uut, 100));
        stim.push(vec![enable, clear, a, b]);
        outs.push(vec![
            uut.acc.val().to_u64() as u128,
            uut.lo.val().to_u64() as u128,
        ]);
    }
    (stim, outs)
}

fn mac_testbench() -> Testbench {
    Testbench::new("top", "clock")
        .input("enable", 1)
        .input("clear", 1)
        .input("a", 16)
        .input("b", 12)
        .output("acc", 32)
        .output("lo", 16)
}

fn mac_verilog(dir: &Path) -> PathBuf {
    let mut uut = Mac::default();
    uut.connect_all();
    let path = dir.join("mac.v");
    std::fs::write(&path, generate_verilog(&uut)).unwrap();
    path
}

#[test]
fn mac_passes_yosys_lint_and_iverilog() {
    tools();
    let dir = workdir("mac_static");
    let v = mac_verilog(&dir);

    let report = eda::run_yosys(&v, "top").unwrap_or_else(|e| panic!("{e}"));
    println!("{}\n{}", report.version, report.summary());
    assert!(report.version.starts_with("Yosys "));
    let names: Vec<&str> = report.modules.keys().map(|s| s.as_str()).collect();
    assert_eq!(names, ["top", "top$acc_reg", "top$mul"]);
    assert_eq!(report.count("$_DFF_P_"), 32);
    assert_eq!(report.modules["top"].cells_by_type["top$mul"], 1);
    assert!(
        report.modules["top$mul"].cells > 500,
        "a real multiplier was synthesised"
    );

    let lint = eda::run_verilator_lint(&v, "top").unwrap_or_else(|e| panic!("{e}"));
    assert!(lint.version.starts_with("Verilator "));
    lint.into_result().unwrap_or_else(|e| panic!("{e}"));
    // without the waivers, rust-hdl output always trips WIDTH and DECLFILENAME
    let raw = eda::run_verilator_lint_with(&v, "top", "").unwrap();
    assert_eq!(raw.rules(), ["DECLFILENAME", "WIDTH"]);

    let warnings = eda::run_iverilog_compile(&[&v], "top", &dir.join("mac.vvp")).unwrap();
    assert!(warnings.is_empty(), "{warnings:?}");
}

#[test]
fn mac_matches_rust_hdl_under_icarus() {
    tools();
    let dir = workdir("mac_icarus");
    let v = mac_verilog(&dir);
    let (stim, want) = mac_reference(300);
    let run =
        eda::run_icarus_sim(&[&v], &mac_testbench(), &stim, &dir).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(run.outputs, want);
    let vcd = std::fs::read_to_string(run.vcd.unwrap()).unwrap();
    let vars = eda::vcd_variables(&vcd);
    // Icarus: scopes are instance names; names containing `$` are escaped with `\`
    assert!(
        vars.contains(&("tb.dut".into(), "\\acc_reg$q".into())),
        "{vars:?}"
    );
    assert!(vars.contains(&("tb.dut.acc_reg".into(), "q".into())));
    assert!(vars.contains(&("tb.dut.mul".into(), "prod".into())));
}

/// One Icarus build replays stimuli of any length up to its capacity (`+cycles=N`), the
/// outputs sampled before the rising edge: the registered outputs of the cycle before.
#[test]
fn one_icarus_build_replays_any_length_sampled_before_the_edge() {
    tools();
    let dir = workdir("mac_icarus_runtime");
    let v = mac_verilog(&dir);
    let (stim, after) = mac_reference(300);
    let tb = mac_testbench()
        .without_vcd()
        .sampled_before_edge()
        .with_cycles_at_run_time()
        .with_padded_hex();
    let build = eda::build_icarus(&[&v], &tb, 300, &dir).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(build.capacity, 300);
    for n in [0, 120, 300] {
        let run = build
            .run(&stim[..n], &dir.join(format!("run{n}")))
            .unwrap_or_else(|e| panic!("{e}"));
        let want: Vec<Vec<u128>> = (0..n)
            .map(|c| {
                if c == 0 {
                    vec![0, 0]
                } else {
                    after[c - 1].clone()
                }
            })
            .collect();
        assert_eq!(run.outputs, want, "{n} cycles");
        assert!(run.vcd.is_none());
    }
    let hex = tb.stimulus_hex(&[vec![0, 0, 0, 1]]).unwrap();
    assert_eq!(hex, "00000001\n", "30 bits: 8 digits, leading zeros kept");
    let mut long = stim.clone();
    long.push(stim[0].clone());
    assert!(matches!(build.run(&long, &dir), Err(EdaError::Stimulus(_))));
}

#[test]
fn mac_matches_rust_hdl_under_verilator() {
    tools();
    let dir = workdir("mac_verilator");
    let v = mac_verilog(&dir);
    let (stim, want) = mac_reference(300);
    let run = eda::run_verilator_sim(&[&v], &mac_testbench(), &stim, &dir, &[])
        .unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(run.outputs, want);
    let vcd = std::fs::read_to_string(run.vcd.unwrap()).unwrap();
    let vars = eda::vcd_variables(&vcd);
    // Verilator: an extra `TOP` scope, `$` kept verbatim
    assert!(
        vars.contains(&("TOP.tb.dut".into(), "acc_reg$q".into())),
        "{vars:?}"
    );
    assert!(vars.contains(&("TOP.tb.dut.acc_reg".into(), "q".into())));
}

#[test]
fn yosys_rejects_latches_undriven_and_implicit_nets() {
    tools();
    let dir = workdir("yosys_negative");
    let case = |name: &str, body: &str| -> Result<eda::YosysReport, EdaError> {
        let p = dir.join(format!("{name}.v"));
        std::fs::write(&p, body).unwrap();
        eda::run_yosys(&p, "top")
    };
    let latch = case(
        "latch",
        "module top(input wire en, input wire [3:0] d, output reg [3:0] q);\n\
         always @(*) begin if (en) q = d; end\nendmodule\n",
    );
    match latch {
        Err(EdaError::Problems { problems, .. }) => {
            assert!(
                problems.iter().any(|p| p.contains("Latch inferred")),
                "{problems:?}"
            )
        }
        other => panic!("latch not detected: {other:?}"),
    }
    let undriven = case(
        "undriven",
        "module top(output wire [3:0] y);\nwire [3:0] u;\nassign y = u;\nendmodule\n",
    );
    match undriven {
        Err(EdaError::Failed { stdout, .. }) => {
            assert!(stdout.contains("is used but has no driver"), "{stdout}")
        }
        other => panic!("undriven wire not detected: {other:?}"),
    }
    let implicit = case(
        "implicit",
        "module top(output wire [3:0] y);\nassign y = nowhere;\nendmodule\n",
    );
    match implicit {
        Err(EdaError::Failed { stdout, stderr, .. }) => {
            assert!((stdout + &stderr).contains("implicitly declared"))
        }
        other => panic!("implicit net not detected: {other:?}"),
    }
}

// Exports that rust-hdl accepts but that are broken Verilog.

const K_MODULE: u64 = 5;

#[derive(LogicBlock, Default)]
pub struct ConstLeak {
    pub a: Signal<In, Bits<16>>,
    pub o: Signal<Out, Bits<16>>,
}

impl Logic for ConstLeak {
    #[hdl_gen]
    fn update(&mut self) {
        self.o.next = self.a.val() + K_MODULE;
    }
}

#[derive(LogicBlock, Default)]
pub struct KeywordPorts {
    pub begin: Signal<In, Bits<4>>,
    pub end: Signal<Out, Bits<4>>,
}

impl Logic for KeywordPorts {
    #[hdl_gen]
    fn update(&mut self) {
        self.end.next = self.begin.val();
    }
}

/// `unsigned_cast(signed * signed)` simulates as a 32-bit product in Rust but exports as
/// `$unsigned(16-bit product)`.
#[derive(LogicBlock, Default)]
pub struct UnsignedOfSignedProduct {
    pub clock: Signal<In, Clock>,
    pub a: Signal<In, Bits<16>>,
    pub b: Signal<In, Bits<16>>,
    pub p: Signal<Out, Bits<32>>,
}

impl Logic for UnsignedOfSignedProduct {
    #[hdl_gen]
    fn update(&mut self) {
        self.p.next = unsigned_cast(signed_cast(self.a.val()) * signed_cast(self.b.val()));
    }
}

#[test]
fn broken_exports_are_caught() {
    tools();
    let dir = workdir("broken");

    let mut c = ConstLeak::default();
    c.connect_all();
    let p = dir.join("const_leak.v");
    std::fs::write(&p, generate_verilog(&c)).unwrap();
    assert!(matches!(
        eda::run_iverilog_compile(&[&p], "top", &dir.join("a.vvp")),
        Err(EdaError::Failed { .. })
    ));
    assert!(matches!(
        eda::run_yosys(&p, "top"),
        Err(EdaError::Failed { .. })
    ));

    let mut k = KeywordPorts::default();
    k.connect_all();
    let p = dir.join("keywords.v");
    std::fs::write(&p, generate_verilog(&k)).unwrap();
    match eda::run_iverilog_compile(&[&p], "top", &dir.join("b.vvp")) {
        Err(EdaError::Failed { stderr, stdout, .. }) => {
            assert!((stderr + &stdout).contains("syntax error"))
        }
        other => panic!("keyword port names compiled: {other:?}"),
    }

    // simulation mismatch: Rust says 0xfffffa00, Icarus 0x0000fa00
    let mut u = UnsignedOfSignedProduct::default();
    u.connect_all();
    u.a.next = 0xfffe.into();
    u.b.next = 0x0300.into();
    simulate(&mut u, 10);
    assert_eq!(u.p.val(), bits::<32>(0xffff_fa00));
    let p = dir.join("unsigned_product.v");
    std::fs::write(&p, generate_verilog(&u)).unwrap();
    let tb = Testbench::new("top", "clock")
        .input("a", 16)
        .input("b", 16)
        .output("p", 32)
        .without_vcd();
    let run = eda::run_icarus_sim(&[&p], &tb, &[vec![0xfffe, 0x0300]], &dir).unwrap();
    assert_eq!(run.outputs, vec![vec![0x0000_fa00]]);
}

#[test]
fn missing_tool_is_reported_with_the_install_script() {
    let err = eda::tool_version("surely-not-an-eda-tool").unwrap_err();
    assert!(matches!(err, EdaError::Missing { .. }));
    assert!(err.to_string().contains("scripts/install-tools.sh"));
}
