//! The connecting-path table (thesis §4.3.1): for every ordered pair of event clips
//! `(e_i, e_j)`, up to `max_paths` distinct paths through the idle part of the motion graph from
//! the last frame of `e_i` to the first frame of `e_j` that take at most `max_seconds`, found in
//! order of increasing number of branches (then duration), each with its ground transform `T`
//! (where `e_j` starts, seen from where `e_i` ends) and its duration.

use crate::db::MotionDb;
use crate::graph::{FrameClass, MotionGraph, step_delta};
use crate::ground::Ground2;
use crate::labels::Segment;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::collections::{HashMap, VecDeque};

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PathOptions {
    pub max_paths: usize,
    pub max_seconds: f64,
    /// Give up deepening past this many branches.
    pub max_branches: usize,
    /// Search steps allowed per source clip and branch count (bounds the enumeration).
    pub visit_budget: usize,
}

impl Default for PathOptions {
    fn default() -> Self {
        Self {
            max_paths: 300,
            max_seconds: 4.0,
            max_branches: 6,
            visit_budget: 500_000,
        }
    }
}

/// One connecting path.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ConnectingPath {
    /// Branches taken, in order: `(step, to)`: at step `step` (1-based) the path jumps to
    /// global frame `to` instead of the natural successor.
    pub branches: Vec<(u32, u32)>,
    /// Frame steps from the end of `e_i` to the start of `e_j`.
    pub steps: u32,
    /// Where `e_j`'s first frame stands, seen from `e_i`'s last frame.
    pub transform: Ground2,
}

impl ConnectingPath {
    pub fn duration(&self, fps: f64) -> f64 {
        self.steps as f64 / fps
    }

    /// Global frames from `start` (the end of `e_i`) through the branches to the end.
    pub fn nodes(&self, start: usize) -> Vec<usize> {
        let mut out = vec![start];
        let mut f = start;
        let mut next_branch = 0;
        for step in 1..=self.steps {
            f = match self.branches.get(next_branch) {
                Some(&(s, to)) if s == step => {
                    next_branch += 1;
                    to as usize
                }
                _ => f + 1,
            };
            out.push(f);
        }
        out
    }
}

/// Paths from event clip `from` to event clip `to` (indices into the event list).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PathEntry {
    pub from: u32,
    pub to: u32,
    pub paths: Vec<ConnectingPath>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PathTable {
    pub options: PathOptions,
    pub fps: f64,
    /// Event clip names; `entries` index into this list.
    pub events: Vec<String>,
    /// `(first, last)` global frames of each event clip.
    pub event_frames: Vec<(u32, u32)>,
    pub entries: Vec<PathEntry>,
    /// Event clips with no outgoing or no incoming path.
    pub isolated: Vec<String>,
}

impl PathTable {
    pub fn path_count(&self) -> usize {
        self.entries.iter().map(|e| e.paths.len()).sum()
    }

    pub fn get(&self, from: usize, to: usize) -> Option<&PathEntry> {
        self.entries
            .iter()
            .find(|e| e.from as usize == from && e.to as usize == to)
    }
}

/// Fewest frame steps from each frame to any event start through idle frames (`u32::MAX`
/// where none within `limit`).
/// Predecessors of every frame, each with whether the edge is a branch.
fn predecessors(graph: &MotionGraph) -> Vec<Vec<(u32, bool)>> {
    let n = graph.frames();
    let mut preds: Vec<Vec<(u32, bool)>> = vec![Vec::new(); n];
    for f in 0..n {
        if !graph.in_graph[f] {
            continue;
        }
        for (g, branch) in graph.successors(f) {
            preds[g].push((f as u32, branch));
        }
    }
    preds
}

fn steps_to_event_start(
    graph: &MotionGraph,
    preds: &[Vec<(u32, bool)>],
    limit: u32,
    starts: &[usize],
) -> Vec<u32> {
    let n = graph.frames();
    let mut dist = vec![u32::MAX; n];
    let mut queue = VecDeque::new();
    for &f in starts {
        if graph.in_graph[f] && dist[f] != 0 {
            dist[f] = 0;
            queue.push_back(f);
        }
    }
    while let Some(f) = queue.pop_front() {
        if dist[f] >= limit {
            continue;
        }
        for &(p, _) in &preds[f] {
            let p = p as usize;
            if graph.class[p] == FrameClass::Idle && dist[p] == u32::MAX {
                dist[p] = dist[f] + 1;
                queue.push_back(p);
            }
        }
    }
    dist
}

/// Fewest branches from each frame to any event start through idle frames (0-1 BFS on the
/// reversed graph; `u32::MAX` where none).
fn branches_to_event_start(
    graph: &MotionGraph,
    preds: &[Vec<(u32, bool)>],
    starts: &[usize],
) -> Vec<u32> {
    let n = graph.frames();
    let mut dist = vec![u32::MAX; n];
    let mut deque = VecDeque::new();
    for &f in starts {
        if graph.in_graph[f] && dist[f] != 0 {
            dist[f] = 0;
            deque.push_back(f);
        }
    }
    while let Some(f) = deque.pop_front() {
        for &(p, branch) in &preds[f] {
            let p = p as usize;
            if graph.class[p] != FrameClass::Idle {
                continue;
            }
            let d = dist[f] + u32::from(branch);
            if d < dist[p] {
                dist[p] = d;
                if branch {
                    deque.push_back(p);
                } else {
                    deque.push_front(p);
                }
            }
        }
    }
    dist
}

struct Search<'a> {
    db: &'a MotionDb,
    graph: &'a MotionGraph,
    h: &'a [u32],
    b: &'a [u32],
    start_of: &'a HashMap<usize, Vec<usize>>,
    max_steps: u32,
    branches_wanted: usize,
    visits: usize,
    budget: usize,
    /// Per target event: found paths at this branch count.
    found: HashMap<usize, Vec<ConnectingPath>>,
    full: &'a [bool],
    trail: Vec<(u32, u32)>,
}

impl Search<'_> {
    fn dfs(&mut self, f: usize, steps: u32, m: Ground2) {
        self.visits += 1;
        if self.visits > self.budget {
            return;
        }
        if steps > 0
            && let Some(targets) = self.start_of.get(&f)
        {
            // An event start ends the path (full targets included: paths never pass one).
            if self.trail.len() == self.branches_wanted {
                for &t in targets {
                    if !self.full[t] {
                        self.found.entry(t).or_default().push(ConnectingPath {
                            branches: self.trail.clone(),
                            steps,
                            transform: m,
                        });
                    }
                }
            }
            return;
        }
        if steps > 0 && self.graph.class[f] != FrameClass::Idle {
            return;
        }
        let next_m = m.compose(&step_delta(self.db, f));
        let left = self.max_steps - steps;
        let budget = (self.branches_wanted - self.trail.len()) as u32;
        if let Some(g) = self.graph.next(f)
            && self.h[g] < left
            && self.b[g] <= budget
            && self.admissible(g)
        {
            self.dfs(g, steps + 1, next_m);
        }
        if self.trail.len() < self.branches_wanted {
            for t in self.graph.out(f) {
                let g = t.to as usize;
                if self.h[g] < left && self.b[g] < budget && self.admissible(g) {
                    self.trail.push((steps + 1, t.to));
                    self.dfs(g, steps + 1, next_m);
                    self.trail.pop();
                }
            }
        }
    }

    fn admissible(&self, g: usize) -> bool {
        matches!(
            self.graph.class[g],
            FrameClass::Idle | FrameClass::EventStart
        )
    }
}

/// Builds the table for the event `segments` over `graph` (sources in parallel).
pub fn build_path_table(
    db: &MotionDb,
    graph: &MotionGraph,
    segments: &[Segment],
    opts: &PathOptions,
) -> PathTable {
    let events: Vec<&Segment> = segments.iter().filter(|s| s.is_event()).collect();
    let event_frames: Vec<(u32, u32)> = events
        .iter()
        .map(|s| {
            (
                db.global(s.clip, s.first) as u32,
                db.global(s.clip, s.last) as u32,
            )
        })
        .collect();
    let max_steps = (opts.max_seconds * db.fps).floor() as u32;
    let preds = predecessors(graph);
    let mut start_of: HashMap<usize, Vec<usize>> = HashMap::new();
    for (k, &(a, _)) in event_frames.iter().enumerate() {
        if graph.in_graph[a as usize] {
            start_of.entry(a as usize).or_default().push(k);
        }
    }
    let per_source: Vec<Vec<PathEntry>> = (0..events.len())
        .into_par_iter()
        .map(|i| {
            let end = event_frames[i].1 as usize;
            if !graph.in_graph[end] {
                return Vec::new();
            }
            let mut table: HashMap<usize, Vec<ConnectingPath>> = HashMap::new();
            let mut full = vec![false; events.len()];
            for k in 0..=opts.max_branches {
                // Bounds towards the targets that still want paths.
                let open: Vec<usize> = (0..events.len())
                    .filter(|&t| !full[t])
                    .map(|t| event_frames[t].0 as usize)
                    .collect();
                let h = steps_to_event_start(graph, &preds, max_steps, &open);
                let b = branches_to_event_start(graph, &preds, &open);
                let mut s = Search {
                    db,
                    graph,
                    h: &h,
                    b: &b,
                    start_of: &start_of,
                    max_steps,
                    branches_wanted: k,
                    visits: 0,
                    budget: opts.visit_budget,
                    found: HashMap::new(),
                    full: &full,
                    trail: Vec::new(),
                };
                s.dfs(end, 0, Ground2::IDENTITY);
                let exhausted = s.visits > s.budget;
                for (t, mut paths) in s.found {
                    paths.sort_by_key(|p| p.steps);
                    let have = table.entry(t).or_default();
                    let room = opts.max_paths.saturating_sub(have.len());
                    have.extend(paths.into_iter().take(room));
                    if have.len() >= opts.max_paths {
                        full[t] = true;
                    }
                }
                if exhausted || full.iter().all(|&b| b) {
                    break;
                }
            }
            let mut entries: Vec<PathEntry> = table
                .into_iter()
                .filter(|(_, p)| !p.is_empty())
                .map(|(t, paths)| PathEntry {
                    from: i as u32,
                    to: t as u32,
                    paths,
                })
                .collect();
            entries.sort_by_key(|e| e.to);
            entries
        })
        .collect();
    let entries: Vec<PathEntry> = per_source.into_iter().flatten().collect();
    let mut has_out = vec![false; events.len()];
    let mut has_in = vec![false; events.len()];
    for e in &entries {
        has_out[e.from as usize] = true;
        has_in[e.to as usize] = true;
    }
    let isolated = (0..events.len())
        .filter(|&k| !(has_out[k] && has_in[k]))
        .map(|k| events[k].name.clone())
        .collect();
    PathTable {
        options: opts.clone(),
        fps: db.fps,
        events: events.iter().map(|s| s.name.clone()).collect(),
        event_frames,
        entries,
        isolated,
    }
}
