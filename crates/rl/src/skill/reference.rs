//! Reference trajectories of the base controllers (§5.2.1, Eqs. 5.1–5.4, Fig. 5.2 bottom) and
//! their skill parameters X: amplitudes A_i, offsets C_i and a timewarp T that scales the
//! cycle's duration.

use flight_sim::{JointKind, Model};
use nalgebra::{UnitQuaternion, Vector3};
use std::f64::consts::{FRAC_PI_2, PI};

use super::SkillError;

/// The time profile of one joint angle over the normalized cycle time t ∈ [0, 1).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Profile {
    /// Eqs. 5.1–5.2: A sin(2π/ψ (t − φ) − π/2) + C on [φ, φ + ψ], −A + C elsewhere (a bell
    /// rising from its lower bound and back).
    Bell { phase: f64, width: f64 },
    /// Eq. 5.3: A sin(2πt + π/2) + C (the turtle's dihedral angle).
    Cosine,
    /// Eq. 5.4: A sin(4πt − π/2) + C on [0.5, 1], C before (the turtle's sweep and twist).
    Recovery,
}

impl Profile {
    /// The angle at normalized time `t` for amplitude `a` and offset `c`.
    pub fn angle(self, t: f64, a: f64, c: f64) -> f64 {
        match self {
            Profile::Bell { phase, width } => {
                if (phase..=phase + width).contains(&t) {
                    a * (2.0 * PI / width * (t - phase) - FRAC_PI_2).sin() + c
                } else {
                    -a + c
                }
            }
            Profile::Cosine => a * (2.0 * PI * t + FRAC_PI_2).sin() + c,
            Profile::Recovery => {
                if t >= 0.5 {
                    a * (4.0 * PI * t - FRAC_PI_2).sin() + c
                } else {
                    c
                }
            }
        }
    }
}

/// One reference angle: its profile and base amplitude and offset.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Channel {
    pub profile: Profile,
    pub amplitude: f64,
    pub offset: f64,
}

/// How channels drive one actuated joint (its slots in the action vector of
/// [`flight_sim::Simulator::set_action`]).
#[derive(Debug, Clone, PartialEq)]
pub enum Drive {
    /// One channel per joint angle (revolute and universal joints), in the joint's order.
    Angles { action: usize, channels: Vec<usize> },
    /// A ball joint as a flipper or wing: dihedral (flap) about x, sweep about y, twist about z,
    /// mirrored by `side` (±1) so that a positive flap raises either side.
    Flipper {
        action: usize,
        side: f64,
        flap: usize,
        sweep: usize,
        twist: usize,
    },
}

/// What one skill parameter changes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Knob {
    Amplitude(usize),
    Offset(usize),
    /// The cycle lasts `period · T`.
    Timewarp,
}

/// A base controller's reference trajectory and the skill parameters that modulate it.
#[derive(Debug, Clone, PartialEq)]
pub struct Reference {
    /// Duration of one cycle at T = 1 (s).
    pub period: f64,
    pub channels: Vec<Channel>,
    pub drives: Vec<Drive>,
    pub knobs: Vec<Knob>,
    /// Length of the action vector.
    pub action_dof: usize,
}

/// Timewarps outside this range are clamped (a cycle from half to twice the reference's).
pub const TIMEWARP_RANGE: (f64, f64) = (0.5, 2.0);

impl Reference {
    /// The thesis' luxo (Eqs. 5.1–5.2): the head hinge q1 and the base's universal joint
    /// (q2, q3) follow bells with φ = 0.3, ψ = 0.5 over a 1 s cycle, as in
    /// `assets/creatures/luxo.hop.keyframes.json`; the base hops in place (Fig. 5.3);
    /// X_L = (A1, A2, A3, T).
    pub fn luxo(model: &Model) -> Result<Reference, SkillError> {
        let leg = action_slot(model, "leg", |k| matches!(k, JointKind::Universal { .. }))?;
        let head = action_slot(model, "head", |k| matches!(k, JointKind::Revolute { .. }))?;
        let (phi, psi) = (0.3, 0.5);
        let channels = vec![
            Channel {
                profile: Profile::Bell {
                    phase: phi,
                    width: psi,
                },
                amplitude: 0.8,
                offset: -0.6,
            },
            Channel {
                profile: Profile::Bell {
                    phase: 0.0,
                    width: psi,
                },
                amplitude: 0.3,
                offset: 0.3,
            },
            Channel {
                profile: Profile::Bell {
                    phase: 0.0,
                    width: psi,
                },
                amplitude: 0.0,
                offset: 0.0,
            },
        ];
        Ok(Reference {
            period: 1.0,
            channels,
            drives: vec![
                Drive::Angles {
                    action: leg,
                    channels: vec![1, 2],
                },
                Drive::Angles {
                    action: head,
                    channels: vec![0],
                },
            ],
            knobs: vec![
                Knob::Amplitude(0),
                Knob::Amplitude(1),
                Knob::Amplitude(2),
                Knob::Timewarp,
            ],
            action_dof: model.actuated_dof(),
        })
    }

    /// The thesis' turtle (Eqs. 5.3–5.4): per flipper a dihedral cosine (A 0.7) and sweep (A
    /// 0.5) and twist (A 0.6) recovery strokes over a 1 s cycle; X_T = (A1, C1, …, A6, C6, T).
    pub fn turtle(model: &Model) -> Result<Reference, SkillError> {
        let mut channels = Vec::new();
        let mut drives = Vec::new();
        for (name, side) in [("arm_r", 1.0), ("arm_l", -1.0)] {
            let action = action_slot(model, name, |k| *k == JointKind::Ball)?;
            let first = channels.len();
            for (profile, amplitude) in [
                (Profile::Cosine, 0.7),
                (Profile::Recovery, 0.5),
                (Profile::Recovery, 0.6),
            ] {
                channels.push(Channel {
                    profile,
                    amplitude,
                    offset: 0.0,
                });
            }
            drives.push(Drive::Flipper {
                action,
                side,
                flap: first,
                sweep: first + 1,
                twist: first + 2,
            });
        }
        let mut knobs: Vec<Knob> = (0..channels.len())
            .flat_map(|c| [Knob::Amplitude(c), Knob::Offset(c)])
            .collect();
        knobs.push(Knob::Timewarp);
        Ok(Reference {
            period: 1.0,
            channels,
            drives,
            knobs,
            action_dof: model.actuated_dof(),
        })
    }

    /// The base controller's skill parameters X0.
    pub fn base_params(&self) -> Vec<f64> {
        self.knobs
            .iter()
            .map(|k| match *k {
                Knob::Amplitude(c) => self.channels.get(c).map_or(0.0, |ch| ch.amplitude),
                Knob::Offset(c) => self.channels.get(c).map_or(0.0, |ch| ch.offset),
                Knob::Timewarp => 1.0,
            })
            .collect()
    }

    /// Channels with the amplitudes and offsets of `x`, and the cycle's duration (s).
    pub fn apply(&self, x: &[f64]) -> (Vec<Channel>, f64) {
        let mut channels = self.channels.clone();
        let mut warp = 1.0;
        for (k, v) in self.knobs.iter().zip(x) {
            match *k {
                Knob::Amplitude(c) => {
                    if let Some(ch) = channels.get_mut(c) {
                        ch.amplitude = *v;
                    }
                }
                Knob::Offset(c) => {
                    if let Some(ch) = channels.get_mut(c) {
                        ch.offset = *v;
                    }
                }
                Knob::Timewarp => warp = v.clamp(TIMEWARP_RANGE.0, TIMEWARP_RANGE.1),
            }
        }
        (channels, self.period * warp)
    }

    /// The servo targets (action layout) at normalized cycle time `t` for `channels`.
    pub fn action(&self, channels: &[Channel], t: f64, out: &mut [f64]) {
        let angle = |c: usize| {
            channels
                .get(c)
                .map_or(0.0, |ch| ch.profile.angle(t, ch.amplitude, ch.offset))
        };
        for d in &self.drives {
            match d {
                Drive::Angles { action, channels } => {
                    for (i, c) in channels.iter().enumerate() {
                        if let Some(slot) = out.get_mut(action + i) {
                            *slot = angle(*c);
                        }
                    }
                }
                Drive::Flipper {
                    action,
                    side,
                    flap,
                    sweep,
                    twist,
                } => {
                    let r =
                        flipper_rotation(-side * angle(*flap), side * angle(*sweep), angle(*twist));
                    if let Some(slot) = out.get_mut(*action..action + 3) {
                        slot.copy_from_slice(r.as_slice());
                    }
                }
            }
        }
    }
}

/// Rotation vector of a rotation about x by `flap`, then about y by `sweep`, then about z by
/// `twist` (intrinsic x-y-z).
pub fn flipper_rotation(flap: f64, sweep: f64, twist: f64) -> Vector3<f64> {
    let q = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), flap)
        * UnitQuaternion::from_axis_angle(&Vector3::y_axis(), sweep)
        * UnitQuaternion::from_axis_angle(&Vector3::z_axis(), twist);
    q.scaled_axis()
}

/// The first action slot of body `name`, whose joint must pass `kind`.
fn action_slot(
    model: &Model,
    name: &str,
    kind: impl Fn(&JointKind) -> bool,
) -> Result<usize, SkillError> {
    let mut slot = 0;
    for b in model.bodies.iter().filter(|b| b.joint.actuated) {
        if b.name == name {
            if kind(&b.joint.kind) {
                return Ok(slot);
            }
            return Err(SkillError::Creature {
                creature: model.name.clone(),
                reason: format!(
                    "body `{name}` has a {} joint, which this skill's reference does not drive",
                    b.joint.kind.name()
                ),
            });
        }
        slot += b.joint.kind.nv();
    }
    Err(SkillError::Creature {
        creature: model.name.clone(),
        reason: format!("no actuated body `{name}`"),
    })
}
