//! Termination criteria (pycma names and defaults) and the reason reported.

use std::collections::VecDeque;

/// Why a run ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum StopReason {
    /// Best value ≤ `ftarget`.
    Target,
    /// Evaluation budget spent.
    MaxEvals,
    /// Iteration budget spent.
    MaxIter,
    /// Range of recent best values and of the current generation below `tolfun`.
    TolFun,
    /// σ·max(√diag C, |p_c|) below `tolx`.
    TolX,
    /// Condition number of C above `tol_condition`.
    ConditionCov,
    /// Median fitness did not improve over the stagnation window.
    Stagnation,
    /// σ grew by more than `tol_upsigma` × σ0 · √λ_max(C).
    TolUpSigma,
    /// Adding 0.1 σ along a principal axis does not change the mean.
    NoEffectAxis,
    /// Adding 0.2 σ √C_ii to a coordinate does not change the mean.
    NoEffectCoord,
    /// All values of the generation are equal (flat fitness).
    FlatFitness,
}

/// Stopping options. `None` disables a criterion.
#[derive(Debug, Clone, PartialEq)]
pub struct StopOptions {
    /// Stop when the best value is ≤ this.
    pub ftarget: Option<f64>,
    /// Evaluation budget (default unlimited).
    pub max_evals: Option<u64>,
    /// Iteration budget (default pycma: 100 + 150 (n+3)²/√λ).
    pub max_iter: Option<u64>,
    /// pycma `tolfun` (1e-11).
    pub tolfun: Option<f64>,
    /// pycma `tolx` (1e-11).
    pub tolx: Option<f64>,
    /// pycma `tolconditioncov` (1e14).
    pub tol_condition: Option<f64>,
    /// Enable pycma `tolstagnation` (window 100 + 100 n^1.5/λ iterations).
    pub stagnation: bool,
    /// pycma `tolupsigma` (1e20).
    pub tol_upsigma: Option<f64>,
    /// pycma `noeffectaxis` / `noeffectcoord`.
    pub no_effect: bool,
}

impl Default for StopOptions {
    fn default() -> Self {
        Self {
            ftarget: None,
            max_evals: None,
            max_iter: None,
            tolfun: Some(1e-11),
            tolx: Some(1e-11),
            tol_condition: Some(1e14),
            stagnation: true,
            tol_upsigma: Some(1e20),
            no_effect: true,
        }
    }
}

/// Fitness histories needed by the criteria; bounded ring buffers (no growth in the hot loop).
#[derive(Debug, Clone)]
pub(crate) struct StopState {
    best_hist: VecDeque<f64>,
    best_cap: usize,
    median_hist: VecDeque<f64>,
    median_cap: usize,
    pub(crate) stagnation_window: usize,
    scratch: Vec<f64>,
}

impl StopState {
    pub(crate) fn new(n: usize, lambda: usize) -> Self {
        let nf = n as f64;
        let best_cap = 10 + (30.0 * nf / lambda as f64).ceil() as usize;
        let stagnation_window = (100.0 + 100.0 * nf.powf(1.5) / lambda as f64) as usize;
        let median_cap = stagnation_window + 1;
        Self {
            best_hist: VecDeque::with_capacity(best_cap + 1),
            best_cap,
            median_hist: VecDeque::with_capacity(median_cap + 1),
            median_cap,
            stagnation_window,
            scratch: Vec::with_capacity(median_cap),
        }
    }

    /// Records the sorted fitness values of one generation.
    pub(crate) fn push(&mut self, sorted: &[f64]) {
        let best = sorted.first().copied().unwrap_or(f64::INFINITY);
        let median = sorted
            .get(sorted.len() / 2)
            .copied()
            .unwrap_or(f64::INFINITY);
        self.best_hist.push_back(best);
        if self.best_hist.len() > self.best_cap {
            self.best_hist.pop_front();
        }
        self.median_hist.push_back(median);
        if self.median_hist.len() > self.median_cap {
            self.median_hist.pop_front();
        }
    }

    /// tolfun: range of the recent best values and of the current generation < tol.
    pub(crate) fn tolfun(&self, sorted: &[f64], tol: f64, iteration: u64) -> bool {
        if iteration < 2 || self.best_hist.len() < self.best_cap {
            return false;
        }
        let (lo, hi) = self
            .best_hist
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
                (a.min(v), b.max(v))
            });
        let cur = match (sorted.first(), sorted.last()) {
            (Some(a), Some(b)) => b - a,
            _ => return false,
        };
        hi - lo < tol && cur < tol
    }

    /// Stagnation: the median of the newest 20 % of the median history is not better than the
    /// median of the oldest 20 % (and the same for the best values' trend, pycma).
    pub(crate) fn stagnated(&mut self, iteration: u64) -> bool {
        if (iteration as usize) <= self.stagnation_window
            || self.median_hist.len() < self.median_cap
        {
            return false;
        }
        let k = (0.2 * self.median_hist.len() as f64).max(1.0) as usize;
        let old = Self::median_of(self.median_hist.iter().take(k), &mut self.scratch);
        let new = Self::median_of(self.median_hist.iter().rev().take(k), &mut self.scratch);
        new >= old
    }

    fn median_of<'a>(it: impl Iterator<Item = &'a f64>, scratch: &mut Vec<f64>) -> f64 {
        scratch.clear();
        scratch.extend(it.copied());
        let mid = scratch.len() / 2;
        if scratch.is_empty() {
            return f64::INFINITY;
        }
        *scratch.select_nth_unstable_by(mid, f64::total_cmp).1
    }
}
