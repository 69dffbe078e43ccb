//! Per-triangle setup: a projected, lit, snapped [`ScreenTriangle`] becomes *pieces*, the
//! trapezoids one cell renders (docs/kernels.md §3).
//!
//! A triangle is cut at its middle vertex into the half whose rows lie between v0 and v1
//! (the "lower" half in the source's y-down terms) and the half between v1 and v2. A half
//! is a trapezoid: two edges, a row range, nothing that changes from row to row except the
//! two edge walkers. Each half may be cut further into pieces (by rows, or by an x window)
//! when its extent would overflow a 12-bit multiplier operand; cuts are exact because every
//! piece uses the same edges and the same integer bound arithmetic as the whole.

use crate::format::{self, fits16, K12, MAX_EXP};
use scene::raster::FixedTriangle;
use scene::render::ScreenTriangle;

use crate::piece::{Half, Piece, CHANNELS};

/// How halves are cut into pieces (docs/kernels.md §3.2). The limits are performance and
/// precision knobs, not correctness limits: any value ≤ 2048 keeps the arithmetic exact.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
pub struct SetupOptions {
    /// Rows per piece at most. The y-mantissa's rounding error grows with the distance
    /// from the reference row: ½·Δy/2^F units, 0.25/256 LSB at 512.
    pub max_rows: u32,
    /// Window width per piece at most (same argument for x), and the tile width.
    pub max_width: u32,
    /// Tile height: a half is cut into bands of about this many rows (more for narrow
    /// halves, see `tile_work`), so that the 64 cells of a batch, which advance row by
    /// row together, get pieces of one shape. 0: no bands (pieces of `max_rows`).
    pub tile_rows: u32,
    /// Work a band should carry at least, in array cycles (row steps and span
    /// iterations): narrow halves get taller bands, so that a batch lasts longer than its
    /// DMA and its start-up.
    pub tile_work: u32,
    /// Interpolation fraction bits F (docs/kernels.md §2; `format::check_frac_bits`): the
    /// kernel must be generated with the same F (`gen::KernelParams::frac_bits`).
    pub frac_bits: u32,
    /// Let the cells set up the attribute planes (docs/kernels.md §3.3): vertices are
    /// ordered so that A2 > 0 (no pixel changes) and each piece gets the values the
    /// cells compute, when they are valid. The kernel must be generated with
    /// `gen::KernelParams::cell_planes`.
    pub cell_planes: bool,
}

impl Default for SetupOptions {
    fn default() -> Self {
        SetupOptions {
            max_rows: 512,
            max_width: 512,
            tile_rows: 4,
            tile_work: 8192,
            frac_bits: format::F,
            cell_planes: false,
        }
    }
}

impl SetupOptions {
    /// No tiling: pieces as large as the formats allow (`--tile off`; the layout before
    /// tiles existed: 512 rows, 1024 pixels).
    pub fn untiled() -> SetupOptions {
        SetupOptions {
            max_rows: 512,
            max_width: 1024,
            tile_rows: 0,
            ..SetupOptions::default()
        }
    }
}

/// Array cycles of one row step and of one pixel iteration per cell (docs/kernels.md §5),
/// for sizing tiles only.
const ROW_STEP_CYCLES: i128 = 500;
const PIXEL_CYCLES: i128 = 35;

/// Why a triangle cannot be set up.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum SetupError {
    #[error("triangle coordinates exceed the 16-bit edge-walker range ({0})")]
    Range(&'static str),
    #[error("{0}")]
    Params(String),
}

/// An edge a → b in grid units with `ya < yb`.
#[derive(Clone, Copy, Debug)]
struct Edge {
    xa: i128,
    ya: i128,
    xb: i128,
    yb: i128,
}

fn ceil_div(p: i128, q: i128) -> i128 {
    -((-p).div_euclid(q))
}

impl Edge {
    fn d(&self) -> i128 {
        self.yb - self.ya
    }
    fn dx(&self) -> i128 {
        self.xb - self.xa
    }
    /// (b, E) at row j: b = ⌈N/(one·D)⌉ with N the reference's numerator, E = ⌊(b·one·D − N)/one⌋.
    fn state(&self, j: i128, bits: u32) -> (i128, i128) {
        let one = 1i128 << bits;
        let half = one / 2;
        let d = self.d();
        let yc = j * one + half;
        let n = self.xa * d + (yc - self.ya) * self.dx() - half * d;
        let b = ceil_div(n, one * d);
        let e = b * one * d - n;
        (b, e.div_euclid(one))
    }
    fn bound(&self, j: i128, bits: u32) -> i128 {
        self.state(j, bits).0
    }
    fn q(&self) -> i128 {
        self.dx().div_euclid(self.d())
    }
    fn rr(&self) -> i128 {
        self.dx().rem_euclid(self.d())
    }
}

/// Attribute planes in kernel units: value(i, j) at pixel centre (i+½, j+½) is
/// `a0 + ddx·(i+½−x0) + ddy·(j+½−y0)`, exactly the reference's construction.
#[derive(Clone, Copy, Debug)]
pub struct Planes {
    pub a0: [f64; CHANNELS],
    pub ddx: [f64; CHANNELS],
    pub ddy: [f64; CHANNELS],
    pub x0: f64,
    pub y0: f64,
    /// The vertex values (kernel units, input order), for the cells' own plane setup.
    pub vals: [[f64; CHANNELS]; 3],
    /// The cells set up the planes ([`SetupOptions::cell_planes`]): pieces get the cells'
    /// values ([`crate::cellplanes`]) when their inputs allow.
    pub cell: bool,
}

impl Planes {
    /// The planes of a screen triangle (Gouraud: depth and the three lit colours).
    pub fn of(st: &ScreenTriangle) -> Option<Planes> {
        let vals: [[f64; CHANNELS]; 3] = std::array::from_fn(|k| {
            let v = &st.v[k];
            let c = st.flat.unwrap_or(v.color);
            [
                format::depth_value(v.depth),
                format::colour_value(c[0]),
                format::colour_value(c[1]),
                format::colour_value(c[2]),
            ]
        });
        let p: [[f64; 2]; 3] = std::array::from_fn(|k| st.fixed.vertex(k));
        let (e1x, e1y) = (p[1][0] - p[0][0], p[1][1] - p[0][1]);
        let (e2x, e2y) = (p[2][0] - p[0][0], p[2][1] - p[0][1]);
        let det = e1x * e2y - e2x * e1y;
        if det == 0.0 || !det.is_finite() {
            return None;
        }
        let mut pl = Planes {
            a0: vals[0],
            ddx: [0.0; CHANNELS],
            ddy: [0.0; CHANNELS],
            x0: p[0][0],
            y0: p[0][1],
            vals,
            cell: false,
        };
        for c in 0..CHANNELS {
            let (d1, d2) = (vals[1][c] - vals[0][c], vals[2][c] - vals[0][c]);
            pl.ddx[c] = (d1 * e2y - d2 * e1y) / det;
            pl.ddy[c] = (d2 * e1x - d1 * e2x) / det;
        }
        Some(pl)
    }

    pub fn at(&self, c: usize, i: i64, j: i64) -> f64 {
        self.a0[c]
            + self.ddx[c] * (i as f64 + 0.5 - self.x0)
            + self.ddy[c] * (j as f64 + 0.5 - self.y0)
    }
}

/// A half triangle before it is cut into pieces.
#[derive(Clone, Copy, Debug)]
struct HalfSpec {
    /// Input-order vertices (grid units) for the in-cell setup, if they fit 16 bits.
    v: Option<([i16; 3], [i16; 3])>,
    half: Half,
    left: Edge,
    right: Edge,
    /// The same two edges as the record holds them: the long one first.
    long: Edge,
    short: Edge,
    /// Rows [ja, jb), already clipped to the screen.
    ja: i128,
    jb: i128,
}

/// The halves of a triangle, with the reference's vertex sort and side test.
fn halves(t: &FixedTriangle, height: u32) -> Vec<HalfSpec> {
    if t.area2() == 0 {
        return Vec::new();
    }
    let one = 1i128 << t.bits;
    let half = one / 2;
    let mut v = [0usize, 1, 2];
    v.sort_by_key(|&k| t.y[k]);
    let px = v.map(|k| t.x[k] as i128);
    let py = v.map(|k| t.y[k] as i128);
    let cross = (px[1] - px[0]) * (py[2] - py[0]) - (py[1] - py[0]) * (px[2] - px[0]);
    let mid_right = cross > 0;
    let row_of = |y: i128| ceil_div(y - half, one);
    let h = height as i128;
    let edge = |a: usize, b: usize| Edge {
        xa: px[a],
        ya: py[a],
        xb: px[b],
        yb: py[b],
    };
    let long = edge(0, 2);
    let mut out = Vec::new();
    for (which, short, ja, jb) in [
        (Half::First, (0, 1), row_of(py[0]), row_of(py[1])),
        (Half::Second, (1, 2), row_of(py[1]), row_of(py[2])),
    ] {
        let (ja, jb) = (ja.max(0), jb.min(h));
        if ja >= jb {
            continue;
        }
        let s = edge(short.0, short.1);
        let (left, right) = if mid_right { (long, s) } else { (s, long) };
        out.push(HalfSpec {
            // Relative to the (order-independent) mean: D needs differences only, and every
            // difference is at most the long edge's D, which every piece checks fits 16 bits.
            v: {
                let fit = |a: [i64; 3]| -> Option<[i16; 3]> {
                    let v = a.map(|c| i16::try_from(c).ok());
                    Some([v[0]?, v[1]?, v[2]?])
                };
                fit(t.x).zip(fit(t.y))
            },
            half: which,
            left,
            right,
            long,
            short: s,
            ja,
            jb,
        });
    }
    out
}

/// Sets up one screen triangle: its pieces, tagged with their half, in row order.
/// An empty result means the triangle covers no pixel of the screen.
///
/// The arithmetic is the reference's ([`scene::raster::scan`]) replicated exactly: same
/// vertex sort, same middle-vertex side test, same row ranges, and per edge the same
/// `ceil((XA·D + (Yc−YA)·DX − ½·D) / (one·D))`, carried from row to row by an integer DDA.
///
/// The host runs this for every piece, but in a batch in *cell mode* it sends only the
/// triangle's vertices ([`Piece::vx`], [`Piece::vy`]):
/// the cells sort them and compute both edge walkers themselves ([`crate::cellsetup`]),
/// exactly these values. The host keeps the tiling (row ranges, x windows) and, unless
/// [`SetupOptions::cell_planes`] lets the cells compute them too ([`crate::cellplanes`],
/// whose values the record then holds), the attribute planes; a piece whose in-cell
/// computation would not give its values ([`Piece::cell_ok`]: coordinates beyond 16 bits,
/// far off screen) sends its batch in host mode, with every value computed here.
pub fn setup_triangle(
    st: &ScreenTriangle,
    width: u32,
    height: u32,
    opts: &SetupOptions,
) -> Result<Vec<(Half, Piece)>, SetupError> {
    format::check_frac_bits(opts.frac_bits).map_err(SetupError::Params)?;
    // The cells' plane setup needs A2 > 0: swapping v1 and v2 changes no pixel (the
    // coverage does not depend on the vertex order, tests/sort.rs), only the order the
    // cells see.
    let mut ccw = *st;
    if opts.cell_planes && st.fixed.area2() < 0 {
        ccw.v.swap(1, 2);
        ccw.fixed.x.swap(1, 2);
        ccw.fixed.y.swap(1, 2);
    }
    let st = &ccw;
    let t = &st.fixed;
    let f = opts.frac_bits;
    let Some(mut planes) = Planes::of(st) else {
        return Ok(Vec::new());
    };
    planes.cell = opts.cell_planes;
    let mut out = Vec::new();
    // Tiles of at most max_width × (about) tile_rows, all of (nearly) one size: the cells
    // of a batch advance row by row together, so equal tiles keep them equally busy.
    // The k-th of n equal parts of [a, a + len): sizes differ by at most one.
    let parts = |a: i128, len: i128, max: i128| {
        let n = ((len + max - 1) / max).max(1);
        (0..n).map(move |k| (a + len * k / n, a + len * (k + 1) / n))
    };
    let max_width = opts.max_width.clamp(1, 2048) as i128;
    let cap = opts.max_rows.clamp(1, 2048) as i128;
    for h in halves(t, height) {
        let band = if opts.tile_rows == 0 {
            cap
        } else {
            // The mean span in one window: a band of r rows costs about
            // r·(ROW_STEP + PIXEL·span) cycles; give it at least `tile_work`.
            let len = |j: i128| h.right.bound(j, t.bits) - h.left.bound(j, t.bits);
            let span = ((len(h.ja) + len(h.jb - 1)) / 2).clamp(1, max_width);
            let rows = opts.tile_work as i128 / (ROW_STEP_CYCLES + PIXEL_CYCLES * span) + 1;
            rows.max(opts.tile_rows as i128).min(cap)
        };
        for (ja, jb) in parts(h.ja, h.jb - h.ja, band) {
            // Each band's own extent, cut into equal windows: all of them full but for the
            // edges' slant within the band.
            let (bmin, bmax) = extent(&h, ja, jb, t.bits);
            let (xlo, xhi) = (bmin.max(0), bmax.min(width as i128));
            if xlo < xhi {
                for (x, xe) in parts(xlo, xhi - xlo, max_width) {
                    cut(&h, &planes, t.bits, f, ja, jb, x, xe, &mut out)?;
                }
            }
        }
    }
    Ok(out)
}

/// Span x extent [min left bound, max right bound) of rows [ja, jb) of a half: bounds
/// are monotone in the row (ceilings of linear functions), so the end rows decide.
fn extent(h: &HalfSpec, ja: i128, jb: i128, bits: u32) -> (i128, i128) {
    let (a, b) = (ja, jb - 1);
    let xmin = h.left.bound(a, bits).min(h.left.bound(b, bits));
    let xmax = h.right.bound(a, bits).max(h.right.bound(b, bits));
    (xmin, xmax)
}

/// Rows [ja, jb) × window [xlo, xhi) of a half as one piece, or cut in two if it does not
/// fit the 16/12-bit formats.
#[allow(clippy::too_many_arguments)]
fn cut(
    h: &HalfSpec,
    planes: &Planes,
    bits: u32,
    f: u32,
    ja: i128,
    jb: i128,
    xlo: i128,
    xhi: i128,
    out: &mut Vec<(Half, Piece)>,
) -> Result<(), SetupError> {
    // Rows at either end whose span misses the window cost a row step each and draw
    // nothing (a window cut off a triangle's corner): trim them; a piece with no pixel
    // left is dropped. Empty rows inside stay (the cells skip an empty span).
    let covers = |j: i128| {
        let l = h.left.bound(j, bits).max(xlo);
        let r = h.right.bound(j, bits).min(xhi);
        l < r
    };
    let (mut ja, mut jb) = (ja, jb);
    while ja < jb && !covers(ja) {
        ja += 1;
    }
    while jb > ja && !covers(jb - 1) {
        jb -= 1;
    }
    if ja == jb {
        return Ok(());
    }
    // Longest span: the bounds are ceilings of linear functions of the row, so their
    // difference is within one pixel of linear and its maximum is at an end row (+1).
    let len = |j: i128| h.right.bound(j, bits) - h.left.bound(j, bits);
    let lmax = (len(ja).max(len(jb - 1)) + 1).min(xhi - xlo).max(1);
    match fit(h, planes, bits, f, ja, jb, xlo, xhi, lmax) {
        Ok(p) => {
            out.push((h.half, p));
            Ok(())
        }
        Err(prefer_rows) => {
            let split_rows = jb - ja > 1 && (prefer_rows || xhi - xlo <= 1);
            if split_rows {
                let m = ja + (jb - ja) / 2;
                cut(h, planes, bits, f, ja, m, xlo, xhi, out)?;
                cut(h, planes, bits, f, m, jb, xlo, xhi, out)
            } else if xhi - xlo > 1 {
                let m = xlo + (xhi - xlo) / 2;
                cut(h, planes, bits, f, ja, jb, xlo, m, out)?;
                cut(h, planes, bits, f, ja, jb, m, xhi, out)
            } else {
                Err(SetupError::Range("a one-pixel piece does not fit"))
            }
        }
    }
}

/// The piece record for rows [ja, jb) × [xlo, xhi), if every quantity fits its format.
#[allow(clippy::too_many_arguments)]
fn fit(
    h: &HalfSpec,
    planes: &Planes,
    bits: u32,
    f: u32,
    ja: i128,
    jb: i128,
    xlo: i128,
    xhi: i128,
    lmax: i128,
) -> Result<Piece, bool> {
    // Reference pixel: a covered pixel (where every plane value is a valid colour or
    // depth) as near the window's centre as possible, on the middle, first or last row.
    let xc = (xlo + xhi - 1) / 2;
    let (yref, xref) = [(ja + jb - 1) / 2, ja, jb - 1]
        .into_iter()
        .find_map(|j| {
            let (l, r) = (h.left.bound(j, bits), h.right.bound(j, bits));
            (l < r).then(|| (j, xc.clamp(l, r - 1)))
        })
        .unwrap_or(((ja + jb - 1) / 2, xc));
    // Largest |x_last − xref| (x_last ∈ [xlo, xhi)) and |y − yref|.
    let rx = (xref - xlo).abs().max((xhi - 1 - xref).abs());
    let ry = (yref - ja).abs().max((jb - 1 - yref).abs());
    // Scaled offsets along x (kk, xrk) and y (jj) reach 2^e times these.
    let (reach_x, reach_y) = ((lmax - 1).max(rx), ry);
    let prefer_rows = ry >= rx;
    let no = Err(prefer_rows);

    // Smallest exponent whose mantissas fit 16 bits (smallest = most precise). A mantissa
    // that only ever multiplies 0 (no reach in its direction) is set to 0 and not checked:
    // that is what lets one-pixel-wide slivers with near-infinite gradients through.
    let mant = |g: f64, e: u32| mantissa(g, f, e);
    let Some(e) = (0..=MAX_EXP).find(|&e| {
        (0..CHANNELS).all(|c| {
            (reach_x == 0 || mant(planes.ddx[c], e).abs() <= 32767.0)
                && (reach_y == 0 || mant(planes.ddy[c], e).abs() <= 32767.0)
        })
    }) else {
        return no;
    };
    if reach_x.max(reach_y) << e > K12 as i128 {
        return no;
    }
    let (vx, vy) = h.v.unwrap_or_default();
    let mut p = Piece {
        vx,
        vy,
        step: 1 << e,
        xlo: xlo as i16,
        xhi: xhi as i16,
        ..Piece::default()
    };
    let jp = ja - 1;
    if !edge_fields(&mut p, h, bits, ja, jb) {
        return no;
    }
    for v in [jp, jb, xref, yref] {
        if !fits16(v as i64) {
            return no;
        }
    }
    p.y_pre = jp as i16;
    p.jend = jb as i16;
    p.cell_ok = h.v.is_some() && cell_setup_matches(&p, bits);
    p.xref = xref as i16;
    p.yref = yref as i16;
    if !plane_fields(&mut p, planes, f, e, [reach_x, reach_y], lmax) {
        return no;
    }
    if planes.cell && p.cell_ok {
        cell_planes(&mut p, planes, bits, f, e, [reach_x, reach_y]);
    }
    Ok(p)
}

/// `g·2^(F−e)`, rounded: the mantissa of gradient `g` at exponent `e`.
fn mantissa(g: f64, f: u32, e: u32) -> f64 {
    (g * (1u64 << f) as f64 / (1u64 << e) as f64).round()
}

/// Both edges' fields of the piece for rows [ja, jb), if they fit the cells' formats.
fn edge_fields(p: &mut Piece, h: &HalfSpec, bits: u32, ja: i128, jb: i128) -> bool {
    let rows = jb - ja;
    for (is_long, edge) in [(true, &h.long), (false, &h.short)] {
        let (b, e0) = edge.state(ja, bits);
        let (d, q, rr) = (edge.d(), edge.q(), edge.rr());
        let k = d - 1 - e0 - rr;
        let b0 = b - q;
        // In the cells: OUT = rr·n + k (n = 1..rows) must be ≥ 0 and its quotient by D
        // below 2^16; q·n and every bound must fit 16 bits.
        let blast = edge.bound(jb - 1, bits);
        let ok = [d, q, rr, k, b0, b, blast, q * rows, q * rows + b0]
            .iter()
            .all(|&v| fits16(v as i64))
            && rr * rows + k < d << 16
            && rows <= K12 as i128;
        if !ok {
            return false;
        }
        let v = [d as i16, rr as i16, k as i16, q as i16, b0 as i16];
        if is_long {
            (p.dl, p.rrl, p.kl, p.ql, p.b0l) = (v[0], v[1], v[2], v[3], v[4]);
        } else {
            (p.dr, p.rrr, p.kr, p.qr, p.b0r) = (v[0], v[1], v[2], v[3], v[4]);
        }
    }
    true
}

/// The attribute planes' mantissas and row bases at the piece's reference pixel, if they
/// fit 16 bits; `reach` is the largest scaled offset along x and y.
fn plane_fields(
    p: &mut Piece,
    planes: &Planes,
    f: u32,
    e: u32,
    reach: [i128; 2],
    lmax: i128,
) -> bool {
    let one = (1i64 << f) as f64;
    for c in 0..CHANNELS {
        p.m[c] = if reach[0] == 0 {
            0
        } else {
            mantissa(planes.ddx[c], f, e) as i16
        };
        p.my[c] = if reach[1] == 0 {
            0
        } else {
            mantissa(planes.ddy[c], f, e) as i16
        };
        let t = planes.at(c, p.xref as i64, p.yref as i64);
        if c == 0 {
            // Depth: hi only; + 1 cancels the mean of the two floors (row base, pixel).
            // With both mantissas zero no floor loses anything: every pixel gets hi.
            let hi = if p.m[0] == 0 && p.my[0] == 0 {
                t.round()
            } else {
                (t + 1.0).round()
            };
            if !fits16(hi as i64) {
                return false;
            }
            p.b0hi[0] = hi as i16;
        } else {
            // Colours: the row base is floor(value at x_last + δ) and a pixel k ≤ 0 columns
            // left of x_last gets base + floor(g·k); the two floors lose a carry exactly
            // when δ and frac(g·k) fall on different sides of 1 − frac(value). Over a long
            // span frac(g·k) is uniform and δ = ½ is best; over a short one it stays near 0
            // (g < 0) or near 1 (g > 0): then δ = 0 or δ = 1 − 2^−F is exact. A zero
            // x-mantissa (rows of constant colour) needs δ = 0.
            let g = p.m[c] as f64 * (p.step as f64) / one; // what the cell applies per pixel
            let delta = if g == 0.0 || (g < 0.0 && -g * (lmax as f64) < 1.0) {
                0.0
            } else if g > 0.0 && g * (lmax as f64) < 1.0 {
                1.0 - 1.0 / one
            } else {
                0.5
            };
            let hp = ((t + delta) * one + 0.5).floor() as i64;
            let (hi, lo) = (hp >> f, hp & ((1 << f) - 1));
            if !fits16(hi) {
                return false;
            }
            p.b0hi[c] = hi as i16;
            p.b0lo[c] = lo as i16;
        }
    }
    true
}

/// How far the cells' planes may stray from the host's over a piece's pixels: depth (in
/// depth units: the format keeps 16 of margin) and colour (in 1/256 of an LSB). Large
/// smooth triangles exceed the colours' (the mantissas' 2^−14 over long spans, the
/// barycentric weights' 2^−15 times the triangle's whole value range): 8 units there made
/// 0.7 % of a full-screen triangle's pixels differ from the reference, against 0.03 % with
/// the host's planes (docs/kernels.md §3.3).
pub const CELL_PLANES_TOLERANCE: [f64; 2] = [8.0, 2.0];

/// The cells' own planes for `p` ([`crate::cellplanes`]): when they are valid, the piece
/// keeps them in `cell_planes` (what the cells will write) and is `planes_ok`.
/// Valid: no 16-bit overflow, values within [`CELL_PLANES_TOLERANCE`] of the host's plane
/// over the piece's pixels (a wrapped division is far off), and vertex depths at least 12 units inside the
/// 15-bit range, so that the larger error cannot wrap a depth.
#[allow(clippy::too_many_arguments)]
fn cell_planes(p: &mut Piece, planes: &Planes, bits: u32, f: u32, e: u32, reach: [i128; 2]) {
    use crate::cellplanes::{hi_at, hint, input_at, lo_at, m_at, my_at, program, run};
    let (vx, vy) = (p.vx.map(i128::from), p.vy.map(i128::from));
    let a2 = (vx[1] - vx[0]) * (vy[2] - vy[0]) - (vy[1] - vy[0]) * (vx[2] - vx[0]);
    // Colours whole when every difference fits 16 bits (lit meshes), else all halved.
    let q = |k: usize, c: usize| planes.vals[k][c].round() as i64;
    let halved = (1..CHANNELS).any(|c| (1..3).any(|k| !fits16(q(k, c) - q(0, c))));
    let Some(hw) = hint(a2, bits, f, e, halved) else {
        return;
    };
    let mut pin = [0i16; 13];
    for c in 0..CHANNELS {
        let q = |k: usize| {
            let v = planes.vals[k][c];
            (if c > 0 && halved { v / 2.0 } else { v }).round() as i64
        };
        let (c0, d1, d2) = (q(0), q(1) - q(0), q(2) - q(0));
        if ![c0, d1, d2].iter().all(|&v| fits16(v)) {
            return;
        }
        pin[3 * c..3 * c + 3].copy_from_slice(&[c0 as i16, d1 as i16, d2 as i16]);
    }
    pin[12] = hw;
    let mut fb = p.slots();
    for (i, &v) in pin.iter().enumerate() {
        let (sl, b) = input_at(i);
        fb[sl][b as usize] = v;
    }
    let (fb, overflows) = run(program(bits, f), fb, p.cell_inputs());
    let at = |(sl, b): (usize, u32)| fb[sl][b as usize];
    let one = (1i64 << f) as f64;
    let mut q = *p;
    for c in 0..CHANNELS {
        (q.m[c], q.my[c], q.b0hi[c]) = (at(m_at(c)), at(my_at(c)), at(hi_at(c)));
        q.b0lo[c] = if c == 0 { 0 } else { at(lo_at(c)) };
        // How far the cells' plane strays from the host's where the piece has pixels: in
        // the piece's reach of the reference pixel, and in the triangle (its vertices bound
        // a plane's difference over it; covered pixels' centres lie in it). Vertex values
        // rounded to integers, halved colours and the 15-bit A2 move a small triangle's
        // mantissas by tens of units but its values by a few; a wrapped division moves them
        // by thousands. A mantissa with no reach multiplies 0.
        let base = |p: &Piece| p.b0hi[c] as f64 + p.b0lo[c] as f64 / one;
        let dm = if reach[0] > 0 {
            q.m[c] as f64 - p.m[c] as f64
        } else {
            0.0
        };
        let dmy = if reach[1] > 0 {
            q.my[c] as f64 - p.my[c] as f64
        } else {
            0.0
        };
        let db = base(&q) - base(p);
        let unit = p.step as f64 / one;
        let in_reach = db.abs() + (dm.abs() * reach[0] as f64 + dmy.abs() * reach[1] as f64) * unit;
        let grid = (1i64 << bits) as f64;
        let in_triangle = (0..3)
            .map(|k| {
                let x = p.vx[k] as f64 / grid - 0.5 - p.xref as f64;
                let y = p.vy[k] as f64 / grid - 0.5 - p.yref as f64;
                (db + (dm * x + dmy * y) * unit).abs()
            })
            .fold(0.0, f64::max);
        let dev = in_reach.min(in_triangle);
        if dev > CELL_PLANES_TOLERANCE[usize::from(c > 0)] {
            return;
        }
    }
    if overflows != 0 {
        return;
    }
    // Every covered pixel's centre lies in the triangle, where the exact depth is between
    // the vertices' depths: with the host's error (2 units), the cells' deviation from it
    // (≤ 8) and the row step's floors (2 down), the depth stays a 15-bit unsigned value if
    // the vertices keep 12 units from the ends (the format keeps 16, format::DEPTH_OFFSET).
    let z = [0, 1, 2].map(|k| planes.vals[k][0]);
    let (zmin, zmax) = (z[0].min(z[1]).min(z[2]), z[0].max(z[1]).max(z[2]));
    if zmin < 12.0 || zmax > 32767.0 - 12.0 {
        return;
    }
    p.pin = pin;
    p.planes_ok = true;
    p.cell_planes = [q.m, q.my, q.b0hi, q.b0lo];
}

/// Whether the cells' own setup of `p` ([`crate::cellsetup`]) writes exactly its edge
/// fields, with no 16-bit overflow.
pub fn cell_setup_matches(p: &Piece, bits: u32) -> bool {
    use crate::cellsetup::{program, run, LONG, SHORT};
    let w = run(program(bits), p.cell_inputs(), p.y_pre);
    let at = |(sl, b): (usize, u32)| w.fb[sl][b as usize];
    w.overflows == 0
        && [LONG, SHORT]
            .iter()
            .zip([
                (p.rrl, p.ql, p.kl, p.b0l, p.dl),
                (p.rrr, p.qr, p.kr, p.b0r, p.dr),
            ])
            .all(|(e, v)| (at(e.rr), at(e.q), at(e.k), at(e.b0), at(e.d)) == v)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn walker_matches_direct_bounds() {
        // Edges with every slope class, on a 1/16 grid, checked over many rows.
        let bits = 4;
        for (xa, ya, xb, yb) in [
            (5, 3, 900, 17),
            (900, 3, 5, 17),
            (37, -40, 41, 1000),
            (0, 0, -3000, 9),
            (123, 45, 123, 800),
            (-77, 8, 5000, 9),
        ] {
            let e = Edge { xa, ya, xb, yb };
            let (mut b, mut ee) = e.state(-3, bits);
            let (q, rr, d) = (e.q(), e.rr(), e.d());
            for j in -2..80 {
                ee -= rr;
                if ee < 0 {
                    ee += d;
                    b += 1;
                }
                b += q;
                assert_eq!(
                    (b, ee),
                    e.state(j, bits),
                    "edge {xa},{ya}->{xb},{yb} row {j}"
                );
                assert!((0..d).contains(&ee));
                // The closed form the cells use, from row -2.
                let (b2, e2) = e.state(-2, bits);
                let n = j + 2;
                let k = d - 1 - e2 - rr;
                assert_eq!(b2 - q + q * (n + 1) + (rr * (n + 1) + k).div_euclid(d), b);
            }
        }
    }
}
