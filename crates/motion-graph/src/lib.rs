//! Generate-and-rank pre-visualization, generation half (thesis §4.2–4.3): a labelled motion
//! database (verbs, adverbs, phrases, active/responsive roles, contacts), the motion graph with
//! pose-and-velocity transition distances and strongly connected pruning, the connecting-path
//! table, and interaction pairs of separately captured active and responsive clips. Issue 7 adds
//! the event graph ([`event_graph`]), the motion cascade ([`cascade`]), cycle analysis and
//! sampling ([`cycles`]), Laplacian editing with time warping ([`editing`]) and candidate
//! scenes ([`scene`], made by [`generate`]).
//!
//! Stages: [`db`] (database and cache) → [`labels`] → [`graph`] → [`paths`] and
//! [`interaction`], run together by [`pipeline`]; [`annotate`] proposes labels, [`synth`]
//! plays node sequences and random walks.

pub mod annotate;
pub mod cascade;
pub mod cycles;
pub mod db;
pub mod editing;
pub mod event_graph;
pub mod generate;
pub mod graph;
pub mod ground;
pub mod interaction;
pub mod labels;
pub mod paths;
pub mod pipeline;
pub mod scene;
pub mod synth;

pub use db::{CacheStatus, Clip, DbError, DbOptions, MotionDb};
pub use ground::Ground2;
