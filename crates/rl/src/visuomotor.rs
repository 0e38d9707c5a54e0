//! The visuomotor controller (thesis §5.3.3, "Visuomotor Control"; Fig. 5.12): depth images
//! ([`crate::vision`]) through [`ConvNet`] layers feed one input branch of the policy MLP in
//! place of the obstacle coordinates. As in the thesis, the motor policy is learned first with
//! coordinates (the teacher); the network with the convolutional front end then learns, by
//! supervised regression on (state, image, teacher output) data, only its image path — the
//! convolutions and the image branch's first layer — while every other weight stays the
//! teacher's.

use crate::conv::{ConvNet, ConvSpec, ConvWorkspace};
use crate::mlp::{Adam, Mlp, MlpError, MlpSpec, Workspace};
use rand::Rng;
use rand::seq::SliceRandom;

/// A policy (or Q) network whose branch `image_branch` reads convolution features.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct VisuomotorNet {
    pub conv: ConvNet,
    pub head: Mlp,
    pub image_branch: usize,
}

/// Buffers of one pass.
#[derive(Debug, Default)]
pub struct VisuomotorWorkspace {
    conv: ConvWorkspace,
    head: Workspace,
    input: Vec<f32>,
    d_in: Vec<f32>,
    d_features: Vec<f32>,
    head_grads: Vec<f32>,
    conv_grads: Vec<f32>,
    d_out: Vec<f32>,
}

/// Supervised data: per sample the non-image inputs (the teacher's branches other than the
/// coordinate branch, in branch order), one depth image and the teacher's output.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct DistillData {
    pub other: Vec<f32>,
    pub images: Vec<f32>,
    pub targets: Vec<f32>,
}

impl DistillData {
    /// Samples held, for per-sample sizes (other, image, target) `dims`.
    pub fn len(&self, dims: (usize, usize, usize)) -> usize {
        self.targets.len() / dims.2.max(1)
    }

    /// Whether there is no sample.
    pub fn is_empty(&self) -> bool {
        self.targets.is_empty()
    }

    /// Moves samples `at..` into a new set (e.g. a held-out tail), for per-sample sizes
    /// (other, image, target) `dims`.
    pub fn split_off(&mut self, at: usize, dims: (usize, usize, usize)) -> DistillData {
        let (no, ni, nt) = dims;
        let at = at.min(self.len(dims));
        DistillData {
            other: self.other.split_off((at * no).min(self.other.len())),
            images: self.images.split_off((at * ni).min(self.images.len())),
            targets: self.targets.split_off((at * nt).min(self.targets.len())),
        }
    }
}

impl VisuomotorNet {
    /// Per-sample sizes (other inputs, image, outputs) of this network's data.
    pub fn data_dims(&self) -> (usize, usize, usize) {
        (self.n_other(), self.conv.n_inputs(), self.head.n_outputs())
    }

    /// The student of `teacher`: its branch `coordinate_branch` (obstacle coordinates) is
    /// replaced by a new branch of the same width reading `conv`'s features (Xavier-initialised);
    /// every other block starts as, and stays, the teacher's.
    pub fn from_teacher<R: Rng>(
        teacher: &Mlp,
        coordinate_branch: usize,
        conv_spec: &ConvSpec,
        rng: &mut R,
    ) -> Result<VisuomotorNet, MlpError> {
        let conv = ConvNet::new(conv_spec, rng)?;
        let mut branches = teacher.spec.branches.clone();
        let slot = branches.get_mut(coordinate_branch).ok_or_else(|| {
            MlpError::Spec(format!(
                "coordinate branch {coordinate_branch}: the teacher has {} branches",
                teacher.spec.branches.len()
            ))
        })?;
        slot.0 = conv.n_outputs();
        let spec = MlpSpec {
            branches,
            ..teacher.spec.clone()
        };
        let mut head = Mlp::new(&spec, rng)?;
        for (s, (ts, hs)) in teacher.stages.iter().zip(&head.stages).enumerate() {
            for (b, (tb, hb)) in ts.blocks.iter().zip(&hs.blocks).enumerate() {
                if s == 0 && b == coordinate_branch {
                    continue;
                }
                let len = tb.in_len * tb.out_len + tb.out_len;
                let src = teacher.params.get(tb.w_off..tb.w_off + len);
                let dst = head.params.get_mut(hb.w_off..hb.w_off + len);
                match (src, dst) {
                    (Some(src), Some(dst)) => dst.copy_from_slice(src),
                    _ => return Err(MlpError::Spec(format!("stage {s} block {b} mismatch"))),
                }
            }
        }
        Ok(VisuomotorNet {
            conv,
            head,
            image_branch: coordinate_branch,
        })
    }

    /// Serialises the network (postcard).
    pub fn to_bytes(&self) -> Vec<u8> {
        postcard::to_allocvec(self).unwrap_or_default()
    }

    /// Reads a network written by [`Self::to_bytes`], checking that the convolution features
    /// fit the image branch; `file` names the source in errors.
    pub fn from_bytes(bytes: &[u8], file: &str) -> Result<VisuomotorNet, MlpError> {
        let decode = |message: String| MlpError::Decode {
            file: file.into(),
            message,
        };
        let net: VisuomotorNet = postcard::from_bytes(bytes).map_err(|e| decode(e.to_string()))?;
        net.head.validate().map_err(decode)?;
        let branch = net
            .head
            .spec
            .branches
            .get(net.image_branch)
            .ok_or_else(|| decode(format!("image branch {} missing", net.image_branch)))?;
        if branch.0 != net.conv.n_outputs() {
            return Err(decode(format!(
                "image branch reads {} values, the convolutions give {}",
                branch.0,
                net.conv.n_outputs()
            )));
        }
        Ok(net)
    }

    /// Mean-squared error of the network's outputs against `data`'s targets (batches of 64).
    pub fn mse(&self, data: &DistillData, ws: &mut VisuomotorWorkspace) -> Result<f64, MlpError> {
        let (no, ni, nt) = (self.n_other(), self.conv.n_inputs(), self.head.n_outputs());
        let n = data.targets.len() / nt.max(1);
        let (mut total, mut count) = (0.0, 0usize);
        for start in (0..n).step_by(64) {
            let b = 64.min(n - start);
            let (Some(o), Some(im), Some(t)) = (
                data.other.get(start * no..(start + b) * no),
                data.images.get(start * ni..(start + b) * ni),
                data.targets.get(start * nt..(start + b) * nt),
            ) else {
                return Err(MlpError::Shape {
                    what: "distillation data",
                    expected: n * (no + ni),
                    got: data.other.len() + data.images.len(),
                });
            };
            let y = self.forward(o, im, b, ws)?;
            total += crate::mlp::squared_error(y, t);
            count += y.len();
        }
        Ok(total / count.max(1) as f64)
    }

    /// Inputs per sample other than the image.
    pub fn n_other(&self) -> usize {
        self.head.n_inputs() - self.conv.n_outputs()
    }

    /// Parameter range (weights then bias) of the image branch's block in `head.params`.
    fn image_block(&self) -> Result<std::ops::Range<usize>, MlpError> {
        let b = self
            .head
            .stages
            .first()
            .and_then(|s| s.blocks.get(self.image_branch))
            .ok_or_else(|| MlpError::Spec("image branch missing".into()))?;
        Ok(b.w_off..b.w_off + b.in_len * b.out_len + b.out_len)
    }

    /// Column where the image features start in the head's input.
    fn image_column(&self) -> usize {
        self.head
            .stages
            .first()
            .and_then(|s| s.blocks.get(self.image_branch))
            .map_or(0, |b| b.in_start)
    }

    /// Forward pass of `batch` samples: `other` is batch × [`Self::n_other`], `images` batch ×
    /// the camera's pixels.
    pub fn forward<'w>(
        &self,
        other: &[f32],
        images: &[f32],
        batch: usize,
        ws: &'w mut VisuomotorWorkspace,
    ) -> Result<&'w [f32], MlpError> {
        let n_other = self.n_other();
        if other.len() != batch * n_other {
            return Err(MlpError::Shape {
                what: "non-image inputs",
                expected: batch * n_other,
                got: other.len(),
            });
        }
        let features = self.conv.forward(images, batch, &mut ws.conv)?;
        let (nf, col) = (self.conv.n_outputs(), self.image_column());
        ws.input.clear();
        for b in 0..batch {
            let o = &other[b * n_other..(b + 1) * n_other];
            ws.input.extend_from_slice(&o[..col]);
            ws.input.extend_from_slice(&features[b * nf..(b + 1) * nf]);
            ws.input.extend_from_slice(&o[col..]);
        }
        self.head.forward(&ws.input, batch, &mut ws.head)
    }

    /// One Adam step of the image path on a minibatch: MSE between the network's output and
    /// `targets`; returns the loss before the step. Only `conv` and the image block move.
    #[allow(clippy::too_many_arguments)]
    pub fn distill_step(
        &mut self,
        other: &[f32],
        images: &[f32],
        targets: &[f32],
        batch: usize,
        ws: &mut VisuomotorWorkspace,
        adam_conv: &mut Adam,
        adam_image: &mut Adam,
    ) -> Result<f64, MlpError> {
        self.forward(other, images, batch, ws)?;
        let loss = Mlp::mse_grad(&ws.head, targets, &mut ws.d_out)?;
        let n_in = self.head.n_inputs();
        ws.d_in.clear();
        ws.d_in.resize(batch * n_in, 0.0);
        self.head.backward(
            &mut ws.head,
            &ws.d_out,
            &mut ws.head_grads,
            Some(&mut ws.d_in),
        )?;
        let (nf, col) = (self.conv.n_outputs(), self.image_column());
        ws.d_features.clear();
        for row in ws.d_in.chunks_exact(n_in) {
            ws.d_features.extend_from_slice(&row[col..col + nf]);
        }
        self.conv
            .backward(&mut ws.conv, &ws.d_features, &mut ws.conv_grads, None)?;
        adam_conv.step(&mut self.conv.params, &ws.conv_grads)?;
        let r = self.image_block()?;
        let (Some(p), Some(g)) = (self.head.params.get_mut(r.clone()), ws.head_grads.get(r)) else {
            return Err(MlpError::Spec("image block outside the parameters".into()));
        };
        adam_image.step(p, g)?;
        Ok(loss)
    }

    /// Adam optimisers sized for [`Self::distill_step`].
    pub fn distill_optimisers(&self, lr: f32) -> Result<(Adam, Adam), MlpError> {
        Ok((
            Adam::new(self.conv.n_params(), lr),
            Adam::new(self.image_block()?.len(), lr),
        ))
    }

    /// One pass over `data` in shuffled minibatches; returns the mean loss before each step.
    pub fn distill_epoch<R: Rng>(
        &mut self,
        data: &DistillData,
        batch: usize,
        opt: &mut (Adam, Adam),
        ws: &mut VisuomotorWorkspace,
        rng: &mut R,
    ) -> Result<f64, MlpError> {
        let (no, ni, nt) = (self.n_other(), self.conv.n_inputs(), self.head.n_outputs());
        let n = data.targets.len() / nt.max(1);
        if data.other.len() != n * no || data.images.len() != n * ni || batch == 0 {
            return Err(MlpError::Shape {
                what: "distillation data",
                expected: n * (no + ni),
                got: data.other.len() + data.images.len(),
            });
        }
        let mut order: Vec<usize> = (0..n).collect();
        order.shuffle(rng);
        let (mut o, mut im, mut t) = (Vec::new(), Vec::new(), Vec::new());
        let (mut total, mut steps) = (0.0, 0);
        for chunk in order.chunks(batch) {
            o.clear();
            im.clear();
            t.clear();
            for &i in chunk {
                o.extend_from_slice(&data.other[i * no..(i + 1) * no]);
                im.extend_from_slice(&data.images[i * ni..(i + 1) * ni]);
                t.extend_from_slice(&data.targets[i * nt..(i + 1) * nt]);
            }
            let (a, b) = (&mut opt.0, &mut opt.1);
            total += self.distill_step(&o, &im, &t, chunk.len(), ws, a, b)?;
            steps += 1;
        }
        Ok(total / steps.max(1) as f64)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::conv::ConvLayerSpec;
    use crate::vision::DepthCamera;
    use flight_sim::contact::Sphere;
    use nalgebra::{UnitQuaternion, Vector3};
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    /// The thesis' second stage on a small case: a teacher reads 3 state values and one
    /// obstacle's (lateral, height) position; the student sees a 16 × 16 depth image of that
    /// obstacle instead. Regression on the image path alone must fit the teacher's outputs, and
    /// the teacher's other weights must stay exactly as they were.
    #[test]
    fn image_path_learns_what_the_coordinates_told_the_teacher() {
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let teacher = Mlp::new(
            &MlpSpec {
                branches: vec![(3, 8), (2, 8)],
                hidden: vec![16],
                outputs: 2,
            },
            &mut rng,
        )
        .unwrap();
        let cam = DepthCamera {
            width: 16,
            height: 16,
            far: 12.0,
            ..DepthCamera::creature_eye()
        };
        let conv = ConvSpec {
            height: 16,
            width: 16,
            channels: 1,
            layers: vec![
                ConvLayerSpec {
                    channels: 8,
                    kernel: 4,
                    stride: 2,
                },
                ConvLayerSpec {
                    channels: 8,
                    kernel: 3,
                    stride: 2,
                },
            ],
        };
        let mut net = VisuomotorNet::from_teacher(&teacher, 1, &conv, &mut rng).unwrap();
        assert_eq!(net.n_other(), 3);
        let n = 384;
        let mut data = DistillData::default();
        let mut tws = Workspace::default();
        for _ in 0..n {
            let s: Vec<f32> = (0..3).map(|_| rng.random_range(-1.0..1.0)).collect();
            let (z, y) = (rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0));
            let ob = Sphere {
                center: Vector3::new(6.0, 2.5 * y, 2.5 * z),
                radius: 1.5,
            };
            let img = cam.render(
                (&UnitQuaternion::identity(), &Vector3::zeros()),
                &[ob],
                None,
            );
            let x = [s[0], s[1], s[2], z as f32, y as f32];
            data.targets.extend(teacher.predict(&x, &mut tws).unwrap());
            data.other.extend(s);
            data.images.extend(img);
        }
        let frozen = |net: &VisuomotorNet| {
            let r = net.image_block().unwrap();
            let mut p = net.head.params.clone();
            p.drain(r);
            p
        };
        let before = frozen(&net);
        // A control student that sees nothing (every pixel "out of range") can only fit the
        // part of the teacher's output that does not depend on the obstacle.
        let mut blind = net.clone();
        let blind_data = DistillData {
            images: vec![1.0; data.images.len()],
            ..data.clone()
        };
        let train = |net: &mut VisuomotorNet, data: &DistillData| {
            let mut opt = net.distill_optimisers(3e-3).unwrap();
            let mut ws = VisuomotorWorkspace::default();
            let mut rng = ChaCha8Rng::seed_from_u64(5);
            let first = net
                .distill_epoch(data, 32, &mut opt, &mut ws, &mut rng)
                .unwrap();
            let mut last = first;
            for _ in 0..60 {
                last = net
                    .distill_epoch(data, 32, &mut opt, &mut ws, &mut rng)
                    .unwrap();
            }
            (first, last)
        };
        let (first, last) = train(&mut net, &data);
        let (_, blind_last) = train(&mut blind, &blind_data);
        assert!(last < 0.1 * first, "distillation loss {first} → {last}");
        assert!(
            last < 0.2 * blind_last,
            "seeing: {last}, blind: {blind_last}"
        );
        assert_eq!(frozen(&net), before, "weights outside the image path moved");
    }

    #[test]
    fn rejects_a_missing_branch_and_wrong_sizes() {
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let teacher = Mlp::new(
            &MlpSpec {
                branches: vec![(3, 4)],
                hidden: vec![],
                outputs: 1,
            },
            &mut rng,
        )
        .unwrap();
        let conv = ConvSpec {
            height: 4,
            width: 4,
            channels: 1,
            layers: vec![ConvLayerSpec {
                channels: 2,
                kernel: 2,
                stride: 2,
            }],
        };
        assert!(VisuomotorNet::from_teacher(&teacher, 1, &conv, &mut rng).is_err());
        let net = VisuomotorNet::from_teacher(&teacher, 0, &conv, &mut rng).unwrap();
        let mut ws = VisuomotorWorkspace::default();
        assert_eq!(net.n_other(), 0);
        assert!(net.forward(&[], &[0.5; 16], 1, &mut ws).is_ok());
        assert!(net.forward(&[1.0], &[0.5; 16], 1, &mut ws).is_err());
        assert!(net.forward(&[], &[0.5; 15], 1, &mut ws).is_err());
    }
}
