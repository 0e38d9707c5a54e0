//! Where a target silhouette sits on the screen. Shadows of the actors' feet fall on the floor,
//! so every cast shadow grows from the floor line upwards; a target is therefore placed standing
//! on that line (the thesis' narrow-support remarks on the inverted triangle and the t-shirt,
//! §3.5), centred, at a height in metres — Strategy 5 then sizes the cast from that height.

use super::Mask;
use crate::stage::Stage;
use glam::DVec2;

/// Similarity map from source-image pixels to screen pixels: `screen = source · scale + offset`
/// (both y down, pixel `(i, j)` covering `[i, i+1] × [j, j+1]`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Placement {
    pub scale: f64,
    pub offset: DVec2,
}

/// How to place a target: its height above the floor line and its horizontal centre (metres on
/// the screen, 0 = the screen's centre line).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlacementOptions {
    pub height_m: f64,
    pub center_x_m: f64,
}

impl Default for PlacementOptions {
    fn default() -> Self {
        Self {
            height_m: 2.4,
            center_x_m: 0.0,
        }
    }
}

/// Inclusive-exclusive bounding box `(x0, y0, x1, y1)` of a mask's foreground.
pub fn foreground_bounds(mask: &Mask) -> Option<(usize, usize, usize, usize)> {
    let mut b: Option<(usize, usize, usize, usize)> = None;
    for y in 0..mask.height {
        for x in 0..mask.width {
            if mask.data.get(y * mask.width + x).copied().unwrap_or(false) {
                b = Some(match b {
                    None => (x, y, x + 1, y + 1),
                    Some((x0, y0, x1, y1)) => (x0.min(x), y0.min(y), x1.max(x + 1), y1.max(y + 1)),
                });
            }
        }
    }
    b
}

impl Placement {
    pub const IDENTITY: Self = Self {
        scale: 1.0,
        offset: DVec2::ZERO,
    };

    /// Places `mask`'s foreground with its lowest row on the stage's floor line, centred at
    /// `options.center_x_m`, `options.height_m` tall — shrunk, if needed, to fit the screen above
    /// the floor. `None` for an empty mask or a screen that never meets the floor's height range.
    pub fn standing_on_floor(
        mask: &Mask,
        stage: &Stage,
        options: &PlacementOptions,
    ) -> Option<Self> {
        let (x0, y0, x1, y1) = foreground_bounds(mask)?;
        let floor_row = f64::from(stage.floor_row()?);
        let px = stage.pixel_size();
        let [w, _] = stage.screen.resolution;
        let (px_w, px_h) = (f64::from(px.x), f64::from(px.y));
        let (src_w, src_h) = ((x1 - x0) as f64, (y1 - y0) as f64);
        let wanted = options.height_m / px_h / src_h;
        let fit_h = floor_row / src_h;
        let fit_w = f64::from(w) / src_w;
        let scale = wanted.min(fit_h).min(fit_w);
        if !(scale.is_finite() && scale > 0.0) {
            return None;
        }
        let centre_col = f64::from(w) / 2.0 + options.center_x_m / px_w;
        let offset = DVec2::new(
            centre_col - scale * (x0 as f64 + x1 as f64) / 2.0,
            floor_row - scale * y1 as f64,
        );
        Some(Self { scale, offset })
    }

    /// Multiplies the placed size by `factor` about the bottom centre (the floor contact).
    pub fn scaled_about_base(&self, mask: &Mask, factor: f64) -> Self {
        let Some((x0, _, x1, y1)) = foreground_bounds(mask) else {
            return *self;
        };
        let base = self.apply(DVec2::new((x0 + x1) as f64 / 2.0, y1 as f64));
        let scale = self.scale * factor;
        Self {
            scale,
            offset: base - DVec2::new((x0 + x1) as f64 / 2.0, y1 as f64) * scale,
        }
    }

    pub fn apply(&self, source: DVec2) -> DVec2 {
        source * self.scale + self.offset
    }

    pub fn invert(&self, screen: DVec2) -> DVec2 {
        (screen - self.offset) / self.scale
    }

    /// The placed mask at the screen resolution: each screen pixel centre samples the source.
    pub fn resample(&self, mask: &Mask, width: usize, height: usize) -> Mask {
        Mask::from_fn(width, height, |x, y| {
            let s = self.invert(DVec2::new(x as f64 + 0.5, y as f64 + 0.5));
            mask.get(s.x.floor() as i64, s.y.floor() as i64)
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_square_stands_on_the_floor_line_at_the_asked_height() {
        let stage = Stage::default();
        let [w, h] = stage.screen.resolution;
        let src = Mask::from_fn(40, 40, |x, y| (10..30).contains(&x) && (5..25).contains(&y));
        let options = PlacementOptions {
            height_m: 1.0,
            center_x_m: 0.5,
        };
        let p = Placement::standing_on_floor(&src, &stage, &options).unwrap();
        let placed = p.resample(&src, w as usize, h as usize);
        let (x0, y0, x1, y1) = foreground_bounds(&placed).unwrap();
        let floor = stage.floor_row().unwrap();
        // Default stage: the screen's bottom edge is the floor.
        assert_eq!(floor, h as f32);
        assert_eq!(y1, h as usize);
        let px = stage.pixel_size();
        let metres_tall = (y1 - y0) as f32 * px.y;
        assert!((metres_tall - 1.0).abs() <= px.y, "{metres_tall}");
        let centre_m = ((x0 + x1) as f32 / 2.0 - w as f32 / 2.0) * px.x;
        assert!((centre_m - 0.5).abs() <= px.x, "{centre_m}");
        // Scaling by 1.5 keeps the base on the floor and grows the height.
        let big = p
            .scaled_about_base(&src, 1.5)
            .resample(&src, w as usize, h as usize);
        let (_, by0, _, by1) = foreground_bounds(&big).unwrap();
        assert_eq!(by1, h as usize);
        assert!(((by1 - by0) as f32 - 1.5 * (y1 - y0) as f32).abs() <= 2.0);
    }

    #[test]
    fn a_target_too_tall_for_the_screen_is_shrunk_to_fit() {
        let stage = Stage::default();
        let src = Mask::from_fn(10, 10, |_, _| true);
        let options = PlacementOptions {
            height_m: 100.0,
            center_x_m: 0.0,
        };
        let p = Placement::standing_on_floor(&src, &stage, &options).unwrap();
        let [w, h] = stage.screen.resolution;
        let placed = p.resample(&src, w as usize, h as usize);
        assert_eq!(
            foreground_bounds(&placed),
            Some((0, 0, w as usize, h as usize))
        );
        assert!(Placement::standing_on_floor(&Mask::new(5, 5), &stage, &options).is_none());
    }
}
