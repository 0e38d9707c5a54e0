//! Strategy overhead per generation on the n = 20 P1 ellipsoid (run with `--release`);
//! `choreo bench cma` reports the same figures for any problem.
use cma::RestartStrategy;
use cma::bench::{BenchConfig, Problem, median, run_bench};

fn main() -> Result<(), cma::CmaError> {
    let cfg = BenchConfig {
        problem: Problem::Ellipsoid,
        dim: 20,
        x0: 0.1,
        sigma0: 0.1,
        seeds: 5,
        restarts: RestartStrategy::None,
        target: 1e-8,
        max_evals: 200_000,
    };
    let runs = run_bench(&cfg)?;
    for r in &runs {
        println!(
            "seed {} evals {} success {} wall {:.4} s overhead {:.2} µs/gen, median ask+tell {:.2} µs, trimmed {:.2} µs",
            r.seed,
            r.evaluations,
            r.success,
            r.wall_s,
            r.overhead_us_per_gen,
            r.strategy_us_per_gen_median,
            r.strategy_us_per_gen_trimmed
        );
    }
    let o: Vec<f64> = runs.iter().map(|r| r.overhead_us_per_gen).collect();
    let e: Vec<f64> = runs.iter().map(|r| r.evaluations as f64).collect();
    println!(
        "median evals {} overhead {:.2} µs/gen",
        median(&e),
        median(&o)
    );
    Ok(())
}
