//! A PNG view of the candidate set like the thesis' Fig. 4.7: one panel per ranking method, all
//! scenes as grey dots at their 2-D MDS coordinates and the method's top k as red discs
//! (the best one ringed), on the same axes so panels compare directly.

use crate::{RankError, Result};
use image::{Rgb, RgbImage};
use std::path::Path;

const PANEL: u32 = 360;
const MARGIN: u32 = 20;
const GREY: Rgb<u8> = Rgb([170, 170, 170]);
const RED: Rgb<u8> = Rgb([210, 30, 30]);
const BLACK: Rgb<u8> = Rgb([0, 0, 0]);
const WHITE: Rgb<u8> = Rgb([255, 255, 255]);

fn disc(img: &mut RgbImage, cx: f64, cy: f64, r: f64, c: Rgb<u8>) {
    let (w, h) = img.dimensions();
    let (x0, x1) = (
        (cx - r).floor().max(0.0) as u32,
        (cx + r).ceil().max(0.0) as u32,
    );
    let (y0, y1) = (
        (cy - r).floor().max(0.0) as u32,
        (cy + r).ceil().max(0.0) as u32,
    );
    for y in y0..=y1.min(h.saturating_sub(1)) {
        for x in x0..=x1.min(w.saturating_sub(1)) {
            let (dx, dy) = (x as f64 + 0.5 - cx, y as f64 + 0.5 - cy);
            if dx * dx + dy * dy <= r * r {
                img.put_pixel(x, y, c);
            }
        }
    }
}

fn ring(img: &mut RgbImage, cx: f64, cy: f64, r: f64, c: Rgb<u8>) {
    let (w, h) = img.dimensions();
    let steps = (r * 12.0) as usize + 8;
    for k in 0..steps {
        let t = k as f64 / steps as f64 * std::f64::consts::TAU;
        let (x, y) = (cx + r * t.cos(), cy + r * t.sin());
        if x >= 0.0 && y >= 0.0 && (x as u32) < w && (y as u32) < h {
            img.put_pixel(x as u32, y as u32, c);
        }
    }
}

/// 5×7 capitals for the panel titles (rows top to bottom, bit 4 = left column).
fn glyph(c: char) -> [u8; 7] {
    match c {
        'A' => [0x0E, 0x11, 0x11, 0x1F, 0x11, 0x11, 0x11],
        'C' => [0x0E, 0x11, 0x10, 0x10, 0x10, 0x11, 0x0E],
        'D' => [0x1E, 0x11, 0x11, 0x11, 0x11, 0x11, 0x1E],
        'E' => [0x1F, 0x10, 0x10, 0x1E, 0x10, 0x10, 0x1F],
        'G' => [0x0E, 0x11, 0x10, 0x17, 0x11, 0x11, 0x0F],
        'I' => [0x0E, 0x04, 0x04, 0x04, 0x04, 0x04, 0x0E],
        'K' => [0x11, 0x12, 0x14, 0x18, 0x14, 0x12, 0x11],
        'L' => [0x10, 0x10, 0x10, 0x10, 0x10, 0x10, 0x1F],
        'M' => [0x11, 0x1B, 0x15, 0x15, 0x11, 0x11, 0x11],
        'N' => [0x11, 0x19, 0x15, 0x13, 0x11, 0x11, 0x11],
        'O' => [0x0E, 0x11, 0x11, 0x11, 0x11, 0x11, 0x0E],
        'P' => [0x1E, 0x11, 0x11, 0x1E, 0x10, 0x10, 0x10],
        'Q' => [0x0E, 0x11, 0x11, 0x11, 0x15, 0x12, 0x0D],
        'R' => [0x1E, 0x11, 0x11, 0x1E, 0x14, 0x12, 0x11],
        'S' => [0x0F, 0x10, 0x10, 0x0E, 0x01, 0x01, 0x1E],
        'T' => [0x1F, 0x04, 0x04, 0x04, 0x04, 0x04, 0x04],
        'U' => [0x11, 0x11, 0x11, 0x11, 0x11, 0x11, 0x0E],
        'V' => [0x11, 0x11, 0x11, 0x11, 0x11, 0x0A, 0x04],
        'Y' => [0x11, 0x11, 0x0A, 0x04, 0x04, 0x04, 0x04],
        '-' => [0x00, 0x00, 0x00, 0x1F, 0x00, 0x00, 0x00],
        '0' => [0x0E, 0x11, 0x13, 0x15, 0x19, 0x11, 0x0E],
        '1' => [0x04, 0x0C, 0x04, 0x04, 0x04, 0x04, 0x0E],
        '2' => [0x0E, 0x11, 0x01, 0x02, 0x04, 0x08, 0x1F],
        '3' => [0x1E, 0x01, 0x01, 0x0E, 0x01, 0x01, 0x1E],
        '4' => [0x02, 0x06, 0x0A, 0x12, 0x1F, 0x02, 0x02],
        '5' => [0x1F, 0x10, 0x1E, 0x01, 0x01, 0x11, 0x0E],
        '6' => [0x06, 0x08, 0x10, 0x1E, 0x11, 0x11, 0x0E],
        '7' => [0x1F, 0x01, 0x02, 0x04, 0x08, 0x08, 0x08],
        '8' => [0x0E, 0x11, 0x11, 0x0E, 0x11, 0x11, 0x0E],
        '9' => [0x0E, 0x11, 0x11, 0x0F, 0x01, 0x02, 0x0C],
        _ => [0; 7],
    }
}

/// Writes `text` (upper-cased) at (x, y) with 2-pixel dots.
fn label(img: &mut RgbImage, x: u32, y: u32, text: &str) {
    let (w, h) = img.dimensions();
    for (k, c) in text.to_uppercase().chars().enumerate() {
        let g = glyph(c);
        for (row, bits) in g.iter().enumerate() {
            for col in 0..5u32 {
                if bits >> (4 - col) & 1 == 1 {
                    for (dx, dy) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
                        let px = x + k as u32 * 12 + col * 2 + dx;
                        let py = y + row as u32 * 2 + dy;
                        if px < w && py < h {
                            img.put_pixel(px, py, BLACK);
                        }
                    }
                }
            }
        }
    }
}

/// Draws `panels` (method name, selected indices best first) side by side over `points`.
/// Returns the image; [`write_scatter`] saves it.
pub fn scatter(points: &[[f64; 2]], panels: &[(&str, &[usize])]) -> Result<RgbImage> {
    if points
        .iter()
        .any(|p| !p[0].is_finite() || !p[1].is_finite())
    {
        return Err(RankError::Invalid {
            what: "scatter points".into(),
            why: "a coordinate is not finite".into(),
        });
    }
    let count = panels.len().max(1) as u32;
    let mut img = RgbImage::from_pixel(PANEL * count, PANEL, WHITE);
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for p in points {
        for a in 0..2 {
            lo[a] = lo[a].min(p[a]);
            hi[a] = hi[a].max(p[a]);
        }
    }
    let span = (hi[0] - lo[0]).max(hi[1] - lo[1]).max(1e-12);
    let inner = (PANEL - 2 * MARGIN) as f64;
    let to_px = |p: &[f64; 2], panel: u32| {
        let x = MARGIN as f64 + (p[0] - lo[0]) / span * inner + (PANEL * panel) as f64;
        let y = PANEL as f64 - MARGIN as f64 - (p[1] - lo[1]) / span * inner;
        (x, y)
    };
    for (k, (name, sel)) in panels.iter().enumerate() {
        let k = k as u32;
        label(&mut img, k * PANEL + 6, 4, name);
        // Frame.
        for i in 0..PANEL {
            for (x, y) in [(k * PANEL + i, 0), (k * PANEL + i, PANEL - 1)] {
                img.put_pixel(x, y, BLACK);
            }
            for (x, y) in [(k * PANEL, i), (k * PANEL + PANEL - 1, i)] {
                img.put_pixel(x, y, BLACK);
            }
        }
        for p in points {
            let (x, y) = to_px(p, k);
            disc(&mut img, x, y, 2.0, GREY);
        }
        for (rank, &i) in sel.iter().enumerate() {
            let p = points.get(i).ok_or_else(|| RankError::Invalid {
                what: format!("panel {k}"),
                why: format!("selected scene {i} has no point"),
            })?;
            let (x, y) = to_px(p, k);
            disc(&mut img, x, y, 5.0, RED);
            ring(&mut img, x, y, 5.5, BLACK);
            if rank == 0 {
                ring(&mut img, x, y, 8.5, BLACK);
            }
        }
    }
    Ok(img)
}

/// Writes the scatter PNG atomically.
pub fn write_scatter(path: &Path, points: &[[f64; 2]], panels: &[(&str, &[usize])]) -> Result<()> {
    let img = scatter(points, panels)?;
    skeleton::atomic::write_png_atomic(path, &img).map_err(|what| RankError::File {
        path: path.to_path_buf(),
        what,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn selected_points_are_red_in_their_panel_only() {
        let pts = [[0.0, 0.0], [1.0, 1.0], [0.0, 1.0]];
        let img = scatter(&pts, &[("a", &[1]), ("b", &[2])]).unwrap();
        assert_eq!(img.dimensions(), (2 * PANEL, PANEL));
        let inner = PANEL - 2 * MARGIN;
        // Point 1 at the top right of panel 0: red there, grey in panel 1.
        let (x, y) = (MARGIN + inner, MARGIN);
        assert_eq!(*img.get_pixel(x, y), RED);
        assert_eq!(*img.get_pixel(PANEL + x, y), GREY);
        assert_eq!(*img.get_pixel(PANEL + MARGIN, MARGIN), RED);
        assert!(scatter(&pts, &[("a", &[5])]).is_err());
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("s.png");
        write_scatter(&p, &pts, &[("a", &[0])]).unwrap();
        assert_eq!(image::open(&p).unwrap().width(), PANEL);
    }
}
