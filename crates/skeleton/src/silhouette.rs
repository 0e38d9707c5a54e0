//! Orthographic silhouettes of triangle meshes on the CPU, PNG I/O and intersection-over-union.

mod bitmap;
mod raster;

pub use bitmap::{Bitmap, SilhouetteError, iou};
pub use raster::{Coverage, Framing, View, render_silhouette, render_silhouette_with};
