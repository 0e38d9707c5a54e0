//! Convolution layers for the visuomotor controller (thesis §5.3.3, "Visuomotor Control", Fig.
//! 5.12–5.13): a synthetic depth image from the creature's eye passes through a few strided
//! convolutions with tanh, and the flattened feature map feeds the policy/Q MLP as one more
//! input branch.
//!
//! Images and feature maps are stored height × width × channels, row-major, one sample after
//! another. A layer is im2col (one row of k·k·C inputs per output pixel) followed by the MLP's
//! register-blocked product C = A·B with bias + tanh fused into its stores; the backward pass is
//! dW = colsᵀ·dZ, db = Σ dZ and dcols = dZ·Wᵀ scattered back by col2im. Valid padding only.

use crate::mlp::kernels::{self, Epilogue, Shape};
use crate::mlp::{Isa, MlpError};
use rand::Rng;
use serde::{Deserialize, Serialize};

/// One convolution: output channels, square kernel size and stride.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct ConvLayerSpec {
    pub channels: usize,
    pub kernel: usize,
    pub stride: usize,
}

/// Input image size and the convolution stack.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct ConvSpec {
    pub height: usize,
    pub width: usize,
    pub channels: usize,
    pub layers: Vec<ConvLayerSpec>,
}

impl ConvSpec {
    /// The thesis' 64 × 64 depth images through three convolutions (8×8/4 → 16, 4×4/2 → 32,
    /// 3×3/1 → 32): a 4 × 4 × 32 = 512-value feature map from 18,512 weights; with the dense
    /// first layer of its MLP branch (512 → 40) that is ≈ 39k parameters, the thesis' "≈ 40k".
    pub fn depth_64() -> ConvSpec {
        let l = |channels, kernel, stride| ConvLayerSpec {
            channels,
            kernel,
            stride,
        };
        ConvSpec {
            height: 64,
            width: 64,
            channels: 1,
            layers: vec![l(16, 8, 4), l(32, 4, 2), l(32, 3, 1)],
        }
    }
}

/// Geometry of one layer and where its weights live in the flat parameter vector.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Geom {
    h: usize,
    w: usize,
    c: usize,
    oh: usize,
    ow: usize,
    oc: usize,
    k: usize,
    s: usize,
    /// W as [(k·k·c) × oc] rows (B contiguous along the output), then the oc biases.
    w_off: usize,
    b_off: usize,
}

impl Geom {
    fn patch(&self) -> usize {
        self.k * self.k * self.c
    }
    fn in_len(&self) -> usize {
        self.h * self.w * self.c
    }
    fn out_pixels(&self) -> usize {
        self.oh * self.ow
    }
    fn out_len(&self) -> usize {
        self.out_pixels() * self.oc
    }
}

/// Largest image, feature map or weight tensor a layer may have (values).
const MAX_VALUES: usize = 1 << 28;

fn geometry(spec: &ConvSpec) -> Result<(Vec<Geom>, usize), MlpError> {
    let (mut h, mut w, mut c) = (spec.height, spec.width, spec.channels);
    if h == 0 || w == 0 || c == 0 || spec.layers.is_empty() {
        return Err(MlpError::Spec(format!(
            "convolution: expected a non-empty image and at least one layer, got {spec:?}"
        )));
    }
    let mut geoms = Vec::with_capacity(spec.layers.len());
    let mut off = 0usize;
    for (i, l) in spec.layers.iter().enumerate() {
        if l.channels == 0 || l.kernel == 0 || l.stride == 0 || l.kernel > h || l.kernel > w {
            return Err(MlpError::Spec(format!(
                "convolution layer {i}: {l:?} does not fit a {h}×{w}×{c} input (expected \
                 channels, kernel and stride ≥ 1 and kernel ≤ the input size)"
            )));
        }
        let (oh, ow) = ((h - l.kernel) / l.stride + 1, (w - l.kernel) / l.stride + 1);
        // Sizes from a file may be anything: every product must fit (and stay sane).
        let fits = |dims: &[usize]| {
            dims.iter()
                .try_fold(1usize, |acc, d| acc.checked_mul(*d))
                .is_some_and(|n| n <= MAX_VALUES)
        };
        if !fits(&[h, w, c])
            || !fits(&[oh, ow, l.channels])
            || !fits(&[l.kernel, l.kernel, c, l.channels])
        {
            return Err(MlpError::Spec(format!(
                "convolution layer {i}: {l:?} on a {h}×{w}×{c} input is larger than {MAX_VALUES} values"
            )));
        }
        let g = Geom {
            h,
            w,
            c,
            oh,
            ow,
            oc: l.channels,
            k: l.kernel,
            s: l.stride,
            w_off: off,
            b_off: off + l.kernel * l.kernel * c * l.channels,
        };
        off = g.b_off + g.oc;
        if off > MAX_VALUES {
            return Err(MlpError::Spec(format!(
                "convolution: more than {MAX_VALUES} parameters by layer {i}"
            )));
        }
        geoms.push(g);
        (h, w, c) = (oh, ow, l.channels);
    }
    Ok((geoms, off))
}

/// A stack of tanh convolutions with all weights in one flat vector (Adam, copies and
/// serialisation are single passes, as for [`crate::mlp::Mlp`]). Deserialising checks the
/// parameter count against the spec.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "ConvNetParts")]
pub struct ConvNet {
    pub spec: ConvSpec,
    pub params: Vec<f32>,
    #[serde(skip)]
    geoms: Vec<Geom>,
}

#[derive(Deserialize)]
struct ConvNetParts {
    spec: ConvSpec,
    params: Vec<f32>,
}

impl TryFrom<ConvNetParts> for ConvNet {
    type Error = MlpError;
    fn try_from(p: ConvNetParts) -> Result<ConvNet, MlpError> {
        ConvNet::from_parts(p.spec, p.params)
    }
}

/// Buffers of one forward/backward pass; reused across calls.
#[derive(Debug, Default)]
pub struct ConvWorkspace {
    isa: Option<Isa>,
    batch: usize,
    input: Vec<f32>,
    /// im2col rows of each layer's input.
    cols: Vec<Vec<f32>>,
    /// Output of each layer (after tanh).
    acts: Vec<Vec<f32>>,
    delta: Vec<f32>,
    dcols: Vec<f32>,
    dx: Vec<f32>,
    wt: Vec<f32>,
}

impl ConvWorkspace {
    /// A workspace whose products run on `isa` (default: the widest available).
    pub fn with_isa(isa: Isa) -> ConvWorkspace {
        ConvWorkspace {
            isa: Some(isa),
            ..Default::default()
        }
    }

    /// The feature maps of the last forward pass (batch × [`ConvNet::n_outputs`]).
    pub fn output(&self) -> &[f32] {
        self.acts.last().map_or(&[], |a| a.as_slice())
    }
}

fn check(what: &'static str, expected: usize, got: usize) -> Result<(), MlpError> {
    if expected == got {
        Ok(())
    } else {
        Err(MlpError::Shape {
            what,
            expected,
            got,
        })
    }
}

impl ConvNet {
    /// A network of shape `spec` with Xavier-uniform weights (fan-in k·k·C, fan-out k·k·C_out)
    /// and zero biases.
    pub fn new<R: Rng>(spec: &ConvSpec, rng: &mut R) -> Result<ConvNet, MlpError> {
        let (geoms, n) = geometry(spec)?;
        let mut params = vec![0.0f32; n];
        for g in &geoms {
            let limit = (6.0 / (g.patch() + g.k * g.k * g.oc) as f64).sqrt() as f32;
            for w in &mut params[g.w_off..g.b_off] {
                *w = rng.random_range(-limit..limit);
            }
        }
        Ok(ConvNet {
            spec: spec.clone(),
            params,
            geoms,
        })
    }

    /// A network from its spec and parameters (e.g. after deserialising), checked.
    pub fn from_parts(spec: ConvSpec, params: Vec<f32>) -> Result<ConvNet, MlpError> {
        let (geoms, n) = geometry(&spec)?;
        check("convolution parameters", n, params.len())?;
        Ok(ConvNet {
            spec,
            params,
            geoms,
        })
    }

    pub fn n_inputs(&self) -> usize {
        self.geoms.first().map_or(0, Geom::in_len)
    }

    /// Values per sample of the last feature map (height × width × channels).
    pub fn n_outputs(&self) -> usize {
        self.geoms.last().map_or(0, Geom::out_len)
    }

    pub fn n_params(&self) -> usize {
        self.params.len()
    }

    /// Forward pass of `batch` images (batch × [`Self::n_inputs`]); the result is in
    /// [`ConvWorkspace::output`].
    pub fn forward<'w>(
        &self,
        x: &[f32],
        batch: usize,
        ws: &'w mut ConvWorkspace,
    ) -> Result<&'w [f32], MlpError> {
        if self.geoms.is_empty() {
            return Err(MlpError::Spec("convolution network without layers".into()));
        }
        check("convolution input", batch * self.n_inputs(), x.len())?;
        let isa = *ws.isa.get_or_insert_with(Isa::best);
        ws.batch = batch;
        ws.input.clear();
        ws.input.extend_from_slice(x);
        let layers = self.geoms.len();
        ws.cols.resize_with(layers, Vec::new);
        ws.acts.resize_with(layers, Vec::new);
        for (l, g) in self.geoms.iter().enumerate() {
            let (done, rest) = ws.acts.split_at_mut(l);
            let src = if l == 0 { &ws.input } else { &done[l - 1] };
            im2col(g, batch, src, &mut ws.cols[l]);
            let out = &mut rest[0];
            out.clear();
            out.resize(batch * g.out_len(), 0.0);
            let m = batch * g.out_pixels();
            let shape = Shape {
                m,
                n: g.oc,
                k: g.patch(),
                a_rs: g.patch(),
                a_cs: 1,
                b_rs: g.oc,
                c_rs: g.oc,
            };
            kernels::gemm(
                isa,
                &shape,
                &ws.cols[l],
                &self.params[g.w_off..g.b_off],
                out,
                Epilogue::Bias {
                    bias: &self.params[g.b_off..g.b_off + g.oc],
                    tanh: true,
                },
            )?;
        }
        Ok(ws.output())
    }

    /// Backward pass of the last forward in `ws` for the gradient `d_out` of the output
    /// feature maps: parameter gradients are written (not accumulated) into `grads`; with
    /// `d_in`, the gradient with respect to the input images is written there too.
    pub fn backward(
        &self,
        ws: &mut ConvWorkspace,
        d_out: &[f32],
        grads: &mut Vec<f32>,
        d_in: Option<&mut [f32]>,
    ) -> Result<(), MlpError> {
        let batch = ws.batch;
        let layers = self.geoms.len();
        if ws.acts.len() != layers || ws.cols.len() != layers || layers == 0 {
            return Err(MlpError::Spec("backward without a forward pass".into()));
        }
        check("output gradient", batch * self.n_outputs(), d_out.len())?;
        if let Some(d) = d_in.as_deref() {
            check("input gradient", batch * self.n_inputs(), d.len())?;
        }
        let isa = ws.isa.unwrap_or_else(Isa::best);
        grads.clear();
        grads.resize(self.params.len(), 0.0);
        // dZ of the top layer: through its tanh.
        let top = &ws.acts[layers - 1];
        ws.delta.clear();
        ws.delta
            .extend(d_out.iter().zip(top).map(|(d, y)| d * (1.0 - y * y)));
        let mut d_in = d_in;
        for l in (0..layers).rev() {
            let g = self.geoms[l];
            let m = batch * g.out_pixels();
            let (gw, gb) = grads[g.w_off..g.b_off + g.oc].split_at_mut(g.b_off - g.w_off);
            // dW = colsᵀ · dZ.
            let shape = Shape {
                m: g.patch(),
                n: g.oc,
                k: m,
                a_rs: 1,
                a_cs: g.patch(),
                b_rs: g.oc,
                c_rs: g.oc,
            };
            kernels::gemm(isa, &shape, &ws.cols[l], &ws.delta, gw, Epilogue::Store)?;
            kernels::col_sums(isa, &ws.delta, m, g.oc, gb)?;
            if l == 0 && d_in.is_none() {
                break;
            }
            // dcols = dZ · Wᵀ, then col2im.
            kernels::transpose(
                isa,
                &self.params[g.w_off..g.b_off],
                g.patch(),
                g.oc,
                &mut ws.wt,
            );
            ws.dcols.clear();
            ws.dcols.resize(m * g.patch(), 0.0);
            let shape = Shape {
                m,
                n: g.patch(),
                k: g.oc,
                a_rs: g.oc,
                a_cs: 1,
                b_rs: g.patch(),
                c_rs: g.patch(),
            };
            kernels::gemm(
                isa,
                &shape,
                &ws.delta,
                &ws.wt,
                &mut ws.dcols,
                Epilogue::Store,
            )?;
            col2im(&g, batch, &ws.dcols, &mut ws.dx);
            if l == 0 {
                if let Some(d) = d_in.take() {
                    d.copy_from_slice(&ws.dx);
                }
            } else {
                // dZ of the layer below: through its tanh.
                ws.delta.clear();
                ws.delta.extend(
                    ws.dx
                        .iter()
                        .zip(&ws.acts[l - 1])
                        .map(|(d, y)| d * (1.0 - y * y)),
                );
            }
        }
        Ok(())
    }
}

/// Rows of k·k·C input values, one per output pixel (ky, kx, c order, matching W's rows).
fn im2col(g: &Geom, batch: usize, src: &[f32], cols: &mut Vec<f32>) {
    let patch = g.patch();
    cols.clear();
    cols.resize(batch * g.out_pixels() * patch, 0.0);
    let run = g.k * g.c;
    for b in 0..batch {
        let img = &src[b * g.in_len()..(b + 1) * g.in_len()];
        for oy in 0..g.oh {
            for ox in 0..g.ow {
                let row = (b * g.out_pixels() + oy * g.ow + ox) * patch;
                for ky in 0..g.k {
                    let start = ((oy * g.s + ky) * g.w + ox * g.s) * g.c;
                    cols[row + ky * run..row + (ky + 1) * run]
                        .copy_from_slice(&img[start..start + run]);
                }
            }
        }
    }
}

/// The adjoint of [`im2col`]: every row's values added back onto the pixels they came from.
fn col2im(g: &Geom, batch: usize, cols: &[f32], dx: &mut Vec<f32>) {
    let patch = g.patch();
    dx.clear();
    dx.resize(batch * g.in_len(), 0.0);
    let run = g.k * g.c;
    for b in 0..batch {
        let img = &mut dx[b * g.in_len()..(b + 1) * g.in_len()];
        for oy in 0..g.oh {
            for ox in 0..g.ow {
                let row = (b * g.out_pixels() + oy * g.ow + ox) * patch;
                for ky in 0..g.k {
                    let start = ((oy * g.s + ky) * g.w + ox * g.s) * g.c;
                    for (d, v) in img[start..start + run]
                        .iter_mut()
                        .zip(&cols[row + ky * run..row + (ky + 1) * run])
                    {
                        *d += v;
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    fn small() -> ConvSpec {
        ConvSpec {
            height: 9,
            width: 8,
            channels: 2,
            layers: vec![
                ConvLayerSpec {
                    channels: 3,
                    kernel: 3,
                    stride: 2,
                },
                ConvLayerSpec {
                    channels: 2,
                    kernel: 2,
                    stride: 1,
                },
            ],
        }
    }

    /// Σ d·y for fixed random d: its gradient is exactly what `backward(d)` returns.
    fn loss(net: &ConvNet, params: &[f32], x: &[f32], d: &[f32], batch: usize) -> f64 {
        let n = ConvNet::from_parts(net.spec.clone(), params.to_vec()).unwrap();
        let mut ws = ConvWorkspace::with_isa(Isa::scalar());
        let y = n.forward(x, batch, &mut ws).unwrap();
        y.iter()
            .zip(d)
            .map(|(a, b)| (*a as f64) * (*b as f64))
            .sum()
    }

    #[test]
    fn shapes_follow_valid_strided_convolution() {
        let net = ConvNet::new(&small(), &mut ChaCha8Rng::seed_from_u64(1)).unwrap();
        // 9×8×2 → (9−3)/2+1 = 4 × (8−3)/2+1 = 3 × 3 → 3×2×2.
        assert_eq!(net.n_inputs(), 144);
        assert_eq!(net.n_outputs(), 12);
        assert_eq!(net.n_params(), 3 * 3 * 2 * 3 + 3 + 2 * 2 * 3 * 2 + 2);
        let d = ConvNet::new(&ConvSpec::depth_64(), &mut ChaCha8Rng::seed_from_u64(1)).unwrap();
        assert_eq!(d.n_outputs(), 4 * 4 * 32);
        assert_eq!(d.n_params(), 1040 + 8224 + 9248);
        let bad = ConvSpec {
            layers: vec![ConvLayerSpec {
                channels: 1,
                kernel: 10,
                stride: 1,
            }],
            ..small()
        };
        let err = ConvNet::new(&bad, &mut ChaCha8Rng::seed_from_u64(1)).unwrap_err();
        assert!(err.to_string().contains("layer 0"), "{err}");
        assert!(ConvNet::from_parts(small(), vec![0.0; 3]).is_err());
    }

    /// Analytic case: a 2×2 stride-2 kernel of ¼ with bias b is tanh(mean of each block + b).
    #[test]
    fn box_filter_is_tanh_of_block_means() {
        let spec = ConvSpec {
            height: 4,
            width: 4,
            channels: 1,
            layers: vec![ConvLayerSpec {
                channels: 1,
                kernel: 2,
                stride: 2,
            }],
        };
        let params = vec![0.25, 0.25, 0.25, 0.25, 0.1];
        let net = ConvNet::from_parts(spec, params).unwrap();
        let x: Vec<f32> = (0..16).map(|i| i as f32 / 16.0).collect();
        for isa in Isa::available() {
            let mut ws = ConvWorkspace::with_isa(isa);
            let y = net.forward(&x, 1, &mut ws).unwrap();
            for (oy, ox) in [(0, 0), (0, 1), (1, 0), (1, 1)] {
                let mean: f32 = [(0, 0), (0, 1), (1, 0), (1, 1)]
                    .iter()
                    .map(|(dy, dx)| x[(2 * oy + dy) * 4 + 2 * ox + dx])
                    .sum::<f32>()
                    / 4.0;
                let want = (mean + 0.1).tanh();
                let got = y[oy * 2 + ox];
                assert!((got - want).abs() < 1e-5, "{}: {got} vs {want}", isa.name());
            }
        }
    }

    #[test]
    fn gradients_match_finite_differences_on_every_isa() {
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        let net = ConvNet::new(&small(), &mut rng).unwrap();
        let batch = 3;
        let x: Vec<f32> = (0..batch * net.n_inputs())
            .map(|_| rng.random_range(-1.0..1.0))
            .collect();
        let d: Vec<f32> = (0..batch * net.n_outputs())
            .map(|_| rng.random_range(-1.0..1.0))
            .collect();
        let h = 1e-2f32;
        let rel = |fd: f64, g: f32| (fd - g as f64).abs() / (fd.abs() + g.abs() as f64 + 1e-3);
        for isa in Isa::available() {
            let mut ws = ConvWorkspace::with_isa(isa);
            net.forward(&x, batch, &mut ws).unwrap();
            let (mut g, mut dx) = (Vec::new(), vec![0.0f32; x.len()]);
            net.backward(&mut ws, &d, &mut g, Some(&mut dx)).unwrap();
            for i in 0..net.n_params() {
                let mut p = net.params.clone();
                p[i] += h;
                let lp = loss(&net, &p, &x, &d, batch);
                p[i] -= 2.0 * h;
                let lm = loss(&net, &p, &x, &d, batch);
                let fd = (lp - lm) / (2.0 * h as f64);
                assert!(
                    rel(fd, g[i]) < 2e-2,
                    "{} param {i}: fd {fd} vs {}",
                    isa.name(),
                    g[i]
                );
            }
            for i in 0..x.len() {
                let mut xp = x.clone();
                xp[i] += h;
                let lp = loss(&net, &net.params, &xp, &d, batch);
                xp[i] -= 2.0 * h;
                let lm = loss(&net, &net.params, &xp, &d, batch);
                let fd = (lp - lm) / (2.0 * h as f64);
                assert!(
                    rel(fd, dx[i]) < 2e-2,
                    "{} input {i}: fd {fd} vs {}",
                    isa.name(),
                    dx[i]
                );
            }
            // Without d_in the parameter gradients are the same.
            let mut g2 = Vec::new();
            net.backward(&mut ws, &d, &mut g2, None).unwrap();
            assert_eq!(g, g2);
        }
    }

    #[test]
    fn round_trips_through_json() {
        let net = ConvNet::new(&small(), &mut ChaCha8Rng::seed_from_u64(2)).unwrap();
        let text = serde_json::to_string(&net).unwrap();
        let back: ConvNet = serde_json::from_str(&text).unwrap();
        assert_eq!(back, net);
        let mut cut: serde_json::Value = serde_json::from_str(&text).unwrap();
        cut["params"].as_array_mut().unwrap().pop();
        let err = serde_json::from_value::<ConvNet>(cut).unwrap_err();
        assert!(err.to_string().contains("convolution parameters"), "{err}");
    }
}
