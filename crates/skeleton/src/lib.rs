//! Joint hierarchies, poses and motions for choreo.
//!
//! A [`Skeleton`] is a tree of named joints stored parent-first; a [`Pose`] gives the root
//! translation and one local unit quaternion per joint (thesis §3.2.1: `M = (v0, q0, …, qM)`);
//! a [`Motion`] is a skeleton, a pose per frame and a frame time. [`forward_kinematics`] turns a
//! pose into `world_from_joint` transforms.
//!
//! Geometry here is `f64` (glam `DVec3`/`DQuat`) so that file round trips and cross-format
//! comparisons hold to 1e-6; rendering code converts to `f32` at its boundary.

pub mod asf_amc;
pub mod atomic;
pub mod bvh;
pub mod convention;
pub mod data;
pub mod distance;
pub mod euler;
mod fk;
pub mod font;
pub mod gltf_export;
pub mod ik;
pub mod isa;
pub mod limits;
pub mod linalg;
pub mod mesh;
mod motion;
pub mod pose_json;
pub mod quat;
pub mod resample;
pub mod retarget;
pub mod silhouette;
mod skeleton;
pub mod skinning;
pub mod spheres;
mod transform;

pub use fk::{ForwardKinematics, forward_kinematics, joint_positions};
pub use motion::{Motion, Pose};
pub use skeleton::{Joint, JointIndex, Skeleton, SkeletonError};
pub use transform::RigidTransform;

pub use glam::{DQuat, DVec3};
