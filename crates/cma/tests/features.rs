use cma::bench::Problem;
use cma::{
    Cma, CmaOptions, CovarianceMode, RestartStrategy, StopReason, minimize, minimize_with_restarts,
};

#[test]
fn box_bounds_active_constraint() {
    // Minimum of the shifted sphere Σ (x_i − 2)² lies outside the box [−1, 1]: solution at 1.
    let mut o = CmaOptions {
        bounds: Some((vec![-1.0; 5], vec![1.0; 5])),
        ..CmaOptions::default()
    };
    o.stop.tolfun = Some(1e-14);
    let f = |x: &[f64]| x.iter().map(|v| (v - 2.0).powi(2)).sum::<f64>();
    let r = minimize(f, &[0.0; 5], 0.5, &o).unwrap();
    for v in &r.x_best {
        assert!((-1.0..=1.0).contains(v));
        assert!((v - 1.0).abs() < 1e-5, "{:?}", r.x_best);
    }
    assert!((r.f_best - 5.0).abs() < 1e-8);
}

#[test]
fn candidates_respect_bounds() {
    let o = CmaOptions {
        bounds: Some((vec![0.0, -1.0, f64::NEG_INFINITY], vec![1.0, 3.0, 0.5])),
        ..CmaOptions::default()
    };
    let mut es = Cma::new(&[0.5, 0.0, 0.0], 5.0, &o).unwrap();
    for _ in 0..20 {
        let pop = es.ask();
        let fit: Vec<f64> = pop
            .iter()
            .map(|x| {
                assert!((0.0..=1.0).contains(&x[0]) && (-1.0..=3.0).contains(&x[1]) && x[2] <= 0.5);
                x.iter().sum()
            })
            .collect();
        es.tell(&fit).unwrap();
    }
}

#[test]
fn fixed_coordinates_stay_fixed() {
    let o = CmaOptions {
        fixed: vec![(1, 3.0), (4, -2.0)],
        ..CmaOptions::default()
    };
    let mut es = Cma::new(&[1.0, 3.0, 1.0, 1.0, -2.0], 1.0, &o).unwrap();
    assert_eq!(es.params().n, 3);
    let pop = es.ask();
    for x in pop.iter() {
        assert_eq!(x[1], 3.0);
        assert_eq!(x[4], -2.0);
    }
    let mut o2 = o.clone();
    o2.stop.ftarget = Some(13.0 + 1e-10);
    let r = minimize(
        |x: &[f64]| Problem::Sphere.eval(x),
        &[1.0, 3.0, 1.0, 1.0, -2.0],
        1.0,
        &o2,
    )
    .unwrap();
    assert_eq!(r.stop, StopReason::Target);
    assert!(r.x_best[0].abs() < 1e-4 && r.x_best[2].abs() < 1e-4);
}

#[test]
fn per_coordinate_sigma_scales_samples() {
    let o = CmaOptions {
        stds: Some(vec![1.0, 100.0]),
        popsize: Some(2000),
        ..CmaOptions::default()
    };
    let mut es = Cma::new(&[0.0, 0.0], 0.5, &o).unwrap();
    let pop = es.ask();
    let sd = |i: usize| (pop.iter().map(|x| x[i] * x[i]).sum::<f64>() / pop.len() as f64).sqrt();
    assert!((sd(0) - 0.5).abs() < 0.05, "{}", sd(0));
    assert!((sd(1) - 50.0).abs() < 5.0, "{}", sd(1));
}

#[test]
fn stop_reasons_reported() {
    let mut o = CmaOptions::default();
    o.stop.max_evals = Some(100);
    let r = minimize(|x: &[f64]| Problem::Sphere.eval(x), &[1.0; 4], 1.0, &o).unwrap();
    assert_eq!(r.stop, StopReason::MaxEvals);
    assert!(r.evaluations >= 100 && r.evaluations < 108);

    let mut o = CmaOptions::default();
    o.stop.max_iter = Some(7);
    let r = minimize(|x: &[f64]| Problem::Sphere.eval(x), &[1.0; 4], 1.0, &o).unwrap();
    assert_eq!((r.stop, r.iterations), (StopReason::MaxIter, 7));

    // Without a target the sphere ends on tolfun or tolx near zero.
    let r = minimize(
        |x: &[f64]| Problem::Sphere.eval(x),
        &[1.0; 4],
        1.0,
        &CmaOptions::default(),
    )
    .unwrap();
    assert!(
        matches!(r.stop, StopReason::TolFun | StopReason::TolX),
        "{:?}",
        r.stop
    );
    assert!(r.f_best < 1e-10);

    // A flat function stops on flat fitness.
    let r = minimize(|_x: &[f64]| 1.0, &[1.0; 4], 1.0, &CmaOptions::default()).unwrap();
    assert_eq!(r.stop, StopReason::FlatFitness);
}

#[test]
fn condition_limit_stops() {
    let mut o = CmaOptions::default();
    o.stop.tol_condition = Some(1e4);
    o.stop.tolfun = None;
    o.stop.tolx = None;
    let r = minimize(|x: &[f64]| Problem::Ellipsoid.eval(x), &[1.0; 6], 1.0, &o).unwrap();
    assert_eq!(r.stop, StopReason::ConditionCov);
}

#[test]
fn separable_cma_solves_large_separable_ellipsoid() {
    let mut o = CmaOptions {
        covariance: CovarianceMode::Separable,
        ..CmaOptions::default()
    };
    o.stop.ftarget = Some(1e-8);
    let n = 100;
    let f = |x: &[f64]| {
        x.iter()
            .enumerate()
            .map(|(i, v)| 1e3f64.powf(i as f64 / (n - 1) as f64) * v * v)
            .sum::<f64>()
    };
    let r = minimize(f, &vec![1.0; n], 1.0, &o).unwrap();
    assert_eq!(r.stop, StopReason::Target, "{r:?}");
    // Full CMA on this problem needs far more (learning n² entries); sep-CMA needs O(n).
    assert!(r.evaluations < 60_000, "{}", r.evaluations);
}

#[test]
fn ipop_and_bipop_solve_rastrigin() {
    for restarts in [
        RestartStrategy::Ipop {
            max_restarts: 9,
            incpopsize: 2.0,
        },
        RestartStrategy::Bipop { max_restarts: 40 },
    ] {
        let mut o = CmaOptions {
            seed: 3,
            ..CmaOptions::default()
        };
        o.stop.ftarget = Some(1e-8);
        o.stop.max_evals = Some(400_000);
        let r = minimize_with_restarts(
            |x: &[f64]| Problem::Rastrigin.eval(x),
            &[3.0; 5],
            2.0,
            &o,
            restarts,
        )
        .unwrap();
        assert!(
            r.f_best <= 1e-8,
            "{restarts:?}: {} after {} runs",
            r.f_best,
            r.runs.len()
        );
        assert_eq!(r.stop, StopReason::Target);
        assert_eq!(
            r.evaluations,
            r.runs.iter().map(|x| x.result.evaluations).sum::<u64>()
        );
        if let RestartStrategy::Ipop { .. } = restarts {
            for (i, run) in r.runs.iter().enumerate() {
                assert_eq!(run.popsize, 8 << i);
            }
        }
    }
}

#[test]
fn inject_and_errors() {
    let mut es = Cma::new(&[0.0; 3], 1.0, &CmaOptions::default()).unwrap();
    assert!(es.tell(&[0.0; 7]).is_err());
    let _ = es.ask();
    assert!(es.tell(&[0.0; 3]).is_err());
    es.inject(0, &[0.0, 0.0, 0.0]).unwrap();
    assert_eq!(es.population().get(0).unwrap(), &[0.0, 0.0, 0.0]);
    assert!(es.inject(99, &[0.0; 3]).is_err());
    assert!(Cma::new(&[0.0; 3], -1.0, &CmaOptions::default()).is_err());
}

#[test]
fn pure_noise_stops_on_stagnation() {
    // A deterministic pseudo-random objective: nothing to learn, the median never improves.
    let noise = |x: &[f64]| {
        let h = x.iter().fold(0.0, |a, v| a + v * 12.9898 + a * 78.233);
        (h.sin() * 43758.5453).fract().abs()
    };
    let mut o = CmaOptions::default();
    o.stop.tolx = None;
    let r = minimize(noise, &[0.0; 3], 1.0, &o).unwrap();
    assert_eq!(r.stop, StopReason::Stagnation, "{r:?}");
    let window = (100.0 + 100.0 * 3f64.powf(1.5) / 7.0) as u64;
    assert!(r.iterations > window);
}
