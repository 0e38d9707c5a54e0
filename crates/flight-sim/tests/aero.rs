//! Thin-shell aerodynamics (Eq. 5.12) end to end.

use flight_sim::aero::{AIR_DENSITY, drag_coefficient};
use flight_sim::{Environment, Model, SimConfig, Simulator};
use nalgebra::Vector3;

fn plate(mass: f64, side: f64) -> Model {
    let h = side / 2.0;
    let json = format!(
        r#"{{"name": "plate", "bodies": [{{"name": "plate", "joint": {{"type": "free"}}, "offset": [0, 100, 0],
          "mass": {mass}, "shape": {{"box": [{side}, 0.01, {side}]}},
          "shells": [{{"vertices": [[-{h}, 0, -{h}], [-{h}, 0, {h}], [{h}, 0, {h}], [{h}, 0, -{h}]]}}]}}]}}"#
    );
    Model::from_json(&json, "plate.json").unwrap()
}

#[test]
fn flat_plate_falling_face_first_reaches_terminal_velocity() {
    for (mass, side) in [(1.0, 1.0), (3.0, 0.8)] {
        let mut sim = Simulator::new(plate(mass, side), SimConfig::default());
        sim.run(4000).unwrap();
        let vy = sim.state.v[4]; // body-frame linear y; the plate does not rotate
        let area = side * side;
        let expect = (2.0 * mass * 9.81
            / (AIR_DENSITY * area * drag_coefficient(std::f64::consts::FRAC_PI_2)))
        .sqrt();
        eprintln!("terminal velocity {:.5} expected {expect:.5}", -vy);
        assert!(
            ((-vy) - expect).abs() / expect < 0.02,
            "{} vs {expect}",
            -vy
        );
        // Without air it keeps accelerating.
        let config = SimConfig {
            environment: Environment {
                aerodynamics: false,
                ..Environment::air()
            },
            ..SimConfig::default()
        };
        let mut vac = Simulator::new(plate(mass, side), config);
        vac.run(1000).unwrap();
        assert!((vac.state.v[4] + 9.81).abs() < 1e-9);
    }
}

#[test]
fn wind_pushes_a_resting_plate_downwind() {
    let config = SimConfig {
        environment: Environment {
            gravity: Vector3::zeros(),
            wind: Vector3::new(0.0, 5.0, 0.0),
            ..Environment::air()
        },
        ..SimConfig::default()
    };
    let mut sim = Simulator::new(plate(1.0, 1.0), config);
    sim.step().unwrap();
    let expect = 0.5 * AIR_DENSITY * 25.0 * drag_coefficient(std::f64::consts::FRAC_PI_2) / 1.0;
    assert!((sim.state.v[4] / 0.001 - expect).abs() < 1e-6 * expect);
}
