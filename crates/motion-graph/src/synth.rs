//! Playing frame sequences of the motion graph: assembling a motion from a node sequence
//! (placing each new clip where the previous one's next frame would have been and blending the
//! body over the window after a branch), and random walks for inspecting transitions.

use crate::db::MotionDb;
use crate::graph::{MotionGraph, heading, step_delta};
use crate::ground::Ground2;
use glam::{DQuat, DVec3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use skeleton::{Motion, Pose};

/// Body pose relative to its own heading frame.
#[derive(Clone, Debug)]
struct LocalPose {
    root: DVec3,
    root_rotation: DQuat,
    joints: Vec<DQuat>,
}

fn local_pose(db: &MotionDb, f: usize) -> Option<LocalPose> {
    let (c, k) = db.locate(f);
    let clip = db.clips.get(c)?;
    let pose = clip.pose(k, db.joint_count())?;
    let h = clip.heading.get(k)?.inverse();
    let offset = db.skeleton.joint(0).map_or(DVec3::ZERO, |j| j.offset);
    let q0 = pose.rotations.first().copied().unwrap_or_default();
    Some(LocalPose {
        root: h.transform_point(offset + pose.root_translation),
        root_rotation: h.rotation() * q0,
        joints: pose.rotations,
    })
}

fn blend(a: &LocalPose, b: &LocalPose, t: f64) -> LocalPose {
    LocalPose {
        root: a.root.lerp(b.root, t),
        root_rotation: a.root_rotation.slerp(b.root_rotation, t),
        joints: a
            .joints
            .iter()
            .zip(&b.joints)
            .map(|(x, y)| x.slerp(*y, t))
            .collect(),
    }
}

/// Whether the step from global frame `a` to `b` is a branch (not the natural successor).
pub fn is_branch(db: &MotionDb, a: usize, b: usize) -> bool {
    let (ca, ka) = db.locate(a);
    let (cb, kb) = db.locate(b);
    !(ca == cb && kb == ka + 1)
}

/// Ground heading of every step of a node sequence: starts at the first frame's own heading
/// and composes the natural heading change of each step (thesis §4.3.1's transform `T`).
pub fn headings(db: &MotionDb, nodes: &[usize]) -> Vec<Ground2> {
    let mut out = Vec::with_capacity(nodes.len());
    let mut m = nodes.first().map_or(Ground2::IDENTITY, |&f| heading(db, f));
    for (k, &f) in nodes.iter().enumerate() {
        if k > 0 {
            m = m.compose(&step_delta(db, nodes[k - 1]));
        }
        out.push(m);
        let _ = f;
    }
    out
}

/// The motion that plays `nodes` (global frames) on the database skeleton; after each branch
/// the body (root height and tilt, joint rotations) is blended from the continuation of the
/// old clip to the new one over `window` frames, while the ground heading follows [`headings`].
pub fn assemble(db: &MotionDb, nodes: &[usize], window: usize) -> Motion {
    let frames = headings(db, nodes);
    let offset = db.skeleton.joint(0).map_or(DVec3::ZERO, |j| j.offset);
    let mut poses = Vec::with_capacity(nodes.len());
    let mut ghost: Option<(usize, usize)> = None; // (continuation frame, steps since branch)
    for (k, &f) in nodes.iter().enumerate() {
        if k > 0 && is_branch(db, nodes[k - 1], f) {
            ghost = Some((nodes[k - 1] + 1, 0));
        }
        let Some(mut local) = local_pose(db, f) else {
            continue;
        };
        if let Some((g, s)) = ghost {
            if s < window {
                local = blended_after_branch(db, local, g, s, window);
                ghost = Some((g, s + 1));
            } else {
                ghost = None;
            }
        }
        let m = frames[k];
        let root = m.transform_point(local.root);
        let mut rotations = local.joints;
        if let Some(r0) = rotations.first_mut() {
            *r0 = (m.rotation() * local.root_rotation).normalize();
        }
        poses.push(Pose {
            root_translation: root - offset,
            rotations,
            local_translations: None,
        });
    }
    Motion {
        skeleton: db.skeleton.clone(),
        poses,
        frame_time: 1.0 / db.fps,
    }
}

/// `local`, `s` steps after a branch, blended from the old clip's continuation (frame `g` is
/// the one after the branch's source) over `window` steps; unchanged where the old clip ends.
fn blended_after_branch(
    db: &MotionDb,
    local: LocalPose,
    g: usize,
    s: usize,
    window: usize,
) -> LocalPose {
    let (gc, gk) = db.locate(g);
    let ghost_frame = db.clips.get(gc).map_or(g, |clip| {
        db.global(gc, (gk + s).min(clip.frame_count().saturating_sub(1)))
    });
    match local_pose(db, ghost_frame) {
        Some(old) if db.locate(ghost_frame).0 == gc => {
            blend(&old, &local, (s + 1) as f64 / (window + 1) as f64)
        }
        _ => local,
    }
}

/// Pose `k` of [`assemble`]`(db, nodes, window)` alone, given `frames = headings(db, nodes)`
/// (the same arithmetic, looking back only as far as a blend window reaches); `None` when a
/// frame's pose is missing from the database (then [`assemble`] would skip it and shift the
/// later poses).
pub fn assembled_pose_at(
    db: &MotionDb,
    nodes: &[usize],
    frames: &[Ground2],
    window: usize,
    k: usize,
) -> Option<Pose> {
    let f = *nodes.get(k)?;
    let mut local = local_pose(db, f)?;
    // The latest branch at or before k, if the blend after it still runs at k.
    let lo = k.saturating_sub(window.saturating_sub(1)).max(1);
    if let Some(j) = (lo..=k)
        .rev()
        .find(|&j| is_branch(db, nodes[j - 1], nodes[j]))
    {
        let s = k - j;
        if s < window {
            local = blended_after_branch(db, local, nodes[j - 1] + 1, s, window);
        }
    }
    let offset = db.skeleton.joint(0).map_or(DVec3::ZERO, |j| j.offset);
    let m = *frames.get(k)?;
    let root = m.transform_point(local.root);
    let mut rotations = local.joints;
    if let Some(r0) = rotations.first_mut() {
        *r0 = (m.rotation() * local.root_rotation).normalize();
    }
    Some(Pose {
        root_translation: root - offset,
        rotations,
        local_translations: None,
    })
}

/// A random walk through the graph: node sequence and the steps at which it branched.
#[derive(Clone, Debug, PartialEq)]
pub struct Walk {
    pub nodes: Vec<usize>,
    pub branch_steps: Vec<usize>,
}

/// Walks `steps` frames from a random graph frame, branching with probability `p_branch` where
/// a branch leaves (never twice within one blend window), seeded for reproducibility.
pub fn random_walk(graph: &MotionGraph, steps: usize, p_branch: f64, seed: u64) -> Walk {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let members: Vec<usize> = (0..graph.frames()).filter(|&f| graph.in_graph[f]).collect();
    let mut walk = Walk {
        nodes: Vec::with_capacity(steps),
        branch_steps: Vec::new(),
    };
    if members.is_empty() {
        return walk;
    }
    let mut f = members[rng.random_range(0..members.len())];
    let mut since = usize::MAX;
    walk.nodes.push(f);
    while walk.nodes.len() < steps {
        let out = graph.out(f);
        let natural = graph.next(f);
        let take_branch = !out.is_empty()
            && (natural.is_none() || (since >= graph.options.window && rng.random_bool(p_branch)));
        let next = if take_branch {
            since = 0;
            walk.branch_steps.push(walk.nodes.len());
            out[rng.random_range(0..out.len())].to as usize
        } else if let Some(n) = natural {
            since = since.saturating_add(1);
            n
        } else {
            break;
        };
        walk.nodes.push(next);
        f = next;
    }
    walk
}
