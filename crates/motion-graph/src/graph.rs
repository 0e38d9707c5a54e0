//! The motion graph (Lee et al. 2002; Kovar et al. 2002; thesis §4.2): nodes are database frames,
//! edges are the natural frame-to-frame successions plus transitions `a → b` where the window of
//! frames that would follow `a` resembles the window starting at `b`.
//!
//! Frame distance: the joint positions and velocities of a window of frames, expressed in the
//! ground heading frame of the window's first frame (so it is invariant to where on the floor and
//! which way the character faces), mean squared over joints and samples. Candidates come from a
//! k-d tree on a PCA projection of these window features; the projection is onto orthonormal
//! axes, so it never overestimates a distance and the radius search misses no pair under the
//! threshold. Transitions are the local minima of the distance over both frame indices.
//! The graph is then pruned to its largest strongly connected component.

use crate::db::MotionDb;
use crate::ground::Ground2;
use crate::labels::Segment;
use glam::DVec3;
use kiddo::SquaredEuclidean;
use kiddo::immutable::float::kdtree::ImmutableKdTree;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::collections::HashMap;

/// Dimensions of the PCA projection searched by the k-d tree.
pub const PCA_DIMS: usize = 16;

/// Nearest windows examined per frame when reconnecting isolated event clips.
const NEIGHBOURS: std::num::NonZeroUsize = match std::num::NonZeroUsize::new(64) {
    Some(k) => k,
    None => std::num::NonZeroUsize::MIN,
};

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct GraphOptions {
    /// Comparison and blend window (frames; 0.2 s at 30 fps).
    pub window: usize,
    /// Largest mean squared point distance of a transition (m²).
    pub threshold: f64,
    /// Weight of squared velocity differences ((m/s)² → m²): a time scale squared (s²).
    pub velocity_weight: f64,
    /// Transitions within one trial must jump at least this many frames.
    pub min_jump: usize,
    /// Threshold factor for the extra transitions that reconnect isolated event clips.
    pub repair_factor: f64,
    /// How far before an isolated clip's start and after its end a reconnecting branch may be.
    pub repair_seconds: f64,
}

impl Default for GraphOptions {
    fn default() -> Self {
        Self {
            window: 6,
            threshold: 0.008,
            velocity_weight: 0.01,
            min_jump: 30,
            repair_factor: 4.0,
            repair_seconds: 1.5,
        }
    }
}

/// A branch of the graph: after frame `from`, play frame `to` next (blended over the window).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Transition {
    pub from: u32,
    pub to: u32,
    /// Window distance (m²).
    pub cost: f32,
}

/// How a frame takes part in labelled clips.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum FrameClass {
    /// Not in an event clip: filler for connecting paths.
    Idle,
    /// First frame of an event clip (may enter by a transition).
    EventStart,
    /// Last frame of an event clip (may leave by a transition).
    EventEnd,
    /// Inside an event clip: played through, no branches.
    EventInterior,
}

/// Per-frame class for the event segments (global frame indices).
pub fn frame_classes(db: &MotionDb, segments: &[Segment]) -> Vec<FrameClass> {
    let mut class = vec![FrameClass::Idle; db.total_frames()];
    for s in segments.iter().filter(|s| s.is_event()) {
        let (a, b) = (db.global(s.clip, s.first), db.global(s.clip, s.last));
        for (k, c) in class.iter_mut().enumerate().take(b + 1).skip(a) {
            *c = if k == a {
                FrameClass::EventStart
            } else if k == b {
                FrameClass::EventEnd
            } else {
                FrameClass::EventInterior
            };
        }
    }
    class
}

#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct GraphStats {
    pub frames: usize,
    pub candidate_pairs: usize,
    pub transitions_before_pruning: usize,
    pub scc_frames: usize,
    pub scc_transitions: usize,
    pub repair_transitions: usize,
    /// Largest window distance among the reconnecting branches kept in the graph (m²).
    pub repair_max_cost: f32,
    /// Mean out-degree of graph nodes (natural successor plus transitions).
    pub mean_branching: f64,
    pub scc_minutes: f64,
    /// Event clips (by name) not in the pruned graph.
    pub lost_event_clips: Vec<String>,
}

/// The pruned motion graph.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct MotionGraph {
    pub options: GraphOptions,
    pub fps: f64,
    /// Per global frame: in the largest strongly connected component.
    pub in_graph: Vec<bool>,
    /// Per global frame: last frame of its trial (no natural successor).
    pub clip_last: Vec<bool>,
    pub class: Vec<FrameClass>,
    /// Transitions inside the component, sorted by `from`.
    pub transitions: Vec<Transition>,
    /// `transitions[out_start[f]..out_start[f+1]]` leave frame `f`.
    pub out_start: Vec<u32>,
    pub stats: GraphStats,
}

impl MotionGraph {
    pub fn frames(&self) -> usize {
        self.in_graph.len()
    }

    pub fn out(&self, f: usize) -> &[Transition] {
        let (a, b) = (
            self.out_start.get(f).copied().unwrap_or(0) as usize,
            self.out_start.get(f + 1).copied().unwrap_or(0) as usize,
        );
        self.transitions.get(a..b).unwrap_or(&[])
    }

    /// The natural successor of `f` inside the graph.
    pub fn next(&self, f: usize) -> Option<usize> {
        (!self.clip_last.get(f).copied().unwrap_or(true)
            && self.in_graph.get(f + 1).copied().unwrap_or(false))
        .then_some(f + 1)
    }

    /// Every successor of `f` (natural first), each with whether it is a branch.
    pub fn successors(&self, f: usize) -> impl Iterator<Item = (usize, bool)> + '_ {
        self.next(f)
            .map(|n| (n, false))
            .into_iter()
            .chain(self.out(f).iter().map(|t| (t.to as usize, true)))
    }
}

/// Window features of every frame whose window fits in its clip (`None` elsewhere).
pub struct WindowFeatures {
    pub dim: usize,
    /// `frames × dim`, zero rows where `valid` is false.
    pub data: Vec<f32>,
    pub valid: Vec<bool>,
}

impl WindowFeatures {
    pub fn row(&self, f: usize) -> Option<&[f32]> {
        if !self.valid.get(f).copied().unwrap_or(false) {
            return None;
        }
        self.data.get(f * self.dim..(f + 1) * self.dim)
    }

    /// Squared distance of two rows (the transition distance, m²).
    pub fn distance(&self, a: usize, b: usize) -> Option<f32> {
        let (ra, rb) = (self.row(a)?, self.row(b)?);
        Some(ra.iter().zip(rb).map(|(x, y)| (x - y) * (x - y)).sum())
    }
}

/// Sample offsets inside a window.
fn samples(window: usize) -> [usize; 3] {
    let w = window.max(1);
    [0, w / 2, w - 1]
}

/// Builds the window feature of every frame.
pub fn window_features(db: &MotionDb, opts: &GraphOptions) -> Option<WindowFeatures> {
    let key = db.key_joints()?;
    let joints = key.distance_joints();
    let j = db.joint_count();
    let offsets = samples(opts.window);
    let dim = offsets.len() * joints.len() * 6;
    let norm = 1.0 / ((offsets.len() * joints.len()) as f64).sqrt();
    let wv = opts.velocity_weight.sqrt() * norm;
    let n = db.total_frames();
    let mut data = vec![0f32; n * dim];
    let mut valid = vec![false; n];
    let rows: Vec<(usize, usize)> = (0..db.clips.len())
        .flat_map(|c| (0..db.clips[c].frame_count()).map(move |f| (c, f)))
        .collect();
    data.par_chunks_mut(dim)
        .zip(valid.par_iter_mut())
        .zip(rows.par_iter())
        .for_each(|((row, ok), &(c, f))| {
            let clip = &db.clips[c];
            if f + opts.window.max(1) > clip.frame_count() {
                return;
            }
            let inv = clip.heading[f].inverse();
            let mut k = 0;
            for &s in &offsets {
                for &joint in &joints {
                    let p = inv.transform_point(clip.position(f + s, joint, j)) * norm;
                    let v = inv.transform_vector(clip.velocity(f + s, joint, j)) * wv;
                    for x in [p.x, p.y, p.z, v.x, v.y, v.z] {
                        row[k] = x as f32;
                        k += 1;
                    }
                }
            }
            *ok = true;
        });
    Some(WindowFeatures { dim, data, valid })
}

/// Principal axes of the valid rows: mean and `PCA_DIMS` orthonormal directions.
fn pca(features: &WindowFeatures) -> (Vec<f64>, Vec<Vec<f64>>) {
    let dim = features.dim;
    let rows: Vec<&[f32]> = (0..features.valid.len())
        .filter_map(|f| features.row(f))
        .collect();
    let count = rows.len().max(1) as f64;
    let mut mean = vec![0.0; dim];
    for r in &rows {
        for (m, &x) in mean.iter_mut().zip(r.iter()) {
            *m += x as f64;
        }
    }
    for m in &mut mean {
        *m /= count;
    }
    // Covariance by parallel chunks of rows.
    let cov = rows
        .par_chunks(256)
        .map(|chunk| {
            let mut c = vec![0.0f64; dim * dim];
            let mut centred = vec![0.0f64; dim];
            for r in chunk {
                for (k, x) in centred.iter_mut().enumerate() {
                    *x = r[k] as f64 - mean[k];
                }
                for a in 0..dim {
                    let ca = centred[a];
                    let row = &mut c[a * dim..(a + 1) * dim];
                    for (b, cb) in row.iter_mut().enumerate().skip(a) {
                        *cb += ca * centred[b];
                    }
                }
            }
            c
        })
        .reduce(
            || vec![0.0f64; dim * dim],
            |mut a, b| {
                for (x, y) in a.iter_mut().zip(b) {
                    *x += y;
                }
                a
            },
        );
    let m = nalgebra::DMatrix::from_fn(dim, dim, |a, b| {
        let (lo, hi) = if a <= b { (a, b) } else { (b, a) };
        cov[lo * dim + hi] / count
    });
    let eig = m.symmetric_eigen();
    let mut order: Vec<usize> = (0..dim).collect();
    order.sort_by(|&a, &b| eig.eigenvalues[b].total_cmp(&eig.eigenvalues[a]));
    let axes = order
        .iter()
        .take(PCA_DIMS)
        .map(|&k| eig.eigenvectors.column(k).iter().copied().collect())
        .collect();
    (mean, axes)
}

fn project(row: &[f32], mean: &[f64], axes: &[Vec<f64>]) -> [f32; PCA_DIMS] {
    let mut out = [0f32; PCA_DIMS];
    for (o, axis) in out.iter_mut().zip(axes) {
        let mut s = 0.0;
        for ((&x, &m), &a) in row.iter().zip(mean).zip(axis) {
            s += (x as f64 - m) * a;
        }
        *o = s as f32;
    }
    out
}

/// The k-d tree over the PCA projection of every valid window feature.
pub struct WindowIndex {
    /// Frames with a window feature; the tree's items index into this list.
    pub valid: Vec<usize>,
    pub points: Vec<[f32; PCA_DIMS]>,
    pub tree: ImmutableKdTree<f32, u32, PCA_DIMS, 32>,
}

impl WindowIndex {
    pub fn new(features: &WindowFeatures) -> Option<Self> {
        let (mean, axes) = pca(features);
        let valid: Vec<usize> = (0..features.valid.len())
            .filter(|&f| features.valid[f])
            .collect();
        if valid.is_empty() {
            return None;
        }
        let points: Vec<[f32; PCA_DIMS]> = valid
            .par_iter()
            .map(|&f| {
                features
                    .row(f)
                    .map_or([0.0; PCA_DIMS], |r| project(r, &mean, &axes))
            })
            .collect();
        let tree = ImmutableKdTree::new_from_slice(&points);
        Some(Self {
            valid,
            points,
            tree,
        })
    }

    /// Every ordered pair `(i, j)` of windows with distance ≤ `threshold` that `keep` accepts,
    /// with its distance: radius search in the projection (never an overestimate), then the
    /// exact distance.
    pub fn pairs_within<F>(
        &self,
        features: &WindowFeatures,
        threshold: f32,
        keep: &F,
    ) -> Vec<(u32, u32, f32)>
    where
        F: Fn(usize, usize) -> bool + Sync,
    {
        self.valid
            .par_iter()
            .zip(self.points.par_iter())
            .flat_map_iter(|(&i, q)| {
                self.tree
                    .within_unsorted::<SquaredEuclidean>(q, threshold)
                    .into_iter()
                    .filter_map(|nb| {
                        let j = *self.valid.get(nb.item as usize)?;
                        if !keep(i, j) {
                            return None;
                        }
                        let d = features.distance(i, j)?;
                        (d <= threshold).then_some((i as u32, j as u32, d))
                    })
                    .collect::<Vec<_>>()
            })
            .collect()
    }
}

/// Which frames may start and end a branch.
fn may_leave(class: FrameClass) -> bool {
    matches!(class, FrameClass::Idle | FrameClass::EventEnd)
}
fn may_enter(class: FrameClass) -> bool {
    matches!(class, FrameClass::Idle | FrameClass::EventStart)
}

/// Builds the motion graph of `db` with the event `segments` kept unbranched inside.
pub fn build_graph(db: &MotionDb, segments: &[Segment], opts: &GraphOptions) -> MotionGraph {
    let n = db.total_frames();
    let class = frame_classes(db, segments);
    let mut clip_last = vec![false; n];
    let mut clip_of = vec![0u32; n];
    for (c, clip) in db.clips.iter().enumerate() {
        let s = db.global(c, 0);
        for f in 0..clip.frame_count() {
            clip_of[s + f] = c as u32;
        }
        if let Some(last) = clip_last.get_mut(s + clip.frame_count().saturating_sub(1)) {
            *last = true;
        }
    }
    let empty = || MotionGraph {
        options: opts.clone(),
        fps: db.fps,
        in_graph: vec![false; n],
        clip_last: clip_last.clone(),
        class: class.clone(),
        transitions: vec![],
        out_start: vec![0; n + 1],
        stats: GraphStats {
            frames: n,
            ..Default::default()
        },
    };
    let Some(features) = window_features(db, opts) else {
        return empty();
    };
    let Some(index) = WindowIndex::new(&features) else {
        return empty();
    };
    let (valid, points) = (&index.valid, &index.points);
    let threshold = opts.threshold as f32;
    // A pair (i, j) stands for the branch (i − 1) → j: the window after i − 1 against j's.
    let pair_ok = |i: usize, j: usize| {
        i >= 1
            && clip_of[i] == clip_of[i - 1]
            && (clip_of[i] != clip_of[j] || i.abs_diff(j) >= opts.min_jump)
            && may_leave(class[i - 1])
            && may_enter(class[j])
    };
    let pairs = index.pairs_within(&features, threshold, &pair_ok);
    let candidate_pairs = pairs.len();
    let lookup: HashMap<(u32, u32), f32> = pairs.iter().map(|&(i, j, d)| ((i, j), d)).collect();
    let mut transitions: Vec<Transition> = pairs
        .par_iter()
        .filter(|&&(i, j, d)| {
            for di in -1i64..=1 {
                for dj in -1i64..=1 {
                    if di == 0 && dj == 0 {
                        continue;
                    }
                    let (ni, nj) = (i as i64 + di, j as i64 + dj);
                    if ni < 0 || nj < 0 {
                        continue;
                    }
                    let (ni, nj) = (ni as u32, nj as u32);
                    if clip_of.get(ni as usize) != Some(&clip_of[i as usize])
                        || clip_of.get(nj as usize) != Some(&clip_of[j as usize])
                    {
                        continue;
                    }
                    if let Some(&dn) = lookup.get(&(ni, nj))
                        && (dn < d || (dn == d && (ni, nj) < (i, j)))
                    {
                        return false;
                    }
                }
            }
            true
        })
        .map(|&(i, j, d)| Transition {
            from: i - 1,
            to: j,
            cost: d,
        })
        .collect();
    drop(lookup);
    let transitions_before = transitions.len();
    let mut in_graph = largest_scc(n, &clip_last, &transitions);
    // Reconnect event clips left outside with the best branches under a relaxed threshold.
    let lost: Vec<&Segment> = lost_events(db, segments, &in_graph);
    let mut repair = Vec::new();
    let relaxed = (opts.threshold * opts.repair_factor) as f32;
    let valid_index: HashMap<usize, usize> =
        valid.iter().enumerate().map(|(k, &f)| (f, k)).collect();
    let reach = (opts.repair_seconds * db.fps).round() as usize;
    // Windows a reconnecting branch may land on or leave from: inside the component, with the
    // previous frame inside too (a separate tree, so the nearest are all candidates).
    let anchors: Vec<usize> = valid
        .iter()
        .copied()
        .filter(|&f| f >= 1 && in_graph[f] && in_graph[f - 1] && clip_of[f] == clip_of[f - 1])
        .collect();
    let anchor_points: Vec<[f32; PCA_DIMS]> = anchors
        .iter()
        .filter_map(|f| valid_index.get(f).and_then(|&k| points.get(k)).copied())
        .collect();
    let anchor_tree: ImmutableKdTree<f32, u32, PCA_DIMS, 32> =
        ImmutableKdTree::new_from_slice(&anchor_points);
    // Best branch `(i − 1) → j` with the window pair (i, j), the other end an anchor.
    let best = |windows: &[usize], entering: bool| -> Option<(f32, usize, usize)> {
        if anchors.is_empty() {
            return None;
        }
        windows
            .par_iter()
            .filter_map(|&w| {
                let q = points.get(*valid_index.get(&w)?)?;
                anchor_tree
                    .nearest_n::<SquaredEuclidean>(q, NEIGHBOURS)
                    .into_iter()
                    .filter_map(|nb| {
                        let other = *anchors.get(nb.item as usize)?;
                        let (i, j) = if entering { (other, w) } else { (w, other) };
                        if !pair_ok(i, j) {
                            return None;
                        }
                        Some((features.distance(i, j)?, i - 1, j))
                    })
                    .min_by(|a, b| a.0.total_cmp(&b.0))
            })
            .min_by(|a, b| a.0.total_cmp(&b.0))
    };
    for s in &lost {
        let (start, end) = (db.global(s.clip, s.first), db.global(s.clip, s.last));
        // Leave from the end frame or an idle frame after it (window starts one frame later).
        let mut exits = vec![end + 1];
        let mut f = end + 1;
        while exits.len() < reach && f + 1 < n && !clip_last[f] && class[f] == FrameClass::Idle {
            f += 1;
            exits.push(f);
        }
        // Enter the start frame or an idle frame before it.
        let mut entries = vec![start];
        let mut f = start;
        while entries.len() < reach
            && f > 0
            && !clip_last[f - 1]
            && class[f - 1] == FrameClass::Idle
        {
            f -= 1;
            entries.push(f);
        }
        let out = best(&exits, false);
        let inn = best(&entries, true);
        // Each side on its own: a clip may reach the component through a neighbouring clip
        // (a fall through the lying frames to the get-up, which has the exit).
        if let Some((d, a, j)) = out
            && d <= relaxed
        {
            repair.push(Transition {
                from: a as u32,
                to: j as u32,
                cost: d,
            });
        }
        if let Some((d, i, b)) = inn
            && d <= relaxed
        {
            repair.push(Transition {
                from: i as u32,
                to: b as u32,
                cost: d,
            });
        }
    }
    let repair_list = repair.clone();
    if !repair.is_empty() {
        transitions.extend(repair);
        in_graph = largest_scc(n, &clip_last, &transitions);
    }
    transitions.retain(|t| in_graph[t.from as usize] && in_graph[t.to as usize]);
    transitions.sort_by_key(|t| (t.from, t.to));
    let mut out_start = vec![0u32; n + 1];
    for t in &transitions {
        out_start[t.from as usize + 1] += 1;
    }
    for f in 0..n {
        out_start[f + 1] += out_start[f];
    }
    let scc_frames = in_graph.iter().filter(|&&b| b).count();
    let mut graph = MotionGraph {
        options: opts.clone(),
        fps: db.fps,
        in_graph,
        clip_last,
        class,
        transitions,
        out_start,
        stats: GraphStats::default(),
    };
    let edges: usize = (0..n)
        .filter(|&f| graph.in_graph[f])
        .map(|f| graph.successors(f).count())
        .sum();
    let lost_names = lost_events(db, segments, &graph.in_graph)
        .iter()
        .map(|s| s.name.clone())
        .collect();
    graph.stats = GraphStats {
        frames: n,
        candidate_pairs,
        transitions_before_pruning: transitions_before,
        scc_frames,
        scc_transitions: graph.transitions.len(),
        repair_transitions: repair_list
            .iter()
            .filter(|t| graph.in_graph[t.from as usize] && graph.in_graph[t.to as usize])
            .count(),
        repair_max_cost: repair_list
            .iter()
            .filter(|t| graph.in_graph[t.from as usize] && graph.in_graph[t.to as usize])
            .map(|t| t.cost)
            .fold(0.0, f32::max),
        mean_branching: edges as f64 / scc_frames.max(1) as f64,
        scc_minutes: scc_frames as f64 / db.fps / 60.0,
        lost_event_clips: lost_names,
    };
    graph
}

fn lost_events<'a>(db: &MotionDb, segments: &'a [Segment], in_graph: &[bool]) -> Vec<&'a Segment> {
    segments
        .iter()
        .filter(|s| s.is_event())
        .filter(|s| {
            (s.first..=s.last)
                .any(|f| !in_graph.get(db.global(s.clip, f)).copied().unwrap_or(false))
        })
        .collect()
}

/// Membership of the largest strongly connected component (natural edges plus transitions).
pub fn largest_scc(n: usize, clip_last: &[bool], transitions: &[Transition]) -> Vec<bool> {
    let mut g = petgraph::graph::DiGraph::<(), ()>::with_capacity(n, n + transitions.len());
    for _ in 0..n {
        g.add_node(());
    }
    for (f, &last) in clip_last.iter().enumerate().take(n.saturating_sub(1)) {
        if !last {
            g.add_edge((f as u32).into(), ((f + 1) as u32).into(), ());
        }
    }
    for t in transitions {
        g.add_edge(t.from.into(), t.to.into(), ());
    }
    let comps = petgraph::algo::tarjan_scc(&g);
    let mut member = vec![false; n];
    if let Some(best) = comps.iter().max_by_key(|c| c.len()) {
        for v in best {
            member[v.index()] = true;
        }
    }
    member
}

/// The root heading frame of global frame `f`.
pub fn heading(db: &MotionDb, f: usize) -> Ground2 {
    let (c, k) = db.locate(f);
    db.clips
        .get(c)
        .and_then(|clip| clip.heading.get(k).copied())
        .unwrap_or_default()
}

/// Heading change of the step after frame `f` (natural or branch alike: a branch places the
/// new clip where the old one's next frame would have been).
pub fn step_delta(db: &MotionDb, f: usize) -> Ground2 {
    let (c, k) = db.locate(f);
    match db.clips.get(c) {
        Some(clip) if k + 1 < clip.frame_count() => clip.heading[k].relative(&clip.heading[k + 1]),
        _ => Ground2::IDENTITY,
    }
}

/// Position of joint `joint` at global frame `f` in that frame's heading frame.
pub fn local_position(db: &MotionDb, f: usize, joint: usize) -> DVec3 {
    let (c, k) = db.locate(f);
    match db.clips.get(c) {
        Some(clip) => {
            clip.heading[k]
                .inverse()
                .transform_point(clip.position(k, joint, db.joint_count()))
        }
        None => DVec3::ZERO,
    }
}
