//! Candidate scene generation from a motion cascade (thesis Algorithm 2): cycles in the order
//! of §4.3.4, each sampled many times for the free elements (event clips or pairs,
//! connecting paths, pseudo idle stretches) keeping the best ξ (Eq. 4.3); the rest picked
//! at random among connected candidates; characters placed through their interactions;
//! remaining mismatches removed by Laplacian editing and time warping (§4.3.6).
//!
//! Each scene has its own `ChaCha8Rng` seeded with `seed + index`, so a run is reproducible
//! whatever the number of threads.

use crate::cascade::{CascadeError, MotionCascade, NodeCandidate, clip_for, prune_around};
use crate::cycles::{Cycle, Step, W_ANGLE, W_TIME, cycle_rank, ordered_cycles};
use crate::db::MotionDb;
use crate::editing::{EditError, EditOptions, FrameRef, Interaction, edit_paths, time_warp};
use crate::event_graph::EventGraph;
use crate::graph::{FrameClass, MotionGraph, heading, step_delta};
use crate::ground::{Ground2, Planar};
use crate::interaction::InteractionPair;
use crate::labels::Segment;
use crate::paths::PathTable;
use crate::scene::{
    CandidateScene, CharacterTrack, Energies, Piece, PieceKind, Residuals, SceneConstraint,
    SceneSet, SceneSetInfo, checked_nodes, placed_poses, placed_sample_at, sample_at,
};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

#[derive(Debug, thiserror::Error)]
pub enum GenerateError {
    #[error(transparent)]
    Cascade(#[from] CascadeError),
    #[error("cycle {index} ({description}): {why}")]
    Cycle {
        index: usize,
        description: String,
        why: String,
    },
    #[error("scene {index}: {why}")]
    Scene { index: usize, why: String },
    #[error("scene {index}: {err}")]
    Edit { index: usize, err: EditError },
    #[error("the database has no idle filler stretch of at least {frames} frames")]
    NoIdle { frames: usize },
}

/// Tries per scene before a dead end is reported.
pub const SCENE_ATTEMPTS: usize = 32;

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct GenerateOptions {
    pub count: usize,
    pub samples_per_cycle: usize,
    pub seed: u64,
    /// A character edge gets a pseudo idle stretch when the event graph leaves it this much
    /// more time than its clips and a typical connecting path take (s).
    pub idle_gap: f64,
    /// Duration range of pseudo idle events (s).
    pub idle_seconds: (f64, f64),
    /// Quantile of the clip and path durations the schedule plans with: high enough that
    /// most choices fit, so that waits, not overruns, absorb the differences.
    pub schedule_quantile: f64,
    /// Longest wait (s) a pseudo idle stretch may take (it loops its idle run).
    pub max_wait_seconds: f64,
    #[serde(skip)]
    pub edit: EditOptions,
}

impl Default for GenerateOptions {
    fn default() -> Self {
        Self {
            count: 1000,
            samples_per_cycle: 10_000,
            seed: 1,
            idle_gap: 1.0,
            idle_seconds: (1.0, 3.0),
            schedule_quantile: 0.9,
            max_wait_seconds: 60.0,
            edit: EditOptions::default(),
        }
    }
}

/// A stretch of idle filler frames `[start, start + len)` within one trial.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct IdleRun {
    pub start: usize,
    pub len: usize,
}

/// Transforms and signed frame counts along the free and the shared side of a cycle.
type Sides = (Planar, i64, Planar, i64);

/// A pseudo idle stretch of a cycle whose length may absorb a timing difference.
#[derive(Clone, Copy, Debug)]
struct Wait {
    /// The idle node, or `None` for the pseudo idle stretch of `edge`.
    node: Option<usize>,
    edge: usize,
    /// +1 when its frames add to `free − shared`, −1 when they subtract.
    sign: i64,
    /// Planned duration of its edge (frames, from the schedule).
    target: i64,
    min: usize,
}

/// A node and the clips of its chosen neighbours ([`Generator::link_key`]).
type LinkKey = [u32; 5];
/// A condition on a node's candidate: its clip in slot `.0` must be connected to (`.2`) or
/// from the neighbour's clip `.1`.
type Link = (u8, u32, bool);
/// The connected candidates of a node for each [`LinkKey`], kept while one cycle is sampled
/// (the candidate lists do not change meanwhile).
type Feasible = std::collections::HashMap<
    LinkKey,
    Vec<NodeCandidate>,
    std::hash::BuildHasherDefault<KeyHasher>,
>;

/// A word-at-a-time multiplicative hash (the keys are small and not adversarial).
#[derive(Default)]
struct KeyHasher(u64);

impl std::hash::Hasher for KeyHasher {
    fn finish(&self) -> u64 {
        self.0
    }

    fn write(&mut self, bytes: &[u8]) {
        for w in bytes.chunks(4) {
            let mut b = [0u8; 4];
            b[..w.len()].copy_from_slice(w);
            self.write_u32(u32::from_le_bytes(b));
        }
    }

    fn write_u32(&mut self, x: u32) {
        self.write_u64(u64::from(x));
    }

    fn write_u64(&mut self, x: u64) {
        // A multiply-rotate mix per word.
        self.0 = (self.0.rotate_left(5) ^ x).wrapping_mul(0x517c_c1b7_2722_0a95);
    }

    fn write_usize(&mut self, x: usize) {
        self.write_u64(x as u64);
    }
}

/// A chosen pseudo idle stretch: `frames` frames from `start` within the idle run
/// `[run_start, run_start + run_len)`, looping back to the run's start when longer (a long
/// wait idles on; the loop point is blended like any branch).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct IdleChoice {
    pub start: usize,
    pub frames: usize,
    pub run_start: usize,
    pub run_len: usize,
}

impl IdleChoice {
    /// The global frames played.
    pub fn nodes(&self) -> impl Iterator<Item = usize> + '_ {
        let o = self.start.saturating_sub(self.run_start);
        let len = self.run_len.max(1);
        (0..self.frames).map(move |k| self.run_start + (o + k) % len)
    }
}

/// The decisions of one scene.
#[derive(Clone, Debug, Default)]
pub struct Choices {
    pub node: Vec<Option<NodeCandidate>>,
    pub idle_node: Vec<Option<IdleChoice>>,
    /// Index of the connecting path within its path-table entry.
    pub edge_path: Vec<Option<u32>>,
    /// The chosen path as an index over all path-table paths (`u32::MAX` when unknown): a
    /// cache of `edge_path` that spares the sampler the entry look-up.
    pub edge_flat: Vec<u32>,
    pub edge_idle: Vec<Option<IdleChoice>>,
    /// Whether the edge's choices are all made.
    pub edge_done: Vec<bool>,
}

/// Figures of the preparation (cascade and cycles).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Preparation {
    pub events: usize,
    pub edges: usize,
    pub cycles: usize,
    pub cycle_descriptions: Vec<String>,
    pub candidates_before_pruning: usize,
    pub candidates_after_pruning: usize,
    pub pruned: usize,
    pub pseudo_idle_edges: usize,
    pub idle_runs: usize,
}

/// Everything a scene is generated from.
pub struct Generator<'a> {
    pub db: &'a MotionDb,
    pub segments: &'a [Segment],
    pub paths: &'a PathTable,
    pub pairs: &'a [InteractionPair],
    pub graph: &'a EventGraph,
    pub cascade: MotionCascade,
    /// `(from, to)` node of each edge of `graph.edges()`, and its character.
    pub edges: Vec<(usize, usize)>,
    pub edge_character: Vec<usize>,
    pub cycles: Vec<Cycle>,
    /// Spare time (s) of each edge between two clip events, where a pseudo idle stretch may
    /// absorb waiting: drawn around this length when above `idle_gap`, else none unless a
    /// cycle needs it.
    pub edge_gap: Vec<Option<f64>>,
    /// Planned time (s) of each event: longest paths with typical durations. Waits in a
    /// cycle aim its sides at this schedule before closing the cycle.
    pub schedule: Vec<f64>,
    pub idle_runs: Vec<IdleRun>,
    pub options: GenerateOptions,
    pub preparation: Preparation,
    /// Precomputed transforms the cycle sampler composes (no trigonometry per sample).
    tables: SampleTables,
}

/// Where an edge's end node takes its clip and frame offset for the edge's character.
#[derive(Clone, Copy, Debug, Default)]
struct EdgeEnd {
    idle: bool,
    /// Slot of the character's clip in the node candidate (0 active, 1 responsive).
    slot: usize,
    /// Two-character node: the key frame is the interaction frame.
    two: bool,
    /// The character is the node's responder (its frame is `N ∘ t_ar`).
    responsive: bool,
}

/// An event clip's frames and its key-relative transforms.
#[derive(Clone, Copy, Debug)]
struct ClipPart {
    first: usize,
    key: usize,
    last: usize,
    /// first → key and key → last.
    pre: Planar,
    post: Planar,
}

/// Immutable tables shared by all scenes (and rayon workers) of a generator.
#[derive(Clone, Debug, Default)]
struct SampleTables {
    /// Heading frame of every global frame and its inverse.
    heads: Vec<Planar>,
    heads_inv: Vec<Planar>,
    /// Heading change of the step after each global frame ([`step_delta`]).
    step: Vec<Planar>,
    /// Per path-table event clip: as a one-character and as a two-character node.
    clip_parts: Vec<[Option<ClipPart>; 2]>,
    /// First index into `path_tf` of each path-table entry, and its path count.
    path_base: Vec<(u32, u32)>,
    path_tf: Vec<Planar>,
    path_steps: Vec<u32>,
    /// Path-table entry of every `(from clip, to clip)` pair, row-major over the event clips
    /// (`u32::MAX` where no path connects them; empty when the clips are too many, and the
    /// cascade's hash index answers instead).
    pair_entry: Vec<u32>,
    clip_count: usize,
    /// Longest and shortest non-zero wait (frames; [`Generator::set_wait`]).
    wait_bounds: (i64, i64),
    /// `t_ar` of every interaction pair and its inverse.
    pair_tar: Vec<(Planar, Planar)>,
    edge_ends: Vec<(EdgeEnd, EdgeEnd)>,
}

/// Low-speed runs of idle filler frames (at least `min_len` frames) in the motion graph.
pub fn idle_runs(db: &MotionDb, graph: &MotionGraph, min_len: usize) -> Vec<IdleRun> {
    let mut out = Vec::new();
    for (c, clip) in db.clips.iter().enumerate() {
        let n = clip.frame_count();
        let mut k = 0;
        while k + 1 < n {
            let ok = |k: usize| {
                let f = db.global(c, k);
                let speed = clip.heading[k].difference(&clip.heading[k + 1], 0.0) * db.fps;
                graph.in_graph.get(f).copied().unwrap_or(false)
                    && graph.class.get(f) == Some(&FrameClass::Idle)
                    && speed < 0.8
            };
            if !ok(k) {
                k += 1;
                continue;
            }
            let s = k;
            while k + 1 < n && ok(k) {
                k += 1;
            }
            // Frames s..k are idle; keep one frame before the trial's end for the last step.
            if k - s >= min_len {
                out.push(IdleRun {
                    start: db.global(c, s),
                    len: k - s,
                });
            }
        }
    }
    out
}

/// The `q` quantile of `v` (frames; 0 when empty).
fn quantile(v: &mut [usize], q: f64) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    let k = ((v.len() - 1) as f64 * q.clamp(0.0, 1.0)).round() as usize;
    let (_, x, _) = v.select_nth_unstable(k);
    *x as f64
}

fn rel(db: &MotionDb, a: usize, b: usize) -> Ground2 {
    heading(db, a).relative(&heading(db, b))
}

impl<'a> Generator<'a> {
    /// Builds and prunes the cascade, orders the cycles and marks the edges that need pseudo
    /// idle stretches.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        db: &'a MotionDb,
        segments: &'a [Segment],
        motion_graph: &MotionGraph,
        paths: &'a PathTable,
        pairs: &'a [InteractionPair],
        graph: &'a EventGraph,
        options: GenerateOptions,
    ) -> Result<Generator<'a>, GenerateError> {
        let mut cascade = MotionCascade::build(graph, segments, paths, pairs)?;
        let before: usize = cascade.candidates.iter().map(Vec::len).sum();
        let pruned = cascade.prune(graph)?;
        let after: usize = cascade.candidates.iter().map(Vec::len).sum();
        let event_edges = graph.edges();
        let edges: Vec<(usize, usize)> = event_edges.iter().map(|e| (e.from, e.to)).collect();
        let edge_character = event_edges.iter().map(|e| e.character).collect();
        let cycles = ordered_cycles(graph.events.len(), &edges);
        debug_assert_eq!(cycles.len(), cycle_rank(graph.events.len(), &edges));
        let idle = idle_runs(db, motion_graph, (0.5 * db.fps) as usize);
        if idle.is_empty() {
            return Err(GenerateError::NoIdle {
                frames: (0.5 * db.fps) as usize,
            });
        }
        let mut g = Generator {
            db,
            segments,
            paths,
            pairs,
            graph,
            cascade,
            edges,
            edge_character,
            cycles,
            edge_gap: Vec::new(),
            schedule: Vec::new(),
            idle_runs: idle,
            options,
            tables: SampleTables::default(),
            preparation: Preparation {
                events: graph.events.len(),
                edges: event_edges.len(),
                cycles: 0,
                cycle_descriptions: Vec::new(),
                candidates_before_pruning: before,
                candidates_after_pruning: after,
                pruned,
                pseudo_idle_edges: 0,
                idle_runs: 0,
            },
        };
        g.tables = g.build_tables();
        (g.edge_gap, g.schedule) = g.pseudo_idle_gaps();
        g.preparation.cycles = g.cycles.len();
        g.preparation.cycle_descriptions =
            (0..g.cycles.len()).map(|k| g.describe_cycle(k)).collect();
        let spare = g.options.idle_gap;
        g.preparation.pseudo_idle_edges =
            g.edge_gap.iter().flatten().filter(|&&x| x > spare).count();
        g.preparation.idle_runs = g.idle_runs.len();
        Ok(g)
    }

    fn build_tables(&self) -> SampleTables {
        let frames = self.db.total_frames();
        let heads: Vec<Planar> = (0..frames)
            .map(|f| Planar::from_ground(&heading(self.db, f)))
            .collect();
        let heads_inv = heads.iter().map(Planar::inverse).collect();
        let step = (0..frames)
            .map(|f| Planar::from_ground(&step_delta(self.db, f)))
            .collect();
        let part = |seg: &Segment, two: bool| -> Option<ClipPart> {
            let first = self.db.global(seg.clip, seg.first);
            let last = self.db.global(seg.clip, seg.last);
            let key = match seg.interaction {
                Some(k) if two && k >= seg.first && k <= seg.last => self.db.global(seg.clip, k),
                _ => first,
            };
            let rel = |a: usize, b: usize| Planar::from_ground(&rel(self.db, a, b));
            Some(ClipPart {
                first,
                key,
                last,
                pre: rel(first, key),
                post: rel(key, last),
            })
        };
        let clip_parts = (0..self.paths.events.len())
            .map(|clip| {
                let seg = self.segment_of(clip as u32);
                [
                    seg.and_then(|s| part(s, false)),
                    seg.and_then(|s| part(s, true)),
                ]
            })
            .collect();
        let mut path_base = Vec::with_capacity(self.paths.entries.len());
        let mut path_tf = Vec::new();
        let mut path_steps = Vec::new();
        for e in &self.paths.entries {
            path_base.push((path_tf.len() as u32, e.paths.len() as u32));
            for p in &e.paths {
                path_tf.push(Planar::from_ground(&p.transform));
                path_steps.push(p.steps);
            }
        }
        // A dense clip-pair table while it stays small (≤ 16 Mi entries, 64 MiB).
        let clip_count = self.paths.events.len();
        let mut pair_entry = Vec::new();
        if clip_count
            .checked_mul(clip_count)
            .is_some_and(|n| n <= 1 << 24)
        {
            pair_entry = vec![u32::MAX; clip_count * clip_count];
            for (&(a, b), &k) in &self.cascade.entry_index {
                let (a, b) = (a as usize, b as usize);
                if a < clip_count && b < clip_count {
                    pair_entry[a * clip_count + b] = k;
                }
            }
        }
        let pair_tar = self
            .pairs
            .iter()
            .map(|p| {
                let t = Planar::from_ground(&p.t_ar);
                (t, t.inverse())
            })
            .collect();
        let end = |n: usize, c: usize| -> EdgeEnd {
            let ev = &self.graph.events[n];
            EdgeEnd {
                idle: ev.is_idle(),
                slot: usize::from(ev.active != c),
                two: ev.responsive.is_some(),
                responsive: ev.responsive == Some(c),
            }
        };
        let edge_ends = self
            .edges
            .iter()
            .zip(&self.edge_character)
            .map(|(&(i, j), &c)| (end(i, c), end(j, c)))
            .collect();
        SampleTables {
            heads,
            heads_inv,
            step,
            clip_parts,
            path_base,
            path_tf,
            path_steps,
            pair_entry,
            clip_count,
            wait_bounds: (
                (self.options.max_wait_seconds * self.db.fps).round() as i64,
                self.idle_min_frames() as i64,
            ),
            pair_tar,
            edge_ends,
        }
    }

    /// The path-table entry from clip `a` to clip `b` (`None` when no path connects them).
    #[inline]
    fn entry_of(&self, a: u32, b: u32) -> Option<u32> {
        let t = &self.tables;
        if t.pair_entry.is_empty() {
            return self.cascade.entry_index.get(&(a, b)).copied();
        }
        let (a, b) = (a as usize, b as usize);
        if a >= t.clip_count || b >= t.clip_count {
            return None;
        }
        match t.pair_entry[a * t.clip_count + b] {
            u32::MAX => None,
            k => Some(k),
        }
    }

    /// Heading change over an idle stretch, to where the frame after it goes (laps of a
    /// looping stretch included).
    fn idle_planar(&self, c: &IdleChoice) -> Option<Planar> {
        let t = &self.tables;
        let rel = |a: usize, b: usize| -> Option<Planar> {
            Some(t.heads_inv.get(a)?.compose(t.heads.get(b)?))
        };
        let o = c.start.checked_sub(c.run_start)?;
        let len = c.run_len;
        if o + c.frames <= len {
            return rel(c.start, c.start + c.frames);
        }
        let mut m = rel(c.start, c.run_start + len)?;
        let lap = rel(c.run_start, c.run_start + len)?;
        let rest = c.frames - (len - o);
        for _ in 0..rest / len {
            m = m.compose(&lap);
        }
        Some(m.compose(&rel(c.run_start, c.run_start + rest % len)?))
    }

    /// Index into the flat path tables of the connecting path chosen on edge `e` between clips
    /// `a` and `b`.
    fn flat_path(&self, e: usize, ch: &Choices, a: u32, b: u32) -> Option<usize> {
        let k = (*ch.edge_path.get(e)?)?;
        match ch.edge_flat.get(e) {
            Some(&f) if f != u32::MAX => Some(f as usize),
            _ => {
                let entry = self.entry_of(a, b)?;
                let (base, count) = *self.tables.path_base.get(entry as usize)?;
                (k < count).then_some((base + k) as usize)
            }
        }
    }

    /// [`Generator::edge_transform`] from the precomputed tables, with the duration in frames.
    fn edge_planar(&self, e: usize, ch: &Choices) -> Option<(Planar, usize)> {
        let t = &self.tables;
        let (i, j) = self.edges[e];
        let (ei, ej) = t.edge_ends[e];
        let mut m;
        let mut steps = 0usize;
        let mut oi = Planar::IDENTITY;
        let mut oj_inv = Planar::IDENTITY;
        let clip_i = if ei.idle {
            let idle = ch.idle_node[i]?;
            m = self.idle_planar(&idle)?;
            steps += idle.frames;
            None
        } else {
            let cand = ch.node[i]?;
            let clip = cand.clips[ei.slot];
            let part = t.clip_parts.get(clip as usize)?[usize::from(ei.two)]?;
            m = part.post;
            steps += part.last - part.key;
            if ei.responsive {
                oi = t.pair_tar.get(cand.pair? as usize)?.0;
            }
            Some((clip, part.last))
        };
        let clip_j = if ej.idle {
            None
        } else {
            let cand = ch.node[j]?;
            if ej.responsive {
                oj_inv = t.pair_tar.get(cand.pair? as usize)?.1;
            }
            Some(cand.clips[ej.slot])
        };
        match (clip_i, clip_j) {
            (Some((a, _)), Some(b)) => {
                let k = self.flat_path(e, ch, a, b)?;
                m = m.compose(t.path_tf.get(k)?);
                steps += t.path_steps[k] as usize;
                if self.edge_gap[e].is_some() {
                    let idle = ch.edge_idle[e]?;
                    m = m.compose(&self.idle_planar(&idle)?);
                    steps += idle.frames;
                }
            }
            (Some((_, last)), None) => {
                m = m.compose(t.step.get(last)?);
                steps += 1;
            }
            _ => {}
        }
        if let Some(b) = clip_j {
            let part = t.clip_parts.get(b as usize)?[usize::from(ej.two)]?;
            m = m.compose(&part.pre);
            steps += part.key - part.first;
        }
        Some((oi.compose(&m).compose(&oj_inv), steps))
    }

    /// `e1 → e2 → e3 ← e4 …` with the character of each step.
    pub fn describe_cycle(&self, k: usize) -> String {
        let Some(c) = self.cycles.get(k) else {
            return String::new();
        };
        let ev = |n: usize| self.graph.events.get(n).map_or("?", |e| e.id.as_str());
        let who = |e: usize| {
            self.edge_character
                .get(e)
                .and_then(|&c| self.graph.characters.get(c))
                .map_or("?", String::as_str)
        };
        let mut s = ev(c.start).to_string();
        let mut v = c.start;
        let shared_back: Vec<Step> = c
            .shared
            .iter()
            .rev()
            .map(|s| Step {
                edge: s.edge,
                forward: !s.forward,
            })
            .collect();
        for st in c.free.iter().chain(&shared_back) {
            let (a, b) = self.edges[st.edge];
            let w = if a == v { b } else { a };
            let arrow = if st.forward { "→" } else { "←" };
            s.push_str(&format!(" {arrow}[{}] {}", who(st.edge), ev(w)));
            v = w;
        }
        s
    }

    fn frame_seconds(&self) -> f64 {
        1.0 / self.db.fps
    }

    fn segment_of(&self, clip: u32) -> Option<&Segment> {
        let s = *self.cascade.segment_of_clip.get(clip as usize)?;
        self.segments.get(s)
    }

    /// `(first, key, last)` global frames of the clip `c` plays at node `n`.
    fn clip_frames(&self, n: usize, clip: u32) -> Option<(usize, usize, usize)> {
        let seg = self.segment_of(clip)?;
        let first = self.db.global(seg.clip, seg.first);
        let last = self.db.global(seg.clip, seg.last);
        let two = self.graph.events.get(n)?.responsive.is_some();
        let key = match seg.interaction {
            Some(k) if two && k >= seg.first && k <= seg.last => self.db.global(seg.clip, k),
            _ => first,
        };
        Some((first, key, last))
    }

    fn typical_clip_parts(&self, n: usize) -> (f64, f64) {
        let list = &self.cascade.candidates[n];
        if list.is_empty() {
            return (0.0, 0.0);
        }
        let (mut pre, mut post) = (Vec::new(), Vec::new());
        for cand in list {
            for c in self.graph.events[n].participants() {
                if let Some(clip) = clip_for(self.graph, n, c, cand)
                    && let Some((f, key, l)) = self.clip_frames(n, clip)
                {
                    pre.push(key - f);
                    post.push(l - key);
                }
            }
        }
        let h = self.frame_seconds();
        let q = self.options.schedule_quantile;
        (quantile(&mut pre, q) * h, quantile(&mut post, q) * h)
    }

    /// Longest-path time estimates of the events with typical durations (the schedule, s)
    /// and the spare time of every edge between two clip events, where a pseudo idle
    /// stretch may go (edges with more than `idle_gap` spare seconds always get one).
    fn pseudo_idle_gaps(&self) -> (Vec<Option<f64>>, Vec<f64>) {
        let h = self.frame_seconds();
        let mut steps: Vec<usize> = self
            .paths
            .entries
            .iter()
            .flat_map(|e| e.paths.iter().map(|p| p.steps as usize))
            .collect();
        let typical_path = quantile(&mut steps, self.options.schedule_quantile) * h;
        let parts: Vec<(f64, f64)> = (0..self.graph.events.len())
            .map(|n| self.typical_clip_parts(n))
            .collect();
        let idle_mean = 0.5 * (self.options.idle_seconds.0 + self.options.idle_seconds.1);
        let typical = |e: usize| {
            let (i, j) = self.edges[e];
            let (ii, jj) = (
                self.graph.events[i].is_idle(),
                self.graph.events[j].is_idle(),
            );
            let post = if ii { idle_mean } else { parts[i].1 };
            let mid = if ii || jj { h } else { typical_path };
            let pre = if jj { 0.0 } else { parts[j].0 };
            post + mid + pre
        };
        // Topological order (the validated graph has no directed cycle).
        let n = self.graph.events.len();
        let mut indeg = vec![0usize; n];
        for &(_, b) in &self.edges {
            indeg[b] += 1;
        }
        let mut order: Vec<usize> = (0..n).filter(|&v| indeg[v] == 0).collect();
        let mut k = 0;
        while k < order.len() {
            let v = order[k];
            k += 1;
            for &(a, b) in &self.edges {
                if a == v {
                    indeg[b] -= 1;
                    if indeg[b] == 0 {
                        order.push(b);
                    }
                }
            }
        }
        let mut est = vec![0.0f64; n];
        for &v in &order {
            for (e, &(a, b)) in self.edges.iter().enumerate() {
                if a == v {
                    est[b] = est[b].max(est[a] + typical(e));
                }
            }
        }
        let gaps = (0..self.edges.len())
            .map(|e| {
                let (a, b) = self.edges[e];
                if self.graph.events[a].is_idle() || self.graph.events[b].is_idle() {
                    return None;
                }
                Some((est[b] - est[a] - typical(e)).max(0.0))
            })
            .collect();
        (gaps, est)
    }

    fn sample_idle(&self, rng: &mut ChaCha8Rng, seconds: f64) -> IdleChoice {
        let want = (seconds * self.db.fps).round().max(1.0) as usize;
        self.sample_idle_frames(rng, want)
    }

    /// An idle stretch of `want` frames (shorter when no run drawn is long enough; none at
    /// all for 0).
    fn sample_idle_frames(&self, rng: &mut ChaCha8Rng, want: usize) -> IdleChoice {
        if want == 0 {
            let r = self
                .idle_runs
                .first()
                .copied()
                .unwrap_or(IdleRun { start: 0, len: 1 });
            return IdleChoice {
                start: r.start,
                frames: 0,
                run_start: r.start,
                run_len: r.len,
            };
        }
        // Prefer runs long enough; else the longest of a few draws.
        let mut best: Option<IdleRun> = None;
        for _ in 0..8 {
            let r = self.idle_runs[rng.random_range(0..self.idle_runs.len())];
            if r.len >= want {
                best = Some(r);
                break;
            }
            if best.is_none_or(|b| r.len > b.len) {
                best = Some(r);
            }
        }
        let r = best.unwrap_or(self.idle_runs[0]);
        let start = r.start + rng.random_range(0..=(r.len - want.min(r.len)));
        IdleChoice {
            start,
            frames: want,
            run_start: r.start,
            run_len: r.len,
        }
    }

    fn idle_transform(&self, c: &IdleChoice) -> Ground2 {
        self.idle_planar(c)
            .map_or(Ground2::IDENTITY, |p| p.to_ground())
    }

    /// Key-to-key transform in node frames and duration (s) of edge `e` under `ch`
    /// (`None` when its choices are missing or not connected).
    pub fn edge_transform(&self, e: usize, ch: &Choices) -> Option<(Ground2, f64)> {
        let (i, j) = self.edges[e];
        let c = self.edge_character[e];
        let (ni, nj) = (&self.graph.events[i], &self.graph.events[j]);
        let mut m = Ground2::IDENTITY;
        let mut steps = 0usize;
        // Out of node i.
        let clip_i = if ni.is_idle() {
            let idle = ch.idle_node[i]?;
            m = m.compose(&self.idle_transform(&idle));
            steps += idle.frames;
            None
        } else {
            let cand = ch.node[i]?;
            let clip = clip_for(self.graph, i, c, &cand)?;
            let (_, key, last) = self.clip_frames(i, clip)?;
            m = m.compose(&rel(self.db, key, last));
            steps += last - key;
            Some((clip, last))
        };
        // Between.
        let clip_j = if nj.is_idle() {
            None
        } else {
            let cand = ch.node[j]?;
            Some(clip_for(self.graph, j, c, &cand)?)
        };
        match (clip_i, clip_j) {
            (Some((a, _)), Some(b)) => {
                let entry = *self.cascade.entry_index.get(&(a, b))?;
                let path = self
                    .paths
                    .entries
                    .get(entry as usize)?
                    .paths
                    .get(ch.edge_path[e]? as usize)?;
                m = m.compose(&path.transform);
                steps += path.steps as usize;
                if self.edge_gap[e].is_some() {
                    let idle = ch.edge_idle[e]?;
                    m = m.compose(&self.idle_transform(&idle));
                    steps += idle.frames;
                }
            }
            (Some((_, last)), None) => {
                m = m.compose(&step_delta(self.db, last));
                steps += 1;
            }
            _ => {}
        }
        // Into node j.
        if let Some(b) = clip_j {
            let (first, key, _) = self.clip_frames(j, b)?;
            m = m.compose(&rel(self.db, first, key));
            steps += key - first;
        }
        // Node frames: the responsive character stands at N ∘ t_ar.
        let offset = |n: usize, cand: Option<NodeCandidate>| -> Option<Ground2> {
            let ev = &self.graph.events[n];
            if ev.responsive == Some(c) {
                let pair = self.pairs.get(cand?.pair? as usize)?;
                Some(pair.t_ar)
            } else {
                Some(Ground2::IDENTITY)
            }
        };
        let oi = offset(i, ch.node[i])?;
        let oj = offset(j, ch.node[j])?;
        let g = oi.compose(&m).compose(&oj.inverse());
        Some((g, steps as f64 * self.frame_seconds()))
    }

    fn node_links(
        &self,
        n: usize,
        cand: &NodeCandidate,
        ch: &Choices,
        cycle_edges: &[usize],
    ) -> bool {
        // Every cycle edge at n whose other node is chosen must have a path.
        for &e in cycle_edges {
            let c = self.edge_character[e];
            let Some((other, forward)) = self.other_end(e, n) else {
                continue;
            };
            let Some(oc) = ch.node[other] else {
                continue;
            };
            let (x, y) = if forward { (cand, &oc) } else { (&oc, cand) };
            let (from, to) = if forward { (n, other) } else { (other, n) };
            if let (Some(p), Some(q)) = (
                clip_for(self.graph, from, c, x),
                clip_for(self.graph, to, c, y),
            ) && self.entry_of(p, q).is_none()
            {
                return false;
            }
        }
        true
    }

    /// What [`Generator::node_links`] depends on at node `n`: for each edge of `edges` at `n`,
    /// the clip its character plays at the other end when that is chosen (`None` for more
    /// than four such edges).
    fn link_key(&self, n: usize, ch: &Choices, edges: &[usize]) -> Option<LinkKey> {
        let mut key = [u32::MAX; 5];
        key[0] = n as u32;
        let mut k = 1;
        for &e in edges {
            let (a, b) = self.edges[e];
            let other = if a == n {
                b
            } else if b == n {
                a
            } else {
                continue;
            };
            let slot = key.get_mut(k)?;
            k += 1;
            if let Some(oc) = ch.node[other]
                && let Some(clip) = clip_for(self.graph, other, self.edge_character[e], &oc)
            {
                *slot = clip;
            }
        }
        Some(key)
    }

    /// The other node of edge `e` at node `n` and whether the edge leaves `n` (`None` when `e`
    /// does not touch `n`).
    fn other_end(&self, e: usize, n: usize) -> Option<(usize, bool)> {
        let &(a, b) = self.edges.get(e)?;
        if a == n {
            Some((b, true))
        } else if b == n {
            Some((a, false))
        } else {
            None
        }
    }

    /// The conditions of [`Generator::node_links`] at node `n` (at most four, as with a
    /// [`LinkKey`]): for each edge of `edges` at `n` whose other end is chosen, the slot of
    /// the character's clip in `n`'s candidates, the clip at the other end and the direction.
    fn links_at(&self, n: usize, ch: &Choices, edges: &[usize]) -> ([Link; 4], usize) {
        let mut links = [(0u8, 0u32, false); 4];
        let mut nl = 0;
        let Some(ev) = self.graph.events.get(n) else {
            return (links, 0);
        };
        for &e in edges {
            let Some((other, forward)) = self.other_end(e, n) else {
                continue;
            };
            let c = self.edge_character[e];
            let mine = if ev.is_idle() {
                None
            } else if ev.active == c {
                Some(0)
            } else if ev.responsive == Some(c) {
                Some(1)
            } else {
                None
            };
            if let Some(oc) = ch.node[other]
                && let Some(clip) = clip_for(self.graph, other, c, &oc)
                && let (Some(m), Some(l)) = (mine, links.get_mut(nl))
            {
                *l = (m, clip, forward);
                nl += 1;
            }
        }
        (links, nl)
    }

    /// The candidates in `list` of node `n` connected to its chosen neighbours along `edges`
    /// ([`Generator::node_links`]); with `few` (at most four such edges) by the conditions of
    /// [`Generator::links_at`], one table look-up each. Kept out of line: the sampler calls it
    /// only when its cache misses.
    #[inline(never)]
    fn connected(
        &self,
        list: &[NodeCandidate],
        n: usize,
        ch: &Choices,
        edges: &[usize],
        few: bool,
    ) -> Vec<NodeCandidate> {
        if !few {
            return list
                .iter()
                .copied()
                .filter(|cand| self.node_links(n, cand, ch, edges))
                .collect();
        }
        let (links, k) = self.links_at(n, ch, edges);
        let links = &links[..k];
        list.iter()
            .copied()
            .filter(|cand| {
                links.iter().all(|&(slot, other, forward)| {
                    let mine = cand.clips[usize::from(slot)];
                    if forward {
                        self.entry_of(mine, other).is_some()
                    } else {
                        self.entry_of(other, mine).is_some()
                    }
                })
            })
            .collect()
    }

    /// Fills the undecided elements of `nodes` / `edges` at random (connected choices only);
    /// `false` when some node found no connected candidate. With `waits_later` the cycle's
    /// waits get placeholder stretches that [`Generator::schedule_waits`] sets.
    #[allow(clippy::too_many_arguments)]
    fn fill(
        &self,
        rng: &mut ChaCha8Rng,
        ch: &mut Choices,
        lists: &[Vec<NodeCandidate>],
        nodes: &[usize],
        edges: &[usize],
        mut cache: Option<&mut Feasible>,
        waits_later: bool,
    ) -> bool {
        for &n in nodes {
            if self.graph.events[n].is_idle() {
                if ch.idle_node[n].is_none() && waits_later {
                    // A wait of the cycle: its length is set by the schedule.
                    ch.idle_node[n] = Some(self.sample_idle_frames(rng, 0));
                } else if ch.idle_node[n].is_none() {
                    let (lo, hi) = self.options.idle_seconds;
                    let s = rng.random_range(lo..=hi.max(lo));
                    ch.idle_node[n] = Some(self.sample_idle(rng, s));
                }
                continue;
            }
            if ch.node[n].is_some() {
                continue;
            }
            // Uniform among the candidates connected to the neighbours chosen so far.
            let key = self.link_key(n, ch, edges);
            let feasible = |ch: &Choices| self.connected(&lists[n], n, ch, edges, key.is_some());
            let owned;
            let list: &[NodeCandidate] = match (cache.as_deref_mut(), key) {
                (Some(cache), Some(key)) => cache.entry(key).or_insert_with(|| feasible(ch)),
                _ => {
                    owned = feasible(ch);
                    &owned
                }
            };
            if list.is_empty() {
                return false;
            }
            ch.node[n] = Some(list[rng.random_range(0..list.len())]);
        }
        for &e in edges {
            if ch.edge_done[e] {
                continue;
            }
            let (i, j) = self.edges[e];
            let c = self.edge_character[e];
            let clips = (
                ch.node[i].and_then(|x| clip_for(self.graph, i, c, &x)),
                ch.node[j].and_then(|y| clip_for(self.graph, j, c, &y)),
            );
            if let (Some(a), Some(b)) = clips {
                let Some(entry) = self.entry_of(a, b) else {
                    return false;
                };
                let (base, count) = self
                    .tables
                    .path_base
                    .get(entry as usize)
                    .copied()
                    .unwrap_or((0, 0));
                if count == 0 {
                    return false;
                }
                let k = rng.random_range(0..count);
                ch.edge_path[e] = Some(k);
                ch.edge_flat[e] = base + k;
                if let Some(gap) = self.edge_gap[e] {
                    ch.edge_idle[e] = Some(if gap > self.options.idle_gap && !waits_later {
                        let s = rng.random_range(0.5 * gap..=1.5 * gap);
                        self.sample_idle(rng, s)
                    } else {
                        self.sample_idle_frames(rng, 0)
                    });
                }
            }
        }
        true
    }

    /// Products and signed frame counts along both sides of `cycle` for planar edge
    /// transforms (`None` when an edge is not connected).
    fn sampled_sides<F>(&self, cycle: &Cycle, mut edge: F) -> Option<Sides>
    where
        F: FnMut(usize) -> Option<(Planar, usize)>,
    {
        let mut side = |steps: &[Step]| -> Option<(Planar, i64)> {
            let mut m = Planar::IDENTITY;
            let mut t = 0i64;
            for st in steps {
                let (g, d) = edge(st.edge)?;
                if st.forward {
                    m = m.compose(&g);
                    t += d as i64;
                } else {
                    m = m.compose(&g.inverse());
                    t -= d as i64;
                }
            }
            Some((m, t))
        };
        let (l, lt) = side(&cycle.free)?;
        let (r, rt) = side(&cycle.shared)?;
        Some((l, lt, r, rt))
    }

    /// ξ without the angle term (a lower bound of [`Generator::sides_xi`]).
    fn sides_xi_lower(&self, (l, lt, r, rt): &Sides) -> f64 {
        let dv = ((l.x - r.x).powi(2) + (l.z - r.z).powi(2)).sqrt();
        dv + W_TIME * (lt - rt).abs() as f64 * self.frame_seconds()
    }

    /// ξ (Eq. 4.3) between the sides.
    fn sides_xi(&self, (l, lt, r, rt): &Sides) -> f64 {
        let dv = ((l.x - r.x).powi(2) + (l.z - r.z).powi(2)).sqrt();
        dv + W_ANGLE * l.angle_to(r) + W_TIME * (lt - rt).abs() as f64 * self.frame_seconds()
    }

    /// The undecided pseudo idle stretches of a cycle whose length can absorb waiting time
    /// (§4.3.3): idle nodes (their frames count on their outgoing edge) and pseudo idle edges,
    /// each with its sign in `free − shared` duration.
    fn waits(&self, cycle: &Cycle, free_nodes: &[usize], free_edges: &[usize]) -> Vec<Wait> {
        let mut out = Vec::new();
        let planned = |e: usize| {
            let (i, j) = self.edges[e];
            let t = |n: usize| self.schedule.get(n).copied().unwrap_or(0.0);
            ((t(j) - t(i)) * self.db.fps).round() as i64
        };
        let sides = [(&cycle.free, 1i64), (&cycle.shared, -1i64)];
        for (steps, side) in sides {
            for st in steps {
                let sign = if st.forward { side } else { -side };
                let (i, _) = self.edges[st.edge];
                if self.graph.events[i].is_idle() && free_nodes.contains(&i) {
                    out.push(Wait {
                        node: Some(i),
                        edge: st.edge,
                        sign,
                        target: planned(st.edge),
                        min: self.idle_min_frames(),
                    });
                }
                if self.edge_gap[st.edge].is_some() && free_edges.contains(&st.edge) {
                    out.push(Wait {
                        node: None,
                        edge: st.edge,
                        sign,
                        target: planned(st.edge),
                        min: 0,
                    });
                }
            }
        }
        out
    }

    fn idle_min_frames(&self) -> usize {
        ((0.5 * self.options.idle_seconds.0 * self.db.fps).round() as usize).max(1)
    }

    /// The wait's stretch drawn again at `want` frames (clamped to what the idle runs allow;
    /// a stretch on an edge is either none or at least [`Generator::idle_min_frames`] long);
    /// returns the change in frames.
    fn set_wait(&self, rng: &mut ChaCha8Rng, ch: &mut Choices, w: &Wait, want: i64) -> i64 {
        let slot = match w.node {
            Some(n) => &mut ch.idle_node[n],
            None => &mut ch.edge_idle[w.edge],
        };
        let Some(cur) = *slot else {
            return 0;
        };
        let d = cur.frames as i64;
        let (longest, shortest) = self.tables.wait_bounds;
        let mut want = want.clamp(w.min as i64, longest.max(w.min as i64));
        if want > 0 && want < shortest {
            want = if 2 * want < shortest { 0 } else { shortest };
        }
        if want == d {
            return 0;
        }
        let got = self.sample_idle_frames(rng, want as usize);
        *slot = Some(got);
        got.frames as i64 - d
    }

    fn wait_frames(ch: &Choices, w: &Wait) -> i64 {
        match w.node {
            Some(n) => ch.idle_node[n],
            None => ch.edge_idle[w.edge],
        }
        .map_or(0, |c| c.frames as i64)
    }

    /// Waits of a sample (§4.3.3): each sets its edge to the schedule's duration, then they
    /// close the cycle in time (free minus shared duration `lt − rt` to zero, as far as they
    /// can).
    fn schedule_waits(
        &self,
        rng: &mut ChaCha8Rng,
        ch: &mut Choices,
        waits: &[Wait],
        wait_at: &[usize],
        cycle: &Cycle,
        fixed: &[Option<(Planar, usize)>],
    ) -> bool {
        // Free minus shared duration, each wait set to its schedule on the way (an edge
        // carries at most one wait, in walk order).
        let mut diff = 0i64;
        for (steps, side) in [(&cycle.free, 1i64), (&cycle.shared, -1i64)] {
            for st in steps {
                let Some(d) = fixed[st.edge]
                    .map(|x| x.1)
                    .or_else(|| self.edge_steps(st.edge, ch))
                else {
                    return false;
                };
                let d = d as i64;
                diff += if st.forward { side } else { -side } * d;
                if let Some(w) = wait_at.get(st.edge).and_then(|&k| waits.get(k)) {
                    let rest = d - Self::wait_frames(ch, w);
                    diff += w.sign * self.set_wait(rng, ch, w, w.target - rest);
                }
            }
        }
        for w in waits {
            if diff == 0 {
                break;
            }
            let cur = Self::wait_frames(ch, w);
            diff += w.sign * self.set_wait(rng, ch, w, cur - diff * w.sign);
        }
        true
    }

    /// The duration (frames) of [`Generator::edge_planar`] alone.
    fn edge_steps(&self, e: usize, ch: &Choices) -> Option<usize> {
        let t = &self.tables;
        let (i, j) = self.edges[e];
        let (ei, ej) = t.edge_ends[e];
        let mut steps;
        let clip_i = if ei.idle {
            steps = ch.idle_node[i]?.frames;
            None
        } else {
            let clip = ch.node[i]?.clips[ei.slot];
            let part = t.clip_parts.get(clip as usize)?[usize::from(ei.two)]?;
            steps = part.last - part.key;
            Some(clip)
        };
        let clip_j = if ej.idle {
            None
        } else {
            Some(ch.node[j]?.clips[ej.slot])
        };
        match (clip_i, clip_j) {
            (Some(a), Some(b)) => {
                let k = self.flat_path(e, ch, a, b)?;
                steps += *t.path_steps.get(k)? as usize;
                if self.edge_gap[e].is_some() {
                    steps += ch.edge_idle[e]?.frames;
                }
            }
            (Some(_), None) => steps += 1,
            _ => {}
        }
        if let Some(b) = clip_j {
            let part = t.clip_parts.get(b as usize)?[usize::from(ej.two)]?;
            steps += part.key - part.first;
        }
        Some(steps)
    }

    fn mark_done(&self, ch: &mut Choices, edges: &[usize]) {
        for &e in edges {
            ch.edge_done[e] = true;
        }
    }

    /// The choices of scene `index`: each cycle in order sampled `samples_per_cycle` times,
    /// the best ξ kept, then the remaining nodes and edges; returns them and each cycle's ξ.
    pub fn choose(
        &self,
        index: usize,
        rng: &mut ChaCha8Rng,
    ) -> Result<(Choices, Vec<f64>), GenerateError> {
        let n = self.graph.events.len();
        let m = self.edges.len();
        let mut ch = Choices {
            node: vec![None; n],
            idle_node: vec![None; n],
            edge_path: vec![None; m],
            edge_flat: vec![u32::MAX; m],
            edge_idle: vec![None; m],
            edge_done: vec![false; m],
        };
        let mut lists = self.cascade.candidates.clone();
        let mut xis = Vec::with_capacity(self.cycles.len());
        for (k, cycle) in self.cycles.iter().enumerate() {
            let edges: Vec<usize> = cycle.edges().collect();
            let nodes = walk_nodes(cycle, &self.edges);
            // Only the undecided elements change between samples; the decided edges'
            // transforms are computed once.
            let free_nodes: Vec<usize> = nodes
                .iter()
                .copied()
                .filter(|&v| ch.node[v].is_none() && ch.idle_node[v].is_none())
                .collect();
            let free_edges: Vec<usize> = edges
                .iter()
                .copied()
                .filter(|&e| !ch.edge_done[e])
                .collect();
            let fixed: Vec<Option<(Planar, usize)>> = (0..self.edges.len())
                .map(|e| {
                    if ch.edge_done[e] && edges.contains(&e) {
                        self.edge_planar(e, &ch)
                    } else {
                        None
                    }
                })
                .collect();
            type Saved = (
                Vec<(Option<NodeCandidate>, Option<IdleChoice>)>,
                Vec<(Option<u32>, Option<IdleChoice>, u32)>,
            );
            let save = |ch: &Choices| -> Saved {
                (
                    free_nodes
                        .iter()
                        .map(|&v| (ch.node[v], ch.idle_node[v]))
                        .collect(),
                    free_edges
                        .iter()
                        .map(|&e| (ch.edge_path[e], ch.edge_idle[e], ch.edge_flat[e]))
                        .collect(),
                )
            };
            let restore = |ch: &mut Choices, saved: &Saved| {
                for (&v, &(a, b)) in free_nodes.iter().zip(&saved.0) {
                    ch.node[v] = a;
                    ch.idle_node[v] = b;
                }
                for (&e, &(a, b, f)) in free_edges.iter().zip(&saved.1) {
                    ch.edge_path[e] = a;
                    ch.edge_idle[e] = b;
                    ch.edge_flat[e] = f;
                }
            };
            let blank = save(&ch);
            let waits = self.waits(cycle, &free_nodes, &free_edges);
            // The first wait on each edge (`usize::MAX` for none).
            let mut wait_at = vec![usize::MAX; m];
            for (k, w) in waits.iter().enumerate().rev() {
                if let Some(slot) = wait_at.get_mut(w.edge) {
                    *slot = k;
                }
            }
            let mut feasible = Feasible::default();
            let mut best: Option<(f64, Saved)> = None;
            for _ in 0..self.options.samples_per_cycle.max(1) {
                restore(&mut ch, &blank);
                let lazy = !waits.is_empty();
                if !self.fill(
                    rng,
                    &mut ch,
                    &lists,
                    &nodes,
                    &edges,
                    Some(&mut feasible),
                    lazy,
                ) {
                    continue;
                }
                if !waits.is_empty()
                    && !self.schedule_waits(rng, &mut ch, &waits, &wait_at, cycle, &fixed)
                {
                    continue;
                }
                let Some(sides) =
                    self.sampled_sides(cycle, |e| fixed[e].or_else(|| self.edge_planar(e, &ch)))
                else {
                    continue;
                };
                // ξ without its angle term bounds it from below: skip the atan2 when the
                // sample cannot win.
                if best
                    .as_ref()
                    .is_some_and(|(b, _)| self.sides_xi_lower(&sides) >= *b)
                {
                    continue;
                }
                let x = self.sides_xi(&sides);
                if best.as_ref().is_none_or(|(b, _)| x < *b) {
                    best = Some((x, save(&ch)));
                }
            }
            let Some((x, chosen)) = best else {
                return Err(GenerateError::Cycle {
                    index: k,
                    description: self.describe_cycle(k),
                    why: format!(
                        "no feasible choice of clips and connecting paths in {} samples",
                        self.options.samples_per_cycle
                    ),
                });
            };
            restore(&mut ch, &chosen);
            self.mark_done(&mut ch, &edges);
            xis.push(x);
            // Fix the chosen candidates and prune their neighbourhood (Algorithm 2, line 5).
            let mut changed = Vec::new();
            for &v in &nodes {
                if let Some(c) = ch.node[v]
                    && lists[v].len() > 1
                {
                    lists[v] = vec![c];
                    changed.push(v);
                }
            }
            prune_around(&mut lists, self.graph, &self.cascade.entry_index, &changed).map_err(
                |e| GenerateError::Scene {
                    index,
                    why: format!("after cycle {k}: {e}"),
                },
            )?;
        }
        // Everything outside the cycles, in event order.
        let all_nodes: Vec<usize> = (0..n).collect();
        let rest: Vec<usize> = (0..m).filter(|&e| !ch.edge_done[e]).collect();
        for attempt in 0..16 {
            let mut trial = ch.clone();
            if self.fill(rng, &mut trial, &lists, &all_nodes, &rest, None, false) {
                ch = trial;
                break;
            }
            if attempt == 15 {
                return Err(GenerateError::Scene {
                    index,
                    why: "no connected choice for the events outside the cycles".into(),
                });
            }
        }
        self.mark_done(&mut ch, &rest);
        Ok((ch, xis))
    }

    /// One candidate scene.
    pub fn scene(&self, index: usize) -> Result<CandidateScene, GenerateError> {
        let seed = self.options.seed.wrapping_add(index as u64);
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        // A choice can leave a later event without candidates (a dead end found by the
        // pruning after a cycle): start the scene again, further along the same stream.
        let mut last = None;
        for _ in 0..SCENE_ATTEMPTS {
            match self.choose(index, &mut rng) {
                Ok((ch, xis)) => return self.realize(index, seed, &ch, xis, &mut rng),
                Err(e @ GenerateError::Scene { .. }) => last = Some(e),
                Err(e) => return Err(e),
            }
        }
        Err(last.unwrap_or(GenerateError::Scene {
            index,
            why: "no attempt".into(),
        }))
    }

    /// Node sequences and pieces of every character, with the node index of each event's
    /// key frame.
    fn tracks(&self, ch: &Choices) -> Option<Vec<RawTrack>> {
        let mut out = Vec::with_capacity(self.graph.characters.len());
        let edge_of = |c: usize, i: usize, j: usize| {
            (0..self.edges.len()).find(|&e| self.edge_character[e] == c && self.edges[e] == (i, j))
        };
        for (c, seq) in self.graph.sequences.iter().enumerate() {
            let mut nodes: Vec<u32> = Vec::new();
            let mut pieces = Vec::new();
            let mut keys = Vec::new();
            for (k, &n) in seq.iter().enumerate() {
                let ev = &self.graph.events[n];
                let start = nodes.len() as u32;
                if ev.is_idle() {
                    let idle = ch.idle_node[n]?;
                    keys.push((n, nodes.len()));
                    nodes.extend(idle.nodes().map(|f| f as u32));
                    pieces.push(Piece {
                        kind: PieceKind::Idle,
                        start,
                        len: idle.frames as u32,
                    });
                } else {
                    let cand = ch.node[n]?;
                    let clip = clip_for(self.graph, n, c, &cand)?;
                    let (first, key, last) = self.clip_frames(n, clip)?;
                    keys.push((n, nodes.len() + key - first));
                    nodes.extend((first..=last).map(|f| f as u32));
                    pieces.push(Piece {
                        kind: PieceKind::EventClip {
                            event: n,
                            segment: self.segment_of(clip)?.name.clone(),
                        },
                        start,
                        len: (last + 1 - first) as u32,
                    });
                }
                let Some(&next) = seq.get(k + 1) else {
                    continue;
                };
                if ev.is_idle() || self.graph.events[next].is_idle() {
                    continue;
                }
                let e = edge_of(c, n, next)?;
                let a = clip_for(self.graph, n, c, &ch.node[n]?)?;
                let b = clip_for(self.graph, next, c, &ch.node[next]?)?;
                let entry = *self.cascade.entry_index.get(&(a, b))?;
                let pidx = ch.edge_path[e]?;
                let path = self
                    .paths
                    .entries
                    .get(entry as usize)?
                    .paths
                    .get(pidx as usize)?;
                let (_, _, last) = self.clip_frames(n, a)?;
                let pn = path.nodes(last);
                let start = nodes.len() as u32;
                if pn.len() > 2 {
                    nodes.extend(pn[1..pn.len() - 1].iter().map(|&f| f as u32));
                    pieces.push(Piece {
                        kind: PieceKind::ConnectingPath {
                            from: self.paths.events.get(a as usize)?.clone(),
                            to: self.paths.events.get(b as usize)?.clone(),
                            path: pidx,
                        },
                        start,
                        len: (pn.len() - 2) as u32,
                    });
                }
                if let Some(idle) = ch.edge_idle[e]
                    && idle.frames > 0
                {
                    let start = nodes.len() as u32;
                    nodes.extend(idle.nodes().map(|f| f as u32));
                    pieces.push(Piece {
                        kind: PieceKind::Idle,
                        start,
                        len: idle.frames as u32,
                    });
                }
            }
            out.push((nodes, pieces, keys));
        }
        Some(out)
    }

    fn realize(
        &self,
        index: usize,
        seed: u64,
        ch: &Choices,
        xis: Vec<f64>,
        rng: &mut ChaCha8Rng,
    ) -> Result<CandidateScene, GenerateError> {
        let fail = |why: &str| GenerateError::Scene {
            index,
            why: why.to_string(),
        };
        let mut tracks = self.tracks(ch).ok_or_else(|| fail("incomplete choices"))?;
        let h = self.frame_seconds();
        let nc = tracks.len();
        // Interactions: (event, active, a key node, responsive, r key node, pair).
        let mut inter = Vec::new();
        for (n, ev) in self.graph.events.iter().enumerate() {
            let Some(r) = ev.responsive else {
                continue;
            };
            let key = |c: usize| tracks[c].2.iter().find(|(e, _)| *e == n).map(|&(_, k)| k);
            let pair = ch.node[n]
                .and_then(|x| x.pair)
                .and_then(|p| self.pairs.get(p as usize))
                .ok_or_else(|| fail("interaction without a pair"))?;
            let (Some(ka), Some(kr)) = (key(ev.active), key(r)) else {
                return Err(fail("interaction frame missing"));
            };
            inter.push((n, ev.active, ka, r, kr, pair));
        }
        // Place characters along a spanning tree of their interactions.
        let mut local: Vec<Vec<Ground2>> = tracks
            .iter()
            .map(|(nodes, _, _)| {
                let v: Vec<usize> = nodes.iter().map(|&f| f as usize).collect();
                crate::synth::headings(self.db, &v)
            })
            .collect();
        let mut world_from_local: Vec<Option<Ground2>> = vec![None; nc];
        let mut start_time: Vec<f64> = vec![0.0; nc];
        let mut component = 0;
        for root in 0..nc {
            if world_from_local[root].is_some() || tracks[root].0.is_empty() {
                continue;
            }
            let first = local[root].first().copied().unwrap_or_default();
            world_from_local[root] =
                Some(Ground2::new(4.0 * component as f64, 0.0, 0.0).compose(&first.inverse()));
            component += 1;
            let mut grew = true;
            while grew {
                grew = false;
                for &(_, a, ka, r, kr, pair) in &inter {
                    match (world_from_local[a], world_from_local[r]) {
                        (Some(wa), None) => {
                            world_from_local[r] = Some(
                                wa.compose(&local[a][ka])
                                    .compose(&pair.t_ar)
                                    .compose(&local[r][kr].inverse()),
                            );
                            start_time[r] = start_time[a] + (ka as f64 - kr as f64) * h;
                            grew = true;
                        }
                        (None, Some(wr)) => {
                            world_from_local[a] = Some(
                                wr.compose(&local[r][kr])
                                    .compose(&pair.t_ra)
                                    .compose(&local[a][ka].inverse()),
                            );
                            start_time[a] = start_time[r] + (kr as f64 - ka as f64) * h;
                            grew = true;
                        }
                        _ => {}
                    }
                }
            }
        }
        let mut end_time: Vec<f64> = (0..nc)
            .map(|c| start_time[c] + tracks[c].0.len().saturating_sub(1) as f64 * h)
            .collect();
        let busy: Vec<usize> = (0..nc).filter(|&c| !tracks[c].0.is_empty()).collect();
        let t0 = busy
            .iter()
            .map(|&c| start_time[c])
            .fold(f64::INFINITY, f64::min);
        let t1 = busy
            .iter()
            .map(|&c| end_time[c])
            .fold(f64::NEG_INFINITY, f64::max);
        let (t0, t1) = if t0.is_finite() { (t0, t1) } else { (0.0, 4.0) };
        // Pseudo idle nodes at the start and end, and for characters with nothing to do.
        let centre = {
            let mut s = (0.0, 0.0, 0.0);
            for &c in &busy {
                if let (Some(w), Some(l)) = (world_from_local[c], local[c].first()) {
                    let g = w.compose(l);
                    s = (s.0 + g.x, s.1 + g.z, s.2 + 1.0);
                }
            }
            if s.2 > 0.0 {
                (s.0 / s.2, s.1 / s.2)
            } else {
                (0.0, 0.0)
            }
        };
        for c in 0..nc {
            if tracks[c].0.is_empty() {
                let idle = self.sample_idle(rng, t1 - t0);
                let nodes: Vec<u32> = idle.nodes().map(|f| f as u32).collect();
                tracks[c].1.push(Piece {
                    kind: PieceKind::Idle,
                    start: 0,
                    len: idle.frames as u32,
                });
                tracks[c].0 = nodes;
                let v: Vec<usize> = tracks[c].0.iter().map(|&f| f as usize).collect();
                local[c] = crate::synth::headings(self.db, &v);
                let ang = rng.random_range(0.0..std::f64::consts::TAU);
                let (x, z) = (centre.0 + 2.5 * ang.sin(), centre.1 + 2.5 * ang.cos());
                // Face the centre: forward (+Z) towards it.
                let yaw = (centre.0 - x).atan2(centre.1 - z);
                let first = local[c].first().copied().unwrap_or_default();
                world_from_local[c] = Some(Ground2::new(x, z, yaw).compose(&first.inverse()));
                start_time[c] = t0;
                end_time[c] = t0 + (idle.frames.saturating_sub(1)) as f64 * h;
                continue;
            }
            let lead = ((start_time[c] - t0) / h).round() as usize;
            // A character whose last event is a fall stays down (holds its last pose).
            let stays_down = self.graph.sequences[c]
                .last()
                .is_some_and(|&n| self.graph.events[n].verb == "fall-down");
            let tail = if stays_down {
                0
            } else {
                ((t1 - end_time[c]) / h).round() as usize
            };
            if lead > 0 {
                let idle = self.sample_idle(rng, lead as f64 * h);
                let w0 = world_from_local[c]
                    .unwrap_or_default()
                    .compose(&local[c][0]);
                let d = idle.frames;
                let (nodes, pieces, keys) = &mut tracks[c];
                let mut pre: Vec<u32> = idle.nodes().map(|f| f as u32).collect();
                pre.append(nodes);
                *nodes = pre;
                for p in pieces.iter_mut() {
                    p.start += d as u32;
                }
                pieces.insert(
                    0,
                    Piece {
                        kind: PieceKind::Idle,
                        start: 0,
                        len: d as u32,
                    },
                );
                for k in keys.iter_mut() {
                    k.1 += d;
                }
                for x in inter.iter_mut() {
                    if x.1 == c {
                        x.2 += d;
                    }
                    if x.3 == c {
                        x.4 += d;
                    }
                }
                let v: Vec<usize> = nodes.iter().map(|&f| f as usize).collect();
                local[c] = crate::synth::headings(self.db, &v);
                world_from_local[c] = Some(w0.compose(&local[c][d].inverse()));
                start_time[c] -= d as f64 * h;
            }
            if tail > 0 {
                let idle = self.sample_idle(rng, tail as f64 * h);
                let (nodes, pieces, _) = &mut tracks[c];
                pieces.push(Piece {
                    kind: PieceKind::Idle,
                    start: nodes.len() as u32,
                    len: idle.frames as u32,
                });
                nodes.extend(idle.nodes().map(|f| f as u32));
                let v: Vec<usize> = nodes.iter().map(|&f| f as usize).collect();
                local[c] = crate::synth::headings(self.db, &v);
            }
        }
        let original: Vec<Vec<Ground2>> = (0..nc)
            .map(|c| {
                let w = world_from_local[c].unwrap_or_default();
                local[c].iter().map(|l| w.compose(l)).collect()
            })
            .collect();
        let times: Vec<Vec<f64>> = (0..nc)
            .map(|c| {
                (0..tracks[c].0.len())
                    .map(|k| start_time[c] + k as f64 * h)
                    .collect()
            })
            .collect();
        let interactions: Vec<Interaction> = inter
            .iter()
            .map(|&(_, a, ka, r, kr, pair)| Interaction {
                a: FrameRef {
                    character: a,
                    frame: ka,
                },
                b: FrameRef {
                    character: r,
                    frame: kr,
                },
                a_from_b: pair.t_ar,
            })
            .collect();
        let edit = edit_paths(&original, &interactions, &[], &self.options.edit)
            .map_err(|err| GenerateError::Edit { index, err })?;
        let warp = time_warp(&times, &interactions, &self.options.edit)
            .map_err(|err| GenerateError::Edit { index, err })?;
        let mut characters = Vec::with_capacity(nc);
        for (c, (nodes, pieces, keys)) in tracks.into_iter().enumerate() {
            characters.push(CharacterTrack {
                name: self.graph.characters[c].clone(),
                nodes,
                pieces,
                event_frames: keys.iter().map(|&(e, k)| (e as u32, k as u32)).collect(),
                root_path: edit.paths[c].clone(),
                original_path: original[c].clone(),
                times: warp.times[c].clone(),
            });
        }
        let constraints: Vec<SceneConstraint> = inter
            .iter()
            .map(|&(n, a, ka, r, kr, pair)| SceneConstraint {
                event: n,
                active: a,
                responsive: r,
                active_frame: ka as u32,
                responsive_frame: kr as u32,
                t_ar: pair.t_ar,
                active_joint: pair.contact.active_joint.clone(),
                responsive_joint: pair.contact.responsive_joint.clone(),
            })
            .collect();
        let mut scene = CandidateScene {
            index,
            seed,
            characters,
            constraints,
            energies: Energies {
                spatial: edit.energy,
                temporal: warp.energy,
                max_displacement: edit.max_displacement,
                warp_rate: warp.rate,
            },
            residuals: Residuals {
                cycle_xi: xis,
                position: edit.position_residual,
                angle: edit.angle_residual,
                time: warp.residual,
                contact: Vec::new(),
            },
            duration: 0.0,
        };
        let (a, b) = scene.time_span();
        scene.duration = b - a;
        scene.residuals.contact = contact_distances(self.db, &scene)?;
        Ok(scene)
    }

    /// `count` scenes in parallel; `progress` is called once per finished scene.
    pub fn generate(&self, progress: &(dyn Fn() + Sync)) -> Result<SceneSet, GenerateError> {
        let scenes: Result<Vec<CandidateScene>, GenerateError> = (0..self.options.count)
            .into_par_iter()
            .map(|i| {
                let s = self.scene(i);
                progress();
                s
            })
            .collect();
        Ok(SceneSet {
            info: SceneSetInfo {
                graph_name: self.graph.name.clone(),
                characters: self.graph.characters.clone(),
                events: self.graph.events.iter().map(|e| e.id.clone()).collect(),
                db_checksum: self.db.checksum,
                fps: self.db.fps,
                seed: self.options.seed,
                samples_per_cycle: self.options.samples_per_cycle,
            },
            scenes: scenes?,
        })
    }

    /// Transform products and signed durations along both sides (`p`, `p'`) of each cycle,
    /// measured on a scene's root paths (edited, or as placed before editing) and times: equal
    /// sides when every interaction is met; before editing, their ξ is the sampled one.
    pub fn cycle_sides(&self, scene: &CandidateScene, edited: bool) -> Vec<CycleSides> {
        let frame_of = |c: usize, n: usize| -> Option<(Ground2, f64)> {
            let t = scene.characters.get(c)?;
            let k = t.event_frames.iter().find(|(e, _)| *e as usize == n)?.1 as usize;
            let p = if edited {
                &t.root_path
            } else {
                &t.original_path
            };
            let time = if edited {
                *t.times.get(k)?
            } else {
                k as f64 / self.db.fps
            };
            Some((*p.get(k)?, time))
        };
        self.cycles
            .iter()
            .map(|cycle| {
                let edge = |e: usize| -> (Ground2, f64) {
                    let (i, j) = self.edges[e];
                    let c = self.edge_character[e];
                    let off = |n: usize| -> Ground2 {
                        if self.graph.events[n].responsive == Some(c) {
                            scene
                                .constraints
                                .iter()
                                .find(|x| x.event == n)
                                .map_or(Ground2::IDENTITY, |x| x.t_ar)
                        } else {
                            Ground2::IDENTITY
                        }
                    };
                    match (frame_of(c, i), frame_of(c, j)) {
                        (Some((a, ta)), Some((b, tb))) => (
                            off(i).compose(&a.relative(&b)).compose(&off(j).inverse()),
                            tb - ta,
                        ),
                        _ => (Ground2::IDENTITY, f64::NAN),
                    }
                };
                let (l, lt) = crate::cycles::walk_product(&cycle.free, edge);
                let (r, rt) = crate::cycles::walk_product(&cycle.shared, edge);
                CycleSides {
                    free: (l, lt),
                    shared: (r, rt),
                }
            })
            .collect()
    }
}

/// Transform and duration along the free and the shared side of a cycle.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CycleSides {
    pub free: (Ground2, f64),
    pub shared: (Ground2, f64),
}

impl CycleSides {
    /// ξ between the sides (Eq. 4.3).
    pub fn xi(&self) -> f64 {
        crate::cycles::xi(&self.free.0, self.free.1, &self.shared.0, self.shared.1)
    }

    /// `p'⁻¹ p` (the identity when the cycle closes) and the time difference.
    pub fn mismatch(&self) -> (Ground2, f64) {
        (
            self.shared.0.relative(&self.free.0),
            self.free.1 - self.shared.1,
        )
    }
}

/// A character's frames, pieces and `(event, key node)` before placement.
type RawTrack = (Vec<u32>, Vec<Piece>, Vec<(usize, usize)>);

/// Nodes of a cycle in walk order (start, along `p` to end, back along `p'`).
fn walk_nodes(cycle: &Cycle, edges: &[(usize, usize)]) -> Vec<usize> {
    let mut out = vec![cycle.start];
    let mut v = cycle.start;
    for s in &cycle.free {
        let (a, b) = edges[s.edge];
        v = if a == v { b } else { a };
        out.push(v);
    }
    let mut v = cycle.start;
    let mut back = Vec::new();
    for s in &cycle.shared {
        let (a, b) = edges[s.edge];
        v = if a == v { b } else { a };
        back.push(v);
    }
    out.extend(back.into_iter().rev());
    let mut seen = std::collections::HashSet::new();
    out.retain(|x| seen.insert(*x));
    out
}

/// Effector-to-target distance of every constraint on the output poses (m). Only the poses
/// the constraint times interpolate are assembled (the same values as from whole
/// [`placed_poses`], which is used when a pose is missing).
pub fn contact_distances(db: &MotionDb, scene: &CandidateScene) -> Result<Vec<f64>, GenerateError> {
    let scene_err = |e: crate::scene::SceneError| GenerateError::Scene {
        index: scene.index,
        why: e.to_string(),
    };
    // Nodes and heading frames of every character (checked like `placed_poses`).
    let tracks: Vec<(Vec<usize>, Vec<Ground2>)> = scene
        .characters
        .iter()
        .map(|t| {
            let nodes = checked_nodes(db, t, scene.index)?;
            let frames = if scene.constraints.iter().any(|c| {
                scene
                    .characters
                    .get(c.active)
                    .is_some_and(|x| std::ptr::eq(x, t))
                    || scene
                        .characters
                        .get(c.responsive)
                        .is_some_and(|x| std::ptr::eq(x, t))
            }) {
                crate::synth::headings(db, &nodes)
            } else {
                Vec::new()
            };
            Ok((nodes, frames))
        })
        .collect::<Result<_, crate::scene::SceneError>>()
        .map_err(scene_err)?;
    let mut whole: Vec<Option<Vec<skeleton::Pose>>> = vec![None; scene.characters.len()];
    let mut pose_at = |c: usize, time: f64| -> Result<Option<skeleton::Pose>, GenerateError> {
        let (Some(t), Some((nodes, frames))) = (scene.characters.get(c), tracks.get(c)) else {
            return Ok(None);
        };
        if let Some(p) = placed_sample_at(db, t, nodes, frames, time) {
            return Ok(Some(p));
        }
        if whole[c].is_none() {
            whole[c] = Some(placed_poses(db, t, scene.index).map_err(scene_err)?);
        }
        Ok(whole[c].as_ref().map(|p| sample_at(p, &t.times, time)))
    };
    let mut out = Vec::with_capacity(scene.constraints.len());
    for c in &scene.constraints {
        let (Some(ta), Some(_)) = (
            scene.characters.get(c.active),
            scene.characters.get(c.responsive),
        ) else {
            continue;
        };
        let Some(&time) = ta.times.get(c.active_frame as usize) else {
            continue;
        };
        let (Some(a), Some(r)) = (pose_at(c.active, time)?, pose_at(c.responsive, time)?) else {
            continue;
        };
        let (Some(ja), Some(jr)) = (
            db.skeleton.find(&c.active_joint),
            db.skeleton.find(&c.responsive_joint),
        ) else {
            continue;
        };
        let xa = skeleton::joint_positions(&db.skeleton, &a);
        let xr = skeleton::joint_positions(&db.skeleton, &r);
        if let (Some(p), Some(q)) = (xa.get(ja), xr.get(jr)) {
            out.push((*p - *q).length());
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_long_idle_stretch_loops_its_run() {
        let c = IdleChoice {
            start: 12,
            frames: 7,
            run_start: 10,
            run_len: 4,
        };
        // Frames 12, 13, then back to the run's start 10..13, then 10 again.
        let v: Vec<usize> = c.nodes().collect();
        assert_eq!(v, vec![12, 13, 10, 11, 12, 13, 10]);
        let short = IdleChoice { frames: 2, ..c };
        assert_eq!(short.nodes().collect::<Vec<_>>(), vec![12, 13]);
        let none = IdleChoice { frames: 0, ..c };
        assert_eq!(none.nodes().count(), 0);
    }

    #[test]
    fn quantile_picks_the_ranked_value() {
        let mut v = vec![5, 1, 9, 3, 7];
        assert_eq!(quantile(&mut v, 0.0), 1.0);
        assert_eq!(quantile(&mut v, 0.5), 5.0);
        assert_eq!(quantile(&mut v, 0.9), 9.0);
        assert_eq!(quantile(&mut [], 0.9), 0.0);
    }
}
