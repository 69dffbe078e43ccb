//! `FrameBuffer`: 2 sets × 2 banks × depth × 16-bit entries (docs/architecture.md §4.5),
//! read by broadcasts, written by `wfb`/`wfbi`, read and written by the DMA.

/// The frame buffer. Index `(set·2 + bank)·depth + entry`.
#[derive(Clone, Debug)]
pub struct FrameBuffer {
    depth: usize,
    data: Vec<u16>,
}

impl FrameBuffer {
    pub(super) fn new(depth: usize) -> Self {
        FrameBuffer {
            depth,
            data: vec![0; 4 * depth],
        }
    }
    pub fn depth(&self) -> usize {
        self.depth
    }
    /// Entry `addr mod depth` of a bank, as an index into [`FrameBuffer::bank`].
    #[inline]
    pub(super) fn entry(&self, addr: u64) -> usize {
        // The depth is a power of two in every real configuration (a mask, not a division),
        // whatever else a test may pick.
        if self.depth.is_power_of_two() {
            addr as usize & (self.depth - 1)
        } else {
            (addr % self.depth as u64) as usize
        }
    }
    #[inline]
    fn index(&self, set: usize, bank: usize, addr: u64) -> usize {
        ((set & 1) * 2 + (bank & 1)) * self.depth + self.entry(addr)
    }
    /// Entry `addr mod depth` of a bank.
    #[inline]
    pub fn get(&self, set: usize, bank: usize, addr: u64) -> u16 {
        self.data[self.index(set, bank, addr)]
    }
    #[inline]
    pub fn set(&mut self, set: usize, bank: usize, addr: u64, v: u16) {
        let i = self.index(set, bank, addr);
        self.data[i] = v;
    }
    /// All entries, index `(set·2 + bank)·depth + entry`.
    pub fn entries(&self) -> &[u16] {
        &self.data
    }
    pub fn bank(&self, set: usize, bank: usize) -> &[u16] {
        let s = ((set & 1) * 2 + (bank & 1)) * self.depth;
        &self.data[s..s + self.depth]
    }
    pub(super) fn reset(&mut self) {
        self.data.fill(0);
    }
}
