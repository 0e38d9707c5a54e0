//! Stand-alone twin of `choreo bench cma` (same flags, same JSON) for machines where the full
//! CLI is not built: `bench_cma [bench cma] --problem P --dim N --x0 V --sigma0 S --seeds K
//! [--restarts none|ipop|bipop] [--target T] [--max-evals M] --json`.
use cma::RestartStrategy;
use cma::bench::{BenchConfig, Problem, median, run_bench};

fn main() -> Result<(), String> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let get = |name: &str| -> Option<&str> {
        args.iter()
            .position(|a| a == name)
            .and_then(|i| args.get(i + 1))
            .map(String::as_str)
    };
    let num = |name: &str, default: f64| -> Result<f64, String> {
        get(name).map_or(Ok(default), |v| {
            v.parse().map_err(|e| format!("{name}: {e}"))
        })
    };
    let problem = get("--problem")
        .and_then(Problem::parse)
        .ok_or("--problem: expected sphere|ellipsoid|rosenbrock|rastrigin|cigar|tablet")?;
    let restarts = match get("--restarts").unwrap_or("none") {
        "none" => RestartStrategy::None,
        "ipop" => RestartStrategy::Ipop {
            max_restarts: 20,
            incpopsize: 2.0,
        },
        "bipop" => RestartStrategy::Bipop { max_restarts: 60 },
        other => return Err(format!("--restarts: unknown `{other}`")),
    };
    let cfg = BenchConfig {
        problem,
        dim: num("--dim", 10.0)? as usize,
        x0: num("--x0", 0.1)?,
        sigma0: num("--sigma0", 0.1)?,
        seeds: num("--seeds", 5.0)? as u64,
        restarts,
        target: num("--target", 1e-8)?,
        max_evals: num("--max-evals", 1e6)? as u64,
    };
    let runs = run_bench(&cfg).map_err(|e| e.to_string())?;
    let evals: Vec<f64> = runs.iter().map(|r| r.evaluations as f64).collect();
    let over: Vec<f64> = runs.iter().map(|r| r.overhead_us_per_gen).collect();
    let trim: Vec<f64> = runs.iter().map(|r| r.strategy_us_per_gen_trimmed).collect();
    let v = serde_json::json!({
        "problem": problem.name(),
        "dim": cfg.dim,
        "runs": runs,
        "median_evaluations": median(&evals),
        "median_overhead_us_per_gen": median(&over),
        "median_strategy_us_per_gen_trimmed": median(&trim),
    });
    println!("{v}");
    Ok(())
}
