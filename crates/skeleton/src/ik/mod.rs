//! Damped-least-squares inverse kinematics with a backtracking line search (thesis §3.4.1).
//!
//! Each iteration linearises the weighted target errors `e` around the current pose and solves
//! `Δ = Jᵀ (J Jᵀ + λ² I)⁻¹ e`. Unknowns per active joint follow its limit: an unlimited joint
//! gets the local log-map chart `q ← q · exp(δ)`, a hinge its angle, a box limit the rotation
//! vector itself, a cone its swing (radial and tangential) and twist; plus the root
//! translation if enabled. Unknowns that would push a joint through its limit sit out the
//! iteration (an active set found by probing). The step is halved until the limit-projected
//! pose lowers the total squared error `Σ w ‖p − target‖²`.

mod dof;

use dof::Dof;

use crate::limits::JointLimits;
use crate::{ForwardKinematics, Pose, RigidTransform, Skeleton};
use glam::DVec3;

/// One end-effector goal: joint `joint`'s world position should reach `position`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IkTarget {
    pub joint: usize,
    pub position: DVec3,
    /// Relative importance (≥ 0) in the squared error.
    pub weight: f64,
}

impl From<(usize, DVec3, f64)> for IkTarget {
    fn from((joint, position, weight): (usize, DVec3, f64)) -> Self {
        Self {
            joint,
            position,
            weight,
        }
    }
}

/// Input the solver cannot work with.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum IkError {
    #[error("target {target}: joint index {joint} is out of range (skeleton has {joints} joints)")]
    TargetJoint {
        target: usize,
        joint: usize,
        joints: usize,
    },
    #[error("target {target}: position or weight is not finite, or the weight is negative")]
    BadTarget { target: usize },
    #[error("active joint index {joint} is out of range (skeleton has {joints} joints)")]
    ActiveJoint { joint: usize, joints: usize },
    #[error("pose has {rotations} rotations, skeleton has {joints} joints")]
    PoseSize { rotations: usize, joints: usize },
    #[error("damping must be positive and finite, got {0}")]
    Damping(f64),
}

/// Solver settings.
#[derive(Clone, Debug, PartialEq)]
pub struct IkSolver {
    pub max_iterations: usize,
    /// Converged when every target is within this distance (metres).
    pub tolerance: f64,
    /// λ of the damped pseudo-inverse (metres).
    pub damping: f64,
    /// Step halvings tried per iteration before giving up.
    pub max_line_search_steps: usize,
    /// Also solve for the root translation.
    pub move_root: bool,
    /// Joints whose rotations may change; `None` = every ancestor of a target.
    pub active_joints: Option<Vec<usize>>,
}

impl Default for IkSolver {
    fn default() -> Self {
        Self {
            max_iterations: 200,
            tolerance: 1e-4,
            damping: 0.05,
            max_line_search_steps: 12,
            move_root: false,
            active_joints: None,
        }
    }
}

/// Outcome of [`IkSolver::solve`].
#[derive(Clone, Debug, PartialEq)]
pub struct IkReport {
    /// Accepted steps.
    pub iterations: usize,
    /// Largest target distance (metres) at the end.
    pub max_error: f64,
    /// `max_error <= tolerance`.
    pub converged: bool,
}

/// Size (radians) of the probe step that detects limits blocking the step.
const PROBE_ANGLE: f64 = 1e-4;

struct Problem<'a> {
    skeleton: &'a Skeleton,
    targets: &'a [IkTarget],
    limits: Option<&'a JointLimits>,
}

impl Problem<'_> {
    /// `(Σ w ‖p − target‖², max ‖p − target‖)` for the transforms in `fk`.
    fn error(&self, fk: &ForwardKinematics) -> (f64, f64) {
        let mut total = 0.0;
        let mut max: f64 = 0.0;
        for t in self.targets {
            let p = fk
                .world_from_joint
                .get(t.joint)
                .map_or(DVec3::ZERO, |w| w.translation);
            let d = (t.position - p).length();
            total += t.weight * d * d;
            max = max.max(d);
        }
        (total, max)
    }

    fn evaluate(&self, pose: &Pose, fk: &mut ForwardKinematics) -> (f64, f64) {
        fk.compute(self.skeleton, pose, RigidTransform::IDENTITY);
        self.error(fk)
    }
}

impl IkSolver {
    /// Moves `pose` towards `targets`, keeping every rotation inside `limits` (projected after
    /// each step). An unreachable target is not an error: the report says `converged: false`.
    pub fn solve(
        &self,
        skeleton: &Skeleton,
        pose: &mut Pose,
        targets: &[IkTarget],
        limits: Option<&JointLimits>,
    ) -> Result<IkReport, IkError> {
        let joints = skeleton.len();
        self.validate(skeleton, pose, targets)?;
        let active = self.active_set(skeleton, targets);
        let problem = Problem {
            skeleton,
            targets,
            limits,
        };
        if let Some(limits) = limits {
            limits.project_pose(pose);
        }

        // A joint moves a target iff it is a proper ancestor of the target joint.
        let moves: Vec<Vec<bool>> = targets
            .iter()
            .map(|t| {
                let mut m = vec![false; joints];
                for a in skeleton.chain_to_root(t.joint).into_iter().skip(1) {
                    m[a] = true;
                }
                m
            })
            .collect();
        let rows = 3 * targets.len();
        let mut jac = Vec::new();
        let mut residual = vec![0.0; rows];

        let mut fk = ForwardKinematics::default();
        let mut trial_fk = ForwardKinematics::default();
        let (mut energy, mut max_error) = problem.evaluate(pose, &mut fk);
        let mut iterations = 0;
        let mut candidate = pose.clone();

        while iterations < self.max_iterations && max_error > self.tolerance {
            let dofs = dof::build(&active, limits, pose, self.move_root);
            let cols = dofs.len();
            jac.clear();
            jac.resize(rows * cols, 0.0);
            // Weighted Jacobian and residual.
            for (ti, t) in targets.iter().enumerate() {
                let sw = t.weight.sqrt();
                let p = fk.world_from_joint[t.joint].translation;
                let e = (t.position - p) * sw;
                residual[3 * ti..3 * ti + 3].copy_from_slice(&e.to_array());
                for (d, dof) in dofs.iter().enumerate() {
                    let col = match (*dof, dof.joint()) {
                        (Dof::Root(axis), _) => axis * sw,
                        (_, Some(joint)) if moves[ti][joint] => {
                            let w = fk.world_from_joint[joint];
                            let axis = dof.local_axis(pose.rotations[joint]);
                            (w.rotation * axis).cross(p - w.translation) * sw
                        }
                        _ => DVec3::ZERO,
                    };
                    for (r, value) in col.to_array().into_iter().enumerate() {
                        jac[(3 * ti + r) * cols + d] = value;
                    }
                }
            }

            // Unknowns that push a joint outwards through its limit are held for this
            // iteration and the step recomputed without them (a simple active set). If no
            // step length helps, retry holding every unknown the limits clip at all.
            let mut accepted = None;
            for clip_fraction in [0.5, 1e-3] {
                let Some(step) = self.constrained_step(
                    pose,
                    &dofs,
                    limits,
                    (&jac, &residual, rows, cols),
                    clip_fraction,
                    &mut candidate,
                ) else {
                    break;
                };
                // Backtracking line search on the projected pose.
                let mut alpha = 1.0;
                for _ in 0..=self.max_line_search_steps {
                    dof::apply(&dofs, pose, &step, alpha, &mut candidate);
                    if let Some(limits) = problem.limits {
                        limits.project_pose(&mut candidate);
                    }
                    let (e, m) = problem.evaluate(&candidate, &mut trial_fk);
                    if e < energy {
                        accepted = Some((e, m));
                        break;
                    }
                    alpha *= 0.5;
                }
                if accepted.is_some() || limits.is_none() {
                    break;
                }
            }
            let Some((e, m)) = accepted else { break };
            std::mem::swap(pose, &mut candidate);
            std::mem::swap(&mut fk, &mut trial_fk);
            energy = e;
            max_error = m;
            iterations += 1;
        }
        Ok(IkReport {
            iterations,
            max_error,
            converged: max_error <= self.tolerance,
        })
    }

    fn validate(
        &self,
        skeleton: &Skeleton,
        pose: &Pose,
        targets: &[IkTarget],
    ) -> Result<(), IkError> {
        let joints = skeleton.len();
        if !self.damping.is_finite() || self.damping <= 0.0 {
            return Err(IkError::Damping(self.damping));
        }
        if pose.rotations.len() != joints {
            return Err(IkError::PoseSize {
                rotations: pose.rotations.len(),
                joints,
            });
        }
        for (i, t) in targets.iter().enumerate() {
            if t.joint >= joints {
                return Err(IkError::TargetJoint {
                    target: i,
                    joint: t.joint,
                    joints,
                });
            }
            if !t.position.is_finite() || !t.weight.is_finite() || t.weight < 0.0 {
                return Err(IkError::BadTarget { target: i });
            }
        }
        if let Some(&joint) = self.active_joints.iter().flatten().find(|&&j| j >= joints) {
            return Err(IkError::ActiveJoint { joint, joints });
        }
        Ok(())
    }

    /// Active joints that move at least one target, sorted and unique.
    fn active_set(&self, skeleton: &Skeleton, targets: &[IkTarget]) -> Vec<usize> {
        let mut moving = vec![false; skeleton.len()];
        for t in targets {
            for a in skeleton.chain_to_root(t.joint).into_iter().skip(1) {
                moving[a] = true;
            }
        }
        match &self.active_joints {
            Some(list) => {
                let mut v: Vec<usize> = list.iter().copied().filter(|&j| moving[j]).collect();
                v.sort_unstable();
                v.dedup();
                v
            }
            None => (0..skeleton.len()).filter(|&j| moving[j]).collect(),
        }
    }

    /// DLS step with the unknowns that drive their joint into its limit left out: each
    /// rotation unknown is probed by [`PROBE_ANGLE`] in the direction of its step, and held
    /// when the projection takes more than `clip_fraction` of the probe back. `None` when the
    /// normal equations fail.
    fn constrained_step(
        &self,
        pose: &Pose,
        dofs: &[Dof],
        limits: Option<&JointLimits>,
        (jac, residual, rows, cols): (&[f64], &[f64], usize, usize),
        clip_fraction: f64,
        scratch: &mut Pose,
    ) -> Option<Vec<f64>> {
        let mut locked = vec![false; cols];
        let mut step = self.direction(jac, residual, &locked, rows, cols)?;
        let Some(limits) = limits else {
            return Some(step);
        };
        let mut probe = vec![0.0; cols];
        for _pass in 0..6 {
            let mut newly_locked = false;
            for (d, dof) in dofs.iter().enumerate() {
                let Some(joint) = dof.joint() else { continue };
                let Some(limit) = limits.get(joint) else {
                    continue;
                };
                if locked[d] || step[d] == 0.0 {
                    continue;
                }
                probe[d] = PROBE_ANGLE.copysign(step[d]);
                dof::apply(dofs, pose, &probe, 1.0, scratch);
                probe[d] = 0.0;
                let clipped = scratch
                    .rotations
                    .get(joint)
                    .is_some_and(|q| limit.violation(*q) > clip_fraction * PROBE_ANGLE);
                if clipped {
                    locked[d] = true;
                    newly_locked = true;
                }
            }
            if !newly_locked {
                break;
            }
            step = self.direction(jac, residual, &locked, rows, cols)?;
        }
        Some(step)
    }

    /// Damped least-squares step `Jᵀ (J Jᵀ + λ² I)⁻¹ e` with `locked` columns left out.
    fn direction(
        &self,
        jac: &[f64],
        residual: &[f64],
        locked: &[bool],
        rows: usize,
        cols: usize,
    ) -> Option<Vec<f64>> {
        let free = |k: usize| !locked.get(k).copied().unwrap_or(true);
        let mut normal = vec![0.0; rows * rows];
        for r in 0..rows {
            for c in r..rows {
                let mut s: f64 = (0..cols)
                    .filter(|&k| free(k))
                    .map(|k| jac[r * cols + k] * jac[c * cols + k])
                    .sum();
                if r == c {
                    s += self.damping * self.damping;
                }
                normal[r * rows + c] = s;
                normal[c * rows + r] = s;
            }
        }
        let mut y = residual.to_vec();
        let chol = crate::linalg::Cholesky::factor(normal, rows, 0.0)?;
        if !chol.solve_in_place(&mut y) {
            return None;
        }
        Some(
            (0..cols)
                .map(|k| {
                    if free(k) {
                        (0..rows).map(|r| jac[r * cols + k] * y[r]).sum()
                    } else {
                        0.0
                    }
                })
                .collect(),
        )
    }
}
