//! Euler angles in the BVH sense: three rotation channels listed left to right, composed as
//! `R = R_first * R_second * R_third` acting on column vectors (intrinsic order), in degrees.

use glam::{DMat3, DQuat, DVec3};

/// One of the three coordinate axes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Axis {
    X,
    Y,
    Z,
}

impl Axis {
    pub fn index(self) -> usize {
        match self {
            Axis::X => 0,
            Axis::Y => 1,
            Axis::Z => 2,
        }
    }

    pub fn unit(self) -> DVec3 {
        match self {
            Axis::X => DVec3::X,
            Axis::Y => DVec3::Y,
            Axis::Z => DVec3::Z,
        }
    }

    /// Rotation by `degrees` about this axis.
    pub fn rotation(self, degrees: f64) -> DQuat {
        DQuat::from_axis_angle(self.unit(), degrees.to_radians())
    }

    pub fn letter(self) -> char {
        match self {
            Axis::X => 'X',
            Axis::Y => 'Y',
            Axis::Z => 'Z',
        }
    }
}

/// Order of three distinct rotation axes, named as the channels are listed in a BVH file.
#[allow(clippy::upper_case_acronyms)]
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum RotationOrder {
    XYZ,
    XZY,
    YXZ,
    YZX,
    ZXY,
    ZYX,
}

impl RotationOrder {
    pub const ALL: [RotationOrder; 6] = [
        RotationOrder::XYZ,
        RotationOrder::XZY,
        RotationOrder::YXZ,
        RotationOrder::YZX,
        RotationOrder::ZXY,
        RotationOrder::ZYX,
    ];

    /// The axes in listed order.
    pub fn axes(self) -> [Axis; 3] {
        use Axis::{X, Y, Z};
        match self {
            RotationOrder::XYZ => [X, Y, Z],
            RotationOrder::XZY => [X, Z, Y],
            RotationOrder::YXZ => [Y, X, Z],
            RotationOrder::YZX => [Y, Z, X],
            RotationOrder::ZXY => [Z, X, Y],
            RotationOrder::ZYX => [Z, Y, X],
        }
    }

    /// The order whose listed axes are `axes`, if they are three distinct axes.
    pub fn from_axes(axes: [Axis; 3]) -> Option<Self> {
        Self::ALL.into_iter().find(|o| o.axes() == axes)
    }

    /// Parses "XYZ", "zyx", … (case-insensitive).
    pub fn parse(name: &str) -> Option<Self> {
        let upper = name.to_ascii_uppercase();
        Self::ALL.into_iter().find(|o| o.name() == upper)
    }

    pub fn name(self) -> &'static str {
        match self {
            RotationOrder::XYZ => "XYZ",
            RotationOrder::XZY => "XZY",
            RotationOrder::YXZ => "YXZ",
            RotationOrder::YZX => "YZX",
            RotationOrder::ZXY => "ZXY",
            RotationOrder::ZYX => "ZYX",
        }
    }

    /// The same axes listed backwards (intrinsic ↔ extrinsic reading).
    pub fn reversed(self) -> Self {
        let [a, b, c] = self.axes();
        match Self::from_axes([c, b, a]) {
            Some(o) => o,
            None => self,
        }
    }

    /// `R = R_a0(angles[0]) * R_a1(angles[1]) * R_a2(angles[2])`, angles in degrees.
    pub fn to_quat(self, angles_deg: [f64; 3]) -> DQuat {
        let [a, b, c] = self.axes();
        (a.rotation(angles_deg[0]) * b.rotation(angles_deg[1]) * c.rotation(angles_deg[2]))
            .normalize()
    }

    /// Angles (degrees) with `to_quat(from_quat(q)) == ±q`; the middle angle lies in [-90°, 90°].
    pub fn from_quat(self, q: DQuat) -> [f64; 3] {
        let m = DMat3::from_quat(q.normalize());
        let r = |row: usize, col: usize| m.col(col)[row];
        let [ai, aj, ak] = self.axes();
        let (i, j, k) = (ai.index(), aj.index(), ak.index());
        // +1 for cyclic orders (XYZ, YZX, ZXY), -1 otherwise.
        let s = if (j + 3 - i) % 3 == 1 { 1.0 } else { -1.0 };
        let sin_b = (s * r(i, k)).clamp(-1.0, 1.0);
        let cos_b = r(i, i).hypot(r(i, j));
        let b = sin_b.atan2(cos_b);
        let (a, c) = if cos_b > 1e-10 {
            ((-s * r(j, k)).atan2(r(k, k)), (-s * r(i, j)).atan2(r(i, i)))
        } else {
            // Gimbal lock: put the whole remaining rotation into the first angle.
            ((s * r(k, j)).atan2(r(j, j)), 0.0)
        };
        [a.to_degrees(), b.to_degrees(), c.to_degrees()]
    }
}

impl std::fmt::Display for RotationOrder {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn same_rotation(a: DQuat, b: DQuat) -> bool {
        a.dot(b).abs() > 1.0 - 1e-10
    }

    #[test]
    fn zyx_is_z_then_y_then_x_in_listed_order() {
        let q = RotationOrder::ZYX.to_quat([90.0, 0.0, 0.0]);
        assert!((q * DVec3::X - DVec3::Y).length() < 1e-12);
        // Rz(90) * Rx(90): the last listed rotation acts on the vector first (Y -> Z -> Z).
        let q = RotationOrder::ZYX.to_quat([90.0, 0.0, 90.0]);
        assert!((q * DVec3::Y - DVec3::Z).length() < 1e-12);
        let q = RotationOrder::XYZ.to_quat([90.0, 0.0, 90.0]);
        assert!((q * DVec3::Y - DVec3::Z).length() > 1.0);
    }

    #[test]
    fn gimbal_lock_round_trips() {
        for order in RotationOrder::ALL {
            for b in [90.0, -90.0] {
                let q = order.to_quat([30.0, b, -40.0]);
                let back = order.to_quat(order.from_quat(q));
                assert!(same_rotation(q, back), "{order} {b}");
            }
        }
    }

    proptest! {
        #[test]
        fn quat_round_trip(x in -1.0f64..1.0, y in -1.0f64..1.0, z in -1.0f64..1.0, w in -1.0f64..1.0, o in 0usize..6) {
            let q = DQuat::from_xyzw(x, y, z, w);
            prop_assume!(q.length() > 1e-3);
            let q = q.normalize();
            let order = RotationOrder::ALL[o];
            let back = order.to_quat(order.from_quat(q));
            prop_assert!(same_rotation(q, back));
        }

        #[test]
        fn angle_round_trip(a in -179.0f64..179.0, b in -89.0f64..89.0, c in -179.0f64..179.0, o in 0usize..6) {
            let order = RotationOrder::ALL[o];
            let angles = order.from_quat(order.to_quat([a, b, c]));
            prop_assert!((angles[0] - a).abs() < 1e-7);
            prop_assert!((angles[1] - b).abs() < 1e-7);
            prop_assert!((angles[2] - c).abs() < 1e-7);
        }
    }
}
