//! The preprocessing pipeline behind `choreo motion build`: database, labels, motion graph and
//! connecting-path table, each cached in the output directory and rebuilt when its inputs change.

use crate::db::{CacheStatus, DbError, DbOptions, Fnv64, MotionDb, decode_cache, encode_cache};
use crate::graph::{GraphOptions, MotionGraph, build_graph};
use crate::labels::{LabelError, Segment, load_labels};
use crate::paths::{PathOptions, PathTable, build_path_table};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Instant;

pub const GRAPH_FILE: &str = "motion_graph.bin";
pub const PATHS_FILE: &str = "path_table.bin";
pub const LABELS_COPY: &str = "labels.json";
pub const PAIRS_FILE: &str = "interaction_pairs.json";

#[derive(Debug, thiserror::Error)]
pub enum PipelineError {
    #[error(transparent)]
    Db(#[from] DbError),
    #[error(transparent)]
    Labels(#[from] LabelError),
}

#[derive(Clone, Debug, Default)]
pub struct BuildOptions {
    pub db: DbOptions,
    pub graph: GraphOptions,
    pub paths: PathOptions,
    pub interaction: crate::interaction::InteractionOptions,
}

/// Figures of one build (the `--json` output).
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct BuildReport {
    pub trials: usize,
    pub skipped_trials: Vec<String>,
    pub frames: usize,
    pub fps: f64,
    pub minutes: f64,
    pub clips_per_verb: BTreeMap<String, usize>,
    pub event_clips: usize,
    pub graph_nodes: usize,
    pub graph_edges: usize,
    pub graph_transitions: usize,
    pub mean_branching: f64,
    pub scc_frames: usize,
    pub scc_minutes: f64,
    pub lost_event_clips: Vec<String>,
    /// Branches added to reconnect event clips, and the largest distance among them (m²).
    pub repair_transitions: usize,
    pub repair_max_cost: f32,
    pub path_pairs: usize,
    pub path_count: usize,
    pub isolated_event_clips: Vec<String>,
    pub interaction_pairs: usize,
    pub seconds: StageSeconds,
    pub cached: Vec<String>,
}

#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct StageSeconds {
    pub database: f64,
    pub labels: f64,
    pub motion_graph: f64,
    pub connecting_paths: f64,
    pub interaction_pairs: f64,
}

/// Everything the later stages use.
pub struct Built {
    pub db: MotionDb,
    pub segments: Vec<Segment>,
    pub graph: MotionGraph,
    pub paths: PathTable,
    pub pairs: Vec<crate::interaction::InteractionPair>,
    pub report: BuildReport,
}

fn key(parts: &[&[u8]]) -> u64 {
    let mut h = Fnv64::default();
    for p in parts {
        h.update(&(p.len() as u64).to_le_bytes());
        h.update(p);
    }
    h.finish()
}

fn cached<T, F>(path: &Path, key: u64, build: F, hits: &mut Vec<String>) -> Result<T, DbError>
where
    T: Serialize + for<'de> Deserialize<'de>,
    F: FnOnce() -> T,
{
    if let Ok(bytes) = std::fs::read(path)
        && let Ok(v) = decode_cache::<T>(&bytes, key, path)
    {
        hits.push(
            path.file_name()
                .map_or(String::new(), |n| n.to_string_lossy().into_owned()),
        );
        return Ok(v);
    }
    let v = build();
    let bytes = encode_cache(&v, key, path)?;
    skeleton::atomic::write_atomic(path, &bytes).map_err(|err| DbError::Write {
        path: path.to_path_buf(),
        err,
    })?;
    Ok(v)
}

/// Runs (or loads) every stage; `progress` is told each stage's name as it starts.
pub fn build(
    data_dir: &Path,
    labels: &Path,
    out_dir: &Path,
    opts: &BuildOptions,
    progress: &mut dyn FnMut(&str),
) -> Result<Built, PipelineError> {
    let mut hits = Vec::new();
    progress("database");
    let t = Instant::now();
    let (db, status) = MotionDb::load_or_build(data_dir, out_dir, &opts.db)?;
    if status == CacheStatus::Loaded {
        hits.push(crate::db::CACHE_FILE.to_string());
    }
    let t_db = t.elapsed().as_secs_f64();
    progress("labels");
    let t = Instant::now();
    let segments = load_labels(labels, &db)?;
    let label_bytes = std::fs::read(labels).map_err(|err| DbError::Io {
        path: labels.to_path_buf(),
        err,
    })?;
    skeleton::atomic::write_atomic(&out_dir.join(LABELS_COPY), &label_bytes).map_err(|err| {
        DbError::Write {
            path: out_dir.join(LABELS_COPY),
            err,
        }
    })?;
    let t_labels = t.elapsed().as_secs_f64();
    progress("motion graph");
    let t = Instant::now();
    let graph_opts = serde_json::to_vec(&opts.graph).unwrap_or_default();
    let graph_key = key(&[&db.checksum.to_le_bytes(), &label_bytes, &graph_opts]);
    let graph = cached(
        &out_dir.join(GRAPH_FILE),
        graph_key,
        || build_graph(&db, &segments, &opts.graph),
        &mut hits,
    )?;
    let t_graph = t.elapsed().as_secs_f64();
    progress("connecting paths");
    let t = Instant::now();
    let path_opts = serde_json::to_vec(&opts.paths).unwrap_or_default();
    let paths_key = key(&[&graph_key.to_le_bytes(), &path_opts]);
    let paths = cached(
        &out_dir.join(PATHS_FILE),
        paths_key,
        || build_path_table(&db, &graph, &segments, &opts.paths),
        &mut hits,
    )?;
    let t_paths = t.elapsed().as_secs_f64();
    progress("interaction pairs");
    let t = Instant::now();
    let pairs = crate::interaction::interaction_pairs(&db, &segments, &opts.interaction);
    let pairs_path = out_dir.join(PAIRS_FILE);
    let text = serde_json::to_string_pretty(&pairs).unwrap_or_default();
    skeleton::atomic::write_atomic(&pairs_path, text.as_bytes()).map_err(|err| DbError::Write {
        path: pairs_path.clone(),
        err,
    })?;
    let t_pairs = t.elapsed().as_secs_f64();
    let mut clips_per_verb = BTreeMap::new();
    for s in &segments {
        *clips_per_verb.entry(s.verb.clone()).or_insert(0) += 1;
    }
    let edges = (0..graph.frames())
        .filter(|&f| graph.in_graph[f])
        .map(|f| graph.successors(f).count())
        .sum();
    let report = BuildReport {
        trials: db.clips.len(),
        skipped_trials: db
            .skipped
            .iter()
            .map(|s| format!("{}: {}", s.trial, s.reason))
            .collect(),
        frames: db.total_frames(),
        fps: db.fps,
        minutes: db.minutes(),
        clips_per_verb,
        event_clips: segments.iter().filter(|s| s.is_event()).count(),
        graph_nodes: graph.stats.scc_frames,
        graph_edges: edges,
        graph_transitions: graph.stats.scc_transitions,
        mean_branching: graph.stats.mean_branching,
        scc_frames: graph.stats.scc_frames,
        scc_minutes: graph.stats.scc_minutes,
        lost_event_clips: graph.stats.lost_event_clips.clone(),
        repair_transitions: graph.stats.repair_transitions,
        repair_max_cost: graph.stats.repair_max_cost,
        path_pairs: paths.entries.len(),
        path_count: paths.path_count(),
        isolated_event_clips: paths.isolated.clone(),
        interaction_pairs: pairs.len(),
        seconds: StageSeconds {
            database: t_db,
            labels: t_labels,
            motion_graph: t_graph,
            connecting_paths: t_paths,
            interaction_pairs: t_pairs,
        },
        cached: hits,
    };
    Ok(Built {
        db,
        segments,
        graph,
        paths,
        pairs,
        report,
    })
}

/// Loads a built directory (database, the labels copy, graph and paths) without checking
/// inputs.
pub fn load(
    out_dir: &Path,
) -> Result<(MotionDb, Vec<Segment>, MotionGraph, PathTable), PipelineError> {
    let db = MotionDb::load_cache(out_dir)?;
    let segments = load_labels(&out_dir.join(LABELS_COPY), &db)?;
    let read = |name: &str| -> Result<Vec<u8>, DbError> {
        let p: PathBuf = out_dir.join(name);
        std::fs::read(&p).map_err(|err| DbError::Io { path: p, err })
    };
    let gb = read(GRAPH_FILE)?;
    let graph: MotionGraph = decode_cache(
        &gb,
        crate::db::cache_checksum(&gb).unwrap_or(0),
        &out_dir.join(GRAPH_FILE),
    )?;
    let pb = read(PATHS_FILE)?;
    let paths: PathTable = decode_cache(
        &pb,
        crate::db::cache_checksum(&pb).unwrap_or(0),
        &out_dir.join(PATHS_FILE),
    )?;
    let n = db.total_frames();
    let bad = |what: &str, file: &str| {
        PipelineError::Db(DbError::Cache {
            path: out_dir.join(file),
            what: what.to_string(),
        })
    };
    if graph.in_graph.len() != n
        || graph.clip_last.len() != n
        || graph.class.len() != n
        || graph.out_start.len() != n + 1
        || graph
            .transitions
            .iter()
            .any(|t| t.from as usize >= n || t.to as usize >= n)
        || graph.out_start.last().copied().unwrap_or(0) as usize != graph.transitions.len()
    {
        return Err(bad(
            &format!("graph does not match the database's {n} frames"),
            GRAPH_FILE,
        ));
    }
    if paths
        .event_frames
        .iter()
        .any(|&(a, b)| a as usize >= n || b as usize >= n)
        || paths.entries.iter().any(|e| {
            e.from as usize >= paths.event_frames.len() || e.to as usize >= paths.event_frames.len()
        })
    {
        return Err(bad(
            &format!("path table does not match the database's {n} frames"),
            PATHS_FILE,
        ));
    }
    Ok((db, segments, graph, paths))
}
