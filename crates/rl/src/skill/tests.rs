use super::construct::{
    ConstructOptions, SkillProblem, Warmup, construct, ground_grid, state_distance, swim_grid,
    swim_target,
};
use super::controller::{SkillController, Steering, one_cycle_error};
use super::cycle::{
    AdaptationWeights, CycleOutcome, Egocentric, FAILED_ENERGY, Frame, SkillTarget,
    adaptation_energy, simulate_cycle,
};
use super::reference::{Profile, Reference, flipper_rotation};
use super::regression::{Example, KnnRegression};
use flight_sim::aba::quat_at;
use flight_sim::{Keyframes, Model, State};
use nalgebra::{UnitQuaternion, Vector3};
use std::f64::consts::PI;

fn creature(name: &str) -> (Model, Keyframes) {
    let dir = skeleton::data::workspace_root().join("assets/creatures");
    let model = Model::load(&dir.join(format!("{name}.json"))).unwrap();
    let key = if name == "luxo" { "hop" } else { "swim" };
    let kf = Keyframes::load(&dir.join(format!("{name}.{key}.keyframes.json")), &model).unwrap();
    (model, kf)
}

fn problem(name: &str) -> SkillProblem {
    let (model, _) = creature(name);
    let super::CreatureSkill {
        reference,
        frame,
        space,
    } = super::CreatureSkill::of(&model).unwrap();
    let fresh = super::habitat_simulator(model);
    let x0 = reference.base_params();
    let warmup = Warmup {
        settle_seconds: 1.5,
        cycles: 2,
    };
    let start = warmup.start(&fresh, &reference, &x0, frame).unwrap();
    SkillProblem {
        start,
        reference,
        frame,
        space,
        weights: AdaptationWeights::default(),
        x0,
    }
}

#[test]
fn profiles_follow_equations_5_1_to_5_4() {
    let (a, c) = (0.8, -0.6);
    let bell = Profile::Bell {
        phase: 0.3,
        width: 0.5,
    };
    // Eq. 5.1: the lower bound −A + C outside [φ, φ + ψ] and at its ends, the peak A + C in
    // its middle.
    for t in [0.0, 0.2, 0.3, 0.8, 0.95] {
        assert!((bell.angle(t, a, c) - (-a + c)).abs() < 1e-12, "t {t}");
    }
    assert!((bell.angle(0.55, a, c) - (a + c)).abs() < 1e-12);
    // Eq. 5.3: A + C at t = 0, C at t = 1/4, −A + C at t = 1/2.
    let cos = Profile::Cosine;
    assert!((cos.angle(0.0, a, c) - (a + c)).abs() < 1e-12);
    assert!((cos.angle(0.25, a, c) - c).abs() < 1e-12);
    assert!((cos.angle(0.5, a, c) - (-a + c)).abs() < 1e-12);
    // Eq. 5.4: C in the first half, −A + C at t = 1/2, A + C at t = 3/4.
    let rec = Profile::Recovery;
    assert!((rec.angle(0.3, a, c) - c).abs() < 1e-12);
    assert!((rec.angle(0.5, a, c) - (-a + c)).abs() < 1e-12);
    assert!((rec.angle(0.75, a, c) - (a + c)).abs() < 1e-12);
}

/// The references in code and the keyframe files `make_creatures.py` writes from the same
/// equations agree at every keyframe (the files round to 1e-6).
#[test]
fn references_reproduce_the_shipped_keyframes() {
    for name in ["luxo", "turtle"] {
        let (model, kf) = creature(name);
        let reference = if name == "luxo" {
            Reference::luxo(&model).unwrap()
        } else {
            Reference::turtle(&model).unwrap()
        };
        let (channels, duration) = reference.apply(&reference.base_params());
        assert!(
            (duration - kf.duration()).abs() < 1e-12,
            "{name}: cycle length"
        );
        let mut action = vec![0.0; model.actuated_dof()];
        for (k, target) in kf.targets.iter().enumerate() {
            reference.action(&channels, k as f64 / kf.targets.len() as f64, &mut action);
            let want = crate::env::actuated_pose(&model, target.as_slice());
            for (i, (a, b)) in action.iter().zip(&want).enumerate() {
                assert!(
                    (a - b).abs() < 2e-6,
                    "{name} keyframe {k} dof {i}: {a} vs {b}"
                );
            }
        }
    }
}

#[test]
fn flipper_rotation_composes_flap_sweep_and_twist_in_order() {
    let r = flipper_rotation(0.3, -0.2, 0.5);
    let q = UnitQuaternion::from_scaled_axis(r);
    let want = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), 0.3)
        * UnitQuaternion::from_axis_angle(&Vector3::y_axis(), -0.2)
        * UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 0.5);
    assert!(q.angle_to(&want) < 1e-12);
}

#[test]
fn timewarp_scales_the_cycle_and_is_clamped() {
    let p = problem("luxo");
    let mut x = p.x0.clone();
    let last = x.len() - 1;
    for (t, want) in [(1.5, 1.5), (0.1, 0.5), (9.0, 2.0)] {
        x[last] = t;
        assert_eq!(p.reference.apply(&x).1, want);
    }
}

#[test]
fn knn_regression_is_the_inverse_distance_mean_of_equation_5_9() {
    let knn = KnnRegression {
        examples: vec![
            Example {
                dx: vec![1.0, 0.0],
                dy: vec![0.0],
            },
            Example {
                dx: vec![0.0, 1.0],
                dy: vec![4.0],
            },
            Example {
                dx: vec![9.0, 9.0],
                dy: vec![10.0],
            },
        ],
        k: 2,
        weights: vec![],
    };
    // ΔY = 1: distances 1 and 3 → weights (1/1, 1/3) / (4/3) = (3/4, 1/4); the third is not
    // among the 2 nearest.
    let dx = knn.predict(&[1.0]).unwrap();
    assert!(
        (dx[0] - 0.75).abs() < 1e-12 && (dx[1] - 0.25).abs() < 1e-12,
        "{dx:?}"
    );
    // An example at distance 0 is returned as it is.
    assert_eq!(knn.predict(&[4.0]).unwrap(), vec![0.0, 1.0]);
    // The weighted norm: w = 4 doubles every distance, which leaves the weights alone.
    let weighted = KnnRegression {
        weights: vec![4.0],
        ..knn.clone()
    };
    assert!((weighted.distance(&[1.0], &[0.0]) - 2.0).abs() < 1e-12);
    assert_eq!(weighted.predict(&[1.0]), knn.predict(&[1.0]));
    let empty = KnnRegression {
        examples: vec![],
        ..knn
    };
    assert_eq!(empty.predict(&[1.0]), None);
}

fn outcome(position: [f64; 3], rotation: [f64; 3]) -> CycleOutcome {
    let (model, _) = creature("luxo");
    CycleOutcome {
        position: position.into(),
        rotation: rotation.into(),
        velocity: Vector3::zeros(),
        angular_velocity: Vector3::zeros(),
        effort: 0.0,
        end: State::zero(&model),
        failed: false,
    }
}

#[test]
fn adaptation_energy_sums_the_terms_of_equations_5_5_to_5_8() {
    let w = AdaptationWeights {
        position: 2.0,
        orientation: 3.0,
        velocity: 0.0,
        angular_velocity: 0.0,
        effort: 0.5,
        regularization: 0.25,
    };
    let target = SkillTarget::at_rest([1.0, 0.0, 0.0]);
    let x0 = [0.0, 0.0];
    // A perfect outcome at X0 costs nothing.
    assert_eq!(
        adaptation_energy(&w, &x0, &x0, &outcome([1.0, 0.0, 0.0], [0.0; 3]), &target),
        0.0
    );
    // 0.5 m short, turned 0.2 rad, effort 4, X off by (1, 1):
    // 2·0.25 + 3·0.04 + 0.5·4 + 0.25·2.
    let mut y = outcome([0.5, 0.0, 0.0], [0.0, 0.2, 0.0]);
    y.effort = 4.0;
    let e = adaptation_energy(&w, &x0, &[1.0, 1.0], &y, &target);
    assert!((e - (0.5 + 0.12 + 2.0 + 0.5)).abs() < 1e-12, "{e}");
    y.failed = true;
    assert_eq!(adaptation_energy(&w, &x0, &x0, &y, &target), FAILED_ENERGY);
}

#[test]
fn the_heading_frame_keeps_only_the_yaw_and_the_floor_position() {
    let (model, _) = creature("luxo");
    let mut s = State::zero(&model);
    let yaw = 0.7;
    let q = UnitQuaternion::from_axis_angle(&Vector3::y_axis(), yaw)
        * UnitQuaternion::from_axis_angle(&Vector3::x_axis(), 0.3);
    s.q[0] = 2.0;
    s.q[1] = 0.4;
    s.q[2] = -1.0;
    flight_sim::aba::set_quat(s.q.as_mut_slice(), 3, &q);
    let h = Egocentric::of(&s, Frame::Heading);
    assert_eq!(h.origin, Vector3::new(2.0, 0.0, -1.0));
    assert!((h.rotation.angle() - yaw).abs() < 1e-9);
    // A point ahead along the heading is on the frame's +x axis.
    let ahead = h.origin + h.rotation * Vector3::new(1.5, 0.0, 0.0);
    assert!((h.point(&ahead) - Vector3::new(1.5, 0.0, 0.0)).norm() < 1e-12);
    let b = Egocentric::of(&s, Frame::Body);
    assert!(b.rotation.angle_to(&quat_at(s.q.as_slice(), 3)) < 1e-12);
}

#[test]
fn swim_targets_turn_the_stroke_by_steering_and_elevation() {
    let t = swim_target(2.0, 1.0, PI / 2.0, 0.0);
    // Steering by +90° about +y turns +x into −z.
    assert!((Vector3::from(t.position) - Vector3::new(0.0, 0.0, -2.0)).norm() < 1e-12);
    assert!((Vector3::from(t.velocity) - Vector3::new(0.0, 0.0, -1.0)).norm() < 1e-12);
    let up = swim_target(2.0, 1.0, 0.0, PI / 6.0);
    assert!((up.position[1] - 1.0).abs() < 1e-12);
    let grid = swim_grid(&[1.0, 2.0], 1.0, 0.5, 0.5, 3);
    assert_eq!(grid.len(), 18);
    assert_eq!(grid[4], swim_target(1.0, 1.0, 0.0, 0.0));
    assert_eq!(grid[13], swim_target(2.0, 2.0, 0.0, 0.0));
    // The floor grid is the lattice inside the disc: 13 points for radius 2, step 1.
    assert_eq!(ground_grid(2.0, 1.0).len(), 13);
}

#[test]
fn the_base_hop_in_place_is_five_cycle_stable_and_a_toppling_hop_is_not() {
    // The base hop ends each cycle still rocking (≈ 1.4 rad/s at most) but upright; a luxo
    // lying on its side is ≈ 3 away (tilt 2 rad plus its velocities).
    let p = problem("luxo");
    assert_eq!(p.stable_cycles(&p.x0, 5, 2.0), 5);
    // A2 = 0.5 (the old reference) topples the luxo within two hops.
    let mut strong = p.x0.clone();
    strong[1] = 0.5;
    assert!(p.stable_cycles(&strong, 5, 2.0) < 2);
    // From the state it starts in, S0 is at distance 0.
    assert_eq!(
        state_distance(&p.start.state, &p.start.state, Frame::Heading),
        0.0
    );
}

#[test]
fn control_adaptation_reaches_its_targets_better_than_the_base_and_reuses_the_cache() {
    let p = problem("turtle");
    let base = p.simulate_from_start(&p.x0);
    let (d, v) = (base.position.norm(), base.velocity.norm());
    let targets = [
        swim_target(d, v, 0.4, 0.0),
        swim_target(d, v, -0.4, 0.0),
        swim_target(d, v, 0.0, 0.4),
    ];
    let opts = ConstructOptions {
        generations: 8,
        popsize: 16,
        alpha: 0.5,
        stability_cycles: 1,
        ..ConstructOptions::default()
    };
    let points = construct::<6>(&p, &targets, &opts, |_, _| {}).unwrap();
    for (t, point) in targets.iter().zip(&points) {
        let e0 = adaptation_energy(&p.weights, &p.x0, &p.x0, &base, t);
        assert!(
            point.energy < 0.5 * e0,
            "energy {} vs base {e0}",
            point.energy
        );
    }
    // Populations are filled in part from the cache (Algorithm 4), so fewer than λ samples a
    // generation are simulated.
    assert!(
        points
            .iter()
            .all(|q| q.simulations + q.cache_samples == 16 * 8)
    );
    assert!(points.iter().skip(1).any(|q| q.cache_samples > 0));
    // The standard CMA of Algorithm 3 simulates every sample.
    let standard = ConstructOptions {
        recollective: false,
        ..opts
    };
    let plain = construct::<6>(&p, &targets[..1], &standard, |_, _| {}).unwrap();
    assert_eq!(plain[0].cache_samples, 0);
    assert_eq!(plain[0].simulations, 16 * 8);
}

#[test]
fn at_s0_differential_and_plain_regression_choose_alike_and_beat_the_base() {
    let p = problem("turtle");
    let base = p.simulate_from_start(&p.x0);
    let (d, v) = (base.position.norm(), base.velocity.norm());
    let opts = ConstructOptions {
        generations: 8,
        popsize: 16,
        alpha: 0.5,
        stability_cycles: 0,
        max_energy: f64::INFINITY,
        ..ConstructOptions::default()
    };
    let targets = swim_grid(&[d], d / v.max(1e-9), 0.5, 0.0, 3);
    let points = construct::<6>(&p, &targets, &opts, |_, _| {}).unwrap();
    let diff = SkillController::new(&p, &points, 1, f64::INFINITY, 0, Steering::Differential);
    let plain = SkillController::new(&p, &points, 1, f64::INFINITY, 0, Steering::Plain);
    let base_ctl = SkillController::new(&p, &points, 1, f64::INFINITY, 0, Steering::Base);
    // From S0 the preparatory simulation predicts Y0 itself, so both regressions agree.
    let want: Vec<Vec<f64>> = [-0.5, 0.5]
        .iter()
        .map(|s| {
            let t = swim_target(d, v, *s, 0.0);
            t.position.iter().chain(&t.rotation).copied().collect()
        })
        .collect();
    for w in &want {
        assert_eq!(diff.params(&p.start, w), plain.params(&p.start, w));
    }
    assert_eq!(base_ctl.params(&p.start, &want[0]), p.x0);
    // Asking for the grid's own turns, the regression does them better than X0 does.
    assert!(one_cycle_error(&diff, &want) < 0.7 * one_cycle_error(&base_ctl, &want));
}

#[test]
fn a_cycle_from_s0_is_deterministic_and_measured_in_its_start_frame() {
    let p = problem("luxo");
    let a = p.simulate_from_start(&p.x0);
    let b = p.simulate_from_start(&p.x0);
    assert_eq!(a, b);
    // The hop in place stays within a few centimetres and lands upright.
    assert!(a.position.xz().norm() < 0.05, "{:?}", a.position);
    assert!(a.rotation.norm() < 0.2, "{:?}", a.rotation);
    let mut sim = p.start.clone();
    let c = simulate_cycle(&mut sim, &p.reference, &p.x0, p.frame);
    assert_eq!(c, a);
    assert!((sim.state.time - 1.0).abs() < 1e-9);
}
