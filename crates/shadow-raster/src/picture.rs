//! Pictures of shadows: a candidate's shadow with every actor in its own colour and the target
//! contour drawn over it (the style of thesis Fig. 3.8), the mismatch map of the coverage term
//! (T \ S, S \ T, T ∩ S of Eq. 3.3, as in Fig. 3.3), and a captioned contact sheet of a batch.

use image::{Rgb, RgbImage};
use std::path::Path;

use crate::raster::ShadowImage;
use crate::target::Target;

/// Actor colours: bit `a` of a pixel mask is drawn in `PALETTE[a % 8]` (Tableau 10, less the
/// grey and olive that read as background or mismatch colours).
pub const PALETTE: [[u8; 3]; 8] = [
    [31, 119, 180],  // blue
    [255, 127, 14],  // orange
    [44, 160, 44],   // green
    [214, 39, 40],   // red
    [148, 103, 189], // purple
    [140, 86, 75],   // brown
    [227, 119, 194], // pink
    [23, 190, 207],  // cyan
];
/// The lit screen.
pub const BACKGROUND: [u8; 3] = [246, 244, 238];
/// Target contours and caption text.
pub const INK: [u8; 3] = [20, 20, 20];
/// Mismatch map colours: target not covered, shadow outside the target, both.
pub const MISSED: [u8; 3] = [40, 170, 60];
pub const SPILLED: [u8; 3] = [220, 40, 40];
pub const MATCHED: [u8; 3] = [150, 150, 150];
/// Contact sheet: background between tiles, margin in pixels.
pub const SHEET_BACKGROUND: [u8; 3] = [200, 200, 200];
pub const SHEET_MARGIN: u32 = 6;
/// Caption glyphs are the 3 × 5 font scaled by this.
pub const CAPTION_SCALE: u32 = 2;
/// Height of the caption band under each tile (when any caption is given).
pub const CAPTION_BAND: u32 = 5 * CAPTION_SCALE + 4;
/// Each further overlapping actor darkens the mixed colour by this factor.
const OVERLAP_DARKEN: f32 = 0.75;

#[derive(Debug, thiserror::Error)]
pub enum PictureError {
    #[error("{path}: cannot write PNG: {message}")]
    Write { path: String, message: String },
}

/// Colour of a pixel whose actor mask is `mask`: the background for none, the actor's palette
/// colour for one, and for `k > 1` the mean of their colours darkened by `0.75^(k−1)`.
pub fn mask_colour(mask: u32) -> [u8; 3] {
    let k = mask.count_ones();
    if k == 0 {
        return BACKGROUND;
    }
    let mut sum = [0.0f32; 3];
    for a in (0..32).filter(|a| mask & (1 << a) != 0) {
        let c = PALETTE[a % PALETTE.len()];
        for (s, v) in sum.iter_mut().zip(c) {
            *s += f32::from(v);
        }
    }
    let scale = OVERLAP_DARKEN.powi(k as i32 - 1) / k as f32;
    sum.map(|s| (s * scale).round().clamp(0.0, 255.0) as u8)
}

/// [`shadow_overlay_scaled`] at one output pixel per shadow pixel.
pub fn shadow_overlay(image: &ShadowImage, target: Option<&Target>) -> RgbImage {
    shadow_overlay_scaled(image, target, 1)
}

/// Each shadow pixel as a `scale × scale` block in its [`mask_colour`], with the target's
/// contours (if any) as closed 1-pixel [`INK`] polylines. Target coordinates are stretched to
/// the shadow image when their sizes differ.
pub fn shadow_overlay_scaled(image: &ShadowImage, target: Option<&Target>, scale: u32) -> RgbImage {
    let scale = scale.max(1);
    let mut out = RgbImage::from_pixel(image.width * scale, image.height * scale, Rgb(BACKGROUND));
    for (y, row) in (0..image.height).zip(image.bits.chunks(image.width.max(1) as usize)) {
        for (x, &mask) in (0..image.width).zip(row) {
            if mask != 0 {
                fill_block(
                    &mut out,
                    x * scale,
                    y * scale,
                    scale,
                    scale,
                    mask_colour(mask),
                );
            }
        }
    }
    if let Some(target) = target {
        draw_contours(&mut out, target, image.width, image.height, scale);
    }
    out
}

/// Mismatch map of shadow `S` against target `T` (thesis Fig. 3.3): [`MISSED`] on T \ S,
/// [`SPILLED`] on S \ T, [`MATCHED`] on T ∩ S, [`BACKGROUND`] elsewhere; as large as the larger
/// of the two (outside an image its pixels count as empty).
pub fn mismatch_map(image: &ShadowImage, target: &Target) -> RgbImage {
    let width = image.width.max(target.mask.width as u32);
    let height = image.height.max(target.mask.height as u32);
    RgbImage::from_fn(width, height, |x, y| {
        let s = image.get(x, y).is_some_and(|m| m != 0);
        let t = target.mask.get(i64::from(x), i64::from(y));
        Rgb(match (t, s) {
            (true, false) => MISSED,
            (false, true) => SPILLED,
            (true, true) => MATCHED,
            (false, false) => BACKGROUND,
        })
    })
}

/// Tiles in a grid of `columns` (at least one) on [`SHEET_BACKGROUND`] with
/// [`SHEET_MARGIN`] around every cell; cells are as large as the largest tile, each tile at
/// its cell's top left. When any caption is non-empty every cell gets a [`CAPTION_BAND`]
/// below the tile, where `captions[i]` is written in the 3 × 5 font (digits, letters, `.,:;-+=/%()_#?`;
/// lower case is drawn as upper case, anything else as `?`), clipped to the cell.
pub fn contact_sheet(tiles: &[RgbImage], columns: usize, captions: &[String]) -> RgbImage {
    let m = SHEET_MARGIN;
    let cols = columns.clamp(1, tiles.len().max(1)) as u32;
    let rows = tiles.len().div_ceil(cols as usize) as u32;
    let cell_w = tiles.iter().map(RgbImage::width).max().unwrap_or(0);
    let cell_h = tiles.iter().map(RgbImage::height).max().unwrap_or(0);
    let band = if captions.iter().any(|c| !c.is_empty()) {
        CAPTION_BAND
    } else {
        0
    };
    let width = m + cols * (cell_w + m);
    let height = m + rows * (cell_h + band + m);
    let mut sheet = RgbImage::from_pixel(width, height, Rgb(SHEET_BACKGROUND));
    for (i, tile) in tiles.iter().enumerate() {
        let (c, r) = (i as u32 % cols, i as u32 / cols);
        let (x0, y0) = (m + c * (cell_w + m), m + r * (cell_h + band + m));
        for (x, y, p) in tile.enumerate_pixels() {
            sheet.put_pixel(x0 + x, y0 + y, *p);
        }
        if let Some(caption) = captions.get(i).filter(|_| band > 0) {
            skeleton::font::draw_text(
                &mut sheet,
                (x0, y0 + cell_h + 2),
                x0 + cell_w,
                caption,
                CAPTION_SCALE,
                INK,
            );
        }
    }
    sheet
}

/// Writes `img` as PNG atomically.
pub fn write_png(path: &Path, img: &RgbImage) -> Result<(), PictureError> {
    skeleton::atomic::write_png_atomic(path, img).map_err(|message| PictureError::Write {
        path: path.display().to_string(),
        message,
    })
}

fn fill_block(img: &mut RgbImage, x0: u32, y0: u32, w: u32, h: u32, colour: [u8; 3]) {
    for y in y0..(y0 + h).min(img.height()) {
        for x in x0..(x0 + w).min(img.width()) {
            img.put_pixel(x, y, Rgb(colour));
        }
    }
}

fn draw_contours(out: &mut RgbImage, target: &Target, width: u32, height: u32, scale: u32) {
    let (mw, mh) = (target.mask.width, target.mask.height);
    if mw == 0 || mh == 0 {
        return;
    }
    let sx = width as f32 / mw as f32 * scale as f32;
    let sy = height as f32 / mh as f32 * scale as f32;
    let to_pixel = |p: glam::Vec2| [(p.x * sx).floor() as i64, (p.y * sy).floor() as i64];
    for contour in &target.contours {
        let points: Vec<[i64; 2]> = contour
            .samples
            .iter()
            .map(|s| to_pixel(s.position))
            .collect();
        for (k, &a) in points.iter().enumerate() {
            let b = points.get(k + 1).or(points.first()).copied().unwrap_or(a);
            draw_line(out, a, b, INK);
        }
    }
}

/// Bresenham's line from `a` to `b`, both ends included, clipped to the image.
fn draw_line(img: &mut RgbImage, a: [i64; 2], b: [i64; 2], colour: [u8; 3]) {
    let (dx, dy) = ((b[0] - a[0]).abs(), -(b[1] - a[1]).abs());
    let (sx, sy) = ((b[0] - a[0]).signum(), (b[1] - a[1]).signum());
    let (mut x, mut y, mut err) = (a[0], a[1], dx + dy);
    loop {
        if (0..i64::from(img.width())).contains(&x) && (0..i64::from(img.height())).contains(&y) {
            img.put_pixel(x as u32, y as u32, Rgb(colour));
        }
        if x == b[0] && y == b[1] {
            break;
        }
        let e2 = 2 * err;
        if e2 >= dy {
            err += dy;
            x += sx;
        }
        if e2 <= dx {
            err += dx;
            y += sy;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::target::{Mask, TargetOptions};

    /// 32 × 32: actor 0 on x ∈ [2, 14), actor 1 on x ∈ [10, 22), both for y ∈ [2, 30).
    fn two_actors() -> ShadowImage {
        let mut img = ShadowImage::new(32, 32);
        for y in 2..30 {
            for x in 2..22 {
                let mut m = 0;
                if x < 14 {
                    m |= 1;
                }
                if x >= 10 {
                    m |= 2;
                }
                img.bits[y * 32 + x] = m;
            }
        }
        img
    }

    /// The square x ∈ [16, 28), y ∈ [8, 24).
    fn square_target() -> Target {
        let mask = Mask::from_fn(32, 32, |x, y| (16..28).contains(&x) && (8..24).contains(&y));
        Target::from_mask(mask, &TargetOptions::default())
    }

    fn at(img: &RgbImage, x: u32, y: u32) -> [u8; 3] {
        img.get_pixel(x, y).0
    }

    #[test]
    fn overlay_colours_actors_mixes_overlaps_and_draws_the_contour() {
        let img = shadow_overlay(&two_actors(), Some(&square_target()));
        assert_eq!(img.dimensions(), (32, 32));
        assert_eq!(at(&img, 4, 16), PALETTE[0]);
        assert_eq!(at(&img, 18, 4), PALETTE[1]);
        // Mean of blue (31,119,180) and orange (255,127,14), times 0.75.
        assert_eq!(at(&img, 12, 16), [107, 92, 73]);
        assert_eq!(at(&img, 30, 1), BACKGROUND);
        // Contour: the square's edges (marching squares passes between pixel centres, the
        // line lands on the pixel right of / below each edge line).
        for (x, y) in [(16, 16), (28, 16), (20, 8), (24, 24), (16, 12), (28, 20)] {
            assert_eq!(at(&img, x, y), INK, "({x}, {y})");
        }
        // Inside the target: actor 1 up to x = 21, background after; neither inked.
        assert_eq!(at(&img, 18, 16), PALETTE[1]);
        assert_eq!(at(&img, 24, 16), BACKGROUND);
        assert_eq!(at(&img, 17, 16), PALETTE[1]);
        assert_eq!(at(&img, 27, 16), BACKGROUND);
        let inked = img.pixels().filter(|p| p.0 == INK).count();
        // Perimeter 2·(12 + 16) = 56 pixels, corners cut: between 50 and 60.
        assert!((50..=60).contains(&inked), "{inked}");
    }

    #[test]
    fn three_overlapping_actors_are_darker_than_two() {
        let two = mask_colour(0b011);
        let three = mask_colour(0b111);
        let luma = |c: [u8; 3]| c.iter().map(|&v| u32::from(v)).sum::<u32>();
        assert!(luma(three) < luma(two), "{three:?} vs {two:?}");
        assert_eq!(
            mask_colour(1 << 9),
            PALETTE[1],
            "the palette repeats after 8"
        );
        let distinct: std::collections::HashSet<[u8; 3]> = PALETTE.into_iter().collect();
        assert_eq!(distinct.len(), 8);
    }

    #[test]
    fn scaled_overlay_repeats_pixels_and_keeps_the_contour_thin() {
        let img = shadow_overlay_scaled(&two_actors(), Some(&square_target()), 3);
        assert_eq!(img.dimensions(), (96, 96));
        assert_eq!(at(&img, 3 * 4 + 2, 3 * 16 + 1), PALETTE[0]);
        assert_eq!(at(&img, 3 * 16, 3 * 16 + 1), INK);
        assert_eq!(
            at(&img, 3 * 16 + 1, 3 * 16 + 1),
            PALETTE[1],
            "one pixel wide"
        );
    }

    #[test]
    fn mismatch_map_colours_the_three_set_differences() {
        let img = mismatch_map(&two_actors(), &square_target());
        assert_eq!(at(&img, 18, 16), MATCHED);
        assert_eq!(at(&img, 25, 16), MISSED);
        assert_eq!(at(&img, 5, 5), SPILLED);
        assert_eq!(at(&img, 12, 16), SPILLED, "overlaps count once");
        assert_eq!(at(&img, 30, 30), BACKGROUND);
        let count = |c| img.pixels().filter(|p| p.0 == c).count();
        // T ∩ S: x ∈ [16, 22) × y ∈ [8, 24) = 6 · 16.
        assert_eq!(count(MATCHED), 96);
        assert_eq!(count(MISSED), 12 * 16 - 96);
        assert_eq!(count(SPILLED), 20 * 28 - 96);
    }

    #[test]
    fn contact_sheet_places_tiles_in_rows_with_captions() {
        let solid = |w, h, c| RgbImage::from_pixel(w, h, Rgb(c));
        let tiles = vec![
            solid(10, 8, [255, 0, 0]),
            solid(10, 8, [0, 255, 0]),
            solid(6, 4, [0, 0, 255]),
        ];
        let captions: Vec<String> = ["1", "22", "7"].iter().map(|s| s.to_string()).collect();
        let sheet = contact_sheet(&tiles, 2, &captions);
        let (m, band) = (SHEET_MARGIN, CAPTION_BAND);
        assert_eq!(
            sheet.dimensions(),
            (m + 2 * (10 + m), m + 2 * (8 + band + m))
        );
        assert_eq!(at(&sheet, m, m), [255, 0, 0]);
        assert_eq!(at(&sheet, m + 9, m + 7), [255, 0, 0]);
        assert_eq!(at(&sheet, m + 10, m), SHEET_BACKGROUND);
        assert_eq!(at(&sheet, 2 * m + 10, m), [0, 255, 0]);
        let row2 = m + 8 + band + m;
        assert_eq!(at(&sheet, m, row2), [0, 0, 255]);
        assert_eq!(
            at(&sheet, m + 6, row2),
            SHEET_BACKGROUND,
            "smaller tile, top left"
        );
        // "1": top row .X. at scale 2 → columns 2..4 of the glyph inked, 0..2 not.
        let cap_y = m + 8 + 2;
        assert_eq!(at(&sheet, m + 2, cap_y), INK);
        assert_eq!(at(&sheet, m, cap_y), SHEET_BACKGROUND);
        // Bottom row of "1" is XXX.
        assert_eq!(at(&sheet, m, cap_y + 9), INK);
        let no_captions = contact_sheet(&tiles, 5, &[]);
        assert_eq!(no_captions.dimensions(), (m + 3 * (10 + m), m + 8 + m));
    }

    #[test]
    fn png_round_trips_and_a_bad_path_is_named() {
        let dir = tempfile::tempdir().unwrap();
        let img = shadow_overlay(&two_actors(), Some(&square_target()));
        let path = dir.path().join("overlay.png");
        write_png(&path, &img).unwrap();
        let back = image::open(&path).unwrap().to_rgb8();
        assert_eq!(back, img);
        let bad = dir.path().join("missing/overlay.png");
        let e = write_png(&bad, &img).unwrap_err();
        assert!(
            e.to_string()
                .contains("missing/overlay.png: cannot write PNG"),
            "{e}"
        );
    }

    /// Real body pictures; written as PNGs when `CHOREO_PICTURE_DIR` names a folder.
    mod body {
        use super::*;
        use crate::lod::{
            DEFAULT_LOD_TRIANGLES, decimate, evaluation_poses, floor_placement, silhouette_iou,
            stand_point,
        };
        use crate::raster::{ActorMesh, rasterize_actors};
        use crate::stage::Stage;
        use glam::Vec3;
        use skeleton::mesh::SkinnedMesh;

        fn save(name: &str, img: &RgbImage) {
            if let Some(dir) = std::env::var_os("CHOREO_PICTURE_DIR") {
                write_png(&Path::new(&dir).join(name), img).unwrap();
            }
        }

        fn posed(mesh: &SkinnedMesh, pose: &skeleton::Pose, spot: Vec3) -> Vec<Vec3> {
            let mut p = skeleton::skinning::skin_pose(mesh, pose);
            let shift = floor_placement(&p, spot);
            p.iter_mut().for_each(|v| *v += shift);
            p
        }

        fn load_body() -> SkinnedMesh {
            let path = skeleton::data::test_assets_dir().join("body/makehuman_cmu_mb.glb");
            skeleton::mesh::load_gltf(&path).unwrap()
        }

        #[test]
        fn lod_against_full_pictures_agree_with_the_reported_iou() {
            let full = load_body();
            let lod = decimate(&full, DEFAULT_LOD_TRIANGLES).unwrap();
            // The default stage zoomed in on the actor: 2.8 m of screen at 384², 137 px/m.
            let mut stage = Stage::default();
            stage.screen.center.y = 1.4;
            stage.screen.width = 2.8;
            stage.screen.height = 2.8;
            stage.screen.resolution = [384, 384];
            stage.validate("zoomed").unwrap();
            let poses = evaluation_poses(&full);
            let report = silhouette_iou(
                &full,
                &lod,
                &poses.iter().map(|(_, p)| p.clone()).collect::<Vec<_>>(),
                &stage,
            )
            .unwrap();
            let (mut tiles, mut captions) = (Vec::new(), Vec::new());
            for ((name, pose), iou) in poses.iter().zip(&report.iou_per_pose) {
                let a = posed(&full, pose, stand_point(&stage));
                let shift = floor_placement(
                    &skeleton::skinning::skin_pose(&full, pose),
                    stand_point(&stage),
                );
                let b: Vec<Vec3> = skeleton::skinning::skin_pose(&lod, pose)
                    .into_iter()
                    .map(|v| v + shift)
                    .collect();
                let actor = |positions: &[Vec3], indices: &[u32]| -> ShadowImage {
                    let mut img = ShadowImage::default();
                    rasterize_actors(&stage, &[ActorMesh { positions, indices }], &mut img)
                        .unwrap();
                    img
                };
                let full_img = actor(&a, &full.indices);
                let lod_img = actor(&b, &lod.indices);
                // Full mesh as the target, LOD as the shadow: grey / (grey + green + red) = IoU.
                let mask = Mask::from_fn(384, 384, |x, y| full_img.bits[y * 384 + x] != 0);
                let target = Target::from_mask(mask, &TargetOptions::default());
                let map = mismatch_map(&lod_img, &target);
                let count = |c| map.pixels().filter(|p| p.0 == c).count() as f64;
                let (m, g, r) = (count(MATCHED), count(MISSED), count(SPILLED));
                assert!((m / (m + g + r) - iou).abs() < 1e-12, "{name}: {iou}");
                tiles.push(map);
                captions.push(format!("{name} {iou:.3}"));
            }
            let sheet = contact_sheet(&tiles, 3, &captions);
            assert_eq!(sheet.width(), SHEET_MARGIN + 3 * (384 + SHEET_MARGIN));
            save("lod_vs_full_mismatch.png", &sheet);
        }

        #[test]
        fn three_actors_under_a_rabbit_target_keep_their_colours() {
            let full = load_body();
            let stage = Stage::default();
            let poses = evaluation_poses(&full);
            let spots = [
                Vec3::new(-0.9, 0.0, 0.3),
                Vec3::new(0.1, 0.0, 0.6),
                Vec3::new(0.7, 0.0, 0.5),
            ];
            let picks = [1, 3, 5];
            let bodies: Vec<Vec<Vec3>> = picks
                .iter()
                .zip(spots)
                .map(|(&k, spot)| posed(&full, &poses[k].1, spot))
                .collect();
            let actors: Vec<ActorMesh> = bodies
                .iter()
                .map(|p| ActorMesh {
                    positions: p,
                    indices: &full.indices,
                })
                .collect();
            let mut img = ShadowImage::default();
            rasterize_actors(&stage, &actors, &mut img).unwrap();
            let path = skeleton::data::test_assets_dir().join("silhouettes/mdi/rabbit_filled.png");
            let target = Target::read_png(&path, &TargetOptions::default()).unwrap();
            let overlay = shadow_overlay_scaled(&img, Some(&target), 2);
            save("three_actors_rabbit.png", &overlay);
            // Every 2 × 2 block not crossed by the contour shows its mask's colour.
            let mut seen = [0usize; 8];
            for (y, row) in img.bits.chunks(256).enumerate() {
                for (x, &mask) in row.iter().enumerate() {
                    let (px, py) = (2 * x as u32, 2 * y as u32);
                    let block = [(0, 0), (1, 0), (0, 1), (1, 1)]
                        .map(|(dx, dy)| at(&overlay, px + dx, py + dy));
                    if block.contains(&INK) {
                        continue;
                    }
                    assert!(block.iter().all(|&c| c == mask_colour(mask)), "({x}, {y})");
                    seen[mask as usize & 7] += 1;
                }
            }
            // Each actor alone, some overlap of two, and the background all appear.
            for m in [0, 1, 2, 4] {
                assert!(seen[m] > 100, "{seen:?}");
            }
            assert!(seen[3] + seen[5] + seen[6] + seen[7] > 0, "{seen:?}");
            let inked = overlay.pixels().filter(|p| p.0 == INK).count() as f32;
            let length: f32 = target.contours.iter().map(|c| c.length).sum();
            // A 1-px line at scale 2 covers between one and two pixels per pixel of length.
            assert!(
                inked > 1.5 * length && inked < 3.0 * length,
                "{inked} vs {length}"
            );
        }
    }
}
