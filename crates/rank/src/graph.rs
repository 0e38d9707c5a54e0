//! Dense weighted graphs: the ranking graph of scenes (similarity as edge weight) or any graph
//! read from `source,target[,weight]` rows.

use crate::{RankError, Result};
use std::collections::HashMap;
use std::path::Path;

/// `w[u·n + v]` is the weight of the edge u → v (0 = no edge).
#[derive(Clone, Debug, PartialEq)]
pub struct DenseGraph {
    n: usize,
    w: Vec<f64>,
}

impl DenseGraph {
    /// Checks that `w` is n×n with finite non-negative entries.
    pub fn new(n: usize, w: Vec<f64>, what: &str) -> Result<Self> {
        if w.len() != n * n {
            return Err(RankError::NotSquare {
                what: what.into(),
                n,
                len: w.len(),
            });
        }
        if let Some(i) = w.iter().position(|x| !x.is_finite() || *x < 0.0) {
            return Err(RankError::BadEntry {
                what: what.into(),
                row: i / n.max(1),
                col: i % n.max(1),
                value: w[i],
            });
        }
        Ok(Self { n, w })
    }

    /// Similarity graph without self-loops from a symmetric similarity matrix.
    pub fn from_similarity(n: usize, s: &[f64], what: &str) -> Result<Self> {
        let mut w = s.to_vec();
        for u in 0..n.min(w.len()) {
            if let Some(x) = w.get_mut(u * n + u) {
                *x = 0.0;
            }
        }
        Self::new(n, w, what)
    }

    pub fn len(&self) -> usize {
        self.n
    }

    pub fn is_empty(&self) -> bool {
        self.n == 0
    }

    pub fn weight(&self, u: usize, v: usize) -> f64 {
        self.w.get(u * self.n + v).copied().unwrap_or(0.0)
    }

    /// Outgoing weights of `u`.
    pub fn row(&self, u: usize) -> &[f64] {
        self.w.get(u * self.n..(u + 1) * self.n).unwrap_or(&[])
    }

    /// Σ_v w(u, v).
    pub fn out_degree(&self, u: usize) -> f64 {
        self.row(u).iter().sum()
    }
}

/// Compressed sparse rows of a graph's non-zero edges (`u → cols[k]` with weight `vals[k]` for
/// `k` in `start[u]..start[u+1]`); the iterations of PageRank and DivRank run over these.
#[derive(Clone, Debug)]
pub struct SparseRows {
    pub start: Vec<usize>,
    pub cols: Vec<usize>,
    pub vals: Vec<f64>,
}

impl SparseRows {
    pub fn from_dense(g: &DenseGraph) -> Self {
        let mut start = Vec::with_capacity(g.n + 1);
        let mut cols = Vec::new();
        let mut vals = Vec::new();
        start.push(0);
        for u in 0..g.n {
            for (v, &w) in g.row(u).iter().enumerate() {
                if w > 0.0 {
                    cols.push(v);
                    vals.push(w);
                }
            }
            start.push(cols.len());
        }
        Self { start, cols, vals }
    }

    /// Number of nodes.
    pub fn len(&self) -> usize {
        self.start.len().saturating_sub(1)
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// (targets, weights) of `u`'s out-edges.
    pub fn row(&self, u: usize) -> (&[usize], &[f64]) {
        let (a, b) = (self.start[u], self.start[u + 1]);
        (&self.cols[a..b], &self.vals[a..b])
    }
}

impl DenseGraph {
    /// Keeps each node's `k` heaviest edges, symmetrised (an edge stays if either end keeps
    /// it). `k = 0` or `k ≥ n − 1` keeps every edge.
    pub fn nearest_neighbours(&self, k: usize) -> DenseGraph {
        let n = self.n;
        if k == 0 || k + 1 >= n {
            return self.clone();
        }
        let mut keep = vec![false; n * n];
        for u in 0..n {
            let mut idx: Vec<usize> = (0..n)
                .filter(|&v| v != u && self.weight(u, v) > 0.0)
                .collect();
            idx.sort_by(|&a, &b| {
                self.weight(u, b)
                    .total_cmp(&self.weight(u, a))
                    .then(a.cmp(&b))
            });
            for &v in idx.iter().take(k) {
                keep[u * n + v] = true;
                keep[v * n + u] = true;
            }
        }
        let w = (0..n * n)
            .map(|i| if keep[i] { self.w[i] } else { 0.0 })
            .collect();
        DenseGraph { n, w }
    }
}

/// A graph read from edge rows, with its node names in first-seen order.
#[derive(Clone, Debug)]
pub struct NamedGraph {
    pub names: Vec<String>,
    pub graph: DenseGraph,
}

/// Parses `source,target[,weight]` rows (blank lines and `#` comments skipped; a first row
/// `source,target[,weight]` is a header). Unweighted rows count 1; repeated edges add up.
/// Undirected graphs get both directions. Errors name `path:line`.
pub fn parse_edges(text: &str, path: &Path, weighted: bool, directed: bool) -> Result<NamedGraph> {
    let mut index: HashMap<String, usize> = HashMap::new();
    let mut names: Vec<String> = Vec::new();
    let mut edges: Vec<(usize, usize, f64)> = Vec::new();
    let bad = |line: usize, what: String| RankError::File {
        path: path.to_path_buf(),
        what: format!("line {line}: {what}"),
    };
    for (i, raw) in text.lines().enumerate() {
        let line_no = i + 1;
        let line = raw.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let cols: Vec<&str> = line.split(',').map(str::trim).collect();
        if edges.is_empty()
            && names.is_empty()
            && cols
                .first()
                .is_some_and(|c| c.eq_ignore_ascii_case("source"))
        {
            continue;
        }
        let want = if weighted { 3 } else { 2 };
        if cols.len() < 2 || cols.len() > 3 || (weighted && cols.len() != 3) {
            return Err(bad(
                line_no,
                format!(
                    "expected {} columns (source,target{}), got {}",
                    want,
                    if weighted { ",weight" } else { "[,weight]" },
                    cols.len()
                ),
            ));
        }
        let (s, t) = (cols[0], cols[1]);
        if s.is_empty() || t.is_empty() {
            return Err(bad(line_no, "empty node id".into()));
        }
        let w = if weighted {
            let c = cols[2];
            let w: f64 = c
                .parse()
                .map_err(|_| bad(line_no, format!("weight '{c}' is not a number")))?;
            if !w.is_finite() || w < 0.0 {
                return Err(bad(
                    line_no,
                    format!("weight {w} must be finite and non-negative"),
                ));
            }
            w
        } else {
            1.0
        };
        let mut id = |name: &str| -> usize {
            if let Some(&k) = index.get(name) {
                return k;
            }
            let k = names.len();
            names.push(name.to_string());
            index.insert(name.to_string(), k);
            k
        };
        let (a, b) = (id(s), id(t));
        edges.push((a, b, w));
    }
    let n = names.len();
    let mut w = vec![0.0; n * n];
    for (a, b, x) in edges {
        w[a * n + b] += x;
        if !directed && a != b {
            w[b * n + a] += x;
        }
    }
    let graph = DenseGraph::new(n, w, &path.display().to_string())?;
    Ok(NamedGraph { names, graph })
}

/// Indices sorted by decreasing score (ties by index).
pub fn top_k(scores: &[f64], k: usize) -> Vec<usize> {
    let mut idx: Vec<usize> = (0..scores.len()).collect();
    idx.sort_by(|&a, &b| scores[b].total_cmp(&scores[a]).then(a.cmp(&b)));
    idx.truncate(k);
    idx
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn edges_undirected_weighted_and_errors() {
        let p = Path::new("e.csv");
        let g = parse_edges("source,target,weight\na,b,2\nb,c,0.5\n", p, true, false).unwrap();
        assert_eq!(g.names, vec!["a", "b", "c"]);
        assert_eq!(g.graph.weight(0, 1), 2.0);
        assert_eq!(g.graph.weight(1, 0), 2.0);
        assert_eq!(g.graph.weight(2, 1), 0.5);
        assert_eq!(g.graph.weight(0, 2), 0.0);
        let d = parse_edges("a,b\na,b\n", p, false, true).unwrap();
        assert_eq!(d.graph.weight(0, 1), 2.0);
        assert_eq!(d.graph.weight(1, 0), 0.0);
        let e = parse_edges("a,b,1\n\nb,c,x\n", p, true, false).unwrap_err();
        assert!(e.to_string().contains("e.csv': line 3"), "{e}");
        let e = parse_edges("a,b\nc\n", p, false, false).unwrap_err();
        assert!(e.to_string().contains("line 2"), "{e}");
    }

    #[test]
    fn sparse_rows_and_neighbours() {
        // Path a-b-c plus a weak a-c edge.
        let w = vec![0.0, 3.0, 1.0, 3.0, 0.0, 2.0, 1.0, 2.0, 0.0];
        let g = DenseGraph::new(3, w, "t").unwrap();
        let s = SparseRows::from_dense(&g);
        assert_eq!(s.row(0), (&[1usize, 2][..], &[3.0, 1.0][..]));
        let k1 = g.nearest_neighbours(1);
        // a keeps b, b keeps a, c keeps b: a-c goes.
        assert_eq!(k1.weight(0, 2), 0.0);
        assert_eq!(k1.weight(2, 1), 2.0);
        assert_eq!(k1.weight(1, 2), 2.0);
        assert_eq!(g.nearest_neighbours(0), g);
    }

    #[test]
    fn top_k_orders_by_score() {
        assert_eq!(top_k(&[0.1, 0.5, 0.3, 0.5], 3), vec![1, 3, 2]);
    }
}
