//! Skinned-mesh import from glTF 2.0 (`.gltf` with external/data-URI buffers, or `.glb`).
//!
//! Everything read from the file is checked (accessor byte ranges, index and joint ranges,
//! counts, finite values, the node tree) so malformed input gives a [`GltfError`], not a panic.

mod accessor;
mod document;
mod error;
mod geometry;
mod skin;

pub use error::GltfError;
pub use geometry::vertex_normals;

use crate::{Pose, Skeleton};
use glam::{DMat4, Vec3};
use std::path::Path;

/// A triangle mesh bound to a skeleton for linear blend skinning.
///
/// `joints`/`weights` give up to four influences per vertex; joint indices are skeleton indices
/// (already remapped from the file's skin order). `inverse_bind[j]` maps mesh (bind) space to
/// joint `j`'s frame. Positions are in the frame of the skeleton root's parent node.
#[derive(Clone, Debug, PartialEq)]
pub struct SkinnedMesh {
    pub name: String,
    pub positions: Vec<Vec3>,
    pub normals: Vec<Vec3>,
    pub indices: Vec<u32>,
    pub joints: Vec<[u16; 4]>,
    pub weights: Vec<[f32; 4]>,
    pub skeleton: Skeleton,
    pub rest_pose: Pose,
    pub inverse_bind: Vec<DMat4>,
}

impl SkinnedMesh {
    pub fn vertex_count(&self) -> usize {
        self.positions.len()
    }

    pub fn triangle_count(&self) -> usize {
        self.indices.len() / 3
    }

    /// The joint of each vertex's largest skin weight (ties go to the later influence slot),
    /// e.g. for [`crate::spheres::fit_body_spheres`].
    pub fn dominant_joints(&self) -> Vec<usize> {
        self.joints
            .iter()
            .zip(&self.weights)
            .map(|(j, w)| {
                let k = (0..4).max_by(|&a, &b| w[a].total_cmp(&w[b])).unwrap_or(0);
                usize::from(j[k])
            })
            .collect()
    }
}

/// An unskinned triangle mesh in its node's local frame (from [`load_gltf_meshes`]).
#[derive(Clone, Debug, PartialEq)]
pub struct TriangleMesh {
    pub name: String,
    pub positions: Vec<Vec3>,
    pub normals: Vec<Vec3>,
    pub indices: Vec<u32>,
}

impl TriangleMesh {
    pub fn triangle_count(&self) -> usize {
        self.indices.len() / 3
    }
}

fn read_file(path: &Path) -> Result<Vec<u8>, GltfError> {
    std::fs::read(path).map_err(|source| GltfError::Io {
        file: path.display().to_string(),
        source,
    })
}

/// Loads the first skinned mesh of the default scene of a `.gltf`/`.glb` file.
pub fn load_gltf(path: &Path) -> Result<SkinnedMesh, GltfError> {
    let bytes = read_file(path)?;
    load(&path.display().to_string(), &bytes, path.parent())
}

/// [`load_gltf`] from bytes (`name` is used in messages; external buffer files are refused).
pub fn load_gltf_slice(bytes: &[u8], name: &str) -> Result<SkinnedMesh, GltfError> {
    load(name, bytes, None)
}

/// Every mesh instanced in the default scene (scene 0 if none is marked), skinned or not, in
/// scene traversal order; node transforms are not applied.
pub fn load_gltf_meshes(path: &Path) -> Result<Vec<TriangleMesh>, GltfError> {
    let bytes = read_file(path)?;
    let file = path.display().to_string();
    let loaded = document::load(&file, &bytes, path.parent())?;
    scene_nodes(&loaded)
        .into_iter()
        .filter_map(|node| node.mesh())
        .map(|mesh| {
            let g = geometry::read_mesh(&file, &mesh, &loaded.buffers, None)?;
            Ok(TriangleMesh {
                name: mesh
                    .name()
                    .map_or_else(|| format!("mesh{}", mesh.index()), str::to_string),
                positions: g.positions,
                normals: g.normals,
                indices: g.indices,
            })
        })
        .collect()
}

/// Nodes of the default scene, depth first (the tree is known to be acyclic).
fn scene_nodes(loaded: &document::Loaded) -> Vec<gltf::Node<'_>> {
    let doc = &loaded.document;
    let Some(scene) = doc.default_scene().or_else(|| doc.scenes().next()) else {
        return Vec::new();
    };
    let mut out = Vec::new();
    let mut stack: Vec<gltf::Node> = scene.nodes().collect();
    stack.reverse();
    let mut seen = vec![false; doc.nodes().len()];
    while let Some(node) = stack.pop() {
        match seen.get_mut(node.index()) {
            Some(s) if !*s => *s = true,
            _ => continue,
        }
        let children: Vec<gltf::Node> = node.children().collect();
        stack.extend(children.into_iter().rev());
        out.push(node);
    }
    out
}

fn load(file: &str, bytes: &[u8], base: Option<&Path>) -> Result<SkinnedMesh, GltfError> {
    let loaded = document::load(file, bytes, base)?;
    let mut found = None;
    // Every mesh of the scene is checked, so a broken unskinned mesh is still reported.
    for node in scene_nodes(&loaded) {
        let Some(mesh) = node.mesh() else { continue };
        match node.skin() {
            Some(skin) if found.is_none() => {
                let joint_count = skin.joints().len();
                let g = geometry::read_mesh(file, &mesh, &loaded.buffers, Some(joint_count))?;
                let s = skin::build(file, &skin, &loaded.parent, &loaded.buffers)?;
                let name = node
                    .name()
                    .or(mesh.name())
                    .map_or_else(|| format!("node{}", node.index()), str::to_string);
                found = Some((name, g, s));
            }
            _ => {
                geometry::read_mesh(file, &mesh, &loaded.buffers, None)?;
            }
        }
    }
    let (name, g, s) = found.ok_or_else(|| GltfError::NoSkin {
        file: file.to_string(),
    })?;
    let joints = g
        .joints
        .iter()
        .map(|j| j.map(|k| s.skeleton_index.get(k as usize).copied().unwrap_or(0) as u16))
        .collect();
    Ok(SkinnedMesh {
        name,
        positions: g.positions,
        normals: g.normals,
        indices: g.indices,
        joints,
        weights: g.weights,
        skeleton: s.skeleton,
        rest_pose: s.rest_pose,
        inverse_bind: s.inverse_bind,
    })
}
