//! The creature files in assets/creatures: sizes, masses and DoF of thesis Table 5.1 / §5.2.1,
//! and keyframe tracking under PD servos for 5 s.

use flight_sim::aba::quat_at;
use flight_sim::{Environment, JointKind, Keyframes, Model, SimConfig, Simulator};
use std::path::PathBuf;

fn dir() -> PathBuf {
    skeleton::data::workspace_root().join("assets/creatures")
}

fn load(name: &str) -> Model {
    Model::load(&dir().join(format!("{name}.json"))).unwrap()
}

/// name, actuated DoF, mass, extent (x, y, z).
type Row = (&'static str, usize, Option<f64>, Option<[f64; 3]>);

/// How far a creature's total mass may be from the thesis': exact, except for the light
/// dragon, whose twelve scaled masses are written to six decimals each.
fn mass_tolerance(name: &str) -> f64 {
    if name == "dragon_light" {
        12.0 * 5e-7
    } else {
        1e-9
    }
}

#[test]
fn creatures_have_the_thesis_masses_sizes_and_degrees_of_freedom() {
    // name, actuated DoF, mass, (length x, height y, width z) where the thesis gives them.
    let table: [Row; 7] = [
        ("dragon", 22, Some(104.0), Some([5.0, 0.6, 9.1])),
        // §5.3.4: the same dragon flown at 25 kg.
        ("dragon_light", 22, Some(25.0), Some([5.0, 0.6, 9.1])),
        ("worm", 34, Some(92.0), Some([5.2, 0.4, 5.3])),
        ("spore", 18, Some(24.0), Some([7.4, 8.6, 7.4])),
        ("luxo", 3, None, None),
        ("turtle", 6, None, None),
        ("bird", 14, None, None),
    ];
    for (name, dof, mass, size) in table {
        let model = load(name);
        assert_eq!(model.actuated_dof(), dof, "{name} DoF");
        if let Some(m) = mass {
            assert!(
                (model.mass() - m).abs() < mass_tolerance(name),
                "{name} mass {}",
                model.mass()
            );
        }
        if let Some(s) = size {
            let mut sim = Simulator::new(model, SimConfig::default());
            let (lo, hi) = sim.bounding_box();
            let ext = hi - lo;
            for k in 0..3 {
                assert!(
                    (ext[k] - s[k]).abs() < 1e-6,
                    "{name} extent {k}: {} vs {}",
                    ext[k],
                    s[k]
                );
            }
        }
    }
    let bird = load("bird");
    // §5.2.1: ten primaries and eight secondaries per wing, twelve tail feathers, all passive.
    let feathers: Vec<_> = bird
        .bodies
        .iter()
        .filter(|b| b.name.contains("feather") || b.name.contains("ary"))
        .collect();
    assert_eq!(feathers.len(), 2 * (10 + 8) + 12);
    assert!(
        feathers
            .iter()
            .all(|b| b.joint.stiffness > 0.0 && !b.joint.actuated && b.shells.len() == 1)
    );
}

fn track(creature: &str, keys: &str, seconds: f64) -> (Simulator, f64) {
    let model = load(creature);
    let kf = Keyframes::load(
        &dir().join(format!("{creature}.{keys}.keyframes.json")),
        &model,
    )
    .unwrap();
    let env = Environment::for_habitat(model.habitat);
    let s0 = kf.initial_state(&model);
    let mut sim = Simulator::new(
        model,
        SimConfig {
            environment: env,
            ..SimConfig::default()
        },
    );
    sim.set_state(s0).unwrap();
    let steps = (seconds / sim.config.dt).round() as usize;
    let mut err_sum = 0.0;
    let mut err_n = 0usize;
    for _ in 0..steps {
        let t = sim.state.time;
        sim.target.copy_from(kf.target_at(t));
        sim.step()
            .unwrap_or_else(|e| panic!("{creature} {keys}: {e}"));
        // Tracking error (hinge angles, ball rotation angle) at the end of each held frame.
        let phase = (t / kf.frame_time).fract();
        if phase > 0.95 {
            for b in sim.model.bodies.iter().filter(|b| b.joint.actuated) {
                if b.joint.kind == JointKind::Ball {
                    let q = quat_at(sim.state.q.as_slice(), b.q_index);
                    let t = quat_at(sim.target.as_slice(), b.q_index);
                    err_sum += q.angle_to(&t);
                    err_n += 1;
                    continue;
                }
                for k in 0..b.joint.kind.nv() {
                    let i = b.q_index + k;
                    err_sum += (sim.state.q[i] - sim.target[i]).abs();
                    err_n += 1;
                }
            }
        }
    }
    (sim, err_sum / err_n.max(1) as f64)
}

#[test]
fn every_creature_tracks_its_keyframes_for_five_seconds() {
    for (c, k) in [
        ("dragon", "energetic"),
        ("dragon", "gentle"),
        ("dragon", "glide"),
        ("dragon", "dive"),
        ("dragon_light", "energetic"),
        ("dragon_light", "glide"),
        ("worm", "synchronous"),
        ("worm", "alternating"),
        ("worm", "twisting"),
        ("spore", "flap"),
        ("luxo", "hop"),
        ("turtle", "swim"),
        ("bird", "flap"),
    ] {
        let (mut sim, err) = track(c, k, 5.0);
        let e = sim.energy();
        eprintln!(
            "{c} {k}: mean joint tracking error {err:.4} rad, KE {:.1} J, com {:?}",
            e.kinetic,
            sim.center_of_mass()
        );
        assert!(e.total().is_finite());
        if c == "turtle" || c == "spore" {
            // Mirror-symmetric strokes swim straight: no sideways drift.
            let com = sim.center_of_mass();
            assert!(
                com.z.abs() < 1e-6 && (c == "turtle" || com.x.abs() < 1e-6),
                "{com:?}"
            );
        }
        assert!(err < 0.1, "{c} {k}: mean tracking error {err}");
    }
}

#[test]
fn luxo_hops_off_the_ground_upright_and_does_not_sink_into_it() {
    let model = load("luxo");
    let kf = Keyframes::load(&dir().join("luxo.hop.keyframes.json"), &model).unwrap();
    let env = Environment::for_habitat(model.habitat);
    assert!(env.ground.is_some());
    let mut sim = Simulator::new(
        model,
        SimConfig {
            environment: env,
            ..SimConfig::default()
        },
    );
    let (mut lowest, mut airborne, mut tilt) = (f64::INFINITY, f64::NEG_INFINITY, 0.0f64);
    for _ in 0..3000 {
        sim.target.copy_from(kf.target_at(sim.state.time));
        sim.step().unwrap();
        let (blo, _) = sim.bounding_box();
        lowest = lowest.min(blo.y);
        airborne = airborne.max(blo.y);
        let up = quat_at(sim.state.q.as_slice(), 3) * nalgebra::Vector3::y();
        tilt = tilt.max(up.angle(&nalgebra::Vector3::y()));
    }
    // The hop in place (Fig. 5.3's base controller) lifts the whole lamp off the floor and
    // lands it upright: it rocks (≈ 0.4 rad) but never lies down (≈ 2 rad on its side, where
    // the old A2 = 0.5 keyframes left it).
    assert!(
        airborne > 0.01,
        "never left the ground: lowest point at most {airborne}"
    );
    assert!(
        lowest > -0.01,
        "sank into the ground: lowest point {lowest}"
    );
    assert!(tilt < 0.6, "tipped over: tilt {tilt}");
}

#[test]
fn bad_keyframes_are_rejected_with_pose_and_joint_named() {
    let model = load("dragon");
    let check = |text: &str, needles: &[&str]| {
        let err = Keyframes::from_json(text, "k.json", &model)
            .unwrap_err()
            .to_string();
        for n in needles {
            assert!(err.contains(n), "{err} lacks {n}");
        }
    };
    check(
        r#"{"creature": "dragon", "name": "x", "poses": [{}, {"wing": [1]}]}"#,
        &["k.json", "poses[1].wing", "no body"],
    );
    check(
        r#"{"creature": "dragon", "name": "x", "poses": [{"humerus_r": [1, 2]}]}"#,
        &["poses[0].humerus_r", "expected 3"],
    );
    check(
        r#"{"creature": "dragon", "name": "x", "poses": [{"trunk2": [1]}]}"#,
        &["trunk2", "not actuated"],
    );
    check(
        r#"{"creature": "worm", "name": "x", "poses": [{}]}"#,
        &["`worm`", "`dragon`"],
    );
    // A valid pose sets exactly the named joints.
    let kf = Keyframes::from_json(
        r#"{"creature": "dragon", "name": "x", "frame_time": 0.1, "poses": [{"hand_r": [0.5]}, {}]}"#,
        "k.json",
        &model,
    )
    .unwrap();
    let hand = &model.bodies[model.body_index("hand_r").unwrap()];
    assert_eq!(kf.target_at(0.05)[hand.q_index], 0.5);
    assert_eq!(kf.target_at(0.15)[hand.q_index], 0.0);
    assert_eq!(kf.target_at(0.25)[hand.q_index], 0.5);
}

#[test]
fn an_action_vector_sets_the_same_targets_as_keyframes() {
    let model = load("dragon");
    let kf = Keyframes::load(&dir().join("dragon.energetic.keyframes.json"), &model).unwrap();
    let mut sim = Simulator::new(model, SimConfig::default());
    // Build the action from the keyframe target: angles, and rotation vectors for ball joints.
    let target = kf.target_at(0.0).clone();
    let mut action = Vec::new();
    for b in sim.model.bodies.iter().filter(|b| b.joint.actuated) {
        if b.joint.kind == JointKind::Ball {
            action.extend(quat_at(target.as_slice(), b.q_index).scaled_axis().iter());
        } else {
            action.extend((0..b.joint.kind.nv()).map(|k| target[b.q_index + k]));
        }
    }
    assert_eq!(action.len(), 22);
    sim.set_action(&action).unwrap();
    assert!((&sim.target - &target).amax() < 1e-12);
    assert!(sim.set_action(&action[..21]).is_err());
}

#[test]
fn flying_creatures_hold_their_height_under_open_loop_keyframes() {
    // The animation starts at its initial velocity (dragon and worm 12 m/s forward, the spore
    // hovering); 5 s of PD-tracked wingbeats keep the root within a few metres of its start
    // height and upright, where free fall would drop it 122 m.
    for (c, k, ahead) in [
        ("dragon", "energetic", 30.0),
        ("worm", "synchronous", 30.0),
        ("spore", "flap", 0.0),
    ] {
        let (sim, _) = track(c, k, 5.0);
        let q = sim.state.q.as_slice();
        let up = (quat_at(q, 3) * nalgebra::Vector3::y()).y;
        eprintln!("{c} {k}: root {:?}, up·y {up:.3}", &q[..3]);
        assert!(
            (q[1] - 20.0).abs() < 4.0,
            "{c} {k}: height {} after 5 s",
            q[1]
        );
        assert!(q[0] >= ahead - 1e-6, "{c} {k}: only {} m forward", q[0]);
        assert!(up > 0.5, "{c} {k}: tipped over, up·y = {up}");
    }
}

#[test]
fn the_light_dragon_soars_up_on_the_wingbeats_that_hold_the_heavy_one_level() {
    // §5.3.4: at a quarter of the weight the same energetic wingbeats carry the dragon upwards
    // ("soar up easily"), still upright and flying forward.
    let (heavy, _) = track("dragon", "energetic", 5.0);
    let (light, _) = track("dragon_light", "energetic", 5.0);
    let (qh, ql) = (heavy.state.q.as_slice(), light.state.q.as_slice());
    let up = (quat_at(ql, 3) * nalgebra::Vector3::y()).y;
    eprintln!(
        "heavy root {:?}, light root {:?}, light up·y {up:.3}",
        &qh[..3],
        &ql[..3]
    );
    assert!(
        ql[1] > qh[1] + 10.0,
        "light {} vs heavy {} m high",
        ql[1],
        qh[1]
    );
    assert!(
        ql[0] > 30.0 && up > 0.5,
        "light dragon at {:?}, up·y {up}",
        &ql[..3]
    );
}

#[test]
fn the_initial_state_moves_every_body_with_the_initial_velocity() {
    let model = load("dragon");
    let kf = Keyframes::load(&dir().join("dragon.energetic.keyframes.json"), &model).unwrap();
    assert_eq!(kf.initial_velocity, nalgebra::Vector3::new(12.0, 0.0, 0.0));
    let s0 = kf.initial_state(&model);
    let mass = model.mass();
    let mut sim = Simulator::new(model, SimConfig::default());
    sim.set_state(s0).unwrap();
    // Linear momentum M·v, no angular velocity: the creature translates rigidly.
    let h = sim.momentum();
    assert!((h[3] - mass * 12.0).abs() < 1e-9 && h[4].abs() < 1e-9 && h[5].abs() < 1e-9);
    assert!(sim.state.v.iter().skip(6).all(|v| *v == 0.0));
    // Joints start in the first keyframe pose.
    let first = &kf.targets[0];
    for b in sim.model.bodies.iter().filter(|b| b.joint.actuated) {
        let n = b.joint.kind.nq();
        assert_eq!(
            &sim.state.q.as_slice()[b.q_index..b.q_index + n],
            &first.as_slice()[b.q_index..b.q_index + n]
        );
    }
    // A file without an initial velocity starts at rest; a non-finite one is an error.
    let at_rest = r#"{"creature": "dragon", "name": "x", "poses": [{}]}"#;
    let k = Keyframes::from_json(at_rest, "x.json", &sim.model).unwrap();
    assert_eq!(k.initial_velocity, nalgebra::Vector3::zeros());
    let bad = r#"{"creature": "dragon", "name": "x", "initial_velocity": [1, 2], "poses": [{}]}"#;
    let err = Keyframes::from_json(bad, "x.json", &sim.model)
        .unwrap_err()
        .to_string();
    assert!(err.contains("x.json"), "{err}");
}
