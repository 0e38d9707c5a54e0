//! What a shadow backend renders: one quantized skinned body shared by every actor
//! ([`ShadowRig`]), the stage's projector and props ([`ShadowScene`]), and a batch of candidate
//! poses as fixed-point skinning matrices ([`PoseBatch`]).

use glam::{DMat4, DVec3, Vec3};
use skeleton::RigidTransform;
use skeleton::mesh::SkinnedMesh;

use crate::fixed::{
    FixedBone, MAX_REST_METRES, MAX_TRANSLATION_METRES, Projector, ProjectorError,
    quantize_position, quantize_weights,
};
use crate::stage::{BoxProp, Stage};

/// Body parts one actor can have (the part id is 5 bits).
pub const MAX_PARTS: usize = 32;
/// Actors one candidate can hold; bit [`PROP_BIT`] of a shadow pixel is the props'.
pub const MAX_ACTORS: usize = 31;
pub const PROP_BIT: u32 = 31;
/// The part id props rasterize with (so a part overlapping a prop is not "unique").
pub const PROP_PART: u32 = (MAX_ACTORS * MAX_PARTS + MAX_PARTS - 1) as u32;
/// Largest image side the backends accept (keeps squared Q4 distances in `u32`).
pub const MAX_SIDE: u32 = 2048;

#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    #[error(
        "mesh '{mesh}': vertex {vertex} at {position} m, expected coordinates within ±{MAX_REST_METRES} m"
    )]
    RestOutOfRange {
        mesh: String,
        vertex: usize,
        position: Vec3,
    },
    #[error("mesh '{mesh}': {what}")]
    BadMesh { mesh: String, what: String },
    #[error(
        "candidate {candidate}, actor {actor}, joint {joint}: skinning matrix out of range (expected a rigid transform within ±{MAX_TRANSLATION_METRES} m)"
    )]
    BoneOutOfRange {
        candidate: usize,
        actor: usize,
        joint: usize,
    },
    #[error("candidate {candidate}: {got} actors, the batch holds {expected}")]
    ActorCount {
        candidate: usize,
        got: usize,
        expected: usize,
    },
    #[error("{actors} actors per candidate, expected 1 to {MAX_ACTORS}")]
    TooManyActors { actors: usize },
    #[error(
        "screen resolution {width}x{height}, the shadow backends take sides of at most {MAX_SIDE}"
    )]
    ImageTooLarge { width: u32, height: u32 },
    #[error("prop {index}: {what}")]
    BadProp { index: usize, what: String },
    #[error(transparent)]
    Projector(#[from] ProjectorError),
}

/// The rest mesh in fixed point, with a body part per triangle (its dominant joint).
#[derive(Clone, Debug)]
pub struct ShadowRig {
    pub rest: Vec<[i32; 3]>,
    pub joints: Vec<[u16; 4]>,
    /// Q8, summing to 256 per vertex.
    pub weights: Vec<[u16; 4]>,
    pub indices: Vec<u32>,
    /// Body part of each triangle, below [`MAX_PARTS`].
    pub triangle_part: Vec<u8>,
    /// Name of each part (the joint it follows).
    pub part_names: Vec<String>,
    /// Joints of the skeleton (bones per actor in a [`PoseBatch`]).
    pub joint_count: usize,
    inverse_bind: Vec<DMat4>,
}

impl ShadowRig {
    /// Quantizes `mesh`; parts are joints (the one with the largest summed weight over a
    /// triangle's corners, ties to the lower index), joints past [`MAX_PARTS`] share the last.
    pub fn new(mesh: &SkinnedMesh) -> Result<Self, SceneError> {
        let bad = |what: String| SceneError::BadMesh {
            mesh: mesh.name.clone(),
            what,
        };
        let n = mesh.positions.len();
        if mesh.joints.len() != n || mesh.weights.len() != n {
            return Err(bad(format!(
                "{n} positions but {} joint and {} weight entries",
                mesh.joints.len(),
                mesh.weights.len()
            )));
        }
        if !mesh.indices.len().is_multiple_of(3) {
            return Err(bad(format!(
                "{} indices, expected triangles",
                mesh.indices.len()
            )));
        }
        let joint_count = mesh.skeleton.len();
        if mesh.inverse_bind.len() != joint_count {
            return Err(bad(format!(
                "{} inverse bind matrices for {joint_count} joints",
                mesh.inverse_bind.len()
            )));
        }
        let rest = mesh
            .positions
            .iter()
            .enumerate()
            .map(|(vertex, &p)| {
                quantize_position(p, MAX_REST_METRES).ok_or(SceneError::RestOutOfRange {
                    mesh: mesh.name.clone(),
                    vertex,
                    position: p,
                })
            })
            .collect::<Result<Vec<_>, _>>()?;
        for (v, j) in mesh.joints.iter().enumerate() {
            if let Some(&bad_joint) = j.iter().find(|&&j| usize::from(j) >= joint_count) {
                return Err(bad(format!(
                    "vertex {v} names joint {bad_joint}, the skeleton has {joint_count}"
                )));
            }
        }
        let weights: Vec<[u16; 4]> = mesh.weights.iter().map(|&w| quantize_weights(w)).collect();
        let mut triangle_part = Vec::with_capacity(mesh.indices.len() / 3);
        let mut per_joint = vec![0u32; joint_count];
        for (t, tri) in mesh.indices.chunks_exact(3).enumerate() {
            per_joint.fill(0);
            for &v in tri {
                let v = v as usize;
                let (Some(j), Some(w)) = (mesh.joints.get(v), weights.get(v)) else {
                    return Err(bad(format!(
                        "triangle {t} names vertex {v}, the mesh has {n}"
                    )));
                };
                for (&j, &w) in j.iter().zip(w) {
                    if let Some(slot) = per_joint.get_mut(usize::from(j)) {
                        *slot += u32::from(w);
                    }
                }
            }
            let best = per_joint
                .iter()
                .enumerate()
                .max_by(|a, b| a.1.cmp(b.1).then(b.0.cmp(&a.0)))
                .map_or(0, |(j, _)| j);
            triangle_part.push(best.min(MAX_PARTS - 1) as u8);
        }
        let part_names = (0..joint_count.min(MAX_PARTS))
            .map(|j| {
                mesh.skeleton
                    .joint(j)
                    .map_or(String::new(), |joint| joint.name.clone())
            })
            .collect();
        Ok(Self {
            rest,
            joints: mesh.joints.clone(),
            weights,
            indices: mesh.indices.clone(),
            triangle_part,
            part_names,
            joint_count,
            inverse_bind: mesh.inverse_bind.clone(),
        })
    }

    pub fn vertex_count(&self) -> usize {
        self.rest.len()
    }

    pub fn triangle_count(&self) -> usize {
        self.indices.len() / 3
    }

    /// Fixed-point skinning matrices `world_from_joint · joint_from_bind`; `None` for the first
    /// joint whose matrix is out of range (returned as its index).
    pub fn bones(&self, world_from_joint: &[RigidTransform]) -> Result<Vec<FixedBone>, usize> {
        self.inverse_bind
            .iter()
            .enumerate()
            .map(|(j, ibm)| {
                let world = world_from_joint.get(j).copied().unwrap_or_default();
                FixedBone::from_matrix(&(world.to_mat4() * *ibm)).ok_or(j)
            })
            .collect()
    }
}

/// A candidate batch: `candidates × actors × joints` fixed-point skinning matrices.
#[derive(Clone, Debug, Default)]
pub struct PoseBatch {
    pub actors: usize,
    pub joints: usize,
    pub bones: Vec<FixedBone>,
}

impl PoseBatch {
    pub fn new(rig: &ShadowRig, actors: usize) -> Result<Self, SceneError> {
        if actors == 0 || actors > MAX_ACTORS {
            return Err(SceneError::TooManyActors { actors });
        }
        Ok(Self {
            actors,
            joints: rig.joint_count,
            bones: Vec::new(),
        })
    }

    pub fn candidates(&self) -> usize {
        self.bones
            .len()
            .checked_div(self.actors * self.joints)
            .unwrap_or(0)
    }

    pub fn clear(&mut self) {
        self.bones.clear();
    }

    /// Appends one candidate: the `world_from_joint` transforms of each actor.
    pub fn push(
        &mut self,
        rig: &ShadowRig,
        actors: &[&[RigidTransform]],
    ) -> Result<(), SceneError> {
        let candidate = self.candidates();
        if actors.len() != self.actors {
            return Err(SceneError::ActorCount {
                candidate,
                got: actors.len(),
                expected: self.actors,
            });
        }
        let start = self.bones.len();
        for (actor, world_from_joint) in actors.iter().enumerate() {
            match rig.bones(world_from_joint) {
                Ok(b) => self.bones.extend(b),
                Err(joint) => {
                    self.bones.truncate(start);
                    return Err(SceneError::BoneOutOfRange {
                        candidate,
                        actor,
                        joint,
                    });
                }
            }
        }
        Ok(())
    }

    /// Bones of candidate `c`, actor `a`.
    pub fn actor_bones(&self, c: usize, a: usize) -> &[FixedBone] {
        let start = (c * self.actors + a) * self.joints;
        self.bones.get(start..start + self.joints).unwrap_or(&[])
    }
}

/// The static part of a shadow evaluation: rig, projector and the props' projected triangles.
#[derive(Clone, Debug)]
pub struct ShadowScene {
    pub rig: ShadowRig,
    pub projector: Projector,
    /// Fixed-point screen triangles of the props (three corners each), cast with bit
    /// [`PROP_BIT`]; corners that cast no shadow are `None`.
    pub prop_triangles: Vec<[Option<[i32; 2]>; 3]>,
    /// Rasterize only light-facing triangles (exact for closed meshes wound counter-clockwise
    /// from outside, about half the work). On by default.
    pub cull_back_faces: bool,
    /// Distinguishes scenes for GPU upload caching.
    pub(crate) id: u64,
}

impl ShadowScene {
    pub fn new(stage: &Stage, rig: ShadowRig) -> Result<Self, SceneError> {
        let [width, height] = stage.screen.resolution;
        if width > MAX_SIDE || height > MAX_SIDE || width == 0 || height == 0 {
            return Err(SceneError::ImageTooLarge { width, height });
        }
        let projector = Projector::new(stage)?;
        let mut prop_triangles = Vec::new();
        for (index, prop) in stage.props.iter().enumerate() {
            let corners = box_corners(prop);
            let mut fixed = [None; 8];
            for (slot, c) in fixed.iter_mut().zip(corners) {
                let q = quantize_position(c, MAX_TRANSLATION_METRES).ok_or_else(|| {
                    SceneError::BadProp {
                        index,
                        what: format!("corner {c} beyond ±{MAX_TRANSLATION_METRES} m"),
                    }
                })?;
                *slot = projector.project(q);
            }
            for tri in BOX_TRIANGLES {
                prop_triangles.push(tri.map(|k| fixed.get(k).copied().flatten()));
            }
        }
        static NEXT_ID: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(1);
        Ok(Self {
            rig,
            projector,
            prop_triangles,
            cull_back_faces: true,
            id: NEXT_ID.fetch_add(1, std::sync::atomic::Ordering::Relaxed),
        })
    }

    pub fn width(&self) -> u32 {
        self.projector.width
    }

    pub fn height(&self) -> u32 {
        self.projector.height
    }

    pub fn pixels(&self) -> usize {
        self.width() as usize * self.height() as usize
    }
}

/// World-space corners of a box prop, index bits (x, y, z) = (1, 2, 4).
fn box_corners(prop: &BoxProp) -> [Vec3; 8] {
    let yaw = f64::from(prop.yaw_degrees).to_radians();
    let (s, c) = yaw.sin_cos();
    let h = prop.half_extents.as_dvec3();
    let centre = prop.center.as_dvec3();
    std::array::from_fn(|k| {
        let sx = if k & 1 == 0 { -h.x } else { h.x };
        let sy = if k & 2 == 0 { -h.y } else { h.y };
        let sz = if k & 4 == 0 { -h.z } else { h.z };
        let local = DVec3::new(c * sx + s * sz, sy, -s * sx + c * sz);
        (centre + local).as_vec3()
    })
}

/// Twelve triangles of a box over the corner numbering of [`box_corners`].
const BOX_TRIANGLES: [[usize; 3]; 12] = [
    [0, 2, 3],
    [0, 3, 1],
    [4, 5, 7],
    [4, 7, 6],
    [0, 1, 5],
    [0, 5, 4],
    [2, 6, 7],
    [2, 7, 3],
    [0, 4, 6],
    [0, 6, 2],
    [1, 3, 7],
    [1, 7, 5],
];
