//! The kernel's sources, generated as text and assembled by the project's assembler
//! (`model::asm`): a context file (row block: the pixel loop with its row stagger; column
//! block: batch init and the row step) and a TinyRISC program (docs/kernels.md §4–§5).
//!
//! Generating the text from Rust keeps the FB slot map, the register allocation and the
//! schedule in one place; `morpho render --dump-kernel DIR` (and [`KernelSource`]) writes
//! the exact text that was assembled.

use crate::format;
use crate::piece::{slot, CHANNELS};
use model::asm::{build_kernel, AsmError, KernelOptions, Source};
use model::image::MemoryImage;
use std::fmt::Write as _;

/// Pixel-loop period: 8 rows × 4 Z-buffer slots (one pair of cells, one pixel per port).
pub const PERIOD: usize = 32;
/// The pixel loop's per-cell ops after its ZSTOR slots (see [`pixel_ops`]).
pub const PIXEL_OPS: usize = 11;
/// Row-block contexts after the pixel loop: the per-row fix-ups that end a row step
/// (see [`fixup_contexts`]).
pub const FIXUP: usize = PERIOD;
/// Words per batch in external memory: the batch's setup mode (0: the cells set up the
/// edges, docs/kernels.md §3.1; 1: the host sent them), then two banks of 1024 16-bit
/// entries.
pub const BATCH_WORDS: u32 = 1 + 1024;
/// DMA chunk (words): a row step issues up to two, each busy for 2 × CHUNK cycles.
pub const CHUNK: u32 = 128;
/// Chunks per batch: 4 per bank; a cell-mode batch skips the last, bank 1's entries 0..255,
/// which the cells write (docs/kernels.md §3.1). Bank 1 is stored from entry 256 on, then
/// entries 0..255.
pub const CHUNKS: u32 = 8;
/// FB depth the kernel needs: one set holds a batch.
pub const FB_DEPTH: usize = 1024;
/// Row-block contexts of the in-cell setup that stay resident, after the fix-ups; the
/// rest come in the setup image, loaded over the pixel loop at each batch start.
pub const SETUP_CTX: usize = FIXUP + 2;
/// Words of the pixel loop's row-block contexts (8 sets each): what the setup image is
/// loaded over, and what each cell-mode batch loads back.
pub const PIXEL_CTX_WORDS: usize = 8 * PERIOD;

/// Header words before the first batch: batch count, Z clear word, keep-Z flag (read by
/// re-entrant kernels only), 1 reserved.
pub const HEADER_WORDS: u32 = 4;

/// When finished cells get their next row (docs/kernels.md §5).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Refill {
    /// The source's scheme: every cell finishes its span (PBRAN L1), then all advance to
    /// their next row together (PTARG L1).
    Sync,
    /// Refill as soon as the awake count drops below `A − A/2^k` (A = cells active after
    /// the last refill): the active cells park (PBRAN L3), the finished ones wake (PTARG
    /// L1) for their row step, the parked ones resume (PTARG L3).
    ///
    /// **Not correct yet**: the row step's `wfbi` stores the OUT of all 8 cells of a line,
    /// parked ones included, so their edge-walker state in the FB is overwritten. It needs
    /// stateless edges (bound = b0 + q·j + ⌊(rr·j + K)/D⌋ by DIVST each row); kept for
    /// measurement, rejected by [`crate::render::render`].
    Async(u32),
}

/// Kernel parameters that change the generated code.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct KernelParams {
    /// Word address of the header (batches follow it).
    pub data_base: u32,
    /// Span-loop unrolling: iterations between `rcawk` checks (1 or 2).
    pub unroll: u32,
    /// Iterations between checks in batches with long spans (`pack::LONG_SPANS_FLAG`);
    /// 0: no such loop (every batch uses `unroll`).
    pub unroll_long: u32,
    pub refill: Refill,
    /// Interpolation fraction bits F (the shift of every interpolation product); must equal
    /// the setup's `SetupOptions::frac_bits` (`format::check_frac_bits`).
    pub frac_bits: u32,
    /// Per channel (z, R, G, B): interpolate it (the general kernel), or, when every piece
    /// of the scene has zero mantissas for it (`kernels::specialise`), load its constant
    /// value `hi` once per row step instead: the pixel loop drops the channel's two ops and
    /// the row step its base computation (docs/kernels.md §10).
    pub interpolate: [bool; CHANNELS],
    /// Sub-pixel bits S of the scene's coordinates (docs/kernels.md §2): the in-cell setup
    /// computes in grid units.
    pub subpixel_bits: u32,
    /// Re-entrant for chunked renders (docs/kernels.md §7): header word 2 ≠ 0 skips the
    /// Z-buffer clear, so a later chunk adds to the image of the earlier ones. Off, the
    /// program is unchanged (two instructions fewer).
    pub reentrant: bool,
    /// The cells set up the attribute planes of batches with `pack::PLANES_FLAG`
    /// (docs/kernels.md §3.3): the program gets the plane setup and its context images.
    pub cell_planes: bool,
    /// The machine has `ztie` (docs/architecture.md §7): the record's step entry is
    /// `order·16 + log2(step)` (`Piece::order`); the batch start decodes step from it, and
    /// every span starts with that entry in the cells' FB bus B latch, ZSTOR's order key.
    pub order_keys: bool,
}

impl Default for KernelParams {
    fn default() -> Self {
        KernelParams {
            data_base: 0,
            unroll: 2,
            unroll_long: 4,
            refill: Refill::Sync,
            frac_bits: format::F,
            interpolate: [true; CHANNELS],
            subpixel_bits: 4,
            reentrant: false,
            cell_planes: false,
            order_keys: false,
        }
    }
}

impl KernelParams {
    /// The general kernel: every channel interpolated.
    pub fn is_general(&self) -> bool {
        self.interpolate.iter().all(|&i| i)
    }
}

/// The generated texts and the assembled image.
#[derive(Clone, Debug)]
pub struct KernelSource {
    pub program: String,
    pub contexts: String,
    /// The setup image's contexts (row block 0..31, loaded over the pixel loop at each
    /// cell-mode batch start, docs/kernels.md §3.1).
    pub setup_contexts: String,
    /// The plane setup's context images (`KernelParams::cell_planes`, docs/kernels.md
    /// §3.3), each loaded over row contexts 0..31.
    pub plane_contexts: Vec<String>,
    pub image: MemoryImage,
    /// One past the last word of the image (program + contexts).
    pub end: u32,
    /// Distinct contexts used per block (row, column).
    pub contexts_used: (usize, usize),
    /// Word address of the data header.
    pub data_base: u32,
    /// Program labels by address (for pc profiles).
    pub labels: Vec<(u32, String)>,
}

/// The pixel loop's ops of one cell, in order, after the cell's ZSTOR slot: advance x and
/// the scaled coordinate kk, sleep past the span's end, recompute z, R, G, B from kk.
/// Only `ADDAB r6` writes OUT/flags before the PBRAN; the value ops reload OUT per channel.
pub fn pixel_ops() -> [String; PIXEL_OPS] {
    pixel_ops_for(&KernelParams::default())
        .try_into()
        .expect("11 ops")
}

/// [`pixel_ops`] of a (possibly specialised) kernel: only the interpolated channels.
pub fn pixel_ops_for(p: &KernelParams) -> Vec<String> {
    let f = p.frac_bits;
    let mut v: Vec<String> = vec![
        "INCMT r0 r0 nout".into(),
        "ADDAB r6 r6 r7".into(),
        "PBRANGT L1".into(),
    ];
    for c in (0..CHANNELS).filter(|&c| p.interpolate[c]) {
        v.push(format!("BYPAS out r{} <<{f}", 12 + c));
        v.push(format!("MACAB r{} r{} r6 >>{f} nout", 2 + c, 8 + c));
    }
    v
}

/// Row `r`'s context at pixel-loop cycle `t` (0..32), and whether it is a wrapped op (one
/// that belongs after cycle 31 of its own iteration): row r sends in cycles 4r..4r+3 (the
/// stagger: one row owns both ports for 4 cycles, so no two requests ever meet on a port)
/// and runs its 11 ops right after, wrapping into the next iteration for rows 5..7.
pub fn pixel_context(r: usize, t: usize) -> (Option<String>, bool) {
    pixel_context_for(&pixel_ops_for(&KernelParams::default()), r, t)
}

/// [`pixel_context`] for the pixel-loop ops `ops` ([`pixel_ops_for`]).
pub fn pixel_context_for(ops: &[String], r: usize, t: usize) -> (Option<String>, bool) {
    let start = 4 * r;
    if (start..start + 4).contains(&t) {
        let p = t - start;
        return (Some(format!("ZSTOR r0 #0x{:02x}", 3u32 << (2 * p))), false);
    }
    let i = (t + PERIOD - start - 4) % PERIOD;
    if i < ops.len() {
        let wrapped = start + 4 + i >= PERIOD;
        (Some(ops[i].clone()), wrapped)
    } else {
        (None, false)
    }
}

/// The two per-row contexts that end a row step. A cell that starts a span enters the
/// pixel loop at cycle 0, but rows 5..7 run the *end* of their previous iteration there
/// (their ops wrap past cycle 31). Row 5 wraps into `MACAB r4` (needs OUT = G base·2^F),
/// row 6 into `MACAB r2` (needs OUT = z base·2^F), row 7 into its whole advance (needs to
/// start one pixel early: x − 1, kk − step). Rows 0..4 do not wrap.
pub fn fixup_contexts() -> [[Option<String>; 8]; 2] {
    fixup_contexts_for(&KernelParams::default())
}

/// [`fixup_contexts`] of a (possibly specialised) kernel, derived from where its pixel
/// ops wrap: a row whose whole advance wraps starts one pixel early; a row whose first
/// wrapped op is a channel's MACAB needs OUT = that channel's base·2^F.
pub fn fixup_contexts_for(p: &KernelParams) -> [[Option<String>; 8]; 2] {
    let ops = pixel_ops_for(p);
    let mut a: [Option<String>; 8] = Default::default();
    let mut b: [Option<String>; 8] = Default::default();
    for r in 0..8 {
        let i0 = PERIOD - (4 * r + 4);
        if i0 == 0 {
            a[r] = Some("DECMT r0 r0 nout".into());
            b[r] = Some("SUBAB r6 r6 r7 nout".into());
        } else if let Some(op) = ops.get(i0).filter(|o| o.starts_with("MACAB")) {
            // "MACAB r{2+c} …": the channel's base register is r{12+c}.
            let reg: usize = op[7..]
                .split(' ')
                .next()
                .and_then(|n| n.parse().ok())
                .unwrap_or(2);
            a[r] = Some(format!("BYPAS out r{} <<{}", reg + 10, p.frac_bits));
        }
    }
    [a, b]
}

/// Column-block contexts (SIMD: the same op in all 8 column sets), by name. With `share`
/// a context whose text is already in the table gets that one's index (the `ztie` kernel
/// needs the room; the default kernel's table is unchanged).
struct ColTable {
    /// Each name with the index of its text.
    names: Vec<(&'static str, usize)>,
    texts: Vec<(&'static str, String)>,
    share: bool,
}

impl ColTable {
    fn new(share: bool) -> Self {
        ColTable {
            names: Vec::new(),
            texts: Vec::new(),
            share,
        }
    }
    fn add(&mut self, name: &'static str, text: impl Into<String>) {
        let text = text.into();
        let found = self.texts.iter().position(|(_, t)| *t == text);
        let k = match found {
            Some(k) if self.share => k,
            _ => {
                self.texts.push((name, text));
                self.texts.len() - 1
            }
        };
        self.names.push((name, k));
    }
    fn idx(&self, name: &str) -> usize {
        self.names
            .iter()
            .find(|(n, _)| *n == name)
            .map(|(_, k)| *k)
            .unwrap_or_else(|| panic!("kernel generator: no context {name}"))
    }
}

/// Which FB bus an FB context reads.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Bus {
    A,
    B,
}

/// The column block: batch init and the row step. Register map (docs/kernels.md §4):
/// r0 x, r1 y, r2 z, r3..r5 R G B (the ZSTOR block), r6 kk, r7 step, r8..r11 x-mantissas,
/// r12..r15 row bases; during the row step r2..r6 are scratch.
fn col_table(p: &KernelParams) -> ColTable {
    let f = p.frac_bits;
    let interp = p.interpolate;
    let mut t = ColTable::new(p.order_keys);
    t.add("PT1", "PTARG L1");
    t.add("PT2", "PTARG L2");
    t.add("PT3", "PTARG L3");
    t.add("PB1", "PBRAN L1");
    t.add("PB3", "PBRAN L3");
    // Batch init: y, step and the x-mantissas stay in registers for the whole batch.
    t.add("I_Y", "BYPSB r1 FBB nout");
    // The in-cell setup's one column context: y_pre, from the record (column-major).
    t.add("S_YP", crate::cellsetup::YPRE_TEXT);
    if p.order_keys {
        // step = 1 << (entry & 15) (SHLAB uses b[3:0]), from OUT = 1.
        t.add("ONE", "BYPSB out #1");
        t.add("I_STEP", "SHLAB r7 OUT FBB nout");
        t.add("KEY", "ZSTOR r0 #0");
    } else {
        t.add("I_STEP", "BYPSB r7 FBB nout");
    }
    for (c, name, text) in [
        (0, "I_MZ", "BYPAS r8 FBA nout"),
        (1, "I_MR", "BYPAS r9 FBA nout"),
        (2, "I_MG", "BYPAS r10 FBA nout"),
        (3, "I_MB", "BYPSB r11 FBB nout"),
    ] {
        if interp[c] {
            t.add(name, text);
        }
    }
    // Row step: next row, finished trapezoids sleep on L2.
    t.add("YINC", "INCMT r1 r1 nout");
    t.add("CMPJ", "CMPAB r1 FBB");
    t.add("PBD", "PBRANGE L2");
    // Edges in closed form, n = y − y_pre: b = b0 + q·n + ⌊(rr·n + k)/D⌋. Only reads the
    // FB, so cells that are not being stepped keep everything.
    t.add("NN", "SUBAB r6 r1 FBB nout");
    t.add("LD", "BYPSB r5 FBB nout");
    t.add("RR", "MULAB out FBA r6");
    t.add("KADD", "MACAB out FBA #1");
    t.add("DIV", crate::cellsetup::DIV_TEXT);
    t.add("QNL", "MULAB r2 FBA r6 nout");
    t.add("AQL", "ADDAB r2 r2 OUT nout");
    t.add("B0L", "ADDAB r2 r2 FBB nout");
    t.add("QNR", "MULAB r0 FBA r6 nout");
    t.add("AQR", "ADDAB r0 r0 OUT nout");
    t.add("B0R", "ADDAB r0 r0 FBB nout");
    // The two edges are the long and the short one: left = min, right = max.
    t.add("EMIN", "MINAB r3 r2 r0 nout");
    t.add("EMAX", "MAXAB r0 r2 r0 nout");
    // Span [x0, x_last] in the window; empty spans sleep on L1 before anything is scaled.
    t.add("XLO", "MAXAB r2 r3 FBB nout");
    t.add("XHI", "MINAB r0 r0 FBB nout");
    t.add("XNW", "BYPAS r2 r3 nout"); // no window: the span is the edges' own
    t.add("DEC0", "DECMT r0 r0 nout");
    t.add("KK", "SUBAB r6 r2 r0");
    t.add("PBE", "PBRANGT L1");
    t.add("KKM", "MULAB r6 r6 r7 nout");
    if interp.iter().any(|&i| i) {
        t.add("XR", "SUBAB r5 r0 FBB nout");
        t.add("XRM", "MULAB r5 r5 r7 nout");
        t.add("YR", "SUBAB r4 r1 FBB nout");
        t.add("YRM", "MULAB r4 r4 r7 nout");
    }
    // Row bases at x_last: OUT = B0·2^F (+ lo) + m·xrk, then base = (OUT + my·jj) >> F.
    const BHI: [&str; 4] = ["BHI0", "BHI1", "BHI2", "BHI3"];
    const BLO: [&str; 4] = ["BLO0", "BLO1", "BLO2", "BLO3"];
    const BX: [&str; 4] = ["BX0", "BX1", "BX2", "BX3"];
    const BY: [&str; 4] = ["BY0", "BY1", "BY2", "BY3"];
    const V0: [&str; 4] = ["V00", "V01", "V02", "V03"];
    const V1: [&str; 4] = ["V10", "V11", "V12", "V13"];
    const LC: [&str; 4] = ["LC0", "LC1", "LC2", "LC3"];
    for c in (0..CHANNELS).filter(|&c| interp[c]) {
        t.add(BHI[c], format!("BYPSB out FBB <<{f}"));
        if c > 0 {
            t.add(BLO[c], "MACAB out FBA #1");
        }
        t.add(BX[c], format!("MACAB out r{} r5", 8 + c));
        t.add(BY[c], format!("MACAB r{} FBA r4 >>{f} nout", 12 + c));
    }
    t.add("X0", "BYPAS r0 r2 nout");
    // A constant channel: its value is `hi` on every pixel of the piece (zero mantissas,
    // lo < 2^F), reloaded each row step because the row step uses r2, r4, r5 as scratch.
    for c in (0..CHANNELS).filter(|&c| !interp[c]) {
        t.add(LC[c], format!("BYPSB r{} FBB nout", 2 + c));
    }
    for c in [1, 2, 3, 0].into_iter().filter(|&c| interp[c]) {
        t.add(V0[c], format!("BYPAS out r{} <<{f}", 12 + c));
        t.add(V1[c], format!("MACAB r{} r{} r6 >>{f} nout", 2 + c, 8 + c));
    }
    t
}

/// The context file.
fn contexts_text(col: &ColTable, p: &KernelParams) -> String {
    let ops = pixel_ops_for(p);
    let mut s = String::new();
    let _ = writeln!(
        s,
        "// Rendering kernel contexts (generated by kernels::gen; docs/kernels.md).\n\
         // Row block: ctx 0..31 the pixel loop, row r sending in cycles 4r..4r+3;\n\
         // ctx 32, 33 the per-row fix-ups that end a row step (rows 5..7 wrap).\n\
         .block row"
    );
    for t in 0..PERIOD {
        for r in 0..8 {
            if let (Some(text), _) = pixel_context_for(&ops, r, t) {
                let _ = writeln!(s, "set {t},{r} {text};");
            }
        }
    }
    for (k, row) in fixup_contexts_for(p).iter().enumerate() {
        for (r, text) in row.iter().enumerate() {
            if let Some(text) = text {
                let _ = writeln!(s, "set {},{r} {text};", FIXUP + k);
            }
        }
    }
    let _ = writeln!(
        s,
        "// ctx {SETUP_CTX}.. the in-cell setup's resident contexts (docs/kernels.md §3.1)."
    );
    setup_region_text(p, crate::cellsetup::Region::Resident, &mut s);
    let _ = writeln!(
        s,
        "\n// Column block: batch init and the row step (SIMD: all 8 column sets alike)."
    );
    let _ = writeln!(s, ".block col");
    for (k, (name, text)) in col.texts.iter().enumerate() {
        let _ = writeln!(s, "// {name}");
        for line in 0..8 {
            let _ = write!(s, "set {k},{line} {text}; ");
        }
        s.push('\n');
    }
    s
}

/// The in-cell setup's row-block contexts of `region`, at their numbers (SIMD: all 8 row
/// sets alike).
fn setup_region_text(p: &KernelParams, region: crate::cellsetup::Region, s: &mut String) {
    let setup = crate::cellsetup::program(p.subpixel_bits);
    for (k, c) in setup.ctxs.iter().enumerate() {
        if c.region == region {
            let _ = writeln!(s, "// {}", c.name);
            for r in 0..8 {
                let _ = write!(s, "set {},{r} {}; ", setup.ctx_number(k, SETUP_CTX), c.text);
            }
            s.push('\n');
        }
    }
}

/// Contexts per load of a plane image (docs/kernels.md §3.3).
const PLANE_PART: usize = 8;

/// Word offset of plane image `k` from the setup image (docs/kernels.md §3.3): each takes
/// at most 32 contexts × 8 sets.
pub const fn plane_image_offset(k: usize) -> u32 {
    (256 * (k + 1)) as u32
}

/// The plane setup's context images ([`crate::cellplanes`]), row block from 0 each.
fn plane_image_texts(p: &KernelParams) -> Vec<String> {
    if !p.cell_planes {
        return Vec::new();
    }
    let prog = crate::cellplanes::program(p.subpixel_bits, p.frac_bits);
    (0..prog.images())
        .map(|k| {
            let mut s = format!(
                "// Plane setup image {k} (generated by kernels::gen; docs/kernels.md §3.3): loaded
                 // over the pixel loop's contexts at the start of a batch whose planes the
                 // cells set up.
.block row
"
            );
            for i in prog.image_ctxs(k) {
                let c = &prog.ctxs[i];
                let _ = writeln!(s, "// {}", c.name);
                for r in 0..8 {
                    let _ = write!(s, "set {},{r} {}; ", prog.index[i], c.text);
                }
                s.push('\n');
            }
            s
        })
        .collect()
}

/// The setup image: the in-cell setup's reloaded contexts, row block from 0.
fn setup_image_text(p: &KernelParams) -> String {
    let mut s = String::from(
        "// In-cell setup image (generated by kernels::gen; docs/kernels.md §3.1): loaded over\n\
         // the pixel loop's contexts at each cell-mode batch start, then the pixel loop back.\n\
         .block row\n",
    );
    setup_region_text(p, crate::cellsetup::Region::Reloaded, &mut s);
    s
}

/// TinyRISC program builder.
struct Prog<'a> {
    s: String,
    col: &'a ColTable,
    label: u32,
}

impl<'a> Prog<'a> {
    fn line(&mut self, l: impl AsRef<str>) {
        self.s.push_str("        ");
        self.s.push_str(l.as_ref());
        self.s.push('\n');
    }
    fn label(&mut self, l: impl AsRef<str>) {
        let _ = writeln!(self.s, "{}:", l.as_ref());
    }
    fn fresh(&mut self, base: &str) -> String {
        self.label += 1;
        format!("{base}_{}", self.label)
    }
    /// All columns run a column-block context.
    fn cb(&mut self, name: &str) {
        let k = self.col.idx(name);
        self.line(format!("cbcast 0,0,col,{k}     // {name}"));
    }
    /// A column-block context that reads the FB: 8 single-column broadcasts, each giving
    /// the column's 8 cells their own entries (dist 2) of a slot.
    fn fb(&mut self, name: &str, slot: usize, bus: Bus, set: u32) {
        let k = self.col.idx(name);
        for line in 0..8 {
            let addr = 64 * slot + 8 * line;
            let cmt = if line == 0 {
                format!("     // {name}")
            } else {
                String::new()
            };
            match bus {
                Bus::A => self.line(format!("sbcb {line},1,col,{k},{set},0,{addr},2{cmt}")),
                Bus::B => self.line(format!("sbcb {line},1,col,{k},{set},1,{addr},2{cmt}")),
            }
        }
    }
    /// Issue the next DMA chunk of the next batch into FB set `target`, if any is left.
    /// $3 memory address, $4 chunks issued, $13 chunks of the batch (8, or 7 in cell
    /// mode); chunk j < 4 goes to bank 0 entry 256·j, chunk j ≥ 4 to bank 1 entry
    /// 256·(j − 3) mod 1024.
    fn dma_step(&mut self, target: u32) {
        let skip = self.fresh("_dskip");
        let b1 = self.fresh("_dbank1");
        let common = self.fresh("_dnext");
        self.line(format!("beq $4, $13, {skip}"));
        self.line("slti $6, $4, 4");
        self.line(format!("beq $6, $0, {b1}"));
        self.line("slli $6, $4, 8");
        self.line(format!("ldfb $3,{target},0,$6,{CHUNK}"));
        self.line(format!("j {common}"));
        self.label(&b1);
        self.line("addi $6, $4, -3");
        self.line("slli $6, $6, 8");
        self.line("andi $6, $6, 1023");
        self.line(format!("ldfb $3,{target},1,$6,{CHUNK}"));
        self.label(&common);
        self.line(format!("addi $3, $3, {CHUNK}"));
        self.line("addi $4, $4, 1");
        self.label(&skip);
    }
    /// Every cell's OUT to slot `sl` of `bank` in FB set `set` (8 column-line `wfbi`: entry
    /// `64·sl + 8·col + row`, the record's layout).
    fn write_cols(&mut self, set: u32, sl: usize, bank: u32) {
        for line in 0..8 {
            self.line(format!(
                "wfbi {line},col,{set},{bank},{}",
                64 * sl + 8 * line
            ));
        }
    }
    /// 16 DIVST steps (column context `DIV`).
    fn divide(&mut self) {
        for _ in 0..16 {
            self.cb("DIV");
        }
    }
    /// The in-cell setup of FB set `set` ([`crate::cellsetup::program`]). The setup image
    /// loads in two parts: contexts 0..19 while the resident loads and sort run, 20.. from
    /// the first use of a reloaded context (that `ldctx` waits for the first part, so no
    /// `dwait` is needed for it), with a `dwait` before the first use of one of them. (20:
    /// the split that measured fastest, about as long to load as the loads and the sort.) The
    /// pixel loop's contexts load back right after the last use of a reloaded context.
    fn setup(&mut self, p: &KernelParams, set: u32) {
        use crate::cellsetup::{Region, Step, INPUTS};
        const SPLIT: usize = 20;
        let prog = crate::cellsetup::program(p.subpixel_bits);
        let n_img = prog.count(Region::Reloaded);
        let num = |k: usize| prog.ctx_number(k, SETUP_CTX);
        let cbcast = |k: usize| format!("cbcast 0,0,row,{}     // {}", num(k), prog.ctxs[k].name);
        let reloaded = |st: &Step| match *st {
            Step::Op(k) | Step::Write { ctx: k, .. } | Step::Load { ctx: k, .. } => {
                (prog.ctxs[k].region == Region::Reloaded).then(|| prog.index[k])
            }
            _ => None,
        };
        let last_reloaded = prog.steps.iter().rposition(|st| reloaded(st).is_some());
        self.line(format!("ldctx $14,0,row,0,{}", 8 * n_img.min(SPLIT)));
        let (mut second_issued, mut second_done) = (n_img <= SPLIT, n_img <= SPLIT);
        for (i, st) in prog.steps.iter().enumerate() {
            if let Some(idx) = reloaded(st) {
                if !second_issued {
                    self.line(format!("addi $6, $14, {}", 8 * SPLIT));
                    self.line(format!("ldctx $6,0,row,{SPLIT},{}", 8 * (n_img - SPLIT)));
                    second_issued = true;
                }
                if idx >= SPLIT && !second_done {
                    self.line("dwait");
                    second_done = true;
                }
            }
            match *st {
                Step::Load { ctx, input } => {
                    let (sl, bank) = (INPUTS[input], 0);
                    for line in 0..8 {
                        let cmt = if line == 0 {
                            format!("     // {}", prog.ctxs[ctx].name)
                        } else {
                            String::new()
                        };
                        self.line(format!(
                            "sbcb {line},1,row,{},{set},{bank},{},2{cmt}",
                            num(ctx),
                            64 * sl + 8 * line
                        ));
                    }
                }
                Step::LoadYPre => self.fb("S_YP", slot::KR_YPRE, Bus::B, set),
                Step::Op(k) => self.line(cbcast(k)),
                Step::Div => self.divide(),
                Step::Write {
                    ctx,
                    to: (sl, bank),
                } => {
                    self.line(cbcast(ctx));
                    self.write_cols(set, sl, bank);
                }
            }
            if Some(i) == last_reloaded {
                self.line(format!("ldctx $15,0,row,0,{PIXEL_CTX_WORDS}"));
            }
        }
    }
    /// The plane setup of FB set `set` ([`crate::cellplanes::program`]). Each image loads
    /// over row contexts 0..31 (from `$14` + [`plane_image_offset`]) in parts of
    /// [`PLANE_PART`] contexts, in the order they are first used: the first part at the
    /// image's start, each next part at the first use of the one before (its `ldctx` waits
    /// for that one to arrive), and a `dwait` before the first use of the last part. So the
    /// cells run each part while the next one loads.
    fn planes(&mut self, p: &KernelParams, set: u32) {
        use crate::cellplanes::Step;
        let prog = crate::cellplanes::program(p.subpixel_bits, p.frac_bits);
        let edge = crate::cellsetup::program(p.subpixel_bits);
        // The current image: (number, its contexts, the next part to load); and how many of
        // its parts have been used so far.
        let mut cur: Option<(usize, usize, usize)> = None;
        let mut used_parts = 0usize;
        for st in &prog.steps {
            let ctx = match *st {
                Step::Load { ctx, .. } | Step::Op(ctx) | Step::Write { ctx, .. } => Some(ctx),
                _ => None,
            };
            if let (Some(k), Some((img, n, next))) = (ctx, cur.as_mut()) {
                let part = prog.index[k] / PLANE_PART;
                let parts = n.div_ceil(PLANE_PART);
                while used_parts <= part {
                    if *next < parts {
                        let (a, b) = (*next * PLANE_PART, (*n).min((*next + 1) * PLANE_PART));
                        self.line(format!(
                            "addi $6, $14, {}",
                            plane_image_offset(*img) + 8 * a as u32
                        ));
                        self.line(format!("ldctx $6,0,row,{a},{}", 8 * (b - a)));
                        *next += 1;
                    } else if used_parts + 1 == parts {
                        self.line("dwait");
                    }
                    used_parts += 1;
                }
            }
            let cmt = |k: usize| format!("     // {}", prog.ctxs[k].name);
            match *st {
                Step::Image(k) => {
                    // (A label per image, for `--profile`.)
                    self.label(format!("planes{k}_{set}"));
                    let n = prog.image_ctxs(k).len();
                    let b = n.min(PLANE_PART);
                    self.line(format!("addi $6, $14, {}", plane_image_offset(k)));
                    self.line(format!("ldctx $6,0,row,0,{}", 8 * b));
                    cur = Some((k, n, 1));
                    used_parts = 0;
                }
                Step::EdgeLoad(input) => {
                    let ctx = edge
                        .steps
                        .iter()
                        .find_map(|s| match *s {
                            crate::cellsetup::Step::Load { ctx, input: i } if i == input => {
                                Some(ctx)
                            }
                            _ => None,
                        })
                        .expect("the edge setup loads every vertex input");
                    let sl = crate::cellsetup::INPUTS[input];
                    for line in 0..8 {
                        self.line(format!(
                            "sbcb {line},1,row,{},{set},0,{},2",
                            edge.ctx_number(ctx, SETUP_CTX),
                            64 * sl + 8 * line
                        ));
                    }
                }
                Step::Load {
                    ctx,
                    at: (sl, bank),
                } => {
                    for line in 0..8 {
                        let c = if line == 0 { cmt(ctx) } else { String::new() };
                        self.line(format!(
                            "sbcb {line},1,row,{},{set},{bank},{},2{c}",
                            prog.index[ctx],
                            64 * sl + 8 * line
                        ));
                    }
                }
                Step::LoadCol(sl) => self.fb("S_YP", sl, Bus::B, set),
                Step::Op(k) => self.line(format!("cbcast 0,0,row,{}{}", prog.index[k], cmt(k))),
                Step::Div => self.divide(),
                Step::Write {
                    ctx,
                    to: (sl, bank),
                } => {
                    self.line(format!("cbcast 0,0,row,{}{}", prog.index[ctx], cmt(ctx)));
                    self.write_cols(set, sl, bank);
                }
            }
        }
    }
    /// Start the DMA job of the batch at $7 (chunk state $3, $4, $13), $7 moves on.
    fn dma_job(&mut self) {
        // Bit 0 of a batch's word 0 is its setup mode (0 cells, 1 host): 7 or 8 chunks
        // follow. (Bit 1, the window flag, is read at the batch's start.)
        self.line("lw $13, 0($7)");
        self.line("addi $3, $7, 1");
        self.line("addi $4, $0, 0");
        self.line("andi $13, $13, 1");
        self.line(format!("addi $13, $13, {}", CHUNKS - 1));
        self.line(format!("addi $7, $7, {BATCH_WORDS}"));
    }
}

fn program_text(col: &ColTable, p: &KernelParams, setup_base: u32) -> String {
    let mut g = Prog {
        s: String::new(),
        col,
        label: 0,
    };
    let _ = writeln!(
        g.s,
        "// Rendering kernel program (generated by kernels::gen; docs/kernels.md §5).\n\
         // $2 batches left, $3/$4/$13 DMA chunk address/chunks issued/chunks, $7 next batch,\n\
         // $1 awake count, $6 scratch, $9 Z clear word, $10 header,\n\
         // $11 cells active at the last refill, $12 refill threshold,\n\
         // $8 the batch's setup mode, $5 its window flag, $9 (after the clear) its\n\
         // long-spans flag, $14 the setup image, $15 the pixel loop's contexts.\n\
         .equ HDR, {}\n.equ SETUP_IMAGE, {}\n.entry main",
        p.data_base, setup_base
    );
    g.label("main");
    g.line("li $1, __ctx_row_base");
    g.line("ldctx $1,0,row,0,__ctx_row_words");
    g.line("li $1, __ctx_col_base");
    g.line("ldctx $1,0,col,0,__ctx_col_words");
    g.line("li $14, SETUP_IMAGE");
    g.line("li $15, __ctx_row_base");
    g.line("li $10, HDR");
    if p.refill == Refill::Sync {
        // Refill threshold: the span loop runs until no cell is awake.
        g.line("addi $12, $0, 1");
    }
    g.line("lw $2, 0($10)");
    g.line("lw $9, 1($10)");
    g.line(format!("addi $7, $10, {HEADER_WORDS}"));
    // An empty scene still clears the Z-buffer (to the background colour).
    g.line("beq $2, $0, empty");
    g.dma_job();
    // First chunk of batch 0 loads while the Z-buffer clears.
    g.dma_step(0);
    if p.reentrant {
        // Header word 2: keep the Z-buffer of the previous chunks.
        g.line("lw $6, 2($10)");
        g.line("bne $6, $0, batch_0");
    }
    g.label("clear");
    g.line("zclr $9");
    g.line("j batch_0");
    for s in 0..2u32 {
        let o = 1 - s;
        g.label(format!("batch_{s}"));
        // The rest of this batch's data (normally already loaded during the last batch).
        g.label(format!("fin_{s}"));
        g.line(format!("beq $4, $13, go_{s}"));
        g.dma_step(s);
        g.line(format!("j fin_{s}"));
        g.label(format!("go_{s}"));
        // $5: the window flag of this batch (its word 0 is the last job's, one batch back).
        g.line(format!("lw $5, -{BATCH_WORDS}($7)"));
        // (Between the load and its first use: no load-use stall.)
        g.line("addi $2, $2, -1");
        // $8: the setup mode (bit 0) and, with cell planes, the planes flag (bit 3).
        g.line(format!(
            "andi $8, $5, {}",
            if p.cell_planes { 9 } else { 1 }
        ));
        g.line("srli $5, $5, 1");
        if p.unroll_long > 0 {
            // $9 (the clear word, free after the clear): long spans in this batch.
            g.line("andi $9, $5, 2");
        }
        g.line("andi $5, $5, 1");
        g.line(format!("beq $2, $0, nonext_{s}"));
        g.dma_job();
        g.line(format!("j init_{s}"));
        g.label(format!("nonext_{s}"));
        g.line("move $4, $13");
        g.label(format!("init_{s}"));
        // Wake every cell, load the registers that live for the whole batch, then put
        // every cell to sleep on L1: "needs its next row".
        g.cb("PT1");
        g.cb("PT2");
        g.cb("PT3");
        // In-cell setup (docs/kernels.md §3.1), unless the host sent the edges (mode 1).
        g.label(format!("setup_{s}"));
        if p.cell_planes {
            // 0: the cells set up the edges, 8: the planes too, 1: the host sent both.
            g.line(format!("beq $8, $0, _edges_{s}"));
            g.line("addi $6, $8, -1");
            g.line(format!("beq $6, $0, _hostset_{s}"));
            g.planes(p, s);
            // (Test hook: every plane value in the FB here.)
            g.label(format!("_planes_{s}"));
            g.label(format!("_edges_{s}"));
            g.label(format!("edges_{s}"));
        } else {
            g.line(format!("bne $8, $0, _hostset_{s}"));
        }
        g.setup(p, s);
        // (Test hook: every edge value in the FB here.)
        g.label(format!("_setup_{s}"));
        g.label(format!("_hostset_{s}"));
        g.label(format!("regs_{s}"));
        g.fb("I_Y", slot::KR_YPRE, Bus::B, s);
        if p.order_keys {
            // ztie: every cell's order key from the record's step entry (`ZSTOR r0 #0`),
            // once per batch (the key register keeps it); then step from the same entry.
            g.fb("KEY", slot::MR_STEP, Bus::B, s);
            g.cb("ONE");
        }
        g.fb("I_STEP", slot::MR_STEP, Bus::B, s);
        for (c, name, sl, bus) in [
            (0, "I_MZ", slot::MZ_HIZ, Bus::A),
            (1, "I_MR", slot::MR_STEP, Bus::A),
            (2, "I_MG", slot::MG_MB, Bus::A),
            (3, "I_MB", slot::MG_MB, Bus::B),
        ] {
            if p.interpolate[c] {
                g.fb(name, sl, bus, s);
            }
        }
        // A cell-mode batch reloads the pixel loop's contexts (§3.1): the first row step's
        // `ldfb` waits for that load before any span runs; with no chunk left to load, wait
        // here.
        g.line(format!("bne $4, $13, _loading_{s}"));
        g.line("dwait");
        g.label(format!("_loading_{s}"));
        g.cb("PB1");
        g.line("addi $11, $0, 0");
        // Refill: park the active cells (L3), wake the ones that need a row (L1), step them.
        // $11 = cells active when the refill started.
        g.label(format!("refill_{s}"));
        g.cb("PB3");
        g.cb("PT1");
        g.cb("YINC");
        g.fb("CMPJ", slot::QR_JEND, Bus::B, s);
        g.cb("PBD");
        g.line("rcawk $1");
        g.line(format!("bne $1, $0, rowstep_{s}"));
        g.line(format!("beq $11, $0, done_{s}"));
        g.line(format!("j wake_{s}"));
        g.label(format!("rowstep_{s}"));
        g.fb("NN", slot::KR_YPRE, Bus::B, s);
        // Left edge → r2, right edge → r0.
        for (dslot, rrslot, kslot, qslot, b0slot, qn, aq, b0) in [
            (
                slot::RRL_DL,
                slot::RRL_DL,
                slot::KL_DR,
                slot::QL_B0L,
                slot::QL_B0L,
                "QNL",
                "AQL",
                "B0L",
            ),
            (
                slot::KL_DR,
                slot::RRR_B0R,
                slot::KR_YPRE,
                slot::QR_JEND,
                slot::RRR_B0R,
                "QNR",
                "AQR",
                "B0R",
            ),
        ] {
            g.fb("LD", dslot, Bus::B, s);
            g.fb("RR", rrslot, Bus::A, s);
            g.fb("KADD", kslot, Bus::A, s);
            g.divide();
            g.fb(qn, qslot, Bus::A, s);
            g.cb(aq);
            g.fb(b0, b0slot, Bus::B, s);
            // Two DMA chunks per row step, ~250 cycles apart: after the first edge (late
            // enough that a cell-mode batch's reload of the pixel loop is done by then, so
            // its first row step does not stall) and at the end.
            if qn == "QNL" {
                g.dma_step(o);
            }
        }
        g.cb("EMIN");
        g.cb("EMAX");
        // The x window, only in batches where a piece needs it (pack::WINDOW_FLAG): two FB
        // reads (32 cycles) against one context.
        let (nowin, win) = (g.fresh("_nowin"), g.fresh("_win"));
        g.line(format!("beq $5, $0, {nowin}"));
        g.fb("XLO", slot::MYZ_XLO, Bus::B, s);
        g.fb("XHI", slot::MYR_XHI, Bus::B, s);
        g.line(format!("j {win}"));
        g.label(&nowin);
        g.cb("XNW");
        g.label(&win);
        g.cb("DEC0");
        g.cb("KK");
        g.cb("PBE");
        g.cb("KKM");
        if p.interpolate.iter().any(|&i| i) {
            g.fb("XR", slot::MYG_XREF, Bus::B, s);
            g.cb("XRM");
            g.fb("YR", slot::MYB_YREF, Bus::B, s);
            g.cb("YRM");
        }
        const BHI: [&str; 4] = ["BHI0", "BHI1", "BHI2", "BHI3"];
        const BLO: [&str; 4] = ["BLO0", "BLO1", "BLO2", "BLO3"];
        const BX: [&str; 4] = ["BX0", "BX1", "BX2", "BX3"];
        const BY: [&str; 4] = ["BY0", "BY1", "BY2", "BY3"];
        const V0: [&str; 4] = ["V00", "V01", "V02", "V03"];
        const V1: [&str; 4] = ["V10", "V11", "V12", "V13"];
        let hi_slot = |c: usize| if c == 0 { slot::MZ_HIZ } else { slot::lohi(c) };
        for c in (0..CHANNELS).filter(|&c| p.interpolate[c]) {
            let hs = hi_slot(c);
            g.fb(BHI[c], hs, Bus::B, s);
            if c > 0 {
                g.fb(BLO[c], slot::lohi(c), Bus::A, s);
            }
            g.cb(BX[c]);
            g.fb(BY[c], slot::my(c), Bus::A, s);
        }
        g.cb("X0");
        const LC: [&str; 4] = ["LC0", "LC1", "LC2", "LC3"];
        for c in (0..CHANNELS).filter(|&c| !p.interpolate[c]) {
            g.fb(LC[c], hi_slot(c), Bus::B, s);
        }
        // First pixel's values; z last, so OUT ends as z base·2^F (row 6's fix-up need).
        for c in [1, 2, 3, 0].into_iter().filter(|&c| p.interpolate[c]) {
            g.cb(V0[c]);
            g.cb(V1[c]);
        }
        g.dma_step(o);
        for k in 0..2 {
            g.line(format!(
                "cbcast 0,0,row,{}     // row fix-up {k}",
                FIXUP + k
            ));
        }
        // Resume the parked cells; the span loop runs until the refill threshold.
        g.label(format!("wake_{s}"));
        g.cb("PT3");
        g.line("rcawk $11");
        g.line(format!("beq $11, $0, refill_{s}"));
        match p.refill {
            // The threshold is 1 for the whole run (set at the start).
            Refill::Sync => {}
            Refill::Async(k) => {
                g.line(format!("srai $12, $11, {}", k.clamp(1, 6)));
                g.line("sub $12, $11, $12");
            }
        }
        if p.unroll_long > 0 {
            g.line(format!("bne $9, $0, spanlong_{s}"));
        }
        let span_loop = |g: &mut Prog, label: String, unroll: u32| {
            g.label(&label);
            for _ in 0..unroll {
                for t in 0..PERIOD {
                    g.line(format!("cbcast 0,0,row,{t}"));
                }
            }
            g.line("rcawk $1");
            g.line("slt $6, $1, $12");
            g.line(format!("beq $6, $0, {label}"));
            g.line("move $11, $1");
            g.line(format!("j refill_{s}"));
        };
        span_loop(&mut g, format!("span_{s}"), p.unroll.clamp(1, 2));
        if p.unroll_long > 0 {
            span_loop(&mut g, format!("spanlong_{s}"), p.unroll_long.clamp(1, 8));
        }
        g.label(format!("done_{s}"));
        g.line("beq $2, $0, finish");
        g.line(format!("j batch_{o}"));
    }
    g.label("empty");
    g.line("zclr $9");
    g.label("finish");
    g.line("halt");
    g.s
}

/// Generate and assemble the kernel. The program goes at word 0, the context images right
/// after it; `params.data_base` must lie beyond [`KernelSource::end`] (see [`build`]).
pub fn generate(params: &KernelParams) -> Result<KernelSource, AsmError> {
    let col = col_table(params);
    let contexts = contexts_text(&col, params);
    let setup_contexts = setup_image_text(params);
    // Pass 1 places the contexts far away to learn the program's length (`li` is always
    // two words, so the length does not depend on the addresses) and the images' sizes.
    let far = KernelOptions {
        ctx_base: 1 << 24,
        ..KernelOptions::default()
    };
    let k = build_kernel(
        Some(Source::new(
            "kernel.s",
            &program_text(&col, params, 1 << 25),
        )),
        Some(Source::new("kernel.ctx", &contexts)),
        &far,
    )?;
    let prog_end = k
        .program
        .as_ref()
        .map(|p| {
            p.segments
                .iter()
                .map(|s| s.addr + s.words.len() as u32)
                .max()
                .unwrap_or(0)
        })
        .unwrap_or(0);
    let (row_words, col_words) = k
        .contexts
        .as_ref()
        .map(|c| (c.row.len() as u32, c.col.len() as u32))
        .unwrap_or((0, 0));
    // Program, the resident contexts (row then column image), the setup image.
    let ctx_base = prog_end.next_multiple_of(8);
    let setup_base = (ctx_base + row_words + col_words).next_multiple_of(8);
    let program = program_text(&col, params, setup_base);
    let opts = KernelOptions {
        ctx_base,
        ..KernelOptions::default()
    };
    let mut k = build_kernel(
        Some(Source::new("kernel.s", &program)),
        Some(Source::new("kernel.ctx", &contexts)),
        &opts,
    )?;
    // The reloaded context images (the setup image, then the plane images), each
    // assembled alone at its address and appended to the kernel's image.
    let plane_contexts = plane_image_texts(params);
    let images = std::iter::once(("setup.ctx".to_string(), &setup_contexts, setup_base)).chain(
        plane_contexts.iter().enumerate().map(|(i, t)| {
            (
                format!("planes{i}.ctx"),
                t,
                setup_base + plane_image_offset(i),
            )
        }),
    );
    for (name, text, ctx_base) in images {
        let img = build_kernel(
            None,
            Some(Source::new(&name, text)),
            &KernelOptions {
                ctx_base,
                ..KernelOptions::default()
            },
        )?;
        k.image.segments.extend(
            img.image
                .segments
                .into_iter()
                .filter(|s| !s.words.is_empty()),
        );
    }
    let end = k.image.end() as u32;
    let contexts_used = k
        .contexts
        .as_ref()
        .map(|c| (c.row.len() / 8, c.col.len() / 8))
        .unwrap_or((0, 0));
    Ok(KernelSource {
        program,
        contexts,
        setup_contexts,
        plane_contexts,
        image: k.image,
        end,
        contexts_used,
        data_base: params.data_base,
        labels: k
            .program
            .as_ref()
            .map(|p| {
                p.labels()
                    .into_iter()
                    .flat_map(|(a, ns)| ns.into_iter().map(move |n| (a, n)))
                    .collect()
            })
            .unwrap_or_default(),
    })
}

/// Generate the kernel with its data at the first multiple of 256 after the image (or at
/// `data_base` if given and free).
pub fn build(data_base: Option<u32>, params: &KernelParams) -> Result<KernelSource, AsmError> {
    let probe = generate(&KernelParams {
        data_base: 0,
        ..*params
    })?;
    let base = match data_base {
        Some(b) if b >= probe.end => b,
        _ => probe.end.next_multiple_of(256),
    };
    generate(&KernelParams {
        data_base: base,
        ..*params
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn assembles_and_fits_the_context_memory() {
        let k = build(None, &KernelParams::default()).expect("kernel assembles");
        assert!(
            k.contexts_used.0 <= 64 && k.contexts_used.1 <= 64,
            "{:?}",
            k.contexts_used
        );
        assert!(k.end < 0x1000, "kernel image ends at {:#x}", k.end);
    }

    #[test]
    fn the_order_key_kernel_fits_and_the_default_is_unchanged() {
        // `ztie`: KEY and ONE fit because identical column contexts are shared; the
        // default kernel's table keeps one context per name.
        for p in [
            KernelParams::default(),
            KernelParams {
                cell_planes: true,
                ..KernelParams::default()
            },
        ] {
            let base = build(None, &p).expect("base kernel");
            let k = build(
                None,
                &KernelParams {
                    order_keys: true,
                    ..p
                },
            )
            .expect("ztie kernel assembles");
            assert!(k.contexts_used.1 <= 64, "{:?}", k.contexts_used);
            assert!(k.program.contains("KEY") && !base.program.contains("KEY"));
            assert_eq!(base.contexts, build(None, &p).unwrap().contexts);
        }
    }

    #[test]
    fn the_setup_fits_its_two_regions() {
        use crate::cellsetup::{program, Region};
        for s in 1..=4 {
            let p = program(s);
            assert!(p.count(Region::Reloaded) <= PERIOD, "S {s}");
            assert!(SETUP_CTX + p.count(Region::Resident) <= 64, "S {s}");
            let k = build(
                None,
                &KernelParams {
                    subpixel_bits: s,
                    ..KernelParams::default()
                },
            )
            .expect("kernel assembles");
            assert!(k.contexts_used.0 <= 64, "{:?}", k.contexts_used);
        }
    }

    #[test]
    fn stagger_never_shares_a_port() {
        // Every cycle of the period, at most one ZSTOR context per port.
        for t in 0..PERIOD {
            let mut ports = [0u32; 2];
            for r in 0..8 {
                if let (Some(text), _) = pixel_context(r, t) {
                    if let Some(mask) = text.strip_prefix("ZSTOR r0 #0x") {
                        let m = u32::from_str_radix(mask, 16).unwrap();
                        for p in 0..8 {
                            if m >> p & 1 == 1 {
                                ports[p & 1] += 1;
                            }
                        }
                    }
                }
            }
            assert!(ports[0] <= 1 && ports[1] <= 1, "cycle {t}: {ports:?}");
        }
    }
}
