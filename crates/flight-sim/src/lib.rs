//! Physically simulated flying creatures (thesis ch. 5): articulated rigid bodies with a
//! free-floating base (Featherstone dynamics), semi-implicit integration, PD servos, thin-shell
//! wing polygons with per-polygon lift and drag (Eq. 5.12), gravity, ground and water; creature
//! and keyframe files; planar benchmark bodies. Tracked by issue 9.

// `!(x > 0.0)` is used on purpose: it also rejects NaN read from input files.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod aba;
pub mod aero;
pub mod contact;
pub mod export;
pub mod keyframes;
pub mod model;
pub mod planar;
pub mod servo;
pub mod sim;
pub mod spatial;
pub mod trim;

pub use keyframes::{KeyframeError, Keyframes};
pub use model::{Body, Habitat, Joint, JointKind, Model, ModelError, Shape, Shell};
pub use sim::{Energy, Environment, Integrator, SimConfig, SimError, Simulator, State};
