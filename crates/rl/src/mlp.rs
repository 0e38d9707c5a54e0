//! A small multilayer perceptron in f32 (thesis Fig. 5.12): a first stage of separate dense
//! tanh layers, one per input branch (dynamic state, task/environment state, …), whose outputs
//! are concatenated, then fully connected tanh layers and a linear output. Xavier
//! initialisation, mean-squared error, Adam, batched forward/backward.
//!
//! All weights live in one flat vector (so Adam, target-network copies and serialisation are
//! single passes). A dense block stores W as [inputs × outputs] rows, so forward (Y = X·W),
//! the weight gradient (dW = Xᵀ·dZ) and the input gradient (dX = dZ·Wᵀ, with a transposed
//! scratch copy) are all the same register-blocked kernel C += A·B with B contiguous along
//! the output; on x86-64 with AVX2+FMA a copy of the kernel compiled for those features is
//! chosen at run time.

use rand::Rng;
use serde::{Deserialize, Serialize};

/// Errors of network construction, use and deserialisation.
#[derive(Debug, thiserror::Error)]
pub enum MlpError {
    #[error("network spec: {0}")]
    Spec(String),
    #[error("{what}: expected {expected} values, got {got}")]
    Shape {
        what: &'static str,
        expected: usize,
        got: usize,
    },
    #[error("{file}: cannot decode network: {message}")]
    Decode { file: String, message: String },
}

/// Shape of a network: input branches (each `(inputs, first-layer units)`), hidden layer
/// widths after the merge, output size.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MlpSpec {
    pub branches: Vec<(usize, usize)>,
    pub hidden: Vec<usize>,
    pub outputs: usize,
}

/// One dense block: reads `in_len` columns of the stage input from `in_start`, writes
/// `out_len` columns of the stage output from `out_start`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Block {
    pub in_start: usize,
    pub in_len: usize,
    pub out_start: usize,
    pub out_len: usize,
    /// Offset of W ([in_len × out_len], row per input) in the flat parameters.
    pub w_off: usize,
    /// Offset of the bias (out_len).
    pub b_off: usize,
}

/// A stage: one or more dense blocks over the same input, then tanh or linear.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Stage {
    pub n_in: usize,
    pub n_out: usize,
    pub blocks: Vec<Block>,
    pub tanh: bool,
}

/// The network: stages and the flat parameter vector.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Mlp {
    pub spec: MlpSpec,
    pub stages: Vec<Stage>,
    pub params: Vec<f32>,
}

/// Activations of the last batched forward pass (kept for backward) and scratch.
#[derive(Debug, Clone, Default)]
pub struct Workspace {
    /// acts[0] = input, acts[s + 1] = output of stage s.
    acts: Vec<Vec<f32>>,
    batch: usize,
    delta: Vec<f32>,
    delta_prev: Vec<f32>,
}

impl Workspace {
    /// Output of the last forward pass (batch × outputs).
    pub fn output(&self) -> &[f32] {
        self.acts.last().map(|v| v.as_slice()).unwrap_or(&[])
    }
}

impl Mlp {
    /// A network of shape `spec` with Xavier-uniform weights and zero biases.
    pub fn new<R: Rng>(spec: &MlpSpec, rng: &mut R) -> Result<Mlp, MlpError> {
        if spec.branches.is_empty() || spec.outputs == 0 {
            return Err(MlpError::Spec(
                "expected at least one input branch and one output".into(),
            ));
        }
        if spec.branches.iter().any(|&(i, o)| i == 0 || o == 0) || spec.hidden.contains(&0) {
            return Err(MlpError::Spec(format!(
                "every layer needs at least one unit: {spec:?}"
            )));
        }
        let mut stages = Vec::new();
        let mut off = 0usize;
        let block = |in_start, in_len, out_start, out_len, off: &mut usize| {
            let b = Block {
                in_start,
                in_len,
                out_start,
                out_len,
                w_off: *off,
                b_off: *off + in_len * out_len,
            };
            *off += in_len * out_len + out_len;
            b
        };
        let n_in: usize = spec.branches.iter().map(|b| b.0).sum();
        let n_first: usize = spec.branches.iter().map(|b| b.1).sum();
        let mut blocks = Vec::new();
        let (mut is, mut os) = (0, 0);
        for &(i, o) in &spec.branches {
            blocks.push(block(is, i, os, o, &mut off));
            is += i;
            os += o;
        }
        stages.push(Stage {
            n_in,
            n_out: n_first,
            blocks,
            tanh: true,
        });
        let mut prev = n_first;
        let widths: Vec<(usize, bool)> = spec
            .hidden
            .iter()
            .map(|&h| (h, true))
            .chain(std::iter::once((spec.outputs, false)))
            .collect();
        for (w, tanh) in widths {
            stages.push(Stage {
                n_in: prev,
                n_out: w,
                blocks: vec![block(0, prev, 0, w, &mut off)],
                tanh,
            });
            prev = w;
        }
        let mut params = vec![0.0f32; off];
        for st in &stages {
            for b in &st.blocks {
                let limit = (6.0 / (b.in_len + b.out_len) as f64).sqrt() as f32;
                for w in &mut params[b.w_off..b.b_off] {
                    *w = rng.random_range(-limit..limit);
                }
            }
        }
        Ok(Mlp {
            spec: spec.clone(),
            stages,
            params,
        })
    }

    pub fn n_inputs(&self) -> usize {
        self.stages.first().map_or(0, |s| s.n_in)
    }

    pub fn n_outputs(&self) -> usize {
        self.stages.last().map_or(0, |s| s.n_out)
    }

    pub fn n_params(&self) -> usize {
        self.params.len()
    }

    /// Multiply-adds per sample of the forward pass.
    pub fn macs_per_sample(&self) -> usize {
        self.stages
            .iter()
            .flat_map(|s| &s.blocks)
            .map(|b| b.in_len * b.out_len)
            .sum()
    }

    /// Multiply-adds per sample of the input-gradient products past the first stage.
    pub fn backward_input_macs_per_sample(&self) -> usize {
        self.stages
            .iter()
            .skip(1)
            .flat_map(|s| &s.blocks)
            .map(|b| b.in_len * b.out_len)
            .sum()
    }

    /// Batched forward pass of `batch` rows of `x` (row-major, n_inputs each); returns the
    /// outputs (batch × n_outputs), kept in `ws` for [`Mlp::backward`].
    pub fn forward<'w>(
        &self,
        x: &[f32],
        batch: usize,
        ws: &'w mut Workspace,
    ) -> Result<&'w [f32], MlpError> {
        check("network input", batch * self.n_inputs(), x.len())?;
        ws.acts.resize_with(self.stages.len() + 1, Vec::new);
        ws.batch = batch;
        ws.acts[0].clear();
        ws.acts[0].extend_from_slice(x);
        for (s, st) in self.stages.iter().enumerate() {
            let (done, rest) = ws.acts.split_at_mut(s + 1);
            let input = &done[s];
            let out = &mut rest[0];
            out.resize(batch * st.n_out, 0.0);
            for blk in &st.blocks {
                let bias = &self.params[blk.b_off..blk.b_off + blk.out_len];
                for r in 0..batch {
                    let o = r * st.n_out + blk.out_start;
                    out[o..o + blk.out_len].copy_from_slice(bias);
                }
                gemm(
                    batch,
                    blk.out_len,
                    blk.in_len,
                    &input[blk.in_start..],
                    st.n_in,
                    1,
                    &self.params[blk.w_off..blk.b_off],
                    blk.out_len,
                    &mut out[blk.out_start..],
                    st.n_out,
                );
            }
            if st.tanh {
                tanh_in_place(out);
            }
        }
        Ok(ws.output())
    }

    /// Single-sample forward (convenience for control loops).
    pub fn predict(&self, x: &[f32], ws: &mut Workspace) -> Result<Vec<f32>, MlpError> {
        Ok(self.forward(x, 1, ws)?.to_vec())
    }

    /// Backward pass of the last forward in `ws` for output gradient `d_out` (batch ×
    /// n_outputs): gradients are written (not accumulated) into `grads`; with `d_in`, the
    /// gradient with respect to the input is written there too.
    pub fn backward(
        &self,
        ws: &mut Workspace,
        d_out: &[f32],
        grads: &mut Vec<f32>,
        d_in: Option<&mut [f32]>,
    ) -> Result<(), MlpError> {
        let batch = ws.batch;
        check("output gradient", batch * self.n_outputs(), d_out.len())?;
        if let Some(d) = d_in.as_deref() {
            check("input gradient", batch * self.n_inputs(), d.len())?;
        }
        if ws.acts.len() != self.stages.len() + 1 {
            return Err(MlpError::Spec("backward without a forward pass".into()));
        }
        grads.clear();
        grads.resize(self.params.len(), 0.0);
        ws.delta.clear();
        ws.delta.extend_from_slice(d_out);
        for (s, st) in self.stages.iter().enumerate().rev() {
            if st.tanh {
                for (d, y) in ws.delta.iter_mut().zip(&ws.acts[s + 1]) {
                    *d *= 1.0 - y * y;
                }
            }
            let input = &ws.acts[s];
            for blk in &st.blocks {
                let (gw, gb) =
                    grads[blk.w_off..blk.b_off + blk.out_len].split_at_mut(blk.b_off - blk.w_off);
                // dW = Xᵀ dZ
                gemm(
                    blk.in_len,
                    blk.out_len,
                    batch,
                    &input[blk.in_start..],
                    1,
                    st.n_in,
                    &ws.delta[blk.out_start..],
                    st.n_out,
                    gw,
                    blk.out_len,
                );
                for r in 0..batch {
                    let o = r * st.n_out + blk.out_start;
                    for (g, d) in gb.iter_mut().zip(&ws.delta[o..o + blk.out_len]) {
                        *g += d;
                    }
                }
            }
            let want_input = s > 0 || d_in.is_some();
            if !want_input {
                break;
            }
            ws.delta_prev.clear();
            ws.delta_prev.resize(batch * st.n_in, 0.0);
            for blk in &st.blocks {
                // dX = dZ Wᵀ: dot products of dZ rows with W rows.
                gemm_nt(
                    batch,
                    blk.in_len,
                    blk.out_len,
                    &ws.delta[blk.out_start..],
                    st.n_out,
                    &self.params[blk.w_off..blk.b_off],
                    blk.out_len,
                    &mut ws.delta_prev[blk.in_start..],
                    st.n_in,
                );
            }
            std::mem::swap(&mut ws.delta, &mut ws.delta_prev);
        }
        if let Some(d) = d_in {
            d.copy_from_slice(&ws.delta);
        }
        Ok(())
    }

    /// Mean-squared error (1/(B·n_out)) Σ (y − t)² of the last forward pass against `target`,
    /// and its gradient with respect to the outputs written into `d_out`.
    pub fn mse_grad(ws: &Workspace, target: &[f32], d_out: &mut Vec<f32>) -> Result<f64, MlpError> {
        let y = ws.output();
        check("MSE target", y.len(), target.len())?;
        let scale = 2.0 / y.len().max(1) as f32;
        d_out.clear();
        let mut loss = 0.0f64;
        for (a, t) in y.iter().zip(target) {
            let e = a - t;
            loss += (e as f64) * (e as f64);
            d_out.push(scale * e);
        }
        Ok(loss / y.len().max(1) as f64)
    }

    /// Serialises the network (postcard).
    pub fn to_bytes(&self) -> Vec<u8> {
        postcard::to_allocvec(self).unwrap_or_default()
    }

    /// Reads a network written by [`Mlp::to_bytes`]; `file` names the source in errors.
    pub fn from_bytes(bytes: &[u8], file: &str) -> Result<Mlp, MlpError> {
        let m: Mlp = postcard::from_bytes(bytes).map_err(|e| MlpError::Decode {
            file: file.into(),
            message: e.to_string(),
        })?;
        m.validate().map_err(|message| MlpError::Decode {
            file: file.into(),
            message,
        })?;
        Ok(m)
    }

    /// Checks that every block lies inside its stage and the parameter vector.
    pub fn validate(&self) -> Result<(), String> {
        let mut prev_out = None;
        for (s, st) in self.stages.iter().enumerate() {
            if let Some(p) = prev_out
                && p != st.n_in
            {
                return Err(format!(
                    "stages[{s}]: input {} ≠ previous output {p}",
                    st.n_in
                ));
            }
            for (k, b) in st.blocks.iter().enumerate() {
                let ok = b.in_start + b.in_len <= st.n_in
                    && b.out_start + b.out_len <= st.n_out
                    && b.b_off == b.w_off + b.in_len * b.out_len
                    && b.b_off + b.out_len <= self.params.len();
                if !ok {
                    return Err(format!("stages[{s}].blocks[{k}]: out of range"));
                }
            }
            prev_out = Some(st.n_out);
        }
        if self.stages.is_empty() {
            return Err("no stages".into());
        }
        Ok(())
    }
}

fn check(what: &'static str, expected: usize, got: usize) -> Result<(), MlpError> {
    if expected != got {
        return Err(MlpError::Shape {
            what,
            expected,
            got,
        });
    }
    Ok(())
}

/// Adam optimiser state (Kingma & Ba) over a flat parameter vector.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Adam {
    pub lr: f32,
    pub beta1: f32,
    pub beta2: f32,
    pub eps: f32,
    pub t: u64,
    pub m: Vec<f32>,
    pub v: Vec<f32>,
}

impl Adam {
    pub fn new(n: usize, lr: f32) -> Adam {
        Adam {
            lr,
            beta1: 0.9,
            beta2: 0.999,
            eps: 1e-8,
            t: 0,
            m: vec![0.0; n],
            v: vec![0.0; n],
        }
    }

    /// One descent step on `params` with gradient `grads`.
    pub fn step(&mut self, params: &mut [f32], grads: &[f32]) -> Result<(), MlpError> {
        check("Adam parameters", self.m.len(), params.len())?;
        check("Adam gradient", self.m.len(), grads.len())?;
        self.t += 1;
        let (b1, b2) = (self.beta1, self.beta2);
        let c1 = 1.0 - b1.powi(self.t.min(i32::MAX as u64) as i32);
        let c2 = 1.0 - b2.powi(self.t.min(i32::MAX as u64) as i32);
        let k = AdamStep {
            b1,
            b2,
            step: self.lr * c2.sqrt() / c1,
            eps: self.eps * c2.sqrt(),
        };
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
        {
            // SAFETY: the features the function is compiled for were detected above.
            unsafe { adam_avx2(&k, params, grads, &mut self.m, &mut self.v) };
            return Ok(());
        }
        adam_generic(&k, params, grads, &mut self.m, &mut self.v);
        Ok(())
    }
}

struct AdamStep {
    b1: f32,
    b2: f32,
    step: f32,
    eps: f32,
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn adam_avx2(k: &AdamStep, p: &mut [f32], g: &[f32], m: &mut [f32], v: &mut [f32]) {
    adam_generic(k, p, g, m, v);
}

#[inline(always)]
fn adam_generic(k: &AdamStep, p: &mut [f32], g: &[f32], m: &mut [f32], v: &mut [f32]) {
    for (((p, g), m), v) in p.iter_mut().zip(g).zip(m.iter_mut()).zip(v.iter_mut()) {
        *m = k.b1 * *m + (1.0 - k.b1) * g;
        *v = k.b2 * *v + (1.0 - k.b2) * g * g;
        *p -= k.step * *m / (v.sqrt() + k.eps);
    }
}

/// tanh by a clamped odd rational approximation (Eigen's float kernel, ≈1e-7 absolute),
/// written so that the loop vectorizes.
pub fn tanh_in_place(x: &mut [f32]) {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma") {
        // SAFETY: the features the function is compiled for were detected above.
        unsafe { tanh_avx2(x) };
        return;
    }
    tanh_generic(x);
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn tanh_avx2(x: &mut [f32]) {
    tanh_generic(x);
}

#[inline(always)]
fn tanh_generic(x: &mut [f32]) {
    for v in x.iter_mut() {
        *v = tanh_approx(*v);
    }
}

#[inline(always)]
fn tanh_approx(x: f32) -> f32 {
    const CLAMP: f32 = 7.905_311;
    let x = x.clamp(-CLAMP, CLAMP);
    let x2 = x * x;
    let mut p = -2.760_768_5e-16f32;
    p = p * x2 + 2.000_188e-13;
    p = p * x2 - 8.604_672e-11;
    p = p * x2 + 5.122_297e-8;
    p = p * x2 + 1.485_722_4e-5;
    p = p * x2 + 6.372_619_3e-4;
    p = p * x2 + 4.893_524_6e-3;
    p *= x;
    let mut q = 1.198_258_4e-6f32;
    q = q * x2 + 1.185_347_1e-4;
    q = q * x2 + 2.268_434_6e-3;
    q = q * x2 + 4.893_525e-3;
    p / q
}

/// C[i, j] += Σ_p A[i·a_sm + p·a_sk] · B[p·b_s + j] for i < m, j < n, p < k.
#[allow(clippy::too_many_arguments)]
pub fn gemm(
    m: usize,
    n: usize,
    k: usize,
    a: &[f32],
    a_sm: usize,
    a_sk: usize,
    b: &[f32],
    b_s: usize,
    c: &mut [f32],
    c_s: usize,
) {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma") {
        // SAFETY: the features the function is compiled for were detected above.
        unsafe { gemm_avx2(m, n, k, a, a_sm, a_sk, b, b_s, c, c_s) };
        return;
    }
    gemm_impl::<false>(m, n, k, a, a_sm, a_sk, b, b_s, c, c_s);
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
#[allow(clippy::too_many_arguments)]
unsafe fn gemm_avx2(
    m: usize,
    n: usize,
    k: usize,
    a: &[f32],
    a_sm: usize,
    a_sk: usize,
    b: &[f32],
    b_s: usize,
    c: &mut [f32],
    c_s: usize,
) {
    gemm_impl::<true>(m, n, k, a, a_sm, a_sk, b, b_s, c, c_s);
}

#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn gemm_impl<const FMA: bool>(
    m: usize,
    n: usize,
    k: usize,
    a: &[f32],
    a_sm: usize,
    a_sk: usize,
    b: &[f32],
    b_s: usize,
    c: &mut [f32],
    c_s: usize,
) {
    let mut i = 0;
    while i + 4 <= m {
        cols::<4, FMA>(i, n, k, a, a_sm, a_sk, b, b_s, c, c_s);
        i += 4;
    }
    while i < m {
        cols::<1, FMA>(i, n, k, a, a_sm, a_sk, b, b_s, c, c_s);
        i += 1;
    }
}

#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn cols<const MR: usize, const FMA: bool>(
    i0: usize,
    n: usize,
    k: usize,
    a: &[f32],
    a_sm: usize,
    a_sk: usize,
    b: &[f32],
    b_s: usize,
    c: &mut [f32],
    c_s: usize,
) {
    let mut j = 0;
    while j + 16 <= n {
        micro::<MR, 16, FMA>(i0, j, k, a, a_sm, a_sk, b, b_s, c, c_s);
        j += 16;
    }
    while j + 8 <= n {
        micro::<MR, 8, FMA>(i0, j, k, a, a_sm, a_sk, b, b_s, c, c_s);
        j += 8;
    }
    while j < n {
        micro::<MR, 1, FMA>(i0, j, k, a, a_sm, a_sk, b, b_s, c, c_s);
        j += 1;
    }
}

/// An MR × NR tile of C accumulated in registers over the whole k loop.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn micro<const MR: usize, const NR: usize, const FMA: bool>(
    i0: usize,
    j0: usize,
    k: usize,
    a: &[f32],
    a_sm: usize,
    a_sk: usize,
    b: &[f32],
    b_s: usize,
    c: &mut [f32],
    c_s: usize,
) {
    let mut acc = [[0.0f32; NR]; MR];
    for p in 0..k {
        let off = p * b_s + j0;
        let brow: &[f32; NR] = match b[off..off + NR].try_into() {
            Ok(r) => r,
            Err(_) => return,
        };
        for (r, accr) in acc.iter_mut().enumerate() {
            let av = a[(i0 + r) * a_sm + p * a_sk];
            for q in 0..NR {
                accr[q] = if FMA {
                    av.mul_add(brow[q], accr[q])
                } else {
                    av * brow[q] + accr[q]
                };
            }
        }
    }
    for (r, accr) in acc.iter().enumerate() {
        let off = (i0 + r) * c_s + j0;
        let crow: &mut [f32; NR] = match (&mut c[off..off + NR]).try_into() {
            Ok(r) => r,
            Err(_) => return,
        };
        for q in 0..NR {
            crow[q] += accr[q];
        }
    }
}

/// C[i, j] += Σ_p A[i·a_s + p] · B[j·b_s + p] (A·Bᵀ with both operands contiguous in p).
#[allow(clippy::too_many_arguments)]
pub fn gemm_nt(
    m: usize,
    n: usize,
    k: usize,
    a: &[f32],
    a_s: usize,
    b: &[f32],
    b_s: usize,
    c: &mut [f32],
    c_s: usize,
) {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma") {
        // SAFETY: the features the function is compiled for were detected above.
        unsafe { gemm_nt_avx2(m, n, k, a, a_s, b, b_s, c, c_s) };
        return;
    }
    gemm_nt_impl::<false>(m, n, k, a, a_s, b, b_s, c, c_s);
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
#[allow(clippy::too_many_arguments)]
unsafe fn gemm_nt_avx2(
    m: usize,
    n: usize,
    k: usize,
    a: &[f32],
    a_s: usize,
    b: &[f32],
    b_s: usize,
    c: &mut [f32],
    c_s: usize,
) {
    gemm_nt_impl::<true>(m, n, k, a, a_s, b, b_s, c, c_s);
}

#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn gemm_nt_impl<const FMA: bool>(
    m: usize,
    n: usize,
    k: usize,
    a: &[f32],
    a_s: usize,
    b: &[f32],
    b_s: usize,
    c: &mut [f32],
    c_s: usize,
) {
    let mut i = 0;
    while i + 4 <= m {
        nt_cols::<4, FMA>(i, n, k, a, a_s, b, b_s, c, c_s);
        i += 4;
    }
    while i < m {
        nt_cols::<1, FMA>(i, n, k, a, a_s, b, b_s, c, c_s);
        i += 1;
    }
}

#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn nt_cols<const MR: usize, const FMA: bool>(
    i0: usize,
    n: usize,
    k: usize,
    a: &[f32],
    a_s: usize,
    b: &[f32],
    b_s: usize,
    c: &mut [f32],
    c_s: usize,
) {
    let mut j = 0;
    while j + 2 <= n {
        micro_nt::<MR, 2, FMA>(i0, j, k, a, a_s, b, b_s, c, c_s);
        j += 2;
    }
    while j < n {
        micro_nt::<MR, 1, FMA>(i0, j, k, a, a_s, b, b_s, c, c_s);
        j += 1;
    }
}

/// An MR × NR tile of dot products, 8 lanes per accumulator.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn micro_nt<const MR: usize, const NR: usize, const FMA: bool>(
    i0: usize,
    j0: usize,
    k: usize,
    a: &[f32],
    a_s: usize,
    b: &[f32],
    b_s: usize,
    c: &mut [f32],
    c_s: usize,
) {
    let mut acc = [[[0.0f32; 8]; NR]; MR];
    let kc = k / 8 * 8;
    let mut p = 0;
    while p < kc {
        let mut bv = [[0.0f32; 8]; NR];
        for (q, v) in bv.iter_mut().enumerate() {
            let off = (j0 + q) * b_s + p;
            v.copy_from_slice(&b[off..off + 8]);
        }
        for (r, accr) in acc.iter_mut().enumerate() {
            let off = (i0 + r) * a_s + p;
            let av: &[f32; 8] = match a[off..off + 8].try_into() {
                Ok(v) => v,
                Err(_) => return,
            };
            for (accq, bq) in accr.iter_mut().zip(&bv) {
                for l in 0..8 {
                    accq[l] = if FMA {
                        av[l].mul_add(bq[l], accq[l])
                    } else {
                        av[l] * bq[l] + accq[l]
                    };
                }
            }
        }
        p += 8;
    }
    for (r, accr) in acc.iter().enumerate() {
        for (q, accq) in accr.iter().enumerate() {
            let mut sum = ((accq[0] + accq[4]) + (accq[1] + accq[5]))
                + ((accq[2] + accq[6]) + (accq[3] + accq[7]));
            for t in kc..k {
                sum += a[(i0 + r) * a_s + t] * b[(j0 + q) * b_s + t];
            }
            c[(i0 + r) * c_s + j0 + q] += sum;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    fn two_branch() -> Mlp {
        let spec = MlpSpec {
            branches: vec![(5, 6), (3, 4)],
            hidden: vec![7],
            outputs: 3,
        };
        Mlp::new(&spec, &mut ChaCha8Rng::seed_from_u64(3)).unwrap()
    }

    #[test]
    fn gemm_matches_naive_product_on_all_tile_shapes() {
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        for &(m, n, k) in &[(1, 1, 1), (5, 17, 3), (4, 34, 64), (9, 25, 2), (33, 64, 60)] {
            let a: Vec<f32> = (0..m * k).map(|_| rng.random_range(-1.0..1.0)).collect();
            let b: Vec<f32> = (0..k * n).map(|_| rng.random_range(-1.0..1.0)).collect();
            let mut c = vec![0.5f32; m * n];
            gemm(m, n, k, &a, k, 1, &b, n, &mut c, n);
            for i in 0..m {
                for j in 0..n {
                    let want: f32 = 0.5 + (0..k).map(|p| a[i * k + p] * b[p * n + j]).sum::<f32>();
                    assert!((c[i * n + j] - want).abs() < 1e-4, "{m}x{n}x{k} at {i},{j}");
                }
            }
        }
    }

    #[test]
    fn gemm_nt_matches_naive_product() {
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        for &(m, n, k) in &[(1, 1, 1), (5, 3, 17), (4, 64, 34), (9, 7, 64), (32, 60, 64)] {
            let a: Vec<f32> = (0..m * k).map(|_| rng.random_range(-1.0..1.0)).collect();
            let b: Vec<f32> = (0..n * k).map(|_| rng.random_range(-1.0..1.0)).collect();
            let mut c = vec![0.25f32; m * n];
            gemm_nt(m, n, k, &a, k, &b, k, &mut c, n);
            for i in 0..m {
                for j in 0..n {
                    let want: f32 = 0.25 + (0..k).map(|p| a[i * k + p] * b[j * k + p]).sum::<f32>();
                    assert!((c[i * n + j] - want).abs() < 1e-4, "{m}x{n}x{k} at {i},{j}");
                }
            }
        }
    }

    #[test]
    fn tanh_approximation_is_accurate() {
        let mut xs: Vec<f32> = (-2000..=2000).map(|i| i as f32 * 0.005).collect();
        xs.push(50.0);
        xs.push(-50.0);
        let mut y = xs.clone();
        tanh_in_place(&mut y);
        for (x, t) in xs.iter().zip(&y) {
            assert!((x.tanh() - t).abs() < 2e-6, "tanh({x}) = {t}");
        }
    }

    #[test]
    fn xavier_bounds_and_parameter_count() {
        let n = two_branch();
        // (5·6+6) + (3·4+4) + (10·7+7) + (7·3+3)
        assert_eq!(n.n_params(), 36 + 16 + 77 + 24);
        let b = &n.stages[1].blocks[0];
        let lim = (6.0f32 / 17.0).sqrt();
        assert!(n.params[b.w_off..b.b_off].iter().all(|w| w.abs() <= lim));
        assert!(n.params[b.b_off..b.b_off + 7].iter().all(|&w| w == 0.0));
        // Branches are independent: the task inputs do not reach the first 6 units.
        let mut ws = Workspace::default();
        let x1 = [0.1, 0.2, 0.3, 0.4, 0.5, 0.0, 0.0, 0.0f32];
        let x2 = [0.1, 0.2, 0.3, 0.4, 0.5, 0.9, -0.7, 0.2f32];
        n.forward(&x1, 1, &mut ws).unwrap();
        let h1 = ws.acts[1].clone();
        n.forward(&x2, 1, &mut ws).unwrap();
        assert_eq!(&h1[..6], &ws.acts[1][..6]);
        assert_ne!(&h1[6..], &ws.acts[1][6..]);
    }

    /// Loss in f64 of the network with parameters `p` (forward in f32).
    fn loss(n: &Mlp, p: &[f32], x: &[f32], t: &[f32], batch: usize) -> f64 {
        let mut m = n.clone();
        m.params.copy_from_slice(p);
        let mut ws = Workspace::default();
        m.forward(x, batch, &mut ws).unwrap();
        let mut d = Vec::new();
        Mlp::mse_grad(&ws, t, &mut d).unwrap()
    }

    #[test]
    fn gradients_match_finite_differences() {
        let n = two_branch();
        let batch = 6;
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        let x: Vec<f32> = (0..batch * 8)
            .map(|_| rng.random_range(-1.0..1.0))
            .collect();
        let t: Vec<f32> = (0..batch * 3)
            .map(|_| rng.random_range(-1.0..1.0))
            .collect();
        let mut ws = Workspace::default();
        n.forward(&x, batch, &mut ws).unwrap();
        let mut d = Vec::new();
        Mlp::mse_grad(&ws, &t, &mut d).unwrap();
        let mut g = Vec::new();
        let mut dx = vec![0.0f32; x.len()];
        n.backward(&mut ws, &d, &mut g, Some(&mut dx)).unwrap();
        let h = 1e-2f32;
        let mut worst = 0.0f64;
        for i in 0..n.n_params() {
            let mut p = n.params.clone();
            p[i] += h;
            let lp = loss(&n, &p, &x, &t, batch);
            p[i] -= 2.0 * h;
            let lm = loss(&n, &p, &x, &t, batch);
            let fd = (lp - lm) / (2.0 * h as f64);
            let err = (fd - g[i] as f64).abs() / (fd.abs() + g[i].abs() as f64 + 1e-3);
            worst = worst.max(err);
        }
        assert!(
            worst < 2e-2,
            "worst relative parameter-gradient error {worst}"
        );
        for i in 0..x.len() {
            let mut xp = x.clone();
            xp[i] += h;
            let lp = loss(&n, &n.params, &xp, &t, batch);
            xp[i] -= 2.0 * h;
            let lm = loss(&n, &n.params, &xp, &t, batch);
            let fd = (lp - lm) / (2.0 * h as f64);
            let err = (fd - dx[i] as f64).abs() / (fd.abs() + dx[i].abs() as f64 + 1e-3);
            assert!(err < 2e-2, "input {i}: fd {fd} vs {}", dx[i]);
        }
    }

    #[test]
    fn adam_fits_a_smooth_function_and_round_trips() {
        let spec = MlpSpec {
            branches: vec![(2, 16)],
            hidden: vec![16],
            outputs: 1,
        };
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let mut n = Mlp::new(&spec, &mut rng).unwrap();
        let mut adam = Adam::new(n.n_params(), 1e-2);
        let x: Vec<f32> = (0..64 * 2).map(|_| rng.random_range(-1.0..1.0)).collect();
        let t: Vec<f32> = x.chunks(2).map(|p| (p[0] * 2.0).sin() * p[1]).collect();
        let (mut ws, mut d, mut g) = (Workspace::default(), Vec::new(), Vec::new());
        let mut first = 0.0;
        let mut last = 0.0;
        for it in 0..500 {
            n.forward(&x, 64, &mut ws).unwrap();
            last = Mlp::mse_grad(&ws, &t, &mut d).unwrap();
            if it == 0 {
                first = last;
            }
            n.backward(&mut ws, &d, &mut g, None).unwrap();
            adam.step(&mut n.params, &g).unwrap();
        }
        assert!(last < 0.05 * first, "loss {first} → {last}");
        let back = Mlp::from_bytes(&n.to_bytes(), "memory").unwrap();
        assert_eq!(back, n);
        assert!(Mlp::from_bytes(&n.to_bytes()[..10], "cut").is_err());
    }
}
