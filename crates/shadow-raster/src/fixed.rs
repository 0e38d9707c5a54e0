//! The integer arithmetic both shadow backends share, from skinned vertex to fixed-point pixel.
//!
//! Everything after quantization is exact integer arithmetic (`i32` with products in `i64`),
//! so the WGSL kernels (which emulate the `i64` steps with pairs of `u32`) reproduce the CPU
//! bit for bit. Units:
//! - positions: metres in Q[`POS_BITS`] (`i32`); rest positions within ±[`MAX_REST_METRES`],
//!   skinning translations within ±[`MAX_TRANSLATION_METRES`];
//! - rotations: Q[`ROT_BITS`] matrix entries; skin weights: Q[`WEIGHT_BITS`], summing to 256;
//! - screen: pixels in Q[`crate::raster::SUBPIXEL_BITS`] (x right, y down).
//!
//! Projection from the light `l` onto the screen plane (thesis §3.2.1): with `v = p − l`,
//! `a = v·right`, `b = −v·n` (both rounded to Q16 after the Q26 dot products), a point casts
//! a shadow when `B_MIN ≤ b ≤ dist` (`dist` = light-to-plane distance: the point lies between
//! the light's plane and the screen), at `x = x0 + round(kx·a / b)`, `y = y0 − round(ky·c / b)`
//! (`c = v·up`), where `x0, y0` is the foot of the light and `kx, ky` fold `dist` and the pixel
//! size into one Q8 constant each. `round(n / d) = ⌊(2n + d) / 2d⌋` (floor division).

use glam::{DMat4, DVec3, Vec3};
use serde::{Deserialize, Serialize};

use crate::raster::SUBPIXEL_BITS;
use crate::stage::Stage;

/// Fractional bits of positions (1/4096 m ≈ 0.24 mm).
pub const POS_BITS: u32 = 12;
/// Fractional bits of rotation entries and unit vectors.
pub const ROT_BITS: u32 = 14;
/// Fractional bits of skin weights.
pub const WEIGHT_BITS: u32 = 8;
/// Dot products (Q26) are rounded to this many fractional bits before the division.
const DOT_BITS: u32 = 16;
const DOT_SHIFT: u32 = POS_BITS + ROT_BITS - DOT_BITS;
/// Largest |coordinate| of a rest vertex.
pub const MAX_REST_METRES: f64 = 4.0;
/// Largest |coordinate| of a skinning translation or the light.
pub const MAX_TRANSLATION_METRES: f64 = 16.0;
/// Largest |rotation entry| accepted (rigid skinning matrices have entries in [−1, 1]).
pub const MAX_ROTATION_ENTRY: f64 = 1.0 + 1e-6;
/// Points closer than this (Q16 metres along the normal, ≈ 1 mm) to the light's plane cast
/// no shadow.
pub const B_MIN: i32 = 64;
/// Largest |fixed-point pixel coordinate| (the guard band of [`crate::raster`]).
pub const GUARD: i32 = 1 << 29;
/// Largest `kx`, `ky` (keeps `k·a` within 2^44).
const MAX_K: i64 = 1 << 20;

/// Rounds `v·2^bits` to the nearest integer (ties away from zero), `None` when not finite or
/// beyond `limit` in absolute value.
pub fn quantize(v: f64, bits: u32, limit: f64) -> Option<i32> {
    if !v.is_finite() || v.abs() > limit {
        return None;
    }
    Some((v * f64::from(1u32 << bits)).round() as i32)
}

/// A rest or world position in Q12 metres.
pub fn quantize_position(p: Vec3, limit: f64) -> Option<[i32; 3]> {
    let p = p.as_dvec3();
    Some([
        quantize(p.x, POS_BITS, limit)?,
        quantize(p.y, POS_BITS, limit)?,
        quantize(p.z, POS_BITS, limit)?,
    ])
}

/// A skinning matrix (`world_from_joint · joint_from_bind`): rotation rows Q14, translation Q12.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct FixedBone {
    /// Row-major 3×3 rotation, Q14.
    pub rotation: [i32; 9],
    /// Q12 metres.
    pub translation: [i32; 3],
}

impl FixedBone {
    pub const IDENTITY: Self = Self {
        rotation: [
            1 << ROT_BITS,
            0,
            0,
            0,
            1 << ROT_BITS,
            0,
            0,
            0,
            1 << ROT_BITS,
        ],
        translation: [0; 3],
    };

    /// Quantizes a rigid skinning matrix; `None` when it scales/shears beyond
    /// [`MAX_ROTATION_ENTRY`] or translates beyond [`MAX_TRANSLATION_METRES`].
    pub fn from_matrix(m: &DMat4) -> Option<Self> {
        let mut rotation = [0; 9];
        for (row, r) in rotation.chunks_exact_mut(3).enumerate() {
            for (col, v) in r.iter_mut().enumerate() {
                *v = quantize(m.col(col)[row], ROT_BITS, MAX_ROTATION_ENTRY)?;
            }
        }
        let t = m.col(3);
        Some(Self {
            rotation,
            translation: [
                quantize(t.x, POS_BITS, MAX_TRANSLATION_METRES)?,
                quantize(t.y, POS_BITS, MAX_TRANSLATION_METRES)?,
                quantize(t.z, POS_BITS, MAX_TRANSLATION_METRES)?,
            ],
        })
    }

    /// `R·p + t` in Q12 (exact products, one rounding shift).
    pub fn apply(&self, p: [i32; 3]) -> [i32; 3] {
        let r = &self.rotation;
        let row = |k: usize| {
            let s = r[3 * k] * p[0]
                + r[3 * k + 1] * p[1]
                + r[3 * k + 2] * p[2]
                + (self.translation[k] << ROT_BITS);
            (s + (1 << (ROT_BITS - 1))) >> ROT_BITS
        };
        [row(0), row(1), row(2)]
    }
}

/// Q8 skin weights of up to four influences summing to exactly 256 (largest remainder, ties
/// to the lower slot). All-zero or non-finite weights give the first slot full weight.
pub fn quantize_weights(w: [f32; 4]) -> [u16; 4] {
    let w = w.map(|x| {
        if x.is_finite() && x > 0.0 {
            f64::from(x)
        } else {
            0.0
        }
    });
    let sum: f64 = w.iter().sum();
    let full = 1u16 << WEIGHT_BITS;
    if sum <= 0.0 {
        return [full, 0, 0, 0];
    }
    let exact = w.map(|x| x * f64::from(full) / sum);
    let mut q = exact.map(|x| (x.floor() as u16).min(full));
    let mut order = [0usize, 1, 2, 3];
    order.sort_by(|&a, &b| {
        let fa = exact[a] - f64::from(q[a]);
        let fb = exact[b] - f64::from(q[b]);
        fb.total_cmp(&fa).then(a.cmp(&b))
    });
    let mut left = full.saturating_sub(q.iter().sum::<u16>());
    for &k in order.iter().cycle() {
        if left == 0 {
            break;
        }
        if let Some(v) = q.get_mut(k) {
            *v += 1;
        }
        left -= 1;
    }
    q
}

/// Linear blend skinning of one Q12 rest vertex: `Σ w_k (R_k p + t_k)`, each bone term rounded
/// to Q12, the weighted sum rounded once (Q8 weights summing to 256).
pub fn skin_vertex(
    bones: &[FixedBone],
    p: [i32; 3],
    joints: [u16; 4],
    weights: [u16; 4],
) -> [i32; 3] {
    let mut acc = [0i32; 3];
    for (&j, &w) in joints.iter().zip(&weights) {
        if w == 0 {
            continue;
        }
        let Some(bone) = bones.get(usize::from(j)) else {
            continue;
        };
        let q = bone.apply(p);
        for (a, c) in acc.iter_mut().zip(q) {
            *a += i32::from(w) * c;
        }
    }
    let half = 1 << (WEIGHT_BITS - 1);
    acc.map(|a| (a + half) >> WEIGHT_BITS)
}

/// The projection constants of a [`Stage`] in the fixed-point units above.
#[repr(C)]
#[derive(
    Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, bytemuck::Pod, bytemuck::Zeroable,
)]
pub struct Projector {
    /// Light position, Q12.
    pub light: [i32; 3],
    /// Screen right, up and normal (towards the light), Q14.
    pub right: [i32; 3],
    pub up: [i32; 3],
    pub normal: [i32; 3],
    /// Light-to-plane distance, Q16.
    pub dist: i32,
    /// Foot of the light on the screen, Q8 pixels.
    pub x0: i32,
    pub y0: i32,
    /// `dist`-scaled pixels per unit ratio, Q8.
    pub kx: i32,
    pub ky: i32,
    pub width: u32,
    pub height: u32,
}

/// Why a stage has no fixed-point projector.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ProjectorError {
    #[error("light at {light} m, expected coordinates within ±{MAX_TRANSLATION_METRES} m")]
    LightOutOfRange { light: Vec3 },
    #[error(
        "the screen magnifies too much for fixed point ({pixels_per_ratio:.0} pixels per unit ratio, at most {max})"
    )]
    Magnification { pixels_per_ratio: f64, max: i64 },
    #[error(
        "the light's foot on the screen plane lies at pixel {pixels:?}, beyond the fixed-point guard band"
    )]
    FootOffScreen { pixels: [f64; 2] },
}

impl Projector {
    pub fn new(stage: &Stage) -> Result<Self, ProjectorError> {
        let s = &stage.screen;
        let (right, up) = stage.screen_axes();
        let n = s.normal.as_dvec3().normalize();
        let (right, up) = (right.as_dvec3(), up.as_dvec3());
        let l = stage.light.as_dvec3();
        let light = quantize_position(stage.light, MAX_TRANSLATION_METRES)
            .ok_or(ProjectorError::LightOutOfRange { light: stage.light })?;
        let dist_m = n.dot(l) - f64::from(s.offset);
        let [w, h] = s.resolution;
        let foot = l - n * dist_m - s.center.as_dvec3();
        let sub = f64::from(1u32 << SUBPIXEL_BITS);
        let px_per_m_x = f64::from(w) / f64::from(s.width);
        let px_per_m_y = f64::from(h) / f64::from(s.height);
        let kx = dist_m * px_per_m_x * sub;
        let ky = dist_m * px_per_m_y * sub;
        let worst = kx.max(ky);
        if worst.is_nan() || worst >= MAX_K as f64 {
            return Err(ProjectorError::Magnification {
                pixels_per_ratio: worst / sub,
                max: MAX_K >> SUBPIXEL_BITS,
            });
        }
        let x0 = (foot.dot(right) * px_per_m_x + 0.5 * f64::from(w)) * sub;
        let y0 = (0.5 * f64::from(h) - foot.dot(up) * px_per_m_y) * sub;
        if !(x0.abs() <= f64::from(GUARD) && y0.abs() <= f64::from(GUARD)) {
            return Err(ProjectorError::FootOffScreen {
                pixels: [x0 / sub, y0 / sub],
            });
        }
        let unit = |v: DVec3| {
            v.to_array()
                .map(|c| (c * f64::from(1u32 << ROT_BITS)).round() as i32)
        };
        Ok(Self {
            light,
            right: unit(right),
            up: unit(up),
            normal: unit(n),
            dist: (dist_m * f64::from(1u32 << DOT_BITS)).round() as i32,
            x0: x0.round() as i32,
            y0: y0.round() as i32,
            kx: kx.round() as i32,
            ky: ky.round() as i32,
            width: w,
            height: h,
        })
    }

    /// The fixed-point pixel of a Q12 world point, `None` when it casts no shadow on the plane
    /// or lands outside the guard band.
    pub fn project(&self, p: [i32; 3]) -> Option<[i32; 2]> {
        let v = [
            i64::from(p[0] - self.light[0]),
            i64::from(p[1] - self.light[1]),
            i64::from(p[2] - self.light[2]),
        ];
        let dot = |u: [i32; 3]| {
            let s = v[0] * i64::from(u[0]) + v[1] * i64::from(u[1]) + v[2] * i64::from(u[2]);
            (s + (1 << (DOT_SHIFT - 1))) >> DOT_SHIFT
        };
        let b = -dot(self.normal);
        if b < i64::from(B_MIN) || b > i64::from(self.dist) {
            return None;
        }
        let x = i64::from(self.x0) + round_div(i64::from(self.kx) * dot(self.right), b)?;
        let y = i64::from(self.y0) - round_div(i64::from(self.ky) * dot(self.up), b)?;
        let g = i64::from(GUARD);
        if x.abs() > g || y.abs() > g {
            return None;
        }
        Some([x as i32, y as i32])
    }
}

/// `⌊(2n + d) / 2d⌋` for `d > 0`, `None` when the quotient reaches 2^30 in magnitude.
fn round_div(n: i64, d: i64) -> Option<i64> {
    let num = 2 * n + d;
    let den = 2 * d;
    if num.unsigned_abs() >= (den as u64) << 30 {
        return None;
    }
    Some(num.div_euclid(den))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn weights_sum_to_256_with_largest_remainders() {
        assert_eq!(quantize_weights([0.5, 0.25, 0.25, 0.0]), [128, 64, 64, 0]);
        // 256/3 = 85.33 each: one remainder unit, to the lowest slot.
        assert_eq!(quantize_weights([1.0, 1.0, 1.0, 0.0]), [86, 85, 85, 0]);
        assert_eq!(quantize_weights([0.0; 4]), [256, 0, 0, 0]);
        assert_eq!(quantize_weights([f32::NAN, 2.0, 0.0, 0.0]), [0, 256, 0, 0]);
    }

    #[test]
    fn skinning_applies_rotation_translation_and_blend() {
        // Bone 1 rotates 90° about z and lifts by 1 m; half weight with the identity.
        let one = 1 << ROT_BITS;
        let bone = FixedBone {
            rotation: [0, -one, 0, one, 0, 0, 0, 0, one],
            translation: [0, 1 << POS_BITS, 0],
        };
        let bones = [FixedBone::IDENTITY, bone];
        let p = [1 << POS_BITS, 0, 0];
        assert_eq!(
            skin_vertex(&bones, p, [1, 0, 0, 0], [256, 0, 0, 0]),
            [0, 2 << POS_BITS, 0]
        );
        assert_eq!(
            skin_vertex(&bones, p, [0, 1, 0, 0], [128, 128, 0, 0]),
            [1 << (POS_BITS - 1), 1 << POS_BITS, 0]
        );
    }

    #[test]
    fn projection_matches_the_float_stage_to_a_fraction_of_a_pixel() {
        let stage = Stage::default();
        let proj = Projector::new(&stage).unwrap();
        for p in [
            Vec3::new(0.0, 1.0, 3.0),
            Vec3::new(0.7, 0.1, 1.0),
            Vec3::new(-1.2, 2.0, 5.5),
            Vec3::new(0.3, 1.7, -0.5),
        ] {
            let f = stage.project(p).unwrap() * 256.0;
            let q = proj.project(quantize_position(p, 16.0).unwrap()).unwrap();
            // Q12 positions magnified up to 5× (1.5 m from the light): within 0.05 px.
            let tol = 0.05 * 256.0;
            assert!(
                (f.x - q[0] as f32).abs() < tol && (f.y - q[1] as f32).abs() < tol,
                "{p} {f} {q:?}"
            );
        }
        // Behind the screen, behind the light, in the light's plane: no shadow.
        for p in [
            Vec3::new(0.0, 1.0, -2.0),
            Vec3::new(0.0, 1.0, 9.0),
            Vec3::new(1.0, 1.3, 7.0),
        ] {
            assert_eq!(
                proj.project(quantize_position(p, 16.0).unwrap()),
                None,
                "{p}"
            );
        }
    }

    #[test]
    fn round_div_is_floor_of_half_up() {
        assert_eq!(round_div(5, 2), Some(3)); // 2.5 → 3
        assert_eq!(round_div(-5, 2), Some(-2)); // −2.5 → −2
        assert_eq!(round_div(-7, 2), Some(-3)); // −3.5 → −3
        assert_eq!(round_div(1 << 40, 1), None);
    }
}
