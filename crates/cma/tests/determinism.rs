use cma::bench::Problem;
use cma::{CmaOptions, minimize};

fn run_in_pool(threads: usize, parallel: bool) -> cma::CmaResult {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| {
        let mut o = CmaOptions {
            seed: 42,
            parallel,
            ..CmaOptions::default()
        };
        o.stop.ftarget = Some(1e-10);
        minimize(|x: &[f64]| Problem::Rosenbrock.eval(x), &[0.1; 8], 0.1, &o).unwrap()
    })
}

#[test]
fn same_seed_same_run_for_1_and_2_threads() {
    let a = run_in_pool(1, true);
    let b = run_in_pool(2, true);
    let c = run_in_pool(2, false);
    assert_eq!(a, b);
    assert_eq!(a, c);
    assert!(a.f_best <= 1e-10);
}

#[test]
fn different_seeds_differ() {
    let mut o = CmaOptions {
        seed: 1,
        ..CmaOptions::default()
    };
    o.stop.ftarget = Some(1e-10);
    let a = minimize(|x: &[f64]| Problem::Sphere.eval(x), &[1.0; 5], 1.0, &o).unwrap();
    o.seed = 2;
    let b = minimize(|x: &[f64]| Problem::Sphere.eval(x), &[1.0; 5], 1.0, &o).unwrap();
    assert_ne!(a.x_best, b.x_best);
}
