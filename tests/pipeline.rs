//! End to end through the library: CMU capture → canonical skeleton → retargeted onto the
//! MakeHuman body → skinned → exported as glTF and read back.

use choreo::skeleton::{self, Motion, forward_kinematics};
use skeleton::bvh::{BvhOptions, read_bvh};
use skeleton::gltf_export::{AnimatedCharacter, write_glb};
use skeleton::mesh::{SkinnedMesh, load_gltf};
use skeleton::skinning::skin;

fn body() -> SkinnedMesh {
    load_gltf(&skeleton::data::workspace_root().join("assets/body/makehuman_cmu_mb.glb")).unwrap()
}

fn walk_on_body(body: &SkinnedMesh) -> Motion {
    let path = skeleton::data::test_assets_dir().join("mocap/cmu/09_01.bvh");
    let imported = read_bvh(&path, &BvhOptions::default()).unwrap();
    let canonical = skeleton::convention::to_canonical(&imported.motion).unwrap();
    skeleton::retarget::retarget(&canonical, &body.skeleton).unwrap()
}

/// Lowest skinned vertex height of each frame.
fn lowest_vertex_heights(body: &SkinnedMesh, motion: &Motion) -> Vec<f32> {
    motion
        .poses
        .iter()
        .map(|pose| {
            let world_from_joint = forward_kinematics(&motion.skeleton, pose);
            skin(body, &world_from_joint)
                .iter()
                .map(|p| p.y)
                .fold(f32::INFINITY, f32::min)
        })
        .collect()
}

#[test]
fn a_retargeted_walk_keeps_the_skinned_feet_on_the_ground() {
    let body = body();
    let walk = walk_on_body(&body);
    // Skip the added T-pose at frame 0: the run itself must touch the floor, not float or sink.
    let lows = lowest_vertex_heights(&body, &walk);
    let running = &lows[1..];
    let min = running.iter().copied().fold(f32::INFINITY, f32::min);
    let max = running.iter().copied().fold(f32::NEG_INFINITY, f32::max);
    eprintln!("lowest skinned point per frame: min {min:.4} m, max {max:.4} m");
    assert!(
        min.abs() < 0.06,
        "lowest skinned point over the run is {min} m, expected ≈ 0"
    );
    assert!(
        max < 0.25,
        "some frame has no foot near the floor: lowest point {max} m"
    );
}

#[test]
fn an_exported_scene_reads_back_with_the_motion_and_body() {
    let body = body();
    let mut walk = walk_on_body(&body);
    walk.poses.truncate(20);
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("walk.glb");
    let character = AnimatedCharacter {
        mesh: body.clone(),
        motion: walk.clone(),
        world_from_root: skeleton::RigidTransform::IDENTITY,
    };
    write_glb(&path, std::slice::from_ref(&character)).unwrap();
    let back = load_gltf(&path).unwrap();
    assert_eq!(back.positions.len(), body.positions.len());
    assert_eq!(back.skeleton.len(), body.skeleton.len());
    let (document, buffers, _) = gltf::import(&path).unwrap();
    let animation = document.animations().next().expect("one animation");
    let rotation_channels = animation
        .channels()
        .filter(|c| c.target().property() == gltf::animation::Property::Rotation)
        .count();
    assert_eq!(rotation_channels, body.skeleton.len());
    // The last key of every rotation channel is the motion's last frame.
    let last = walk.poses.last().unwrap();
    for channel in animation.channels() {
        if channel.target().property() != gltf::animation::Property::Rotation {
            continue;
        }
        let name = channel.target().node().name().unwrap().to_owned();
        let joint = body.skeleton.find(&name).unwrap();
        let reader = channel.reader(|b| Some(&buffers[b.index()]));
        let Some(gltf::animation::util::ReadOutputs::Rotations(rotations)) = reader.read_outputs()
        else {
            panic!("rotation outputs");
        };
        let q = rotations.into_f32().last().unwrap();
        let expected = last.rotations[joint].as_quat();
        let dot =
            (q[0] * expected.x + q[1] * expected.y + q[2] * expected.z + q[3] * expected.w).abs();
        assert!(dot > 1.0 - 1e-5, "{name}: exported {q:?} vs {expected:?}");
    }
}

/// The joint with the largest skinning weight of each vertex.
#[test]
fn body_spheres_fitted_on_the_real_body_have_human_radii_and_detect_contact() {
    use skeleton::spheres::{fit_body_spheres, penetration_depth};
    let body = body();
    let rest = forward_kinematics(&body.skeleton, &body.rest_pose);
    let spheres = fit_body_spheres(
        &body.skeleton,
        &rest,
        &body.positions,
        &body.dominant_joints(),
    )
    .unwrap();
    let radius_of = |name: &str| {
        let j = body.skeleton.find(name).unwrap();
        spheres
            .spheres
            .iter()
            .filter(|s| s.joint == j)
            .map(|s| s.radius)
            .fold(0.0, f64::max)
    };
    // Thigh thicker than forearm, both within human ranges (metres).
    let (thigh, forearm) = (radius_of("LeftUpLeg"), radius_of("LeftForeArm"));
    assert!((0.04..0.12).contains(&thigh), "thigh radius {thigh}");
    assert!((0.015..0.06).contains(&forearm), "forearm radius {forearm}");
    assert!(thigh > forearm);
    // Two bodies side by side 2 m apart do not touch; 0.2 m apart they interpenetrate.
    let placed = |x: f64| {
        let shift = skeleton::RigidTransform::from_translation(glam::DVec3::new(x, 0.0, 0.0));
        let world: Vec<_> = rest.iter().map(|t| shift * *t).collect();
        spheres.world(&world)
    };
    let a = placed(0.0);
    assert_eq!(penetration_depth(&a, &placed(2.0)), 0.0);
    assert!(penetration_depth(&a, &placed(0.2)) > 0.1);
}
