//! Line charts as PNG (learning curves, robustness curves): axes with numeric tick labels in a
//! 3 × 5 bitmap font (`skeleton::font`), one colour per series and a legend of the labelled ones.

use image::{Rgb, RgbImage};
use std::path::Path;

/// One plotted series.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    pub points: Vec<(f64, f64)>,
    pub color: [u8; 3],
    /// Legend entry; series with an empty label are left out of the legend.
    pub label: String,
}

/// A cross of half-width `half` centred on (x, y): two unlabelled diagonal strokes (a target
/// marked on a path plot).
pub fn cross(x: f64, y: f64, half: f64, color: [u8; 3]) -> [Series; 2] {
    [half, -half].map(|d| Series {
        points: vec![(x - half, y - d), (x + half, y + d)],
        color,
        label: String::new(),
    })
}

/// Series colours in legend order.
pub const PALETTE: [[u8; 3]; 6] = [
    [31, 119, 180],
    [214, 39, 40],
    [44, 160, 44],
    [255, 127, 14],
    [148, 103, 189],
    [140, 86, 75],
];

const W: u32 = 720;
const H: u32 = 450;
const L: i64 = 70;
const R: i64 = 20;
const T: i64 = 20;
const B: i64 = 40;

fn text(img: &mut RgbImage, s: &str, x: i64, y: i64, scale: i64) {
    let (x, y, scale) = (x.max(0) as u32, y.max(0) as u32, scale.max(1) as u32);
    skeleton::font::draw_text(img, (x, y), img.width(), s, scale, [0, 0, 0]);
}

fn put(img: &mut RgbImage, x: i64, y: i64, c: [u8; 3]) {
    if x >= 0 && y >= 0 && (x as u32) < img.width() && (y as u32) < img.height() {
        img.put_pixel(x as u32, y as u32, Rgb(c));
    }
}

fn line(img: &mut RgbImage, (x0, y0): (f64, f64), (x1, y1): (f64, f64), c: [u8; 3], thick: i64) {
    let n = ((x1 - x0).abs().max((y1 - y0).abs()).ceil() as i64).max(1);
    for i in 0..=n {
        let t = i as f64 / n as f64;
        let (x, y) = (x0 + t * (x1 - x0), y0 + t * (y1 - y0));
        for d in 0..thick {
            put(img, x.round() as i64 + d / 2, y.round() as i64 + d % 2, c);
        }
    }
}

fn label(v: f64) -> String {
    let a = v.abs();
    if a >= 10_000.0 {
        format!("{:.0}k", v / 1000.0)
    } else if a >= 100.0 || v == 0.0 {
        format!("{v:.0}")
    } else if a >= 1.0 {
        format!("{v:.1}")
    } else {
        format!("{v:.2}")
    }
}

/// Renders series into an image (axes span the data, 5 ticks per axis).
pub fn render(series: &[Series]) -> RgbImage {
    let mut img = RgbImage::from_pixel(W, H, Rgb([255, 255, 255]));
    let pts = series
        .iter()
        .flat_map(|s| s.points.iter())
        .filter(|p| p.0.is_finite() && p.1.is_finite());
    let (mut x0, mut x1, mut y0, mut y1) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    for p in pts {
        x0 = x0.min(p.0);
        x1 = x1.max(p.0);
        y0 = y0.min(p.1);
        y1 = y1.max(p.1);
    }
    if !x0.is_finite() {
        (x0, x1, y0, y1) = (0.0, 1.0, 0.0, 1.0);
    }
    if x1 - x0 < 1e-12 {
        x1 = x0 + 1.0;
    }
    if y1 - y0 < 1e-12 {
        y1 = y0 + 1.0;
    }
    let pad = 0.05 * (y1 - y0);
    let (y0, y1) = (y0 - pad, y1 + pad);
    let pw = (W as i64 - L - R) as f64;
    let ph = (H as i64 - T - B) as f64;
    let map = |x: f64, y: f64| {
        (
            L as f64 + (x - x0) / (x1 - x0) * pw,
            T as f64 + (y1 - y) / (y1 - y0) * ph,
        )
    };
    let grey = [200, 200, 200];
    for k in 0..=4 {
        let f = k as f64 / 4.0;
        let (gx, _) = map(x0 + f * (x1 - x0), y0);
        let (_, gy) = map(x0, y0 + f * (y1 - y0));
        line(&mut img, (gx, T as f64), (gx, T as f64 + ph), grey, 1);
        line(&mut img, (L as f64, gy), (L as f64 + pw, gy), grey, 1);
        text(
            &mut img,
            &label(x0 + f * (x1 - x0)),
            gx as i64 - 10,
            H as i64 - B + 8,
            2,
        );
        text(&mut img, &label(y0 + f * (y1 - y0)), 4, gy as i64 - 5, 2);
    }
    line(
        &mut img,
        (L as f64, T as f64 + ph),
        (L as f64 + pw, T as f64 + ph),
        [0, 0, 0],
        1,
    );
    line(
        &mut img,
        (L as f64, T as f64),
        (L as f64, T as f64 + ph),
        [0, 0, 0],
        1,
    );
    legend(&mut img, series);
    for s in series {
        for w in s.points.windows(2) {
            line(
                &mut img,
                map(w[0].0, w[0].1),
                map(w[1].0, w[1].1),
                s.color,
                2,
            );
        }
        for p in &s.points {
            let (px, py) = map(p.0, p.1);
            for dx in -2..=2 {
                for dy in -2..=2 {
                    put(&mut img, px as i64 + dx, py as i64 + dy, s.color);
                }
            }
        }
    }
    img
}

/// A box in the plot's top-left corner: a swatch and the label of each labelled series.
fn legend(img: &mut RgbImage, series: &[Series]) {
    let entries: Vec<&Series> = series.iter().filter(|s| !s.label.is_empty()).collect();
    if entries.is_empty() {
        return;
    }
    let (scale, row) = (2, 16);
    let width = entries
        .iter()
        .map(|s| skeleton::font::text_width(&s.label, scale))
        .max()
        .unwrap_or(0) as i64
        + 34;
    let (x0, y0) = (L + 8, T + 6);
    let height = row * entries.len() as i64 + 6;
    for y in y0..y0 + height {
        for x in x0..x0 + width {
            let edge = y == y0 || y == y0 + height - 1 || x == x0 || x == x0 + width - 1;
            put(
                img,
                x,
                y,
                if edge {
                    [160, 160, 160]
                } else {
                    [255, 255, 255]
                },
            );
        }
    }
    for (k, s) in entries.iter().enumerate() {
        let y = y0 + 5 + row * k as i64;
        for dy in 2..8 {
            for dx in 6..22 {
                put(img, x0 + dx, y + dy, s.color);
            }
        }
        text(img, &s.label, x0 + 28, y, scale as i64);
    }
}

/// Renders and writes a PNG atomically.
pub fn write_png(path: &Path, series: &[Series]) -> Result<(), String> {
    skeleton::atomic::write_png_atomic(path, &render(series))
        .map_err(|e| format!("{}: {e}", path.display()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_cross_is_two_diagonals_through_its_centre() {
        let [a, b] = cross(1.0, 2.0, 0.5, PALETTE[2]);
        assert_eq!(a.points, [(0.5, 1.5), (1.5, 2.5)]);
        assert_eq!(b.points, [(0.5, 2.5), (1.5, 1.5)]);
        assert!(a.label.is_empty() && b.color == PALETTE[2]);
    }

    #[test]
    fn series_are_drawn_in_their_colours_inside_the_frame() {
        let s = vec![
            Series {
                points: vec![(0.0, 0.0), (1.0, 1.0)],
                color: PALETTE[0],
                label: String::new(),
            },
            Series {
                points: vec![(0.0, 1.0), (1.0, 0.0)],
                color: PALETTE[1],
                label: String::new(),
            },
        ];
        let img = render(&s);
        let count = |c: [u8; 3]| img.pixels().filter(|p| p.0 == c).count();
        assert!(count(PALETTE[0]) > 500 && count(PALETTE[1]) > 500);
        // Near the left edge the rising series is low (large y), the falling one high.
        let mean_y = |c: [u8; 3]| {
            let ys: Vec<u32> = img
                .enumerate_pixels()
                .filter(|(x, _, p)| *x < L as u32 + 20 && p.0 == c)
                .map(|(_, y, _)| y)
                .collect();
            ys.iter().sum::<u32>() as f64 / ys.len().max(1) as f64
        };
        assert!(mean_y(PALETTE[0]) > mean_y(PALETTE[1]) + 200.0);
    }

    /// Labelled series get a swatch each in the legend box, in series order; unlabelled ones
    /// none.
    #[test]
    fn the_legend_shows_a_swatch_per_labelled_series() {
        let flat = |color, label: &str| Series {
            points: vec![(0.0, 0.0), (1.0, 0.0)],
            color,
            label: label.into(),
        };
        let img = render(&[
            flat(PALETTE[0], "ddpg"),
            flat(PALETTE[2], ""),
            flat(PALETTE[1], "evo-ddpg"),
        ]);
        let swatch = |k: i64, c: [u8; 3]| {
            let (x0, y0) = (L + 8 + 6, T + 6 + 5 + 16 * k + 2);
            (x0..x0 + 16)
                .flat_map(|x| (y0..y0 + 6).map(move |y| (x, y)))
                .filter(|&(x, y)| img.get_pixel(x as u32, y as u32).0 == c)
                .count()
        };
        assert_eq!(swatch(0, PALETTE[0]), 96);
        assert_eq!(swatch(1, PALETTE[1]), 96);
        assert_eq!(swatch(2, PALETTE[2]), 0);
    }
}
