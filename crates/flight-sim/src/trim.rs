//! Rigid-pose aerodynamic analysis: the total thin-shell wrench (Eq. 5.12 summed over every
//! polygon) on a creature frozen in a pose and translating through still air, resolved about
//! its centre of mass. Used to check a design before simulating it: wing loading, the angle of
//! attack at which lift carries the weight, and pitch stability (the aerodynamic pitching
//! moment must fall as the angle of attack rises, i.e. the neutral point lies behind the
//! centre of mass).

use crate::aero;
use crate::model::{JointKind, Model};
use crate::sim::{SimConfig, Simulator, State};
use nalgebra::{DVector, Vector3};

/// Aerodynamic force and moment (world frame, about the centre of mass) for one flight
/// condition.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AeroWrench {
    /// Angle of attack of the root's x axis (nose) to the flight path, radians (+ = nose up).
    pub alpha: f64,
    /// Air speed, m/s.
    pub speed: f64,
    /// Force perpendicular to the flight path (+y when the path is horizontal), N.
    pub lift: f64,
    /// Force opposing the motion, N.
    pub drag: f64,
    /// Moment about the lateral (z) axis through the centre of mass, N·m (+ = nose up).
    pub pitch: f64,
    /// Moment about the world x axis (the flight direction), N·m.
    pub roll: f64,
    /// Moment about the vertical (y) axis, N·m.
    pub yaw: f64,
}

/// Total shell area of the model, m².
pub fn wing_area(model: &Model) -> f64 {
    model
        .bodies
        .iter()
        .flat_map(|b| b.shells.iter())
        .map(|s| s.area)
        .sum()
}

/// Weight per shell area, N/m² (gravity 9.81).
pub fn wing_loading(model: &Model) -> f64 {
    model.mass() * 9.81 / wing_area(model).max(1e-12)
}

/// The state of a creature in pose `q` (joint angles) whose root moves with `speed` along the
/// world +x axis while pitched nose-up by `alpha` (all joints at rest, so every polygon moves
/// with the rigid body). Only the first body may be a free root.
pub fn rigid_flight_state(model: &Model, q: &DVector<f64>, speed: f64, alpha: f64) -> State {
    let mut s = State::zero(model);
    s.q.copy_from(q);
    if let Some(b) = model.bodies.first()
        && b.joint.kind == JointKind::Free
    {
        let qi = b.q_index;
        // Pitch about +z: root quaternion (cos α/2, 0, 0, sin α/2).
        s.q[qi + 3] = (0.5 * alpha).cos();
        s.q[qi + 4] = 0.0;
        s.q[qi + 5] = 0.0;
        s.q[qi + 6] = (0.5 * alpha).sin();
        let vi = b.v_index;
        // World velocity (speed, 0, 0) in root axes.
        s.v[vi + 3] = speed * alpha.cos();
        s.v[vi + 4] = -speed * alpha.sin();
        s.v[vi + 5] = 0.0;
    }
    s
}

/// Aerodynamic wrench on the creature in pose `q` flying at `speed` and angle of attack
/// `alpha` (see [`rigid_flight_state`]) through air of `density`.
pub fn aero_wrench(
    model: &Model,
    q: &DVector<f64>,
    speed: f64,
    alpha: f64,
    density: f64,
) -> AeroWrench {
    let mut sim = Simulator::new(model.clone(), SimConfig::default());
    sim.state = rigid_flight_state(model, q, speed, alpha);
    let com = sim.center_of_mass();
    sim.update_kinematics();
    let mut force = Vector3::zeros();
    let mut moment = Vector3::zeros();
    for (b, sc) in model.bodies.iter().zip(sim.bodies()) {
        for shell in &b.shells {
            let f = aero::shell_force(shell, &sc.velocity, &Vector3::zeros(), density);
            let fw = sc.world_from_body * Vector3::new(f[3], f[4], f[5]);
            let at = sc.position + sc.world_from_body * shell.centroid;
            force += fw;
            moment += (at - com).cross(&fw);
        }
    }
    AeroWrench {
        alpha,
        speed,
        lift: force.y,
        drag: -force.x,
        pitch: moment.z,
        roll: moment.x,
        yaw: moment.y,
    }
}

/// The smallest angle of attack in [0°, 45°] (1° grid, then bisection) at which the lift at
/// `speed` equals the weight, if any.
pub fn lift_equals_weight_alpha(model: &Model, q: &DVector<f64>, speed: f64) -> Option<f64> {
    let weight = model.mass() * 9.81;
    let f = |a: f64| aero_wrench(model, q, speed, a, aero::AIR_DENSITY).lift - weight;
    let mut lo = 0.0f64;
    let mut flo = f(lo);
    for k in 1..=45 {
        let hi = (k as f64).to_radians();
        let fhi = f(hi);
        if flo < 0.0 && fhi >= 0.0 {
            let (mut a, mut b) = (lo, hi);
            for _ in 0..40 {
                let m = 0.5 * (a + b);
                if f(m) < 0.0 {
                    a = m;
                } else {
                    b = m;
                }
            }
            return Some(0.5 * (a + b));
        }
        lo = hi;
        flo = fhi;
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    fn plate_model(x_shell: f64) -> Model {
        // A 1 kg box with a 2 m × 1 m plate (span along z) centred at x = x_shell.
        let json = format!(
            r#"{{"name": "plate", "bodies": [{{"name": "b", "joint": {{"type": "free"}},
            "offset": [0, 10, 0], "mass": 1, "com": [0, 0, 0], "shape": {{"box": [0.1, 0.1, 0.1]}},
            "shells": [{{"name": "s", "vertices": [[{a}, 0, -1], [{b}, 0, -1], [{b}, 0, 1], [{a}, 0, 1]]}}]}}]}}"#,
            a = x_shell + 0.5,
            b = x_shell - 0.5
        );
        Model::from_json(&json, "plate.json").unwrap()
    }

    #[test]
    fn flat_plate_in_uniform_flow_matches_eq_5_12() {
        let m = plate_model(0.0);
        let q = State::zero(&m).q;
        for &(speed, deg) in &[(5.0, 10.0), (10.0, 10.0), (10.0, 30.0)] {
            let a = f64::to_radians(deg);
            let w = aero_wrench(&m, &q, speed, a, 1.2);
            let qa = 0.5 * 1.2 * speed * speed * 2.0;
            assert!(
                (w.lift - qa * aero::lift_coefficient(a)).abs() < 1e-9,
                "{w:?}"
            );
            assert!(
                (w.drag - qa * aero::drag_coefficient(a)).abs() < 1e-9,
                "{w:?}"
            );
            // A centred plate on a symmetric body: no moments.
            assert!(w.pitch.abs() < 1e-9 && w.roll.abs() < 1e-9 && w.yaw.abs() < 1e-9);
        }
        // Force ∝ v².
        let a = 0.2;
        let w1 = aero_wrench(&m, &q, 4.0, a, 1.2);
        let w2 = aero_wrench(&m, &q, 8.0, a, 1.2);
        assert!((w2.lift / w1.lift - 4.0).abs() < 1e-12);
        assert!((w2.drag / w1.drag - 4.0).abs() < 1e-12);
    }

    #[test]
    fn plate_behind_the_centre_of_mass_pitches_nose_down() {
        // Lift acting 1 m behind the centre of mass gives a nose-down (negative z) moment of
        // lift × 1 m plus drag × 0 (the plate lies in the centre of mass' plane at α = 0 only;
        // at α the centroid sits at (−cos α, −sin α) so drag adds −sin α · drag).
        let m = plate_model(-1.0);
        let q = State::zero(&m).q;
        let a = 0.15f64;
        let w = aero_wrench(&m, &q, 10.0, a, 1.2);
        let r = Vector3::new(-a.cos(), -a.sin(), 0.0);
        let f = Vector3::new(-w.drag, w.lift, 0.0);
        assert!((w.pitch - r.cross(&f).z).abs() < 1e-9, "{w:?}");
        assert!(w.pitch < 0.0);
        let ahead = aero_wrench(&plate_model(1.0), &q, 10.0, a, 1.2);
        assert!(ahead.pitch > 0.0);
    }

    #[test]
    fn the_dragon_is_mirror_symmetric_and_pitch_stable() {
        let m = Model::load(&skeleton::data::workspace_root().join("assets/creatures/dragon.json"))
            .unwrap();
        // Thesis Table 5.1 mass over our membranes: about 87 N/m², a large bird's loading.
        assert!((wing_area(&m) - 11.785).abs() < 1e-3, "{}", wing_area(&m));
        assert!((wing_loading(&m) - 86.57).abs() < 0.05);
        let q = State::zero(&m).q;
        let mut pitch = Vec::new();
        for deg in [0.0, 5.0, 10.0, 20.0] {
            let w = aero_wrench(&m, &q, 12.0, f64::to_radians(deg), aero::AIR_DENSITY);
            // Both wings contribute equally: no roll or yaw moment, lift from both sides.
            assert!(w.roll.abs() < 1e-6 && w.yaw.abs() < 1e-6, "{w:?}");
            pitch.push(w.pitch);
        }
        // The pitching moment falls as the angle of attack rises (neutral point behind the
        // centre of mass); rigid and untwisted, it balances near α = 0 where lift is ≈ 0 —
        // the reason the keyframes twist the wings and trim the tail.
        assert!(pitch.windows(2).all(|p| p[1] < p[0]), "{pitch:?}");
        assert!(pitch[0] > 0.0 && pitch[1] < 0.0, "{pitch:?}");
        let a = lift_equals_weight_alpha(&m, &q, 12.0).unwrap();
        assert!(
            a.to_degrees() > 15.0 && a.to_degrees() < 30.0,
            "{}",
            a.to_degrees()
        );
    }
}
