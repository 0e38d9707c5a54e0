use glam::{DMat4, DQuat, DVec3};

/// A rotation followed by a translation: `p ↦ rotation * p + translation`.
///
/// Named after what it maps, e.g. `world_from_joint` takes joint-space points to world space.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RigidTransform {
    pub rotation: DQuat,
    pub translation: DVec3,
}

impl Default for RigidTransform {
    fn default() -> Self {
        Self::IDENTITY
    }
}

impl RigidTransform {
    pub const IDENTITY: Self = Self {
        rotation: DQuat::IDENTITY,
        translation: DVec3::ZERO,
    };

    pub fn new(rotation: DQuat, translation: DVec3) -> Self {
        Self {
            rotation,
            translation,
        }
    }

    pub fn from_translation(translation: DVec3) -> Self {
        Self::new(DQuat::IDENTITY, translation)
    }

    pub fn transform_point(&self, p: DVec3) -> DVec3 {
        self.rotation * p + self.translation
    }

    pub fn transform_vector(&self, v: DVec3) -> DVec3 {
        self.rotation * v
    }

    pub fn inverse(&self) -> Self {
        let r = self.rotation.conjugate();
        Self::new(r, -(r * self.translation))
    }

    pub fn to_mat4(&self) -> DMat4 {
        DMat4::from_rotation_translation(self.rotation, self.translation)
    }
}

impl std::ops::Mul for RigidTransform {
    type Output = RigidTransform;

    /// `a_from_c = a_from_b * b_from_c`.
    fn mul(self, rhs: RigidTransform) -> RigidTransform {
        RigidTransform::new(
            (self.rotation * rhs.rotation).normalize(),
            self.rotation * rhs.translation + self.translation,
        )
    }
}
