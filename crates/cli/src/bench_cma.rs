//! `choreo bench cma`: evaluations to target, success, wall time and strategy overhead per
//! generation for the CMA-ES benchmark problems.

use anyhow::{Context, bail};
use cma::RestartStrategy;
use cma::bench::{BenchConfig, Problem, median, run_bench};

/// Arguments of `choreo bench cma`.
#[derive(Debug, Clone, clap::Args)]
pub struct BenchCmaArgs {
    /// sphere | ellipsoid | rosenbrock | rastrigin | cigar | tablet.
    #[arg(long)]
    pub problem: String,
    /// Dimension n.
    #[arg(long)]
    pub dim: usize,
    /// Initial point x0 = V·1.
    #[arg(long, default_value_t = 0.1)]
    pub x0: f64,
    /// Initial step size σ0.
    #[arg(long, default_value_t = 0.1)]
    pub sigma0: f64,
    /// Number of seeds (1..=K).
    #[arg(long, default_value_t = 5)]
    pub seeds: u64,
    /// Restart strategy: none | ipop | bipop.
    #[arg(long, default_value = "none")]
    pub restarts: String,
    /// Stop at f ≤ target.
    #[arg(long, default_value_t = 1e-8)]
    pub target: f64,
    /// Evaluation budget per seed.
    #[arg(long, default_value_t = 1_000_000)]
    pub max_evals: u64,
    /// Print JSON instead of a table.
    #[arg(long)]
    pub json: bool,
}

/// Runs the benchmark and prints per-seed results and medians.
pub fn run(args: &BenchCmaArgs) -> anyhow::Result<()> {
    let Some(problem) = Problem::parse(&args.problem) else {
        bail!(
            "--problem: unknown problem `{}` (expected sphere, ellipsoid, rosenbrock, rastrigin, cigar or tablet)",
            args.problem
        );
    };
    let restarts = match args.restarts.as_str() {
        "none" => RestartStrategy::None,
        "ipop" => RestartStrategy::Ipop {
            max_restarts: 20,
            incpopsize: 2.0,
        },
        "bipop" => RestartStrategy::Bipop { max_restarts: 60 },
        other => bail!("--restarts: unknown strategy `{other}` (expected none, ipop or bipop)"),
    };
    if args.dim == 0 {
        bail!("--dim: expected at least 1");
    }
    let cfg = BenchConfig {
        problem,
        dim: args.dim,
        x0: args.x0,
        sigma0: args.sigma0,
        seeds: args.seeds,
        restarts,
        target: args.target,
        max_evals: args.max_evals,
    };
    let runs = run_bench(&cfg).context("CMA-ES benchmark")?;
    let evals: Vec<f64> = runs.iter().map(|r| r.evaluations as f64).collect();
    let ok_evals: Vec<f64> = runs
        .iter()
        .filter(|r| r.success)
        .map(|r| r.evaluations as f64)
        .collect();
    let wall: Vec<f64> = runs.iter().map(|r| r.wall_s).collect();
    let over: Vec<f64> = runs.iter().map(|r| r.overhead_us_per_gen).collect();
    let strat_med: Vec<f64> = runs.iter().map(|r| r.strategy_us_per_gen_median).collect();
    let strat_trim: Vec<f64> = runs.iter().map(|r| r.strategy_us_per_gen_trimmed).collect();
    let successes = runs.iter().filter(|r| r.success).count();
    if args.json {
        let v = serde_json::json!({
            "problem": problem.name(),
            "dim": args.dim,
            "x0": args.x0,
            "sigma0": args.sigma0,
            "restarts": args.restarts,
            "target": args.target,
            "runs": runs,
            "successes": successes,
            "median_evaluations": median(&evals),
            "median_evaluations_successful": median(&ok_evals),
            "median_wall_s": median(&wall),
            "median_overhead_us_per_gen": median(&over),
            "median_strategy_us_per_gen_median": median(&strat_med),
            "median_strategy_us_per_gen_trimmed": median(&strat_trim),
        });
        println!("{}", serde_json::to_string_pretty(&v)?);
    } else {
        println!(
            "| seed | evaluations | success | f_best | wall s | generations | outside objective µs/gen | ask+tell median µs | ask+tell trimmed µs |"
        );
        println!("|---|---|---|---|---|---|---|---|---|");
        for r in &runs {
            println!(
                "| {} | {} | {} | {:.2e} | {:.4} | {} | {:.1} | {:.1} | {:.1} |",
                r.seed,
                r.evaluations,
                r.success,
                r.f_best,
                r.wall_s,
                r.generations,
                r.overhead_us_per_gen,
                r.strategy_us_per_gen_median,
                r.strategy_us_per_gen_trimmed
            );
        }
        println!(
            "median: {} evaluations ({} / {} successful), {:.4} s, {:.1} µs/gen outside the objective, ask+tell {:.1} µs (median gen) / {:.1} µs (trimmed mean)",
            median(&evals),
            successes,
            runs.len(),
            median(&wall),
            median(&over),
            median(&strat_med),
            median(&strat_trim)
        );
    }
    Ok(())
}
