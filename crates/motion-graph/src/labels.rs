//! Clip labels (thesis §4.2, Table 4.2): segments of trials with a verb, adverbs, phrases, a
//! role and, for strikes, blocks and hits, the interaction frame. The file format is documented
//! in `assets/labels/README.md`; everything not labelled is idle filler.

use crate::db::MotionDb;
use serde::{Deserialize, Serialize};
use std::collections::HashSet;
use std::path::{Path, PathBuf};

/// Verbs of the vocabulary.
pub const VERBS: &[&str] = &[
    "walk",
    "run",
    "idle",
    "turn",
    "punch",
    "kick",
    "block",
    "dodge",
    "duck",
    "get-hit",
    "fall-down",
    "get-up",
    "sword-strike",
    "guard",
    "jump",
    "dance",
    "climb",
];

/// Adverbs of the vocabulary.
pub const ADVERBS: &[&str] = &[
    "hard",
    "gently",
    "fast",
    "slowly",
    "left",
    "right",
    "forward",
    "backward",
    "sideways",
    "stealthily",
    "high",
    "low",
];

/// Phrases of the vocabulary.
pub const PHRASES: &[&str] = &[
    "on-the-face",
    "on-the-body",
    "on-the-head",
    "to-the-body",
    "to-the-head",
    "to-the-legs",
    "from-the-front",
    "in-place",
    "with-jab",
    "with-hook",
    "with-uppercut",
    "front-kick",
    "side-kick",
    "roundhouse-kick",
    "knife-hand",
    "down-block",
    "rising-block",
    "kata",
];

/// Body parts an effector or a target may name.
pub const BODY_PARTS: &[&str] = &[
    "left-hand",
    "right-hand",
    "left-foot",
    "right-foot",
    "head",
    "chest",
    "belly",
    "left-forearm",
    "right-forearm",
    "sword",
];

/// Verbs that need an interaction frame.
pub const INTERACTION_VERBS: &[&str] = &[
    "punch",
    "kick",
    "block",
    "dodge",
    "duck",
    "get-hit",
    "sword-strike",
];

/// Who a clip is for.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Role {
    Active,
    Responsive,
    Single,
    Idle,
}

impl Role {
    pub fn parse(s: &str) -> Option<Role> {
        match s {
            "active" => Some(Role::Active),
            "responsive" => Some(Role::Responsive),
            "single" => Some(Role::Single),
            "idle" => Some(Role::Idle),
            _ => None,
        }
    }

    /// The role a verb must have.
    pub fn of_verb(verb: &str) -> Role {
        match verb {
            "punch" | "kick" | "sword-strike" => Role::Active,
            "block" | "dodge" | "duck" | "get-hit" | "fall-down" => Role::Responsive,
            "idle" => Role::Idle,
            _ => Role::Single,
        }
    }
}

/// One entry of the label file as written.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LabelEntry {
    pub name: String,
    /// Trial id: path under `mocap/` without `.bvh`.
    pub trial: String,
    /// First and last source frame (file rows, 0-based, at the file's own rate), inclusive.
    pub first: usize,
    pub last: usize,
    pub verb: String,
    #[serde(default)]
    pub adverbs: Vec<String>,
    #[serde(default)]
    pub phrases: Vec<String>,
    pub role: String,
    /// Source frame of the contact or near miss (strikes, blocks, hits, dodges).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub interaction: Option<usize>,
    /// The striking or blocking part (`right-hand`, `left-foot`, …).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub effector: Option<String>,
    /// The part of the partner aimed at or hit (`head`, `chest`, …).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub target: Option<String>,
    #[serde(default, skip_serializing_if = "String::is_empty")]
    pub note: String,
}

/// The label file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LabelFile {
    pub format: String,
    pub version: u32,
    #[serde(default)]
    pub description: String,
    pub clips: Vec<LabelEntry>,
}

pub const LABEL_FORMAT: &str = "choreo-labels";
pub const LABEL_VERSION: u32 = 1;

#[derive(Debug, thiserror::Error)]
pub enum LabelError {
    #[error("reading '{path}': {err}")]
    Io { path: PathBuf, err: std::io::Error },
    #[error("'{path}' line {line} column {column}: {message}")]
    Json {
        path: PathBuf,
        line: usize,
        column: usize,
        message: String,
    },
    #[error("'{path}': {} problem(s):\n  {}", problems.len(), problems.join("\n  "))]
    Invalid {
        path: PathBuf,
        problems: Vec<String>,
    },
}

/// A validated segment in database frames.
#[derive(Clone, Debug, PartialEq)]
pub struct Segment {
    pub name: String,
    pub clip: usize,
    /// First and last database frame, inclusive.
    pub first: usize,
    pub last: usize,
    pub verb: String,
    pub adverbs: Vec<String>,
    pub phrases: Vec<String>,
    pub role: Role,
    pub interaction: Option<usize>,
    pub effector: Option<String>,
    pub target: Option<String>,
}

impl Segment {
    /// Event clips are every labelled segment that is not idle filler.
    pub fn is_event(&self) -> bool {
        self.role != Role::Idle
    }

    pub fn frames(&self) -> usize {
        self.last + 1 - self.first
    }
}

/// Parses a label file (syntax only; see [`validate`]).
pub fn parse_labels(text: &str, path: &Path) -> Result<LabelFile, LabelError> {
    serde_json::from_str(text).map_err(|e| LabelError::Json {
        path: path.to_path_buf(),
        line: e.line(),
        column: e.column(),
        message: e.to_string(),
    })
}

fn entry_name(i: usize, e: &LabelEntry) -> String {
    format!("clips[{i}] \"{}\"", e.name)
}

/// Checks every entry against the vocabulary and, when `db` is given, against the trials;
/// returns the segments in database frames or every problem found, each naming its entry.
pub fn validate(
    file: &LabelFile,
    db: Option<&MotionDb>,
    path: &Path,
) -> Result<Vec<Segment>, LabelError> {
    let mut problems = Vec::new();
    if file.format != LABEL_FORMAT {
        problems.push(format!(
            "format: \"{}\", expected \"{LABEL_FORMAT}\"",
            file.format
        ));
    }
    if file.version != LABEL_VERSION {
        problems.push(format!(
            "version: {}, expected {LABEL_VERSION}",
            file.version
        ));
    }
    let mut names = HashSet::new();
    let mut segments = Vec::new();
    for (i, e) in file.clips.iter().enumerate() {
        let at = entry_name(i, e);
        let before = problems.len();
        if e.name.trim().is_empty() {
            problems.push(format!("{at}: name is empty"));
        } else if !names.insert(e.name.as_str()) {
            problems.push(format!("{at}: name is used by an earlier entry"));
        }
        if !VERBS.contains(&e.verb.as_str()) {
            problems.push(format!(
                "{at}: verb \"{}\" is not in the vocabulary ({})",
                e.verb,
                VERBS.join(", ")
            ));
        }
        for a in &e.adverbs {
            if !ADVERBS.contains(&a.as_str()) {
                problems.push(format!("{at}: adverb \"{a}\" is not in the vocabulary"));
            }
        }
        for p in &e.phrases {
            if !PHRASES.contains(&p.as_str()) {
                problems.push(format!("{at}: phrase \"{p}\" is not in the vocabulary"));
            }
        }
        let role = Role::parse(&e.role);
        match role {
            None => problems.push(format!(
                "{at}: role \"{}\", expected active, responsive, single or idle",
                e.role
            )),
            Some(r) if VERBS.contains(&e.verb.as_str()) && r != Role::of_verb(&e.verb) => problems
                .push(format!(
                    "{at}: role \"{}\" does not fit verb \"{}\" (expected {:?})",
                    e.role,
                    e.verb,
                    Role::of_verb(&e.verb)
                )),
            _ => {}
        }
        if e.first >= e.last {
            problems.push(format!(
                "{at}: first frame {} must be before last frame {}",
                e.first, e.last
            ));
        }
        let needs = INTERACTION_VERBS.contains(&e.verb.as_str());
        match (needs, e.interaction) {
            (true, None) => problems.push(format!(
                "{at}: verb \"{}\" needs an interaction frame",
                e.verb
            )),
            (_, Some(k)) if k < e.first || k > e.last => problems.push(format!(
                "{at}: interaction frame {k} is outside [{}, {}]",
                e.first, e.last
            )),
            _ => {}
        }
        for (field, part) in [("effector", &e.effector), ("target", &e.target)] {
            if let Some(p) = part
                && !BODY_PARTS.contains(&p.as_str())
            {
                problems.push(format!("{at}: {field} \"{p}\" is not a known body part"));
            }
        }
        if needs && e.effector.is_none() && Role::of_verb(&e.verb) == Role::Active {
            problems.push(format!("{at}: an active strike needs an effector"));
        }
        let mut clip = None;
        if let Some(db) = db {
            match db.clip_index(&e.trial) {
                None => problems.push(format!(
                    "{at}: trial \"{}\" is not in the database",
                    e.trial
                )),
                Some(c) => {
                    let rows = db.clips[c].source_frames;
                    if e.last >= rows {
                        problems.push(format!(
                            "{at}: last frame {} is past the trial's {rows} frames",
                            e.last
                        ));
                    }
                    if e.first < db.clips[c].first_source_frame {
                        problems.push(format!(
                            "{at}: first frame {} is the trial's T-pose row",
                            e.first
                        ));
                    }
                    clip = Some(c);
                }
            }
        }
        if problems.len() == before
            && let Some(role) = role
        {
            // First frames round up and last frames down, so entries that do not overlap
            // at the source rate do not overlap in database frames either.
            let (c, first, last, interaction) = match (db, clip) {
                (Some(db), Some(c)) => {
                    let cl = &db.clips[c];
                    let n = cl.frame_count() as f64;
                    let t = |s: usize| {
                        (s as f64 - cl.first_source_frame as f64) / cl.source_fps * db.fps
                    };
                    let first = t(e.first).ceil().clamp(0.0, n - 1.0) as usize;
                    let last = t(e.last).floor().clamp(0.0, n - 1.0) as usize;
                    let k = e
                        .interaction
                        .map(|k| (t(k).round().max(0.0) as usize).clamp(first, last.max(first)));
                    (c, first, last, k)
                }
                _ => (usize::MAX, e.first, e.last, e.interaction),
            };
            if first >= last {
                problems.push(format!(
                    "{at}: shorter than one database frame at this frame rate"
                ));
                continue;
            }
            segments.push(Segment {
                name: e.name.clone(),
                clip: c,
                first,
                last,
                verb: e.verb.clone(),
                adverbs: e.adverbs.clone(),
                phrases: e.phrases.clone(),
                role,
                interaction,
                effector: e.effector.clone(),
                target: e.target.clone(),
            });
        }
    }
    // Entries of one trial must not overlap (at the source rate).
    let mut sorted: Vec<&LabelEntry> = file.clips.iter().collect();
    sorted.sort_by(|a, b| (&a.trial, a.first).cmp(&(&b.trial, b.first)));
    for w in sorted.windows(2) {
        if let [a, b] = w
            && a.trial == b.trial
            && b.first <= a.last
        {
            problems.push(format!(
                "entries \"{}\" and \"{}\" overlap in trial {} (frames {}..{} and {}..{})",
                a.name, b.name, a.trial, a.first, a.last, b.first, b.last
            ));
        }
    }
    if problems.is_empty() {
        Ok(segments)
    } else {
        Err(LabelError::Invalid {
            path: path.to_path_buf(),
            problems,
        })
    }
}

/// Reads, parses and validates a label file against `db`.
pub fn load_labels(path: &Path, db: &MotionDb) -> Result<Vec<Segment>, LabelError> {
    let text = std::fs::read_to_string(path).map_err(|err| LabelError::Io {
        path: path.to_path_buf(),
        err,
    })?;
    let file = parse_labels(&text, path)?;
    validate(&file, Some(db), path)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn entry(name: &str, verb: &str, role: &str) -> LabelEntry {
        LabelEntry {
            name: name.into(),
            trial: "cmu/13_17".into(),
            first: 10,
            last: 100,
            verb: verb.into(),
            adverbs: vec![],
            phrases: vec![],
            role: role.into(),
            interaction: None,
            effector: None,
            target: None,
            note: String::new(),
        }
    }

    fn file(clips: Vec<LabelEntry>) -> LabelFile {
        LabelFile {
            format: LABEL_FORMAT.into(),
            version: 1,
            description: String::new(),
            clips,
        }
    }

    fn problems(f: &LabelFile) -> Vec<String> {
        match validate(f, None, Path::new("x.json")) {
            Err(LabelError::Invalid { problems, .. }) => problems,
            other => panic!("expected problems, got {other:?}"),
        }
    }

    #[test]
    fn valid_entries_pass() {
        let mut p = entry("p1", "punch", "active");
        p.interaction = Some(50);
        p.effector = Some("right-hand".into());
        p.adverbs = vec!["hard".into()];
        p.phrases = vec!["on-the-face".into()];
        let mut w = entry("w1", "walk", "single");
        w.first = 200;
        w.last = 300;
        let segs = validate(&file(vec![p, w]), None, Path::new("x.json")).unwrap();
        assert_eq!(segs.len(), 2);
        assert!(segs.iter().all(Segment::is_event));
    }

    #[test]
    fn errors_name_the_entry() {
        let mut bad_verb = entry("slap-1", "slap", "active");
        bad_verb.first = 500;
        bad_verb.last = 600;
        let p = entry("punch-1", "punch", "responsive");
        let mut dup = entry("punch-1", "walk", "single");
        dup.first = 700;
        dup.last = 650;
        let probs = problems(&file(vec![bad_verb, p, dup]));
        assert!(
            probs
                .iter()
                .any(|s| s.contains("clips[0] \"slap-1\"") && s.contains("verb \"slap\""))
        );
        assert!(
            probs
                .iter()
                .any(|s| s.contains("clips[1] \"punch-1\"") && s.contains("does not fit verb"))
        );
        assert!(probs.iter().any(
            |s| s.contains("clips[1] \"punch-1\"") && s.contains("needs an interaction frame")
        ));
        assert!(
            probs
                .iter()
                .any(|s| s.contains("clips[2] \"punch-1\"") && s.contains("earlier entry"))
        );
        assert!(
            probs
                .iter()
                .any(|s| s.contains("clips[2]") && s.contains("must be before"))
        );
    }

    #[test]
    fn interaction_outside_and_overlap_are_reported() {
        let mut k = entry("kick-1", "kick", "active");
        k.interaction = Some(5);
        k.effector = Some("left-foot".into());
        let probs = problems(&file(vec![k]));
        assert!(
            probs
                .iter()
                .any(|s| s.contains("\"kick-1\"") && s.contains("outside [10, 100]"))
        );
        let a = entry("a", "walk", "single");
        let mut b = entry("b", "run", "single");
        b.first = 90;
        b.last = 150;
        let probs = problems(&file(vec![a, b]));
        assert!(probs.iter().any(|s| s.contains("\"a\" and \"b\" overlap")));
    }

    #[test]
    fn json_errors_give_line_and_column() {
        let text = "{\n  \"format\": \"choreo-labels\",\n  \"version\": 1,\n  \"clips\": [ { \"name\": 3 } ]\n}";
        match parse_labels(text, Path::new("l.json")) {
            Err(LabelError::Json { line, .. }) => assert_eq!(line, 4),
            other => panic!("{other:?}"),
        }
    }
}
