//! The visuomotor stage in flight (thesis §5.3.3, "Visuomotor Control"; Fig. 5.14): the motor
//! policy, trained with the closest obstacles' coordinates, flies in random obstacle fields
//! while a camera on its root records depth images; the student ([`VisuomotorNet`]) learns the
//! image path from those (state, image, action) samples; then both fly through fields of more
//! and more obstacles — the motor policy still sees only its fixed number of closest ones, the
//! student sees whatever the camera sees.

use crate::dql::{EvalSummary, is_bounded, output_actions};
use crate::env::{Env, root_position};
use crate::episode::{self, Episode, Perturbation};
use crate::mlp::{Mlp, MlpError, Workspace};
use crate::vision::DepthCamera;
use crate::visuomotor::{DistillData, VisuomotorNet, VisuomotorWorkspace};
use flight_sim::aba::quat_at;
use nalgebra::Vector3;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::Serialize;

/// Who flies: the motor policy on coordinates, or the student on depth images.
#[derive(Debug, Clone, Copy)]
pub enum Controller<'a> {
    Motor(&'a Mlp),
    Visuomotor(&'a VisuomotorNet, &'a DepthCamera),
}

/// Buffers of one controller.
#[derive(Debug, Default)]
pub struct ControllerWorkspace {
    mlp: Workspace,
    vis: VisuomotorWorkspace,
}

/// The depth image the root-mounted camera sees in `env` now.
pub fn camera_image(env: &Env, camera: &DepthCamera) -> Vec<f32> {
    let q = env.sim.state.q.as_slice();
    let world_from_root = quat_at(q, 3);
    let root = root_position(&env.sim);
    let environment = &env.sim.config.environment;
    camera.render(
        (&world_from_root, &root),
        &environment.obstacles,
        environment.ground.as_ref().map(|g| g.height),
    )
}

impl Controller<'_> {
    /// The network's raw output for observation `obs` of `env` (the full observation: the
    /// student drops the obstacle coordinates and looks instead).
    pub fn output(
        &self,
        env: &Env,
        obs: &[f32],
        ws: &mut ControllerWorkspace,
    ) -> Result<Vec<f32>, MlpError> {
        Ok(match self {
            Controller::Motor(p) => p.forward(obs, 1, &mut ws.mlp)?.to_vec(),
            Controller::Visuomotor(net, camera) => {
                let n = net.n_other().min(obs.len());
                let image = camera_image(env, camera);
                net.forward(&obs[..n], &image, 1, &mut ws.vis)?.to_vec()
            }
        })
    }

    /// Whether the network's outputs are squashed into the action bounds.
    pub fn bounded(&self) -> bool {
        match self {
            Controller::Motor(p) => is_bounded(p),
            Controller::Visuomotor(net, _) => is_bounded(&net.head),
        }
    }
}

/// Flies `controller` from the reset state to `goal` for one episode; `noise` adds per-step
/// Gaussian exploration, and `record` receives (the first observation values, the camera's
/// image, the controller's raw output on the clean observation) at every step — the data
/// collection of the visuomotor stage.
fn fly(
    env: &mut Env,
    controller: Controller,
    goal: Vector3<f64>,
    noise: Option<(&mut ChaCha8Rng, f32)>,
    mut record: Option<(&DepthCamera, &mut DistillData, usize)>,
) -> Result<Episode, MlpError> {
    let mut ws = ControllerWorkspace::default();
    let actor = |_: usize, env: &Env, obs: &[f32]| {
        let raw = controller.output(env, obs, &mut ws)?;
        if let Some((camera, data, n_other)) = record.as_mut() {
            data.other
                .extend_from_slice(&obs[..(*n_other).min(obs.len())]);
            data.images.extend(camera_image(env, camera));
            data.targets.extend_from_slice(&raw);
        }
        Ok(output_actions(&raw, controller.bounded()))
    };
    let perturbation = Perturbation {
        noise,
        ..Perturbation::none()
    };
    episode::run(env, goal, actor, perturbation)
}

/// Data collection (thesis: the pre-trained policy flown in randomly initialised environments):
/// flights of `teacher` to goals drawn from `env`'s region by `seed`, with per-step exploration
/// noise `sigma` so that the samples cover states around the policy's own path, until
/// `samples` control steps are recorded (the last flight is cut there). Every step gives one
/// sample: the inputs other than the obstacle coordinates (the first `n_other` observation
/// values), the camera's depth image and the teacher's output on the clean observation.
/// Flights run in parallel rounds; the data are in flight order whatever the thread count.
pub fn collect(
    env: &Env,
    teacher: &Mlp,
    camera: &DepthCamera,
    n_other: usize,
    samples: usize,
    sigma: f32,
    seed: u64,
) -> Result<DistillData, MlpError> {
    let d = env.dims();
    let na = d.action.max(1);
    let mut all = DistillData::default();
    let mut next = 0u64;
    let round = 4 * rayon::current_num_threads().max(1) as u64;
    while all.targets.len() / na < samples {
        let parts: Vec<Result<DistillData, MlpError>> = (next..next + round)
            .into_par_iter()
            .map(|i| {
                let mut rng =
                    ChaCha8Rng::seed_from_u64(seed ^ i.wrapping_mul(0x9e37_79b9_7f4a_7c15));
                let mut e = env.clone();
                let goal = e.sample_goal(&mut rng);
                let mut data = DistillData::default();
                fly(
                    &mut e,
                    Controller::Motor(teacher),
                    goal,
                    Some((&mut rng, sigma)),
                    Some((camera, &mut data, n_other)),
                )?;
                Ok(data)
            })
            .collect();
        next += round;
        for p in parts {
            let p = p?;
            all.other.extend(p.other);
            all.images.extend(p.images);
            all.targets.extend(p.targets);
        }
    }
    let dims = (
        n_other.min(d.dynamic + d.task),
        camera.width * camera.height,
        na,
    );
    all.split_off(samples, dims);
    Ok(all)
}

/// Success and collision rates of a controller on fixed goals.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ObstacleEval {
    pub summary: EvalSummary,
    /// Fraction of episodes in which some body hit an obstacle.
    pub collision_rate: f64,
}

/// Greedy flights of `controller` to each goal (in parallel); success = closest approach within
/// `success_radius`.
pub fn evaluate(
    env: &Env,
    controller: Controller,
    goals: &[Vector3<f64>],
    success_radius: f64,
) -> Result<ObstacleEval, MlpError> {
    let flights: Vec<Result<Episode, MlpError>> = goals
        .par_iter()
        .map_init(|| env.clone(), |e, g| fly(e, controller, *g, None, None))
        .collect();
    let flights: Vec<Episode> = flights.into_iter().collect::<Result<_, _>>()?;
    let collisions = flights.iter().filter(|f| f.collided).count();
    Ok(ObstacleEval {
        summary: EvalSummary::of(&flights, success_radius, true),
        collision_rate: collisions as f64 / flights.len().max(1) as f64,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dql::{OBSTACLE_BRANCH, network_specs};
    use crate::env::tests::flight_env;
    use crate::obstacles::ObstacleRegion;

    /// A policy of `env`'s shape that outputs 0 (plays the keyframes).
    fn zero_policy(env: &Env) -> Mlp {
        let (pi, _) = network_specs(env, 16);
        let mut net = Mlp::new(&pi, &mut ChaCha8Rng::seed_from_u64(1)).unwrap();
        net.params.fill(0.0);
        net
    }

    fn small_camera() -> DepthCamera {
        DepthCamera {
            width: 8,
            height: 8,
            ..DepthCamera::creature_eye()
        }
    }

    /// With obstacles the policy reads dynamic state, target and obstacle coordinates through
    /// three first layers, the obstacle branch last, so the student's other inputs are a
    /// prefix of the observation. Collected samples are one per control step, with the camera's
    /// image and the teacher's output on the observation.
    #[test]
    fn collected_samples_pair_images_with_the_teachers_outputs() {
        let mut env = flight_env("spore", "flap", 2);
        env.obstacles = Some((
            ObstacleRegion {
                count: 3,
                slots: 2,
                ..ObstacleRegion::default()
            },
            5,
        ));
        let d = env.dims();
        let (pi, _) = network_specs(&env, 16);
        assert_eq!(pi.branches.len(), OBSTACLE_BRANCH + 1);
        assert_eq!(
            pi.branches[OBSTACLE_BRANCH].0,
            2 * crate::obstacles::ENCODED
        );
        assert_eq!(pi.branches[0].0 + pi.branches[1].0, d.dynamic + 3);
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let teacher = Mlp::new(&pi, &mut rng).unwrap();
        let cam = small_camera();
        let n_obs = d.dynamic + d.task;
        let data = collect(&env, &teacher, &cam, n_obs, 5, 0.0, 9).unwrap();
        assert_eq!(data.targets.len(), 5 * d.action);
        assert_eq!(data.images.len(), 5 * 64);
        assert_eq!(data.other.len(), 5 * n_obs);
        let mut ws = Workspace::default();
        for (x, t) in data
            .other
            .chunks_exact(n_obs)
            .zip(data.targets.chunks_exact(d.action))
        {
            let y = teacher.forward(x, 1, &mut ws).unwrap();
            assert_eq!(y, t);
        }
        // Same seed, same data.
        assert_eq!(
            collect(&env, &teacher, &cam, n_obs, 5, 0.0, 9).unwrap(),
            data
        );
    }

    /// An obstacle straddling the keyframe flight path is hit; with no obstacle nothing is.
    /// Fields of more obstacles than the policy encodes still fly (the closest fill its slots).
    #[test]
    fn collisions_are_counted_on_the_flight_path_only() {
        let mut env = flight_env("dragon", "energetic", 8);
        let dims_before = env.dims();
        let keyframes = zero_policy(&env);
        let start = root_position(&env.sim);
        let goals = [start + Vector3::new(20.0, 2.0, 0.0)];
        let free = evaluate(&env, Controller::Motor(&keyframes), &goals, 2.0).unwrap();
        assert_eq!(free.collision_rate, 0.0);
        env.obstacles = Some((
            ObstacleRegion {
                count: 1,
                slots: 1,
                radius: (2.0, 2.0),
                along: (0.4, 0.4),
                spread: 0.0,
                clearance: 0.5,
            },
            1,
        ));
        // The zero policy ignores its inputs, so the wider observation changes nothing else.
        let zero = zero_policy(&env);
        let hit = evaluate(&env, Controller::Motor(&zero), &goals, 2.0).unwrap();
        assert_eq!(hit.collision_rate, 1.0);
        assert!(env.dims().task > dims_before.task);
        if let Some((r, _)) = env.obstacles.as_mut() {
            r.count = 4;
        }
        let crowded = evaluate(&env, Controller::Motor(&zero), &goals, 2.0).unwrap();
        assert_eq!(crowded.summary.episodes, 1);
        assert_eq!(crowded.collision_rate, 1.0);
    }
}
