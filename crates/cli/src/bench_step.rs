//! What `choreo bench mlp` and `choreo bench conv` share: the `--isa` choice and the timing
//! of a training step.

use anyhow::Context;
use rl::mlp::Isa;
use serde::Serialize;
use std::time::Instant;

/// `--isa NAME` (default: the widest instruction set this CPU has).
pub fn isa(name: Option<&str>) -> anyhow::Result<Isa> {
    match name {
        None => Ok(Isa::best()),
        Some(name) => Isa::from_name(name).with_context(|| {
            let have: Vec<&str> = Isa::available().iter().map(|i| i.name()).collect();
            format!("--isa {name}: expected one of {have:?} (what this CPU runs)")
        }),
    }
}

/// Median over `repeats` of the mean seconds per call of `step` over `iters` calls, after
/// `iters / 10 + 1` warm-up calls.
pub fn median_seconds(
    iters: usize,
    repeats: usize,
    mut step: impl FnMut() -> anyhow::Result<()>,
) -> anyhow::Result<f64> {
    for _ in 0..iters / 10 + 1 {
        step()?;
    }
    let mut times = Vec::with_capacity(repeats);
    for _ in 0..repeats.max(1) {
        let t0 = Instant::now();
        for _ in 0..iters.max(1) {
            step()?;
        }
        times.push(t0.elapsed().as_secs_f64() / iters.max(1) as f64);
    }
    times.sort_by(f64::total_cmp);
    Ok(times[times.len() / 2])
}

/// One timed training step: what `bench mlp` and `bench conv` print.
#[derive(Debug, Serialize)]
pub struct StepReport {
    pub batch: usize,
    pub params: usize,
    pub layers: String,
    pub us_per_step: f64,
    pub gflops: f64,
    pub isa: String,
}

impl StepReport {
    /// A report for `flops` floating-point operations per step taking `seconds`.
    pub fn new(
        batch: usize,
        params: usize,
        layers: &str,
        seconds: f64,
        flops: f64,
        isa: Isa,
    ) -> Self {
        StepReport {
            batch,
            params,
            layers: layers.into(),
            us_per_step: seconds * 1e6,
            gflops: flops / seconds / 1e9,
            isa: isa.name().into(),
        }
    }

    pub fn print(&self, json: bool) -> anyhow::Result<()> {
        if json {
            println!("{}", serde_json::to_string_pretty(self)?);
        } else {
            println!(
                "batch {}: {:.2} µs per forward+backward+Adam step, {:.1} GFLOP/s ({} parameters, {})",
                self.batch, self.us_per_step, self.gflops, self.params, self.isa
            );
        }
        Ok(())
    }
}
