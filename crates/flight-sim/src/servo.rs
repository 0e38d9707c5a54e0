//! PD servos (§5.3.1): each actuated joint tracks a target pose. With step `h` (the time step
//! for the semi-implicit integrator, 0 for an explicit evaluation) the torque is the stable-PD
//! form of Tan et al. (2011),
//! τ = k_p·(q_target − q − h·q̇_next) − k_d·q̇_next with q̇_next = q̇ + h·q̈,
//! i.e. an explicit part plus −(k_d + h·k_p)·h·q̈, which the articulated-body algorithm absorbs
//! as joint armature (exact, O(n)). Past the joint's torque limit both parts are scaled by
//! limit/|τₑ|, so the explicit torque equals the limit and the servo stays implicit.

use crate::aba::quat_at;
use crate::model::{Joint, JointKind};
use nalgebra::Vector3;

/// Servo output for one joint: explicit torque and the implicit coefficient c (τ = τₑ − c·q̈)
/// per DoF.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ServoTorque {
    pub explicit: Vector3<f64>,
    pub implicit: Vector3<f64>,
}

/// Servo torque of one joint at positions `q`, velocities `v`, targets `target` (layout of q).
#[inline]
pub fn pd_torque(
    j: &Joint,
    q: &[f64],
    v: &[f64],
    target: &[f64],
    qi: usize,
    vi: usize,
    h: f64,
) -> ServoTorque {
    let n = j.kind.nv();
    let mut out = ServoTorque {
        explicit: Vector3::zeros(),
        implicit: Vector3::zeros(),
    };
    let err = match j.kind {
        JointKind::Revolute { .. } | JointKind::Universal { .. } => {
            let mut e = Vector3::zeros();
            for k in 0..n {
                e[k] = target[qi + k] - q[qi + k];
            }
            e
        }
        // Rotation vector taking the current orientation to the target, child frame.
        JointKind::Ball => (quat_at(q, qi).inverse() * quat_at(target, qi)).scaled_axis(),
        JointKind::Free | JointKind::Fixed => return out,
    };
    let c = (j.kd + h * j.kp) * h;
    for k in 0..n {
        let qd = v[vi + k];
        let t = j.kp * (err[k] - h * qd) - j.kd * qd;
        // Saturation: scale both parts by limit/|τₑ| (gains reduced for this step), which keeps
        // the servo implicit; an explicitly clamped torque chatters on light links.
        let scale = if t.abs() <= j.torque_limit {
            1.0
        } else {
            j.torque_limit / t.abs()
        };
        out.explicit[k] = t * scale;
        out.implicit[k] = c * scale;
    }
    out
}
