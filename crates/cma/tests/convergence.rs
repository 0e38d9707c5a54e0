//! Evaluation bounds, averaged over seeds, target 1e-12.
use cma::bench::Problem;
use cma::{CmaOptions, StopReason, minimize};

fn mean_evals(p: Problem, n: usize, seeds: u64, x0: f64, sigma0: f64) -> f64 {
    let mut total = 0.0;
    for seed in 1..=seeds {
        let mut o = CmaOptions {
            seed,
            ..CmaOptions::default()
        };
        o.stop.ftarget = Some(1e-12);
        let r = minimize(|x: &[f64]| p.eval(x), &vec![x0; n], sigma0, &o).unwrap();
        assert_eq!(r.stop, StopReason::Target, "{p:?} n={n} seed={seed}: {r:?}");
        assert!(r.f_best <= 1e-12);
        total += r.evaluations as f64;
    }
    total / seeds as f64
}

#[test]
fn sphere_10() {
    let m = mean_evals(Problem::Sphere, 10, 5, 0.1, 0.1);
    eprintln!("sphere 10: {m}");
    assert!(m < 2140.0, "{m}");
}

#[test]
fn sphere_30() {
    let m = mean_evals(Problem::Sphere, 30, 5, 0.1, 0.1);
    eprintln!("sphere 30: {m}");
    assert!(m < 5730.0, "{m}");
}

#[test]
fn ellipsoid_10() {
    let m = mean_evals(Problem::Ellipsoid, 10, 5, 0.1, 0.1);
    eprintln!("ellipsoid 10: {m}");
    assert!(m < 4500.0, "{m}");
}

#[test]
fn ellipsoid_30() {
    let m = mean_evals(Problem::Ellipsoid, 30, 10, 0.1, 0.1);
    eprintln!("ellipsoid 30: {m}");
    assert!(m < 29000.0, "{m}");
}

#[test]
fn rosenbrock_10() {
    // Rosenbrock has a local minimum; pycma-style start at 0.1·1.
    let m = mean_evals(Problem::Rosenbrock, 10, 5, 0.1, 0.1);
    eprintln!("rosenbrock 10: {m}");
    assert!(m < 6060.0, "{m}");
}
