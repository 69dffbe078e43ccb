//! The last stage of a render: the image read back from the Z-buffer, the measurements, the
//! error against the reference, and the report `morpho render` prints or writes as JSON.

use crate::engine::Engine;
use crate::error::KernelError;
use crate::format;
use crate::machine::MachineOutput;
use crate::pack::Strategy;
use crate::setup::SetupOptions;
use scene::render::{Framebuffer, RenderStats};
use serde::Serialize;
use std::fmt::Write as _;

/// Speed at one clock.
#[derive(Clone, Debug, Serialize)]
pub struct Speed {
    pub clock_mhz: f64,
    pub fps: f64,
    pub triangles_per_s: f64,
    /// Same figures without the Z-buffer clear (the source's numbers exclude it).
    pub fps_no_clear: f64,
    pub triangles_per_s_no_clear: f64,
}

/// The error of an image against the reference.
#[derive(Clone, Debug, Default, Serialize)]
pub struct ImageError {
    /// Over all pixels and channels (∞ when identical).
    pub psnr_db: f64,
    pub max_abs_error: u32,
    pub pixels_differing: u64,
    pub pixels_differing_pct: f64,
    /// Pixels that differ, as a share of the pixels either image covers.
    pub covered_differing_pct: f64,
    /// Pixels covered in one image and not in the other.
    pub coverage_mismatches: u64,
    pub reference_fragments: u64,
    /// Depth error in kernel depth units (`16 + d·32735`) over the pixels both cover.
    pub depth_max_error: f64,
    pub depth_mean_error: f64,
    /// Max abs error per channel R, G, B.
    pub max_abs_error_rgb: [u32; 3],
}

/// What a kernel run measured.
#[derive(Clone, Debug, Default, Serialize)]
pub struct KernelStats {
    pub cycles: u64,
    /// Cycles of the Z-buffer clear (`zclr`: W·H/2), included in `cycles`.
    pub clear_cycles: u64,
    pub pieces: u64,
    pub batches: u64,
    /// Batches whose edges the host set up (host mode: `--host-setup`, or a piece the
    /// cells cannot set up); the others the cells set up (docs/kernels.md §3.1).
    pub batches_host_setup: u64,
    /// Batches whose attribute planes the cells set up (`--cell-planes`, docs/kernels.md
    /// §3.3); the host set up the others' planes.
    pub batches_cell_planes: u64,
    /// Kernel runs: 1, or more for scenes of over [`CHUNK_BATCHES`] batches.
    pub chunks: u64,
    /// Fragments sent to the Z-buffer and on screen (= the reference's fragment count).
    pub fragments: u64,
    pub fragments_per_cycle: f64,
    /// ... over the cycles without the clear.
    pub fragments_per_cycle_no_clear: f64,
    pub cycles_per_triangle: f64,
    pub z_requests: [u64; 2],
    pub z_writes: [u64; 2],
    pub z_conflicts: u64,
    pub z_clipped: u64,
    /// Requests per port-cycle (2 per cycle at most), without the clear.
    pub z_port_utilisation: f64,
    pub cell_cycles_executed: u64,
    pub cell_cycles_predicated_off: u64,
    pub cell_cycles_idle: u64,
    pub cell_cycles_sleeping: u64,
    pub overflow_events: u64,
    pub contexts_row: usize,
    pub contexts_col: usize,
    pub program_words: u32,
    pub dma_words: u64,
    pub stalls_fb_interlock: u64,
    pub stalls_dma: u64,
    pub stalls_drain: u64,
    pub speed: Vec<Speed>,
    /// Cycles per program region (with `profile`).
    pub profile: Vec<(String, u64)>,
}

/// The report of `morpho render` (`--json`).
#[derive(Clone, Debug, Serialize)]
pub struct RenderReport {
    pub scene: String,
    pub engine: Engine,
    pub strategy: Strategy,
    pub width: u32,
    pub height: u32,
    pub subpixel_bits: u32,
    /// Interpolation fraction bits F.
    pub frac_bits: u32,
    pub triangles: u64,
    pub triangles_rasterized: u64,
    pub kernel: Option<KernelStats>,
    pub error: Option<ImageError>,
    /// Reference render time on the host, for scale.
    pub reference_seconds: Option<f64>,
    /// The scene-specialised kernel's switches (kernel engines only).
    pub specialisation: Option<crate::specialise::Specialisation>,
    /// How triangle halves were cut into pieces (tiles, docs/kernels.md §3.2; kernel
    /// engines only).
    pub setup: Option<SetupOptions>,
    /// Triangles the front end did not send, by reason.
    pub skipped: Skipped,
    /// What the user should know about this render: nothing drawn, a stretched image.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub warnings: Vec<String>,
    /// Set when the kernel stopped at the cycle limit: the image and counts are the
    /// machine's at that cycle, not a finished frame.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub partial: Option<Partial>,
}

/// Where a partial render stopped.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct Partial {
    /// The cycle limit it hit (`--max-cycles`).
    pub cycle_limit: u64,
    /// Triangles read from the scene by then (the kernel had drawn fewer).
    pub triangles_read: u64,
}

/// Triangles the front end did not send, by reason (`RenderStats`' counters).
#[derive(Clone, Copy, Debug, Default, Serialize)]
pub struct Skipped {
    /// Zero area after snapping (a point cloud's, a sliver's).
    pub zero_area: u64,
    /// Wholly outside the image.
    pub off_screen: u64,
    /// Back faces (`--cull-backfaces`).
    pub culled: u64,
    /// Wholly behind a perspective eye's near plane.
    pub behind: u64,
    /// Non-finite or absurdly large coordinates.
    pub rejected: u64,
}

impl Skipped {
    pub fn of(s: &RenderStats) -> Skipped {
        Skipped {
            zero_area: s.triangles_degenerate,
            off_screen: s.triangles_offscreen,
            culled: s.triangles_culled,
            behind: s.triangles_behind,
            rejected: s.triangles_rejected,
        }
    }

    /// `, 3 zero-area, 12 off screen` (the non-zero counts).
    pub fn text(&self) -> String {
        [
            (self.zero_area, "zero-area"),
            (self.off_screen, "off screen"),
            (self.culled, "culled"),
            (self.behind, "behind the eye"),
            (self.rejected, "rejected"),
        ]
        .iter()
        .filter(|(n, _)| *n > 0)
        .map(|(n, what)| format!(", {n} {what}"))
        .collect()
    }
}

/// The run's measurements: the machine's counters over all chunks, the kernel that ran and
/// the batches, with the speed at each of `clocks_mhz`.
pub fn kernel_stats(
    m: &MachineOutput,
    pieces: u64,
    (w, h): (u32, u32),
    triangles: u64,
    clocks_mhz: &[f64],
) -> KernelStats {
    let run = &m.engine.run;
    let kernel = &m.kernel;
    let (mc, r) = (&run.counters.module, &run.counters.risc);
    let cycles = run.cycles;
    // The clears' cycles as run: each zclr's issue cycle and the cycles it held the
    // TinyRISC (W·H/2 a clear on the source's machine, 1 with fastclear).
    let clear = if mc.z.clears > 0 {
        mc.z.clears + r.stalls.zclr
    } else {
        (w as u64 * h as u64).div_ceil(2)
    };
    let z = &mc.z;
    let fragments = z.requests[0] + z.requests[1]
        - z.conflicts[0]
        - z.conflicts[1]
        - z.clipped[0]
        - z.clipped[1];
    let busy = cycles.saturating_sub(clear).max(1);
    KernelStats {
        cycles,
        clear_cycles: clear,
        pieces,
        batches: m.batches,
        batches_host_setup: m.host_batches,
        batches_cell_planes: m.planes_batches,
        chunks: m.chunks,
        fragments,
        fragments_per_cycle: fragments as f64 / cycles.max(1) as f64,
        fragments_per_cycle_no_clear: fragments as f64 / busy as f64,
        cycles_per_triangle: busy as f64 / triangles.max(1) as f64,
        z_requests: z.requests,
        z_writes: z.writes,
        z_conflicts: z.conflicts[0] + z.conflicts[1],
        z_clipped: z.clipped[0] + z.clipped[1],
        z_port_utilisation: (z.requests[0] + z.requests[1]) as f64 / (2 * busy) as f64,
        cell_cycles_executed: mc.cells.executed,
        cell_cycles_predicated_off: mc.cells.predicated_off,
        cell_cycles_idle: mc.cells.idle,
        cell_cycles_sleeping: mc.cells.sleeping,
        overflow_events: mc.cells.overflow16,
        contexts_row: kernel.contexts_used.0,
        contexts_col: kernel.contexts_used.1,
        program_words: kernel
            .image
            .segments
            .first()
            .map(|s| s.words.len() as u32)
            .unwrap_or(0),
        dma_words: mc.dma.ldctx_words + mc.dma.ldfb_words,
        stalls_fb_interlock: r.stalls.fb_interlock,
        stalls_dma: r.stalls.dma_busy,
        stalls_drain: r.stalls.array_drain,
        speed: speeds(cycles, busy, triangles, clocks_mhz),
        profile: m.engine.profile.clone(),
    }
}

/// Frames and triangles per second at each clock, with and without the clear.
fn speeds(cycles: u64, busy: u64, triangles: u64, clocks_mhz: &[f64]) -> Vec<Speed> {
    clocks_mhz
        .iter()
        .map(|&mhz| {
            let secs = cycles as f64 / (mhz * 1e6);
            let secs_nc = busy as f64 / (mhz * 1e6);
            Speed {
                clock_mhz: mhz,
                fps: 1.0 / secs,
                triangles_per_s: triangles as f64 / secs,
                fps_no_clear: 1.0 / secs_nc,
                triangles_per_s_no_clear: triangles as f64 / secs_nc,
            }
        })
        .collect()
}

/// The image the Z-buffer holds: colours unbiased, depths back in [0, 1] (0: not covered).
pub fn image_from_zbuffer(
    (w, h): (u32, u32),
    background: [u8; 3],
    depth: &[u16],
    colours: &[u32],
) -> Result<Framebuffer, KernelError> {
    let mut fb = Framebuffer::new(w, h, background)?;
    for (i, c) in colours.iter().enumerate() {
        fb.color[3 * i..3 * i + 3].copy_from_slice(&format::unbias_colour(*c));
    }
    for (d, z) in fb.depth.iter_mut().zip(depth) {
        *d = if *z == 0 {
            0.0
        } else {
            (*z as f64 - format::DEPTH_OFFSET) / format::DEPTH_SCALE
        };
    }
    Ok(fb)
}

/// Compare an image (with its kernel depths) against the reference.
pub fn compare(fb: &Framebuffer, depth: &[u16], r: &Framebuffer, rs: &RenderStats) -> ImageError {
    let n = (fb.width as usize) * (fb.height as usize);
    let (mut sq, mut maxe, mut differ, mut cover_mis, mut covered) = (0u64, 0u32, 0u64, 0u64, 0u64);
    let mut max_rgb = [0u32; 3];
    let (mut dmax, mut dsum, mut both) = (0f64, 0f64, 0u64);
    for i in 0..n {
        let (a, b) = (&fb.color[3 * i..3 * i + 3], &r.color[3 * i..3 * i + 3]);
        let mut d = false;
        for c in 0..3 {
            let e = (a[c] as i32 - b[c] as i32).unsigned_abs();
            sq += (e * e) as u64;
            maxe = maxe.max(e);
            max_rgb[c] = max_rgb[c].max(e);
            d |= e != 0;
        }
        differ += d as u64;
        let (ka, kb) = (depth.get(i).is_some_and(|&z| z > 0), r.depth[i] > 0.0);
        cover_mis += (ka != kb) as u64;
        covered += (ka || kb) as u64;
        if ka && kb {
            let e = (depth[i] as f64 - format::depth_value(r.depth[i])).abs();
            dmax = dmax.max(e);
            dsum += e;
            both += 1;
        }
    }
    let mse = sq as f64 / (3 * n.max(1)) as f64;
    ImageError {
        psnr_db: if mse == 0.0 {
            f64::INFINITY
        } else {
            10.0 * (255.0f64 * 255.0 / mse).log10()
        },
        max_abs_error: maxe,
        pixels_differing: differ,
        pixels_differing_pct: 100.0 * differ as f64 / n.max(1) as f64,
        covered_differing_pct: 100.0 * differ as f64 / covered.max(1) as f64,
        coverage_mismatches: cover_mis,
        reference_fragments: rs.fragments,
        depth_max_error: dmax,
        depth_mean_error: dsum / both.max(1) as f64,
        max_abs_error_rgb: max_rgb,
    }
}

impl RenderReport {
    /// Human-readable summary (what `morpho render` prints).
    pub fn summary(&self) -> String {
        let mut s = String::new();
        if let Some(p) = &self.partial {
            let _ = writeln!(
                s,
                "PARTIAL: the kernel stopped at the cycle limit ({} cycles) with {} triangles \
                 read; image and counts are as they stood then",
                p.cycle_limit, p.triangles_read
            );
        }
        let _ = writeln!(
            s,
            "{}: {}x{} (1/{} px grid), {} triangles ({} on screen{}), engine {:?}, strategy {}",
            self.scene,
            self.width,
            self.height,
            1u32 << self.subpixel_bits,
            self.triangles,
            self.triangles_rasterized,
            self.skipped.text(),
            self.engine,
            self.strategy.number()
        );
        if let Some(k) = &self.kernel {
            self.kernel_lines(k, &mut s);
        }
        if let Some(e) = &self.error {
            let _ = writeln!(
                s,
                "vs reference: PSNR {:.2} dB, max abs error {}, {} pixels differ ({:.3}% of all, {:.3}% of covered), {} coverage mismatches, reference fragments {}",
                e.psnr_db, e.max_abs_error, e.pixels_differing, e.pixels_differing_pct, e.covered_differing_pct, e.coverage_mismatches, e.reference_fragments
            );
        }
        if let Some(t) = self.reference_seconds {
            let _ = writeln!(s, "reference render on the host: {:.3} s", t);
        }
        s
    }

    /// The kernel run's lines: work, setup, speed, fragments, cells, kernel, profile.
    fn kernel_lines(&self, k: &KernelStats, s: &mut String) {
        let chunks = if k.chunks > 1 {
            format!(" ({} kernel runs)", k.chunks)
        } else {
            String::new()
        };
        let tiles = match &self.setup {
            Some(o) if o.tile_rows > 0 => format!(
                " (tiles {}x{}, at least {} cycles each)",
                o.max_width, o.tile_rows, o.tile_work
            ),
            Some(_) => " (tiles off)".to_string(),
            None => String::new(),
        };
        let _ = writeln!(
            s,
            "cycles {} (Z clear {}), {} pieces{tiles} in {} batches{chunks}, {:.1} cycles/triangle",
            k.cycles, k.clear_cycles, k.pieces, k.batches, k.cycles_per_triangle
        );
        let _ = writeln!(
            s,
            "edge setup: {} batches in the cells, {} on the host; attribute planes: {} batches in the cells, {} on the host",
            k.batches - k.batches_host_setup,
            k.batches_host_setup,
            k.batches_cell_planes,
            k.batches - k.batches_cell_planes
        );
        for sp in &k.speed {
            let _ = writeln!(
                s,
                "  at {:.0} MHz: {:.1} fps, {:.0} triangles/s (without clear: {:.1} fps, {:.0} triangles/s)",
                sp.clock_mhz, sp.fps, sp.triangles_per_s, sp.fps_no_clear, sp.triangles_per_s_no_clear
            );
        }
        machine_lines(k, s);
        if let Some(sp) = &self.specialisation {
            let _ = writeln!(
                s,
                "kernel: {} (general kernel: {} row + {} column contexts, {} program words); F = {}",
                if sp.specialised {
                    format!("specialised: {}", sp.features.join("; "))
                } else if k.chunks > 1 {
                    // Built at the first chunk, before the later pieces are known.
                    "general, re-entrant (chunked scene: not specialised)".to_string()
                } else {
                    "general".to_string()
                },
                sp.general_contexts.0,
                sp.general_contexts.1,
                sp.general_program_words,
                self.frac_bits
            );
        }
        if !k.profile.is_empty() {
            let parts: Vec<String> = k
                .profile
                .iter()
                .map(|(n, c)| format!("{n} {:.1}%", 100.0 * *c as f64 / k.cycles.max(1) as f64))
                .collect();
            let _ = writeln!(s, "profile: {}", parts.join(", "));
        }
    }
}

/// The machine's counters: fragments and Z ports, cell-cycles, contexts, DMA and stalls.
fn machine_lines(k: &KernelStats, s: &mut String) {
    let cc = k.cell_cycles_executed
        + k.cell_cycles_predicated_off
        + k.cell_cycles_idle
        + k.cell_cycles_sleeping;
    if cc == 0 && k.cycles > 0 {
        // An engine without the module's counters (the Verilated system): no zeros that
        // read as measurements.
        let _ = writeln!(
            s,
            "fragments, Z ports, cell-cycles and DMA words: not counted by this engine\ncontexts: {} row + {} column; program {} words; stalls: FB interlock {}, DMA {}, drain {}",
            k.contexts_row, k.contexts_col, k.program_words, k.stalls_fb_interlock, k.stalls_dma, k.stalls_drain
        );
        return;
    }
    let cc = cc.max(1) as f64;
    let _ = writeln!(
        s,
        "fragments {} ({:.3}/cycle, {:.3}/cycle without clear); Z ports: {}/{} requests, {:.1}% utilisation, {} conflicts, {} clipped",
        k.fragments,
        k.fragments_per_cycle,
        k.fragments_per_cycle_no_clear,
        k.z_requests[0],
        k.z_requests[1],
        100.0 * k.z_port_utilisation,
        k.z_conflicts,
        k.z_clipped
    );
    let _ = writeln!(
        s,
        "cell-cycles: executed {:.1}%, predicated-off {:.1}%, idle {:.1}%, sleeping {:.1}%; 16-bit overflows {}",
        100.0 * k.cell_cycles_executed as f64 / cc,
        100.0 * k.cell_cycles_predicated_off as f64 / cc,
        100.0 * k.cell_cycles_idle as f64 / cc,
        100.0 * k.cell_cycles_sleeping as f64 / cc,
        k.overflow_events
    );
    let _ = writeln!(
        s,
        "contexts: {} row + {} column; program {} words; DMA {} words; stalls: FB interlock {}, DMA {}, drain {}",
        k.contexts_row, k.contexts_col, k.program_words, k.dma_words, k.stalls_fb_interlock, k.stalls_dma, k.stalls_drain
    );
}
