//! The simulator: state, environment (gravity, air or water, wind, ground, obstacles), joint
//! torques (passive springs, damping, PD servos), semi-implicit Euler (default) or RK4
//! integration, joint limits and divergence detection.

use crate::aba::{self, BodyScratch, articulated_dynamics, kinematics, quat_at, set_quat};
use crate::aero;
use crate::contact::{self, Ground, Sphere};
use crate::model::{JointKind, Model};
use crate::servo;
use crate::spatial::{Transform, integrate_rotation, join, spatial_inertia};
use nalgebra::{DVector, Matrix6, Quaternion, UnitQuaternion, Vector3, Vector6};

/// Errors raised while stepping.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SimError {
    #[error("simulation diverged at step {step} (t = {time:.3} s) in body `{body}`: {reason}")]
    Diverged {
        step: u64,
        time: f64,
        body: String,
        reason: String,
    },
    #[error("state has {got} {what}: expected {expected} for creature `{creature}`")]
    Shape {
        what: &'static str,
        got: usize,
        expected: usize,
        creature: String,
    },
}

/// Time integration scheme.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Integrator {
    /// v ← v + dt·q̈(q, v); q ← q ⊕ dt·v (symplectic Euler), as in the thesis' DART setup.
    SemiImplicitEuler,
    /// Classical fourth-order Runge–Kutta (for validation).
    Rk4,
}

/// The surrounding medium and world.
#[derive(Debug, Clone, PartialEq)]
pub struct Environment {
    /// Gravity acceleration (m/s²), world frame; (0, −9.81, 0) by default.
    pub gravity: Vector3<f64>,
    /// Fluid density for the thin-shell forces (air 1.275, water ≈ 1000).
    pub density: f64,
    /// Uniform wind / current velocity (world frame).
    pub wind: Vector3<f64>,
    /// Per-polygon lift and drag on shells (Eq. 5.12).
    pub aerodynamics: bool,
    /// Buoyancy ρ·V·g upwards at each body's centre of mass (water; uses shape volumes).
    pub buoyancy: bool,
    /// Linear viscous drag −c·v on every body's centre of mass (N·s/m per kg; swimmer medium).
    pub viscous_drag: f64,
    pub ground: Option<Ground>,
    pub obstacles: Vec<Sphere>,
}

impl Environment {
    /// Air at the thesis density with gravity 9.81.
    pub fn air() -> Environment {
        Environment {
            gravity: Vector3::new(0.0, -9.81, 0.0),
            density: aero::AIR_DENSITY,
            wind: Vector3::zeros(),
            aerodynamics: true,
            buoyancy: false,
            viscous_drag: 0.0,
            ground: None,
            obstacles: Vec::new(),
        }
    }
    /// Water for the turtle: the thesis assumes zero gravity (neutral buoyancy); drag from the
    /// same thin-shell model at water density.
    pub fn water_zero_gravity() -> Environment {
        Environment {
            gravity: Vector3::zeros(),
            density: 1000.0,
            ..Environment::air()
        }
    }
    /// Water with gravity and buoyancy.
    pub fn water() -> Environment {
        Environment {
            density: 1000.0,
            buoyancy: true,
            ..Environment::air()
        }
    }
    /// The default environment of a creature's habitat.
    pub fn for_habitat(h: crate::model::Habitat) -> Environment {
        match h {
            crate::model::Habitat::Air => Environment::air(),
            crate::model::Habitat::Water => Environment::water_zero_gravity(),
            crate::model::Habitat::Ground => Environment {
                ground: Some(Ground::default()),
                ..Environment::air()
            },
        }
    }
    /// Nothing: no gravity, no fluid (for conservation tests).
    pub fn vacuum() -> Environment {
        Environment {
            gravity: Vector3::zeros(),
            aerodynamics: false,
            ..Environment::air()
        }
    }
}

/// Simulation settings.
#[derive(Debug, Clone, PartialEq)]
pub struct SimConfig {
    /// Physics time step (thesis: 0.001 s).
    pub dt: f64,
    pub integrator: Integrator,
    pub environment: Environment,
    /// Divergence threshold on the kinetic energy per kilogram (J/kg).
    pub max_specific_energy: f64,
    /// Semi-implicit Euler with a free-floating root: set the base velocity from the discrete
    /// impulse–momentum balance so that momentum is conserved exactly without external forces.
    pub conserve_momentum: bool,
}

impl Default for SimConfig {
    fn default() -> Self {
        SimConfig {
            dt: 0.001,
            integrator: Integrator::SemiImplicitEuler,
            environment: Environment::air(),
            max_specific_energy: 1e6,
            conserve_momentum: true,
        }
    }
}

/// Generalized positions and velocities.
#[derive(Debug, Clone, PartialEq)]
pub struct State {
    /// Positions: free (x, y, z, qw, qx, qy, qz), ball (qw, qx, qy, qz), angles.
    pub q: DVector<f64>,
    /// Velocities: free (ω_body, v_body), ball ω_child, angle rates.
    pub v: DVector<f64>,
    pub time: f64,
    pub step: u64,
}

impl State {
    /// All joints at zero angle, identity quaternions, at rest.
    pub fn zero(model: &Model) -> State {
        let mut q = DVector::zeros(model.nq);
        for b in &model.bodies {
            match b.joint.kind {
                JointKind::Free => {
                    q[b.q_index] = b.parent_from_joint.x;
                    q[b.q_index + 1] = b.parent_from_joint.y;
                    q[b.q_index + 2] = b.parent_from_joint.z;
                    q[b.q_index + 3] = 1.0;
                }
                JointKind::Ball => q[b.q_index] = 1.0,
                _ => {}
            }
        }
        State {
            q,
            v: DVector::zeros(model.nv),
            time: 0.0,
            step: 0,
        }
    }
}

/// Energy report.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Energy {
    pub kinetic: f64,
    /// Gravity potential (relative to y = 0) plus passive springs.
    pub potential: f64,
}

impl Energy {
    pub fn total(&self) -> f64 {
        self.kinetic + self.potential
    }
}

/// A model, its settings, state, servo targets and preallocated scratch.
#[derive(Debug, Clone)]
pub struct Simulator {
    pub model: Model,
    pub config: SimConfig,
    pub state: State,
    /// Servo target positions in the layout of q (only actuated joints are read).
    pub target: DVector<f64>,
    /// Extra joint forces added every step (layout of v).
    pub applied: DVector<f64>,
    /// Servo torques of the last step (layout of v), for effort terms.
    pub servo_torque: DVector<f64>,
    /// Deepest penetration of any body's contact points into an obstacle in the last step (m).
    pub obstacle_depth: f64,
    scratch: Vec<BodyScratch>,
    /// Kinematics at zero velocity for the joint stops' impulse responses.
    impulse_scratch: Vec<BodyScratch>,
    tau: DVector<f64>,
    armature: DVector<f64>,
    servo_implicit: DVector<f64>,
    v_joints: DVector<f64>,
    /// q of the positions currently in `scratch` (reused by the next evaluation).
    positions_q: DVector<f64>,
    positions_valid: bool,
    qdd: DVector<f64>,
    rk: Rk4Buffers,
    contact_points: Vec<Vec<contact::ContactPoint>>,
}

#[derive(Debug, Clone)]
struct Rk4Buffers {
    q0: DVector<f64>,
    v0: DVector<f64>,
    qs: DVector<f64>,
    vs: DVector<f64>,
    kq: [DVector<f64>; 4],
    kv: [DVector<f64>; 4],
}

impl Simulator {
    /// A simulator at the zero state with targets at the zero pose.
    pub fn new(model: Model, config: SimConfig) -> Simulator {
        let state = State::zero(&model);
        let (nq, nv) = (model.nq, model.nv);
        let contact_points = model.bodies.iter().map(contact::contact_points).collect();
        Simulator {
            target: state.q.clone(),
            applied: DVector::zeros(nv),
            servo_torque: DVector::zeros(nv),
            obstacle_depth: 0.0,
            scratch: vec![BodyScratch::default(); model.bodies.len()],
            impulse_scratch: Vec::new(),
            tau: DVector::zeros(nv),
            armature: DVector::zeros(nv),
            servo_implicit: DVector::zeros(nv),
            v_joints: DVector::zeros(nv),
            positions_q: DVector::zeros(nq),
            positions_valid: false,
            qdd: DVector::zeros(nv),
            rk: Rk4Buffers {
                q0: DVector::zeros(nq),
                v0: DVector::zeros(nv),
                qs: DVector::zeros(nq),
                vs: DVector::zeros(nv),
                kq: std::array::from_fn(|_| DVector::zeros(nq)),
                kv: std::array::from_fn(|_| DVector::zeros(nv)),
            },
            contact_points,
            model,
            config,
            state,
        }
    }

    /// Sets the servo targets from an action vector (§5.3.1: the action is a target pose): one
    /// value per actuated DoF in body order — angles for revolute/universal joints, a rotation
    /// vector for ball joints. Its length is `model.actuated_dof()`.
    pub fn set_action(&mut self, action: &[f64]) -> Result<(), SimError> {
        self.check_len("action values", action.len(), self.model.actuated_dof())?;
        let mut k = 0;
        for b in self.model.bodies.iter().filter(|b| b.joint.actuated) {
            let n = b.joint.kind.nv();
            let a = &action[k..k + n];
            match b.joint.kind {
                JointKind::Ball => {
                    let r = UnitQuaternion::from_scaled_axis(Vector3::new(a[0], a[1], a[2]));
                    set_quat(self.target.as_mut_slice(), b.q_index, &r);
                }
                _ => {
                    for (i, x) in a.iter().enumerate() {
                        self.target[b.q_index + i] = *x;
                    }
                }
            }
            k += n;
        }
        Ok(())
    }

    /// Replaces the state (checking its dimensions).
    pub fn set_state(&mut self, state: State) -> Result<(), SimError> {
        self.check_len("positions", state.q.len(), self.model.nq)?;
        self.check_len("velocities", state.v.len(), self.model.nv)?;
        self.state = state;
        Ok(())
    }

    fn check_len(&self, what: &'static str, got: usize, expected: usize) -> Result<(), SimError> {
        if got != expected {
            return Err(SimError::Shape {
                what,
                got,
                expected,
                creature: self.model.name.clone(),
            });
        }
        Ok(())
    }

    /// Per-body scratch of the last dynamics evaluation (world poses, velocities).
    pub fn bodies(&self) -> &[BodyScratch] {
        &self.scratch
    }

    /// Recomputes kinematics for the current state (world poses for export and reports).
    pub fn update_kinematics(&mut self) {
        kinematics(
            &self.model,
            self.state.q.as_slice(),
            self.state.v.as_slice(),
            &mut self.scratch,
        );
    }

    /// Energy of the current state.
    pub fn energy(&mut self) -> Energy {
        self.update_kinematics();
        let kinetic = aba::kinetic_energy(&self.model, &self.scratch);
        let g = self.config.environment.gravity;
        let mut potential = 0.0;
        for (i, b) in self.model.bodies.iter().enumerate() {
            potential -= b.mass * g.dot(&aba::com_world(&self.model, &self.scratch, i));
            let k = b.joint.stiffness;
            if k > 0.0 {
                let d = spring_deflection(
                    &b.joint.kind,
                    &b.joint.rest,
                    self.state.q.as_slice(),
                    b.q_index,
                );
                potential += 0.5 * k * d.norm_squared();
            }
        }
        Energy { kinetic, potential }
    }

    /// Total spatial momentum (angular about the world origin; linear), world frame.
    pub fn momentum(&mut self) -> Vector6<f64> {
        self.update_kinematics();
        aba::momentum(&self.model, &self.scratch)
    }

    /// Axis-aligned world bounding box (min, max) of all shapes and shells in the current pose.
    pub fn bounding_box(&mut self) -> (Vector3<f64>, Vector3<f64>) {
        self.update_kinematics();
        let mut lo = Vector3::repeat(f64::INFINITY);
        let mut hi = Vector3::repeat(f64::NEG_INFINITY);
        for (b, sc) in self.model.bodies.iter().zip(&self.scratch) {
            let mut add = |p: Vector3<f64>| {
                let w = sc.position + sc.world_from_body * p;
                lo = lo.inf(&w);
                hi = hi.sup(&w);
            };
            if let Some(shape) = &b.shape {
                let h = shape.half_extents();
                for k in 0..8 {
                    let sign = |bit: usize| if k & bit == 0 { -1.0 } else { 1.0 };
                    add(b.com + Vector3::new(sign(1) * h.x, sign(2) * h.y, sign(4) * h.z));
                }
            }
            for shell in &b.shells {
                for v in &shell.vertices {
                    add(*v);
                }
            }
        }
        (lo, hi)
    }

    /// Total centre of mass.
    pub fn center_of_mass(&mut self) -> Vector3<f64> {
        self.update_kinematics();
        let mut c = Vector3::zeros();
        for i in 0..self.model.bodies.len() {
            c += aba::com_world(&self.model, &self.scratch, i) * self.model.bodies[i].mass;
        }
        c / self.model.mass()
    }

    /// Advances one time step.
    pub fn step(&mut self) -> Result<(), SimError> {
        self.check_len("servo targets", self.target.len(), self.model.nq)?;
        self.check_len("applied joint forces", self.applied.len(), self.model.nv)?;
        self.check_len("positions", self.state.q.len(), self.model.nq)?;
        self.check_len("velocities", self.state.v.len(), self.model.nv)?;
        let dt = self.config.dt;
        match self.config.integrator {
            Integrator::SemiImplicitEuler => {
                let q = std::mem::take(&mut self.state.q);
                let v = std::mem::take(&mut self.state.v);
                let r = self.accelerations(&q, &v, true);
                self.state.q = q;
                self.state.v = v;
                r?;
                let target = self.momentum_after_impulse(dt);
                self.state.v.axpy(dt, &self.qdd, 1.0);
                self.limit_impulses(dt);
                integrate_positions(&self.model, &mut self.state.q, &self.state.v, dt);
                self.clamp_to_limits();
                if let Some(h) = target {
                    self.project_base_velocity(&h);
                }
            }
            Integrator::Rk4 => {
                self.rk4_step(dt)?;
                self.clamp_to_limits();
                self.limit_impulses(0.0);
            }
        }
        self.state.time += dt;
        self.state.step += 1;
        self.check_finite()
    }

    /// Joint accelerations q̈ at an arbitrary state (servo targets and environment as set).
    pub fn accelerations_at(&mut self, state: &State) -> Result<DVector<f64>, SimError> {
        self.check_len("positions", state.q.len(), self.model.nq)?;
        self.check_len("velocities", state.v.len(), self.model.nv)?;
        self.accelerations(&state.q, &state.v, false)?;
        Ok(self.qdd.clone())
    }

    /// Advances `n` steps.
    pub fn run(&mut self, n: usize) -> Result<(), SimError> {
        for _ in 0..n {
            self.step()?;
        }
        Ok(())
    }

    /// With a free-floating root and `conserve_momentum`, the total world momentum after the
    /// step: h + dt·Σ external wrenches (the discrete impulse–momentum balance).
    fn momentum_after_impulse(&self, dt: f64) -> Option<Vector6<f64>> {
        if !self.config.conserve_momentum || !self.single_free_root() {
            return None;
        }
        let mut h = aba::momentum(&self.model, &self.scratch);
        for (i, sc) in self.scratch.iter().enumerate() {
            let mut f = sc.f_ext;
            if i == 0 {
                for k in 0..6 {
                    f[k] += self.applied[k];
                }
            }
            let r = sc.world_from_body;
            let (n, ff) = (
                r * Vector3::new(f[0], f[1], f[2]),
                r * Vector3::new(f[3], f[4], f[5]),
            );
            h += join(&(n + sc.position.cross(&ff)), &ff) * dt;
        }
        Some(h)
    }

    fn single_free_root(&self) -> bool {
        self.model
            .bodies
            .first()
            .is_some_and(|b| b.joint.kind == JointKind::Free)
            && self.model.bodies.iter().skip(1).all(|b| b.parent.is_some())
    }

    /// Sets the base velocity so that the total momentum equals `h` at the new configuration
    /// and joint velocities (composite rigid-body inertia of the whole tree).
    fn project_base_velocity(&mut self, h: &Vector6<f64>) {
        self.v_joints.copy_from(&self.state.v);
        for k in 0..6 {
            self.v_joints[k] = 0.0;
        }
        kinematics(
            &self.model,
            self.state.q.as_slice(),
            self.v_joints.as_slice(),
            &mut self.scratch,
        );
        self.positions_q.copy_from(&self.state.q);
        self.positions_valid = true;
        let h_joints = aba::momentum(&self.model, &self.scratch);
        let mut inertia = Matrix6::zeros();
        for (b, sc) in self.model.bodies.iter().zip(&self.scratch) {
            // Spatial inertia about the world origin from the world COM and rotated inertia.
            let r = &sc.world_from_body;
            let c = sc.position + r * b.com;
            inertia += spatial_inertia(b.mass, &c, &(r * b.inertia_com * r.transpose()));
        }
        if let Some(chol) = inertia.cholesky() {
            let v_world = chol.solve(&(h - h_joints));
            let base = &self.scratch[0];
            let base_from_world = Transform {
                e: base.world_from_body.transpose(),
                r: base.position,
            };
            let vb = base_from_world.apply_motion(&v_world);
            for k in 0..6 {
                self.state.v[k] = vb[k];
            }
        }
    }

    fn rk4_step(&mut self, dt: f64) -> Result<(), SimError> {
        let mut rk = std::mem::replace(
            &mut self.rk,
            Rk4Buffers {
                q0: DVector::zeros(0),
                v0: DVector::zeros(0),
                qs: DVector::zeros(0),
                vs: DVector::zeros(0),
                kq: std::array::from_fn(|_| DVector::zeros(0)),
                kv: std::array::from_fn(|_| DVector::zeros(0)),
            },
        );
        rk.q0.copy_from(&self.state.q);
        rk.v0.copy_from(&self.state.v);
        let mut qs = std::mem::take(&mut rk.qs);
        let mut vs = std::mem::take(&mut rk.vs);
        qs.copy_from(&self.state.q);
        vs.copy_from(&self.state.v);
        let mut result = Ok(());
        for s in 0..4 {
            if let Err(e) = self.accelerations(&qs, &vs, s == 0) {
                result = Err(e);
                break;
            }
            position_rates(&self.model, &qs, &vs, &mut rk.kq[s]);
            rk.kv[s].copy_from(&self.qdd);
            if s < 3 {
                let h = if s == 2 { dt } else { 0.5 * dt };
                qs.copy_from(&rk.q0);
                qs.axpy(h, &rk.kq[s], 1.0);
                vs.copy_from(&rk.v0);
                vs.axpy(h, &rk.kv[s], 1.0);
                normalize_quaternions(&self.model, &mut qs);
            }
        }
        if result.is_ok() {
            for s in 0..4 {
                let w = dt / 6.0 * if s == 1 || s == 2 { 2.0 } else { 1.0 };
                self.state.q.axpy(w, &rk.kq[s], 1.0);
                self.state.v.axpy(w, &rk.kv[s], 1.0);
            }
            normalize_quaternions(&self.model, &mut self.state.q);
        }
        rk.qs = qs;
        rk.vs = vs;
        self.rk = rk;
        result
    }

    /// Evaluates joint forces, external forces and the ABA at (q, v) into `self.qdd`.
    fn accelerations(
        &mut self,
        q: &DVector<f64>,
        v: &DVector<f64>,
        record: bool,
    ) -> Result<(), SimError> {
        if !(self.positions_valid && self.positions_q == *q) {
            aba::positions(&self.model, q.as_slice(), &mut self.scratch);
        }
        self.positions_valid = false;
        let model = &self.model;
        aba::velocities(model, v.as_slice(), &mut self.scratch);
        if record {
            let ke = aba::kinetic_energy(model, &self.scratch);
            let limit = self.config.max_specific_energy * model.mass();
            if !ke.is_finite() || ke > limit {
                let (body, speed) = self.fastest_body();
                return Err(self.diverged(
                    body,
                    format!(
                        "kinetic energy {ke:.3e} J exceeds {limit:.3e} J (body speed {speed:.3e})"
                    ),
                ));
            }
        }
        // Joint forces; with the semi-implicit integrator, damping, springs and servos are
        // evaluated at the next step's velocity (implicit terms become joint armature).
        let h = match self.config.integrator {
            Integrator::SemiImplicitEuler => self.config.dt,
            Integrator::Rk4 => 0.0,
        };
        self.tau.copy_from(&self.applied);
        self.armature.fill(0.0);
        self.servo_implicit.fill(0.0);
        for b in &model.bodies {
            let j = &b.joint;
            let (qi, vi, n) = (b.q_index, b.v_index, j.kind.nv());
            if n == 0 || j.kind == JointKind::Free {
                continue;
            }
            let qs = q.as_slice();
            if j.stiffness > 0.0 {
                let d = spring_deflection(&j.kind, &j.rest, qs, qi);
                for k in 0..n {
                    self.tau[vi + k] -= j.stiffness * (d[k] + h * v[vi + k]);
                    self.armature[vi + k] += j.stiffness * h * h;
                }
            }
            for k in 0..n {
                self.tau[vi + k] -= j.damping * v[vi + k];
                self.armature[vi + k] += j.damping * h;
            }
            if j.actuated {
                let t = servo::pd_torque(j, qs, v.as_slice(), self.target.as_slice(), qi, vi, h);
                for k in 0..n {
                    self.tau[vi + k] += t.explicit[k];
                    self.armature[vi + k] += t.implicit[k];
                    if record {
                        self.servo_torque[vi + k] = t.explicit[k];
                        self.servo_implicit[vi + k] = t.implicit[k];
                    }
                }
            }
        }
        // External forces (body coordinates).
        let env = &self.config.environment;
        if record {
            self.obstacle_depth = 0.0;
        }
        for (i, b) in model.bodies.iter().enumerate() {
            let sc = &mut self.scratch[i];
            let body_from_world = sc.world_from_body.transpose();
            let mut g = env.gravity;
            if env.buoyancy
                && let Some(shape) = &b.shape
            {
                g -= env.gravity * (env.density * shape.volume() / b.mass);
            }
            let fg = body_from_world * (g * b.mass);
            let mut f = join(&b.com.cross(&fg), &fg);
            if env.viscous_drag > 0.0 {
                let w = Vector3::new(sc.velocity[0], sc.velocity[1], sc.velocity[2]);
                let vc = Vector3::new(sc.velocity[3], sc.velocity[4], sc.velocity[5])
                    + w.cross(&b.com)
                    - body_from_world * env.wind;
                let fd = -vc * (env.viscous_drag * b.mass);
                f += join(&b.com.cross(&fd), &fd);
            }
            if env.aerodynamics && !b.shells.is_empty() {
                let wind_body = body_from_world * env.wind;
                for shell in &b.shells {
                    f += aero::shell_force(shell, &sc.velocity, &wind_body, env.density);
                }
            }
            if env.ground.is_some() || !env.obstacles.is_empty() {
                f += contact::contact_force(
                    &self.contact_points[i],
                    sc,
                    env.ground.as_ref(),
                    &env.obstacles,
                );
                if record && !env.obstacles.is_empty() {
                    let d = contact::obstacle_depth(&self.contact_points[i], sc, &env.obstacles);
                    self.obstacle_depth = self.obstacle_depth.max(d);
                }
            }
            sc.f_ext = f;
        }
        for (i, b) in model.bodies.iter().enumerate() {
            let (vi, n) = (b.v_index, b.joint.kind.nv());
            let bad_tau = self.tau.as_slice()[vi..vi + n]
                .iter()
                .any(|t| !t.is_finite());
            if bad_tau || self.scratch[i].f_ext.iter().any(|f| !f.is_finite()) {
                return Err(self.diverged(i, "non-finite joint or external force (NaN/inf)".into()));
            }
        }
        let r = articulated_dynamics(
            model,
            self.tau.as_slice(),
            self.armature.as_slice(),
            &mut self.scratch,
            self.qdd.as_mut_slice(),
        );
        if let Err(i) = r {
            return Err(self.diverged(i, "singular articulated inertia".into()));
        }
        if record {
            // Servo torque actually applied: explicit part − c·q̈.
            for k in 0..self.qdd.len() {
                self.servo_torque[k] -= self.servo_implicit[k] * self.qdd[k];
            }
        }
        Ok(())
    }

    fn fastest_body(&self) -> (usize, f64) {
        let mut best = (0, -1.0);
        for (i, s) in self.scratch.iter().enumerate() {
            let sp = s.velocity.norm();
            if !sp.is_finite() {
                return (i, sp);
            }
            if sp > best.1 {
                best = (i, sp);
            }
        }
        best
    }

    fn diverged(&self, body: usize, reason: String) -> SimError {
        SimError::Diverged {
            step: self.state.step,
            time: self.state.time,
            body: self
                .model
                .bodies
                .get(body)
                .map(|b| b.name.clone())
                .unwrap_or_default(),
            reason,
        }
    }

    fn check_finite(&self) -> Result<(), SimError> {
        for (i, b) in self.model.bodies.iter().enumerate() {
            let qs = &self.state.q.as_slice()[b.q_index..b.q_index + b.joint.kind.nq()];
            let vs = &self.state.v.as_slice()[b.v_index..b.v_index + b.joint.kind.nv()];
            if qs.iter().chain(vs).any(|x| !x.is_finite()) {
                return Err(
                    self.diverged(i, "non-finite joint position or velocity (NaN/inf)".into())
                );
            }
        }
        Ok(())
    }

    /// Hard joint stops as inelastic impulses. With `dt` > 0 (semi-implicit Euler, before the
    /// positions move) a coordinate whose step would carry it past a limit gets the velocity
    /// that lands it there; with `dt` = 0 (after an RK4 step, positions clamped) a coordinate
    /// on a limit loses its outward velocity. Each impulse acts through the joint-space
    /// inertia (Δv = λ·M⁻¹eᵢ, λ ≥ 0, sequential impulses over the active stops), so the parent
    /// takes the stop's reaction and the tree's momentum is kept. Zeroing only the joint's rate
    /// left the reaction of a servo pushing into its stop on the parent, unbalanced, every
    /// step; that spun up the stand-up humanoid's limbs until the simulation diverged. The RK4
    /// stop comes after the base has turned against the overshoot, so a servo held against it
    /// still leaks a little energy.
    fn limit_impulses(&mut self, dt: f64) {
        // (velocity index, allowed direction, velocity bound): sign·(v − bound) ≥ 0.
        let mut active: Vec<(usize, f64, f64)> = Vec::new();
        for b in &self.model.bodies {
            let Some((lo, hi)) = &b.joint.limits else {
                continue;
            };
            for k in 0..b.joint.kind.nv() {
                let (q, v) = (self.state.q[b.q_index + k], self.state.v[b.v_index + k]);
                let vi = b.v_index + k;
                if dt > 0.0 {
                    let next = q + dt * v;
                    if next < lo[k] {
                        active.push((vi, 1.0, (lo[k] - q) / dt));
                    } else if next > hi[k] {
                        active.push((vi, -1.0, (hi[k] - q) / dt));
                    }
                } else if q <= lo[k] && v < 0.0 {
                    active.push((vi, 1.0, 0.0));
                } else if q >= hi[k] && v > 0.0 {
                    active.push((vi, -1.0, 0.0));
                }
            }
        }
        if active.is_empty() {
            return;
        }
        let Some(columns) = self.unit_impulse_responses(&active) else {
            for &(vi, sign, bound) in &active {
                self.state.v[vi] = bound + sign * (sign * (self.state.v[vi] - bound)).max(0.0);
            }
            return;
        };
        let mut lambda = vec![0.0; active.len()];
        for _sweep in 0..STOP_SWEEPS {
            for (j, &(vi, sign, bound)) in active.iter().enumerate() {
                let d = columns[j][vi];
                if d <= 0.0 {
                    continue;
                }
                let next = (lambda[j] - sign * (self.state.v[vi] - bound) / d).max(0.0);
                self.state
                    .v
                    .axpy(sign * (next - lambda[j]), &columns[j], 1.0);
                lambda[j] = next;
            }
        }
    }

    /// Puts every coordinate past a joint limit back on it (positions only).
    fn clamp_to_limits(&mut self) {
        for b in &self.model.bodies {
            if let Some((lo, hi)) = &b.joint.limits {
                for k in 0..b.joint.kind.nv() {
                    let q = &mut self.state.q[b.q_index + k];
                    *q = q.clamp(lo[k], hi[k]);
                }
            }
        }
    }

    /// M⁻¹eᵢ for each active stop's coordinate i at the current positions: the velocity change
    /// of a unit impulse there (ABA with no velocity, no external force, τ = eᵢ, and the step's
    /// joint armature, so that M is the inertia the step's servo accelerations saw). None when
    /// an articulated inertia is singular.
    fn unit_impulse_responses(
        &mut self,
        active: &[(usize, f64, f64)],
    ) -> Option<Vec<DVector<f64>>> {
        let model = &self.model;
        let nv = model.nv;
        self.impulse_scratch
            .resize(model.bodies.len(), BodyScratch::default());
        aba::kinematics(
            model,
            self.state.q.as_slice(),
            &vec![0.0; nv],
            &mut self.impulse_scratch,
        );
        for sc in &mut self.impulse_scratch {
            sc.f_ext = Vector6::zeros();
        }
        let mut unit = vec![0.0; nv];
        let mut out = Vec::with_capacity(active.len());
        for &(vi, ..) in active {
            unit.fill(0.0);
            *unit.get_mut(vi)? = 1.0;
            let mut col = DVector::zeros(nv);
            aba::articulated_dynamics(
                model,
                &unit,
                self.armature.as_slice(),
                &mut self.impulse_scratch,
                col.as_mut_slice(),
            )
            .ok()?;
            out.push(col);
        }
        Some(out)
    }
}

/// Gauss–Seidel sweeps over the active joint stops of one step.
const STOP_SWEEPS: usize = 8;

/// Spring deflection q − rest (rotation vector of rest⁻¹·q for ball joints).
fn spring_deflection(kind: &JointKind, rest: &[f64; 3], q: &[f64], qi: usize) -> Vector3<f64> {
    match kind {
        JointKind::Revolute { .. } => Vector3::new(q[qi] - rest[0], 0.0, 0.0),
        JointKind::Universal { .. } => Vector3::new(q[qi] - rest[0], q[qi + 1] - rest[1], 0.0),
        JointKind::Ball => {
            let r = UnitQuaternion::from_scaled_axis(Vector3::new(rest[0], rest[1], rest[2]));
            (r.inverse() * quat_at(q, qi)).scaled_axis()
        }
        _ => Vector3::zeros(),
    }
}

/// q ← q ⊕ h·v: angles add, quaternions rotate by the exponential map, the free base moves
/// by h·R_new·v_linear.
pub fn integrate_positions(model: &Model, q: &mut DVector<f64>, v: &DVector<f64>, h: f64) {
    let qs = q.as_mut_slice();
    for b in &model.bodies {
        let (qi, vi) = (b.q_index, b.v_index);
        match b.joint.kind {
            JointKind::Fixed => {}
            JointKind::Revolute { .. } => qs[qi] += h * v[vi],
            JointKind::Universal { .. } => {
                qs[qi] += h * v[vi];
                qs[qi + 1] += h * v[vi + 1];
            }
            JointKind::Ball => {
                let w = Vector3::new(v[vi], v[vi + 1], v[vi + 2]);
                let r = integrate_rotation(&quat_at(qs, qi), &w, h);
                set_quat(qs, qi, &r);
            }
            JointKind::Free => {
                let w = Vector3::new(v[vi], v[vi + 1], v[vi + 2]);
                let lin = Vector3::new(v[vi + 3], v[vi + 4], v[vi + 5]);
                let r0 = quat_at(qs, qi + 3);
                // New orientation first: for a body spinning about its origin this keeps the
                // origin on its straight world path to O(dt³) per step.
                let r = integrate_rotation(&r0, &w, h);
                let dp = r * (lin * h);
                qs[qi] += dp.x;
                qs[qi + 1] += dp.y;
                qs[qi + 2] += dp.z;
                set_quat(qs, qi + 3, &r);
            }
        }
    }
}

/// dq/dt for the RK4 scheme (quaternion rates ½·q⊗(0, ω)).
fn position_rates(model: &Model, q: &DVector<f64>, v: &DVector<f64>, out: &mut DVector<f64>) {
    for b in &model.bodies {
        let (qi, vi) = (b.q_index, b.v_index);
        let quat_rate = |qq: UnitQuaternion<f64>, w: Vector3<f64>| -> Quaternion<f64> {
            qq.into_inner() * Quaternion::new(0.0, w.x, w.y, w.z) * 0.5
        };
        match b.joint.kind {
            JointKind::Fixed => {}
            JointKind::Revolute { .. } => out[qi] = v[vi],
            JointKind::Universal { .. } => {
                out[qi] = v[vi];
                out[qi + 1] = v[vi + 1];
            }
            JointKind::Ball => {
                let w = Vector3::new(v[vi], v[vi + 1], v[vi + 2]);
                let d = quat_rate(quat_at(q.as_slice(), qi), w);
                out[qi] = d.w;
                out[qi + 1] = d.i;
                out[qi + 2] = d.j;
                out[qi + 3] = d.k;
            }
            JointKind::Free => {
                let w = Vector3::new(v[vi], v[vi + 1], v[vi + 2]);
                let lin = Vector3::new(v[vi + 3], v[vi + 4], v[vi + 5]);
                let r = quat_at(q.as_slice(), qi + 3);
                let p = r * lin;
                out[qi] = p.x;
                out[qi + 1] = p.y;
                out[qi + 2] = p.z;
                let d = quat_rate(r, w);
                out[qi + 3] = d.w;
                out[qi + 4] = d.i;
                out[qi + 5] = d.j;
                out[qi + 6] = d.k;
            }
        }
    }
}

fn normalize_quaternions(model: &Model, q: &mut DVector<f64>) {
    for b in &model.bodies {
        let i = match b.joint.kind {
            JointKind::Free => b.q_index + 3,
            JointKind::Ball => b.q_index,
            _ => continue,
        };
        let r = quat_at(q.as_slice(), i);
        set_quat(q.as_mut_slice(), i, &r);
    }
}
