//! The shadow backends' contract: what is asked ([`EvalRequest`]), what comes back per
//! candidate in integers ([`RawEval`], identical on every backend) and the cost terms of
//! Eqs. 3.2–3.4 computed from it on the host ([`ShadowTerms`]).
//!
//! Shadow contour points are *cracks*: midpoints of pixel edges between a shadow pixel and a
//! non-shadow pixel (or the image border), in Q4 pixel units. The closest one to a target
//! sample is the minimum of (squared Q4 distance, crack key), so every backend picks the same.
//! Normals and curvatures on both contours come from one integral-invariant estimator: the
//! shadow pixels within a disc of radius [`DISC_RADIUS_Q4`] around the point (Pottmann et al.
//! 2007: area `A ≈ πr²/2 − κr³/3`, the inside centroid points against the normal).

use glam::Vec2;

use crate::scene::{MAX_PARTS, PROP_BIT, SceneError};
use crate::target::{Mask, Target, extract_contours};

/// Sub-pixel bits of contour points.
pub const Q4: i32 = 16;
/// Radius of the normal/curvature disc, Q4 (5 px).
pub const DISC_RADIUS_Q4: i32 = 5 * Q4;
/// "No crack": the shadow is empty.
pub const NO_CRACK: u32 = u32::MAX;

/// What to compute besides coverage and the contour matches (always on).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct EvalRequest {
    /// Per-part unique-contribution counts (§3.3.2, first refinement).
    pub parts: bool,
    /// Mismatch map with the nearest part of every mismatch pixel (second refinement).
    pub mismatch: bool,
    /// Return the actor bitmask image.
    pub images: bool,
    /// Return the body-part id image (lowest global part covering each pixel).
    pub part_ids: bool,
    /// Only the shadows and their areas: no contour matches (`samples` comes back empty).
    pub shadows_only: bool,
}

impl EvalRequest {
    /// Every kernel on (the benchmark setting), without image read-back.
    pub const ALL_KERNELS: Self = Self {
        parts: true,
        mismatch: true,
        images: false,
        part_ids: false,
        shadows_only: false,
    };

    /// Whether the raster must track body parts per pixel.
    pub fn tracks_parts(&self) -> bool {
        self.parts || self.mismatch || self.part_ids
    }
}

/// The closest shadow crack of one target contour sample.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct SampleMatch {
    /// Crack key ([`crack_key`]) or [`NO_CRACK`].
    pub crack: u32,
    /// Squared distance, Q4 units squared.
    pub d2: u32,
    /// Lowest actor bit of the crack's shadow pixel ([`PROP_BIT`] for props): Whose(p) of Eq. 3.4.
    pub owner: u32,
    /// Disc moments at the crack: pixel centres in the disc, those in the shadow, and the sum
    /// of their Q4 offsets from the crack.
    pub disc_total: u32,
    pub disc_inside: u32,
    pub disc_dx: i32,
    pub disc_dy: i32,
}

/// Words per [`SampleMatch`].
pub const SAMPLE_WORDS: usize = 7;

/// Mismatch classes in the low two bits of a mismatch-map pixel; the rest is the nearest
/// global part id + 1 (0: none).
pub const MISMATCH_NONE: u32 = 0;
pub const MISMATCH_TARGET_ONLY: u32 = 1;
pub const MISMATCH_SHADOW_ONLY: u32 = 2;

/// A mismatch-map pixel's class ([`MISMATCH_NONE`], [`MISMATCH_TARGET_ONLY`] or
/// [`MISMATCH_SHADOW_ONLY`]) and its nearest global part id (`actor × MAX_PARTS + part`), if any.
pub fn decode_mismatch(pixel: u32) -> (u32, Option<usize>) {
    (pixel & 3, (pixel >> 2).checked_sub(1).map(|g| g as usize))
}

/// One candidate's integer results.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct RawEval {
    /// Shadow pixels of each actor.
    pub actor_area: Vec<u32>,
    /// Shadow pixels of the props.
    pub prop_area: u32,
    /// |S| and |S ∩ T|.
    pub union_area: u32,
    pub intersection_area: u32,
    pub samples: Vec<SampleMatch>,
    /// Pixels where part `actor·32 + part` is the only body part (or prop) present; empty
    /// unless requested.
    pub part_unique: Vec<u32>,
    /// Per pixel: mismatch class | (nearest global part + 1) << 2; empty unless requested.
    pub mismatch: Vec<u32>,
    /// Actor bitmask image; empty unless requested.
    pub image: Vec<u32>,
    /// Per pixel: lowest global part id (`actor·32 + part`) covering it + 1, 0 for none or
    /// props only; empty unless requested.
    pub part_ids: Vec<u32>,
}

#[derive(Debug, thiserror::Error)]
pub enum ShadowError {
    #[error(transparent)]
    Scene(#[from] SceneError),
    #[error("target is {got_w}x{got_h} pixels, the stage screen {want_w}x{want_h}")]
    TargetSize {
        got_w: usize,
        got_h: usize,
        want_w: u32,
        want_h: u32,
    },
    #[error(transparent)]
    Gpu(#[from] crate::gpu::GpuError),
}

/// A backend renders and scores a whole batch.
pub trait ShadowBackend {
    /// "cpu (2 threads)", "gpu: <adapter>".
    fn name(&self) -> String;
    fn evaluate(
        &mut self,
        scene: &crate::scene::ShadowScene,
        batch: &crate::scene::PoseBatch,
        target: &CostTarget,
        request: &EvalRequest,
    ) -> Result<Vec<RawEval>, ShadowError>;
}

/// Key of a crack: its Q4 position packed as `y << 16 | x` (unique per crack; positions are
/// non-negative and below 2^16 for sides up to [`crate::scene::MAX_SIDE`]). Cracks between
/// horizontal neighbours sit at `x ≡ 0`, `y ≡ 8 (mod 16)`; between vertical ones the reverse.
pub fn crack_key(x: i32, y: i32) -> u32 {
    ((y as u32) << 16) | (x as u32 & 0xffff)
}

/// Q4 position of a crack key.
pub fn crack_position(key: u32) -> [i32; 2] {
    [(key & 0xffff) as i32, (key >> 16) as i32]
}

/// Disc moments of `inside(x, y)` around the Q4 point `(cx, cy)`:
/// `(total, inside, Σdx, Σdy)`.
pub fn disc_moments(cx: i32, cy: i32, inside: impl Fn(i32, i32) -> bool) -> (u32, u32, i32, i32) {
    let r2 = DISC_RADIUS_Q4 * DISC_RADIUS_Q4;
    let reach = DISC_RADIUS_Q4 / Q4 + 1;
    let (bx, by) = (cx >> 4, cy >> 4);
    let (mut total, mut count, mut sx, mut sy) = (0u32, 0u32, 0i32, 0i32);
    for j in by - reach..=by + reach {
        for i in bx - reach..=bx + reach {
            let dx = Q4 * i + Q4 / 2 - cx;
            let dy = Q4 * j + Q4 / 2 - cy;
            if dx * dx + dy * dy > r2 {
                continue;
            }
            total += 1;
            if inside(i, j) {
                count += 1;
                sx += dx;
                sy += dy;
            }
        }
    }
    (total, count, sx, sy)
}

/// Outward unit normal and curvature (1/px, positive where convex) from disc moments.
pub fn disc_features(total: u32, inside: u32, dx: i32, dy: i32) -> (Vec2, f32) {
    let centroid = Vec2::new(dx as f32, dy as f32);
    let normal = (-centroid).normalize_or_zero();
    let r = DISC_RADIUS_Q4 as f32 / Q4 as f32;
    let fraction = if total == 0 {
        0.5
    } else {
        inside as f32 / total as f32
    };
    let curvature = 3.0 * std::f32::consts::PI * (0.5 - fraction) / r;
    (normal, curvature)
}

/// A target prepared for the kernels: mask bits, contour samples in Q4 (ordered loops) and
/// their disc features.
#[derive(Clone, Debug)]
pub struct CostTarget {
    pub width: u32,
    pub height: u32,
    /// 1 where the target is set, per pixel.
    pub bits: Vec<u32>,
    pub area: u32,
    /// Q4 positions of all samples, loop after loop.
    pub samples: Vec<[i32; 2]>,
    /// `(start, len)` of each closed loop in `samples`.
    pub loops: Vec<(usize, usize)>,
    pub normals: Vec<Vec2>,
    pub curvatures: Vec<f32>,
}

impl CostTarget {
    /// Samples every `spacing` pixels along each contour of `target` (outer and holes).
    pub fn new(target: &Target, spacing: f32) -> Self {
        let mask = &target.mask;
        let (w, h) = (mask.width as u32, mask.height as u32);
        let bits: Vec<u32> = mask.data.iter().map(|&b| u32::from(b)).collect();
        let area = bits.iter().sum();
        let mut samples = Vec::new();
        let mut loops = Vec::new();
        for contour in extract_contours(mask, spacing) {
            let start = samples.len();
            samples.extend(contour.samples.iter().map(|s| {
                let q = (s.position * Q4 as f32).round();
                [q.x as i32, q.y as i32]
            }));
            let len = samples.len() - start;
            if len > 0 {
                loops.push((start, len));
            }
        }
        let (normals, curvatures) = samples
            .iter()
            .map(|&[x, y]| {
                let (t, i, dx, dy) = disc_moments(x, y, |i, j| mask_at(mask, i, j));
                disc_features(t, i, dx, dy)
            })
            .unzip();
        Self {
            width: w,
            height: h,
            bits,
            area,
            samples,
            loops,
            normals,
            curvatures,
        }
    }

    pub fn check_size(&self, width: u32, height: u32) -> Result<(), ShadowError> {
        if self.width != width || self.height != height {
            return Err(ShadowError::TargetSize {
                got_w: self.width as usize,
                got_h: self.height as usize,
                want_w: width,
                want_h: height,
            });
        }
        Ok(())
    }
}

fn mask_at(mask: &Mask, i: i32, j: i32) -> bool {
    mask.get(i64::from(i), i64::from(j))
}

/// The shadow cost terms of one candidate (unweighted; pixels as units).
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct ShadowTerms {
    /// Area(T \ S) and Area(S \ T) of Eq. 3.3.
    pub target_minus_shadow: u32,
    pub shadow_minus_target: u32,
    /// Σ‖p − p′‖² (px²), Σ‖n − n′‖², Σ(κ − κ′)² (1/px²) of Eq. 3.2 over the target samples.
    pub contour_position: f64,
    pub contour_normal: f64,
    pub contour_curvature: f64,
    /// Samples with no shadow contour at all (the shadow is empty); each is charged the
    /// squared image diagonal, a normal difference of 2 and its own squared curvature.
    pub unmatched: u32,
    /// Eq. 3.4: owner changes between consecutive samples along every closed loop.
    pub coherence: u32,
    pub actor_area: Vec<u32>,
    pub prop_area: u32,
    /// Unique-contribution pixels per actor and part (empty unless requested).
    pub part_unique: Vec<Vec<u32>>,
}

impl ShadowTerms {
    pub fn new(raw: &RawEval, target: &CostTarget) -> Self {
        let diag2 = f64::from(target.width).powi(2) + f64::from(target.height).powi(2);
        let (mut pos, mut nor, mut cur, mut unmatched) = (0.0, 0.0, 0.0, 0u32);
        for ((m, n), &k) in raw
            .samples
            .iter()
            .zip(&target.normals)
            .zip(&target.curvatures)
        {
            if m.crack == NO_CRACK {
                unmatched += 1;
                pos += diag2;
                nor += 2.0;
                cur += f64::from(k).powi(2);
                continue;
            }
            pos += f64::from(m.d2) / f64::from(Q4 * Q4);
            let (n2, k2) = disc_features(m.disc_total, m.disc_inside, m.disc_dx, m.disc_dy);
            nor += f64::from((*n - n2).length_squared());
            cur += f64::from(k - k2).powi(2);
        }
        let mut coherence = 0;
        for &(start, len) in &target.loops {
            let Some(lp) = raw.samples.get(start..start + len) else {
                continue;
            };
            let next = lp.iter().cycle().skip(1);
            coherence += lp
                .iter()
                .zip(next)
                .map(|(a, b)| u32::from(a.owner != b.owner))
                .sum::<u32>();
        }
        let part_unique = raw
            .part_unique
            .chunks(MAX_PARTS)
            .map(<[u32]>::to_vec)
            .collect();
        Self {
            target_minus_shadow: target.area.saturating_sub(raw.intersection_area),
            shadow_minus_target: raw.union_area.saturating_sub(raw.intersection_area),
            contour_position: pos,
            contour_normal: nor,
            contour_curvature: cur,
            unmatched,
            coherence,
            actor_area: raw.actor_area.clone(),
            prop_area: raw.prop_area,
            part_unique,
        }
    }

    /// Area(T \ S) + Area(S \ T).
    pub fn coverage(&self) -> u32 {
        self.target_minus_shadow + self.shadow_minus_target
    }
}

/// Lowest actor bit of a shadow pixel mask (`PROP_BIT` when only props).
pub fn owner_of(mask: u32) -> u32 {
    if mask == 0 {
        PROP_BIT + 1
    } else {
        mask.trailing_zeros()
    }
}
