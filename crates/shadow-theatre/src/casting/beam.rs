//! Beam search over casts of stamps: instead of committing to the best next stamp (greedy),
//! the `width` cheapest partial casts of each size are kept and each is grown by its `width`
//! best admissible stamps. A cast's score is the one the greedy choice adds up: the weighted
//! coverage of Eq. 3.3 (target left uncovered plus background covered, up to the constant of
//! the empty stage) plus every actor's own physics energy (Eq. 3.6, visibility Eq. 3.5).
//! Deterministic: scores are summed in cast order and ties break on the sorted stamp indices.

use skeleton::ForwardKinematics;
use skeleton::spheres::Sphere;

use super::Scoring;
use super::stamp::BitImage;

/// A partial cast in the beam.
#[derive(Clone)]
struct Node {
    /// Stamps in the order they were cast, with their world body spheres.
    chosen: Vec<(usize, Vec<Sphere>)>,
    /// The stamp indices sorted: the node's identity (the same set reached in two orders).
    key: Vec<usize>,
    union: BitImage,
    /// Score relative to the empty stage (see the module doc).
    score: f64,
}

/// The best casts of every size from 1 to `max_actors`: entry `n − 1` holds up to `width`
/// distinct casts of `n` stamps (their indices in cast order) with their scores, cheapest
/// first. A size no cast of which avoids running into itself is left empty, as are all larger.
pub(super) fn beam(
    scoring: &Scoring<'_>,
    max_actors: usize,
    width: usize,
    fk: &mut ForwardKinematics,
) -> Vec<Vec<(Vec<usize>, f64)>> {
    let width = width.max(1);
    let mut level = vec![Node {
        chosen: Vec::new(),
        key: Vec::new(),
        union: scoring.union_of(std::iter::empty()),
        score: 0.0,
    }];
    let mut out = Vec::with_capacity(max_actors);
    for _ in 0..max_actors {
        let mut children: Vec<Node> = Vec::new();
        for node in &level {
            for (k, delta) in scoring.admissible(&node.union, &node.chosen, width, fk) {
                if node.key.binary_search(&k).is_ok() {
                    continue;
                }
                let Some(e) = scoring.set.entries.get(k) else {
                    continue;
                };
                let mut key = node.key.clone();
                let at = key.partition_point(|&j| j < k);
                key.insert(at, k);
                let mut union = node.union.clone();
                union.add(&e.stamp);
                let mut chosen = node.chosen.clone();
                chosen.push((k, scoring.spheres(k, fk)));
                children.push(Node {
                    chosen,
                    key,
                    union,
                    score: node.score + delta,
                });
            }
        }
        // One node per stamp set (reached in two orders, its sums may differ in the last bit).
        children.sort_by(|a, b| a.key.cmp(&b.key).then(a.score.total_cmp(&b.score)));
        children.dedup_by(|a, b| a.key == b.key);
        children.sort_by(|a, b| a.score.total_cmp(&b.score).then_with(|| a.key.cmp(&b.key)));
        children.truncate(width);
        if children.is_empty() {
            break;
        }
        out.push(
            children
                .iter()
                .map(|n| (n.chosen.iter().map(|c| c.0).collect(), n.score))
                .collect(),
        );
        level = children;
    }
    out.resize_with(max_actors, Vec::new);
    out
}
