//! Episodic control tasks on `flight-sim` (§5.3.1): the action is a target pose held for one
//! control step by the PD servos. Flight: fly to a random target (Eqs. 5.15–5.20 rewards);
//! planar benchmarks (§5.3.4): swimmer and runner move forward, the humanoid stands up.
//!
//! Actions are written relative to a base pose (the keyframe of the current control step for
//! flight, zero for the benchmarks) and scaled per DoF: target = base + scale ⊙ a.

use crate::obstacles::{self, ObstacleRegion};
use crate::reward::{RewardInputs, RewardTerms, RewardWeights};
use flight_sim::aba::quat_at;
use flight_sim::{Environment, JointKind, Keyframes, Model, SimConfig, SimError, Simulator, State};
use nalgebra::{UnitQuaternion, Vector3};
use rand::Rng;
use serde::{Deserialize, Serialize};

/// Which task an [`Env`] poses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum TaskKind {
    /// Fly to a target position (task state: target in the root frame).
    Flight,
    /// Planar swimmer: forward speed.
    Swimmer,
    /// Half-cheetah-like runner: forward speed.
    Runner,
    /// Humanoid lying on its back: raise the torso.
    Standup,
}

impl TaskKind {
    pub fn parse(s: &str) -> Option<TaskKind> {
        match s {
            "swimmer" => Some(TaskKind::Swimmer),
            "runner" | "half-cheetah" => Some(TaskKind::Runner),
            "standup" | "humanoid" => Some(TaskKind::Standup),
            _ => None,
        }
    }
}

/// Result of one control step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepResult {
    pub reward: f64,
    /// The episode ended (horizon or fall).
    pub done: bool,
    /// The creature fell (terminal failure).
    pub fell: bool,
    /// Flight: the root came within [`Env::reach_radius`] of the target (terminal success).
    pub reached: bool,
}

/// Sizes of the state parts and the action.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Dims {
    pub dynamic: usize,
    pub task: usize,
    pub action: usize,
}

/// Flight target sampling region (relative to the start, root frame at rest = world).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TargetRegion {
    /// Distance ahead (min, max), metres.
    pub distance: (f64, f64),
    /// Azimuth half-range, radians.
    pub azimuth: f64,
    /// Height offset (min, max), metres.
    pub height: (f64, f64),
}

/// The numbers of a comma-separated list such as "15,25,0.6" (spaces around each allowed).
pub(crate) fn comma_separated_f64(text: &str) -> Result<Vec<f64>, std::num::ParseFloatError> {
    text.split(',').map(|p| p.trim().parse::<f64>()).collect()
}

/// "DMIN,DMAX,AZIMUTH,HMIN,HMAX": distance ahead (m), azimuth half-range (rad), height
/// offset (m); 0 ≤ DMIN ≤ DMAX, 0 ≤ AZIMUTH ≤ π, HMIN ≤ HMAX.
impl std::str::FromStr for TargetRegion {
    type Err = String;

    fn from_str(text: &str) -> Result<Self, String> {
        let values = comma_separated_f64(text);
        let expected = "expected five finite numbers \"DMIN,DMAX,AZIMUTH,HMIN,HMAX\"";
        let [d0, d1, az, h0, h1] = match values.as_deref() {
            Ok(&[d0, d1, az, h0, h1]) if [d0, d1, az, h0, h1].iter().all(|x| x.is_finite()) => {
                [d0, d1, az, h0, h1]
            }
            _ => return Err(format!("{expected}, got `{text}`")),
        };
        if !(0.0 <= d0 && d0 <= d1) {
            return Err(format!("{expected} with 0 ≤ DMIN ≤ DMAX, got `{text}`"));
        }
        if !(0.0..=std::f64::consts::PI).contains(&az) {
            return Err(format!("{expected} with 0 ≤ AZIMUTH ≤ π, got `{text}`"));
        }
        if h0 > h1 {
            return Err(format!("{expected} with HMIN ≤ HMAX, got `{text}`"));
        }
        Ok(TargetRegion {
            distance: (d0, d1),
            azimuth: az,
            height: (h0, h1),
        })
    }
}

impl TargetRegion {
    /// Whether `point` lies in the region around `start` (as [`Env::sample_goal`] draws).
    pub fn contains(&self, start: &Vector3<f64>, point: &Vector3<f64>) -> bool {
        let rel = point - start;
        let d = rel.x.hypot(rel.z);
        let az = rel.z.atan2(rel.x);
        (self.distance.0..=self.distance.1).contains(&d)
            && az.abs() <= self.azimuth
            && (self.height.0..=self.height.1).contains(&rel.y)
    }
}

impl Default for TargetRegion {
    fn default() -> Self {
        TargetRegion {
            distance: (15.0, 25.0),
            azimuth: 0.6,
            height: (-4.0, 4.0),
        }
    }
}

/// An episodic task around one simulator.
#[derive(Debug, Clone)]
pub struct Env {
    pub kind: TaskKind,
    pub sim: Simulator,
    pub initial: State,
    /// Base action per control step of the loop (keyframes) or one zero pose.
    pub base: Vec<Vec<f64>>,
    pub scale: Vec<f64>,
    pub substeps: usize,
    pub horizon: usize,
    pub weights: RewardWeights,
    pub region: TargetRegion,
    pub goal: Vector3<f64>,
    /// Control steps taken in the episode.
    pub t: usize,
    /// Closest approach to the goal in the episode (flight).
    pub min_distance: f64,
    /// Flight: the episode ends with success once the root is this close to the goal (m);
    /// the rewards (Eq. 5.15, all ≤ 0) stop there, so reaching sooner pays.
    pub reach_radius: f64,
    /// Flight: obstacle fields (region, seed); each goal gets its own field
    /// ([`obstacles::field_for_goal`]), placed in the simulator on reset and encoded in the task
    /// state after the target.
    pub obstacles: Option<(ObstacleRegion, u64)>,
    /// Deepest obstacle penetration of any body's contact points during the last control step
    /// (Eq. 5.17's d; 0 without contact).
    pub last_penetration: f64,
    /// Planar benchmarks: half-width of the uniform perturbation of every actuated joint's
    /// angle and rate on reset, as in Gym's MuJoCo tasks, so that episodes (and the greedy
    /// evaluations) start from different states; drawn from the episode's goal, so each reset
    /// to one goal starts alike. 0 = the reference state (flight).
    pub reset_noise: f64,
    /// Flight: rolling past 90° is flight, not a fall — the thesis' learned "upside-down stunt
    /// flight" (§5.3.4), whose only penalty is Eq. 5.19's upright term; a 15 m drop still is a
    /// fall. Off = rolling over ends the episode as a fall.
    pub upside_down: bool,
    /// Flight: reward per control step that reaching the target leaves unflown, paid on the
    /// step that reaches it: the mirror image of the fall's charge of 20 per skipped step.
    /// The Table 5.1 rewards (all ≤ 0) stop there anyway, so reaching sooner pays without
    /// it; with it, a pass within the radius pays clearly more than one just outside.
    /// 0 = Table 5.1 alone.
    pub reach_bonus: f64,
    /// Flight: how the task state encodes the target ([`TargetEncoding`]).
    pub target_encoding: TargetEncoding,
    /// Control step a reset starts at (0; a [`Env::restarted`] copy starts mid-flight, with the
    /// horizon's remaining steps and the keyframe phase of that step).
    pub initial_step: usize,
    start: Vector3<f64>,
}

/// Action-layout angles of the actuated joints at positions `q` (ball joints as rotation
/// vectors), the layout of [`Simulator::set_action`].
pub fn actuated_pose(model: &Model, q: &[f64]) -> Vec<f64> {
    let mut out = Vec::with_capacity(model.actuated_dof());
    for b in model.bodies.iter().filter(|b| b.joint.actuated) {
        match b.joint.kind {
            JointKind::Ball => {
                let r = quat_at(q, b.q_index).scaled_axis();
                out.extend_from_slice(&[r.x, r.y, r.z]);
            }
            JointKind::Revolute { .. } | JointKind::Universal { .. } => {
                out.extend_from_slice(&q[b.q_index..b.q_index + b.joint.kind.nq()]);
            }
            JointKind::Free | JointKind::Fixed => {}
        }
    }
    out
}

/// Adds U(−w, w) to the angle of every actuated hinge and universal joint and to the rate of
/// every actuated joint (ball joints keep their orientation).
fn perturb_joints<R: Rng>(model: &Model, state: &mut State, w: f64, rng: &mut R) {
    for b in model.bodies.iter().filter(|b| b.joint.actuated) {
        if matches!(
            b.joint.kind,
            JointKind::Revolute { .. } | JointKind::Universal { .. }
        ) {
            for i in b.q_index..b.q_index + b.joint.kind.nq() {
                if let Some(q) = state.q.get_mut(i) {
                    *q += rng.random_range(-w..=w);
                }
            }
        }
        for i in b.v_index..b.v_index + b.joint.kind.nv() {
            if let Some(v) = state.v.get_mut(i) {
                *v += rng.random_range(-w..=w);
            }
        }
    }
}

/// Joint velocities of the actuated joints in action layout.
fn actuated_velocity(model: &Model, v: &[f64], out: &mut Vec<f32>) {
    for b in model.bodies.iter().filter(|b| b.joint.actuated) {
        let n = b.joint.kind.nv();
        out.extend(
            v[b.v_index..b.v_index + n]
                .iter()
                .map(|x| (*x * 0.1) as f32),
        );
    }
}

impl Env {
    /// Flight to targets for a creature with its keyframes (the base actions).
    pub fn flight(model: Model, keyframes: &Keyframes, horizon: usize) -> Env {
        let environment = Environment::for_habitat(model.habitat);
        let control_dt = keyframes.frame_time;
        let weights = RewardWeights::for_creature(&model.name);
        let base: Vec<Vec<f64>> = keyframes
            .targets
            .iter()
            .map(|q| actuated_pose(&model, q.as_slice()))
            .collect();
        let scale = vec![0.3; model.actuated_dof()];
        let initial = keyframes.initial_state(&model);
        let mut env = Env::build(
            TaskKind::Flight,
            model,
            environment,
            base,
            scale,
            control_dt,
            horizon,
            weights,
        );
        // The animation's initial state s0 (§5.3.2): first pose, initial velocity.
        if env.sim.set_state(initial.clone()).is_ok() {
            env.initial = initial;
        }
        env
    }

    /// A planar benchmark body with its environment.
    pub fn planar(kind: TaskKind) -> Result<Env, flight_sim::ModelError> {
        let (model, environment) = match kind {
            TaskKind::Swimmer => flight_sim::planar::swimmer()?,
            TaskKind::Runner => flight_sim::planar::runner()?,
            TaskKind::Standup | TaskKind::Flight => flight_sim::planar::humanoid()?,
        };
        let scale = joint_half_ranges(&model);
        let base = vec![joint_mid_ranges(&model)];
        let mut env = Env::build(
            kind,
            model,
            environment,
            base,
            scale,
            0.05,
            100,
            RewardWeights::for_creature(""),
        );
        if kind == TaskKind::Standup {
            let lying = flight_sim::planar::humanoid_lying(&env.sim.model);
            if env.sim.set_state(lying.clone()).is_ok() {
                env.initial = lying;
                env.start = root_position(&env.sim);
            }
        }
        // Gym's reset noise: 0.1 for Swimmer and HalfCheetah, 0.01 for HumanoidStandup.
        env.reset_noise = if kind == TaskKind::Standup { 0.01 } else { 0.1 };
        Ok(env)
    }

    #[allow(clippy::too_many_arguments)]
    fn build(
        kind: TaskKind,
        model: Model,
        environment: Environment,
        base: Vec<Vec<f64>>,
        scale: Vec<f64>,
        control_dt: f64,
        horizon: usize,
        weights: RewardWeights,
    ) -> Env {
        let config = SimConfig {
            environment,
            ..SimConfig::default()
        };
        let substeps = ((control_dt / config.dt).round() as usize).max(1);
        let mut sim = Simulator::new(model, config);
        let initial = sim.state.clone();
        let start = root_position(&sim);
        if let Some(b) = base.first() {
            let _ = sim.set_action(b);
        }
        Env {
            kind,
            sim,
            initial,
            base,
            scale,
            substeps,
            horizon: horizon.max(1),
            weights,
            region: TargetRegion::default(),
            goal: start,
            t: 0,
            min_distance: f64::INFINITY,
            reach_radius: 2.0,
            obstacles: None,
            last_penetration: 0.0,
            reset_noise: 0.0,
            upside_down: false,
            reach_bonus: 0.0,
            target_encoding: TargetEncoding::Linear,
            initial_step: 0,
            start,
        }
    }

    /// Sizes of the observation parts and the action.
    pub fn dims(&self) -> Dims {
        let a = self.sim.model.actuated_dof();
        Dims {
            dynamic: 3 + 3 + 3 + 1 + 2 * a + 2,
            task: if self.kind == TaskKind::Flight {
                3 + self
                    .obstacles
                    .as_ref()
                    .map_or(0, |(r, _)| r.slots * obstacles::ENCODED)
            } else {
                0
            },
            action: a,
        }
    }

    /// Draws a random goal (flight targets; the benchmarks have none).
    pub fn sample_goal<R: Rng>(&self, rng: &mut R) -> Vector3<f64> {
        let r = &self.region;
        let d = rng.random_range(r.distance.0..=r.distance.1);
        let az = rng.random_range(-r.azimuth..=r.azimuth);
        let h = rng.random_range(r.height.0..=r.height.1);
        self.start + Vector3::new(d * az.cos(), h, d * az.sin())
    }

    /// Restarts with `goal` from the reference initial state, perturbed by
    /// [`Env::reset_noise`] where that is set (the planar benchmarks).
    pub fn reset(&mut self, goal: Vector3<f64>) -> Result<(), SimError> {
        let mut state = self.initial.clone();
        if self.reset_noise > 0.0 {
            let mut rng = obstacles::goal_rng(0x5eed_4e5e7, &goal);
            perturb_joints(&self.sim.model, &mut state, self.reset_noise, &mut rng);
        }
        self.sim.set_state(state)?;
        if let Some((region, seed)) = &self.obstacles {
            self.sim.config.environment.obstacles =
                obstacles::field_for_goal(region, *seed, &self.start, &goal);
        }
        self.goal = goal;
        self.t = self.initial_step;
        self.last_penetration = 0.0;
        self.min_distance = (root_position(&self.sim) - goal).norm();
        Ok(())
    }

    /// A copy whose resets start where open-loop `actions` toward `goal` are after `steps`
    /// control steps: that state, that step (the horizon's remaining steps to go) and the same
    /// start, so that targets, rewards and falls are judged as in the whole flight. `None` if
    /// the flight ends before then.
    pub fn restarted(
        &self,
        goal: Vector3<f64>,
        actions: &[f32],
        steps: usize,
    ) -> Result<Option<Env>, SimError> {
        let mut e = self.clone();
        e.reset(goal)?;
        let na = e.dims().action.max(1);
        if actions.len() < steps * na {
            return Ok(None);
        }
        for a in actions.chunks_exact(na).take(steps) {
            if e.step(a)?.done {
                return Ok(None);
            }
        }
        e.initial = e.sim.state.clone();
        e.initial_step = e.t;
        // The state drawn already holds any reset perturbation.
        e.reset_noise = 0.0;
        Ok(Some(e))
    }

    /// Root position of the reference initial state (targets are drawn around it).
    pub fn start(&self) -> Vector3<f64> {
        self.start
    }

    /// The root's frame now.
    pub fn root_frame(&self) -> RootFrame {
        RootFrame {
            position: root_position(&self.sim),
            world_from_root: quat_at(self.sim.state.q.as_slice(), 3),
        }
    }

    /// The base action of the current control step.
    pub fn base_action(&self) -> &[f64] {
        let n = self.base.len().max(1);
        self.base.get(self.t % n).map_or(&[], |v| v.as_slice())
    }

    /// Observation: dynamic state then task state (f32, roughly unit scale).
    pub fn observe(&mut self, out: &mut Vec<f32>) {
        out.clear();
        let q = self.sim.state.q.as_slice();
        let v = self.sim.state.v.as_slice();
        let world_from_root = quat_at(q, 3);
        let root_from_world = world_from_root.inverse();
        let up = root_from_world * Vector3::y();
        out.extend(up.iter().map(|x| *x as f32));
        out.extend(v[0..3].iter().map(|x| (*x * 0.3) as f32));
        out.extend(v[3..6].iter().map(|x| (*x * 0.1) as f32));
        let height = q[1] - self.start.y;
        out.push((height * 0.1) as f32);
        let pose = actuated_pose(&self.sim.model, q);
        out.extend(pose.iter().map(|x| *x as f32));
        actuated_velocity(&self.sim.model, v, out);
        let n = self.base.len().max(1) as f64;
        let phase = std::f64::consts::TAU * (self.t as f64 % n) / n;
        out.push(phase.sin() as f32);
        out.push(phase.cos() as f32);
        if self.kind == TaskKind::Flight {
            let root = root_position(&self.sim);
            let frame = RootFrame {
                position: root,
                world_from_root,
            };
            out.extend(self.target_encoding.encode(&frame, &self.goal));
            if let Some((region, _)) = &self.obstacles {
                obstacles::encode(
                    &self.sim.config.environment.obstacles,
                    region.slots,
                    (&world_from_root, &root),
                    20.0,
                    out,
                );
            }
        }
    }

    /// Target pose (action layout) for normalized action `a`.
    pub fn target_pose(&self, a: &[f32]) -> Vec<f64> {
        self.base_action()
            .iter()
            .zip(&self.scale)
            .zip(a)
            .map(|((b, s), x)| b + s * f64::from(x.clamp(-ACTION_BOUND, ACTION_BOUND)))
            .collect()
    }

    /// Applies normalized action `a` for one control step.
    pub fn step(&mut self, a: &[f32]) -> Result<StepResult, SimError> {
        self.step_observed(a, &mut |_, _| {})
    }

    /// [`Env::step`], calling `after_substep(k, sim)` after each simulation substep k = 1, 2, …
    /// (recording an animation, for one).
    pub fn step_observed(
        &mut self,
        a: &[f32],
        after_substep: &mut dyn FnMut(usize, &mut Simulator),
    ) -> Result<StepResult, SimError> {
        let target = self.target_pose(a);
        self.sim.set_action(&target)?;
        let mut torque_sq = 0.0;
        let mut penetration: f64 = 0.0;
        let x0 = root_position(&self.sim);
        let h0 = self.sim.center_of_mass().y;
        for k in 1..=self.substeps {
            self.sim.step()?;
            after_substep(k, &mut self.sim);
            torque_sq += self.sim.servo_torque.norm_squared();
            penetration = penetration.max(self.sim.obstacle_depth);
            if self.kind == TaskKind::Flight {
                let d = (root_position(&self.sim) - self.goal).norm();
                self.min_distance = self.min_distance.min(d);
            }
        }
        torque_sq /= self.substeps as f64;
        self.t += 1;
        self.last_penetration = penetration;
        let q = self.sim.state.q.as_slice();
        let world_from_root = quat_at(q, 3);
        let up_dot = (world_from_root * Vector3::y()).y;
        let dt = self.substeps as f64 * self.sim.config.dt;
        let a2: f64 = a.iter().map(|x| (*x as f64).powi(2)).sum();
        let (reward, fell) = match self.kind {
            TaskKind::Flight => {
                let p = self.goal - root_position(&self.sim);
                let omega = Vector3::new(
                    self.sim.state.v[0],
                    self.sim.state.v[1],
                    self.sim.state.v[2],
                );
                let dev: f64 = target
                    .iter()
                    .zip(self.base_action())
                    .map(|(x, b)| (x - b).powi(2))
                    .sum();
                let inputs = RewardInputs {
                    target_sq: p.norm_squared(),
                    penetration,
                    torque_sq,
                    omega_sq: omega.norm_squared(),
                    up_dot,
                    deviation_sq: dev,
                };
                let r = RewardTerms::new(&self.weights, &inputs).total();
                let fell = q[1] < self.start.y - 15.0 || (up_dot < 0.0 && !self.upside_down);
                (r, fell)
            }
            TaskKind::Swimmer => ((q[0] - x0.x) / dt - 1e-3 * a2, false),
            // As Gym's HalfCheetah, a runner that flips over runs on: no fall ends its episode.
            TaskKind::Runner => ((q[0] - x0.x) / dt - 0.05 * a2, false),
            TaskKind::Standup => {
                let h = self.sim.center_of_mass().y;
                (5.0 * h + (h - h0) / dt - 0.01 * a2, false)
            }
        };
        let reached =
            self.kind == TaskKind::Flight && !fell && self.min_distance <= self.reach_radius;
        // A fall ends the episode: charge the steps it skips so that falling early never pays;
        // a reach is paid its bonus for them.
        let unflown = (self.horizon.saturating_sub(self.t) + 1) as f64;
        let reward = if fell {
            reward - 20.0 * unflown
        } else if reached {
            reward + self.reach_bonus * unflown
        } else {
            reward
        };
        Ok(StepResult {
            reward,
            done: fell || reached || self.t >= self.horizon,
            fell,
            reached,
        })
    }
}

/// Bound of every action component in normalized action units ([`Env::step`] clips to it).
pub const ACTION_BOUND: f32 = 2.0;

/// Where the root is and how it is turned: `world_from_root`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RootFrame {
    pub position: Vector3<f64>,
    pub world_from_root: UnitQuaternion<f64>,
}

/// How the flight task state encodes the target `p` = `goal` in the root frame. Either way
/// the code is `p` scaled by a function of ‖p‖ alone, so a left–right reflection of `p` reflects
/// its code (`rl::mirror`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum TargetEncoding {
    /// `p` × 0.05: roughly unit scale over the task region (15–25 m), 0.1 at the 2 m radius.
    #[default]
    Linear,
    /// `p̂` · ln(1 + ‖p‖) / 3: about 1 at 20 m, as `Linear`, but 0.37 at the 2 m radius, where
    /// a sideways metre moves it 0.18 (`Linear`: 0.05), so a near pass reads clearly.
    Log,
}

impl TargetEncoding {
    /// The encoding named `linear` or `log`.
    pub fn parse(name: &str) -> Option<Self> {
        match name {
            "linear" => Some(Self::Linear),
            "log" => Some(Self::Log),
            _ => None,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Self::Linear => "linear",
            Self::Log => "log",
        }
    }

    /// The task state's three target components for `goal` seen from `frame`.
    pub fn encode(self, frame: &RootFrame, goal: &Vector3<f64>) -> [f32; 3] {
        let p = frame.world_from_root.inverse() * (goal - frame.position);
        let d = p.norm();
        let scale = match self {
            Self::Linear => 0.05,
            Self::Log if d > 0.0 => (1.0 + d).ln() / (3.0 * d),
            // The limit of ln(1 + d) / 3d at d = 0.
            Self::Log => 1.0 / 3.0,
        };
        [p.x, p.y, p.z].map(|x| (x * scale) as f32)
    }
}

/// Root (free joint) position.
pub fn root_position(sim: &Simulator) -> Vector3<f64> {
    let q = &sim.state.q;
    Vector3::new(q[0], q[1], q[2])
}

fn joint_half_ranges(model: &Model) -> Vec<f64> {
    range_map(model, |lo, hi| {
        if lo.is_finite() && hi.is_finite() {
            0.5 * (hi - lo)
        } else {
            0.8
        }
    })
}

fn joint_mid_ranges(model: &Model) -> Vec<f64> {
    range_map(model, |lo, hi| {
        if lo.is_finite() && hi.is_finite() {
            0.5 * (hi + lo)
        } else {
            0.0
        }
    })
}

fn range_map(model: &Model, f: impl Fn(f64, f64) -> f64) -> Vec<f64> {
    let mut out = Vec::new();
    for b in model.bodies.iter().filter(|b| b.joint.actuated) {
        let n = b.joint.kind.nv();
        for k in 0..n {
            let (lo, hi) = match (&b.joint.limits, b.joint.kind) {
                (Some((l, h)), JointKind::Revolute { .. } | JointKind::Universal { .. }) => {
                    (l[k], h[k])
                }
                _ => (f64::NEG_INFINITY, f64::INFINITY),
            };
            out.push(f(lo, hi));
        }
    }
    out
}

/// Rolls out normalized actions `actions` (T × action) open loop from a reset with `goal`;
/// returns per-step rewards and whether the creature fell.
pub fn rollout_open_loop(
    env: &mut Env,
    goal: Vector3<f64>,
    actions: &[f32],
) -> Result<(Vec<f64>, bool), SimError> {
    env.reset(goal)?;
    let na = env.dims().action.max(1);
    let mut rewards = Vec::new();
    for a in actions.chunks_exact(na) {
        let r = env.step(a)?;
        rewards.push(r.reward);
        if r.done {
            return Ok((rewards, r.fell));
        }
    }
    Ok((rewards, false))
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    #[test]
    fn target_regions_parse_from_text() {
        assert_eq!(
            "15, 25,0.6,-4,4".parse::<TargetRegion>(),
            Ok(TargetRegion::default())
        );
        for (bad, why) in [
            ("15,25,0.6,-4", "five finite"),
            ("15,25,0.6,-4,inf", "five finite"),
            ("25,15,0.6,-4,4", "DMIN ≤ DMAX"),
            ("-1,15,0.6,-4,4", "DMIN ≤ DMAX"),
            ("15,25,3.5,-4,4", "AZIMUTH ≤ π"),
            ("15,25,0.6,4,-4", "HMIN ≤ HMAX"),
        ] {
            let e = bad.parse::<TargetRegion>().unwrap_err();
            assert!(e.contains(why) && e.contains(bad), "{bad}: {e}");
        }
    }

    /// Random bang-bang actions (each DoF at ±[`ACTION_BOUND`], every control step, servo
    /// targets far past the joint limits) on the stand-up humanoid lying on the ground. With
    /// joint stops that only zeroed the joint's rate, 35 of 40 such 5 s episodes diverged (a
    /// probe, dt = 1 ms), and 40 of 40 at dt = 0.5 ms.
    #[test]
    fn the_standup_humanoid_survives_random_bang_bang_actions() {
        use rand::{Rng, SeedableRng};
        let mut env = Env::planar(TaskKind::Standup).unwrap();
        let na = env.dims().action;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        for episode in 0..10 {
            env.reset(Vector3::zeros()).unwrap();
            for t in 0..40 {
                let a: Vec<f32> = (0..na)
                    .map(|_| {
                        if rng.random::<bool>() {
                            ACTION_BOUND
                        } else {
                            -ACTION_BOUND
                        }
                    })
                    .collect();
                if let Err(e) = env.step(&a) {
                    panic!("episode {episode}, control step {t}: {e}");
                }
            }
        }
    }

    /// The stand-up humanoid starts on its back (front up, centre of mass at lying height) and
    /// stays down at its base pose, earning 5·h a step. It used to start upright with its legs
    /// in the ground, and the ground launched it 200 m up.
    #[test]
    fn the_standup_humanoid_starts_lying_on_its_back() {
        let mut env = Env::planar(TaskKind::Standup).unwrap();
        env.reset(Vector3::zeros()).unwrap();
        let front = (quat_at(env.sim.state.q.as_slice(), 3) * Vector3::x()).y;
        assert!(front > 0.99, "front {front}");
        let h0 = env.sim.center_of_mass().y;
        assert!((0.1..0.3).contains(&h0), "lying centre of mass at {h0} m");
        let na = env.dims().action;
        let mut ret = 0.0;
        for t in 0..40 {
            let r = env.step(&vec![0.0; na]).unwrap();
            ret += r.reward;
            let h = env.sim.center_of_mass().y;
            assert!(h < 0.4, "step {t}: centre of mass at {h} m");
        }
        // 5·h with h ≈ 0.2–0.3 m, plus the small rise as the knees bend.
        assert!((40.0..70.0).contains(&ret), "return {ret}");
    }

    /// A shipped creature flying its `keyframes` set for `horizon` control steps.
    pub(crate) fn flight_env(creature: &str, keyframes: &str, horizon: usize) -> Env {
        let dir = skeleton::data::workspace_root().join("assets/creatures");
        let model = flight_sim::Model::load(&dir.join(format!("{creature}.json"))).unwrap();
        let kf = flight_sim::Keyframes::load(
            &dir.join(format!("{creature}.{keyframes}.keyframes.json")),
            &model,
        )
        .unwrap();
        Env::flight(model, &kf, horizon)
    }

    /// The shipped spore flying its flap keyframes for `horizon` control steps.
    pub(crate) fn spore_flight(horizon: usize) -> Env {
        flight_env("spore", "flap", horizon)
    }

    /// The log code points at the target in the root frame, with length ln(1 + d)/3; its
    /// reflection in the root's left–right plane is the reflected target's code; it is what
    /// the task state holds.
    #[test]
    fn the_log_target_code_is_the_direction_scaled_by_the_log_distance() {
        let frame = RootFrame {
            position: Vector3::new(1.0, 2.0, -3.0),
            world_from_root: UnitQuaternion::from_euler_angles(0.3, -1.1, 0.4),
        };
        let code = |e: TargetEncoding, p: Vector3<f64>| {
            Vector3::from(e.encode(&frame, &(frame.position + frame.world_from_root * p)))
                .cast::<f64>()
        };
        for d in [1e-9, 0.5, 2.0, 20.0] {
            let p = Vector3::new(0.6, -0.48, 0.64) * d;
            let c = code(TargetEncoding::Log, p);
            let want = p.normalize() * (1.0 + d).ln() / 3.0;
            assert!(
                (c - want).norm() < 1e-6 * want.norm().max(1e-3),
                "{d}: {c:?} {want:?}"
            );
            let mirrored = code(TargetEncoding::Log, Vector3::new(p.x, p.y, -p.z));
            assert!(
                (mirrored - Vector3::new(c.x, c.y, -c.z)).norm() < 1e-6,
                "{d}"
            );
            let lin = code(TargetEncoding::Linear, p);
            assert!((lin - p * 0.05).norm() < 1e-6, "{d}");
        }
        assert_eq!(
            code(TargetEncoding::Log, Vector3::zeros()),
            Vector3::zeros()
        );
        // At the 2 m radius a sideways metre moves the log code ln(3)/6 = 0.18, Linear 0.05.
        let side = |e| {
            (code(e, Vector3::new(2.0, 0.0, 0.5)) - code(e, Vector3::new(2.0, 0.0, -0.5))).norm()
        };
        assert!(side(TargetEncoding::Log) > 3.0 * side(TargetEncoding::Linear));
        for name in ["linear", "log"] {
            assert_eq!(
                TargetEncoding::parse(name).map(TargetEncoding::name),
                Some(name)
            );
        }
        assert_eq!(TargetEncoding::parse("Log"), None);

        let mut env = spore_flight(5);
        env.target_encoding = TargetEncoding::Log;
        let goal = env.start() + Vector3::new(4.0, 1.0, -2.0);
        env.reset(goal).unwrap();
        let mut obs = Vec::new();
        env.observe(&mut obs);
        let at = env.dims().dynamic;
        let want = TargetEncoding::Log.encode(&env.root_frame(), &goal);
        assert_eq!(obs[at..at + 3], want);
    }

    /// The reach bonus is paid once, on the step that reaches, for every step it leaves
    /// unflown; a step that does not reach is rewarded as without it.
    #[test]
    fn the_reach_bonus_pays_the_steps_a_reach_leaves_unflown() {
        use rand::SeedableRng;
        let env = spore_flight(6);
        let goal = env.sample_goal(&mut rand_chacha::ChaCha8Rng::seed_from_u64(2));
        let na = env.dims().action;
        let step = |bonus: f64, radius: f64, steps: usize| {
            let mut e = env.clone();
            e.reach_bonus = bonus;
            e.reach_radius = radius;
            e.reset(goal).unwrap();
            (0..steps)
                .map(|_| e.step(&vec![0.0; na]).unwrap())
                .collect::<Vec<_>>()
        };
        // Out of reach: two steps alike.
        let (plain, paid) = (step(0.0, 2.0, 2), step(3.0, 2.0, 2));
        assert!(plain.iter().all(|r| !r.reached));
        assert_eq!(plain, paid);
        // Within reach from the start (a 1 km radius): the first step reaches and is paid for
        // itself and the 5 steps it leaves.
        let (plain, paid) = (step(0.0, 1000.0, 1), step(3.0, 1000.0, 1));
        assert!(paid[0].reached && paid[0].done);
        assert!((paid[0].reward - plain[0].reward - 3.0 * 6.0).abs() < 1e-9);
    }

    /// Rolling over ends a flight as a fall unless upside-down flight is allowed; then the
    /// same actions fly on, inverted, past the step that fell.
    #[test]
    fn upside_down_flight_is_a_fall_only_when_not_allowed() {
        use rand::SeedableRng;
        let env = flight_env("dragon_light", "energetic", 25);
        let na = env.dims().action;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(4);
        let held: Vec<f32> = (0..na).map(|_| rng.random_range(-1.5..1.5)).collect();
        let actions: Vec<f32> = (0..25).flat_map(|_| held.clone()).collect();
        let goal = env.start() + Vector3::new(100.0, 0.0, 0.0);
        let strict = crate::episode::open_loop(&mut env.clone(), goal, &actions);
        assert!(
            strict.fell && strict.transitions.len() < 25,
            "the held lopsided pose rolls over"
        );
        let last = strict.root_frames.last().unwrap();
        assert!(
            (last.world_from_root * Vector3::y()).y < 0.0,
            "it fell by rolling over"
        );
        assert!(last.position.y > env.start().y - 15.0, "not by dropping");
        let mut free = env.clone();
        free.upside_down = true;
        let on = crate::episode::open_loop(&mut free, goal, &actions);
        assert!(on.transitions.len() > strict.transitions.len());
        let same = on.root_frames.get(strict.transitions.len()).unwrap();
        assert_eq!(same.position, last.position, "the same flight up to there");
        if on.fell {
            let dropped = on
                .root_frames
                .iter()
                .any(|f| f.position.y < env.start().y - 15.0);
            assert!(dropped, "upside down, only a drop is a fall");
        }
    }

    /// Gym-style reset noise: each goal gives its own start, the same one on every reset to it,
    /// every actuated angle and rate within the noise of the reference state; flight starts
    /// where the keyframes do.
    #[test]
    fn planar_resets_are_perturbed_per_goal_within_the_noise() {
        for kind in [TaskKind::Swimmer, TaskKind::Runner, TaskKind::Standup] {
            let mut env = Env::planar(kind).unwrap();
            let w = env.reset_noise;
            assert!(w > 0.0, "{kind:?}");
            let (g1, g2) = (Vector3::new(20.0, 1.0, 3.0), Vector3::new(18.0, -2.0, 0.5));
            env.reset(g1).unwrap();
            let s1 = env.sim.state.clone();
            env.reset(g2).unwrap();
            let s2 = env.sim.state.clone();
            env.reset(g1).unwrap();
            assert_eq!(env.sim.state.q, s1.q, "{kind:?}: same goal, same start");
            assert_eq!(env.sim.state.v, s1.v, "{kind:?}");
            assert_ne!(s1.v, s2.v, "{kind:?}: another goal, another start");
            let dq = (&s1.q - &env.initial.q).amax();
            let dv = (&s1.v - &env.initial.v).amax();
            assert!(
                dq <= w + 1e-12 && dv <= w + 1e-12,
                "{kind:?}: {dq} {dv} > {w}"
            );
            assert!(dv > 0.2 * w, "{kind:?}: rates barely moved ({dv})");
        }
        let mut env = spore_flight(5);
        assert_eq!(env.reset_noise, 0.0);
        env.reset(Vector3::new(5.0, 1.0, 2.0)).unwrap();
        assert_eq!(env.sim.state.q, env.initial.q);
        assert_eq!(env.sim.state.v, env.initial.v);
    }

    /// As in Gym's HalfCheetah, a runner on its back runs on: the step neither ends the episode
    /// nor charges a fall.
    #[test]
    fn a_flipped_runner_is_not_a_fall() {
        let mut env = Env::planar(TaskKind::Runner).unwrap();
        let mut state = env.initial.clone();
        // Root upside down: half a turn about the z axis (qw, qx, qy, qz = 0, 0, 0, 1).
        state.q[3] = 0.0;
        state.q[6] = 1.0;
        state.q[1] += 1.0;
        env.initial = state;
        env.reset_noise = 0.0;
        env.reset(Vector3::zeros()).unwrap();
        let na = env.dims().action;
        let r = env.step(&vec![0.0; na]).unwrap();
        let up = (quat_at(env.sim.state.q.as_slice(), 3) * Vector3::y()).y;
        assert!(up < -0.3, "still upside down: {up}");
        assert!(!r.done && !r.fell, "{r:?}");
        assert!(r.reward > -10.0, "no fall penalty: {}", r.reward);
    }

    #[test]
    fn swimmer_observation_and_reward_shapes() {
        let mut env = Env::planar(TaskKind::Swimmer).unwrap();
        env.reset_noise = 0.0;
        let d = env.dims();
        assert_eq!(d.action, 2);
        assert_eq!(d.task, 0);
        env.reset(Vector3::zeros()).unwrap();
        let mut obs = Vec::new();
        env.observe(&mut obs);
        assert_eq!(obs.len(), d.dynamic + d.task);
        // At rest with the servo at mid range nothing moves: zero speed reward.
        let r = env.step(&[0.0, 0.0]).unwrap();
        assert!(r.reward.abs() < 1e-6, "{r:?}");
        assert!(!r.done);
        // A ball joint's rotation vector comes back from q.
        let pose = actuated_pose(&env.sim.model, env.sim.state.q.as_slice());
        assert_eq!(pose.len(), 2);
    }

    /// Obstacle episodes: the task state grows by four values per obstacle, each goal brings its
    /// own field into the simulator (the same one on every reset to it), and a creature placed
    /// inside an obstacle is charged by Eq. 5.17.
    #[test]
    fn flight_obstacles_enter_the_simulator_and_the_task_state() {
        use rand::SeedableRng;
        let mut env = spore_flight(3);
        let plain = env.dims();
        env.obstacles = Some((ObstacleRegion::default(), 4));
        let d = env.dims();
        assert_eq!(d.task, plain.task + 10 * obstacles::ENCODED);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(2);
        let (g1, g2) = (env.sample_goal(&mut rng), env.sample_goal(&mut rng));
        env.reset(g1).unwrap();
        let field = env.sim.config.environment.obstacles.clone();
        assert_eq!(field.len(), 10);
        let mut obs = Vec::new();
        env.observe(&mut obs);
        assert_eq!(obs.len(), d.dynamic + d.task);
        env.reset(g2).unwrap();
        assert_ne!(env.sim.config.environment.obstacles, field);
        env.reset(g1).unwrap();
        assert_eq!(env.sim.config.environment.obstacles, field);
        // An obstacle around the creature: the step's reward carries the collision term.
        let free = env.step(&vec![0.0; d.action]).unwrap().reward;
        env.reset(g1).unwrap();
        let root = root_position(&env.sim);
        env.sim.config.environment.obstacles[0] = flight_sim::contact::Sphere {
            center: root,
            radius: 0.5,
        };
        let hit = env.step(&vec![0.0; d.action]).unwrap().reward;
        assert!(hit < free - 1.0, "free {free}, inside an obstacle {hit}");
    }
}
