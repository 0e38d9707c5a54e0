//! Skeleton naming conventions and the mapping onto the canonical 31-joint skeleton (the joint
//! names of the CC0 body `makehuman_cmu_mb.glb`: CMU MotionBuilder-friendly names with
//! `LeftHandFinger1`/`RightHandFinger1`).
//!
//! Joints a convention has no canonical name for are dropped by [`to_canonical`]; their local
//! transforms are folded into their kept descendants so kept joints keep their world placement.

use crate::{Joint, Motion, Pose, RigidTransform, Skeleton, SkeletonError};
use glam::DVec3;

/// The canonical joint names, parents before children.
pub const CANONICAL_JOINTS: [&str; 31] = [
    "Hips",
    "LHipJoint",
    "LeftUpLeg",
    "LeftLeg",
    "LeftFoot",
    "LeftToeBase",
    "RHipJoint",
    "RightUpLeg",
    "RightLeg",
    "RightFoot",
    "RightToeBase",
    "LowerBack",
    "Spine",
    "Spine1",
    "Neck",
    "Neck1",
    "Head",
    "LeftShoulder",
    "LeftArm",
    "LeftForeArm",
    "LeftHand",
    "LeftFingerBase",
    "LeftHandFinger1",
    "LThumb",
    "RightShoulder",
    "RightArm",
    "RightForeArm",
    "RightHand",
    "RightFingerBase",
    "RightHandFinger1",
    "RThumb",
];

/// CMU length unit: ASF `length 0.45` means one unit is 1/0.45 inch.
pub const CMU_METRES_PER_UNIT: f64 = 0.0254 / 0.45;

/// Which joint naming a skeleton follows.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Convention {
    /// Hahne's MotionBuilder-friendly BVH, 2008 release (`LFingers`), and the canonical names.
    CmuMotionBuilder2008,
    /// The 2010 release (`LeftHandIndex1`).
    CmuMotionBuilder2010,
    /// The Daz-friendly 43-joint conversion (`hip`, `abdomen`, `lShldr`, …).
    CmuDaz,
    /// Original CMU ASF bone names (`lfemur`, `lhumerus`, …), as in ASF files and raw BVH.
    CmuRaw,
    /// Classic 21-joint Biovision (`LeftCollar`, `LeftElbow`, …).
    Biovision,
    Unknown,
}

impl Convention {
    /// Decides by characteristic joint names.
    pub fn detect(skeleton: &Skeleton) -> Convention {
        let has = |n: &str| skeleton.find(n).is_some();
        if has("LeftCollar") || has("LeftElbow") {
            Convention::Biovision
        } else if has("lShldr") || has("abdomen") {
            Convention::CmuDaz
        } else if has("lfemur") || has("lhumerus") {
            Convention::CmuRaw
        } else if has("LeftHandIndex1") {
            Convention::CmuMotionBuilder2010
        } else if has("LFingers") || has("LeftHandFinger1") || (has("Hips") && has("LeftUpLeg")) {
            Convention::CmuMotionBuilder2008
        } else {
            Convention::Unknown
        }
    }
}

fn canonical(name: &str) -> Option<&'static str> {
    CANONICAL_JOINTS.iter().copied().find(|&c| c == name)
}

/// The canonical name of `joint_name` under `convention`, if it has one.
pub fn canonical_name(convention: Convention, joint_name: &str) -> Option<&'static str> {
    let mapped = match convention {
        Convention::CmuMotionBuilder2008 => match joint_name {
            "LFingers" => Some("LeftHandFinger1"),
            "RFingers" => Some("RightHandFinger1"),
            _ => None,
        },
        Convention::CmuMotionBuilder2010 => match joint_name {
            "LeftHandIndex1" => Some("LeftHandFinger1"),
            "RightHandIndex1" => Some("RightHandFinger1"),
            _ => None,
        },
        Convention::CmuRaw => Some(match joint_name {
            "root" | "hip" => "Hips",
            "lhipjoint" => "LHipJoint",
            "lfemur" => "LeftUpLeg",
            "ltibia" => "LeftLeg",
            "lfoot" => "LeftFoot",
            "ltoes" => "LeftToeBase",
            "rhipjoint" => "RHipJoint",
            "rfemur" => "RightUpLeg",
            "rtibia" => "RightLeg",
            "rfoot" => "RightFoot",
            "rtoes" => "RightToeBase",
            "lowerback" => "LowerBack",
            "upperback" => "Spine",
            "thorax" => "Spine1",
            "lowerneck" => "Neck",
            "upperneck" => "Neck1",
            "head" => "Head",
            "lclavicle" => "LeftShoulder",
            "lhumerus" => "LeftArm",
            "lradius" => "LeftForeArm",
            "lwrist" => "LeftHand",
            "lhand" => "LeftFingerBase",
            "lfingers" => "LeftHandFinger1",
            "lthumb" => "LThumb",
            "rclavicle" => "RightShoulder",
            "rhumerus" => "RightArm",
            "rradius" => "RightForeArm",
            "rwrist" => "RightHand",
            "rhand" => "RightFingerBase",
            "rfingers" => "RightHandFinger1",
            "rthumb" => "RThumb",
            _ => return None,
        }),
        // Daz has one abdomen and one chest joint where the canonical spine has three; they map
        // to Spine and Spine1 (LowerBack and Neck1 are absent). Eyes and second finger
        // joints have no canonical counterpart and are dropped.
        Convention::CmuDaz => Some(match joint_name {
            "hip" => "Hips",
            "abdomen" => "Spine",
            "chest" => "Spine1",
            "neck" => "Neck",
            "head" => "Head",
            "lCollar" => "LeftShoulder",
            "lShldr" => "LeftArm",
            "lForeArm" => "LeftForeArm",
            "lHand" => "LeftHand",
            "lThumb1" => "LThumb",
            "lIndex1" => "LeftHandFinger1",
            "rCollar" => "RightShoulder",
            "rShldr" => "RightArm",
            "rForeArm" => "RightForeArm",
            "rHand" => "RightHand",
            "rThumb1" => "RThumb",
            "rIndex1" => "RightHandFinger1",
            "lButtock" => "LHipJoint",
            "lThigh" => "LeftUpLeg",
            "lShin" => "LeftLeg",
            "lFoot" => "LeftFoot",
            "rButtock" => "RHipJoint",
            "rThigh" => "RightUpLeg",
            "rShin" => "RightLeg",
            "rFoot" => "RightFoot",
            _ => return None,
        }),
        Convention::Biovision => Some(match joint_name {
            "Hips" => "Hips",
            "Ab" => "Spine",
            "Chest" => "Spine1",
            "Neck" => "Neck",
            "Head" => "Head",
            "LeftCollar" => "LeftShoulder",
            "LeftShoulder" => "LeftArm",
            "LeftElbow" => "LeftForeArm",
            "LeftWrist" => "LeftHand",
            "RightCollar" => "RightShoulder",
            "RightShoulder" => "RightArm",
            "RightElbow" => "RightForeArm",
            "RightWrist" => "RightHand",
            "LeftHip" => "LeftUpLeg",
            "LeftKnee" => "LeftLeg",
            "LeftAnkle" => "LeftFoot",
            "LeftToes" => "LeftToeBase",
            "RightHip" => "RightUpLeg",
            "RightKnee" => "RightLeg",
            "RightAnkle" => "RightFoot",
            "RightToes" => "RightToeBase",
            _ => return None,
        }),
        Convention::Unknown => None,
    };
    match convention {
        Convention::CmuMotionBuilder2008
        | Convention::CmuMotionBuilder2010
        | Convention::Unknown => mapped.or_else(|| canonical(joint_name)),
        _ => mapped,
    }
}

/// Rest height: vertical extent of joints and end sites at the rest pose.
pub fn rest_height(skeleton: &Skeleton) -> f64 {
    let world = crate::joint_positions(skeleton, &Pose::identity(skeleton.len()));
    let mut ys: Vec<f64> = world.iter().map(|p| p.y).collect();
    for (j, joint) in skeleton.joints().iter().enumerate() {
        if let (Some(site), Some(p)) = (joint.end_site, world.get(j)) {
            ys.push(p.y + site.y);
        }
    }
    let lo = ys.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = ys.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    if hi >= lo { hi - lo } else { 0.0 }
}

/// Metres per skeleton unit. CMU conventions use [`CMU_METRES_PER_UNIT`] (≈ 0.0564); otherwise
/// the unit is guessed from the rest height of a human figure: 0.5–3 → metres, 20–50 → CMU
/// units, 50–100 → inches, 100–300 → centimetres, 500–3000 → millimetres (else metres).
pub fn metres_per_unit(skeleton: &Skeleton, convention: Convention) -> f64 {
    match convention {
        Convention::CmuMotionBuilder2008
        | Convention::CmuMotionBuilder2010
        | Convention::CmuRaw
            if (20.0..50.0).contains(&rest_height(skeleton)) =>
        {
            CMU_METRES_PER_UNIT
        }
        _ => {
            let h = rest_height(skeleton);
            if (0.5..=3.0).contains(&h) {
                1.0
            } else if (20.0..50.0).contains(&h) {
                CMU_METRES_PER_UNIT
            } else if (50.0..100.0).contains(&h) {
                0.0254
            } else if (100.0..=300.0).contains(&h) {
                0.01
            } else if (500.0..=3000.0).contains(&h) {
                0.001
            } else {
                1.0
            }
        }
    }
}

#[derive(Debug, thiserror::Error, PartialEq)]
pub enum ConventionError {
    #[error("root joint '{name}' has no canonical name under convention {convention:?}")]
    RootNotMapped {
        name: String,
        convention: Convention,
    },
    #[error("joints '{first}' and '{second}' both map to canonical '{canonical}'")]
    Duplicate {
        canonical: &'static str,
        first: String,
        second: String,
    },
    #[error("canonical skeleton is invalid: {0}")]
    Skeleton(#[from] SkeletonError),
}

/// The motion in metres, its unit decided by [`metres_per_unit`] for its detected convention.
pub fn to_metres(motion: &Motion) -> Motion {
    let convention = Convention::detect(&motion.skeleton);
    motion.scaled(metres_per_unit(&motion.skeleton, convention))
}

/// Renames `motion`'s joints to canonical names (by the detected convention) and drops joints
/// without one, folding their local transforms into kept descendants.
pub fn to_canonical(motion: &Motion) -> Result<Motion, ConventionError> {
    let convention = Convention::detect(&motion.skeleton);
    let names: Vec<Option<&'static str>> = motion
        .skeleton
        .joints()
        .iter()
        .map(|j| canonical_name(convention, &j.name))
        .collect();
    fold_joints(motion, &names, convention)
}

/// Keeps joints with `Some(name)` (renamed), folding dropped joints into their descendants.
pub fn fold_joints(
    motion: &Motion,
    names: &[Option<&'static str>],
    convention: Convention,
) -> Result<Motion, ConventionError> {
    let skel = &motion.skeleton;
    let root = skel.joint(0).map(|j| j.name.clone()).unwrap_or_default();
    if names.first().copied().flatten().is_none() {
        return Err(ConventionError::RootNotMapped {
            name: root,
            convention,
        });
    }
    let kept: Vec<usize> = (0..skel.len())
        .filter(|&j| names.get(j).copied().flatten().is_some())
        .collect();
    for (a, &ja) in kept.iter().enumerate() {
        for &jb in kept.iter().skip(a + 1) {
            let (na, nb) = (
                names.get(ja).copied().flatten(),
                names.get(jb).copied().flatten(),
            );
            if let (Some(na), Some(nb)) = (na, nb)
                && na == nb
            {
                return Err(ConventionError::Duplicate {
                    canonical: na,
                    first: skel.joint(ja).map(|j| j.name.clone()).unwrap_or_default(),
                    second: skel.joint(jb).map(|j| j.name.clone()).unwrap_or_default(),
                });
            }
        }
    }
    let mut new_index = vec![None; skel.len()];
    for (k, &j) in kept.iter().enumerate() {
        new_index[j] = Some(k);
    }
    // Path of dropped joints from the nearest kept ancestor down to (excluding) each kept joint.
    let mut kept_parent = Vec::with_capacity(kept.len());
    let mut dropped_path: Vec<Vec<usize>> = Vec::with_capacity(kept.len());
    for &j in &kept {
        let mut path = Vec::new();
        let mut cursor = skel.parent(j);
        while let Some(p) = cursor {
            if new_index.get(p).copied().flatten().is_some() {
                break;
            }
            path.push(p);
            cursor = skel.parent(p);
        }
        path.reverse();
        kept_parent.push(cursor.and_then(|p| new_index.get(p).copied().flatten()));
        dropped_path.push(path);
    }
    let joints: Vec<Joint> = kept
        .iter()
        .enumerate()
        .map(|(k, &j)| {
            let joint = skel.joint(j).cloned().unwrap_or(Joint {
                name: String::new(),
                parent: None,
                offset: DVec3::ZERO,
                end_site: None,
            });
            let offset = dropped_path[k]
                .iter()
                .filter_map(|&d| skel.joint(d).map(|jd| jd.offset))
                .sum::<DVec3>()
                + joint.offset;
            let has_kept_child = skel
                .children(j)
                .any(|c| new_index.get(c).copied().flatten().is_some());
            let end_site = joint.end_site.or_else(|| {
                (!has_kept_child)
                    .then(|| {
                        skel.children(j)
                            .next()
                            .and_then(|c| skel.joint(c))
                            .map(|c| c.offset)
                    })
                    .flatten()
            });
            Joint {
                name: names
                    .get(j)
                    .copied()
                    .flatten()
                    .unwrap_or_default()
                    .to_string(),
                parent: kept_parent[k],
                offset,
                end_site,
            }
        })
        .collect();
    let skeleton = Skeleton::new(joints)?;
    let local = |pose: &Pose, j: usize| {
        RigidTransform::new(
            pose.rotations.get(j).copied().unwrap_or_default(),
            pose.local_translation(skel, j),
        )
    };
    let mut any_moved = false;
    let mut poses = Vec::with_capacity(motion.poses.len());
    for pose in &motion.poses {
        let mut rotations = Vec::with_capacity(kept.len());
        let mut translations = Vec::with_capacity(kept.len());
        for (k, &j) in kept.iter().enumerate() {
            let folded = dropped_path[k]
                .iter()
                .fold(RigidTransform::IDENTITY, |acc, &d| acc * local(pose, d))
                * local(pose, j);
            rotations.push(folded.rotation);
            let rest = skeleton.joint(k).map_or(DVec3::ZERO, |jt| jt.offset);
            if k > 0 && (folded.translation - rest).length() > 1e-12 * (1.0 + rest.length()) {
                any_moved = true;
            }
            translations.push(folded.translation);
        }
        poses.push((pose.root_translation, rotations, translations));
    }
    let poses = poses
        .into_iter()
        .map(|(root_translation, rotations, translations)| Pose {
            root_translation,
            rotations,
            local_translations: any_moved.then_some(translations),
        })
        .collect();
    Ok(Motion {
        skeleton,
        poses,
        frame_time: motion.frame_time,
    })
}
