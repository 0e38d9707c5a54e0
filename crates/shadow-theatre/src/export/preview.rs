//! Shaded orthographic pictures of a triangle mesh (front, side and top views side by side) to
//! look at an exported print model.

use super::ExportError;
use super::print::TriMesh;
use glam::{DVec2, DVec3};
use image::{Rgb, RgbImage};
use std::path::Path;

/// Orthographic view: (right, up, towards the viewer) axes.
fn axes(view: usize) -> (DVec3, DVec3, DVec3) {
    match view {
        0 => (DVec3::X, DVec3::Y, DVec3::Z),
        1 => (DVec3::NEG_Z, DVec3::Y, DVec3::X),
        _ => (DVec3::X, DVec3::NEG_Z, DVec3::Y),
    }
}

/// Renders `mesh` from the front (+Z), the side (+X) and above (+Y) into one `3·size × size`
/// image: Lambert shading by the face normal (back faces drawn red), a depth buffer per view.
pub fn render_views(mesh: &TriMesh, size: u32) -> RgbImage {
    let mut img = RgbImage::from_pixel(3 * size, size, Rgb([245, 245, 245]));
    let lo = mesh
        .positions
        .iter()
        .fold(DVec3::INFINITY, |a, &b| a.min(b));
    let hi = mesh
        .positions
        .iter()
        .fold(DVec3::NEG_INFINITY, |a, &b| a.max(b));
    if !lo.is_finite() {
        return img;
    }
    let centre = (lo + hi) * 0.5;
    let extent = (hi - lo).max_element().max(1e-9);
    let scale = f64::from(size) * 0.9 / extent;
    let light = DVec3::new(0.3, 0.8, 0.5).normalize();
    for view in 0..3 {
        let (right, up, toward) = axes(view);
        let mut depth = vec![f64::NEG_INFINITY; (size * size) as usize];
        let project = |p: DVec3| {
            let q = p - centre;
            DVec2::new(
                f64::from(size) * 0.5 + q.dot(right) * scale,
                f64::from(size) * 0.5 - q.dot(up) * scale,
            )
        };
        for t in &mesh.triangles {
            let get = |i: u32| mesh.positions.get(i as usize).copied();
            let (Some(a), Some(b), Some(c)) = (get(t[0]), get(t[1]), get(t[2])) else {
                continue;
            };
            let n = (b - a).cross(c - a).normalize_or_zero();
            let facing = n.dot(toward);
            let shade = 0.25 + 0.75 * n.dot(light).max(0.0);
            let colour = if facing >= 0.0 {
                let g = (shade * 235.0) as u8;
                Rgb([g, g, (shade * 250.0).min(255.0) as u8])
            } else {
                Rgb([200, 40, 40])
            };
            let (pa, pb, pc) = (project(a), project(b), project(c));
            let (da, db, dc) = (a.dot(toward), b.dot(toward), c.dot(toward));
            let area = (pb - pa).perp_dot(pc - pa);
            if area.abs() < 1e-12 {
                continue;
            }
            let x0 = pa.x.min(pb.x).min(pc.x).floor().max(0.0) as u32;
            let x1 = (pa.x.max(pb.x).max(pc.x).ceil().max(0.0) as u32).min(size - 1);
            let y0 = pa.y.min(pb.y).min(pc.y).floor().max(0.0) as u32;
            let y1 = (pa.y.max(pb.y).max(pc.y).ceil().max(0.0) as u32).min(size - 1);
            for y in y0..=y1 {
                for x in x0..=x1 {
                    let p = DVec2::new(f64::from(x) + 0.5, f64::from(y) + 0.5);
                    let wa = (pb - p).perp_dot(pc - p) / area;
                    let wb = (pc - p).perp_dot(pa - p) / area;
                    let wc = 1.0 - wa - wb;
                    if wa < 0.0 || wb < 0.0 || wc < 0.0 {
                        continue;
                    }
                    let d = wa * da + wb * db + wc * dc;
                    let slot = &mut depth[(y * size + x) as usize];
                    if d > *slot {
                        *slot = d;
                        img.put_pixel(view as u32 * size + x, y, colour);
                    }
                }
            }
        }
    }
    img
}

/// Writes [`render_views`] to `path` (PNG, atomically).
pub fn write_views_png(path: &Path, mesh: &TriMesh, size: u32) -> Result<(), ExportError> {
    let img = render_views(mesh, size.max(16));
    skeleton::atomic::write_png_atomic(path, &img).map_err(|message| ExportError::Invalid {
        file: path.display().to_string(),
        place: "PNG".into(),
        message,
    })
}
