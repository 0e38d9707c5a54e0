//! The event-clip affinity matrix (thesis Fig. 4.1b(iii)): DTW with Hamming local cost over the
//! per-frame relational features of every pair of event clips, computed once per motion database
//! (rows in parallel) and cached next to the database with a version and an input checksum.

use crate::dtw::feature_dtw;
use crate::features::{relational_features, track_from_motion};
use crate::{RankError, Result};
use motion_graph::db::{Fnv64, decode_cache, encode_cache};
use motion_graph::labels::Segment;
use motion_graph::{CacheStatus, MotionDb};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::path::Path;
use std::time::Instant;

/// Bumped whenever features, DTW or the stored layout change.
pub const AFFINITY_VERSION: u32 = 1;
/// Cache file name inside the motion build directory.
pub const AFFINITY_FILE: &str = "affinity.bin";

/// One event clip: a frame range of a database clip.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct EventClip {
    pub name: String,
    pub clip: usize,
    pub first: usize,
    pub last: usize,
}

/// The event clips of labelled segments (every non-idle segment, in label order).
pub fn event_clips(segments: &[Segment]) -> Vec<EventClip> {
    segments
        .iter()
        .filter(|s| s.is_event())
        .map(|s| EventClip {
            name: s.name.clone(),
            clip: s.clip,
            first: s.first,
            last: s.last,
        })
        .collect()
}

/// Event-clip dissimilarities `d[a·n + b]` (symmetric, zero diagonal).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Affinity {
    pub events: Vec<EventClip>,
    pub d: Vec<f64>,
    /// Frames whose features were computed (all database frames).
    pub frames: usize,
    /// Seconds for features and DTW when it was built.
    pub feature_seconds: f64,
    pub dtw_seconds: f64,
}

impl Affinity {
    pub fn len(&self) -> usize {
        self.events.len()
    }

    pub fn is_empty(&self) -> bool {
        self.events.is_empty()
    }

    pub fn index(&self, name: &str) -> Option<usize> {
        self.events.iter().position(|e| e.name == name)
    }
}

/// Feature bits of every frame of every database clip (clips in parallel).
pub fn database_features(db: &MotionDb) -> Result<Vec<Vec<u64>>> {
    (0..db.clips.len())
        .into_par_iter()
        .map(|c| {
            let m = db.clip_motion(c).ok_or_else(|| RankError::Invalid {
                what: format!("database clip {c}"),
                why: "has no motion".into(),
            })?;
            Ok(relational_features(&track_from_motion(&m)?))
        })
        .collect()
}

/// DTW of every pair of feature sequences (upper triangle in parallel, mirrored).
pub fn dtw_matrix(seqs: &[&[u64]]) -> Vec<f64> {
    let n = seqs.len();
    let rows: Vec<Vec<f64>> = (0..n)
        .into_par_iter()
        .map(|i| (i + 1..n).map(|j| feature_dtw(seqs[i], seqs[j])).collect())
        .collect();
    let mut d = vec![0.0; n * n];
    for (i, row) in rows.into_iter().enumerate() {
        for (k, v) in row.into_iter().enumerate() {
            let j = i + 1 + k;
            d[i * n + j] = v;
            d[j * n + i] = v;
        }
    }
    d
}

/// Builds the matrix for `events` of `db`.
pub fn build(db: &MotionDb, events: &[EventClip]) -> Result<Affinity> {
    let t = Instant::now();
    let feats = database_features(db)?;
    let feature_seconds = t.elapsed().as_secs_f64();
    let seqs: Vec<&[u64]> = events
        .iter()
        .map(|e| {
            feats
                .get(e.clip)
                .and_then(|f| f.get(e.first..=e.last))
                .ok_or_else(|| RankError::Invalid {
                    what: format!("event clip '{}'", e.name),
                    why: format!(
                        "frames {}..={} of clip {} are outside the database",
                        e.first, e.last, e.clip
                    ),
                })
        })
        .collect::<Result<_>>()?;
    let t = Instant::now();
    let d = dtw_matrix(&seqs);
    Ok(Affinity {
        events: events.to_vec(),
        d,
        frames: db.total_frames(),
        feature_seconds,
        dtw_seconds: t.elapsed().as_secs_f64(),
    })
}

fn checksum(db: &MotionDb, events: &[EventClip]) -> u64 {
    let mut h = Fnv64::default();
    h.update(&AFFINITY_VERSION.to_le_bytes());
    h.update(&db.checksum.to_le_bytes());
    for e in events {
        h.update(e.name.as_bytes());
        for x in [e.clip, e.first, e.last] {
            h.update(&(x as u64).to_le_bytes());
        }
    }
    h.finish()
}

/// Reads `<dir>/affinity.bin` when its version and checksum (database checksum, event clips,
/// [`AFFINITY_VERSION`]) match; otherwise builds it and writes the cache atomically.
pub fn load_or_build(
    db: &MotionDb,
    events: &[EventClip],
    dir: &Path,
) -> Result<(Affinity, CacheStatus)> {
    let path = dir.join(AFFINITY_FILE);
    let key = checksum(db, events);
    if let Ok(bytes) = std::fs::read(&path)
        && let Ok(a) = decode_cache::<Affinity>(&bytes, key, &path)
        && a.d.len() == a.events.len() * a.events.len()
    {
        return Ok((a, CacheStatus::Loaded));
    }
    let a = build(db, events)?;
    let bytes = encode_cache(&a, key, &path).map_err(|e| RankError::File {
        path: path.clone(),
        what: e.to_string(),
    })?;
    skeleton::atomic::write_atomic(&path, &bytes).map_err(|err| RankError::Io {
        path: path.clone(),
        err,
    })?;
    Ok((a, CacheStatus::Built))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dtw_matrix_is_symmetric_with_zero_diagonal() {
        let a = [0b1u64, 0b11, 0b11];
        let b = [0b1u64, 0b11];
        let c = [0b100u64, 0b100];
        let d = dtw_matrix(&[&a, &b, &c]);
        assert_eq!(d[0], 0.0);
        assert_eq!(d[1], 0.0); // b is a time-warped a
        assert_eq!(d[3], 0.0);
        // a vs c: 0b1 vs 0b100 (2 bits), 0b11 vs 0b100 (3 bits): path (0,0),(1,1),(2,1) = 8 / 3.
        assert!((d[2] - 8.0 / 3.0).abs() < 1e-12 && d[6] == d[2]);
    }
}
