//! Fast part-selects for `#[hdl_gen]` code: rust-hdl 0.46 shifts short vectors through
//! `BigUint` (an allocation per `get_bits`), so these traits use the generator's
//! struct-field hooks (`get_value_F` with `get_my_offset_F` / `get_my_width_F`) to be a
//! native shift-and-mask in simulation and a part-select in Verilog (hdl/README.md,
//! "Simulation speed"). The receiver must not mention a `for` loop variable.

use rust_hdl::prelude::*;

macro_rules! part_select {
    ($(#[$doc:meta])* $tr:ident for Bits<$n:literal>:
     $get:ident, $width:ident, $offset:ident -> Bits<$w:literal> @ $lsb:literal) => {
        $(#[$doc])*
        pub trait $tr {
            fn $get(&self) -> Bits<$w>;
            fn $width(&self) -> usize;
            fn $offset(&self) -> u32;
        }
        impl $tr for Bits<$n> {
            #[inline(always)]
            fn $get(&self) -> Bits<$w> {
                (((self.index() as u64) >> $lsb) & ((1u64 << $w) - 1)).into()
            }
            fn $width(&self) -> usize {
                $w
            }
            fn $offset(&self) -> u32 {
                $lsb
            }
        }
    };
}

part_select!(
    /// `x[31:16]` of a 32-bit word.
    Hi16 for Bits<32>: get_value_hi16, get_my_width_hi16, get_my_offset_hi16 -> Bits<16> @ 16
);
part_select!(
    /// `e[10:3]`: the row of frame-buffer entry `e` in its 8-way interleaved sub-bank.
    FbRow for Bits<11>: get_value_fb_row, get_my_width_fb_row, get_my_offset_fb_row -> Bits<8> @ 3
);
part_select!(
    /// `a[24:1]`: the row of Z-buffer entry `a` in its even/odd bank.
    ZRow for Bits<32>: get_value_z_row, get_my_width_z_row, get_my_offset_z_row -> Bits<24> @ 1
);

// Shifter stages for 32-bit words. A logical right shift by k is the part-select
// `x[31:k]` zero-extended; a left shift by k writes `x[31-k:0]` into `y[31:k]` of a
// zeroed `y` (rust-hdl's `set_value_F` becomes the slice assignment `y[k +: 32-k] = ...`).
part_select!(
    /// `x[31:1]`.
    Sr1 for Bits<32>: get_value_sr1, get_my_width_sr1, get_my_offset_sr1 -> Bits<31> @ 1
);
part_select!(
    /// `x[31:2]`.
    Sr2 for Bits<32>: get_value_sr2, get_my_width_sr2, get_my_offset_sr2 -> Bits<30> @ 2
);
part_select!(
    /// `x[31:4]`.
    Sr4 for Bits<32>: get_value_sr4, get_my_width_sr4, get_my_offset_sr4 -> Bits<28> @ 4
);
part_select!(
    /// `x[31:8]`.
    Sr8 for Bits<32>: get_value_sr8, get_my_width_sr8, get_my_offset_sr8 -> Bits<24> @ 8
);

macro_rules! part_assign {
    ($(#[$doc:meta])* $tr:ident for Bits<$n:literal>:
     $set:ident, $width:ident, $offset:ident <- Bits<$w:literal> @ $lsb:literal) => {
        $(#[$doc])*
        pub trait $tr {
            fn $set(&mut self, v: Bits<$w>);
            fn $width(&self) -> usize;
            fn $offset(&self) -> u32;
        }
        impl $tr for Bits<$n> {
            #[inline(always)]
            fn $set(&mut self, v: Bits<$w>) {
                let mask: u64 = ((1u64 << $w) - 1) << $lsb;
                let x = (self.index() as u64 & !mask) | ((v.index() as u64) << $lsb);
                *self = x.into();
            }
            fn $width(&self) -> usize {
                $w
            }
            fn $offset(&self) -> u32 {
                $lsb
            }
        }
    };
}

part_assign!(
    /// `y[31:1] = v`.
    Sl1 for Bits<32>: set_value_sl1, get_my_width_sl1, get_my_offset_sl1 <- Bits<31> @ 1
);
part_assign!(
    /// `y[31:2] = v`.
    Sl2 for Bits<32>: set_value_sl2, get_my_width_sl2, get_my_offset_sl2 <- Bits<30> @ 2
);
part_assign!(
    /// `y[31:4] = v`.
    Sl4 for Bits<32>: set_value_sl4, get_my_width_sl4, get_my_offset_sl4 <- Bits<28> @ 4
);
part_assign!(
    /// `y[31:8] = v`.
    Sl8 for Bits<32>: set_value_sl8, get_my_width_sl8, get_my_offset_sl8 <- Bits<24> @ 8
);
