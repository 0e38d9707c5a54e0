//! A glTF skin's joint nodes as a parent-first [`Skeleton`] with its rest pose.

use super::GltfError;
use super::accessor;
use crate::{Joint, Pose, Skeleton};
use glam::{DMat4, DQuat, DVec3};
use gltf::accessor::{DataType, Dimensions};

/// The skeleton of a skin, its rest pose and inverse bind matrices in skeleton order.
pub(crate) struct SkinSkeleton {
    pub skeleton: Skeleton,
    pub rest_pose: Pose,
    pub inverse_bind: Vec<DMat4>,
    /// `skeleton_index[k]` = skeleton joint of the skin's `joints[k]` (what JOINTS_0 indexes).
    pub skeleton_index: Vec<usize>,
}

/// Local translation and rotation of a node; fails on non-unit scale.
fn node_rigid(file: &str, skin: usize, node: &gltf::Node) -> Result<(DVec3, DQuat), GltfError> {
    let err = |message: String| GltfError::Skin {
        file: file.to_string(),
        skin,
        message: format!("joint node {}: {message}", node.index()),
    };
    let (t, r, s) = match node.transform() {
        gltf::scene::Transform::Matrix { matrix } => {
            let m = DMat4::from_cols_array_2d(&matrix.map(|c| c.map(f64::from)));
            if !m.is_finite() {
                return Err(err("matrix is not finite".into()));
            }
            let (s, r, t) = m.to_scale_rotation_translation();
            (t, r, s)
        }
        gltf::scene::Transform::Decomposed {
            translation,
            rotation,
            scale,
        } => (
            DVec3::from_array(translation.map(f64::from)),
            DQuat::from_array(rotation.map(f64::from)),
            DVec3::from_array(scale.map(f64::from)),
        ),
    };
    if !(t.is_finite() && r.is_finite() && s.is_finite()) {
        return Err(err("transform is not finite".into()));
    }
    if (s - DVec3::ONE).abs().max_element() > 1e-4 {
        return Err(err(format!(
            "scale {s:?}; only unit scale can be a rigid skeleton joint"
        )));
    }
    if (r.length() - 1.0).abs() > 1e-3 {
        return Err(err(format!("rotation {r:?} is not a unit quaternion")));
    }
    Ok((t, r.normalize()))
}

/// Builds the skeleton of skin `skin`. `parent[n]` is node `n`'s parent node.
///
/// Joint parents are the joints' parent nodes; the root's own ancestors are not part of the
/// skeleton (skinned positions come out in the frame of the root's parent node). Several roots
/// under one parent get a synthetic root joint named after that parent.
pub(crate) fn build(
    file: &str,
    skin: &gltf::Skin,
    parent: &[Option<usize>],
    buffers: &[gltf::buffer::Data],
) -> Result<SkinSkeleton, GltfError> {
    let skin_index = skin.index();
    let err = |message: String| GltfError::Skin {
        file: file.to_string(),
        skin: skin_index,
        message,
    };
    let nodes: Vec<gltf::Node> = skin.joints().collect();
    if nodes.is_empty() {
        return Err(err("has no joints".into()));
    }
    if nodes.len() > usize::from(u16::MAX) {
        return Err(err(format!(
            "{} joints; at most {} fit 16-bit joint indices",
            nodes.len(),
            u16::MAX
        )));
    }
    let node_ids: Vec<usize> = nodes.iter().map(|n| n.index()).collect();
    let mut position_in_skin = std::collections::HashMap::new();
    for (k, &n) in node_ids.iter().enumerate() {
        if position_in_skin.insert(n, k).is_some() {
            return Err(err(format!("node {n} is listed twice in joints")));
        }
    }
    let parent_node = |n: usize| parent.get(n).copied().flatten();
    let joint_parent: Vec<Option<usize>> = node_ids
        .iter()
        .map(|&n| parent_node(n).and_then(|p| position_in_skin.get(&p).copied()))
        .collect();
    let roots: Vec<usize> = (0..nodes.len())
        .filter(|&k| joint_parent[k].is_none())
        .collect();
    let synthetic_root = if roots.len() > 1 {
        let p0 = parent_node(node_ids[roots[0]]);
        if roots.iter().any(|&k| parent_node(node_ids[k]) != p0) {
            return Err(err(format!(
                "{} root joints under different parent nodes; expected one skeleton root",
                roots.len()
            )));
        }
        Some(p0)
    } else {
        None
    };

    // Parent-first order by depth-first traversal from the root(s), siblings in skin order.
    let mut order: Vec<usize> = Vec::with_capacity(nodes.len());
    let mut children: Vec<Vec<usize>> = vec![Vec::new(); nodes.len()];
    for (k, p) in joint_parent.iter().enumerate() {
        if let Some(list) = p.and_then(|p| children.get_mut(p)) {
            list.push(k);
        }
    }
    let mut stack: Vec<usize> = roots.iter().rev().copied().collect();
    while let Some(k) = stack.pop() {
        order.push(k);
        if let Some(list) = children.get(k) {
            stack.extend(list.iter().rev());
        }
    }
    let offset = usize::from(synthetic_root.is_some());
    let mut skeleton_index = vec![0usize; nodes.len()];
    for (i, &k) in order.iter().enumerate() {
        skeleton_index[k] = i + offset;
    }

    let ibm: Vec<DMat4> = match skin.inverse_bind_matrices() {
        Some(a) => {
            let values = accessor::read(
                file,
                &a,
                "inverseBindMatrices",
                &[Dimensions::Mat4],
                &[DataType::F32],
                buffers,
            )?;
            accessor::check_finite(file, &values, "inverseBindMatrices")?;
            if values.count() < nodes.len() {
                accessor::check_count(file, &values, "inverseBindMatrices", nodes.len())?;
            }
            values
                .rows()
                .map(|r| {
                    let mut cols = [0.0; 16];
                    cols.copy_from_slice(r);
                    DMat4::from_cols_array(&cols)
                })
                .collect()
        }
        None => vec![DMat4::IDENTITY; nodes.len()],
    };

    let name_of = |node: &gltf::Node| {
        node.name()
            .map(str::to_string)
            .unwrap_or_else(|| format!("node{}", node.index()))
    };
    let mut joints = Vec::with_capacity(order.len() + offset);
    let mut rotations = Vec::with_capacity(order.len() + offset);
    let mut inverse_bind = Vec::with_capacity(order.len() + offset);
    if let Some(p) = synthetic_root {
        joints.push(Joint {
            name: p.map_or_else(|| "skin_root".to_string(), |p| format!("skin_root_node{p}")),
            parent: None,
            offset: DVec3::ZERO,
            end_site: None,
        });
        rotations.push(DQuat::IDENTITY);
        inverse_bind.push(DMat4::IDENTITY);
    }
    for &k in &order {
        let node = &nodes[k];
        let (t, r) = node_rigid(file, skin_index, node)?;
        let parent = match joint_parent[k] {
            Some(pk) => Some(skeleton_index[pk]),
            None => synthetic_root.map(|_| 0),
        };
        joints.push(Joint {
            name: name_of(node),
            parent,
            offset: t,
            end_site: None,
        });
        rotations.push(r);
        inverse_bind.push(ibm.get(k).copied().unwrap_or(DMat4::IDENTITY));
    }
    let skeleton = Skeleton::new(joints).map_err(|source| GltfError::Skeleton {
        file: file.to_string(),
        source,
    })?;
    Ok(SkinSkeleton {
        skeleton,
        rest_pose: Pose {
            root_translation: DVec3::ZERO,
            rotations,
            local_translations: None,
        },
        inverse_bind,
        skeleton_index,
    })
}
