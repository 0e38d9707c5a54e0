//! BVH motion on the glTF body: the only place the viewer touches `skeleton`'s file formats.
//!
//! The motion is retargeted onto the body's skeleton by joint names, then each frame is
//! forward kinematics + linear blend skinning.

use std::path::Path;

use anyhow::Context as _;
use glam::Vec3;
use skeleton::mesh::SkinnedMesh;
use skeleton::{Motion, RigidTransform};

use crate::scene::{Animation, ViewerScene};

/// A BVH motion bound to a skinned body.
pub struct LoadedScene {
    mesh: SkinnedMesh,
    motion: Motion,
}

impl Animation for LoadedScene {
    fn motion(&self) -> &Motion {
        &self.motion
    }

    fn indices(&self) -> &[u32] {
        &self.mesh.indices
    }

    fn skin(&self, world_from_joint: &[RigidTransform]) -> Vec<Vec3> {
        if world_from_joint.is_empty() {
            return self.mesh.positions.clone();
        }
        skeleton::skinning::skin(&self.mesh, world_from_joint)
    }
}

/// Reads `motion_path` (BVH) and `body_path` (glTF/GLB) and binds the motion to the body.
pub fn load_scene(motion_path: &Path, body_path: &Path) -> anyhow::Result<ViewerScene> {
    let import = skeleton::bvh::read_bvh(motion_path, &skeleton::bvh::BvhOptions::default())
        .with_context(|| format!("reading motion {}", motion_path.display()))?;
    for w in &import.warnings {
        eprintln!("{}: warning: {w}", motion_path.display());
    }
    let mesh = skeleton::mesh::load_gltf(body_path)
        .with_context(|| format!("reading body {}", body_path.display()))?;
    let motion =
        skeleton::retarget::retarget(&import.motion, &mesh.skeleton).with_context(|| {
            format!(
                "binding {} to the body {}",
                motion_path.display(),
                body_path.display()
            )
        })?;
    let name = format!("{} on {}", file_name(motion_path), file_name(body_path));
    Ok(ViewerScene::new(
        name,
        Box::new(LoadedScene { mesh, motion }),
    ))
}

fn file_name(p: &Path) -> String {
    p.file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| p.display().to_string())
}
