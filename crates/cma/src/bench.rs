//! Benchmark problems (pycma `cma.ff` definitions) and a timed runner for `choreo bench cma`.

use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Instant;

use crate::CmaError;
use crate::restart::{RestartStrategy, minimize_with_restarts_timed};
use crate::strategy::CmaOptions;

/// Test functions.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Problem {
    /// Σ x_i².
    Sphere,
    /// Σ 10^{6 (i−1)/(n−1)} x_i² (condition 1e6).
    Ellipsoid,
    /// Σ 100 (x_{i+1} − x_i²)² + (1 − x_i)².
    Rosenbrock,
    /// 10 n + Σ x_i² − 10 cos(2π x_i).
    Rastrigin,
    /// x_1² + 10⁶ Σ_{i>1} x_i².
    Cigar,
    /// 10⁶ x_1² + Σ_{i>1} x_i².
    Tablet,
}

impl Problem {
    /// Parses a problem name.
    pub fn parse(s: &str) -> Option<Self> {
        Some(match s.to_ascii_lowercase().as_str() {
            "sphere" => Self::Sphere,
            "ellipsoid" | "elli" => Self::Ellipsoid,
            "rosenbrock" | "rosen" => Self::Rosenbrock,
            "rastrigin" => Self::Rastrigin,
            "cigar" => Self::Cigar,
            "tablet" => Self::Tablet,
            _ => return None,
        })
    }

    /// The name accepted by [`Problem::parse`].
    pub fn name(self) -> &'static str {
        match self {
            Self::Sphere => "sphere",
            Self::Ellipsoid => "ellipsoid",
            Self::Rosenbrock => "rosenbrock",
            Self::Rastrigin => "rastrigin",
            Self::Cigar => "cigar",
            Self::Tablet => "tablet",
        }
    }

    /// f(x).
    pub fn eval(self, x: &[f64]) -> f64 {
        let n = x.len();
        match self {
            Self::Sphere => x.iter().map(|v| v * v).sum(),
            Self::Ellipsoid => {
                if n == 1 {
                    return x[0] * x[0];
                }
                x.iter()
                    .enumerate()
                    .map(|(i, v)| 1e6f64.powf(i as f64 / (n - 1) as f64) * v * v)
                    .sum()
            }
            Self::Rosenbrock => x
                .windows(2)
                .map(|w| 100.0 * (w[1] - w[0] * w[0]).powi(2) + (1.0 - w[0]).powi(2))
                .sum(),
            Self::Rastrigin => {
                10.0 * n as f64
                    + x.iter()
                        .map(|v| v * v - 10.0 * (std::f64::consts::TAU * v).cos())
                        .sum::<f64>()
            }
            Self::Cigar => {
                x.first().map_or(0.0, |a| a * a)
                    + 1e6 * x.iter().skip(1).map(|v| v * v).sum::<f64>()
            }
            Self::Tablet => {
                1e6 * x.first().map_or(0.0, |a| a * a)
                    + x.iter().skip(1).map(|v| v * v).sum::<f64>()
            }
        }
    }
}

/// One benchmark configuration.
#[derive(Debug, Clone)]
pub struct BenchConfig {
    /// Problem.
    pub problem: Problem,
    /// Dimension.
    pub dim: usize,
    /// Initial point x0 = v·1.
    pub x0: f64,
    /// σ0.
    pub sigma0: f64,
    /// Seeds 1..=seeds.
    pub seeds: u64,
    /// Restarts.
    pub restarts: RestartStrategy,
    /// Stop at f ≤ target.
    pub target: f64,
    /// Evaluation budget per seed.
    pub max_evals: u64,
}

/// Result of one seed.
#[derive(Debug, Clone, serde::Serialize)]
pub struct BenchRun {
    /// Seed.
    pub seed: u64,
    /// Evaluations used (to target when successful).
    pub evaluations: u64,
    /// Target reached.
    pub success: bool,
    /// Best value.
    pub f_best: f64,
    /// Wall time, seconds.
    pub wall_s: f64,
    /// Generations over all runs.
    pub generations: u64,
    /// Time outside the objective per generation (wall minus objective time over generations), µs.
    pub overhead_us_per_gen: f64,
    /// Median over generations of the time in `ask` + `tell`, µs.
    pub strategy_us_per_gen_median: f64,
    /// Mean of the fastest 90 % of generations' `ask` + `tell` times, µs (drops generations hit
    /// by preemption on a shared machine; lazy eigendecompositions stay in).
    pub strategy_us_per_gen_trimmed: f64,
    /// Number of runs (1 + restarts).
    pub runs: usize,
}

/// Runs all seeds sequentially (objective evaluated on the calling thread so the objective time
/// can be subtracted exactly).
pub fn run_bench(cfg: &BenchConfig) -> Result<Vec<BenchRun>, CmaError> {
    let mut out = Vec::new();
    for seed in 1..=cfg.seeds {
        let mut opts = CmaOptions {
            seed,
            parallel: false,
            ..CmaOptions::default()
        };
        opts.stop.ftarget = Some(cfg.target);
        opts.stop.max_evals = Some(cfg.max_evals);
        let obj_ns = AtomicU64::new(0);
        let problem = cfg.problem;
        let f = |x: &[f64]| {
            let t = Instant::now();
            let v = problem.eval(x);
            obj_ns.fetch_add(t.elapsed().as_nanos() as u64, Ordering::Relaxed);
            v
        };
        let x0 = vec![cfg.x0; cfg.dim];
        let t0 = Instant::now();
        let mut gen_s = Vec::new();
        let res = minimize_with_restarts_timed(
            f,
            &x0,
            cfg.sigma0,
            &opts,
            cfg.restarts,
            Some(&mut gen_s),
        )?;
        let wall = t0.elapsed().as_secs_f64();
        let gens: u64 = res.runs.iter().map(|r| r.result.iterations).sum();
        let obj = obj_ns.load(Ordering::Relaxed) as f64 * 1e-9;
        out.push(BenchRun {
            seed,
            evaluations: res.evaluations,
            success: res.f_best <= cfg.target,
            f_best: res.f_best,
            wall_s: wall,
            generations: gens,
            overhead_us_per_gen: (wall - obj).max(0.0) / gens.max(1) as f64 * 1e6,
            strategy_us_per_gen_median: median(&gen_s) * 1e6,
            strategy_us_per_gen_trimmed: trimmed_mean(&mut gen_s, 0.9) * 1e6,
            runs: res.runs.len(),
        });
    }
    Ok(out)
}

/// Mean of the smallest `keep` fraction of `v` (sorted in place).
pub fn trimmed_mean(v: &mut [f64], keep: f64) -> f64 {
    v.sort_unstable_by(f64::total_cmp);
    let k = ((v.len() as f64 * keep).ceil() as usize).clamp(1.min(v.len()), v.len());
    if k == 0 {
        return f64::NAN;
    }
    v[..k].iter().sum::<f64>() / k as f64
}

/// Median of a slice (mean of the two middle values for even length; NaN when empty).
pub fn median(v: &[f64]) -> f64 {
    let mut s = v.to_vec();
    s.sort_unstable_by(f64::total_cmp);
    match s.len() {
        0 => f64::NAN,
        l if l % 2 == 1 => s[l / 2],
        l => 0.5 * (s[l / 2 - 1] + s[l / 2]),
    }
}
