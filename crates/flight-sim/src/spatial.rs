//! Spatial (6D) vector algebra in Featherstone's convention: motion and force vectors are
//! (angular; linear), expressed in body coordinates.

use nalgebra::{Matrix3, Matrix6, UnitQuaternion, Vector3, Vector6};

/// Cross-product matrix: `skew(a) * b == a × b`.
#[inline]
pub fn skew(a: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -a.z, a.y, a.z, 0.0, -a.x, -a.y, a.x, 0.0)
}

/// Angular part of a spatial vector.
#[inline]
pub fn ang(v: &Vector6<f64>) -> Vector3<f64> {
    Vector3::new(v[0], v[1], v[2])
}

/// Linear part of a spatial vector.
#[inline]
pub fn lin(v: &Vector6<f64>) -> Vector3<f64> {
    Vector3::new(v[3], v[4], v[5])
}

/// Stacks (angular; linear).
#[inline]
pub fn join(a: &Vector3<f64>, l: &Vector3<f64>) -> Vector6<f64> {
    Vector6::new(a.x, a.y, a.z, l.x, l.y, l.z)
}

/// Motion cross product v ×ₘ m.
#[inline]
pub fn cross_motion(v: &Vector6<f64>, m: &Vector6<f64>) -> Vector6<f64> {
    let (w, v0) = (ang(v), lin(v));
    let (mw, mv) = (ang(m), lin(m));
    join(&w.cross(&mw), &(w.cross(&mv) + v0.cross(&mw)))
}

/// Force cross product v ×* f.
#[inline]
pub fn cross_force(v: &Vector6<f64>, f: &Vector6<f64>) -> Vector6<f64> {
    let (w, v0) = (ang(v), lin(v));
    let (fn_, ff) = (ang(f), lin(f));
    join(&(w.cross(&fn_) + v0.cross(&ff)), &w.cross(&ff))
}

/// Spatial inertia at the body origin of a body with mass `m`, centre of mass `c` and
/// rotational inertia `ic` about the centre of mass.
pub fn spatial_inertia(m: f64, c: &Vector3<f64>, ic: &Matrix3<f64>) -> Matrix6<f64> {
    let cx = skew(c);
    let mut out = Matrix6::zeros();
    out.fixed_view_mut::<3, 3>(0, 0)
        .copy_from(&(ic + m * cx * cx.transpose()));
    out.fixed_view_mut::<3, 3>(0, 3).copy_from(&(m * cx));
    out.fixed_view_mut::<3, 3>(3, 0)
        .copy_from(&(m * cx.transpose()));
    out.fixed_view_mut::<3, 3>(3, 3)
        .copy_from(&(Matrix3::identity() * m));
    out
}

/// A Plücker coordinate transform child_from_parent: rotation `e` (child_from_parent) and the
/// child origin `r` in parent coordinates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Transform {
    pub e: Matrix3<f64>,
    pub r: Vector3<f64>,
}

impl Transform {
    pub fn identity() -> Transform {
        Transform {
            e: Matrix3::identity(),
            r: Vector3::zeros(),
        }
    }
    /// Transforms a motion vector from parent to child coordinates.
    #[inline]
    pub fn apply_motion(&self, m: &Vector6<f64>) -> Vector6<f64> {
        let (w, v) = (ang(m), lin(m));
        join(&(self.e * w), &(self.e * (v - self.r.cross(&w))))
    }
    /// Transforms a force vector from child to parent coordinates (Xᵀ f).
    #[inline]
    pub fn apply_force_transpose(&self, f: &Vector6<f64>) -> Vector6<f64> {
        let et = self.e.transpose();
        let (n, ff) = (et * ang(f), et * lin(f));
        join(&(n + self.r.cross(&ff)), &ff)
    }
    /// Xᵀ I X: a child-coordinate (articulated) inertia expressed in parent coordinates.
    #[inline]
    pub fn inertia_to_parent(&self, i: &Matrix6<f64>) -> Matrix6<f64> {
        // Rotate into parent axes first, then shift the origin by r (both by blocks).
        let et = self.e.transpose();
        let a = i.fixed_view::<3, 3>(0, 0);
        let b = i.fixed_view::<3, 3>(0, 3);
        let d = i.fixed_view::<3, 3>(3, 3);
        let ar = et * a * self.e;
        let br = et * b * self.e;
        let dr = et * d * self.e;
        // Shift: X_s = [1 0; -[r] 1]; X_sᵀ I X_s with I = [A B; Bᵀ D].
        let rx = skew(&self.r);
        let b2 = br + rx * dr;
        let a2 = ar + rx * br.transpose() - br * rx - rx * dr * rx;
        let mut out = Matrix6::zeros();
        out.fixed_view_mut::<3, 3>(0, 0).copy_from(&a2);
        out.fixed_view_mut::<3, 3>(0, 3).copy_from(&b2);
        out.fixed_view_mut::<3, 3>(3, 0).copy_from(&b2.transpose());
        out.fixed_view_mut::<3, 3>(3, 3).copy_from(&dr);
        out
    }
    /// Full 6×6 motion transform matrix (for tests).
    pub fn matrix(&self) -> Matrix6<f64> {
        let mut x = Matrix6::zeros();
        x.fixed_view_mut::<3, 3>(0, 0).copy_from(&self.e);
        x.fixed_view_mut::<3, 3>(3, 3).copy_from(&self.e);
        x.fixed_view_mut::<3, 3>(3, 0)
            .copy_from(&(-self.e * skew(&self.r)));
        x
    }
}

/// Quaternion exponential step: `q ⊗ exp(ω·dt/2)` with ω in the rotated (child) frame.
#[inline]
pub fn integrate_rotation(
    q: &UnitQuaternion<f64>,
    omega: &Vector3<f64>,
    dt: f64,
) -> UnitQuaternion<f64> {
    q * UnitQuaternion::from_scaled_axis(omega * dt)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn block_inertia_transform_matches_matrix_product() {
        let e = *UnitQuaternion::from_euler_angles(0.3, -0.7, 1.1)
            .to_rotation_matrix()
            .matrix();
        let x = Transform {
            e,
            r: Vector3::new(0.4, -1.2, 0.5),
        };
        let i = spatial_inertia(
            2.5,
            &Vector3::new(0.1, 0.2, -0.3),
            &Matrix3::from_diagonal(&Vector3::new(0.3, 0.5, 0.7)),
        );
        let full = x.matrix().transpose() * i * x.matrix();
        assert!((full - x.inertia_to_parent(&i)).norm() < 1e-12);
        let f = Vector6::new(1.0, -2.0, 0.5, 0.3, 0.8, -1.5);
        assert!((x.matrix().transpose() * f - x.apply_force_transpose(&f)).norm() < 1e-12);
        let m = Vector6::new(0.2, 0.1, -0.4, 1.0, 2.0, 3.0);
        assert!((x.matrix() * m - x.apply_motion(&m)).norm() < 1e-12);
    }
}
