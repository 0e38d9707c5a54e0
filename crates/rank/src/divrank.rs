//! DivRank (Mei, Guo & Radev 2010; the thesis' diversity ranking [73]): a vertex-reinforced
//! random walk. Walk probabilities to a node grow with how much that node has been visited, so
//! mass concentrates on one node per dense region and the top-ranked nodes spread over the
//! graph's communities.
//!
//! Organic walk: p0(u,v) = α·w(u,v)/deg(u) for u ≠ v and p0(u,u) = 1 − α (an isolated node keeps
//! all its mass). Step T: p_T(u,v) = (1 − λ)·p*(v) + λ·p0(u,v)·N_T(v)/D_T(u) with
//! D_T(u) = Σ_v p0(u,v)·N_T(v), and p_{T+1}(v) = Σ_u p_T(u)·p_T(u,v). Pointwise DivRank uses
//! N_T = p_T; cumulative DivRank uses the visit count N_T = Σ_{t≤T} p_t.

use crate::graph::{DenseGraph, SparseRows};
use crate::pagerank::normalised_prior;
use crate::{RankError, Result};

/// Which reinforcement the walk uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Reinforcement {
    Pointwise,
    Cumulative,
}

#[derive(Clone, Copy, Debug)]
pub struct DivRankOptions {
    /// Organic-walk probability of leaving a node (α, 0.25).
    pub alpha: f64,
    /// Probability of following the reinforced walk rather than jumping to the prior (λ, 0.85).
    pub damping: f64,
    pub reinforcement: Reinforcement,
    /// Stop when ‖p_{T+1} − p_T‖₁ < n·tol.
    pub tol: f64,
    pub max_iter: usize,
}

impl Default for DivRankOptions {
    fn default() -> Self {
        Self {
            alpha: 0.25,
            damping: 0.85,
            reinforcement: Reinforcement::Pointwise,
            tol: 1e-12,
            max_iter: 100_000,
        }
    }
}

/// DivRank scores (summing to 1) with prior `p*` (`None`: uniform).
pub fn divrank(g: &DenseGraph, prior: Option<&[f64]>, opts: &DivRankOptions) -> Result<Vec<f64>> {
    divrank_iterations(g, prior, opts).map(|(p, _)| p)
}

/// [`divrank`] with the number of iterations it ran.
pub fn divrank_iterations(
    g: &DenseGraph,
    prior: Option<&[f64]>,
    opts: &DivRankOptions,
) -> Result<(Vec<f64>, usize)> {
    let n = g.len();
    if n == 0 {
        return Ok((Vec::new(), 0));
    }
    for (name, v) in [("alpha", opts.alpha), ("damping", opts.damping)] {
        if !(0.0..=1.0).contains(&v) {
            return Err(RankError::Invalid {
                what: name.into(),
                why: format!("{v} is not in [0, 1]"),
            });
        }
    }
    let prior = normalised_prior(n, prior)?;
    // Organic transition matrix p0 over the non-zero edges plus the self-link.
    let rows = SparseRows::from_dense(g);
    let mut p0: Vec<f64> = Vec::with_capacity(rows.vals.len());
    let mut stay = vec![0.0; n];
    for (u, s) in stay.iter_mut().enumerate() {
        let (cols, vals) = rows.row(u);
        let deg: f64 = cols
            .iter()
            .zip(vals)
            .filter(|(v, _)| **v != u)
            .map(|(_, w)| w)
            .sum();
        for (v, w) in cols.iter().zip(vals) {
            p0.push(if deg > 0.0 && *v != u {
                opts.alpha * w / deg
            } else {
                0.0
            });
        }
        *s = if deg > 0.0 { 1.0 - opts.alpha } else { 1.0 };
    }
    let mut p = vec![1.0 / n as f64; n];
    let mut visits = p.clone();
    let mut next = vec![0.0; n];
    let mut iterations = 0;
    for _ in 0..opts.max_iter {
        iterations += 1;
        let reinf: &[f64] = match opts.reinforcement {
            Reinforcement::Pointwise => &p,
            Reinforcement::Cumulative => &visits,
        };
        // next(v) = (1 − λ)·p*(v)·Σ_u p(u) + λ Σ_u p(u)·p0(u,v)·N(v)/D(u).
        let mass: f64 = p.iter().sum();
        for (nv, pv) in next.iter_mut().zip(&prior) {
            *nv = (1.0 - opts.damping) * pv * mass;
        }
        for u in 0..n {
            let (a, b) = (rows.start[u], rows.start[u + 1]);
            let cols = &rows.cols[a..b];
            let w = &p0[a..b];
            let d: f64 =
                stay[u] * reinf[u] + cols.iter().zip(w).map(|(v, x)| x * reinf[*v]).sum::<f64>();
            if d <= 0.0 {
                // Nothing reachable has been visited: the walk stays put.
                next[u] += opts.damping * p[u];
                continue;
            }
            let f = opts.damping * p[u] / d;
            next[u] += f * stay[u] * reinf[u];
            for (v, x) in cols.iter().zip(w) {
                next[*v] += f * x * reinf[*v];
            }
        }
        let err: f64 = p.iter().zip(&next).map(|(a, b)| (a - b).abs()).sum();
        std::mem::swap(&mut p, &mut next);
        for (c, x) in visits.iter_mut().zip(&p) {
            *c += x;
        }
        if err < n as f64 * opts.tol {
            break;
        }
    }
    Ok((p, iterations))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::graph::top_k;
    use crate::pagerank::{PageRankOptions, pagerank};

    /// The toy network of the DivRank paper's Fig. 1 (20 nodes, undirected, unit weights).
    pub(crate) fn toy() -> DenseGraph {
        let lists: [(usize, &[usize]); 5] = [
            (1, &[2, 3, 6, 7, 8, 9]),
            (2, &[1, 3, 10, 11, 12]),
            (3, &[1, 2, 15, 16, 17]),
            (4, &[11, 13, 14]),
            (5, &[17, 18, 19, 20]),
        ];
        let n = 20;
        let mut w = vec![0.0; n * n];
        for (a, bs) in lists {
            for &b in bs {
                w[(a - 1) * n + (b - 1)] = 1.0;
                w[(b - 1) * n + (a - 1)] = 1.0;
            }
        }
        DenseGraph::new(n, w, "toy").unwrap()
    }

    fn check(x: &[f64], want_top: [usize; 5], want: [f64; 5], tol: f64) {
        let top: Vec<usize> = top_k(x, 5).iter().map(|i| i + 1).collect();
        assert_eq!(top, want_top, "{x:?}");
        for (i, v) in want_top.iter().zip(want) {
            assert!((x[i - 1] - v).abs() < tol, "node {i}: {} vs {v}", x[i - 1]);
        }
    }

    #[test]
    fn toy_pagerank() {
        let x = pagerank(&toy(), None, &PageRankOptions::default()).unwrap();
        check(
            &x,
            [1, 2, 3, 5, 4],
            [0.136743, 0.111554, 0.111260, 0.102909, 0.079156],
            1e-6,
        );
    }

    #[test]
    fn toy_divrank_pointwise() {
        let x = divrank(&toy(), None, &DivRankOptions::default()).unwrap();
        assert!((x.iter().sum::<f64>() - 1.0).abs() < 1e-9);
        check(
            &x,
            [1, 5, 4, 2, 3],
            [0.362684, 0.204221, 0.157994, 0.066641, 0.062600],
            1e-5,
        );
    }

    #[test]
    fn toy_divrank_cumulative() {
        let opts = DivRankOptions {
            reinforcement: Reinforcement::Cumulative,
            ..Default::default()
        };
        let x = divrank(&toy(), None, &opts).unwrap();
        check(
            &x,
            [1, 5, 4, 2, 3],
            [0.348753, 0.202588, 0.155764, 0.077988, 0.071947],
            1e-5,
        );
    }
}
