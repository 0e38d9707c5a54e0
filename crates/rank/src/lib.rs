//! Generate-and-rank pre-visualization, ranking half (thesis §4.4–4.5): plausibility measures
//! (deformation, residual, collision, diversity, preference), Müller relational features with
//! DTW for scene similarity (Eqs. 4.9–4.10), VisualRank and DivRank over the similarity graph, an
//! MDS view of the candidate set, and refinements such as action replacement by dynamic
//! programming (Eqs. 4.11–4.13) and partner changing. Tracked by issue 8.
//!
//! The library takes plain inputs (distance matrices, per-scene clip and path ids, energies), so
//! it does not depend on how candidate scenes are generated.
//!
//! Modules: [`features`] → [`dtw`] → [`affinity`] (event-clip dissimilarities) →
//! [`similarity`] (scene distances) and [`plausibility`] (priors) → [`pagerank`] / [`divrank`]
//! → [`coverage`], [`mds`], [`plot`]; refinements in [`replace`] and [`partner`].

pub mod affinity;
pub mod coverage;
pub mod divrank;
pub mod dtw;
pub mod features;
pub mod gather;
pub mod graph;
pub mod mds;
pub mod pagerank;
pub mod partner;
pub mod plausibility;
pub mod plot;
pub mod ranking;
pub mod replace;
pub mod similarity;
pub mod splice;

use std::path::PathBuf;

/// Errors of the ranking library; each names what was expected.
#[derive(Debug, thiserror::Error)]
pub enum RankError {
    #[error("{what}: expected a square {n}×{n} matrix, got {len} entries")]
    NotSquare { what: String, n: usize, len: usize },
    #[error("{what}: entry ({row}, {col}) is {value}, expected a finite non-negative number")]
    BadEntry {
        what: String,
        row: usize,
        col: usize,
        value: f64,
    },
    #[error("{what}: expected {expected} values, got {got}")]
    Length {
        what: String,
        expected: usize,
        got: usize,
    },
    #[error("{what}: {why}")]
    Invalid { what: String, why: String },
    #[error("'{path}': {what}")]
    File { path: PathBuf, what: String },
    #[error("'{path}': {err}")]
    Io {
        path: PathBuf,
        #[source]
        err: std::io::Error,
    },
}

pub type Result<T> = std::result::Result<T, RankError>;
