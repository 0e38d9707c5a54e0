//! DivRank (Mei, Guo & Radev 2010; the thesis' diversity ranking [73]): a vertex-reinforced
//! random walk. Walk probabilities to a node grow with how much that node has been visited, so
//! mass concentrates on one node per dense region and the top-ranked nodes spread over the
//! graph's communities.
//!
//! Organic walk: p0(u,v) = α·w(u,v)/deg(u) for u ≠ v and p0(u,u) = 1 − α (an isolated node keeps
//! all its mass). Step T: p_T(u,v) = (1 − λ)·p*(v) + λ·p0(u,v)·N_T(v)/D_T(u) with
//! D_T(u) = Σ_v p0(u,v)·N_T(v), and p_{T+1}(v) = Σ_u p_T(u)·p_T(u,v). Pointwise DivRank uses
//! N_T = p_T; cumulative DivRank uses the visit count N_T = Σ_{t≤T} p_t.

use crate::gather::{Isa, gather_dot_unchecked};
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
    /// Walk steps at most.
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
    OrganicWalk::new(g, opts.alpha)?.divrank(prior, opts)
}

/// The organic walk p0 of a graph for one α, kept in both row and column order so that the
/// reinforced walk's two sums per step are both gathers. It depends on the graph and α only, so
/// re-ranking with a new prior reuses it.
#[derive(Clone, Debug)]
pub struct OrganicWalk {
    alpha: f64,
    /// p0(u, ·) including the self-link: `row_cols[k]`, `row_p0[k]` for k in `row_start[u]..row_start[u+1]`.
    row_start: Vec<usize>,
    row_cols: Vec<u32>,
    row_p0: Vec<f64>,
    /// p0(·, v) for each target v: sources `col_rows[k]`, values `col_p0[k]`.
    col_start: Vec<usize>,
    col_rows: Vec<u32>,
    col_p0: Vec<f64>,
    /// Instruction set of the gathers (the widest this CPU has, unless set).
    isa: Isa,
}

impl OrganicWalk {
    pub fn new(g: &DenseGraph, alpha: f64) -> Result<Self> {
        check_unit("alpha", alpha)?;
        let n = g.len();
        if i32::try_from(n).is_err() {
            return Err(RankError::Invalid {
                what: "graph".into(),
                why: format!("{n} nodes is more than the walk can index"),
            });
        }
        let rows = SparseRows::from_dense(g);
        let mut row_start = Vec::with_capacity(n + 1);
        let mut row_cols = Vec::with_capacity(rows.cols.len() + n);
        let mut row_p0 = Vec::with_capacity(rows.cols.len() + n);
        let mut in_degree = vec![0usize; n];
        row_start.push(0);
        for u in 0..n {
            let (cols, vals) = rows.row(u);
            let deg: f64 = cols
                .iter()
                .zip(vals)
                .filter(|(v, _)| **v != u)
                .map(|(_, w)| w)
                .sum();
            if deg > 0.0 {
                for (v, w) in cols.iter().zip(vals).filter(|(v, _)| **v != u) {
                    row_cols.push(*v as u32);
                    row_p0.push(alpha * w / deg);
                    in_degree[*v] += 1;
                }
            }
            row_cols.push(u as u32);
            row_p0.push(if deg > 0.0 { 1.0 - alpha } else { 1.0 });
            in_degree[u] += 1;
            row_start.push(row_cols.len());
        }
        let mut col_start = Vec::with_capacity(n + 1);
        col_start.push(0);
        for d in &in_degree {
            col_start.push(col_start.last().copied().unwrap_or(0) + d);
        }
        let mut fill = col_start.clone();
        let mut col_rows = vec![0u32; row_cols.len()];
        let mut col_p0 = vec![0.0; row_cols.len()];
        for u in 0..n {
            for k in row_start[u]..row_start[u + 1] {
                let v = row_cols[k] as usize;
                col_rows[fill[v]] = u as u32;
                col_p0[fill[v]] = row_p0[k];
                fill[v] += 1;
            }
        }
        Ok(Self {
            alpha,
            row_start,
            row_cols,
            row_p0,
            col_start,
            col_rows,
            col_p0,
            isa: Isa::best(),
        })
    }

    /// The same walk run with the gathers of `isa` (benchmarks and tests compare them).
    pub fn with_isa(mut self, isa: Isa) -> Self {
        self.isa = isa;
        self
    }

    pub fn isa(&self) -> Isa {
        self.isa
    }

    pub fn len(&self) -> usize {
        self.row_start.len().saturating_sub(1)
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    pub fn alpha(&self) -> f64 {
        self.alpha
    }

    /// Runs the reinforced walk; `opts.alpha` is ignored (the walk's own α is used). Returns
    /// the scores and the walk steps taken.
    pub fn divrank(
        &self,
        prior: Option<&[f64]>,
        opts: &DivRankOptions,
    ) -> Result<(Vec<f64>, usize)> {
        let n = self.len();
        if n == 0 {
            return Ok((Vec::new(), 0));
        }
        check_unit("damping", opts.damping)?;
        let prior = normalised_prior(n, prior)?;
        let threshold = n as f64 * opts.tol;
        let mut p = vec![1.0 / n as f64; n];
        let mut visits = p.clone();
        let mut next = vec![0.0; n];
        // f(u) = λ·p(u)/D(u): what u sends per unit of p0·N along its reinforced edges.
        let mut f = vec![0.0; n];
        for it in 1..=opts.max_iter {
            let reinf: &[f64] = match opts.reinforcement {
                Reinforcement::Pointwise => &p,
                Reinforcement::Cumulative => &visits,
            };
            self.step(&p, reinf, &prior, opts.damping, &mut f, &mut next);
            let err: f64 = p.iter().zip(&next).map(|(a, b)| (a - b).abs()).sum();
            std::mem::swap(&mut p, &mut next);
            if opts.reinforcement == Reinforcement::Cumulative {
                for (c, x) in visits.iter_mut().zip(&p) {
                    *c += x;
                }
            }
            if err < threshold {
                return Ok((p, it));
            }
        }
        Ok((p, opts.max_iter))
    }

    /// One step of the reinforced walk with reinforcement N:
    /// next(v) = (1 − λ)·p*(v)·Σp + N(v)·Σ_u f(u)·p0(u,v), f(u) = λ·p(u)/D(u),
    /// D(u) = Σ_v p0(u,v)·N(v); a walker with nothing visited in reach stays put.
    fn step(
        &self,
        p: &[f64],
        reinf: &[f64],
        prior: &[f64],
        lambda: f64,
        f: &mut [f64],
        next: &mut [f64],
    ) {
        let n = self.len();
        if [p.len(), reinf.len(), prior.len(), f.len(), next.len()] != [n; 5] {
            return;
        }
        let mass: f64 = p.iter().sum();
        for (u, fu) in f.iter_mut().enumerate() {
            let (a, b) = (self.row_start[u], self.row_start[u + 1]);
            // SAFETY: `new` stores only node ids < n ≤ i32::MAX, and reinf.len() == n.
            let d = unsafe {
                gather_dot_unchecked(self.isa, &self.row_cols[a..b], &self.row_p0[a..b], reinf)
            };
            *fu = if d > 0.0 { lambda * p[u] / d } else { 0.0 };
        }
        for (v, nv) in next.iter_mut().enumerate() {
            let (a, b) = (self.col_start[v], self.col_start[v + 1]);
            // SAFETY: as above, with f.len() == n.
            let inflow = unsafe {
                gather_dot_unchecked(self.isa, &self.col_rows[a..b], &self.col_p0[a..b], f)
            };
            let stuck = if f[v] == 0.0 { lambda * p[v] } else { 0.0 };
            *nv = (1.0 - lambda) * prior[v] * mass + reinf[v] * inflow + stuck;
        }
    }
}

fn check_unit(name: &str, v: f64) -> Result<()> {
    if (0.0..=1.0).contains(&v) {
        Ok(())
    } else {
        Err(RankError::Invalid {
            what: name.into(),
            why: format!("{v} is not in [0, 1]"),
        })
    }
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

    /// The sparse two-gather walk equals the definition evaluated densely, on a random
    /// weighted directed graph with an isolated node, for both reinforcements and every
    /// instruction set of the gathers.
    #[test]
    fn sparse_walk_matches_the_dense_definition() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
        let n = 23;
        let mut w: Vec<f64> = (0..n * n)
            .map(|_| {
                if rng.random::<f64>() < 0.3 {
                    rng.random::<f64>()
                } else {
                    0.0
                }
            })
            .collect();
        for u in 0..n {
            w[u * n + u] = 0.0;
            w[u * n + 7] = 0.0;
            w[7 * n + u] = 0.0;
        }
        let g = DenseGraph::new(n, w.clone(), "t").unwrap();
        let prior: Vec<f64> = (0..n).map(|i| 1.0 + (i % 5) as f64).collect();
        let (alpha, lambda) = (0.3, 0.8);
        for reinforcement in [Reinforcement::Pointwise, Reinforcement::Cumulative] {
            let o = DivRankOptions {
                alpha,
                damping: lambda,
                reinforcement,
                tol: 0.0,
                max_iter: 40,
            };
            let fast: Vec<Vec<f64>> = Isa::available()
                .into_iter()
                .map(|isa| {
                    let walk = OrganicWalk::new(&g, alpha).unwrap().with_isa(isa);
                    walk.divrank(Some(&prior), &o).unwrap().0
                })
                .collect();
            // Dense: p0 with self-links, then 40 steps of the definition.
            let ps: f64 = prior.iter().sum();
            let mut p0 = vec![0.0; n * n];
            for u in 0..n {
                let deg: f64 = w[u * n..(u + 1) * n].iter().sum();
                for v in 0..n {
                    p0[u * n + v] = if deg > 0.0 {
                        alpha * w[u * n + v] / deg
                    } else {
                        0.0
                    };
                }
                p0[u * n + u] = if deg > 0.0 { 1.0 - alpha } else { 1.0 };
            }
            let mut p = vec![1.0 / n as f64; n];
            let mut visits = p.clone();
            for _ in 0..40 {
                let r = if reinforcement == Reinforcement::Pointwise {
                    &p
                } else {
                    &visits
                };
                let mut next = vec![0.0; n];
                for u in 0..n {
                    let d: f64 = (0..n).map(|v| p0[u * n + v] * r[v]).sum();
                    for v in 0..n {
                        next[v] += p[u]
                            * ((1.0 - lambda) * prior[v] / ps + lambda * p0[u * n + v] * r[v] / d);
                    }
                }
                p = next;
                for (c, x) in visits.iter_mut().zip(&p) {
                    *c += x;
                }
            }
            for fast in &fast {
                for (a, b) in fast.iter().zip(&p) {
                    assert!((a - b).abs() < 1e-13, "{reinforcement:?}: {a} vs {b}");
                }
                assert!(fast[7] > 0.0 && (fast.iter().sum::<f64>() - 1.0).abs() < 1e-12);
            }
        }
    }
}
