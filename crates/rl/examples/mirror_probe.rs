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
use rl::dql::{Actor, evaluation_episodes};
use rl::env::Env;
use rl::episode::Episode;
use rl::mirror::{Side, SymmetricPolicy};

type Res<T> = Result<T, Box<dyn std::error::Error + Send + Sync>>;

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
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let goals: Vec<Vector3<f64>> = (0..100).map(|_| env.sample_goal(&mut rng)).collect();
    let start = env.start();
    let symmetric = [
        SymmetricPolicy::new(&env, Side::Left)?,
        SymmetricPolicy::new(&env, Side::Right)?,
    ];
    let modes = [
        ("π as trained", None),
        ("symmetric, π's left", Some(&symmetric[0])),
        ("symmetric, π's right", Some(&symmetric[1])),
    ];
    for (mode, sym) in modes {
        let actor = Actor {
            policy: &learner.policy,
            symmetric: sym,
        };
        let flights = evaluation_episodes(actor, &env, &goals);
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
            "{mode}: reached {ok}/100, falls {falls}; targets on the left (z < 0): {}, right: {}",
            side(-1.0),
            side(1.0)
        );
    }
    Ok(())
}
