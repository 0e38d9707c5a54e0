use super::Bitmap;
use glam::{DVec2, Vec3};

/// Orthographic view direction (right-handed, Y up; the body faces +Z).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum View {
    /// From +Z looking at −Z: image right = +X, up = +Y.
    Front,
    /// From +X looking at −X: image right = −Z, up = +Y.
    Side,
    /// From +Y looking down: image right = +X, up = −Z.
    Top,
}

impl View {
    /// Image-plane coordinates (right, up) of a world point, in metres.
    pub fn project(self, p: Vec3) -> DVec2 {
        let p = p.as_dvec3();
        match self {
            View::Front => DVec2::new(p.x, p.y),
            View::Side => DVec2::new(-p.z, p.y),
            View::Top => DVec2::new(p.x, -p.z),
        }
    }
}

/// How image-plane metres map to pixels: `centre` lands on the centre of pixel
/// `(width/2, height/2)`, `pixels_per_metre` is the scale (square pixels). Pixel `(x, y)`
/// covers `[x, x+1) × [y, y+1)` in continuous pixel coordinates; rows go down.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Framing {
    pub centre: DVec2,
    pub pixels_per_metre: f64,
}

impl Framing {
    /// The framing of `choreo silhouette` and of the reference silhouettes in `assets/body/`:
    /// a fixed 2 m × 2 m field of view (`size / 2` pixels per metre) centred at
    /// (0, 0.05) m in the image plane. Measured on the reference PNGs (the body spans
    /// x ±0.496 m, y −0.817…0.849 m and lands on columns 128..383, rows 51..477 of 512); with
    /// [`Coverage::Reference`] it gives IoU 0.9989 (rest) and 0.9947 (arms raised) against them.
    pub fn body(size: u32) -> Self {
        Self {
            centre: DVec2::new(0.0, 0.05),
            pixels_per_metre: f64::from(size) / 2.0,
        }
    }

    /// Fits the box `bbox = (min, max)` (image-plane metres) into a `size`×`size` image: the box
    /// centre goes to the image centre and its larger side spans `size * (1 − 2·margin)` pixels.
    pub fn fit(bbox: (DVec2, DVec2), size: u32, margin: f64) -> Self {
        let (min, max) = bbox;
        let extent = (max - min).max_element();
        let usable = f64::from(size) * (1.0 - 2.0 * margin);
        let pixels_per_metre = if extent > 0.0 && extent.is_finite() {
            usable / extent
        } else {
            1.0
        };
        Self {
            centre: (min + max) * 0.5,
            pixels_per_metre,
        }
    }

    /// Continuous pixel coordinates of an image-plane point in a `width`×`height` image.
    pub fn to_pixel(&self, q: DVec2, width: u32, height: u32) -> DVec2 {
        let cx = f64::from(width / 2) + 0.5;
        let cy = f64::from(height / 2) + 0.5;
        DVec2::new(
            cx + (q.x - self.centre.x) * self.pixels_per_metre,
            cy - (q.y - self.centre.y) * self.pixels_per_metre,
        )
    }
}

/// Which pixels a triangle covers.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Coverage {
    /// The rule the reference silhouettes in `assets/body/` were drawn with (an
    /// integer-coordinate polygon filler): vertices are snapped down to the pixel-centre grid,
    /// then each row through pixel centres is filled from its span's left end rounded to the
    /// nearest centre to its right end rounded likewise (boundaries included).
    #[default]
    Reference,
    /// Pixel centres inside the triangle or on an edge (edge functions, unsnapped).
    Centre,
}

/// [`render_silhouette_with`] using [`Coverage::Reference`] (what `choreo silhouette` draws).
pub fn render_silhouette(
    positions: &[Vec3],
    indices: &[u32],
    view: View,
    size: u32,
    framing: Framing,
) -> Bitmap {
    render_silhouette_with(positions, indices, view, size, framing, Coverage::Reference)
}

/// Rasterises triangles `indices` over `positions` as seen from `view` into a `size`×`size`
/// bitmap (foreground = covered by any triangle, whatever its winding). Degenerate triangles
/// and out-of-range indices are skipped.
pub fn render_silhouette_with(
    positions: &[Vec3],
    indices: &[u32],
    view: View,
    size: u32,
    framing: Framing,
    coverage: Coverage,
) -> Bitmap {
    let mut bitmap = Bitmap::new(size, size);
    // Coordinates in which pixel (i, j) has its centre at (i, j).
    let projected: Vec<DVec2> = positions
        .iter()
        .map(|&p| {
            let q = framing.to_pixel(view.project(p), size, size) - DVec2::splat(0.5);
            match coverage {
                Coverage::Reference => q.floor(),
                Coverage::Centre => q,
            }
        })
        .collect();
    for tri in indices.chunks_exact(3) {
        let corner = |k: usize| projected.get(tri[k] as usize).copied();
        let (Some(a), Some(b), Some(c)) = (corner(0), corner(1), corner(2)) else {
            continue;
        };
        match coverage {
            Coverage::Reference => fill_rounded_spans(&mut bitmap, [a, b, c]),
            Coverage::Centre => fill_centres(&mut bitmap, [a, b, c]),
        }
    }
    bitmap
}

/// Span `[x_left, x_right]` of triangle `t` on the horizontal line `y`, if it crosses it.
fn span(t: [DVec2; 3], y: f64) -> Option<(f64, f64)> {
    let mut lo = f64::INFINITY;
    let mut hi = f64::NEG_INFINITY;
    for k in 0..3 {
        let (a, b) = (t[k], t[(k + 1) % 3]);
        if y < a.y.min(b.y) || y > a.y.max(b.y) {
            continue;
        }
        if a.y == b.y {
            lo = lo.min(a.x.min(b.x));
            hi = hi.max(a.x.max(b.x));
        } else {
            let x = a.x + (y - a.y) * (b.x - a.x) / (b.y - a.y);
            lo = lo.min(x);
            hi = hi.max(x);
        }
    }
    (lo <= hi).then_some((lo, hi))
}

/// Rows and columns `[lo, hi]` clamped to the bitmap, or `None` if empty.
fn clamp_range(lo: f64, hi: f64, len: u32) -> Option<(u32, u32)> {
    let lo = lo.max(0.0);
    let hi = hi.min(f64::from(len) - 1.0);
    (lo <= hi && lo.is_finite() && hi.is_finite()).then_some((lo as u32, hi as u32))
}

fn degenerate(t: [DVec2; 3]) -> bool {
    let area = (t[1] - t[0]).perp_dot(t[2] - t[0]);
    area == 0.0 || !area.is_finite()
}

fn fill_rounded_spans(bitmap: &mut Bitmap, t: [DVec2; 3]) {
    if degenerate(t) {
        return;
    }
    let lo_y = t[0].y.min(t[1].y).min(t[2].y);
    let hi_y = t[0].y.max(t[1].y).max(t[2].y);
    let Some((y0, y1)) = clamp_range(lo_y.ceil(), hi_y.floor(), bitmap.height) else {
        return;
    };
    for y in y0..=y1 {
        let Some((xl, xr)) = span(t, f64::from(y)) else {
            continue;
        };
        // Round half up on the left, half down on the right.
        let Some((x0, x1)) = clamp_range((xl + 0.5).floor(), (xr - 0.5).ceil(), bitmap.width)
        else {
            continue;
        };
        for x in x0..=x1 {
            bitmap.set(x, y, true);
        }
    }
}

fn fill_centres(bitmap: &mut Bitmap, t: [DVec2; 3]) {
    if degenerate(t) {
        return;
    }
    let edge = |a: DVec2, b: DVec2, p: DVec2| (b - a).perp_dot(p - a);
    let sign = edge(t[0], t[1], t[2]).signum();
    let lo = t[0].min(t[1]).min(t[2]);
    let hi = t[0].max(t[1]).max(t[2]);
    let (Some((x0, x1)), Some((y0, y1))) = (
        clamp_range(lo.x.ceil(), hi.x.floor(), bitmap.width),
        clamp_range(lo.y.ceil(), hi.y.floor(), bitmap.height),
    ) else {
        return;
    };
    for y in y0..=y1 {
        for x in x0..=x1 {
            let p = DVec2::new(f64::from(x), f64::from(y));
            let inside = (0..3).all(|k| edge(t[k], t[(k + 1) % 3], p) * sign >= 0.0);
            if inside {
                bitmap.set(x, y, true);
            }
        }
    }
}
