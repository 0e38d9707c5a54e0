//! Level of detail for the optimization loop (issue 4): a decimated copy of the skinned body,
//! rendered while CMA-ES searches poses (thesis §3.2.1 renders every candidate's shadow), and
//! the shadow-silhouette IoU that says how much of the shadow it loses against the full mesh.
//!
//! Decimation is meshoptimizer's quadric edge collapse on the position-welded mesh (seams, where
//! vertices are split only by attributes, do not block collapses), optionally steered by the
//! dense skin weights as vertex attributes, with its sloppy (vertex clustering) simplifier as a
//! fallback when topology stops the collapse above the requested count. Only the vertices still
//! referenced are kept, compacted in first-use order, with their skin joints, weights and
//! normals; the rig, rest pose and inverse bind matrices are copied unchanged.

use glam::{DQuat, DVec3, Vec3};
use meshopt::{SimplifyOptions, VertexDataAdapter};
use skeleton::mesh::SkinnedMesh;
use skeleton::{Pose, Skeleton, forward_kinematics, skinning};

use crate::raster::{ActorMesh, RasterError, ShadowImage, rasterize_actors};
use crate::stage::Stage;

/// Triangles of the optimization body (issue 4 asks for about 2–4k).
pub const DEFAULT_LOD_TRIANGLES: usize = 3000;

/// meshoptimizer handles at most this many attribute channels.
const MAX_ATTRIBUTES: usize = 32;

#[derive(Debug, thiserror::Error)]
pub enum LodError {
    #[error("mesh {mesh}: target of 0 triangles, expected at least 1")]
    EmptyTarget { mesh: String },
    #[error("mesh {mesh}: has no triangles to decimate")]
    EmptyMesh { mesh: String },
    #[error("mesh {mesh}: {len} indices, expected a multiple of 3 (triangles)")]
    RaggedIndices { mesh: String, len: usize },
    #[error("mesh {mesh}: indices[{at}] = {index}, expected below the vertex count {vertex_count}")]
    IndexOutOfRange {
        mesh: String,
        at: usize,
        index: u32,
        vertex_count: usize,
    },
    #[error("mesh {mesh}: {attribute} has {found} entries, expected one per vertex ({expected})")]
    AttributeCount {
        mesh: String,
        attribute: &'static str,
        found: usize,
        expected: usize,
    },
    #[error("mesh {mesh}: positions[{vertex}] is not finite")]
    NonFinite { mesh: String, vertex: usize },
    #[error(
        "mesh {mesh}: joints[{vertex}] names joint {joint}, expected below the skeleton's {joint_count} joints"
    )]
    JointOutOfRange {
        mesh: String,
        vertex: usize,
        joint: u16,
        joint_count: usize,
    },
    #[error(
        "mesh {mesh}: simplification stopped at {reached} triangles, expected at most {target}"
    )]
    TargetNotReached {
        mesh: String,
        target: usize,
        reached: usize,
    },
}

/// Which meshoptimizer simplifier to run.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LodMethod {
    /// Quadric edge collapse (topology preserving), sloppy clustering only if it stalls.
    EdgeCollapse,
    /// Vertex clustering only (ignores topology; always reaches the count).
    Sloppy,
}

/// How [`decimate_with`] simplifies.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LodOptions {
    pub method: LodMethod,
    /// Weight of the dense per-joint skin weights as edge-collapse attributes (0: positions
    /// only). Keeps collapses from mixing vertices driven by different bones.
    pub skin_weight: f32,
    /// Drop small disconnected parts during edge collapse when that helps reach the count.
    pub prune: bool,
}

impl Default for LodOptions {
    fn default() -> Self {
        Self {
            method: LodMethod::EdgeCollapse,
            skin_weight: 0.0,
            prune: false,
        }
    }
}

/// A decimated copy of `mesh` with at most `target_triangles` triangles
/// ([`LodOptions::default`]: quadric edge collapse on the welded positions).
pub fn decimate(mesh: &SkinnedMesh, target_triangles: usize) -> Result<SkinnedMesh, LodError> {
    decimate_with(mesh, target_triangles, &LodOptions::default())
}

/// [`decimate`] with explicit options. A target at or above the mesh's count returns a
/// compacted copy with the same triangles.
pub fn decimate_with(
    mesh: &SkinnedMesh,
    target_triangles: usize,
    options: &LodOptions,
) -> Result<SkinnedMesh, LodError> {
    validate(mesh)?;
    let name = || mesh.name.clone();
    if target_triangles == 0 {
        return Err(LodError::EmptyTarget { mesh: name() });
    }
    if mesh.triangle_count() == 0 {
        return Err(LodError::EmptyMesh { mesh: name() });
    }
    let indices = if target_triangles >= mesh.triangle_count() {
        mesh.indices.clone()
    } else {
        simplify_indices(mesh, target_triangles, options)
    };
    let reached = indices.len() / 3;
    if reached > target_triangles || reached == 0 {
        return Err(LodError::TargetNotReached {
            mesh: name(),
            target: target_triangles,
            reached,
        });
    }
    Ok(compact(mesh, &indices))
}

/// Every array the simplifier and [`compact`] read is checked here, so neither the FFI call
/// nor the copies can read out of range.
fn validate(mesh: &SkinnedMesh) -> Result<(), LodError> {
    let name = || mesh.name.clone();
    let n = mesh.positions.len();
    if !mesh.indices.len().is_multiple_of(3) {
        return Err(LodError::RaggedIndices {
            mesh: name(),
            len: mesh.indices.len(),
        });
    }
    if let Some((at, &index)) = mesh
        .indices
        .iter()
        .enumerate()
        .find(|&(_, &i)| i as usize >= n)
    {
        return Err(LodError::IndexOutOfRange {
            mesh: name(),
            at,
            index,
            vertex_count: n,
        });
    }
    for (attribute, found) in [
        ("joints", mesh.joints.len()),
        ("weights", mesh.weights.len()),
        ("normals", mesh.normals.len()),
    ] {
        if found != n {
            return Err(LodError::AttributeCount {
                mesh: name(),
                attribute,
                found,
                expected: n,
            });
        }
    }
    if let Some(vertex) = mesh.positions.iter().position(|p| !p.is_finite()) {
        return Err(LodError::NonFinite {
            mesh: name(),
            vertex,
        });
    }
    let joint_count = mesh.skeleton.len();
    for (vertex, (j, w)) in mesh.joints.iter().zip(&mesh.weights).enumerate() {
        for (&joint, &weight) in j.iter().zip(w) {
            if weight != 0.0 && joint as usize >= joint_count {
                return Err(LodError::JointOutOfRange {
                    mesh: name(),
                    vertex,
                    joint,
                    joint_count,
                });
            }
        }
    }
    Ok(())
}

/// Simplified index buffer into `mesh.positions` (validated by the caller).
fn simplify_indices(mesh: &SkinnedMesh, target_triangles: usize, options: &LodOptions) -> Vec<u32> {
    let bytes: &[u8] = bytemuck::cast_slice(&mesh.positions);
    let stride = std::mem::size_of::<Vec3>();
    let Ok(vertices) = VertexDataAdapter::new(bytes, stride, 0) else {
        return mesh.indices.clone();
    };
    // Vertices at one position become one, so seams collapse like the rest of the surface.
    let welded = meshopt::generate_shadow_indices(&mesh.indices, &vertices);
    let target_indices = target_triangles * 3;
    // A relative error of 1 (the mesh's extent) does not limit the collapse.
    let max_error = 1.0;
    let simplified = match options.method {
        LodMethod::Sloppy => Vec::new(),
        LodMethod::EdgeCollapse => {
            let flags = if options.prune {
                SimplifyOptions::Prune
            } else {
                SimplifyOptions::None
            };
            let joint_count = mesh.skeleton.len();
            if options.skin_weight > 0.0 && (1..=MAX_ATTRIBUTES).contains(&joint_count) {
                let attributes = dense_skin_weights(mesh, joint_count);
                let weights = vec![options.skin_weight; joint_count];
                let locks = vec![false; mesh.positions.len()];
                meshopt::simplify_with_attributes_and_locks(
                    &welded,
                    &vertices,
                    &attributes,
                    &weights,
                    joint_count * std::mem::size_of::<f32>(),
                    &locks,
                    target_indices,
                    max_error,
                    flags,
                    None,
                )
            } else {
                meshopt::simplify(&welded, &vertices, target_indices, max_error, flags, None)
            }
        }
    };
    if !simplified.is_empty() && simplified.len() <= target_indices {
        return simplified;
    }
    meshopt::simplify_sloppy(&welded, &vertices, target_indices, max_error, None)
}

/// Row `v` holds vertex `v`'s weight for every joint.
fn dense_skin_weights(mesh: &SkinnedMesh, joint_count: usize) -> Vec<f32> {
    let mut dense = vec![0.0f32; mesh.positions.len() * joint_count];
    for (row, (j, w)) in dense
        .chunks_exact_mut(joint_count)
        .zip(mesh.joints.iter().zip(&mesh.weights))
    {
        for (&joint, &weight) in j.iter().zip(w) {
            if let Some(slot) = row.get_mut(joint as usize) {
                *slot += weight;
            }
        }
    }
    dense
}

/// Keeps the vertices `indices` reference, renumbered in first-use order; skin weights are
/// renormalised to sum to one.
fn compact(mesh: &SkinnedMesh, indices: &[u32]) -> SkinnedMesh {
    let mut remap = vec![u32::MAX; mesh.positions.len()];
    let mut order = Vec::new();
    let mut new_indices = Vec::with_capacity(indices.len());
    for &i in indices {
        let Some(slot) = remap.get_mut(i as usize) else {
            continue;
        };
        if *slot == u32::MAX {
            *slot = order.len() as u32;
            order.push(i as usize);
        }
        new_indices.push(*slot);
    }
    let pick = |v: &[Vec3]| order.iter().filter_map(|&i| v.get(i).copied()).collect();
    let weights = order
        .iter()
        .filter_map(|&i| mesh.weights.get(i))
        .map(|w| {
            let sum: f32 = w.iter().sum();
            if sum > 0.0 { w.map(|x| x / sum) } else { *w }
        })
        .collect();
    SkinnedMesh {
        name: format!("{} (LOD)", mesh.name),
        positions: pick(&mesh.positions),
        normals: pick(&mesh.normals),
        indices: new_indices,
        joints: order
            .iter()
            .filter_map(|&i| mesh.joints.get(i).copied())
            .collect(),
        weights,
        skeleton: mesh.skeleton.clone(),
        rest_pose: mesh.rest_pose.clone(),
        inverse_bind: mesh.inverse_bind.clone(),
    }
}

/// Shadow-silhouette agreement of a LOD with the full mesh.
#[derive(Clone, Debug, PartialEq)]
pub struct LodReport {
    pub source_triangles: usize,
    pub triangles: usize,
    /// Smallest and mean intersection over union of the two shadows over the poses.
    pub iou_min: f64,
    pub iou_mean: f64,
    /// Number of poses compared.
    pub poses: usize,
    /// IoU of each pose, in the order given.
    pub iou_per_pose: Vec<f64>,
}

/// Renders the shadows of `full` and `lod` in each pose on `stage` with the CPU rasterizer
/// (one actor bit each, in one image) and compares them pixelwise: IoU = |F ∩ L| / |F ∪ L|
/// (1 when both are empty). Each pose stands on the floor at [`stand_point`], placed by the
/// full mesh's bounding box; the LOD gets the same translation.
pub fn silhouette_iou(
    full: &SkinnedMesh,
    lod: &SkinnedMesh,
    poses: &[Pose],
    stage: &Stage,
) -> Result<LodReport, RasterError> {
    let mut image = ShadowImage::for_stage(stage);
    let mut per_pose = Vec::with_capacity(poses.len());
    for pose in poses {
        let mut a = skinning::skin(full, &forward_kinematics(&full.skeleton, pose));
        let mut b = skinning::skin(lod, &forward_kinematics(&lod.skeleton, pose));
        let shift = placement(&a, stage);
        a.iter_mut().for_each(|p| *p += shift);
        b.iter_mut().for_each(|p| *p += shift);
        let actors = [
            ActorMesh {
                positions: &a,
                indices: &full.indices,
            },
            ActorMesh {
                positions: &b,
                indices: &lod.indices,
            },
        ];
        rasterize_actors(stage, &actors, &mut image)?;
        let (mut both, mut either) = (0u64, 0u64);
        for &m in &image.bits {
            both += u64::from(m & 3 == 3);
            either += u64::from(m & 3 != 0);
        }
        per_pose.push(if either == 0 {
            1.0
        } else {
            both as f64 / either as f64
        });
    }
    let n = per_pose.len();
    Ok(LodReport {
        source_triangles: full.triangle_count(),
        triangles: lod.triangle_count(),
        iou_min: per_pose.iter().copied().fold(1.0, f64::min),
        iou_mean: if n == 0 {
            1.0
        } else {
            per_pose.iter().sum::<f64>() / n as f64
        },
        poses: n,
        iou_per_pose: per_pose,
    })
}

/// Where an actor stands for the LOD check: on the floor, four fifths of the way from the
/// light to the screen centre (in the default stage z = 0.6 m, where a 1.8 m body's whole
/// shadow, feet included, falls on the screen).
pub fn stand_point(stage: &Stage) -> Vec3 {
    let p = stage.light.lerp(stage.screen.center, 0.8);
    Vec3::new(p.x, stage.floor_height, p.z)
}

fn placement(positions: &[Vec3], stage: &Stage) -> Vec3 {
    floor_placement(positions, stand_point(stage))
}

/// Translation putting the bounding box of `positions` centred over `spot` (x, z) with its
/// lowest point at `spot.y` (the floor height).
pub fn floor_placement(positions: &[Vec3], spot: Vec3) -> Vec3 {
    let (lo, hi) = positions.iter().fold(
        (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)),
        |(lo, hi), &p| (lo.min(p), hi.max(p)),
    );
    if !(lo.is_finite() && hi.is_finite()) {
        return Vec3::ZERO;
    }
    let centre = (lo + hi) * 0.5;
    Vec3::new(spot.x - centre.x, spot.y - lo.y, spot.z - centre.z)
}

/// Turns joint `name` of `pose` by `degrees` about the world axis `axis` (its subtree follows):
/// local' = world_from_parent⁻¹ · R · world_from_parent · local. Unknown names change nothing.
pub fn rotate_joint_world(
    skeleton: &Skeleton,
    pose: &mut Pose,
    name: &str,
    axis: DVec3,
    degrees: f64,
) {
    let Some(j) = skeleton.find(name) else {
        return;
    };
    let parent = skeleton
        .parent(j)
        .and_then(|p| {
            forward_kinematics(skeleton, pose)
                .get(p)
                .map(|t| t.rotation)
        })
        .unwrap_or(DQuat::IDENTITY);
    let turn = DQuat::from_axis_angle(axis.normalize_or(DVec3::Y), degrees.to_radians());
    if let Some(local) = pose.rotations.get_mut(j) {
        *local = (parent.inverse() * turn * parent * *local).normalize();
    }
}

/// Poses for judging a LOD, built from the rest (A) pose of a CMU-named rig: rest, arms raised,
/// arms overhead, elbows and knees bent, a side step with the spine bent, and a profile walk.
pub fn evaluation_poses(mesh: &SkinnedMesh) -> Vec<(&'static str, Pose)> {
    let s = &mesh.skeleton;
    let posed = |turns: &[(&str, DVec3, f64)]| {
        let mut pose = mesh.rest_pose.clone();
        for &(joint, axis, degrees) in turns {
            rotate_joint_world(s, &mut pose, joint, axis, degrees);
        }
        pose
    };
    let (x, y, z) = (DVec3::X, DVec3::Y, DVec3::Z);
    vec![
        ("rest", mesh.rest_pose.clone()),
        (
            "arms raised",
            posed(&[("LeftArm", z, 40.0), ("RightArm", z, -40.0)]),
        ),
        (
            "arms overhead",
            posed(&[("LeftArm", z, 95.0), ("RightArm", z, -95.0)]),
        ),
        (
            "bent limbs",
            posed(&[
                ("LeftArm", z, 45.0),
                ("LeftForeArm", z, 70.0),
                ("RightForeArm", z, -80.0),
                ("LeftUpLeg", x, -50.0),
                ("LeftLeg", x, 80.0),
                ("RightUpLeg", z, -25.0),
                ("RightLeg", z, 30.0),
            ]),
        ),
        (
            "side step",
            posed(&[
                ("LeftUpLeg", z, 30.0),
                ("RightUpLeg", z, -20.0),
                ("Spine", z, 20.0),
                ("RightArm", z, -70.0),
            ]),
        ),
        (
            "profile walk",
            posed(&[
                ("Hips", y, 90.0),
                ("LeftUpLeg", z, 30.0),
                ("RightUpLeg", z, -25.0),
                ("RightLeg", z, -40.0),
                ("LeftArm", z, 20.0),
                ("LeftForeArm", z, 60.0),
            ]),
        ),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::OnceLock;

    fn body() -> &'static SkinnedMesh {
        static BODY: OnceLock<SkinnedMesh> = OnceLock::new();
        BODY.get_or_init(|| {
            let path = skeleton::data::test_assets_dir().join("body/makehuman_cmu_mb.glb");
            skeleton::mesh::load_gltf(&path).unwrap()
        })
    }

    fn lod3k() -> &'static SkinnedMesh {
        static LOD: OnceLock<SkinnedMesh> = OnceLock::new();
        LOD.get_or_init(|| decimate(body(), DEFAULT_LOD_TRIANGLES).unwrap())
    }

    fn poses() -> Vec<Pose> {
        evaluation_poses(body())
            .into_iter()
            .map(|(_, p)| p)
            .collect()
    }

    /// A flat `n × n` grid of quads in the z = 0 plane, one joint.
    fn plate(n: u32) -> SkinnedMesh {
        let mut m = body().clone();
        m.name = "plate".into();
        m.positions = (0..=n)
            .flat_map(|j| {
                (0..=n).map(move |i| Vec3::new(i as f32 / n as f32, j as f32 / n as f32, 0.0))
            })
            .collect();
        let k = |i: u32, j: u32| j * (n + 1) + i;
        m.indices = (0..n)
            .flat_map(|j| (0..n).map(move |i| (i, j)))
            .flat_map(|(i, j)| {
                [
                    k(i, j),
                    k(i + 1, j),
                    k(i + 1, j + 1),
                    k(i, j),
                    k(i + 1, j + 1),
                    k(i, j + 1),
                ]
            })
            .collect();
        let v = m.positions.len();
        m.normals = vec![Vec3::Z; v];
        m.joints = vec![[0, 0, 0, 0]; v];
        m.weights = vec![[1.0, 0.0, 0.0, 0.0]; v];
        m
    }

    #[test]
    fn the_body_at_3k_triangles_keeps_its_shadow() {
        let full = body();
        let lod = lod3k();
        assert_eq!(full.triangle_count(), 26_756);
        let t = lod.triangle_count();
        assert!((2_700..=3_000).contains(&t), "{t} triangles");
        let report = silhouette_iou(full, lod, &poses(), &Stage::default()).unwrap();
        assert_eq!(report.poses, 6);
        assert_eq!(report.triangles, t);
        // Measured: min 0.977 (bent limbs), mean 0.986 over the six poses.
        assert!(report.iou_min >= 0.97, "{report:?}");
        assert!(report.iou_mean >= 0.98, "{report:?}");
    }

    /// The figures quoted in the report: `cargo test -p shadow-raster --lib lod -- --nocapture`.
    #[test]
    fn edge_collapse_keeps_more_shadow_than_sloppy_clustering() {
        let stage = Stage::default();
        let collapse = silhouette_iou(body(), lod3k(), &poses(), &stage).unwrap();
        let options = LodOptions {
            method: LodMethod::Sloppy,
            ..LodOptions::default()
        };
        let sloppy = decimate_with(body(), DEFAULT_LOD_TRIANGLES, &options).unwrap();
        assert!(sloppy.triangle_count() <= DEFAULT_LOD_TRIANGLES);
        let clustered = silhouette_iou(body(), &sloppy, &poses(), &stage).unwrap();
        eprintln!("edge collapse: {collapse:?}\nsloppy: {clustered:?}");
        assert!(
            collapse.iou_mean > clustered.iou_mean + 0.005,
            "{collapse:?} {clustered:?}"
        );
        assert!(
            collapse.iou_min > clustered.iou_min,
            "{collapse:?} {clustered:?}"
        );
    }

    #[test]
    fn the_lod_keeps_the_rig_and_normalised_weights_of_referenced_vertices() {
        let (full, lod) = (body(), lod3k());
        assert_eq!(lod.skeleton, full.skeleton);
        assert_eq!(lod.rest_pose, full.rest_pose);
        assert_eq!(lod.inverse_bind, full.inverse_bind);
        let n = lod.vertex_count();
        assert!(n < full.vertex_count() / 4, "{n} vertices");
        assert_eq!(
            (lod.normals.len(), lod.joints.len(), lod.weights.len()),
            (n, n, n)
        );
        let mut used = vec![false; n];
        for &i in &lod.indices {
            used[i as usize] = true;
        }
        assert!(used.iter().all(|&u| u), "every kept vertex is referenced");
        for w in &lod.weights {
            let sum: f32 = w.iter().sum();
            assert!((sum - 1.0).abs() < 1e-5, "{w:?}");
        }
        // Each kept vertex is a source vertex with its own skin.
        for v in (0..n).step_by(97) {
            let p = lod.positions[v];
            let src = full.positions.iter().position(|&q| q == p).unwrap();
            assert_eq!(lod.joints[v], full.joints[src]);
            assert_eq!(lod.normals[v], full.normals[src]);
        }
    }

    #[test]
    fn a_flat_plate_decimates_to_two_triangles_with_the_same_shadow() {
        let fine = plate(16);
        assert_eq!(fine.triangle_count(), 512);
        let coarse = decimate(&fine, 2).unwrap();
        assert_eq!(coarse.triangle_count(), 2);
        assert_eq!(coarse.vertex_count(), 4);
        let mut corners: Vec<[i32; 2]> = coarse
            .positions
            .iter()
            .map(|p| [p.x.round() as i32, p.y.round() as i32])
            .collect();
        corners.sort_unstable();
        assert_eq!(corners, vec![[0, 0], [0, 1], [1, 0], [1, 1]]);
    }

    #[test]
    fn impossible_requests_are_errors() {
        let e = decimate(body(), 0).unwrap_err();
        assert!(matches!(e, LodError::EmptyTarget { .. }), "{e}");
        let mut broken = plate(2);
        broken.indices[4] = 99;
        let e = decimate(&broken, 2).unwrap_err();
        assert!(
            matches!(
                e,
                LodError::IndexOutOfRange {
                    at: 4,
                    index: 99,
                    ..
                }
            ),
            "{e}"
        );
        assert!(
            e.to_string().starts_with("mesh plate: indices[4] = 99"),
            "{e}"
        );
        let mut short = plate(2);
        short.weights.pop();
        let e = decimate(&short, 2).unwrap_err();
        assert!(
            matches!(
                e,
                LodError::AttributeCount {
                    attribute: "weights",
                    ..
                }
            ),
            "{e}"
        );
    }

    #[test]
    fn a_target_above_the_count_keeps_every_triangle() {
        let fine = plate(4);
        let same = decimate(&fine, 1000).unwrap();
        assert_eq!(same.vertex_count(), fine.vertex_count());
        let corners = |m: &SkinnedMesh| -> Vec<[Vec3; 3]> {
            m.indices
                .chunks_exact(3)
                .map(|t| [0, 1, 2].map(|k| m.positions[t[k] as usize]))
                .collect()
        };
        assert_eq!(corners(&same), corners(&fine), "same triangles, same order");
    }

    #[test]
    fn rotating_a_joint_about_a_world_axis_moves_its_child_by_that_angle() {
        let full = body();
        let s = &full.skeleton;
        let arm = s.find("LeftArm").unwrap();
        let fore = s.find("LeftForeArm").unwrap();
        let mut pose = full.rest_pose.clone();
        let before = skeleton::joint_positions(s, &pose);
        rotate_joint_world(s, &mut pose, "LeftArm", DVec3::Z, 40.0);
        let after = skeleton::joint_positions(s, &pose);
        let (d0, d1) = (before[fore] - before[arm], after[fore] - after[arm]);
        assert!((d0.length() - d1.length()).abs() < 1e-9);
        let angle = d0.angle_between(d1).to_degrees();
        // The A-pose upper arm lies close to the frontal plane, nearly perpendicular to Z,
        // so its direction turns by nearly the full 40°.
        assert!((angle - 40.0).abs() < 3.0, "{angle}");
        assert!(d1.y > d0.y, "the arm rises");
        assert_eq!(before[arm], after[arm]);
    }
}
