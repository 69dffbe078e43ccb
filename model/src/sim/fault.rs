//! Test-only model bugs (feature `fault-injection`, never in default builds): one realistic
//! one-line bug per kind, in the part of the model it names, armed per [`super::Module`]
//! through [`super::ModuleConfig::faults`] (and [`super::Config::model_faults`]) to check
//! that lockstep against the RTL catches a bug on the model's side too.

/// A simulated one-line bug of the model.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum ModelFault {
    /// RcArray fast paths: the arithmetic right shift `(x as i32) >> n` written `x >> n`.
    FastShiftLogical,
    /// ZBuffer: the x clip `x >= W` written `x > W` (x = W passes the clip).
    ZClipXInclusive,
}

impl ModelFault {
    pub const ALL: [ModelFault; 2] = [ModelFault::FastShiftLogical, ModelFault::ZClipXInclusive];

    /// The model's part the bug is in.
    pub fn block(self) -> &'static str {
        match self {
            ModelFault::FastShiftLogical => "model RcArray (fast path)",
            ModelFault::ZClipXInclusive => "model ZBuffer",
        }
    }

    /// The bug as a reader of the source would see it.
    pub fn description(self) -> &'static str {
        match self {
            ModelFault::FastShiftLogical => "fast-path arithmetic shift made logical",
            ModelFault::ZClipXInclusive => "x-clip `>=` -> `>`",
        }
    }
}

/// The model faults armed in one module.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ModelFaults(u8);

impl ModelFaults {
    pub fn of(faults: &[ModelFault]) -> Self {
        let mut s = ModelFaults::default();
        faults.iter().for_each(|&f| s.insert(f));
        s
    }
    pub fn has(self, f: ModelFault) -> bool {
        self.0 & (1 << f as u8) != 0
    }
    pub fn insert(&mut self, f: ModelFault) {
        self.0 |= 1 << f as u8;
    }
}
