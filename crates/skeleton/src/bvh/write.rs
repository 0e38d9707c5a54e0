use super::{BvhError, BvhWriteOptions, Channel, JointChannels};
use crate::Motion;
use crate::euler::{Axis, RotationOrder};
use glam::{DQuat, DVec3};
use std::fmt::Write as _;
use std::path::Path;

/// BVH text with the default layout (root: positions + ZYX, others: ZYX, plus position channels
/// on joints whose translation is animated), or `opts.rotation_order` everywhere.
pub fn write_bvh(motion: &Motion, opts: &BvhWriteOptions) -> String {
    write_bvh_with_channels(motion, &[], opts)
}

/// BVH text reproducing `channels[j]` for each joint (e.g. [`super::BvhImport::channels`]).
///
/// Joints missing from `channels` get the default layout. A joint listing fewer than three
/// rotation axes gets the missing axes appended (a general rotation needs three); position
/// channels are added where the motion animates a translation the layout cannot express.
pub fn write_bvh_with_channels(
    motion: &Motion,
    channels: &[JointChannels],
    opts: &BvhWriteOptions,
) -> String {
    let layouts: Vec<JointChannels> = (0..motion.skeleton.len())
        .map(|j| layout_for(motion, j, channels.get(j), opts.rotation_order))
        .collect();
    let mut out = String::new();
    write_hierarchy(&mut out, motion, &layouts, opts.precision);
    let _ = writeln!(out, "MOTION");
    let _ = writeln!(out, "Frames: {}", motion.poses.len());
    let _ = writeln!(out, "Frame Time: {}", motion.frame_time);
    let orders: Vec<Option<RotationOrder>> = layouts.iter().map(|l| l.rotation_order()).collect();
    let mut row = Vec::new();
    for pose in &motion.poses {
        row.clear();
        for (j, layout) in layouts.iter().enumerate() {
            let angles = orders.get(j).copied().flatten().map(|o| {
                (
                    o,
                    o.from_quat(pose.rotations.get(j).copied().unwrap_or_default()),
                )
            });
            let translation = if j == 0 {
                pose.root_translation
            } else {
                pose.local_translation(&motion.skeleton, j)
            };
            for ch in &layout.channels {
                row.push(match (ch, angles) {
                    (Channel::Position(a), _) => translation[a.index()],
                    (Channel::Rotation(a), Some((o, ang))) => {
                        let k = o.axes().iter().position(|x| x == a).unwrap_or(0);
                        ang[k]
                    }
                    (Channel::Rotation(_), None) => 0.0,
                });
            }
        }
        for (k, v) in row.iter().enumerate() {
            if k > 0 {
                out.push(' ');
            }
            let _ = write!(out, "{:.*}", opts.precision, v);
        }
        out.push('\n');
    }
    out
}

/// Writes [`write_bvh`] output atomically (`path.tmp`, then rename).
pub fn write_bvh_file(
    path: &Path,
    motion: &Motion,
    opts: &BvhWriteOptions,
) -> Result<(), BvhError> {
    write_bvh_file_with_channels(path, motion, &[], opts)
}

/// Writes [`write_bvh_with_channels`] output atomically.
pub fn write_bvh_file_with_channels(
    path: &Path,
    motion: &Motion,
    channels: &[JointChannels],
    opts: &BvhWriteOptions,
) -> Result<(), BvhError> {
    let text = write_bvh_with_channels(motion, channels, opts);
    crate::atomic::write_atomic(path, text.as_bytes()).map_err(|err| BvhError::Write {
        path: path.to_path_buf(),
        err,
    })
}

fn animates_translation(motion: &Motion, j: usize) -> bool {
    if j == 0 {
        return motion
            .poses
            .iter()
            .any(|p| p.root_translation != DVec3::ZERO);
    }
    let offset = motion.skeleton.joint(j).map_or(DVec3::ZERO, |jt| jt.offset);
    motion
        .poses
        .iter()
        .any(|p| p.local_translation(&motion.skeleton, j) != offset)
}

fn layout_for(
    motion: &Motion,
    j: usize,
    given: Option<&JointChannels>,
    order: Option<RotationOrder>,
) -> JointChannels {
    let default_order = order.unwrap_or(RotationOrder::ZYX);
    let mut layout = match given {
        Some(l) => l.clone(),
        None if j == 0 => JointChannels::root(default_order),
        None => JointChannels::rotations(default_order),
    };
    if !layout.has_position() && animates_translation(motion, j) {
        let mut channels: Vec<Channel> =
            [Axis::X, Axis::Y, Axis::Z].map(Channel::Position).to_vec();
        channels.extend(layout.channels);
        layout.channels = channels;
    }
    let rotations: Vec<Axis> = layout.rotation_axes();
    let rotated = motion.poses.iter().any(|p| {
        p.rotations
            .get(j)
            .is_some_and(|q| q.dot(DQuat::IDENTITY).abs() < 1.0 - 1e-15)
    });
    let new_order = match order {
        Some(o) => Some(o),
        None if rotations.len() == 3 => None,
        None if rotations.is_empty() && !rotated => None,
        None => {
            let mut axes = rotations.clone();
            for a in [Axis::X, Axis::Y, Axis::Z] {
                if !axes.contains(&a) {
                    axes.push(a);
                }
            }
            axes.try_into().ok().and_then(RotationOrder::from_axes)
        }
    };
    if let Some(o) = new_order {
        let mut channels: Vec<Channel> = layout
            .channels
            .iter()
            .copied()
            .filter(|c| matches!(c, Channel::Position(_)))
            .collect();
        channels.extend(o.axes().map(Channel::Rotation));
        layout.channels = channels;
    }
    layout
}

fn write_hierarchy(out: &mut String, motion: &Motion, layouts: &[JointChannels], precision: usize) {
    let skel = &motion.skeleton;
    let n = skel.len();
    let mut children: Vec<Vec<usize>> = vec![Vec::new(); n];
    for (j, joint) in skel.joints().iter().enumerate() {
        if let Some(slot) = joint.parent.and_then(|p| children.get_mut(p)) {
            slot.push(j);
        }
    }
    let _ = writeln!(out, "HIERARCHY");
    enum Step {
        Open(usize, usize),
        Close(usize),
    }
    let mut stack = vec![Step::Open(0, 0)];
    let v3 = |v: DVec3| {
        format!(
            "{:.*} {:.*} {:.*}",
            precision, v.x, precision, v.y, precision, v.z
        )
    };
    while let Some(step) = stack.pop() {
        match step {
            Step::Open(j, depth) => {
                let Some(joint) = skel.joint(j) else { continue };
                let pad = "\t".repeat(depth);
                let kw = if j == 0 { "ROOT" } else { "JOINT" };
                let _ = writeln!(out, "{pad}{kw} {}", joint.name);
                let _ = writeln!(out, "{pad}{{");
                let _ = writeln!(out, "{pad}\tOFFSET {}", v3(joint.offset));
                if let Some(layout) = layouts.get(j) {
                    let names: Vec<String> = layout.channels.iter().map(|c| c.name()).collect();
                    let _ = writeln!(out, "{pad}\tCHANNELS {} {}", names.len(), names.join(" "));
                }
                if let Some(site) = joint.end_site {
                    let _ = writeln!(out, "{pad}\tEnd Site");
                    let _ = writeln!(out, "{pad}\t{{");
                    let _ = writeln!(out, "{pad}\t\tOFFSET {}", v3(site));
                    let _ = writeln!(out, "{pad}\t}}");
                }
                stack.push(Step::Close(depth));
                if let Some(kids) = children.get(j) {
                    for &c in kids.iter().rev() {
                        stack.push(Step::Open(c, depth + 1));
                    }
                }
            }
            Step::Close(depth) => {
                let _ = writeln!(out, "{}}}", "\t".repeat(depth));
            }
        }
    }
}
