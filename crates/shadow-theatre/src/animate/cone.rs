//! The generalized cone of §3.4.1 (Fig. 3.6): the light and every interior triangle of a target
//! frame span one tetrahedron; a point's barycentric coordinates in its tetrahedron — the
//! triangle, the weights of the triangle's corners and the depth along the ray from the light —
//! carry it to the same place in another frame's cone (Alg. 1, lines 3 and 7).

use crate::morph::TargetSequence;
use glam::{DVec2, DVec3};
use shadow_raster::stage::Stage;
use shadow_raster::target::Placement;

/// Tetrahedral coordinates of a point: triangle `triangle` of the sequence, corner weights
/// (extrapolated for points whose shadow falls just outside the shape) and the fraction of the
/// way from the light to the screen, `depth` ∈ (0, 1).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ConeCoord {
    pub triangle: usize,
    pub weights: [f64; 3],
    pub depth: f64,
}

/// A target sequence's cones on a stage: the sequence's pixels reach the screen through
/// `placement` (source pixels → screen pixels).
pub struct GeneralizedCone<'a> {
    stage: &'a Stage,
    sequence: &'a TargetSequence,
    placement: Placement,
}

impl<'a> GeneralizedCone<'a> {
    pub fn new(stage: &'a Stage, sequence: &'a TargetSequence, placement: Placement) -> Self {
        Self {
            stage,
            sequence,
            placement,
        }
    }

    fn light(&self) -> DVec3 {
        self.stage.light.as_dvec3()
    }

    /// Alg. 1, line 3: the coordinates of world point `p` in frame `frame`'s cone; `None` when
    /// `p` casts no shadow on the screen plane.
    pub fn coordinates(&self, frame: usize, p: DVec3) -> Option<ConeCoord> {
        let s = &self.stage.screen;
        let (n, d, l) = (s.normal.as_dvec3(), f64::from(s.offset), self.light());
        let ray = p - l;
        let denom = n.dot(ray);
        if denom >= -1e-12 {
            return None;
        }
        // p + t·ray meets the plane; the screen point is l + t·ray with t ≥ 1.
        let t = (d - n.dot(l)) / denom;
        if !(t.is_finite() && t > 1.0 - 1e-12) {
            return None;
        }
        let pixel = self.pixel_of(l + ray * t);
        let source = self.placement.invert(pixel);
        let (triangle, weights) = self.sequence.locate_nearest(frame, source)?;
        Some(ConeCoord {
            triangle,
            weights,
            depth: 1.0 / t,
        })
    }

    /// Alg. 1, line 7: the world point with coordinates `c` in frame `frame`'s cone.
    pub fn position(&self, frame: usize, c: &ConeCoord) -> Option<DVec3> {
        let source = self.sequence.point_at(frame, c.triangle, c.weights)?;
        let on_screen = self.world_of(self.placement.apply(source));
        let l = self.light();
        Some(l + (on_screen - l) * c.depth)
    }

    fn axes(&self) -> (DVec3, DVec3) {
        let (r, u) = self.stage.screen_axes();
        (r.as_dvec3(), u.as_dvec3())
    }

    fn pixel_of(&self, on_plane: DVec3) -> DVec2 {
        let s = &self.stage.screen;
        let (right, up) = self.axes();
        let local = on_plane - s.center.as_dvec3();
        let [w, h] = s.resolution;
        DVec2::new(
            (local.dot(right) / f64::from(s.width) + 0.5) * f64::from(w),
            (0.5 - local.dot(up) / f64::from(s.height)) * f64::from(h),
        )
    }

    fn world_of(&self, pixel: DVec2) -> DVec3 {
        let s = &self.stage.screen;
        let (right, up) = self.axes();
        let [w, h] = s.resolution;
        s.center.as_dvec3()
            + right * ((pixel.x / f64::from(w) - 0.5) * f64::from(s.width))
            + up * ((0.5 - pixel.y / f64::from(h)) * f64::from(s.height))
    }
}
