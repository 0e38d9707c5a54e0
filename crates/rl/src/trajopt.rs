//! Initial policy construction (§5.3.2, Alg. 5): the user's keyframes, PD-tracked, are the
//! initial action sequence; CMA-ES maximises the episode reward (Eq. 5.14) over a compact
//! parametrization of it — one offset pose per keyframe slot, repeated every wingbeat — and,
//! for optimization under uncertainty, each candidate's reward is the mean over K neighbours
//! whose per-step actions are perturbed by N(0, diag σ²) (Alg. 5 line 6 replaced). Two
//! variance controls not in the thesis: the K perturbations of a generation are shared by all
//! its candidates (common random numbers, so candidates are ranked on the same noise), and the
//! result is chosen among the best candidates seen and the final mean by a fresh estimate over
//! [`FINAL_NEIGHBOURS`] × K neighbours (the best-ever K-sample estimate is biased upward by
//! the luckiest draw). Rollouts of a generation run in parallel (rayon). The result is a
//! physically valid trajectory and its experience tuples.

use crate::env::{Env, RootFrame, root_position};
use crate::replay::Transition;
use cma::{Cma, CmaOptions, StopOptions};
use nalgebra::Vector3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::Serialize;

/// Candidates kept for the final choice under uncertainty (besides the final CMA-ES mean).
pub const FINALISTS: usize = 4;
/// The final choice estimates each finalist's expected reward over this many × K neighbours.
pub const FINAL_NEIGHBOURS: usize = 4;

/// Trajectory optimization settings (thesis: 100 generations × 8 samples × 10 neighbours).
#[derive(Debug, Clone, PartialEq)]
pub struct TrajOptOptions {
    pub generations: usize,
    pub popsize: usize,
    /// Neighbours per candidate for the expected reward; 0 = plain CMA-ES.
    pub robust_k: usize,
    /// Per-step action perturbation (normalized action units) of the neighbours.
    pub robust_sigma: f32,
    /// Initial CMA step size (normalized action units).
    pub sigma0: f64,
    pub seed: u64,
    /// Offset poses cycled through ([`expand`]); `None` = one per keyframe slot (repeated
    /// every wingbeat), `Some(1)` = one offset held all episode.
    pub slots: Option<usize>,
    /// Control steps each offset pose is held before the next one: 1 = one per step (the
    /// keyframe slots); ⌈horizon / slots⌉ = piecewise-constant offsets over the flight.
    pub hold: usize,
    /// Per-step normalized actions the offsets are added to (a flight to correct, as
    /// [`crate::correction`] does); empty = none, the offsets act on the keyframes alone.
    pub base: Vec<f32>,
}

impl TrajOptOptions {
    /// The per-step actions of compact parameters `theta`: [`expand`]ed, plus [`Self::base`].
    pub fn actions(&self, env: &Env, theta: &[f64]) -> Vec<f32> {
        let mut a = expand(env, theta, self.hold);
        for (x, b) in a.iter_mut().zip(&self.base) {
            *x += b;
        }
        a
    }
}

impl Default for TrajOptOptions {
    fn default() -> Self {
        TrajOptOptions {
            generations: 100,
            popsize: 8,
            robust_k: 10,
            robust_sigma: 0.3,
            sigma0: 0.5,
            seed: 1,
            slots: None,
            hold: 1,
            base: Vec::new(),
        }
    }
}

/// Per-generation record.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Generation {
    pub generation: usize,
    /// Best (expected) episode reward of the generation.
    pub best: f64,
    pub mean: f64,
}

/// An optimized open-loop trajectory.
#[derive(Debug, Clone, Serialize)]
pub struct TrajOptResult {
    /// Compact parameters (one normalized offset pose per keyframe slot).
    pub theta: Vec<f64>,
    /// Normalized actions per control step (horizon × action).
    pub actions: Vec<f32>,
    /// Nominal (unperturbed) episode reward and whether it fell.
    pub reward: f64,
    pub fell: bool,
    /// Root positions after each control step of the nominal rollout.
    pub root_path: Vec<[f64; 3]>,
    pub history: Vec<Generation>,
    /// Experience tuples (s, a, r, s′) of the nominal rollout.
    #[serde(skip)]
    pub tuples: Vec<Transition>,
    /// The target flown to.
    #[serde(skip)]
    pub goal: Vector3<f64>,
    /// Root frames of the nominal rollout's states ([`crate::episode::Episode::root_frames`]).
    #[serde(skip)]
    pub root_frames: Vec<RootFrame>,
    pub simulations: u64,
}

/// The goal of the initial trajectory: straight ahead of the start by `distance`.
pub fn straight_goal(env: &Env, distance: f64) -> Vector3<f64> {
    let mut e = env.clone();
    let _ = e.reset(Vector3::zeros());
    root_position(&e.sim) + Vector3::new(distance, 0.0, 0.0)
}

/// Offset poses of the compact parametrization: `slots`, or one per keyframe slot.
pub fn slot_count(env: &Env, slots: Option<usize>) -> usize {
    slots.unwrap_or(env.base.len()).max(1)
}

/// Expands compact parameters (offset poses, each held `hold` control steps, cycled) to
/// per-step normalized actions.
pub fn expand(env: &Env, theta: &[f64], hold: usize) -> Vec<f32> {
    let na = env.dims().action;
    let slots = (theta.len() / na.max(1)).max(1);
    let mut out = Vec::with_capacity(env.horizon * na);
    for t in 0..env.horizon {
        let k = (t / hold.max(1)) % slots;
        out.extend(theta[k * na..(k + 1) * na].iter().map(|x| *x as f32));
    }
    out
}

/// Standard normal sample (Box–Muller).
pub fn normal<R: Rng>(rng: &mut R) -> f32 {
    let u: f64 = rng.random::<f64>().max(1e-300);
    let v: f64 = rng.random();
    ((-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()) as f32
}

/// Episode reward of open-loop `actions` (a fall ends it with its penalty).
pub fn episode_reward(env: &mut Env, goal: Vector3<f64>, actions: &[f32]) -> (f64, bool) {
    match crate::env::rollout_open_loop(env, goal, actions) {
        Ok((r, fell)) => (r.iter().sum(), fell),
        // A diverged simulation is the worst outcome.
        Err(_) => (-1e6, true),
    }
}

/// Runs Alg. 5 (with the robust line 6 when `robust_k > 0`) from the keyframes.
pub fn optimize(
    env: &Env,
    goal: Vector3<f64>,
    opts: &TrajOptOptions,
    mut progress: impl FnMut(&Generation),
) -> Result<TrajOptResult, cma::CmaError> {
    let na = env.dims().action;
    let dim = slot_count(env, opts.slots) * na;
    let copts = CmaOptions {
        popsize: Some(opts.popsize.max(2)),
        seed: opts.seed,
        parallel: false,
        stop: StopOptions {
            max_iter: Some(opts.generations as u64),
            tolfun: None,
            tolx: None,
            stagnation: false,
            ..StopOptions::default()
        },
        ..CmaOptions::default()
    };
    let mut es = Cma::new(&vec![0.0; dim], opts.sigma0, &copts)?;
    let mut rng = ChaCha8Rng::seed_from_u64(opts.seed ^ 0x5eed_7a0b);
    let k = opts.robust_k.max(1);
    let mut history = Vec::new();
    let mut simulations = 0u64;
    // The keyframes themselves (the initial mean) are the first candidate, so the result is
    // never worse than the user's animation. Under uncertainty each candidate also gets one
    // unperturbed rollout, and the result stands on its own if any candidate does.
    // Best first: (nominal rollout stands, estimated reward, θ).
    let mut finalists: Vec<(bool, f64, Vec<f64>)> = Vec::new();
    for generation in 0..opts.generations {
        let mut pop: Vec<Vec<f64>> = es.ask().iter().map(|x| x.to_vec()).collect();
        if generation == 0 {
            pop.push(vec![0.0; dim]);
        }
        let noise = perturbations(&mut rng, opts, env.horizon * env.dims().action, k);
        let nominal = opts.robust_k > 0;
        let (expected, nominal_ok) = estimate(env, goal, &pop, &noise, nominal, opts);
        simulations += (pop.len() * (noise.len() + usize::from(nominal))) as u64;
        let n_ask = if generation == 0 {
            pop.len() - 1
        } else {
            pop.len()
        };
        let fitness: Vec<f64> = expected[..n_ask].iter().map(|r| -r).collect();
        es.tell(&fitness)?;
        for (j, x) in pop.iter().enumerate() {
            let c = (nominal_ok[j], expected[j], x.clone());
            let at = finalists.partition_point(|f| better((f.0, f.1), (c.0, c.1)));
            if at < FINALISTS.max(1) {
                finalists.insert(at, c);
                finalists.truncate(FINALISTS.max(1));
            }
        }
        let g = Generation {
            generation,
            best: expected.iter().copied().fold(f64::NEG_INFINITY, f64::max),
            mean: expected.iter().sum::<f64>() / expected.len().max(1) as f64,
        };
        progress(&g);
        history.push(g);
    }
    let best = if opts.robust_k > 0 {
        // A fresh, larger estimate for the finalists and the final mean, on shared noise.
        let mut pool: Vec<Vec<f64>> = finalists.into_iter().map(|f| f.2).collect();
        pool.push(es.mean());
        let noise = perturbations(
            &mut rng,
            opts,
            env.horizon * env.dims().action,
            k * FINAL_NEIGHBOURS,
        );
        let (expected, nominal_ok) = estimate(env, goal, &pool, &noise, true, opts);
        simulations += (pool.len() * (noise.len() + 1)) as u64;
        let mut pick = 0;
        for j in 1..pool.len() {
            if better(
                (nominal_ok[j], expected[j]),
                (nominal_ok[pick], expected[pick]),
            ) {
                pick = j;
            }
        }
        pool.into_iter().nth(pick)
    } else {
        finalists.into_iter().next().map(|f| f.2)
    };
    let theta = best.unwrap_or_else(|| vec![0.0; dim]);
    let actions = opts.actions(env, &theta);
    let nominal = crate::episode::open_loop(&mut env.clone(), goal, &actions);
    Ok(TrajOptResult {
        theta,
        actions,
        reward: nominal.ret,
        fell: nominal.fell,
        root_path: nominal.root_path(),
        history,
        tuples: nominal.transitions,
        root_frames: nominal.root_frames,
        goal,
        simulations: simulations + 1,
    })
}

/// Alg. 5 for each of `goals` (seeds `opts.seed + i`), one after another, the rollouts of a
/// generation in parallel: a set of physically valid trajectories over the task region, the
/// initial experience of a learner that must fly to any target (§5.2.2 likewise optimizes a
/// set of tasks before regressing a controller over them). `progress` gets each result.
/// Whether `a` = (nominal rollout stands, estimated reward) ranks above `b`.
fn better(a: (bool, f64), b: (bool, f64)) -> bool {
    a.0 && !b.0 || (a.0 == b.0 && a.1 > b.1)
}

/// The per-step action perturbations of the neighbours, shared by every candidate they are
/// applied to: `k` draws of N(0, σ²) per action entry, or one zero perturbation for plain
/// CMA-ES.
fn perturbations(
    rng: &mut ChaCha8Rng,
    opts: &TrajOptOptions,
    len: usize,
    k: usize,
) -> Vec<Vec<f32>> {
    if opts.robust_k == 0 {
        return vec![vec![0.0; len]];
    }
    (0..k)
        .map(|_| (0..len).map(|_| opts.robust_sigma * normal(rng)).collect())
        .collect()
}

/// Each candidate's mean reward over `noise` (Alg. 5 line 6 replaced) and whether its
/// unperturbed rollout stands: an extra rollout with `nominal`, else the perturbed ones (plain
/// CMA-ES, whose one perturbation is zero).
fn estimate(
    env: &Env,
    goal: Vector3<f64>,
    pop: &[Vec<f64>],
    noise: &[Vec<f32>],
    nominal: bool,
    opts: &TrajOptOptions,
) -> (Vec<f64>, Vec<bool>) {
    let mut jobs: Vec<(usize, Option<&[f32]>)> = Vec::new();
    for j in 0..pop.len() {
        if nominal {
            jobs.push((j, None));
        }
        jobs.extend(noise.iter().map(|n| (j, Some(n.as_slice()))));
    }
    let rewards: Vec<(f64, bool)> = jobs
        .par_iter()
        .map_init(
            || env.clone(),
            |e, (j, n)| {
                let mut a = pop.get(*j).map_or_else(Vec::new, |x| opts.actions(e, x));
                if let Some(n) = n {
                    for (v, d) in a.iter_mut().zip(n.iter()) {
                        *v += d;
                    }
                }
                episode_reward(e, goal, &a)
            },
        )
        .collect();
    let mut expected = vec![0.0; pop.len()];
    let mut nominal_ok = vec![false; pop.len()];
    for ((j, n), (r, fell)) in jobs.iter().zip(&rewards) {
        if n.is_none() || !nominal {
            nominal_ok[*j] = !fell;
        }
        if n.is_some() {
            expected[*j] += r / noise.len().max(1) as f64;
        }
    }
    (expected, nominal_ok)
}

pub fn optimize_goals(
    env: &Env,
    goals: &[Vector3<f64>],
    opts: &TrajOptOptions,
    mut progress: impl FnMut(usize, &TrajOptResult),
) -> Result<Vec<TrajOptResult>, cma::CmaError> {
    let mut out = Vec::with_capacity(goals.len());
    for (i, goal) in goals.iter().enumerate() {
        let o = TrajOptOptions {
            seed: opts.seed.wrapping_add(i as u64),
            ..opts.clone()
        };
        let r = optimize(env, *goal, &o, |_| {})?;
        progress(i, &r);
        out.push(r);
    }
    Ok(out)
}

impl TrajOptResult {
    /// Whether the nominal rollout ended on its target (a terminal success, not a fall).
    pub fn reached(&self) -> bool {
        crate::episode::ended_on_target(self.fell, &self.tuples)
    }

    /// The nominal rollout as [`crate::hindsight::relabel`] reads it.
    pub fn flight(&self) -> crate::hindsight::Flight<'_> {
        crate::hindsight::Flight {
            goal: self.goal,
            transitions: &self.tuples,
            frames: &self.root_frames,
            fell: self.fell,
        }
    }
}

/// How `trials` rollouts of `actions`, every per-step action perturbed by N(0, σ²), end.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Survival {
    /// Fraction that neither fall nor end farther than `radius` from the unperturbed end point
    /// (or, in flight, reach the target): the deviation stays bounded (§5.3.2's secondary goal).
    pub survived: f64,
    /// Fraction that do not fall (Fig. 5.16's "loses its balance and falls down").
    pub upright: f64,
}

/// [`Survival`] of `actions` under per-step perturbations of size `sigma` (Fig. 5.16); a
/// nominal rollout that falls survives nothing.
pub fn survival_rate(
    env: &Env,
    goal: Vector3<f64>,
    actions: &[f32],
    sigma: f32,
    trials: usize,
    radius: f64,
    seed: u64,
) -> Survival {
    let mut e = env.clone();
    let (_, nominal_fell) = episode_reward(&mut e, goal, actions);
    if nominal_fell {
        return Survival {
            survived: 0.0,
            upright: 0.0,
        };
    }
    let nominal = root_position(&e.sim);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let jobs: Vec<Vec<f32>> = (0..trials)
        .map(|_| {
            actions
                .iter()
                .map(|a| a + sigma * normal(&mut rng))
                .collect()
        })
        .collect();
    let (ok, upright) = jobs
        .par_iter()
        .map_init(
            || env.clone(),
            |e, a| {
                let fell = episode_reward(e, goal, a).1;
                // Reaching the target (a terminal success in flight) also counts.
                let reached =
                    e.kind == crate::env::TaskKind::Flight && e.min_distance <= e.reach_radius;
                let near = (root_position(&e.sim) - nominal).norm() <= radius;
                (usize::from(!fell && (reached || near)), usize::from(!fell))
            },
        )
        .reduce(|| (0, 0), |a, b| (a.0 + b.0, a.1 + b.1));
    let n = trials.max(1) as f64;
    Survival {
        survived: ok as f64 / n,
        upright: upright as f64 / n,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::env::TaskKind;

    #[test]
    fn cma_improves_on_the_initial_sequence() {
        let mut env = Env::planar(TaskKind::Swimmer).unwrap();
        env.horizon = 20;
        // From the reference state at rest, where the keyframes earn nothing.
        env.reset_noise = 0.0;
        // Two "keyframe" slots: the swimmer must discover an undulation over them.
        env.base = vec![
            env.base[0].clone(),
            env.base[0].clone(),
            env.base[0].clone(),
        ];
        let goal = Vector3::zeros();
        let opts = TrajOptOptions {
            generations: 12,
            popsize: 8,
            robust_k: 0,
            sigma0: 0.6,
            ..TrajOptOptions::default()
        };
        let r = optimize(&env, goal, &opts, |_| {}).unwrap();
        let initial = episode_reward(&mut env.clone(), goal, &expand(&env, &[0.0; 6], 1)).0;
        assert!(initial.abs() < 1e-6);
        assert!(r.reward > initial + 0.05, "{} vs {initial}", r.reward);
        assert_eq!(r.tuples.len(), 20);
        // 12 generations of 8, the keyframes (initial mean) once, the final nominal rollout.
        assert_eq!(r.simulations, 12 * 8 + 1 + 1);
        // The tuples chain: s′ of one is s of the next, and rewards sum to the total.
        assert_eq!(r.tuples[0].s2, r.tuples[1].s);
        let sum: f64 = r.tuples.iter().map(|t| t.r as f64).sum();
        assert!((sum - r.reward).abs() < 1e-3 * r.reward.abs().max(1.0));
        // Without perturbation every rollout ends where the nominal one does.
        assert_eq!(
            survival_rate(&env, goal, &r.actions, 0.0, 3, 0.01, 1),
            Survival {
                survived: 1.0,
                upright: 1.0
            }
        );
        // Huge noise scatters the end points beyond a centimetre.
        let shaken = survival_rate(&env, goal, &r.actions, 2.0, 3, 0.01, 1);
        assert!(shaken.survived < 1.0);
        assert!(shaken.survived <= shaken.upright);
        // Under uncertainty: K neighbours plus one unperturbed rollout per candidate.
        let robust = TrajOptOptions {
            generations: 2,
            popsize: 4,
            robust_k: 3,
            ..opts
        };
        let rr = optimize(&env, goal, &robust, |_| {}).unwrap();
        // …, then the finalists and the final mean re-estimated over 4 × K neighbours each.
        let last = (FINALISTS + 1) * (FINAL_NEIGHBOURS * 3 + 1);
        assert_eq!(
            rr.simulations,
            (2 * 4 * (3 + 1) + (3 + 1) + last + 1) as u64
        );
        assert!(!rr.fell);
    }

    /// Under uncertainty the candidates of a generation share their perturbations: two copies
    /// of one candidate get the same estimate, a different candidate a different one, and the
    /// estimate is the mean reward of the perturbed rollouts.
    #[test]
    fn candidates_are_ranked_on_shared_noise() {
        let mut env = Env::planar(TaskKind::Swimmer).unwrap();
        env.horizon = 6;
        let goal = Vector3::zeros();
        let opts = TrajOptOptions {
            robust_k: 3,
            robust_sigma: 0.5,
            ..TrajOptOptions::default()
        };
        let na = env.dims().action;
        let dim = slot_count(&env, None) * na;
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let noise = perturbations(&mut rng, &opts, env.horizon * na, 3);
        assert_eq!(noise.len(), 3);
        let a = vec![0.3; dim];
        let b = vec![-0.3; dim];
        let (expected, ok) = estimate(&env, goal, &[a.clone(), b, a.clone()], &noise, true, &opts);
        assert_eq!(expected[0], expected[2]);
        assert_ne!(expected[0], expected[1]);
        assert!(ok.iter().all(|s| *s));
        let by_hand: f64 = noise
            .iter()
            .map(|n| {
                let mut act = expand(&env, &a, 1);
                for (v, d) in act.iter_mut().zip(n) {
                    *v += d;
                }
                episode_reward(&mut env.clone(), goal, &act).0
            })
            .sum::<f64>()
            / 3.0;
        assert!((expected[0] - by_hand).abs() < 1e-12);
        // Plain CMA-ES: one unperturbed rollout per candidate.
        let plain = TrajOptOptions {
            robust_k: 0,
            ..opts
        };
        let zero = perturbations(&mut rng, &plain, env.horizon * na, 1);
        let (nominal, _) = estimate(&env, goal, std::slice::from_ref(&a), &zero, false, &plain);
        let direct = episode_reward(&mut env.clone(), goal, &expand(&env, &a, 1)).0;
        assert_eq!(nominal[0], direct);
    }

    /// Offset poses expand cycled one per step, or held for `hold` steps each.
    #[test]
    fn offsets_expand_cycled_or_held() {
        let mut env = Env::planar(crate::env::TaskKind::Swimmer).unwrap();
        env.horizon = 5;
        let na = env.dims().action;
        let theta: Vec<f64> = (0..2).flat_map(|k| vec![k as f64; na]).collect();
        let slot_of = |a: &[f32]| a.chunks(na).map(|c| c[0] as usize).collect::<Vec<_>>();
        assert_eq!(slot_of(&expand(&env, &theta, 1)), [0, 1, 0, 1, 0]);
        assert_eq!(slot_of(&expand(&env, &theta, 3)), [0, 0, 0, 1, 1]);
        assert!(
            expand(&env, &theta, 2)
                .chunks(na)
                .all(|c| c.iter().all(|v| *v == c[0]))
        );
    }

    /// A set of targets, each optimized with one offset pose held all flight: the actions are
    /// the same at every step, no result is worse than the keyframes (the first candidate), and
    /// a target on the keyframes' own path is reached where one far off it is not.
    #[test]
    fn goal_sets_are_optimized_with_a_held_offset() {
        let dir = skeleton::data::workspace_root().join("assets/creatures");
        let model = flight_sim::Model::load(&dir.join("dragon.json")).unwrap();
        let kf = flight_sim::Keyframes::load(&dir.join("dragon.energetic.keyframes.json"), &model)
            .unwrap();
        let env = Env::flight(model, &kf, 4);
        let na = env.dims().action;
        // Where the keyframes take the root after two control steps (0.4 s).
        let on_path = {
            let mut e = env.clone();
            let (_, fell) = episode_reward(&mut e, Vector3::zeros(), &vec![0.0; 2 * na]);
            assert!(!fell);
            root_position(&e.sim)
        };
        let far = straight_goal(&env, 0.0) + Vector3::new(0.0, 30.0, 40.0);
        let opts = TrajOptOptions {
            generations: 2,
            popsize: 4,
            robust_k: 0,
            slots: Some(1),
            ..TrajOptOptions::default()
        };
        let goals = [on_path, far];
        let mut seen = Vec::new();
        let rs = optimize_goals(&env, &goals, &opts, |i, _| seen.push(i)).unwrap();
        assert_eq!(seen, [0, 1]);
        for (r, g) in rs.iter().zip(&goals) {
            assert_eq!(r.theta.len(), na);
            assert_eq!(r.actions.len(), env.horizon * na);
            assert!(r.actions.chunks(na).all(|a| a == &r.actions[..na]));
            assert_eq!(r.simulations, 2 * 4 + 1 + 1);
            let keyframes = episode_reward(&mut env.clone(), *g, &vec![0.0; env.horizon * na]).0;
            assert!(r.reward >= keyframes - 1e-9, "{} < {keyframes}", r.reward);
        }
        assert!(rs[0].reached());
        assert!(!rs[1].reached());
    }

    /// §5.3.4: the light (25 kg) dragon maneuvers where the heavy one cannot. Targets 20 m out
    /// and 0.5 rad to either side, beyond every bearing the 104 kg dragon reached in
    /// BENCHMARKS.md's reachability probe: with the same optimization (one held offset, 10 × 8)
    /// the light dragon reaches more of them and ends closer on average.
    #[test]
    fn the_light_dragon_turns_toward_targets_the_heavy_one_cannot_reach() {
        let dir = skeleton::data::workspace_root().join("assets/creatures");
        let opts = TrajOptOptions {
            generations: 10,
            popsize: 8,
            robust_k: 0,
            slots: Some(1),
            ..TrajOptOptions::default()
        };
        let fly = |name: &str| {
            let model = flight_sim::Model::load(&dir.join(format!("{name}.json"))).unwrap();
            let kf = flight_sim::Keyframes::load(
                &dir.join(format!("{name}.energetic.keyframes.json")),
                &model,
            )
            .unwrap();
            let env = Env::flight(model, &kf, 25);
            let start = straight_goal(&env, 0.0);
            let goals: Vec<_> = [-0.5f64, 0.5]
                .iter()
                .flat_map(|az| {
                    [-2.0, 2.0].map(|h| start + Vector3::new(20.0 * az.cos(), h, 20.0 * az.sin()))
                })
                .collect();
            let rs = optimize_goals(&env, &goals, &opts, |_, _| {}).unwrap();
            let closest: Vec<f64> = rs
                .iter()
                .zip(&goals)
                .map(|(r, g)| {
                    let mut e = env.clone();
                    let _ = episode_reward(&mut e, *g, &r.actions);
                    e.min_distance
                })
                .collect();
            let reached = rs.iter().filter(|r| r.reached()).count();
            eprintln!("{name}: reached {reached} of 4, closest {closest:.2?}");
            (reached, closest.iter().sum::<f64>() / 4.0)
        };
        let (heavy_reached, heavy_mean) = fly("dragon");
        let (light_reached, light_mean) = fly("dragon_light");
        assert!(
            light_reached > heavy_reached,
            "{light_reached} vs {heavy_reached}"
        );
        assert!(light_mean < heavy_mean, "{light_mean} vs {heavy_mean}");
    }
}
