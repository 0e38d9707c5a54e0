//! Animating principal poses for a target sequence (thesis §3.4, Alg. 1): principal poses at a
//! representative frame; every joint's coordinates in that frame's [`GeneralizedCone`] carried
//! to each other frame; damped-least-squares IK to those joint positions; then a per-frame
//! CMA-ES with the temporal terms of Eqs. 3.8–3.11, propagating forward and backward from the
//! representative frame (each frame starts from its already-solved neighbour).

mod cone;
mod temporal;

pub use cone::{ConeCoord, GeneralizedCone};
pub use temporal::{AnimationWeights, Contacts, TemporalTerms, actor_diff};

use crate::actor::PlacedActor;
use crate::energy::{EnergyError, Evaluation, Problem};
use crate::morph::TargetSequence;
use crate::solver::{Progress, Solution, SolveError, SolveOptions, optimize_from, solve};
use glam::DVec3;
use shadow_raster::eval::{EvalRequest, ShadowBackend};
use shadow_raster::target::{Placement, Target, TargetOptions};
use skeleton::ik::{IkSolver, IkTarget};
use skeleton::{ForwardKinematics, RigidTransform};

/// Settings of [`animate`].
#[derive(Clone, Debug)]
pub struct AnimateOptions {
    /// Frame that gets the principal poses.
    pub representative: usize,
    /// Principal-pose search at the representative frame.
    pub solve: SolveOptions,
    /// CMA-ES generations per other frame (λ = 40).
    pub frame_generations: u64,
    /// CMA-ES step size per other frame (× the per-coordinate scales of the search).
    pub frame_sigma: f64,
    pub weights: AnimationWeights,
}

impl Default for AnimateOptions {
    fn default() -> Self {
        Self {
            representative: 0,
            solve: SolveOptions::default(),
            frame_generations: 40,
            frame_sigma: 0.15,
            weights: AnimationWeights::default(),
        }
    }
}

/// One solved frame.
#[derive(Clone, Debug)]
pub struct AnimatedFrame {
    pub index: usize,
    pub params: Vec<f64>,
    /// The IK-initialized coordinates the frame's optimization started from (Alg. 1, line 8).
    pub initial_params: Vec<f64>,
    pub evaluation: Evaluation,
    pub temporal: TemporalTerms,
    /// IoU of the IK-initialized poses before the per-frame optimization (Alg. 1, line 8).
    pub initial_iou: f64,
    /// Joint-position error left by the IK (metres, mean over joints and actors).
    pub ik_error: f64,
    pub evaluations: u64,
}

/// The animation and what it measured.
#[derive(Clone, Debug)]
pub struct Animation {
    pub actors: usize,
    pub principal: Solution,
    pub frames: Vec<AnimatedFrame>,
    /// Every frame's placed target, by frame index.
    pub targets: Vec<Target>,
    /// Seconds between frames.
    pub frame_time: f64,
}

impl Animation {
    /// Mean joint angular velocity over every actor, joint and frame step (rad/s).
    pub fn mean_angular_velocity(&self) -> f64 {
        let mut sum = 0.0;
        let mut n = 0usize;
        for pair in self.frames.windows(2) {
            let [a, b] = pair else { continue };
            for (x, y) in a.evaluation.actors.iter().zip(&b.evaluation.actors) {
                for (qa, qb) in x.pose.rotations.iter().zip(&y.pose.rotations).skip(1) {
                    sum += skeleton::distance::geodesic_distance(*qa, *qb);
                    n += 1;
                }
            }
        }
        if n == 0 {
            0.0
        } else {
            sum / n as f64 / self.frame_time
        }
    }

    /// Largest drift (metres) of a foot joint that was grounded at the representative frame.
    pub fn max_contact_drift(&self, contacts: &Contacts) -> f64 {
        self.frames
            .iter()
            .map(|f| contacts.max_drift(&f.evaluation.actors))
            .fold(0.0, f64::max)
    }
}

#[derive(Debug, thiserror::Error)]
pub enum AnimateError {
    #[error(transparent)]
    Solve(#[from] SolveError),
    #[error(transparent)]
    Energy(#[from] EnergyError),
    #[error("representative frame {frame} is beyond the sequence's {frames} frames")]
    Representative { frame: usize, frames: usize },
    #[error("frame {frame}: the screen is {screen:?} pixels but a placed target is {target:?}")]
    Size {
        frame: usize,
        screen: [u32; 2],
        target: [usize; 2],
    },
}

/// The sequence's frames as targets on the screen, placed by `placement`.
pub fn placed_targets(
    sequence: &TargetSequence,
    placement: &Placement,
    resolution: [u32; 2],
) -> Vec<Target> {
    let [w, h] = resolution;
    (0..sequence.frames.len())
        .map(|i| {
            let mask = placement.resample(&sequence.frame_mask(i), w as usize, h as usize);
            Target::from_mask(mask, &TargetOptions::default())
        })
        .collect()
}

/// Alg. 1 in full. `problem` scores the representative frame's target; its clones score the
/// others. `progress` sees the principal-pose search, then one report per frame.
pub fn animate(
    problem: &Problem,
    sequence: &TargetSequence,
    placement: Placement,
    backend: &mut dyn ShadowBackend,
    opts: &AnimateOptions,
    progress: &mut dyn FnMut(&Progress<'_>),
) -> Result<Animation, AnimateError> {
    let frames = sequence.frames.len();
    let r = opts.representative;
    if r >= frames {
        return Err(AnimateError::Representative { frame: r, frames });
    }
    let targets = placed_targets(sequence, &placement, problem.stage.screen.resolution);
    let frame_problem = |i: usize| -> Result<Problem, AnimateError> {
        let t = targets
            .get(i)
            .ok_or(AnimateError::Representative { frame: i, frames })?;
        Ok(problem.with_target(t)?)
    };
    let p0 = frame_problem(r)?;
    let principal = solve(&p0, backend, &opts.solve, progress)?;
    let actors = principal.actors;
    let cone = GeneralizedCone::new(&problem.stage, sequence, placement);
    let principal_actors = principal.best.actors.clone();
    // Alg. 1, lines 1–4: each joint's cone coordinates at the representative frame.
    let coords: Vec<Vec<Option<ConeCoord>>> = principal_actors
        .iter()
        .map(|a| {
            a.world_from_joint
                .iter()
                .map(|t| cone.coordinates(r, t.translation))
                .collect()
        })
        .collect();
    let contacts = Contacts::of(&principal_actors, &problem.space.foot_joints());
    let full = EvalRequest {
        parts: true,
        mismatch: false,
        images: true,
        ..EvalRequest::default()
    };
    let principal_frame = AnimatedFrame {
        index: r,
        params: principal.params.clone(),
        initial_params: principal.params.clone(),
        evaluation: p0
            .evaluate(backend, &[&principal.params], actors, &full)?
            .into_iter()
            .next()
            .ok_or(SolveError::Empty)?,
        temporal: TemporalTerms::default(),
        initial_iou: principal.best.terms.iou,
        ik_error: 0.0,
        evaluations: principal.evaluations,
    };
    let mut solved: Vec<Option<AnimatedFrame>> = vec![None; frames];
    let order: Vec<(usize, usize)> = (r + 1..frames)
        .map(|i| (i, i - 1))
        .chain((0..r).rev().map(|i| (i, i + 1)))
        .collect();
    solved[r] = Some(principal_frame);
    for (i, from) in order {
        let Some(prev) = solved.get(from).cloned().flatten() else {
            continue;
        };
        let pi = frame_problem(i)?;
        // Alg. 1, lines 6–9: carried joint positions, then IK from the neighbour's poses.
        let mut x0 = Vec::with_capacity(prev.params.len());
        let mut ik_error = 0.0;
        let dims = problem.space.dims();
        for (a, placed) in prev.evaluation.actors.iter().enumerate() {
            // Grounded feet stay where they stood (Strategy 6); every other joint follows the
            // cone.
            let grounded = contacts.feet.get(a).map(Vec::as_slice).unwrap_or(&[]);
            let goals: Vec<(usize, DVec3)> = coords
                .get(a)
                .map(|c| {
                    c.iter()
                        .enumerate()
                        .filter_map(|(j, c)| match grounded.iter().find(|g| g.0 == j) {
                            Some(&(_, p, _)) => Some((j, p)),
                            None => Some((j, cone.position(i, c.as_ref()?)?)),
                        })
                        .collect()
                })
                .unwrap_or_default();
            let yaw = prev.params.get(a * dims + 2).copied().unwrap_or(0.0);
            let (params, err) = inverse_kinematics(problem, placed, &goals, yaw);
            ik_error += err;
            x0.extend(params);
        }
        ik_error /= actors.max(1) as f64;
        let initial_iou = pi
            .evaluate(backend, &[&x0], actors, &EvalRequest::default())?
            .first()
            .map_or(0.0, |e| e.terms.iou);
        // Alg. 1, line 10, with Eqs. 3.8–3.11.
        let previous = prev.evaluation.actors.clone();
        let extra = |cand: &[PlacedActor]| {
            TemporalTerms::new(cand, &previous, &principal_actors, &contacts, &opts.weights).total()
        };
        let (x, _, evaluations) = optimize_from(
            &pi,
            backend,
            &x0,
            actors,
            opts.frame_sigma,
            opts.frame_generations,
            opts.solve.seed.wrapping_add(31 * i as u64),
            &extra,
            progress,
        )?;
        let evaluation = pi
            .evaluate(backend, &[&x], actors, &full)?
            .into_iter()
            .next()
            .ok_or(SolveError::Empty)?;
        let temporal = TemporalTerms::new(
            &evaluation.actors,
            &previous,
            &principal_actors,
            &contacts,
            &opts.weights,
        );
        progress(&Progress {
            phase: "frame",
            generation: i as u64,
            best_energy: evaluation.energy + temporal.total(),
            best_iou: evaluation.terms.iou,
            evaluations,
        });
        if let Some(slot) = solved.get_mut(i) {
            *slot = Some(AnimatedFrame {
                index: i,
                params: x,
                initial_params: x0,
                evaluation,
                temporal,
                initial_iou,
                ik_error,
                evaluations,
            });
        }
    }
    Ok(Animation {
        actors,
        principal,
        frames: solved.into_iter().flatten().collect(),
        targets,
        frame_time: 1.0 / sequence.fps.max(1e-9),
    })
}

/// Alg. 1, line 8: DLS IK of one actor toward `goals` (joint, world position) over its free
/// joints and root translation, starting from `placed`; returns its coordinates (heading
/// `yaw` kept) and the mean joint error left (metres).
fn inverse_kinematics(
    problem: &Problem,
    placed: &PlacedActor,
    goals: &[(usize, DVec3)],
    yaw: f64,
) -> (Vec<f64>, f64) {
    let space = &problem.space;
    let root = placed.world_from_root;
    let root_from_world = root.inverse();
    let targets: Vec<IkTarget> = goals
        .iter()
        .map(|&(joint, p)| IkTarget {
            joint,
            position: root_from_world.transform_point(p),
            weight: 1.0,
        })
        .collect();
    let solver = IkSolver {
        max_iterations: 30,
        tolerance: 5e-3,
        move_root: true,
        active_joints: Some(space.free.clone()),
        ..IkSolver::default()
    };
    let mut pose = placed.pose.clone();
    let before = pose.root_translation;
    if solver
        .solve(&space.skeleton, &mut pose, &targets, Some(&space.limits))
        .is_err()
    {
        pose = placed.pose.clone();
    }
    let moved = root.rotation * (pose.root_translation - before);
    let at = root.translation + moved;
    let params = space.params_of(&pose, at.x, at.z, yaw);
    // Error left, measured on the decoded (grounded) pose.
    let mut fk = ForwardKinematics::default();
    let decoded = space.place(&params, &mut fk);
    let err = mean_error(&decoded.world_from_joint, goals);
    (params, err)
}

fn mean_error(world_from_joint: &[RigidTransform], goals: &[(usize, DVec3)]) -> f64 {
    let (sum, n) = goals.iter().fold((0.0, 0usize), |(s, n), &(j, p)| {
        match world_from_joint.get(j) {
            Some(t) => (s + t.translation.distance(p), n + 1),
            None => (s, n),
        }
    });
    if n == 0 { 0.0 } else { sum / n as f64 }
}

#[cfg(test)]
mod tests;
