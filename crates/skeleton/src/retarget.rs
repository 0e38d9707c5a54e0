//! Retargeting a motion onto another skeleton with a different rest pose (e.g. a CMU T-pose
//! onto the body's A-pose).
//!
//! Joints are matched by canonical name ([`crate::convention`]). For each matched joint a rest
//! correction `A` is found that turns the target's rest bone direction onto the source's; the
//! target's world rotation is then `W_source * A`, so world bone directions follow the source.
//! The root translation is scaled by the ratio of rest hip heights.

use crate::convention::{Convention, canonical_name};
use crate::{ForwardKinematics, Motion, Pose, RigidTransform, Skeleton};
use glam::{DMat3, DQuat, DVec3};

#[derive(Debug, thiserror::Error, PartialEq)]
pub enum RetargetError {
    #[error("target root '{target_root}' has no joint of the same canonical name in the source")]
    RootNotMatched { target_root: String },
    #[error("source skeleton has no frames")]
    NoFrames,
}

/// For each target joint, the matching source joint (by canonical name, else by exact name).
pub fn match_joints(source: &Skeleton, target: &Skeleton) -> Vec<Option<usize>> {
    let cs = Convention::detect(source);
    let ct = Convention::detect(target);
    let source_names: Vec<Option<&'static str>> = source
        .joints()
        .iter()
        .map(|j| canonical_name(cs, &j.name))
        .collect();
    target
        .joints()
        .iter()
        .map(|jt| match canonical_name(ct, &jt.name) {
            Some(c) => source_names.iter().position(|&s| s == Some(c)),
            None => source.find(&jt.name),
        })
        .collect()
}

fn rest_positions(skeleton: &Skeleton) -> Vec<DVec3> {
    crate::joint_positions(skeleton, &Pose::identity(skeleton.len()))
}

/// Rest height of the root above the lowest joint or end site.
pub fn hip_height(skeleton: &Skeleton) -> f64 {
    let p = rest_positions(skeleton);
    let mut lowest = f64::INFINITY;
    for (j, joint) in skeleton.joints().iter().enumerate() {
        if let Some(&pj) = p.get(j) {
            lowest = lowest.min(pj.y);
            if let Some(site) = joint.end_site {
                lowest = lowest.min(pj.y + site.y);
            }
        }
    }
    p.first().map_or(0.0, |root| root.y - lowest)
}

/// Orthonormal frame with first axis `a` and second axis in the plane of `a` and `b`.
fn frame(a: DVec3, b: DVec3) -> Option<DMat3> {
    let x = a.try_normalize()?;
    let z = x.cross(b).try_normalize()?;
    Some(DMat3::from_cols(x, z.cross(x), z))
}

/// Rest correction for target joint `jt`: rotation taking target rest bone directions to the
/// corresponding source rest directions (identity when no direction is defined).
fn rest_correction(
    source: &Skeleton,
    target: &Skeleton,
    matches: &[Option<usize>],
    ps: &[DVec3],
    pt: &[DVec3],
    jt: usize,
    js: usize,
) -> DQuat {
    let scale_t = 1e-9 * (1.0 + pt.iter().map(|p| p.length()).fold(0.0, f64::max));
    let scale_s = 1e-9 * (1.0 + ps.iter().map(|p| p.length()).fold(0.0, f64::max));
    let (Some(&pjt), Some(&pjs)) = (pt.get(jt), ps.get(js)) else {
        return DQuat::IDENTITY;
    };
    let mut pairs: Vec<(DVec3, DVec3)> = target
        .children(jt)
        .filter_map(|ct| {
            let cs = matches.get(ct).copied().flatten()?;
            let dt = *pt.get(ct)? - pjt;
            let ds = *ps.get(cs)? - pjs;
            (dt.length() > scale_t && ds.length() > scale_s).then_some((dt, ds))
        })
        .collect();
    if pairs.is_empty()
        && let (Some(et), Some(es)) = (
            target.joint(jt).and_then(|j| j.end_site),
            source.joint(js).and_then(|j| j.end_site),
        )
        && et.length() > scale_t
        && es.length() > scale_s
    {
        pairs.push((et, es));
    }
    match pairs.as_slice() {
        [] => DQuat::IDENTITY,
        [(dt, ds)] => DQuat::from_rotation_arc(dt.normalize(), ds.normalize()),
        [(dt0, ds0), (dt1, ds1), ..] => match (frame(*dt0, *dt1), frame(*ds0, *ds1)) {
            (Some(ft), Some(fs)) => DQuat::from_mat3(&(fs * ft.transpose())).normalize(),
            _ => DQuat::from_rotation_arc(dt0.normalize(), ds0.normalize()),
        },
    }
}

/// Retargets `source` onto `target` (rest pose = identity rotations with `target` offsets).
pub fn retarget(source: &Motion, target: &Skeleton) -> Result<Motion, RetargetError> {
    if source.poses.is_empty() {
        return Err(RetargetError::NoFrames);
    }
    let matches = match_joints(&source.skeleton, target);
    let Some(root_source) = matches.first().copied().flatten() else {
        return Err(RetargetError::RootNotMatched {
            target_root: target.joint(0).map(|j| j.name.clone()).unwrap_or_default(),
        });
    };
    let ps = rest_positions(&source.skeleton);
    let pt = rest_positions(target);
    let correction: Vec<DQuat> = matches
        .iter()
        .enumerate()
        .map(|(jt, m)| match m {
            Some(js) => rest_correction(&source.skeleton, target, &matches, &ps, &pt, jt, *js),
            None => DQuat::IDENTITY,
        })
        .collect();
    let hs = hip_height(&source.skeleton);
    let ratio = if hs > 0.0 {
        hip_height(target) / hs
    } else {
        1.0
    };
    let target_root_offset = target.joint(0).map_or(DVec3::ZERO, |j| j.offset);
    let mut fk = ForwardKinematics::default();
    let mut world = vec![DQuat::IDENTITY; target.len()];
    let poses = source
        .poses
        .iter()
        .map(|pose| {
            fk.compute(&source.skeleton, pose, RigidTransform::IDENTITY);
            let ws = &fk.world_from_joint;
            let mut rotations = Vec::with_capacity(target.len());
            for (jt, joint) in target.joints().iter().enumerate() {
                let parent_world = joint
                    .parent
                    .and_then(|p| world.get(p).copied())
                    .unwrap_or(DQuat::IDENTITY);
                let w = match matches.get(jt).copied().flatten().and_then(|js| ws.get(js)) {
                    Some(t) => {
                        (t.rotation * correction.get(jt).copied().unwrap_or_default()).normalize()
                    }
                    None => parent_world,
                };
                if let Some(slot) = world.get_mut(jt) {
                    *slot = w;
                }
                rotations.push((parent_world.conjugate() * w).normalize());
            }
            let root_world = ws.get(root_source).map_or(DVec3::ZERO, |t| t.translation);
            Pose {
                root_translation: root_world * ratio - target_root_offset,
                rotations,
                local_translations: None,
            }
        })
        .collect();
    Ok(Motion {
        skeleton: target.clone(),
        poses,
        frame_time: source.frame_time,
    })
}
