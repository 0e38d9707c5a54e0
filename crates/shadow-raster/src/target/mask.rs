use std::path::Path;

/// A binary image, row-major, row 0 at the top.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Mask {
    pub width: usize,
    pub height: usize,
    pub data: Vec<bool>,
}

#[derive(Debug, thiserror::Error)]
pub enum MaskError {
    #[error("{path}: cannot read image: {message}")]
    Image { path: String, message: String },
    #[error("{path}: image is empty (width or height 0)")]
    Empty { path: String },
    #[error("{path}: expected a {}×{} image like the first of the sequence, found {}×{}", expected.0, expected.1, found.0, found.1)]
    SizeMismatch {
        path: String,
        expected: (usize, usize),
        found: (usize, usize),
    },
}

impl Mask {
    pub fn new(width: usize, height: usize) -> Self {
        Self {
            width,
            height,
            data: vec![false; width * height],
        }
    }

    /// Builds a mask from a predicate on pixel coordinates.
    pub fn from_fn(width: usize, height: usize, f: impl Fn(usize, usize) -> bool) -> Self {
        let data = (0..height)
            .flat_map(|y| (0..width).map(move |x| (x, y)))
            .map(|(x, y)| f(x, y))
            .collect();
        Self {
            width,
            height,
            data,
        }
    }

    /// Reads any PNG; luma ≥ `threshold` (alpha-weighted) is foreground.
    pub fn read_png(path: &Path, threshold: u8) -> Result<Self, MaskError> {
        let name = path.display().to_string();
        let image = image::open(path).map_err(|e| MaskError::Image {
            path: name.clone(),
            message: e.to_string(),
        })?;
        let luma = image.to_luma_alpha8();
        let (w, h) = (luma.width() as usize, luma.height() as usize);
        if w == 0 || h == 0 {
            return Err(MaskError::Empty { path: name });
        }
        let data = luma
            .pixels()
            .map(|p| (u16::from(p.0[0]) * u16::from(p.0[1]) / 255) as u8 >= threshold)
            .collect();
        Ok(Self {
            width: w,
            height: h,
            data,
        })
    }

    pub fn get(&self, x: i64, y: i64) -> bool {
        if x < 0 || y < 0 || x >= self.width as i64 || y >= self.height as i64 {
            return false;
        }
        self.data[y as usize * self.width + x as usize]
    }

    pub fn count(&self) -> u64 {
        self.data.iter().filter(|&&b| b).count() as u64
    }

    /// Background pixels not 4-connected to the border become foreground.
    pub fn with_holes_filled(&self) -> Self {
        let (w, h) = (self.width, self.height);
        let mut outside = vec![false; w * h];
        let mut stack: Vec<usize> = (0..w)
            .flat_map(|x| [x, (h - 1) * w + x])
            .chain((0..h).flat_map(|y| [y * w, y * w + w - 1]))
            .filter(|&i| !self.data[i])
            .collect();
        while let Some(i) = stack.pop() {
            if outside[i] || self.data[i] {
                continue;
            }
            outside[i] = true;
            let (x, y) = (i % w, i / w);
            if x > 0 {
                stack.push(i - 1);
            }
            if x + 1 < w {
                stack.push(i + 1);
            }
            if y > 0 {
                stack.push(i - w);
            }
            if y + 1 < h {
                stack.push(i + w);
            }
        }
        Self {
            width: w,
            height: h,
            data: outside.iter().map(|&o| !o).collect(),
        }
    }

    /// Labels 8-connected foreground components: `labels[i]` is 0 for background, else 1 + id.
    pub fn components(&self) -> (Vec<u32>, u32) {
        let (w, h) = (self.width as i64, self.height as i64);
        let mut labels = vec![0u32; self.data.len()];
        let mut next = 0u32;
        for start in 0..self.data.len() {
            if !self.data[start] || labels[start] != 0 {
                continue;
            }
            next += 1;
            let mut stack = vec![start];
            labels[start] = next;
            while let Some(i) = stack.pop() {
                let (x, y) = ((i as i64) % w, (i as i64) / w);
                for dy in -1..=1 {
                    for dx in -1..=1 {
                        let (nx, ny) = (x + dx, y + dy);
                        if nx < 0 || ny < 0 || nx >= w || ny >= h {
                            continue;
                        }
                        let j = (ny * w + nx) as usize;
                        if self.data[j] && labels[j] == 0 {
                            labels[j] = next;
                            stack.push(j);
                        }
                    }
                }
            }
        }
        (labels, next)
    }
}
