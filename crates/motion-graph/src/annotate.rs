//! Semi-automatic labelling (thesis §4.2: contacts by thresholds on distance and velocity, then
//! corrected by hand): segment proposals from the motion itself and the CMU description, written
//! as a label file a person edits, and a timeline PNG to check them against.
//!
//! Cues: a strike is a wrist (or foot) speed peak followed by a near-full extension of the arm
//! (leg); a fall is a drop of the hips by a large part of their standing height; walking and
//! running are sustained root speeds; a hit is a jolt of the head relative to the hips while
//! both hands are slow; the rest is idle.

use crate::db::{Clip, DbError, DbOptions, KeyJoints, MotionDb, split_csv};
use crate::labels::{LABEL_FORMAT, LABEL_VERSION, LabelEntry, LabelFile, parse_labels};
use glam::DVec3;
use image::{Rgb, RgbImage};
use std::path::{Path, PathBuf};

/// Per-frame signals of one clip (database rate).
#[derive(Clone, Debug)]
pub struct Signals {
    pub fps: f64,
    pub left_hand_speed: Vec<f64>,
    pub right_hand_speed: Vec<f64>,
    pub left_foot_speed: Vec<f64>,
    pub right_foot_speed: Vec<f64>,
    /// Hand–shoulder distance over the trial's largest.
    pub left_arm_extension: Vec<f64>,
    pub right_arm_extension: Vec<f64>,
    pub left_foot_height: Vec<f64>,
    pub right_foot_height: Vec<f64>,
    pub hips_height: Vec<f64>,
    /// Horizontal root speed, smoothed over 0.5 s.
    pub root_speed: Vec<f64>,
    /// Head speed relative to the hips.
    pub head_jolt: Vec<f64>,
    pub contacts: Vec<[bool; 2]>,
    /// Hand height above the shoulder (m).
    pub left_hand_above_shoulder: Vec<f64>,
    pub right_hand_above_shoulder: Vec<f64>,
}

pub fn signals(clip: &Clip, key: &KeyJoints, joints: usize, fps: f64) -> Signals {
    let n = clip.frame_count();
    let speed = |j: usize| -> Vec<f64> {
        (0..n)
            .map(|f| clip.velocity(f, j, joints).length())
            .collect()
    };
    let ext = |hand: usize, shoulder: usize| -> Vec<f64> {
        let d: Vec<f64> = (0..n)
            .map(|f| (clip.position(f, hand, joints) - clip.position(f, shoulder, joints)).length())
            .collect();
        let max = d.iter().copied().fold(1e-6, f64::max);
        d.iter().map(|x| x / max).collect()
    };
    let height = |j: usize| -> Vec<f64> { (0..n).map(|f| clip.position(f, j, joints).y).collect() };
    let raw_root: Vec<f64> = (0..n)
        .map(|f| {
            let v = clip.velocity(f, key.hips, joints);
            DVec3::new(v.x, 0.0, v.z).length()
        })
        .collect();
    let half = (0.25 * fps) as usize;
    let root_speed = (0..n)
        .map(|f| {
            let (a, b) = (f.saturating_sub(half), (f + half + 1).min(n));
            raw_root[a..b].iter().sum::<f64>() / (b - a).max(1) as f64
        })
        .collect();
    let head_jolt = (0..n)
        .map(|f| (clip.velocity(f, key.head, joints) - clip.velocity(f, key.hips, joints)).length())
        .collect();
    Signals {
        fps,
        left_hand_speed: speed(key.left_hand),
        right_hand_speed: speed(key.right_hand),
        left_foot_speed: speed(key.left_foot),
        right_foot_speed: speed(key.right_foot),
        left_arm_extension: ext(key.left_hand, key.left_shoulder),
        right_arm_extension: ext(key.right_hand, key.right_shoulder),
        left_foot_height: height(key.left_foot),
        right_foot_height: height(key.right_foot),
        hips_height: height(key.hips),
        root_speed,
        head_jolt,
        contacts: clip.contacts.clone(),
        left_hand_above_shoulder: (0..n)
            .map(|f| {
                clip.position(f, key.left_hand, joints).y
                    - clip.position(f, key.left_shoulder, joints).y
            })
            .collect(),
        right_hand_above_shoulder: (0..n)
            .map(|f| {
                clip.position(f, key.right_hand, joints).y
                    - clip.position(f, key.right_shoulder, joints).y
            })
            .collect(),
    }
}

/// A proposed segment in database frames.
#[derive(Clone, Debug, PartialEq)]
pub struct Proposal {
    pub first: usize,
    pub last: usize,
    pub verb: &'static str,
    pub effector: Option<&'static str>,
    pub interaction: Option<usize>,
    /// The partner's part aimed at.
    pub target: Option<&'static str>,
    pub note: String,
}

fn local_peaks(x: &[f64], min: f64, radius: usize) -> Vec<usize> {
    (0..x.len())
        .filter(|&f| {
            x[f] >= min
                && (f.saturating_sub(radius)..(f + radius + 1).min(x.len())).all(|g| x[g] <= x[f])
        })
        .collect()
}

/// Walks from `peak` while the signal keeps falling, at most `limit` frames, each way.
fn valley_bounds(x: &[f64], peak: usize, limit: usize, floor: f64) -> (usize, usize) {
    let mut a = peak;
    while a > 0 && peak - a < limit && x[a - 1] <= x[a] + 1e-9 && x[a] > floor {
        a -= 1;
    }
    let mut b = peak;
    while b + 1 < x.len() && b - peak < limit && x[b + 1] <= x[b] + 1e-9 && x[b] > floor {
        b += 1;
    }
    (a, b)
}

/// The first frame after `from` where the signal is below `floor` (at most `limit` frames on).
fn settle(x: &[f64], from: usize, limit: usize, floor: f64) -> usize {
    let end = (from + limit).min(x.len().saturating_sub(1));
    (from..=end).find(|&f| x[f] < floor).unwrap_or(end)
}

/// What the CMU description says the trial is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TrialKind {
    Boxing,
    Karate,
    KarateBlock,
    KarateKick,
    Sword,
    Locomotion,
    Other,
}

pub fn trial_kind(description: &str) -> TrialKind {
    let d = description.to_ascii_lowercase();
    if d.contains("sword") {
        TrialKind::Sword
    } else if d.contains("gedanbarai") || d.contains("syutouuke") || d.contains("block") {
        TrialKind::KarateBlock
    } else if d.contains("kick") || d.contains("geri") {
        TrialKind::KarateKick
    } else if d.contains("empi")
        || d.contains("heian")
        || d.contains("oiduki")
        || d.contains("kata")
    {
        TrialKind::Karate
    } else if d.contains("box") || d.contains("punch") || d.contains("strike") {
        TrialKind::Boxing
    } else if d.contains("walk") || d.contains("run") || d.contains("jog") {
        TrialKind::Locomotion
    } else {
        TrialKind::Other
    }
}

/// Proposes segments for one clip.
/// `hits`: the description says the actor gets hit (head jolts are then proposed as hits).
pub fn propose(s: &Signals, kind: TrialKind, hits: bool) -> Vec<Proposal> {
    let fps = s.fps;
    let n = s.hips_height.len();
    let sec = |t: f64| (t * fps).round() as usize;
    let mut out: Vec<Proposal> = Vec::new();
    let standing = {
        let mut h = s.hips_height.clone();
        h.sort_by(f64::total_cmp);
        h.get(n * 3 / 4).copied().unwrap_or(1.0)
    };
    let fighting = !matches!(kind, TrialKind::Locomotion | TrialKind::Other);
    // Strikes with the hands.
    if fighting {
        let verb = match kind {
            TrialKind::Sword => "sword-strike",
            TrialKind::KarateBlock => "block",
            _ => "punch",
        };
        let min_speed = if kind == TrialKind::Sword { 1.5 } else { 2.5 };
        for (speed, ext, above, eff) in [
            (
                &s.left_hand_speed,
                &s.left_arm_extension,
                &s.left_hand_above_shoulder,
                "left-hand",
            ),
            (
                &s.right_hand_speed,
                &s.right_arm_extension,
                &s.right_hand_above_shoulder,
                "right-hand",
            ),
        ] {
            for p in local_peaks(speed, min_speed, sec(0.25)) {
                // Extension peak within 0.3 s after the speed peak.
                let (a, b) = (p, (p + sec(0.3)).min(n - 1));
                let Some(k) = (a..=b).max_by(|&x, &y| ext[x].total_cmp(&ext[y])) else {
                    continue;
                };
                if verb == "punch" && ext[k] < 0.85 {
                    continue;
                }
                // A two-handed sword swing counts once, on the right hand.
                if verb == "sword-strike" && eff == "left-hand" && s.right_hand_speed[p] > 1.5 {
                    continue;
                }
                let (first, _) = valley_bounds(speed, p, sec(0.5), 0.6);
                let last = settle(speed, k, sec(0.8), 0.8);
                let eff = if verb == "block" {
                    if eff == "left-hand" {
                        "left-forearm"
                    } else {
                        "right-forearm"
                    }
                } else if verb == "sword-strike" {
                    "sword"
                } else {
                    eff
                };
                out.push(Proposal {
                    first,
                    last: last.max(k),
                    verb,
                    effector: Some(eff),
                    interaction: Some(k),
                    target: Some(if above[k] > -0.05 { "head" } else { "chest" }),
                    note: format!(
                        "auto: {eff} speed peak {:.1} m/s, extension {:.2}",
                        speed[p], ext[k]
                    ),
                });
            }
        }
    }
    // Kicks.
    if fighting {
        for (speed, height, eff) in [
            (&s.left_foot_speed, &s.left_foot_height, "left-foot"),
            (&s.right_foot_speed, &s.right_foot_height, "right-foot"),
        ] {
            for p in local_peaks(speed, 3.0, sec(0.3)) {
                let (a, b) = (p.saturating_sub(sec(0.2)), (p + sec(0.3)).min(n - 1));
                let Some(k) = (a..=b).max_by(|&x, &y| height[x].total_cmp(&height[y])) else {
                    continue;
                };
                if height[k] < 0.45 {
                    continue;
                }
                let (first, _) = valley_bounds(speed, p, sec(0.7), 0.6);
                let last = settle(speed, k, sec(1.0), 0.8);
                out.push(Proposal {
                    first,
                    last: last.max(k),
                    verb: "kick",
                    effector: Some(eff),
                    interaction: Some(k),
                    target: Some(if height[k] > 1.2 { "head" } else { "chest" }),
                    note: format!(
                        "auto: {eff} speed peak {:.1} m/s, height {:.2} m",
                        speed[p], height[k]
                    ),
                });
            }
        }
    }
    // Falls: the hips drop below 55 % of standing height.
    let low = 0.55 * standing;
    let mut f = 0;
    while f < n {
        if s.hips_height[f] < low {
            let start = f;
            let begin = {
                let mut a = start;
                while a > 0 && start - a < sec(1.5) && s.hips_height[a - 1] > s.hips_height[a] {
                    a -= 1;
                }
                a
            };
            while f < n && s.hips_height[f] < low {
                f += 1;
            }
            out.push(Proposal {
                first: begin,
                last: (start + sec(0.3)).min(n - 1).max(begin + 1),
                verb: "fall-down",
                effector: None,
                interaction: None,
                target: None,
                note: format!("auto: hips below {low:.2} m"),
            });
            if f < n {
                out.push(Proposal {
                    first: f.saturating_sub(sec(0.3)),
                    last: (f + sec(0.8)).min(n - 1),
                    verb: "get-up",
                    effector: None,
                    interaction: None,
                    target: None,
                    note: "auto: hips rise again".into(),
                });
            }
        }
        f += 1;
    }
    // Ducks: in boxing, the hips dip by more than 20 cm below the surrounding second and rise.
    if kind == TrialKind::Boxing {
        let neg: Vec<f64> = s.hips_height.iter().map(|h| -h).collect();
        for p in local_peaks(&neg, f64::NEG_INFINITY, sec(0.5)) {
            let (a, b) = (p.saturating_sub(sec(1.0)), (p + sec(1.0)).min(n - 1));
            let around = (a..=b)
                .map(|f| s.hips_height[f])
                .fold(f64::NEG_INFINITY, f64::max);
            let depth = around - s.hips_height[p];
            if depth < 0.2 || s.hips_height[p] < low {
                continue;
            }
            let level = s.hips_height[p] + 0.3 * depth;
            let mut first = p;
            while first > a && s.hips_height[first] < level + 0.4 * depth {
                first -= 1;
            }
            let mut last = p;
            while last < b && s.hips_height[last] < level + 0.4 * depth {
                last += 1;
            }
            out.push(Proposal {
                first,
                last,
                verb: "duck",
                effector: None,
                interaction: Some(p),
                target: Some("head"),
                note: format!("auto: hips dip {depth:.2} m"),
            });
        }
    }
    // Hits taken: head jolts while the hands are slow.
    if hits {
        for p in local_peaks(&s.head_jolt, 1.8, sec(0.4)) {
            if s.left_hand_speed[p] < 2.0 && s.right_hand_speed[p] < 2.0 {
                out.push(Proposal {
                    first: p.saturating_sub(sec(0.2)),
                    last: (p + sec(0.6)).min(n - 1),
                    verb: "get-hit",
                    effector: None,
                    interaction: Some(p),
                    target: Some("head"),
                    note: format!("auto: head jolt {:.1} m/s", s.head_jolt[p]),
                });
            }
        }
    }
    // Locomotion: at least 1 s above 0.8 m/s (walk) or 2.2 m/s (run).
    let mut f = 0;
    while f < n {
        if s.root_speed[f] > 0.8 {
            let a = f;
            let mut peak: f64 = 0.0;
            while f < n && s.root_speed[f] > 0.8 {
                peak = peak.max(s.root_speed[f]);
                f += 1;
            }
            if f - a >= sec(1.0) {
                out.push(Proposal {
                    first: a,
                    last: f - 1,
                    verb: if peak > 2.2 { "run" } else { "walk" },
                    effector: None,
                    interaction: None,
                    target: None,
                    note: format!("auto: root speed up to {peak:.1} m/s"),
                });
            }
        }
        f += 1;
    }
    resolve_overlaps(out)
}

/// Earlier-starting proposals keep their frames; later ones start after them (or go).
fn resolve_overlaps(mut props: Vec<Proposal>) -> Vec<Proposal> {
    let priority = |v: &str| match v {
        "fall-down" | "get-up" => 0,
        "kick" => 1,
        "punch" | "sword-strike" | "block" | "get-hit" | "duck" => 2,
        _ => 3,
    };
    props.sort_by_key(|p| (priority(p.verb), p.first));
    let mut kept: Vec<Proposal> = Vec::new();
    for mut p in props {
        for k in &kept {
            if p.first <= k.last && p.last >= k.first {
                if p.first >= k.first {
                    p.first = k.last + 1;
                } else {
                    p.last = k.first.saturating_sub(1);
                }
            }
        }
        let inside = p.interaction.is_none_or(|i| i >= p.first && i <= p.last);
        if p.first < p.last && inside && p.last - p.first >= 4 {
            kept.push(p);
        }
    }
    kept.sort_by_key(|p| p.first);
    kept
}

/// The CMU description of a trial (`MANIFEST.csv`), or the file name.
pub fn description(data_dir: &Path, trial: &str) -> String {
    let stem = trial.rsplit('/').next().unwrap_or(trial);
    let manifest = data_dir.join("mocap/cmu/MANIFEST.csv");
    if let Ok(text) = std::fs::read_to_string(manifest) {
        for line in text.lines().skip(1) {
            let f = split_csv(line);
            if f.first().is_some_and(|t| t == stem)
                && let Some(d) = f.get(8)
            {
                return d.clone();
            }
        }
    }
    let index = data_dir.join("labels/cmu_index_hahne2008.csv");
    if let Ok(text) = std::fs::read_to_string(index) {
        for line in text.lines().skip(1) {
            let f = split_csv(line);
            if f.first().is_some_and(|t| t == stem)
                && let Some(d) = f.get(1)
            {
                return d.clone();
            }
        }
    }
    if stem.to_ascii_lowercase().contains("boxing") {
        return "boxing: punches, getting hit, going down".into();
    }
    stem.to_string()
}

#[derive(Debug, thiserror::Error)]
pub enum AnnotateError {
    #[error(transparent)]
    Db(#[from] DbError),
    #[error("trial '{0}' is not in the data directory (or could not be read)")]
    NoTrial(String),
    #[error("writing '{path}': {what}")]
    Write { path: PathBuf, what: String },
    #[error(transparent)]
    Labels(#[from] crate::labels::LabelError),
}

pub struct AnnotateReport {
    pub proposals: usize,
    pub json: PathBuf,
    pub png: PathBuf,
}

/// Proposal label file entries (source frames) for a clip.
pub fn proposal_entries(clip: &Clip, props: &[Proposal], fps: f64) -> Vec<LabelEntry> {
    let stem = clip
        .trial
        .rsplit('/')
        .next()
        .unwrap_or(&clip.trial)
        .to_string();
    props
        .iter()
        .enumerate()
        .map(|(k, p)| LabelEntry {
            name: format!("{stem}-{}-{k:02}", p.verb),
            trial: clip.trial.clone(),
            first: clip.source_of_frame(p.first, fps),
            last: clip.source_of_frame(p.last, fps),
            verb: p.verb.to_string(),
            adverbs: vec![],
            phrases: vec![],
            role: format!("{:?}", crate::labels::Role::of_verb(p.verb)).to_ascii_lowercase(),
            interaction: p.interaction.map(|i| clip.source_of_frame(i, fps)),
            effector: p.effector.map(str::to_string),
            target: p.target.map(str::to_string),
            note: p.note.clone(),
        })
        .collect()
}

/// Loads one trial, proposes segments, writes `<stem>.proposal.json` and `<stem>.timeline.png`
/// into `out_dir` (with the entries of `labels` for this trial drawn under the proposals).
pub fn annotate_trial(
    data_dir: &Path,
    trial: &str,
    labels: Option<&Path>,
    out_dir: &Path,
) -> Result<AnnotateReport, AnnotateError> {
    let db = MotionDb::build(
        data_dir,
        &DbOptions {
            only: Some(vec![trial.to_string()]),
            ..Default::default()
        },
    )?;
    let clip = db
        .clips
        .first()
        .ok_or_else(|| AnnotateError::NoTrial(trial.to_string()))?;
    let key = db
        .key_joints()
        .ok_or_else(|| AnnotateError::NoTrial(trial.to_string()))?;
    let sig = signals(clip, &key, db.joint_count(), db.fps);
    let desc = description(data_dir, trial);
    let props = propose(&sig, trial_kind(&desc), desc.contains("hit"));
    let file = LabelFile {
        format: LABEL_FORMAT.into(),
        version: LABEL_VERSION,
        description: format!(
            "proposals for {trial} ({desc}); edit, then merge into the label file"
        ),
        clips: proposal_entries(clip, &props, db.fps),
    };
    let stem = trial.replace('/', "_");
    let json = out_dir.join(format!("{stem}.proposal.json"));
    let text = serde_json::to_string_pretty(&file).map_err(|e| AnnotateError::Write {
        path: json.clone(),
        what: e.to_string(),
    })?;
    skeleton::atomic::write_atomic(&json, text.as_bytes()).map_err(|e| AnnotateError::Write {
        path: json.clone(),
        what: e.to_string(),
    })?;
    let mut shipped = Vec::new();
    if let Some(path) = labels {
        let text = std::fs::read_to_string(path).map_err(|err| crate::labels::LabelError::Io {
            path: path.to_path_buf(),
            err,
        })?;
        let lf = parse_labels(&text, path)?;
        for e in lf.clips.iter().filter(|e| e.trial == trial) {
            let to = |s: usize| clip.frame_of_source(s, db.fps).max(0) as usize;
            shipped.push(Proposal {
                first: to(e.first),
                last: to(e.last),
                verb: crate::labels::VERBS
                    .iter()
                    .copied()
                    .find(|v| *v == e.verb)
                    .unwrap_or("idle"),
                effector: None,
                interaction: e.interaction.map(to),
                target: None,
                note: String::new(),
            });
        }
    }
    let png = out_dir.join(format!("{stem}.timeline.png"));
    let mut img = timeline(&sig, &props, &shipped);
    draw_figures(&mut img, &db, clip);
    skeleton::atomic::write_png_atomic(&png, &img).map_err(|what| AnnotateError::Write {
        path: png.clone(),
        what,
    })?;
    Ok(AnnotateReport {
        proposals: props.len(),
        json,
        png,
    })
}

/// Colour of a verb on the timeline.
pub fn verb_colour(verb: &str) -> Rgb<u8> {
    Rgb(match verb {
        "punch" => [220, 40, 40],
        "kick" => [150, 40, 200],
        "block" => [40, 90, 230],
        "get-hit" => [240, 150, 0],
        "fall-down" => [0, 0, 0],
        "get-up" => [110, 110, 110],
        "sword-strike" => [200, 0, 120],
        "walk" => [40, 170, 60],
        "run" => [0, 110, 40],
        "guard" => [0, 170, 170],
        "dodge" | "duck" => [230, 220, 0],
        _ => [200, 200, 200],
    })
}

/// Timeline: 2 px per frame. Rows top to bottom: hand speeds (left red, right orange, 0–8 m/s)
/// with arm extension dots, foot speeds (left blue, right cyan) and foot heights, hips height
/// (green) and root speed (grey), contacts (left, right), proposed segments, shipped labels.
/// Interaction frames are black ticks. Thin grid lines every second, thick every 10 s.
pub fn timeline(s: &Signals, props: &[Proposal], shipped: &[Proposal]) -> RgbImage {
    let n = s.hips_height.len();
    let px = 2u32;
    let w = (n as u32 * px).max(1);
    let (plot_h, bar_h) = (120u32, 18u32);
    let h = plot_h * 3 + bar_h * 2 + bar_h * 2 + 10;
    let mut img = RgbImage::from_pixel(w, h, Rgb([255, 255, 255]));
    let fps = s.fps.max(1.0);
    for f in 0..n {
        let t = f as f64 / fps;
        let whole = (t - t.round()).abs() < 0.5 / fps;
        if whole {
            let x = f as u32 * px;
            let thick = (t.round() as i64) % 10 == 0;
            let c = if thick {
                Rgb([150, 150, 150])
            } else {
                Rgb([225, 225, 225])
            };
            for y in 0..h {
                img.put_pixel(x, y, c);
            }
        }
    }
    let mut plot = |row: u32, values: &[f64], max: f64, colour: Rgb<u8>| {
        let top = row * plot_h;
        let mut prev: Option<u32> = None;
        for (f, &v) in values.iter().enumerate() {
            let frac = (v / max).clamp(0.0, 1.0);
            let y = top + plot_h - 1 - (frac * (plot_h - 2) as f64) as u32;
            for dx in 0..px {
                let x = f as u32 * px + dx;
                if x < w {
                    let (a, b) = match prev {
                        Some(p) => (p.min(y), p.max(y)),
                        None => (y, y),
                    };
                    for yy in a..=b {
                        img.put_pixel(x, yy, colour);
                    }
                }
            }
            prev = Some(y);
        }
    };
    plot(0, &s.left_hand_speed, 8.0, Rgb([220, 30, 30]));
    plot(0, &s.right_hand_speed, 8.0, Rgb([255, 150, 0]));
    let ext_l: Vec<f64> = s.left_arm_extension.iter().map(|e| e * 8.0).collect();
    let ext_r: Vec<f64> = s.right_arm_extension.iter().map(|e| e * 8.0).collect();
    plot(0, &ext_l, 8.0, Rgb([255, 190, 190]));
    plot(0, &ext_r, 8.0, Rgb([255, 225, 170]));
    plot(1, &s.left_foot_speed, 8.0, Rgb([30, 60, 220]));
    plot(1, &s.right_foot_speed, 8.0, Rgb([0, 190, 220]));
    plot(1, &s.left_foot_height, 1.6, Rgb([150, 160, 240]));
    plot(1, &s.right_foot_height, 1.6, Rgb([150, 225, 240]));
    plot(2, &s.hips_height, 1.2, Rgb([30, 160, 30]));
    plot(2, &s.root_speed, 4.0, Rgb([110, 110, 110]));
    plot(2, &s.head_jolt, 4.0, Rgb([240, 150, 0]));
    let bars_top = plot_h * 3 + 4;
    for (k, side) in [0usize, 1].iter().enumerate() {
        let y0 = bars_top + k as u32 * (bar_h / 2);
        for (f, c) in s.contacts.iter().enumerate() {
            if c[*side] {
                for dx in 0..px {
                    for y in y0..y0 + bar_h / 2 - 2 {
                        img.put_pixel(f as u32 * px + dx, y, Rgb([60, 60, 60]));
                    }
                }
            }
        }
    }
    for (row, segs) in [props, shipped].iter().enumerate() {
        let y0 = bars_top + bar_h + 4 + row as u32 * (bar_h + 4);
        for p in segs.iter() {
            let c = verb_colour(p.verb);
            for f in p.first..=p.last.min(n.saturating_sub(1)) {
                for dx in 0..px {
                    let x = f as u32 * px + dx;
                    let edge = f == p.first && dx == 0;
                    for y in y0..y0 + bar_h {
                        img.put_pixel(x, y, if edge { Rgb([0, 0, 0]) } else { c });
                    }
                }
            }
            if let Some(i) = p.interaction
                && i < n
            {
                for y in y0.saturating_sub(3)..y0 + bar_h + 3 {
                    if y < h {
                        img.put_pixel(i as u32 * px, y, Rgb([0, 0, 0]));
                    }
                }
            }
        }
    }
    img
}

/// Height of the stick-figure band under the timeline (px).
pub const FIGURE_BAND: u32 = 90;

/// Side-view stick figures (character's heading frame: forward to the right, up is up) every
/// second, in a band appended below the timeline; the left limbs are drawn red, the right blue.
pub fn draw_figures(img: &mut RgbImage, db: &MotionDb, clip: &Clip) {
    let (w, h0) = img.dimensions();
    let mut out = RgbImage::from_pixel(w, h0 + FIGURE_BAND, Rgb([255, 255, 255]));
    image::imageops::replace(&mut out, img, 0, 0);
    let j = db.joint_count();
    let step = db.fps.round().max(1.0) as usize;
    let scale = (FIGURE_BAND as f64 - 10.0) / 2.0;
    let base = (h0 + FIGURE_BAND - 4) as f64;
    let side = |name: &str| {
        if name.starts_with('L') {
            Rgb([210, 40, 40])
        } else if name.starts_with('R') {
            Rgb([40, 60, 210])
        } else {
            Rgb([30, 30, 30])
        }
    };
    for f in (0..clip.frame_count()).step_by(step) {
        let inv = clip.heading[f].inverse();
        let cx = (f * 2) as f64;
        let p = |k: usize| {
            let q = inv.transform_point(clip.position(f, k, j));
            (cx + q.z * scale, base - q.y * scale)
        };
        for (k, joint) in db.skeleton.joints().iter().enumerate() {
            let Some(parent) = joint.parent else { continue };
            let (a, b) = (p(parent), p(k));
            let c = side(&joint.name);
            let n = ((b.0 - a.0).abs().max((b.1 - a.1).abs()).ceil() as usize).max(1);
            for t in 0..=n {
                let u = t as f64 / n as f64;
                let (x, y) = (a.0 + (b.0 - a.0) * u, a.1 + (b.1 - a.1) * u);
                if x >= 0.0 && y >= 0.0 && (x as u32) < w && (y as u32) < h0 + FIGURE_BAND {
                    out.put_pixel(x as u32, y as u32, c);
                }
            }
        }
    }
    *img = out;
}

#[cfg(test)]
mod tests {
    use super::*;

    fn flat(n: usize) -> Signals {
        Signals {
            fps: 30.0,
            left_hand_speed: vec![0.2; n],
            right_hand_speed: vec![0.2; n],
            left_foot_speed: vec![0.1; n],
            right_foot_speed: vec![0.1; n],
            left_arm_extension: vec![0.6; n],
            right_arm_extension: vec![0.6; n],
            left_foot_height: vec![0.1; n],
            right_foot_height: vec![0.1; n],
            hips_height: vec![1.0; n],
            root_speed: vec![0.0; n],
            head_jolt: vec![0.1; n],
            contacts: vec![[true, true]; n],
            left_hand_above_shoulder: vec![-0.3; n],
            right_hand_above_shoulder: vec![-0.3; n],
        }
    }

    #[test]
    fn a_fast_extended_right_hand_is_a_punch_at_full_extension() {
        let mut s = flat(90);
        for f in 40..50 {
            let d = (f as f64 - 45.0).abs();
            s.right_hand_speed[f] = 5.0 - 0.8 * d;
            s.right_arm_extension[f] = 0.6 + 0.04 * (f - 40) as f64;
        }
        s.right_arm_extension[50] = 1.0;
        let p = propose(&s, TrialKind::Boxing, false);
        assert_eq!(p.len(), 1);
        assert_eq!(p[0].verb, "punch");
        assert_eq!(p[0].effector, Some("right-hand"));
        assert_eq!(p[0].interaction, Some(50));
        // Bent arm: not a punch.
        s.right_arm_extension[50] = 0.7;
        for f in 40..50 {
            s.right_arm_extension[f] = 0.6;
        }
        assert!(propose(&s, TrialKind::Boxing, false).is_empty());
    }

    #[test]
    fn a_hips_drop_is_a_fall_and_rise_a_get_up() {
        let mut s = flat(150);
        for f in 50..100 {
            s.hips_height[f] = 0.3;
        }
        for f in 40..50 {
            s.hips_height[f] = 1.0 - 0.07 * (f - 40) as f64;
        }
        let p = propose(&s, TrialKind::Boxing, false);
        let verbs: Vec<_> = p.iter().map(|p| p.verb).collect();
        assert_eq!(verbs, ["fall-down", "get-up"]);
        assert!(p[0].first <= 41 && p[0].last >= 50);
    }

    #[test]
    fn trial_kinds_follow_the_cmu_descriptions() {
        assert_eq!(trial_kind("Gedanbarai"), TrialKind::KarateBlock);
        assert_eq!(trial_kind("Mawashigeri"), TrialKind::KarateKick);
        assert_eq!(trial_kind("swordplay"), TrialKind::Sword);
        assert_eq!(trial_kind("boxing"), TrialKind::Boxing);
        assert_eq!(trial_kind("walk stealthily"), TrialKind::Locomotion);
        assert_eq!(trial_kind("Empi"), TrialKind::Karate);
    }
}
