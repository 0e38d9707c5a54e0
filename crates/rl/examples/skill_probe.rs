//! Prints what the luxo's base hop and a few skill parameters do over several cycles: the hop
//! (x, z), the tilt and the distance to S0 after each cycle (§5.2.3's n-cycle stability).
//!
//! `cargo run --release -p rl --example skill_probe -- assets/creatures/luxo.json CYCLES [A1,A2,A3,T ...]`

use flight_sim::{Model, Simulator};
use rl::skill::construct::{state_distance, tilt};
use rl::skill::cycle::{Frame, nominal_state, simulate_cycle};
use rl::skill::reference::Reference;
use rl::skill::{CreatureSkill, habitat_simulator};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [creature, cycles, params @ ..] = args.as_slice() else {
        return Err("usage: skill_probe CREATURE.json CYCLES [X,X,...] ...".into());
    };
    let model = Model::load(std::path::Path::new(creature))?;
    let CreatureSkill {
        reference, frame, ..
    } = CreatureSkill::of(&model)?;
    let fresh = habitat_simulator(model);
    let mut start = fresh.clone();
    if !nominal_state(
        &mut start,
        &reference,
        &reference.base_params(),
        frame,
        1.5,
        3,
    ) {
        return Err("settling diverged".into());
    }
    if let (Ok(skill), Ok(goal)) = (std::env::var("SKILL"), std::env::var("GOAL")) {
        return reach(&fresh, reference, frame, &skill, &goal);
    }
    let mut sets = vec![reference.base_params()];
    for p in params {
        sets.push(
            p.split(',')
                .map(str::parse)
                .collect::<Result<Vec<f64>, _>>()?,
        );
    }
    for x in sets {
        let mut sim = start.clone();
        println!("X = {x:?}");
        for c in 0..cycles.parse::<usize>()? {
            let y = simulate_cycle(&mut sim, &reference, &x, frame);
            println!(
                "  cycle {c}: move ({:.3}, {:.3}, {:.3}) rot ({:.2}, {:.2}, {:.2}) v {:.2} tilt {:.2} dist to S0 {:.3}{}",
                y.position.x,
                y.position.y,
                y.position.z,
                y.rotation.x,
                y.rotation.y,
                y.rotation.z,
                y.velocity.norm(),
                tilt(&sim.state),
                state_distance(&start.state, &sim.state, frame),
                if y.failed { " FAILED" } else { "" }
            );
        }
    }
    Ok(())
}

/// `SKILL=DIR/skill.json GOAL=x,y,z`: moves toward the goal (in S0's frame) with each steering
/// from the skill's S0 (its adapted X0), printing every cycle.
fn reach(
    fresh: &Simulator,
    reference: Reference,
    frame: Frame,
    skill: &str,
    goal: &str,
) -> Result<(), Box<dyn std::error::Error>> {
    use rl::skill::construct::{GridPoint, SkillProblem, TaskSpace};
    use rl::skill::controller::{SkillController, Steering, hop_toward, swim_toward};
    use rl::skill::cycle::{AdaptationWeights, Egocentric, root_pose};
    #[derive(serde::Deserialize)]
    struct File {
        x0: Vec<f64>,
        points: Vec<GridPoint>,
    }
    let file: File = serde_json::from_str(&std::fs::read_to_string(skill)?)?;
    let g: Vec<f64> = goal.split(',').map(str::parse).collect::<Result<_, _>>()?;
    let mut start = fresh.clone();
    if !nominal_state(&mut start, &reference, &file.x0, frame, 1.5, 3) {
        return Err("diverged".into());
    }
    let s0 = Egocentric::of(&start.state, frame);
    let goal = s0.origin + s0.rotation * nalgebra::Vector3::new(g[0], g[1], g[2]);
    let space = if frame == Frame::Body {
        TaskSpace::Full
    } else {
        TaskSpace::Ground
    };
    let problem = SkillProblem {
        start,
        reference,
        frame,
        space,
        weights: AdaptationWeights::default(),
        x0: file.x0,
    };
    let k: usize = std::env::var("K")
        .ok()
        .and_then(|k| k.parse().ok())
        .unwrap_or(4);
    for s in Steering::ALL {
        let c = SkillController::new(&problem, &file.points, k, 1.0, 0, s);
        println!("{} ({} examples)", s.name(), c.regression.examples.len());
        let mut sim = problem.start.clone();
        for cycle in 0..12 {
            let e = Egocentric::of(&sim.state, frame);
            let d = e.point(&goal);
            let want = if frame == Frame::Body {
                swim_toward(d, (0.075, 0.225), 1.0, 1.047, 1.047)
            } else {
                hop_toward(d, 0.15)
            };
            let x = c.params(&sim, &want);
            if s == Steering::Differential {
                let mut prep = sim.clone();
                let yp = problem.space.task(&simulate_cycle(
                    &mut prep,
                    &problem.reference,
                    &problem.x0,
                    frame,
                ));
                println!(
                    "     Y' {:?}  X {:?}",
                    yp.iter()
                        .map(|v| (v * 100.0).round() / 100.0)
                        .collect::<Vec<_>>(),
                    x.iter()
                        .map(|v| (v * 100.0).round() / 100.0)
                        .collect::<Vec<_>>()
                );
            }
            let y = simulate_cycle(&mut sim, &problem.reference, &x, frame);
            let (p, _) = root_pose(&sim.state);
            let got = problem.space.task(&y);
            let r = |v: &[f64]| {
                v.iter()
                    .map(|v| (v * 100.0).round() / 100.0)
                    .collect::<Vec<_>>()
            };
            println!(
                "  {cycle}: want {:?} got {:?} dist {:.2} tilt {:.2} from S0 {:.2}",
                r(&want),
                r(&got),
                (p - goal).norm(),
                tilt(&sim.state),
                state_distance(&problem.start.state, &sim.state, frame)
            );
        }
    }
    Ok(())
}
