//! `choreo`: computational choreography of several actors.
//!
//! This facade re-exports the workspace crates; see the README for the three systems and
//! `../shared/DESIGN.md` for the layout.

pub use cma;
pub use flight_sim;
pub use motion_graph;
pub use rank;
pub use rl;
pub use shadow_raster;
pub use shadow_theatre;
pub use skeleton;
