//! Water: buoyancy and quadratic thin-shell drag at water density.

use flight_sim::aero::drag_coefficient;
use flight_sim::{Environment, Model, SimConfig, Simulator};

fn block(mass: f64) -> Model {
    let json = format!(
        r#"{{"name": "block", "bodies": [{{"name": "block", "joint": {{"type": "free"}}, "mass": {mass},
          "shape": {{"box": [0.2, 0.1, 0.3]}},
          "shells": [{{"vertices": [[-0.1, 0, -0.15], [-0.1, 0, 0.15], [0.1, 0, 0.15], [0.1, 0, -0.15]]}}]}}]}}"#
    );
    Model::from_json(&json, "block.json").unwrap()
}

#[test]
fn buoyancy_balances_a_neutral_body_and_lifts_a_light_one() {
    let volume = 0.2 * 0.1 * 0.3;
    let config = SimConfig {
        environment: Environment::water(),
        ..SimConfig::default()
    };
    let mut neutral = Simulator::new(block(1000.0 * volume), config.clone());
    neutral.run(2000).unwrap();
    assert!(neutral.state.q[1].abs() < 1e-9, "{}", neutral.state.q[1]);
    let m = 0.5 * 1000.0 * volume;
    let mut light = Simulator::new(block(m), config);
    light.step().unwrap();
    let expect = 9.81 * (1000.0 * volume / m - 1.0);
    assert!((light.state.v[4] / 0.001 - expect).abs() < 1e-9 * expect);
    light.run(1000).unwrap();
    assert!(light.state.q[1] > 0.1);
}

#[test]
fn drag_in_zero_gravity_water_slows_a_plate_as_one_over_time() {
    // m v' = -k v², v(t) = v0 / (1 + k v0 t / m), k = ½ ρ A C_D(90°).
    let m = 3.0;
    let config = SimConfig {
        environment: Environment::water_zero_gravity(),
        integrator: flight_sim::Integrator::Rk4,
        ..SimConfig::default()
    };
    let mut sim = Simulator::new(block(m), config);
    let v0 = 2.0;
    sim.state.v[4] = -v0;
    sim.run(1000).unwrap();
    let k = 0.5 * 1000.0 * 0.06 * drag_coefficient(std::f64::consts::FRAC_PI_2);
    let expect = v0 / (1.0 + k * v0 * 1.0 / m);
    let got = -sim.state.v[4];
    assert!((got - expect).abs() < 1e-6 * expect, "{got} vs {expect}");
}
