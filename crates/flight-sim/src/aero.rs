//! Per-polygon thin-shell aerodynamics (thesis Eq. 5.12): each wing/tail polygon feels a drag
//! force ½ρ|v|²A·C_D(α) opposite to its velocity relative to the air and a lift force
//! ½ρ|v|²A·C_L(α) perpendicular to it, in the plane of the velocity and the polygon normal.
//!
//! The thesis does not give C_L, C_D. We use the fits of Dickinson, Lehmann & Sane (1999) for a
//! flapping thin wing, with α in degrees in [0°, 90°] (the shell is two-sided, so α is the angle
//! between the relative velocity and the polygon plane):
//! C_L(α) = 0.225 + 1.58·sin(2.13α − 7.2°), C_D(α) = 1.92 − 1.55·cos(2.04α − 9.82°).
//! At α = 90° (face first) C_D ≈ 3.46 and the lift direction vanishes.

use crate::model::Shell;
use crate::spatial::join;
use nalgebra::{Vector3, Vector6};

/// Air density used by the thesis (Table 5.1), kg/m³.
pub const AIR_DENSITY: f64 = 1.275;

/// Lift coefficient C_L(α), α in radians in [0, π/2]. The fit gives 0.027 at 0°; a two-sided
/// plate edge-on to the air has no preferred side, so below 1° the fit is ramped linearly to
/// zero (otherwise mirror-image wings, whose normals point opposite ways, would get opposite
/// lift at exactly 0° and a spurious roll moment).
#[inline]
pub fn lift_coefficient(alpha: f64) -> f64 {
    let deg = alpha.to_degrees();
    let fit = 0.225 + 1.58 * (2.13 * deg - 7.2).to_radians().sin();
    if deg < 1.0 { fit * deg.max(0.0) } else { fit }
}

/// Drag coefficient C_D(α), α in radians in [0, π/2].
#[inline]
pub fn drag_coefficient(alpha: f64) -> f64 {
    let deg = alpha.to_degrees();
    1.92 - 1.55 * (2.04 * deg - 9.82).to_radians().cos()
}

/// Force (body coordinates, about the body origin) on one shell of a body moving with body
/// spatial velocity `velocity` through a fluid of `density` moving with `wind_body` (body axes).
#[inline]
pub fn shell_force(
    shell: &Shell,
    velocity: &Vector6<f64>,
    wind_body: &Vector3<f64>,
    density: f64,
) -> Vector6<f64> {
    let w = Vector3::new(velocity[0], velocity[1], velocity[2]);
    let v0 = Vector3::new(velocity[3], velocity[4], velocity[5]);
    let u = v0 + w.cross(&shell.centroid) - wind_body;
    let speed2 = u.norm_squared();
    if speed2 < 1e-18 {
        return Vector6::zeros();
    }
    let speed = speed2.sqrt();
    let u_hat = u / speed;
    let cos_n = shell.normal.dot(&u_hat);
    let alpha = cos_n.abs().min(1.0).asin();
    let q_a = 0.5 * density * speed2 * shell.area;
    let mut f = -u_hat * (q_a * drag_coefficient(alpha));
    // Normal on the side facing away from the motion; lift is its part perpendicular to u.
    let n_back = if cos_n > 0.0 {
        -shell.normal
    } else {
        shell.normal
    };
    let perp = n_back - u_hat * n_back.dot(&u_hat);
    let pn = perp.norm();
    if pn > 1e-9 {
        f += perp * (q_a * lift_coefficient(alpha) / pn);
    }
    join(&shell.centroid.cross(&f), &f)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn plate() -> Shell {
        Shell::new(
            "plate".into(),
            vec![
                Vector3::new(-0.5, 0.0, -0.5),
                Vector3::new(-0.5, 0.0, 0.5),
                Vector3::new(0.5, 0.0, 0.5),
                Vector3::new(0.5, 0.0, -0.5),
            ],
        )
        .unwrap()
    }

    #[test]
    fn coefficients_match_the_published_fit() {
        assert!((drag_coefficient(std::f64::consts::FRAC_PI_2) - 3.4606).abs() < 1e-3);
        assert!(lift_coefficient(0.0) == 0.0);
        // Continuous at the end of the ramp.
        let one = 1f64.to_radians();
        assert!((lift_coefficient(one * (1.0 - 1e-9)) - lift_coefficient(one)).abs() < 1e-6);
        // Lift peaks near 45°.
        let peak = (0..=90)
            .max_by(|&a, &b| {
                lift_coefficient((a as f64).to_radians())
                    .total_cmp(&lift_coefficient((b as f64).to_radians()))
            })
            .unwrap();
        assert!((40..=50).contains(&peak), "peak at {peak}°");
    }

    #[test]
    fn face_first_plate_gets_pure_drag_and_pitched_plate_gets_lift_upwards() {
        let s = plate();
        assert!((s.area - 1.0).abs() < 1e-12);
        // Falling face first at 2 m/s.
        let f = shell_force(
            &s,
            &Vector6::new(0.0, 0.0, 0.0, 0.0, -2.0, 0.0),
            &Vector3::zeros(),
            1.0,
        );
        let expect = 0.5 * 4.0 * drag_coefficient(std::f64::consts::FRAC_PI_2);
        assert!((f[4] - expect).abs() < 1e-9 && f[3].abs() < 1e-12 && f[5].abs() < 1e-12);
        // Moving along +x with the plate pitched nose-up by 10° (wind from ahead): lift is +y.
        let a = 10f64.to_radians();
        let v_body = Vector3::new(a.cos(), -a.sin(), 0.0) * 10.0; // velocity in plate axes
        let f = shell_force(
            &s,
            &join(&Vector3::zeros(), &v_body),
            &Vector3::zeros(),
            1.0,
        );
        let f_world_y = a.sin() * f[3] + a.cos() * f[4];
        assert!(f_world_y > 0.0, "lift {f_world_y}");
        let speed = 10.0;
        let expect_l = 0.5 * speed * speed * lift_coefficient(a);
        assert!(
            (f_world_y - expect_l).abs() < 1e-9,
            "{f_world_y} vs {expect_l}"
        );
    }

    #[test]
    fn a_flapping_plate_feels_the_air_of_its_rotation() {
        // The plate centred 2 m out along z on a body spinning about x at ω = 3 rad/s (a wing
        // flapping down about its shoulder, no forward speed): its centroid moves with ω × r =
        // (0, −6, 0) m/s, face first, so the air pushes it up with ½ρ(ωr)²A·C_D(90°) and the
        // moment about the shoulder opposes the flap.
        let s = Shell::new(
            "wing".into(),
            vec![
                Vector3::new(-0.5, 0.0, 1.5),
                Vector3::new(0.5, 0.0, 1.5),
                Vector3::new(0.5, 0.0, 2.5),
                Vector3::new(-0.5, 0.0, 2.5),
            ],
        )
        .unwrap();
        let f = shell_force(
            &s,
            &Vector6::new(3.0, 0.0, 0.0, 0.0, 0.0, 0.0),
            &Vector3::zeros(),
            1.275,
        );
        let expect = 0.5 * 1.275 * 36.0 * drag_coefficient(std::f64::consts::FRAC_PI_2);
        assert!((f[4] - expect).abs() < 1e-9, "{f:?}");
        assert!(f[3].abs() < 1e-12 && f[5].abs() < 1e-12);
        // Moment about the shoulder (body origin): r × F = (0, 0, 2) × (0, F, 0) = (−2F, 0, 0),
        // against ω = +x.
        assert!((f[0] + 2.0 * expect).abs() < 1e-9 && f[1].abs() < 1e-12);
        // A wind equal to the plate's own velocity cancels it: no relative air, no force.
        let still = shell_force(
            &s,
            &Vector6::new(3.0, 0.0, 0.0, 0.0, 0.0, 0.0),
            &Vector3::new(0.0, -6.0, 0.0),
            1.275,
        );
        assert!(still.norm() < 1e-12);
    }
}
