//! One actor's shadow as a cropped bitset ("stamp"): unions of stamps are exact unions of the
//! actors' shadows, so the coverage of any cast of stamps is counted without rendering again.

/// A bit image cropped to the words and rows its shadow touches.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Stamp {
    /// First row and first 64-pixel word of the crop.
    pub row0: usize,
    pub word0: usize,
    /// Words per cropped row.
    pub words: usize,
    pub bits: Vec<u64>,
    pub area: u32,
}

/// A whole image as rows of 64-pixel words.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct BitImage {
    pub width: usize,
    pub height: usize,
    /// Words per row.
    pub stride: usize,
    pub bits: Vec<u64>,
}

impl BitImage {
    pub fn new(width: usize, height: usize) -> Self {
        let stride = width.div_ceil(64);
        Self {
            width,
            height,
            stride,
            bits: vec![0; stride * height],
        }
    }

    /// Pixels where `on(pixel index)` holds, row-major.
    pub fn from_fn(width: usize, height: usize, on: impl Fn(usize) -> bool) -> Self {
        let mut img = Self::new(width, height);
        for y in 0..height {
            for x in 0..width {
                if on(y * width + x)
                    && let Some(w) = img.bits.get_mut(y * img.stride + x / 64)
                {
                    *w |= 1 << (x % 64);
                }
            }
        }
        img
    }

    pub fn count(&self) -> u32 {
        self.bits.iter().map(|w| w.count_ones()).sum()
    }

    /// `self |= stamp`.
    pub fn add(&mut self, stamp: &Stamp) {
        for (r, row) in stamp.bits.chunks(stamp.words.max(1)).enumerate() {
            let start = (stamp.row0 + r) * self.stride + stamp.word0;
            if let Some(dst) = self.bits.get_mut(start..start + row.len()) {
                for (d, s) in dst.iter_mut().zip(row) {
                    *d |= s;
                }
            }
        }
    }

    /// `self & !other`.
    pub fn minus(&self, other: &BitImage) -> BitImage {
        BitImage {
            bits: self
                .bits
                .iter()
                .zip(&other.bits)
                .map(|(a, b)| a & !b)
                .collect(),
            ..self.clone()
        }
    }

    /// Set pixels of `stamp` that are also set here.
    pub fn overlap(&self, stamp: &Stamp) -> u32 {
        let mut n = 0;
        for (r, row) in stamp.bits.chunks(stamp.words.max(1)).enumerate() {
            let start = (stamp.row0 + r) * self.stride + stamp.word0;
            if let Some(src) = self.bits.get(start..start + row.len()) {
                n += row
                    .iter()
                    .zip(src)
                    .map(|(a, b)| (a & b).count_ones())
                    .sum::<u32>();
            }
        }
        n
    }
}

impl Stamp {
    /// Intersection over union of two stamps of the same image.
    pub fn iou(&self, other: &Stamp, width: usize, height: usize) -> f64 {
        let mut a = BitImage::new(width, height);
        a.add(self);
        let inter = a.overlap(other);
        let union = self.area + other.area - inter;
        if union == 0 {
            1.0
        } else {
            f64::from(inter) / f64::from(union)
        }
    }

    /// The crop of `image` (one `u32` per pixel, row-major) where bit `bit` is set.
    pub fn from_mask_image(image: &[u32], width: usize, height: usize, bit: u32) -> Self {
        let full = BitImage::from_fn(width, height, |k| {
            image.get(k).is_some_and(|m| m >> bit & 1 != 0)
        });
        let stride = full.stride;
        let rows: Vec<usize> = (0..height)
            .filter(|&y| {
                full.bits
                    .get(y * stride..(y + 1) * stride)
                    .is_some_and(|r| r.iter().any(|&w| w != 0))
            })
            .collect();
        let (Some(&r0), Some(&r1)) = (rows.first(), rows.last()) else {
            return Self::default();
        };
        let cols: Vec<usize> = (0..stride)
            .filter(|&c| (r0..=r1).any(|y| full.bits.get(y * stride + c).is_some_and(|&w| w != 0)))
            .collect();
        let (Some(&w0), Some(&w1)) = (cols.first(), cols.last()) else {
            return Self::default();
        };
        let words = w1 - w0 + 1;
        let mut bits = Vec::with_capacity(words * (r1 - r0 + 1));
        for y in r0..=r1 {
            bits.extend_from_slice(
                full.bits
                    .get(y * stride + w0..y * stride + w1 + 1)
                    .unwrap_or(&[]),
            );
        }
        Self {
            row0: r0,
            word0: w0,
            words,
            area: bits.iter().map(|w| w.count_ones()).sum(),
            bits,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stamps_union_and_count_like_the_pixels() {
        let (w, h) = (130, 7);
        // Two overlapping boxes: x in 60..75 and 70..129 on rows 2..5.
        let a: Vec<u32> = (0..w * h)
            .map(|k| u32::from((60..75).contains(&(k % w)) && (2..5).contains(&(k / w))))
            .collect();
        let b: Vec<u32> = (0..w * h)
            .map(|k| 2 * u32::from((70..129).contains(&(k % w)) && (2..5).contains(&(k / w))))
            .collect();
        let sa = Stamp::from_mask_image(&a, w, h, 0);
        let sb = Stamp::from_mask_image(&b, w, h, 1);
        assert_eq!((sa.area, sb.area), (15 * 3, 59 * 3));
        assert_eq!((sa.row0, sa.word0, sa.words), (2, 0, 2));
        assert_eq!((sb.word0, sb.words), (1, 2));
        let mut union = BitImage::new(w, h);
        union.add(&sa);
        assert_eq!(union.overlap(&sb), 5 * 3);
        union.add(&sb);
        assert_eq!(union.count(), (129 - 60) * 3);
        assert_eq!(Stamp::from_mask_image(&a, w, h, 1), Stamp::default());
    }
}
