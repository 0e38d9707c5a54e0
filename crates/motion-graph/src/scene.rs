//! Candidate scenes (thesis §4.3, Algorithm 2): per character the chosen event clips, connecting
//! paths and pseudo idle stretches as a sequence of database frames, the root path after
//! Laplacian editing and the warped frame times (§4.3.6), the interaction constraints, and the
//! deformation energies and residuals the ranking reads (P_deform, P_residual).
//!
//! A [`SceneSet`] is stored as `scenes.bin` (magic, format version, checksum, postcard) plus a
//! human-readable `summary.json`. In the file, each track's frames are runs of consecutive
//! database frames, and its root paths and times are quantized on fixed grids
//! ([`PATH_QUANTUM`], [`ANGLE_QUANTUM`], [`TIME_QUANTUM`]) and stored as zigzag-varint
//! second differences; the edited path is stored as its displacement from the original one. Decoding
//! reproduces every value to within half a quantum (the grids are absolute, so errors do not
//! accumulate along a track).

use crate::db::{Fnv64, MotionDb};
use crate::ground::Ground2;
use glam::{DQuat, DVec3};
use serde::{Deserialize, Serialize};
use skeleton::{Motion, Pose};
use std::path::{Path, PathBuf};

/// Bumped whenever the stored layout changes.
pub const SCENE_FORMAT_VERSION: u32 = 3;
/// Grid of stored root positions (m).
pub const PATH_QUANTUM: f64 = 1e-5;
/// Grid of stored headings (rad).
pub const ANGLE_QUANTUM: f64 = 1e-6;
/// Grid of stored frame times (s).
pub const TIME_QUANTUM: f64 = 1e-6;
const SCENE_MAGIC: &[u8; 8] = b"CHSCENE\0";
/// Binary file of a scene directory.
pub const SCENES_FILE: &str = "scenes.bin";
/// JSON summary of a scene directory.
pub const SUMMARY_FILE: &str = "summary.json";

#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    #[error("reading '{path}': {err}")]
    Io { path: PathBuf, err: std::io::Error },
    #[error("writing '{path}': {err}")]
    Write { path: PathBuf, err: std::io::Error },
    #[error("'{path}': {what}")]
    Format { path: PathBuf, what: String },
    #[error("scene {index}: {what}")]
    Scene { index: usize, what: String },
}

/// What a span of a character's frames plays.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum PieceKind {
    /// The event clip (label segment name) chosen for event `event` of the graph.
    EventClip { event: usize, segment: String },
    /// A connecting path of the path table between two event clips (index into the entry).
    ConnectingPath { from: String, to: String, path: u32 },
    /// A pseudo idle node: filler frames of the database (§4.3.3).
    Idle,
}

/// A span `[start, start + len)` of [`CharacterTrack::nodes`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Piece {
    pub kind: PieceKind,
    pub start: u32,
    pub len: u32,
}

/// One character of a candidate scene.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CharacterTrack {
    pub name: String,
    /// Global database frames played in order.
    pub nodes: Vec<u32>,
    pub pieces: Vec<Piece>,
    /// `(event, node)`: the node index of each of the character's events' key frame (the
    /// interaction frame of two-character events, else the event's first frame).
    pub event_frames: Vec<(u32, u32)>,
    /// World root heading frame per node after spatial editing (x, z, yaw).
    pub root_path: Vec<Ground2>,
    /// Root heading frame per node before editing (rigidly placed sequence).
    pub original_path: Vec<Ground2>,
    /// Scene time of each node after time warping (s, nondecreasing).
    pub times: Vec<f64>,
}

/// A hard interaction constraint between two characters (Eqs. 4.6–4.7).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SceneConstraint {
    /// Event index in the graph.
    pub event: usize,
    pub active: usize,
    pub responsive: usize,
    /// Indices into each character's `nodes` of the synchronized interaction frames.
    pub active_frame: u32,
    pub responsive_frame: u32,
    /// Responder's heading frame seen from the attacker's at those frames.
    pub t_ar: Ground2,
    pub active_joint: String,
    pub responsive_joint: String,
}

impl SceneConstraint {
    /// The hard interaction constraint of Eqs. 4.6–4.7 this record stands for.
    pub fn interaction(&self) -> crate::editing::Interaction {
        use crate::editing::{FrameRef, Interaction};
        Interaction {
            a: FrameRef {
                character: self.active,
                frame: self.active_frame as usize,
            },
            b: FrameRef {
                character: self.responsive,
                frame: self.responsive_frame as usize,
            },
            a_from_b: self.t_ar,
        }
    }
}

/// Deformation energies of the Laplacian edit and the time warp.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Energies {
    /// Σ of squared Laplacian (shape) residuals of the edited root paths (m²) plus the
    /// weighted squared heading-change differences.
    pub spatial: f64,
    /// Σ of squared frame-interval changes of the time warp (s²).
    pub temporal: f64,
    /// Largest root displacement by the edit (m).
    pub max_displacement: f64,
    /// Range of the time-warp's local rates (min, max of new/old frame interval).
    pub warp_rate: (f64, f64),
}

/// Residuals of a scene (before and after editing).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Residuals {
    /// ξ (Eq. 4.3) of each cycle after sampling, before editing.
    pub cycle_xi: Vec<f64>,
    /// Largest relative-placement position error over interactions after editing (m).
    pub position: f64,
    /// Largest relative-heading error after editing (rad).
    pub angle: f64,
    /// Largest synchronization error after time warping (s).
    pub time: f64,
    /// Effector-to-target distance per interaction on the output motion (m).
    pub contact: Vec<f64>,
}

impl Residuals {
    /// Whether every interaction is within `metres` and `seconds`.
    pub fn within(&self, metres: f64, seconds: f64) -> bool {
        self.position < metres && self.time < seconds
    }
}

/// One candidate scene.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CandidateScene {
    pub index: usize,
    /// The seed its ChaCha8Rng was seeded with (`seed + index`).
    pub seed: u64,
    pub characters: Vec<CharacterTrack>,
    pub constraints: Vec<SceneConstraint>,
    pub energies: Energies,
    pub residuals: Residuals,
    /// Scene length (s): from the earliest to the latest warped time.
    pub duration: f64,
}

/// Header information shared by the scenes of a set.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SceneSetInfo {
    pub graph_name: String,
    pub characters: Vec<String>,
    /// Event ids in graph order.
    pub events: Vec<String>,
    pub db_checksum: u64,
    pub fps: f64,
    pub seed: u64,
    pub samples_per_cycle: usize,
}

/// Every candidate scene of one generation run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SceneSet {
    pub info: SceneSetInfo,
    pub scenes: Vec<CandidateScene>,
}

/// Summary line of one scene in `summary.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SceneSummary {
    pub index: usize,
    pub duration: f64,
    pub spatial_energy: f64,
    pub temporal_energy: f64,
    pub position_residual: f64,
    pub time_residual: f64,
    pub max_cycle_xi: f64,
}

impl SceneSet {
    /// `MAGIC ‖ version ‖ FNV-64 of the payload ‖ postcard(compact form)`.
    pub fn encode(&self, path: &Path) -> Result<Vec<u8>, SceneError> {
        let stored = StoredSet::from_set(self).map_err(|what| SceneError::Format {
            path: path.to_path_buf(),
            what: format!("encoding failed: {what}"),
        })?;
        let payload = postcard::to_stdvec(&stored).map_err(|e| SceneError::Format {
            path: path.to_path_buf(),
            what: format!("encoding failed: {e}"),
        })?;
        let mut h = Fnv64::default();
        h.update(&payload);
        let mut bytes = Vec::with_capacity(payload.len() + 20);
        bytes.extend_from_slice(SCENE_MAGIC);
        bytes.extend_from_slice(&SCENE_FORMAT_VERSION.to_le_bytes());
        bytes.extend_from_slice(&h.finish().to_le_bytes());
        bytes.extend_from_slice(&payload);
        Ok(bytes)
    }

    pub fn decode(bytes: &[u8], path: &Path) -> Result<SceneSet, SceneError> {
        let err = |what: String| SceneError::Format {
            path: path.to_path_buf(),
            what,
        };
        if bytes.get(..8) != Some(SCENE_MAGIC.as_slice()) {
            return Err(err("not a choreo scene set (bad magic)".into()));
        }
        let version = bytes
            .get(8..12)
            .and_then(|b| b.try_into().ok())
            .map(u32::from_le_bytes);
        if version != Some(SCENE_FORMAT_VERSION) {
            return Err(err(format!(
                "format version {version:?}, expected {SCENE_FORMAT_VERSION}"
            )));
        }
        let stored = bytes
            .get(12..20)
            .and_then(|b| b.try_into().ok())
            .map(u64::from_le_bytes);
        let payload = bytes.get(20..).unwrap_or(&[]);
        let mut h = Fnv64::default();
        h.update(payload);
        if stored != Some(h.finish()) {
            return Err(err("checksum mismatch: the file is damaged".into()));
        }
        let set: StoredSet = postcard::from_bytes(payload)
            .map_err(|e| err(format!("decoding payload at byte 20: {e}")))?;
        set.into_set().map_err(err)
    }

    pub fn summaries(&self) -> Vec<SceneSummary> {
        self.scenes
            .iter()
            .map(|s| SceneSummary {
                index: s.index,
                duration: s.duration,
                spatial_energy: s.energies.spatial,
                temporal_energy: s.energies.temporal,
                position_residual: s.residuals.position,
                time_residual: s.residuals.time,
                max_cycle_xi: s.residuals.cycle_xi.iter().copied().fold(0.0, f64::max),
            })
            .collect()
    }

    /// Writes `scenes.bin` and `summary.json` into `dir` atomically.
    pub fn save(&self, dir: &Path) -> Result<(), SceneError> {
        std::fs::create_dir_all(dir).map_err(|err| SceneError::Write {
            path: dir.to_path_buf(),
            err,
        })?;
        let bin = dir.join(SCENES_FILE);
        let bytes = self.encode(&bin)?;
        skeleton::atomic::write_atomic(&bin, &bytes).map_err(|err| SceneError::Write {
            path: bin.clone(),
            err,
        })?;
        let summary = serde_json::json!({
            "format_version": SCENE_FORMAT_VERSION,
            "info": self.info,
            "scenes": self.summaries(),
        });
        let path = dir.join(SUMMARY_FILE);
        let text = serde_json::to_string_pretty(&summary).unwrap_or_default();
        skeleton::atomic::write_atomic(&path, text.as_bytes())
            .map_err(|err| SceneError::Write { path, err })
    }

    /// Reads `scenes.bin` of a directory written by [`SceneSet::save`].
    pub fn load(dir: &Path) -> Result<SceneSet, SceneError> {
        let bin = dir.join(SCENES_FILE);
        let bytes = std::fs::read(&bin).map_err(|err| SceneError::Io {
            path: bin.clone(),
            err,
        })?;
        SceneSet::decode(&bytes, &bin)
    }
}

/// Second differences of `values` on the grid `quantum` (absolute rounding): small
/// numbers for smooth tracks, which postcard's zigzag varints store in a byte or two.
fn quantize(values: impl Iterator<Item = f64>, quantum: f64) -> Vec<i64> {
    let (mut prev, mut prev_d) = (0i64, 0i64);
    values
        .map(|v| {
            let q = (v / quantum).round() as i64;
            let d = q - prev;
            prev = q;
            let dd = d - prev_d;
            prev_d = d;
            dd
        })
        .collect()
}

fn dequantize(second: &[i64], quantum: f64) -> Vec<f64> {
    let (mut acc, mut d) = (0i64, 0i64);
    second
        .iter()
        .map(|&dd| {
            d += dd;
            acc += d;
            acc as f64 * quantum
        })
        .collect()
}

/// A track as stored: frame runs and quantized paths and times.
#[derive(Serialize, Deserialize)]
struct StoredTrack {
    name: String,
    /// `(first frame, count)` of each run of consecutive database frames.
    runs: Vec<(u32, u32)>,
    pieces: Vec<Piece>,
    event_frames: Vec<(u32, u32)>,
    /// Original path: x, z (m) and yaw (rad) differences on their grids.
    original: [Vec<i64>; 3],
    /// Displacement of the edited path from the original one.
    displacement: [Vec<i64>; 3],
    times: Vec<i64>,
}

#[derive(Serialize, Deserialize)]
struct StoredScene {
    index: usize,
    seed: u64,
    characters: Vec<StoredTrack>,
    constraints: Vec<SceneConstraint>,
    energies: Energies,
    residuals: Residuals,
    duration: f64,
}

#[derive(Serialize, Deserialize)]
struct StoredSet {
    info: SceneSetInfo,
    /// postcard bytes of each [`StoredScene`].
    scenes: Vec<Vec<u8>>,
}

impl StoredTrack {
    fn from_track(t: &CharacterTrack) -> StoredTrack {
        let mut runs: Vec<(u32, u32)> = Vec::new();
        for &f in &t.nodes {
            match runs.last_mut() {
                Some((s, n)) if s.wrapping_add(*n) == f => *n += 1,
                _ => runs.push((f, 1)),
            }
        }
        let o = &t.original_path;
        let disp = |k: usize| -> Vec<i64> {
            let d = t.root_path.iter().zip(o).map(|(r, o)| match k {
                0 => r.x - o.x,
                1 => r.z - o.z,
                _ => crate::ground::wrap_angle(r.yaw - o.yaw),
            });
            quantize(d, if k == 2 { ANGLE_QUANTUM } else { PATH_QUANTUM })
        };
        StoredTrack {
            name: t.name.clone(),
            runs,
            pieces: t.pieces.clone(),
            event_frames: t.event_frames.clone(),
            original: [
                quantize(o.iter().map(|g| g.x), PATH_QUANTUM),
                quantize(o.iter().map(|g| g.z), PATH_QUANTUM),
                quantize(o.iter().map(|g| g.yaw), ANGLE_QUANTUM),
            ],
            displacement: [disp(0), disp(1), disp(2)],
            times: quantize(t.times.iter().copied(), TIME_QUANTUM),
        }
    }

    fn into_track(self) -> Result<CharacterTrack, String> {
        let mut nodes = Vec::new();
        for (s, n) in &self.runs {
            nodes.extend((0..*n).map(|k| s.wrapping_add(k)));
        }
        let n = nodes.len();
        let lens = [
            self.original.iter().map(Vec::len).collect::<Vec<_>>(),
            self.displacement.iter().map(Vec::len).collect(),
            vec![self.times.len()],
        ];
        if lens.iter().flatten().any(|&l| l != n) {
            return Err(format!(
                "character {}: {n} frames but path/time lengths {lens:?}",
                self.name
            ));
        }
        let [ox, oz, oy] = &self.original;
        let [dx, dz, dy] = &self.displacement;
        let path = |x: &[i64], z: &[i64], y: &[i64]| -> Vec<Ground2> {
            let (x, z, y) = (
                dequantize(x, PATH_QUANTUM),
                dequantize(z, PATH_QUANTUM),
                dequantize(y, ANGLE_QUANTUM),
            );
            (0..x.len())
                .map(|k| Ground2::new(x[k], z[k], y[k]))
                .collect()
        };
        let original_path: Vec<Ground2> = path(ox, oz, oy)
            .into_iter()
            .map(|g| Ground2::new(g.x, g.z, crate::ground::wrap_angle(g.yaw)))
            .collect();
        let root_path = path(dx, dz, dy)
            .iter()
            .zip(&original_path)
            .map(|(d, o)| {
                Ground2::new(
                    o.x + d.x,
                    o.z + d.z,
                    crate::ground::wrap_angle(o.yaw + d.yaw),
                )
            })
            .collect();
        Ok(CharacterTrack {
            name: self.name,
            nodes,
            pieces: self.pieces,
            event_frames: self.event_frames,
            root_path,
            original_path,
            times: dequantize(&self.times, TIME_QUANTUM),
        })
    }
}

impl StoredSet {
    /// Each scene postcard-encoded on its own (in parallel): only the compact bytes of the
    /// whole set are ever held at once.
    fn from_set(set: &SceneSet) -> Result<StoredSet, String> {
        use rayon::prelude::*;
        let scenes = set
            .scenes
            .par_iter()
            .map(|s| {
                let stored = StoredScene {
                    index: s.index,
                    seed: s.seed,
                    characters: s.characters.iter().map(StoredTrack::from_track).collect(),
                    constraints: s.constraints.clone(),
                    energies: s.energies.clone(),
                    residuals: s.residuals.clone(),
                    duration: s.duration,
                };
                postcard::to_stdvec(&stored).map_err(|e| format!("scene {}: {e}", s.index))
            })
            .collect::<Result<Vec<_>, _>>()?;
        Ok(StoredSet {
            info: set.info.clone(),
            scenes,
        })
    }

    fn into_set(self) -> Result<SceneSet, String> {
        use rayon::prelude::*;
        let scenes = self
            .scenes
            .par_iter()
            .enumerate()
            .map(|(k, bytes)| {
                let s: StoredScene = postcard::from_bytes(bytes)
                    .map_err(|e| format!("scenes[{k}]: decoding failed: {e}"))?;
                let index = s.index;
                let characters = s
                    .characters
                    .into_iter()
                    .map(StoredTrack::into_track)
                    .collect::<Result<Vec<_>, _>>()
                    .map_err(|e| format!("scenes[{k}] (scene {index}): {e}"))?;
                Ok(CandidateScene {
                    index,
                    seed: s.seed,
                    characters,
                    constraints: s.constraints,
                    energies: s.energies,
                    residuals: s.residuals,
                    duration: s.duration,
                })
            })
            .collect::<Result<Vec<_>, String>>()?;
        Ok(SceneSet {
            info: self.info,
            scenes,
        })
    }
}

impl CandidateScene {
    /// Scene time span `(start, end)` over all characters (s).
    pub fn time_span(&self) -> (f64, f64) {
        let mut lo = f64::INFINITY;
        let mut hi = f64::NEG_INFINITY;
        for c in &self.characters {
            if let (Some(a), Some(b)) = (c.times.first(), c.times.last()) {
                lo = lo.min(*a);
                hi = hi.max(*b);
            }
        }
        if lo > hi { (0.0, 0.0) } else { (lo, hi) }
    }

    /// Each character's motion on the database skeleton at `fps`, over the whole scene span:
    /// the frames played with blended branches ([`crate::synth::assemble`]), moved onto the
    /// edited root path and resampled at uniform times through the time warp (slerp of joint
    /// rotations, lerp of the root). Before its first and after its last time a character
    /// holds its first or last pose.
    pub fn motions(&self, db: &MotionDb, fps: f64) -> Result<Vec<Motion>, SceneError> {
        let (t0, t1) = self.time_span();
        let frames = ((t1 - t0) * fps).floor() as usize + 1;
        self.characters
            .iter()
            .map(|c| {
                let placed = placed_poses(db, c, self.index)?;
                let mut poses = Vec::with_capacity(frames);
                for f in 0..frames {
                    let t = t0 + f as f64 / fps;
                    poses.push(sample_at(&placed, &c.times, t));
                }
                Ok(Motion {
                    skeleton: db.skeleton.clone(),
                    poses,
                    frame_time: 1.0 / fps,
                })
            })
            .collect()
    }
}

/// The track's nodes as global frames, checked against the database and its path and time
/// lengths.
pub fn checked_nodes(
    db: &MotionDb,
    track: &CharacterTrack,
    index: usize,
) -> Result<Vec<usize>, SceneError> {
    let nodes: Vec<usize> = track.nodes.iter().map(|&n| n as usize).collect();
    if nodes.iter().any(|&n| n >= db.total_frames()) {
        return Err(SceneError::Scene {
            index,
            what: format!("character {}: a frame is outside the database", track.name),
        });
    }
    let n = nodes.len();
    if track.root_path.len() != n || track.original_path.len() != n || track.times.len() != n {
        return Err(SceneError::Scene {
            index,
            what: format!(
                "character {}: {n} nodes but {} path and {} time entries",
                track.name,
                track.root_path.len(),
                track.times.len()
            ),
        });
    }
    Ok(nodes)
}

/// The poses of a track's nodes moved from the original placement onto the edited root path.
pub fn placed_poses(
    db: &MotionDb,
    track: &CharacterTrack,
    index: usize,
) -> Result<Vec<Pose>, SceneError> {
    let nodes = checked_nodes(db, track, index)?;
    let n = nodes.len();
    let local = crate::synth::assemble(db, &nodes, db_window(db));
    let local_headings = crate::synth::headings(db, &nodes);
    let offset = db.skeleton.joint(0).map_or(DVec3::ZERO, |j| j.offset);
    let mut out = Vec::with_capacity(n);
    for (k, pose) in local.poses.into_iter().enumerate() {
        // world_from_assembled: the assembled heading frame goes to the edited one.
        let (Some(lh), Some(edit)) = (local_headings.get(k), track.root_path.get(k)) else {
            break;
        };
        let place = edit.compose(&lh.inverse());
        let root = place.transform_point(pose.root_translation + offset) - offset;
        let mut rotations = pose.rotations;
        if let Some(r0) = rotations.first_mut() {
            *r0 = (place.rotation() * *r0).normalize();
        }
        out.push(Pose {
            root_translation: root,
            rotations,
            local_translations: None,
        });
    }
    Ok(out)
}

/// [`sample_at`]`(&placed_poses(db, track, _)?, &track.times, t)` computing only the (at most
/// two) poses it interpolates; `frames` is `synth::headings` of the track's nodes. `None` when
/// a pose is missing (use the full [`placed_poses`] then).
pub fn placed_sample_at(
    db: &MotionDb,
    track: &CharacterTrack,
    nodes: &[usize],
    frames: &[crate::ground::Ground2],
    t: f64,
) -> Option<Pose> {
    let offset = db.skeleton.joint(0).map_or(DVec3::ZERO, |j| j.offset);
    let window = db_window(db);
    let placed = |k: usize| -> Option<Pose> {
        let pose = crate::synth::assembled_pose_at(db, nodes, frames, window, k)?;
        let (lh, edit) = (frames.get(k)?, track.root_path.get(k)?);
        let place = edit.compose(&lh.inverse());
        let root = place.transform_point(pose.root_translation + offset) - offset;
        let mut rotations = pose.rotations;
        if let Some(r0) = rotations.first_mut() {
            *r0 = (place.rotation() * *r0).normalize();
        }
        Some(Pose {
            root_translation: root,
            rotations,
            local_translations: None,
        })
    };
    let times = &track.times;
    let n = nodes.len().min(times.len());
    if n == 0 {
        return None;
    }
    if n < 2 || t <= times[0] {
        return placed(0);
    }
    if t >= times[n - 1] {
        return placed(n - 1);
    }
    let k = times[..n].partition_point(|&x| x <= t).clamp(1, n - 1);
    let (a, b) = (placed(k - 1)?, placed(k)?);
    Some(between(&a, &b, times[k - 1], times[k], t))
}

/// The pose at time `t` between `a` at `ta` and `b` at `tb` (root lerp, joint slerp; `b` when
/// the two times coincide).
fn between(a: &Pose, b: &Pose, ta: f64, tb: f64, t: f64) -> Pose {
    let dt = tb - ta;
    let s = if dt > 1e-12 {
        ((t - ta) / dt).clamp(0.0, 1.0)
    } else {
        1.0
    };
    Pose {
        root_translation: a.root_translation.lerp(b.root_translation, s),
        rotations: a
            .rotations
            .iter()
            .zip(&b.rotations)
            .map(|(x, y): (&DQuat, &DQuat)| x.slerp(*y, s))
            .collect(),
        local_translations: None,
    }
}

fn db_window(db: &MotionDb) -> usize {
    // The motion graph's default blend window (0.2 s).
    ((0.2 * db.fps).round() as usize).max(1)
}

/// The pose at scene time `t` by interpolating between the nodes whose warped times bracket it.
pub fn sample_at(poses: &[Pose], times: &[f64], t: f64) -> Pose {
    let n = poses.len().min(times.len());
    let Some(first) = poses.first() else {
        return Pose {
            root_translation: DVec3::ZERO,
            rotations: Vec::new(),
            local_translations: None,
        };
    };
    if n < 2 || t <= times[0] {
        return first.clone();
    }
    if t >= times[n - 1] {
        return poses[n - 1].clone();
    }
    let k = times[..n].partition_point(|&x| x <= t).clamp(1, n - 1);
    between(&poses[k - 1], &poses[k], times[k - 1], times[k], t)
}
