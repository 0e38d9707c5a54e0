use crate::Skeleton;
use glam::{DQuat, DVec3};

/// A body configuration: root translation plus one local unit quaternion per joint.
///
/// `rotations[0]` is the root orientation `q0`; `rotations[m]` rotates joint `m` relative to its
/// parent (thesis §3.2.1). `local_translations`, when present, replaces the skeleton offsets of
/// every joint (BVH files may animate position channels on any joint); entry 0 is ignored in
/// favour of `root_translation`.
#[derive(Clone, Debug, PartialEq)]
pub struct Pose {
    pub root_translation: DVec3,
    pub rotations: Vec<DQuat>,
    pub local_translations: Option<Vec<DVec3>>,
}

impl Pose {
    /// The rest pose: zero root translation, identity rotations.
    pub fn identity(joint_count: usize) -> Self {
        Self {
            root_translation: DVec3::ZERO,
            rotations: vec![DQuat::IDENTITY; joint_count],
            local_translations: None,
        }
    }

    /// Local translation of joint `index` (offset unless animated). The root's is
    /// `offset + root_translation`.
    pub fn local_translation(&self, skeleton: &Skeleton, index: usize) -> DVec3 {
        let offset = skeleton.joint(index).map_or(DVec3::ZERO, |j| j.offset);
        if index == 0 {
            return offset + self.root_translation;
        }
        self.local_translations
            .as_ref()
            .and_then(|t| t.get(index).copied())
            .unwrap_or(offset)
    }

    pub fn joint_count(&self) -> usize {
        self.rotations.len()
    }
}

/// A skeleton animated by one pose per frame at a fixed frame time.
#[derive(Clone, Debug, PartialEq)]
pub struct Motion {
    pub skeleton: Skeleton,
    pub poses: Vec<Pose>,
    /// Seconds per frame.
    pub frame_time: f64,
}

impl Motion {
    pub fn frame_count(&self) -> usize {
        self.poses.len()
    }

    pub fn fps(&self) -> f64 {
        if self.frame_time > 0.0 {
            1.0 / self.frame_time
        } else {
            0.0
        }
    }

    /// The same motion with every length multiplied by `factor` (unit conversion): skeleton
    /// offsets and end sites, root translations and animated joint translations. Rotations and
    /// timing are unchanged, so every joint's world position scales by `factor`.
    pub fn scaled(&self, factor: f64) -> Self {
        let poses = self
            .poses
            .iter()
            .map(|p| Pose {
                root_translation: p.root_translation * factor,
                rotations: p.rotations.clone(),
                local_translations: p
                    .local_translations
                    .as_ref()
                    .map(|t| t.iter().map(|v| *v * factor).collect()),
            })
            .collect();
        Self {
            skeleton: self.skeleton.scaled(factor),
            poses,
            frame_time: self.frame_time,
        }
    }

    /// Duration in seconds from the first to the last frame.
    pub fn duration(&self) -> f64 {
        self.frame_time * self.poses.len().saturating_sub(1) as f64
    }
}
