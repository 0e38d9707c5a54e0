//! Whether a trained flight policy turns one way better than the other, and what flying every
//! target on its better side gives: π's own flights to the 100 targets of `flight eval --seed 7`,
//! then the same policy made left–right symmetric by reflection (`rl::mirror`): for a target
//! on the other side of the root frame, π is asked for the action of the mirrored state and
//! that action is mirrored back.
//!
//! `cargo run --release -p rl --example mirror_probe -- CREATURE.json KEYFRAMES STEPS RUN/checkpoint.bin`

use nalgebra::Vector3;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use rl::dql::policy_actions;
use rl::env::Env;
use rl::episode::{self, Episode, Perturbation};
use rl::mirror::Mirror;
use rl::mlp::{Mlp, Workspace};

type Res<T> = Result<T, Box<dyn std::error::Error + Send + Sync>>;

/// Which actions π gives.
#[derive(Clone, Copy, Debug)]
enum Mode {
    /// π as trained.
    Plain,
    /// π for targets on the side of this sign of the root-frame z (and ahead, z = 0); the
    /// mirror image of π's action in the mirrored state for the others.
    Canonical(f32),
}

fn fly(env: &Env, policy: &Mlp, mirror: &Mirror, goal: Vector3<f64>, mode: Mode) -> Episode {
    let mut e = env.clone();
    let mut ws = Workspace::default();
    let target_z = env.dims().dynamic + 2;
    let actor = |_: usize, _: &Env, s: &[f32]| -> Result<Vec<f32>, rl::mlp::MlpError> {
        match mode {
            Mode::Canonical(side) if s.get(target_z).is_some_and(|z| z * side < 0.0) => {
                let a = policy_actions(policy, &mirror.observation(s), 1, &mut ws)?;
                Ok(mirror.action(&a))
            }
            _ => policy_actions(policy, s, 1, &mut ws),
        }
    };
    let none = Perturbation {
        offsets: None,
        noise: None,
        hold: 1,
    };
    episode::run(&mut e, goal, actor, none).unwrap_or_else(|_| Episode::failed())
}

fn main() -> Res<()> {
    let args: Vec<String> = std::env::args().collect();
    let arg = |i: usize| {
        args.get(i)
            .cloned()
            .ok_or_else(|| format!("argument {i} missing; see the file's header"))
    };
    let creature = std::path::PathBuf::from(arg(1)?);
    let steps: usize = arg(3)?.parse()?;
    let model = flight_sim::Model::load(&creature)?;
    let stem = creature.file_stem().and_then(|s| s.to_str()).unwrap_or("");
    let kf_path = creature.with_file_name(format!("{stem}.{}.keyframes.json", arg(2)?));
    let kf = flight_sim::Keyframes::load(&kf_path, &model)?;
    let env = Env::flight(model, &kf, steps);
    let learner = rl::checkpoint::load(std::path::Path::new(&arg(4)?))?;
    let mirror = Mirror::of(&env)?;
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let goals: Vec<Vector3<f64>> = (0..100).map(|_| env.sample_goal(&mut rng)).collect();
    let start = env.start();
    for mode in [Mode::Plain, Mode::Canonical(-1.0), Mode::Canonical(1.0)] {
        let flights: Vec<Episode> = goals
            .par_iter()
            .map(|g| fly(&env, &learner.policy, &mirror, *g, mode))
            .collect();
        let side = |sign: f64| {
            let on: Vec<&Episode> = (goals.iter().zip(&flights))
                .filter(|(g, _)| (g.z - start.z) * sign > 0.0)
                .map(|(_, f)| f)
                .collect();
            let ok = on.iter().filter(|f| f.min_distance <= 2.0).count();
            format!("{ok}/{}", on.len())
        };
        let ok = flights.iter().filter(|f| f.min_distance <= 2.0).count();
        let falls = flights.iter().filter(|f| f.fell).count();
        println!(
            "{mode:?}: reached {ok}/100, falls {falls}; targets at z < 0: {}, z > 0: {}",
            side(-1.0),
            side(1.0)
        );
    }
    Ok(())
}
