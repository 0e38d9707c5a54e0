//! CPU shadow rasterizer: skinned actor meshes, projected from the light onto the screen
//! (thesis §3.2.1), into a per-pixel actor bitmask — the image `S` of the coverage term of
//! Eq. 3.3. After [`Stage::project`] everything is integer arithmetic, so a GPU kernel can
//! reproduce the result bit for bit.
//!
//! Conventions (pixel coordinates: x right, y down, pixel `(i, j)` covers `[i, i+1] × [j, j+1]`):
//! - Vertices become fixed point with [`SUBPIXEL_BITS`] fractional bits by the integer
//!   projection of [`crate::fixed`]. A triangle is skipped when any vertex fails to project
//!   (behind the light or beyond the screen) or lands outside the guard band `|256·v| ≤ 2^29`.
//! - Each triangle is oriented by the sign of its doubled area (any winding is accepted);
//!   zero-area triangles are skipped. Edge functions are `i64`.
//! - Pixel `(i, j)` is covered when its centre `(i + ½, j + ½)` is inside.
//! - Top-left fill rule: a centre exactly on an edge counts when the edge is a *left* edge
//!   (after orienting the triangle clockwise on screen, i.e. positive doubled area in y-down
//!   coordinates: edge direction `dy < 0`) or a *top* edge (`dy = 0`, `dx > 0`: horizontal, with
//!   the triangle below it). Equivalently the centre is sampled at `(i + ½ + ε, j + ½ + ε²)`, so
//!   two triangles sharing an edge never both cover, and never both miss, a centre on it.

use glam::Vec3;
use rayon::prelude::*;

use crate::fixed::{MAX_TRANSLATION_METRES, Projector, ProjectorError, quantize_position};
use crate::reduce::ACTOR_BITS;
use crate::stage::Stage;

/// Fractional bits of the fixed-point vertex coordinates.
pub const SUBPIXEL_BITS: u32 = 8;
const ONE: i64 = 1 << SUBPIXEL_BITS;
const HALF: i64 = ONE / 2;
/// Largest accepted image side in pixels.
pub const MAX_RESOLUTION: u32 = 1 << 16;
/// Rows per parallel band.
const BAND_ROWS: usize = 8;

/// One actor's triangles in world space, already skinned.
#[derive(Clone, Copy, Debug)]
pub struct ActorMesh<'a> {
    pub positions: &'a [Vec3],
    /// Three vertex indices per triangle.
    pub indices: &'a [u32],
}

/// Actor bitmask image: one `u32` per pixel, row-major from the top, bit `a` set where actor
/// `a`'s shadow covers the pixel (the layout [`crate::reduce`] reads).
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct ShadowImage {
    pub width: u32,
    pub height: u32,
    pub bits: Vec<u32>,
}

impl ShadowImage {
    pub fn new(width: u32, height: u32) -> Self {
        Self {
            width,
            height,
            bits: vec![0; width as usize * height as usize],
        }
    }

    /// An empty image at the stage's resolution.
    pub fn for_stage(stage: &Stage) -> Self {
        let [w, h] = stage.screen.resolution;
        Self::new(w, h)
    }

    /// Zeroes every pixel, keeping the allocation.
    pub fn clear(&mut self) {
        self.bits.fill(0);
    }

    /// Resizes to `width × height` and zeroes it; reallocates only when growing.
    pub fn reset(&mut self, width: u32, height: u32) {
        self.width = width;
        self.height = height;
        self.bits.clear();
        self.bits.resize(width as usize * height as usize, 0);
    }

    /// The mask of pixel `(x, y)`, `None` outside the image.
    pub fn get(&self, x: u32, y: u32) -> Option<u32> {
        if x >= self.width || y >= self.height {
            return None;
        }
        self.bits
            .get(y as usize * self.width as usize + x as usize)
            .copied()
    }
}

/// Triangle counts of one rasterization.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct RasterStats {
    /// Triangles set up and scanned (possibly covering no pixel centre).
    pub rasterized: usize,
    /// Skipped: a vertex did not project or fell outside the guard band.
    pub unprojectable: usize,
    /// Skipped: zero doubled area in fixed point.
    pub degenerate: usize,
}

#[derive(Debug, thiserror::Error)]
pub enum RasterError {
    #[error("{count} actors, at most {max} fit the bits of a shadow image pixel")]
    TooManyActors { count: usize, max: usize },
    #[error("actor {actor}: {len} indices, expected a multiple of 3 (triangles)")]
    RaggedIndices { actor: usize, len: usize },
    #[error(
        "actor {actor}, triangle {triangle}, corner {corner}: vertex index {index}, expected below the vertex count {vertex_count}"
    )]
    IndexOutOfRange {
        actor: usize,
        triangle: usize,
        corner: usize,
        index: u32,
        vertex_count: usize,
    },
    #[error("screen resolution {width}x{height}, expected sides of at most {max} pixels")]
    ImageTooLarge { width: u32, height: u32, max: u32 },
    #[error(transparent)]
    Projector(#[from] ProjectorError),
}

/// One edge function `E(p) = dx·(p.y − a.y) − dy·(p.x − a.x) + bias`, `≥ 0` inside.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Edge {
    ax: i64,
    ay: i64,
    dx: i64,
    dy: i64,
    /// 0 on top-left edges (inclusive), −1 otherwise.
    bias: i64,
}

impl Edge {
    fn new(a: [i64; 2], b: [i64; 2]) -> Self {
        let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
        let top_left = dy < 0 || (dy == 0 && dx > 0);
        Self {
            ax: a[0],
            ay: a[1],
            dx,
            dy,
            bias: if top_left { 0 } else { -1 },
        }
    }

    fn at(&self, px: i64, py: i64) -> i64 {
        self.dx * (py - self.ay) - self.dy * (px - self.ax) + self.bias
    }
}

/// A set-up triangle: edges and the pixel range (inclusive) of centres in its bounding box.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Triangle {
    edges: [Edge; 3],
    pub(crate) i0: i64,
    pub(crate) i1: i64,
    pub(crate) j0: i64,
    pub(crate) j1: i64,
    pub(crate) mask: u32,
}

/// Fixed-point pixel of a world point by the integer projection of [`crate::fixed`].
fn project_fixed(projector: &Projector, p: Vec3) -> Option<[i32; 2]> {
    projector.project(quantize_position(p, MAX_TRANSLATION_METRES)?)
}

/// Centre index range `[lo, hi]` of centres `k·256 + 128` within `[min, max]`, clamped to
/// `[0, n − 1]`; floor division is an arithmetic shift.
fn centre_range(min: i64, max: i64, n: u32) -> (i64, i64) {
    let lo = (min - HALF + ONE - 1) >> SUBPIXEL_BITS;
    let hi = (max - HALF) >> SUBPIXEL_BITS;
    (lo.max(0), hi.min(i64::from(n) - 1))
}

pub(crate) enum Setup {
    BackFacing,
    Ready(Triangle),
    Unprojectable,
    Degenerate,
    OffImage,
}

/// `cull_back_faces`: skip triangles wound clockwise as seen from the light (positive doubled
/// area in y-down pixels), i.e. facing away from it when the mesh is wound counter-clockwise
/// from outside (glTF).
pub(crate) fn setup(
    v: [Option<[i32; 2]>; 3],
    mask: u32,
    width: u32,
    height: u32,
    cull_back_faces: bool,
) -> Setup {
    let [Some(a), Some(b), Some(c)] = v else {
        return Setup::Unprojectable;
    };
    let p = |q: [i32; 2]| [i64::from(q[0]), i64::from(q[1])];
    let (a, mut b, mut c) = (p(a), p(b), p(c));
    let area2 = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]);
    if area2 == 0 {
        return Setup::Degenerate;
    }
    if cull_back_faces && area2 > 0 {
        return Setup::BackFacing;
    }
    if area2 < 0 {
        std::mem::swap(&mut b, &mut c);
    }
    let (i0, i1) = centre_range(a[0].min(b[0]).min(c[0]), a[0].max(b[0]).max(c[0]), width);
    let (j0, j1) = centre_range(a[1].min(b[1]).min(c[1]), a[1].max(b[1]).max(c[1]), height);
    if i0 > i1 || j0 > j1 {
        return Setup::OffImage;
    }
    Setup::Ready(Triangle {
        edges: [Edge::new(a, b), Edge::new(b, c), Edge::new(c, a)],
        i0,
        i1,
        j0,
        j1,
        mask,
    })
}

/// ORs the triangle into the rows `first_row..first_row + rows.len() / width` held in `rows`.
fn draw(t: &Triangle, rows: &mut [u32], first_row: i64, width: usize) {
    if width == 0 {
        return;
    }
    let last_row = first_row + (rows.len() / width) as i64 - 1;
    for_each_covered(t, first_row, last_row, width, |k| {
        if let Some(pixel) = rows.get_mut(k) {
            *pixel |= t.mask;
        }
    });
}

/// Calls `plot(k)` for every pixel of rows `first_row..=last_row` whose centre the triangle
/// covers, `k` counted from the start of `first_row`.
pub(crate) fn for_each_covered(
    t: &Triangle,
    first_row: i64,
    last_row: i64,
    width: usize,
    mut plot: impl FnMut(usize),
) {
    let (j0, j1) = (t.j0.max(first_row), t.j1.min(last_row));
    let step = t.edges.map(|e| e.dy * ONE);
    for j in j0..=j1 {
        let py = j * ONE + HALF;
        let px = t.i0 * ONE + HALF;
        let mut e = t.edges.map(|edge| edge.at(px, py));
        let start = (j - first_row) as usize * width;
        for i in t.i0..=t.i1 {
            if (e[0] | e[1] | e[2]) >= 0 {
                plot(start + i as usize);
            }
            e[0] -= step[0];
            e[1] -= step[1];
            e[2] -= step[2];
        }
    }
}

/// Checks actor count, index shape and ranges before anything is drawn.
fn validate(stage: &Stage, actors: &[ActorMesh<'_>]) -> Result<(), RasterError> {
    if actors.len() > ACTOR_BITS {
        return Err(RasterError::TooManyActors {
            count: actors.len(),
            max: ACTOR_BITS,
        });
    }
    let [width, height] = stage.screen.resolution;
    if width > MAX_RESOLUTION || height > MAX_RESOLUTION {
        return Err(RasterError::ImageTooLarge {
            width,
            height,
            max: MAX_RESOLUTION,
        });
    }
    for (actor, mesh) in actors.iter().enumerate() {
        if !mesh.indices.len().is_multiple_of(3) {
            return Err(RasterError::RaggedIndices {
                actor,
                len: mesh.indices.len(),
            });
        }
        let vertex_count = mesh.positions.len();
        if let Some(k) = mesh
            .indices
            .iter()
            .position(|&i| i as usize >= vertex_count)
        {
            return Err(RasterError::IndexOutOfRange {
                actor,
                triangle: k / 3,
                corner: k % 3,
                index: mesh.indices.get(k).copied().unwrap_or(0),
                vertex_count,
            });
        }
    }
    Ok(())
}

/// Reusable scratch (projected vertices, set-up triangles) of the rasterizer.
#[derive(Debug, Default)]
pub struct Rasterizer {
    projected: Vec<Vec<Option<[i32; 2]>>>,
    triangles: Vec<Triangle>,
}

impl Rasterizer {
    pub fn new() -> Self {
        Self::default()
    }

    /// Rasterizes every actor's shadow into `out` (resized to the stage resolution and cleared
    /// first): bit `a` for `actors[a]`. Rayon over vertices, triangles and row bands; the
    /// result does not depend on the thread count.
    pub fn rasterize(
        &mut self,
        stage: &Stage,
        actors: &[ActorMesh<'_>],
        out: &mut ShadowImage,
    ) -> Result<RasterStats, RasterError> {
        self.run(stage, actors, out, true)
    }

    /// Single-threaded, same result as [`Self::rasterize`].
    pub fn rasterize_serial(
        &mut self,
        stage: &Stage,
        actors: &[ActorMesh<'_>],
        out: &mut ShadowImage,
    ) -> Result<RasterStats, RasterError> {
        self.run(stage, actors, out, false)
    }

    fn run(
        &mut self,
        stage: &Stage,
        actors: &[ActorMesh<'_>],
        out: &mut ShadowImage,
        parallel: bool,
    ) -> Result<RasterStats, RasterError> {
        validate(stage, actors)?;
        let projector = Projector::new(stage)?;
        let projector = &projector;
        let [width, height] = stage.screen.resolution;
        out.reset(width, height);
        self.projected.resize_with(actors.len(), Vec::new);
        for (mesh, buf) in actors.iter().zip(&mut self.projected) {
            if parallel {
                mesh.positions
                    .par_iter()
                    .map(|&p| project_fixed(projector, p))
                    .collect_into_vec(buf);
            } else {
                buf.clear();
                buf.extend(mesh.positions.iter().map(|&p| project_fixed(projector, p)));
            }
        }
        let mut stats = RasterStats::default();
        self.triangles.clear();
        for (actor, (mesh, verts)) in actors.iter().zip(&self.projected).enumerate() {
            let mask = 1u32 << actor;
            let vertex = |i: u32| verts.get(i as usize).copied().flatten();
            for tri in mesh.indices.chunks_exact(3) {
                let &[a, b, c] = tri else { continue };
                let v = [vertex(a), vertex(b), vertex(c)];
                match setup(v, mask, width, height, false) {
                    Setup::Ready(t) => {
                        stats.rasterized += 1;
                        self.triangles.push(t);
                    }
                    Setup::OffImage | Setup::BackFacing => stats.rasterized += 1,
                    Setup::Unprojectable => stats.unprojectable += 1,
                    Setup::Degenerate => stats.degenerate += 1,
                }
            }
        }
        let w = width as usize;
        if w == 0 {
            return Ok(stats);
        }
        let triangles = &self.triangles;
        if parallel {
            out.bits
                .par_chunks_mut(w * BAND_ROWS)
                .enumerate()
                .for_each(|(band, rows)| {
                    let first = (band * BAND_ROWS) as i64;
                    let last = first + (rows.len() / w) as i64 - 1;
                    for t in triangles.iter().filter(|t| t.j1 >= first && t.j0 <= last) {
                        draw(t, rows, first, w);
                    }
                });
        } else {
            for t in triangles {
                draw(t, &mut out.bits, 0, w);
            }
        }
        Ok(stats)
    }
}

/// [`Rasterizer::rasterize`] with fresh scratch.
pub fn rasterize_actors(
    stage: &Stage,
    actors: &[ActorMesh<'_>],
    out: &mut ShadowImage,
) -> Result<RasterStats, RasterError> {
    Rasterizer::new().rasterize(stage, actors, out)
}

/// [`Rasterizer::rasterize_serial`] with fresh scratch.
pub fn rasterize_actors_serial(
    stage: &Stage,
    actors: &[ActorMesh<'_>],
    out: &mut ShadowImage,
) -> Result<RasterStats, RasterError> {
    Rasterizer::new().rasterize_serial(stage, actors, out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn centre_ranges_follow_the_half_pixel_centres() {
        // [0.5, 3.5] px holds the centres of pixels 0..=3; [0.6, 3.4] only 1..=2.
        assert_eq!(centre_range(128, 3 * 256 + 128, 10), (0, 3));
        assert_eq!(centre_range(154, 3 * 256 + 102, 10), (1, 2));
        assert_eq!(centre_range(-5000, 50_000, 10), (0, 9));
    }

    #[test]
    fn a_vertex_next_to_the_light_plane_skips_its_triangle() {
        let stage = Stage::default();
        let near = stage.light - Vec3::new(0.0, 0.0, 1e-6) + Vec3::new(0.5, 0.0, 0.0);
        let positions = [
            near,
            Vec3::new(0.0, 1.0, 3.0),
            Vec3::new(0.3, 1.0, 3.0),
            Vec3::new(0.0, 1.3, 3.0),
        ];
        let indices = [0, 1, 2, 1, 2, 3, 1, 1, 2];
        let mut img = ShadowImage::default();
        let stats = rasterize_actors(
            &stage,
            &[ActorMesh {
                positions: &positions,
                indices: &indices,
            }],
            &mut img,
        )
        .unwrap();
        assert_eq!(
            stats,
            RasterStats {
                rasterized: 1,
                unprojectable: 1,
                degenerate: 1
            }
        );
        // The remaining triangle: legs 0.6 × 0.6 m on screen at 64 px/m, half of 38.4².
        let n = img.bits.iter().filter(|&&b| b == 1).count() as f64;
        assert!((n - 737.28).abs() < 3.0 * 38.4, "{n}");
    }
}
