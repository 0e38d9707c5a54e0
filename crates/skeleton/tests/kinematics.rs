//! Joint limits, IK, pose distances and body spheres on a CMU-like 31-joint skeleton.

#[path = "support/cmu.rs"]
mod cmu;

use glam::{DQuat, DVec3, Vec3};
use skeleton::distance::{
    PoseDiffWeights, align_yaw, alignment_invariant_distance, geodesic_distance, pose_diff,
};
use skeleton::ik::{IkError, IkSolver, IkTarget};
use skeleton::limits::{JointLimit, JointLimits};
use skeleton::spheres::{Sphere, fit_body_spheres, penetration_depth};
use skeleton::{Joint, Pose, Skeleton, forward_kinematics, joint_positions, quat};

/// SplitMix64: a tiny deterministic generator for test poses.
struct Rng(u64);

impl Rng {
    fn next_f64(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 53) as f64
    }
    fn symmetric(&mut self, scale: f64) -> f64 {
        (2.0 * self.next_f64() - 1.0) * scale
    }
    fn vec(&mut self, scale: f64) -> DVec3 {
        DVec3::new(
            self.symmetric(scale),
            self.symmetric(scale),
            self.symmetric(scale),
        )
    }
}

/// A random pose inside `limits`: random rotation vectors up to ~57° per joint, projected.
fn random_feasible_pose(skel: &Skeleton, limits: &JointLimits, rng: &mut Rng) -> Pose {
    let mut pose = Pose::identity(skel.len());
    for q in pose.rotations.iter_mut().skip(1) {
        *q = quat::exp(rng.vec(1.0));
    }
    pose.rotations[0] = DQuat::from_rotation_y(rng.symmetric(3.0)) * quat::exp(rng.vec(0.2));
    pose.root_translation = rng.vec(0.3);
    limits.project_pose(&mut pose);
    pose
}

fn idx(skel: &Skeleton, name: &str) -> usize {
    skel.find(name).unwrap()
}

#[test]
fn human_default_limits_cover_the_body_and_accept_rest() {
    let skel = cmu::cmu_skeleton();
    let limits = JointLimits::human_default(&skel);
    assert_eq!(limits.per_joint.len(), 31);
    let limited = limits.per_joint.iter().filter(|l| l.is_some()).count();
    assert_eq!(limited, 30, "every joint but the root is limited");
    assert!(limits.get(0).is_none());
    let table = JointLimits::human_default_table();
    for joint in skel.joints().iter().skip(1) {
        assert!(
            table.iter().any(|(name, _)| *name == joint.name),
            "{} is documented",
            joint.name
        );
    }
    assert!(limits.is_pose_satisfied(&Pose::identity(31), 1e-12));
    assert!(matches!(
        limits.get(idx(&skel, "LeftLeg")),
        Some(JointLimit::Axial { .. })
    ));
    assert!(matches!(
        limits.get(idx(&skel, "RightArm")),
        Some(JointLimit::Conic { .. })
    ));
    assert!(matches!(
        limits.get(idx(&skel, "Spine")),
        Some(JointLimit::Spherical { .. })
    ));
    // Knee flexion swings the shin backwards (−Z) and is allowed; the opposite is clamped.
    let knee = idx(&skel, "LeftLeg");
    let Some(JointLimit::Axial { axis, .. }) = limits.get(knee) else {
        unreachable!()
    };
    let shin = skel.joint(idx(&skel, "LeftFoot")).unwrap().offset;
    let flexed = quat::from_axis_angle(*axis, 1.0) * shin;
    assert!(flexed.z < -0.2, "flexion moves the foot back: {flexed:?}");
    let hyper = quat::from_axis_angle(*axis, -0.5);
    assert!((limits.get(knee).unwrap().violation(hyper) - (0.5 - 5f64.to_radians())).abs() < 1e-9);
    // Left and right elbows bend the forearm forwards (+Z).
    for (elbow, hand) in [("LeftForeArm", "LeftHand"), ("RightForeArm", "RightHand")] {
        let Some(JointLimit::Axial { axis, .. }) = limits.get(idx(&skel, elbow)) else {
            panic!("{elbow} is a hinge")
        };
        let forearm = skel.joint(idx(&skel, hand)).unwrap().offset;
        assert!((quat::from_axis_angle(*axis, 1.0) * forearm).z > 0.1);
    }
}

/// Solves for both hands and both feet of `goal`'s FK from `start`; returns the report and
/// the measured worst target distance.
fn solve_four_effectors(
    skel: &Skeleton,
    limits: &JointLimits,
    goal: &Pose,
    start: Pose,
) -> (skeleton::ik::IkReport, f64, Pose) {
    let effectors = ["LeftHand", "RightHand", "LeftFoot", "RightFoot"].map(|n| idx(skel, n));
    let world = forward_kinematics(skel, goal);
    let targets: Vec<IkTarget> = effectors
        .iter()
        .map(|&j| IkTarget::from((j, world[j].translation, 1.0)))
        .collect();
    let solver = IkSolver {
        move_root: true,
        ..IkSolver::default()
    };
    let mut pose = start;
    let report = solver
        .solve(skel, &mut pose, &targets, Some(limits))
        .unwrap();
    let reached = joint_positions(skel, &pose);
    let err = targets
        .iter()
        .map(|t| (reached[t.joint] - t.position).length())
        .fold(0.0, f64::max);
    assert!((err - report.max_error).abs() < 1e-12);
    (report, err, pose)
}

#[test]
fn ik_reaches_four_effectors_of_random_feasible_poses_from_rest() {
    let skel = cmu::cmu_skeleton();
    let limits = JointLimits::human_default(&skel);
    let mut rng = Rng(7);
    let (mut converged, mut worst, mut max_iters) = (0, 0.0f64, 0);
    let trials = 50;
    for trial in 0..trials {
        let goal = random_feasible_pose(&skel, &limits, &mut rng);
        let (report, err, pose) =
            solve_four_effectors(&skel, &limits, &goal, Pose::identity(skel.len()));
        assert!(
            limits.is_pose_satisfied(&pose, 1e-9),
            "trial {trial}: limits"
        );
        if report.converged {
            assert!(err < 1e-3, "trial {trial}: error {err} m");
            converged += 1;
            worst = worst.max(err);
            max_iters = max_iters.max(report.iterations);
        } else {
            eprintln!("trial {trial}: local minimum {report:?}");
        }
    }
    eprintln!(
        "from rest: {converged}/{trials} converged, worst error {worst:.3e} m, max {max_iters} iterations"
    );
    // Starting from the rest pose the problem is non-convex; nearly all trials converge.
    assert!(converged >= trials - 1, "{converged}/{trials}");
}

#[test]
fn ik_reaches_four_effectors_from_nearby_start() {
    // As the thesis uses IK (§3.4.1): the start is the previous, nearby pose.
    let skel = cmu::cmu_skeleton();
    let limits = JointLimits::human_default(&skel);
    let mut rng = Rng(19);
    let (mut worst, mut max_iters) = (0.0f64, 0);
    for trial in 0..50 {
        let goal = random_feasible_pose(&skel, &limits, &mut rng);
        let mut start = goal.clone();
        for q in &mut start.rotations {
            *q *= quat::exp(rng.vec(0.3));
        }
        start.root_translation += rng.vec(0.1);
        limits.project_pose(&mut start);
        let (report, err, pose) = solve_four_effectors(&skel, &limits, &goal, start);
        assert!(report.converged, "trial {trial}: {report:?}");
        assert!(err < 1e-3, "trial {trial}: error {err} m");
        assert!(
            limits.is_pose_satisfied(&pose, 1e-9),
            "trial {trial}: limits"
        );
        worst = worst.max(err);
        max_iters = max_iters.max(report.iterations);
    }
    eprintln!(
        "from nearby start: 50/50 converged, worst error {worst:.3e} m, max {max_iters} iterations"
    );
}

/// The hierarchy of a BVH file's header (names, parents, offsets × `scale`, end sites): a tiny
/// reader for tests only; the real parser is `skeleton::bvh`.
fn bvh_header_skeleton(path: &std::path::Path, scale: f64) -> Skeleton {
    let text = std::fs::read_to_string(path).unwrap();
    let mut tokens = text.split_whitespace();
    let mut joints: Vec<Joint> = Vec::new();
    let mut stack: Vec<Option<usize>> = Vec::new(); // None = End Site block
    let mut pending_end = false;
    let mut current: Option<usize> = None;
    while let Some(tok) = tokens.next() {
        match tok {
            "ROOT" | "JOINT" => {
                let name = tokens.next().unwrap().to_string();
                let parent = stack.iter().rev().find_map(|s| *s);
                joints.push(Joint {
                    name,
                    parent,
                    offset: DVec3::ZERO,
                    end_site: None,
                });
                current = Some(joints.len() - 1);
            }
            "End" => pending_end = true,
            "{" => {
                stack.push(if pending_end { None } else { current });
            }
            "}" => {
                stack.pop();
                pending_end = false;
            }
            "OFFSET" => {
                let v: Vec<f64> = (0..3)
                    .map(|_| tokens.next().unwrap().parse().unwrap())
                    .collect();
                let v = DVec3::new(v[0], v[1], v[2]) * scale;
                let owner = stack.iter().rev().find_map(|s| *s).unwrap();
                if pending_end {
                    joints[owner].end_site = Some(v);
                } else {
                    joints[current.unwrap()].offset = v;
                }
            }
            "MOTION" => break,
            _ => {}
        }
    }
    Skeleton::new(joints).unwrap()
}

#[test]
fn human_default_limits_fit_real_cmu_headers_and_ik_works_there() {
    let assets = skeleton::data::test_assets_dir().join("mocap");
    for (file, finger) in [
        ("cmu/02_05.bvh", "LeftHandIndex1"),
        ("cmu_mb2008/01_01.bvh", "LFingers"),
    ] {
        let skel = bvh_header_skeleton(&assets.join(file), cmu::CMU_UNIT_METRES);
        assert_eq!(skel.len(), 31, "{file}");
        let limits = JointLimits::human_default(&skel);
        let unlimited: Vec<&str> = (0..skel.len())
            .filter(|&j| limits.get(j).is_none())
            .map(|j| skel.joint(j).unwrap().name.as_str())
            .collect();
        assert_eq!(unlimited, ["Hips"], "{file}");
        assert!(limits.get(idx(&skel, finger)).is_some());
        assert!(limits.is_pose_satisfied(&Pose::identity(31), 1e-12));

        let mut rng = Rng(23);
        let goal = random_feasible_pose(&skel, &limits, &mut rng);
        let (report, err, pose) =
            solve_four_effectors(&skel, &limits, &goal, Pose::identity(skel.len()));
        assert!(report.converged && err < 1e-3, "{file}: {report:?}");
        assert!(limits.is_pose_satisfied(&pose, 1e-9));
    }
}

#[test]
fn ik_two_hands_with_active_arm_chains_only() {
    let skel = cmu::cmu_skeleton();
    let limits = JointLimits::human_default(&skel);
    let mut rng = Rng(11);
    let arms = [
        "LeftShoulder",
        "LeftArm",
        "LeftForeArm",
        "RightShoulder",
        "RightArm",
        "RightForeArm",
        "Spine",
        "Spine1",
    ];
    let active: Vec<usize> = arms.iter().map(|n| idx(&skel, n)).collect();
    // Goal: only the active joints move, so the target is reachable by the chains.
    let mut goal = Pose::identity(skel.len());
    let random = random_feasible_pose(&skel, &limits, &mut rng);
    for &j in &active {
        goal.rotations[j] = random.rotations[j];
    }
    let world = forward_kinematics(&skel, &goal);
    let hands = [idx(&skel, "LeftHand"), idx(&skel, "RightHand")];
    let targets: Vec<IkTarget> = hands
        .iter()
        .map(|&j| IkTarget {
            joint: j,
            position: world[j].translation,
            weight: 1.0,
        })
        .collect();
    let solver = IkSolver {
        active_joints: Some(active.clone()),
        ..IkSolver::default()
    };
    let mut pose = Pose::identity(skel.len());
    let report = solver
        .solve(&skel, &mut pose, &targets, Some(&limits))
        .unwrap();
    assert!(report.converged && report.max_error < 1e-3, "{report:?}");
    for j in 0..skel.len() {
        if !active.contains(&j) {
            assert_eq!(
                pose.rotations[j],
                DQuat::IDENTITY,
                "joint {j} is not active"
            );
        }
    }
    assert_eq!(pose.root_translation, DVec3::ZERO);
    assert!(limits.is_pose_satisfied(&pose, 1e-9));
}

/// A planar 3-link chain of hinges about Z.
fn planar_chain() -> (Skeleton, JointLimits) {
    let joint = |name: &str, parent, x| Joint {
        name: name.into(),
        parent,
        offset: DVec3::new(x, 0.0, 0.0),
        end_site: None,
    };
    let skel = Skeleton::new(vec![
        joint("base", None, 0.0),
        joint("a", Some(0), 1.0),
        joint("b", Some(1), 1.0),
        joint("tip", Some(2), 1.0),
    ])
    .unwrap();
    let hinge = JointLimit::axial(DVec3::Z, -2.0, 2.0).unwrap();
    let limits = JointLimits {
        per_joint: vec![Some(hinge.clone()), Some(hinge.clone()), Some(hinge), None],
    };
    (skel, limits)
}

#[test]
fn ik_chain_reaches_analytic_target() {
    let (skel, limits) = planar_chain();
    // Joint angles (0.3, 0.5, -0.4) put the tip here.
    let (a, b, c) = (0.3f64, 0.8f64, 0.4f64);
    let target = DVec3::new(
        a.cos() + b.cos() + c.cos(),
        a.sin() + b.sin() + c.sin(),
        0.0,
    );
    let mut pose = Pose::identity(4);
    let report = IkSolver::default()
        .solve(
            &skel,
            &mut pose,
            &[IkTarget {
                joint: 3,
                position: target,
                weight: 1.0,
            }],
            Some(&limits),
        )
        .unwrap();
    assert!(report.converged, "{report:?}");
    let tip = joint_positions(&skel, &pose)[3];
    assert!((tip - target).length() < 1e-4);
    assert!(tip.z.abs() < 1e-12, "hinges keep the chain planar");
}

#[test]
fn ik_unreachable_target_reports_failure() {
    let (skel, limits) = planar_chain();
    let target = DVec3::new(5.0, 0.0, 0.0);
    let mut pose = Pose::identity(4);
    pose.rotations[1] = DQuat::from_rotation_z(0.5);
    let report = IkSolver::default()
        .solve(
            &skel,
            &mut pose,
            &[IkTarget {
                joint: 3,
                position: target,
                weight: 1.0,
            }],
            Some(&limits),
        )
        .unwrap();
    assert!(!report.converged);
    // Reach is 3: the best error is 2, attained by the straight chain.
    assert!((report.max_error - 2.0).abs() < 1e-3, "{report:?}");
    assert!(limits.is_pose_satisfied(&pose, 1e-9));

    // Two hands pulled 6 m apart without moving the root.
    let skel = cmu::cmu_skeleton();
    let limits = JointLimits::human_default(&skel);
    let targets = [
        IkTarget {
            joint: idx(&skel, "LeftHand"),
            position: DVec3::new(3.0, 1.4, 0.0),
            weight: 1.0,
        },
        IkTarget {
            joint: idx(&skel, "RightHand"),
            position: DVec3::new(-3.0, 1.4, 0.0),
            weight: 1.0,
        },
    ];
    let mut pose = Pose::identity(skel.len());
    let report = IkSolver::default()
        .solve(&skel, &mut pose, &targets, Some(&limits))
        .unwrap();
    assert!(!report.converged);
    assert!(
        report.max_error > 2.0 && report.max_error.is_finite(),
        "{report:?}"
    );
    assert!(limits.is_pose_satisfied(&pose, 1e-9));
}

#[test]
fn ik_rejects_bad_input() {
    let (skel, _) = planar_chain();
    let mut pose = Pose::identity(4);
    let bad = [IkTarget {
        joint: 9,
        position: DVec3::ZERO,
        weight: 1.0,
    }];
    assert_eq!(
        IkSolver::default().solve(&skel, &mut pose, &bad, None),
        Err(IkError::TargetJoint {
            target: 0,
            joint: 9,
            joints: 4
        })
    );
    let nan = [IkTarget {
        joint: 3,
        position: DVec3::NAN,
        weight: 1.0,
    }];
    assert_eq!(
        IkSolver::default().solve(&skel, &mut pose, &nan, None),
        Err(IkError::BadTarget { target: 0 })
    );
    let mut short = Pose::identity(2);
    let ok = [IkTarget {
        joint: 3,
        position: DVec3::X,
        weight: 1.0,
    }];
    assert_eq!(
        IkSolver::default().solve(&skel, &mut short, &ok, None),
        Err(IkError::PoseSize {
            rotations: 2,
            joints: 4
        })
    );
}

/// `pose` turned by `yaw` about the world Y axis and shifted by `shift` (world frame).
fn turned(skel: &Skeleton, pose: &Pose, yaw: f64, shift: DVec3) -> Pose {
    let r = DQuat::from_rotation_y(yaw);
    let offset = skel.joint(0).unwrap().offset;
    let mut out = pose.clone();
    out.rotations[0] = r * pose.rotations[0];
    out.root_translation = r * (offset + pose.root_translation) + shift - offset;
    out
}

#[test]
fn alignment_invariant_distance_removes_yaw_and_floor_shift_only() {
    let skel = cmu::cmu_skeleton();
    let limits = JointLimits::human_default(&skel);
    let pose = random_feasible_pose(&skel, &limits, &mut Rng(3));
    assert!(alignment_invariant_distance(&pose, &pose, &skel) < 1e-20);
    let weights = PoseDiffWeights::uniform(skel.len());
    assert!(pose_diff(&pose, &pose, &weights) < 1e-20);

    let moved = turned(&skel, &pose, 1.1, DVec3::new(0.7, 0.0, -2.3));
    assert!(alignment_invariant_distance(&pose, &moved, &skel) < 1e-9);
    assert!(alignment_invariant_distance(&moved, &pose, &skel) < 1e-9);
    assert!(pose_diff(&pose, &moved, &weights) > 1.0);

    // A tilt about X is not removed.
    let mut tilted = pose.clone();
    tilted.rotations[0] = DQuat::from_rotation_x(0.4) * pose.rotations[0];
    assert!(alignment_invariant_distance(&pose, &tilted, &skel) > 1e-2);
    // Nor is a vertical shift: residual is n · h².
    let mut lifted = pose.clone();
    lifted.root_translation.y += 0.1;
    let d = alignment_invariant_distance(&pose, &lifted, &skel);
    assert!((d - 31.0 * 0.01).abs() < 1e-9, "{d}");
}

#[test]
fn align_yaw_recovers_known_motion() {
    let a: Vec<DVec3> = (0..7)
        .map(|i| DVec3::new(i as f64 * 0.3, (i * i) as f64 * 0.1, 1.0 - i as f64 * 0.2))
        .collect();
    let r = DQuat::from_rotation_y(-0.8);
    let t = DVec3::new(0.4, 0.0, 0.9);
    // a = R b + t  ⇒  b = R⁻¹ (a − t).
    let b: Vec<DVec3> = a.iter().map(|p| r.conjugate() * (*p - t)).collect();
    let fit = align_yaw(&a, &b, &[]);
    assert!((fit.yaw + 0.8).abs() < 1e-12);
    assert!((fit.translation - t).length() < 1e-12);
    assert!(fit.residual < 1e-20);
}

#[test]
fn pose_diff_matches_eq_3_9_by_hand() {
    let mut a = Pose::identity(3);
    let mut b = Pose::identity(3);
    b.root_translation = DVec3::new(0.0, 0.0, 2.0);
    a.rotations[1] = DQuat::from_rotation_x(0.25);
    b.rotations[1] = DQuat::from_rotation_x(-0.25);
    b.rotations[2] = -DQuat::from_rotation_z(0.1); // sign must not matter
    let w = PoseDiffWeights {
        root: 0.5,
        joints: vec![1.0, 2.0, 3.0],
    };
    let want = 0.5 * 4.0 + 2.0 * 0.5f64.powi(2) + 3.0 * 0.1f64.powi(2);
    assert!((pose_diff(&a, &b, &w) - want).abs() < 1e-12);
    assert!((geodesic_distance(a.rotations[1], b.rotations[1]) - 0.5).abs() < 1e-12);
}

/// A vertical bone of length 1 from (0,0,0) to (0,1,0) and points on the capsule of radius
/// `r` around it.
fn capsule_body(r: f64) -> (Skeleton, Vec<Vec3>, Vec<usize>) {
    let skel = Skeleton::new(vec![
        Joint {
            name: "root".into(),
            parent: None,
            offset: DVec3::ZERO,
            end_site: None,
        },
        Joint {
            name: "top".into(),
            parent: Some(0),
            offset: DVec3::Y,
            end_site: None,
        },
    ])
    .unwrap();
    let mut pts = Vec::new();
    for i in 0..=40 {
        let y = i as f64 / 40.0;
        for k in 0..24 {
            let a = k as f64 / 24.0 * std::f64::consts::TAU;
            pts.push(DVec3::new(r * a.cos(), y, r * a.sin()));
        }
    }
    // Hemispherical caps.
    for i in 1..8 {
        let polar = i as f64 / 8.0 * std::f64::consts::FRAC_PI_2;
        for k in 0..24 {
            let a = k as f64 / 24.0 * std::f64::consts::TAU;
            let ring = DVec3::new(
                r * polar.cos() * a.cos(),
                r * polar.sin(),
                r * polar.cos() * a.sin(),
            );
            pts.push(DVec3::new(ring.x, 1.0 + ring.y, ring.z));
            pts.push(DVec3::new(ring.x, -ring.y, ring.z));
        }
    }
    let verts: Vec<Vec3> = pts.iter().map(|p| p.as_vec3()).collect();
    let dominant = vec![0; verts.len()];
    (skel, verts, dominant)
}

#[test]
fn spheres_fit_capsule_radius_and_penetration() {
    let r = 0.12;
    let (skel, verts, dominant) = capsule_body(r);
    let rest = forward_kinematics(&skel, &Pose::identity(2));
    let body = fit_body_spheres(&skel, &rest, &verts, &dominant).unwrap();
    assert_eq!(body.spheres.len(), 3);
    for s in &body.spheres {
        assert!(
            (s.radius - r).abs() < 0.05 * r,
            "radius {} vs {r}",
            s.radius
        );
        assert!(s.local_center.x.abs() < 1e-9 && s.local_center.z.abs() < 1e-9);
    }
    let max_r = body.spheres.iter().map(|s| s.radius).fold(0.0, f64::max);

    // Pose the body: rotate the root 90° about Z and move it; spheres follow the bone.
    let mut pose = Pose::identity(2);
    pose.rotations[0] = DQuat::from_rotation_z(std::f64::consts::FRAC_PI_2);
    pose.root_translation = DVec3::new(2.0, 0.0, 0.0);
    let world = body.world(&forward_kinematics(&skel, &pose));
    let middle = world[1].center;
    assert!(
        (middle - DVec3::new(1.5, 0.0, 0.0)).length() < 1e-9,
        "{middle:?}"
    );

    let a = body.world(&rest);
    let shifted = |dx: f64| -> Vec<Sphere> {
        a.iter()
            .map(|s| Sphere {
                center: s.center + DVec3::new(dx, 0.0, 0.0),
                radius: s.radius,
            })
            .collect()
    };
    assert_eq!(penetration_depth(&a, &shifted(2.0 * max_r + 1e-3)), 0.0);
    let overlap = penetration_depth(&a, &shifted(r));
    // Three facing pairs overlap by r each; no diagonal pair does at this spacing.
    assert!(overlap > 0.0);
    let facing: f64 = a.iter().map(|s| 2.0 * s.radius - r).sum();
    assert!(overlap >= facing - 1e-12);
}

#[test]
fn spheres_reject_bad_input_and_skip_adjacent_bones() {
    let (skel, verts, mut dominant) = capsule_body(0.1);
    let rest = forward_kinematics(&skel, &Pose::identity(2));
    dominant[5] = 7;
    assert!(fit_body_spheres(&skel, &rest, &verts, &dominant).is_err());
    assert!(fit_body_spheres(&skel, &rest[..1], &verts, &vec![0; verts.len()]).is_err());
    // One bone: all its spheres are adjacent to each other, so no self-penetration.
    let body = fit_body_spheres(&skel, &rest, &verts, &vec![0; verts.len()]).unwrap();
    assert_eq!(body.self_penetration(&rest), 0.0);
}

#[test]
fn self_penetration_of_folded_chain() {
    // A three-bone zig-zag: folding the last bone back onto the first makes them overlap.
    let joint = |name: &str, parent, offset| Joint {
        name: name.into(),
        parent,
        offset,
        end_site: None,
    };
    let skel = Skeleton::new(vec![
        joint("a", None, DVec3::ZERO),
        joint("b", Some(0), DVec3::X),
        joint("c", Some(1), DVec3::X),
        joint("d", Some(2), DVec3::X),
    ])
    .unwrap();
    let rest = forward_kinematics(&skel, &Pose::identity(4));
    let mut verts = Vec::new();
    let mut dom = Vec::new();
    for bone in 0..3 {
        for i in 0..=20 {
            for k in 0..12 {
                let a = k as f64 / 12.0 * std::f64::consts::TAU;
                let x = bone as f64 + i as f64 / 20.0;
                verts.push(Vec3::new(
                    x as f32,
                    (0.1 * a.cos()) as f32,
                    (0.1 * a.sin()) as f32,
                ));
                dom.push(bone);
            }
        }
    }
    let body = fit_body_spheres(&skel, &rest, &verts, &dom).unwrap();
    assert_eq!(body.self_penetration(&rest), 0.0);
    // Fold b and c by 180° about Z-ish (slightly off so bones are 0.15 apart): bone c–d lies
    // back over bone a–b.
    let mut pose = Pose::identity(4);
    pose.rotations[1] = DQuat::from_rotation_z(std::f64::consts::PI - 0.15);
    pose.rotations[2] = DQuat::from_rotation_z(std::f64::consts::PI - 0.15);
    let folded = body.self_penetration(&forward_kinematics(&skel, &pose));
    assert!(folded > 0.0, "{folded}");
}
