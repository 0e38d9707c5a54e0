//! Partner changing (thesis §4.5): two separately captured action–response pairs (a, r) and
//! (a′, r′) whose interactions correspond (same effector and target body parts) with similar
//! inter-personal transforms and contact distances yield the crossing pairs (a, r′) and
//! (a′, r). Their interaction constraints are the averages of the two originals ("halfway"),
//! which Laplacian motion editing then meets.

use motion_graph::Ground2;
use motion_graph::ground::wrap_angle;
use motion_graph::interaction::{Contact, InteractionPair};
use serde::{Deserialize, Serialize};

/// How similar corresponding interactions must be.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct PartnerThresholds {
    /// Largest difference of the relative ground position (m).
    pub translation: f64,
    /// Largest difference of the relative facing (rad).
    pub angle: f64,
    /// Largest difference of the contact distance between body parts (m).
    pub distance: f64,
}

impl Default for PartnerThresholds {
    fn default() -> Self {
        Self {
            translation: 0.3,
            angle: 0.5,
            distance: 0.1,
        }
    }
}

/// A new crossing pair with its halfway interaction constraints.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Crossing {
    pub active: String,
    pub responsive: String,
    /// Averaged responder-from-attacker transforms at the start and the end of the pair.
    pub t_ar: Ground2,
    pub t_ra: Ground2,
    /// Contact joints and frames: the active clip's frame from the active's pair, the
    /// responsive clip's frame from the responder's pair.
    pub contact: Contact,
    /// Averaged contact distance (m).
    pub distance: f64,
    /// The two originals' mismatch that the edit has to absorb, in Eq. 4.3 style (m + rad).
    pub mismatch: f64,
}

/// The average of two ground transforms (circular mean of the angles).
pub fn halfway(a: &Ground2, b: &Ground2) -> Ground2 {
    let yaw = a.yaw + 0.5 * wrap_angle(b.yaw - a.yaw);
    Ground2::new(0.5 * (a.x + b.x), 0.5 * (a.z + b.z), wrap_angle(yaw))
}

fn close(a: &Ground2, b: &Ground2, t: &PartnerThresholds) -> bool {
    ((a.x - b.x).powi(2) + (a.z - b.z).powi(2)).sqrt() <= t.translation
        && wrap_angle(a.yaw - b.yaw).abs() <= t.angle
}

/// The crossings (a, r′) and (a′, r) of two pairs, or `None` when their interactions do not
/// correspond within the thresholds.
pub fn partner_change(
    p: &InteractionPair,
    q: &InteractionPair,
    t: &PartnerThresholds,
) -> Option<[Crossing; 2]> {
    if p.active == q.active
        || p.responsive == q.responsive
        || p.contact.active_joint != q.contact.active_joint
        || p.contact.responsive_joint != q.contact.responsive_joint
        || !close(&p.t_ar, &q.t_ar, t)
        || !close(&p.t_ra, &q.t_ra, t)
        || (p.residual - q.residual).abs() > t.distance
    {
        return None;
    }
    let t_ar = halfway(&p.t_ar, &q.t_ar);
    let t_ra = halfway(&p.t_ra, &q.t_ra);
    let mismatch = p.t_ar.difference(&q.t_ar, 1.0) + p.t_ra.difference(&q.t_ra, 1.0);
    let distance = 0.5 * (p.residual + q.residual);
    let cross = |a: &InteractionPair, r: &InteractionPair| Crossing {
        active: a.active.clone(),
        responsive: r.responsive.clone(),
        t_ar,
        t_ra,
        contact: Contact {
            active_joint: a.contact.active_joint.clone(),
            responsive_joint: r.contact.responsive_joint.clone(),
            active_frame: a.contact.active_frame,
            responsive_frame: r.contact.responsive_frame,
        },
        distance,
        mismatch,
    };
    Some([cross(p, q), cross(q, p)])
}

/// Every crossing among `pairs` that does not duplicate an existing pair, ordered by mismatch.
pub fn partner_changes(pairs: &[InteractionPair], t: &PartnerThresholds) -> Vec<Crossing> {
    let mut out = Vec::new();
    for (i, p) in pairs.iter().enumerate() {
        for q in &pairs[i + 1..] {
            if let Some(c) = partner_change(p, q, t) {
                for x in c {
                    let exists = pairs
                        .iter()
                        .any(|e| e.active == x.active && e.responsive == x.responsive);
                    let dup = out
                        .iter()
                        .any(|o: &Crossing| o.active == x.active && o.responsive == x.responsive);
                    if !exists && !dup {
                        out.push(x);
                    }
                }
            }
        }
    }
    out.sort_by(|a, b| a.mismatch.total_cmp(&b.mismatch));
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pair(a: &str, r: &str, x: f64, yaw: f64, res: f64, fa: usize, fr: usize) -> InteractionPair {
        InteractionPair {
            active: a.into(),
            responsive: r.into(),
            t_ar: Ground2::new(x, 0.8, yaw),
            t_ra: Ground2::new(x, 0.9, yaw),
            contact: Contact {
                active_joint: "RightHand".into(),
                responsive_joint: "Head".into(),
                active_frame: fa,
                responsive_frame: fr,
            },
            residual: res,
        }
    }

    #[test]
    fn crossings_average_constraints_and_respect_thresholds() {
        let p = pair("punch1", "hit1", 0.1, 3.0, 0.02, 10, 20);
        let q = pair("punch2", "hit2", -0.1, -3.1, 0.05, 30, 40);
        let [c1, c2] = partner_change(&p, &q, &PartnerThresholds::default()).unwrap();
        assert_eq!(
            (c1.active.as_str(), c1.responsive.as_str()),
            ("punch1", "hit2")
        );
        assert_eq!(
            (c2.active.as_str(), c2.responsive.as_str()),
            ("punch2", "hit1")
        );
        assert_eq!(
            (c1.contact.active_frame, c1.contact.responsive_frame),
            (10, 40)
        );
        assert!(c1.t_ar.x.abs() < 1e-12 && (c1.t_ar.z - 0.8).abs() < 1e-12);
        // 3.0 and −3.1 are 0.183 rad apart across ±π: the halfway facing is near π.
        let want = wrap_angle(3.0 + 0.5 * (std::f64::consts::TAU - 6.1));
        assert!((c1.t_ar.yaw - want).abs() < 1e-12);
        assert!((c1.distance - 0.035).abs() < 1e-12);
        // Too far apart, or other body parts: no crossing.
        let far = pair("punch2", "hit2", 0.5, 3.0, 0.02, 30, 40);
        assert!(partner_change(&p, &far, &PartnerThresholds::default()).is_none());
        let mut kick = q.clone();
        kick.contact.active_joint = "RightToeBase".into();
        assert!(partner_change(&p, &kick, &PartnerThresholds::default()).is_none());
        let all = partner_changes(&[p, q, far], &PartnerThresholds::default());
        assert_eq!(all.len(), 2);
    }
}
