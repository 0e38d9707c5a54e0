//! Prints the strategy parameters for a few dimensions (compare with pycma's `es.sp`).
fn main() {
    for n in [4usize, 10, 20, 30] {
        let p = cma::StrategyParams::new(n, None, true, false).unwrap_or_else(|e| panic!("{e}"));
        let neg: f64 = p.weights.iter().filter(|w| **w < 0.0).sum();
        println!(
            "n={n} λ={} μeff={:.6} cs={:.6} ds={:.6} cc={:.6} c1={:.6} cμ={:.6} Σw⁻={neg:.6} gap={:.2}",
            p.lambda, p.mueff, p.cs, p.ds, p.cc, p.c1, p.cmu, p.lazy_gap_evals
        );
    }
}
