//! Hindsight targets for learning from success (§5.3.3 with [`crate::dql::DqlOptions::imitate_success`]):
//! a flight that missed its target still flew *somewhere*, and relabelled with a point it passed
//! as its target it is a flight that reached it (Andrychowicz et al. 2017's hindsight experience
//! replay; Ghosh et al. 2019 imitate such relabelled flights). π then learns where each action
//! takes the creature from every flight, not only from the few that hit their own targets.
//!
//! Only the task state changes: without obstacles the target does not act on the dynamics, so
//! the relabelled tuples are exactly what the same actions give when flown towards the new
//! target ([`relabel`]'s test replays them).

use crate::env::{Env, RootFrame, TaskKind};
use crate::replay::Transition;
use nalgebra::Vector3;

/// A flown trajectory as relabelling needs it.
#[derive(Debug, Clone, Copy)]
pub struct Flight<'a> {
    pub goal: Vector3<f64>,
    pub transitions: &'a [Transition],
    /// Root frame of every state: one more than the transitions.
    pub frames: &'a [RootFrame],
    pub fell: bool,
}

/// Up to `per_flight` relabelled copies of `flight` (flown in `env`), each ending where the
/// root first comes within [`Env::reach_radius`] of a point of its path that lies in the task
/// region, with that point as target (the first *control step* within the radius: the
/// simulator checks every substep, which is the same step while the creature flies less than
/// twice the radius per control step, 20 m/s for 2 m at 0.2 s): the tuples up to there, task states re-encoded, rewards'
/// target term (Eq. 5.16) recomputed, the last one terminal. The points are spread evenly over
/// the path's points in the region; none is taken after a fall began (the falling step is
/// left out). Flight without obstacles only (otherwise none).
pub fn relabel(env: &Env, flight: &Flight, per_flight: usize) -> Vec<Relabelled> {
    if env.kind != TaskKind::Flight || env.obstacles.is_some() || per_flight == 0 {
        return Vec::new();
    }
    let frames = flight.frames;
    let steps = flight.transitions.len().min(frames.len().saturating_sub(1));
    // A fall ends on its last step: the flight up to the step before is still a flight.
    let usable = if flight.fell {
        steps.saturating_sub(1)
    } else {
        steps
    };
    let start = env.start();
    let candidates: Vec<usize> = (1..=usable)
        .filter(|&t| {
            frames
                .get(t)
                .is_some_and(|f| env.region.contains(&start, &f.position))
        })
        .collect();
    spread(&candidates, per_flight)
        .into_iter()
        .filter_map(|end| {
            let goal = frames.get(end)?.position;
            let reach = (1..=end).find(|&j| {
                frames
                    .get(j)
                    .is_some_and(|f| (f.position - goal).norm() <= env.reach_radius)
            })?;
            let tuples = relabelled(env, flight, goal, reach)?;
            Some(Relabelled { goal, tuples })
        })
        .collect()
}

/// A flight relabelled with a target of its own path.
#[derive(Debug, Clone, PartialEq)]
pub struct Relabelled {
    pub goal: Vector3<f64>,
    pub tuples: Vec<Transition>,
}

/// `count` of `items` spread evenly (all of them when there are no more).
fn spread(items: &[usize], count: usize) -> Vec<usize> {
    if items.len() <= count {
        return items.to_vec();
    }
    (0..count)
        .filter_map(|i| items.get((2 * i + 1) * items.len() / (2 * count)).copied())
        .collect()
}

/// Tuples 0..`steps` of `flight` towards `goal`, the last terminal.
fn relabelled(
    env: &Env,
    flight: &Flight,
    goal: Vector3<f64>,
    steps: usize,
) -> Option<Vec<Transition>> {
    let frames = flight.frames;
    let task = env.dims().dynamic;
    let w = env.weights.target;
    let mut out = Vec::with_capacity(steps);
    for (t, tuple) in flight.transitions.iter().take(steps).enumerate() {
        let (before, after) = (frames.get(t)?, frames.get(t + 1)?);
        let mut s = tuple.s.clone();
        let mut s2 = tuple.s2.clone();
        s.get_mut(task..task + 3)?
            .copy_from_slice(&env.target_encoding.encode(before, &goal));
        s2.get_mut(task..task + 3)?
            .copy_from_slice(&env.target_encoding.encode(after, &goal));
        // Eq. 5.16 is charged after the step: −w1 ‖goal − root‖².
        let old = (flight.goal - after.position).norm_squared();
        let new = (goal - after.position).norm_squared();
        out.push(Transition {
            s,
            a: tuple.a.clone(),
            r: tuple.r - (w * (new - old)) as f32,
            s2,
            done: t + 1 == steps,
        });
    }
    Some(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::env::{TargetEncoding, TargetRegion};
    use crate::episode::open_loop;

    /// The light dragon on its energetic keyframes, targets anywhere it flies in `horizon`
    /// steps.
    fn dragon(horizon: usize) -> Env {
        let mut env = crate::env::tests::flight_env("dragon_light", "energetic", horizon);
        env.region = TargetRegion {
            distance: (0.5, 200.0),
            azimuth: std::f64::consts::PI,
            height: (-100.0, 100.0),
        };
        env
    }

    /// What hindsight claims, checked by flying: the same actions towards each relabelled
    /// target give exactly the relabelled tuples, and end on that target at their last one.
    #[test]
    fn relabelled_flights_are_what_flying_to_their_targets_gives() {
        for encoding in [TargetEncoding::Linear, TargetEncoding::Log] {
            let mut env = dragon(12);
            env.target_encoding = encoding;
            relabelled_flights_fly_as_claimed(&env);
        }
    }

    fn relabelled_flights_fly_as_claimed(env: &Env) {
        let far = env.start() + Vector3::new(0.0, 50.0, 0.0);
        let ep = open_loop(&mut env.clone(), far, &[]);
        assert!(!ep.fell && !ep.reached());
        assert_eq!(ep.root_frames.len(), ep.transitions.len() + 1);
        let relabelled = relabel(env, &ep.flight(), 3);
        assert_eq!(relabelled.len(), 3);
        let na = env.dims().action;
        for r in &relabelled {
            assert!(r.goal != far);
            let actions: Vec<f32> = r.tuples.iter().flat_map(|t| t.a.clone()).collect();
            assert_eq!(actions.len(), r.tuples.len() * na);
            let replay = open_loop(&mut env.clone(), r.goal, &actions);
            assert!(
                replay.reached(),
                "replay towards {:?} did not end on it",
                r.goal
            );
            assert_eq!(replay.transitions.len(), r.tuples.len());
            for (t, (x, y)) in replay.transitions.iter().zip(&r.tuples).enumerate() {
                for (u, v) in x.s.iter().zip(&y.s).chain(x.s2.iter().zip(&y.s2)) {
                    assert!((u - v).abs() < 1e-5, "step {t}: state {u} against {v}");
                }
                assert!(
                    (x.r - y.r).abs() <= 1e-4 * x.r.abs().max(1.0),
                    "step {t}: reward {} against {}",
                    x.r,
                    y.r
                );
                assert_eq!(x.done, y.done, "step {t}");
            }
        }
        // Spread along the path: three different targets, three different lengths.
        let mut lengths: Vec<usize> = relabelled.iter().map(|r| r.tuples.len()).collect();
        lengths.dedup();
        assert_eq!(lengths.len(), 3, "{lengths:?}");
    }

    #[test]
    fn only_points_of_the_task_region_before_a_fall_become_targets() {
        let mut env = dragon(12);
        let far = env.start() + Vector3::new(0.0, 50.0, 0.0);
        let ep = open_loop(&mut env.clone(), far, &[]);
        let all = relabel(&env, &ep.flight(), usize::MAX);
        assert_eq!(
            all.len(),
            ep.transitions.len(),
            "every point of the wide region"
        );
        for r in &all {
            assert!(env.region.contains(&env.start(), &r.goal));
        }
        // A fall: the last step is left out.
        let mut fallen = ep.clone();
        fallen.fell = true;
        assert_eq!(
            relabel(&env, &fallen.flight(), usize::MAX).len(),
            ep.transitions.len() - 1
        );
        // A region the flight never enters gives nothing; nor does a zero count.
        env.region = TargetRegion {
            distance: (1000.0, 2000.0),
            ..env.region
        };
        assert!(relabel(&env, &ep.flight(), 5).is_empty());
        assert!(relabel(&dragon(12), &ep.flight(), 0).is_empty());
    }

    #[test]
    fn sampled_targets_lie_in_their_region() {
        use rand::SeedableRng;
        let env = crate::env::tests::spore_flight(4);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let s = env.start();
        for _ in 0..200 {
            let g = env.sample_goal(&mut rng);
            assert!(env.region.contains(&s, &g), "{g:?}");
        }
        let r = env.region;
        let ahead = |d: f64, az: f64, h: f64| s + Vector3::new(d * az.cos(), h, d * az.sin());
        assert!(!r.contains(&s, &ahead(r.distance.0 - 0.1, 0.0, 0.0)));
        assert!(!r.contains(&s, &ahead(r.distance.1 + 0.1, 0.0, 0.0)));
        assert!(!r.contains(&s, &ahead(20.0, r.azimuth + 0.05, 0.0)));
        assert!(!r.contains(&s, &ahead(20.0, 0.0, r.height.1 + 0.1)));
        assert!(r.contains(&s, &ahead(20.0, -r.azimuth + 0.05, r.height.0 + 0.1)));
    }
}
