//! PD servos (§5.3.1): each actuated joint tracks a target pose with
//! τ = k_p·(q_target − q − dt·q̇) − k_d·q̇ (the "stable PD" form of Tan et al. 2011, which
//! evaluates the spring at the next step's position), clamped to the joint's torque limit.

use crate::aba::quat_at;
use crate::model::{Joint, JointKind};
use nalgebra::Vector3;

/// Servo torque (up to three components) of one joint at positions `q`, velocities `v`,
/// targets `target` (layout of q).
#[inline]
pub fn pd_torque(j: &Joint, q: &[f64], v: &[f64], target: &[f64], qi: usize, vi: usize, dt: f64) -> Vector3<f64> {
    let n = j.kind.nv();
    let mut err = Vector3::zeros();
    match j.kind {
        JointKind::Revolute { .. } | JointKind::Universal { .. } => {
            for k in 0..n {
                err[k] = target[qi + k] - q[qi + k];
            }
        }
        JointKind::Ball => {
            // Rotation vector taking the current orientation to the target, child frame.
            err = (quat_at(q, qi).inverse() * quat_at(target, qi)).scaled_axis();
        }
        JointKind::Free | JointKind::Fixed => return Vector3::zeros(),
    }
    let mut t = Vector3::zeros();
    for k in 0..n {
        let qd = v[vi + k];
        t[k] = (j.kp * (err[k] - dt * qd) - j.kd * qd).clamp(-j.torque_limit, j.torque_limit);
    }
    t
}
