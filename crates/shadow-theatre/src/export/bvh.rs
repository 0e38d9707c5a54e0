//! One BVH file per actor, with the actor's `world_from_root` baked into the root channels.

use super::{ExportError, ShadowSolution, check_sequence, invalid};
use skeleton::bvh::{BvhWriteOptions, write_bvh_file};
use skeleton::mesh::SkinnedMesh;
use skeleton::{Motion, Pose, RigidTransform};
use std::path::{Path, PathBuf};

/// `pose` re-expressed in world space: root rotation `R_w q0`, root translation so that
/// `offset0 + t' = R_w (offset0 + t) + t_w` (the root joint lands where FK from
/// `world_from_root` puts it).
fn bake_root(body: &SkinnedMesh, pose: &Pose, world_from_root: RigidTransform) -> Pose {
    let offset0 = body
        .skeleton
        .joint(0)
        .map_or(glam::DVec3::ZERO, |j| j.offset);
    let w = RigidTransform::new(
        world_from_root.rotation.normalize(),
        world_from_root.translation,
    );
    let mut out = pose.clone();
    if let Some(q0) = out.rotations.first_mut() {
        *q0 = (w.rotation * *q0).normalize();
    }
    out.root_translation = w.transform_point(offset0 + pose.root_translation) - offset0;
    out
}

/// The motion of actor `actor` over `solutions` on `body.skeleton`, world root baked in.
pub fn solution_motion(
    body: &SkinnedMesh,
    solutions: &[ShadowSolution],
    actor: usize,
    frame_time: f64,
) -> Result<Motion, ExportError> {
    let actors = check_sequence("solution", body, solutions)?;
    if actor >= actors {
        return Err(invalid(
            "solution",
            "actor",
            format!("an actor index below {actors}, found {actor}"),
        ));
    }
    if !(frame_time > 0.0 && frame_time.is_finite()) {
        return Err(invalid(
            "solution",
            "frame_time",
            format!("a positive frame time, found {frame_time}"),
        ));
    }
    let poses = solutions
        .iter()
        .map(|s| {
            let a = &s.actors[actor];
            bake_root(body, &a.pose, a.world_from_root)
        })
        .collect();
    Ok(Motion {
        skeleton: body.skeleton.clone(),
        poses,
        frame_time,
    })
}

/// Writes `dir/actor{N}.bvh` for every actor (metres, Y up, one frame per solution) and returns
/// the paths.
pub fn export_bvh(
    dir: &Path,
    body: &SkinnedMesh,
    solutions: &[ShadowSolution],
    frame_time: f64,
) -> Result<Vec<PathBuf>, ExportError> {
    let actors = check_sequence(&dir.display().to_string(), body, solutions)?;
    std::fs::create_dir_all(dir).map_err(|source| ExportError::Write {
        file: dir.display().to_string(),
        source,
    })?;
    let mut paths = Vec::with_capacity(actors);
    for a in 0..actors {
        let motion = solution_motion(body, solutions, a, frame_time)?;
        let path = dir.join(format!("actor{a}.bvh"));
        write_bvh_file(&path, &motion, &BvhWriteOptions::default())?;
        paths.push(path);
    }
    Ok(paths)
}
