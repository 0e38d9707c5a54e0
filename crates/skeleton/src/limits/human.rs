//! Default anatomical limits for the CMU MotionBuilder-friendly 31-joint skeleton.
//!
//! Rest frames are world-aligned (identity rest rotations, Y up, the body faces +Z). Rotation
//! vector components: x flexes forward (toes/fingers down), y turns about the vertical, z bends
//! sideways. Ranges are written for the left side; right joints use the mirror image.

use super::{JointLimit, JointLimits};
use crate::Skeleton;
use glam::DVec3;

/// How a joint's limit is built.
#[derive(Clone, Copy)]
enum Spec {
    /// Hinge about `forward × bone` (knee: flexion swings the child backwards), or
    /// `bone × forward` when `flip` (elbow: the forearm swings forwards); `fallback` is the
    /// left-side axis when the joint has no bone.
    BoneHinge {
        flip: bool,
        fallback: DVec3,
        deg: (f64, f64),
    },
    /// Hinge about a fixed left-side axis.
    Hinge { axis: DVec3, deg: (f64, f64) },
    /// Swing cone about the rest bone direction, twist range about it.
    Cone {
        half_deg: f64,
        twist_deg: (f64, f64),
    },
    /// Box on the rotation vector, degrees, left side.
    Box { lo: [f64; 3], hi: [f64; 3] },
}

struct Entry {
    left: &'static [&'static str],
    right: &'static [&'static str],
    spec: Spec,
}

const TABLE: &[Entry] = &[
    Entry {
        left: &["LHipJoint"],
        right: &["RHipJoint"],
        spec: Spec::Box {
            lo: [-5.0, -5.0, -5.0],
            hi: [5.0, 5.0, 5.0],
        },
    },
    Entry {
        left: &["LeftUpLeg"],
        right: &["RightUpLeg"],
        spec: Spec::Cone {
            half_deg: 100.0,
            twist_deg: (-45.0, 45.0),
        },
    },
    Entry {
        left: &["LeftLeg"],
        right: &["RightLeg"],
        spec: Spec::BoneHinge {
            flip: false,
            fallback: DVec3::X,
            deg: (-5.0, 150.0),
        },
    },
    Entry {
        left: &["LeftFoot"],
        right: &["RightFoot"],
        spec: Spec::Box {
            lo: [-20.0, -25.0, -25.0],
            hi: [50.0, 25.0, 25.0],
        },
    },
    Entry {
        left: &["LeftToeBase"],
        right: &["RightToeBase"],
        spec: Spec::Hinge {
            axis: DVec3::X,
            deg: (-60.0, 40.0),
        },
    },
    Entry {
        left: &["LowerBack", "Spine", "Spine1"],
        right: &[],
        spec: Spec::Box {
            lo: [-15.0, -20.0, -15.0],
            hi: [30.0, 20.0, 15.0],
        },
    },
    Entry {
        left: &["Neck", "Neck1"],
        right: &[],
        spec: Spec::Box {
            lo: [-25.0, -35.0, -20.0],
            hi: [35.0, 35.0, 20.0],
        },
    },
    Entry {
        left: &["Head"],
        right: &[],
        spec: Spec::Box {
            lo: [-25.0, -30.0, -20.0],
            hi: [25.0, 30.0, 20.0],
        },
    },
    Entry {
        left: &["LeftShoulder"],
        right: &["RightShoulder"],
        spec: Spec::Box {
            lo: [-10.0, -20.0, -10.0],
            hi: [10.0, 20.0, 30.0],
        },
    },
    Entry {
        left: &["LeftArm"],
        right: &["RightArm"],
        spec: Spec::Cone {
            half_deg: 110.0,
            twist_deg: (-90.0, 90.0),
        },
    },
    Entry {
        left: &["LeftForeArm"],
        right: &["RightForeArm"],
        spec: Spec::BoneHinge {
            flip: true,
            fallback: DVec3::NEG_Y,
            deg: (-5.0, 150.0),
        },
    },
    Entry {
        left: &["LeftHand"],
        right: &["RightHand"],
        spec: Spec::Box {
            lo: [-80.0, -30.0, -70.0],
            hi: [80.0, 30.0, 70.0],
        },
    },
    Entry {
        left: &["LeftFingerBase"],
        right: &["RightFingerBase"],
        spec: Spec::Box {
            lo: [-10.0, -10.0, -20.0],
            hi: [10.0, 10.0, 20.0],
        },
    },
    Entry {
        left: &["LeftHandFinger1", "LeftHandIndex1", "LFingers"],
        right: &["RightHandFinger1", "RightHandIndex1", "RFingers"],
        spec: Spec::Box {
            lo: [-10.0, -15.0, -60.0],
            hi: [10.0, 15.0, 60.0],
        },
    },
    Entry {
        left: &["LThumb"],
        right: &["RThumb"],
        spec: Spec::Box {
            lo: [-30.0, -30.0, -30.0],
            hi: [30.0, 30.0, 30.0],
        },
    },
];

/// Unit direction of the joint's bone at rest: its first child with a non-zero offset, else its
/// end site.
fn bone_direction(skeleton: &Skeleton, joint: usize) -> Option<DVec3> {
    skeleton
        .children(joint)
        .filter_map(|c| skeleton.joint(c).map(|j| j.offset))
        .chain(skeleton.joint(joint).and_then(|j| j.end_site))
        .find(|d| d.length() > 1e-9)
        .map(DVec3::normalize)
}

fn mirror(v: DVec3) -> DVec3 {
    DVec3::new(v.x, -v.y, -v.z)
}

fn build(spec: Spec, skeleton: &Skeleton, joint: usize, right: bool) -> Option<JointLimit> {
    let side = |v: DVec3| if right { mirror(v) } else { v };
    let limit = match spec {
        Spec::BoneHinge {
            flip,
            fallback,
            deg,
        } => {
            let axis = bone_direction(skeleton, joint)
                .map(|d| {
                    if flip {
                        d.cross(DVec3::Z)
                    } else {
                        DVec3::Z.cross(d)
                    }
                })
                .filter(|a| a.length() > 1e-6)
                .unwrap_or_else(|| side(fallback));
            JointLimit::axial(axis, deg.0.to_radians(), deg.1.to_radians())
        }
        Spec::Hinge { axis, deg } => {
            JointLimit::axial(side(axis), deg.0.to_radians(), deg.1.to_radians())
        }
        Spec::Cone {
            half_deg,
            twist_deg,
        } => {
            let axis = bone_direction(skeleton, joint)?;
            JointLimit::conic(
                axis,
                half_deg.to_radians(),
                Some((twist_deg.0.to_radians(), twist_deg.1.to_radians())),
            )
        }
        Spec::Box { lo, hi } => {
            let left = JointLimit::spherical_deg(lo, hi);
            if right {
                left.map(|l| l.mirrored_x())
            } else {
                left
            }
        }
    };
    limit.ok()
}

pub(super) fn human_default(skeleton: &Skeleton) -> JointLimits {
    let mut limits = JointLimits::unconstrained(skeleton.len());
    for entry in TABLE {
        for (names, right) in [(entry.left, false), (entry.right, true)] {
            for name in names {
                if let Some(j) = skeleton.find(name)
                    && let Some(slot) = limits.per_joint.get_mut(j)
                {
                    *slot = build(entry.spec, skeleton, j, right);
                }
            }
        }
    }
    limits
}

pub(super) fn describe() -> Vec<(&'static str, String)> {
    let mut rows = Vec::new();
    for entry in TABLE {
        let text = match entry.spec {
            Spec::BoneHinge { flip, deg, .. } => format!(
                "hinge about {} , {}°..{}°",
                if flip {
                    "bone × forward"
                } else {
                    "forward × bone"
                },
                deg.0,
                deg.1
            ),
            Spec::Hinge { axis, deg } => format!("hinge about {axis:?}, {}°..{}°", deg.0, deg.1),
            Spec::Cone {
                half_deg,
                twist_deg,
            } => format!(
                "cone {half_deg}° about the bone, twist {}°..{}°",
                twist_deg.0, twist_deg.1
            ),
            Spec::Box { lo, hi } => format!("rotation-vector box {lo:?}°..{hi:?}° (left side)"),
        };
        for name in entry.left.iter().chain(entry.right) {
            rows.push((*name, text.clone()));
        }
    }
    rows
}
