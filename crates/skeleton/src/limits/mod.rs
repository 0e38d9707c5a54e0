//! Joint limits in unit-quaternion space (thesis Eq. 3.1: `al ≤ Γ(M) ≤ ah`).
//!
//! Three kinds, after the axial/conic/spherical joint measure functions the thesis cites:
//! - [`JointLimit::Axial`]: a hinge. Only rotation about `axis` is allowed, by an angle in
//!   `[min, max]`.
//! - [`JointLimit::Conic`]: the swing (the part of the rotation that moves `axis`) stays within a
//!   cone of `half_angle` about `axis`; the twist about `axis` optionally stays in a range.
//! - [`JointLimit::Spherical`]: the rotation vector `log(q)` lies in the box `[lo, hi]`
//!   (componentwise, radians, box inside the ball of radius π).
//!
//! All angles are radians; axes are in the joint's local frame (the frame `q` is applied in).

mod human;

use crate::quat;
use crate::{Pose, Skeleton};
use glam::{DQuat, DVec3};
use std::f64::consts::PI;

/// A limit that cannot describe a feasible set.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum LimitError {
    #[error("limit axis {0:?} is zero or not finite; expected a non-zero direction")]
    BadAxis(DVec3),
    #[error("{what}: range [{min}, {max}] rad is empty or outside [-π, π]")]
    BadRange {
        what: &'static str,
        min: f64,
        max: f64,
    },
    #[error("cone half-angle {0} rad is outside [0, π]")]
    BadHalfAngle(f64),
    #[error("spherical box [{lo:?}, {hi:?}] is empty or reaches outside the ball of radius π")]
    BadBox { lo: DVec3, hi: DVec3 },
}

/// The feasible set of one joint's local rotation.
#[derive(Clone, Debug, PartialEq)]
pub enum JointLimit {
    /// Hinge about unit `axis` with angle in `[min, max]`.
    Axial { axis: DVec3, min: f64, max: f64 },
    /// Swing of `axis` within `half_angle`, twist about `axis` within `twist` if given.
    Conic {
        axis: DVec3,
        half_angle: f64,
        twist: Option<(f64, f64)>,
    },
    /// Rotation vector within the box `[lo, hi]`.
    Spherical { lo: DVec3, hi: DVec3 },
}

fn unit_axis(axis: DVec3) -> Result<DVec3, LimitError> {
    let len = axis.length();
    if len.is_finite() && len > 1e-12 {
        Ok(axis / len)
    } else {
        Err(LimitError::BadAxis(axis))
    }
}

fn check_range(what: &'static str, min: f64, max: f64) -> Result<(), LimitError> {
    if min <= max && min >= -PI && max <= PI {
        Ok(())
    } else {
        Err(LimitError::BadRange { what, min, max })
    }
}

/// Normalised axis, falling back to X for a degenerate one (only reachable by building a
/// variant by hand with a bad axis).
fn safe_axis(axis: DVec3) -> DVec3 {
    unit_axis(axis).unwrap_or(DVec3::X)
}

/// The angle in `[min, max]` whose rotation about an axis is closest to the rotation by
/// `angle` about it. Closeness is `|cos((θ − angle)/2)|` (the quaternion dot product), which
/// falls off with circular distance, so outside the range the nearer end (mod 2π) wins.
fn clamp_angle(angle: f64, min: f64, max: f64) -> f64 {
    if angle >= min && angle <= max {
        return angle;
    }
    let closeness = |theta: f64| (0.5 * (theta - angle)).cos().abs();
    if closeness(min) >= closeness(max) {
        min
    } else {
        max
    }
}

impl JointLimit {
    /// A hinge about `axis` with angle in `[min, max]` (radians, within `[-π, π]`).
    pub fn axial(axis: DVec3, min: f64, max: f64) -> Result<Self, LimitError> {
        check_range("hinge angle", min, max)?;
        Ok(Self::Axial {
            axis: unit_axis(axis)?,
            min,
            max,
        })
    }

    /// A swing cone of `half_angle` about `axis`, with an optional twist range.
    pub fn conic(
        axis: DVec3,
        half_angle: f64,
        twist: Option<(f64, f64)>,
    ) -> Result<Self, LimitError> {
        if !(0.0..=PI).contains(&half_angle) {
            return Err(LimitError::BadHalfAngle(half_angle));
        }
        if let Some((min, max)) = twist {
            check_range("twist angle", min, max)?;
        }
        Ok(Self::Conic {
            axis: unit_axis(axis)?,
            half_angle,
            twist,
        })
    }

    /// A box `[lo, hi]` on the rotation vector. Every corner must lie strictly inside the ball
    /// of radius π so that the log map is one-to-one on the box.
    pub fn spherical(lo: DVec3, hi: DVec3) -> Result<Self, LimitError> {
        let corner = lo.abs().max(hi.abs());
        let ordered = lo.cmple(hi).all() && lo.is_finite() && hi.is_finite();
        if !ordered || corner.length() >= PI - 1e-9 {
            return Err(LimitError::BadBox { lo, hi });
        }
        Ok(Self::Spherical { lo, hi })
    }

    /// Builds a [`JointLimit::Spherical`] from bounds in degrees.
    pub fn spherical_deg(lo: [f64; 3], hi: [f64; 3]) -> Result<Self, LimitError> {
        Self::spherical(
            DVec3::from(lo).map(f64::to_radians),
            DVec3::from(hi).map(f64::to_radians),
        )
    }

    /// The feasible rotation this limit assigns to `q`: `q` itself when feasible.
    ///
    /// Axial: the closest rotation about the hinge (its twist, then the nearer end of the
    /// range). Conic: the swing is shortened along its own great circle to the cone and the
    /// twist clamped to its range. Spherical: the rotation vector is clamped to the box.
    /// Projection is idempotent.
    pub fn project(&self, q: DQuat) -> DQuat {
        let q = quat::normalize_or_identity(q);
        match *self {
            JointLimit::Axial { axis, min, max } => {
                let axis = safe_axis(axis);
                let twist = quat::twist_angle(q, axis);
                let swing_free = quat::rotation_angle(quat::swing_twist(q, axis).0) < 1e-12;
                if swing_free && twist >= min && twist <= max {
                    return q;
                }
                quat::from_axis_angle(axis, clamp_angle(twist, min, max))
            }
            JointLimit::Conic {
                axis,
                half_angle,
                twist,
            } => {
                let axis = safe_axis(axis);
                let (swing, tw) = quat::swing_twist(q, axis);
                let swing_angle = quat::rotation_angle(swing);
                let twist_angle = quat::twist_angle(tw, axis);
                let twist_ok = twist.is_none_or(|(lo, hi)| twist_angle >= lo && twist_angle <= hi);
                if swing_angle <= half_angle && twist_ok {
                    return q;
                }
                let swing = if swing_angle > half_angle {
                    let dir = swing.xyz().normalize_or_zero();
                    quat::from_axis_angle(dir, half_angle.max(0.0))
                } else {
                    swing
                };
                let tw = match twist {
                    Some((lo, hi)) => quat::from_axis_angle(axis, clamp_angle(twist_angle, lo, hi)),
                    None => tw,
                };
                (swing * tw).normalize()
            }
            JointLimit::Spherical { lo, hi } => {
                let v = quat::log(q);
                let clamped = v.max(lo).min(hi);
                if clamped == v { q } else { quat::exp(clamped) }
            }
        }
    }

    /// How far `q` is outside the limit: the geodesic angle (radians) to [`Self::project`].
    pub fn violation(&self, q: DQuat) -> f64 {
        quat::geodesic_angle(quat::normalize_or_identity(q), self.project(q))
    }

    /// `violation(q) <= tol`.
    pub fn is_satisfied(&self, q: DQuat, tol: f64) -> bool {
        self.violation(q) <= tol
    }

    /// The same limit for the mirror-image joint (reflection `x ↦ −x`, e.g. left → right).
    /// A rotation vector `(x, y, z)` mirrors to `(x, −y, −z)`.
    pub fn mirrored_x(&self) -> Self {
        let mirror_axis = |a: DVec3| DVec3::new(a.x, -a.y, -a.z);
        match *self {
            JointLimit::Axial { axis, min, max } => JointLimit::Axial {
                axis: mirror_axis(axis),
                min,
                max,
            },
            JointLimit::Conic {
                axis,
                half_angle,
                twist,
            } => JointLimit::Conic {
                axis: mirror_axis(axis),
                half_angle,
                twist,
            },
            JointLimit::Spherical { lo, hi } => JointLimit::Spherical {
                lo: DVec3::new(lo.x, -hi.y, -hi.z),
                hi: DVec3::new(hi.x, -lo.y, -lo.z),
            },
        }
    }
}

/// Limits for every joint of a skeleton (`None` = unconstrained).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct JointLimits {
    pub per_joint: Vec<Option<JointLimit>>,
}

impl JointLimits {
    /// No limits on any of `joint_count` joints.
    pub fn unconstrained(joint_count: usize) -> Self {
        Self {
            per_joint: vec![None; joint_count],
        }
    }

    /// Plausible anatomical limits for the CMU MotionBuilder-friendly 31-joint skeleton
    /// (world-aligned rest frames, body facing +Z). Degrees, left side (right mirrored);
    /// boxes bound the rotation vector `(x flex, y turn, z side-bend)`:
    ///
    /// | joint | limit |
    /// |---|---|
    /// | Hips | free |
    /// | L/RHipJoint | box ±5 |
    /// | Left/RightUpLeg | cone 100 about the thigh, twist ±45 |
    /// | Left/RightLeg (knee) | hinge about `+Z × shin`, −5..150 |
    /// | Left/RightFoot | box x −20..50, y ±25, z ±25 |
    /// | Left/RightToeBase | hinge about X, −60..40 |
    /// | LowerBack, Spine, Spine1 | box x −15..30, y ±20, z ±15 |
    /// | Neck, Neck1 | box x −25..35, y ±35, z ±20 |
    /// | Head | box x ±25, y ±30, z ±20 |
    /// | Left/RightShoulder | box x ±10, y ±20, z −10..30 |
    /// | Left/RightArm | cone 110 about the upper arm, twist ±90 |
    /// | Left/RightForeArm (elbow) | hinge about `forearm × +Z`, −5..150 |
    /// | Left/RightHand | box x ±80, y ±30, z ±70 |
    /// | Left/RightFingerBase | box x ±10, y ±10, z ±20 |
    /// | Left/RightHandFinger1 (also `…HandIndex1`, `L/RFingers`) | box x ±10, y ±15, z ±60 |
    /// | L/RThumb | box ±30 |
    ///
    /// Joints with other names stay unconstrained.
    pub fn human_default(skeleton: &Skeleton) -> Self {
        human::human_default(skeleton)
    }

    /// `(joint name, limit description)` for every joint [`Self::human_default`] knows.
    pub fn human_default_table() -> Vec<(&'static str, String)> {
        human::describe()
    }

    pub fn get(&self, joint: usize) -> Option<&JointLimit> {
        self.per_joint.get(joint).and_then(Option::as_ref)
    }

    /// Projects the rotation of `joint` (identity when it has no limit).
    pub fn project_joint(&self, joint: usize, q: DQuat) -> DQuat {
        match self.get(joint) {
            Some(limit) => limit.project(q),
            None => q,
        }
    }

    /// Replaces every limited joint rotation of `pose` by its projection.
    pub fn project_pose(&self, pose: &mut Pose) {
        for (q, limit) in pose.rotations.iter_mut().zip(&self.per_joint) {
            if let Some(limit) = limit {
                *q = limit.project(*q);
            }
        }
    }

    /// Sum of per-joint violations (radians) of `pose`; a penalty for optimisers.
    pub fn pose_violation(&self, pose: &Pose) -> f64 {
        pose.rotations
            .iter()
            .zip(&self.per_joint)
            .filter_map(|(q, limit)| limit.as_ref().map(|l| l.violation(*q)))
            .sum()
    }

    /// Whether every limited joint of `pose` is within `tol` radians of its feasible set.
    pub fn is_pose_satisfied(&self, pose: &Pose, tol: f64) -> bool {
        pose.rotations
            .iter()
            .zip(&self.per_joint)
            .all(|(q, limit)| limit.as_ref().is_none_or(|l| l.is_satisfied(*q, tol)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hinge_clamps_to_nearer_end() {
        let knee = JointLimit::axial(DVec3::X, 0.0, 150f64.to_radians()).unwrap();
        let q = DQuat::from_rotation_x(-0.3);
        assert!(quat::geodesic_angle(knee.project(q), DQuat::IDENTITY) < 1e-12);
        assert!((knee.violation(q) - 0.3).abs() < 1e-12);
        let q = DQuat::from_rotation_x(1.0);
        assert_eq!(knee.project(q), q);
        // A swing about Y is removed entirely.
        let q = DQuat::from_rotation_y(0.2) * DQuat::from_rotation_x(1.0);
        let p = knee.project(q);
        assert!(quat::geodesic_angle(p, DQuat::from_rotation_x(1.0)) < 1e-9);
    }

    #[test]
    fn cone_shortens_swing() {
        let cone = JointLimit::conic(DVec3::Y, 0.5, None).unwrap();
        let q = DQuat::from_rotation_z(0.9);
        let p = cone.project(q);
        assert!(quat::geodesic_angle(p, DQuat::from_rotation_z(0.5)) < 1e-12);
    }

    #[test]
    fn box_clamps_rotation_vector() {
        let lim = JointLimit::spherical_deg([-10.0, -20.0, -30.0], [10.0, 20.0, 30.0]).unwrap();
        let q = quat::exp(DVec3::new(0.5, 0.1, 0.0));
        let v = quat::log(lim.project(q));
        assert!((v - DVec3::new(10f64.to_radians(), 0.1, 0.0)).length() < 1e-12);
    }

    #[test]
    fn bad_limits_rejected() {
        assert!(JointLimit::axial(DVec3::ZERO, 0.0, 1.0).is_err());
        assert!(JointLimit::axial(DVec3::X, 1.0, 0.0).is_err());
        assert!(JointLimit::conic(DVec3::X, 4.0, None).is_err());
        assert!(JointLimit::spherical(DVec3::splat(-2.0), DVec3::splat(2.0)).is_err());
    }
}
