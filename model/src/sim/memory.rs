//! External memory: 32-bit words, word addressed (architecture.md §3).

use crate::image::MemoryImage;

/// The module's external-memory port (architecture.md §4.1 `mem_*`): one access per cycle,
/// reads combinational. The model serves it from [`Memory`]; a co-simulation testbench may
/// serve it from anything. `None` / `false` means the address is outside memory.
pub trait MemPort {
    fn read(&mut self, addr: u32) -> Option<u32>;
    fn write(&mut self, addr: u32, value: u32) -> bool;
}

/// Flat external memory.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Memory {
    words: Vec<u32>,
}

impl Memory {
    pub fn new(words: usize) -> Self {
        Memory {
            words: vec![0; words],
        }
    }

    pub fn len(&self) -> usize {
        self.words.len()
    }

    pub fn is_empty(&self) -> bool {
        self.words.is_empty()
    }

    #[inline]
    pub fn get(&self, addr: u32) -> Option<u32> {
        self.words.get(addr as usize).copied()
    }

    #[inline]
    pub fn set(&mut self, addr: u32, value: u32) -> bool {
        match self.words.get_mut(addr as usize) {
            Some(w) => {
                *w = value;
                true
            }
            None => false,
        }
    }

    pub fn words(&self) -> &[u32] {
        &self.words
    }

    pub fn words_mut(&mut self) -> &mut [u32] {
        &mut self.words
    }

    pub fn clear(&mut self) {
        self.words.fill(0);
    }

    /// Copy an image's segments in. On a segment that does not fit, returns its
    /// (address, length) and leaves memory partly written.
    pub fn load(&mut self, image: &MemoryImage) -> Result<(), (u32, usize)> {
        for seg in &image.segments {
            let start = seg.addr as usize;
            let end = start
                .checked_add(seg.words.len())
                .filter(|e| *e <= self.words.len());
            match end {
                Some(end) => self.words[start..end].copy_from_slice(&seg.words),
                None => return Err((seg.addr, seg.words.len())),
            }
        }
        Ok(())
    }
}

impl MemPort for Memory {
    #[inline]
    fn read(&mut self, addr: u32) -> Option<u32> {
        self.get(addr)
    }
    #[inline]
    fn write(&mut self, addr: u32, value: u32) -> bool {
        self.set(addr, value)
    }
}
