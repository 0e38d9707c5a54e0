use glam::DVec3;
use std::collections::HashMap;

/// Index of a joint in [`Skeleton::joints`]; parents always have smaller indices.
pub type JointIndex = usize;

/// One joint of a hierarchy.
#[derive(Clone, Debug, PartialEq)]
pub struct Joint {
    pub name: String,
    pub parent: Option<JointIndex>,
    /// Translation from the parent joint in the parent's frame at rest (BVH `OFFSET`).
    pub offset: DVec3,
    /// Tip of a leaf joint in its own frame (BVH `End Site`), if the source gave one.
    pub end_site: Option<DVec3>,
}

#[derive(Debug, thiserror::Error, PartialEq)]
pub enum SkeletonError {
    #[error("skeleton has no joints")]
    Empty,
    #[error("joint {index} ('{name}') names parent {parent}, which does not come before it")]
    ParentOrder {
        index: usize,
        name: String,
        parent: usize,
    },
    #[error("joint {index} ('{name}') has no parent, but only joint 0 may be the root")]
    SecondRoot { index: usize, name: String },
    #[error("joint name '{0}' appears twice")]
    DuplicateName(String),
    #[error("joint '{name}' has a non-finite offset")]
    NonFinite { name: String },
}

/// A tree of named joints stored parent-first (joint 0 is the root).
#[derive(Clone, Debug, PartialEq)]
pub struct Skeleton {
    joints: Vec<Joint>,
    by_name: HashMap<String, JointIndex>,
}

impl Skeleton {
    /// Checks the invariants: non-empty, one root at index 0, parents before children, unique
    /// names, finite offsets.
    pub fn new(joints: Vec<Joint>) -> Result<Self, SkeletonError> {
        if joints.is_empty() {
            return Err(SkeletonError::Empty);
        }
        let mut by_name = HashMap::with_capacity(joints.len());
        for (index, joint) in joints.iter().enumerate() {
            match joint.parent {
                None if index != 0 => {
                    return Err(SkeletonError::SecondRoot {
                        index,
                        name: joint.name.clone(),
                    });
                }
                Some(parent) if parent >= index => {
                    return Err(SkeletonError::ParentOrder {
                        index,
                        name: joint.name.clone(),
                        parent,
                    });
                }
                _ => {}
            }
            let finite = joint.offset.is_finite() && joint.end_site.is_none_or(|e| e.is_finite());
            if !finite {
                return Err(SkeletonError::NonFinite {
                    name: joint.name.clone(),
                });
            }
            if by_name.insert(joint.name.clone(), index).is_some() {
                return Err(SkeletonError::DuplicateName(joint.name.clone()));
            }
        }
        Ok(Self { joints, by_name })
    }

    pub fn joints(&self) -> &[Joint] {
        &self.joints
    }

    pub fn len(&self) -> usize {
        self.joints.len()
    }

    pub fn is_empty(&self) -> bool {
        self.joints.is_empty()
    }

    pub fn joint(&self, index: JointIndex) -> Option<&Joint> {
        self.joints.get(index)
    }

    pub fn find(&self, name: &str) -> Option<JointIndex> {
        self.by_name.get(name).copied()
    }

    pub fn parent(&self, index: JointIndex) -> Option<JointIndex> {
        self.joints.get(index).and_then(|j| j.parent)
    }

    /// Children of `index`, in storage order.
    pub fn children(&self, index: JointIndex) -> impl Iterator<Item = JointIndex> + '_ {
        self.joints
            .iter()
            .enumerate()
            .filter(move |(_, j)| j.parent == Some(index))
            .map(|(i, _)| i)
    }

    /// Joints from `index` up to the root, `index` first.
    pub fn chain_to_root(&self, index: JointIndex) -> Vec<JointIndex> {
        let mut chain = Vec::new();
        let mut cursor = (index < self.joints.len()).then_some(index);
        while let Some(j) = cursor {
            chain.push(j);
            cursor = self.joints[j].parent;
        }
        chain
    }

    /// Multiplies every offset and end site by `factor` (unit conversion).
    pub fn scaled(&self, factor: f64) -> Self {
        let joints = self
            .joints
            .iter()
            .map(|j| Joint {
                offset: j.offset * factor,
                end_site: j.end_site.map(|e| e * factor),
                ..j.clone()
            })
            .collect();
        Self {
            joints,
            by_name: self.by_name.clone(),
        }
    }

    /// Replaces joint names (same order); fails on a duplicate.
    pub fn renamed(&self, names: Vec<String>) -> Result<Self, SkeletonError> {
        let joints = self
            .joints
            .iter()
            .zip(names)
            .map(|(j, name)| Joint { name, ..j.clone() })
            .collect();
        Self::new(joints)
    }
}
