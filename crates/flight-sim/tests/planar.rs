//! The RL benchmark bodies: swimmer, runner, humanoid.

use flight_sim::planar::{humanoid, humanoid_lying, runner, swimmer};
use flight_sim::{SimConfig, Simulator};

#[test]
fn swimmer_with_a_travelling_wave_swims_forward_in_its_plane() {
    let (model, env) = swimmer().unwrap();
    assert_eq!(model.actuated_dof(), 2);
    let mut sim = Simulator::new(
        model,
        SimConfig {
            environment: env,
            ..SimConfig::default()
        },
    );
    let start = sim.center_of_mass();
    let (a, w) = (1.0, 2.0 * std::f64::consts::PI * 0.5);
    for _ in 0..10_000 {
        let t = sim.state.time;
        sim.target[7] = a * (w * t).sin();
        sim.target[8] = a * (w * t - std::f64::consts::FRAC_PI_2).sin();
        sim.step().unwrap();
    }
    let d = sim.center_of_mass() - start;
    eprintln!("swimmer displacement over 10 s: {d:?}");
    assert!(d.y.abs() < 1e-9, "left its plane: {d:?}");
    assert!(d.xz().norm() > 0.3, "did not swim: {d:?}");
    // Reversing the wave reverses the direction of travel along the body axis.
    let (model, env) = swimmer().unwrap();
    let mut back = Simulator::new(
        model,
        SimConfig {
            environment: env,
            ..SimConfig::default()
        },
    );
    for _ in 0..10_000 {
        let t = back.state.time;
        back.target[7] = a * (w * t).sin();
        back.target[8] = a * (w * t + std::f64::consts::FRAC_PI_2).sin();
        back.step().unwrap();
    }
    let e = back.center_of_mass() - start;
    assert!(e.x * d.x < 0.0, "{d:?} vs {e:?}");
}

#[test]
fn runner_stands_on_the_ground_and_stays_planar() {
    let (model, env) = runner().unwrap();
    assert_eq!(model.actuated_dof(), 6);
    let mut sim = Simulator::new(
        model,
        SimConfig {
            environment: env,
            ..SimConfig::default()
        },
    );
    sim.run(3000).unwrap();
    let e = sim.energy();
    let torso_y = sim.state.q[1];
    eprintln!("runner torso height {torso_y:.3}, KE {:.4}", e.kinetic);
    // Legs are 0.6 m plus a 0.1 m foot: the torso rests near 0.7 m, slowly.
    assert!((0.55..0.8).contains(&torso_y), "{torso_y}");
    assert!(e.kinetic < 0.5);
    assert!(sim.state.q[2].abs() < 1e-9, "rolled out of its plane");
}

#[test]
fn humanoid_lies_on_the_ground_at_rest() {
    let (model, env) = humanoid().unwrap();
    assert_eq!(model.actuated_dof(), 20);
    let mut sim = Simulator::new(
        model,
        SimConfig {
            environment: env,
            ..SimConfig::default()
        },
    );
    sim.set_state(humanoid_lying(&sim.model)).unwrap();
    let com0 = sim.center_of_mass();
    // Supine: the front (+x of the torso) faces up.
    sim.update_kinematics();
    let front = sim.bodies()[0].world_from_body * nalgebra::Vector3::x();
    assert!(front.y > 0.99, "front {front:?}");
    sim.run(3000).unwrap();
    let (lo, hi) = sim.bounding_box();
    eprintln!("humanoid box {lo:?} {hi:?}, KE {}", sim.energy().kinetic);
    assert!(lo.y > -0.05 && hi.y < 0.4, "{lo:?} {hi:?}");
    assert!(sim.energy().kinetic < 1.0);
    // It settles where it lies: no launch, no sinking.
    let com = sim.center_of_mass();
    assert!((com - com0).norm() < 0.15, "{com0:?} → {com:?}");
}
