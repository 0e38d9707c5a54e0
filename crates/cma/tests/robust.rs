use cma::robust::robust_value;
use cma::{CmaOptions, RobustOptions, minimize, minimize_robust};

/// Narrow deep well at a = (0, 0) (depth 2, width 0.1) beside a wide shallow one at
/// b = (2.5, 0) (depth 1, width 1.5).
fn two_wells(x: &[f64]) -> f64 {
    let d2a = x[0] * x[0] + x[1] * x[1];
    let d2b = (x[0] - 2.5).powi(2) + x[1] * x[1];
    -2.0 * (-d2a / (2.0 * 0.1 * 0.1)).exp() - (-d2b / (2.0 * 1.5 * 1.5)).exp()
}

#[test]
fn robust_optimum_in_wide_basin_plain_in_narrow() {
    let x0 = [0.05, 0.02];
    let mut o = CmaOptions {
        seed: 5,
        ..CmaOptions::default()
    };
    o.stop.max_iter = Some(300);
    let plain = minimize(two_wells, &x0, 0.1, &o).unwrap();
    assert!(
        plain.x_best[0].abs() < 0.01 && plain.x_best[1].abs() < 0.01,
        "{plain:?}"
    );
    assert!(plain.f_best < -2.2, "{}", plain.f_best);

    let ro = RobustOptions {
        k: 16,
        sigma_r: vec![0.5, 0.5],
        seed: 9,
    };
    let robust = minimize_robust(two_wells, &x0, 0.1, &o, &ro).unwrap();
    let m = &robust.mean;
    assert!(
        (m[0] - 2.5).abs() < 0.3 && m[1].abs() < 0.3,
        "robust mean {m:?}"
    );
    assert_eq!(robust.evaluations, robust.iterations * 16 * 6);

    // The robust value (expectation under N(x, 0.5² I)) prefers the wide well even though the
    // plain value of the narrow one is twice as deep.
    let big = RobustOptions {
        k: 20_000,
        sigma_r: vec![0.5, 0.5],
        seed: 1,
    };
    let ra = robust_value(&two_wells, &[0.0, 0.0], &big).unwrap();
    let rb = robust_value(&two_wells, &[2.5, 0.0], &big).unwrap();
    // Analytic: −2·0.01/0.26 − (2.25/2.5)·e^{−6.25/5} ≈ −0.335; −1·2.25/2.5 − tiny ≈ −0.900.
    let ea = -2.0 * 0.01 / 0.26 - (2.25 / 2.5) * (-6.25f64 / 5.0).exp();
    let eb = -(2.25 / 2.5) - 2.0 * (0.01 / 0.26) * (-6.25f64 / 0.52).exp();
    assert!((ra - ea).abs() < 0.02, "{ra} vs {ea}");
    assert!((rb - eb).abs() < 0.02, "{rb} vs {eb}");
    assert!(rb < ra);
}

#[test]
fn robust_value_deterministic_and_checked() {
    let ro = RobustOptions {
        k: 50,
        sigma_r: vec![0.1, 0.1],
        seed: 3,
    };
    let a = robust_value(&two_wells, &[1.0, 0.0], &ro).unwrap();
    let b = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap()
        .install(|| robust_value(&two_wells, &[1.0, 0.0], &ro).unwrap());
    assert_eq!(a, b);
    let bad = RobustOptions {
        k: 5,
        sigma_r: vec![0.1],
        seed: 3,
    };
    assert!(robust_value(&two_wells, &[1.0, 0.0], &bad).is_err());
}
