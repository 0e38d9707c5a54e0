//! Pose distances: thesis Eq. 3.9 and an alignment-invariant joint-position distance.

use crate::quat;
use crate::{Pose, Skeleton, joint_positions};
use glam::{DQuat, DVec3};

/// Weights of Eq. 3.9: `root` is `w_v`, `joints[m]` is `w_qm` (joint 0 = root orientation).
/// Joints beyond `joints.len()` weigh 1.
#[derive(Clone, Debug, PartialEq)]
pub struct PoseDiffWeights {
    pub root: f64,
    pub joints: Vec<f64>,
}

impl PoseDiffWeights {
    /// Weight 1 for the root position and for each of `joint_count` joints.
    pub fn uniform(joint_count: usize) -> Self {
        Self {
            root: 1.0,
            joints: vec![1.0; joint_count],
        }
    }
}

/// Geodesic distance between rotations: the angle of `a⁻¹ b` in radians, `[0, π]`.
pub fn geodesic_distance(a: DQuat, b: DQuat) -> f64 {
    quat::geodesic_angle(a, b)
}

/// Thesis Eq. 3.9: `w_v ‖v0(a) − v0(b)‖² + Σ_m w_qm · geodesic(q_m(a), q_m(b))²`.
///
/// Joints present in only one pose are skipped.
pub fn pose_diff(a: &Pose, b: &Pose, weights: &PoseDiffWeights) -> f64 {
    let root = weights.root * (a.root_translation - b.root_translation).length_squared();
    let joints: f64 = a
        .rotations
        .iter()
        .zip(&b.rotations)
        .enumerate()
        .map(|(m, (qa, qb))| {
            let w = weights.joints.get(m).copied().unwrap_or(1.0);
            let d = geodesic_distance(*qa, *qb);
            w * d * d
        })
        .sum();
    root + joints
}

/// The rigid motion about the vertical that best maps one point set onto another.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct YawAlignment {
    /// Rotation about +Y (radians) applied to the second set.
    pub yaw: f64,
    /// Translation (y = 0) applied after the rotation.
    pub translation: DVec3,
    /// `Σ w ‖a − (R_y(yaw) b + t)‖²` at the optimum (m²).
    pub residual: f64,
}

/// Closed-form minimiser of `Σ w_i ‖a_i − R_y(θ) b_i − t‖²` over `θ` and `t = (tx, 0, tz)`
/// (Kovar & Gleicher's point-cloud alignment). With both sets centred on their weighted XZ
/// centroids, `θ = atan2(Σ w (a_x b_z − a_z b_x), Σ w (a_x b_x + a_z b_z))` and `t` maps the
/// rotated centroid of `b` onto that of `a`.
///
/// Pairs beyond the shorter slice are ignored; `weights` shorter than the points weigh 1.
pub fn align_yaw(a: &[DVec3], b: &[DVec3], weights: &[f64]) -> YawAlignment {
    let w = |i: usize| weights.get(i).copied().unwrap_or(1.0);
    let n = a.len().min(b.len());
    let mut total = 0.0;
    let (mut ca, mut cb) = (DVec3::ZERO, DVec3::ZERO);
    for i in 0..n {
        total += w(i);
        ca += a[i] * w(i);
        cb += b[i] * w(i);
    }
    if total <= 0.0 {
        return YawAlignment {
            yaw: 0.0,
            translation: DVec3::ZERO,
            residual: 0.0,
        };
    }
    ca /= total;
    cb /= total;
    let (mut s, mut c) = (0.0, 0.0);
    for i in 0..n {
        let pa = a[i] - ca;
        let pb = b[i] - cb;
        s += w(i) * (pa.x * pb.z - pa.z * pb.x);
        c += w(i) * (pa.x * pb.x + pa.z * pb.z);
    }
    let yaw = s.atan2(c);
    let rot = DQuat::from_rotation_y(yaw);
    let shifted = ca - rot * cb;
    let translation = DVec3::new(shifted.x, 0.0, shifted.z);
    let residual = (0..n)
        .map(|i| w(i) * (a[i] - (rot * b[i] + translation)).length_squared())
        .sum();
    YawAlignment {
        yaw,
        translation,
        residual,
    }
}

/// Joint-position distance with the horizontal translation and the rotation about the
/// vertical of `b` removed: the residual (m², unit weights) of [`align_yaw`] between the
/// joint world positions of `a` and `b`.
pub fn alignment_invariant_distance(a: &Pose, b: &Pose, skeleton: &Skeleton) -> f64 {
    let pa = joint_positions(skeleton, a);
    let pb = joint_positions(skeleton, b);
    align_yaw(&pa, &pb, &[]).residual
}
