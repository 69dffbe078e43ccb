//! Bit fields of an instruction word. Every encoder, decoder and RTL decoder takes its
//! positions from the `Field` constants in `context` and `risc`, so a layout change is one edit.

/// A contiguous bit field `[lsb + width - 1 : lsb]` of a 32-bit word.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Field {
    pub name: &'static str,
    pub lsb: u32,
    pub width: u32,
}

impl Field {
    pub const fn new(name: &'static str, lsb: u32, width: u32) -> Self {
        Field { name, lsb, width }
    }

    /// Most significant bit index.
    pub const fn msb(&self) -> u32 {
        self.lsb + self.width - 1
    }

    /// The field's mask in place.
    pub const fn mask(&self) -> u32 {
        (((1u64 << self.width) - 1) as u32) << self.lsb
    }

    /// Largest value the field holds.
    pub const fn max(&self) -> u32 {
        ((1u64 << self.width) - 1) as u32
    }

    pub const fn get(&self, word: u32) -> u32 {
        (word & self.mask()) >> self.lsb
    }

    /// Sign-extended value of the field.
    pub const fn get_signed(&self, word: u32) -> i32 {
        let v = self.get(word);
        let shift = 32 - self.width;
        ((v << shift) as i32) >> shift
    }

    /// `word` with the field set to `value`; `value` must fit (checked in debug builds).
    pub const fn put(&self, word: u32, value: u32) -> u32 {
        debug_assert!(value <= self.max());
        (word & !self.mask()) | ((value << self.lsb) & self.mask())
    }

    pub const fn fits(&self, value: u32) -> bool {
        value <= self.max()
    }

    pub const fn fits_signed(&self, value: i32) -> bool {
        let half = 1i64 << (self.width - 1);
        (value as i64) >= -half && (value as i64) < half
    }
}

/// Fields must tile a word without overlap; used by tests of each layout.
pub fn overlaps(fields: &[Field]) -> Option<(Field, Field)> {
    for (i, a) in fields.iter().enumerate() {
        for b in &fields[i + 1..] {
            if a.mask() & b.mask() != 0 {
                return Some((*a, *b));
            }
        }
    }
    None
}
