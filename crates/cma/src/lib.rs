//! CMA-ES (Hansen's tutorial 2016 with pycma's defaults): ask/tell strategy with active
//! covariance update and lazy eigendecomposition, box bounds, fixed coordinates, sep-CMA,
//! IPOP/BIPOP restarts, robust evaluation under perturbation (thesis §5.3.2) and the
//! recollective cache for families of problems (thesis §5.2.4, Algorithm 4).

// Index loops mirror the equations (i, j over matrix entries).
#![allow(clippy::needless_range_loop)]

pub mod bench;
pub mod bounds;
pub mod params;
pub mod recollective;
pub mod restart;
pub mod robust;
pub mod sep;
pub mod stop;
pub mod strategy;

pub use params::{StrategyParams, default_popsize};
pub use restart::{
    RestartResult, RestartStrategy, RunSummary, minimize_with_restarts,
    minimize_with_restarts_timed,
};
pub use robust::{RobustOptions, minimize_robust};
pub use stop::{StopOptions, StopReason};
pub use strategy::{Cma, CmaOptions, CovarianceMode, Population};

use rayon::prelude::*;

/// Errors of the CMA-ES crate.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum CmaError {
    /// An option has a value outside its domain.
    #[error("invalid option `{option}`: expected {expected}")]
    InvalidOption {
        /// Option name.
        option: &'static str,
        /// What was expected.
        expected: String,
    },
    /// A vector has the wrong length.
    #[error("{what}: expected length {expected}, got {got}")]
    DimensionMismatch {
        /// Which vector.
        what: &'static str,
        /// Expected length.
        expected: usize,
        /// Actual length.
        got: usize,
    },
    /// `tell` was called without a preceding `ask`.
    #[error("tell called without a preceding ask")]
    TellWithoutAsk,
}

/// Result of one run.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct CmaResult {
    /// Best phenotype found.
    pub x_best: Vec<f64>,
    /// Its value.
    pub f_best: f64,
    /// Final mean (phenotype).
    pub mean: Vec<f64>,
    /// Objective evaluations.
    pub evaluations: u64,
    /// Iterations.
    pub iterations: u64,
    /// Why it stopped.
    pub stop: StopReason,
    /// Final σ.
    pub sigma: f64,
}

/// Evaluates every candidate of `pop` into `out` (index order), on rayon when `parallel`.
pub fn evaluate_population<F>(f: &F, pop: Population<'_>, parallel: bool, out: &mut Vec<f64>)
where
    F: Fn(&[f64]) -> f64 + Sync,
{
    let dim = pop.dim().max(1);
    if parallel {
        pop.as_flat()
            .par_chunks_exact(dim)
            .map(f)
            .collect_into_vec(out);
    } else {
        out.clear();
        out.extend(pop.iter().map(f));
    }
}

/// Minimises `f` from `x0` with step size `sigma0` until a stop criterion fires.
pub fn minimize<F>(f: F, x0: &[f64], sigma0: f64, opts: &CmaOptions) -> Result<CmaResult, CmaError>
where
    F: Fn(&[f64]) -> f64 + Sync,
{
    let mut es = Cma::new(x0, sigma0, opts)?;
    let mut fit = Vec::with_capacity(es.popsize());
    loop {
        let pop = es.ask();
        evaluate_population(&f, pop, opts.parallel, &mut fit);
        es.tell(&fit)?;
        if let Some(stop) = es.stop_reason() {
            return Ok(result_of(&es, stop));
        }
    }
}

pub(crate) fn result_of(es: &Cma, stop: StopReason) -> CmaResult {
    let (x, f) = es.best();
    CmaResult {
        x_best: x.to_vec(),
        f_best: f,
        mean: es.mean(),
        evaluations: es.evaluations(),
        iterations: es.iterations(),
        stop,
        sigma: es.sigma(),
    }
}
