//! The three terms that animation adds to Eq. 3.1 (§3.4.2): smoothness against the previous
//! frame (Eq. 3.8), regularization toward the principal poses (Eq. 3.10) and unchanged ground
//! contacts (Eq. 3.11), all built on the pose difference of Eq. 3.9.

use crate::actor::PlacedActor;
use serde::{Deserialize, Serialize};
use skeleton::distance::geodesic_distance;

/// Weights of Eqs. 3.8–3.11. The shadow terms of Eq. 3.1 are normalized to about 1 for a poor
/// match, so these are chosen per radian² / metre² of change: a 0.1 rad turn of one joint
/// between frames costs `smooth · 0.01`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct AnimationWeights {
    /// w13 of Eq. 3.8.
    pub smooth: f64,
    /// w14 of Eq. 3.10.
    pub regul: f64,
    /// w15 of Eq. 3.11 (per m² of a grounded foot's drift).
    pub contact_position: f64,
    /// w16 of Eq. 3.11 (per rad² of a grounded foot's turn).
    pub contact_rotation: f64,
    /// w_v of Eq. 3.9 (per m² of root travel); every joint's w_qm is 1.
    pub root_position: f64,
}

impl Default for AnimationWeights {
    fn default() -> Self {
        Self {
            smooth: 0.5,
            regul: 0.05,
            contact_position: 40.0,
            contact_rotation: 2.0,
            root_position: 4.0,
        }
    }
}

/// Eq. 3.9 between two placed actors: root travel and every joint's geodesic turn, the root's
/// orientation taken in the world (the heading is part of it).
pub fn actor_diff(a: &PlacedActor, b: &PlacedActor, root_position: f64) -> f64 {
    let root = root_position
        * (a.world_from_root.translation - b.world_from_root.translation).length_squared();
    let joints: f64 = a
        .pose
        .rotations
        .iter()
        .zip(&b.pose.rotations)
        .enumerate()
        .map(|(m, (&qa, &qb))| {
            let d = if m == 0 {
                geodesic_distance(
                    a.world_from_root.rotation * qa,
                    b.world_from_root.rotation * qb,
                )
            } else {
                geodesic_distance(qa, qb)
            };
            d * d
        })
        .sum();
    root + joints
}

/// Feet (world transforms of the given joints) that were on the floor at the representative
/// frame, for Eq. 3.11.
#[derive(Clone, Debug)]
pub struct Contacts {
    /// Per actor: (joint index, world position, world rotation) of each grounded foot joint.
    pub feet: Vec<Vec<(usize, glam::DVec3, glam::DQuat)>>,
}

impl Contacts {
    /// The grounded feet of `actors` (ankle and toe joints of each foot in contact).
    pub fn of(actors: &[PlacedActor], foot_joints: &[[usize; 2]; 2]) -> Self {
        let feet = actors
            .iter()
            .map(|a| {
                a.contact
                    .iter()
                    .zip(foot_joints)
                    .filter(|(c, _)| **c)
                    .flat_map(|(_, joints)| joints.iter())
                    .filter_map(|&j| {
                        a.world_from_joint
                            .get(j)
                            .map(|t| (j, t.translation, t.rotation))
                    })
                    .collect()
            })
            .collect();
        Self { feet }
    }

    /// Eq. 3.11 for `actors` (the per-actor sum, unweighted parts `(position m², rotation rad²)`).
    pub fn drift(&self, actors: &[PlacedActor]) -> (f64, f64) {
        let mut out = (0.0, 0.0);
        for (feet, a) in self.feet.iter().zip(actors) {
            for &(j, p, q) in feet {
                if let Some(t) = a.world_from_joint.get(j) {
                    out.0 += (t.translation - p).length_squared();
                    let d = geodesic_distance(t.rotation, q);
                    out.1 += d * d;
                }
            }
        }
        out
    }

    /// Largest distance any grounded foot joint moved (metres).
    pub fn max_drift(&self, actors: &[PlacedActor]) -> f64 {
        let mut worst: f64 = 0.0;
        for (feet, a) in self.feet.iter().zip(actors) {
            for &(j, p, _) in feet {
                if let Some(t) = a.world_from_joint.get(j) {
                    worst = worst.max(t.translation.distance(p));
                }
            }
        }
        worst
    }
}

/// The temporal terms of one candidate frame, weighted.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct TemporalTerms {
    pub smooth: f64,
    pub regul: f64,
    pub contact: f64,
}

impl TemporalTerms {
    pub fn new(
        actors: &[PlacedActor],
        previous: &[PlacedActor],
        principal: &[PlacedActor],
        contacts: &Contacts,
        w: &AnimationWeights,
    ) -> Self {
        let sum = |other: &[PlacedActor]| -> f64 {
            actors
                .iter()
                .zip(other)
                .map(|(a, b)| actor_diff(a, b, w.root_position))
                .sum()
        };
        let (dp, dq) = contacts.drift(actors);
        Self {
            smooth: w.smooth * sum(previous),
            regul: w.regul * sum(principal),
            contact: w.contact_position * dp + w.contact_rotation * dq,
        }
    }

    pub fn total(&self) -> f64 {
        self.smooth + self.regul + self.contact
    }
}
