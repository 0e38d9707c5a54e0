//! A task curriculum for flight: targets that a learning episode missed are posed again
//! (prioritized level replay, Jiang, Grefenstette & Rocktäschel 2021, with "missed" as the
//! score). Uniform targets let the many easy ones dominate the memory of successes, and
//! `flight correct` found most misses reachable from where π takes the creature (session 28);
//! re-posing them gives the explorations more tries at exactly those.

use nalgebra::Vector3;
use rand::Rng;
use serde::{Deserialize, Serialize};
use std::collections::VecDeque;

/// The missed targets kept for another try, and how often an episode takes one.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct MissedTargets {
    /// Probability that an episode flies to a kept missed target instead of a fresh one
    /// (0 = off: episodes draw every target fresh, as without a curriculum).
    pub probability: f64,
    /// Most targets kept; the oldest goes first.
    pub capacity: usize,
    targets: VecDeque<[f64; 3]>,
}

impl MissedTargets {
    /// Off (probability 0) or on with `capacity` ≥ 1; `Err` names what is out of range.
    pub fn new(probability: f64, capacity: usize) -> Result<MissedTargets, String> {
        let m = MissedTargets {
            probability,
            capacity,
            targets: VecDeque::new(),
        };
        m.validate()?;
        Ok(m)
    }

    /// Takes the settings of `next` (on resume); kept targets beyond its capacity go, oldest
    /// first, and switching off forgets them all.
    pub fn configure(&mut self, mut next: MissedTargets) {
        if next.is_on() {
            let skip = self.targets.len().saturating_sub(next.capacity);
            next.targets = self.targets.iter().skip(skip).copied().collect();
        }
        *self = next;
    }

    pub fn is_on(&self) -> bool {
        self.probability > 0.0
    }

    pub fn len(&self) -> usize {
        self.targets.len()
    }

    pub fn is_empty(&self) -> bool {
        self.targets.is_empty()
    }

    /// The kept targets, oldest first.
    pub fn targets(&self) -> impl Iterator<Item = Vector3<f64>> + '_ {
        self.targets.iter().map(|t| Vector3::from(*t))
    }

    /// The next episode's target: with [`Self::probability`] a kept missed target, taken out
    /// of the queue (it comes back if missed again), else `fresh(rng)`. Off or empty, the
    /// only draws from `rng` are `fresh`'s, so a run without a curriculum is unchanged.
    pub fn goal<R: Rng>(
        &mut self,
        rng: &mut R,
        fresh: impl FnOnce(&mut R) -> Vector3<f64>,
    ) -> Vector3<f64> {
        if self.is_on() && !self.targets.is_empty() && rng.random::<f64>() < self.probability {
            let i = rng.random_range(0..self.targets.len());
            if let Some(t) = self.targets.remove(i) {
                return Vector3::from(t);
            }
        }
        fresh(rng)
    }

    /// Records an episode's outcome: a missed `goal` is kept (at the back) while on.
    pub fn record(&mut self, goal: &Vector3<f64>, reached: bool) {
        if !self.is_on() || reached || self.capacity == 0 {
            return;
        }
        while self.targets.len() >= self.capacity {
            self.targets.pop_front();
        }
        self.targets.push_back([goal.x, goal.y, goal.z]);
    }

    /// Probability in [0, 1], capacity ≥ 1 when on, at most `capacity` finite targets.
    pub fn validate(&self) -> Result<(), String> {
        if !(0.0..=1.0).contains(&self.probability) {
            return Err(format!(
                "probability of a missed target: expected a number in [0, 1], got {}",
                self.probability
            ));
        }
        if self.is_on() && self.capacity == 0 {
            return Err("missed targets kept: expected at least 1".into());
        }
        if self.targets.len() > self.capacity {
            return Err(format!(
                "{} missed targets kept, more than the capacity of {}",
                self.targets.len(),
                self.capacity
            ));
        }
        if self.targets.iter().flatten().any(|x| !x.is_finite()) {
            return Err("a missed target is not a finite point".into());
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    fn point(i: usize) -> Vector3<f64> {
        Vector3::new(i as f64, 0.5, -1.0)
    }

    #[test]
    fn off_it_keeps_nothing_and_draws_nothing_of_its_own() {
        let mut m = MissedTargets::default();
        m.record(&point(1), false);
        assert!(m.is_empty());
        let (mut a, mut b) = (ChaCha8Rng::seed_from_u64(3), ChaCha8Rng::seed_from_u64(3));
        let g = m.goal(&mut a, |r| Vector3::new(r.random(), 0.0, 0.0));
        assert_eq!(g.x, b.random::<f64>());
        assert_eq!(a.random::<u64>(), b.random::<u64>());
    }

    #[test]
    fn misses_are_kept_oldest_first_up_to_the_capacity_and_reached_targets_are_not() {
        let mut m = MissedTargets::new(0.5, 3).unwrap_or_default();
        for i in 0..5 {
            m.record(&point(i), false);
        }
        m.record(&point(9), true);
        let kept: Vec<f64> = m.targets().map(|t| t.x).collect();
        assert_eq!(kept, vec![2.0, 3.0, 4.0]);
        m.configure(MissedTargets::new(0.5, 2).unwrap_or_default());
        assert_eq!(m.targets().map(|t| t.x).collect::<Vec<_>>(), vec![3.0, 4.0]);
        m.configure(MissedTargets::new(0.0, 2).unwrap_or_default());
        assert!(m.is_empty());
    }

    #[test]
    fn a_posed_target_leaves_the_queue_at_the_probability_asked() {
        let mut m = MissedTargets::new(0.25, 1000).unwrap_or_default();
        for i in 0..1000 {
            m.record(&point(i), false);
        }
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let fresh = Vector3::new(-7.0, 0.0, 0.0);
        let n = 1000;
        let retried = (0..n)
            .filter(|_| m.goal(&mut rng, |_| fresh) != fresh)
            .count();
        // Binomial(1000, 0.25): mean 250, standard deviation 13.7.
        assert!((200..=300).contains(&retried), "{retried}");
        assert_eq!(m.len(), 1000 - retried);
    }

    #[test]
    fn settings_out_of_range_are_refused_by_name() {
        for (p, c, word) in [
            (1.5, 10, "[0, 1]"),
            (-0.1, 10, "[0, 1]"),
            (f64::NAN, 10, "[0, 1]"),
            (0.5, 0, "at least 1"),
        ] {
            let e = MissedTargets::new(p, c).err().unwrap_or_default();
            assert!(e.contains(word), "{p} {c}: {e}");
        }
        assert!(MissedTargets::new(0.0, 0).is_ok());
        let mut m = MissedTargets::new(0.5, 2).unwrap_or_default();
        m.record(&Vector3::new(f64::NAN, 0.0, 0.0), false);
        let e = m.validate().err().unwrap_or_default();
        assert!(e.contains("not a finite point"), "{e}");
    }
}
