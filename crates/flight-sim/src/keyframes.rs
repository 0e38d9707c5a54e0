//! Keyframe animations (§5.3.1): target poses held for one control step each (0.2 s in the
//! thesis), looping. JSON: `{"creature", "name", "frame_time", "poses": [{joint: values}]}` with
//! one angle per revolute DoF, two for universal joints and a rotation vector for ball joints.

use crate::aba::set_quat;
use crate::model::{JointKind, Model};
use crate::sim::State;
use nalgebra::{DVector, UnitQuaternion, Vector3};
use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::Path;

/// Errors while reading keyframes.
#[derive(Debug, thiserror::Error)]
pub enum KeyframeError {
    #[error("{file}: cannot read: {source}")]
    Io {
        file: String,
        source: std::io::Error,
    },
    #[error("{file}: JSON error at line {line}, column {column}: {message}")]
    Json {
        file: String,
        line: usize,
        column: usize,
        message: String,
    },
    #[error("{file}: poses[{pose}].{joint}: {message}")]
    Pose {
        file: String,
        pose: usize,
        joint: String,
        message: String,
    },
    #[error("{file}: {message}")]
    File { file: String, message: String },
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct KeyframeSpec {
    creature: String,
    name: String,
    #[serde(default = "default_frame_time")]
    frame_time: f64,
    #[serde(default)]
    initial_velocity: Option<[f64; 3]>,
    poses: Vec<BTreeMap<String, Vec<f64>>>,
}

fn default_frame_time() -> f64 {
    0.2
}

/// A validated keyframe animation as servo targets in the layout of q.
#[derive(Debug, Clone, PartialEq)]
pub struct Keyframes {
    pub creature: String,
    pub name: String,
    /// Seconds each pose is held.
    pub frame_time: f64,
    pub targets: Vec<DVector<f64>>,
    /// World velocity of the creature at the start (the animation's initial state s0, §5.3.2):
    /// every body translates with it, joints at rest. Zero when the file gives none.
    pub initial_velocity: Vector3<f64>,
}

impl Keyframes {
    /// Reads keyframes for `model` from a file.
    pub fn load(path: &Path, model: &Model) -> Result<Keyframes, KeyframeError> {
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|source| KeyframeError::Io {
            file: file.clone(),
            source,
        })?;
        Keyframes::from_json(&text, &file, model)
    }

    /// Parses keyframe JSON for `model`; `file` names the source in errors.
    pub fn from_json(text: &str, file: &str, model: &Model) -> Result<Keyframes, KeyframeError> {
        let spec: KeyframeSpec = serde_json::from_str(text).map_err(|e| KeyframeError::Json {
            file: file.to_string(),
            line: e.line(),
            column: e.column(),
            message: e.to_string(),
        })?;
        let ferr = |message: String| KeyframeError::File {
            file: file.to_string(),
            message,
        };
        if spec.creature != model.name {
            return Err(ferr(format!(
                "keyframes are for creature `{}`, not `{}`",
                spec.creature, model.name
            )));
        }
        if spec.poses.is_empty() {
            return Err(ferr("`poses` is empty: expected at least one pose".into()));
        }
        if !(spec.frame_time > 0.0) {
            return Err(ferr(format!(
                "frame_time must be > 0, got {}",
                spec.frame_time
            )));
        }
        let initial_velocity = match spec.initial_velocity {
            None => Vector3::zeros(),
            Some(v) if v.iter().all(|x| x.is_finite()) => Vector3::new(v[0], v[1], v[2]),
            Some(v) => {
                return Err(ferr(format!(
                    "initial_velocity: expected three finite numbers, got {v:?}"
                )));
            }
        };
        let zero = State::zero(model).q;
        let mut targets = Vec::with_capacity(spec.poses.len());
        for (p, pose) in spec.poses.iter().enumerate() {
            let mut q = zero.clone();
            for (joint, values) in pose {
                let perr = |message: String| KeyframeError::Pose {
                    file: file.to_string(),
                    pose: p,
                    joint: joint.clone(),
                    message,
                };
                let b = model
                    .body_index(joint)
                    .map(|i| &model.bodies[i])
                    .ok_or_else(|| perr("no body of this name in the creature".into()))?;
                let expected = match b.joint.kind {
                    JointKind::Revolute { .. } => 1,
                    JointKind::Universal { .. } => 2,
                    JointKind::Ball => 3,
                    JointKind::Free | JointKind::Fixed => 0,
                };
                if expected == 0 || !b.joint.actuated {
                    return Err(perr(format!(
                        "the {} joint of this body is not actuated",
                        b.joint.kind.name()
                    )));
                }
                if values.len() != expected || values.iter().any(|v| !v.is_finite()) {
                    return Err(perr(format!(
                        "expected {expected} finite values for a {} joint, got {:?}",
                        b.joint.kind.name(),
                        values
                    )));
                }
                match b.joint.kind {
                    JointKind::Ball => {
                        let r = UnitQuaternion::from_scaled_axis(Vector3::new(
                            values[0], values[1], values[2],
                        ));
                        set_quat(q.as_mut_slice(), b.q_index, &r);
                    }
                    _ => {
                        for (k, v) in values.iter().enumerate() {
                            q[b.q_index + k] = *v;
                        }
                    }
                }
            }
            targets.push(q);
        }
        Ok(Keyframes {
            creature: spec.creature,
            name: spec.name,
            frame_time: spec.frame_time,
            targets,
            initial_velocity,
        })
    }

    /// The initial state s0 of the animation: the zero pose with the first pose's joint angles
    /// and every body moving with [`Keyframes::initial_velocity`] (root at rest orientation).
    pub fn initial_state(&self, model: &Model) -> State {
        let mut s = State::zero(model);
        if let Some(first) = self.targets.first() {
            for b in model.bodies.iter().filter(|b| b.joint.actuated) {
                let (qi, n) = (b.q_index, b.joint.kind.nq());
                s.q.as_mut_slice()[qi..qi + n].copy_from_slice(&first.as_slice()[qi..qi + n]);
            }
        }
        if let Some(b) = model.bodies.first()
            && b.joint.kind == JointKind::Free
        {
            // Free-joint velocity is (body angular; body linear); the root starts unrotated.
            for k in 0..3 {
                s.v[b.v_index + 3 + k] = self.initial_velocity[k];
            }
        }
        s
    }

    /// Target held at time `t` (looping).
    pub fn target_at(&self, t: f64) -> &DVector<f64> {
        let n = self.targets.len();
        let k = ((t / self.frame_time).floor().max(0.0) as usize) % n;
        &self.targets[k]
    }

    /// Duration of one loop.
    pub fn duration(&self) -> f64 {
        self.frame_time * self.targets.len() as f64
    }
}
