//! Timing harness (not a test): where one forward + MSE + backward + Adam step of the
//! 60-64-64-34 tanh net goes, phase by phase. `cargo run --release -p rl --example mlp_profile`.

use rl::mlp::{Adam, Isa, Mlp, Workspace};
use std::time::Instant;

fn time<F: FnMut()>(iters: usize, mut f: F) -> f64 {
    for _ in 0..iters / 10 + 1 {
        f();
    }
    // Many short repetitions, fastest kept: robust to preemption on a shared machine.
    let mut best = f64::MAX;
    for _ in 0..200 {
        let t0 = Instant::now();
        for _ in 0..iters {
            f();
        }
        best = best.min(t0.elapsed().as_secs_f64() / iters as f64);
    }
    best * 1e6
}

fn main() {
    let name = std::env::args()
        .nth(1)
        .unwrap_or_else(|| Isa::best().name().into());
    let isa = Isa::from_name(&name).unwrap_or_else(Isa::best);
    println!("isa {}", isa.name());
    let w: Vec<f32> = (0..64 * 64).map(|i| i as f32).collect();
    let mut wt = Vec::new();
    let tr = time(2000, || {
        rl::mlp::kernels::transpose(isa, &w, 64, 64, &mut wt);
        rl::mlp::kernels::transpose(isa, &w[..64 * 34], 64, 34, &mut wt);
    });
    println!("transposes of W2 and W3: {tr:.2} µs");
    for &b in &[1usize, 32, 256] {
        let iters = 2000 / b.max(8);
        let (mut net, x, t) = rl::mlp::benchmark_problem(b).unwrap();
        let (mut ws, mut d, mut g) = (Workspace::with_isa(isa), Vec::new(), Vec::new());
        let mut adam = Adam::new(net.n_params(), 1e-4);
        let fwd = time(iters, || {
            net.forward(&x, b, &mut ws).unwrap();
        });
        let mse = time(iters, || {
            Mlp::mse_grad(&ws, &t, &mut d).unwrap();
        });
        let bwd = time(iters, || {
            net.backward(&mut ws, &d, &mut g, None).unwrap();
        });
        let mut params = net.params.clone();
        let adam_t = time(iters, || {
            adam.step_on(isa, &mut params, &g).unwrap();
        });
        let full = time(iters, || {
            net.forward(&x, b, &mut ws).unwrap();
            Mlp::mse_grad(&ws, &t, &mut d).unwrap();
            net.backward(&mut ws, &d, &mut g, None).unwrap();
            adam.step_on(isa, &mut net.params, &g).unwrap();
        });
        println!(
            "batch {b:3}: forward {fwd:7.2} µs  mse {mse:6.2}  backward {bwd:7.2}  adam {adam_t:6.2}  sum {:7.2}  full step {full:7.2} µs",
            fwd + mse + bwd + adam_t
        );
    }
}
