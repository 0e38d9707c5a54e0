//! Recollective CMA (thesis §5.2.4, Algorithm 4) for a family of problems sharing an expensive
//! simulator X → Y with a cheap fitness(X, Y, target). Every simulated (X, Y) is cached; a new
//! target starts from the best re-evaluated cache entry; each generation simulates a fraction α
//! of new samples and fills the rest with cache entries whose task-space point lies inside the
//! Mahalanobis ellipsoid (Y − μ_Y)ᵀ Σ_Y⁻¹ (Y − μ_Y) < c of the new samples (Eqs. 5.10–5.11),
//! found with an incremental kd-tree (kiddo).

use std::collections::HashMap;
use std::num::NonZero;

use kiddo::SquaredEuclidean;
use nalgebra::DMatrix;
use rayon::prelude::*;

use crate::strategy::{Cma, CmaOptions};
use crate::{CmaError, StopReason};

/// Leaf bucket size of the kd-tree.
const BUCKET: usize = 32;
type Tree<const K: usize> = kiddo::float::kdtree::KdTree<f64, u64, K, BUCKET, u32>;

/// A family of problems: an expensive simulation and a cheap, target-dependent fitness.
pub trait Family<const K: usize>: Sync {
    /// Simulation outcome stored in the cache (may carry extra data).
    type Outcome: Send + Sync;
    /// Problem instance (e.g. a target location).
    type Target: Sync + ?Sized;
    /// The expensive part (counted as one simulation).
    fn simulate(&self, x: &[f64]) -> Self::Outcome;
    /// The outcome's point in task space (K-dimensional), used by Eqs. 5.10–5.11.
    fn task_point(&self, y: &Self::Outcome) -> [f64; K];
    /// The cheap fitness of (X, Y) for `target` (minimised).
    fn fitness(&self, x: &[f64], y: &Self::Outcome, target: &Self::Target) -> f64;
}

/// One cached simulation with its provenance (the "extra" data).
#[derive(Debug, Clone)]
pub struct CacheEntry<Y> {
    /// Parameters.
    pub x: Vec<f64>,
    /// Outcome.
    pub y: Y,
    /// Index of the optimisation (target) that simulated it.
    pub run: u32,
    /// Generation within that optimisation.
    pub generation: u32,
}

/// Options of the recollective solver.
#[derive(Debug, Clone)]
pub struct RecollectiveOptions {
    /// Fraction of new (simulated) samples per generation, α ∈ (0, 1].
    pub alpha: f64,
    /// Mahalanobis threshold c (thesis: 1).
    pub c: f64,
    /// σ0 of every optimisation.
    pub sigma0: f64,
    /// CMA options (popsize, stop criteria incl. ftarget, seed; the seed is varied per run).
    pub cma: CmaOptions,
    /// Start each optimisation from the best re-evaluated cache entry (else from `x_default`).
    pub warm_start: bool,
    /// Also start from the final covariance of the optimisation that produced that entry (its
    /// "extra" provenance), with σ = σ_end √(f_start / f_end) clamped to [σ_end, σ0] (a
    /// quadratic-model guess). Not in the thesis; off reproduces Algorithm 4 exactly.
    pub reuse_covariance: bool,
}

impl Default for RecollectiveOptions {
    fn default() -> Self {
        Self {
            alpha: 0.25,
            c: 1.0,
            sigma0: 1.0,
            cma: CmaOptions::default(),
            warm_start: true,
            reuse_covariance: false,
        }
    }
}

/// Final state of one optimisation, kept for covariance warm starts.
#[derive(Debug, Clone)]
struct RunState {
    cov: DMatrix<f64>,
    sigma: f64,
    f_end: f64,
}

/// Report of one optimisation.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct TargetReport {
    /// Best parameters.
    pub x_best: Vec<f64>,
    /// Best fitness.
    pub f_best: f64,
    /// Fitness of the start point (re-evaluated cache entry; NaN on a cold start).
    pub f_start: f64,
    /// New simulations run.
    pub simulations: u64,
    /// Population slots filled from the cache (simulations saved).
    pub cache_samples: u64,
    /// Cache samples that ranked among the μ best of their generation.
    pub cache_in_parents: u64,
    /// Generations.
    pub generations: u64,
    /// Why it stopped.
    pub stop: StopReason,
}

/// The cache and solver state shared by all optimisations of a family.
pub struct Recollective<'p, P: Family<K>, const K: usize> {
    problem: &'p P,
    opts: RecollectiveOptions,
    entries: Vec<CacheEntry<P::Outcome>>,
    tasks: Vec<[f64; K]>,
    tree: Tree<K>,
    duplicates: HashMap<[u64; K], usize>,
    used_in_run: Vec<u32>,
    runs: u32,
    run_states: Vec<RunState>,
    /// Total simulations over all optimisations.
    pub total_simulations: u64,
    /// Total cache samples used (simulations saved).
    pub total_cache_samples: u64,
}

impl<'p, P: Family<K>, const K: usize> Recollective<'p, P, K> {
    /// An empty cache for `problem`.
    pub fn new(problem: &'p P, opts: RecollectiveOptions) -> Result<Self, CmaError> {
        if !(opts.alpha > 0.0 && opts.alpha <= 1.0) {
            return Err(CmaError::InvalidOption {
                option: "alpha",
                expected: format!("0 < α ≤ 1, got {}", opts.alpha),
            });
        }
        if opts.c.is_nan() || opts.c <= 0.0 {
            return Err(CmaError::InvalidOption {
                option: "c",
                expected: format!("c > 0, got {}", opts.c),
            });
        }
        Ok(Self {
            problem,
            opts,
            entries: Vec::new(),
            tasks: Vec::new(),
            tree: Tree::<K>::new(),
            duplicates: HashMap::new(),
            used_in_run: Vec::new(),
            runs: 0,
            run_states: Vec::new(),
            total_simulations: 0,
            total_cache_samples: 0,
        })
    }

    /// Cached simulations.
    pub fn cache(&self) -> &[CacheEntry<P::Outcome>] {
        &self.entries
    }

    fn insert(&mut self, x: Vec<f64>, y: P::Outcome, generation: u32) {
        let t = self.problem.task_point(&y);
        let idx = self.entries.len();
        self.entries.push(CacheEntry {
            x,
            y,
            run: self.runs,
            generation,
        });
        self.tasks.push(t);
        self.used_in_run.push(u32::MAX);
        if t.iter().all(|v| v.is_finite()) {
            // kiddo's fixed buckets cannot hold more than BUCKET identical points.
            let key = t.map(f64::to_bits);
            let count = self.duplicates.entry(key).or_insert(0);
            if *count + 1 < BUCKET {
                *count += 1;
                self.tree.add(&t, idx as u64);
            }
        }
    }

    /// Best cache entry for `target` by re-evaluated fitness (no simulation).
    pub fn best_cached(&self, target: &P::Target) -> Option<(usize, f64)> {
        self.entries
            .par_iter()
            .enumerate()
            .map(|(i, e)| (i, self.problem.fitness(&e.x, &e.y, target)))
            .min_by(|a, b| a.1.total_cmp(&b.1).then(a.0.cmp(&b.0)))
    }

    /// Optimises for `target` (Algorithm 4). `x_default` is the start when the cache is empty or
    /// warm start is off.
    pub fn solve(
        &mut self,
        target: &P::Target,
        x_default: &[f64],
    ) -> Result<TargetReport, CmaError> {
        let problem = self.problem;
        let run = self.runs;
        let mut x0 = x_default.to_vec();
        let mut warm: Option<(usize, f64)> = None;
        if self.opts.warm_start
            && let Some((i, f)) = self.best_cached(target)
        {
            x0.clone_from(&self.entries[i].x);
            warm = Some((i, f));
        }
        let mut copts = self.opts.cma.clone();
        copts.seed = copts
            .seed
            .wrapping_add(u64::from(run).wrapping_mul(0x9E37_79B9));
        let mut es = Cma::new(&x0, self.opts.sigma0, &copts)?;
        if self.opts.reuse_covariance
            && let Some((i, f_start)) = warm
            && let Some(st) = self.run_states.get(self.entries[i].run as usize)
        {
            es.set_covariance(&st.cov)?;
            let ratio = (f_start.max(0.0) / st.f_end.max(1e-300)).sqrt();
            let s = (st.sigma * ratio).clamp(st.sigma, self.opts.sigma0.max(st.sigma));
            es.set_sigma(s);
        }
        let lambda = es.popsize();
        let mu = es.params().mu;
        let n_new =
            ((self.opts.alpha * lambda as f64).round() as usize).clamp(2.min(lambda), lambda);
        let mut report = TargetReport {
            x_best: x0.clone(),
            f_best: f64::INFINITY,
            f_start: warm.map_or(f64::NAN, |w| w.1),
            simulations: 0,
            cache_samples: 0,
            cache_in_parents: 0,
            generations: 0,
            stop: StopReason::MaxIter,
        };
        let mut fit = vec![0.0; lambda];
        let mut from_cache = vec![false; lambda];
        let mut ranks: Vec<usize> = (0..lambda).collect();
        loop {
            let gen_idx = es.iterations() as u32;
            let pop = es.ask();
            let dim = pop.dim();
            // Lines 3–8: simulate the new samples (in parallel) and cache them.
            let new: Vec<(Vec<f64>, P::Outcome)> = pop.as_flat()[..n_new * dim]
                .par_chunks_exact(dim)
                .map(|x| (x.to_vec(), problem.simulate(x)))
                .collect();
            let first_new = self.entries.len();
            for (k, (x, y)) in new.into_iter().enumerate() {
                fit[k] = problem.fitness(&x, &y, target);
                self.insert(x, y, gen_idx);
            }
            from_cache.fill(false);
            let mut filled = n_new;
            // Line 9: supplement from the cache by the task-space Mahalanobis rule.
            if n_new < lambda {
                let picks = self.pick_from_cache(first_new, n_new, lambda - n_new, target, run);
                for (slot, (idx, f)) in (n_new..).zip(picks) {
                    es.inject(slot, &self.entries[idx].x)?;
                    fit[slot] = f;
                    from_cache[slot] = true;
                    self.used_in_run[idx] = run;
                    filled += 1;
                }
            }
            // Slots the cache could not fill are simulated.
            if filled < lambda {
                let pop = es.population();
                let extra: Vec<(Vec<f64>, P::Outcome)> = pop.as_flat()[filled * dim..]
                    .par_chunks_exact(dim)
                    .map(|x| (x.to_vec(), problem.simulate(x)))
                    .collect();
                for (k, (x, y)) in (filled..).zip(extra) {
                    fit[k] = problem.fitness(&x, &y, target);
                    self.insert(x, y, gen_idx);
                }
            }
            let sims = (n_new + lambda - filled) as u64;
            let cached = (filled - n_new) as u64;
            report.simulations += sims;
            report.cache_samples += cached;
            report.generations += 1;
            for (i, r) in ranks.iter_mut().enumerate() {
                *r = i;
            }
            ranks.sort_unstable_by(|&a, &b| fit[a].total_cmp(&fit[b]));
            report.cache_in_parents +=
                ranks[..mu].iter().filter(|&&k| from_cache[k]).count() as u64;
            es.tell(&fit)?;
            if let Some(stop) = es.stop_reason() {
                report.stop = stop;
                break;
            }
        }
        let (xb, fb) = es.best();
        report.x_best = xb.to_vec();
        report.f_best = fb;
        self.run_states.push(RunState {
            cov: es.covariance(),
            sigma: es.sigma(),
            f_end: fb,
        });
        self.total_simulations += report.simulations;
        self.total_cache_samples += report.cache_samples;
        self.runs += 1;
        Ok(report)
    }

    /// Cache entries inside the task-space ellipsoid of the new samples `first..first+n_new`
    /// (Eqs. 5.10–5.11), not yet used in this run, best `want` by fitness for `target`. The
    /// kd-tree returns at most max(16·want, 64) entries nearest to μ_Y inside the ellipsoid's
    /// bounding ball (radius² = c·tr Σ_Y); the Mahalanobis test filters those.
    fn pick_from_cache(
        &self,
        first: usize,
        n_new: usize,
        want: usize,
        target: &P::Target,
        run: u32,
    ) -> Vec<(usize, f64)> {
        let pts = &self.tasks[first..first + n_new];
        let nf = n_new as f64;
        // Eq. 5.10.
        let mut mu_y = [0.0; K];
        for p in pts {
            for k in 0..K {
                mu_y[k] += p[k] / nf;
            }
        }
        // Eq. 5.11.
        let mut cov = DMatrix::<f64>::zeros(K, K);
        for p in pts {
            for a in 0..K {
                for b in 0..K {
                    cov[(a, b)] += (p[a] - mu_y[a]) * (p[b] - mu_y[b]) / nf;
                }
            }
        }
        let trace = cov.trace();
        if !(trace.is_finite() && trace > 0.0) {
            return Vec::new();
        }
        // Regularise rank-deficient Σ_Y (fewer new samples than K + 1).
        for a in 0..K {
            cov[(a, a)] += 1e-9 * trace / K as f64;
        }
        let Some(chol) = cov.clone().cholesky() else {
            return Vec::new();
        };
        let inv = chol.inverse();
        let c = self.opts.c;
        // The ellipsoid lies inside the ball of radius² c·λ_max ≤ c·trace.
        let r2 = c * cov.trace();
        let max_items = NonZero::new((16 * want).max(64)).unwrap_or(NonZero::<usize>::MIN);
        let near = self
            .tree
            .nearest_n_within::<SquaredEuclidean>(&mu_y, r2, max_items, false);
        let mut cands: Vec<(usize, f64)> = near
            .iter()
            .filter_map(|nn| {
                let i = nn.item as usize;
                if i >= first || self.used_in_run.get(i) == Some(&run) {
                    return None;
                }
                let t = self.tasks.get(i)?;
                let mut m = 0.0;
                for a in 0..K {
                    for b in 0..K {
                        m += (t[a] - mu_y[a]) * inv[(a, b)] * (t[b] - mu_y[b]);
                    }
                }
                (m < c).then_some(i)
            })
            .map(|i| {
                let e = &self.entries[i];
                (i, self.problem.fitness(&e.x, &e.y, target))
            })
            .collect();
        cands.sort_unstable_by(|a, b| a.1.total_cmp(&b.1).then(a.0.cmp(&b.0)));
        cands.truncate(want);
        cands
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    struct Plane;
    impl Family<2> for Plane {
        type Outcome = [f64; 2];
        type Target = [f64; 2];
        fn simulate(&self, x: &[f64]) -> [f64; 2] {
            [x[0], x[1]]
        }
        fn task_point(&self, y: &[f64; 2]) -> [f64; 2] {
            *y
        }
        fn fitness(&self, _x: &[f64], y: &[f64; 2], t: &[f64; 2]) -> f64 {
            (y[0] - t[0]).powi(2) + (y[1] - t[1]).powi(2)
        }
    }

    #[test]
    fn picks_match_brute_force_mahalanobis_rule() {
        let fam = Plane;
        let mut rc = Recollective::new(&fam, RecollectiveOptions::default()).unwrap();
        for i in 0..40 {
            for j in 0..40 {
                let x = vec![i as f64 * 0.05 - 1.0, j as f64 * 0.05 - 1.0];
                let y = fam.simulate(&x);
                rc.insert(x, y, 0);
            }
        }
        // Three "new samples" spanning an elongated ellipse around (0.2, 0.1).
        let first = rc.entries.len();
        for x in [[0.0, 0.0], [0.4, 0.1], [0.2, 0.25]] {
            rc.insert(x.to_vec(), x, 1);
        }
        let target = [0.3, 0.3];
        let picks = rc.pick_from_cache(first, 3, 5, &target, 7);
        // Brute force: Eqs. 5.10–5.11 with the same regularisation, c = 1.
        let pts = [[0.0, 0.0], [0.4, 0.1], [0.2, 0.25]];
        let mu = [0.2, 0.35 / 3.0];
        let mut s = [[0.0; 2]; 2];
        for p in &pts {
            for a in 0..2 {
                for b in 0..2 {
                    s[a][b] += (p[a] - mu[a]) * (p[b] - mu[b]) / 3.0;
                }
            }
        }
        let tr = s[0][0] + s[1][1];
        s[0][0] += 1e-9 * tr / 2.0;
        s[1][1] += 1e-9 * tr / 2.0;
        let det = s[0][0] * s[1][1] - s[0][1] * s[1][0];
        let inv = [
            [s[1][1] / det, -s[0][1] / det],
            [-s[1][0] / det, s[0][0] / det],
        ];
        let mut expect: Vec<(usize, f64)> = (0..first)
            .filter(|&i| {
                let t = rc.tasks[i];
                let d = [t[0] - mu[0], t[1] - mu[1]];
                let m = d[0] * (inv[0][0] * d[0] + inv[0][1] * d[1])
                    + d[1] * (inv[1][0] * d[0] + inv[1][1] * d[1]);
                m < 1.0
            })
            .map(|i| (i, fam.fitness(&[], &rc.tasks[i], &target)))
            .collect();
        assert!(expect.len() > 5, "{}", expect.len());
        expect.sort_by(|a, b| a.1.total_cmp(&b.1).then(a.0.cmp(&b.0)));
        expect.truncate(5);
        assert_eq!(picks, expect);
        // Entries already used in this run are skipped.
        let used = picks[0].0;
        rc.used_in_run[used] = 7;
        let again = rc.pick_from_cache(first, 3, 5, &target, 7);
        assert!(again.iter().all(|p| p.0 != used));
    }
}
