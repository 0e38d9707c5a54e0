use std::path::{Path, PathBuf};

#[derive(Debug, thiserror::Error)]
pub enum SilhouetteError {
    #[error("{path}: cannot read image: {message}")]
    Read { path: PathBuf, message: String },
    #[error("{path}: cannot write image: {message}")]
    Write { path: PathBuf, message: String },
}

/// A binary image, row-major from the top row; `true` = foreground (white in PNG).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Bitmap {
    pub width: u32,
    pub height: u32,
    pub data: Vec<bool>,
}

impl Bitmap {
    pub fn new(width: u32, height: u32) -> Self {
        Self {
            width,
            height,
            data: vec![false; width as usize * height as usize],
        }
    }

    pub fn get(&self, x: u32, y: u32) -> bool {
        x < self.width
            && y < self.height
            && self.data.get(y as usize * self.width as usize + x as usize) == Some(&true)
    }

    pub fn set(&mut self, x: u32, y: u32, value: bool) {
        if x < self.width && y < self.height {
            let i = y as usize * self.width as usize + x as usize;
            if let Some(p) = self.data.get_mut(i) {
                *p = value;
            }
        }
    }

    pub fn count(&self) -> usize {
        self.data.iter().filter(|&&p| p).count()
    }

    /// Inclusive pixel bounds `(x0, y0, x1, y1)` of the foreground, if any.
    pub fn foreground_bounds(&self) -> Option<(u32, u32, u32, u32)> {
        let w = self.width.max(1) as usize;
        let mut bounds: Option<(u32, u32, u32, u32)> = None;
        for (i, _) in self.data.iter().enumerate().filter(|(_, p)| **p) {
            let (x, y) = ((i % w) as u32, (i / w) as u32);
            bounds = Some(match bounds {
                None => (x, y, x, y),
                Some((a, b, c, d)) => (a.min(x), b.min(y), c.max(x), d.max(y)),
            });
        }
        bounds
    }

    /// Reads any PNG (1-bit, 8-bit, grey or colour): luma > 127 is foreground.
    pub fn read_png(path: &Path) -> Result<Self, SilhouetteError> {
        let image = image::open(path).map_err(|e| SilhouetteError::Read {
            path: path.to_path_buf(),
            message: e.to_string(),
        })?;
        let luma = image.to_luma8();
        Ok(Self {
            width: luma.width(),
            height: luma.height(),
            data: luma.pixels().map(|p| p.0[0] > 127).collect(),
        })
    }

    /// Writes an 8-bit greyscale PNG (foreground 255), atomically via `path.tmp`.
    pub fn write_png(&self, path: &Path) -> Result<(), SilhouetteError> {
        let err = |message: String| SilhouetteError::Write {
            path: path.to_path_buf(),
            message,
        };
        let pixels: Vec<u8> = self.data.iter().map(|&p| if p { 255 } else { 0 }).collect();
        let image = image::GrayImage::from_raw(self.width, self.height, pixels)
            .ok_or_else(|| err("pixel count does not match width × height".into()))?;
        crate::atomic::write_png_atomic(path, &image).map_err(err)
    }
}

/// Intersection over union of two same-sized bitmaps (1 when both are empty, 0 if sizes differ).
pub fn iou(a: &Bitmap, b: &Bitmap) -> f64 {
    if a.width != b.width || a.height != b.height {
        return 0.0;
    }
    let (mut inter, mut union) = (0usize, 0usize);
    for (&p, &q) in a.data.iter().zip(&b.data) {
        inter += usize::from(p && q);
        union += usize::from(p || q);
    }
    if union == 0 {
        1.0
    } else {
        inter as f64 / union as f64
    }
}
