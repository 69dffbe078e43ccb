//! Focused tests that kill mutants of `hdl/src` and `model/src/sim` the lockstep campaigns
//! let survive (docs/verification.md, "Mutation score"): each checks one behaviour those
//! campaigns do not reach or do not observe, in a fraction of a second. Also compiled into
//! `mutants_quick.rs`, the test command of scripts/mutants.sh.
