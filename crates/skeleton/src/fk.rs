use crate::{Pose, RigidTransform, Skeleton};
use glam::DVec3;

/// Reusable forward-kinematics buffer: `world_from_joint[j]` for every joint.
#[derive(Clone, Debug, Default)]
pub struct ForwardKinematics {
    pub world_from_joint: Vec<RigidTransform>,
}

impl ForwardKinematics {
    /// Recomputes all joint transforms for `pose`, reusing the allocation.
    ///
    /// Missing rotations (pose shorter than the skeleton) count as identity.
    pub fn compute(&mut self, skeleton: &Skeleton, pose: &Pose, world_from_root: RigidTransform) {
        self.world_from_joint.clear();
        for (index, joint) in skeleton.joints().iter().enumerate() {
            let parent_from_joint = RigidTransform::new(
                pose.rotations.get(index).copied().unwrap_or_default(),
                pose.local_translation(skeleton, index),
            );
            let world_from_parent = match joint.parent {
                Some(p) => self.world_from_joint[p],
                None => world_from_root,
            };
            self.world_from_joint
                .push(world_from_parent * parent_from_joint);
        }
    }

    pub fn positions(&self) -> impl Iterator<Item = DVec3> + '_ {
        self.world_from_joint.iter().map(|t| t.translation)
    }
}

/// `world_from_joint` for every joint of `pose`.
pub fn forward_kinematics(skeleton: &Skeleton, pose: &Pose) -> Vec<RigidTransform> {
    let mut fk = ForwardKinematics::default();
    fk.compute(skeleton, pose, RigidTransform::IDENTITY);
    fk.world_from_joint
}

/// World positions of every joint of `pose`.
pub fn joint_positions(skeleton: &Skeleton, pose: &Pose) -> Vec<DVec3> {
    forward_kinematics(skeleton, pose)
        .into_iter()
        .map(|t| t.translation)
        .collect()
}
