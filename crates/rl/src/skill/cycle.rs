//! One cycle of locomotion as an open-loop simulation (§5.2.1): the PD servos track the
//! reference modulated by skill parameters X; the outcome is measured in the egocentric frame
//! the cycle started in, and scored by the control-adaptation energy of Eqs. 5.5–5.8.

use flight_sim::aba::quat_at;
use flight_sim::{Simulator, State};
use nalgebra::{UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

use super::reference::Reference;

/// The egocentric frame tasks are written in.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Frame {
    /// On the ground: the root's position on the floor and its heading (yaw about +y).
    Heading,
    /// In water or air: the root body's frame.
    Body,
}

/// Where the root is and how it is turned, as one rigid frame (`world_from_frame`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Egocentric {
    pub origin: Vector3<f64>,
    pub rotation: UnitQuaternion<f64>,
}

impl Egocentric {
    /// The frame of `state`'s root.
    pub fn of(state: &State, frame: Frame) -> Egocentric {
        let (origin, q) = root_pose(state);
        match frame {
            Frame::Body => Egocentric {
                origin,
                rotation: q,
            },
            Frame::Heading => {
                let ahead = q * Vector3::x();
                let yaw = (-ahead.z).atan2(ahead.x);
                Egocentric {
                    origin: Vector3::new(origin.x, 0.0, origin.z),
                    rotation: UnitQuaternion::from_axis_angle(&Vector3::y_axis(), yaw),
                }
            }
        }
    }

    /// A world point in this frame.
    pub fn point(&self, world: &Vector3<f64>) -> Vector3<f64> {
        self.rotation.inverse() * (world - self.origin)
    }

    /// A world direction in this frame.
    pub fn vector(&self, world: &Vector3<f64>) -> Vector3<f64> {
        self.rotation.inverse() * world
    }
}

/// Root position and orientation (the free joint's coordinates).
pub fn root_pose(state: &State) -> (Vector3<f64>, UnitQuaternion<f64>) {
    let q = state.q.as_slice();
    match q.get(..7) {
        Some(&[x, y, z, ..]) => (Vector3::new(x, y, z), quat_at(q, 3)),
        _ => (Vector3::zeros(), UnitQuaternion::identity()),
    }
}

/// Root linear and angular velocity in the world (the free joint stores body-frame ω, v).
pub fn root_velocity(state: &State) -> (Vector3<f64>, Vector3<f64>) {
    let (_, r) = root_pose(state);
    match state.v.as_slice().get(..6) {
        Some(&[wx, wy, wz, vx, vy, vz]) => {
            (r * Vector3::new(vx, vy, vz), r * Vector3::new(wx, wy, wz))
        }
        _ => (Vector3::zeros(), Vector3::zeros()),
    }
}

/// What one cycle did, in the frame it started in.
#[derive(Debug, Clone, PartialEq)]
pub struct CycleOutcome {
    /// Root displacement p.
    pub position: Vector3<f64>,
    /// Root orientation q at the end, relative to the start frame (rotation vector).
    pub rotation: Vector3<f64>,
    /// Root linear velocity v at the end.
    pub velocity: Vector3<f64>,
    /// Root angular velocity w at the end.
    pub angular_velocity: Vector3<f64>,
    /// Σ_k ∫ τ_k² dt over the actuated DoFs (Eq. 5.7 with unit weights).
    pub effort: f64,
    /// The state at the end of the cycle (where the next one starts).
    pub end: State,
    /// The simulation diverged.
    pub failed: bool,
}

impl CycleOutcome {
    /// The task parameters Y: linear then angular displacement (x, y, z, wx, wy, wz).
    pub fn task(&self) -> [f64; 6] {
        let (p, r) = (self.position, self.rotation);
        [p.x, p.y, p.z, r.x, r.y, r.z]
    }
}

/// Runs one cycle of `reference` with skill parameters `x` from `sim`'s current state.
pub fn simulate_cycle(
    sim: &mut Simulator,
    reference: &Reference,
    x: &[f64],
    frame: Frame,
) -> CycleOutcome {
    let start = Egocentric::of(&sim.state, frame);
    let (channels, duration) = reference.apply(x);
    let dt = sim.config.dt;
    let steps = (duration / dt).round().max(1.0) as usize;
    let mut action = vec![0.0; reference.action_dof];
    let mut effort = 0.0;
    let mut failed = false;
    for i in 0..steps {
        reference.action(&channels, i as f64 / steps as f64, &mut action);
        if sim.set_action(&action).is_err() || sim.step().is_err() {
            failed = true;
            break;
        }
        effort += sim.servo_torque.norm_squared() * dt;
    }
    measure(&start, &sim.state, effort, failed)
}

/// The nominal reference state S0: the joints set to the reference's pose at t = 0 of `x` and
/// held there by the servos for `seconds`, so that the creature comes to rest (on the ground,
/// or floating).
pub fn settle(sim: &mut Simulator, reference: &Reference, x: &[f64], seconds: f64) -> bool {
    let (channels, _) = reference.apply(x);
    let mut action = vec![0.0; reference.action_dof];
    reference.action(&channels, 0.0, &mut action);
    if sim.set_action(&action).is_err() {
        return false;
    }
    let mut q = sim.state.q.clone();
    q.copy_from(&sim.target);
    for b in sim.model.bodies.iter().filter(|b| !b.joint.actuated) {
        let (i, n) = (b.q_index, b.joint.kind.nq());
        if let (Some(dst), Some(src)) = (
            q.as_mut_slice().get_mut(i..i + n),
            sim.state.q.as_slice().get(i..i + n),
        ) {
            dst.copy_from_slice(src);
        }
    }
    sim.state.q = q;
    let steps = (seconds / sim.config.dt).round() as usize;
    if sim.run(steps).is_err() {
        return false;
    }
    sim.state.time = 0.0;
    sim.state.step = 0;
    true
}

/// The nominal reference state S0 (§5.2.3) of the base controller `x0`: settled in its first
/// pose for `settle_seconds` (see [`settle`]), then `cycles` cycles of `x0`, so that S0 lies on
/// the base controller's own cycle. `false` when the simulation diverges.
pub fn nominal_state(
    sim: &mut Simulator,
    reference: &Reference,
    x0: &[f64],
    frame: Frame,
    settle_seconds: f64,
    cycles: usize,
) -> bool {
    if !settle(sim, reference, x0, settle_seconds) {
        return false;
    }
    for _ in 0..cycles {
        if simulate_cycle(sim, reference, x0, frame).failed {
            return false;
        }
    }
    sim.state.time = 0.0;
    sim.state.step = 0;
    true
}

/// The outcome of a cycle that started in frame `start` and ended in `end`.
fn measure(start: &Egocentric, end: &State, effort: f64, failed: bool) -> CycleOutcome {
    let (p, q) = root_pose(end);
    let (v, w) = root_velocity(end);
    CycleOutcome {
        position: start.point(&p),
        rotation: (start.rotation.inverse() * q).scaled_axis(),
        velocity: start.vector(&v),
        angular_velocity: start.vector(&w),
        effort,
        end: end.clone(),
        failed,
    }
}

/// The desired outcome of a task: d-subscripted values of Eq. 5.6, in the start frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SkillTarget {
    pub position: [f64; 3],
    /// Rotation vector of the desired end orientation.
    pub rotation: [f64; 3],
    pub velocity: [f64; 3],
    pub angular_velocity: [f64; 3],
}

impl SkillTarget {
    /// At `position` (start frame), unturned and at rest: a hop's landing.
    pub fn at_rest(position: [f64; 3]) -> SkillTarget {
        SkillTarget {
            position,
            rotation: [0.0; 3],
            velocity: [0.0; 3],
            angular_velocity: [0.0; 3],
        }
    }
}

/// Weights of the control-adaptation energy (Eqs. 5.5–5.8).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct AdaptationWeights {
    /// c_p (per m²).
    pub position: f64,
    /// c_q (per rad²), on the geodesic distance ‖log(q⁻¹ q_d)‖.
    pub orientation: f64,
    /// c_v (per (m/s)²).
    pub velocity: f64,
    /// c_w (per (rad/s)²).
    pub angular_velocity: f64,
    /// w_k of Eq. 5.7, one for every DoF (per N²m²s).
    pub effort: f64,
    /// c_regul of Eq. 5.8.
    pub regularization: f64,
}

impl Default for AdaptationWeights {
    fn default() -> Self {
        AdaptationWeights {
            position: 10.0,
            orientation: 1.0,
            velocity: 1.0,
            angular_velocity: 1.0,
            effort: 1e-6,
            regularization: 0.1,
        }
    }
}

/// Energy of a failed (diverged) simulation.
pub const FAILED_ENERGY: f64 = 1e6;

/// E = E_task + E_effort + E_regul (Eqs. 5.5–5.8) of outcome `y` of parameters `x` for `target`.
pub fn adaptation_energy(
    weights: &AdaptationWeights,
    x0: &[f64],
    x: &[f64],
    y: &CycleOutcome,
    target: &SkillTarget,
) -> f64 {
    if y.failed {
        return FAILED_ENERGY;
    }
    let v3 = |a: [f64; 3]| Vector3::new(a[0], a[1], a[2]);
    let q = UnitQuaternion::from_scaled_axis(y.rotation);
    let qd = UnitQuaternion::from_scaled_axis(v3(target.rotation));
    let geodesic = (q.inverse() * qd).angle();
    let task = weights.position * (v3(target.position) - y.position).norm_squared()
        + weights.orientation * geodesic * geodesic
        + weights.velocity * (v3(target.velocity) - y.velocity).norm_squared()
        + weights.angular_velocity
            * (v3(target.angular_velocity) - y.angular_velocity).norm_squared();
    let regul: f64 = x0.iter().zip(x).map(|(a, b)| (a - b) * (a - b)).sum();
    let e = task + weights.effort * y.effort + weights.regularization * regul;
    if e.is_finite() { e } else { FAILED_ENERGY }
}
