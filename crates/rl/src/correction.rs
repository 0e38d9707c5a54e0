//! Corrections of a fitted flight policy by the trajectory optimizer, DAgger-style (Ross,
//! Gordon & Bagnell 2011): π flies to fresh targets, and where it misses, Alg. 5 (§5.3.2) is
//! restarted from states of π's own flight, before its closest approach, searching an offset
//! added to the rest of π's own actions (so the search starts from π's miss, not from the
//! keyframes). The continuations that reach the target are demonstrations on the states π
//! actually visits, which imitating whole optimized flights never shows it: there every state
//! lies on an expert's path, so π never learns to recover once its own small errors have
//! carried it off one.

use crate::dql::{Actor, evaluation_episodes};
use crate::env::Env;
use crate::episode::Episode;
use crate::trajopt::{self, TrajOptOptions, TrajOptResult};
use nalgebra::Vector3;
use rayon::prelude::*;
use serde::Serialize;

/// Where corrections start in a missed flight.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CorrectionOptions {
    /// Control steps between restart points: steps `every`, 2·`every`, … of π's flight.
    pub every: usize,
    /// Restart points per missed flight, at most (the earliest ones).
    pub points: usize,
}

impl Default for CorrectionOptions {
    fn default() -> Self {
        CorrectionOptions {
            every: 3,
            points: 1,
        }
    }
}

/// One round: π's flights to the round's targets and the optimized continuations of its misses.
pub struct CorrectionRound {
    pub flights: Vec<Episode>,
    pub corrections: Vec<TrajOptResult>,
}

/// Counts of a [`CorrectionRound`] (`initial_targets.json`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct RoundSummary {
    pub targets: usize,
    /// Targets π reached on its own before this round's refit.
    pub policy_reached: usize,
    pub policy_fell: usize,
    /// Control steps π's flights simulated.
    pub policy_steps: u64,
    /// Restarts optimized, and those whose continuation reached the target.
    pub corrections: usize,
    pub corrected: usize,
    pub simulations: u64,
}

impl CorrectionRound {
    pub fn summary(&self) -> RoundSummary {
        RoundSummary {
            targets: self.flights.len(),
            policy_reached: self.flights.iter().filter(|e| e.reached()).count(),
            policy_fell: self.flights.iter().filter(|e| e.fell).count(),
            policy_steps: self
                .flights
                .iter()
                .map(|e| e.transitions.len() as u64)
                .sum(),
            corrections: self.corrections.len(),
            corrected: self.corrections.iter().filter(|r| r.reached()).count(),
            simulations: self.corrections.iter().map(|r| r.simulations).sum(),
        }
    }
}

/// Steps of `flight` to restart from: multiples of `every` before its closest approach to the
/// goal, at most `points`; none for a flight that reached its goal.
pub fn restart_steps(flight: &Episode, opts: &CorrectionOptions) -> Vec<usize> {
    if flight.reached() || opts.every == 0 {
        return Vec::new();
    }
    let closest = flight
        .root_frames
        .iter()
        .enumerate()
        .min_by(|(_, a), (_, b)| {
            let da = (a.position - flight.goal).norm();
            let db = (b.position - flight.goal).norm();
            da.total_cmp(&db)
        })
        .map_or(0, |(k, _)| k);
    (1..)
        .map(|k| k * opts.every)
        .take_while(|&t| t < closest)
        .take(opts.points)
        .collect()
}

/// Flies `actor` to each of `goals` and optimizes, from the [`restart_steps`] of each miss,
/// the rest of the flight to its goal (`topts`, seeds `topts.seed + i` over the restarts in
/// order); `progress` gets the counts of restarts done, of those reached and of all restarts.
pub fn correct(
    env: &Env,
    actor: Actor,
    goals: &[Vector3<f64>],
    topts: &TrajOptOptions,
    opts: &CorrectionOptions,
    progress: impl Fn(usize, usize, usize) + Sync,
) -> Result<CorrectionRound, cma::CmaError> {
    let flights = evaluation_episodes(actor, env, goals);
    let na = env.dims().action;
    let mut restarts: Vec<(Env, Vector3<f64>, Vec<f32>)> = Vec::new();
    for f in &flights {
        let actions: Vec<f32> = f.transitions.iter().flat_map(|t| t.a.clone()).collect();
        for t in restart_steps(f, opts) {
            // A restart the simulator rejects is left out, as a diverged flight would be.
            if let Ok(Some(e)) = env.restarted(f.goal, &actions, t) {
                let rest = actions.get(t * na..).unwrap_or(&[]).to_vec();
                restarts.push((e, f.goal, rest));
            }
        }
    }
    let done = std::sync::atomic::AtomicUsize::new(0);
    let reached = std::sync::atomic::AtomicUsize::new(0);
    let corrections = restarts
        .par_iter()
        .enumerate()
        .map(|(i, (e, goal, rest))| {
            let o = TrajOptOptions {
                seed: topts.seed.wrapping_add(i as u64),
                base: rest.clone(),
                ..topts.clone()
            };
            let r = trajopt::optimize(e, *goal, &o, |_| {})?;
            use std::sync::atomic::Ordering::Relaxed;
            let n = done.fetch_add(1, Relaxed) + 1;
            let k = reached.fetch_add(usize::from(r.reached()), Relaxed) + usize::from(r.reached());
            progress(n, k, restarts.len());
            Ok(r)
        })
        .collect::<Result<Vec<_>, cma::CmaError>>()?;
    Ok(CorrectionRound {
        flights,
        corrections,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::episode::open_loop;

    fn dragon(horizon: usize) -> Env {
        crate::env::tests::flight_env("dragon_light", "energetic", horizon)
    }

    /// Where the keyframe flight's root is after `steps` control steps.
    fn root_position_after(env: &Env, steps: usize) -> Vector3<f64> {
        let na = env.dims().action;
        let far = env.start() + Vector3::new(1e3, 0.0, 0.0);
        let flight = open_loop(&mut env.clone(), far, &vec![0.0; env.horizon * na]);
        flight.root_frames[steps].position
    }

    /// A restarted environment continues the flight exactly: replaying the rest of the actions
    /// from it gives the original flight's remaining tuples, bit for bit.
    #[test]
    fn a_restarted_flight_continues_the_original() {
        let env = dragon(12);
        let goal = env.start() + Vector3::new(18.0, 1.0, 3.0);
        let na = env.dims().action;
        let actions: Vec<f32> = (0..env.horizon * na)
            .map(|i| 0.4 * ((i as f32) * 0.37).sin())
            .collect();
        let whole = open_loop(&mut env.clone(), goal, &actions);
        assert_eq!(
            whole.transitions.len(),
            12,
            "the probe flight must not end early"
        );
        let t = 5;
        let restarted = env
            .restarted(goal, &actions, t)
            .expect("simulates")
            .expect("the flight lasts past step 5");
        assert_eq!(restarted.initial_step, t);
        let rest = open_loop(&mut restarted.clone(), goal, &actions[t * na..]);
        assert_eq!(rest.transitions.len(), whole.transitions.len() - t);
        for (a, b) in rest.transitions.iter().zip(&whole.transitions[t..]) {
            assert_eq!(a.s, b.s);
            assert_eq!(a.a, b.a);
            assert_eq!(a.r, b.r);
            assert_eq!(a.done, b.done);
        }
        assert_eq!(restarted.start(), env.start());
        // A correction's zero offset is the rest of the flight itself; an offset adds to it.
        let topts = TrajOptOptions {
            slots: Some(1),
            hold: env.horizon,
            base: actions[t * na..].to_vec(),
            ..TrajOptOptions::default()
        };
        let zero = topts.actions(&restarted, &vec![0.0; na]);
        assert_eq!(&zero[..topts.base.len()], &actions[t * na..]);
        let shifted = topts.actions(&restarted, &vec![0.25; na]);
        for (s, a) in shifted.iter().zip(&actions[t * na..]) {
            assert_eq!(*s, a + 0.25);
        }
        // A restart past the end of the flight is refused.
        assert!(
            env.restarted(goal, &actions, 13)
                .expect("simulates")
                .is_none()
        );
    }

    #[test]
    fn restarts_lie_before_the_closest_approach_of_a_miss() {
        let env = dragon(25);
        // Far to the side: flying the keyframes straight on passes it at its closest about
        // half-way and never reaches it.
        let goal = env.start() + Vector3::new(12.0, 0.0, 12.0);
        let na = env.dims().action;
        let flight = open_loop(&mut env.clone(), goal, &vec![0.0; env.horizon * na]);
        assert!(!flight.reached());
        let closest = flight
            .root_frames
            .iter()
            .map(|f| (f.position - goal).norm())
            .enumerate()
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .map(|(k, _)| k)
            .expect("frames");
        let steps = restart_steps(
            &flight,
            &CorrectionOptions {
                every: 3,
                points: 10,
            },
        );
        assert!(!steps.is_empty());
        assert!(steps.iter().all(|&t| t < closest && t % 3 == 0 && t > 0));
        assert_eq!(
            steps.len(),
            (closest - 1) / 3,
            "every multiple of 3 before {closest}"
        );
        assert!(closest >= 5, "closest approach at step {closest}");
        let two = restart_steps(
            &flight,
            &CorrectionOptions {
                every: 2,
                points: 2,
            },
        );
        assert_eq!(two, vec![2, 4], "the earliest two");
        // A flight that reaches its goal needs no correction.
        let near = root_position_after(&env, 4);
        let hit = open_loop(&mut env.clone(), near, &vec![0.0; env.horizon * na]);
        assert!(hit.reached());
        assert!(restart_steps(&hit, &CorrectionOptions::default()).is_empty());
    }
}
