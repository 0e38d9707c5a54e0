//! Differential k-NN regression (§5.2.3, Eq. 5.9): the change of skill parameters ΔX for a
//! wanted change of task ΔY, as the inverse-distance weighted mean of the k examples whose
//! ΔY_i lie nearest in the weighted norm ‖ΔY − ΔY_i‖_w.

use serde::{Deserialize, Serialize};

/// One differential example (ΔX_j, ΔY_j) = (X_j − X0, Y_j − Y0).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Example {
    pub dx: Vec<f64>,
    pub dy: Vec<f64>,
}

/// The examples, the neighbour count k and the task-space weights w.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct KnnRegression {
    pub examples: Vec<Example>,
    pub k: usize,
    pub weights: Vec<f64>,
}

impl KnnRegression {
    /// Eq. 5.9: ΔX = Σ_{i ∈ kNN} (d_i⁻¹ / D) ΔX_i with D = Σ d_i⁻¹. An example at distance 0 is
    /// returned as it is. `None` without examples.
    pub fn predict(&self, dy: &[f64]) -> Option<Vec<f64>> {
        let mut near: Vec<(f64, usize)> = self
            .examples
            .iter()
            .enumerate()
            .map(|(i, e)| (self.distance(dy, &e.dy), i))
            .filter(|(d, _)| d.is_finite())
            .collect();
        near.sort_unstable_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        near.truncate(self.k.max(1));
        let (d0, i0) = *near.first()?;
        let dim = self.examples.get(i0)?.dx.len();
        if d0 <= f64::EPSILON {
            return Some(self.examples.get(i0)?.dx.clone());
        }
        let total: f64 = near.iter().map(|(d, _)| 1.0 / d).sum();
        let mut out = vec![0.0; dim];
        for (d, i) in &near {
            if let Some(e) = self.examples.get(*i) {
                for (o, x) in out.iter_mut().zip(&e.dx) {
                    *o += x / (d * total);
                }
            }
        }
        Some(out)
    }

    /// ‖a − b‖_w = sqrt(Σ w_i (a_i − b_i)²), missing weights being 1.
    pub fn distance(&self, a: &[f64], b: &[f64]) -> f64 {
        a.iter()
            .zip(b)
            .enumerate()
            .map(|(i, (x, y))| self.weights.get(i).copied().unwrap_or(1.0) * (x - y) * (x - y))
            .sum::<f64>()
            .sqrt()
    }
}
