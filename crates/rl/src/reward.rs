//! Immediate rewards of flight (thesis Eqs. 5.14–5.20) with the weights of Table 5.1.

use serde::{Deserialize, Serialize};

/// Weights w1…w6 of Eqs. 5.16–5.20.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RewardWeights {
    /// Target tracking (Eq. 5.16).
    pub target: f64,
    /// Collision avoidance (Eq. 5.17).
    pub collision: f64,
    /// Effort (Eq. 5.18).
    pub effort: f64,
    /// Root angular velocity (Eq. 5.19, first term).
    pub angular_velocity: f64,
    /// Upright root (Eq. 5.19, second term).
    pub upright: f64,
    /// Deviation from the keyframes (Eq. 5.20).
    pub regularization: f64,
}

impl RewardWeights {
    /// Table 5.1 for `dragon`, `worm` and `spore`; other creatures get the dragon's values.
    pub fn for_creature(name: &str) -> RewardWeights {
        let (effort, regularization) = match name {
            "worm" => (1e-8, 0.03),
            "spore" => (1e-7, 0.05),
            _ => (1e-7, 0.05),
        };
        RewardWeights {
            target: 0.01,
            collision: 500.0,
            effort,
            angular_velocity: 0.5,
            upright: 20.0,
            regularization,
        }
    }
}

/// The quantities one immediate reward reads.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RewardInputs {
    /// ‖p‖²: squared distance of the target in the root frame.
    pub target_sq: f64,
    /// Deepest obstacle penetration d (0 without collision).
    pub penetration: f64,
    /// ‖τ‖² of the PD servo torques.
    pub torque_sq: f64,
    /// ‖ω‖² of the root.
    pub omega_sq: f64,
    /// v·u: root up-vector dotted with the world up-vector.
    pub up_dot: f64,
    /// Σ‖a − q‖²: action minus keyframe pose.
    pub deviation_sq: f64,
}

/// The five terms of Eq. 5.15, each already weighted (all ≤ 0).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct RewardTerms {
    pub target: f64,
    pub collision: f64,
    pub effort: f64,
    pub balance: f64,
    pub regularization: f64,
}

impl RewardTerms {
    /// Eqs. 5.16–5.20.
    pub fn new(w: &RewardWeights, x: &RewardInputs) -> RewardTerms {
        let d = x.penetration.max(0.0);
        RewardTerms {
            target: -w.target * x.target_sq,
            collision: if d > 0.0 { -w.collision * d * d } else { 0.0 },
            effort: -w.effort * x.torque_sq,
            balance: -w.angular_velocity * x.omega_sq - w.upright * (1.0 - x.up_dot).powi(2),
            regularization: -w.regularization * x.deviation_sq,
        }
    }

    /// Eq. 5.15.
    pub fn total(&self) -> f64 {
        self.target + self.collision + self.effort + self.balance + self.regularization
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn terms_follow_the_equations_and_table() {
        let w = RewardWeights::for_creature("worm");
        assert_eq!((w.effort, w.regularization), (1e-8, 0.03));
        let x = RewardInputs {
            target_sq: 100.0,
            penetration: 0.1,
            torque_sq: 1e6,
            omega_sq: 2.0,
            up_dot: 0.5,
            deviation_sq: 4.0,
        };
        let t = RewardTerms::new(&w, &x);
        assert!((t.target + 1.0).abs() < 1e-12);
        assert!((t.collision + 5.0).abs() < 1e-9);
        assert!((t.effort + 0.01).abs() < 1e-12);
        assert!((t.balance + (1.0 + 20.0 * 0.25)).abs() < 1e-12);
        assert!((t.regularization + 0.12).abs() < 1e-12);
        assert!((t.total() - (-1.0 - 5.0 - 0.01 - 6.0 - 0.12)).abs() < 1e-9);
        let upright_still = RewardInputs {
            target_sq: 0.0,
            penetration: 0.0,
            torque_sq: 0.0,
            omega_sq: 0.0,
            up_dot: 1.0,
            deviation_sq: 0.0,
        };
        assert_eq!(RewardTerms::new(&w, &upright_still).total(), 0.0);
    }
}
