//! `ZBuffer`: W × H entries of 16-bit depth and 24-bit colour with two read-compare-write
//! ports and a clear of two entries a cycle (docs/architecture.md §4.7). Larger depth is
//! closer; a tie keeps the stored pixel. With the `fastclear` extension (§7) a `zclr` only
//! advances the epoch (one cycle) and every entry reads as cleared; the RTL keeps a tag per
//! entry for that, the model keeps the values the tags stand for. With the `ztie` extension
//! each entry also keeps the 16-bit order key of its pixel, and a depth tie goes to the
//! smaller key (the earlier-submitted triangle), whatever the order fragments arrive in.

use super::state::{ZRequest, ZState, ZWrite};

/// Bits of the `fastclear` epoch (architecture.md §4.7): a full clear every `2^bits`-th zclr.
pub const EPOCH_BITS: u32 = 4;
/// The last epoch before a full clear.
pub const EPOCH_MAX: u8 = (1 << EPOCH_BITS) - 1;

/// Z-buffer counters, per port (architecture.md §4.7).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct ZCounters {
    /// Requests formed (every requesting cell, before arbitration).
    pub requests: [u64; 2],
    /// Requests dropped because a lower-index cell won the port.
    pub conflicts: [u64; 2],
    /// Requests outside the screen.
    pub clipped: [u64; 2],
    /// Requests that failed the depth test.
    pub rejects: [u64; 2],
    /// Pixels written.
    pub writes: [u64; 2],
    /// `zclr` operations.
    pub clears: u64,
}

/// The Z-buffer and its clear in progress.
#[derive(Clone, Debug)]
pub struct ZBuffer {
    width: u32,
    height: u32,
    depth: Vec<u16>,
    colour: Vec<u32>,
    clear: Option<ZClear>,
    /// `fastclear`: zclr advances `epoch` instead of writing the entries (but the
    /// `2^EPOCH_BITS`-th, a full clear back to epoch 0).
    fast: bool,
    epoch: u8,
    /// `ztie`: the order key per entry (0 when cleared); empty without the extension.
    key: Vec<u16>,
    /// The colour of the last zclr (what a stale entry reads as with `fastclear`).
    clear_colour: u32,
    /// Test-only: [`crate::sim::fault::ModelFault::ZClipXInclusive`].
    #[cfg(feature = "fault-injection")]
    pub(super) fault_x_clip: bool,
}

/// A `zclr` in progress: entries `2·next`, `2·next + 1` are cleared in its next cycle.
#[derive(Clone, Copy, Debug)]
struct ZClear {
    next: u64,
    total: u64,
    colour: u32,
}

impl ZBuffer {
    pub(super) fn new(width: u32, height: u32, arch: &crate::arch::Arch) -> Self {
        let n = width as usize * height as usize;
        ZBuffer {
            width,
            height,
            depth: vec![0; n],
            colour: vec![0; n],
            clear: None,
            fast: arch.fastclear,
            epoch: 0,
            key: vec![0; if arch.ztie { n } else { 0 }],
            clear_colour: 0,
            #[cfg(feature = "fault-injection")]
            fault_x_clip: false,
        }
    }
    pub(super) fn reset(&mut self) {
        self.depth.fill(0);
        self.colour.fill(0);
        self.key.fill(0);
        self.clear = None;
        self.epoch = 0;
        self.clear_colour = 0;
    }

    /// The clear registers (architecture.md §5): epoch and clear colour.
    pub fn state(&self) -> ZState {
        ZState {
            epoch: self.epoch,
            clear_colour: self.clear_colour,
        }
    }
    pub fn width(&self) -> u32 {
        self.width
    }
    pub fn height(&self) -> u32 {
        self.height
    }
    pub fn len(&self) -> usize {
        self.depth.len()
    }
    pub fn is_empty(&self) -> bool {
        self.depth.is_empty()
    }
    /// Depths, linear address `y·W + x`.
    pub fn depths(&self) -> &[u16] {
        &self.depth
    }
    /// The machine has `ztie` (an order key per entry).
    pub fn ztie(&self) -> bool {
        !self.key.is_empty()
    }
    /// `ztie`: the order keys, linear address `y·W + x` (empty without the extension).
    pub fn keys(&self) -> &[u16] {
        &self.key
    }
    /// Colours `0xRRGGBB`, linear address `y·W + x`.
    pub fn colours(&self) -> &[u32] {
        &self.colour
    }

    /// Commit one request on `port` (clip, depth test, write).
    pub(super) fn commit(
        &mut self,
        r: &ZRequest,
        port: usize,
        c: &mut ZCounters,
    ) -> Option<ZWrite> {
        // Clip: x, y as signed 16-bit must lie in 0..W, 0..H.
        let (x, y) = (r.x as i16, r.y as i16);
        let x_out = x as u32 >= self.width;
        #[cfg(feature = "fault-injection")]
        let x_out = if self.fault_x_clip {
            x as u32 > self.width
        } else {
            x_out
        };
        if x < 0 || y < 0 || x_out || y as u32 >= self.height {
            c.clipped[port] += 1;
            return None;
        }
        let a = (y as u64 * self.width as u64 + x as u64) as usize;
        let addr = a as u32;
        // Larger depth = closer; a tie keeps the stored (first-drawn) pixel, or with `ztie`
        // goes to the smaller order key (a cleared entry's key is 0: never replaced on a tie).
        let wins = r.z > self.depth[a]
            || (!self.key.is_empty() && r.z == self.depth[a] && r.key < self.key[a]);
        if wins {
            self.depth[a] = r.z;
            self.colour[a] = r.colour & 0xff_ffff;
            if let Some(k) = self.key.get_mut(a) {
                *k = r.key;
            }
            c.writes[port] += 1;
            Some(ZWrite {
                addr,
                depth: r.z,
                colour: r.colour & 0xff_ffff,
                key: r.key,
            })
        } else {
            c.rejects[port] += 1;
            None
        }
    }

    /// A `zrdz` (`colour` false) or `zrdc` read of linear address `a`: 0 when out of range.
    pub(super) fn read(&self, a: usize, colour: bool) -> u32 {
        let v = if colour {
            self.colour.get(a).copied()
        } else {
            self.depth.get(a).map(|&d| d as u32)
        };
        v.unwrap_or(0)
    }

    /// Write an entry (linear address; ignored when out of range).
    pub(super) fn poke(&mut self, addr: usize, depth: u16, colour: u32) {
        if addr < self.depth.len() {
            self.depth[addr] = depth;
            self.colour[addr] = colour & 0xff_ffff;
        }
    }

    /// A clear is in progress.
    pub fn clearing(&self) -> bool {
        self.clear.is_some()
    }

    /// Start a clear to `colour`: `max(1, ⌈W·H/2⌉)` cycles, this one the first. False (and
    /// nothing done) while a clear is in progress. With `fastclear` the clear is one cycle
    /// (the epoch advances; every entry now reads as cleared) unless the epoch is at
    /// [`EPOCH_MAX`]: then it is the full clear, and the epoch is 0 when it ends. Until the
    /// sweep reaches them, the entries written in the last epoch keep their values and the
    /// others (the stale ones: depth 0, as no write leaves depth 0) read as the new colour.
    pub(super) fn start_clear(&mut self, colour: u32) -> bool {
        if self.clear.is_some() {
            return false;
        }
        let colour = colour & 0xff_ffff;
        self.clear_colour = colour;
        if self.fast && self.epoch < EPOCH_MAX {
            self.epoch += 1;
            self.depth.fill(0);
            self.colour.fill(colour);
            self.key.fill(0);
            return true;
        }
        if self.fast {
            for (d, c) in self.depth.iter().zip(self.colour.iter_mut()) {
                if *d == 0 {
                    *c = colour;
                }
            }
        }
        let n = self.depth.len() as u64;
        self.clear = Some(ZClear {
            next: 0,
            total: n.div_ceil(2).max(1),
            colour,
        });
        true
    }

    /// Cycles the clear in progress has left (0 for none).
    pub(super) fn clear_cycles_left(&self) -> u64 {
        self.clear.map_or(0, |c| c.total - c.next)
    }

    /// `k` cycles of the clear in progress (two entries a cycle); `k` must not exceed
    /// [`ZBuffer::clear_cycles_left`].
    #[inline(always)]
    pub(super) fn clear_step(&mut self, k: u64) {
        if let Some(zc) = self.clear.as_mut() {
            let n = self.depth.len();
            let (a, b) = (
                (2 * zc.next).min(n as u64) as usize,
                (2 * (zc.next + k)).min(n as u64) as usize,
            );
            self.depth[a..b].fill(0);
            self.colour[a..b].fill(zc.colour);
            if !self.key.is_empty() {
                self.key[a..b].fill(0);
            }
            zc.next += k;
            if zc.next >= zc.total {
                self.clear = None;
                self.epoch = 0;
            }
        }
    }
}
