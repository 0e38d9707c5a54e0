//! Limb swaps: one limb of a solved actor (an arm, a leg or the trunk) takes the configuration
//! the same limb has in a library pose, the rest of the body held. A discrete move of the
//! second refinement (§3.3.2, re-optimize the parts touching mismatches): CMA-ES steps are
//! local, so an arm raised out of the target stays raised when every small move of it uncovers
//! the target before the shadow fits again; a swap jumps there in one evaluation.

use shadow_raster::eval::{MISMATCH_NONE, decode_mismatch};
use shadow_raster::scene::MAX_PARTS;
use skeleton::Skeleton;

use crate::actor::{FREE_JOINTS, ROOT_DIMS};
use crate::casting::library::LibraryPose;

/// The limbs that are swapped, as their free joints (parent first).
pub const LIMBS: [&[&str]; 5] = [
    &["LeftArm", "LeftForeArm"],
    &["RightArm", "RightForeArm"],
    &["LeftUpLeg", "LeftLeg"],
    &["RightUpLeg", "RightLeg"],
    &["LowerBack", "Spine1"],
];

/// Library configurations closer than this (radians, every coordinate) count as one.
const SAME: f64 = 0.05;

/// Elbow bends tried with every library upper arm: axis (in the forearm's frame, before the
/// hinge limit projects it) and angle in degrees.
const ELBOW_BENDS: [(glam::DVec3, f64); 8] = [
    (glam::DVec3::X, 60.0),
    (glam::DVec3::X, 120.0),
    (glam::DVec3::NEG_X, 60.0),
    (glam::DVec3::NEG_X, 120.0),
    (glam::DVec3::Z, 60.0),
    (glam::DVec3::Z, 120.0),
    (glam::DVec3::NEG_Z, 60.0),
    (glam::DVec3::NEG_Z, 120.0),
];

/// Actor coordinates of `joints` (three per free joint, after the root's).
fn coords_of(joints: &[&str]) -> Vec<usize> {
    joints
        .iter()
        .filter_map(|j| FREE_JOINTS.iter().position(|f| f == j))
        .flat_map(|k| (0..3).map(move |c| ROOT_DIMS + 3 * k + c))
        .collect()
}

/// The distinct values `library` gives the actor coordinates `coords`.
fn distinct(library: &[LibraryPose], coords: &[usize]) -> Vec<Vec<f64>> {
    let mut out = Vec::new();
    for pose in library {
        let value: Option<Vec<f64>> = coords
            .iter()
            .map(|&c| {
                c.checked_sub(ROOT_DIMS)
                    .and_then(|j| pose.joints.get(j))
                    .copied()
            })
            .collect();
        if let Some(value) = value {
            push_distinct(&mut out, value);
        }
    }
    out
}

fn push_distinct(out: &mut Vec<Vec<f64>>, value: Vec<f64>) {
    let seen = out
        .iter()
        .any(|v| v.iter().zip(&value).all(|(a, b)| (a - b).abs() < SAME));
    if !seen {
        out.push(value);
    }
}

/// One limb's place in an actor's coordinates and the distinct configurations it takes in
/// the library.
#[derive(Clone, Debug, PartialEq)]
pub struct LimbChoices {
    /// Actor coordinates of the limb's joints (three per joint, after the root's).
    pub coords: Vec<usize>,
    /// Each a value for every entry of `coords`.
    pub configurations: Vec<Vec<f64>>,
}

impl LimbChoices {
    /// The limbs of [`LIMBS`] and their configurations over `library`. The library's arms are
    /// straight, so an arm also takes every library upper-arm configuration with each of
    /// [`ELBOW_BENDS`] at the elbow.
    pub fn of(library: &[LibraryPose]) -> Vec<Self> {
        LIMBS
            .iter()
            .map(|joints| {
                let coords = coords_of(joints);
                let mut configurations = distinct(library, &coords);
                if joints.first().is_some_and(|j| j.ends_with("Arm")) {
                    let upper = distinct(library, coords.get(..3).unwrap_or(&[]));
                    for u in &upper {
                        for b in ELBOW_BENDS {
                            let bend = glam::DQuat::from_axis_angle(b.0, b.1.to_radians())
                                .to_scaled_axis()
                                .to_array();
                            push_distinct(&mut configurations, [u.as_slice(), &bend].concat());
                        }
                    }
                }
                Self {
                    coords,
                    configurations,
                }
            })
            .collect()
    }

    /// `x` with actor `actor`'s limb (of `dims` coordinates per actor) set to configuration
    /// `k`; `None` when either is out of range.
    pub fn swapped(&self, x: &[f64], actor: usize, dims: usize, k: usize) -> Option<Vec<f64>> {
        let value = self.configurations.get(k)?;
        let mut y = x.to_vec();
        for (&c, &v) in self.coords.iter().zip(value) {
            *y.get_mut(actor * dims + c)? = v;
        }
        Some(y)
    }
}

/// The limb (index into [`LIMBS`]) that moves `joint`: the first limb joint on the way up.
pub fn limb_of(skeleton: &Skeleton, joint: usize) -> Option<usize> {
    let mut j = Some(joint);
    while let Some(k) = j {
        let name = skeleton.joint(k).map(|b| b.name.as_str())?;
        if let Some(limb) = LIMBS.iter().position(|l| l.contains(&name)) {
            return Some(limb);
        }
        j = skeleton.parent(k);
    }
    None
}

/// `(actor, limb)` pairs whose parts are nearest to mismatch pixels (either kind) of the
/// mismatch map `mismatch`, most pixels first; pairs near none are left out.
pub fn ranked_by_mismatch(
    skeleton: &Skeleton,
    mismatch: &[u32],
    actors: usize,
) -> Vec<(usize, usize)> {
    let mut count = vec![0u32; actors * LIMBS.len()];
    for &m in mismatch {
        let (class, Some(g)) = decode_mismatch(m) else {
            continue;
        };
        let (a, part) = (g / MAX_PARTS, g % MAX_PARTS);
        if class == MISMATCH_NONE || a >= actors {
            continue;
        }
        if let Some(c) = limb_of(skeleton, part).and_then(|l| count.get_mut(a * LIMBS.len() + l)) {
            *c += 1;
        }
    }
    let mut pairs: Vec<(u32, usize, usize)> = count
        .iter()
        .enumerate()
        .filter(|(_, c)| **c > 0)
        .map(|(k, &c)| (c, k / LIMBS.len(), k % LIMBS.len()))
        .collect();
    pairs.sort_by(|p, q| q.0.cmp(&p.0).then(p.1.cmp(&q.1)).then(p.2.cmp(&q.2)));
    pairs.into_iter().map(|(_, a, l)| (a, l)).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::casting::library::canonical_poses;

    #[test]
    fn every_limb_has_several_distinct_configurations_from_the_library() {
        let library = canonical_poses();
        let limbs = LimbChoices::of(&library);
        assert_eq!(limbs.len(), LIMBS.len());
        for l in &limbs {
            assert_eq!(l.coords.len(), 6);
            // The library spreads, raises and bends arms, lifts and bends legs, leans the trunk.
            assert!(l.configurations.len() >= 4, "{l:?}");
            for (i, a) in l.configurations.iter().enumerate() {
                for b in l.configurations.iter().skip(i + 1) {
                    assert!(a.iter().zip(b).any(|(p, q)| (p - q).abs() >= SAME));
                }
            }
        }
    }

    #[test]
    fn a_swap_changes_only_that_actors_limb() {
        let library = canonical_poses();
        let limbs = LimbChoices::of(&library);
        let dims = ROOT_DIMS + 3 * FREE_JOINTS.len();
        let x: Vec<f64> = (0..2 * dims).map(|k| k as f64 * 1e-3).collect();
        let arm = &limbs[0];
        let y = arm.swapped(&x, 1, dims, 1).unwrap_or_default();
        assert_eq!(y.len(), x.len());
        for (k, (a, b)) in x.iter().zip(&y).enumerate() {
            let in_limb = k >= dims && arm.coords.contains(&(k - dims));
            if in_limb {
                assert_eq!(
                    *b,
                    arm.configurations[1]
                        [arm.coords.iter().position(|&c| c == k - dims).unwrap_or(0)]
                );
            } else {
                assert_eq!(a, b, "coordinate {k}");
            }
        }
        assert!(arm.swapped(&x, 2, dims, 0).is_none());
        assert!(arm.swapped(&x, 0, dims, arm.configurations.len()).is_none());
    }

    #[test]
    fn limbs_are_ranked_by_their_mismatch_pixels() {
        use shadow_raster::eval::{MISMATCH_SHADOW_ONLY, MISMATCH_TARGET_ONLY};
        let path = skeleton::data::test_assets_dir().join("body/makehuman_cmu_mb.glb");
        let body = skeleton::mesh::load_gltf(&path).unwrap_or_else(|e| panic!("{e}"));
        let skel = &body.skeleton;
        let joint = |n: &str| skel.find(n).unwrap_or(usize::MAX);
        assert_eq!(limb_of(skel, joint("LeftHand")), Some(0));
        assert_eq!(limb_of(skel, joint("RightFoot")), Some(3));
        assert_eq!(limb_of(skel, joint("Head")), Some(4));
        assert_eq!(limb_of(skel, joint("Hips")), None);
        let code = |actor: usize, j: &str, class: u32| {
            (((actor * MAX_PARTS + joint(j)) as u32 + 1) << 2) | class
        };
        let mut map = vec![MISMATCH_NONE; 20];
        map[..5].fill(code(1, "LeftHand", MISMATCH_SHADOW_ONLY));
        map[5..7].fill(code(0, "RightFoot", MISMATCH_TARGET_ONLY));
        map[7] = code(0, "Hips", MISMATCH_TARGET_ONLY);
        // Matched pixels carry their part too but are no mismatch.
        map[8..15].fill(code(0, "LeftArm", MISMATCH_NONE));
        assert_eq!(ranked_by_mismatch(skel, &map, 2), vec![(1, 0), (0, 3)]);
        // An actor beyond the count is ignored.
        assert_eq!(ranked_by_mismatch(skel, &map, 1), vec![(0, 3)]);
    }
}
