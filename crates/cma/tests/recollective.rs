//! Recollective CMA (thesis Alg. 4) on a family of 20-D shifted ellipsoids: 20 targets on a
//! 5 × 4 grid in a 2-D task space, visited in a fixed scrambled order.
use cma::bench::Problem;
use cma::recollective::{Family, Recollective, RecollectiveOptions};
use cma::{CmaOptions, minimize};

const N: usize = 20;
const FTARGET: f64 = 1e-8;

/// Orthonormal columns d1, d2 of D (the optimum for target t is D t).
fn dirs() -> [[f64; N]; 2] {
    let mut d1 = [0.0; N];
    let mut d2 = [0.0; N];
    for i in 0..N {
        d1[i] = if i % 2 == 0 { 1.0 } else { -1.0 } / (N as f64).sqrt();
        d2[i] = if (i / 2) % 2 == 0 { 1.0 } else { -1.0 } / (N as f64).sqrt();
    }
    [d1, d2]
}

fn optimum(t: &[f64; 2]) -> [f64; N] {
    let d = dirs();
    let mut s = [0.0; N];
    for i in 0..N {
        s[i] = d[0][i] * t[0] + d[1][i] * t[1];
    }
    s
}

fn shifted_ellipsoid(x: &[f64], t: &[f64; 2]) -> f64 {
    let s = optimum(t);
    let z: Vec<f64> = x.iter().zip(&s).map(|(a, b)| a - b).collect();
    Problem::Ellipsoid.eval(&z)
}

/// The "simulator" returns the outcome state Y = X; its task-space point is Dᵀ Y (which target
/// the outcome serves); the fitness is the ellipsoid of Y − D t.
struct Ellipsoids;

impl Family<2> for Ellipsoids {
    type Outcome = Vec<f64>;
    type Target = [f64; 2];
    fn simulate(&self, x: &[f64]) -> Vec<f64> {
        x.to_vec()
    }
    fn task_point(&self, y: &Vec<f64>) -> [f64; 2] {
        let d = dirs();
        let dot = |v: &[f64; N]| v.iter().zip(y).map(|(a, b)| a * b).sum::<f64>();
        [dot(&d[0]), dot(&d[1])]
    }
    fn fitness(&self, _x: &[f64], y: &Vec<f64>, t: &[f64; 2]) -> f64 {
        shifted_ellipsoid(y, t)
    }
}

fn targets() -> Vec<[f64; 2]> {
    let grid: Vec<[f64; 2]> = (0..20)
        .map(|k| [(k % 5) as f64 * 0.5 - 1.0, (k / 5) as f64 * 0.5 - 0.75])
        .collect();
    // Fixed scrambled visiting order (k ↦ 7k mod 20).
    (0..20).map(|k| grid[(7 * k) % 20]).collect()
}

fn cma_opts(seed: u64) -> CmaOptions {
    let mut o = CmaOptions {
        seed,
        ..CmaOptions::default()
    };
    o.stop.ftarget = Some(FTARGET);
    o.stop.max_evals = Some(60_000);
    o
}

#[derive(Debug)]
struct Total {
    evals: u64,
    worst_f: f64,
}

/// Standard CMA per target with a start rule.
fn baseline(start: impl Fn(usize, &[Vec<f64>], &[f64]) -> Vec<f64>) -> Total {
    let ts = targets();
    let mut sols: Vec<Vec<f64>> = Vec::new();
    let mut last_mean = vec![0.0; N];
    let mut total = Total {
        evals: 0,
        worst_f: 0.0,
    };
    for (k, t) in ts.iter().enumerate() {
        let x0 = start(k, &sols, &last_mean);
        let r = minimize(
            |x: &[f64]| shifted_ellipsoid(x, t),
            &x0,
            1.0,
            &cma_opts(100 + k as u64),
        )
        .unwrap();
        total.evals += r.evaluations;
        total.worst_f = total.worst_f.max(r.f_best);
        sols.push(r.x_best.clone());
        last_mean = r.mean.clone();
    }
    total
}

fn recollective(alpha: f64, reuse_covariance: bool) -> (Total, u64, f64) {
    let opts = RecollectiveOptions {
        alpha,
        c: 1.0,
        sigma0: 1.0,
        cma: cma_opts(100),
        warm_start: true,
        reuse_covariance,
    };
    let fam = Ellipsoids;
    let mut rc = Recollective::new(&fam, opts).unwrap();
    let mut total = Total {
        evals: 0,
        worst_f: 0.0,
    };
    let mut parents = 0u64;
    let mut mu_slots = 0u64;
    for t in targets() {
        let r = rc.solve(&t, &[0.0; N]).unwrap();
        total.evals += r.simulations;
        total.worst_f = total.worst_f.max(r.f_best);
        parents += r.cache_in_parents;
        mu_slots += r.generations * 6;
    }
    assert_eq!(rc.total_simulations, total.evals);
    assert_eq!(rc.cache().len() as u64, total.evals);
    (
        total,
        rc.total_cache_samples,
        parents as f64 / mu_slots as f64,
    )
}

#[test]
fn recollective_family_of_shifted_ellipsoids() {
    let ts = targets();
    let cold = baseline(|_, _, _| vec![0.0; N]);
    let mean_only = baseline(|k, _, last| if k == 0 { vec![0.0; N] } else { last.to_vec() });
    let nearest = baseline(|k, sols, _| {
        if k == 0 {
            return vec![0.0; N];
        }
        let d = |a: &[f64; 2], b: &[f64; 2]| (a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2);
        let j = (0..k)
            .min_by(|&i, &j| d(&ts[i], &ts[k]).total_cmp(&d(&ts[j], &ts[k])))
            .unwrap();
        sols[j].clone()
    });
    eprintln!(
        "| method | simulations (20 targets) | saved | worst final f | ratio nearest/method |"
    );
    eprintln!("|---|---|---|---|---|");
    for (name, t) in [
        ("cold", &cold),
        ("mean-only warm start", &mean_only),
        ("nearest", &nearest),
    ] {
        eprintln!(
            "| {name} | {} | 0 | {:.1e} | {:.2} |",
            t.evals,
            t.worst_f,
            nearest.evals as f64 / t.evals as f64
        );
    }
    let mut ratios = Vec::new();
    for (alpha, cov) in [
        (0.25, false),
        (0.5, false),
        (0.75, false),
        (1.0, false),
        (0.25, true),
        (0.5, true),
        (0.75, true),
        (1.0, true),
    ] {
        let (t, saved, share) = recollective(alpha, cov);
        let ratio = nearest.evals as f64 / t.evals as f64;
        eprintln!(
            "| recollective α = {:.0}%{} | {} | {saved} | {:.1e} | {ratio:.2} | (cache share of parents {:.1}%)",
            alpha * 100.0,
            if cov { " + covariance" } else { "" },
            t.evals,
            t.worst_f,
            share * 100.0
        );
        // Equal final fitness: every target reached f ≤ 1e-8.
        assert!(t.worst_f <= FTARGET, "α={alpha}: {t:?}");
        ratios.push((alpha, cov, ratio));
    }
    for t in [&cold, &mean_only, &nearest] {
        assert!(t.worst_f <= FTARGET);
    }
    eprintln!("ratios {ratios:?}");
    // Measured (seeded, deterministic): Algorithm 4 as printed (mean warm start + cache
    // supplements) is no better than "nearest" on this family (ratios ≈ 0.8–1.0); adding the
    // covariance of the run that produced the warm-start entry gives > 3× (≈ 3.7× at α = 50 %).
    let best_cov = ratios
        .iter()
        .filter(|r| r.1)
        .map(|r| r.2)
        .fold(0.0, f64::max);
    assert!(best_cov >= 3.0, "{ratios:?}");
    let cov_half = ratios
        .iter()
        .find(|r| r.1 && r.0 == 0.5)
        .map(|r| r.2)
        .unwrap();
    let cov_full = ratios
        .iter()
        .find(|r| r.1 && r.0 == 1.0)
        .map(|r| r.2)
        .unwrap();
    assert!(
        cov_half > cov_full,
        "cache supplements must add to covariance reuse: {ratios:?}"
    );
    let plain_full = ratios
        .iter()
        .find(|r| !r.1 && r.0 == 1.0)
        .map(|r| r.2)
        .unwrap();
    assert!(plain_full > 0.9 && plain_full < 1.2, "{ratios:?}");
    // The baselines agree with each other (restarting CMA-ES anywhere near costs the same).
    assert!((cold.evals as f64 / nearest.evals as f64 - 1.0).abs() < 0.1);
    assert!((mean_only.evals as f64 / nearest.evals as f64 - 1.0).abs() < 0.1);
}
