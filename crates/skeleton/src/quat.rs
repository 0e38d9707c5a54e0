//! Unit-quaternion helpers: safe normalisation, geodesic angle, log/exp maps, swing–twist.
//!
//! Rotation vectors ("log map") here are `axis * angle` with the full rotation angle in
//! radians, so `exp(log(q))` is `q` up to sign and `|log(q)| = geodesic_angle(IDENTITY, q)`.

use glam::{DMat3, DQuat, DVec3};

/// Below this norm a vector part is treated as zero (series expansions take over).
const SMALL: f64 = 1e-9;

/// `q / |q|`, or the identity when `q` is zero, tiny or not finite.
pub fn normalize_or_identity(q: DQuat) -> DQuat {
    let len = q.length();
    if len.is_finite() && len > 1e-150 {
        q / len
    } else {
        DQuat::IDENTITY
    }
}

/// The representative of `q`'s rotation with `w >= 0` (q and −q are the same rotation).
pub fn canonical(q: DQuat) -> DQuat {
    if q.w < 0.0 { -q } else { q }
}

/// Rotation angle of `q` in `[0, π]` (q and −q give the same angle).
pub fn rotation_angle(q: DQuat) -> f64 {
    let q = canonical(q);
    2.0 * q.xyz().length().atan2(q.w)
}

/// Geodesic distance between the rotations `a` and `b`: the angle of `a⁻¹ b` in `[0, π]`.
///
/// This is the `‖q(t1)⁻¹ q(t2)‖` of thesis Eq. 3.9, measured as a full rotation angle.
pub fn geodesic_angle(a: DQuat, b: DQuat) -> f64 {
    rotation_angle(a.conjugate() * b)
}

/// Log map: the rotation vector (`axis * angle`, angle in `[0, π]`) of unit quaternion `q`.
pub fn log(q: DQuat) -> DVec3 {
    let q = canonical(q);
    let v = q.xyz();
    let s = v.length();
    if s < SMALL {
        // angle / s = 2 atan2(s, w) / s → 2 / w as s → 0.
        v * (2.0 / q.w.max(SMALL))
    } else {
        v * (2.0 * s.atan2(q.w) / s)
    }
}

/// Exp map: the unit quaternion rotating by `|v|` radians about `v / |v|`.
pub fn exp(v: DVec3) -> DQuat {
    let angle = v.length();
    let half = 0.5 * angle;
    // sin(θ/2)/θ, with its series near zero.
    let k = if angle < 1e-6 {
        0.5 - angle * angle / 48.0
    } else {
        half.sin() / angle
    };
    let u = v * k;
    DQuat::from_xyzw(u.x, u.y, u.z, half.cos())
}

/// Right Jacobian of [`exp`]: `exp(v + δ) ≈ exp(v) · exp(J(v) δ)` for small `δ`.
///
/// `J(v) = I − (1 − cos θ)/θ² [v]× + (θ − sin θ)/θ³ [v]×²` with `θ = |v|`.
pub fn exp_right_jacobian(v: DVec3) -> DMat3 {
    let t2 = v.length_squared();
    let t = t2.sqrt();
    let (a, b) = if t < 1e-4 {
        (0.5 - t2 / 24.0, 1.0 / 6.0 - t2 / 120.0)
    } else {
        ((1.0 - t.cos()) / t2, (t - t.sin()) / (t2 * t))
    };
    let k = DMat3::from_cols(
        DVec3::new(0.0, v.z, -v.y),
        DVec3::new(-v.z, 0.0, v.x),
        DVec3::new(v.y, -v.x, 0.0),
    );
    DMat3::IDENTITY - k * a + k * k * b
}

/// Splits `q = swing * twist`, where `twist` rotates about the unit `axis` and `swing` rotates
/// about an axis perpendicular to it. Both are returned with `w >= 0`.
///
/// When `q` swings by exactly π (its twist is undefined), the twist is the identity.
pub fn swing_twist(q: DQuat, axis: DVec3) -> (DQuat, DQuat) {
    let twist = twist_about(q, axis);
    let swing = canonical(normalize_or_identity(q * twist.conjugate()));
    (swing, twist)
}

/// The twist factor of [`swing_twist`], with `w >= 0`.
pub fn twist_about(q: DQuat, axis: DVec3) -> DQuat {
    let q = canonical(q);
    let along = axis * q.xyz().dot(axis);
    let t = DQuat::from_xyzw(along.x, along.y, along.z, q.w);
    if t.length_squared() < 1e-24 {
        DQuat::IDENTITY
    } else {
        canonical(t.normalize())
    }
}

/// Signed twist angle of `q` about the unit `axis`, in `(-π, π]`.
pub fn twist_angle(q: DQuat, axis: DVec3) -> f64 {
    let t = twist_about(q, axis);
    2.0 * t.xyz().dot(axis).atan2(t.w)
}

/// Rotation by `angle` radians about the unit `axis`.
pub fn from_axis_angle(axis: DVec3, angle: f64) -> DQuat {
    exp(axis * angle)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn log_of_quarter_turn() {
        let q = DQuat::from_rotation_y(std::f64::consts::FRAC_PI_2);
        let v = log(q);
        assert!((v - DVec3::Y * std::f64::consts::FRAC_PI_2).length() < 1e-12);
        assert!((log(-q) - v).length() < 1e-12);
    }

    #[test]
    fn geodesic_of_opposite_sign_is_zero() {
        let q = DQuat::from_rotation_x(1.0);
        assert!(geodesic_angle(q, -q) < 1e-12);
        assert!((geodesic_angle(DQuat::IDENTITY, q) - 1.0).abs() < 1e-12);
    }

    #[test]
    fn twist_of_pure_twist() {
        let q = DQuat::from_rotation_z(0.7);
        assert!((twist_angle(q, DVec3::Z) - 0.7).abs() < 1e-12);
        let (swing, _) = swing_twist(q, DVec3::Z);
        assert!(rotation_angle(swing) < 1e-12);
    }

    #[test]
    fn right_jacobian_matches_finite_difference() {
        let v = DVec3::new(0.7, -1.1, 0.4);
        let d = DVec3::new(1e-6, 2e-6, -1e-6);
        let exact = exp(v + d);
        let linear = exp(v) * exp(exp_right_jacobian(v) * d);
        assert!(geodesic_angle(exact, linear) < 1e-11);
        let wrong = exp(v) * exp(d);
        assert!(geodesic_angle(exact, wrong) > 1e-7);
    }

    #[test]
    fn normalize_degenerate() {
        assert_eq!(
            normalize_or_identity(DQuat::from_xyzw(0.0, 0.0, 0.0, 0.0)),
            DQuat::IDENTITY
        );
        assert_eq!(
            normalize_or_identity(DQuat::from_xyzw(f64::NAN, 0.0, 0.0, 1.0)),
            DQuat::IDENTITY
        );
    }
}
