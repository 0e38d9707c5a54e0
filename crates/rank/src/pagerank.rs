//! PageRank (Brin & Page) and VisualRank (Jing & Baluja): the stationary distribution of a
//! random walk over the ranking graph that follows edges with probability `damping` and jumps
//! to the prior otherwise. VisualRank is PageRank on the similarity graph,
//! `VR = d·S*·VR + (1 − d)·p` with S* the column-normalised similarity matrix.

use crate::graph::{DenseGraph, SparseRows};
use crate::{RankError, Result};

/// Iteration settings.
#[derive(Clone, Copy, Debug)]
pub struct PageRankOptions {
    /// Probability of following an edge (networkx `alpha`, 0.85 by default).
    pub damping: f64,
    /// Stop when ‖x_{t+1} − x_t‖₁ < n·tol.
    pub tol: f64,
    pub max_iter: usize,
}

impl Default for PageRankOptions {
    fn default() -> Self {
        Self {
            damping: 0.85,
            tol: 1e-12,
            max_iter: 10_000,
        }
    }
}

/// Checks a prior (teleport distribution) and normalises it to sum 1; `None` is uniform.
pub fn normalised_prior(n: usize, prior: Option<&[f64]>) -> Result<Vec<f64>> {
    let Some(p) = prior else {
        return Ok(vec![1.0 / n.max(1) as f64; n]);
    };
    if p.len() != n {
        return Err(RankError::Length {
            what: "prior".into(),
            expected: n,
            got: p.len(),
        });
    }
    if let Some(i) = p.iter().position(|x| !x.is_finite() || *x < 0.0) {
        return Err(RankError::BadEntry {
            what: "prior".into(),
            row: i,
            col: 0,
            value: p[i],
        });
    }
    let s: f64 = p.iter().sum();
    if s <= 0.0 {
        return Err(RankError::Invalid {
            what: "prior".into(),
            why: "sums to zero".into(),
        });
    }
    Ok(p.iter().map(|x| x / s).collect())
}

/// Stationary scores (summing to 1). Edges are followed in proportion to their weight; the
/// mass of nodes without out-edges ("dangling") goes to the prior, as networkx does.
pub fn pagerank(g: &DenseGraph, prior: Option<&[f64]>, opts: &PageRankOptions) -> Result<Vec<f64>> {
    pagerank_rows(&SparseRows::from_dense(g), prior, opts)
}

/// [`pagerank`] over a graph already in sparse rows (re-ranking keeps them).
pub fn pagerank_rows(
    rows: &SparseRows,
    prior: Option<&[f64]>,
    opts: &PageRankOptions,
) -> Result<Vec<f64>> {
    let n = rows.len();
    if n == 0 {
        return Ok(Vec::new());
    }
    if !(0.0..=1.0).contains(&opts.damping) {
        return Err(RankError::Invalid {
            what: "damping".into(),
            why: format!("{} is not in [0, 1]", opts.damping),
        });
    }
    let p = normalised_prior(n, prior)?;
    let deg: Vec<f64> = (0..n).map(|u| rows.row(u).1.iter().sum()).collect();
    let mut x = p.clone();
    let mut next = vec![0.0; n];
    for _ in 0..opts.max_iter {
        let dangling: f64 = (0..n).filter(|&u| deg[u] <= 0.0).map(|u| x[u]).sum();
        for (v, nv) in next.iter_mut().enumerate() {
            *nv = (opts.damping * dangling + (1.0 - opts.damping)) * p[v];
        }
        for u in 0..n {
            if deg[u] > 0.0 {
                let f = opts.damping * x[u] / deg[u];
                let (cols, vals) = rows.row(u);
                for (v, w) in cols.iter().zip(vals) {
                    next[*v] += f * w;
                }
            }
        }
        let err: f64 = x.iter().zip(&next).map(|(a, b)| (a - b).abs()).sum();
        std::mem::swap(&mut x, &mut next);
        if err < n as f64 * opts.tol {
            break;
        }
    }
    Ok(x)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn digraph(n: usize, edges: &[(usize, usize)]) -> DenseGraph {
        let mut w = vec![0.0; n * n];
        for &(a, b) in edges {
            w[a * n + b] = 1.0;
        }
        DenseGraph::new(n, w, "test").unwrap()
    }

    /// networkx test_pagerank.py: Langville–Meyer 6 nodes, node 2 dangling, alpha 0.9.
    #[test]
    fn langville_meyer_six_nodes() {
        let e = [
            (1, 2),
            (1, 3),
            (3, 1),
            (3, 2),
            (3, 5),
            (4, 5),
            (4, 6),
            (5, 4),
            (5, 6),
            (6, 4),
        ];
        let e: Vec<_> = e.iter().map(|&(a, b)| (a - 1, b - 1)).collect();
        let g = digraph(6, &e);
        let opts = PageRankOptions {
            damping: 0.9,
            ..Default::default()
        };
        let x = pagerank(&g, None, &opts).unwrap();
        let want = [
            0.03721197, 0.05395735, 0.04150565, 0.37508082, 0.20599833, 0.28624589,
        ];
        for (a, b) in x.iter().zip(want) {
            assert!((a - b).abs() < 1e-7, "{x:?}");
        }
    }

    /// CS246: y→{y,a}, a→{y,m}, m→m with β = 0.8 gives (7/33, 5/33, 21/33).
    #[test]
    fn cs246_three_nodes() {
        let g = digraph(3, &[(0, 0), (0, 1), (1, 0), (1, 2), (2, 2)]);
        let opts = PageRankOptions {
            damping: 0.8,
            ..Default::default()
        };
        let x = pagerank(&g, None, &opts).unwrap();
        for (a, b) in x.iter().zip([7.0 / 33.0, 5.0 / 33.0, 21.0 / 33.0]) {
            assert!((a - b).abs() < 1e-10, "{x:?}");
        }
    }

    #[test]
    fn prior_biases_symmetric_graph_and_errors_are_reported() {
        let g = DenseGraph::new(2, vec![0.0, 1.0, 1.0, 0.0], "t").unwrap();
        let x = pagerank(&g, Some(&[3.0, 1.0]), &PageRankOptions::default()).unwrap();
        // x0 = 0.85 x1 + 0.15·0.75, x1 = 0.85 x0 + 0.15·0.25.
        let x0 = (0.85 * 0.15 * 0.25 + 0.15 * 0.75) / (1.0 - 0.85 * 0.85);
        assert!((x[0] - x0).abs() < 1e-10 && (x[0] + x[1] - 1.0).abs() < 1e-12);
        assert!(pagerank(&g, Some(&[1.0]), &PageRankOptions::default()).is_err());
    }
}
