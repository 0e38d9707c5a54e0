//! Ranking candidate scenes (thesis §4.4): quality only (ascending plausibility penalty P),
//! VisualRank (PageRank over the similarity graph with the plausibility prior) or DivRank
//! (pointwise or cumulative) with the same prior. Re-ranking with new weights only recomputes
//! the penalties and this step; the similarity graph is kept.

use crate::divrank::{DivRankOptions, OrganicWalk, Reinforcement};
use crate::graph::{DenseGraph, SparseRows, top_k};
use crate::pagerank::{PageRankOptions, pagerank_rows};
use crate::plausibility::prior_from_penalties;
use crate::{RankError, Result};
use serde::{Deserialize, Serialize};

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Method {
    Quality,
    Visualrank,
    Divrank,
    DivrankCumulative,
}

impl Method {
    pub fn name(&self) -> &'static str {
        match self {
            Method::Quality => "quality",
            Method::Visualrank => "visualrank",
            Method::Divrank => "divrank",
            Method::DivrankCumulative => "divrank-cumulative",
        }
    }
}

#[derive(Clone, Copy, Debug)]
pub struct RankOptions {
    pub method: Method,
    /// PageRank's d / DivRank's λ.
    pub damping: f64,
    /// Convergence: ‖Δ‖₁ < n·tol. 1e-8 by default: on the three example sets (1000 scenes
    /// each, 30-NN graph) the pointwise DivRank top 10 is the same as at 1e-10 with 30–55 %
    /// fewer iterations; 1e-7 already changes it.
    pub tol: f64,
}

impl Default for RankOptions {
    fn default() -> Self {
        Self {
            method: Method::Divrank,
            damping: 0.85,
            tol: 1e-8,
        }
    }
}

/// Scores (larger is better) and every scene in rank order.
#[derive(Clone, Debug, Serialize)]
pub struct Ranking {
    pub method: Method,
    pub scores: Vec<f64>,
    pub order: Vec<usize>,
    /// Walk iterations (0 for quality only, PageRank does not count).
    pub iterations: usize,
}

/// The similarity graph in the forms the walks iterate over, built once per scene set so that
/// re-ranking with new plausibility weights only runs the walks.
#[derive(Clone, Debug)]
pub struct RankingGraph {
    rows: SparseRows,
    walk: OrganicWalk,
}

impl RankingGraph {
    /// `alpha` is DivRank's α (0.25 by default in the thesis' source).
    pub fn new(similarity: &DenseGraph, alpha: f64) -> Result<Self> {
        Ok(Self {
            rows: SparseRows::from_dense(similarity),
            walk: OrganicWalk::new(similarity, alpha)?,
        })
    }

    pub fn len(&self) -> usize {
        self.rows.len()
    }

    pub fn is_empty(&self) -> bool {
        self.rows.is_empty()
    }

    /// Directed non-zero edges (self-links excluded).
    pub fn edges(&self) -> usize {
        (0..self.len())
            .map(|u| self.rows.row(u).0.iter().filter(|v| **v != u).count())
            .sum()
    }
}

/// Ranks n scenes from their penalties P (smaller is more plausible) and the similarity graph.
pub fn rank_scenes(
    penalties: &[f64],
    similarity: &RankingGraph,
    o: &RankOptions,
) -> Result<Ranking> {
    let n = penalties.len();
    if similarity.len() != n {
        return Err(RankError::Length {
            what: "similarity graph".into(),
            expected: n,
            got: similarity.len(),
        });
    }
    if let Some(i) = penalties.iter().position(|p| !p.is_finite()) {
        return Err(RankError::BadEntry {
            what: "plausibility penalties".into(),
            row: i,
            col: 0,
            value: penalties[i],
        });
    }
    let prior = prior_from_penalties(penalties);
    let mut iterations = 0;
    let scores = match o.method {
        Method::Quality => prior,
        Method::Visualrank => pagerank_rows(
            &similarity.rows,
            Some(&prior),
            &PageRankOptions {
                damping: o.damping,
                tol: o.tol,
                ..Default::default()
            },
        )?,
        Method::Divrank | Method::DivrankCumulative => {
            let (p, it) = similarity.walk.divrank(
                Some(&prior),
                &DivRankOptions {
                    alpha: similarity.walk.alpha(),
                    damping: o.damping,
                    reinforcement: if o.method == Method::Divrank {
                        Reinforcement::Pointwise
                    } else {
                        Reinforcement::Cumulative
                    },
                    tol: o.tol,
                    ..Default::default()
                },
            )?;
            iterations = it;
            p
        }
    };
    let order = top_k(&scores, n);
    Ok(Ranking {
        method: o.method,
        scores,
        order,
        iterations,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::coverage::{coverage, k_medoids};
    use crate::similarity::similarity_matrix;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// 8 clusters of 25 scenes; the most plausible scenes all sit in cluster 0.
    #[test]
    fn divrank_top_ten_spreads_over_clusters() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let k = 8;
        let per = 25;
        let n = k * per;
        let pts: Vec<[f64; 2]> = (0..n)
            .map(|i| {
                let c = (i / per) as f64 * std::f64::consts::TAU / k as f64;
                [
                    5.0 * c.cos() + rng.random::<f64>() - 0.5,
                    5.0 * c.sin() + rng.random::<f64>() - 0.5,
                ]
            })
            .collect();
        let d: Vec<f64> = (0..n * n)
            .map(|x| {
                let (a, b) = (pts[x / n], pts[x % n]);
                ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt()
            })
            .collect();
        let penalties: Vec<f64> = (0..n)
            .map(|i| if i < per { 1.0 } else { 1.5 } + rng.random::<f64>())
            .collect();
        let dense = DenseGraph::from_similarity(n, &similarity_matrix(&d, n, 0.01), "t").unwrap();
        let g = RankingGraph::new(&dense, 0.25).unwrap();
        let clusters = k_medoids(&d, n, k, 4, 1).unwrap();
        let hit = |m: Method| {
            let o = RankOptions {
                method: m,
                ..Default::default()
            };
            let r = rank_scenes(&penalties, &g, &o).unwrap();
            assert_eq!(r.order.len(), n);
            coverage(&d, n, &r.order[..10], &clusters)
                .unwrap()
                .clusters_hit
        };
        let (q, v, dv) = (
            hit(Method::Quality),
            hit(Method::Visualrank),
            hit(Method::Divrank),
        );
        assert!(
            dv >= 2 * q && dv > v,
            "quality {q}, visualrank {v}, divrank {dv}"
        );
        let quality = rank_scenes(
            &penalties,
            &g,
            &RankOptions {
                method: Method::Quality,
                ..Default::default()
            },
        )
        .unwrap();
        let best = penalties
            .iter()
            .enumerate()
            .min_by(|a, b| a.1.total_cmp(b.1))
            .unwrap()
            .0;
        assert_eq!(quality.order[0], best);
    }
}
