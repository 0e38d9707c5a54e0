//! A small multilayer perceptron in f32 (thesis Fig. 5.12): a first stage of separate dense
//! tanh layers, one per input branch (dynamic state, task/environment state, …), whose outputs
//! are concatenated, then fully connected tanh layers and a linear output. Xavier
//! initialisation, mean-squared error, Adam, batched forward/backward.
//!
//! All weights live in one flat vector (so Adam, target-network copies and serialisation are
//! single passes). A dense block stores W as [inputs × outputs] rows, so forward (Y = X·W),
//! the weight gradient (dW = Xᵀ·dZ) and the input gradient (dX = dZ·Wᵀ, with a transposed
//! scratch copy of W) are all one register-blocked kernel C = A·B with B contiguous along
//! the output, with the bias + tanh and the tanh derivative fused into its stores (see
//! [`kernels`]: scalar, AVX2+FMA and AVX-512 instances, the widest chosen at run time).
//! After the first call with a given batch size, a step allocates nothing.

pub mod kernels;

pub use kernels::Isa;
use kernels::{AdamStep, Epilogue, Shape};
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

/// Activations of the last batched forward pass (kept for backward), preallocated scratch,
/// and the instruction set the kernels run on.
#[derive(Debug, Clone, Default)]
pub struct Workspace {
    /// acts[0] = input, acts[s + 1] = output of stage s.
    acts: Vec<Vec<f32>>,
    batch: usize,
    delta: Vec<f32>,
    delta_prev: Vec<f32>,
    /// Transposed weights of the block being backpropagated.
    wt: Vec<f32>,
    isa: Isa,
}

impl Workspace {
    /// A workspace whose kernels run on `isa` (the default is [`Isa::best`]).
    pub fn with_isa(isa: Isa) -> Workspace {
        Workspace {
            isa,
            ..Workspace::default()
        }
    }

    pub fn isa(&self) -> Isa {
        self.isa
    }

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
        let isa = ws.isa;
        ws.acts.resize_with(self.stages.len() + 1, Vec::new);
        ws.batch = batch;
        ws.acts[0].clear();
        ws.acts[0].extend_from_slice(x);
        for (s, st) in self.stages.iter().enumerate() {
            let (done, rest) = ws.acts.split_at_mut(s + 1);
            let (Some(input), Some(out)) = (done.last(), rest.first_mut()) else {
                return Err(MlpError::Spec("workspace activations missing".into()));
            };
            out.resize(batch * st.n_out, 0.0);
            for blk in &st.blocks {
                let shape = Shape {
                    m: batch,
                    n: blk.out_len,
                    k: blk.in_len,
                    a_rs: st.n_in,
                    a_cs: 1,
                    b_rs: blk.out_len,
                    c_rs: st.n_out,
                };
                let epi = Epilogue::Bias {
                    bias: self.param_slice(blk.b_off, blk.out_len)?,
                    tanh: st.tanh,
                };
                kernels::gemm(
                    isa,
                    &shape,
                    from(input, blk.in_start),
                    self.weights(blk)?,
                    from_mut(out, blk.out_start),
                    epi,
                )?;
            }
        }
        Ok(ws.output())
    }

    /// Single-sample forward (convenience for control loops).
    pub fn predict(&self, x: &[f32], ws: &mut Workspace) -> Result<Vec<f32>, MlpError> {
        Ok(self.forward(x, 1, ws)?.to_vec())
    }

    fn param_slice(&self, off: usize, len: usize) -> Result<&[f32], MlpError> {
        self.params
            .get(off..off + len)
            .ok_or(MlpError::Spec(format!(
                "parameters {off}..{} outside the {} parameters",
                off + len,
                self.params.len()
            )))
    }

    fn weights(&self, b: &Block) -> Result<&[f32], MlpError> {
        self.param_slice(b.w_off, b.in_len * b.out_len)
    }

    /// Whether the blocks' weights and biases cover the parameter vector exactly, in order
    /// (so that backward overwrites every gradient entry).
    fn blocks_tile_params(&self) -> bool {
        let mut off = 0;
        for b in self.stages.iter().flat_map(|s| &s.blocks) {
            if b.w_off != off || b.b_off != off + b.in_len * b.out_len {
                return false;
            }
            off = b.b_off + b.out_len;
        }
        off == self.params.len()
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
        if grads.len() != self.params.len() || !self.blocks_tile_params() {
            grads.clear();
            grads.resize(self.params.len(), 0.0);
        }
        let isa = ws.isa;
        let mut delta = std::mem::take(&mut ws.delta);
        let mut prev = std::mem::take(&mut ws.delta_prev);
        let mut wt = std::mem::take(&mut ws.wt);
        // The top stage's dZ: d_out itself for a linear output.
        let top_tanh = self.stages.last().is_some_and(|s| s.tanh);
        if top_tanh {
            delta.clear();
            delta.extend(
                d_out
                    .iter()
                    .zip(ws.output())
                    .map(|(d, y)| d * (1.0 - y * y)),
            );
        }
        let mut dz_is_d_out = !top_tanh;
        for (s, st) in self.stages.iter().enumerate().rev() {
            let dz: &[f32] = if dz_is_d_out { d_out } else { &delta };
            let input = ws.acts[s].as_slice();
            for blk in &st.blocks {
                let Some((gw, gb)) = grads
                    .get_mut(blk.w_off..blk.b_off + blk.out_len)
                    .map(|g| g.split_at_mut(blk.in_len * blk.out_len))
                else {
                    return Err(MlpError::Spec("block outside the parameters".into()));
                };
                // dW = Xᵀ dZ
                let shape = Shape {
                    m: blk.in_len,
                    n: blk.out_len,
                    k: batch,
                    a_rs: 1,
                    a_cs: st.n_in,
                    b_rs: st.n_out,
                    c_rs: blk.out_len,
                };
                let dzb = from(dz, blk.out_start);
                kernels::gemm(
                    isa,
                    &shape,
                    from(input, blk.in_start),
                    dzb,
                    gw,
                    Epilogue::Store,
                )?;
                kernels::col_sums(isa, dzb, batch, st.n_out, gb)?;
            }
            if s == 0 && d_in.is_none() {
                break;
            }
            // dX = dZ Wᵀ, times tanh' of the stage below (fused when one block covers all).
            let below_tanh = s > 0 && self.stages[s - 1].tanh;
            let fused = match st.blocks.as_slice() {
                [b] => b.in_start == 0 && b.in_len == st.n_in && b.out_start == 0,
                _ => false,
            };
            prev.resize(batch * st.n_in, 0.0);
            if !fused {
                prev.fill(0.0);
            }
            for blk in &st.blocks {
                kernels::transpose(isa, self.weights(blk)?, blk.in_len, blk.out_len, &mut wt);
                let shape = Shape {
                    m: batch,
                    n: blk.in_len,
                    k: blk.out_len,
                    a_rs: st.n_out,
                    a_cs: 1,
                    b_rs: blk.in_len,
                    c_rs: st.n_in,
                };
                let epi = match (fused, below_tanh) {
                    (true, true) => Epilogue::TanhDeriv {
                        y: input,
                        y_rs: st.n_in,
                    },
                    (true, false) => Epilogue::Store,
                    (false, _) => Epilogue::Add,
                };
                kernels::gemm(
                    isa,
                    &shape,
                    from(dz, blk.out_start),
                    &wt,
                    from_mut(&mut prev, blk.in_start),
                    epi,
                )?;
            }
            if !fused && below_tanh {
                for (d, y) in prev.iter_mut().zip(input) {
                    *d *= 1.0 - y * y;
                }
            }
            std::mem::swap(&mut delta, &mut prev);
            dz_is_d_out = false;
        }
        let result = match d_in {
            Some(d) => {
                check("input gradient", d.len(), delta.len())?;
                d.copy_from_slice(&delta);
                Ok(())
            }
            None => Ok(()),
        };
        ws.delta = delta;
        ws.delta_prev = prev;
        ws.wt = wt;
        result
    }

    /// Mean-squared error (1/(B·n_out)) Σ (y − t)² of the last forward pass against `target`,
    /// and its gradient with respect to the outputs written into `d_out`.
    pub fn mse_grad(ws: &Workspace, target: &[f32], d_out: &mut Vec<f32>) -> Result<f64, MlpError> {
        let y = ws.output();
        check("MSE target", y.len(), target.len())?;
        d_out.resize(y.len(), 0.0);
        Ok(kernels::mse(y, target, d_out))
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
                let end = |start: usize, len: usize| start.checked_add(len);
                let ok = end(b.in_start, b.in_len).is_some_and(|e| e <= st.n_in)
                    && end(b.out_start, b.out_len).is_some_and(|e| e <= st.n_out)
                    && b.in_len
                        .checked_mul(b.out_len)
                        .and_then(|w| b.w_off.checked_add(w))
                        == Some(b.b_off)
                    && end(b.b_off, b.out_len).is_some_and(|e| e <= self.params.len());
                if !ok {
                    return Err(format!("stages[{s}].blocks[{k}]: out of range"));
                }
            }
            // The blocks' inputs and outputs each tile the stage (branches side by side).
            let tiles = |mut ranges: Vec<(usize, usize)>, n: usize| {
                ranges.sort_unstable();
                let mut at = 0;
                for (start, len) in ranges {
                    if start != at || len == 0 {
                        return false;
                    }
                    at += len;
                }
                at == n
            };
            let ins = st.blocks.iter().map(|b| (b.in_start, b.in_len)).collect();
            let outs = st.blocks.iter().map(|b| (b.out_start, b.out_len)).collect();
            if !tiles(ins, st.n_in) || !tiles(outs, st.n_out) {
                return Err(format!(
                    "stages[{s}]: blocks do not cover its {} inputs and {} outputs exactly",
                    st.n_in, st.n_out
                ));
            }
            prev_out = Some(st.n_out);
        }
        if self.stages.is_empty() {
            return Err("no stages".into());
        }
        Ok(())
    }
}

/// Σ (y − t)² over paired values, in f64 (for reporting losses).
pub fn squared_error(y: &[f32], t: &[f32]) -> f64 {
    y.iter().zip(t).map(|(a, b)| f64::from(a - b).powi(2)).sum()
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
        self.step_on(Isa::best(), params, grads)
    }

    /// [`Adam::step`] with the kernel running on `isa`.
    pub fn step_on(&mut self, isa: Isa, params: &mut [f32], grads: &[f32]) -> Result<(), MlpError> {
        check("Adam parameters", self.m.len(), params.len())?;
        check("Adam gradient", self.m.len(), grads.len())?;
        check("Adam second moment", self.m.len(), self.v.len())?;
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
        kernels::adam(isa, &k, params, grads, &mut self.m, &mut self.v)
    }
}

/// The benchmark problem of `choreo bench mlp`: the tanh 60-64-64-34 net (10,274
/// parameters, seed 1) and deterministic inputs (batch × 60) and targets (batch × 34).
pub fn benchmark_problem(batch: usize) -> Result<(Mlp, Vec<f32>, Vec<f32>), MlpError> {
    use rand::SeedableRng;
    let spec = MlpSpec {
        branches: vec![(60, 64)],
        hidden: vec![64],
        outputs: 34,
    };
    let net = Mlp::new(&spec, &mut rand_chacha::ChaCha8Rng::seed_from_u64(1))?;
    let x = (0..batch * 60)
        .map(|i| ((i * 7919 % 1000) as f32 / 500.0) - 1.0)
        .collect();
    let t = (0..batch * 34)
        .map(|i| ((i * 104_729 % 1000) as f32 / 1000.0) - 0.5)
        .collect();
    Ok((net, x, t))
}

/// `v[start..]`, empty when start is past the end.
fn from(v: &[f32], start: usize) -> &[f32] {
    v.get(start..).unwrap_or(&[])
}

fn from_mut(v: &mut [f32], start: usize) -> &mut [f32] {
    let len = v.len();
    &mut v[start.min(len)..]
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

    fn rand_vec(rng: &mut ChaCha8Rng, n: usize) -> Vec<f32> {
        (0..n).map(|_| rng.random_range(-1.0..1.0)).collect()
    }

    #[test]
    fn gemm_matches_naive_product_on_every_isa_tile_shape_and_epilogue() {
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let shapes = [
            (1, 1, 1),
            (5, 17, 3),
            (4, 34, 64),
            (9, 25, 2),
            (33, 64, 60),
            (7, 100, 5),
            (13, 3, 0),
        ];
        for isa in Isa::available() {
            for &(m, n, k) in &shapes {
                for transposed_a in [false, true] {
                    // A stored row-major (a_rs = k + 1, padded) or column-major (a_cs = m).
                    let (a_rs, a_cs) = if transposed_a { (1, m) } else { (k + 1, 1) };
                    let a = rand_vec(&mut rng, m * (k + 1) + 1);
                    let b_rs = n + 2;
                    let b = rand_vec(&mut rng, k * b_rs + 1);
                    let bias = rand_vec(&mut rng, n);
                    let y = rand_vec(&mut rng, m * n);
                    let c_rs = n + 3;
                    let c0 = rand_vec(&mut rng, m * c_rs);
                    let shape = Shape {
                        m,
                        n,
                        k,
                        a_rs,
                        a_cs,
                        b_rs,
                        c_rs,
                    };
                    for e in 0..5 {
                        let epi = match e {
                            0 => Epilogue::Store,
                            1 => Epilogue::Add,
                            2 => Epilogue::Bias {
                                bias: &bias,
                                tanh: false,
                            },
                            3 => Epilogue::Bias {
                                bias: &bias,
                                tanh: true,
                            },
                            _ => Epilogue::TanhDeriv { y: &y, y_rs: n },
                        };
                        let mut c = c0.clone();
                        kernels::gemm(isa, &shape, &a, &b, &mut c, epi).unwrap();
                        for i in 0..m {
                            for j in 0..c_rs {
                                let got = c[i * c_rs + j];
                                if j >= n {
                                    assert_eq!(got, c0[i * c_rs + j], "wrote outside C");
                                    continue;
                                }
                                let p: f64 = (0..k)
                                    .map(|q| a[i * a_rs + q * a_cs] as f64 * b[q * b_rs + j] as f64)
                                    .sum();
                                let want = match e {
                                    0 => p,
                                    1 => p + c0[i * c_rs + j] as f64,
                                    2 => p + bias[j] as f64,
                                    3 => (p + bias[j] as f64).tanh(),
                                    _ => p * (1.0 - (y[i * n + j] as f64).powi(2)),
                                };
                                assert!(
                                    (got as f64 - want).abs() < 1e-4,
                                    "{} {m}x{n}x{k} epilogue {e} at {i},{j}: {got} vs {want}",
                                    isa.name()
                                );
                            }
                        }
                    }
                }
            }
        }
    }

    #[test]
    fn gemm_rejects_operands_too_short() {
        let shape = Shape {
            m: 2,
            n: 3,
            k: 4,
            a_rs: 4,
            a_cs: 1,
            b_rs: 3,
            c_rs: 3,
        };
        let (a, b, mut c) = (vec![0.0; 8], vec![0.0; 12], vec![0.0; 6]);
        assert!(kernels::gemm(Isa::best(), &shape, &a, &b, &mut c, Epilogue::Store).is_ok());
        assert!(kernels::gemm(Isa::best(), &shape, &a[..7], &b, &mut c, Epilogue::Store).is_err());
        assert!(kernels::gemm(Isa::best(), &shape, &a, &b[..11], &mut c, Epilogue::Store).is_err());
        assert!(kernels::gemm(Isa::best(), &shape, &a, &b, &mut c[..5], Epilogue::Store).is_err());
        let bias = [0.0; 2];
        let epi = Epilogue::Bias {
            bias: &bias,
            tanh: true,
        };
        assert!(kernels::gemm(Isa::best(), &shape, &a, &b, &mut c, epi).is_err());
    }

    #[test]
    fn tanh_approximation_is_accurate_on_every_isa() {
        let mut xs: Vec<f32> = (-2000..=2000).map(|i| i as f32 * 0.005).collect();
        xs.extend([50.0, -50.0, 0.0, 1e-30]);
        for isa in Isa::available() {
            for len in [xs.len(), 3, 17] {
                let mut y = xs[..len].to_vec();
                kernels::tanh_in_place(isa, &mut y);
                for (x, t) in xs.iter().zip(&y) {
                    assert!(
                        (x.tanh() - t).abs() < 2e-6,
                        "{}: tanh({x}) = {t}",
                        isa.name()
                    );
                }
            }
        }
    }

    #[test]
    fn adam_kernel_matches_the_formula_on_every_isa() {
        let mut rng = ChaCha8Rng::seed_from_u64(2);
        let n = 37;
        let g = rand_vec(&mut rng, n);
        let p0 = rand_vec(&mut rng, n);
        let m0 = rand_vec(&mut rng, n);
        let mut v0: Vec<f32> = rand_vec(&mut rng, n).iter().map(|x| x * x).collect();
        v0[3] = 0.0;
        let k = AdamStep {
            b1: 0.9,
            b2: 0.999,
            step: 1e-2,
            eps: 1e-8,
        };
        for isa in Isa::available() {
            let (mut p, mut m, mut v) = (p0.clone(), m0.clone(), v0.clone());
            kernels::adam(isa, &k, &mut p, &g, &mut m, &mut v).unwrap();
            for i in 0..n {
                let (gi, k1, k2) = (g[i] as f64, k.b1 as f64, k.b2 as f64);
                let mw = k1 * m0[i] as f64 + (1.0 - k1) * gi;
                let vw = k2 * v0[i] as f64 + (1.0 - k2) * gi * gi;
                let pw = p0[i] as f64 - k.step as f64 * mw / (vw.sqrt() + k.eps as f64);
                let tag = isa.name();
                assert!((m[i] as f64 - mw).abs() < 1e-6, "{tag} m[{i}]");
                assert!((v[i] as f64 - vw).abs() < 1e-6, "{tag} v[{i}]");
                assert!(
                    (p[i] as f64 - pw).abs() < 1e-6,
                    "{tag} p[{i}]: {} vs {pw}",
                    p[i]
                );
            }
        }
        let mut short = vec![0.0; n - 1];
        let (mut p, mut m) = (p0.clone(), m0.clone());
        assert!(kernels::adam(Isa::scalar(), &k, &mut p, &g, &mut m, &mut short).is_err());
    }

    #[test]
    fn transpose_matches_on_every_isa() {
        for isa in Isa::available() {
            for &(r, c) in &[(1, 1), (64, 64), (64, 34), (9, 17), (3, 8)] {
                let src: Vec<f32> = (0..r * c).map(|i| i as f32).collect();
                let mut dst = vec![7.0; 3];
                kernels::transpose(isa, &src, r, c, &mut dst);
                assert_eq!(dst.len(), r * c);
                for i in 0..r {
                    for j in 0..c {
                        assert_eq!(dst[j * r + i], src[i * c + j], "{} {r}x{c}", isa.name());
                    }
                }
            }
        }
    }

    #[test]
    fn col_sums_match_on_every_isa() {
        let mut rng = ChaCha8Rng::seed_from_u64(6);
        for isa in Isa::available() {
            for &(m, n) in &[(1, 1), (32, 64), (5, 34), (3, 100)] {
                let rs = n + 1;
                let x = rand_vec(&mut rng, m * rs);
                let mut out = vec![9.0; n];
                kernels::col_sums(isa, &x, m, rs, &mut out).unwrap();
                for j in 0..n {
                    let want: f32 = (0..m).map(|i| x[i * rs + j]).sum();
                    assert!(
                        (out[j] - want).abs() < 1e-4,
                        "{} {m}x{n} col {j}",
                        isa.name()
                    );
                }
            }
        }
    }

    /// One forward + MSE + backward (with input gradient) + Adam step on `isa`.
    fn train_step(isa: Isa, n: &mut Mlp, x: &[f32], t: &[f32], b: usize) -> [Vec<f32>; 4] {
        let mut ws = Workspace::with_isa(isa);
        let y = n.forward(x, b, &mut ws).unwrap().to_vec();
        let (mut d, mut g, mut dx) = (Vec::new(), Vec::new(), vec![0.0; x.len()]);
        Mlp::mse_grad(&ws, t, &mut d).unwrap();
        n.backward(&mut ws, &d, &mut g, Some(&mut dx)).unwrap();
        let mut adam = Adam::new(n.n_params(), 1e-3);
        adam.step_on(isa, &mut n.params, &g).unwrap();
        [y, g, dx, n.params.clone()]
    }

    #[test]
    fn every_isa_trains_like_the_scalar_reference_and_is_deterministic() {
        let spec = MlpSpec {
            branches: vec![(60, 64)],
            hidden: vec![64],
            outputs: 34,
        };
        let net = Mlp::new(&spec, &mut ChaCha8Rng::seed_from_u64(7)).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(8);
        for b in [1, 7, 32] {
            let x = rand_vec(&mut rng, b * 60);
            let t = rand_vec(&mut rng, b * 34);
            let want = train_step(Isa::scalar(), &mut net.clone(), &x, &t, b);
            for isa in Isa::available() {
                let got = train_step(isa, &mut net.clone(), &x, &t, b);
                let again = train_step(isa, &mut net.clone(), &x, &t, b);
                assert_eq!(got, again, "{} is not deterministic", isa.name());
                for (what, (g, w)) in ["output", "gradient", "input gradient", "parameters"]
                    .iter()
                    .zip(got.iter().zip(&want))
                {
                    let scale = w.iter().fold(1e-6f32, |a, v| a.max(v.abs()));
                    for (i, (a, c)) in g.iter().zip(w).enumerate() {
                        assert!(
                            (a - c).abs() <= 1e-4 * scale,
                            "{} batch {b}: {what}[{i}] {a} vs scalar {c}",
                            isa.name()
                        );
                    }
                }
            }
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
