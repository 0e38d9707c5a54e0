//! Evolutionary deep Q-learning (§5.3.3, Alg. 6–7) and its base methods on one code path.
//!
//! Each episode draws a random task and one strategy: exploitation (a = π(s)), random
//! exploration (a = π(s) + N(0, σ²)) or, for the evolutionary methods, evolutionary
//! exploration — CMA-ES over the episode's action offsets around the policy, keeping
//! experience from every intermediate trajectory, subsampled by a Boltzmann distribution over
//! returns. Strategy probabilities are set so that the three contribute trajectories 3:1:1.
//! Q is fitted to y = r + γ Q′(s′, π′(s′)) on every sampled tuple (Eq. 5.22, target networks
//! π′, Q′ refreshed every 50 iterations); π is updated either CACLA-style — regressed onto the
//! tuple's action only where the TD error y − Q(s, π(s)) is positive (or, as an option, where
//! the critic's Q(s, a) exceeds Q(s, π(s))) — or DDPG-style along ∂Q/∂a. Training stops on
//! no improvement of the evaluation return or at the budget.
//!
//! DDPG policies are bounded: their output layer is tanh, scaled to ±[`ACTION_BOUND`]
//! (a = A tanh(u)), and the actor gradient runs through that squash; the CACLA policies
//! keep a linear output regressed onto actions.

use crate::curriculum::MissedTargets;
use crate::env::{Env, TaskKind};
use crate::episode::{self, Episode, Perturbation};
use crate::hindsight;
use crate::mirror::{Mirror, SymmetricPolicy};
use crate::mlp::{Adam, Mlp, MlpError, MlpSpec, Workspace};
use crate::replay::{Batch, ReplayMemory, Transition};
use crate::selection::{PolicyAverage, SelectedPolicy, SelectionRow, SelectionSettings};
use cma::{Cma, CmaOptions, StopOptions};
use nalgebra::Vector3;
use rand::seq::SliceRandom;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// Learning method.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Method {
    Cacla,
    EvoCacla,
    Ddpg,
    EvoDdpg,
}

impl Method {
    pub fn parse(s: &str) -> Option<Method> {
        match s {
            "cacla" => Some(Method::Cacla),
            "evo-cacla" => Some(Method::EvoCacla),
            "ddpg" => Some(Method::Ddpg),
            "evo-ddpg" => Some(Method::EvoDdpg),
            _ => None,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Method::Cacla => "cacla",
            Method::EvoCacla => "evo-cacla",
            Method::Ddpg => "ddpg",
            Method::EvoDdpg => "evo-ddpg",
        }
    }

    pub fn evolutionary(self) -> bool {
        matches!(self, Method::EvoCacla | Method::EvoDdpg)
    }

    fn cacla(self) -> bool {
        matches!(self, Method::Cacla | Method::EvoCacla)
    }

    /// Whether the policy's output is squashed into the action bounds (DDPG methods).
    pub fn bounded_policy(self) -> bool {
        !self.cacla()
    }
}

pub use crate::env::ACTION_BOUND;

/// What CACLA sets against Q(s, π(s)) to decide whether π learns a tuple's action (Alg. 7
/// line 19).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum CaclaAdvantage {
    /// The thesis: the TD target y = r + γ Q′(s′, π′(s′)), so the test is the TD error's sign.
    #[default]
    #[serde(rename = "td")]
    TdTarget,
    /// The critic's own Q(s, a): π learns a where the current critic rates it above π(s),
    /// the comparison of sampled-policy-gradient methods (Wiehe et al. 2018). It leaves out
    /// the TD residual and the lag of the target networks, whose noise on y decides the sign
    /// when the advantage of one exploratory action is small.
    #[serde(rename = "critic")]
    Critic,
}

impl CaclaAdvantage {
    pub fn parse(s: &str) -> Option<CaclaAdvantage> {
        match s {
            "td" => Some(CaclaAdvantage::TdTarget),
            "critic" => Some(CaclaAdvantage::Critic),
            _ => None,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            CaclaAdvantage::TdTarget => "td",
            CaclaAdvantage::Critic => "critic",
        }
    }
}

/// Whether a policy network squashes its output (tanh output stage, a = A tanh(u)).
pub fn is_bounded(policy: &Mlp) -> bool {
    policy.stages.last().is_some_and(|s| s.tanh)
}

/// Actions a = π(s) of `n` states (n × n_outputs): the network output, scaled by
/// [`ACTION_BOUND`] for a bounded policy.
pub fn policy_actions(
    policy: &Mlp,
    s: &[f32],
    n: usize,
    ws: &mut Workspace,
) -> Result<Vec<f32>, MlpError> {
    let bounded = is_bounded(policy);
    Ok(output_actions(policy.forward(s, n, ws)?, bounded))
}

/// Actions from a policy network's raw outputs: scaled by [`ACTION_BOUND`] when the network
/// is bounded ([`is_bounded`]), as they are otherwise.
pub fn output_actions(y: &[f32], bounded: bool) -> Vec<f32> {
    if bounded {
        y.iter().map(|v| ACTION_BOUND * v).collect()
    } else {
        y.to_vec()
    }
}

/// Regression targets for a policy's raw outputs that give `actions` (the inverse of
/// [`output_actions`]): a / A for a bounded network, kept inside tanh's open range.
pub fn output_targets(actions: &[f32], bounded: bool) -> Vec<f32> {
    if bounded {
        actions
            .iter()
            .map(|v| (*v / ACTION_BOUND).clamp(-0.995, 0.995))
            .collect()
    } else {
        actions.to_vec()
    }
}

/// The DDPG actor gradient: writes into `g` the gradient with respect to π's parameters of
/// L = −(1/n) Σᵢ Q(sᵢ, π(sᵢ)) (so that descending it ascends Q), chaining ∂Q/∂a through the
/// squash da/du = A (1 − tanh² u) of a bounded policy; returns L.
pub fn ddpg_actor_gradient(
    policy: &Mlp,
    q: &Mlp,
    s: &[f32],
    n: usize,
    g: &mut Vec<f32>,
) -> Result<f64, MlpError> {
    let (ns, na) = (policy.n_inputs(), policy.n_outputs());
    let mut ws = Workspace::default();
    let a = policy_actions(policy, s, n, &mut ws)?;
    let x = concat(s, ns, &a, na, n);
    let mut qws = Workspace::default();
    let qv = q.forward(&x, n, &mut qws)?;
    let loss = -qv.iter().map(|v| *v as f64).sum::<f64>() / n.max(1) as f64;
    let dq = vec![-1.0 / n.max(1) as f32; n];
    let mut dx = vec![0.0f32; x.len()];
    let mut gq = Vec::new();
    q.backward(&mut qws, &dq, &mut gq, Some(&mut dx))?;
    // ∂L/∂y of the network output y: ∂L/∂a · A for a bounded policy (tanh' is applied by
    // the backward pass of the tanh output stage).
    let scale = if is_bounded(policy) {
        ACTION_BOUND
    } else {
        1.0
    };
    let dy: Vec<f32> = dx
        .chunks(ns + na)
        .flat_map(|row| row.iter().skip(ns).map(|d| d * scale))
        .collect();
    policy.backward(&mut ws, &dy, g, None)?;
    Ok(loss)
}

/// Learning settings (thesis Table 5.1: learning rates 1e-3, γ = 0.99).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DqlOptions {
    pub gamma: f32,
    pub lr_policy: f32,
    pub lr_q: f32,
    pub batch: usize,
    /// Minibatch updates per episode (Alg. 7 lines 12–25).
    pub updates_per_episode: usize,
    /// Target networks are refreshed every this many iterations (episodes), when
    /// [`DqlOptions::soft_target_tau`] is 0.
    pub target_every: u64,
    /// Soft target updates θ′ ← τθ + (1 − τ)θ′ after every minibatch update instead of the
    /// periodic copy (Lillicrap et al.'s DDPG, as in Duan et al.'s implementation that the
    /// thesis benchmarked; 0 = Alg. 7's copy every `target_every` iterations).
    #[serde(default)]
    pub soft_target_tau: f32,
    /// Random-exploration noise (normalized action units).
    pub explore_sigma: f32,
    /// Evolutionary exploration: generations, samples per generation, initial σ and the
    /// number of trajectories kept by Boltzmann subsampling.
    pub evo_generations: usize,
    pub evo_popsize: usize,
    pub evo_sigma: f64,
    pub evo_keep: usize,
    /// Contribution ratio exploitation : random : evolutionary.
    pub ratio: [f64; 3],
    pub replay_capacity: usize,
    /// Rewards are multiplied by this before learning.
    pub reward_scale: f32,
    /// Evaluate the greedy policy every this many episodes on `eval_goals` fixed tasks.
    pub eval_every: u64,
    pub eval_goals: usize,
    /// Stop after this many evaluations without improvement (0 = never); with model
    /// selection, validations without a better π ([`Learner::validations_since_kept`]).
    pub patience: u32,
    /// Budgets (None = unlimited): episodes, simulated control steps.
    pub max_episodes: Option<u64>,
    pub max_steps: Option<u64>,
    pub hidden: usize,
    /// Episodes during which only Q learns (π frozen): with an untrained critic half of all
    /// TD errors are positive by chance, and CACLA would pull π towards the noise.
    #[serde(default)]
    pub critic_warmup: u64,
    /// Control steps an exploration perturbation is held (random noise and the evolutionary
    /// offsets alike); 1 = Alg. 6's per-step noise, 0 = one keyframe loop (a wingbeat in
    /// flight, one step on the benchmarks).
    #[serde(default)]
    pub explore_hold: usize,
    /// Control steps an evolutionary offset is held when it differs from
    /// [`DqlOptions::explore_hold`] (0 = the same): CMA-ES then searches `horizon / evo_hold`
    /// offsets per action, a compact parametrization of the episode's actions (§5.3.2) instead
    /// of one offset per control step.
    #[serde(default)]
    pub evo_hold: usize,
    /// CACLA keeps a tuple for π when its TD error exceeds this many running standard
    /// deviations of the TD error (0 = the thesis' δ > 0; ≈ 1 filters the critic's noise, in
    /// the spirit of van Hasselt's CACLA+Var).
    #[serde(default)]
    pub cacla_sigmas: f32,
    /// CACLA's comparison: the thesis' TD target, or the critic's Q(s, a).
    #[serde(default)]
    pub cacla_advantage: CaclaAdvantage,
    /// Flight: π learns from the tuples of episodes that reached their targets (kept in a
    /// memory of their own, sampled every update) instead of CACLA's δ > 0 rule, whose sign an
    /// inaccurate critic decides by chance — "learning from success" (§5.3.3) taken literally,
    /// as in self-imitation learning. Q still learns on every tuple.
    #[serde(default)]
    pub imitate_success: bool,
    /// Flight with [`DqlOptions::imitate_success`]: every episode also gives π up to this many
    /// hindsight successes, itself relabelled with points of its path as targets
    /// ([`crate::hindsight`]; 0 = none).
    #[serde(default)]
    pub hindsight: usize,
    /// Flight with [`DqlOptions::imitate_success`]: π also imitates the left–right mirror image
    /// of every success ([`crate::mirror`]).
    #[serde(default)]
    pub mirror: bool,
    /// Minibatch updates follow the simulation budget: an iteration does
    /// `updates_per_episode × (control steps it simulated) / horizon` updates, so every
    /// method makes the same number of updates per simulated step and an equal-budget
    /// comparison differs only in the experience it gathers. Off = Alg. 7's fixed count per
    /// iteration, which gives an evolutionary iteration (evo_generations × evo_popsize
    /// rollouts) the updates of one episode.
    #[serde(default)]
    pub updates_follow_steps: bool,
}

impl Default for DqlOptions {
    fn default() -> Self {
        DqlOptions {
            gamma: 0.99,
            lr_policy: 1e-3,
            lr_q: 1e-3,
            batch: 32,
            updates_per_episode: 50,
            target_every: 50,
            soft_target_tau: 0.0,
            explore_sigma: 0.3,
            evo_generations: 4,
            evo_popsize: 8,
            evo_sigma: 0.3,
            evo_keep: 8,
            ratio: [3.0, 1.0, 1.0],
            replay_capacity: 200_000,
            reward_scale: 0.1,
            eval_every: 10,
            eval_goals: 8,
            patience: 0,
            max_episodes: None,
            max_steps: None,
            hidden: 64,
            critic_warmup: 0,
            explore_hold: 1,
            evo_hold: 0,
            cacla_sigmas: 0.0,
            cacla_advantage: CaclaAdvantage::TdTarget,
            imitate_success: false,
            hindsight: 0,
            mirror: false,
            updates_follow_steps: false,
        }
    }
}

impl DqlOptions {
    /// The defaults for `method`: Table 5.1's for CACLA; for DDPG the actor rate 1e-4 and soft
    /// target updates τ = 0.001 of Lillicrap et al., as in the implementation of Duan et al.
    /// that the thesis benchmarked (§5.3.4).
    pub fn for_method(method: Method) -> DqlOptions {
        let base = DqlOptions::default();
        if method.cacla() {
            base
        } else {
            DqlOptions {
                lr_policy: 1e-4,
                soft_target_tau: 1e-3,
                ..base
            }
        }
    }
}

/// Parses "E,R,V", the contribution ratio exploitation : random : evolutionary exploration
/// ([`DqlOptions::ratio`]; Alg. 7's ρ0 and ρ1 follow from it): three finite numbers ≥ 0, not
/// all zero.
pub fn parse_strategy_ratio(text: &str) -> Result<[f64; 3], String> {
    match crate::env::comma_separated_f64(text).as_deref() {
        Ok(&[e, r, v])
            if [e, r, v].iter().all(|x| x.is_finite() && *x >= 0.0) && e + r + v > 0.0 =>
        {
            Ok([e, r, v])
        }
        _ => Err(format!(
            "expected three numbers \"E,R,V\" ≥ 0, not all zero (exploitation, random and \
             evolutionary exploration), got `{text}`"
        )),
    }
}

/// Exploration strategy of one episode.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Strategy {
    Exploitation,
    RandomExploration,
    EvoExploration,
}

impl Strategy {
    /// All three, in the order of [`DqlOptions::ratio`] and [`Learner::contributions`].
    pub const ALL: [Strategy; 3] = [
        Strategy::Exploitation,
        Strategy::RandomExploration,
        Strategy::EvoExploration,
    ];

    /// Short name for logs and tables.
    pub fn name(self) -> &'static str {
        match self {
            Strategy::Exploitation => "exploit",
            Strategy::RandomExploration => "random",
            Strategy::EvoExploration => "evo",
        }
    }
}

/// One row of the learning curve.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CurveRow {
    pub episode: u64,
    /// Simulated control steps so far (all strategies).
    pub steps: u64,
    /// Mean greedy return over the evaluation tasks.
    pub eval_return: f64,
    pub success_rate: f64,
}

/// What one iteration's exploration brought (Alg. 7 lines 2–11): how many episodes it
/// simulated, how many trajectories it put into the replay memory and their returns. An
/// evolutionary iteration simulates Ng × Ns episodes and keeps a Boltzmann subsample of them.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct IterationRow {
    pub episode: u64,
    /// Simulated control steps after the iteration (all strategies).
    pub steps: u64,
    pub strategy: Strategy,
    pub simulated: u32,
    pub kept: u32,
    /// Mean return of the kept trajectories.
    pub kept_return: f64,
    /// Mean return of every simulated episode.
    pub simulated_return: f64,
}

impl IterationRow {
    fn of(episode: u64, steps: u64, strategy: Strategy, simulated: &[f64], kept: &[f64]) -> Self {
        let mean = |r: &[f64]| r.iter().sum::<f64>() / r.len().max(1) as f64;
        IterationRow {
            episode,
            steps,
            strategy,
            simulated: simulated.len() as u32,
            kept: kept.len() as u32,
            kept_return: mean(kept),
            simulated_return: mean(simulated),
        }
    }
}

/// Greedy-policy evaluation summary.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct EvalSummary {
    pub mean_return: f64,
    /// Flight: fraction of targets approached within `success_radius`.
    pub success_rate: f64,
    pub mean_final_distance: f64,
    pub mean_min_distance: f64,
    pub falls: usize,
    pub episodes: usize,
}

impl EvalSummary {
    /// Summary of greedy episodes; success (flight only) = closest approach within
    /// `success_radius`.
    pub fn of(episodes: &[Episode], success_radius: f64, flight: bool) -> EvalSummary {
        let n = episodes.len().max(1) as f64;
        let mean = |f: &dyn Fn(&Episode) -> f64| episodes.iter().map(f).sum::<f64>() / n;
        EvalSummary {
            mean_return: mean(&|e| e.ret),
            success_rate: if flight {
                mean(&|e| f64::from(u8::from(e.min_distance <= success_radius)))
            } else {
                0.0
            },
            mean_final_distance: mean(&|e| e.final_distance),
            mean_min_distance: mean(&|e| e.min_distance),
            falls: episodes.iter().filter(|e| e.fell).count(),
            episodes: episodes.len(),
        }
    }
}

/// Serialisable ChaCha8 position.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RngState {
    pub seed: [u8; 32],
    pub stream: u64,
    pub word_pos: u128,
}

impl RngState {
    pub fn of(r: &ChaCha8Rng) -> RngState {
        RngState {
            seed: r.get_seed(),
            stream: r.get_stream(),
            word_pos: r.get_word_pos(),
        }
    }
    pub fn restore(&self) -> ChaCha8Rng {
        let mut r = ChaCha8Rng::from_seed(self.seed);
        r.set_stream(self.stream);
        r.set_word_pos(self.word_pos);
        r
    }
}

/// The whole learner state (what a checkpoint holds).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Learner {
    pub method: Method,
    pub opts: DqlOptions,
    pub seed: u64,
    pub policy: Mlp,
    pub q: Mlp,
    pub policy_target: Mlp,
    pub q_target: Mlp,
    pub adam_policy: Adam,
    pub adam_q: Adam,
    pub replay: ReplayMemory,
    pub rng: RngState,
    pub episode: u64,
    pub steps: u64,
    /// Trajectories contributed per strategy.
    pub contributions: [u64; 3],
    /// One row per iteration: what each strategy simulated and kept ([`IterationRow`]).
    pub iterations: Vec<IterationRow>,
    pub curve: Vec<CurveRow>,
    pub best_eval: f64,
    pub evals_since_best: u32,
    pub finished: bool,
    /// Fixed evaluation goals.
    pub eval_goals: Vec<[f64; 3]>,
    /// Running mean of the squared CACLA TD error (for [`DqlOptions::cacla_sigmas`]).
    pub td_sq: f64,
    /// Tuples of the episodes that reached their targets ([`DqlOptions::imitate_success`]).
    pub successes: ReplayMemory,
    /// π made left–right symmetric by reflection in every episode, and every tuple stored
    /// and fitted in the canonical frame of [`SymmetricPolicy::canonical`] (its states with
    /// the target on π's side), so that π learns one side's turns for both. A setting of the
    /// run, not state: not in checkpoints; set again after [`crate::checkpoint::load`].
    #[serde(skip)]
    pub symmetric: Option<SymmetricPolicy>,
    /// Model selection ([`crate::selection`]): its settings, every validation so far and the
    /// best π they found. Last in the layout but for the fields after it, so that a
    /// version-09 checkpoint reads as one without selection ([`crate::checkpoint::decode`]).
    pub selection: SelectionSettings,
    pub selections: Vec<SelectionRow>,
    pub selected: Option<SelectedPolicy>,
    /// π's weights averaged over the episodes, validated beside π by model selection. Last
    /// but for [`Learner::missed`], so that a version-10 checkpoint reads as one without it.
    pub average: PolicyAverage,
    /// Flight: missed targets posed again ([`MissedTargets`]). Last, so that a version-11
    /// checkpoint reads as a run without the curriculum.
    pub missed: MissedTargets,
}

/// What [`Learner::add_imitation_extras`] added: tuple counts and the tuples.
#[derive(Debug, Default)]
pub struct ImitationExtras {
    pub hindsight: usize,
    pub mirrored: usize,
    pub tuples: Vec<Transition>,
}

/// Network shapes for an environment: π(s) and Q(s, a) with the two-branch input (Fig. 5.12).
/// With obstacles, π reads the target and the obstacle coordinates through separate first
/// layers, so that the visuomotor stage can replace the obstacle branch by the image path
/// ([`OBSTACLE_BRANCH`]).
pub fn network_specs(env: &Env, hidden: usize) -> (MlpSpec, MlpSpec) {
    let d = env.dims();
    let obstacle_inputs = env
        .obstacles
        .as_ref()
        .map_or(0, |(r, _)| r.slots * crate::obstacles::ENCODED)
        .min(d.task);
    let mut pb = vec![(d.dynamic, hidden)];
    if d.task > obstacle_inputs {
        pb.push((d.task - obstacle_inputs, hidden / 4));
    }
    if obstacle_inputs > 0 {
        pb.push((obstacle_inputs, hidden / 4));
    }
    let pi = MlpSpec {
        branches: pb,
        hidden: vec![hidden],
        outputs: d.action,
    };
    let q = MlpSpec {
        branches: vec![(d.dynamic, hidden), (d.task + d.action, hidden / 2)],
        hidden: vec![hidden],
        outputs: 1,
    };
    (pi, q)
}

/// Index of π's obstacle-coordinate branch in flight with obstacles (after dynamic, target).
pub const OBSTACLE_BRANCH: usize = 2;

/// Control steps one exploration perturbation is held in `env` (see
/// [`DqlOptions::explore_hold`]).
pub fn hold_steps(opts: &DqlOptions, env: &Env) -> usize {
    if opts.explore_hold > 0 {
        opts.explore_hold
    } else {
        env.base.len().max(1)
    }
}

/// Control steps one evolutionary offset is held in `env` (see [`DqlOptions::evo_hold`]).
pub fn evo_hold_steps(opts: &DqlOptions, env: &Env) -> usize {
    if opts.evo_hold > 0 {
        opts.evo_hold
    } else {
        hold_steps(opts, env)
    }
}

/// Runs one closed-loop episode of `policy`: a_t = π(s_t) + offset_⌊t/hold⌋ + noise_⌊t/hold⌋
/// (offsets and noise held for `hold` control steps). A policy that does not fit the
/// environment gives a failed episode.
fn rollout(
    env: &mut Env,
    actor: Actor,
    ws: &mut Workspace,
    goal: Vector3<f64>,
    offsets: Option<&[f32]>,
    noise: Option<(&mut ChaCha8Rng, f32)>,
    hold: usize,
) -> Episode {
    let perturbation = Perturbation {
        offsets,
        noise,
        hold,
    };
    let act = |_: usize, _: &Env, s: &[f32]| actor.act(s, ws);
    episode::run(env, goal, act, perturbation).unwrap_or_else(|_| Episode::failed())
}

/// What acts in an episode: π, or π made left–right symmetric by reflection
/// ([`SymmetricPolicy`]).
#[derive(Debug, Clone, Copy)]
pub struct Actor<'a> {
    pub policy: &'a Mlp,
    pub symmetric: Option<&'a SymmetricPolicy>,
}

impl<'a> Actor<'a> {
    /// π's own actions.
    pub fn plain(policy: &'a Mlp) -> Actor<'a> {
        Actor {
            policy,
            symmetric: None,
        }
    }

    /// The action of one observation.
    pub fn act(&self, s: &[f32], ws: &mut Workspace) -> Result<Vec<f32>, MlpError> {
        match self.symmetric {
            Some(sym) => sym.action(self.policy, s, ws),
            None => policy_actions(self.policy, s, 1, ws),
        }
    }
}

/// Sets the weights and biases of the last stage to zero (the network then outputs 0).
fn zero_output_layer(net: &mut Mlp) {
    let Some(stage) = net.stages.last() else {
        return;
    };
    let ranges: Vec<(usize, usize)> = stage
        .blocks
        .iter()
        .flat_map(|b| [(b.w_off, b.in_len * b.out_len), (b.b_off, b.out_len)])
        .collect();
    for (off, len) in ranges {
        if let Some(p) = net.params.get_mut(off..off + len) {
            p.fill(0.0);
        }
    }
}

impl Learner {
    /// A fresh learner with Xavier-initialised networks (flight: zero policy output layer).
    pub fn new(
        env: &Env,
        method: Method,
        opts: DqlOptions,
        seed: u64,
    ) -> Result<Learner, MlpError> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let (ps, qs) = network_specs(env, opts.hidden);
        let mut policy = Mlp::new(&ps, &mut rng)?;
        if method.bounded_policy()
            && let Some(out) = policy.stages.last_mut()
        {
            out.tanh = true;
        }
        if env.kind == TaskKind::Flight {
            // Flight actions are offsets from the keyframes: a zero output layer makes the
            // untrained policy the user's animation everywhere (which flies), instead of random
            // offsets that tip the creature over in states the initial trajectory never saw.
            zero_output_layer(&mut policy);
        }
        let q = Mlp::new(&qs, &mut rng)?;
        let d = env.dims();
        let mut grng = ChaCha8Rng::seed_from_u64(seed ^ 0xe7a1);
        let eval_goals = (0..opts.eval_goals)
            .map(|_| {
                let g = env.sample_goal(&mut grng);
                [g.x, g.y, g.z]
            })
            .collect();
        Ok(Learner {
            method,
            seed,
            adam_policy: Adam::new(policy.n_params(), opts.lr_policy),
            adam_q: Adam::new(q.n_params(), opts.lr_q),
            policy_target: policy.clone(),
            q_target: q.clone(),
            policy,
            q,
            replay: ReplayMemory::new(d.dynamic + d.task, d.action, opts.replay_capacity),
            successes: ReplayMemory::new(d.dynamic + d.task, d.action, opts.replay_capacity),
            rng: RngState::of(&rng),
            episode: 0,
            steps: 0,
            contributions: [0; 3],
            iterations: Vec::new(),
            curve: Vec::new(),
            best_eval: f64::NEG_INFINITY,
            evals_since_best: 0,
            finished: false,
            eval_goals,
            td_sq: 0.0,
            opts,
            symmetric: None,
            selection: SelectionSettings::default(),
            selections: Vec::new(),
            selected: None,
            average: PolicyAverage::default(),
            missed: MissedTargets::default(),
        })
    }

    /// Puts tuples (rewards as the environment gives them; stored × [`DqlOptions::reward_scale`])
    /// into the replay memory, and into the memory of successes too when they come from an
    /// episode that reached its target.
    pub fn add_experience(&mut self, tuples: &[Transition], reached: bool) {
        for t in tuples {
            let t = self.stored(t);
            self.replay.push(&t);
            if reached {
                self.successes.push(&t);
            }
        }
    }

    /// Puts tuples (stored as [`Learner::add_experience`] stores them) into the memory of
    /// successes only: hindsight successes ([`crate::hindsight`]), whose relabelled targets
    /// were never the episode's own, and mirror images ([`crate::mirror`]), never flown.
    pub fn add_successes(&mut self, tuples: &[Transition]) {
        for t in tuples {
            let t = self.stored(t);
            self.successes.push(&t);
        }
    }

    /// `t` as the memories store it: reward × [`DqlOptions::reward_scale`], and in the
    /// canonical frame of [`Learner::symmetric`].
    fn stored(&self, t: &Transition) -> Transition {
        let t = match &self.symmetric {
            Some(sym) => sym.canonical(t),
            None => t.clone(),
        };
        Transition {
            r: t.r * self.opts.reward_scale,
            ..t
        }
    }

    /// The mirror of `env` when [`DqlOptions::mirror`] asks for one (and it has one).
    pub fn mirror(&self, env: &Env) -> Option<Mirror> {
        self.opts.mirror.then(|| Mirror::of(env).ok()).flatten()
    }

    /// With [`DqlOptions::imitate_success`]: the hindsight successes of `flight`
    /// ([`DqlOptions::hindsight`]) and, with `mirror`, the mirror images of those and of the
    /// flight itself when it reached its target, put into the memory of successes.
    pub fn add_imitation_extras(
        &mut self,
        env: &Env,
        flight: &hindsight::Flight,
        mirror: Option<&Mirror>,
    ) -> ImitationExtras {
        let mut extras = ImitationExtras::default();
        if !self.opts.imitate_success {
            return extras;
        }
        for r in hindsight::relabel(env, flight, self.opts.hindsight) {
            extras.hindsight += r.tuples.len();
            extras.tuples.extend(r.tuples);
        }
        if let Some(m) = mirror {
            let reached = episode::ended_on_target(flight.fell, flight.transitions);
            let own = if reached { flight.transitions } else { &[] };
            let images: Vec<Transition> = own
                .iter()
                .chain(&extras.tuples)
                .map(|t| m.transition(t))
                .collect();
            extras.mirrored = images.len();
            extras.tuples.extend(images);
        }
        self.add_successes(&extras.tuples);
        extras
    }

    /// Regresses π onto the tuples' actions (MSE, Adam): `epochs` passes in minibatches of
    /// [`DqlOptions::batch`], shuffled by a generator of their own (the learner's stays put);
    /// a set no larger than a batch is one full batch per epoch.
    pub fn fit_policy(&mut self, tuples: &[Transition], epochs: usize) -> Result<(), MlpError> {
        if tuples.is_empty() {
            return Ok(());
        }
        let tuples: std::borrow::Cow<[Transition]> = match &self.symmetric {
            Some(sym) => tuples.iter().map(|t| sym.canonical(t)).collect(),
            None => tuples.into(),
        };
        let bounded = is_bounded(&self.policy);
        let batch = self.opts.batch.max(1);
        let mut order: Vec<usize> = (0..tuples.len()).collect();
        let mut rng = ChaCha8Rng::seed_from_u64(self.seed ^ 0xf17_9011c7);
        let (mut ws, mut d, mut g) = (Workspace::default(), Vec::new(), Vec::new());
        let (mut x, mut y) = (Vec::new(), Vec::new());
        for _ in 0..epochs {
            if tuples.len() > batch {
                order.shuffle(&mut rng);
            }
            for chunk in order.chunks(batch) {
                x.clear();
                y.clear();
                for t in chunk.iter().filter_map(|&i| tuples.get(i)) {
                    x.extend_from_slice(&t.s);
                    y.extend(output_targets(&t.a, bounded));
                }
                self.policy.forward(&x, chunk.len(), &mut ws)?;
                Mlp::mse_grad(&ws, &y, &mut d)?;
                self.policy.backward(&mut ws, &d, &mut g, None)?;
                self.adam_policy.step(&mut self.policy.params, &g)?;
            }
        }
        self.policy_target = self.policy.clone();
        self.average.reset();
        Ok(())
    }

    /// [`Learner::fit_policy`] from `initial` weights and a fresh Adam state: a new fit to an
    /// aggregated data set (DAgger's per-round policy, [`crate::correction`]).
    pub fn fit_policy_afresh(
        &mut self,
        initial: &Mlp,
        tuples: &[Transition],
        epochs: usize,
    ) -> Result<(), MlpError> {
        self.policy = initial.clone();
        self.adam_policy = Adam::new(initial.n_params(), self.opts.lr_policy);
        self.fit_policy(tuples, epochs)
    }

    /// Whether the budget or the no-improvement rule has ended training.
    pub fn done(&self) -> bool {
        self.finished
            || self.opts.max_episodes.is_some_and(|m| self.episode >= m)
            || self.opts.max_steps.is_some_and(|m| self.steps >= m)
    }

    fn strategy(&self, rng: &mut ChaCha8Rng) -> Strategy {
        let [w0, w1, w2] = self.opts.ratio;
        // Probabilities so that trajectory contributions follow the ratio: an evolutionary
        // episode contributes `evo_keep` trajectories.
        let pe = if self.method.evolutionary() {
            w2 / self.opts.evo_keep.max(1) as f64
        } else {
            0.0
        };
        let total = w0 + w1 + pe;
        let u = rng.random::<f64>() * total;
        if u < pe {
            Strategy::EvoExploration
        } else if u < pe + w1 {
            Strategy::RandomExploration
        } else {
            Strategy::Exploitation
        }
    }

    /// One iteration of Alg. 7: an episode with a random task, then minibatch updates.
    pub fn iterate(&mut self, env: &Env) -> Result<Strategy, MlpError> {
        let mut rng = self.rng.restore();
        let goal = self.missed.goal(&mut rng, |r| env.sample_goal(r));
        let strategy = self.strategy(&mut rng);
        let mut e = env.clone();
        let mut ws = Workspace::default();
        let steps_before = self.steps;
        let mut simulated = Vec::new();
        let episodes = match strategy {
            Strategy::Exploitation => {
                vec![rollout(&mut e, self.actor(), &mut ws, goal, None, None, 1)]
            }
            Strategy::RandomExploration => {
                let sigma = self.opts.explore_sigma;
                vec![rollout(
                    &mut e,
                    self.actor(),
                    &mut ws,
                    goal,
                    None,
                    Some((&mut rng, sigma)),
                    hold_steps(&self.opts, env),
                )]
            }
            Strategy::EvoExploration => self.evo_exploration(env, goal, &mut rng, &mut simulated),
        };
        // The enum's order is that of `contributions` (and of `Strategy::ALL`).
        self.contributions[strategy as usize] += episodes.len() as u64;
        if strategy != Strategy::EvoExploration {
            self.steps += episodes
                .iter()
                .map(|e| e.transitions.len() as u64)
                .sum::<u64>();
        }
        let kept: Vec<f64> = episodes.iter().map(|e| e.ret).collect();
        if simulated.is_empty() {
            simulated.clone_from(&kept);
        }
        self.iterations.push(IterationRow::of(
            self.episode + 1,
            self.steps,
            strategy,
            &simulated,
            &kept,
        ));
        self.missed
            .record(&goal, episodes.iter().any(Episode::reached));
        let mirror = self.mirror(env);
        for ep in &episodes {
            self.add_experience(&ep.transitions, ep.reached());
            self.add_imitation_extras(env, &ep.flight(), mirror.as_ref());
        }
        for _ in 0..self.update_count(self.steps - steps_before, env.horizon) {
            if self.update(&mut rng)? {
                self.soft_target_update();
            }
        }
        self.average.absorb(&self.policy.params);
        self.episode += 1;
        if self.opts.soft_target_tau <= 0.0
            && self.episode.is_multiple_of(self.opts.target_every.max(1))
        {
            self.policy_target
                .params
                .copy_from_slice(&self.policy.params);
            self.q_target.params.copy_from_slice(&self.q.params);
        }
        self.rng = RngState::of(&rng);
        if self.opts.eval_every > 0 && self.episode.is_multiple_of(self.opts.eval_every) {
            let s = self.evaluate(env, 2.0);
            self.curve.push(CurveRow {
                episode: self.episode,
                steps: self.steps,
                eval_return: s.mean_return,
                success_rate: s.success_rate,
            });
            if s.mean_return > self.best_eval {
                self.best_eval = s.mean_return;
                self.evals_since_best = 0;
            } else {
                self.evals_since_best += 1;
                if self.selection.every == 0
                    && self.opts.patience > 0
                    && self.evals_since_best >= self.opts.patience
                {
                    self.finished = true;
                }
            }
        }
        if self.selection_due() {
            self.select(env);
            if self.opts.patience > 0 && self.validations_since_kept() >= self.opts.patience {
                self.finished = true;
            }
        }
        Ok(strategy)
    }

    /// Minibatch updates after an iteration that simulated `steps` control steps
    /// ([`DqlOptions::updates_follow_steps`]).
    fn update_count(&self, steps: u64, horizon: usize) -> usize {
        let per_episode = self.opts.updates_per_episode;
        if !self.opts.updates_follow_steps {
            return per_episode;
        }
        let episodes = steps as f64 / horizon.max(1) as f64;
        (per_episode as f64 * episodes).round() as usize
    }

    /// Alg. 6 lines 17–29: CMA-ES over held offsets around π ([`evo_hold_steps`]), all
    /// intermediate trajectories kept, then `evo_keep` of them drawn by a Boltzmann
    /// distribution. The returns of every simulated episode go to `returns`.
    fn evo_exploration(
        &mut self,
        env: &Env,
        goal: Vector3<f64>,
        rng: &mut ChaCha8Rng,
        returns: &mut Vec<f64>,
    ) -> Vec<Episode> {
        let na = env.dims().action;
        let hold = evo_hold_steps(&self.opts, env);
        let dim = env.horizon.div_ceil(hold) * na;
        let copts = CmaOptions {
            popsize: Some(self.opts.evo_popsize.max(2)),
            seed: rng.random(),
            parallel: false,
            stop: StopOptions {
                max_iter: Some(self.opts.evo_generations as u64),
                tolfun: None,
                tolx: None,
                stagnation: false,
                ..StopOptions::default()
            },
            ..CmaOptions::default()
        };
        let Ok(mut es) = Cma::new(&vec![0.0; dim], self.opts.evo_sigma, &copts) else {
            return Vec::new();
        };
        let mut all: Vec<Episode> = Vec::new();
        let actor = self.actor();
        for _ in 0..self.opts.evo_generations {
            let pop: Vec<Vec<f32>> = es
                .ask()
                .iter()
                .map(|x| x.iter().map(|v| *v as f32).collect())
                .collect();
            let eps: Vec<Episode> = pop
                .par_iter()
                .map_init(
                    || (env.clone(), Workspace::default()),
                    |(e, ws), off| rollout(e, actor, ws, goal, Some(off), None, hold),
                )
                .collect();
            let fit: Vec<f64> = eps.iter().map(|e| -e.ret).collect();
            if es.tell(&fit).is_err() {
                break;
            }
            all.extend(eps);
        }
        self.steps += all.iter().map(|e| e.transitions.len() as u64).sum::<u64>();
        returns.extend(all.iter().map(|e| e.ret));
        boltzmann_subsample(all, self.opts.evo_keep, rng)
    }

    /// θ′ ← τθ + (1 − τ)θ′ for both target networks ([`DqlOptions::soft_target_tau`] > 0).
    fn soft_target_update(&mut self) {
        let tau = self.opts.soft_target_tau;
        if tau <= 0.0 {
            return;
        }
        for (target, net) in [
            (&mut self.policy_target, &self.policy),
            (&mut self.q_target, &self.q),
        ] {
            for (t, p) in target.params.iter_mut().zip(&net.params) {
                *t += tau * (p - *t);
            }
        }
    }

    /// One minibatch update of Q and π (Alg. 7 lines 12–25); false when the replay memory
    /// holds less than a batch and nothing was updated.
    fn update(&mut self, rng: &mut ChaCha8Rng) -> Result<bool, MlpError> {
        if self.replay.len() < self.opts.batch {
            return Ok(false);
        }
        let mut b = Batch::default();
        self.replay.sample(self.opts.batch, rng, &mut b);
        let n = b.len;
        let (ns, na) = (self.replay.state_dim, self.replay.action_dim);
        let mut ws = Workspace::default();
        // y = r + γ Q′(s′, π′(s′))
        let a2 = policy_actions(&self.policy_target, &b.s2, n, &mut ws)?;
        let q2 = self
            .q_target
            .forward(&concat(&b.s2, ns, &a2, na, n), n, &mut ws)?
            .to_vec();
        let y: Vec<f32> = (0..n)
            .map(|i| {
                b.r[i]
                    + if b.done[i] {
                        0.0
                    } else {
                        self.opts.gamma * q2[i]
                    }
            })
            .collect();
        // Q on every tuple.
        let (mut d, mut g) = (Vec::new(), Vec::new());
        self.q.forward(&concat(&b.s, ns, &b.a, na, n), n, &mut ws)?;
        Mlp::mse_grad(&ws, &y, &mut d)?;
        self.q.backward(&mut ws, &d, &mut g, None)?;
        self.adam_q.step(&mut self.q.params, &g)?;
        if self.episode < self.opts.critic_warmup {
            return Ok(true);
        }
        if self.opts.imitate_success {
            if !self.imitation_gradient(rng, &mut ws, &mut d, &mut g)? {
                return Ok(true);
            }
        } else if self.method.cacla() {
            let keep = self.cacla_kept(&b, y, &mut ws)?;
            if keep.is_empty() {
                return Ok(true);
            }
            let xs: Vec<f32> = keep
                .iter()
                .flat_map(|&i| b.s[i * ns..(i + 1) * ns].iter().copied())
                .collect();
            let ys: Vec<f32> = keep
                .iter()
                .flat_map(|&i| b.a[i * na..(i + 1) * na].iter().copied())
                .collect();
            self.policy.forward(&xs, keep.len(), &mut ws)?;
            Mlp::mse_grad(&ws, &ys, &mut d)?;
            self.policy.backward(&mut ws, &d, &mut g, None)?;
        } else {
            // DDPG: ascend ∂Q(s, π(s))/∂a through π (and its squash).
            ddpg_actor_gradient(&self.policy, &self.q, &b.s, n, &mut g)?;
        }
        self.adam_policy.step(&mut self.policy.params, &g)?;
        Ok(true)
    }

    /// The π gradient (into `g`) of imitating one minibatch drawn from the memory of successes
    /// ([`DqlOptions::imitate_success`]); false, and nothing computed, while it holds less than
    /// a batch.
    fn imitation_gradient(
        &self,
        rng: &mut ChaCha8Rng,
        ws: &mut Workspace,
        d: &mut Vec<f32>,
        g: &mut Vec<f32>,
    ) -> Result<bool, MlpError> {
        if self.successes.len() < self.opts.batch {
            return Ok(false);
        }
        let mut sb = Batch::default();
        self.successes.sample(self.opts.batch, rng, &mut sb);
        let y = output_targets(&sb.a, is_bounded(&self.policy));
        self.policy.forward(&sb.s, sb.len, ws)?;
        Mlp::mse_grad(ws, &y, d)?;
        self.policy.backward(ws, d, g, None)?;
        Ok(true)
    }

    /// π imitates the memory of successes for `epochs` passes (minibatches drawn as the
    /// updates of [`DqlOptions::imitate_success`] draw them, memory length / batch of them per
    /// pass), continuing from its weights and Adam state; the minibatches taken.
    pub fn imitate_successes(
        &mut self,
        epochs: usize,
        rng: &mut ChaCha8Rng,
    ) -> Result<usize, MlpError> {
        let batches = epochs * self.successes.len() / self.opts.batch.max(1);
        let (mut ws, mut d, mut g) = (Workspace::default(), Vec::new(), Vec::new());
        let mut taken = 0;
        for _ in 0..batches {
            if !self.imitation_gradient(rng, &mut ws, &mut d, &mut g)? {
                break;
            }
            self.adam_policy.step(&mut self.policy.params, &g)?;
            taken += 1;
        }
        self.policy_target = self.policy.clone();
        self.average.reset();
        Ok(taken)
    }

    /// Alg. 7 line 19: the batch tuples whose action π learns, those where y − Q(s, π(s))
    /// (or, with [`CaclaAdvantage::Critic`], Q(s, a) − Q(s, π(s))) exceeds the threshold of
    /// [`DqlOptions::cacla_sigmas`]; tracks the running scale of that difference.
    fn cacla_kept(
        &mut self,
        b: &Batch,
        y: Vec<f32>,
        ws: &mut Workspace,
    ) -> Result<Vec<usize>, MlpError> {
        let (n, ns, na) = (b.len, self.replay.state_dim, self.replay.action_dim);
        let a_pi = policy_actions(&self.policy, &b.s, n, ws)?;
        let qpi = self
            .q
            .forward(&concat(&b.s, ns, &a_pi, na, n), n, ws)?
            .to_vec();
        let against = match self.opts.cacla_advantage {
            CaclaAdvantage::TdTarget => y,
            CaclaAdvantage::Critic => self
                .q
                .forward(&concat(&b.s, ns, &b.a, na, n), n, ws)?
                .to_vec(),
        };
        let delta: Vec<f32> = against.iter().zip(&qpi).map(|(v, q)| v - q).collect();
        let batch_sq = delta.iter().map(|d| f64::from(*d).powi(2)).sum::<f64>() / n.max(1) as f64;
        self.td_sq = if self.td_sq > 0.0 {
            0.99 * self.td_sq + 0.01 * batch_sq
        } else {
            batch_sq
        };
        let threshold = self.opts.cacla_sigmas * self.td_sq.sqrt() as f32;
        Ok((0..n).filter(|&i| delta[i] > threshold).collect())
    }

    /// Greedy rollouts on the fixed evaluation goals.
    pub fn evaluate(&self, env: &Env, success_radius: f64) -> EvalSummary {
        let goals: Vec<Vector3<f64>> = self
            .eval_goals
            .iter()
            .map(|g| Vector3::new(g[0], g[1], g[2]))
            .collect();
        let episodes = evaluation_episodes(self.actor(), env, &goals);
        EvalSummary::of(&episodes, success_radius, env.kind == TaskKind::Flight)
    }

    /// π as it acts in this run: made symmetric by reflection with [`Learner::symmetric`].
    pub fn actor(&self) -> Actor<'_> {
        Actor {
            policy: &self.policy,
            symmetric: self.symmetric.as_ref(),
        }
    }
}

/// Runs the greedy policy on each goal (in parallel).
pub fn evaluate_policy(
    policy: &Mlp,
    env: &Env,
    goals: &[Vector3<f64>],
    success_radius: f64,
) -> EvalSummary {
    let episodes = evaluation_episodes(Actor::plain(policy), env, goals);
    EvalSummary::of(&episodes, success_radius, env.kind == TaskKind::Flight)
}

/// The greedy episodes of `actor` to each of `goals`, in order (what [`evaluate_policy`]
/// summarizes).
pub fn evaluation_episodes(actor: Actor, env: &Env, goals: &[Vector3<f64>]) -> Vec<Episode> {
    goals
        .par_iter()
        .map_init(
            || (env.clone(), Workspace::default()),
            |(e, ws), g| rollout(e, actor, ws, *g, None, None, 1),
        )
        .collect()
}

fn concat(s: &[f32], ns: usize, a: &[f32], na: usize, n: usize) -> Vec<f32> {
    let mut out = Vec::with_capacity(n * (ns + na));
    for i in 0..n {
        out.extend_from_slice(&s[i * ns..(i + 1) * ns]);
        out.extend_from_slice(&a[i * na..(i + 1) * na]);
    }
    out
}

/// Draws `keep` trajectories without replacement with probability ∝ exp((R − R_max)/T),
/// T the standard deviation of the returns.
pub fn boltzmann_subsample<R: Rng>(
    mut all: Vec<Episode>,
    keep: usize,
    rng: &mut R,
) -> Vec<Episode> {
    if all.len() <= keep {
        return all;
    }
    let n = all.len() as f64;
    let mean = all.iter().map(|e| e.ret).sum::<f64>() / n;
    let sd = (all.iter().map(|e| (e.ret - mean).powi(2)).sum::<f64>() / n)
        .sqrt()
        .max(1e-9);
    let mut out = Vec::with_capacity(keep);
    while out.len() < keep && !all.is_empty() {
        let rmax = all.iter().map(|e| e.ret).fold(f64::NEG_INFINITY, f64::max);
        let w: Vec<f64> = all.iter().map(|e| ((e.ret - rmax) / sd).exp()).collect();
        let total: f64 = w.iter().sum();
        let mut u = rng.random::<f64>() * total;
        let mut pick = w.len() - 1;
        for (i, wi) in w.iter().enumerate() {
            if u < *wi {
                pick = i;
                break;
            }
            u -= wi;
        }
        out.push(all.swap_remove(pick));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::env::TaskKind;

    #[test]
    fn boltzmann_prefers_high_returns() {
        let mut rng = ChaCha8Rng::seed_from_u64(2);
        let mut high = 0;
        for _ in 0..200 {
            let eps: Vec<Episode> = (0..10)
                .map(|i| Episode {
                    ret: i as f64,
                    fell: false,
                    ..Episode::failed()
                })
                .collect();
            let kept = boltzmann_subsample(eps, 2, &mut rng);
            assert_eq!(kept.len(), 2);
            high += kept.iter().filter(|e| e.ret >= 7.0).count();
        }
        // Uniform sampling would keep a top-3 trajectory 30% of the time.
        assert!(high as f64 / 400.0 > 0.5, "{high}");
    }

    #[test]
    fn an_untrained_flight_policy_plays_the_keyframes() {
        let mut env = crate::env::tests::spore_flight(3);
        let l = Learner::new(&env, Method::EvoCacla, DqlOptions::default(), 3).unwrap();
        let goal = env.sample_goal(&mut ChaCha8Rng::seed_from_u64(1));
        env.reset(goal).unwrap();
        let mut s = Vec::new();
        env.observe(&mut s);
        let a = policy_actions(&l.policy, &s, 1, &mut Workspace::default()).unwrap();
        assert_eq!(a.len(), 18);
        assert!(a.iter().all(|x| *x == 0.0), "{a:?}");
        // So the servo targets are exactly the keyframe of the step.
        assert_eq!(env.target_pose(&a), env.base_action());
        // The benchmarks keep Xavier-initialised outputs.
        let sw = swimmer();
        let lb = Learner::new(&sw, Method::EvoCacla, DqlOptions::default(), 3).unwrap();
        let mut e = sw.clone();
        e.reset(Vector3::zeros()).unwrap();
        e.observe(&mut s);
        let b = policy_actions(&lb.policy, &s, 1, &mut Workspace::default()).unwrap();
        assert!(b.iter().any(|x| *x != 0.0));
    }

    /// With `updates_follow_steps` an evolutionary iteration (4 generations × 8 rollouts of
    /// the horizon) makes 32 episodes' worth of updates; an exploitation episode makes one
    /// episode's worth either way, and without the option every iteration makes the fixed count.
    /// DDPG's defaults are Duan et al.'s (actor rate 1e-4, τ = 0.001); CACLA's are Table 5.1's
    /// with the periodic copy. A soft update moves each target weight the fraction τ of the way.
    #[test]
    fn ddpg_targets_follow_softly_and_cacla_targets_by_copy() {
        let cacla = DqlOptions::for_method(Method::Cacla);
        assert_eq!(cacla, DqlOptions::for_method(Method::EvoCacla));
        assert_eq!((cacla.lr_policy, cacla.soft_target_tau), (1e-3, 0.0));
        for m in [Method::Ddpg, Method::EvoDdpg] {
            let o = DqlOptions::for_method(m);
            assert_eq!((o.lr_policy, o.soft_target_tau, o.lr_q), (1e-4, 1e-3, 1e-3));
        }
        let env = swimmer();
        let opts = DqlOptions {
            soft_target_tau: 0.25,
            ..DqlOptions::default()
        };
        let mut l = Learner::new(&env, Method::Ddpg, opts, 3).unwrap();
        l.policy_target.params.fill(0.0);
        l.policy.params.fill(1.0);
        l.q_target.params.fill(2.0);
        l.q.params.fill(-2.0);
        let all_at = |net: &Mlp, v: f32| net.params.iter().all(|p| (p - v).abs() < 1e-7);
        l.soft_target_update();
        assert!(all_at(&l.policy_target, 0.25) && all_at(&l.q_target, 1.0));
        l.opts.soft_target_tau = 0.0;
        l.soft_target_update();
        assert!(all_at(&l.policy_target, 0.25) && all_at(&l.q_target, 1.0));
    }

    #[test]
    fn updates_can_follow_the_simulated_steps() {
        let mut env = swimmer();
        env.horizon = 10;
        let updates = |ratio: [f64; 3], follow: bool| {
            let opts = DqlOptions {
                ratio,
                updates_follow_steps: follow,
                updates_per_episode: 4,
                batch: 8,
                eval_every: 0,
                ..DqlOptions::default()
            };
            let mut l = Learner::new(&env, Method::EvoCacla, opts, 4).unwrap();
            let strategy = l.iterate(&env).unwrap();
            (strategy, l.steps, l.adam_q.t)
        };
        let evo = [0.0, 0.0, 1.0];
        assert_eq!(updates(evo, false), (Strategy::EvoExploration, 320, 4));
        assert_eq!(updates(evo, true), (Strategy::EvoExploration, 320, 4 * 32));
        let exploit = [1.0, 0.0, 0.0];
        assert_eq!(updates(exploit, false), (Strategy::Exploitation, 10, 4));
        assert_eq!(updates(exploit, true), (Strategy::Exploitation, 10, 4));
    }

    #[test]
    fn strategy_ratios_parse_and_reject_bad_text() {
        assert_eq!(parse_strategy_ratio("3,1,1"), Ok([3.0, 1.0, 1.0]));
        assert_eq!(parse_strategy_ratio(" 0, 1 ,0.5"), Ok([0.0, 1.0, 0.5]));
        for bad in ["", "3,1", "3,1,1,1", "0,0,0", "-1,1,1", "a,1,1", "inf,1,1"] {
            let err = parse_strategy_ratio(bad).unwrap_err();
            assert!(err.contains(&format!("`{bad}`")), "{bad}: {err}");
        }
    }

    /// Alg. 7's draw of a strategy per episode follows `ratio`, counting an evolutionary
    /// episode as `evo_keep` trajectories.
    #[test]
    fn the_strategy_follows_the_ratio() {
        let env = swimmer();
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        for (ratio, expect) in [
            ([0.0, 1.0, 0.0], Strategy::RandomExploration),
            ([1.0, 0.0, 0.0], Strategy::Exploitation),
        ] {
            let opts = DqlOptions {
                ratio,
                ..DqlOptions::default()
            };
            let l = Learner::new(&env, Method::Cacla, opts, 1).unwrap();
            assert!(
                (0..200).all(|_| l.strategy(&mut rng) == expect),
                "{ratio:?}"
            );
        }
        // Evolutionary episodes each contribute evo_keep trajectories: 1:1:1 with keep 8 puts
        // one evolutionary episode against eight of each other kind.
        let opts = DqlOptions {
            ratio: [1.0, 1.0, 1.0],
            ..DqlOptions::default()
        };
        let l = Learner::new(&env, Method::EvoDdpg, opts, 1).unwrap();
        let n = 17_000;
        let evo = (0..n)
            .filter(|_| l.strategy(&mut rng) == Strategy::EvoExploration)
            .count();
        let expected = n as f64 / 17.0;
        assert!(
            (evo as f64 - expected).abs() < 4.0 * expected.sqrt(),
            "{evo}"
        );
    }

    /// Evolutionary offsets are held `evo_hold` control steps: around a policy that outputs 0,
    /// every action is one value per block of steps and changes from block to block.
    #[test]
    fn evolutionary_offsets_are_held_for_evo_hold_steps() {
        let mut env = swimmer();
        env.horizon = 12;
        let opts = DqlOptions {
            evo_hold: 4,
            eval_every: 0,
            ..DqlOptions::default()
        };
        let mut l = Learner::new(&env, Method::EvoDdpg, opts, 3).unwrap();
        zero_output_layer(&mut l.policy);
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let goal = env.sample_goal(&mut rng);
        let mut returns = Vec::new();
        let episodes = l.evo_exploration(&env, goal, &mut rng, &mut returns);
        assert_eq!(episodes.len(), l.opts.evo_keep);
        assert_eq!(l.steps, 12 * 32);
        // Every simulated episode's return is reported; the kept ones are among them.
        assert_eq!(returns.len(), 32);
        assert!(episodes.iter().all(|e| returns.contains(&e.ret)));
        let moved = |a: &[f32], b: &[f32]| a.iter().zip(b).any(|(x, y)| (x - y).abs() > 1e-3);
        for ep in &episodes {
            let a: Vec<&[f32]> = ep.transitions.iter().map(|t| t.a.as_slice()).collect();
            assert_eq!(a.len(), 12);
            for (t, at) in a.iter().enumerate() {
                assert_eq!(*at, a[t - t % 4], "step {t}");
            }
            assert!(moved(a[0], a[4]) && moved(a[4], a[8]));
        }
    }

    /// One iteration row per episode of Alg. 7: an exploitation row holds the return of π's own
    /// rollout on the iteration's goal; evolutionary rows simulate Ng × Ns episodes and keep
    /// `evo_keep`; the kept counts add up to the contributions.
    #[test]
    fn iteration_rows_record_what_each_strategy_simulated_and_kept() {
        let mut env = swimmer();
        env.horizon = 10;
        let exploit = DqlOptions {
            ratio: [1.0, 0.0, 0.0],
            eval_every: 0,
            ..DqlOptions::default()
        };
        let mut l = Learner::new(&env, Method::Cacla, exploit, 4).unwrap();
        let before = l.clone();
        l.iterate(&env).unwrap();
        let mut rng = before.rng.restore();
        let goal = env.sample_goal(&mut rng);
        let own = greedy_flight(&before, &env, goal);
        let row = l.iterations[0];
        assert_eq!(row.strategy, Strategy::Exploitation);
        assert_eq!(
            (row.episode, row.steps, row.simulated, row.kept),
            (1, 10, 1, 1)
        );
        assert_eq!(row.kept_return, own.ret);
        assert_eq!(row.simulated_return, own.ret);

        let mixed = DqlOptions {
            ratio: [1.0, 1.0, 8.0],
            eval_every: 0,
            ..DqlOptions::default()
        };
        let mut l = Learner::new(&env, Method::EvoDdpg, mixed, 4).unwrap();
        let mut seen = [false; 3];
        for _ in 0..12 {
            let steps = l.steps;
            let s = l.iterate(&env).unwrap();
            let row = *l.iterations.last().unwrap();
            assert_eq!((row.strategy, row.steps), (s, l.steps));
            assert_eq!(u64::from(row.simulated) * 10, l.steps - steps);
            let (simulated, kept) = match s {
                Strategy::EvoExploration => (32, 8),
                _ => (1, 1),
            };
            assert_eq!((row.simulated, row.kept), (simulated, kept), "{s:?}");
            if s != Strategy::EvoExploration {
                assert_eq!(row.kept_return, row.simulated_return);
            }
            seen[s as usize] = true;
        }
        assert_eq!(seen, [true; 3]);
        assert_eq!(l.iterations.len(), 12);
        for (k, strategy) in Strategy::ALL.into_iter().enumerate() {
            let kept: u64 = l
                .iterations
                .iter()
                .filter(|r| r.strategy == strategy)
                .map(|r| u64::from(r.kept))
                .sum();
            assert_eq!(kept, l.contributions[k], "{strategy:?}");
        }
    }

    /// The learner's actor flown to `goal` without exploration, as an exploitation episode.
    fn greedy_flight(l: &Learner, env: &Env, goal: Vector3<f64>) -> Episode {
        let mut ws = Workspace::default();
        rollout(&mut env.clone(), l.actor(), &mut ws, goal, None, None, 1)
    }

    /// The curriculum: at probability 1 an episode flies to a kept missed target (its return
    /// is that of π's flight there) and, missed again, the target is kept again; reached, it
    /// goes. Switched off, the run is the run without one.
    #[test]
    fn missed_targets_are_posed_again_until_reached() {
        let env = crate::env::tests::spore_flight(3);
        let exploit = DqlOptions {
            ratio: [1.0, 0.0, 0.0],
            eval_every: 0,
            ..DqlOptions::default()
        };
        let mut l = Learner::new(&env, Method::EvoCacla, exploit.clone(), 4).unwrap();
        // 15–25 m away, out of reach in 0.6 s.
        let missed = env.sample_goal(&mut ChaCha8Rng::seed_from_u64(9));
        l.missed = MissedTargets::new(1.0, 8).unwrap();
        l.missed.record(&missed, false);
        let before = l.clone();
        l.iterate(&env).unwrap();
        let own = greedy_flight(&before, &env, missed);
        assert!(!own.reached());
        assert_eq!(l.iterations[0].kept_return, own.ret);
        assert_eq!(l.missed.targets().collect::<Vec<_>>(), vec![missed]);
        // Within reach (a 1 km radius), the target is reached and leaves the queue.
        let mut near = env.clone();
        near.reach_radius = 1000.0;
        let mut r = before.clone();
        r.iterate(&near).unwrap();
        assert!(r.missed.is_empty());
        // At probability 0 the draws are those of a run without the curriculum.
        let mut off = Learner::new(&env, Method::EvoCacla, exploit.clone(), 4).unwrap();
        off.missed = MissedTargets::new(0.0, 8).unwrap();
        let mut plain = Learner::new(&env, Method::EvoCacla, exploit, 4).unwrap();
        for _ in 0..3 {
            off.iterate(&env).unwrap();
            plain.iterate(&env).unwrap();
        }
        assert_eq!(off.rng, plain.rng);
        assert_eq!(off.iterations, plain.iterations);
        assert!(off.missed.is_empty());
    }

    /// CACLA's threshold: with an unreachable one π never learns while Q does; with the thesis'
    /// δ > 0 π moves, and the running TD-error scale is tracked.
    #[test]
    fn cacla_threshold_gates_the_policy_update() {
        let env = swimmer();
        let run = |sigmas: f32| {
            let opts = DqlOptions {
                cacla_sigmas: sigmas,
                updates_per_episode: 20,
                eval_every: 0,
                ..DqlOptions::default()
            };
            let mut l = Learner::new(&env, Method::Cacla, opts, 2).unwrap();
            let (p0, q0) = (l.policy.params.clone(), l.q.params.clone());
            for _ in 0..6 {
                l.iterate(&env).unwrap();
            }
            (l.policy.params != p0, l.q.params != q0, l.td_sq)
        };
        let (pi_moved, q_moved, td) = run(0.0);
        assert!(pi_moved && q_moved && td > 0.0, "{pi_moved} {q_moved} {td}");
        let (pi_moved, q_moved, _) = run(1e9);
        assert!(!pi_moved && q_moved);
    }

    /// Alg. 7 line 19 both ways, on one batch whose first half holds π's own actions and
    /// second half perturbed ones: the critic comparison keeps exactly the perturbed tuples
    /// the critic rates above π(s) and never π's own; the TD target keeps those with y above
    /// Q(s, π(s)), whatever their action.
    #[test]
    fn the_critic_comparison_keeps_only_actions_the_critic_prefers() {
        let env = swimmer();
        let opts = |advantage| DqlOptions {
            cacla_advantage: advantage,
            ..DqlOptions::default()
        };
        let mut l = Learner::new(&env, Method::Cacla, opts(CaclaAdvantage::Critic), 5).unwrap();
        let (ns, na, n) = (l.replay.state_dim, l.replay.action_dim, 24);
        let mut rng = ChaCha8Rng::seed_from_u64(6);
        let s = random_states(&mut rng, n, ns, 1.0);
        let mut ws = Workspace::default();
        let mut a = policy_actions(&l.policy, &s, n, &mut ws).unwrap();
        for x in &mut a[n / 2 * na..] {
            *x += rng.random_range(-1.0..1.0);
        }
        let b = Batch {
            s: s.clone(),
            a: a.clone(),
            r: vec![0.0; n],
            s2: s.clone(),
            done: vec![false; n],
            len: n,
        };
        let q_of = |l: &Learner, i: usize, act: &[f32]| {
            let x = [&s[i * ns..(i + 1) * ns], act].concat();
            l.q.forward(&x, 1, &mut Workspace::default()).unwrap()[0]
        };
        let kept = l.cacla_kept(&b, vec![0.0; n], &mut ws).unwrap();
        assert!(kept.iter().all(|&i| i >= n / 2), "{kept:?}");
        let mut decided = 0;
        for i in n / 2..n {
            let pi = policy_actions(&l.policy, &s[i * ns..(i + 1) * ns], 1, &mut ws).unwrap();
            let gain = q_of(&l, i, &a[i * na..(i + 1) * na]) - q_of(&l, i, &pi);
            if gain.abs() > 1e-5 {
                assert_eq!(kept.contains(&i), gain > 0.0, "tuple {i}: gain {gain}");
                decided += 1;
            }
        }
        assert!(decided >= n / 3 && !kept.is_empty() && kept.len() < n / 2);
        // The TD target: y one above or below Q(s, π(s)) in turn keeps every other tuple.
        l.opts = opts(CaclaAdvantage::TdTarget);
        let a_pi = policy_actions(&l.policy, &s, n, &mut ws).unwrap();
        let y: Vec<f32> = (0..n)
            .map(|i| q_of(&l, i, &a_pi[i * na..(i + 1) * na]) + if i % 2 == 0 { 1.0 } else { -1.0 })
            .collect();
        let kept = l.cacla_kept(&b, y, &mut ws).unwrap();
        assert_eq!(kept, (0..n).step_by(2).collect::<Vec<_>>());
        for adv in [CaclaAdvantage::TdTarget, CaclaAdvantage::Critic] {
            assert_eq!(CaclaAdvantage::parse(adv.name()), Some(adv));
        }
        assert_eq!(CaclaAdvantage::parse("q"), None);
    }

    /// Fitting π to demonstrations in minibatches: it reproduces a state-dependent action
    /// rule it was shown, puts nothing into the replay memory (only `add_experience` does),
    /// and the same seed gives the same network.
    #[test]
    fn fitted_policies_reproduce_their_demonstrations() {
        let env = swimmer();
        let d = env.dims();
        let (ns, na) = (d.dynamic + d.task, d.action);
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        let states = random_states(&mut rng, 200, ns, 1.0);
        // The demonstrated rule: every action component is 0.5 × the first state value.
        let tuples = demonstrations(&states, ns, na, |s| 0.5 * s[0]);
        let fit = || {
            let mut l = Learner::new(&env, Method::EvoCacla, DqlOptions::default(), 9).unwrap();
            l.fit_policy(&tuples, 60).unwrap();
            l
        };
        let l = fit();
        assert_eq!(l.replay.len(), 0);
        assert_eq!(l.successes.len(), 0);
        let mse = imitation_mse(&l.policy, &states, &tuples);
        // The rule's own variance is 0.25 / 3 ≈ 0.083 per component.
        assert!(mse < 0.002, "{mse}");
        assert_eq!(fit().policy.params, l.policy.params);
        assert_eq!(l.policy_target.params, l.policy.params);
        // A fit afresh forgets the fit before it: from the untrained weights it ends where a
        // new learner's fit does, not where a second fit on top of the first would.
        let untrained = Learner::new(&env, Method::EvoCacla, DqlOptions::default(), 9)
            .unwrap()
            .policy;
        let mut again = fit();
        again.fit_policy_afresh(&untrained, &tuples, 60).unwrap();
        assert_eq!(again.policy.params, l.policy.params);
        let mut twice = fit();
        twice.fit_policy(&tuples, 60).unwrap();
        assert_ne!(twice.policy.params, l.policy.params);
    }

    /// A symmetric learner stores every tuple with its states' targets on π's side (right),
    /// reflecting a state's action with it, and fits π to the same canonical tuples.
    #[test]
    fn a_symmetric_learner_stores_and_fits_every_state_on_its_side() {
        let env = crate::env::tests::flight_env("dragon_light", "energetic", 8);
        let d = env.dims();
        let (ns, na, z) = (d.dynamic + d.task, d.action, d.dynamic + 2);
        let opts = DqlOptions {
            imitate_success: true,
            ..DqlOptions::default()
        };
        let sym = SymmetricPolicy::new(&env, crate::mirror::Side::Right).unwrap();
        let mut l = Learner::new(&env, Method::EvoCacla, opts.clone(), 1).unwrap();
        l.symmetric = Some(sym.clone());
        // A flight to a target on the left, lopsided actions.
        let goal = env.start() + Vector3::new(16.0, 0.0, -6.0);
        let actions: Vec<f32> = (0..8 * na).map(|i| 0.05 * (i % 7) as f32 - 0.1).collect();
        let flight = episode::open_loop(&mut env.clone(), goal, &actions);
        assert!(flight.transitions.len() >= 4);
        assert!(
            sym.reflects(&flight.transitions[0].s),
            "the target starts on the left"
        );
        l.add_experience(&flight.transitions, true);
        assert_eq!(l.successes.len(), flight.transitions.len());
        let mut b = Batch::default();
        l.successes
            .sample(64, &mut ChaCha8Rng::seed_from_u64(2), &mut b);
        for i in 0..b.len {
            assert!(b.s[i * ns + z] >= 0.0 && b.s2[i * ns + z] >= 0.0, "row {i}");
        }
        let first = sym.canonical(&flight.transitions[0]);
        assert_eq!(first.s, sym.mirror.observation(&flight.transitions[0].s));
        assert_eq!(first.a, sym.mirror.action(&flight.transitions[0].a));
        // Its fit is the plain learner's fit to the canonical tuples.
        l.fit_policy(&flight.transitions, 5).unwrap();
        let mut plain = Learner::new(&env, Method::EvoCacla, opts, 1).unwrap();
        let canonical: Vec<Transition> = flight
            .transitions
            .iter()
            .map(|t| sym.canonical(t))
            .collect();
        plain.fit_policy(&canonical, 5).unwrap();
        assert_eq!(l.policy.params, plain.policy.params);
        // And it flies symmetric: its evaluation is the symmetric actor's.
        let goals = [goal];
        let own = evaluation_episodes(l.actor(), &env, &goals);
        let by_hand = evaluation_episodes(
            Actor {
                policy: &plain.policy,
                symmetric: Some(&sym),
            },
            &env,
            &goals,
        );
        assert_eq!(own[0].transitions, by_hand[0].transitions);
    }

    /// Imitating the memory of successes: memory length / batch minibatches per pass, none
    /// while it holds less than a batch, and π learns the rule the memory shows.
    #[test]
    fn imitating_the_memory_of_successes_learns_its_rule() {
        let env = swimmer();
        let d = env.dims();
        let (ns, na) = (d.dynamic + d.task, d.action);
        let mut rng = ChaCha8Rng::seed_from_u64(6);
        let states = random_states(&mut rng, 100, ns, 1.0);
        let tuples = demonstrations(&states, ns, na, |s| -0.5 * s[1]);
        let mse = |l: &Learner| imitation_mse(&l.policy, &states, &tuples);
        let mut l = Learner::new(&env, Method::EvoCacla, DqlOptions::default(), 2).unwrap();
        l.add_successes(&tuples[..20]);
        assert_eq!(
            l.imitate_successes(5, &mut rng).unwrap(),
            0,
            "less than a batch"
        );
        l.add_successes(&tuples[20..]);
        let before = mse(&l);
        assert_eq!(l.imitate_successes(50, &mut rng).unwrap(), 50 * 100 / 32);
        let after = mse(&l);
        assert!(after < 0.1 * before && after < 0.01, "{before} → {after}");
        assert_eq!(l.policy_target.params, l.policy.params);
        assert_eq!(l.replay.len(), 0);
    }

    fn swimmer() -> Env {
        Env::planar(TaskKind::Swimmer).unwrap()
    }

    /// One terminal tuple per state of `states` (rows of `ns`), every action component
    /// `rule(state)`.
    fn demonstrations(
        states: &[f32],
        ns: usize,
        na: usize,
        rule: impl Fn(&[f32]) -> f32,
    ) -> Vec<Transition> {
        states
            .chunks(ns)
            .map(|s| Transition {
                s: s.to_vec(),
                a: vec![rule(s); na],
                r: 0.0,
                s2: s.to_vec(),
                done: true,
            })
            .collect()
    }

    /// Mean squared difference between π's actions on `states` and the tuples' actions.
    fn imitation_mse(policy: &Mlp, states: &[f32], tuples: &[Transition]) -> f64 {
        let mut ws = Workspace::default();
        let a = policy_actions(policy, states, tuples.len(), &mut ws).unwrap();
        a.iter()
            .zip(tuples.iter().flat_map(|t| t.a.iter()))
            .map(|(x, y)| f64::from(x - y).powi(2))
            .sum::<f64>()
            / a.len() as f64
    }

    fn random_states(rng: &mut ChaCha8Rng, n: usize, dim: usize, scale: f32) -> Vec<f32> {
        (0..n * dim)
            .map(|_| scale * rng.random_range(-1.0f32..1.0))
            .collect()
    }

    #[test]
    fn ddpg_actions_stay_inside_the_bounds_even_when_saturated() {
        let env = swimmer();
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        let mut ddpg = Learner::new(&env, Method::Ddpg, DqlOptions::default(), 1).unwrap();
        let mut cacla = Learner::new(&env, Method::Cacla, DqlOptions::default(), 1).unwrap();
        assert!(is_bounded(&ddpg.policy) && !is_bounded(&cacla.policy));
        assert!(
            Learner::new(&env, Method::EvoDdpg, DqlOptions::default(), 1)
                .map(|l| is_bounded(&l.policy))
                .unwrap()
        );
        // Blow the weights up so that the pre-squash outputs are far outside ±A.
        for p in ddpg
            .policy
            .params
            .iter_mut()
            .chain(cacla.policy.params.iter_mut())
        {
            *p *= 30.0;
        }
        let ns = ddpg.policy.n_inputs();
        let s = random_states(&mut rng, 64, ns, 10.0);
        let mut ws = Workspace::default();
        let a = policy_actions(&ddpg.policy, &s, 64, &mut ws).unwrap();
        let lin = policy_actions(&cacla.policy, &s, 64, &mut ws).unwrap();
        let amax = a.iter().fold(0.0f32, |m, v| m.max(v.abs()));
        let lmax = lin.iter().fold(0.0f32, |m, v| m.max(v.abs()));
        assert!(amax <= ACTION_BOUND, "bounded action {amax}");
        // Saturated: the squash is what keeps it inside (the linear head goes far out).
        assert!(amax > 0.99 * ACTION_BOUND, "{amax}");
        assert!(lmax > 5.0 * ACTION_BOUND, "{lmax}");
    }

    /// L(θ) = −(1/n) Σ Q(s, A tanh(π_θ(s))), from forward passes only.
    fn actor_loss(policy: &Mlp, q: &Mlp, s: &[f32], n: usize) -> f64 {
        let mut ws = Workspace::default();
        let a = policy_actions(policy, s, n, &mut ws).unwrap();
        let x = concat(s, policy.n_inputs(), &a, policy.n_outputs(), n);
        let qv = q.forward(&x, n, &mut ws).unwrap();
        -qv.iter().map(|v| *v as f64).sum::<f64>() / n as f64
    }

    #[test]
    fn ddpg_actor_gradient_matches_finite_differences_through_the_squash() {
        let env = swimmer();
        let l = Learner::new(&env, Method::Ddpg, DqlOptions::default(), 5).unwrap();
        let mut policy = l.policy.clone();
        // Larger weights so that part of the actions sit on the tanh shoulder.
        for p in &mut policy.params {
            *p *= 2.0;
        }
        let mut rng = ChaCha8Rng::seed_from_u64(6);
        let n = 4;
        let s = random_states(&mut rng, n, policy.n_inputs(), 1.0);
        let mut g = Vec::new();
        let loss = ddpg_actor_gradient(&policy, &l.q, &s, n, &mut g).unwrap();
        assert!((loss - actor_loss(&policy, &l.q, &s, n)).abs() < 1e-6);
        let mut ws = Workspace::default();
        let a = policy_actions(&policy, &s, n, &mut ws).unwrap();
        assert!(
            a.iter().any(|v| v.abs() > 0.5 * ACTION_BOUND),
            "no action on the shoulder: {a:?}"
        );
        let h = 1e-2f32;
        let mut worst = 0.0f64;
        let mut checked = 0;
        for i in (0..policy.n_params()).step_by(7) {
            let mut p = policy.clone();
            p.params[i] += h;
            let lp = actor_loss(&p, &l.q, &s, n);
            p.params[i] -= 2.0 * h;
            let lm = actor_loss(&p, &l.q, &s, n);
            let fd = (lp - lm) / (2.0 * h as f64);
            let err = (fd - g[i] as f64).abs() / (fd.abs() + g[i].abs() as f64 + 1e-3);
            worst = worst.max(err);
            checked += 1;
        }
        assert!(checked > 100);
        assert!(worst < 2e-2, "worst relative actor-gradient error {worst}");
    }

    #[test]
    fn network_sizes_and_rng_state_round_trip() {
        let model = flight_sim::Model::load(
            &skeleton::data::workspace_root().join("assets/creatures/dragon.json"),
        )
        .unwrap();
        let kf = flight_sim::Keyframes::load(
            &skeleton::data::workspace_root()
                .join("assets/creatures/dragon.energetic.keyframes.json"),
            &model,
        )
        .unwrap();
        let env = Env::flight(model, &kf, 10);
        let l = Learner::new(&env, Method::EvoCacla, DqlOptions::default(), 3).unwrap();
        // ≈ 10k parameters each (thesis §5.3.3).
        assert!(
            (8_000..13_000).contains(&l.policy.n_params()),
            "{}",
            l.policy.n_params()
        );
        assert!(
            (8_000..13_000).contains(&l.q.n_params()),
            "{}",
            l.q.n_params()
        );
        let mut r = ChaCha8Rng::seed_from_u64(9);
        let _: u64 = r.random();
        let st = RngState::of(&r);
        let mut back = st.restore();
        assert_eq!(r.random::<u64>(), back.random::<u64>());
        let _ = TaskKind::Flight;
    }
}
