//! The motion database (thesis §4.2): every BVH trial under `<data>/mocap/`, converted to the
//! canonical skeleton, metres and a common frame rate, retargeted onto one reference skeleton,
//! with the per-frame features the motion graph, the annotator and the interaction pairs need.
//! Cached in a binary file with a format version and a checksum of the inputs.

use crate::ground::Ground2;
use glam::{DQuat, DVec3};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use skeleton::bvh::{BvhOptions, read_bvh};
use skeleton::convention::{CANONICAL_JOINTS, to_canonical, to_metres};
use skeleton::{Joint, Motion, Pose, Skeleton};
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// Bumped whenever the cached layout or the preprocessing changes.
pub const FORMAT_VERSION: u32 = 5;
const MAGIC: &[u8; 8] = b"CHMOTDB\0";
/// Cache file name inside the output directory.
pub const CACHE_FILE: &str = "motion_db.bin";

/// Foot-contact thresholds: joint height above the clip's floor (m) and horizontal speed (m/s).
pub const CONTACT_HEIGHT: f64 = 0.08;
pub const CONTACT_SPEED: f64 = 0.7;

#[derive(Debug, thiserror::Error)]
pub enum DbError {
    #[error("reading '{path}': {err}")]
    Io { path: PathBuf, err: std::io::Error },
    #[error("'{path}': no motion files (*.bvh) under it")]
    NoFiles { path: PathBuf },
    #[error("'{path}': no trial has all 31 canonical joints to serve as the reference skeleton")]
    NoReference { path: PathBuf },
    #[error("cache '{path}': {what}")]
    Cache { path: PathBuf, what: String },
    #[error("writing '{path}': {err}")]
    Write { path: PathBuf, err: std::io::Error },
}

/// Preprocessing options (part of the cache checksum).
#[derive(Clone, Debug, PartialEq)]
pub struct DbOptions {
    /// Database frame rate (frames per second).
    pub fps: f64,
    /// Only trials whose id (path under `mocap/` without `.bvh`) is listed, when `Some`.
    pub only: Option<Vec<String>>,
}

impl Default for DbOptions {
    fn default() -> Self {
        Self {
            fps: 30.0,
            only: None,
        }
    }
}

/// One trial of the database at the database rate on the reference skeleton.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Clip {
    /// Path under `mocap/` without the extension, e.g. `cmu/13_17`, `other/Boxing_Toes`.
    pub trial: String,
    /// The frame rate the file was captured at (header, or CMU's capture-rate table).
    pub source_fps: f64,
    /// Frame rows in the file.
    pub source_frames: usize,
    /// The first source row used (1 where row 0 is an added T-pose).
    pub first_source_frame: usize,
    /// Height of the floor removed from the root (m).
    pub floor: f64,
    pub root_translations: Vec<[f64; 3]>,
    /// `frames × joints` local rotations (x, y, z, w).
    pub rotations: Vec<[f64; 4]>,
    /// `frames × joints` world joint positions (m).
    pub positions: Vec<[f32; 3]>,
    /// `frames × joints` world joint velocities (m/s, central differences).
    pub velocities: Vec<[f32; 3]>,
    /// Left and right foot contact per frame.
    pub contacts: Vec<[bool; 2]>,
    /// Ground heading frame of the root per frame.
    pub heading: Vec<Ground2>,
}

impl Clip {
    pub fn frame_count(&self) -> usize {
        self.root_translations.len()
    }

    /// The database frame of source row `source_frame` (nearest; may be out of range).
    pub fn frame_of_source(&self, source_frame: usize, fps: f64) -> i64 {
        let t = (source_frame as f64 - self.first_source_frame as f64) / self.source_fps;
        (t * fps).round() as i64
    }

    /// The source row shown at database frame `frame`.
    pub fn source_of_frame(&self, frame: usize, fps: f64) -> usize {
        (self.first_source_frame as f64 + frame as f64 / fps * self.source_fps).round() as usize
    }

    pub fn pose(&self, frame: usize, joints: usize) -> Option<Pose> {
        let r = self.root_translations.get(frame)?;
        let rot = self.rotations.get(frame * joints..(frame + 1) * joints)?;
        Some(Pose {
            root_translation: DVec3::from_array(*r),
            rotations: rot.iter().map(|q| DQuat::from_array(*q)).collect(),
            local_translations: None,
        })
    }

    pub fn position(&self, frame: usize, joint: usize, joints: usize) -> DVec3 {
        self.positions
            .get(frame * joints + joint)
            .map_or(DVec3::ZERO, |p| {
                DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64)
            })
    }

    pub fn velocity(&self, frame: usize, joint: usize, joints: usize) -> DVec3 {
        self.velocities
            .get(frame * joints + joint)
            .map_or(DVec3::ZERO, |p| {
                DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64)
            })
    }
}

/// Serializable skeleton (joint names, parents, offsets, end sites).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct SkeletonData {
    pub names: Vec<String>,
    pub parents: Vec<Option<usize>>,
    pub offsets: Vec<[f64; 3]>,
    pub end_sites: Vec<Option<[f64; 3]>>,
}

impl SkeletonData {
    pub fn from_skeleton(s: &Skeleton) -> Self {
        Self {
            names: s.joints().iter().map(|j| j.name.clone()).collect(),
            parents: s.joints().iter().map(|j| j.parent).collect(),
            offsets: s.joints().iter().map(|j| j.offset.to_array()).collect(),
            end_sites: s
                .joints()
                .iter()
                .map(|j| j.end_site.map(|e| e.to_array()))
                .collect(),
        }
    }

    pub fn to_skeleton(&self) -> Result<Skeleton, skeleton::SkeletonError> {
        let joints = self
            .names
            .iter()
            .enumerate()
            .map(|(i, name)| Joint {
                name: name.clone(),
                parent: self.parents.get(i).copied().flatten(),
                offset: self
                    .offsets
                    .get(i)
                    .map_or(DVec3::ZERO, |o| DVec3::from_array(*o)),
                end_site: self
                    .end_sites
                    .get(i)
                    .copied()
                    .flatten()
                    .map(DVec3::from_array),
            })
            .collect();
        Skeleton::new(joints)
    }
}

/// A trial that could not be used, and why.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct Skipped {
    pub trial: String,
    pub reason: String,
}

#[derive(Serialize, Deserialize)]
struct Stored {
    fps: f64,
    reference_trial: String,
    skeleton: SkeletonData,
    clips: Vec<Clip>,
    skipped: Vec<Skipped>,
}

/// The whole database.
#[derive(Clone, Debug)]
pub struct MotionDb {
    pub fps: f64,
    /// The trial whose skeleton every clip was retargeted onto.
    pub reference_trial: String,
    pub skeleton: Skeleton,
    pub clips: Vec<Clip>,
    pub skipped: Vec<Skipped>,
    /// Global index of each clip's first frame (prefix sums of frame counts).
    pub clip_start: Vec<usize>,
    pub checksum: u64,
}

/// Whether [`MotionDb::load_or_build`] read the cache or rebuilt it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CacheStatus {
    Loaded,
    Built,
}

/// Named joints the later stages use (indices into the reference skeleton).
#[derive(Clone, Copy, Debug)]
pub struct KeyJoints {
    pub hips: usize,
    pub head: usize,
    pub neck: usize,
    pub spine: usize,
    pub left_shoulder: usize,
    pub right_shoulder: usize,
    pub left_elbow: usize,
    pub right_elbow: usize,
    pub left_hand: usize,
    pub right_hand: usize,
    pub left_hip: usize,
    pub right_hip: usize,
    pub left_knee: usize,
    pub right_knee: usize,
    pub left_foot: usize,
    pub right_foot: usize,
    pub left_toe: usize,
    pub right_toe: usize,
}

impl KeyJoints {
    /// The canonical skeleton's joints (present in every database skeleton).
    pub fn canonical(skeleton: &Skeleton) -> Option<Self> {
        let f = |n: &str| skeleton.find(n);
        Some(Self {
            hips: f("Hips")?,
            head: f("Head")?,
            neck: f("Neck")?,
            spine: f("Spine1")?,
            left_shoulder: f("LeftArm")?,
            right_shoulder: f("RightArm")?,
            left_elbow: f("LeftForeArm")?,
            right_elbow: f("RightForeArm")?,
            left_hand: f("LeftHand")?,
            right_hand: f("RightHand")?,
            left_hip: f("LeftUpLeg")?,
            right_hip: f("RightUpLeg")?,
            left_knee: f("LeftLeg")?,
            right_knee: f("RightLeg")?,
            left_foot: f("LeftFoot")?,
            right_foot: f("RightFoot")?,
            left_toe: f("LeftToeBase")?,
            right_toe: f("RightToeBase")?,
        })
    }

    /// Joints used by the frame distance (thesis: pose and velocity of the body's point cloud).
    pub fn distance_joints(&self) -> [usize; 17] {
        [
            self.hips,
            self.head,
            self.spine,
            self.left_shoulder,
            self.right_shoulder,
            self.left_elbow,
            self.right_elbow,
            self.left_hand,
            self.right_hand,
            self.left_hip,
            self.right_hip,
            self.left_knee,
            self.right_knee,
            self.left_foot,
            self.right_foot,
            self.left_toe,
            self.right_toe,
        ]
    }
}

/// FNV-1a, 64 bit: the cache's input checksum.
#[derive(Clone, Copy)]
pub struct Fnv64(u64);

impl Default for Fnv64 {
    fn default() -> Self {
        Self(0xcbf2_9ce4_8422_2325)
    }
}

impl Fnv64 {
    pub fn update(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.0 ^= b as u64;
            self.0 = self.0.wrapping_mul(0x0000_0100_0000_01b3);
        }
    }
    pub fn finish(self) -> u64 {
        self.0
    }
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> DbError + '_ {
    move |err| DbError::Io {
        path: path.to_path_buf(),
        err,
    }
}

/// Every `.bvh` under `mocap/` (sorted, as trial ids), excluding `fixtures/`.
pub fn list_trials(data_dir: &Path) -> Result<Vec<(String, PathBuf)>, DbError> {
    let root = data_dir.join("mocap");
    let mut out = Vec::new();
    let mut stack = vec![root.clone()];
    while let Some(dir) = stack.pop() {
        let entries = std::fs::read_dir(&dir).map_err(io(&dir))?;
        for entry in entries {
            let entry = entry.map_err(io(&dir))?;
            let path = entry.path();
            if path.is_dir() {
                if path.file_name().is_some_and(|n| n == "fixtures") {
                    continue;
                }
                stack.push(path);
            } else if path
                .extension()
                .is_some_and(|e| e.eq_ignore_ascii_case("bvh"))
            {
                let rel = path.strip_prefix(&root).unwrap_or(&path).with_extension("");
                let id = rel
                    .components()
                    .map(|c| c.as_os_str().to_string_lossy().into_owned())
                    .collect::<Vec<_>>()
                    .join("/");
                out.push((id, path));
            }
        }
    }
    out.sort();
    if out.is_empty() {
        return Err(DbError::NoFiles { path: root });
    }
    Ok(out)
}

/// CMU's capture rate for `subject_trial` ids like `16_01`, from `capture_framerates.csv`.
fn capture_rates(data_dir: &Path) -> HashMap<String, f64> {
    let path = data_dir.join("mocap/cmu/capture_framerates.csv");
    let Ok(text) = std::fs::read_to_string(&path) else {
        return HashMap::new();
    };
    let mut out = HashMap::new();
    for line in text.lines().skip(1) {
        let fields = split_csv(line);
        let (Some(s), Some(t), Some(fps)) = (fields.first(), fields.get(1), fields.get(3)) else {
            continue;
        };
        let (Ok(s), Ok(t), Ok(fps)) = (s.parse::<u32>(), t.parse::<u32>(), fps.parse::<f64>())
        else {
            continue;
        };
        out.insert(format!("{s:02}_{t:02}"), fps);
    }
    out
}

/// Splits one CSV line, honouring double quotes.
pub fn split_csv(line: &str) -> Vec<String> {
    let mut fields = Vec::new();
    let mut cur = String::new();
    let mut quoted = false;
    for c in line.chars() {
        match c {
            '"' => quoted = !quoted,
            ',' if !quoted => fields.push(std::mem::take(&mut cur)),
            _ => cur.push(c),
        }
    }
    fields.push(cur);
    fields
}

fn stem(trial: &str) -> &str {
    trial.rsplit('/').next().unwrap_or(trial)
}

/// Checksum of the options and every input file's name and bytes.
pub fn input_checksum(
    files: &[(String, PathBuf)],
    data_dir: &Path,
    opts: &DbOptions,
) -> Result<u64, DbError> {
    let mut h = Fnv64::default();
    h.update(&FORMAT_VERSION.to_le_bytes());
    h.update(&opts.fps.to_le_bytes());
    let rates = data_dir.join("mocap/cmu/capture_framerates.csv");
    if let Ok(bytes) = std::fs::read(&rates) {
        h.update(&bytes);
    }
    for (id, path) in files {
        h.update(id.as_bytes());
        h.update(&[0]);
        let bytes = std::fs::read(path).map_err(io(path))?;
        h.update(&(bytes.len() as u64).to_le_bytes());
        h.update(&bytes);
    }
    Ok(h.finish())
}

fn load_canonical(path: &Path, fps_override: Option<f64>) -> Result<(Motion, usize), String> {
    let import = read_bvh(path, &BvhOptions { fps_override }).map_err(|e| e.to_string())?;
    let rows = import.motion.frame_count();
    let canonical = to_canonical(&to_metres(&import.motion)).map_err(|e| e.to_string())?;
    Ok((canonical, rows))
}

fn has_all_canonical(s: &Skeleton) -> bool {
    CANONICAL_JOINTS.iter().all(|n| s.find(n).is_some())
}

/// Arms straight out sideways at shoulder height: the T-pose some converters put in row 0.
fn is_t_pose(skel: &Skeleton, pose: &Pose, key: &KeyJoints) -> bool {
    let p = skeleton::joint_positions(skel, pose);
    let get = |j: usize| p.get(j).copied().unwrap_or(DVec3::ZERO);
    let (lh, rh) = (get(key.left_hand), get(key.right_hand));
    let (ls, rs) = (get(key.left_shoulder), get(key.right_shoulder));
    let span = (lh - rh).length();
    let shoulders = (ls - rs).length();
    (lh.y - ls.y).abs() < 0.1 && (rh.y - rs.y).abs() < 0.1 && span > shoulders + 0.9
}

fn process_trial(
    id: &str,
    path: &Path,
    reference: &Skeleton,
    key: &KeyJoints,
    rates: &HashMap<String, f64>,
    fps: f64,
) -> Result<Clip, String> {
    let fps_override = rates.get(stem(id)).copied();
    let (canonical, rows) = load_canonical(path, fps_override)?;
    let source_fps = canonical.fps();
    let mut motion =
        skeleton::retarget::retarget(&canonical, reference).map_err(|e| e.to_string())?;
    let mut first = 0;
    if motion.poses.len() > 1
        && motion
            .poses
            .first()
            .is_some_and(|p| is_t_pose(reference, p, key))
    {
        motion.poses.remove(0);
        first = 1;
    }
    let motion = skeleton::resample::resample(&motion, fps);
    if motion.poses.len() < 3 {
        return Err(format!("only {} frames at {fps} fps", motion.poses.len()));
    }
    Ok(features(id, &motion, key, source_fps, rows, first, fps))
}

fn features(
    id: &str,
    motion: &Motion,
    key: &KeyJoints,
    source_fps: f64,
    rows: usize,
    first: usize,
    fps: f64,
) -> Clip {
    let skel = &motion.skeleton;
    let j = skel.len();
    let n = motion.poses.len();
    let mut fk = skeleton::ForwardKinematics::default();
    let mut world: Vec<DVec3> = Vec::with_capacity(n * j);
    for pose in &motion.poses {
        fk.compute(skel, pose, skeleton::RigidTransform::IDENTITY);
        world.extend(fk.positions());
    }
    // Floor: a low percentile of toe and foot heights.
    let mut lows: Vec<f64> = (0..n)
        .map(|f| {
            [key.left_toe, key.right_toe, key.left_foot, key.right_foot]
                .iter()
                .map(|&k| world[f * j + k].y)
                .fold(f64::INFINITY, f64::min)
        })
        .collect();
    lows.sort_by(f64::total_cmp);
    let floor = lows.get(n / 50).copied().unwrap_or(0.0);
    for p in &mut world {
        p.y -= floor;
    }
    let mut velocities = Vec::with_capacity(n * j);
    for f in 0..n {
        let (a, b) = (f.saturating_sub(1), (f + 1).min(n - 1));
        let dt = (b - a) as f64 / fps;
        for k in 0..j {
            let v = (world[b * j + k] - world[a * j + k]) / dt;
            velocities.push(v.as_vec3().to_array());
        }
    }
    let contact = |f: usize, foot: usize, toe: usize| {
        let speed = |k: usize| {
            let v = velocities[f * j + k];
            (v[0] * v[0] + v[2] * v[2]).sqrt() as f64
        };
        let low_toe = world[f * j + toe].y < CONTACT_HEIGHT && speed(toe) < CONTACT_SPEED;
        let low_heel = world[f * j + foot].y < CONTACT_HEIGHT + 0.05 && speed(foot) < CONTACT_SPEED;
        low_toe || low_heel
    };
    let contacts = (0..n)
        .map(|f| {
            [
                contact(f, key.left_foot, key.left_toe),
                contact(f, key.right_foot, key.right_toe),
            ]
        })
        .collect();
    let root_translations: Vec<[f64; 3]> = motion
        .poses
        .iter()
        .map(|p| (p.root_translation - DVec3::Y * floor).to_array())
        .collect();
    let heading = motion
        .poses
        .iter()
        .map(|p| {
            let root = skel.joint(0).map_or(DVec3::ZERO, |r| r.offset) + p.root_translation;
            Ground2::from_root(root, p.rotations.first().copied().unwrap_or_default())
        })
        .collect();
    Clip {
        trial: id.to_string(),
        source_fps,
        source_frames: rows,
        first_source_frame: first,
        floor,
        root_translations,
        rotations: motion
            .poses
            .iter()
            .flat_map(|p| p.rotations.iter().map(|q| q.to_array()))
            .collect(),
        positions: world.iter().map(|p| p.as_vec3().to_array()).collect(),
        velocities,
        contacts,
        heading,
    }
}

impl MotionDb {
    /// Loads and preprocesses every trial (no cache).
    pub fn build(data_dir: &Path, opts: &DbOptions) -> Result<MotionDb, DbError> {
        let files = selected(data_dir, opts)?;
        let checksum = input_checksum(&files, data_dir, opts)?;
        Self::build_files(data_dir, &files, opts, checksum)
    }

    /// The reference skeleton: the first trial (in id order, over all trials, whatever
    /// `only` selects) with the full canonical skeleton.
    fn reference(
        data_dir: &Path,
        rates: &HashMap<String, f64>,
    ) -> Result<(String, Skeleton), DbError> {
        for (id, path) in list_trials(data_dir)? {
            if let Ok((m, _)) = load_canonical(&path, rates.get(stem(&id)).copied())
                && has_all_canonical(&m.skeleton)
            {
                return Ok((id, m.skeleton));
            }
        }
        Err(DbError::NoReference {
            path: data_dir.join("mocap"),
        })
    }

    fn build_files(
        data_dir: &Path,
        files: &[(String, PathBuf)],
        opts: &DbOptions,
        checksum: u64,
    ) -> Result<MotionDb, DbError> {
        let rates = capture_rates(data_dir);
        let (reference_trial, reference) = Self::reference(data_dir, &rates)?;
        let Some(key) = KeyJoints::canonical(&reference) else {
            return Err(DbError::NoReference {
                path: data_dir.join("mocap"),
            });
        };
        let results: Vec<Result<Clip, Skipped>> = files
            .par_iter()
            .map(|(id, path)| {
                process_trial(id, path, &reference, &key, &rates, opts.fps).map_err(|reason| {
                    Skipped {
                        trial: id.clone(),
                        reason,
                    }
                })
            })
            .collect();
        let mut clips = Vec::new();
        let mut skipped = Vec::new();
        for r in results {
            match r {
                Ok(c) => clips.push(c),
                Err(s) => skipped.push(s),
            }
        }
        Ok(Self::assemble(
            opts.fps,
            reference_trial,
            reference,
            clips,
            skipped,
            checksum,
        ))
    }

    fn assemble(
        fps: f64,
        reference_trial: String,
        skeleton: Skeleton,
        clips: Vec<Clip>,
        skipped: Vec<Skipped>,
        checksum: u64,
    ) -> MotionDb {
        let mut clip_start = Vec::with_capacity(clips.len());
        let mut total = 0;
        for c in &clips {
            clip_start.push(total);
            total += c.frame_count();
        }
        MotionDb {
            fps,
            reference_trial,
            skeleton,
            clips,
            skipped,
            clip_start,
            checksum,
        }
    }

    /// Reads `<out_dir>/motion_db.bin` when its version and input checksum match, else builds
    /// the database and writes the cache atomically.
    pub fn load_or_build(
        data_dir: &Path,
        out_dir: &Path,
        opts: &DbOptions,
    ) -> Result<(MotionDb, CacheStatus), DbError> {
        let files = selected(data_dir, opts)?;
        let checksum = input_checksum(&files, data_dir, opts)?;
        let cache = out_dir.join(CACHE_FILE);
        if let Ok(bytes) = std::fs::read(&cache)
            && let Ok(db) = Self::decode(&bytes, checksum, &cache)
        {
            return Ok((db, CacheStatus::Loaded));
        }
        let db = Self::build_files(data_dir, &files, opts, checksum)?;
        std::fs::create_dir_all(out_dir).map_err(|err| DbError::Write {
            path: out_dir.to_path_buf(),
            err,
        })?;
        let bytes = db.encode(&cache)?;
        skeleton::atomic::write_atomic(&cache, &bytes)
            .map_err(|err| DbError::Write { path: cache, err })?;
        Ok((db, CacheStatus::Built))
    }

    /// Reads a cache file whatever its checksum (for `stats`/`walk` on a built directory).
    pub fn load_cache(out_dir: &Path) -> Result<MotionDb, DbError> {
        let cache = out_dir.join(CACHE_FILE);
        let bytes = std::fs::read(&cache).map_err(io(&cache))?;
        Self::decode(&bytes, cache_checksum(&bytes).unwrap_or(0), &cache)
    }

    pub fn encode(&self, path: &Path) -> Result<Vec<u8>, DbError> {
        let stored = Stored {
            fps: self.fps,
            reference_trial: self.reference_trial.clone(),
            skeleton: SkeletonData::from_skeleton(&self.skeleton),
            clips: self.clips.clone(),
            skipped: self.skipped.clone(),
        };
        encode_cache(&stored, self.checksum, path)
    }

    fn decode(bytes: &[u8], checksum: u64, path: &Path) -> Result<MotionDb, DbError> {
        let stored: Stored = decode_cache(bytes, checksum, path)?;
        let skeleton = stored.skeleton.to_skeleton().map_err(|e| DbError::Cache {
            path: path.to_path_buf(),
            what: format!("stored skeleton is invalid: {e}"),
        })?;
        let j = skeleton.len();
        for c in &stored.clips {
            let n = c.frame_count();
            if c.rotations.len() != n * j
                || c.positions.len() != n * j
                || c.velocities.len() != n * j
                || c.contacts.len() != n
                || c.heading.len() != n
            {
                return Err(DbError::Cache {
                    path: path.to_path_buf(),
                    what: format!("clip '{}' has inconsistent array lengths", c.trial),
                });
            }
        }
        Ok(Self::assemble(
            stored.fps,
            stored.reference_trial,
            skeleton,
            stored.clips,
            stored.skipped,
            checksum,
        ))
    }

    pub fn joint_count(&self) -> usize {
        self.skeleton.len()
    }

    pub fn total_frames(&self) -> usize {
        self.clips.iter().map(Clip::frame_count).sum()
    }

    pub fn minutes(&self) -> f64 {
        self.total_frames() as f64 / self.fps / 60.0
    }

    pub fn clip_index(&self, trial: &str) -> Option<usize> {
        self.clips.iter().position(|c| c.trial == trial)
    }

    /// Global frame index of (clip, frame).
    pub fn global(&self, clip: usize, frame: usize) -> usize {
        self.clip_start.get(clip).copied().unwrap_or(0) + frame
    }

    /// (clip, frame) of a global frame index.
    pub fn locate(&self, global: usize) -> (usize, usize) {
        let c = self
            .clip_start
            .partition_point(|&s| s <= global)
            .saturating_sub(1);
        (c, global - self.clip_start.get(c).copied().unwrap_or(0))
    }

    pub fn key_joints(&self) -> Option<KeyJoints> {
        KeyJoints::canonical(&self.skeleton)
    }

    /// The whole clip as a [`Motion`] on the reference skeleton.
    pub fn clip_motion(&self, clip: usize) -> Option<Motion> {
        let c = self.clips.get(clip)?;
        let j = self.joint_count();
        let poses = (0..c.frame_count()).filter_map(|f| c.pose(f, j)).collect();
        Some(Motion {
            skeleton: self.skeleton.clone(),
            poses,
            frame_time: 1.0 / self.fps,
        })
    }
}

fn selected(data_dir: &Path, opts: &DbOptions) -> Result<Vec<(String, PathBuf)>, DbError> {
    let mut files = list_trials(data_dir)?;
    if let Some(only) = &opts.only {
        files.retain(|(id, _)| only.iter().any(|o| o == id));
        if files.is_empty() {
            return Err(DbError::NoFiles {
                path: data_dir.join("mocap"),
            });
        }
    }
    Ok(files)
}

/// `MAGIC ‖ version ‖ checksum ‖ postcard(value)`.
pub fn encode_cache<T: Serialize>(
    value: &T,
    checksum: u64,
    path: &Path,
) -> Result<Vec<u8>, DbError> {
    let mut bytes = Vec::new();
    bytes.extend_from_slice(MAGIC);
    bytes.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
    bytes.extend_from_slice(&checksum.to_le_bytes());
    let payload = postcard::to_stdvec(value).map_err(|e| DbError::Cache {
        path: path.to_path_buf(),
        what: format!("encoding failed: {e}"),
    })?;
    bytes.extend_from_slice(&payload);
    Ok(bytes)
}

/// The checksum stored in a cache file's header.
pub fn cache_checksum(bytes: &[u8]) -> Option<u64> {
    let raw = bytes.get(12..20)?;
    Some(u64::from_le_bytes(raw.try_into().ok()?))
}

/// Decodes a cache written by [`encode_cache`], refusing another version or checksum.
pub fn decode_cache<T: for<'de> Deserialize<'de>>(
    bytes: &[u8],
    checksum: u64,
    path: &Path,
) -> Result<T, DbError> {
    let err = |what: String| DbError::Cache {
        path: path.to_path_buf(),
        what,
    };
    if bytes.get(..8) != Some(MAGIC.as_slice()) {
        return Err(err("not a choreo motion cache (bad magic)".into()));
    }
    let version = bytes
        .get(8..12)
        .and_then(|b| b.try_into().ok())
        .map(u32::from_le_bytes);
    if version != Some(FORMAT_VERSION) {
        return Err(err(format!(
            "format version {version:?}, expected {FORMAT_VERSION}"
        )));
    }
    let stored = cache_checksum(bytes);
    if stored != Some(checksum) {
        return Err(err(format!(
            "input checksum {stored:?} differs from {checksum:#x}: inputs changed"
        )));
    }
    postcard::from_bytes(bytes.get(20..).unwrap_or(&[]))
        .map_err(|e| err(format!("decoding payload at byte 20: {e}")))
}
