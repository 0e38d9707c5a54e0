//! Multidimensional scaling of the candidate scenes' distance matrix: classical (Torgerson)
//! MDS and metric SMACOF (Guttman transform, de Leeuw 1977) for a 2-D view of the set.

use crate::{RankError, Result};
use nalgebra::{DMatrix, SymmetricEigen};

fn check_square(d: &[f64], n: usize) -> Result<()> {
    if d.len() != n * n {
        return Err(RankError::NotSquare {
            what: "distance matrix".into(),
            n,
            len: d.len(),
        });
    }
    if let Some(i) = d.iter().position(|x| !x.is_finite() || *x < 0.0) {
        return Err(RankError::BadEntry {
            what: "distance matrix".into(),
            row: i / n.max(1),
            col: i % n.max(1),
            value: d[i],
        });
    }
    Ok(())
}

/// Classical MDS result: coordinates (n rows of `dims`) and the top eigenvalues of
/// B = −½ J D² J.
#[derive(Clone, Debug)]
pub struct Embedding {
    pub points: Vec<Vec<f64>>,
    pub eigenvalues: Vec<f64>,
}

/// Classical MDS: X = V_k Λ_k^{1/2} from the top `dims` eigenpairs of the double-centred
/// squared distances (negative eigenvalues give zero coordinates).
pub fn classical_mds(d: &[f64], n: usize, dims: usize) -> Result<Embedding> {
    check_square(d, n)?;
    let d2 = DMatrix::from_fn(n, n, |i, j| d[i * n + j].powi(2));
    let row_mean: Vec<f64> = (0..n).map(|i| d2.row(i).mean()).collect();
    let all = d2.mean();
    let b = DMatrix::from_fn(n, n, |i, j| {
        -0.5 * (d2[(i, j)] - row_mean[i] - row_mean[j] + all)
    });
    let eig = SymmetricEigen::new(b);
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&a, &b| eig.eigenvalues[b].total_cmp(&eig.eigenvalues[a]));
    let k = dims.min(n);
    let eigenvalues: Vec<f64> = order.iter().take(k).map(|&i| eig.eigenvalues[i]).collect();
    let points = (0..n)
        .map(|r| {
            order
                .iter()
                .take(k)
                .map(|&c| eig.eigenvectors[(r, c)] * eig.eigenvalues[c].max(0.0).sqrt())
                .collect()
        })
        .collect();
    Ok(Embedding {
        points,
        eigenvalues,
    })
}

fn euclid(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).powi(2))
        .sum::<f64>()
        .sqrt()
}

/// Raw stress σ = Σ_{i<j} (d_ij(X) − δ_ij)².
pub fn stress(delta: &[f64], n: usize, x: &[Vec<f64>]) -> f64 {
    let mut s = 0.0;
    for i in 0..n {
        for j in i + 1..n {
            s += (euclid(&x[i], &x[j]) - delta[i * n + j]).powi(2);
        }
    }
    s
}

/// One Guttman transform X ← (1/n)·B(X)·X with b_ij = −δ_ij/d_ij(X) (0 where d_ij = 0) and
/// b_ii = −Σ_{j≠i} b_ij: the SMACOF majorisation step for unit weights.
pub fn guttman_step(delta: &[f64], n: usize, x: &[Vec<f64>]) -> Vec<Vec<f64>> {
    let dims = x.first().map_or(0, Vec::len);
    let mut out = vec![vec![0.0; dims]; n];
    for i in 0..n {
        let mut diag = 0.0;
        for j in 0..n {
            if i == j {
                continue;
            }
            let dij = euclid(&x[i], &x[j]);
            let bij = if dij > 1e-300 {
                -delta[i * n + j] / dij
            } else {
                0.0
            };
            diag -= bij;
            for (o, xj) in out[i].iter_mut().zip(&x[j]) {
                *o += bij * xj;
            }
        }
        for (o, xi) in out[i].iter_mut().zip(&x[i]) {
            *o = (*o + diag * xi) / n as f64;
        }
    }
    out
}

/// SMACOF from `init` (or the classical MDS solution): iterates until the relative stress
/// decrease is below `tol` or `max_iter` steps. Returns the points and the final stress.
pub fn smacof(
    delta: &[f64],
    n: usize,
    dims: usize,
    init: Option<Vec<Vec<f64>>>,
    max_iter: usize,
    tol: f64,
) -> Result<(Vec<Vec<f64>>, f64)> {
    check_square(delta, n)?;
    let mut x = match init {
        Some(x) => {
            if x.len() != n || x.iter().any(|r| r.len() != dims) {
                return Err(RankError::Length {
                    what: "SMACOF start configuration".into(),
                    expected: n * dims,
                    got: x.iter().map(Vec::len).sum(),
                });
            }
            x
        }
        None => classical_mds(delta, n, dims)?.points,
    };
    let mut s = stress(delta, n, &x);
    for _ in 0..max_iter {
        let y = guttman_step(delta, n, &x);
        let sy = stress(delta, n, &y);
        x = y;
        let done = s - sy <= tol * s.max(1e-300);
        s = sy;
        if done {
            break;
        }
    }
    Ok((x, s))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unit_square_classical() {
        let p = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]];
        let n = 4;
        let d: Vec<f64> = (0..16).map(|k| euclid(&p[k / 4], &p[k % 4])).collect();
        let e = classical_mds(&d, n, 2).unwrap();
        assert!((e.eigenvalues[0] - 1.0).abs() < 1e-12 && (e.eigenvalues[1] - 1.0).abs() < 1e-12);
        for i in 0..n {
            for j in 0..n {
                let got = euclid(&e.points[i], &e.points[j]);
                assert!((got - d[i * n + j]).abs() < 1e-12);
            }
        }
    }

    /// Borg & Groenen p. 154 (sklearn test_mds.py): one SMACOF iteration.
    #[test]
    fn one_smacof_iteration() {
        let delta = [
            0.0, 5.0, 3.0, 4.0, 5.0, 0.0, 2.0, 2.0, 3.0, 2.0, 0.0, 1.0, 4.0, 2.0, 1.0, 0.0,
        ];
        let z = vec![
            vec![-0.266, -0.539],
            vec![0.451, 0.252],
            vec![0.016, -0.238],
            vec![-0.200, 0.524],
        ];
        let want = [
            [-1.415, -2.471],
            [1.633, 1.107],
            [0.249, -0.067],
            [-0.468, 1.431],
        ];
        let (x, _) = smacof(&delta, 4, 2, Some(z.clone()), 1, 0.0).unwrap();
        for (a, b) in x.iter().zip(want) {
            assert!(
                (a[0] - b[0]).abs() < 1e-3 && (a[1] - b[1]).abs() < 1e-3,
                "{x:?}"
            );
        }
        // Majorisation never increases the stress.
        let (_, s) = smacof(&delta, 4, 2, Some(z.clone()), 50, 0.0).unwrap();
        assert!(s <= stress(&delta, 4, &x) + 1e-12);
        assert!(smacof(&delta, 3, 2, None, 1, 0.0).is_err());
    }
}
