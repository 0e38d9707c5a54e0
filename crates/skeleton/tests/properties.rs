//! Property tests: quaternion helpers, joint limits, forward kinematics, rigid transforms.

#[path = "support/cmu.rs"]
mod cmu;

use glam::{DQuat, DVec3};
use proptest::prelude::*;
use skeleton::limits::{JointLimit, JointLimits};
use skeleton::{ForwardKinematics, Joint, Pose, RigidTransform, Skeleton, quat};
use std::f64::consts::PI;

fn unit_quat() -> impl Strategy<Value = DQuat> {
    prop::array::uniform4(-1.0..1.0f64)
        .prop_filter("non-degenerate", |a| {
            a.iter().map(|x| x * x).sum::<f64>() > 1e-2
        })
        .prop_map(|a| DQuat::from_array(a).normalize())
}

fn unit_vec() -> impl Strategy<Value = DVec3> {
    prop::array::uniform3(-1.0..1.0f64)
        .prop_filter("non-degenerate", |a| DVec3::from(*a).length() > 0.1)
        .prop_map(|a| DVec3::from(a).normalize())
}

fn vec3(scale: f64) -> impl Strategy<Value = DVec3> {
    prop::array::uniform3(-scale..scale).prop_map(DVec3::from)
}

fn rigid() -> impl Strategy<Value = RigidTransform> {
    (unit_quat(), vec3(5.0)).prop_map(|(r, t)| RigidTransform::new(r, t))
}

/// Same rotation (q or −q) within `tol` radians.
fn same_rotation(a: DQuat, b: DQuat, tol: f64) -> bool {
    quat::geodesic_angle(a, b) <= tol
}

fn ordered(a: f64, b: f64) -> (f64, f64) {
    if a <= b { (a, b) } else { (b, a) }
}

fn limit() -> impl Strategy<Value = JointLimit> {
    let axial = (unit_vec(), -PI..PI, -PI..PI).prop_map(|(axis, a, b)| {
        let (min, max) = ordered(a, b);
        JointLimit::axial(axis, min, max).unwrap()
    });
    let conic = (unit_vec(), 0.0..PI, prop::option::of((-PI..PI, -PI..PI))).prop_map(
        |(axis, half, twist)| {
            JointLimit::conic(axis, half, twist.map(|(a, b)| ordered(a, b))).unwrap()
        },
    );
    let spherical = (vec3(1.7), vec3(1.7))
        .prop_map(|(a, b)| JointLimit::spherical(a.min(b), a.max(b)).unwrap());
    prop_oneof![axial, conic, spherical]
}

/// A random tree: joint i's parent is any earlier joint.
fn skeleton_strategy() -> impl Strategy<Value = Skeleton> {
    (2usize..12).prop_flat_map(|n| {
        (
            prop::collection::vec(any::<prop::sample::Index>(), n),
            prop::collection::vec(vec3(1.0), n),
        )
            .prop_map(move |(parents, offsets)| {
                let joints = (0..n)
                    .map(|i| Joint {
                        name: format!("j{i}"),
                        parent: (i > 0).then(|| parents[i].index(i)),
                        offset: offsets[i],
                        end_site: None,
                    })
                    .collect();
                Skeleton::new(joints).unwrap()
            })
    })
}

fn skeleton_and_pose() -> impl Strategy<Value = (Skeleton, Pose)> {
    skeleton_strategy().prop_flat_map(|s| {
        let n = s.len();
        (Just(s), prop::collection::vec(unit_quat(), n), vec3(3.0)).prop_map(
            |(s, rotations, root)| {
                let pose = Pose {
                    root_translation: root,
                    rotations,
                    local_translations: None,
                };
                (s, pose)
            },
        )
    })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn exp_log_round_trip(q in unit_quat()) {
        let back = quat::exp(quat::log(q));
        let c = quat::canonical(q);
        prop_assert!((back - c).length() < 1e-12, "{back:?} vs {c:?}");
    }

    #[test]
    fn log_exp_round_trip(v in vec3(1.8)) {
        prop_assert!((quat::log(quat::exp(v)) - v).length() < 1e-10);
    }

    #[test]
    fn geodesic_is_a_metric(a in unit_quat(), b in unit_quat(), c in unit_quat()) {
        let d = quat::geodesic_angle;
        prop_assert!(d(a, b) >= 0.0 && d(a, b) <= PI + 1e-12);
        prop_assert!((d(a, b) - d(b, a)).abs() < 1e-12);
        prop_assert!(d(a, c) <= d(a, b) + d(b, c) + 1e-12);
        prop_assert!(d(a, -a) < 1e-12);
        prop_assert!((d(a, b) - d(-a, b)).abs() < 1e-12);
        // Left invariance.
        prop_assert!((d(c * a, c * b) - d(a, b)).abs() < 1e-9);
        // Angle of a⁻¹b equals |log(a⁻¹b)|.
        prop_assert!((d(a, b) - quat::log(a.conjugate() * b).length()).abs() < 1e-9);
    }

    #[test]
    fn swing_twist_recomposes(q in unit_quat(), axis in unit_vec()) {
        let (swing, twist) = quat::swing_twist(q, axis);
        prop_assert!(same_rotation(swing * twist, q, 1e-9));
        prop_assert!(twist.xyz().cross(axis).length() < 1e-9, "twist about axis");
        prop_assert!(swing.xyz().dot(axis).abs() < 1e-9, "swing perpendicular to axis");
        let angle = quat::twist_angle(q, axis);
        prop_assert!(same_rotation(quat::from_axis_angle(axis, angle), twist, 1e-9));
    }

    #[test]
    fn normalize_or_identity_is_unit(a in prop::array::uniform4(-1e3..1e3f64)) {
        let q = quat::normalize_or_identity(DQuat::from_array(a));
        prop_assert!((q.length() - 1.0).abs() < 1e-12);
    }

    #[test]
    fn projection_is_feasible_and_idempotent(lim in limit(), q in unit_quat()) {
        let p = lim.project(q);
        prop_assert!((p.length() - 1.0).abs() < 1e-12);
        prop_assert!(lim.is_satisfied(p, 1e-9), "violation {}", lim.violation(p));
        prop_assert!(same_rotation(lim.project(p), p, 1e-9));
        prop_assert!((lim.violation(q) - quat::geodesic_angle(q, p)).abs() < 1e-12);
    }

    #[test]
    fn hinge_projection_is_the_closest_feasible_rotation(
        axis in unit_vec(),
        range in (-PI..PI, -PI..PI),
        q in unit_quat(),
    ) {
        let (min, max) = ordered(range.0, range.1);
        let hinge = JointLimit::axial(axis, min, max).unwrap();
        let best = quat::geodesic_angle(q, hinge.project(q));
        let brute = (0..=2000)
            .map(|i| min + (max - min) * i as f64 / 2000.0)
            .map(|t| quat::geodesic_angle(q, quat::from_axis_angle(axis, t)))
            .fold(f64::INFINITY, f64::min);
        prop_assert!(best <= brute + 1e-9, "projection {best} vs grid {brute}");
    }

    #[test]
    fn feasible_rotations_are_unchanged(
        axis in unit_vec(),
        perp in unit_vec(),
        s in 0.0..1.0f64,
        t in 0.0..1.0f64,
        range in (-PI..PI, -PI..PI),
        half in 0.0..PI,
        box_ in (vec3(1.7), vec3(1.7)),
    ) {
        let (min, max) = ordered(range.0, range.1);
        let twist_angle = min + t * (max - min);
        let hinge = JointLimit::axial(axis, min, max).unwrap();
        let q = quat::from_axis_angle(axis, twist_angle);
        prop_assert!(same_rotation(hinge.project(q), q, 1e-12));

        let side = perp.cross(axis);
        prop_assume!(side.length() > 1e-3);
        let cone = JointLimit::conic(axis, half, Some((min, max))).unwrap();
        let q = quat::from_axis_angle(side.normalize(), s * half) * quat::from_axis_angle(axis, twist_angle);
        prop_assert!(same_rotation(cone.project(q), q, 1e-12));

        let (lo, hi) = (box_.0.min(box_.1), box_.0.max(box_.1));
        let sph = JointLimit::spherical(lo, hi).unwrap();
        let q = quat::exp(lo.lerp(hi, s));
        prop_assert!(same_rotation(sph.project(q), q, 1e-12));
    }

    #[test]
    fn human_limits_project_poses(rotations in prop::collection::vec(unit_quat(), 31)) {
        let skel = cmu::cmu_skeleton();
        let limits = JointLimits::human_default(&skel);
        let mut pose = Pose { root_translation: DVec3::ZERO, rotations, local_translations: None };
        let root = pose.rotations[0];
        limits.project_pose(&mut pose);
        prop_assert!(limits.is_pose_satisfied(&pose, 1e-9));
        prop_assert!(limits.pose_violation(&pose) < 1e-8);
        prop_assert_eq!(pose.rotations[0], root);
        let once = pose.clone();
        limits.project_pose(&mut pose);
        for (a, b) in once.rotations.iter().zip(&pose.rotations) {
            prop_assert!(same_rotation(*a, *b, 1e-9));
        }
    }

    #[test]
    fn fk_of_identity_is_cumulative_offsets((skel, pose) in skeleton_and_pose()) {
        let rest = Pose { root_translation: pose.root_translation, ..Pose::identity(skel.len()) };
        let p = skeleton::joint_positions(&skel, &rest);
        for (j, joint) in skel.joints().iter().enumerate() {
            let want: DVec3 = skel.chain_to_root(j).iter().map(|&k| skel.joints()[k].offset).sum::<DVec3>()
                + pose.root_translation;
            prop_assert!((p[j] - want).length() < 1e-12, "joint {} ({})", j, joint.name);
        }
    }

    #[test]
    fn fk_preserves_bone_lengths((skel, pose) in skeleton_and_pose()) {
        let p = skeleton::joint_positions(&skel, &pose);
        for (j, joint) in skel.joints().iter().enumerate().skip(1) {
            let parent = joint.parent.unwrap();
            let len = (p[j] - p[parent]).length();
            prop_assert!((len - joint.offset.length()).abs() < 1e-9);
        }
    }

    #[test]
    fn fk_world_from_root_composes((skel, pose) in skeleton_and_pose(), t in rigid()) {
        let mut fk = ForwardKinematics::default();
        fk.compute(&skel, &pose, RigidTransform::IDENTITY);
        let local = fk.world_from_joint.clone();
        fk.compute(&skel, &pose, t);
        for (a, b) in local.iter().zip(&fk.world_from_joint) {
            let want = t * *a;
            prop_assert!((want.translation - b.translation).length() < 1e-9);
            prop_assert!(same_rotation(want.rotation, b.rotation, 1e-9));
            prop_assert!((t.transform_point(a.translation) - b.translation).length() < 1e-9);
        }
    }

    #[test]
    fn rigid_transform_laws(a in rigid(), b in rigid(), c in rigid(), p in vec3(10.0)) {
        let close = |x: RigidTransform, y: RigidTransform| {
            (x.translation - y.translation).length() < 1e-9 && same_rotation(x.rotation, y.rotation, 1e-9)
        };
        prop_assert!(close((a * b) * c, a * (b * c)));
        prop_assert!(close(a * a.inverse(), RigidTransform::IDENTITY));
        prop_assert!(close(a.inverse() * a, RigidTransform::IDENTITY));
        prop_assert!(close((a * b).inverse(), b.inverse() * a.inverse()));
        prop_assert!(((a * b).transform_point(p) - a.transform_point(b.transform_point(p))).length() < 1e-9);
        prop_assert!((a.inverse().transform_point(a.transform_point(p)) - p).length() < 1e-9);
        let m = a.to_mat4();
        prop_assert!((m.transform_point3(p) - a.transform_point(p)).length() < 1e-9);
    }
}
