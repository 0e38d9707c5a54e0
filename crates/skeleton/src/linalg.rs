//! Dense symmetric positive-definite solves for small systems: the damped normal equations of
//! IK and the constraint Schur complement of the Laplacian path edit.

/// The Cholesky factor L (a = L Lᵀ) of a symmetric positive-definite row-major n × n matrix.
#[derive(Clone, Debug)]
pub struct Cholesky {
    /// L in the lower triangle (the upper triangle holds what `a` had).
    l: Vec<f64>,
    n: usize,
}

impl Cholesky {
    /// Factors `a`, reading its lower triangle. `None` when the sizes disagree or a pivot is
    /// not a finite number above `min_pivot` (0 for plain positive definiteness; a relative
    /// threshold such as 1e-12 × max diagonal rejects numerically dependent rows).
    pub fn factor(mut a: Vec<f64>, n: usize, min_pivot: f64) -> Option<Self> {
        if a.len() != n * n {
            return None;
        }
        for j in 0..n {
            let mut d = a[j * n + j];
            for k in 0..j {
                d -= a[j * n + k] * a[j * n + k];
            }
            if !d.is_finite() || d <= min_pivot {
                return None;
            }
            let d = d.sqrt();
            a[j * n + j] = d;
            for i in j + 1..n {
                let mut s = a[i * n + j];
                for k in 0..j {
                    s -= a[i * n + k] * a[j * n + k];
                }
                a[i * n + j] = s / d;
            }
        }
        Some(Self { l: a, n })
    }

    pub fn len(&self) -> usize {
        self.n
    }

    pub fn is_empty(&self) -> bool {
        self.n == 0
    }

    /// Solves a x = b in place (`b` becomes x); `false` when `b` has the wrong length.
    pub fn solve_in_place(&self, b: &mut [f64]) -> bool {
        let (n, l) = (self.n, &self.l);
        if b.len() != n {
            return false;
        }
        // Forward: L y = b.
        for i in 0..n {
            let mut s = b[i];
            for k in 0..i {
                s -= l[i * n + k] * b[k];
            }
            b[i] = s / l[i * n + i];
        }
        // Backward: Lᵀ x = y.
        for i in (0..n).rev() {
            let mut s = b[i];
            for k in i + 1..n {
                s -= l[k * n + i] * b[k];
            }
            b[i] = s / l[i * n + i];
        }
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn solves_3x3() {
        // a = M Mᵀ + I for M = [[1,2,0],[0,1,3],[1,0,1]].
        let a = vec![6.0, 2.0, 1.0, 2.0, 11.0, 3.0, 1.0, 3.0, 3.0];
        let x = [1.0, -2.0, 0.5];
        let mut b: Vec<f64> = (0..3)
            .map(|i| (0..3).map(|k| a[i * 3 + k] * x[k]).sum())
            .collect();
        let c = Cholesky::factor(a, 3, 0.0).unwrap();
        assert!(c.solve_in_place(&mut b));
        for (got, want) in b.iter().zip(x) {
            assert!((got - want).abs() < 1e-12);
        }
        assert!(!c.solve_in_place(&mut [1.0, 2.0]));
    }

    #[test]
    fn rejects_indefinite_and_nearly_singular() {
        assert!(Cholesky::factor(vec![1.0, 2.0, 2.0, 1.0], 2, 0.0).is_none());
        // Second pivot 1e-13: positive definite, but below a 1e-12 pivot threshold.
        let a = vec![1.0, 1.0, 1.0, 1.0 + 1e-13];
        assert!(Cholesky::factor(a.clone(), 2, 0.0).is_some());
        assert!(Cholesky::factor(a, 2, 1e-12).is_none());
        assert!(Cholesky::factor(vec![1.0; 3], 2, 0.0).is_none());
    }
}
