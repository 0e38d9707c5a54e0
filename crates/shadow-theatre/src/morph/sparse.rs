//! Symmetric positive definite solves for the ARAP systems: a reverse Cuthill–McKee ordering
//! of the mesh graph and a Cholesky factorization in envelope (profile) storage, computed once
//! per handle set and reused for every frame.

use std::collections::BTreeMap;
use std::collections::VecDeque;

/// A symmetric matrix assembled from (row, column, value) contributions; only the lower
/// triangle is kept.
#[derive(Clone, Debug, Default)]
pub(crate) struct SymmetricBuilder {
    n: usize,
    entries: BTreeMap<(usize, usize), f64>,
}

impl SymmetricBuilder {
    pub(crate) fn new(n: usize) -> Self {
        Self {
            n,
            entries: BTreeMap::new(),
        }
    }

    /// Adds `value` at (i, j); (i, j) and (j, i) are the same entry.
    pub(crate) fn add(&mut self, i: usize, j: usize, value: f64) {
        let key = if i >= j { (i, j) } else { (j, i) };
        *self.entries.entry(key).or_insert(0.0) += value;
    }

    pub(crate) fn dim(&self) -> usize {
        self.n
    }

    /// Lower-triangle entries (i ≥ j).
    pub(crate) fn lower(&self) -> impl Iterator<Item = (usize, usize, f64)> + '_ {
        self.entries.iter().map(|(&(i, j), &v)| (i, j, v))
    }
}

/// Why a factorization failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FactorError {
    #[error("matrix is not positive definite (pivot {pivot} at row {row})")]
    NotPositiveDefinite { row: usize, pivot: f64 },
}

/// Reverse Cuthill–McKee order of the graph given by `adjacency` (one list per node): returns
/// `order` with `order[k]` = the node placed at position k.
pub(crate) fn reverse_cuthill_mckee(adjacency: &[Vec<usize>]) -> Vec<usize> {
    let n = adjacency.len();
    let degree = |v: usize| adjacency[v].len();
    let mut placed = vec![false; n];
    let mut order = Vec::with_capacity(n);
    let mut by_degree: Vec<usize> = (0..n).collect();
    by_degree.sort_by_key(|&v| (degree(v), v));
    for &seed in &by_degree {
        if placed[seed] {
            continue;
        }
        let start = pseudo_peripheral(adjacency, seed);
        placed[start] = true;
        let mut queue = VecDeque::from([start]);
        while let Some(v) = queue.pop_front() {
            order.push(v);
            let mut next: Vec<usize> = adjacency[v]
                .iter()
                .copied()
                .filter(|&w| !placed[w])
                .collect();
            next.sort_by_key(|&w| (degree(w), w));
            next.dedup();
            for w in next {
                placed[w] = true;
                queue.push_back(w);
            }
        }
    }
    order.reverse();
    order
}

/// A node far from `seed` in its component (a few rounds of George–Liu's search).
fn pseudo_peripheral(adjacency: &[Vec<usize>], seed: usize) -> usize {
    let mut current = seed;
    let mut eccentricity = 0usize;
    for _ in 0..4 {
        let levels = bfs_levels(adjacency, current);
        let far = levels.iter().copied().flatten().max().unwrap_or(0);
        if far <= eccentricity && current != seed {
            break;
        }
        eccentricity = far;
        let candidate = levels
            .iter()
            .enumerate()
            .filter(|(_, l)| **l == Some(far))
            .map(|(v, _)| v)
            .min_by_key(|&v| (adjacency[v].len(), v));
        match candidate {
            Some(c) if c != current => current = c,
            _ => break,
        }
    }
    current
}

fn bfs_levels(adjacency: &[Vec<usize>], start: usize) -> Vec<Option<usize>> {
    let mut level = vec![None; adjacency.len()];
    level[start] = Some(0);
    let mut queue = VecDeque::from([start]);
    while let Some(v) = queue.pop_front() {
        let l = level[v].unwrap_or(0);
        for &w in &adjacency[v] {
            if level[w].is_none() {
                level[w] = Some(l + 1);
                queue.push_back(w);
            }
        }
    }
    level
}

/// Cholesky factor `L` (A = L Lᵀ) in envelope storage: row i holds columns `first[i]..=i`.
#[derive(Clone, Debug)]
pub(crate) struct EnvelopeCholesky {
    first: Vec<usize>,
    offset: Vec<usize>,
    values: Vec<f64>,
}

impl EnvelopeCholesky {
    /// Factors the symmetric matrix; `A` must be positive definite.
    pub(crate) fn factor(a: &SymmetricBuilder) -> Result<Self, FactorError> {
        let n = a.dim();
        let mut first: Vec<usize> = (0..n).collect();
        for (i, j, _) in a.lower() {
            first[i] = first[i].min(j);
        }
        let mut offset = Vec::with_capacity(n + 1);
        offset.push(0usize);
        for i in 0..n {
            offset.push(offset[i] + (i - first[i] + 1));
        }
        let mut values = vec![0.0; offset[n]];
        for (i, j, v) in a.lower() {
            values[offset[i] + (j - first[i])] += v;
        }
        let mut chol = Self {
            first,
            offset,
            values,
        };
        for i in 0..n {
            let fi = chol.first[i];
            for j in fi..i {
                let fj = chol.first[j];
                let k0 = fi.max(fj);
                let mut s = chol.values[chol.offset[i] + (j - fi)];
                for k in k0..j {
                    s -= chol.values[chol.offset[i] + (k - fi)]
                        * chol.values[chol.offset[j] + (k - fj)];
                }
                let diag = chol.values[chol.offset[j] + (j - fj)];
                chol.values[chol.offset[i] + (j - fi)] = s / diag;
            }
            let mut s = chol.values[chol.offset[i] + (i - fi)];
            let scale = s.abs().max(f64::MIN_POSITIVE);
            for k in fi..i {
                let l = chol.values[chol.offset[i] + (k - fi)];
                s -= l * l;
            }
            if s.is_nan() || s <= 1e-12 * scale {
                return Err(FactorError::NotPositiveDefinite { row: i, pivot: s });
            }
            chol.values[chol.offset[i] + (i - fi)] = s.sqrt();
        }
        Ok(chol)
    }

    pub(crate) fn dim(&self) -> usize {
        self.first.len()
    }

    /// Stored entries (a measure of fill).
    pub(crate) fn stored(&self) -> usize {
        self.values.len()
    }

    /// Row i of L: columns `first[i]..=i`.
    fn row(&self, i: usize) -> &[f64] {
        &self.values[self.offset[i]..self.offset[i + 1]]
    }

    /// Solves A x = b in place.
    pub(crate) fn solve_in_place(&self, b: &mut [f64]) {
        let n = self.dim();
        for i in 0..n {
            let (fi, row) = (self.first[i], self.row(i));
            let dot: f64 = row[..i - fi]
                .iter()
                .zip(&b[fi..i])
                .map(|(l, x)| l * x)
                .sum();
            b[i] = (b[i] - dot) / row[i - fi];
        }
        for i in (0..n).rev() {
            let (fi, row) = (self.first[i], self.row(i));
            b[i] /= row[i - fi];
            let xi = b[i];
            for (bk, l) in b[fi..i].iter_mut().zip(&row[..i - fi]) {
                *bk -= l * xi;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn envelope_cholesky_solves_a_path_laplacian_with_one_end_fixed() {
        // Path graph 0-1-2-3-4 with node 0 grounded: tridiagonal [2 -1; -1 2 -1; …; -1 1].
        let n = 5;
        let mut a = SymmetricBuilder::new(n);
        for i in 0..n {
            a.add(i, i, if i + 1 == n { 1.0 } else { 2.0 });
            if i + 1 < n {
                a.add(i + 1, i, -1.0);
            }
        }
        let chol = EnvelopeCholesky::factor(&a).unwrap();
        let mut x = vec![1.0; n];
        chol.solve_in_place(&mut x);
        // The exact solution of this system is x_i = (i+1)(2n - i)/2 − … : check A x = b.
        for i in 0..n {
            let mut ax = x[i] * if i + 1 == n { 1.0 } else { 2.0 };
            if i > 0 {
                ax -= x[i - 1];
            }
            if i + 1 < n {
                ax -= x[i + 1];
            }
            assert!((ax - 1.0).abs() < 1e-12, "row {i}: {ax}");
        }
        assert!((x[n - 1] - 15.0).abs() < 1e-12, "{x:?}");
    }

    #[test]
    fn a_singular_laplacian_is_reported() {
        let mut a = SymmetricBuilder::new(3);
        for (i, j) in [(0, 1), (1, 2)] {
            a.add(i, i, 1.0);
            a.add(j, j, 1.0);
            a.add(i, j, -1.0);
        }
        assert!(matches!(
            EnvelopeCholesky::factor(&a),
            Err(FactorError::NotPositiveDefinite { row: 2, .. })
        ));
    }

    #[test]
    fn rcm_reduces_the_bandwidth_of_a_shuffled_grid() {
        let side = 12;
        let n = side * side;
        // A scrambled labelling of a grid graph.
        let label = |x: usize, y: usize| (x * side + y) * 37 % n;
        let mut adjacency = vec![Vec::new(); n];
        for y in 0..side {
            for x in 0..side {
                if x + 1 < side {
                    adjacency[label(x, y)].push(label(x + 1, y));
                    adjacency[label(x + 1, y)].push(label(x, y));
                }
                if y + 1 < side {
                    adjacency[label(x, y)].push(label(x, y + 1));
                    adjacency[label(x, y + 1)].push(label(x, y));
                }
            }
        }
        let bandwidth = |position: &[usize]| {
            (0..n)
                .flat_map(|v| adjacency[v].iter().map(move |&w| (v, w)))
                .map(|(v, w)| position[v].abs_diff(position[w]))
                .max()
                .unwrap()
        };
        let identity: Vec<usize> = (0..n).collect();
        let order = reverse_cuthill_mckee(&adjacency);
        let mut position = vec![0; n];
        for (k, &v) in order.iter().enumerate() {
            position[v] = k;
        }
        let mut sorted = order.clone();
        sorted.sort_unstable();
        assert_eq!(sorted, identity, "a permutation");
        assert!(bandwidth(&identity) > 60);
        assert!(bandwidth(&position) <= side + 1, "{}", bandwidth(&position));
    }
}
