//! Obstacle fields for flight episodes (thesis §5.3.3): a fixed number of spheres between the
//! creature's start and its target, and the coordinate encoding the motor policy reads before
//! the visuomotor stage replaces it by depth images — the centre in the root frame and the
//! radius of the closest obstacles, a fixed number of them nearest first (the thesis feeds the
//! closest ten, Fig. 5.14; the encoding is order-dependent and its size fixed, which is what
//! the images remove).

use flight_sim::contact::Sphere;
use nalgebra::{UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use serde::{Deserialize, Serialize};

/// Where obstacles of an episode are drawn.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ObstacleRegion {
    /// Obstacles per episode (the thesis trained with ten).
    pub count: usize,
    /// Obstacles the task state encodes, the closest first (the thesis: ten).
    #[serde(default = "default_slots")]
    pub slots: usize,
    /// Radius range (m).
    pub radius: (f64, f64),
    /// Position along the start → target segment, as fractions of its length.
    pub along: (f64, f64),
    /// Largest sideways and vertical offset from the segment (m).
    pub spread: f64,
    /// Free space kept around the start and the target beyond each radius (m).
    pub clearance: f64,
}

fn default_slots() -> usize {
    10
}

impl Default for ObstacleRegion {
    fn default() -> Self {
        ObstacleRegion {
            count: 10,
            slots: default_slots(),
            radius: (0.5, 1.5),
            along: (0.2, 0.85),
            spread: 4.0,
            clearance: 1.5,
        }
    }
}

/// Floats per obstacle in [`encode`].
pub const ENCODED: usize = 4;

/// Draws `region.count` spheres between `start` and `goal`; a draw that would cover the start
/// or the goal (within the clearance) is redrawn, up to 32 times, then dropped, so an
/// episode may get fewer obstacles when the region is crowded.
pub fn sample<R: Rng>(
    rng: &mut R,
    start: &Vector3<f64>,
    goal: &Vector3<f64>,
    region: &ObstacleRegion,
) -> Vec<Sphere> {
    let axis = goal - start;
    let forward = axis.try_normalize(1e-9).unwrap_or_else(Vector3::x);
    let side = forward
        .cross(&Vector3::y())
        .try_normalize(1e-9)
        .unwrap_or_else(Vector3::z);
    let up = side.cross(&forward);
    let (r0, r1) = (
        region.radius.0.min(region.radius.1),
        region.radius.1.max(region.radius.0),
    );
    let (a0, a1) = (
        region.along.0.min(region.along.1),
        region.along.1.max(region.along.0),
    );
    let mut out = Vec::with_capacity(region.count);
    for _ in 0..region.count {
        for _ in 0..32 {
            let radius = if r1 > r0 {
                rng.random_range(r0..=r1)
            } else {
                r0
            };
            let t = if a1 > a0 {
                rng.random_range(a0..=a1)
            } else {
                a0
            };
            let s = region.spread.abs();
            let (dx, dy) = if s > 0.0 {
                (rng.random_range(-s..=s), rng.random_range(-s..=s))
            } else {
                (0.0, 0.0)
            };
            let center = start + axis * t + side * dx + up * dy;
            let keep = radius + region.clearance;
            if (center - start).norm() > keep && (center - goal).norm() > keep {
                out.push(Sphere { center, radius });
                break;
            }
        }
    }
    out
}

/// The field of the episode with target `goal`: [`sample`] from a generator seeded by `seed` and
/// the goal's coordinates, so every reset to the same goal (exploration, evaluation, resumed
/// runs) meets the same obstacles, and different random targets meet different ones.
pub fn field_for_goal(
    region: &ObstacleRegion,
    seed: u64,
    start: &Vector3<f64>,
    goal: &Vector3<f64>,
) -> Vec<Sphere> {
    sample(&mut goal_rng(seed, goal), start, goal, region)
}

/// A generator seeded by `seed` and the bits of `goal`'s coordinates: whatever an episode
/// draws from it is the same on every reset to the same goal.
pub fn goal_rng(seed: u64, goal: &Vector3<f64>) -> rand_chacha::ChaCha8Rng {
    let mut h = seed ^ 0x9e37_79b9_7f4a_7c15;
    for c in goal.iter() {
        // splitmix64 step over each coordinate's bits.
        h = (h ^ c.to_bits()).wrapping_add(0x9e37_79b9_7f4a_7c15);
        h = (h ^ (h >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        h = (h ^ (h >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        h ^= h >> 31;
    }
    rand_chacha::ChaCha8Rng::seed_from_u64(h)
}

/// Appends, for each of exactly `count` slots, an obstacle's centre in the root frame and its
/// radius, all divided by `scale`: the `count` obstacles whose surfaces are closest to the root,
/// nearest first (missing obstacles are encoded as a zero-radius point `scale` metres behind
/// the creature, where it cannot matter).
pub fn encode(
    obstacles: &[Sphere],
    count: usize,
    world_from_root: (&UnitQuaternion<f64>, &Vector3<f64>),
    scale: f64,
    out: &mut Vec<f32>,
) {
    let (rotation, position) = world_from_root;
    let s = if scale > 0.0 { scale } else { 1.0 };
    let gap = |o: &Sphere| (o.center - position).norm() - o.radius;
    let mut nearest: Vec<&Sphere> = obstacles.iter().collect();
    nearest.sort_by(|a, b| gap(a).total_cmp(&gap(b)));
    for k in 0..count {
        match nearest.get(k) {
            Some(o) => {
                let local = rotation.inverse() * (o.center - position) / s;
                out.extend([local.x as f32, local.y as f32, local.z as f32]);
                out.push((o.radius / s) as f32);
            }
            None => out.extend([-1.0, 0.0, 0.0, 0.0]),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn spheres_lie_between_start_and_goal_and_leave_both_free() {
        let region = ObstacleRegion::default();
        let start = Vector3::new(0.0, 20.0, 0.0);
        let goal = Vector3::new(18.0, 22.0, 6.0);
        let a = sample(&mut ChaCha8Rng::seed_from_u64(3), &start, &goal, &region);
        let b = sample(&mut ChaCha8Rng::seed_from_u64(3), &start, &goal, &region);
        assert_eq!(a, b, "same seed, same field");
        assert_eq!(a.len(), 10);
        let axis = goal - start;
        for o in &a {
            assert!(o.radius >= 0.5 && o.radius <= 1.5);
            assert!((o.center - start).norm() > o.radius + region.clearance);
            assert!((o.center - goal).norm() > o.radius + region.clearance);
            // Projection onto the segment within `along`; distance from it within the spread.
            let t = (o.center - start).dot(&axis) / axis.norm_squared();
            assert!(t > 0.2 - 1e-9 && t < 0.85 + 1e-9, "{t}");
            let off = (o.center - start - axis * t).norm();
            assert!(off <= region.spread * 2f64.sqrt() + 1e-9);
        }
        // A region that cannot leave the goal free yields nothing rather than looping.
        let crowded = ObstacleRegion {
            radius: (30.0, 30.0),
            ..region
        };
        assert!(sample(&mut ChaCha8Rng::seed_from_u64(3), &start, &goal, &crowded).is_empty());
    }

    #[test]
    fn each_goal_has_its_own_reproducible_field() {
        let r = ObstacleRegion::default();
        let start = Vector3::new(0.0, 20.0, 0.0);
        let g1 = Vector3::new(18.0, 22.0, 6.0);
        let g2 = Vector3::new(18.0, 22.0, 6.5);
        let a = field_for_goal(&r, 7, &start, &g1);
        assert_eq!(a, field_for_goal(&r, 7, &start, &g1));
        assert_ne!(a, field_for_goal(&r, 7, &start, &g2));
        assert_ne!(a, field_for_goal(&r, 8, &start, &g1));
        assert_eq!(a.len(), r.count);
    }

    #[test]
    fn encoding_is_root_relative_with_fixed_size() {
        let o = Sphere {
            center: Vector3::new(3.0, 1.0, -2.0),
            radius: 0.8,
        };
        let q = UnitQuaternion::from_euler_angles(0.2, 1.0, -0.4);
        let p = Vector3::new(-1.0, 5.0, 2.0);
        let mut a = Vec::new();
        encode(
            &[o],
            3,
            (&UnitQuaternion::identity(), &Vector3::zeros()),
            2.0,
            &mut a,
        );
        assert_eq!(a.len(), 3 * ENCODED);
        assert_eq!(&a[..4], &[1.5, 0.5, -1.0, 0.4]);
        assert_eq!(&a[4..8], &[-1.0, 0.0, 0.0, 0.0]);
        // The closest obstacles fill the slots, nearest first; farther ones are left out.
        let far = Sphere {
            center: Vector3::new(30.0, 0.0, 0.0),
            radius: 1.0,
        };
        let near = Sphere {
            center: Vector3::new(0.0, 2.0, 0.0),
            radius: 0.5,
        };
        let mut c = Vec::new();
        encode(
            &[far, o, near],
            2,
            (&UnitQuaternion::identity(), &Vector3::zeros()),
            2.0,
            &mut c,
        );
        assert_eq!(c, vec![0.0, 1.0, 0.0, 0.25, 1.5, 0.5, -1.0, 0.4]);
        // Moving the creature and the obstacle together leaves the encoding unchanged.
        let moved = Sphere {
            center: p + q * o.center,
            radius: o.radius,
        };
        let mut b = Vec::new();
        encode(&[moved], 3, (&q, &p), 2.0, &mut b);
        for (x, y) in a.iter().zip(&b) {
            assert!((x - y).abs() < 1e-6);
        }
    }
}
