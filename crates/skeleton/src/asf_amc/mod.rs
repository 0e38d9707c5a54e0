//! CMU/Acclaim ASF skeleton + AMC motion import.
//!
//! The skeleton is built the way the CMU BVH conversions place joints: one joint per bone at the
//! bone's start (its parent's tip), plus the root; a leaf bone's tip becomes its `End Site`.
//! Offsets are world-aligned (`direction * length`), so a bone's local rotation is
//! `C * M * C⁻¹`, with `C` the bone's `axis` rotation and `M` its AMC dof rotation.
//! Lengths stay in the file's unit, `1/length` inches (CMU: `length 0.45`, the same numbers
//! as the CMU BVH files); [`AsfAmcImport::length_unit_metres`] converts to metres.

mod amc;
mod asf;
mod error;
mod lines;

pub use amc::{Amc, AmcFrame, parse_amc};
pub use asf::{Asf, AsfBone, AsfRoot, AsfUnits, parse_asf};
pub use error::AsfAmcError;

use crate::bvh::text::utf8_text;
use crate::euler::{Axis, RotationOrder};
use crate::{Joint, Motion, Pose, Skeleton};
use glam::{DQuat, DVec3};
use std::collections::HashMap;
use std::path::Path;

/// CMU AMC files carry no frame rate; the database was captured at 120 fps.
pub const AMC_DEFAULT_FPS: f64 = 120.0;

/// One degree of freedom of an ASF bone or the root.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Dof {
    Rx,
    Ry,
    Rz,
    Tx,
    Ty,
    Tz,
    /// Length change along the bone direction.
    L,
}

impl Dof {
    pub fn parse(token: &str) -> Option<Self> {
        Some(match token.to_ascii_lowercase().as_str() {
            "rx" => Dof::Rx,
            "ry" => Dof::Ry,
            "rz" => Dof::Rz,
            "tx" => Dof::Tx,
            "ty" => Dof::Ty,
            "tz" => Dof::Tz,
            "l" => Dof::L,
            _ => return None,
        })
    }
}

/// Result of [`read_asf_amc`].
#[derive(Clone, Debug, PartialEq)]
pub struct AsfAmcImport {
    pub motion: Motion,
    pub warnings: Vec<String>,
    /// Metres per skeleton length unit: `0.0254 / length` (CMU ≈ 0.05644).
    pub length_unit_metres: f64,
}

/// Reads an ASF skeleton and an AMC motion.
pub fn read_asf_amc(asf: &Path, amc: &Path) -> Result<AsfAmcImport, AsfAmcError> {
    let read = |path: &Path| -> Result<String, AsfAmcError> {
        let bytes = std::fs::read(path).map_err(|err| AsfAmcError::Read {
            path: path.to_path_buf(),
            err,
        })?;
        utf8_text(&bytes)
            .map(str::to_string)
            .map_err(|e| AsfAmcError::InvalidUtf8 {
                file: path.display().to_string(),
                offset: e.offset,
                line: e.line,
                column: e.column,
            })
    };
    let asf_name = asf.display().to_string();
    let amc_name = amc.display().to_string();
    let parsed_asf = parse_asf(&read(asf)?, &asf_name)?;
    let parsed_amc = parse_amc(&read(amc)?, &amc_name, &parsed_asf)?;
    asf_amc_motion(&parsed_asf, &parsed_amc, &asf_name, &amc_name)
}

/// Parses ASF and AMC text (e.g. for fuzzing) into a motion.
pub fn parse_asf_amc(
    asf: &str,
    amc: &str,
    asf_source: &str,
    amc_source: &str,
) -> Result<AsfAmcImport, AsfAmcError> {
    let parsed_asf = parse_asf(asf, asf_source)?;
    let parsed_amc = parse_amc(amc, amc_source, &parsed_asf)?;
    asf_amc_motion(&parsed_asf, &parsed_amc, asf_source, amc_source)
}

/// Skeleton of an ASF (joint 0 = `root`, then bones depth-first) and, per segment
/// (0 = root, `k + 1` = `asf.bones[k]`), its joint index.
pub fn asf_skeleton(asf: &Asf, source: &str) -> Result<(Skeleton, Vec<usize>), AsfAmcError> {
    let mut index: HashMap<&str, usize> = HashMap::new();
    index.insert("root", 0);
    for (k, b) in asf.bones.iter().enumerate() {
        index.insert(b.name.as_str(), k + 1);
    }
    let segments = asf.bones.len() + 1;
    let mut children: Vec<Vec<usize>> = vec![Vec::new(); segments];
    let mut has_parent = vec![false; segments];
    for (line, parent, kids) in &asf.hierarchy {
        let unknown = |name: &str| AsfAmcError::UnknownBone {
            file: source.to_string(),
            line: *line,
            column: 1,
            name: name.to_string(),
        };
        let p = *index.get(parent.as_str()).ok_or_else(|| unknown(parent))?;
        for kid in kids {
            let c = *index.get(kid.as_str()).ok_or_else(|| unknown(kid))?;
            if c == 0 || has_parent.get(c).copied().unwrap_or(true) {
                return Err(AsfAmcError::Hierarchy {
                    file: source.to_string(),
                    line: *line,
                    name: kid.clone(),
                    problem: "is given a second parent".to_string(),
                });
            }
            if let Some(slot) = has_parent.get_mut(c) {
                *slot = true;
            }
            if let Some(list) = children.get_mut(p) {
                list.push(c);
            }
        }
    }
    // Depth-first from the root, children in hierarchy order.
    let mut joint_of = vec![usize::MAX; segments];
    let mut joints: Vec<Joint> = Vec::with_capacity(segments);
    let mut stack = vec![(0usize, None::<usize>, None::<usize>)];
    while let Some((seg, parent_joint, parent_seg)) = stack.pop() {
        let kids = children.get(seg).cloned().unwrap_or_default();
        let (name, offset, end_site) = match seg.checked_sub(1).and_then(|k| asf.bones.get(k)) {
            None => ("root".to_string(), DVec3::ZERO, None),
            Some(b) => {
                let offset = parent_seg
                    .and_then(|ps| ps.checked_sub(1))
                    .and_then(|k| asf.bones.get(k))
                    .map_or(DVec3::ZERO, bone_vector);
                let site = kids.is_empty().then(|| bone_vector(b));
                (b.name.clone(), offset, site)
            }
        };
        let j = joints.len();
        if let Some(slot) = joint_of.get_mut(seg) {
            *slot = j;
        }
        joints.push(Joint {
            name,
            parent: parent_joint,
            offset,
            end_site,
        });
        for &c in kids.iter().rev() {
            stack.push((c, Some(j), Some(seg)));
        }
    }
    if let Some(k) = joint_of.iter().position(|&j| j == usize::MAX) {
        let b = k.checked_sub(1).and_then(|k| asf.bones.get(k));
        return Err(AsfAmcError::Hierarchy {
            file: source.to_string(),
            line: b.map_or(1, |b| b.line),
            name: b.map(|b| b.name.clone()).unwrap_or_default(),
            problem: "is not connected to the root in :hierarchy".to_string(),
        });
    }
    let skeleton = Skeleton::new(joints).map_err(|err| AsfAmcError::Skeleton {
        file: source.to_string(),
        err,
    })?;
    Ok((skeleton, joint_of))
}

fn bone_vector(b: &AsfBone) -> DVec3 {
    b.direction.normalize_or_zero() * b.length
}

/// The `axis` rotation `C`: letters name the axes in application order, so "XYZ" is
/// `Rz * Ry * Rx` with one angle per letter.
pub fn axis_rotation(order: RotationOrder, angles_deg: [f64; 3]) -> DQuat {
    let [a0, a1, a2] = order.axes();
    (a2.rotation(angles_deg[2]) * a1.rotation(angles_deg[1]) * a0.rotation(angles_deg[0]))
        .normalize()
}

/// Dof rotation `M` and translation from AMC values; rotations apply in listed order
/// (first listed acts first), matching `order TX TY TZ RX RY RZ` = `Rz * Ry * Rx`.
fn dof_motion(dofs: &[Dof], values: &[f64], to_deg: f64) -> (DQuat, DVec3, f64) {
    let mut q = DQuat::IDENTITY;
    let mut t = DVec3::ZERO;
    let mut l = 0.0;
    for (dof, &v) in dofs.iter().zip(values) {
        match dof {
            Dof::Rx => q = Axis::X.rotation(v * to_deg) * q,
            Dof::Ry => q = Axis::Y.rotation(v * to_deg) * q,
            Dof::Rz => q = Axis::Z.rotation(v * to_deg) * q,
            Dof::Tx => t.x = v,
            Dof::Ty => t.y = v,
            Dof::Tz => t.z = v,
            Dof::L => l = v,
        }
    }
    (q.normalize(), t, l)
}

/// Builds the motion of an ASF skeleton from parsed AMC frames.
pub fn asf_amc_motion(
    asf: &Asf,
    amc: &Amc,
    asf_source: &str,
    amc_source: &str,
) -> Result<AsfAmcImport, AsfAmcError> {
    let (skeleton, joint_of) = asf_skeleton(asf, asf_source)?;
    let degrees = amc.degrees.unwrap_or(asf.units.angle_degrees);
    let to_deg = if degrees {
        1.0
    } else {
        180.0 / std::f64::consts::PI
    };
    let axis_deg = if asf.units.angle_degrees {
        1.0
    } else {
        180.0 / std::f64::consts::PI
    };
    let axis_of = |seg: usize| -> DQuat {
        match seg.checked_sub(1).and_then(|k| asf.bones.get(k)) {
            None => axis_rotation(asf.root.axis, (asf.root.orientation * axis_deg).to_array()),
            Some(b) => axis_rotation(b.axis_order, b.axis.map(|a| a * axis_deg)),
        }
    };
    let c: Vec<DQuat> = (0..=asf.bones.len()).map(axis_of).collect();
    let dofs_of = |seg: usize| -> &[Dof] {
        match seg.checked_sub(1).and_then(|k| asf.bones.get(k)) {
            None => &asf.root.order,
            Some(b) => &b.dofs,
        }
    };
    let translating = asf.bones.iter().any(|b| {
        b.dofs
            .iter()
            .any(|d| matches!(d, Dof::Tx | Dof::Ty | Dof::Tz | Dof::L))
    });
    let root_translates = asf
        .root
        .order
        .iter()
        .any(|d| matches!(d, Dof::Tx | Dof::Ty | Dof::Tz));
    let n = skeleton.len();
    let mut warnings = vec![format!(
        "{amc_source}: AMC files carry no frame rate; assuming {AMC_DEFAULT_FPS} fps"
    )];
    let mut poses = Vec::with_capacity(amc.frames.len());
    for (k, frame) in amc.frames.iter().enumerate() {
        if k > 0
            && amc
                .frames
                .get(k - 1)
                .is_some_and(|p| p.number + 1 != frame.number)
        {
            warnings.push(format!(
                "{amc_source}:{}: frame {} does not follow frame {}",
                frame.line,
                frame.number,
                amc.frames.get(k - 1).map_or(0, |p| p.number)
            ));
        }
        let mut pose = Pose::identity(n);
        let mut growth: Vec<(usize, usize, f64)> = Vec::new();
        let mut locals = translating.then(|| {
            skeleton
                .joints()
                .iter()
                .map(|j| j.offset)
                .collect::<Vec<_>>()
        });
        for (seg, values) in frame.values.iter().enumerate() {
            let Some(&j) = joint_of.get(seg) else {
                continue;
            };
            let (m, t, l) = dof_motion(dofs_of(seg), values, to_deg);
            let cq = c.get(seg).copied().unwrap_or_default();
            if let Some(slot) = pose.rotations.get_mut(j) {
                *slot = (cq * m * cq.conjugate()).normalize();
            }
            if seg == 0 {
                pose.root_translation = if root_translates {
                    t
                } else {
                    asf.root.position
                };
                continue;
            }
            if let Some(locals) = locals.as_mut() {
                let offset = skeleton.joint(j).map_or(DVec3::ZERO, |jt| jt.offset);
                if let Some(slot) = locals.get_mut(j) {
                    *slot = offset + cq * t;
                }
                if l != 0.0 {
                    growth.push((j, seg, l));
                }
            }
        }
        if let Some(locals) = locals.as_mut() {
            for &(j, seg, l) in &growth {
                let Some(b) = seg.checked_sub(1).and_then(|k| asf.bones.get(k)) else {
                    continue;
                };
                let grow = b.direction.normalize_or_zero() * l;
                for child in skeleton.children(j) {
                    if let Some(slot) = locals.get_mut(child) {
                        *slot += grow;
                    }
                }
            }
        }
        pose.local_translations = locals;
        poses.push(pose);
    }
    Ok(AsfAmcImport {
        motion: Motion {
            skeleton,
            poses,
            frame_time: 1.0 / AMC_DEFAULT_FPS,
        },
        warnings,
        length_unit_metres: 0.0254 / asf.units.length,
    })
}
