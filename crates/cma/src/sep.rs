//! Separable (diagonal) CMA-ES, sep-CMA (Ros & Hansen 2008): C is kept diagonal, sampling and
//! update are O(n λ); learning rates are raised by (n + 1.5)/3 in [`crate::StrategyParams`].

/// Diagonal covariance update, Hansen 2016 Eq. 47 restricted to the diagonal, with the active
/// (negative-weight) term rescaled by n/‖C^{-1/2} y‖² (Eq. 46).
///
/// Injected steps get no negative weight (the caller leaves them out of `decay`).
/// `y` holds the sorted steps column-wise (n × λ, column-major), `mahal_sq[k]` = ‖C^{-1/2} y_k‖².
#[allow(clippy::too_many_arguments)]
pub(crate) fn update_diagonal(
    cdiag: &mut [f64],
    pc: &[f64],
    y: &[f64],
    order: &[usize],
    mahal_sq: &[f64],
    injected: &[bool],
    weights: &[f64],
    c1: f64,
    cmu: f64,
    decay: f64,
) {
    let n = cdiag.len();
    for c in cdiag.iter_mut() {
        *c *= decay;
    }
    for (c, p) in cdiag.iter_mut().zip(pc) {
        *c += c1 * p * p;
    }
    for (rank, &k) in order.iter().enumerate() {
        let mut w = weights[rank];
        if w == 0.0 {
            continue;
        }
        if w < 0.0 {
            if injected[k] {
                continue;
            }
            w *= n as f64 / mahal_sq[k].max(1e-300);
        }
        let col = &y[k * n..(k + 1) * n];
        for (c, yi) in cdiag.iter_mut().zip(col) {
            *c += cmu * w * yi * yi;
        }
    }
    for c in cdiag.iter_mut() {
        if c.is_nan() || *c <= 1e-300 {
            *c = 1e-300;
        }
    }
}
