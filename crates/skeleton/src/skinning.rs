//! Linear blend skinning: `v' = Σ_k w_k · world_from_joint[j_k] · inverse_bind[j_k] · v`.

use crate::mesh::SkinnedMesh;
use crate::{Pose, RigidTransform, forward_kinematics};
use glam::{Mat4, Vec3};
use rayon::prelude::*;

/// Vertices per rayon task.
const CHUNK: usize = 1024;

/// Per-joint skinning matrices `world_from_joint * inverse_bind` in `f32`.
///
/// Joints missing from `world_from_joint` use the identity transform.
pub fn skinning_matrices(mesh: &SkinnedMesh, world_from_joint: &[RigidTransform]) -> Vec<Mat4> {
    mesh.inverse_bind
        .iter()
        .enumerate()
        .map(|(j, ibm)| {
            let world = world_from_joint.get(j).copied().unwrap_or_default();
            (world.to_mat4() * *ibm).as_mat4()
        })
        .collect()
}

#[inline]
fn skin_vertex(matrices: &[Mat4], p: Vec3, joints: [u16; 4], weights: [f32; 4]) -> Vec3 {
    let mut out = Vec3::ZERO;
    for k in 0..4 {
        let w = weights[k];
        if let Some(m) = matrices.get(joints[k] as usize).filter(|_| w != 0.0) {
            out += w * m.transform_point3(p);
        }
    }
    out
}

fn skin_range(mesh: &SkinnedMesh, matrices: &[Mat4], start: usize, out: &mut [Vec3]) {
    for (i, slot) in out.iter_mut().enumerate() {
        let v = start + i;
        let (Some(&p), Some(&j), Some(&w)) = (
            mesh.positions.get(v),
            mesh.joints.get(v),
            mesh.weights.get(v),
        ) else {
            continue;
        };
        *slot = skin_vertex(matrices, p, j, w);
    }
}

/// Skins every vertex into `out` (rayon over chunks of vertices, in the current thread pool).
///
/// `out` entries beyond the vertex count are left alone.
pub fn skin_into(mesh: &SkinnedMesh, world_from_joint: &[RigidTransform], out: &mut [Vec3]) {
    let matrices = skinning_matrices(mesh, world_from_joint);
    let n = out.len().min(mesh.positions.len());
    out[..n]
        .par_chunks_mut(CHUNK)
        .enumerate()
        .for_each(|(c, chunk)| skin_range(mesh, &matrices, c * CHUNK, chunk));
}

/// Single-threaded [`skin_into`] (for benchmarks and comparison).
pub fn skin_into_serial(mesh: &SkinnedMesh, world_from_joint: &[RigidTransform], out: &mut [Vec3]) {
    let matrices = skinning_matrices(mesh, world_from_joint);
    let n = out.len().min(mesh.positions.len());
    skin_range(mesh, &matrices, 0, &mut out[..n]);
}

/// Skinned positions for joint transforms `world_from_joint` (skeleton order).
pub fn skin(mesh: &SkinnedMesh, world_from_joint: &[RigidTransform]) -> Vec<Vec3> {
    let mut out = vec![Vec3::ZERO; mesh.positions.len()];
    skin_into(mesh, world_from_joint, &mut out);
    out
}

/// Skinned positions for `pose` of `mesh.skeleton` (forward kinematics, then [`skin`]).
pub fn skin_pose(mesh: &SkinnedMesh, pose: &Pose) -> Vec<Vec3> {
    skin(mesh, &forward_kinematics(&mesh.skeleton, pose))
}
