//! The solution JSON: the stage, per actor a pose (root translation, `[x, y, z, w]` joint
//! quaternions, optional local translations) and `world_from_root` (rotation quaternion +
//! translation), the energy terms, per-actor shadow areas and the IoU.

use super::{ExportError, PosedActor, ShadowSolution};
use glam::{DQuat, DVec3};
use serde::{Deserialize, Serialize};
use shadow_raster::stage::Stage;
use skeleton::{Pose, RigidTransform};
use std::collections::BTreeMap;
use std::path::Path;

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct PoseJson {
    root_translation: [f64; 3],
    /// Per joint `[x, y, z, w]`.
    rotations: Vec<[f64; 4]>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    local_translations: Option<Vec<[f64; 3]>>,
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct TransformJson {
    /// `[x, y, z, w]`.
    rotation: [f64; 4],
    translation: [f64; 3],
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct ActorJson {
    pose: PoseJson,
    world_from_root: TransformJson,
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct SolutionJson {
    stage: Stage,
    actors: Vec<ActorJson>,
    #[serde(default)]
    energies: BTreeMap<String, f64>,
    #[serde(default)]
    actor_shadow_area: Vec<u32>,
    iou: f64,
}

fn quat(q: [f64; 4]) -> DQuat {
    DQuat::from_xyzw(q[0], q[1], q[2], q[3])
}

fn to_json(s: &ShadowSolution) -> SolutionJson {
    SolutionJson {
        stage: s.stage.clone(),
        actors: s
            .actors
            .iter()
            .map(|a| ActorJson {
                pose: PoseJson {
                    root_translation: a.pose.root_translation.to_array(),
                    rotations: a.pose.rotations.iter().map(|q| q.to_array()).collect(),
                    local_translations: a
                        .pose
                        .local_translations
                        .as_ref()
                        .map(|t| t.iter().map(|v| v.to_array()).collect()),
                },
                world_from_root: TransformJson {
                    rotation: a.world_from_root.rotation.to_array(),
                    translation: a.world_from_root.translation.to_array(),
                },
            })
            .collect(),
        energies: s.energies.clone(),
        actor_shadow_area: s.actor_shadow_area.clone(),
        iou: s.iou,
    }
}

fn from_json(j: SolutionJson, file: &str) -> Result<ShadowSolution, ExportError> {
    j.stage
        .validate(file)
        .map_err(|e| super::invalid(file, "stage", e.to_string()))?;
    if !j.actor_shadow_area.is_empty() && j.actor_shadow_area.len() != j.actors.len() {
        return Err(super::invalid(
            file,
            "actor_shadow_area",
            format!(
                "one area per actor ({}), found {}",
                j.actors.len(),
                j.actor_shadow_area.len()
            ),
        ));
    }
    let mut actors = Vec::with_capacity(j.actors.len());
    for (a, actor) in j.actors.into_iter().enumerate() {
        if let Some(k) = actor
            .pose
            .rotations
            .iter()
            .position(|q| !quat(*q).is_finite() || quat(*q).length() < 1e-9)
        {
            return Err(super::invalid(
                file,
                format!("actors[{a}].pose.rotations[{k}]"),
                "a finite non-zero quaternion [x, y, z, w]",
            ));
        }
        let r = quat(actor.world_from_root.rotation);
        if !r.is_finite() || r.length() < 1e-9 {
            return Err(super::invalid(
                file,
                format!("actors[{a}].world_from_root.rotation"),
                "a finite non-zero quaternion [x, y, z, w]",
            ));
        }
        actors.push(PosedActor {
            pose: Pose {
                root_translation: DVec3::from_array(actor.pose.root_translation),
                rotations: actor
                    .pose
                    .rotations
                    .iter()
                    .map(|q| quat(*q).normalize())
                    .collect(),
                local_translations: actor
                    .pose
                    .local_translations
                    .map(|t| t.into_iter().map(DVec3::from_array).collect()),
            },
            world_from_root: RigidTransform::new(
                r.normalize(),
                DVec3::from_array(actor.world_from_root.translation),
            ),
        });
    }
    Ok(ShadowSolution {
        stage: j.stage,
        actors,
        energies: j.energies,
        actor_shadow_area: j.actor_shadow_area,
        iou: j.iou,
    })
}

/// Writes `s` as pretty JSON, atomically.
pub fn write_solution_json(path: &Path, s: &ShadowSolution) -> Result<(), ExportError> {
    let file = path.display().to_string();
    let text = serde_json::to_string_pretty(&to_json(s)).map_err(|e| ExportError::Json {
        file: file.clone(),
        line: 0,
        column: 0,
        field: "(root)".into(),
        message: e.to_string(),
    })?;
    skeleton::atomic::write_atomic(path, text.as_bytes())
        .map_err(|source| ExportError::Write { file, source })
}

/// Parses solution JSON `text` (named `file` in errors); errors give the line, column and JSON
/// path of the offending field.
pub fn parse_solution_json(text: &str, file: &str) -> Result<ShadowSolution, ExportError> {
    let de = &mut serde_json::Deserializer::from_str(text);
    let parsed: SolutionJson = serde_path_to_error::deserialize(de).map_err(|e| {
        let field = e.path().to_string();
        let inner = e.into_inner();
        ExportError::Json {
            file: file.to_owned(),
            line: inner.line(),
            column: inner.column(),
            field,
            message: inner.to_string(),
        }
    })?;
    from_json(parsed, file)
}

/// Reads a solution written by [`write_solution_json`].
pub fn read_solution_json(path: &Path) -> Result<ShadowSolution, ExportError> {
    let file = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|source| ExportError::Read {
        file: file.clone(),
        source,
    })?;
    parse_solution_json(&text, &file)
}
