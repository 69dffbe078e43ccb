//! Architecture variants: the extensions of the machine beyond the source's design, described
//! once (docs/architecture.md §7). The model's `ModuleConfig`, the RTL's `RtlConfig` and the
//! CLI's `--arch` all carry an [`Arch`]; every extension is off by default, so the default
//! machine is the source's, cycle for cycle.

use std::fmt;

/// One extension of the machine (architecture.md §7).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Extension {
    /// Z-buffer fast clear: an epoch tag per entry, so `zclr` costs one cycle (§4.7).
    FastClear,
    /// Depth ties in submission order: a 16-bit order key per Z entry, sent with each
    /// fragment (the cell's FB bus B latch); a tie goes to the smaller key (§4.7).
    ZTie,
}

impl Extension {
    /// Every extension, in the order names are written.
    pub const ALL: &'static [Extension] = &[Extension::FastClear, Extension::ZTie];

    /// The name on the command line (`--arch fastclear`).
    pub fn name(self) -> &'static str {
        match self {
            Extension::FastClear => "fastclear",
            Extension::ZTie => "ztie",
        }
    }

    /// One line for `--help` and reports.
    pub fn about(self) -> &'static str {
        match self {
            Extension::FastClear => {
                "Z-buffer fast clear: a 4-bit epoch tag per entry, zclr in 1 cycle \
                 (a full clear every 16th)"
            }
            Extension::ZTie => {
                "depth ties in submission order: a 16-bit order key per Z entry, \
                 a tie goes to the smaller key"
            }
        }
    }

    pub fn from_name(s: &str) -> Option<Extension> {
        Extension::ALL.iter().copied().find(|e| e.name() == s)
    }
}

/// A machine variant: which extensions it has. `Arch::default()` is the source's machine.
#[derive(
    Clone, Copy, Debug, Default, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize,
)]
pub struct Arch {
    /// [`Extension::FastClear`].
    pub fastclear: bool,
    /// [`Extension::ZTie`].
    #[serde(default)]
    pub ztie: bool,
}

impl Arch {
    /// The source's machine: no extension.
    pub const BASE: Arch = Arch {
        fastclear: false,
        ztie: false,
    };

    pub fn has(&self, e: Extension) -> bool {
        match e {
            Extension::FastClear => self.fastclear,
            Extension::ZTie => self.ztie,
        }
    }

    /// This variant with `e` on.
    pub fn with(mut self, e: Extension) -> Arch {
        match e {
            Extension::FastClear => self.fastclear = true,
            Extension::ZTie => self.ztie = true,
        }
        self
    }

    /// The extensions this variant has, in [`Extension::ALL`] order.
    pub fn extensions(&self) -> Vec<Extension> {
        Extension::ALL
            .iter()
            .copied()
            .filter(|e| self.has(*e))
            .collect()
    }

    pub fn is_base(&self) -> bool {
        self.extensions().is_empty()
    }

    /// Every variant: each subset of the extensions, the base first.
    pub fn all_variants() -> Vec<Arch> {
        let n = Extension::ALL.len();
        (0..1u32 << n)
            .map(|m| {
                let on = Extension::ALL
                    .iter()
                    .enumerate()
                    .filter(|(i, _)| m >> i & 1 == 1);
                on.fold(Arch::BASE, |a, (_, e)| a.with(*e))
            })
            .collect()
    }

    /// One variant: `base`, or extension names joined by `+` (`fastclear`).
    pub fn parse(s: &str) -> Result<Arch, String> {
        let s = s.trim();
        if s == "base" {
            return Ok(Arch::BASE);
        }
        let mut a = Arch::BASE;
        for part in s.split('+').map(str::trim) {
            match Extension::from_name(part) {
                Some(e) if !a.has(e) => a = a.with(e),
                Some(e) => return Err(format!("extension `{}` named twice in `{s}`", e.name())),
                None => return Err(unknown(part)),
            }
        }
        Ok(a)
    }

    /// A list of variants: `all`, or variants ([`Arch::parse`]) separated by commas
    /// (`base,fastclear`). Duplicates are an error.
    pub fn parse_list(s: &str) -> Result<Vec<Arch>, String> {
        if s.trim() == "all" {
            return Ok(Arch::all_variants());
        }
        let mut out: Vec<Arch> = Vec::new();
        for part in s.split(',') {
            let a = Arch::parse(part)?;
            if out.contains(&a) {
                return Err(format!("variant `{a}` named twice in `{s}`"));
            }
            out.push(a);
        }
        Ok(out)
    }
}

fn unknown(part: &str) -> String {
    let names: Vec<_> = Extension::ALL.iter().map(|e| e.name()).collect();
    format!(
        "unknown architecture `{part}`: base, all or extensions joined by + ({})",
        names.join(", ")
    )
}

/// `base`, or the extension names joined by `+`.
impl fmt::Display for Arch {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let names: Vec<_> = self.extensions().iter().map(|e| e.name()).collect();
        if names.is_empty() {
            f.write_str("base")
        } else {
            f.write_str(&names.join("+"))
        }
    }
}

impl std::str::FromStr for Arch {
    type Err = String;
    fn from_str(s: &str) -> Result<Arch, String> {
        Arch::parse(s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_parse_back_and_lists_expand() {
        for a in Arch::all_variants() {
            assert_eq!(Arch::parse(&a.to_string()), Ok(a));
        }
        assert_eq!(Arch::default(), Arch::BASE);
        assert!(Arch::BASE.is_base());
        assert_eq!(Arch::parse("fastclear").unwrap().to_string(), "fastclear");
        assert_eq!(
            Arch::parse_list("base,fastclear").unwrap(),
            vec![Arch::BASE, Arch::BASE.with(Extension::FastClear)]
        );
        assert_eq!(Arch::parse_list("all").unwrap(), Arch::all_variants());
        assert_eq!(Arch::all_variants()[0], Arch::BASE);
        assert!(Arch::parse("lmem")
            .unwrap_err()
            .contains("unknown architecture `lmem`"));
        assert!(Arch::parse("fastclear+fastclear").is_err());
        let both = Arch::parse("fastclear+ztie").unwrap();
        assert!(both.fastclear && both.ztie);
        assert_eq!(Arch::all_variants().len(), 4);
        assert!(Arch::parse_list("base,base").is_err());
        assert!(Arch::parse_list("").is_err());
    }
}
