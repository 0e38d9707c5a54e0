//! Binary glTF export of several skinned characters sharing one animation.

mod builder;

use crate::mesh::{GltfError, SkinnedMesh};
use crate::{Motion, RigidTransform};
use builder::{ARRAY_BUFFER, Builder};
use serde_json::{Value, json};
use std::path::Path;

/// One character of an exported scene: its mesh, a motion on `mesh.skeleton`, and where its
/// skeleton space sits in the world.
#[derive(Clone, Debug)]
pub struct AnimatedCharacter {
    pub mesh: SkinnedMesh,
    pub motion: Motion,
    pub world_from_root: RigidTransform,
}

fn check(file: &str, c: usize, ch: &AnimatedCharacter) -> Result<(), GltfError> {
    let err = |message: String| GltfError::Export {
        file: file.to_string(),
        message: format!("character {c}: {message}"),
    };
    let n = ch.mesh.skeleton.len();
    if ch.motion.skeleton.len() != n {
        return Err(err(format!(
            "motion has {} joints, mesh skeleton {n}",
            ch.motion.skeleton.len()
        )));
    }
    if ch.motion.poses.is_empty() {
        return Err(err("motion has no frames".into()));
    }
    if !(ch.motion.frame_time > 0.0 && ch.motion.frame_time.is_finite()) {
        return Err(err(format!(
            "frame time {} is not positive",
            ch.motion.frame_time
        )));
    }
    if let Some(f) = ch.motion.poses.iter().position(|p| p.rotations.len() != n) {
        return Err(err(format!(
            "frame {f} has {} rotations, expected {n}",
            ch.motion.poses[f].rotations.len()
        )));
    }
    let finite_pose = |p: &crate::Pose| {
        p.root_translation.is_finite()
            && p.rotations
                .iter()
                .all(|q| q.is_finite() && q.length() > 1e-9)
            && p.local_translations.iter().flatten().all(|t| t.is_finite())
    };
    if let Some(f) = ch.motion.poses.iter().position(|p| !finite_pose(p)) {
        return Err(err(format!(
            "frame {f} has a non-finite or zero rotation or translation"
        )));
    }
    if !(ch.world_from_root.rotation.is_finite() && ch.world_from_root.translation.is_finite()) {
        return Err(err("world_from_root is not finite".into()));
    }
    let m = &ch.mesh;
    if !m.positions.iter().chain(&m.normals).all(|p| p.is_finite()) {
        return Err(err("mesh has non-finite positions or normals".into()));
    }
    let v = m.positions.len();
    if m.normals.len() != v
        || m.joints.len() != v
        || m.weights.len() != v
        || m.inverse_bind.len() != n
    {
        return Err(err("mesh attribute counts differ".into()));
    }
    if let Some(i) = m.indices.iter().position(|&i| i as usize >= v) {
        return Err(err(format!("index {i} out of range")));
    }
    if let Some(i) = m.joints.iter().flatten().position(|&j| j as usize >= n) {
        return Err(err(format!("joint index at vertex {} out of range", i / 4)));
    }
    Ok(())
}

fn quat(q: glam::DQuat) -> [f32; 4] {
    let q = q.normalize();
    [q.x as f32, q.y as f32, q.z as f32, q.w as f32]
}

fn vec3(v: glam::DVec3) -> [f32; 3] {
    [v.x as f32, v.y as f32, v.z as f32]
}

/// Builds the glTF JSON and BIN chunk for `characters`.
fn build(file: &str, characters: &[AnimatedCharacter]) -> Result<(Value, Vec<u8>), GltfError> {
    if characters.is_empty() {
        return Err(GltfError::Export {
            file: file.to_string(),
            message: "no characters".into(),
        });
    }
    let mut b = Builder::default();
    let (mut nodes, mut meshes, mut skins) = (Vec::new(), Vec::new(), Vec::new());
    let (mut scene_nodes, mut samplers, mut channels) = (Vec::new(), Vec::new(), Vec::new());
    for (c, ch) in characters.iter().enumerate() {
        check(file, c, ch)?;
        let m = &ch.mesh;
        let skel = &m.skeleton;
        let flat3 = |v: &[glam::Vec3]| v.iter().flat_map(|p| p.to_array()).collect::<Vec<f32>>();
        let position = b.floats(&flat3(&m.positions), 3, "VEC3", Some(ARRAY_BUFFER), true);
        let normal = b.floats(&flat3(&m.normals), 3, "VEC3", Some(ARRAY_BUFFER), false);
        let joints = b.u16_vec4(&m.joints, Some(ARRAY_BUFFER));
        let weights: Vec<f32> = m.weights.iter().flatten().copied().collect();
        let weights = b.floats(&weights, 4, "VEC4", Some(ARRAY_BUFFER), false);
        let indices = b.indices(&m.indices);
        let ibm: Vec<f32> = m
            .inverse_bind
            .iter()
            .flat_map(|x| x.as_mat4().to_cols_array())
            .collect();
        let ibm = b.floats(&ibm, 16, "MAT4", None, false);

        // Nodes: character root, its joints (skeleton order), then the skinned mesh node.
        let root_node = nodes.len();
        let first_joint = root_node + 1;
        let rest = &m.rest_pose;
        nodes.push(json!({
            "name": format!("character{c}"),
            "translation": vec3(ch.world_from_root.translation),
            "rotation": quat(ch.world_from_root.rotation),
            "children": [first_joint],
        }));
        for (j, joint) in skel.joints().iter().enumerate() {
            let children: Vec<usize> = skel.children(j).map(|k| first_joint + k).collect();
            let mut node = json!({
                "name": joint.name,
                "translation": vec3(rest.local_translation(skel, j)),
                "rotation": quat(rest.rotations.get(j).copied().unwrap_or_default()),
            });
            if !children.is_empty() {
                node["children"] = json!(children);
            }
            nodes.push(node);
        }
        let mesh_node = nodes.len();
        nodes.push(json!({ "name": m.name, "mesh": meshes.len(), "skin": skins.len() }));
        meshes.push(json!({
            "name": m.name,
            "primitives": [{
                "attributes": { "POSITION": position, "NORMAL": normal, "JOINTS_0": joints, "WEIGHTS_0": weights },
                "indices": indices,
                "mode": 4,
            }],
        }));
        skins.push(json!({
            "name": format!("character{c}_skin"),
            "joints": (0..skel.len()).map(|j| first_joint + j).collect::<Vec<_>>(),
            "inverseBindMatrices": ibm,
            "skeleton": first_joint,
        }));
        scene_nodes.extend([root_node, mesh_node]);

        // Animation: one time input per character, translation + rotation for every joint.
        let motion = &ch.motion;
        let times: Vec<f32> = (0..motion.poses.len())
            .map(|f| (f as f64 * motion.frame_time) as f32)
            .collect();
        let input = b.floats(&times, 1, "SCALAR", None, true);
        for j in 0..skel.len() {
            let t: Vec<f32> = motion
                .poses
                .iter()
                .flat_map(|p| vec3(p.local_translation(&motion.skeleton, j)))
                .collect();
            let r: Vec<f32> = motion
                .poses
                .iter()
                .flat_map(|p| quat(p.rotations[j]))
                .collect();
            for (path, output) in [
                ("translation", b.floats(&t, 3, "VEC3", None, false)),
                ("rotation", b.floats(&r, 4, "VEC4", None, false)),
            ] {
                channels.push(json!({ "sampler": samplers.len(), "target": { "node": first_joint + j, "path": path } }));
                samplers
                    .push(json!({ "input": input, "output": output, "interpolation": "LINEAR" }));
            }
        }
    }
    let root = json!({
        "asset": { "version": "2.0", "generator": "choreo skeleton::gltf_export" },
        "scene": 0,
        "scenes": [{ "nodes": scene_nodes }],
        "nodes": nodes,
        "meshes": meshes,
        "skins": skins,
        "animations": [{ "name": "choreo", "samplers": samplers, "channels": channels }],
        "accessors": b.accessors,
        "bufferViews": b.views,
        "buffers": [{ "byteLength": b.bin.len().next_multiple_of(4) }],
    });
    Ok((root, b.bin))
}

/// Writes `characters` as one binary glTF scene with one animation, atomically (`path.tmp`).
///
/// Each character gets its own mesh copy, skin and joint nodes under a root node holding
/// `world_from_root`; keyframe times are `frame * frame_time`.
pub fn write_glb(path: &Path, characters: &[AnimatedCharacter]) -> Result<(), GltfError> {
    let file = path.display().to_string();
    let (root, mut bin) = build(&file, characters)?;
    while !bin.len().is_multiple_of(4) {
        bin.push(0);
    }
    let json = serde_json::to_vec(&root).map_err(|e| GltfError::Export {
        file: file.clone(),
        message: e.to_string(),
    })?;
    let bytes = builder::glb(&json, &bin);
    crate::atomic::write_atomic(path, &bytes).map_err(|source| GltfError::Write {
        file: file.clone(),
        source,
    })
}
