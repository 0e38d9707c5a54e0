//! A library of canonical stage poses (the actors' vocabulary of Strategy 2–4: arms spread,
//! raised or bent, trunk leaning, legs apart, lifted or squatting), seen from the front or
//! from the side, as joint coordinates of the [`PoseSpace`]; plus the low and non-standing
//! families of the thesis' solutions (§3.3): deep squats, kneeling on one or both knees,
//! sitting on the floor, bending forward at the hips and lying down.
//!
//! [`PoseSpace`]: crate::actor::PoseSpace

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

/// Arm pairs (left, right abduction as in [`FRONT_ARMS`]) of the tilted front poses.
const TILT_ARMS: [(&str, f64, f64); 5] = [
    ("Lup Rup", 140.0, 140.0),
    ("Lup Rhigh", 140.0, 95.0),
    ("Lhigh Rup", 95.0, 140.0),
    ("Lup Rout", 140.0, 50.0),
    ("Lout Rup", 50.0, 140.0),
];

/// Front views tilted far to one side, a diagonal bar from the feet to the raised hands (the
/// flanks of a V): the pelvis tilts (the free root rotation) with the legs turned back
/// upright, the spine bends further the same way, and a leg may swing out the other way
/// as a counterweight.
fn tilted_front_poses() -> Vec<Spec> {
    let mut out = Vec::new();
    for side in [1.0, -1.0] {
        for tilt in [15.0, 30.0] {
            for (an, la, ra) in TILT_ARMS {
                let name = format!("tilt{}{tilt:.0}", if side > 0.0 { "-r" } else { "-l" });
                let body = Spec::default()
                    .with(an, "LeftArm", rz(la))
                    .with("", "RightArm", rz(-ra))
                    .with(&name, "Hips", rz(side * tilt))
                    .with("", "LowerBack", rz(side * 15.0))
                    .with("", "Spine1", rz(side * 15.0));
                for (kn, left, right) in
                    [("", 0.0, 0.0), ("Lkick", 40.0, 0.0), ("Rkick", 0.0, -40.0)]
                {
                    out.push(
                        body.clone()
                            .with(kn, "LeftUpLeg", rz(-side * tilt + left))
                            .with("", "RightUpLeg", rz(-side * tilt + right)),
                    );
                }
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

/// Arm pairs (left, right abduction as in [`FRONT_ARMS`]) of the low front poses.
const LOW_ARMS: [(&str, f64, f64); 8] = [
    ("Lout Rout", 50.0, 50.0),
    ("Lhigh Rhigh", 95.0, 95.0),
    ("Lup Rup", 140.0, 140.0),
    ("Ldown Rdown", -25.0, -25.0),
    ("Lup Rdown", 140.0, -25.0),
    ("Ldown Rup", -25.0, 140.0),
    ("Lout Rup", 50.0, 140.0),
    ("Lup Rout", 140.0, 50.0),
];

/// Kneeling on one knee: thigh down, shin back along the floor, toes tucked.
const KNEEL_HIP: f64 = 0.0;
const KNEEL_KNEE: f64 = 110.0;

/// Low front views (facing the screen): deep squat, kneeling on both knees or one, sitting on
/// the floor, bowing at the hips, lying on the side along the screen.
fn low_front_poses() -> Vec<Spec> {
    let mut out = Vec::new();
    for (an, la, ra) in LOW_ARMS {
        let arms = Spec::default()
            .with(an, "LeftArm", rz(la))
            .with("", "RightArm", rz(-ra));
        for spread in [0.0, 20.0] {
            let name = if spread > 0.0 {
                "squat-wide"
            } else {
                "squat-deep"
            };
            out.push(
                arms.clone()
                    .with(name, "LeftUpLeg", rz(spread) * rx(-95.0))
                    .with("", "RightUpLeg", rz(-spread) * rx(-95.0))
                    .with("", "LeftLeg", rx(135.0))
                    .with("", "RightLeg", rx(135.0))
                    .with("", "LowerBack", rx(25.0))
                    .with("", "Spine1", rx(25.0)),
            );
            let name = if spread > 0.0 { "kneel-wide" } else { "kneel" };
            out.push(
                arms.clone()
                    .with(name, "LeftUpLeg", rz(spread) * rx(KNEEL_HIP))
                    .with("", "RightUpLeg", rz(-spread) * rx(KNEEL_HIP))
                    .with("", "LeftLeg", rx(KNEEL_KNEE))
                    .with("", "RightLeg", rx(KNEEL_KNEE)),
            );
        }
        // One knee down, the other foot planted ahead.
        for (name, down, up) in [
            (
                "kneel-L",
                ("LeftUpLeg", "LeftLeg"),
                ("RightUpLeg", "RightLeg"),
            ),
            (
                "kneel-R",
                ("RightUpLeg", "RightLeg"),
                ("LeftUpLeg", "LeftLeg"),
            ),
        ] {
            out.push(
                arms.clone()
                    .with(name, down.0, rx(KNEEL_HIP))
                    .with("", down.1, rx(KNEEL_KNEE))
                    .with("", up.0, rx(-95.0))
                    .with("", up.1, rx(95.0)),
            );
        }
        // Sitting on the floor: legs out straight, or knees up.
        out.push(
            arms.clone()
                .with("sit", "LeftUpLeg", rz(15.0) * rx(-90.0))
                .with("", "RightUpLeg", rz(-15.0) * rx(-90.0))
                .with("", "LowerBack", rx(15.0))
                .with("", "Spine1", rx(15.0)),
        );
        out.push(
            arms.clone()
                .with("sit-knees", "LeftUpLeg", rz(20.0) * rx(-100.0))
                .with("", "RightUpLeg", rz(-20.0) * rx(-100.0))
                .with("", "LeftLeg", rx(145.0))
                .with("", "RightLeg", rx(145.0))
                .with("", "LowerBack", rx(10.0)),
        );
        // Bowing at the hips, legs straight.
        out.push(
            arms.clone()
                .with("bow", "Hips", rx(50.0))
                .with("", "LeftUpLeg", rx(-50.0))
                .with("", "RightUpLeg", rx(-50.0)),
        );
    }
    // Lying on the side along the screen (rolled by ±90° at the root): knees drawn forward or
    // legs apart front and back widen the support; the upper arm along the body, raised over
    // the head or resting forward on the floor.
    for (sn, roll) in [("lie-a", 90.0), ("lie-b", -90.0)] {
        for (legn, l_up, l_knee, r_up, r_knee) in [
            ("straight", 0.0, 0.0, 0.0, 0.0),
            ("curled", -60.0, 80.0, -60.0, 80.0),
            ("stride", -50.0, 40.0, 20.0, 30.0),
        ] {
            for (armn, arm) in [("along", -35.0), ("over", 160.0), ("fore", 50.0)] {
                out.push(
                    Spec::default()
                        .with(&format!("{sn} {legn} {armn}"), "Hips", rz(roll))
                        .with("", "LeftUpLeg", rx(l_up))
                        .with("", "LeftLeg", rx(l_knee))
                        .with("", "RightUpLeg", rx(r_up))
                        .with("", "RightLeg", rx(r_knee))
                        .with("", "LeftArm", rz(arm))
                        .with("", "RightArm", rz(-arm)),
                );
            }
        }
    }
    out
}

/// Low side views: bent forward at the hips with the trunk level, lying on the back, sitting; arms as world directions (`0` hangs, `-90` points ahead, `-160` up).
fn low_side_poses() -> Vec<Spec> {
    let mut out = Vec::new();
    // The arm rotation (shoulder frame, after the trunk tilted forward by `tilt`) that points
    // the arm at world angle `world` (degrees ahead of straight down).
    let arm = |side: f64, world: f64, tilt: f64| rx(-(world + tilt)) * rz(-25.0 * side);
    for tilt in [55.0, 80.0] {
        for (legn, fore, back) in [("", 0.0, 0.0), ("stride", -20.0, 20.0)] {
            for (an, l, r) in [
                ("hang", 0.0, 0.0),
                ("reach", 90.0, 90.0),
                ("trunk", 20.0, 70.0),
                ("split", 60.0, -30.0),
            ] {
                out.push(
                    Spec::default()
                        .with(&format!("bend{tilt:.0}"), "Hips", rx(tilt))
                        .with(legn, "LeftUpLeg", rx(-tilt + fore))
                        .with("", "RightUpLeg", rx(-tilt + back))
                        .with(an, "LeftArm", arm(1.0, l, tilt))
                        .with("", "RightArm", arm(-1.0, r, tilt)),
                );
            }
        }
    }
    // Lying on the back (tilted back by 90°): legs flat, knees up, or legs raised.
    for (legn, up, knee) in [
        ("flat", 0.0, 0.0),
        ("knees", -60.0, 100.0),
        ("legs-up", -85.0, 0.0),
    ] {
        for (an, l, r) in [
            ("", 0.0, 0.0),
            ("arms-up", 90.0, 90.0),
            ("arm-up", 90.0, 0.0),
        ] {
            out.push(
                Spec::default()
                    .with(&format!("lie-back {legn}"), "Hips", rx(-90.0))
                    .with("", "LeftUpLeg", rx(up))
                    .with("", "RightUpLeg", rx(up))
                    .with("", "LeftLeg", rx(knee))
                    .with("", "RightLeg", rx(knee))
                    .with(an, "LeftArm", arm(1.0, l, 0.0))
                    .with("", "RightArm", arm(-1.0, r, 0.0)),
            );
        }
    }
    // Sitting on the floor: legs out ahead, or knees up.
    for (legn, up, knee) in [("sit", -90.0, 0.0), ("sit-knees", -100.0, 145.0)] {
        for (an, l, r) in [
            ("", 0.0, 0.0),
            ("reach", 90.0, 90.0),
            ("up", 160.0, 160.0),
            ("split", 160.0, 60.0),
        ] {
            out.push(
                Spec::default()
                    .with(legn, "LeftUpLeg", rx(up))
                    .with("", "RightUpLeg", rx(up))
                    .with("", "LeftLeg", rx(knee))
                    .with("", "RightLeg", rx(knee))
                    .with("", "LowerBack", rx(15.0))
                    .with(an, "LeftArm", arm(1.0, l, 0.0))
                    .with("", "RightArm", arm(-1.0, r, 0.0)),
            );
        }
    }
    out
}

/// The canonical poses: front views facing the screen and side views with the head turned
/// toward it (so the viewing cone of Eq. 3.5 still reaches the screen), for the standing and
/// the low families.
pub fn canonical_poses() -> Vec<LibraryPose> {
    let mut front = front_poses();
    front.extend(tilted_front_poses());
    let mut out = views(front, side_poses());
    out.extend(views(low_front_poses(), low_side_poses()));
    out
}

/// Front sketches facing the screen, then side sketches seen from either side.
fn views(front: Vec<Spec>, side: Vec<Spec>) -> Vec<LibraryPose> {
    let mut out: Vec<LibraryPose> = front
        .into_iter()
        .map(|s| LibraryPose {
            name: format!("front {}", s.name),
            yaw: PI,
            joints: s.joints(),
        })
        .collect();
    for (label, yaw, turn) in [("side-a", FRAC_PI_2, 1.0), ("side-b", -FRAC_PI_2, -1.0)] {
        out.extend(side.iter().cloned().map(|s| {
            let s = s
                .with("", "Neck", ry(35.0 * turn))
                .with("", "Head", ry(30.0 * turn));
            LibraryPose {
                name: format!("{label} {}", s.name),
                yaw,
                joints: s.joints(),
            }
        }));
    }
    out
}
