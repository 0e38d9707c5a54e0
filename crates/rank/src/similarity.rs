//! Scene similarity (thesis Eqs. 4.9–4.10). Two candidate scenes of one event graph are
//! compared node by node (event-clip dissimilarities from the affinity matrix), edge by edge
//! (connecting paths by the spatio-temporal error of Eq. 4.3) and by the Jaccard distance of
//! their event-clip sets:
//!
//! dist(S, S′) = Σ_i d(e_i, e′_i)/#nodes + w_p·Σ_j ξ(p_j, p′_j)/#edges + w_s·(1 − |E∩E′|/|E∪E′|),
//! similarity = 1/(dist + ε).

use crate::{RankError, Result};
use motion_graph::Ground2;
use motion_graph::ground::wrap_angle;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::collections::BTreeSet;

/// A ground transform with a time: where a connecting path takes a character and how long it
/// takes (or an absolute placement and time).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, Default)]
pub struct Placement {
    pub transform: Ground2,
    pub time: f64,
}

/// Eq. 4.3's weights: ξ = ‖v′ − v‖ + w_a·|θ′ − θ| + w_t·|δ′ − δ|.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Xi {
    pub wa: f64,
    pub wt: f64,
}

impl Default for Xi {
    /// The thesis' w_a = 1.12 and w_t = 0.38.
    fn default() -> Self {
        Self { wa: 1.12, wt: 0.38 }
    }
}

/// Eq. 4.3 between two placements (angles wrapped to (−π, π]).
pub fn spatiotemporal_error(a: &Placement, b: &Placement, xi: &Xi) -> f64 {
    let dv =
        ((a.transform.x - b.transform.x).powi(2) + (a.transform.z - b.transform.z).powi(2)).sqrt();
    dv + xi.wa * wrap_angle(a.transform.yaw - b.transform.yaw).abs()
        + xi.wt * (a.time - b.time).abs()
}

/// What Eq. 4.9 needs of a candidate scene.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, Default)]
pub struct SceneDescriptor {
    /// Per event node, the event-clip ids (rows of the affinity matrix) of its characters: one
    /// for a solo event, active and responsive for an interaction.
    pub events: Vec<Vec<usize>>,
    /// Per event edge, the connecting path's transform and duration.
    pub paths: Vec<Placement>,
}

impl SceneDescriptor {
    /// E(S): the set of event clips used.
    pub fn clip_set(&self) -> BTreeSet<usize> {
        self.events.iter().flatten().copied().collect()
    }
}

/// w_p, w_s and ε of Eqs. 4.9–4.10, with Eq. 4.3's weights for paths.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct SimilarityWeights {
    pub w_p: f64,
    pub w_s: f64,
    pub epsilon: f64,
    pub xi: Xi,
}

impl Default for SimilarityWeights {
    /// The thesis does not give w_p, w_s or ε; 1, 1 and 0.01 are our choice.
    fn default() -> Self {
        Self {
            w_p: 1.0,
            w_s: 1.0,
            epsilon: 0.01,
            xi: Xi::default(),
        }
    }
}

/// Event-clip dissimilarities: `d[a·n + b]`.
#[derive(Clone, Copy, Debug)]
pub struct ClipDistances<'a> {
    pub n: usize,
    pub d: &'a [f64],
}

impl ClipDistances<'_> {
    fn get(&self, a: usize, b: usize, what: &str) -> Result<f64> {
        if a >= self.n || b >= self.n || self.d.len() != self.n * self.n {
            return Err(RankError::Invalid {
                what: what.into(),
                why: format!(
                    "event clip {a} or {b} is outside the {}-clip affinity matrix",
                    self.n
                ),
            });
        }
        Ok(self.d[a * self.n + b])
    }
}

fn jaccard_distance(a: &BTreeSet<usize>, b: &BTreeSet<usize>) -> f64 {
    let union = a.union(b).count();
    if union == 0 {
        return 0.0;
    }
    1.0 - a.intersection(b).count() as f64 / union as f64
}

/// Eq. 4.9 for one pair of scenes (same event graph: same node and edge counts).
pub fn scene_distance(
    s: &SceneDescriptor,
    t: &SceneDescriptor,
    clips: &ClipDistances,
    w: &SimilarityWeights,
) -> Result<f64> {
    let [e, p, j] = scene_distance_terms(s, t, clips, w)?;
    Ok(e + w.w_p * p + w.w_s * j)
}

/// Eq. 4.9's three terms before w_p and w_s: mean event-clip dissimilarity, mean path ξ and
/// the Jaccard distance of the event-clip sets.
pub fn scene_distance_terms(
    s: &SceneDescriptor,
    t: &SceneDescriptor,
    clips: &ClipDistances,
    w: &SimilarityWeights,
) -> Result<[f64; 3]> {
    if s.events.len() != t.events.len() || s.paths.len() != t.paths.len() {
        return Err(RankError::Invalid {
            what: "scene pair".into(),
            why: format!(
                "different event graphs ({} nodes/{} edges vs {}/{})",
                s.events.len(),
                s.paths.len(),
                t.events.len(),
                t.paths.len()
            ),
        });
    }
    let mut events = 0.0;
    let mut nodes = 0usize;
    for (i, (a, b)) in s.events.iter().zip(&t.events).enumerate() {
        if a.is_empty() && b.is_empty() {
            // A pseudo idle node: no event clip on either side.
            continue;
        }
        nodes += 1;
        if a.len() != b.len() {
            return Err(RankError::Invalid {
                what: format!("event node {i}"),
                why: format!("{} vs {} characters", a.len(), b.len()),
            });
        }
        let mut sum = 0.0;
        for (&x, &y) in a.iter().zip(b) {
            sum += clips.get(x, y, &format!("event node {i}"))?;
        }
        events += sum / a.len() as f64;
    }
    let nodes = nodes.max(1) as f64;
    let paths: f64 = s
        .paths
        .iter()
        .zip(&t.paths)
        .map(|(a, b)| spatiotemporal_error(a, b, &w.xi))
        .sum();
    let edges = s.paths.len().max(1) as f64;
    Ok([
        events / nodes,
        paths / edges,
        jaccard_distance(&s.clip_set(), &t.clip_set()),
    ])
}

/// All pairwise Eq. 4.9 distances (row-major n×n, symmetric, zero diagonal), rows in parallel.
pub fn distance_matrix(
    scenes: &[SceneDescriptor],
    clips: &ClipDistances,
    w: &SimilarityWeights,
) -> Result<Vec<f64>> {
    let n = scenes.len();
    let rows: Vec<Vec<f64>> = (0..n)
        .into_par_iter()
        .map(|i| {
            (0..n)
                .map(|j| {
                    if i == j {
                        Ok(0.0)
                    } else {
                        scene_distance(&scenes[i], &scenes[j], clips, w)
                    }
                })
                .collect::<Result<Vec<f64>>>()
        })
        .collect::<Result<Vec<_>>>()?;
    // Symmetrise (DTW over features is symmetric already; this removes rounding asymmetry).
    let mut d: Vec<f64> = rows.into_iter().flatten().collect();
    for i in 0..n {
        for j in i + 1..n {
            let m = 0.5 * (d[i * n + j] + d[j * n + i]);
            d[i * n + j] = m;
            d[j * n + i] = m;
        }
    }
    Ok(d)
}

/// Eq. 4.10: similarity = 1/(dist + ε), zero on the diagonal (no self-links).
pub fn similarity_matrix(d: &[f64], n: usize, epsilon: f64) -> Vec<f64> {
    (0..n * n)
        .map(|k| {
            if k / n == k % n {
                0.0
            } else {
                1.0 / (d.get(k).copied().unwrap_or(f64::INFINITY) + epsilon)
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn p(x: f64, z: f64, yaw: f64, t: f64) -> Placement {
        Placement {
            transform: Ground2::new(x, z, yaw),
            time: t,
        }
    }

    #[test]
    fn eq_4_3_and_4_9_by_hand() {
        let xi = Xi::default();
        let e = spatiotemporal_error(&p(0.0, 0.0, 3.0, 1.0), &p(3.0, 4.0, -3.0, 3.0), &xi);
        let dyaw = std::f64::consts::TAU - 6.0;
        assert!((e - (5.0 + 1.12 * dyaw + 0.38 * 2.0)).abs() < 1e-12);

        // 3 clips: d(0,1) = 2, d(0,2) = 4, d(1,2) = 1.
        let d = [0.0, 2.0, 4.0, 2.0, 0.0, 1.0, 4.0, 1.0, 0.0];
        let clips = ClipDistances { n: 3, d: &d };
        let a = SceneDescriptor {
            events: vec![vec![0], vec![1, 2]],
            paths: vec![p(1.0, 0.0, 0.0, 2.0)],
        };
        let b = SceneDescriptor {
            events: vec![vec![1], vec![1, 0]],
            paths: vec![p(1.0, 0.0, 0.0, 3.0)],
        };
        let w = SimilarityWeights {
            w_p: 2.0,
            w_s: 3.0,
            ..Default::default()
        };
        // Events: (2 + (0 + 4)/2)/2 = 2; paths: 2·0.38; Jaccard {0,1,2} vs {0,1}: 1 − 2/3.
        let want = 2.0 + 2.0 * 0.38 + 3.0 * (1.0 / 3.0);
        let got = scene_distance(&a, &b, &clips, &w).unwrap();
        assert!((got - want).abs() < 1e-12, "{got}");
        let m = distance_matrix(&[a.clone(), b.clone(), a.clone()], &clips, &w).unwrap();
        assert!((m[1] - want).abs() < 1e-12 && m[2].abs() < 1e-12 && m[4] == 0.0);
        let s = similarity_matrix(&m, 3, 0.5);
        assert!((s[1] - 1.0 / (want + 0.5)).abs() < 1e-12 && s[0] == 0.0 && s[2] == 2.0);
        // Pseudo idle nodes (no clip in either scene) are skipped, not counted.
        let with_idle = |s: &SceneDescriptor| SceneDescriptor {
            events: vec![s.events[0].clone(), vec![], s.events[1].clone()],
            paths: s.paths.clone(),
        };
        let idle = scene_distance(&with_idle(&a), &with_idle(&b), &clips, &w).unwrap();
        assert!((idle - want).abs() < 1e-12);
        let bad = SceneDescriptor {
            events: vec![vec![7]],
            paths: vec![],
        };
        assert!(scene_distance(&bad, &bad, &clips, &w).is_err());
    }
}
