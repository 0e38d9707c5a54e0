//! Generate-and-rank pre-visualization, generation half (thesis §4.2–4.3): a labelled motion
//! database (verbs, adverbs, phrases, active/responsive roles, contacts), the motion graph with
//! pose-and-velocity transition distances and strongly connected pruning, the connecting-path
//! table, and interaction pairs of separately captured active and responsive clips. Event graph,
//! motion cascade and cycle sampling follow in issue 7.

pub mod db;
pub mod ground;

pub use db::{CacheStatus, Clip, DbError, DbOptions, MotionDb};
pub use ground::Ground2;
pub mod annotate;
pub mod graph;
pub mod interaction;
pub mod labels;
pub mod paths;
pub mod pipeline;
pub mod synth;
