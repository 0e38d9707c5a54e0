//! The unknowns of one IK iteration and how a step in them changes a pose.

use crate::limits::{JointLimit, JointLimits};
use crate::{Pose, quat};
use glam::{DQuat, DVec3};

/// One unknown of the linearised problem. Each limit kind gets coordinates in which its
/// feasible set is simple, so an active set of bounds describes it well.
#[derive(Clone, Copy, Debug)]
pub(super) enum Dof {
    /// Unlimited joint: `q ← q · exp(s axis)` (local log-map chart).
    Local { joint: usize, axis: DVec3 },
    /// Hinge: rotation about its axis, `q ← q · exp(s axis)`.
    Hinge { joint: usize, axis: DVec3 },
    /// Box limit: a rotation-vector component, `q ← exp(log q + s axis)`.
    Log { joint: usize, axis: DVec3 },
    /// Cone limit, swing part: with `q = exp(σ) · twist`, `σ ← σ + s dir` (`dir ⟂ twist_axis`).
    Swing {
        joint: usize,
        twist_axis: DVec3,
        dir: DVec3,
    },
    /// Cone limit, twist part: the twist angle about `axis` grows by `s`.
    Twist { joint: usize, axis: DVec3 },
    /// Root translation along a world axis.
    Root(DVec3),
}

/// Unit vector perpendicular to unit `a`.
fn perpendicular(a: DVec3) -> DVec3 {
    let helper = if a.x.abs() < 0.9 { DVec3::X } else { DVec3::Y };
    a.cross(helper).normalize()
}

/// Unknowns for `active` joints at `pose`: 1 per hinge, 3 per other joint, 3 for the root.
/// Swing directions are radial and tangential to the current swing, so a cone boundary
/// blocks only the radial one.
pub(super) fn build(
    active: &[usize],
    limits: Option<&JointLimits>,
    pose: &Pose,
    move_root: bool,
) -> Vec<Dof> {
    let mut dofs = Vec::new();
    for &joint in active {
        match limits.and_then(|l| l.get(joint)) {
            Some(JointLimit::Axial { axis, .. }) => dofs.push(Dof::Hinge {
                joint,
                axis: axis.try_normalize().unwrap_or(DVec3::X),
            }),
            Some(JointLimit::Spherical { .. }) => {
                dofs.extend(DVec3::AXES.map(|axis| Dof::Log { joint, axis }))
            }
            Some(JointLimit::Conic { axis, .. }) => {
                let a = axis.try_normalize().unwrap_or(DVec3::X);
                let q = pose.rotations.get(joint).copied().unwrap_or_default();
                let sigma = quat::log(quat::swing_twist(q, a).0);
                let radial = sigma
                    .reject_from_normalized(a)
                    .try_normalize()
                    .unwrap_or_else(|| perpendicular(a));
                for dir in [radial, a.cross(radial)] {
                    dofs.push(Dof::Swing {
                        joint,
                        twist_axis: a,
                        dir,
                    });
                }
                dofs.push(Dof::Twist { joint, axis: a });
            }
            None => dofs.extend(DVec3::AXES.map(|axis| Dof::Local { joint, axis })),
        }
    }
    if move_root {
        dofs.extend(DVec3::AXES.map(Dof::Root));
    }
    dofs
}

impl Dof {
    pub(super) fn joint(&self) -> Option<usize> {
        match *self {
            Dof::Local { joint, .. }
            | Dof::Hinge { joint, .. }
            | Dof::Log { joint, .. }
            | Dof::Swing { joint, .. }
            | Dof::Twist { joint, .. } => Some(joint),
            Dof::Root(_) => None,
        }
    }

    /// For a rotation unknown: the joint-frame axis `ω` with `q(s) ≈ q · exp(s ω)` at `s = 0`.
    pub(super) fn local_axis(&self, q: DQuat) -> DVec3 {
        match *self {
            Dof::Local { axis, .. } | Dof::Hinge { axis, .. } | Dof::Twist { axis, .. } => axis,
            Dof::Log { axis, .. } => quat::exp_right_jacobian(quat::log(q)) * axis,
            Dof::Swing {
                twist_axis, dir, ..
            } => {
                // q = S T; S' = S exp(J σ̇) ⇒ q' = q · exp(T⁻¹ J σ̇).
                let (swing, twist) = quat::swing_twist(q, twist_axis);
                twist.conjugate() * (quat::exp_right_jacobian(quat::log(swing)) * dir)
            }
            Dof::Root(_) => DVec3::ZERO,
        }
    }
}

/// Per-joint accumulated change of one step.
#[derive(Clone, Copy, Default)]
struct Change {
    local: DVec3,
    log: DVec3,
    swing: DVec3,
    twist: f64,
    twist_axis: Option<DVec3>,
}

/// `out = pose ⊕ alpha · step`.
pub(super) fn apply(dofs: &[Dof], pose: &Pose, step: &[f64], alpha: f64, out: &mut Pose) {
    out.clone_from(pose);
    let mut changes = vec![Change::default(); pose.rotations.len()];
    for (dof, &s) in dofs.iter().zip(step) {
        let amount = s * alpha;
        if let Dof::Root(axis) = *dof {
            out.root_translation += axis * amount;
            continue;
        }
        let Some(c) = dof.joint().and_then(|j| changes.get_mut(j)) else {
            continue;
        };
        match *dof {
            Dof::Local { axis, .. } | Dof::Hinge { axis, .. } => c.local += axis * amount,
            Dof::Log { axis, .. } => c.log += axis * amount,
            Dof::Swing {
                twist_axis, dir, ..
            } => {
                c.swing += dir * amount;
                c.twist_axis = Some(twist_axis);
            }
            Dof::Twist { axis, .. } => {
                c.twist += amount;
                c.twist_axis = Some(axis);
            }
            Dof::Root(_) => {}
        }
    }
    for ((q, base), c) in out.rotations.iter_mut().zip(&pose.rotations).zip(&changes) {
        if c.log != DVec3::ZERO {
            *q = quat::exp(quat::log(*base) + c.log);
        }
        if let Some(a) = c.twist_axis {
            let (swing, twist) = quat::swing_twist(*base, a);
            let sigma = quat::log(swing) + c.swing;
            let tau = quat::twist_angle(twist, a) + c.twist;
            *q = (quat::exp(sigma) * quat::from_axis_angle(a, tau)).normalize();
        }
        if c.local != DVec3::ZERO {
            *q = (*q * quat::exp(c.local)).normalize();
        }
    }
}
