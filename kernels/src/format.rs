//! Fixed-point formats of the rendering kernel (docs/kernels.md §2).
//!
//! Every value a cell holds is a 16-bit register; products are 16 × 12 bits into the 32-bit
//! output register (OUT). The formats are chosen so that no register write ever leaves the
//! signed 16-bit range (the model counts such writes as overflow events; the tests assert
//! zero), which is why colours are *biased* (see [`colour_value`]).

/// Output-shift of every interpolation product: a value is `floor((B·2^F + m·k) / 2^F)`
/// where `m` is a 16-bit mantissa and `k` a 12-bit scaled coordinate. F = 10 is the largest
/// shift for which every in-viewport gradient fits: a colour may change by the full 255 LSB
/// (65 280 units of 1/256 LSB) across a span of L pixels; then `m ≈ g·2^(F−e)` must stay
/// below 2^15 while `(L−1)·2^e ≤ 2047`, i.e. `65 280·2^F / 2^15 ≤ 2047·…` → F ≤ 10.
pub const F: u32 = 10;

/// Smallest F: the assembler's output shifts are 1..15. Any F in `MIN_F..=F` keeps every
/// quantity in range (smaller F only means coarser mantissas: less precision, never
/// overflow, since the exponent search of `setup::fit` then needs a smaller e).
pub const MIN_F: u32 = 1;

/// F outside `MIN_F..=F` is rejected: above 10 a full-range gradient over a long span
/// would need a mantissa beyond 16 bits (see [`F`]).
pub fn check_frac_bits(f: u32) -> Result<(), String> {
    if (MIN_F..=F).contains(&f) {
        Ok(())
    } else {
        Err(format!(
            "interpolant fraction bits F = {f} is outside the safe range {MIN_F}..={F} \
             (docs/kernels.md §2: F > {F} lets a full-range gradient overflow a 16-bit mantissa)"
        ))
    }
}

/// Sub-pixel bits S for a `width`×`height` screen: `None` picks the largest safe value
/// ([`subpixel_bits`]); an explicit S must lie in 1..=that (larger S lets an edge's D = ΔY
/// overflow 16 bits, docs/kernels.md §2).
pub fn check_subpixel_bits(s: Option<u32>, width: u32, height: u32) -> Result<u32, String> {
    let max = subpixel_bits(width, height);
    match s {
        None => Ok(max),
        Some(s) if (1..=max).contains(&s) => Ok(s),
        Some(s) => Err(format!(
            "sub-pixel bits S = {s} is outside the safe range 1..={max} for {width}x{height} \
             (docs/kernels.md §2: (larger side + 1)·2^S must stay ≤ 32767)"
        )),
    }
}

/// Largest magnitude of a 12-bit multiplier operand (kk, xrk, jj): B is sign-extended from
/// 12 bits, so −2048..=2047; we keep to ±2047.
pub const K12: i64 = 2047;

/// Largest exponent e of the scaled-coordinate step `2^e`: the step itself is a 12-bit B
/// operand (`MULAB … r7`), and 2048 would read as −2048.
pub const MAX_EXP: u32 = 10;

/// Depth scale: depth d ∈ [0, 1] (larger = closer) is carried as `16 + d·32735`, a 15-bit
/// value with 16 units of margin at both ends: interpolation errors (≤ 2 units with the
/// host's planes, ≤ 12 with the cells', docs/kernels.md §3.3) can then neither reach 0x8000
/// (a 16-bit overflow) nor go negative (which the unsigned depth test would read as the
/// closest possible depth).
pub const DEPTH_SCALE: f64 = 32735.0;
/// The depth of d = 0.
pub const DEPTH_OFFSET: f64 = 16.0;

/// Colour bias: a channel c ∈ [0, 1] is carried as `(c·255 + 0.5)·256 − 32768`, a signed
/// 8.8 value. Bits 15..8 of its two's-complement pattern are `floor(c·255 + 0.5) XOR 0x80`:
/// the Z-buffer stores every channel with its top bit flipped, and the host flips it back
/// on read-back ([`unbias_colour`]). Without the bias, colours ≥ 128 would be negative
/// 16-bit numbers and every interpolation crossing 128 would overflow.
pub const COLOUR_BIAS: u32 = 0x80_8080;

/// The kernel's value of a colour channel in [0, 1] (biased 8.8, real).
pub fn colour_value(c: f64) -> f64 {
    (c.clamp(0.0, 1.0) * 255.0 + 0.5) * 256.0 - 32768.0
}

/// The kernel's value of a depth in [0, 1] (real).
pub fn depth_value(d: f64) -> f64 {
    DEPTH_OFFSET + d.clamp(0.0, 1.0) * DEPTH_SCALE
}

/// A Z-buffer colour word (as the kernel stores it) to RGB8.
pub fn unbias_colour(c: u32) -> [u8; 3] {
    let c = c ^ COLOUR_BIAS;
    [(c >> 16) as u8, (c >> 8) as u8, c as u8]
}

/// The Z-buffer clear word for a background colour.
pub fn clear_word(bg: [u8; 3]) -> u32 {
    (((bg[0] as u32) << 16) | ((bg[1] as u32) << 8) | bg[2] as u32) ^ COLOUR_BIAS
}

/// Sub-pixel bits S for a screen: the DDA keeps `D = ΔY` (grid units) and the error term
/// `E < D` in 16-bit registers and x steps `q = ⌊ΔX/ΔY⌋` too, so the screen's larger side
/// times 2^S must stay below 2^15. S = 4 (the reference's default) up to 2047 pixels,
/// S = 3 up to 4094, S = 2 up to 8190 (beyond the Z-buffer's 4096 limit).
pub fn subpixel_bits(width: u32, height: u32) -> u32 {
    let side = width.max(height) as u64;
    (1..=4u32)
        .rev()
        .find(|&s| (side + 1) << s <= 32767)
        .unwrap_or(1)
}

/// Signed 16-bit range check.
pub fn fits16(v: i64) -> bool {
    (-32768..=32767).contains(&v)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bias_round_trips_every_byte() {
        for k in 0..=255u32 {
            let c = k as f64 / 255.0;
            let v = colour_value(c).floor() as i64;
            assert!(fits16(v));
            let byte = ((v as i16 as u16) >> 8) as u32;
            assert_eq!(byte, k ^ 0x80, "channel {k}");
            let word = byte << 16 | byte << 8 | byte;
            assert_eq!(unbias_colour(word), [k as u8; 3]);
        }
        assert_eq!(unbias_colour(clear_word([1, 2, 3])), [1, 2, 3]);
    }

    #[test]
    fn subpixel_bits_by_size() {
        assert_eq!(subpixel_bits(64, 64), 4);
        assert_eq!(subpixel_bits(2046, 100), 4);
        assert_eq!(subpixel_bits(2300, 2300), 3);
        assert_eq!(subpixel_bits(4096, 4096), 2);
    }

    #[test]
    fn unsafe_parameters_are_rejected() {
        assert_eq!(check_subpixel_bits(None, 256, 256), Ok(4));
        assert_eq!(check_subpixel_bits(Some(2), 256, 256), Ok(2));
        assert!(check_subpixel_bits(Some(4), 2300, 2300).is_err());
        assert!(check_subpixel_bits(Some(0), 64, 64).is_err());
        assert!(check_frac_bits(10).is_ok() && check_frac_bits(1).is_ok());
        assert!(check_frac_bits(11).unwrap_err().contains("1..=10"));
        assert!(check_frac_bits(0).is_err());
    }
}
