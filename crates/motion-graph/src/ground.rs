//! Planar rigid transforms on the ground (translation in x/z, rotation about +Y): the 2D
//! transforms `T` of thesis §4.3.1 that move a character through connecting paths.

use glam::{DQuat, DVec3};
use serde::{Deserialize, Serialize};

/// `world_from_local` on the ground plane: rotate by `yaw` about +Y, then translate by (x, z).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, Default)]
pub struct Ground2 {
    pub x: f64,
    pub z: f64,
    /// Radians about +Y (right-handed: +X turns towards −Z).
    pub yaw: f64,
}

impl Ground2 {
    pub const IDENTITY: Ground2 = Ground2 {
        x: 0.0,
        z: 0.0,
        yaw: 0.0,
    };

    pub fn new(x: f64, z: f64, yaw: f64) -> Self {
        Self { x, z, yaw }
    }

    /// The heading frame of a root transform: its ground position and its twist about +Y.
    pub fn from_root(translation: DVec3, rotation: DQuat) -> Self {
        let yaw = skeleton::quat::twist_angle(rotation, DVec3::Y);
        Self::new(translation.x, translation.z, yaw)
    }

    pub fn rotation(&self) -> DQuat {
        DQuat::from_rotation_y(self.yaw)
    }

    /// Applies the transform to a 3D point (height unchanged).
    pub fn transform_point(&self, p: DVec3) -> DVec3 {
        self.rotation() * p + DVec3::new(self.x, 0.0, self.z)
    }

    pub fn transform_vector(&self, v: DVec3) -> DVec3 {
        self.rotation() * v
    }

    /// `self ∘ other`.
    pub fn compose(&self, other: &Ground2) -> Ground2 {
        let t = self.transform_point(DVec3::new(other.x, 0.0, other.z));
        Ground2::new(t.x, t.z, wrap_angle(self.yaw + other.yaw))
    }

    pub fn inverse(&self) -> Ground2 {
        let r = DQuat::from_rotation_y(-self.yaw);
        let t = r * DVec3::new(-self.x, 0.0, -self.z);
        Ground2::new(t.x, t.z, wrap_angle(-self.yaw))
    }

    /// `self⁻¹ ∘ other`: `other` seen from `self`.
    pub fn relative(&self, other: &Ground2) -> Ground2 {
        self.inverse().compose(other)
    }

    /// Distance on the ground plus `angle_weight` times the absolute yaw difference.
    pub fn difference(&self, other: &Ground2, angle_weight: f64) -> f64 {
        let d = ((self.x - other.x).powi(2) + (self.z - other.z).powi(2)).sqrt();
        d + angle_weight * wrap_angle(self.yaw - other.yaw).abs()
    }
}

/// A [`Ground2`] with its rotation kept as `(cos yaw, sin yaw)`: composing needs no
/// trigonometry, which the cycle sampler's inner loop relies on (Eq. 4.3 over many samples).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Planar {
    pub x: f64,
    pub z: f64,
    pub c: f64,
    pub s: f64,
}

impl Planar {
    pub const IDENTITY: Planar = Planar {
        x: 0.0,
        z: 0.0,
        c: 1.0,
        s: 0.0,
    };

    pub fn from_ground(g: &Ground2) -> Planar {
        let (s, c) = g.yaw.sin_cos();
        Planar {
            x: g.x,
            z: g.z,
            c,
            s,
        }
    }

    pub fn to_ground(&self) -> Ground2 {
        Ground2::new(self.x, self.z, self.s.atan2(self.c))
    }

    /// `self ∘ other` (same convention as [`Ground2::compose`]).
    #[inline]
    pub fn compose(&self, o: &Planar) -> Planar {
        Planar {
            x: self.x + self.c * o.x + self.s * o.z,
            z: self.z - self.s * o.x + self.c * o.z,
            c: self.c * o.c - self.s * o.s,
            s: self.s * o.c + self.c * o.s,
        }
    }

    #[inline]
    pub fn inverse(&self) -> Planar {
        Planar {
            x: -self.x * self.c + self.z * self.s,
            z: -self.x * self.s - self.z * self.c,
            c: self.c,
            s: -self.s,
        }
    }

    /// |yaw(self) − yaw(other)| wrapped to [0, π].
    #[inline]
    pub fn angle_to(&self, o: &Planar) -> f64 {
        (self.s * o.c - self.c * o.s)
            .atan2(self.c * o.c + self.s * o.s)
            .abs()
    }
}

/// The angle in (−π, π].
pub fn wrap_angle(a: f64) -> f64 {
    let two_pi = std::f64::consts::TAU;
    let mut r = a.rem_euclid(two_pi);
    if r > std::f64::consts::PI {
        r -= two_pi;
    }
    r
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn compose_inverse_is_identity() {
        let a = Ground2::new(1.5, -0.3, 2.0);
        let b = Ground2::new(-0.7, 4.0, -2.9);
        let id = a.compose(&a.inverse());
        assert!(id.difference(&Ground2::IDENTITY, 1.0) < 1e-12);
        let r = a.relative(&a.compose(&b));
        assert!(r.difference(&b, 1.0) < 1e-12);
    }

    #[test]
    fn matches_quaternion_composition() {
        let a = Ground2::new(1.0, 2.0, 0.5);
        let b = Ground2::new(-3.0, 0.5, 1.2);
        let p = DVec3::new(0.3, 1.0, -0.8);
        let lhs = a.compose(&b).transform_point(p);
        let rhs = a.transform_point(b.transform_point(p));
        assert!((lhs - rhs).length() < 1e-12);
        let root = Ground2::from_root(DVec3::new(1.0, 0.9, 2.0), DQuat::from_rotation_y(0.5));
        assert!((root.yaw - 0.5).abs() < 1e-12);
    }

    #[test]
    fn planar_matches_ground2() {
        let a = Ground2::new(1.5, -0.3, 2.0);
        let b = Ground2::new(-0.7, 4.0, -2.9);
        let (pa, pb) = (Planar::from_ground(&a), Planar::from_ground(&b));
        let ab = pa.compose(&pb).to_ground();
        assert!(ab.difference(&a.compose(&b), 1.0) < 1e-12);
        let inv = pa.inverse().to_ground();
        assert!(inv.difference(&a.inverse(), 1.0) < 1e-12);
        let d = pa.angle_to(&pb);
        assert!((d - wrap_angle(a.yaw - b.yaw).abs()).abs() < 1e-12);
    }
}
