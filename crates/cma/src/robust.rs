//! Robust evaluation (thesis §5.3.2, optimisation under uncertainty): the fitness of x is the
//! mean of f over k perturbations drawn from N(x, diag(σ_r²)). Perturbations are drawn on the
//! calling thread (deterministic) and evaluated in parallel.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

use crate::strategy::{Cma, CmaOptions, fill_normal};
use crate::{CmaError, CmaResult, result_of};

/// Perturbation model.
#[derive(Debug, Clone, PartialEq)]
pub struct RobustOptions {
    /// Number of perturbations per candidate.
    pub k: usize,
    /// Standard deviation of the perturbation per coordinate (full length).
    pub sigma_r: Vec<f64>,
    /// Seed of the perturbation stream.
    pub seed: u64,
}

/// Robust values of all `candidates` (flat, `dim` each) into `out`: out_j = (1/k) Σ_i f(x_j + ε_ij).
/// `noise` is a scratch buffer.
#[allow(clippy::too_many_arguments)]
fn robust_values<F>(
    f: &F,
    candidates: &[f64],
    dim: usize,
    ro: &RobustOptions,
    rng: &mut ChaCha8Rng,
    noise: &mut Vec<f64>,
    vals: &mut Vec<f64>,
    out: &mut Vec<f64>,
) where
    F: Fn(&[f64]) -> f64 + Sync,
{
    let m = candidates.len() / dim.max(1);
    let k = ro.k.max(1);
    noise.resize(m * k * dim, 0.0);
    fill_normal(rng, noise);
    for (j, chunk) in noise.chunks_exact_mut(k * dim).enumerate() {
        let x = &candidates[j * dim..(j + 1) * dim];
        for pert in chunk.chunks_exact_mut(dim) {
            for ((p, xi), s) in pert.iter_mut().zip(x).zip(&ro.sigma_r) {
                *p = xi + s * *p;
            }
        }
    }
    noise.par_chunks_exact(dim).map(f).collect_into_vec(vals);
    out.clear();
    out.extend(
        vals.chunks_exact(k)
            .map(|c| c.iter().sum::<f64>() / k as f64),
    );
}

/// Robust value of one point x (k perturbations, evaluated in parallel).
pub fn robust_value<F>(f: &F, x: &[f64], ro: &RobustOptions) -> Result<f64, CmaError>
where
    F: Fn(&[f64]) -> f64 + Sync,
{
    check(x.len(), ro)?;
    let mut rng = ChaCha8Rng::seed_from_u64(ro.seed);
    let (mut noise, mut vals, mut out) = (Vec::new(), Vec::new(), Vec::new());
    robust_values(f, x, x.len(), ro, &mut rng, &mut noise, &mut vals, &mut out);
    out.first().copied().ok_or(CmaError::InvalidOption {
        option: "robust.k",
        expected: "at least one perturbation".into(),
    })
}

fn check(dim: usize, ro: &RobustOptions) -> Result<(), CmaError> {
    if ro.sigma_r.len() != dim {
        return Err(CmaError::DimensionMismatch {
            what: "robust sigma_r",
            expected: dim,
            got: ro.sigma_r.len(),
        });
    }
    if ro.k == 0 {
        return Err(CmaError::InvalidOption {
            option: "robust.k",
            expected: "k ≥ 1".into(),
        });
    }
    Ok(())
}

/// Minimises the robust objective E[f(x + ε)], ε ~ N(0, diag σ_r²). Evaluations in the result
/// count calls of `f` (λ k per generation).
pub fn minimize_robust<F>(
    f: F,
    x0: &[f64],
    sigma0: f64,
    opts: &CmaOptions,
    ro: &RobustOptions,
) -> Result<CmaResult, CmaError>
where
    F: Fn(&[f64]) -> f64 + Sync,
{
    check(x0.len(), ro)?;
    let mut es = Cma::new(x0, sigma0, opts)?;
    let mut rng = ChaCha8Rng::seed_from_u64(ro.seed);
    let (mut noise, mut vals, mut fit) = (Vec::new(), Vec::new(), Vec::new());
    loop {
        let pop = es.ask();
        robust_values(
            &f,
            pop.as_flat(),
            pop.dim(),
            ro,
            &mut rng,
            &mut noise,
            &mut vals,
            &mut fit,
        );
        es.tell(&fit)?;
        if let Some(stop) = es.stop_reason() {
            let mut r = result_of(&es, stop);
            r.evaluations *= ro.k as u64;
            return Ok(r);
        }
    }
}
