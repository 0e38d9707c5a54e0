//! Strategy parameters after Hansen's tutorial (2016, Table 1) with pycma's defaults.

use crate::CmaError;

/// Default population size λ = 4 + ⌊3 ln n⌋ (Hansen 2016, Eq. 48).
pub fn default_popsize(n: usize) -> usize {
    4 + (3.0 * (n.max(1) as f64).ln()).floor() as usize
}

/// All constants of one (μ/μ_w, λ)-CMA-ES with active covariance update.
#[derive(Debug, Clone, PartialEq)]
pub struct StrategyParams {
    /// Search-space dimension n.
    pub n: usize,
    /// Population size λ.
    pub lambda: usize,
    /// Parent number μ = ⌊λ/2⌋.
    pub mu: usize,
    /// Recombination weights w_1..w_λ, sorted decreasing; the first μ are positive and sum to 1,
    /// the rest are the (active) negative weights (Hansen 2016, Eq. 53), zero when active is off.
    pub weights: Vec<f64>,
    /// Variance-effective selection mass μ_eff of the positive weights.
    pub mueff: f64,
    /// μ_eff of the negative weights (μ_eff⁻).
    pub mueff_neg: f64,
    /// Cumulation constant for the step-size path c_σ.
    pub cs: f64,
    /// Step-size damping d_σ.
    pub ds: f64,
    /// Cumulation constant for the rank-one path c_c.
    pub cc: f64,
    /// Rank-one learning rate c_1.
    pub c1: f64,
    /// Rank-μ learning rate c_μ.
    pub cmu: f64,
    /// E‖N(0, I)‖ ≈ √n (1 − 1/(4n) + 1/(21n²)).
    pub chi_n: f64,
    /// Evaluations between two eigendecompositions (pycma's lazy update gap).
    pub lazy_gap_evals: f64,
}

impl StrategyParams {
    /// Parameters for dimension `n`, population `lambda` (None: default), active update on/off and
    /// separable (diagonal) learning rates (Ros & Hansen 2008: c_1, c_μ × (n + 1.5)/3 as pycma).
    pub fn new(
        n: usize,
        lambda: Option<usize>,
        active: bool,
        separable: bool,
    ) -> Result<Self, CmaError> {
        if n == 0 {
            return Err(CmaError::InvalidOption {
                option: "dimension",
                expected: "at least one free coordinate".into(),
            });
        }
        let lambda = lambda.unwrap_or_else(|| default_popsize(n));
        if lambda < 2 {
            return Err(CmaError::InvalidOption {
                option: "popsize",
                expected: format!("λ ≥ 2, got {lambda}"),
            });
        }
        let nf = n as f64;
        let mu = lambda / 2;
        // Eq. 49: w'_i = ln((λ+1)/2) − ln i.
        let raw: Vec<f64> = (1..=lambda)
            .map(|i| ((lambda as f64 + 1.0) / 2.0).ln() - (i as f64).ln())
            .collect();
        let pos_sum: f64 = raw.iter().filter(|w| **w > 0.0).sum();
        let pos_sq: f64 = raw.iter().filter(|w| **w > 0.0).map(|w| w * w).sum();
        let neg_sum: f64 = raw.iter().filter(|w| **w < 0.0).map(|w| -w).sum();
        let neg_sq: f64 = raw.iter().filter(|w| **w < 0.0).map(|w| w * w).sum();
        let mueff = pos_sum * pos_sum / pos_sq;
        let mueff_neg = if neg_sq > 0.0 {
            neg_sum * neg_sum / neg_sq
        } else {
            0.0
        };

        // Eqs. 55–58.
        // pycma: c_σ = (μ_eff + 2)/(n + μ_eff + 3) (the tutorial has + 5).
        let cs = (mueff + 2.0) / (nf + mueff + 3.0);
        let ds = 1.0 + 2.0 * (((mueff - 1.0) / (nf + 1.0)).sqrt() - 1.0).max(0.0) + cs;
        let cc = (4.0 + mueff / nf) / (nf + 4.0 + 2.0 * mueff / nf);
        let alpha_cov = 2.0;
        let mut c1 = alpha_cov / ((nf + 1.3).powi(2) + mueff);
        let mut cmu = (1.0 - c1).min(
            alpha_cov * (mueff - 2.0 + 1.0 / mueff)
                / ((nf + 2.0).powi(2) + alpha_cov * mueff / 2.0),
        );
        if separable {
            let f = (nf + 1.5) / 3.0;
            c1 = (c1 * f).min(1.0);
            cmu = (cmu * f).min(1.0 - c1);
        }

        // Eq. 53: positive weights sum to one; negative ones sum to
        // −min(α_μ⁻, α_μeff⁻, α_posdef⁻) (pycma `finalize_negative_weights`).
        let mut weights: Vec<f64> = raw
            .iter()
            .map(|&w| if w > 0.0 { w / pos_sum } else { 0.0 })
            .collect();
        if active && neg_sum > 0.0 {
            let alpha_mu = 1.0 + c1 / cmu.max(f64::MIN_POSITIVE);
            let alpha_mueff = 1.0 + 2.0 * mueff_neg / (mueff + 2.0);
            let alpha_posdef = (1.0 - c1 - cmu) / (nf * cmu.max(f64::MIN_POSITIVE));
            let target = alpha_mu.min(alpha_mueff).min(alpha_posdef);
            for (w, &r) in weights.iter_mut().zip(&raw) {
                if r < 0.0 {
                    *w = r / neg_sum * target;
                }
            }
        }
        let chi_n = nf.sqrt() * (1.0 - 1.0 / (4.0 * nf) + 1.0 / (21.0 * nf * nf));
        let lazy_gap_evals = 0.5 * nf * lambda as f64 / (c1 + cmu) / (nf * nf);
        Ok(Self {
            n,
            lambda,
            mu,
            weights,
            mueff,
            mueff_neg,
            cs,
            ds,
            cc,
            c1,
            cmu,
            chi_n,
            lazy_gap_evals,
        })
    }

    /// Σ w_i over all weights (negative included), used in the decay term of Eq. 47.
    pub fn weight_sum(&self) -> f64 {
        self.weights.iter().sum()
    }
}
