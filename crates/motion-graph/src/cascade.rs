//! The motion cascade (thesis §4.3.2, Fig. 4.2): the event clips (or active/responsive pairs)
//! that can play each event node, and their connectivity through the connecting-path table.
//! Dead ends, clips without a path to any candidate of the next node (or from any of the
//! previous), and pairs that are not cycle-feasible where two characters go from one node to
//! the same next node (no single next pair reached by both) are pruned, forwards and backwards,
//! until nothing changes.

use crate::event_graph::{EventEdge, EventGraph};
use crate::interaction::InteractionPair;
use crate::labels::Segment;
use crate::paths::PathTable;
use std::collections::{BTreeMap, HashMap, HashSet};

/// Multiply-rotate hasher for the `(from clip, to clip)` index (hashed millions of times per
/// scene set; no untrusted keys).
#[derive(Default, Clone, Copy)]
pub struct PairHasher(u64);

impl std::hash::Hasher for PairHasher {
    fn finish(&self) -> u64 {
        self.0
    }
    fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.write_u64(u64::from(b));
        }
    }
    fn write_u32(&mut self, v: u32) {
        self.write_u64(u64::from(v));
    }
    fn write_u64(&mut self, v: u64) {
        self.0 = (self.0.rotate_left(26) ^ v).wrapping_mul(0x9E37_79B9_7F4A_7C15);
    }
}

/// `(from clip, to clip)` → index into the path table's entries.
pub type EntryIndex = HashMap<(u32, u32), u32, std::hash::BuildHasherDefault<PairHasher>>;

#[derive(Debug, thiserror::Error)]
pub enum CascadeError {
    #[error("event {event}: {why}")]
    NoClips { event: String, why: String },
    #[error("event {event}: every candidate was pruned ({why})")]
    Pruned { event: String, why: String },
}

/// One way to play an event node: the event clip of each participant (active first) as an
/// index into the path table's event list, and the interaction pair for two characters.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct NodeCandidate {
    pub clips: [u32; 2],
    /// Index into the interaction pairs (two-character nodes).
    pub pair: Option<u32>,
}

/// Candidates of every event node (empty for pseudo idle nodes, which need no clip).
#[derive(Clone, Debug)]
pub struct MotionCascade {
    pub candidates: Vec<Vec<NodeCandidate>>,
    /// `(from clip, to clip)` → index into `paths.entries`.
    pub entry_index: EntryIndex,
    /// Event clip index by segment name.
    pub clip_of_segment: HashMap<String, u32>,
    /// Segment index (into the label segments) of each path-table event clip.
    pub segment_of_clip: Vec<usize>,
    /// Candidates before pruning, per node.
    pub initial_counts: Vec<usize>,
}

/// The event clip of `character` in candidate `cand` of `node` (`None` for idle nodes or a
/// non-participant).
pub fn clip_for(
    graph: &EventGraph,
    node: usize,
    character: usize,
    cand: &NodeCandidate,
) -> Option<u32> {
    let e = graph.events.get(node)?;
    if e.is_idle() {
        return None;
    }
    if e.active == character {
        Some(cand.clips[0])
    } else if e.responsive == Some(character) {
        Some(cand.clips[1])
    } else {
        None
    }
}

fn carries(seg: &Segment, label: &str) -> bool {
    seg.adverbs.iter().chain(&seg.phrases).any(|l| l == label)
}

impl MotionCascade {
    /// Candidates of every node from the label segments, the path table and the pairs.
    pub fn build(
        graph: &EventGraph,
        segments: &[Segment],
        paths: &PathTable,
        pairs: &[InteractionPair],
    ) -> Result<MotionCascade, CascadeError> {
        let seg_by_name: HashMap<&str, usize> = segments
            .iter()
            .enumerate()
            .map(|(i, s)| (s.name.as_str(), i))
            .collect();
        let clip_of_segment: HashMap<String, u32> = paths
            .events
            .iter()
            .enumerate()
            .map(|(i, n)| (n.clone(), i as u32))
            .collect();
        let segment_of_clip: Vec<usize> = paths
            .events
            .iter()
            .map(|n| seg_by_name.get(n.as_str()).copied().unwrap_or(usize::MAX))
            .collect();
        let mut entry_index = EntryIndex::with_capacity_and_hasher(paths.entries.len(), Default::default());
        let mut has_out = vec![false; paths.events.len()];
        let mut has_in = vec![false; paths.events.len()];
        for (k, e) in paths.entries.iter().enumerate() {
            if !e.paths.is_empty() {
                entry_index.insert((e.from, e.to), k as u32);
                if let Some(x) = has_out.get_mut(e.from as usize) {
                    *x = true;
                }
                if let Some(x) = has_in.get_mut(e.to as usize) {
                    *x = true;
                }
            }
        }
        let connected = |clip: u32| {
            has_out.get(clip as usize).copied().unwrap_or(false)
                || has_in.get(clip as usize).copied().unwrap_or(false)
        };
        let mut candidates = Vec::with_capacity(graph.events.len());
        for (n, e) in graph.events.iter().enumerate() {
            if e.is_idle() {
                candidates.push(Vec::new());
                continue;
            }
            let mut list = Vec::new();
            let verb_clips = segments
                .iter()
                .filter(|s| s.verb == e.verb && s.is_event())
                .count();
            match e.responsive {
                None => {
                    for s in segments.iter().filter(|s| s.verb == e.verb && s.is_event()) {
                        if !e.labels.iter().all(|l| carries(s, l)) {
                            continue;
                        }
                        if let Some(&c) = clip_of_segment.get(&s.name)
                            && connected(c)
                        {
                            list.push(NodeCandidate {
                                clips: [c, c],
                                pair: None,
                            });
                        }
                    }
                }
                Some(_) => {
                    for (k, p) in pairs.iter().enumerate() {
                        let (Some(&ai), Some(&ri)) = (
                            seg_by_name.get(p.active.as_str()),
                            seg_by_name.get(p.responsive.as_str()),
                        ) else {
                            continue;
                        };
                        let (a, r) = (&segments[ai], &segments[ri]);
                        if a.verb != e.verb {
                            continue;
                        }
                        if let Some(resp) = &e.response
                            && &r.verb != resp
                        {
                            continue;
                        }
                        if !e.labels.iter().all(|l| carries(a, l) || carries(r, l)) {
                            continue;
                        }
                        if let (Some(&ca), Some(&cr)) =
                            (clip_of_segment.get(&a.name), clip_of_segment.get(&r.name))
                            && connected(ca)
                            && connected(cr)
                        {
                            list.push(NodeCandidate {
                                clips: [ca, cr],
                                pair: Some(k as u32),
                            });
                        }
                    }
                }
            }
            if list.is_empty() {
                let why = if verb_clips == 0 {
                    format!("the database has no '{}' clip", e.verb)
                } else if e.responsive.is_some() {
                    format!(
                        "none of the {verb_clips} '{}' clips forms an interaction pair{}{} \
                         that the motion graph connects",
                        e.verb,
                        e.response
                            .as_ref()
                            .map_or(String::new(), |r| format!(" with a '{r}' response")),
                        if e.labels.is_empty() {
                            String::new()
                        } else {
                            format!(" carrying {}", e.labels.join(", "))
                        }
                    )
                } else {
                    format!(
                        "none of the {verb_clips} '{}' clips carries {} and is connected",
                        e.verb,
                        if e.labels.is_empty() {
                            "no label".to_string()
                        } else {
                            e.labels.join(", ")
                        }
                    )
                };
                return Err(CascadeError::NoClips {
                    event: graph.describe(n),
                    why,
                });
            }
            candidates.push(list);
        }
        let initial_counts = candidates.iter().map(Vec::len).collect();
        Ok(MotionCascade {
            candidates,
            entry_index,
            clip_of_segment,
            segment_of_clip,
            initial_counts,
        })
    }

    /// Whether the path table connects clip `a` to clip `b`.
    pub fn connects(&self, a: u32, b: u32) -> bool {
        self.entry_index.contains_key(&(a, b))
    }

    /// Prunes dead ends and cycle-infeasible pairs to a fixpoint; returns the number of
    /// candidates removed, or the first node left without candidates.
    pub fn prune(&mut self, graph: &EventGraph) -> Result<usize, CascadeError> {
        prune_candidates(&mut self.candidates, graph, &self.entry_index)
    }
}

/// Edges grouped by `(from, to)` node pair: characters that go the same way together.
fn grouped_edges(graph: &EventGraph) -> BTreeMap<(usize, usize), Vec<usize>> {
    let mut groups: BTreeMap<(usize, usize), Vec<usize>> = BTreeMap::new();
    for EventEdge {
        character,
        from,
        to,
    } in graph.edges()
    {
        groups.entry((from, to)).or_default().push(character);
    }
    groups
}

/// The fixpoint pruning of [`MotionCascade::prune`] on any candidate lists (idle nodes, with
/// empty lists, connect to everything).
pub fn prune_candidates(
    candidates: &mut [Vec<NodeCandidate>],
    graph: &EventGraph,
    entries: &EntryIndex,
) -> Result<usize, CascadeError> {
    let all: Vec<usize> = (0..graph.events.len()).collect();
    prune_around(candidates, graph, entries, &all)
}

/// The same fixpoint, starting from the node pairs next to `changed` nodes (after some nodes'
/// candidates were fixed) and spreading only where lists shrink.
pub fn prune_around(
    candidates: &mut [Vec<NodeCandidate>],
    graph: &EventGraph,
    entries: &EntryIndex,
    changed: &[usize],
) -> Result<usize, CascadeError> {
    let groups: Vec<((usize, usize), Vec<usize>)> = grouped_edges(graph).into_iter().collect();
    let mut touching: Vec<Vec<usize>> = vec![Vec::new(); graph.events.len()];
    for (g, ((i, j), _)) in groups.iter().enumerate() {
        touching[*i].push(g);
        touching[*j].push(g);
    }
    let mut queued = vec![false; groups.len()];
    let mut work = std::collections::VecDeque::new();
    for &n in changed {
        for &g in touching.get(n).into_iter().flatten() {
            if !queued[g] {
                queued[g] = true;
                work.push_back(g);
            }
        }
    }
    let idle = |n: usize| graph.events.get(n).is_none_or(|e| e.is_idle());
    let mut removed = 0;
    while let Some(g) = work.pop_front() {
        queued[g] = false;
        let ((i, j), chars) = &groups[g];
        let (i, j) = (*i, *j);
        if idle(i) || idle(j) || i >= candidates.len() || j >= candidates.len() {
            continue;
        }
        let key = |n: usize, x: &NodeCandidate| {
            let mut k = [u32::MAX; 2];
            for (slot, &c) in chars.iter().take(2).enumerate() {
                k[slot] = clip_for(graph, n, c, x).unwrap_or(u32::MAX);
            }
            k
        };
        let linked = |a: &[u32; 2], b: &[u32; 2]| {
            (0..chars.len().min(2)).all(|s| entries.contains_key(&(a[s], b[s])))
        };
        let (ci, cj) = two(candidates, i, j);
        let (bi, bj) = (ci.len(), cj.len());
        // Forwards: every candidate of i reaches some candidate of j (the same one for all
        // characters that go from i to j: cycle feasibility).
        let ykeys: HashSet<[u32; 2]> = cj.iter().map(|y| key(j, y)).collect();
        let mut memo: HashMap<[u32; 2], bool> = HashMap::new();
        ci.retain(|x| {
            let kx = key(i, x);
            *memo
                .entry(kx)
                .or_insert_with(|| ykeys.iter().any(|ky| linked(&kx, ky)))
        });
        if ci.is_empty() {
            return Err(CascadeError::Pruned {
                event: graph.describe(i),
                why: format!(
                    "no candidate has connecting paths for {} to any candidate of {}",
                    names(graph, chars),
                    graph.describe(j)
                ),
            });
        }
        let xkeys: HashSet<[u32; 2]> = ci.iter().map(|x| key(i, x)).collect();
        let mut memo: HashMap<[u32; 2], bool> = HashMap::new();
        cj.retain(|y| {
            let ky = key(j, y);
            *memo
                .entry(ky)
                .or_insert_with(|| xkeys.iter().any(|kx| linked(kx, &ky)))
        });
        if cj.is_empty() {
            return Err(CascadeError::Pruned {
                event: graph.describe(j),
                why: format!(
                    "no candidate is reached by connecting paths for {} from any candidate of {}",
                    names(graph, chars),
                    graph.describe(i)
                ),
            });
        }
        let (ai, aj) = (bi - ci.len(), bj - cj.len());
        removed += ai + aj;
        for (n, shrank) in [(i, ai > 0), (j, aj > 0)] {
            if shrank {
                for &h in &touching[n] {
                    if h != g && !queued[h] {
                        queued[h] = true;
                        work.push_back(h);
                    }
                }
            }
        }
    }
    Ok(removed)
}

fn names(graph: &EventGraph, chars: &[usize]) -> String {
    chars
        .iter()
        .map(|&c| graph.characters.get(c).map_or("?", String::as_str))
        .collect::<Vec<_>>()
        .join(" and ")
}

/// Two distinct elements mutably (`i != j`; sequences never repeat an event).
fn two<T>(v: &mut [T], i: usize, j: usize) -> (&mut T, &mut T) {
    if i < j {
        let (a, b) = v.split_at_mut(j);
        (&mut a[i], &mut b[0])
    } else {
        let (a, b) = v.split_at_mut(i);
        (&mut b[0], &mut a[j])
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::event_graph::EventNode;

    fn node(id: &str, verb: &str, active: usize, responsive: Option<usize>) -> EventNode {
        EventNode {
            id: id.into(),
            verb: verb.into(),
            active,
            responsive,
            response: None,
            labels: vec![],
        }
    }

    /// Fig. 4.2 (c)/(d) in miniature: a dead end propagates backwards, and a pair whose two
    /// characters reach different next pairs is not cycle-feasible.
    #[test]
    fn pruning_reaches_a_fixpoint() {
        let graph = EventGraph {
            name: "t".into(),
            characters: vec!["A".into(), "B".into()],
            events: vec![
                node("e1", "punch", 0, Some(1)),
                node("e2", "punch", 0, Some(1)),
                node("e3", "walk", 0, None),
            ],
            sequences: vec![vec![0, 1, 2], vec![0, 1]],
        };
        let c = |a: u32, r: u32| NodeCandidate {
            clips: [a, r],
            pair: None,
        };
        // Clips: 0..=3 punches and responses, 10, 11 walks.
        let mut entries = EntryIndex::default();
        for (a, b) in [(0, 2), (1, 3), (1, 2), (2, 10), (3, 11)] {
            entries.insert((a, b), 0u32);
        }
        // e1 = {(0,1)}: A 0→2 and B 1→3 need e2 = (2,3) — cycle-feasible only with (2,3).
        // e2 = {(2,3), (3,2)}; e3 = {10}: A from 2 → 10 keeps (2,3), kills (3,2)'s A link?
        // (3,2): A 3→11 only, so (3,2) needs 11 in e3.
        let mut cands = vec![
            vec![c(0, 1), c(1, 0)],
            vec![c(2, 3), c(3, 2)],
            vec![c(10, 10)],
        ];
        let removed = prune_candidates(&mut cands, &graph, &entries).unwrap();
        assert_eq!(cands[2], vec![c(10, 10)]);
        assert_eq!(cands[1], vec![c(2, 3)]);
        // (1,0): A 1→2 ok, B 0→3 missing → pruned; (0,1): A 0→2, B 1→3 → kept.
        assert_eq!(cands[0], vec![c(0, 1)]);
        assert_eq!(removed, 2);
        // Without the walk 10, everything dies and the error names the node.
        let mut cands = vec![vec![c(0, 1)], vec![c(2, 3)], vec![c(11, 11)]];
        entries.remove(&(3, 11));
        let err = prune_candidates(&mut cands, &graph, &entries)
            .unwrap_err()
            .to_string();
        assert!(err.contains("e2 (punch: A → B)"), "{err}");
        assert!(err.contains("for A to any candidate of e3"), "{err}");
    }
}
