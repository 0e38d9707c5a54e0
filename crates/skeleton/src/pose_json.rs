//! A small JSON format for hand-written poses (`choreo silhouette --pose-json`).
//!
//! ```json
//! { "root_translation": [0, 0, 0],
//!   "joints": { "LeftArm":  { "axis": [0, 0, 1], "degrees": 40 },
//!               "RightArm": { "quat_xyzw": [0, 0, -0.342, 0.940] } } }
//! ```
//! Every named joint's local rotation replaces the base pose's; unnamed joints keep theirs.

use crate::{Pose, Skeleton};
use glam::{DQuat, DVec3};
use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::Path;

#[derive(Debug, thiserror::Error)]
pub enum PoseJsonError {
    #[error("{source_name}: cannot read: {error}")]
    Io {
        source_name: String,
        error: std::io::Error,
    },
    #[error("{source_name}:{line}:{column}: {message}")]
    Syntax {
        source_name: String,
        line: usize,
        column: usize,
        message: String,
    },
    #[error("{source_name}: joints.{joint}: no joint of that name in the skeleton")]
    UnknownJoint { source_name: String, joint: String },
    #[error("{source_name}: {place}: {expected}")]
    Invalid {
        source_name: String,
        place: String,
        expected: String,
    },
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct PoseFile {
    #[serde(default)]
    root_translation: Option<[f64; 3]>,
    #[serde(default)]
    joints: BTreeMap<String, JointRotation>,
}

#[derive(Deserialize)]
#[serde(untagged, deny_unknown_fields)]
enum JointRotation {
    AxisAngle { axis: [f64; 3], degrees: f64 },
    Quaternion { quat_xyzw: [f64; 4] },
}

/// Reads a pose file and applies it on top of `base`.
pub fn read_pose_json(
    path: &Path,
    skeleton: &Skeleton,
    base: &Pose,
) -> Result<Pose, PoseJsonError> {
    let source_name = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|error| PoseJsonError::Io {
        source_name: source_name.clone(),
        error,
    })?;
    parse_pose_json(&text, &source_name, skeleton, base)
}

/// Parses pose JSON text (`source_name` is used in messages) and applies it on top of `base`.
pub fn parse_pose_json(
    text: &str,
    source_name: &str,
    skeleton: &Skeleton,
    base: &Pose,
) -> Result<Pose, PoseJsonError> {
    let file: PoseFile = serde_json::from_str(text).map_err(|e| PoseJsonError::Syntax {
        source_name: source_name.to_owned(),
        line: e.line(),
        column: e.column(),
        message: e.to_string(),
    })?;
    let invalid = |place: String, expected: &str| PoseJsonError::Invalid {
        source_name: source_name.to_owned(),
        place,
        expected: expected.to_owned(),
    };
    let mut pose = base.clone();
    pose.rotations.resize(skeleton.len(), DQuat::IDENTITY);
    if let Some(t) = file.root_translation {
        let t = DVec3::from_array(t);
        if !t.is_finite() {
            return Err(invalid("root_translation".into(), "three finite numbers"));
        }
        pose.root_translation = t;
    }
    for (name, rotation) in file.joints {
        let index = skeleton
            .find(&name)
            .ok_or_else(|| PoseJsonError::UnknownJoint {
                source_name: source_name.to_owned(),
                joint: name.clone(),
            })?;
        let q = match rotation {
            JointRotation::AxisAngle { axis, degrees } => {
                let axis = DVec3::from_array(axis);
                if !axis.is_finite() || axis.length_squared() < 1e-24 || !degrees.is_finite() {
                    return Err(invalid(
                        format!("joints.{name}"),
                        "a finite non-zero axis and finite degrees",
                    ));
                }
                DQuat::from_axis_angle(axis.normalize(), degrees.to_radians())
            }
            JointRotation::Quaternion { quat_xyzw } => {
                let q = DQuat::from_array(quat_xyzw);
                if !q.is_finite() || q.length_squared() < 1e-24 {
                    return Err(invalid(
                        format!("joints.{name}.quat_xyzw"),
                        "four finite numbers, not all zero",
                    ));
                }
                q.normalize()
            }
        };
        pose.rotations[index] = q;
    }
    Ok(pose)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Joint;

    fn two_joints() -> Skeleton {
        Skeleton::new(vec![
            Joint {
                name: "Hips".into(),
                parent: None,
                offset: DVec3::ZERO,
                end_site: None,
            },
            Joint {
                name: "LeftArm".into(),
                parent: Some(0),
                offset: DVec3::X,
                end_site: None,
            },
        ])
        .unwrap()
    }

    #[test]
    fn axis_angle_and_quaternion_set_the_named_joint() {
        let skel = two_joints();
        let text =
            r#"{"root_translation":[1,2,3],"joints":{"LeftArm":{"axis":[0,0,2],"degrees":90}}}"#;
        let pose = parse_pose_json(text, "p.json", &skel, &Pose::identity(2)).unwrap();
        assert_eq!(pose.root_translation, DVec3::new(1.0, 2.0, 3.0));
        let moved = pose.rotations[1] * DVec3::X;
        assert!((moved - DVec3::Y).length() < 1e-12, "{moved}");
        assert_eq!(pose.rotations[0], DQuat::IDENTITY);
    }

    #[test]
    fn errors_name_the_file_and_place() {
        let skel = two_joints();
        let base = Pose::identity(2);
        let e = parse_pose_json(
            r#"{"joints":{"Nose":{"axis":[0,0,1],"degrees":1}}}"#,
            "p.json",
            &skel,
            &base,
        )
        .unwrap_err();
        assert_eq!(
            e.to_string(),
            "p.json: joints.Nose: no joint of that name in the skeleton"
        );
        let e = parse_pose_json(
            r#"{"joints":{"LeftArm":{"axis":[0,0,0],"degrees":1}}}"#,
            "p.json",
            &skel,
            &base,
        )
        .unwrap_err();
        assert!(e.to_string().contains("joints.LeftArm"), "{e}");
        let e = parse_pose_json("{\n  \"joints\": [", "p.json", &skel, &base).unwrap_err();
        assert!(matches!(e, PoseJsonError::Syntax { line: 2, .. }), "{e}");
    }
}
