//! Studies of the kernel, built on [`crate::render`]: the source's results table
//! ([`stats`], `morpho stats`), the stiff and extreme cases ([`stiff`], `morpho stiff`) and
//! the error against run time over a configuration grid ([`accuracy`], `morpho accuracy`),
//! and the machine variants against their hardware cost ([`explore`], `morpho explore`).
pub mod accuracy;
pub mod explore;
pub mod plot;
pub mod stats;
pub mod stiff;
