//! Physics validation: conservation laws, an independent double-pendulum integration, joint
//! limits, file validation errors.

use flight_sim::{
    Environment, Integrator, Model, ModelError, SimConfig, SimError, Simulator, State,
};
use nalgebra::{DVector, Vector3};

/// A free-floating tree with every joint type: revolute, universal, ball, fixed, and a branch.
const TREE: &str = r#"{
  "name": "tree",
  "bodies": [
    {"name": "base", "joint": {"type": "free"}, "offset": [0, 2, 0], "mass": 5,
     "shape": {"box": [0.8, 0.3, 0.4]}},
    {"name": "hinge", "parent": "base", "joint": {"type": "revolute", "axis": [0, 0, 1]},
     "offset": [0.4, 0, 0], "mass": 1.5, "com": [0.3, 0, 0], "shape": {"box": [0.6, 0.1, 0.2]}},
    {"name": "cross", "parent": "hinge", "joint": {"type": "universal", "axes": [[0, 1, 0], [0, 0, 1]]},
     "offset": [0.6, 0, 0], "mass": 0.8, "com": [0.25, 0, 0],
     "shape": {"capsule": {"radius": 0.05, "length": 0.4, "axis": "x"}}},
    {"name": "ball", "parent": "base", "joint": {"type": "ball"},
     "offset": [-0.4, 0, 0], "mass": 1.2, "com": [-0.3, 0.05, 0], "shape": {"box": [0.6, 0.15, 0.15]}},
    {"name": "weld", "parent": "ball", "joint": {"type": "fixed"},
     "offset": [-0.6, 0, 0], "mass": 0.4, "com": [-0.1, 0, 0], "shape": {"box": [0.2, 0.2, 0.2]}},
    {"name": "tip", "parent": "weld", "joint": {"type": "revolute", "axis": [1, 1, 0]},
     "offset": [-0.2, 0, 0], "mass": 0.3, "com": [0, -0.2, 0], "shape": {"box": [0.05, 0.4, 0.05]}}
  ]
}"#;

fn tree_sim(integrator: Integrator) -> Simulator {
    let model = Model::from_json(TREE, "tree.json").unwrap();
    assert_eq!(model.nv, 6 + 1 + 2 + 3 + 1);
    let config = SimConfig {
        integrator,
        environment: Environment::vacuum(),
        ..SimConfig::default()
    };
    let mut sim = Simulator::new(model, config);
    let mut s = State::zero(&sim.model);
    let v = [
        0.3, -0.2, 0.25, 0.4, 0.1, -0.3, 1.0, -0.8, 0.6, 0.5, -0.7, 0.4, 1.2,
    ];
    s.v = DVector::from_column_slice(&v);
    s.q[7] = 0.2; // hinge
    s.q[8] = -0.3; // universal
    s.q[9] = 0.4;
    sim.set_state(s).unwrap();
    sim
}

fn relative(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs().max(1e-12)
}

#[test]
fn energy_is_conserved_over_ten_seconds_without_damping_aero_or_gravity() {
    for integrator in [Integrator::SemiImplicitEuler, Integrator::Rk4] {
        let mut sim = tree_sim(integrator);
        let e0 = sim.energy().total();
        assert!(e0 > 1.0);
        let mut worst: f64 = 0.0;
        for _ in 0..100 {
            sim.run(100).unwrap();
            worst = worst.max(relative(sim.energy().total(), e0));
        }
        let last = relative(sim.energy().total(), e0);
        eprintln!("{integrator:?}: worst relative energy drift {worst:.3e}, after 10 s {last:.3e}");
        let tol = match integrator {
            Integrator::SemiImplicitEuler => 1e-3,
            Integrator::Rk4 => 1e-8,
        };
        assert!(worst < tol, "{integrator:?}: drift {worst:e}");
    }
}

#[test]
fn linear_and_angular_momentum_are_conserved() {
    for integrator in [Integrator::SemiImplicitEuler, Integrator::Rk4] {
        let mut sim = tree_sim(integrator);
        let h0 = sim.momentum();
        let scale = h0.norm();
        let mut worst: f64 = 0.0;
        for _ in 0..100 {
            sim.run(100).unwrap();
            worst = worst.max((sim.momentum() - h0).norm() / scale);
        }
        eprintln!("{integrator:?}: worst relative momentum error {worst:.3e}");
        let tol = match integrator {
            Integrator::SemiImplicitEuler => 1e-6,
            Integrator::Rk4 => 1e-9,
        };
        assert!(worst < tol, "{integrator:?}: momentum error {worst:e}");
    }
}

/// Compound double pendulum: link i has mass m, COM at distance a below its pivot, inertia I
/// about the COM (z); the second pivot is l1 below the first.
struct Pendulum {
    m1: f64,
    a1: f64,
    i1: f64,
    l1: f64,
    m2: f64,
    a2: f64,
    i2: f64,
    g: f64,
}

impl Pendulum {
    /// Lagrangian equations of motion in absolute angles φ1, φ2.
    fn accel(&self, p: [f64; 4]) -> [f64; 2] {
        let [f1, f2, w1, w2] = p;
        let d = f1 - f2;
        let m11 = self.m1 * self.a1 * self.a1 + self.i1 + self.m2 * self.l1 * self.l1;
        let m12 = self.m2 * self.l1 * self.a2 * d.cos();
        let m22 = self.m2 * self.a2 * self.a2 + self.i2;
        let k = self.m2 * self.l1 * self.a2 * d.sin();
        let r1 = -k * w2 * w2 - (self.m1 * self.a1 + self.m2 * self.l1) * self.g * f1.sin();
        let r2 = k * w1 * w1 - self.m2 * self.a2 * self.g * f2.sin();
        let det = m11 * m22 - m12 * m12;
        [(m22 * r1 - m12 * r2) / det, (m11 * r2 - m12 * r1) / det]
    }
    fn rk4(&self, mut p: [f64; 4], dt: f64, steps: usize) -> [f64; 4] {
        let f = |p: [f64; 4]| {
            let a = self.accel(p);
            [p[2], p[3], a[0], a[1]]
        };
        let add = |p: [f64; 4], k: [f64; 4], h: f64| std::array::from_fn(|i| p[i] + h * k[i]);
        for _ in 0..steps {
            let k1 = f(p);
            let k2 = f(add(p, k1, dt / 2.0));
            let k3 = f(add(p, k2, dt / 2.0));
            let k4 = f(add(p, k3, dt));
            p = std::array::from_fn(|i| {
                p[i] + dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
            });
        }
        p
    }
    fn json(&self) -> String {
        format!(
            r#"{{"name": "double pendulum", "bodies": [
            {{"name": "upper", "joint": {{"type": "revolute", "axis": [0, 0, 1]}}, "offset": [0, 0, 0],
              "mass": {}, "com": [0, -{}, 0], "inertia": [0.01, 0.01, {}]}},
            {{"name": "lower", "parent": "upper", "joint": {{"type": "revolute", "axis": [0, 0, 1]}},
              "offset": [0, -{}, 0], "mass": {}, "com": [0, -{}, 0], "inertia": [0.01, 0.01, {}]}}]}}"#,
            self.m1, self.a1, self.i1, self.l1, self.m2, self.a2, self.i2
        )
    }
}

const PENDULUM: Pendulum = Pendulum {
    m1: 1.3,
    a1: 0.4,
    i1: 0.05,
    l1: 0.9,
    m2: 0.7,
    a2: 0.35,
    i2: 0.02,
    g: 9.81,
};

fn pendulum_sim(integrator: Integrator) -> Simulator {
    let model = Model::from_json(&PENDULUM.json(), "pendulum.json").unwrap();
    let config = SimConfig {
        integrator,
        environment: Environment {
            aerodynamics: false,
            ..Environment::air()
        },
        ..SimConfig::default()
    };
    Simulator::new(model, config)
}

#[test]
fn double_pendulum_accelerations_match_the_lagrangian() {
    let mut sim = pendulum_sim(Integrator::SemiImplicitEuler);
    for (t1, t2, w1, w2) in [
        (0.3, -0.5, 0.0, 0.0),
        (1.2, 0.7, -1.5, 2.0),
        (-2.0, 2.5, 3.0, -0.4),
    ] {
        let mut s = State::zero(&sim.model);
        s.q = DVector::from_column_slice(&[t1, t2]);
        s.v = DVector::from_column_slice(&[w1, w2]);
        let qdd = sim.accelerations_at(&s).unwrap();
        // Relative coordinates: φ1 = θ1, φ2 = θ1 + θ2.
        let a = PENDULUM.accel([t1, t1 + t2, w1, w1 + w2]);
        assert!((qdd[0] - a[0]).abs() < 1e-10, "{} vs {}", qdd[0], a[0]);
        assert!(
            (qdd[1] - (a[1] - a[0])).abs() < 1e-10,
            "{} vs {}",
            qdd[1],
            a[1] - a[0]
        );
    }
}

#[test]
fn double_pendulum_trajectory_matches_a_small_step_rk4_of_its_equations() {
    let (t1, t2) = (1.0, -0.6);
    let reference = PENDULUM.rk4([t1, t1 + t2, 0.0, 0.0], 1e-5, 100_000);
    for (integrator, tol) in [
        (Integrator::Rk4, 1e-7),
        (Integrator::SemiImplicitEuler, 2e-2),
    ] {
        let mut sim = pendulum_sim(integrator);
        let mut s = State::zero(&sim.model);
        s.q = DVector::from_column_slice(&[t1, t2]);
        sim.set_state(s).unwrap();
        sim.run(1000).unwrap();
        let q = &sim.state.q;
        let e1 = (q[0] - reference[0]).abs();
        let e2 = (q[0] + q[1] - reference[1]).abs();
        eprintln!("{integrator:?}: angle errors after 1 s {e1:.2e} {e2:.2e}");
        assert!(e1 < tol && e2 < tol, "{integrator:?}: {e1:e} {e2:e}");
    }
}

#[test]
fn a_joint_pushed_against_its_limit_stays_there() {
    let json = r#"{"name": "stop", "bodies": [
      {"name": "arm", "joint": {"type": "revolute", "axis": [0, 0, 1], "lower": [-0.5], "upper": [0.3]},
       "mass": 2, "com": [0.5, 0, 0], "shape": {"box": [1, 0.1, 0.1]}},
      {"name": "hand", "parent": "arm", "joint": {"type": "revolute", "axis": [0, 0, 1]},
       "offset": [1, 0, 0], "mass": 0.5, "com": [0.2, 0, 0], "shape": {"box": [0.4, 0.1, 0.1]}}]}"#;
    let model = Model::from_json(json, "stop.json").unwrap();
    let config = SimConfig {
        environment: Environment {
            aerodynamics: false,
            ..Environment::air()
        },
        ..SimConfig::default()
    };
    let mut sim = Simulator::new(model, config);
    let mut reached = None;
    for step in 0..3000 {
        sim.step().unwrap();
        let q = sim.state.q[0];
        assert!(q >= -0.5 - 1e-12, "passed the limit: {q}");
        if reached.is_none() && q <= -0.5 {
            reached = Some(step);
        }
        if let Some(r) = reached
            && step > r
        {
            assert!(
                (q + 0.5).abs() < 1e-12,
                "left the limit at step {step}: {q}"
            );
        }
    }
    assert!(reached.is_some_and(|r| r < 1000));
    // The free joint beyond the stop still swings.
    assert!(sim.state.q[1].abs() > 0.1);
}

#[test]
fn bad_creature_files_are_rejected_with_the_body_named() {
    let cycle = r#"{"name": "c", "bodies": [
      {"name": "root", "joint": {"type": "free"}, "mass": 1, "shape": {"box": [1, 1, 1]}},
      {"name": "a", "parent": "b", "joint": {"type": "ball"}, "mass": 1, "shape": {"box": [1, 1, 1]}},
      {"name": "b", "parent": "a", "joint": {"type": "ball"}, "mass": 1, "shape": {"box": [1, 1, 1]}}]}"#;
    let err = Model::from_json(cycle, "cycle.json").unwrap_err();
    let text = err.to_string();
    assert!(matches!(err, ModelError::Body { .. }));
    assert!(
        text.contains("cycle.json") && text.contains("(a)") && text.contains("cycle"),
        "{text}"
    );

    let missing = r#"{"name": "m", "bodies": [
      {"name": "root", "joint": {"type": "free"}, "mass": 1, "shape": {"box": [1, 1, 1]}},
      {"name": "wing", "parent": "torso", "joint": {"type": "ball"}, "mass": 1, "shape": {"box": [1, 1, 1]}}]}"#;
    let text = Model::from_json(missing, "missing.json")
        .unwrap_err()
        .to_string();
    assert!(
        text.contains("bodies[1] (wing)") && text.contains("`torso`"),
        "{text}"
    );

    let bad_type = r#"{"name": "t", "bodies": [
      {"name": "root", "joint": {"type": "slider"}, "mass": 1, "shape": {"box": [1, 1, 1]}}]}"#;
    let text = Model::from_json(bad_type, "t.json")
        .unwrap_err()
        .to_string();
    assert!(text.contains("slider") && text.contains("root"), "{text}");

    let syntax = "{\"name\": \"s\", \"bodies\": [ {\"name\": 3} ]}";
    let text = Model::from_json(syntax, "s.json").unwrap_err().to_string();
    assert!(text.contains("s.json") && text.contains("line 1"), "{text}");
}

#[test]
fn divergence_is_reported_with_step_and_body() {
    let json = r#"{"name": "d", "bodies": [
      {"name": "root", "joint": {"type": "fixed"}, "mass": 1, "shape": {"box": [1, 1, 1]}},
      {"name": "flail", "parent": "root", "joint": {"type": "revolute", "axis": [0, 0, 1], "kp": 1e9, "kd": 0},
       "offset": [0.5, 0, 0], "mass": 0.01, "com": [0.05, 0, 0], "shape": {"box": [0.1, 0.01, 0.01]}}]}"#;
    let model = Model::from_json(json, "d.json").unwrap();
    // The semi-implicit servo is unconditionally stable; the explicit RK4 one is not at this gain.
    let config = SimConfig {
        integrator: Integrator::Rk4,
        ..SimConfig::default()
    };
    let mut stable = Simulator::new(model.clone(), SimConfig::default());
    stable.target[0] = 1.0;
    stable.run(1000).unwrap();
    assert!((stable.state.q[0] - 1.0).abs() < 1e-3);
    let mut sim = Simulator::new(model, config);
    sim.target[0] = 1.0;
    let err = sim.run(10_000).unwrap_err();
    match &err {
        SimError::Diverged { body, step, .. } => {
            assert_eq!(body, "flail");
            assert!(*step > 0 && *step < 10_000);
        }
        other => panic!("unexpected {other:?}"),
    }
    assert!(err.to_string().contains("flail") && err.to_string().contains("step"));
}

#[test]
fn free_body_without_forces_moves_in_a_straight_line() {
    let json = r#"{"name": "brick", "bodies": [
      {"name": "brick", "joint": {"type": "free"}, "mass": 3, "shape": {"box": [1, 0.5, 0.2]}}]}"#;
    let model = Model::from_json(json, "brick.json").unwrap();
    let config = SimConfig {
        environment: Environment::vacuum(),
        ..SimConfig::default()
    };
    let mut sim = Simulator::new(model, config);
    let mut s = State::zero(&sim.model);
    // Spin about the major axis (stable) while translating (body-frame velocity).
    s.v = DVector::from_column_slice(&[0.0, 0.0, 2.0, 1.0, 0.5, 0.0]);
    sim.set_state(s).unwrap();
    sim.run(2000).unwrap();
    let p = Vector3::new(sim.state.q[0], sim.state.q[1], sim.state.q[2]);
    // The centre moves along the initial world velocity (1, 0.5, 0) at constant speed.
    let expect = Vector3::new(1.0, 0.5, 0.0) * 2.0;
    assert!((p - expect).norm() < 1e-5, "{p:?}");
}

#[test]
fn a_box_dropped_on_a_spherical_obstacle_comes_to_rest_on_top() {
    let json = r#"{"name": "crate", "bodies": [
      {"name": "crate", "joint": {"type": "free"}, "offset": [0, 2, 0], "mass": 2,
       "shape": {"box": [0.4, 0.4, 0.4]}}]}"#;
    let model = Model::from_json(json, "crate.json").unwrap();
    let config = SimConfig {
        environment: Environment {
            aerodynamics: false,
            obstacles: vec![flight_sim::contact::Sphere {
                center: Vector3::new(0.0, 0.0, 0.0),
                radius: 1.0,
            }],
            ..Environment::air()
        },
        ..SimConfig::default()
    };
    let mut sim = Simulator::new(model, config);
    sim.step().unwrap();
    assert_eq!(sim.obstacle_depth, 0.0, "falling freely, nothing touches");
    sim.run(4000).unwrap();
    // The four bottom corners (±0.2, −0.2, ±0.2) sit on the sphere: the centre rests at
    // 0.2 + √(1 − 0.08) ≈ 1.159 (a little lower by the penalty depth).
    let y = sim.state.q[1];
    assert!((y - (0.92f64.sqrt() + 0.2)).abs() < 0.01, "{y}");
    assert!(sim.energy().kinetic < 1e-4);
    // Each corner carries a quarter of the weight along the sphere's normal (n_y = √0.92):
    // the reported depth is the penalty's, m g / (4 n_y k).
    let k = flight_sim::contact::Ground::default().stiffness;
    let expect = 2.0 * 9.81 / (4.0 * 0.92f64.sqrt() * k);
    let d = sim.obstacle_depth;
    assert!(
        (d - expect).abs() < 0.1 * expect,
        "depth {d}, expected {expect}"
    );
}

#[test]
fn a_box_sliding_on_the_ground_stops_after_the_coulomb_distance() {
    // Kinetic friction μ·m·g decelerates it at μ·g: it stops after v²/(2μg). The viscous
    // regime near sticking (slope capped at the normal damping) only starts below
    // μ·(m g / 4)/damping ≈ 0.01 m/s per corner and adds no visible distance.
    let json = r#"{"name": "crate", "bodies": [
      {"name": "crate", "joint": {"type": "free"}, "offset": [0, 0.2, 0], "mass": 1,
       "shape": {"box": [0.4, 0.4, 0.4]}}]}"#;
    let model = Model::from_json(json, "crate.json").unwrap();
    let ground = flight_sim::contact::Ground {
        friction: 0.5,
        ..flight_sim::contact::Ground::default()
    };
    let config = SimConfig {
        environment: Environment {
            aerodynamics: false,
            ground: Some(ground),
            ..Environment::air()
        },
        ..SimConfig::default()
    };
    let mut sim = Simulator::new(model, config);
    sim.run(1000).unwrap();
    let x0 = sim.state.q[0];
    let v0 = 3.0;
    // Free-joint velocity is in the body frame (ω, v); the box is unrotated.
    sim.state.v[3] = v0;
    sim.run(2000).unwrap();
    let slid = sim.state.q[0] - x0;
    let expect = v0 * v0 / (2.0 * 0.5 * 9.81);
    assert!(
        (slid - expect).abs() < 0.03 * expect,
        "slid {slid:.3} m, Coulomb {expect:.3} m"
    );
    assert!(
        sim.state.v[3].abs() < 0.02,
        "still sliding at {}",
        sim.state.v[3]
    );
}

#[test]
fn wrongly_sized_targets_are_an_error_not_a_panic() {
    let mut sim = tree_sim(Integrator::SemiImplicitEuler);
    sim.target = DVector::zeros(3);
    let err = sim.step().unwrap_err();
    assert!(
        err.to_string().contains("servo targets") && err.to_string().contains("tree"),
        "{err}"
    );
}

#[test]
fn a_passive_spring_joint_oscillates_at_its_natural_frequency_and_damping_decays_it() {
    // A hinge about z with stiffness k and inertia I about the axis: period 2π√(I/k).
    let (k, izz): (f64, f64) = (8.0, 0.5);
    let json = format!(
        r#"{{"name": "spring", "bodies": [{{"name": "flap", "joint": {{"type": "revolute", "axis": [0, 0, 1],
          "stiffness": {k}}}, "mass": 1, "inertia": [0.1, 0.1, {izz}]}}]}}"#
    );
    let model = Model::from_json(&json, "spring.json").unwrap();
    for (integrator, tol) in [
        (Integrator::Rk4, 1e-6),
        (Integrator::SemiImplicitEuler, 1e-2),
    ] {
        let config = SimConfig {
            integrator,
            environment: Environment::vacuum(),
            ..SimConfig::default()
        };
        let mut sim = Simulator::new(model.clone(), config);
        sim.state.q[0] = 0.3;
        // Time of the first upward zero crossing of q (three quarters of a period).
        let mut prev = sim.state.q[0];
        let mut crossing = None;
        for _ in 0..10_000 {
            sim.step().unwrap();
            let q = sim.state.q[0];
            if prev < 0.0 && q >= 0.0 {
                let frac = -prev / (q - prev);
                crossing = Some(sim.state.time - sim.config.dt * (1.0 - frac));
                break;
            }
            prev = q;
        }
        let period = 2.0 * std::f64::consts::PI * (izz / k).sqrt();
        let t = crossing.unwrap();
        assert!(
            (t - 0.75 * period).abs() < tol * period,
            "{integrator:?}: {t} vs {}",
            0.75 * period
        );
    }
    // With damping d the amplitude decays as exp(−d t / 2I).
    let json = json.replace("\"stiffness\"", "\"damping\": 0.4, \"stiffness\"");
    let model = Model::from_json(&json, "spring.json").unwrap();
    let config = SimConfig {
        integrator: Integrator::Rk4,
        environment: Environment::vacuum(),
        ..SimConfig::default()
    };
    let mut sim = Simulator::new(model, config);
    sim.state.q[0] = 0.3;
    sim.run(3000).unwrap();
    let energy = sim.energy().total();
    let e0 = 0.5 * k * 0.09;
    // Energy decays as exp(−d t / I) on average (to a few % over whole periods).
    let expect = e0 * (-0.4 * 3.0 / izz).exp();
    assert!((energy / expect - 1.0).abs() < 0.1, "{energy} vs {expect}");
}

#[test]
fn servo_torque_holding_an_arm_level_balances_gravity() {
    let json = r#"{"name": "arm", "bodies": [
      {"name": "arm", "joint": {"type": "revolute", "axis": [0, 0, 1], "kp": 5000, "kd": 100},
       "mass": 2, "com": [0.5, 0, 0], "shape": {"box": [1, 0.1, 0.1]}}]}"#;
    let model = Model::from_json(json, "arm.json").unwrap();
    let config = SimConfig {
        environment: Environment {
            aerodynamics: false,
            ..Environment::air()
        },
        ..SimConfig::default()
    };
    let mut sim = Simulator::new(model, config);
    sim.run(3000).unwrap();
    // Static balance: τ = m g r cos q, and the arm sags by τ / k_p.
    let tau = sim.servo_torque[0];
    let q = sim.state.q[0];
    assert!(q < -1e-3);
    assert!((tau - 2.0 * 9.81 * 0.5 * q.cos()).abs() < 1e-6, "{tau}");
    assert!((sim.state.q[0] + tau / 5000.0).abs() < 1e-6);
}

#[test]
fn non_finite_forces_are_reported_as_divergence() {
    let mut sim = tree_sim(Integrator::SemiImplicitEuler);
    sim.applied[8] = f64::NAN;
    let err = sim.step().unwrap_err();
    let text = err.to_string();
    assert!(
        text.contains("step 0") && text.contains("non-finite") && text.contains("`cross`"),
        "{text}"
    );
}

#[test]
fn a_joint_stop_on_a_floating_body_keeps_momentum() {
    let json = r#"{"name": "stop", "bodies": [
      {"name": "base", "joint": {"type": "free"}, "mass": 3, "shape": {"box": [0.6, 0.2, 0.2]}},
      {"name": "arm", "parent": "base", "joint": {"type": "revolute", "axis": [0, 0, 1], "lower": [-0.2], "upper": [0.2]},
       "offset": [0.3, 0, 0], "mass": 1, "com": [0.3, 0, 0], "shape": {"box": [0.6, 0.1, 0.1]}}]}"#;
    let model = Model::from_json(json, "stop.json").unwrap();
    let config = SimConfig {
        environment: Environment::vacuum(),
        ..SimConfig::default()
    };
    let mut sim = Simulator::new(model, config);
    sim.state.v[6] = 2.0;
    let h0 = sim.momentum();
    let mut peak = f64::NEG_INFINITY;
    for _ in 0..1000 {
        sim.step().unwrap();
        peak = peak.max(sim.state.q[7]);
    }
    // It reaches the stop, never passes it (and centrifugal forces later pull it off again).
    assert!((peak - 0.2).abs() < 1e-12, "peak {peak}");
    let err = (sim.momentum() - h0).norm() / h0.norm();
    assert!(err < 1e-9, "momentum error {err}");
}

/// A servo holding its joint pressed into the stop on a floating body: parent and child press
/// on each other through the stop, so nothing moves. Zeroing only the joint's rate left the
/// servo's reaction on the base, unbalanced, and spun the pair up.
#[test]
fn a_servo_pressing_into_its_stop_moves_nothing() {
    let json = r#"{"name": "stop", "bodies": [
      {"name": "base", "joint": {"type": "free"}, "mass": 3, "shape": {"box": [0.6, 0.2, 0.2]}},
      {"name": "arm", "parent": "base",
       "joint": {"type": "revolute", "axis": [0, 0, 1], "lower": [-0.2], "upper": [0.2],
                 "kp": 200, "kd": 10, "torque_limit": 50},
       "offset": [0.3, 0, 0], "mass": 1, "com": [0.3, 0, 0], "shape": {"box": [0.6, 0.1, 0.1]}}]}"#;
    let model = Model::from_json(json, "stop.json").unwrap();
    for (integrator, conserve_momentum) in [
        (Integrator::SemiImplicitEuler, true),
        (Integrator::SemiImplicitEuler, false),
        (Integrator::Rk4, false),
    ] {
        let config = SimConfig {
            environment: Environment::vacuum(),
            conserve_momentum,
            integrator,
            ..SimConfig::default()
        };
        let mut sim = Simulator::new(model.clone(), config);
        sim.set_action(&[1.5]).unwrap();
        let mut peak_ke: f64 = 0.0;
        for step in 0..3000 {
            sim.step().unwrap();
            if step >= 1000 {
                peak_ke = peak_ke.max(sim.energy().kinetic);
            }
        }
        assert!(
            (sim.state.q[7] - 0.2).abs() < 1e-9,
            "arm at {}",
            sim.state.q[7]
        );
        // The servo's 50 N·m would spin the base up at ~10 rad/s² if unbalanced (old stops:
        // 3.3 MJ with semi-implicit Euler, 810 J with RK4). RK4's stop acts after the step,
        // when the base has already turned against the overshooting arm, and still leaks
        // (≈ 0.07 J by 3 s); the semi-implicit stop acts before the positions move.
        let bound = match integrator {
            Integrator::Rk4 => 0.5,
            _ => 1e-6,
        };
        assert!(
            peak_ke < bound,
            "{integrator:?}, conserve_momentum {conserve_momentum}: kinetic energy {peak_ke:e} J"
        );
        if conserve_momentum {
            assert!(sim.momentum().norm() < 1e-9, "{:?}", sim.momentum());
        }
    }
}
