//! Cycle analysis of an event graph (thesis §4.3.3–4.3.5).
//!
//! The event graph is taken as an undirected multigraph: nodes are events, each character's
//! consecutive events give an edge. A cycle is a closed walk; it may switch characters at a
//! node (relay) and traverse edges backwards (generalized cycles, Eqs. 4.4–4.5). Its spatial
//! and temporal conditions are that the product of the edge transforms around it is the
//! identity and the signed sum of the edge durations is zero (Eqs. 4.1–4.2).
//!
//! Cycle ordering (§4.3.4): repeatedly take a simple path `p` (internal nodes of degree two)
//! that has an alternative path `p'` between its ends, preferring the shortest `p'`, and
//! remove `p`; the cycles are visited in reverse removal order, so when a cycle is visited its
//! `p` is still free (no earlier cycle decided any of its edges).

use crate::ground::{Ground2, wrap_angle};
use std::collections::VecDeque;

/// Weight of rotation (per radian, in metres) in ξ (Eq. 4.3).
pub const W_ANGLE: f64 = 1.12;
/// Weight of time (per second, in metres) in ξ (Eq. 4.3).
pub const W_TIME: f64 = 0.38;

/// One traversal of an edge in a cycle walk.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Step {
    pub edge: usize,
    /// `true` when walked from the edge's `from` node to its `to` node.
    pub forward: bool,
}

/// A cycle: `free` (the path `p`, from node `start` to `end`) and `shared` (the alternative
/// path `p'`, also from `start` to `end`; empty when `p` closes on itself).
#[derive(Clone, Debug, PartialEq)]
pub struct Cycle {
    pub start: usize,
    pub end: usize,
    pub free: Vec<Step>,
    pub shared: Vec<Step>,
}

impl Cycle {
    /// All edges of the cycle.
    pub fn edges(&self) -> impl Iterator<Item = usize> + '_ {
        self.free.iter().chain(&self.shared).map(|s| s.edge)
    }

    /// Nodes touched by the cycle.
    pub fn nodes(&self, edges: &[(usize, usize)]) -> Vec<usize> {
        let mut out: Vec<usize> = self
            .edges()
            .flat_map(|e| {
                let (a, b) = edges.get(e).copied().unwrap_or((0, 0));
                [a, b]
            })
            .collect();
        out.sort_unstable();
        out.dedup();
        out
    }
}

/// Spatio-temporal error ξ (Eq. 4.3) between the two sides of a cycle: transforms and
/// durations along `p` and along `p'`.
pub fn xi(left: &Ground2, left_time: f64, right: &Ground2, right_time: f64) -> f64 {
    let dv = ((left.x - right.x).powi(2) + (left.z - right.z).powi(2)).sqrt();
    dv + W_ANGLE * wrap_angle(left.yaw - right.yaw).abs() + W_TIME * (left_time - right_time).abs()
}

/// Product of the edge transforms and signed sum of durations along `steps`
/// (an edge walked backwards contributes its inverse and minus its duration).
pub fn walk_product<F>(steps: &[Step], mut edge: F) -> (Ground2, f64)
where
    F: FnMut(usize) -> (Ground2, f64),
{
    let mut m = Ground2::IDENTITY;
    let mut t = 0.0;
    for s in steps {
        let (g, d) = edge(s.edge);
        if s.forward {
            m = m.compose(&g);
            t += d;
        } else {
            m = m.compose(&g.inverse());
            t -= d;
        }
    }
    (m, t)
}

/// ξ of a cycle for the given edge transforms and durations.
pub fn cycle_xi<F>(cycle: &Cycle, mut edge: F) -> f64
where
    F: FnMut(usize) -> (Ground2, f64),
{
    let (l, lt) = walk_product(&cycle.free, &mut edge);
    let (r, rt) = walk_product(&cycle.shared, &mut edge);
    xi(&l, lt, &r, rt)
}

/// Maximal simple paths of the alive edges: chains whose internal nodes have degree two.
/// Each is `(start, end, steps)`.
fn simple_paths(
    nodes: usize,
    edges: &[(usize, usize)],
    alive: &[bool],
) -> Vec<(usize, usize, Vec<Step>)> {
    let mut inc: Vec<Vec<usize>> = vec![Vec::new(); nodes];
    for (e, &(a, b)) in edges.iter().enumerate() {
        if alive[e] {
            inc[a].push(e);
            if b != a {
                inc[b].push(e);
            } else {
                inc[a].push(e);
            }
        }
    }
    let degree = |v: usize| inc[v].len();
    let other = |e: usize, v: usize| {
        let (a, b) = edges[e];
        if a == v { b } else { a }
    };
    let mut used = vec![false; edges.len()];
    let mut out = Vec::new();
    let walk_from = |v0: usize, e0: usize, used: &mut Vec<bool>| {
        let mut steps = Vec::new();
        let (mut v, mut e) = (v0, e0);
        loop {
            used[e] = true;
            steps.push(Step {
                edge: e,
                forward: edges[e].0 == v,
            });
            let w = other(e, v);
            if degree(w) != 2 || w == v0 {
                return (v0, w, steps);
            }
            let Some(&next) = inc[w].iter().find(|&&x| !used[x]) else {
                return (v0, w, steps);
            };
            v = w;
            e = next;
        }
    };
    // Chains starting at branch nodes first, then closed loops of degree-two nodes.
    for (v, list) in inc.iter().enumerate() {
        if list.len() == 2 {
            continue;
        }
        for &e in list {
            if !used[e] {
                out.push(walk_from(v, e, &mut used));
            }
        }
    }
    for (v, list) in inc.iter().enumerate() {
        if let Some(&e) = list.iter().find(|&&x| !used[x]) {
            out.push(walk_from(v, e, &mut used));
        }
    }
    out
}

/// Shortest path (fewest edges) from `a` to `b` over alive edges not in `banned`.
fn shortest_path(
    nodes: usize,
    edges: &[(usize, usize)],
    alive: &[bool],
    banned: &[usize],
    a: usize,
    b: usize,
) -> Option<Vec<Step>> {
    let mut inc: Vec<Vec<usize>> = vec![Vec::new(); nodes];
    for (e, &(x, y)) in edges.iter().enumerate() {
        if alive[e] && !banned.contains(&e) {
            inc[x].push(e);
            inc[y].push(e);
        }
    }
    let mut prev: Vec<Option<(usize, usize)>> = vec![None; nodes];
    let mut seen = vec![false; nodes];
    seen[a] = true;
    let mut queue = VecDeque::from([a]);
    while let Some(v) = queue.pop_front() {
        if v == b {
            break;
        }
        for &e in &inc[v] {
            let (x, y) = edges[e];
            let w = if x == v { y } else { x };
            if !seen[w] {
                seen[w] = true;
                prev[w] = Some((v, e));
                queue.push_back(w);
            }
        }
    }
    if !seen[b] {
        return None;
    }
    let mut steps = Vec::new();
    let mut w = b;
    while w != a {
        let (v, e) = prev[w]?;
        steps.push(Step {
            edge: e,
            forward: edges[e].0 == v,
        });
        w = v;
    }
    steps.reverse();
    Some(steps)
}

/// The cycles of the graph in visiting order (first-order cycle first), by the elimination of
/// §4.3.4. `edges` are `(from, to)` node pairs; the number of cycles is the cycle rank
/// `E − V + components` of the multigraph.
pub fn ordered_cycles(nodes: usize, edges: &[(usize, usize)]) -> Vec<Cycle> {
    let mut alive = vec![true; edges.len()];
    let mut removed = Vec::new();
    loop {
        let mut best: Option<(usize, usize, Cycle)> = None;
        for (a, b, free) in simple_paths(nodes, edges, &alive) {
            let banned: Vec<usize> = free.iter().map(|s| s.edge).collect();
            let shared = if a == b {
                Some(Vec::new())
            } else {
                shortest_path(nodes, edges, &alive, &banned, a, b)
            };
            if let Some(shared) = shared {
                let key = (shared.len(), free.len());
                if best.as_ref().is_none_or(|(s, f, _)| key < (*s, *f)) {
                    best = Some((
                        key.0,
                        key.1,
                        Cycle {
                            start: a,
                            end: b,
                            free,
                            shared,
                        },
                    ));
                }
            }
        }
        let Some((_, _, cycle)) = best else {
            break;
        };
        for s in &cycle.free {
            alive[s.edge] = false;
        }
        removed.push(cycle);
    }
    removed.reverse();
    removed
}

/// Cycle rank `E − V + C` of the multigraph (isolated nodes count as components).
pub fn cycle_rank(nodes: usize, edges: &[(usize, usize)]) -> usize {
    let mut parent: Vec<usize> = (0..nodes).collect();
    fn find(p: &mut [usize], mut x: usize) -> usize {
        while p[x] != x {
            p[x] = p[p[x]];
            x = p[x];
        }
        x
    }
    let mut comps = nodes;
    for &(a, b) in edges {
        let (ra, rb) = (find(&mut parent, a), find(&mut parent, b));
        if ra != rb {
            parent[ra] = rb;
            comps -= 1;
        }
    }
    edges.len() + comps - nodes
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// Fig. 4.2(a): John n1→n2→n3→n5, David n1→n4→n5: one cycle.
    #[test]
    fn figure_4_2_has_one_cycle() {
        let edges = [(0, 1), (1, 2), (2, 4), (0, 3), (3, 4)];
        let cycles = ordered_cycles(5, &edges);
        assert_eq!(cycles.len(), 1);
        assert_eq!(cycles[0].free.len() + cycles[0].shared.len(), 5);
        assert_eq!(cycle_rank(5, &edges), 1);
    }

    /// Eq. 4.5 shape: a walk with backward edges has a signed time sum.
    #[test]
    fn backward_steps_subtract_time_and_invert() {
        let g = Ground2::new(1.0, 2.0, 0.3);
        let steps = [
            Step {
                edge: 0,
                forward: true,
            },
            Step {
                edge: 0,
                forward: false,
            },
        ];
        let (m, t) = walk_product(&steps, |_| (g, 2.5));
        assert!(m.difference(&Ground2::IDENTITY, 1.0) < 1e-12);
        assert!(t.abs() < 1e-12);
        assert!(
            (xi(&g, 1.0, &Ground2::IDENTITY, 0.0) - (5f64.sqrt() + 1.12 * 0.3 + 0.38)).abs()
                < 1e-12
        );
    }

    fn check_order(nodes: usize, edges: &[(usize, usize)]) -> Result<(), TestCaseError> {
        let cycles = ordered_cycles(nodes, edges);
        prop_assert_eq!(cycles.len(), cycle_rank(nodes, edges));
        let mut decided = vec![false; edges.len()];
        for c in &cycles {
            prop_assert!(!c.free.is_empty());
            // The free path is untouched by every cycle visited before.
            for s in &c.free {
                prop_assert!(!decided[s.edge], "free edge {} already decided", s.edge);
            }
            // The walk is closed: p and p' both go from start to end.
            for side in [&c.free, &c.shared] {
                let mut v = c.start;
                for s in side.iter() {
                    let (a, b) = edges[s.edge];
                    let (from, to) = if s.forward { (a, b) } else { (b, a) };
                    prop_assert_eq!(from, v);
                    v = to;
                }
                // An empty p' means p closes on itself (start = end).
                prop_assert_eq!(v, c.end);
            }
            for e in c.edges() {
                decided[e] = true;
            }
        }
        Ok(())
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(200))]
        #[test]
        fn ordering_always_leaves_a_free_path(
            nodes in 2usize..12,
            raw in proptest::collection::vec((0usize..12, 0usize..12), 1..24),
        ) {
            let edges: Vec<(usize, usize)> = raw
                .into_iter()
                .map(|(a, b)| (a % nodes, b % nodes))
                .filter(|(a, b)| a != b)
                .collect();
            check_order(nodes, &edges)?;
        }
    }
}
