//! Target animation tool (thesis §3.4, Alg. 1 input): a sequence of target shapes that share
//! one interior triangulation, made from one silhouette by as-rigid-as-possible shape
//! manipulation with a few handles (Igarashi, Moscovich and Hughes 2005, as the thesis did for
//! its rabbit ears and elephant trunk).
//!
//! The pipeline: [`Triangulation::from_mask`] meshes the silhouette's largest component,
//! [`HandleKeyframes`] says where the handles go, [`ArapDeformer`] moves the mesh, and
//! [`TargetSequence`] keeps every frame's vertices on the same triangles, rasterizes them to
//! masks and reads/writes `sequence.json`.
//!
//! # Handle keyframes JSON
//! Pixel coordinates, x right, y down, as in the target PNG.
//! ```json
//! {
//!   "frames": 16,                 // frames to make (1–10000), required
//!   "fps": 8,                     // frame i is at time i / fps seconds (default 12)
//!   "interpolation": "smooth",    // "linear" or "smooth" (cubic Hermite, default)
//!   "comment": "free text",       // optional
//!   "handles": [                  // at least two; each snaps to the nearest mesh vertex
//!     {"name": "body", "at": [120, 150]},
//!     {"name": "ear_tip", "at": [110, 45]}
//!   ],
//!   "keyframes": [                // strictly increasing times (seconds)
//!     {"time": 0},
//!     {"time": 1, "handles": {"ear_tip": [80, 60]}}
//!   ]
//! }
//! ```
//! A keyframe that does not name a handle puts it at its rest position (`at`). Before the
//! first and after the last keyframe the handles hold still. Errors name the JSON path of the
//! bad entry (`$.keyframes[1].handles.ear_tip`).
//!
//! # `sequence.json`
//! `format` ("choreo-target-sequence"), `version` (1), `width`, `height`, `fps`, `source`,
//! `triangulation` {`vertices` (rest, [x, y] pixels), `triangles` ([a, b, c] indices, positive
//! (b − a) × (c − a) at rest)}, `handles` [{`name`, `vertex`, `rest`}], and `frames`
//! [{`index`, `time`, `mask` (PNG file name beside it), `vertices`}], every frame with as many
//! vertices as the triangulation. Coordinates are rounded to 1/1000 pixel.

mod arap;
mod keyframes;
mod mesh;
pub mod sequence;
mod sparse;
#[cfg(test)]
mod tests;

pub use arap::{ArapDeformer, triangle_distortion};
pub use keyframes::{Handle, HandleKeyframes, Interpolation, Keyframe};
pub use mesh::{MeshOptions, MeshStats, Triangulation};
pub use sequence::{
    FrameReport, MorphOptions, MorphOutcome, SequenceFrame, SequenceHandle, TargetSequence,
    mask_iou, morph_sequence, rasterize_triangles,
};

/// Errors of the morph tool; each names the file and the entry where known.
#[derive(Debug, thiserror::Error)]
pub enum MorphError {
    #[error("{path}: {message}")]
    Io { path: String, message: String },
    #[error("{path}: {place}: {message}")]
    Keyframes {
        path: String,
        place: String,
        message: String,
    },
    #[error("{path}: {place}: {message}")]
    Sequence {
        path: String,
        place: String,
        message: String,
    },
    #[error("handles: {0}")]
    Handles(String),
    #[error("the target has no foreground shape to mesh")]
    EmptyShape,
    #[error("triangulation failed: {0}")]
    Triangulation(String),
}
