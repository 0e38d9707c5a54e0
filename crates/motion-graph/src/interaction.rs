//! Interaction pairs (thesis §4.2, Table 4.1: `T^ar`, `T^ra`): an active clip (punch, kick)
//! and a separately captured responsive clip (get-hit, block, dodge, duck) become a pair when
//! some placement of the responder on the ground makes the interaction geometric at the
//! synchronized frames: the fist or foot at the target body part for a hit, at the blocking
//! forearm for a block, passing the head within a margin for a dodge or duck.
//!
//! Placement: the responder turns to face back along the strike (its body forward, from the
//! hips, opposite to the horizontal direction from the attacker's root to its effector) and
//! slides so that its target point lies under or over the effector; what remains is the
//! vertical mismatch, the residual.

use crate::db::{KeyJoints, MotionDb};
use crate::ground::Ground2;
use crate::labels::{Role, Segment};
use glam::DVec3;
use serde::{Deserialize, Serialize};

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct InteractionOptions {
    /// Largest effector–target distance of a hit or block (m).
    pub contact_tolerance: f64,
    /// Dodges and ducks: the effector passes within this much of the head (m) but not closer
    /// than `contact_tolerance`.
    pub miss_margin: f64,
    /// Roots closer than this would put the bodies inside each other (m).
    pub min_root_distance: f64,
}

impl Default for InteractionOptions {
    fn default() -> Self {
        Self {
            contact_tolerance: 0.12,
            miss_margin: 0.3,
            min_root_distance: 0.45,
        }
    }
}

/// A contact constraint of a pair at the synchronized frames.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Contact {
    pub active_joint: String,
    pub responsive_joint: String,
    /// Frames (within each clip's trial, database rate) at which they meet.
    pub active_frame: usize,
    pub responsive_frame: usize,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct InteractionPair {
    pub active: String,
    pub responsive: String,
    /// The responder's heading frame at its interaction frame, seen from the attacker's.
    pub t_ar: Ground2,
    pub t_ra: Ground2,
    pub contact: Contact,
    /// Distance between effector and target point after placement (m).
    pub residual: f64,
}

fn effector_joint(key: &KeyJoints, effector: Option<&str>) -> Option<(usize, &'static str)> {
    Some(match effector? {
        "left-hand" => (key.left_hand, "LeftHand"),
        "right-hand" => (key.right_hand, "RightHand"),
        "left-foot" => (key.left_toe, "LeftToeBase"),
        "right-foot" => (key.right_toe, "RightToeBase"),
        _ => return None,
    })
}

/// The responder's target point (heading frame) and its name.
fn target_point(
    db: &MotionDb,
    key: &KeyJoints,
    seg: &Segment,
    frame: usize,
    aimed_at: Option<&str>,
) -> Option<(DVec3, String)> {
    let clip = db.clips.get(seg.clip)?;
    let j = db.joint_count();
    let inv = clip.heading.get(frame)?.inverse();
    let p = |k: usize| inv.transform_point(clip.position(frame, k, j));
    Some(match seg.verb.as_str() {
        "block" => {
            let (e, w, name) = match seg.effector.as_deref() {
                Some("left-forearm") => (key.left_elbow, key.left_hand, "LeftForeArm"),
                _ => (key.right_elbow, key.right_hand, "RightForeArm"),
            };
            ((p(e) + p(w)) * 0.5, name.to_string())
        }
        _ => match aimed_at.or(seg.target.as_deref()) {
            Some("chest") | Some("belly") => (p(key.spine), "Spine1".into()),
            _ => (p(key.head), "Head".into()),
        },
    })
}

fn compatible(active: &Segment, responsive: &Segment) -> bool {
    let strike = matches!(active.verb.as_str(), "punch" | "kick");
    let response = match responsive.verb.as_str() {
        "get-hit" => {
            // The part hit must be the part aimed at.
            let aimed = active.target.as_deref().unwrap_or("head");
            let hit = responsive.target.as_deref().unwrap_or("head");
            (aimed == "head") == (hit == "head")
        }
        "block" | "dodge" | "duck" => true,
        _ => false,
    };
    strike && response && active.role == Role::Active && responsive.role == Role::Responsive
}

fn angle(v: DVec3) -> f64 {
    v.x.atan2(v.z)
}

/// Places one pair; `None` when the clips do not fit or the residual is too large.
pub fn place_pair(
    db: &MotionDb,
    active: &Segment,
    responsive: &Segment,
    opts: &InteractionOptions,
) -> Option<InteractionPair> {
    if !compatible(active, responsive) {
        return None;
    }
    let key = db.key_joints()?;
    let (ka, kr) = (active.interaction?, responsive.interaction?);
    let (eff, eff_name) = effector_joint(&key, active.effector.as_deref())?;
    let ca = db.clips.get(active.clip)?;
    let cr = db.clips.get(responsive.clip)?;
    let j = db.joint_count();
    let e = ca
        .heading
        .get(ka)?
        .inverse()
        .transform_point(ca.position(ka, eff, j));
    let (target, target_name) = target_point(db, &key, responsive, kr, active.target.as_deref())?;
    // Responder's body forward in its heading frame (left × up).
    let inv_r = cr.heading.get(kr)?.inverse();
    let left = inv_r.transform_point(cr.position(kr, key.left_hip, j))
        - inv_r.transform_point(cr.position(kr, key.right_hip, j));
    let forward = left.cross(DVec3::Y);
    let d = DVec3::new(e.x, 0.0, e.z);
    if d.length() < 1e-6 || forward.length() < 1e-6 {
        return None;
    }
    let yaw = crate::ground::wrap_angle(angle(-d) - angle(forward));
    let rotated = DVec3::new(target.x, 0.0, target.z);
    let r = glam::DQuat::from_rotation_y(yaw) * rotated;
    let t_ar = Ground2::new(e.x - r.x, e.z - r.z, yaw);
    let placed = t_ar.transform_point(target);
    let gap = (placed - e).length();
    if (t_ar.x * t_ar.x + t_ar.z * t_ar.z).sqrt() < opts.min_root_distance {
        return None;
    }
    let keep = match responsive.verb.as_str() {
        // The fist passes over the ducking head, near it but not touching.
        "duck" => placed.y < e.y && gap > opts.contact_tolerance && gap <= opts.miss_margin,
        "dodge" => gap > opts.contact_tolerance && gap <= opts.miss_margin,
        _ => gap <= opts.contact_tolerance,
    };
    keep.then(|| InteractionPair {
        active: active.name.clone(),
        responsive: responsive.name.clone(),
        t_ar,
        t_ra: t_ar.inverse(),
        contact: Contact {
            active_joint: eff_name.to_string(),
            responsive_joint: target_name,
            active_frame: ka,
            responsive_frame: kr,
        },
        residual: gap,
    })
}

/// Every compatible (active, responsive) pair whose residual is within the thresholds.
pub fn interaction_pairs(
    db: &MotionDb,
    segments: &[Segment],
    opts: &InteractionOptions,
) -> Vec<InteractionPair> {
    let active: Vec<&Segment> = segments.iter().filter(|s| s.role == Role::Active).collect();
    let responsive: Vec<&Segment> = segments
        .iter()
        .filter(|s| s.role == Role::Responsive)
        .collect();
    active
        .iter()
        .flat_map(|a| responsive.iter().filter_map(|r| place_pair(db, a, r, opts)))
        .collect()
}
