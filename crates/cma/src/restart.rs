//! Restart strategies: IPOP (Auger & Hansen 2005, λ doubles at each restart) and BIPOP
//! (Hansen 2009: interleaved large-population runs with σ0 and small-population runs with
//! λ_s = ⌊λ_def (λ_l / (2 λ_def))^{U²}⌋, σ_s = σ0 · 10^{−2U}, budget-balanced).

use std::time::Instant;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::strategy::{Cma, CmaOptions};
use crate::{CmaError, CmaResult, StopReason, default_popsize, evaluate_population, result_of};

/// Restart policy.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum RestartStrategy {
    /// A single run.
    None,
    /// IPOP: restart with λ × `incpopsize` (pycma default 2).
    Ipop {
        /// Maximum number of restarts.
        max_restarts: usize,
        /// Population growth factor.
        incpopsize: f64,
    },
    /// BIPOP.
    Bipop {
        /// Maximum number of restarts.
        max_restarts: usize,
    },
}

/// Summary of one run inside a restart sequence.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct RunSummary {
    /// λ of this run.
    pub popsize: usize,
    /// σ0 of this run.
    pub sigma0: f64,
    /// The run's result.
    pub result: CmaResult,
}

/// Result of a restart sequence.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct RestartResult {
    /// Best phenotype over all runs.
    pub x_best: Vec<f64>,
    /// Its value.
    pub f_best: f64,
    /// Evaluations over all runs.
    pub evaluations: u64,
    /// Why the last run stopped.
    pub stop: StopReason,
    /// All runs in order.
    pub runs: Vec<RunSummary>,
}

/// Minimises `f` with restarts. `opts.stop.max_evals` is the budget of the whole sequence and
/// `opts.stop.ftarget` ends the sequence; every run restarts from `x0` with a fresh seed stream.
pub fn minimize_with_restarts<F>(
    f: F,
    x0: &[f64],
    sigma0: f64,
    opts: &CmaOptions,
    restarts: RestartStrategy,
) -> Result<RestartResult, CmaError>
where
    F: Fn(&[f64]) -> f64 + Sync,
{
    minimize_with_restarts_timed(f, x0, sigma0, opts, restarts, None)
}

/// As [`minimize_with_restarts`]; when `gen_seconds` is given, the time spent in `ask` + `tell`
/// of every generation (strategy time, objective excluded) is appended to it.
pub fn minimize_with_restarts_timed<F>(
    f: F,
    x0: &[f64],
    sigma0: f64,
    opts: &CmaOptions,
    restarts: RestartStrategy,
    mut gen_seconds: Option<&mut Vec<f64>>,
) -> Result<RestartResult, CmaError>
where
    F: Fn(&[f64]) -> f64 + Sync,
{
    let n_free = x0.len().saturating_sub(opts.fixed.len()).max(1);
    let lambda_def = opts.popsize.unwrap_or_else(|| default_popsize(n_free));
    let mut meta_rng = ChaCha8Rng::seed_from_u64(opts.seed ^ 0x9E37_79B9_7F4A_7C15);
    let max_restarts = match restarts {
        RestartStrategy::None => 0,
        RestartStrategy::Ipop { max_restarts, .. } | RestartStrategy::Bipop { max_restarts } => {
            max_restarts
        }
    };
    let mut runs: Vec<RunSummary> = Vec::new();
    let mut total: u64 = 0;
    let (mut evals_small, mut evals_large) = (0u64, 0u64);
    let mut large_count = 0u32;
    let mut lambda_large = lambda_def;
    let mut fit = Vec::new();
    for r in 0..=max_restarts {
        // Choose (λ, σ0, regime) for this run.
        let (lambda, s0, is_small) = match restarts {
            RestartStrategy::None => (lambda_def, sigma0, false),
            RestartStrategy::Ipop { incpopsize, .. } => {
                let l = (lambda_def as f64 * incpopsize.max(1.0).powi(r as i32)).round() as usize;
                (l, sigma0, false)
            }
            RestartStrategy::Bipop { .. } => {
                if r == 0 {
                    (lambda_def, sigma0, false)
                } else if large_count > 0 && evals_small < evals_large {
                    let u: f64 = meta_rng.random();
                    let ratio = lambda_large as f64 / (2.0 * lambda_def as f64);
                    let l = ((lambda_def as f64) * ratio.max(1.0).powf(u * u)).floor() as usize;
                    let u2: f64 = meta_rng.random();
                    (l.max(lambda_def), sigma0 * 10f64.powf(-2.0 * u2), true)
                } else {
                    large_count += 1;
                    lambda_large = lambda_def * 2usize.pow(large_count);
                    (lambda_large, sigma0, false)
                }
            }
        };
        let mut o = opts.clone();
        o.popsize = Some(lambda);
        o.seed = opts
            .seed
            .wrapping_add((r as u64).wrapping_mul(0x2545_F491_4F6C_DD1D));
        o.stop.max_evals = opts.stop.max_evals.map(|m| m.saturating_sub(total));
        let mut es = Cma::new(x0, s0, &o)?;
        let stop = loop {
            let t0 = Instant::now();
            let pop = es.ask();
            let t_ask = t0.elapsed();
            evaluate_population(&f, pop, opts.parallel, &mut fit);
            let t1 = Instant::now();
            es.tell(&fit)?;
            if let Some(g) = gen_seconds.as_deref_mut() {
                g.push((t_ask + t1.elapsed()).as_secs_f64());
            }
            if let Some(s) = es.stop_reason() {
                break s;
            }
        };
        let res = result_of(&es, stop);
        total += res.evaluations;
        if r > 0 {
            if is_small {
                evals_small += res.evaluations;
            } else {
                evals_large += res.evaluations;
            }
        }
        runs.push(RunSummary {
            popsize: lambda,
            sigma0: s0,
            result: res,
        });
        let done = matches!(stop, StopReason::Target | StopReason::MaxEvals)
            || opts.stop.max_evals.is_some_and(|m| total >= m);
        if done {
            break;
        }
    }
    let best = runs
        .iter()
        .min_by(|a, b| a.result.f_best.total_cmp(&b.result.f_best))
        .ok_or(CmaError::InvalidOption {
            option: "restarts",
            expected: "at least one run".into(),
        })?;
    Ok(RestartResult {
        x_best: best.result.x_best.clone(),
        f_best: best.result.f_best,
        evaluations: total,
        stop: runs.last().map_or(StopReason::MaxEvals, |r| r.result.stop),
        runs,
    })
}
