//! One episode in an [`Env`]: from the reset state with a goal, an actor chooses the action of
//! every control step from the observation; exploration perturbations (Alg. 6) are added and
//! the action is clipped to the bounds. The learner's exploitation and exploration episodes,
//! the greedy evaluations, the visuomotor data collection and the open-loop replay of an
//! optimized trajectory all run here.

use crate::env::{ACTION_BOUND, Env, RootFrame, StepResult, root_position};
use crate::replay::Transition;
use crate::trajopt::normal;
use nalgebra::Vector3;
use rand_chacha::ChaCha8Rng;

/// Trajectory and outcome of one episode.
#[derive(Debug, Clone)]
pub struct Episode {
    /// The target flown to (flight; the benchmarks' goal is unused).
    pub goal: Vector3<f64>,
    pub transitions: Vec<Transition>,
    /// Root frame of every observed state: before each control step and after the last
    /// (one more than the transitions; what [`crate::hindsight`] relabels with).
    pub root_frames: Vec<RootFrame>,
    pub ret: f64,
    /// The episode ended in a fall (or a diverged simulation).
    pub fell: bool,
    /// Flight: closest approach of the root to the goal (m).
    pub min_distance: f64,
    /// Distance of the root from the goal at the end (m).
    pub final_distance: f64,
    /// Some body's contact points entered an obstacle (Eq. 5.17 charged).
    pub collided: bool,
}

impl Episode {
    /// Whether the episode ended on its target (a terminal success, not a fall).
    pub fn reached(&self) -> bool {
        ended_on_target(self.fell, &self.transitions)
    }

    /// The episode as [`crate::hindsight::relabel`] reads it.
    pub fn flight(&self) -> crate::hindsight::Flight<'_> {
        crate::hindsight::Flight {
            goal: self.goal,
            transitions: &self.transitions,
            frames: &self.root_frames,
            fell: self.fell,
        }
    }

    /// Root position after every control step (the root frames after the first).
    pub fn root_path(&self) -> Vec<[f64; 3]> {
        self.root_frames
            .iter()
            .skip(1)
            .map(|f| [f.position.x, f.position.y, f.position.z])
            .collect()
    }

    /// An episode that could not run (the reset state or the actor was rejected).
    pub fn failed() -> Episode {
        Episode {
            goal: Vector3::zeros(),
            transitions: Vec::new(),
            root_frames: Vec::new(),
            ret: -1e6,
            fell: true,
            min_distance: f64::INFINITY,
            final_distance: f64::INFINITY,
            collided: false,
        }
    }
}

/// Whether a trajectory that `fell` (or not) ended on its target: its last tuple is terminal
/// and not by a fall.
pub fn ended_on_target(fell: bool, transitions: &[Transition]) -> bool {
    !fell && transitions.last().is_some_and(|t| t.done)
}

/// What is added to the actor's actions: per-segment offsets (the evolutionary exploration's
/// sample; segment = ⌊t / hold⌋) and Gaussian noise N(0, σ²) drawn once per segment.
#[derive(Debug, Default)]
pub struct Perturbation<'a> {
    pub offsets: Option<&'a [f32]>,
    pub noise: Option<(&'a mut ChaCha8Rng, f32)>,
    /// Control steps one offset and one noise draw are held (0 is taken as 1).
    pub hold: usize,
}

impl Perturbation<'_> {
    /// No perturbation: the actor's actions as they are.
    pub fn none() -> Perturbation<'static> {
        Perturbation::default()
    }
}

/// Runs one episode of `env` towards `goal`: a_t = actor(t, env, s_t) + offset + noise, clipped
/// to ±[`ACTION_BOUND`]. A step the simulator rejects ends the episode as a fall with reward
/// −1000. Errors of the actor end the run.
pub fn run<E>(
    env: &mut Env,
    goal: Vector3<f64>,
    mut actor: impl FnMut(usize, &Env, &[f32]) -> Result<Vec<f32>, E>,
    perturbation: Perturbation,
) -> Result<Episode, E> {
    if env.reset(goal).is_err() {
        return Ok(Episode::failed());
    }
    let Perturbation {
        offsets,
        mut noise,
        hold,
    } = perturbation;
    let hold = hold.max(1);
    let na = env.dims().action;
    let mut held = vec![0.0f32; na];
    let mut ep = Episode {
        goal,
        ret: 0.0,
        fell: false,
        ..Episode::failed()
    };
    let mut s = Vec::new();
    env.observe(&mut s);
    ep.root_frames.push(env.root_frame());
    for t in 0..env.horizon {
        let mut a = actor(t, env, &s)?;
        a.resize(na, 0.0);
        let segment = t / hold;
        if let Some(off) = offsets.and_then(|o| o.get(segment * na..(segment + 1) * na)) {
            for (x, o) in a.iter_mut().zip(off) {
                *x += o;
            }
        }
        if let Some((rng, sigma)) = noise.as_mut() {
            if t % hold == 0 {
                for h in held.iter_mut() {
                    *h = *sigma * normal(*rng);
                }
            }
            for (x, h) in a.iter_mut().zip(&held) {
                *x += h;
            }
        }
        for x in a.iter_mut() {
            *x = x.clamp(-ACTION_BOUND, ACTION_BOUND);
        }
        let r = env.step(&a).unwrap_or(StepResult {
            reward: -1e3,
            done: true,
            fell: true,
            reached: false,
        });
        let mut s2 = Vec::new();
        env.observe(&mut s2);
        ep.root_frames.push(env.root_frame());
        ep.ret += r.reward;
        ep.collided |= env.last_penetration > 0.0;
        ep.transitions.push(Transition {
            s: std::mem::take(&mut s),
            a,
            r: r.reward as f32,
            s2: s2.clone(),
            // Terminal (no bootstrap) on a fall or on reaching the target.
            done: r.fell || r.reached,
        });
        s = s2;
        if r.done {
            ep.fell = r.fell;
            break;
        }
    }
    ep.min_distance = env.min_distance;
    ep.final_distance = (root_position(&env.sim) - goal).norm();
    Ok(ep)
}

/// Open-loop replay of `actions` (T × action dimension, normalized units; missing steps are
/// the keyframes).
pub fn open_loop(env: &mut Env, goal: Vector3<f64>, actions: &[f32]) -> Episode {
    let na = env.dims().action.max(1);
    let replay = |t: usize, _: &Env, _: &[f32]| -> Result<Vec<f32>, std::convert::Infallible> {
        Ok(actions.get(t * na..(t + 1) * na).unwrap_or(&[]).to_vec())
    };
    match run(env, goal, replay, Perturbation::none()) {
        Ok(ep) => ep,
        Err(never) => match never {},
    }
}
