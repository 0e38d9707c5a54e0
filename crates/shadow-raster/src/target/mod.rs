//! The target shadow: a binary mask with what the cost terms of Eqs. 3.2–3.4 need from it —
//! its area, a signed distance field and ordered contour samples with normals and curvature.

mod contour;
mod mask;
mod placement;
mod sdf;

pub use contour::{Contour, ContourKind, ContourSample, extract_contours};
pub use mask::{Mask, MaskError};
pub use placement::{Placement, PlacementOptions, foreground_bounds};
pub use sdf::signed_distance_field;

use std::path::Path;

/// A target silhouette, ready for scoring.
#[derive(Clone, Debug)]
pub struct Target {
    pub mask: Mask,
    /// Foreground pixel count.
    pub area: u64,
    /// Signed distance (pixels) from each pixel centre to the shape boundary: negative inside.
    pub sdf: Vec<f32>,
    /// Outer boundaries and holes of every connected component, ordered samples.
    pub contours: Vec<Contour>,
}

/// How to turn an image into a target.
#[derive(Clone, Copy, Debug)]
pub struct TargetOptions {
    /// Luma (0–255) at or above which a pixel is foreground.
    pub threshold: u8,
    /// Fill interior holes (a solid shadow target).
    pub fill_holes: bool,
    /// Arc-length spacing of contour samples, pixels.
    pub sample_spacing: f32,
}

impl Default for TargetOptions {
    fn default() -> Self {
        Self {
            threshold: 128,
            fill_holes: false,
            sample_spacing: 1.0,
        }
    }
}

impl Target {
    pub fn from_mask(mask: Mask, options: &TargetOptions) -> Self {
        let mask = if options.fill_holes {
            mask.with_holes_filled()
        } else {
            mask
        };
        let area = mask.count();
        let sdf = signed_distance_field(&mask);
        let contours = extract_contours(&mask, options.sample_spacing);
        Self {
            mask,
            area,
            sdf,
            contours,
        }
    }

    /// Reads a PNG of any bit depth (foreground = bright).
    pub fn read_png(path: &Path, options: &TargetOptions) -> Result<Self, MaskError> {
        Ok(Self::from_mask(
            Mask::read_png(path, options.threshold)?,
            options,
        ))
    }

    /// Reads a sequence of target PNGs, which must share one size.
    pub fn read_sequence(paths: &[&Path], options: &TargetOptions) -> Result<Vec<Self>, MaskError> {
        let targets = paths
            .iter()
            .map(|p| Self::read_png(p, options))
            .collect::<Result<Vec<_>, _>>()?;
        if let Some(first) = targets.first() {
            for (t, p) in targets.iter().zip(paths) {
                if (t.mask.width, t.mask.height) != (first.mask.width, first.mask.height) {
                    return Err(MaskError::SizeMismatch {
                        path: p.display().to_string(),
                        expected: (first.mask.width, first.mask.height),
                        found: (t.mask.width, t.mask.height),
                    });
                }
            }
        }
        Ok(targets)
    }
}
