//! Benchmark bodies for the reinforcement-learning study, built with the same engine: a
//! three-link swimmer in a dense fluid (anisotropic thin-shell drag), a half-cheetah-like
//! two-legged runner on the ground, and a humanoid lying on the ground that must stand up.
//! The swimmer and the runner are mirror-symmetric about their plane of motion with all hinge
//! axes normal to it, so they stay planar on a free base.

use crate::contact::Ground;
use crate::model::{Model, ModelError};
use crate::sim::{Environment, State};
use nalgebra::{UnitQuaternion, Vector3};
use serde_json::{Value, json};

fn body(
    name: &str,
    parent: Option<&str>,
    joint: Value,
    offset: [f64; 3],
    mass: f64,
    com: [f64; 3],
    size: [f64; 3],
) -> Value {
    let mut b = json!({"name": name, "joint": joint, "offset": offset, "mass": mass, "com": com,
                       "shape": {"box": size}});
    if let Some(p) = parent {
        b["parent"] = json!(p);
    }
    b
}

fn hinge(axis: [f64; 3], kp: f64, limit: f64, range: Option<(f64, f64)>) -> Value {
    let mut j =
        json!({"type": "revolute", "axis": axis, "kp": kp, "kd": 0.05 * kp, "torque_limit": limit});
    if let Some((lo, hi)) = range {
        j["lower"] = json!([lo]);
        j["upper"] = json!([hi]);
    }
    j
}

fn build(name: &str, bodies: Vec<Value>) -> Result<Model, ModelError> {
    let text = json!({"name": name, "bodies": bodies}).to_string();
    Model::from_json(&text, &format!("built-in {name}"))
}

/// Three 0.5 m links in the horizontal xz plane joined by two hinges about y; each link
/// carries a vertical thin shell, so drag across a link is ~9× the drag along it.
pub fn swimmer() -> Result<(Model, Environment), ModelError> {
    let shell = |x0: f64, x1: f64| json!([{"vertices": [[x0, -0.05, 0.0], [x1, -0.05, 0.0], [x1, 0.05, 0.0], [x0, 0.05, 0.0]]}]);
    let mut b = vec![body(
        "head",
        None,
        json!({"type": "free"}),
        [0.0, 0.0, 0.0],
        1.0,
        [0.0, 0.0, 0.0],
        [0.5, 0.1, 0.05],
    )];
    b[0]["shells"] = shell(-0.25, 0.25);
    let mut mid = body(
        "mid",
        Some("head"),
        hinge([0.0, 1.0, 0.0], 20.0, 10.0, Some((-1.7, 1.7))),
        [-0.25, 0.0, 0.0],
        1.0,
        [-0.25, 0.0, 0.0],
        [0.5, 0.1, 0.05],
    );
    mid["shells"] = shell(0.0, -0.5);
    let mut tail = body(
        "tail",
        Some("mid"),
        hinge([0.0, 1.0, 0.0], 20.0, 10.0, Some((-1.7, 1.7))),
        [-0.5, 0.0, 0.0],
        1.0,
        [-0.25, 0.0, 0.0],
        [0.5, 0.1, 0.05],
    );
    tail["shells"] = shell(0.0, -0.5);
    b.push(mid);
    b.push(tail);
    let env = Environment {
        gravity: Vector3::zeros(),
        density: 50.0,
        ..Environment::air()
    };
    Ok((build("swimmer", b)?, env))
}

/// A torso with a back and a front leg (thigh, shin, foot), six actuated hinges about z, in the
/// vertical xy plane; feet are wide in z so that the runner does not roll.
pub fn runner() -> Result<(Model, Environment), ModelError> {
    let z = [0.0, 0.0, 1.0];
    let b = vec![
        body(
            "torso",
            None,
            json!({"type": "free"}),
            [0.0, 0.75, 0.0],
            14.0,
            [0.0, 0.0, 0.0],
            [1.0, 0.1, 0.3],
        ),
        body(
            "bthigh",
            Some("torso"),
            hinge(z, 600.0, 120.0, Some((-0.52, 1.05))),
            [-0.5, 0.0, 0.0],
            1.5,
            [0.0, -0.15, 0.0],
            [0.08, 0.3, 0.1],
        ),
        body(
            "bshin",
            Some("bthigh"),
            hinge(z, 400.0, 90.0, Some((-0.785, 0.785))),
            [0.0, -0.3, 0.0],
            1.5,
            [0.0, -0.15, 0.0],
            [0.07, 0.3, 0.1],
        ),
        body(
            "bfoot",
            Some("bshin"),
            hinge(z, 200.0, 60.0, Some((-0.4, 0.785))),
            [0.0, -0.3, 0.0],
            1.0,
            [0.05, -0.05, 0.0],
            [0.2, 0.1, 0.3],
        ),
        body(
            "fthigh",
            Some("torso"),
            hinge(z, 600.0, 120.0, Some((-1.0, 0.7))),
            [0.5, 0.0, 0.0],
            1.4,
            [0.0, -0.15, 0.0],
            [0.08, 0.3, 0.1],
        ),
        body(
            "fshin",
            Some("fthigh"),
            hinge(z, 400.0, 90.0, Some((-1.2, 0.87))),
            [0.0, -0.3, 0.0],
            1.2,
            [0.0, -0.15, 0.0],
            [0.07, 0.3, 0.1],
        ),
        body(
            "ffoot",
            Some("fshin"),
            hinge(z, 200.0, 60.0, Some((-0.5, 0.5))),
            [0.0, -0.3, 0.0],
            0.9,
            [0.05, -0.05, 0.0],
            [0.2, 0.1, 0.3],
        ),
    ];
    let env = Environment {
        aerodynamics: false,
        ground: Some(Ground {
            stiffness: 3.0e4,
            damping: 1.5e2,
            friction: 0.9,
            ..Ground::default()
        }),
        ..Environment::air()
    };
    Ok((build("runner", b)?, env))
}

/// A 3D humanoid (ball hips and shoulders, hinge knees and elbows, universal ankles; 20
/// actuated DoF), built standing (torso's long axis y, front +x); it starts lying on its back
/// from [`humanoid_lying`].
pub fn humanoid() -> Result<(Model, Environment), ModelError> {
    let ball = |kp: f64, limit: f64| json!({"type": "ball", "kp": kp, "kd": 0.05 * kp, "torque_limit": limit});
    let mut b = vec![body(
        "torso",
        None,
        json!({"type": "free"}),
        [0.0, 0.12, 0.0],
        30.0,
        [0.0, 0.3, 0.0],
        [0.35, 0.6, 0.22],
    )];
    for (side, s) in [("r", 1.0), ("l", -1.0)] {
        b.push(body(
            &format!("thigh_{side}"),
            Some("torso"),
            ball(400.0, 150.0),
            [0.0, 0.0, s * 0.1],
            7.0,
            [0.0, -0.2, 0.0],
            [0.14, 0.4, 0.14],
        ));
        b.push(body(
            &format!("shin_{side}"),
            Some(&format!("thigh_{side}")),
            hinge([0.0, 0.0, 1.0], 300.0, 120.0, Some((-2.5, 0.0))),
            [0.0, -0.4, 0.0],
            4.0,
            [0.0, -0.2, 0.0],
            [0.1, 0.4, 0.1],
        ));
        b.push(body(&format!("foot_{side}"), Some(&format!("shin_{side}")),
            json!({"type": "universal", "axes": [[0.0, 0.0, 1.0], [1.0, 0.0, 0.0]], "kp": 100.0, "kd": 5.0, "torque_limit": 60.0,
                   "lower": [-0.8, -0.4], "upper": [0.8, 0.4]}),
            [0.0, -0.4, 0.0], 1.2, [0.06, -0.04, 0.0], [0.24, 0.08, 0.1]));
        b.push(body(
            &format!("upperarm_{side}"),
            Some("torso"),
            ball(150.0, 60.0),
            [0.0, 0.55, s * 0.22],
            2.5,
            [0.0, -0.14, 0.0],
            [0.08, 0.28, 0.08],
        ));
        b.push(body(
            &format!("forearm_{side}"),
            Some(&format!("upperarm_{side}")),
            hinge([0.0, 0.0, 1.0], 80.0, 40.0, Some((0.0, 2.5))),
            [0.0, -0.28, 0.0],
            1.5,
            [0.0, -0.13, 0.0],
            [0.07, 0.26, 0.07],
        ));
    }
    let env = Environment {
        aerodynamics: false,
        ground: Some(Ground {
            stiffness: 5.0e4,
            damping: 2.0e2,
            friction: 0.9,
            ..Ground::default()
        }),
        ..Environment::air()
    };
    Ok((build("humanoid", b)?, env))
}

/// Half the torso's depth along its x axis: its back's distance from the root.
const TORSO_HALF_DEPTH: f64 = 0.175;

/// The stand-up task's start (Gym's HumanoidStandup lies supine): [`humanoid`] at rest with
/// its torso turned +90° about z, so that its front (+x) faces up and its head points along
/// −x, the back resting on the ground.
pub fn humanoid_lying(model: &Model) -> State {
    let mut state = State::zero(model);
    let world_from_torso =
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), std::f64::consts::FRAC_PI_2);
    let q = world_from_torso.quaternion();
    let i = model.bodies.first().map_or(0, |b| b.q_index);
    if let Some(root) = state.q.as_mut_slice().get_mut(i..i + 7) {
        root.copy_from_slice(&[0.0, TORSO_HALF_DEPTH, 0.0, q.w, q.i, q.j, q.k]);
    }
    state
}
