//! Khronos/assimp conformance files: the validator's rejects give specific errors, the valid
//! ones load (verdicts in the shared assets README).

use skeleton::data::test_assets_dir;
use skeleton::mesh::{GltfError, load_gltf, load_gltf_meshes};
use std::path::PathBuf;

fn conformance(rel: &str) -> PathBuf {
    test_assets_dir().join("gltf_conformance").join(rel)
}

#[test]
fn index_out_of_range_is_reported_with_accessor_and_element() {
    for rel in [
        "IndexOutOfRange/IndexOutOfRange.gltf",
        "IndexOutOfRange/AllIndicesOutOfRange.gltf",
    ] {
        let path = conformance(rel);
        for err in [
            load_gltf(&path).unwrap_err(),
            load_gltf_meshes(&path).unwrap_err(),
        ] {
            let msg = err.to_string();
            match err {
                GltfError::IndexOutOfRange {
                    accessor,
                    role,
                    value,
                    limit,
                    limit_name,
                    ..
                } => {
                    assert_eq!(accessor, 0, "{msg}");
                    assert_eq!(role, "indices");
                    assert_eq!(limit_name, "vertex count");
                    assert_eq!(limit, 24);
                    assert!(value >= 24, "{msg}");
                }
                other => panic!("{rel}: expected IndexOutOfRange, got {other}"),
            }
            assert!(msg.contains(rel.rsplit('/').next().unwrap()), "{msg}");
        }
    }
}

#[test]
fn recursive_nodes_are_a_cycle() {
    let path = conformance("RecursiveNodes/RecursiveNodes.gltf");
    let err = load_gltf(&path).unwrap_err();
    assert!(matches!(err, GltfError::NodeCycle { node: 0, .. }), "{err}");
    assert!(
        err.to_string().contains("node 0 is its own ancestor"),
        "{err}"
    );
    assert!(matches!(
        load_gltf_meshes(&path).unwrap_err(),
        GltfError::NodeCycle { .. }
    ));
}

#[test]
fn missing_scene_is_unresolved() {
    let path = conformance("TestNoRootNode/NoScene.gltf");
    let err = load_gltf_meshes(&path).unwrap_err();
    assert!(
        matches!(
            err,
            GltfError::UnresolvedScene {
                scene: 0,
                scene_count: 0,
                ..
            }
        ),
        "{err}"
    );
    assert!(err.to_string().contains("scene 0 does not exist"), "{err}");
}

#[test]
fn scene_without_nodes_loads_empty() {
    let path = conformance("TestNoRootNode/SceneWithoutNodes.gltf");
    assert_eq!(load_gltf_meshes(&path).unwrap(), vec![]);
    // Valid, but there is nothing to skin.
    assert!(matches!(
        load_gltf(&path).unwrap_err(),
        GltfError::NoSkin { .. }
    ));
}

#[test]
fn simple_morph_loads_its_base_triangle() {
    let meshes = load_gltf_meshes(&conformance("SimpleMorph/glTF/SimpleMorph.gltf")).unwrap();
    assert_eq!(meshes.len(), 1);
    assert_eq!(meshes[0].positions.len(), 3);
    assert_eq!(meshes[0].triangle_count(), 1);
    assert_eq!(meshes[0].positions[1], glam::Vec3::new(1.0, 0.0, 0.0));
}

#[test]
fn simple_skin_loads_with_two_joints() {
    let mesh = load_gltf(&conformance("simple_skin/simple_skin.gltf")).unwrap();
    assert_eq!(mesh.positions.len(), 10);
    assert_eq!(mesh.triangle_count(), 8);
    assert_eq!(mesh.skeleton.len(), 2);
    assert_eq!(mesh.skeleton.joint(1).unwrap().parent, Some(0));
    assert_eq!(
        mesh.skeleton.joint(0).unwrap().offset,
        glam::DVec3::new(0.0, 1.0, 0.0)
    );
    // No NORMAL in the file: computed normals are unit length.
    assert!(mesh.normals.iter().all(|n| (n.length() - 1.0).abs() < 1e-5));
    // Both inverse binds translate by (-0.5, -1, 0) while the root sits at (0, 1, 0), so the
    // file's rest pose shows the mesh shifted by -0.5 in x (as Khronos' viewer does).
    let skinned = skeleton::skinning::skin_pose(&mesh, &mesh.rest_pose);
    for (a, b) in skinned.iter().zip(&mesh.positions) {
        assert!(
            (*a - (*b + glam::Vec3::new(-0.5, 0.0, 0.0))).length() < 1e-6,
            "{a} vs {b}"
        );
    }
}

#[test]
fn quad_skin_glb_loads_ten_roots_under_a_synthetic_root() {
    let mesh = load_gltf(&conformance("simple_skin/quad_skin.glb")).unwrap();
    assert_eq!(mesh.positions.len(), 4);
    assert_eq!(mesh.triangle_count(), 2);
    // Ten sibling bones under "Armature" plus the synthetic root.
    assert_eq!(mesh.skeleton.len(), 11);
    assert!(mesh.skeleton.find("Bone.009").is_some());
    assert_eq!(mesh.skeleton.children(0).count(), 10);
    assert!(mesh.joints.iter().flatten().all(|&j| (j as usize) < 11));
}
