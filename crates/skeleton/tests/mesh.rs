//! glTF import of the body, linear blend skinning, glTF export (Khronos-validated) and the
//! malformed-file corpus.

use glam::{DMat4, DQuat, DVec3, Vec3};
use skeleton::data::workspace_root;
use skeleton::gltf_export::{AnimatedCharacter, write_glb};
use skeleton::mesh::{GltfError, SkinnedMesh, load_gltf, load_gltf_slice};
use skeleton::skinning::{skin, skin_into_serial, skin_pose};
use skeleton::{Joint, Motion, Pose, RigidTransform, Skeleton, forward_kinematics};
use std::path::{Path, PathBuf};

fn body_path() -> PathBuf {
    workspace_root().join("assets/body/makehuman_cmu_mb.glb")
}

fn body() -> SkinnedMesh {
    load_gltf(&body_path()).unwrap()
}

#[test]
fn body_loads_with_counts_and_joint_names() {
    let mesh = body();
    assert_eq!(mesh.positions.len(), 13_380);
    assert_eq!(mesh.normals.len(), 13_380);
    assert_eq!(mesh.triangle_count(), 26_756);
    assert_eq!(mesh.skeleton.len(), 31);
    assert_eq!(mesh.skeleton.joint(0).unwrap().name, "Hips");
    for name in [
        "LeftArm",
        "RightArm",
        "LeftHandFinger1",
        "RightToeBase",
        "Head",
    ] {
        assert!(mesh.skeleton.find(name).is_some(), "{name}");
    }
    let left_arm = mesh.skeleton.find("LeftArm").unwrap();
    let shoulder = mesh.skeleton.find("LeftShoulder").unwrap();
    assert_eq!(mesh.skeleton.parent(left_arm), Some(shoulder));
    // Weights are normalised and every influence names a real joint.
    for (w, j) in mesh.weights.iter().zip(&mesh.joints) {
        assert!((w.iter().sum::<f32>() - 1.0).abs() < 1e-5);
        assert!(j.iter().all(|&j| (j as usize) < 31));
    }
    // Inverse bind of a joint maps its rest world position to the origin.
    let world = forward_kinematics(&mesh.skeleton, &mesh.rest_pose);
    for (t, ibm) in world.iter().zip(&mesh.inverse_bind) {
        assert!(ibm.transform_point3(t.translation).length() < 1e-6);
    }
}

#[test]
fn rest_pose_reproduces_bind_positions() {
    let mesh = body();
    let skinned = skin_pose(&mesh, &mesh.rest_pose);
    let worst = skinned
        .iter()
        .zip(&mesh.positions)
        .map(|(a, b)| (*a - *b).length())
        .fold(0.0f32, f32::max);
    assert!(worst < 1e-5, "worst rest-pose error {worst}");
}

#[test]
fn parallel_and_serial_skinning_agree() {
    let mesh = body();
    let mut pose = mesh.rest_pose.clone();
    pose.rotations[mesh.skeleton.find("LeftForeArm").unwrap()] = DQuat::from_rotation_x(0.7);
    pose.root_translation = DVec3::new(0.3, 0.0, -1.0);
    let world = forward_kinematics(&mesh.skeleton, &pose);
    let parallel = skin(&mesh, &world);
    let mut serial = vec![Vec3::ZERO; mesh.positions.len()];
    skin_into_serial(&mesh, &world, &mut serial);
    assert_eq!(parallel, serial);
    // Only vertices weighted to the forearm chain move relative to the root translation.
    let forearm = mesh.skeleton.find("LeftForeArm").unwrap();
    let shift = Vec3::new(0.3, 0.0, -1.0);
    let mut moved = 0;
    for (v, (p, rest)) in parallel.iter().zip(&mesh.positions).enumerate() {
        let d = (*p - *rest - shift).length();
        let on_forearm = mesh.joints[v]
            .iter()
            .zip(mesh.weights[v])
            .any(|(&j, w)| w > 0.0 && mesh.skeleton.chain_to_root(j as usize).contains(&forearm));
        if on_forearm {
            moved += usize::from(d > 1e-4);
        } else {
            assert!(d < 1e-5, "vertex {v} moved by {d}");
        }
    }
    assert!(moved > 100, "{moved}");
}

/// Root at the origin, child at (1, 0, 0); vertices on the root, on the child, and shared.
fn two_joint_mesh() -> SkinnedMesh {
    let skeleton = Skeleton::new(vec![
        Joint {
            name: "root".into(),
            parent: None,
            offset: DVec3::ZERO,
            end_site: None,
        },
        Joint {
            name: "child".into(),
            parent: Some(0),
            offset: DVec3::X,
            end_site: None,
        },
    ])
    .unwrap();
    SkinnedMesh {
        name: "two".into(),
        positions: vec![
            Vec3::new(0.5, 0.0, 0.0),
            Vec3::new(1.5, 0.0, 0.0),
            Vec3::new(1.0, 0.5, 0.0),
        ],
        normals: vec![Vec3::Z; 3],
        indices: vec![0, 1, 2],
        joints: vec![[0, 0, 0, 0], [1, 0, 0, 0], [0, 1, 0, 0]],
        weights: vec![
            [1.0, 0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0, 0.0],
            [0.5, 0.5, 0.0, 0.0],
        ],
        skeleton,
        rest_pose: Pose::identity(2),
        inverse_bind: vec![DMat4::IDENTITY, DMat4::from_translation(-DVec3::X)],
    }
}

#[test]
fn rotating_one_joint_moves_only_its_vertices() {
    let mesh = two_joint_mesh();
    let mut pose = Pose::identity(2);
    pose.rotations[1] = DQuat::from_rotation_z(std::f64::consts::FRAC_PI_2);
    let out = skin_pose(&mesh, &pose);
    let expect = [
        Vec3::new(0.5, 0.0, 0.0),
        Vec3::new(1.0, 0.5, 0.0),
        Vec3::new(0.75, 0.25, 0.0),
    ];
    for (a, b) in out.iter().zip(expect) {
        assert!((*a - b).length() < 1e-6, "{a} vs {b}");
    }
    // Rotating the root moves everything rigidly.
    let mut pose = Pose::identity(2);
    pose.rotations[0] = DQuat::from_rotation_y(std::f64::consts::PI);
    let out = skin_pose(&mesh, &pose);
    for (a, b) in out.iter().zip(&mesh.positions) {
        assert!((*a - Vec3::new(-b.x, b.y, -b.z)).length() < 1e-6);
    }
}

/// Arms swinging about Z and hips moving forward: a procedural motion on the body skeleton.
fn arm_swing(mesh: &SkinnedMesh, frames: usize, phase: f64) -> Motion {
    let left = mesh.skeleton.find("LeftArm").unwrap();
    let right = mesh.skeleton.find("RightArm").unwrap();
    let poses = (0..frames)
        .map(|f| {
            let a = (f as f64 / frames as f64 * std::f64::consts::TAU + phase).sin() * 0.8;
            let mut pose = mesh.rest_pose.clone();
            pose.rotations[left] = mesh.rest_pose.rotations[left] * DQuat::from_rotation_z(a);
            pose.rotations[right] = mesh.rest_pose.rotations[right] * DQuat::from_rotation_z(-a);
            pose.root_translation = DVec3::new(0.0, 0.0, 0.02 * f as f64);
            pose
        })
        .collect();
    Motion {
        skeleton: mesh.skeleton.clone(),
        poses,
        frame_time: 1.0 / 30.0,
    }
}

fn two_characters() -> Vec<AnimatedCharacter> {
    let mesh = body();
    vec![
        AnimatedCharacter {
            motion: arm_swing(&mesh, 24, 0.0),
            mesh: mesh.clone(),
            world_from_root: RigidTransform::from_translation(DVec3::new(-0.8, 0.0, 0.0)),
        },
        AnimatedCharacter {
            motion: arm_swing(&mesh, 24, 1.3),
            mesh,
            world_from_root: RigidTransform::new(
                DQuat::from_rotation_y(std::f64::consts::PI),
                DVec3::new(0.8, 0.0, 0.0),
            ),
        },
    ]
}

fn validator_script() -> Option<PathBuf> {
    let dir = workspace_root().join("tools/gltf-validate");
    let required = std::env::var("CHOREO_REQUIRE_VALIDATOR").is_ok_and(|v| v == "1");
    if dir.join("node_modules/gltf-validator").is_dir() {
        return Some(dir.join("validate.js"));
    }
    assert!(
        !required,
        "CHOREO_REQUIRE_VALIDATOR=1 but {} has no node_modules/gltf-validator: run `cd tools/gltf-validate && npm install`",
        dir.display()
    );
    eprintln!("skipping glTF-Validator: run `cd tools/gltf-validate && npm install` to enable");
    None
}

/// Runs the Khronos validator; returns (errors, warnings, report).
fn validate(script: &Path, file: &Path) -> (u64, u64, serde_json::Value) {
    let out = std::process::Command::new("node")
        .arg(script)
        .arg(file)
        .output()
        .expect("run node");
    let report: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap_or_else(|e| {
        panic!(
            "validator output not JSON ({e}): {}",
            String::from_utf8_lossy(&out.stderr)
        )
    });
    let issues = &report["issues"];
    (
        issues["numErrors"].as_u64().unwrap(),
        issues["numWarnings"].as_u64().unwrap(),
        report,
    )
}

#[test]
fn exported_scene_passes_khronos_validator() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("two.glb");
    write_glb(&path, &two_characters()).unwrap();
    assert!(!dir.path().join("two.glb.tmp").exists());
    let Some(script) = validator_script() else {
        return;
    };
    let (errors, warnings, report) = validate(&script, &path);
    assert_eq!(errors, 0, "{report:#}");
    eprintln!("validator: {errors} errors, {warnings} warnings");
    assert_eq!(report["info"]["animationCount"], 1);
    assert_eq!(report["info"]["hasSkins"], true);
}

#[test]
fn exported_scene_reimports_with_rest_positions() {
    let characters = two_characters();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("two.glb");
    write_glb(&path, &characters).unwrap();
    let back = load_gltf(&path).unwrap();
    let original = &characters[0].mesh;
    assert_eq!(back.positions, original.positions);
    assert_eq!(back.indices, original.indices);
    assert_eq!(back.joints, original.joints);
    assert_eq!(back.skeleton.len(), original.skeleton.len());
    for (a, b) in back
        .skeleton
        .joints()
        .iter()
        .zip(original.skeleton.joints())
    {
        assert_eq!(a.name, b.name);
        assert_eq!(a.parent, b.parent);
        assert!((a.offset - b.offset).length() < 1e-6);
    }
    for (a, b) in back.inverse_bind.iter().zip(&original.inverse_bind) {
        assert!(a.abs_diff_eq(*b, 1e-6));
    }
    for (a, b) in back
        .rest_pose
        .rotations
        .iter()
        .zip(&original.rest_pose.rotations)
    {
        assert!(a.angle_between(*b) < 1e-6);
    }
    // The re-imported rest pose skins to the same bind positions.
    let skinned = skin_pose(&back, &back.rest_pose);
    for (a, b) in skinned.iter().zip(&original.positions) {
        assert!((*a - *b).length() < 1e-5);
    }
}

#[test]
fn export_refuses_mismatched_motion() {
    let mut characters = two_characters();
    characters[1].motion.poses[3].rotations.pop();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bad.glb");
    let err = write_glb(&path, &characters).unwrap_err();
    assert!(
        err.to_string()
            .contains("character 1: frame 3 has 30 rotations"),
        "{err}"
    );
    assert!(!path.exists());
}

fn malformed(name: &str) -> GltfError {
    let path = workspace_root().join("tests/malformed/gltf").join(name);
    let err = load_gltf(&path).unwrap_err();
    assert!(
        err.to_string().contains(name),
        "message names the file: {err}"
    );
    err
}

#[test]
fn malformed_originals_are_valid() {
    for name in ["valid_triangle.gltf", "valid_triangle.glb"] {
        let mesh = load_gltf(&workspace_root().join("tests/malformed/gltf").join(name)).unwrap();
        assert_eq!(mesh.positions.len(), 3);
        assert_eq!(mesh.skeleton.len(), 2);
        assert_eq!(mesh.skeleton.joint(1).unwrap().offset, DVec3::Y);
    }
}

#[test]
fn malformed_containers() {
    let m = |n| malformed(n).to_string();
    assert!(m("truncated.glb").contains("truncated"));
    assert!(m("header_only.glb").contains("header truncated: 8 bytes"));
    assert!(m("empty.glb").contains("header truncated: 0 bytes"));
    assert!(m("bad_magic.glb").contains("magic \"glTX\""));
    assert!(m("bad_version.glb").contains("version 1, expected 2"));
    assert!(m("chunk_overrun.glb").contains("chunk at byte 12 claims"));
    assert!(matches!(
        malformed("json_garbage.gltf"),
        GltfError::Json { .. }
    ));
    assert!(matches!(malformed("not_utf8.gltf"), GltfError::Json { .. }));
}

#[test]
fn malformed_contents() {
    match malformed("index_out_of_range.gltf") {
        GltfError::IndexOutOfRange {
            role: "indices",
            value: 5,
            element: 2,
            limit: 3,
            ..
        } => {}
        e => panic!("{e}"),
    }
    match malformed("joint_out_of_range.gltf") {
        GltfError::IndexOutOfRange {
            role: "JOINTS_0",
            value: 7,
            element: 1,
            limit: 2,
            ..
        } => {}
        e => panic!("{e}"),
    }
    assert!(matches!(
        malformed("nan_position.gltf"),
        GltfError::NonFinite {
            role: "POSITION",
            element: 1,
            ..
        }
    ));
    assert!(matches!(
        malformed("weights_count_mismatch.gltf"),
        GltfError::CountMismatch {
            role: "WEIGHTS_0",
            count: 2,
            expected: 3,
            ..
        }
    ));
    assert!(
        malformed("buffer_too_short.gltf")
            .to_string()
            .contains("buffer")
    );
    assert!(
        malformed("view_past_buffer.gltf")
            .to_string()
            .contains("exceeds buffer 0")
    );
    assert!(
        malformed("accessor_past_view.gltf")
            .to_string()
            .contains("1000 elements")
    );
    assert!(matches!(
        malformed("missing_skin.gltf"),
        GltfError::NoSkin { .. }
    ));
    assert!(matches!(
        malformed("node_cycle.gltf"),
        GltfError::NodeCycle { .. }
    ));
    assert!(matches!(
        malformed("two_parents.gltf"),
        GltfError::NodeTwoParents {
            node: 2,
            first: 0,
            second: 1,
            ..
        }
    ));
    assert!(matches!(
        malformed("unresolved_scene.gltf"),
        GltfError::UnresolvedScene {
            scene: 3,
            scene_count: 1,
            ..
        }
    ));
    assert!(
        malformed("joint_scale.gltf")
            .to_string()
            .contains("only unit scale")
    );
    match malformed("dangling_accessor.gltf") {
        GltfError::Validation { path, .. } => assert!(path.contains("POSITION"), "{path}"),
        e => panic!("{e}"),
    }
}

#[test]
fn truncations_of_a_valid_glb_never_panic_and_all_fail() {
    let bytes =
        std::fs::read(workspace_root().join("tests/malformed/gltf/valid_triangle.glb")).unwrap();
    for len in 0..bytes.len() {
        let err = load_gltf_slice(&bytes[..len], "cut.glb").unwrap_err();
        assert!(err.to_string().starts_with("cut.glb: "), "{err}");
    }
    assert!(load_gltf_slice(&bytes, "whole.glb").is_ok());
}

/// Deterministic xorshift for byte mutations.
fn xorshift(state: &mut u64) -> u64 {
    *state ^= *state << 13;
    *state ^= *state >> 7;
    *state ^= *state << 17;
    *state
}

#[test]
fn mutated_files_load_consistently_or_fail_with_a_named_error() {
    let dir = workspace_root().join("tests/malformed/gltf");
    let mut state = 0x9E37_79B9_7F4A_7C15u64;
    for name in ["valid_triangle.glb", "valid_triangle.gltf"] {
        let original = std::fs::read(dir.join(name)).unwrap();
        let (mut ok, mut failed) = (0, 0);
        for _ in 0..3000 {
            let mut bytes = original.clone();
            for _ in 0..1 + xorshift(&mut state) % 4 {
                let at = (xorshift(&mut state) % bytes.len() as u64) as usize;
                bytes[at] = match xorshift(&mut state) % 3 {
                    0 => bytes[at] ^ (1 << (xorshift(&mut state) % 8)),
                    1 => b"0123456789-[]{},"[(xorshift(&mut state) % 16) as usize],
                    _ => xorshift(&mut state) as u8,
                };
            }
            match load_gltf_slice(&bytes, name) {
                Ok(mesh) => {
                    ok += 1;
                    let n = mesh.positions.len();
                    assert!(mesh.indices.iter().all(|&i| (i as usize) < n));
                    assert_eq!(mesh.joints.len(), n);
                    assert_eq!(mesh.weights.len(), n);
                    assert_eq!(mesh.inverse_bind.len(), mesh.skeleton.len());
                    assert!(
                        mesh.joints
                            .iter()
                            .flatten()
                            .all(|&j| (j as usize) < mesh.skeleton.len())
                    );
                    assert!(mesh.positions.iter().all(|p| p.is_finite()));
                }
                Err(e) => {
                    failed += 1;
                    assert!(e.to_string().starts_with(&format!("{name}: ")), "{e}");
                }
            }
        }
        assert!(ok > 0 && failed > 0, "{name}: {ok} loaded, {failed} failed");
    }
}

#[test]
fn exported_animation_reproduces_the_motion() {
    let characters = two_characters();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("two.glb");
    write_glb(&path, &characters).unwrap();
    let (doc, buffers, _) = gltf::import(&path).unwrap();
    let animation = doc.animations().next().unwrap();
    let joints = characters[0].mesh.skeleton.len();
    assert_eq!(animation.channels().count(), 2 * 2 * joints);
    // Character 1's joint nodes follow character 0's (root, 31 joints, mesh node).
    let second_first_joint = joints + 3;
    let left_arm = characters[1].mesh.skeleton.find("LeftArm").unwrap();
    let mut checked = 0;
    for channel in animation.channels() {
        let target = channel.target();
        if target.node().index() != second_first_joint + left_arm {
            continue;
        }
        let reader = channel.reader(|b| Some(&buffers[b.index()]));
        let times: Vec<f32> = reader.read_inputs().unwrap().collect();
        assert_eq!(times.len(), 24);
        assert!((times[5] - 5.0 / 30.0).abs() < 1e-6);
        if let Some(gltf::animation::util::ReadOutputs::Rotations(r)) = reader.read_outputs() {
            for (q, pose) in r.into_f32().zip(&characters[1].motion.poses) {
                let q = DQuat::from_array(q.map(f64::from));
                let p = pose.rotations[left_arm];
                let d = (q - p).length().min((q + p).length());
                assert!(d < 1e-6, "{q} vs {p}");
                checked += 1;
            }
        }
    }
    assert_eq!(checked, 24);
}
