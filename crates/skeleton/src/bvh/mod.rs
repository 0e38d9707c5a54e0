//! Biovision hierarchy (BVH) import and export.
//!
//! Import accepts any per-joint channel layout (position channels on any joint, any rotation
//! order or subset), `End Site`, tabs/spaces/CRLF, and a header frame count that disagrees with
//! the rows (the rows win, a warning is pushed). Export reproduces a recorded layout or writes one
//! rotation order for every joint.

mod error;
mod parse;
pub(crate) mod text;
mod write;

pub use error::BvhError;
pub use parse::{parse_bvh, parse_bvh_bytes, read_bvh};
pub use write::{write_bvh, write_bvh_file, write_bvh_file_with_channels, write_bvh_with_channels};

use crate::Motion;
use crate::euler::{Axis, RotationOrder};

/// Import options.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct BvhOptions {
    /// Use this frame rate instead of the header's `Frame Time` (which may then be missing or 0).
    pub fps_override: Option<f64>,
}

/// One animated channel of a joint.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Channel {
    Position(Axis),
    Rotation(Axis),
}

impl Channel {
    pub fn parse(token: &str) -> Option<Self> {
        let axis = match token.as_bytes().first()? {
            b'X' | b'x' => Axis::X,
            b'Y' | b'y' => Axis::Y,
            b'Z' | b'z' => Axis::Z,
            _ => return None,
        };
        match token.get(1..)?.to_ascii_lowercase().as_str() {
            "position" => Some(Channel::Position(axis)),
            "rotation" => Some(Channel::Rotation(axis)),
            _ => None,
        }
    }

    pub fn name(self) -> String {
        match self {
            Channel::Position(a) => format!("{}position", a.letter()),
            Channel::Rotation(a) => format!("{}rotation", a.letter()),
        }
    }
}

/// The channels of one joint in file order.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct JointChannels {
    pub channels: Vec<Channel>,
}

impl JointChannels {
    /// Root layout: three positions then three rotations in `order`.
    pub fn root(order: RotationOrder) -> Self {
        let mut channels = vec![
            Channel::Position(Axis::X),
            Channel::Position(Axis::Y),
            Channel::Position(Axis::Z),
        ];
        channels.extend(order.axes().map(Channel::Rotation));
        Self { channels }
    }

    /// Three rotations in `order`.
    pub fn rotations(order: RotationOrder) -> Self {
        Self {
            channels: order.axes().map(Channel::Rotation).to_vec(),
        }
    }

    pub fn len(&self) -> usize {
        self.channels.len()
    }

    pub fn is_empty(&self) -> bool {
        self.channels.is_empty()
    }

    pub fn has_position(&self) -> bool {
        self.channels
            .iter()
            .any(|c| matches!(c, Channel::Position(_)))
    }

    /// Rotation channel axes in file order.
    pub fn rotation_axes(&self) -> Vec<Axis> {
        self.channels
            .iter()
            .filter_map(|c| match c {
                Channel::Rotation(a) => Some(*a),
                Channel::Position(_) => None,
            })
            .collect()
    }

    /// The rotation order, when the joint has exactly three distinct rotation channels.
    pub fn rotation_order(&self) -> Option<RotationOrder> {
        let axes: [Axis; 3] = self.rotation_axes().try_into().ok()?;
        RotationOrder::from_axes(axes)
    }
}

/// Result of a BVH import.
#[derive(Clone, Debug, PartialEq)]
pub struct BvhImport {
    pub motion: Motion,
    /// Per joint, the channel layout of the file.
    pub channels: Vec<JointChannels>,
    pub warnings: Vec<String>,
}

/// Export options.
#[derive(Clone, Debug, PartialEq)]
pub struct BvhWriteOptions {
    /// Write every joint with this rotation order (else keep the given layout, or ZYX).
    pub rotation_order: Option<RotationOrder>,
    /// Digits after the decimal point.
    pub precision: usize,
}

impl Default for BvhWriteOptions {
    fn default() -> Self {
        Self {
            rotation_order: None,
            precision: 6,
        }
    }
}
