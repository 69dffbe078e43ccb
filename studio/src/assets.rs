//! The page's static files, embedded in the binary (nothing is loaded from the network).

pub const INDEX: &str = include_str!("../assets/index.html");
pub const JS: &str = include_str!("../assets/studio.js");
pub const CSS: &str = include_str!("../assets/studio.css");
