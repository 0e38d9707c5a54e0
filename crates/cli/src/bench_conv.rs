//! `choreo bench conv`: one forward + MSE + backward + Adam step of the visuomotor
//! convolution stack (64 × 64 depth images, thesis §5.3.3), µs and GFLOP/s.

use anyhow::bail;
use rand::{Rng, SeedableRng};
use rl::conv::{ConvNet, ConvSpec, ConvWorkspace};
use rl::mlp::Adam;

/// Arguments of `choreo bench conv`.
#[derive(Debug, Clone, clap::Args)]
pub struct BenchConvArgs {
    /// Minibatch size (the thesis trained its CNN with 32).
    #[arg(long, default_value_t = 32)]
    pub batch: usize,
    /// Timed steps per repetition.
    #[arg(long, default_value_t = 50)]
    pub iters: usize,
    #[arg(long, default_value_t = 5)]
    pub repeats: usize,
    /// Kernel instruction set: scalar, avx2 or avx512 (default: the widest this CPU has).
    #[arg(long)]
    pub isa: Option<String>,
    #[arg(long)]
    pub json: bool,
}

/// Multiply-adds per sample of the forward pass, and of the input-gradient products (every
/// layer but the first, whose input is the image).
fn macs(spec: &ConvSpec) -> (usize, usize) {
    let (mut h, mut w, mut c) = (spec.height, spec.width, spec.channels);
    let (mut fwd, mut dx) = (0, 0);
    for (i, l) in spec.layers.iter().enumerate() {
        let (oh, ow) = ((h - l.kernel) / l.stride + 1, (w - l.kernel) / l.stride + 1);
        let m = oh * ow * l.kernel * l.kernel * c * l.channels;
        fwd += m;
        if i > 0 {
            dx += m;
        }
        (h, w, c) = (oh, ow, l.channels);
    }
    (fwd, dx)
}

pub fn run(args: &BenchConvArgs) -> anyhow::Result<()> {
    if args.batch == 0 || args.iters == 0 || args.repeats == 0 {
        bail!("--batch, --iters and --repeats must be ≥ 1");
    }
    let isa = crate::bench_step::isa(args.isa.as_deref())?;
    let spec = ConvSpec::depth_64();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
    let mut net = ConvNet::new(&spec, &mut rng)?;
    let b = args.batch;
    let x: Vec<f32> = (0..b * net.n_inputs()).map(|_| rng.random()).collect();
    let t: Vec<f32> = (0..b * net.n_outputs())
        .map(|_| rng.random_range(-0.5..0.5))
        .collect();
    let mut adam = Adam::new(net.n_params(), 1e-4);
    let mut ws = ConvWorkspace::with_isa(isa);
    let (mut d, mut g) = (vec![0.0f32; t.len()], Vec::new());
    let mut step = |net: &mut ConvNet| -> anyhow::Result<()> {
        let y = net.forward(&x, b, &mut ws)?;
        rl::mlp::kernels::mse(y, &t, &mut d);
        net.backward(&mut ws, &d, &mut g, None)?;
        adam.step_on(isa, &mut net.params, &g)?;
        Ok(())
    };
    let sec = crate::bench_step::median_seconds(args.iters, args.repeats, || step(&mut net))?;
    let (fwd, dx) = macs(&spec);
    let flops = 2.0 * b as f64 * (2 * fwd + dx) as f64;
    crate::bench_step::StepReport::new(
        b,
        net.n_params(),
        "64×64×1 → conv 8/4 → 16, 4/2 → 32, 3/1 → 32 (tanh)",
        sec,
        flops,
        isa,
    )
    .print(args.json)
}
