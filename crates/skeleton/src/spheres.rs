//! Body volume approximated by spheres fitted per bone, for penetration penalties.
//!
//! A bone is a joint → child segment (or joint → end site). Each bone gets `k` spheres spaced
//! along it; a sphere's radius is a percentile of the distances from the segment of the skin
//! vertices nearest to it. A joint with no bone of non-zero length gets one sphere around the
//! centroid of its vertices. Spheres are stored in joint-local coordinates.

use crate::{RigidTransform, Skeleton};
use glam::{DVec3, Vec3};

/// A sphere in world space.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sphere {
    pub center: DVec3,
    pub radius: f64,
}

/// A sphere attached to a joint.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BoneSphere {
    /// Joint whose frame `local_center` is in.
    pub joint: usize,
    /// The bone's end joints, after merging joints that sit on their parent (zero offset);
    /// both equal for a single-joint blob or an end-site bone.
    pub ends: [usize; 2],
    pub local_center: DVec3,
    pub radius: f64,
}

/// All spheres of a body.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct BodySpheres {
    pub spheres: Vec<BoneSphere>,
}

/// Fitting settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SphereFitOptions {
    /// Spheres per bone (at least 1).
    pub spheres_per_bone: usize,
    /// Percentile in `[0, 1]` of vertex-to-segment distances used as radius.
    pub percentile: f64,
}

impl Default for SphereFitOptions {
    fn default() -> Self {
        Self {
            spheres_per_bone: 3,
            percentile: 0.8,
        }
    }
}

#[derive(Debug, thiserror::Error, PartialEq)]
pub enum SphereError {
    #[error("{what} has {got} entries, expected {expected}")]
    Length {
        what: &'static str,
        expected: usize,
        got: usize,
    },
    #[error("vertex {vertex}: dominant joint {joint} is out of range ({joints} joints)")]
    JointIndex {
        vertex: usize,
        joint: usize,
        joints: usize,
    },
}

/// Fits spheres with [`SphereFitOptions::default`]; see [`fit_body_spheres_with`].
pub fn fit_body_spheres(
    skeleton: &Skeleton,
    rest_world_from_joint: &[RigidTransform],
    vertices: &[Vec3],
    dominant_joint: &[usize],
) -> Result<BodySpheres, SphereError> {
    fit_body_spheres_with(
        skeleton,
        rest_world_from_joint,
        vertices,
        dominant_joint,
        &SphereFitOptions::default(),
    )
}

struct Bone {
    start: DVec3,
    end: DVec3,
    ends: [usize; 2],
}

/// Nearest ancestor-or-self of `j` that does not sit on its parent.
fn representative(skeleton: &Skeleton, mut j: usize) -> usize {
    while let (Some(joint), Some(parent)) = (skeleton.joint(j), skeleton.parent(j)) {
        if joint.offset.length() > 1e-9 {
            break;
        }
        j = parent;
    }
    j
}

fn bones_of(skeleton: &Skeleton, rest: &[RigidTransform], j: usize) -> Vec<Bone> {
    let start = rest[j].translation;
    let rep = representative(skeleton, j);
    let mut bones: Vec<Bone> = skeleton
        .children(j)
        .filter(|&c| {
            skeleton
                .joint(c)
                .is_some_and(|cj| cj.offset.length() > 1e-9)
        })
        .map(|c| Bone {
            start,
            end: rest[c].translation,
            ends: [rep, c],
        })
        .collect();
    if let Some(tip) = skeleton.joint(j).and_then(|jj| jj.end_site)
        && tip.length() > 1e-9
    {
        bones.push(Bone {
            start,
            end: rest[j].transform_point(tip),
            ends: [rep, rep],
        });
    }
    bones
}

/// Parameter in `[0, 1]` of the point of segment `[a, b]` closest to `p`, and the distance.
fn segment_closest(a: DVec3, b: DVec3, p: DVec3) -> (f64, f64) {
    let ab = b - a;
    let len2 = ab.length_squared();
    let t = if len2 > 0.0 {
        ((p - a).dot(ab) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (t, (p - (a + ab * t)).length())
}

fn percentile(values: &mut [f64], p: f64) -> Option<f64> {
    if values.is_empty() {
        return None;
    }
    values.sort_by(f64::total_cmp);
    let idx = (p.clamp(0.0, 1.0) * (values.len() - 1) as f64).round() as usize;
    values.get(idx).copied()
}

/// Fits spheres per bone from rest-pose skin `vertices`, each assigned to its
/// `dominant_joint` (e.g. the joint of its largest skin weight).
pub fn fit_body_spheres_with(
    skeleton: &Skeleton,
    rest_world_from_joint: &[RigidTransform],
    vertices: &[Vec3],
    dominant_joint: &[usize],
    options: &SphereFitOptions,
) -> Result<BodySpheres, SphereError> {
    let joints = skeleton.len();
    if rest_world_from_joint.len() != joints {
        return Err(SphereError::Length {
            what: "rest_world_from_joint",
            expected: joints,
            got: rest_world_from_joint.len(),
        });
    }
    if dominant_joint.len() != vertices.len() {
        return Err(SphereError::Length {
            what: "dominant_joint",
            expected: vertices.len(),
            got: dominant_joint.len(),
        });
    }
    let mut per_joint: Vec<Vec<DVec3>> = vec![Vec::new(); joints];
    for (vertex, (v, &j)) in vertices.iter().zip(dominant_joint).enumerate() {
        let slot = per_joint.get_mut(j).ok_or(SphereError::JointIndex {
            vertex,
            joint: j,
            joints,
        })?;
        slot.push(v.as_dvec3());
    }

    let k = options.spheres_per_bone.max(1);
    let mut spheres = Vec::new();
    for (j, points) in per_joint.iter().enumerate() {
        if points.is_empty() {
            continue;
        }
        let joint_from_world = rest_world_from_joint[j].inverse();
        let bones = bones_of(skeleton, rest_world_from_joint, j);
        if bones.is_empty() {
            let centroid = points.iter().copied().sum::<DVec3>() / points.len() as f64;
            let mut d: Vec<f64> = points.iter().map(|p| (*p - centroid).length()).collect();
            if let Some(radius) = percentile(&mut d, options.percentile) {
                let rep = representative(skeleton, j);
                spheres.push(BoneSphere {
                    joint: j,
                    ends: [rep, rep],
                    local_center: joint_from_world.transform_point(centroid),
                    radius,
                });
            }
            continue;
        }
        // Distances per (bone, slice).
        let mut slices: Vec<Vec<Vec<f64>>> = vec![vec![Vec::new(); k]; bones.len()];
        for p in points {
            let nearest = bones
                .iter()
                .enumerate()
                .map(|(bi, b)| (bi, segment_closest(b.start, b.end, *p)))
                .min_by(|x, y| x.1.1.total_cmp(&y.1.1));
            if let Some((bi, (t, d))) = nearest {
                let slice = ((t * k as f64) as usize).min(k - 1);
                slices[bi][slice].push(d);
            }
        }
        for (bone, bone_slices) in bones.iter().zip(&mut slices) {
            let mut all: Vec<f64> = bone_slices.iter().flatten().copied().collect();
            let Some(bone_radius) = percentile(&mut all, options.percentile) else {
                continue;
            };
            for (s, d) in bone_slices.iter_mut().enumerate() {
                let radius = percentile(d, options.percentile).unwrap_or(bone_radius);
                let t = (s as f64 + 0.5) / k as f64;
                let center = bone.start.lerp(bone.end, t);
                spheres.push(BoneSphere {
                    joint: j,
                    ends: bone.ends,
                    local_center: joint_from_world.transform_point(center),
                    radius,
                });
            }
        }
    }
    Ok(BodySpheres { spheres })
}

impl BodySpheres {
    /// World spheres for a posed body (spheres of joints missing from `world_from_joint` are
    /// left out).
    pub fn world(&self, world_from_joint: &[RigidTransform]) -> Vec<Sphere> {
        self.spheres
            .iter()
            .filter_map(|s| {
                world_from_joint.get(s.joint).map(|w| Sphere {
                    center: w.transform_point(s.local_center),
                    radius: s.radius,
                })
            })
            .collect()
    }

    /// Sum of overlaps between spheres of non-adjacent bones (bones sharing an end joint are
    /// skipped) in the posed body.
    pub fn self_penetration(&self, world_from_joint: &[RigidTransform]) -> f64 {
        let placed: Vec<(&BoneSphere, Sphere)> = self
            .spheres
            .iter()
            .filter_map(|s| {
                world_from_joint.get(s.joint).map(|w| {
                    (
                        s,
                        Sphere {
                            center: w.transform_point(s.local_center),
                            radius: s.radius,
                        },
                    )
                })
            })
            .collect();
        let mut total = 0.0;
        for (i, (sa, a)) in placed.iter().enumerate() {
            for (sb, b) in &placed[i + 1..] {
                let adjacent = sa.ends.iter().any(|e| sb.ends.contains(e));
                if !adjacent {
                    total += overlap(a, b);
                }
            }
        }
        total
    }
}

fn overlap(a: &Sphere, b: &Sphere) -> f64 {
    (a.radius + b.radius - (a.center - b.center).length()).max(0.0)
}

/// Sum over all sphere pairs `(a_i, b_j)` of the overlap depth `max(0, r_i + r_j − ‖c_i − c_j‖)`.
pub fn penetration_depth(a: &[Sphere], b: &[Sphere]) -> f64 {
    a.iter()
        .map(|sa| b.iter().map(|sb| overlap(sa, sb)).sum::<f64>())
        .sum()
}
