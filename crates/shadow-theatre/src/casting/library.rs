//! A library of canonical stage poses (the actors' vocabulary of Strategy 2–4: arms spread,
//! raised or bent, trunk leaning, legs apart, lifted or squatting), seen from the front or
//! from the side, as joint coordinates of the [`PoseSpace`].

use std::f64::consts::{FRAC_PI_2, PI};

use glam::DQuat;

use crate::actor::{FREE_JOINTS, ROOT_DIMS};

/// One canonical pose: the free-joint coordinates and the heading it is meant to be seen at.
#[derive(Clone, Debug, PartialEq)]
pub struct LibraryPose {
    pub name: String,
    /// Heading (yaw, radians): π faces the screen, ±π/2 shows the side.
    pub yaw: f64,
    /// Coordinates of the free joints (the actor's coordinates after the root's).
    pub joints: Vec<f64>,
}

impl LibraryPose {
    /// The actor coordinates of this pose at floor point `(x, z)`.
    pub fn params(&self, x: f64, z: f64) -> Vec<f64> {
        let mut v = Vec::with_capacity(ROOT_DIMS + self.joints.len());
        v.extend([x, z, self.yaw]);
        v.extend_from_slice(&self.joints);
        v
    }
}

/// Joint rotations in degrees about the body axes (x flexes forward, y turns, z bends toward
/// the body's right for the spine; left limbs raise outwards with +z).
#[derive(Clone, Default)]
struct Spec {
    name: String,
    rotations: Vec<(&'static str, DQuat)>,
}

impl Spec {
    fn with(mut self, part: &str, joint: &'static str, q: DQuat) -> Self {
        if !part.is_empty() {
            if !self.name.is_empty() {
                self.name.push(' ');
            }
            self.name.push_str(part);
        }
        self.rotations.push((joint, q));
        self
    }

    fn joints(&self) -> Vec<f64> {
        let mut v = vec![0.0; 3 * FREE_JOINTS.len()];
        for (joint, q) in &self.rotations {
            if let Some(k) = FREE_JOINTS.iter().position(|n| n == joint)
                && let Some(slot) = v.get_mut(3 * k..3 * k + 3)
            {
                let r = q.normalize().to_scaled_axis();
                slot.copy_from_slice(&r.to_array());
            }
        }
        v
    }
}

fn rz(deg: f64) -> DQuat {
    DQuat::from_rotation_z(deg.to_radians())
}
fn rx(deg: f64) -> DQuat {
    DQuat::from_rotation_x(deg.to_radians())
}
fn ry(deg: f64) -> DQuat {
    DQuat::from_rotation_y(deg.to_radians())
}

/// Abduction of the rest arm (which hangs ≈ 50° below horizontal): −35 hangs, 50 is a T.
const FRONT_ARMS: [(&str, f64); 5] = [
    ("down", -25.0),
    ("low", 10.0),
    ("out", 50.0),
    ("high", 95.0),
    ("up", 140.0),
];

/// Arms swung in the sagittal plane (after hanging them down): seen from the side.
const SIDE_ARMS: [(&str, f64); 4] = [
    ("hang", 0.0),
    ("fore", -90.0),
    ("up", -160.0),
    ("back", 35.0),
];

fn front_poses() -> Vec<Spec> {
    let mut out = Vec::new();
    for (ln, la) in FRONT_ARMS {
        for (rn, ra) in FRONT_ARMS {
            for (tn, lean) in [("", 0.0), ("lean-r", 12.0), ("lean-l", -12.0)] {
                let arms = Spec::default()
                    .with(&format!("L{ln}"), "LeftArm", rz(la))
                    .with(&format!("R{rn}"), "RightArm", rz(-ra))
                    .with(tn, "LowerBack", rz(lean))
                    .with("", "Spine1", rz(lean));
                let legs: [Spec; 5] = [
                    arms.clone(),
                    arms.clone().with("wide", "LeftUpLeg", rz(20.0)).with(
                        "",
                        "RightUpLeg",
                        rz(-20.0),
                    ),
                    arms.clone().with("Lkick", "LeftUpLeg", rz(55.0)),
                    arms.clone().with("Rkick", "RightUpLeg", rz(-55.0)),
                    arms.clone()
                        .with("squat", "LeftUpLeg", rx(-75.0))
                        .with("", "RightUpLeg", rx(-75.0))
                        .with("", "LeftLeg", rx(95.0))
                        .with("", "RightLeg", rx(95.0)),
                ];
                out.extend(legs);
            }
        }
    }
    out
}

fn side_poses() -> Vec<Spec> {
    let mut out = Vec::new();
    for (ln, la) in SIDE_ARMS {
        for (rn, ra) in SIDE_ARMS {
            for (tn, bend) in [("", 0.0), ("bow", 8.0), ("bend", 16.0)] {
                let arms = Spec::default()
                    .with(&format!("L{ln}"), "LeftArm", rx(la) * rz(-25.0))
                    .with(&format!("R{rn}"), "RightArm", rx(ra) * rz(25.0))
                    .with(tn, "LowerBack", rx(bend))
                    .with("", "Spine1", rx(bend));
                let legs: [Spec; 4] = [
                    arms.clone(),
                    arms.clone().with("stride", "LeftUpLeg", rx(-30.0)).with(
                        "",
                        "RightUpLeg",
                        rx(25.0),
                    ),
                    arms.clone().with("Llift", "LeftUpLeg", rx(-80.0)),
                    arms.clone().with("Rback", "RightUpLeg", rx(60.0)),
                ];
                out.extend(legs);
            }
        }
    }
    out
}

/// The canonical poses: front views facing the screen and side views with the head turned
/// toward it (so the viewing cone of Eq. 3.5 still reaches the screen).
pub fn canonical_poses() -> Vec<LibraryPose> {
    let mut out: Vec<LibraryPose> = front_poses()
        .into_iter()
        .map(|s| LibraryPose {
            name: format!("front {}", s.name),
            yaw: PI,
            joints: s.joints(),
        })
        .collect();
    for (side, yaw, turn) in [("side-a", FRAC_PI_2, 1.0), ("side-b", -FRAC_PI_2, -1.0)] {
        out.extend(side_poses().into_iter().map(|s| {
            let s = s
                .with("", "Neck", ry(35.0 * turn))
                .with("", "Head", ry(30.0 * turn));
            LibraryPose {
                name: format!("{side} {}", s.name),
                yaw,
                joints: s.joints(),
            }
        }));
    }
    out
}
