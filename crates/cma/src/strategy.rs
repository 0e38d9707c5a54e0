//! The (μ/μ_w, λ)-CMA-ES with active covariance update (Hansen 2016, Algorithm in Sec. "The
//! CMA-ES" with Eqs. 39–47) as an ask/tell state machine. All per-generation buffers are
//! allocated once; the eigendecomposition is refreshed lazily (pycma's update gap).

use nalgebra::{DMatrix, DMatrixView, DMatrixViewMut, DVector, SymmetricEigen};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::CmaError;
use crate::bounds::GenoPheno;
use crate::params::StrategyParams;
use crate::sep::update_diagonal;
use crate::stop::{StopOptions, StopReason, StopState};

/// Covariance model.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum CovarianceMode {
    /// Full covariance matrix.
    Full,
    /// Diagonal covariance (sep-CMA), O(n) per sample.
    Separable,
    /// Full up to `AUTO_SEPARABLE_DIM` free coordinates, separable above.
    #[default]
    Auto,
}

/// Free dimension above which [`CovarianceMode::Auto`] chooses sep-CMA.
pub const AUTO_SEPARABLE_DIM: usize = 200;

/// Options of one CMA-ES run.
#[derive(Debug, Clone)]
pub struct CmaOptions {
    /// λ; None: 4 + ⌊3 ln n⌋.
    pub popsize: Option<usize>,
    /// Seed of the sample generator; the same seed gives the same run.
    pub seed: u64,
    /// Box (lower, upper), full length; ±∞ for open sides.
    pub bounds: Option<(Vec<f64>, Vec<f64>)>,
    /// Per-coordinate multipliers of σ0 (pycma `CMA_stds`), full length.
    pub stds: Option<Vec<f64>>,
    /// Coordinates held at fixed values (full index, value).
    pub fixed: Vec<(usize, f64)>,
    /// Covariance model.
    pub covariance: CovarianceMode,
    /// Active (negative-weight) covariance update (pycma default: on).
    pub active: bool,
    /// Evaluate populations on rayon in [`crate::minimize`] (results are independent of this).
    pub parallel: bool,
    /// Termination criteria.
    pub stop: StopOptions,
}

impl Default for CmaOptions {
    fn default() -> Self {
        Self {
            popsize: None,
            seed: 1,
            bounds: None,
            stds: None,
            fixed: Vec::new(),
            covariance: CovarianceMode::Auto,
            active: true,
            parallel: true,
            stop: StopOptions::default(),
        }
    }
}

#[derive(Debug, Clone)]
enum Cov {
    Full {
        /// C (only the lower triangle is kept up to date).
        c: DMatrix<f64>,
        /// Eigenvectors B.
        b: DMatrix<f64>,
        /// √eigenvalues D.
        d: DVector<f64>,
        /// B·diag(D), used to sample y = B D z.
        bd: DMatrix<f64>,
        /// Evaluation count at the last eigendecomposition.
        eigen_evals: u64,
    },
    Diag {
        c: Vec<f64>,
    },
}

/// One CMA-ES run.
#[derive(Debug, Clone)]
pub struct Cma {
    params: StrategyParams,
    gp: GenoPheno,
    n: usize,
    n_full: usize,
    mean: Vec<f64>,
    mean_old: Vec<f64>,
    sigma: f64,
    sigma0: f64,
    ps: Vec<f64>,
    pc: Vec<f64>,
    cov: Cov,
    rng: ChaCha8Rng,
    /// Standard normal samples z (n × λ column-major).
    z: Vec<f64>,
    /// Steps y = (x_g − m)/σ (n × λ).
    y: Vec<f64>,
    /// Genotypes (n × λ).
    xg: Vec<f64>,
    /// Phenotypes (n_full × λ), what the objective sees.
    xp: Vec<f64>,
    /// ‖C^{-1/2} y_k‖².
    mahal_sq: Vec<f64>,
    /// Candidate k was injected (not sampled); injected steps get no negative weight.
    injected: Vec<bool>,
    order: Vec<usize>,
    sorted_fit: Vec<f64>,
    ymean: Vec<f64>,
    tmp: Vec<f64>,
    tmp2: Vec<f64>,
    identity_map: bool,
    iteration: u64,
    evals: u64,
    asked: bool,
    best_x: Vec<f64>,
    best_f: f64,
    stop_opts: StopOptions,
    max_iter: u64,
    stop_state: StopState,
    stop_reason: Option<StopReason>,
    flat_count: u32,
}

/// The candidates of one generation (phenotypes), in index order.
#[derive(Debug, Clone, Copy)]
pub struct Population<'a> {
    data: &'a [f64],
    dim: usize,
}

impl<'a> Population<'a> {
    /// Number of candidates λ.
    pub fn len(&self) -> usize {
        self.data.len() / self.dim.max(1)
    }
    /// True when empty.
    pub fn is_empty(&self) -> bool {
        self.data.is_empty()
    }
    /// Candidate k (None when out of range).
    pub fn get(&self, k: usize) -> Option<&'a [f64]> {
        self.data.get(k * self.dim..(k + 1) * self.dim)
    }
    /// The candidates in index order.
    pub fn iter(&self) -> std::slice::ChunksExact<'a, f64> {
        self.data.chunks_exact(self.dim.max(1))
    }
    /// All candidates, flat (λ × dim).
    pub fn as_flat(&self) -> &'a [f64] {
        self.data
    }
    /// Dimension of each candidate.
    pub fn dim(&self) -> usize {
        self.dim
    }
}

pub(crate) fn fill_normal(rng: &mut ChaCha8Rng, out: &mut [f64]) {
    // Marsaglia's polar method: two values per accepted pair, no trigonometry.
    let mut pair = || loop {
        let u = 2.0 * rng.random::<f64>() - 1.0;
        let v = 2.0 * rng.random::<f64>() - 1.0;
        let s = u * u + v * v;
        if s > 0.0 && s < 1.0 {
            let f = (-2.0 * s.ln() / s).sqrt();
            return (u * f, v * f);
        }
    };
    let mut chunks = out.chunks_exact_mut(2);
    for c in &mut chunks {
        let (a, b) = pair();
        c[0] = a;
        c[1] = b;
    }
    for v in chunks.into_remainder() {
        *v = pair().0;
    }
}

impl Cma {
    /// Starts a run at phenotype `x0` with step size `sigma0`.
    pub fn new(x0: &[f64], sigma0: f64, opts: &CmaOptions) -> Result<Self, CmaError> {
        if !(sigma0.is_finite() && sigma0 > 0.0) {
            return Err(CmaError::InvalidOption {
                option: "sigma0",
                expected: format!("positive finite value, got {sigma0}"),
            });
        }
        if let Some(i) = x0.iter().position(|v| !v.is_finite()) {
            return Err(CmaError::InvalidOption {
                option: "x0",
                expected: format!("finite value at index {i}"),
            });
        }
        let gp = GenoPheno::new(
            x0.len(),
            opts.stds.as_deref(),
            opts.bounds
                .as_ref()
                .map(|(l, u)| (l.as_slice(), u.as_slice())),
            &opts.fixed,
        )?;
        let n = gp.n_free();
        let separable = match opts.covariance {
            CovarianceMode::Full => false,
            CovarianceMode::Separable => true,
            CovarianceMode::Auto => n > AUTO_SEPARABLE_DIM,
        };
        let params = StrategyParams::new(n, opts.popsize, opts.active, separable)?;
        let lambda = params.lambda;
        let mut mean = vec![0.0; n];
        gp.to_geno(x0, &mut mean);
        let cov = if separable {
            Cov::Diag { c: vec![1.0; n] }
        } else {
            Cov::Full {
                c: DMatrix::identity(n, n),
                b: DMatrix::identity(n, n),
                d: DVector::from_element(n, 1.0),
                bd: DMatrix::identity(n, n),
                eigen_evals: 0,
            }
        };
        let max_iter = opts.stop.max_iter.unwrap_or_else(|| {
            (100.0 + 150.0 * ((n + 3) as f64).powi(2) / (lambda as f64).sqrt()) as u64
        });
        let n_full = gp.n_full();
        let identity_map = gp.is_identity();
        Ok(Self {
            stop_state: StopState::new(n, lambda),
            gp,
            n,
            n_full,
            mean_old: mean.clone(),
            mean,
            sigma: sigma0,
            sigma0,
            ps: vec![0.0; n],
            pc: vec![0.0; n],
            cov,
            rng: ChaCha8Rng::seed_from_u64(opts.seed),
            z: vec![0.0; n * lambda],
            y: vec![0.0; n * lambda],
            xg: vec![0.0; n * lambda],
            xp: vec![0.0; n_full * lambda],
            mahal_sq: vec![0.0; lambda],
            injected: vec![false; lambda],
            order: (0..lambda).collect(),
            sorted_fit: vec![0.0; lambda],
            ymean: vec![0.0; n],
            tmp: vec![0.0; n],
            tmp2: vec![0.0; n],
            identity_map,
            iteration: 0,
            evals: 0,
            asked: false,
            best_x: x0.to_vec(),
            best_f: f64::INFINITY,
            stop_opts: opts.stop.clone(),
            max_iter,
            stop_reason: None,
            flat_count: 0,
            params,
        })
    }

    /// Strategy parameters.
    pub fn params(&self) -> &StrategyParams {
        &self.params
    }
    /// Population size λ.
    pub fn popsize(&self) -> usize {
        self.params.lambda
    }
    /// Full (phenotype) dimension.
    pub fn dim(&self) -> usize {
        self.n_full
    }
    /// Current step size σ.
    pub fn sigma(&self) -> f64 {
        self.sigma
    }
    /// Iterations (tell calls) so far.
    pub fn iterations(&self) -> u64 {
        self.iteration
    }
    /// Evaluations told so far.
    pub fn evaluations(&self) -> u64 {
        self.evals
    }
    /// Best phenotype seen and its value.
    pub fn best(&self) -> (&[f64], f64) {
        (&self.best_x, self.best_f)
    }
    /// Distribution mean as a phenotype.
    pub fn mean(&self) -> Vec<f64> {
        let mut x = vec![0.0; self.n_full];
        self.gp.to_pheno(&self.mean, &mut x);
        x
    }
    /// Why the run stopped, if it did.
    pub fn stop_reason(&self) -> Option<StopReason> {
        self.stop_reason
    }
    /// Covariance matrix of the free genotype coordinates (symmetrised copy).
    pub fn covariance(&self) -> DMatrix<f64> {
        match &self.cov {
            Cov::Full { c, .. } => {
                let mut m = c.clone();
                m.fill_upper_triangle_with_lower_triangle();
                m
            }
            Cov::Diag { c } => DMatrix::from_diagonal(&DVector::from_column_slice(c)),
        }
    }

    /// Replaces the covariance (free genotype coordinates, n × n, symmetric positive definite),
    /// e.g. to warm-start from a previous run. Refreshes the eigendecomposition.
    pub fn set_covariance(&mut self, cnew: &DMatrix<f64>) -> Result<(), CmaError> {
        if cnew.nrows() != self.n || cnew.ncols() != self.n {
            return Err(CmaError::DimensionMismatch {
                what: "covariance",
                expected: self.n,
                got: cnew.nrows(),
            });
        }
        match &mut self.cov {
            Cov::Full { c, .. } => c.copy_from(cnew),
            Cov::Diag { c } => {
                for (i, ci) in c.iter_mut().enumerate() {
                    *ci = cnew[(i, i)].max(1e-300);
                }
            }
        }
        self.update_eigen(true);
        Ok(())
    }

    /// Sets σ (e.g. for a warm start).
    pub fn set_sigma(&mut self, sigma: f64) {
        if sigma.is_finite() && sigma > 0.0 {
            self.sigma = sigma;
        }
    }

    /// Draws λ new candidates (all on the calling thread) and returns their phenotypes.
    pub fn ask(&mut self) -> Population<'_> {
        let n = self.n;
        let lambda = self.params.lambda;
        fill_normal(&mut self.rng, &mut self.z);
        match &self.cov {
            Cov::Full { bd, .. } => {
                let zv = DMatrixView::from_slice(&self.z, n, lambda);
                let mut yv = DMatrixViewMut::from_slice(&mut self.y, n, lambda);
                yv.gemm(1.0, bd, &zv, 0.0);
            }
            Cov::Diag { c } => {
                for k in 0..lambda {
                    for i in 0..n {
                        self.y[k * n + i] = c[i].sqrt() * self.z[k * n + i];
                    }
                }
            }
        }
        for k in 0..lambda {
            let zk = &self.z[k * n..(k + 1) * n];
            self.mahal_sq[k] = zk.iter().map(|v| v * v).sum();
            for i in 0..n {
                self.xg[k * n + i] = self.mean[i] + self.sigma * self.y[k * n + i];
            }
            if !self.identity_map {
                self.gp.to_pheno(
                    &self.xg[k * n..(k + 1) * n],
                    &mut self.xp[k * self.n_full..(k + 1) * self.n_full],
                );
            }
        }
        if self.identity_map {
            self.xp.copy_from_slice(&self.xg);
        }
        self.injected.fill(false);
        self.asked = true;
        Population {
            data: &self.xp,
            dim: self.n_full,
        }
    }

    /// The candidates of the last `ask` (with injections applied).
    pub fn population(&self) -> Population<'_> {
        Population {
            data: &self.xp,
            dim: self.n_full,
        }
    }

    /// Replaces candidate `k` by phenotype `x` (an injected solution, e.g. from a cache). Its step
    /// is clipped to Mahalanobis length √n + 2n/(n+2) as pycma does for injected solutions.
    pub fn inject(&mut self, k: usize, x: &[f64]) -> Result<(), CmaError> {
        let n = self.n;
        if k >= self.params.lambda {
            return Err(CmaError::DimensionMismatch {
                what: "candidate index",
                expected: self.params.lambda,
                got: k,
            });
        }
        if x.len() != self.n_full {
            return Err(CmaError::DimensionMismatch {
                what: "injected solution",
                expected: self.n_full,
                got: x.len(),
            });
        }
        let g = &mut self.xg[k * n..(k + 1) * n];
        self.gp.to_geno(x, g);
        let yk = &mut self.y[k * n..(k + 1) * n];
        for i in 0..n {
            yk[i] = (g[i] - self.mean[i]) / self.sigma;
        }
        let m2 = match &self.cov {
            Cov::Full { b, d, .. } => {
                // ‖C^{-1/2} y‖ = ‖D⁻¹ Bᵀ y‖.
                let yv = DMatrixView::from_slice(yk, n, 1);
                let mut tv = DMatrixViewMut::from_slice(&mut self.tmp, n, 1);
                tv.gemm_tr(1.0, b, &yv, 0.0);
                self.tmp
                    .iter()
                    .zip(d.iter())
                    .map(|(v, di)| (v / di).powi(2))
                    .sum::<f64>()
            }
            Cov::Diag { c } => yk.iter().zip(c).map(|(v, ci)| v * v / ci).sum(),
        };
        let nf = n as f64;
        let thr = nf.sqrt() + 2.0 * nf / (nf + 2.0);
        let mut m2c = m2;
        if m2.sqrt() > thr {
            let f = thr / m2.sqrt();
            for v in yk.iter_mut() {
                *v *= f;
            }
            m2c = thr * thr;
        }
        self.mahal_sq[k] = m2c;
        self.injected[k] = true;
        self.xp[k * self.n_full..(k + 1) * self.n_full].copy_from_slice(x);
        Ok(())
    }

    /// Updates the distribution from the fitness values of the last `ask` (index order; NaN is
    /// treated as +∞). Eqs. 41–47 of Hansen 2016.
    pub fn tell(&mut self, fitness: &[f64]) -> Result<(), CmaError> {
        let lambda = self.params.lambda;
        let n = self.n;
        if !self.asked {
            return Err(CmaError::TellWithoutAsk);
        }
        if fitness.len() != lambda {
            return Err(CmaError::DimensionMismatch {
                what: "fitness values",
                expected: lambda,
                got: fitness.len(),
            });
        }
        self.asked = false;
        self.iteration += 1;
        self.evals += lambda as u64;
        let key = |v: f64| if v.is_nan() { f64::INFINITY } else { v };
        for (i, o) in self.order.iter_mut().enumerate() {
            *o = i;
        }
        self.order
            .sort_unstable_by(|&a, &b| key(fitness[a]).total_cmp(&key(fitness[b])).then(a.cmp(&b)));
        for (s, &k) in self.sorted_fit.iter_mut().zip(&self.order) {
            *s = key(fitness[k]);
        }
        let k0 = self.order[0];
        if self.sorted_fit[0] < self.best_f {
            self.best_f = self.sorted_fit[0];
            self.best_x
                .copy_from_slice(&self.xp[k0 * self.n_full..(k0 + 1) * self.n_full]);
        }

        let p = &self.params;
        // Eq. 41: weighted mean of the μ best steps.
        self.ymean.fill(0.0);
        for rank in 0..p.mu {
            let k = self.order[rank];
            let w = p.weights[rank];
            for i in 0..n {
                self.ymean[i] += w * self.y[k * n + i];
            }
        }
        self.mean_old.copy_from_slice(&self.mean);
        for i in 0..n {
            self.mean[i] += self.sigma * self.ymean[i];
        }
        // Eq. 43: p_σ with C^{-1/2} ⟨y⟩_w.
        match &self.cov {
            Cov::Full { b, d, .. } => {
                // C^{-1/2} ⟨y⟩ = B D⁻¹ Bᵀ ⟨y⟩ (two mat-vecs).
                let yv = DMatrixView::from_slice(&self.ymean, n, 1);
                let mut tv = DMatrixViewMut::from_slice(&mut self.tmp2, n, 1);
                tv.gemm_tr(1.0, b, &yv, 0.0);
                for (t, di) in self.tmp2.iter_mut().zip(d.iter()) {
                    *t /= di;
                }
                let t2 = DMatrixView::from_slice(&self.tmp2, n, 1);
                let mut tv = DMatrixViewMut::from_slice(&mut self.tmp, n, 1);
                tv.gemm(1.0, b, &t2, 0.0);
            }
            Cov::Diag { c } => {
                for i in 0..n {
                    self.tmp[i] = self.ymean[i] / c[i].sqrt();
                }
            }
        }
        let cs = p.cs;
        let f_ps = (cs * (2.0 - cs) * p.mueff).sqrt();
        for i in 0..n {
            self.ps[i] = (1.0 - cs) * self.ps[i] + f_ps * self.tmp[i];
        }
        let ps2: f64 = self.ps.iter().map(|v| v * v).sum();
        let nf = n as f64;
        // h_σ (pycma form).
        let denom = 1.0 - (1.0 - cs).powf(2.0 * self.iteration as f64);
        let hsig = ps2 / denom.max(1e-300) / nf < 2.0 + 4.0 / (nf + 1.0);
        // Eq. 45.
        let cc = p.cc;
        let f_pc = if hsig {
            (cc * (2.0 - cc) * p.mueff).sqrt()
        } else {
            0.0
        };
        for i in 0..n {
            self.pc[i] = (1.0 - cc) * self.pc[i] + f_pc * self.ymean[i];
        }
        // Eq. 47 with active weights (Eq. 46).
        let dh = if hsig { 0.0 } else { cc * (2.0 - cc) };
        // Σ w over the weights actually applied (injected steps skip their negative weight).
        let wsum: f64 = p
            .weights
            .iter()
            .zip(&self.order)
            .filter(|(w, k)| **w >= 0.0 || !self.injected[**k])
            .map(|(w, _)| *w)
            .sum();
        let decay = 1.0 + p.c1 * dh - p.c1 - p.cmu * wsum;
        let (c1, cmu) = (p.c1, p.cmu);
        match &mut self.cov {
            Cov::Full { c, .. } => {
                let cs_ = c.as_mut_slice();
                for j in 0..n {
                    let pj = self.pc[j] * c1;
                    let col = &mut cs_[j * n + j..(j + 1) * n];
                    for (cij, pi) in col.iter_mut().zip(&self.pc[j..]) {
                        *cij = *cij * decay + pj * pi;
                    }
                }
                for rank in 0..lambda {
                    let mut w = p.weights[rank];
                    if w == 0.0 {
                        continue;
                    }
                    let k = self.order[rank];
                    if w < 0.0 {
                        if self.injected[k] {
                            continue;
                        }
                        w *= nf / self.mahal_sq[k].max(1e-300);
                    }
                    let yk = &self.y[k * n..(k + 1) * n];
                    let a = cmu * w;
                    let cs_ = c.as_mut_slice();
                    for j in 0..n {
                        let yj = a * yk[j];
                        let col = &mut cs_[j * n + j..(j + 1) * n];
                        for (cij, yi) in col.iter_mut().zip(&yk[j..]) {
                            *cij += yj * yi;
                        }
                    }
                }
            }
            Cov::Diag { c } => update_diagonal(
                c,
                &self.pc,
                &self.y,
                &self.order,
                &self.mahal_sq,
                &self.injected,
                &p.weights,
                c1,
                cmu,
                decay,
            ),
        }
        // Eq. 44: CSA, log-change clipped to ±1 (pycma `max_delta_log_sigma`).
        let s = (cs / p.ds) * (ps2.sqrt() / p.chi_n - 1.0);
        self.sigma *= s.clamp(-1.0, 1.0).exp();
        // Flat fitness: increase σ as pycma does.
        let flat_idx = ((0.1 + lambda as f64 / 4.0).ceil() as usize).min(lambda - 1);
        if self.sorted_fit[0] == self.sorted_fit[flat_idx] {
            self.sigma *= (0.2 + cs / p.ds).exp();
            self.flat_count += 1;
        } else {
            self.flat_count = 0;
        }
        self.update_eigen(false);
        self.stop_state.push(&self.sorted_fit);
        self.stop_reason = self.check_stop();
        Ok(())
    }

    fn update_eigen(&mut self, force: bool) {
        let n = self.n;
        let evals = self.evals;
        let gap = self.params.lazy_gap_evals;
        if let Cov::Full {
            c,
            b,
            d,
            bd,
            eigen_evals,
        } = &mut self.cov
        {
            if !force && ((evals - *eigen_evals) as f64) < gap {
                return;
            }
            *eigen_evals = evals;
            let eig = SymmetricEigen::new(c.clone());
            let max_ev = eig.eigenvalues.max().max(1e-300);
            // Safeguard: eigenvalues stay positive with condition ≤ 1e20.
            let floor = max_ev * 1e-20;
            for i in 0..n {
                let ev = eig.eigenvalues[i];
                d[i] = if ev.is_finite() && ev > floor {
                    ev.sqrt()
                } else {
                    floor.sqrt()
                };
            }
            b.copy_from(&eig.eigenvectors);
            for j in 0..n {
                for i in 0..n {
                    bd[(i, j)] = b[(i, j)] * d[j];
                }
            }
        }
    }

    fn diag_c(&self, i: usize) -> f64 {
        match &self.cov {
            Cov::Full { c, .. } => c[(i, i)],
            Cov::Diag { c } => c[i],
        }
    }

    fn check_stop(&mut self) -> Option<StopReason> {
        let so = &self.stop_opts;
        if let Some(t) = so.ftarget
            && self.best_f <= t
        {
            return Some(StopReason::Target);
        }
        if let Some(m) = so.max_evals
            && self.evals >= m
        {
            return Some(StopReason::MaxEvals);
        }
        if self.iteration >= self.max_iter {
            return Some(StopReason::MaxIter);
        }
        if let Some(t) = so.tolfun
            && self.stop_state.tolfun(&self.sorted_fit, t, self.iteration)
        {
            return Some(StopReason::TolFun);
        }
        if let Some(t) = so.tolx {
            let small = (0..self.n).all(|i| self.sigma * self.diag_c(i).sqrt() < t)
                && self.pc.iter().all(|p| self.sigma * p.abs() < t);
            if small {
                return Some(StopReason::TolX);
            }
        }
        let (max_d, min_d) = match &self.cov {
            Cov::Full { d, .. } => (d.max(), d.min()),
            Cov::Diag { c } => c.iter().fold((0.0f64, f64::INFINITY), |(a, b), &v| {
                (a.max(v.sqrt()), b.min(v.sqrt()))
            }),
        };
        if let Some(t) = so.tol_condition
            && (max_d / min_d).powi(2) > t
        {
            return Some(StopReason::ConditionCov);
        }
        if let Some(t) = so.tol_upsigma
            && self.sigma / max_d > self.sigma0 * t
        {
            return Some(StopReason::TolUpSigma);
        }
        if so.no_effect {
            let n = self.n;
            let coord = (0..n).any(|i| {
                let m = self.mean[i];
                m == m + 0.2 * self.sigma * self.diag_c(i).sqrt()
            });
            if coord {
                return Some(StopReason::NoEffectCoord);
            }
            if let Cov::Full { b, d, .. } = &self.cov {
                let a = (self.iteration as usize) % n;
                let axis = (0..n).all(|i| {
                    let m = self.mean[i];
                    m == m + 0.1 * self.sigma * d[a] * b[(i, a)]
                });
                if axis {
                    return Some(StopReason::NoEffectAxis);
                }
            }
        }
        if self.flat_count >= 3 {
            return Some(StopReason::FlatFitness);
        }
        if self.stop_opts.stagnation && self.stop_state.stagnated(self.iteration) {
            return Some(StopReason::Stagnation);
        }
        None
    }
}
