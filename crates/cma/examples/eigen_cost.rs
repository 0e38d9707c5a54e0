//! Cost of one 20 × 20 symmetric eigendecomposition (nalgebra), for the overhead budget.
use std::time::Instant;
fn main() {
    let n = 20;
    let a = nalgebra::DMatrix::<f64>::from_fn(n, n, |i, j| {
        1.0 / (1.0 + (i as f64 - j as f64).abs()) + if i == j { n as f64 } else { 0.0 }
    });
    let t = Instant::now();
    let mut s = 0.0;
    for _ in 0..2000 {
        let e = nalgebra::SymmetricEigen::new(a.clone());
        s += e.eigenvalues[0];
    }
    println!(
        "eigen 20x20: {:.2} µs ({s:.1})",
        t.elapsed().as_secs_f64() / 2000.0 * 1e6
    );
}
