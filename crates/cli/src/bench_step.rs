//! What `choreo bench mlp` and `choreo bench conv` share: the `--isa` choice and the timing
//! of a training step.

use anyhow::Context;
use rl::mlp::Isa;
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
