//! Generate-and-rank pre-visualization, generation half (thesis §4.2–4.3): a labelled motion
//! database (verbs, adverbs, phrases, active/responsive roles, contacts), the motion graph with
//! pose-and-velocity transition distances and strongly connected pruning, the connecting-path
//! table, and interaction pairs of separately captured active and responsive clips. Event graph,
//! motion cascade and cycle sampling follow in issue 7.
//!
//! Stages: [`db`] (database and cache) → [`labels`] → [`graph`] → [`paths`] and
//! [`interaction`], run together by [`pipeline`]; [`annotate`] proposes labels, [`synth`]
//! plays node sequences and random walks.

pub mod annotate;
pub mod db;
pub mod graph;
pub mod ground;
pub mod interaction;
pub mod labels;
pub mod paths;
pub mod pipeline;
pub mod synth;

pub use db::{CacheStatus, Clip, DbError, DbOptions, MotionDb};
pub use ground::Ground2;
