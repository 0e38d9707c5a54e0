//! Exports of a shadow-theatre solution (issue 5, "Exports"; thesis §3.5.3): the solution JSON,
//! a glTF scene with the posed bodies, the light and the screen, one BVH per actor, and a
//! printable STL/OBJ of the posed bodies fused onto a ground plate.

mod bvh;
mod gltf;
mod json;
pub mod preview;
pub mod print;
#[cfg(test)]
mod tests;

pub use bvh::{export_bvh, solution_motion};
pub use gltf::export_gltf;
pub use json::{parse_solution_json, read_solution_json, write_solution_json};
pub use print::{PrintFormat, PrintOptions, PrintReport, export_print};

use shadow_raster::stage::Stage;
use skeleton::mesh::SkinnedMesh;
use skeleton::{ForwardKinematics, Pose, RigidTransform};
use std::collections::BTreeMap;

/// One actor of a solution: its pose on the body's skeleton and where its root frame sits on
/// the stage (`world_from_root`, thesis §3.2.1 root position and heading).
#[derive(Clone, Debug, PartialEq)]
pub struct PosedActor {
    pub pose: Pose,
    pub world_from_root: RigidTransform,
}

/// A solved frame: the stage, every actor's pose, the energy terms of Eq. 3.1 by name, each
/// actor's shadow area in pixels and the IoU of the combined shadow with the target.
#[derive(Clone, Debug, PartialEq)]
pub struct ShadowSolution {
    pub stage: Stage,
    pub actors: Vec<PosedActor>,
    pub energies: BTreeMap<String, f64>,
    pub actor_shadow_area: Vec<u32>,
    pub iou: f64,
}

#[derive(Debug, thiserror::Error)]
pub enum ExportError {
    #[error("{file}: cannot read: {source}")]
    Read {
        file: String,
        source: std::io::Error,
    },
    #[error("{file}: cannot write: {source}")]
    Write {
        file: String,
        source: std::io::Error,
    },
    #[error("{file}:{line}:{column}: at {field}: {message}")]
    Json {
        file: String,
        line: usize,
        column: usize,
        field: String,
        message: String,
    },
    #[error("{file}: {place}: {message}")]
    Invalid {
        file: String,
        place: String,
        message: String,
    },
    #[error(transparent)]
    Gltf(#[from] skeleton::mesh::GltfError),
    #[error(transparent)]
    Bvh(#[from] skeleton::bvh::BvhError),
}

pub(crate) fn invalid(
    file: &str,
    place: impl Into<String>,
    message: impl Into<String>,
) -> ExportError {
    ExportError::Invalid {
        file: file.to_owned(),
        place: place.into(),
        message: message.into(),
    }
}

/// Checks that `solutions` is a non-empty sequence of frames with the same actor count and poses
/// matching `body`'s skeleton.
pub(crate) fn check_sequence(
    file: &str,
    body: &SkinnedMesh,
    solutions: &[ShadowSolution],
) -> Result<usize, ExportError> {
    let Some(first) = solutions.first() else {
        return Err(invalid(file, "solutions", "at least one frame"));
    };
    let actors = first.actors.len();
    if actors == 0 {
        return Err(invalid(file, "frame 0: actors", "at least one actor"));
    }
    let joints = body.skeleton.len();
    for (f, s) in solutions.iter().enumerate() {
        if s.actors.len() != actors {
            return Err(invalid(
                file,
                format!("frame {f}: actors"),
                format!("{actors} actors like frame 0, found {}", s.actors.len()),
            ));
        }
        for (a, actor) in s.actors.iter().enumerate() {
            let p = &actor.pose;
            if p.rotations.len() != joints {
                return Err(invalid(
                    file,
                    format!("frame {f}: actor {a}: pose.rotations"),
                    format!(
                        "{joints} rotations (the body's joints), found {}",
                        p.rotations.len()
                    ),
                ));
            }
            if let Some(t) = &p.local_translations
                && t.len() != joints
            {
                return Err(invalid(
                    file,
                    format!("frame {f}: actor {a}: pose.local_translations"),
                    format!("{joints} translations, found {}", t.len()),
                ));
            }
            let finite = p.root_translation.is_finite()
                && p.rotations
                    .iter()
                    .all(|q| q.is_finite() && q.length() > 1e-9)
                && p.local_translations.iter().flatten().all(|t| t.is_finite())
                && actor.world_from_root.rotation.is_finite()
                && actor.world_from_root.rotation.length() > 1e-9
                && actor.world_from_root.translation.is_finite();
            if !finite {
                return Err(invalid(
                    file,
                    format!("frame {f}: actor {a}"),
                    "finite translations and non-zero finite rotations",
                ));
            }
        }
    }
    Ok(actors)
}

/// `world_from_joint` of `actor` (forward kinematics from its `world_from_root`).
pub fn actor_world_from_joint(body: &SkinnedMesh, actor: &PosedActor) -> Vec<RigidTransform> {
    let mut fk = ForwardKinematics::default();
    let root = RigidTransform::new(
        actor.world_from_root.rotation.normalize(),
        actor.world_from_root.translation,
    );
    fk.compute(&body.skeleton, &actor.pose, root);
    fk.world_from_joint
}

/// World positions of `body`'s vertices skinned to `actor` (linear blend skinning).
pub fn posed_vertices(body: &SkinnedMesh, actor: &PosedActor) -> Vec<glam::Vec3> {
    skeleton::skinning::skin(body, &actor_world_from_joint(body, actor))
}
