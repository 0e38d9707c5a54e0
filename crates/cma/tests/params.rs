use cma::StrategyParams;

#[test]
fn golden_parameters_n4() {
    let p = StrategyParams::new(4, None, true, false).unwrap();
    assert_eq!(p.lambda, 8);
    assert_eq!(p.mu, 4);
    assert!((p.mueff - 2.600_178_8).abs() < 1e-6, "mueff {}", p.mueff);
    assert!((p.c1 - 0.065_167_4).abs() < 1e-6, "c1 {}", p.c1);
    assert!((p.cmu - 0.051_024_0).abs() < 1e-6, "cmu {}", p.cmu);
    let pos: f64 = p.weights.iter().filter(|w| **w > 0.0).sum();
    assert!((pos - 1.0).abs() < 1e-12);
    // Active weights: negative sum = min(1 + c1/cμ, 1 + 2μeff⁻/(μeff+2), (1−c1−cμ)/(n cμ)).
    let neg: f64 = -p.weights.iter().filter(|w| **w < 0.0).sum::<f64>();
    let expect = (1.0 + p.c1 / p.cmu)
        .min(1.0 + 2.0 * p.mueff_neg / (p.mueff + 2.0))
        .min((1.0 - p.c1 - p.cmu) / (4.0 * p.cmu));
    assert!((neg - expect).abs() < 1e-12);
    assert!(p.weights.windows(2).all(|w| w[0] >= w[1]));
}

#[test]
fn golden_parameters_shadow_theatre_lambda40() {
    let p = StrategyParams::new(30, Some(40), true, false).unwrap();
    assert_eq!(p.mu, 20);
    assert!((p.mueff - 11.3095).abs() < 1e-4, "mueff {}", p.mueff);
}

#[test]
fn default_popsize_matches_formula() {
    assert_eq!(cma::default_popsize(10), 10);
    assert_eq!(cma::default_popsize(20), 12);
    assert_eq!(cma::default_popsize(30), 14);
}

#[test]
fn separable_rates_scaled() {
    let f = StrategyParams::new(50, None, true, false).unwrap();
    let s = StrategyParams::new(50, None, true, true).unwrap();
    assert!((s.c1 / f.c1 - (50.0 + 1.5) / 3.0).abs() < 1e-9);
}
