//! `choreo flight optimize | train | eval | compare` (thesis §5.3: trajectory optimization under
//! uncertainty, evolutionary deep Q-learning, evaluation on random targets) and
//! `choreo bench mlp`.

use crate::flight_correct::{ImitationCounts, correction_rounds, rounds_steps};
use anyhow::{Context, bail};
use flight_sim::{Keyframes, Model};
use indicatif::{ProgressBar, ProgressStyle};
use nalgebra::Vector3;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rl::checkpoint;
use rl::correction::{CorrectionOptions, RoundSummary};
use rl::curriculum::MissedTargets;
use rl::dql::{
    Actor, CaclaAdvantage, DqlOptions, EvalSummary, IterationRow, Learner, Method, Strategy,
    evaluation_episodes,
};
use rl::env::{Env, TargetEncoding, TargetRegion, TaskKind};
use rl::episode::Episode;
use rl::mirror::{Side, SymmetricPolicy};
use rl::mlp::{Adam, Mlp, Workspace};
use rl::plot::{PALETTE, Series, cross, write_png};
use rl::selection::{SelectionRow, SelectionSettings};
use rl::trajopt::{self, TrajOptOptions};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Arguments of `choreo flight optimize`.
#[derive(Debug, Clone, clap::Args)]
pub struct OptimizeArgs {
    /// Creature JSON file (assets/creatures/*.json).
    #[arg(long)]
    pub creature: PathBuf,
    /// Keyframes: a name (`energetic`) or a path.
    #[arg(long)]
    pub keyframes: String,
    /// Neighbours per candidate for the expected reward (0 = plain CMA-ES).
    #[arg(long, default_value_t = 0)]
    pub robust: usize,
    /// Per-step perturbation σ of the neighbours (normalized action units; 1 = 0.3 rad).
    #[arg(long, default_value_t = 0.3)]
    pub robust_sigma: f32,
    #[arg(long, default_value_t = 100)]
    pub generations: usize,
    #[arg(long, default_value_t = 8)]
    pub popsize: usize,
    /// Control steps of the trajectory.
    #[arg(long, default_value_t = 25)]
    pub horizon: usize,
    /// Distance of the straight-ahead target (m).
    #[arg(long, default_value_t = 20.0)]
    pub distance: f64,
    /// Target offset "x,y,z" from the start (m, world axes; replaces --distance).
    #[arg(long, value_parser = crate::flight::parse_vec3)]
    pub target: Option<Vector3<f64>>,
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Also optimize the other variant (plain vs robust) with the same budget and write the
    /// survival-vs-perturbation curves of both (robustness.csv / robustness.png, and the share
    /// that does not fall: robustness_upright.png).
    #[arg(long)]
    pub robustness_curve: bool,
    /// Perturbed rollouts per perturbation size for the curve.
    #[arg(long, default_value_t = 40)]
    pub trials: usize,
    /// A perturbed rollout succeeds when it does not fall and ends within this distance (m)
    /// of the unperturbed trajectory's end.
    #[arg(long, default_value_t = 3.0)]
    pub radius: f64,
    /// With --robustness-curve: reuse plain.json and robust.json already in --out instead of
    /// optimizing again.
    #[arg(long)]
    pub reuse: bool,
    #[arg(long)]
    pub out: PathBuf,
    #[arg(long)]
    pub json: bool,
}

/// Arguments of `choreo flight train`.
#[derive(Debug, Clone, clap::Args, Serialize, Deserialize)]
pub struct TrainArgs {
    /// Creature JSON file (flight to targets); or use --task for a planar benchmark.
    #[arg(long)]
    pub creature: Option<PathBuf>,
    #[arg(long)]
    pub keyframes: Option<String>,
    /// Planar benchmark instead of a creature: swimmer | runner | standup.
    #[arg(long)]
    pub task: Option<String>,
    /// evo-cacla | cacla | ddpg | evo-ddpg.
    #[arg(long, default_value = "evo-cacla")]
    pub method: String,
    /// Wall-clock budget (not reproducible across machines; use --budget-steps for that).
    #[arg(long)]
    pub budget_minutes: Option<f64>,
    /// Simulated control-step budget (all strategies together).
    #[arg(long)]
    pub budget_steps: Option<u64>,
    /// Episode budget.
    #[arg(long)]
    pub episodes: Option<u64>,
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Episode length in control steps.
    #[arg(long, default_value_t = 25)]
    pub horizon: usize,
    /// Flight: initial trajectory optimization generations (× 8 samples).
    #[arg(long, default_value_t = 20)]
    pub init_generations: usize,
    /// Flight: neighbours of the robust initial trajectory optimization.
    #[arg(long, default_value_t = 4)]
    pub init_robust: usize,
    /// Flight: also optimize this many random targets of the task region before learning
    /// (CMA-ES over --init-target-holds offset poses held one after another over the flight,
    /// --init-target-generations × 8 rollouts each): every flight goes into the replay memory, the ones that reach their targets also
    /// into the memory of successes (--imitate-success), and π is fitted to those. Their
    /// simulations count against --budget-steps. 0 = none.
    #[arg(long, default_value_t = 0)]
    #[serde(default)]
    pub init_targets: usize,
    /// Flight: where random targets are drawn, relative to the start and heading:
    /// "DMIN,DMAX,AZIMUTH,HMIN,HMAX" (distance ahead in metres, azimuth half-range in radians,
    /// height offset in metres); default 15,25,0.6,-4,4. Kept in the run, so `flight eval`
    /// draws from the same region.
    #[arg(long, value_parser = str::parse::<TargetRegion>)]
    #[serde(default)]
    pub target_region: Option<TargetRegion>,
    /// Flight: CMA-ES generations per target of --init-targets.
    #[arg(long, default_value_t = 10)]
    #[serde(default = "default_init_target_generations")]
    pub init_target_generations: usize,
    /// Flight: offset poses of each --init-targets trajectory, each held an equal share of the
    /// flight (1 = one offset all flight).
    #[arg(long, default_value_t = 1)]
    #[serde(default = "default_init_target_holds")]
    pub init_target_holds: usize,
    /// Flight: epochs (minibatches of 32) of fitting π to the reached flights of --init-targets.
    #[arg(long, default_value_t = 200)]
    #[serde(default = "default_init_epochs")]
    pub init_epochs: usize,
    /// Flight, with --init-targets: rounds of corrections after π is fitted (DAgger, Ross et
    /// al. 2011). Each round π flies to --init-targets fresh targets; from states of each missed
    /// flight (--correction-every, --correction-points) the optimizer of --init-targets flies
    /// the rest of the way, and π is fitted again to every success so far, these included.
    #[arg(long, default_value_t = 0)]
    #[serde(default)]
    pub corrections: usize,
    /// Flight, with --corrections: control steps between the restart points of a missed flight
    /// (steps N, 2N, … before its closest approach).
    #[arg(long, default_value_t = 3)]
    #[serde(default = "default_correction_every")]
    pub correction_every: usize,
    /// Flight, with --corrections: restart points per missed flight, at most (the earliest).
    #[arg(long, default_value_t = 1)]
    #[serde(default = "default_correction_points")]
    pub correction_points: usize,
    /// Stop after this many evaluations without improvement (0 = never); with
    /// --select-every, validations without a better π.
    #[arg(long, default_value_t = 0)]
    pub patience: u32,
    /// Model selection (`rl::selection`): every this many episodes π flies --select-targets
    /// validation tasks (drawn from the run's seed, never `flight eval`'s) and the best π so
    /// far is kept; `flight eval` flies that one. With --resume, switches it on (or changes
    /// it) for the continuation. Default: 250 for flight, off (0) for the planar tasks.
    #[arg(long)]
    #[serde(default)]
    pub select_every: Option<u64>,
    #[arg(long, default_value_t = SelectionSettings::default().goals)]
    #[serde(default = "default_select_targets")]
    pub select_targets: usize,
    /// Flight, with --select-every: also validate π flown symmetric with each side's actions,
    /// and keep the best way with the best π (`flight eval` flies it so).
    #[arg(long)]
    #[serde(default)]
    pub select_symmetric: bool,
    /// With --select-every: also validate the running average of π's weights over about this
    /// many episodes (`rl::selection::PolicyAverage`), and keep it when it validates better
    /// than π. With --resume, switches it on (or changes it; 0 = off) for the continuation.
    #[arg(long)]
    #[serde(default)]
    pub average_window: Option<u64>,
    /// Flight: the probability that an episode flies again to a target an earlier episode
    /// missed, instead of a fresh one (`rl::curriculum::MissedTargets`; 0 = off). A target
    /// stays kept while it is missed. With --resume, switches it on (or changes it).
    #[arg(long)]
    #[serde(default)]
    pub retry_missed: Option<f64>,
    /// Flight, with --retry-missed: the most missed targets kept (the oldest goes first).
    #[arg(long, default_value_t = 100)]
    #[serde(default = "default_retry_missed_keep")]
    pub retry_missed_keep: usize,
    /// Flight: episodes in which only Q learns before π is updated.
    #[arg(long, default_value_t = 200)]
    #[serde(default)]
    pub critic_warmup: u64,
    /// Flight: obstacle spheres per episode between start and target (thesis §5.3.3; each
    /// target brings its own field, in the task state as root-frame centre and radius; 0 = none).
    #[arg(long, default_value_t = 0)]
    #[serde(default)]
    pub obstacles: usize,
    /// Control steps an exploration perturbation (random noise, evolutionary offset) is held;
    /// 1 = per step (Alg. 6), 0 = one keyframe loop (a wingbeat; one step on the benchmarks).
    #[arg(long, default_value_t = default_explore_hold())]
    #[serde(default = "default_explore_hold")]
    pub explore_hold: usize,
    /// Control steps an evolutionary-exploration offset is held, when it should differ from
    /// --explore-hold (0 = the same): CMA-ES searches horizon / N offsets per action.
    #[arg(long, default_value_t = 0)]
    #[serde(default)]
    pub evo_hold: usize,
    /// Random-exploration noise σ (normalized action units).
    #[arg(long, default_value_t = default_explore_sigma())]
    #[serde(default = "default_explore_sigma")]
    pub explore_sigma: f32,
    /// Evolutionary-exploration initial σ (normalized action units).
    #[arg(long, default_value_t = default_evo_sigma())]
    #[serde(default = "default_evo_sigma")]
    pub evo_sigma: f64,
    /// Evolutionary exploration: CMA-ES generations per episode (Alg. 6's Ng).
    #[arg(long, default_value_t = default_evo_generations())]
    #[serde(default = "default_evo_generations")]
    pub evo_generations: usize,
    /// Evolutionary exploration: samples per generation (Alg. 6's Ns, at least 2).
    #[arg(long, default_value_t = default_evo_popsize())]
    #[serde(default = "default_evo_popsize")]
    pub evo_popsize: usize,
    /// Evolutionary exploration: trajectories kept of its generations × samples (Boltzmann
    /// subsampling over returns, Alg. 6).
    #[arg(long, default_value_t = default_evo_keep())]
    #[serde(default = "default_evo_keep")]
    pub evo_keep: usize,
    /// Contribution ratio "E,R,V" of exploitation, random and evolutionary exploration (Alg.
    /// 7's ρ0 and ρ1; an evolutionary episode contributes --evo-keep trajectories). Default
    /// the thesis' 3,1,1.
    #[arg(long, value_parser = rl::dql::parse_strategy_ratio)]
    #[serde(default)]
    pub strategy_ratio: Option<[f64; 3]>,
    /// CACLA: π learns from tuples whose TD error exceeds this many running standard
    /// deviations (0 = the thesis' δ > 0).
    #[arg(long, default_value_t = 0.0)]
    #[serde(default)]
    pub cacla_sigmas: f32,
    /// CACLA: what π(s)'s value Q(s, π(s)) is compared with to keep a tuple for π: `td`, the
    /// thesis' TD target y (Alg. 7 line 19), or `critic`, the critic's Q(s, a).
    #[arg(long, default_value = "td", value_parser = parse_cacla_advantage)]
    #[serde(default)]
    pub cacla_advantage: CaclaAdvantage,
    /// Flight: π learns from the tuples of episodes that reached their targets instead of
    /// CACLA's δ > 0 rule (a memory of successes sampled every update; Q learns as before).
    #[arg(long)]
    #[serde(default)]
    pub imitate_success: bool,
    /// Flight with --imitate-success: π also imitates every flight (learning episodes and
    /// --init-targets alike) relabelled with up to N points of its own path in the target
    /// region as targets, the hindsight successes of `rl::hindsight` (0 = none).
    #[arg(long, default_value_t = 0)]
    #[serde(default)]
    pub hindsight: usize,
    /// Flight with --imitate-success: π also imitates the left–right mirror image of every
    /// success (and hindsight success) — the creature turns both ways alike (`rl::mirror`).
    #[arg(long)]
    #[serde(default)]
    pub mirror: bool,
    /// Flight: π made left–right symmetric by reflection in every flight, and every tuple
    /// stored and fitted with its target on one side (`rl::mirror::SymmetricPolicy`): π
    /// learns one side's turns for both. Kept in the run (`flight eval` flies it so).
    #[arg(long)]
    #[serde(default)]
    pub symmetric: bool,
    /// Flight: a creature that rolls past 90° flies on (the thesis' upside-down stunt flight,
    /// §5.3.4, charged only by Eq. 5.19's upright term); only a 15 m drop is a fall. Kept in
    /// the run, so `flight eval` judges alike. Default: rolling over is a fall.
    #[arg(long)]
    #[serde(default)]
    pub upside_down: bool,
    /// Flight: reward per control step left unflown when the target is reached, paid on the
    /// step that reaches it (`Env::reach_bonus`; the mirror image of the fall's charge of 20
    /// per skipped step). Kept in the run. Default 0: the rewards of Table 5.1 alone.
    #[arg(long, default_value_t = 0.0)]
    #[serde(default)]
    pub reach_bonus: f64,
    /// Flight: how the task state encodes the target seen from the root: `linear` (× 0.05)
    /// or `log` (direction × ln(1 + distance) / 3, finer near the target;
    /// `rl::env::TargetEncoding`). Kept in the run.
    #[arg(long, default_value = "linear")]
    #[serde(default = "default_target_encoding")]
    pub target_encoding: String,
    /// Minibatch updates of Q and π after each episode (Alg. 7 lines 12–25).
    #[arg(long, default_value_t = default_updates())]
    #[serde(default = "default_updates")]
    pub updates_per_episode: usize,
    /// Scale each iteration's updates by the control steps it simulated (per horizon), so
    /// that methods compared on one step budget make the same updates per simulated step.
    #[arg(long)]
    #[serde(default)]
    pub updates_follow_steps: bool,
    /// Learning rate of π (default: Table 5.1's 1e-3 for CACLA; 1e-4 for DDPG, as in Duan et
    /// al.'s implementation, which the thesis benchmarked).
    #[arg(long)]
    #[serde(default)]
    pub lr_policy: Option<f32>,
    /// Soft target updates θ′ ← τθ + (1 − τ)θ′ after every minibatch update; 0 = Alg. 7's copy
    /// every 50 iterations (default: 0 for CACLA; 0.001 for DDPG, as in Duan et al.).
    #[arg(long)]
    #[serde(default)]
    pub soft_target_tau: Option<f32>,
    #[arg(long, default_value_t = 10)]
    pub eval_every: u64,
    #[arg(long, default_value_t = 10)]
    pub checkpoint_every: u64,
    #[arg(long)]
    pub out: PathBuf,
    /// Continue the run in --out from its checkpoint (its saved settings are used; an
    /// --episodes, --budget-steps or --budget-minutes given with it sets a new budget).
    #[arg(long)]
    pub resume: bool,
    #[arg(long)]
    pub json: bool,
}

fn parse_cacla_advantage(text: &str) -> Result<CaclaAdvantage, String> {
    CaclaAdvantage::parse(text).ok_or_else(|| format!("expected `td` or `critic`, got `{text}`"))
}

fn default_explore_hold() -> usize {
    DqlOptions::default().explore_hold
}

fn default_explore_sigma() -> f32 {
    DqlOptions::default().explore_sigma
}

fn default_evo_sigma() -> f64 {
    DqlOptions::default().evo_sigma
}

fn default_evo_generations() -> usize {
    DqlOptions::default().evo_generations
}

fn default_evo_popsize() -> usize {
    DqlOptions::default().evo_popsize
}

fn default_evo_keep() -> usize {
    DqlOptions::default().evo_keep
}

fn default_target_encoding() -> String {
    TargetEncoding::Linear.name().to_owned()
}

fn default_updates() -> usize {
    DqlOptions::default().updates_per_episode
}

/// Arguments of `choreo flight eval`.
#[derive(Debug, Clone, clap::Args)]
pub struct EvalArgs {
    /// A run directory written by `choreo flight train`.
    pub run_dir: PathBuf,
    #[arg(long, default_value_t = 100)]
    pub targets: usize,
    #[arg(long, default_value_t = 7)]
    pub seed: u64,
    /// Success radius (m).
    #[arg(long, default_value_t = 2.0)]
    pub radius: f64,
    /// Also draw every evaluation flight from above (x, z) into this PNG: root paths blue
    /// where they reach their targets, red where they miss upright, orange where they fall; each target
    /// a cross in its flight's colour.
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// Flight: fly π made left–right symmetric by reflection (`rl::mirror::SymmetricPolicy`):
    /// π's own actions while the target is on this side, their mirror images on the other.
    /// `auto` picks the side that reaches more of --targets validation targets (the same
    /// seed's second random stream, never the evaluation targets). A run trained with
    /// --symmetric is flown symmetric (right) without this.
    #[arg(long, value_enum)]
    pub symmetric: Option<SymmetricChoice>,
    /// Which π flies: the one model selection kept (a run trained with --select-every), the
    /// one the run ended with, or the running average of its weights where the run kept one
    /// (--average-window). Default: the kept one where there is one.
    #[arg(long, value_enum)]
    pub policy: Option<PolicyChoice>,
    #[arg(long)]
    pub json: bool,
}

/// `flight eval --policy`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum PolicyChoice {
    Selected,
    Final,
    Averaged,
}

/// `flight eval --symmetric`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum SymmetricChoice {
    Left,
    Right,
    Auto,
}

/// Arguments of `choreo flight compare`.
#[derive(Debug, Clone, clap::Args)]
pub struct CompareArgs {
    /// Run directories (any mix of methods and seeds on one task).
    pub runs: Vec<PathBuf>,
    /// Output PNG (mean evaluation return vs simulated steps per method).
    #[arg(long)]
    pub out: PathBuf,
    /// The curves are compared on this many evenly spaced step counts, up to the shortest
    /// run's last evaluation (each run's evaluations interpolated linearly).
    #[arg(long, default_value_t = 30)]
    pub points: usize,
    /// Grid points averaged: a method's final return is the mean of its mean curve's last
    /// WINDOW points, and the evolutionary curve reaches it where the mean of its last WINDOW
    /// points does (1 = single points).
    #[arg(long, default_value_t = 5)]
    pub window: usize,
    #[arg(long)]
    pub json: bool,
}

/// Arguments of `choreo bench mlp`.
#[derive(Debug, Clone, clap::Args)]
pub struct BenchMlpArgs {
    /// Minibatch size.
    #[arg(long, default_value_t = 32)]
    pub batch: usize,
    /// Timed steps per repetition.
    #[arg(long, default_value_t = 2000)]
    pub iters: usize,
    #[arg(long, default_value_t = 5)]
    pub repeats: usize,
    /// Kernel instruction set: scalar, avx2 or avx512 (default: the widest this CPU has).
    #[arg(long)]
    pub isa: Option<String>,
    #[arg(long)]
    pub json: bool,
}

fn flight_env(creature: &Path, keyframes: &str, horizon: usize) -> anyhow::Result<Env> {
    let model = Model::load(creature)?;
    let kp = crate::flight::keyframe_path(creature, &model.name, keyframes);
    let kf = Keyframes::load(&kp, &model)?;
    Ok(Env::flight(model, &kf, horizon))
}

pub(crate) fn write_json<T: Serialize>(path: &Path, v: &T) -> anyhow::Result<()> {
    let text = serde_json::to_string_pretty(v)?;
    skeleton::atomic::write_atomic(path, text.as_bytes())
        .with_context(|| format!("{}: cannot write", path.display()))
}

pub(crate) fn bar(len: u64, what: &str) -> ProgressBar {
    let pb = ProgressBar::new(len);
    if let Ok(style) = ProgressStyle::with_template(&format!(
        "{what} [{{bar:30}}] {{pos}}/{{len}} {{msg}} ({{elapsed}})"
    )) {
        pb.set_style(style);
    }
    pb
}

#[derive(Serialize)]
struct OptimizeReport {
    creature: String,
    goal: [f64; 3],
    /// Closest approach of the root to the goal (m) and whether it is within the reach radius.
    min_distance: f64,
    reached: bool,
    robust: usize,
    reward: f64,
    fell: bool,
    simulations: u64,
    seconds: f64,
    final_position: [f64; 3],
    robustness: Option<Vec<RobustnessRow>>,
}

#[derive(Serialize, Clone, Copy)]
struct RobustnessRow {
    sigma: f32,
    survival_plain: f64,
    survival_robust: f64,
    upright_plain: f64,
    upright_robust: f64,
}

fn optimize_once(
    env: &Env,
    goal: Vector3<f64>,
    args: &OptimizeArgs,
    robust: usize,
) -> anyhow::Result<trajopt::TrajOptResult> {
    let opts = TrajOptOptions {
        generations: args.generations,
        popsize: args.popsize,
        robust_k: robust,
        robust_sigma: args.robust_sigma,
        seed: args.seed,
        ..TrajOptOptions::default()
    };
    let pb = bar(
        args.generations as u64,
        if robust > 0 {
            "robust CMA-ES"
        } else {
            "CMA-ES"
        },
    );
    let r = trajopt::optimize(env, goal, &opts, |g| {
        pb.set_message(format!("best {:.1}", g.best));
        pb.inc(1);
    })?;
    pb.finish_and_clear();
    Ok(r)
}

#[derive(Deserialize)]
struct Saved {
    actions: Vec<f32>,
    reward: f64,
    fell: bool,
    simulations: u64,
    root_path: Vec<[f64; 3]>,
}

fn load_actions(dir: &Path, name: &str) -> anyhow::Result<Saved> {
    let p = dir.join(format!("{name}.json"));
    let text =
        std::fs::read_to_string(&p).with_context(|| format!("{}: cannot read", p.display()))?;
    serde_json::from_str(&text).with_context(|| format!("{}: not a trajectory file", p.display()))
}

fn save_trajectory(dir: &Path, name: &str, r: &trajopt::TrajOptResult) -> anyhow::Result<()> {
    write_json(&dir.join(format!("{name}.json")), r)?;
    let tuples = postcard::to_allocvec(&r.tuples)?;
    skeleton::atomic::write_atomic(&dir.join(format!("{name}.tuples.bin")), &tuples)?;
    let mut csv = String::from("generation,best,mean\n");
    for g in &r.history {
        csv.push_str(&format!("{},{},{}\n", g.generation, g.best, g.mean));
    }
    skeleton::atomic::write_atomic(&dir.join(format!("{name}.history.csv")), csv.as_bytes())?;
    Ok(())
}

/// `choreo flight optimize`.
pub fn optimize(args: &OptimizeArgs) -> anyhow::Result<()> {
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("{}: cannot create", args.out.display()))?;
    let env = flight_env(&args.creature, &args.keyframes, args.horizon)?;
    let goal = match args.target {
        Some(t) => trajopt::straight_goal(&env, 0.0) + t,
        None => trajopt::straight_goal(&env, args.distance),
    };
    let t0 = Instant::now();
    let name = if args.robust > 0 { "robust" } else { "plain" };
    let main = if args.reuse {
        load_actions(&args.out, name)?
    } else {
        let r = optimize_once(&env, goal, args, args.robust)?;
        save_trajectory(&args.out, name, &r)?;
        Saved {
            actions: r.actions,
            reward: r.reward,
            fell: r.fell,
            simulations: r.simulations,
            root_path: r.root_path,
        }
    };
    let mut robustness = None;
    if args.robustness_curve {
        let other_k = if args.robust > 0 { 0 } else { 10 };
        let other_name = if other_k > 0 { "robust" } else { "plain" };
        let other = if args.reuse {
            load_actions(&args.out, other_name)?
        } else {
            let r = optimize_once(&env, goal, args, other_k)?;
            save_trajectory(&args.out, other_name, &r)?;
            Saved {
                actions: r.actions,
                reward: r.reward,
                fell: r.fell,
                simulations: r.simulations,
                root_path: r.root_path,
            }
        };
        let (plain, robust) = if args.robust > 0 {
            (&other, &main)
        } else {
            (&main, &other)
        };
        let sigmas = [0.0f32, 0.1, 0.2, 0.3, 0.5, 0.75, 1.0, 1.5];
        let mut rows = Vec::new();
        let pb = bar(sigmas.len() as u64, "robustness");
        for (i, &s) in sigmas.iter().enumerate() {
            let seed = args.seed.wrapping_add(1000 + i as u64);
            let rate = |actions: &[f32]| {
                trajopt::survival_rate(&env, goal, actions, s, args.trials, args.radius, seed)
            };
            let (p, r) = (rate(&plain.actions), rate(&robust.actions));
            rows.push(RobustnessRow {
                sigma: s,
                survival_plain: p.survived,
                survival_robust: r.survived,
                upright_plain: p.upright,
                upright_robust: r.upright,
            });
            pb.inc(1);
        }
        pb.finish_and_clear();
        let mut csv =
            String::from("sigma,survival_plain,survival_robust,upright_plain,upright_robust\n");
        for r in &rows {
            csv.push_str(&format!(
                "{},{},{},{},{}\n",
                r.sigma, r.survival_plain, r.survival_robust, r.upright_plain, r.upright_robust
            ));
        }
        skeleton::atomic::write_atomic(&args.out.join("robustness.csv"), csv.as_bytes())?;
        // Red = plain, blue = robust; survival, then the share that does not fall.
        let curves = |pick: fn(&RobustnessRow) -> (f64, f64)| {
            let points = |k: usize| -> Vec<(f64, f64)> {
                rows.iter()
                    .map(|r| {
                        let (p, q) = pick(r);
                        (r.sigma as f64, if k == 0 { p } else { q })
                    })
                    .collect()
            };
            vec![
                Series {
                    points: points(0),
                    color: PALETTE[1],
                    label: "plain CMA-ES".into(),
                },
                Series {
                    points: points(1),
                    color: PALETTE[0],
                    label: "under uncertainty".into(),
                },
            ]
        };
        write_png(
            &args.out.join("robustness.png"),
            &curves(|r| (r.survival_plain, r.survival_robust)),
        )
        .map_err(anyhow::Error::msg)?;
        write_png(
            &args.out.join("robustness_upright.png"),
            &curves(|r| (r.upright_plain, r.upright_robust)),
        )
        .map_err(anyhow::Error::msg)?;
        robustness = Some(rows);
    }
    let last = main.root_path.last().copied().unwrap_or([0.0; 3]);
    let min_distance = replay_pictures(&env, goal, &main.actions, &args.out)?;
    let report = OptimizeReport {
        goal: [goal.x, goal.y, goal.z],
        min_distance,
        reached: min_distance <= env.reach_radius,
        creature: env.sim.model.name.clone(),
        robust: args.robust,
        reward: main.reward,
        fell: main.fell,
        simulations: main.simulations,
        seconds: t0.elapsed().as_secs_f64(),
        final_position: last,
        robustness,
    };
    write_json(&args.out.join("report.json"), &report)?;
    if args.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        println!(
            "{}: reward {:.1}{} after {} simulations in {:.1} s; wrote {}",
            report.creature,
            report.reward,
            if report.fell { " (falls)" } else { "" },
            report.simulations,
            report.seconds,
            args.out.display()
        );
    }
    Ok(())
}

/// Replays open-loop `actions` from the start with `goal`, writing `trajectory.png` (side
/// view), `trajectory_top.png` (top view, target as a red cross) and `<creature>.glb`; returns
/// the closest approach to the goal.
fn replay_pictures(
    env: &Env,
    goal: Vector3<f64>,
    actions: &[f32],
    out: &Path,
) -> anyhow::Result<f64> {
    let mut e = env.clone();
    e.reset(goal)?;
    let mut rec = flight_sim::export::Recording::default();
    rec.record(&mut e.sim);
    let every = ((1.0 / 30.0) / e.sim.config.dt).round().max(1.0) as usize;
    let na = e.dims().action.max(1);
    for a in actions.chunks_exact(na) {
        let r = e.step_observed(a, &mut |k, sim| {
            if k % every == 0 {
                rec.record(sim);
            }
        })?;
        if r.done {
            break;
        }
    }
    let model = &e.sim.model;
    for (name, top) in [("trajectory.png", false), ("trajectory_top.png", true)] {
        let img = crate::flight::side_view(model, &rec, Some(goal), top);
        let p = out.join(name);
        skeleton::atomic::write_png_atomic(&p, &img)
            .map_err(|err| anyhow::anyhow!("cannot write {}: {err}", p.display()))?;
    }
    flight_sim::export::write_glb(&out.join(format!("{}.glb", model.name)), model, &rec)?;
    Ok(e.min_distance)
}

pub(crate) fn train_env(a: &TrainArgs) -> anyhow::Result<Env> {
    match (&a.task, &a.creature) {
        (Some(t), _) => {
            let kind = TaskKind::parse(t).with_context(|| {
                format!("--task: unknown `{t}` (expected swimmer, runner or standup)")
            })?;
            let mut env = Env::planar(kind)?;
            env.horizon = a.horizon.max(1);
            Ok(env)
        }
        (None, Some(c)) => {
            let k = a
                .keyframes
                .as_deref()
                .context("--keyframes is required with --creature")?;
            let mut env = flight_env(c, k, a.horizon)?;
            if let Some(region) = a.target_region {
                env.region = region;
            }
            env.upside_down = a.upside_down;
            env.reach_bonus = a.reach_bonus;
            env.target_encoding = TargetEncoding::parse(&a.target_encoding).with_context(|| {
                format!(
                    "--target-encoding: unknown `{}` (expected linear or log)",
                    a.target_encoding
                )
            })?;
            if a.obstacles > 0 {
                let region = rl::obstacles::ObstacleRegion {
                    count: a.obstacles,
                    slots: a.obstacles,
                    ..Default::default()
                };
                env.obstacles = Some((region, a.seed));
            }
            Ok(env)
        }
        (None, None) => {
            bail!("expected --creature C.json --keyframes NAME, or --task swimmer|runner|standup")
        }
    }
}

pub(crate) fn load_config(dir: &Path) -> anyhow::Result<TrainArgs> {
    let p = dir.join("config.json");
    let text = std::fs::read_to_string(&p)
        .with_context(|| format!("{}: cannot read run settings", p.display()))?;
    serde_json::from_str(&text).with_context(|| format!("{}: not a run settings file", p.display()))
}

#[derive(Serialize)]
struct TrainReport {
    method: String,
    episodes: u64,
    steps: u64,
    contributions: [u64; 3],
    /// Per strategy, the mean return of the trajectories it put into the replay memory and of
    /// every episode it simulated (`iterations.csv` has them per iteration).
    returns_by_strategy: Vec<StrategyReturns>,
    best_eval: f64,
    final_eval: Option<f64>,
    /// Model selection's settings and the validation of the kept π.
    selection: SelectionSettings,
    /// Episodes π's validated running average spans (0: none).
    average_window: u64,
    /// The curriculum's probability of a missed target (0: off) and the targets it keeps.
    retry_missed: f64,
    missed_kept: usize,
    #[serde(skip_serializing_if = "Option::is_none")]
    selected: Option<SelectionRow>,
    seconds: f64,
    finished_by: String,
}

#[derive(Serialize)]
struct StrategyReturns {
    strategy: &'static str,
    iterations: usize,
    kept: u64,
    kept_return: f64,
    simulated: u64,
    simulated_return: f64,
}

/// Means over the run's iterations of each strategy, weighted by trajectories.
fn returns_by_strategy(l: &Learner) -> Vec<StrategyReturns> {
    Strategy::ALL
        .into_iter()
        .filter_map(|s| {
            let rows: Vec<_> = l.iterations.iter().filter(|r| r.strategy == s).collect();
            let kept: u64 = rows.iter().map(|r| u64::from(r.kept)).sum();
            let simulated: u64 = rows.iter().map(|r| u64::from(r.simulated)).sum();
            let weighted = |f: &dyn Fn(&IterationRow) -> f64, n: u64| {
                rows.iter().map(|r| f(r)).sum::<f64>() / n.max(1) as f64
            };
            (!rows.is_empty()).then(|| StrategyReturns {
                strategy: s.name(),
                iterations: rows.len(),
                kept,
                kept_return: weighted(&|r| r.kept_return * f64::from(r.kept), kept),
                simulated,
                simulated_return: weighted(
                    &|r| r.simulated_return * f64::from(r.simulated),
                    simulated,
                ),
            })
        })
        .collect()
}

/// `choreo flight train`.
pub fn train(args: &TrainArgs) -> anyhow::Result<()> {
    let ck = args.out.join("checkpoint.bin");
    let (cfg, mut learner) = if args.resume {
        let mut cfg = load_config(&args.out)?;
        // A new wall-clock budget may be given for the continuation, and a larger episode or
        // step budget extends the run.
        if args.budget_minutes.is_some() {
            cfg.budget_minutes = args.budget_minutes;
        }
        let mut l = checkpoint::load(&ck)?;
        if args.episodes.is_some() {
            cfg.episodes = args.episodes;
            l.opts.max_episodes = args.episodes;
        }
        if args.budget_steps.is_some() {
            cfg.budget_steps = args.budget_steps;
            l.opts.max_steps = args.budget_steps;
        }
        if let Some(every) = args.select_every {
            cfg.select_every = Some(every);
            cfg.select_targets = args.select_targets;
            cfg.select_symmetric = args.select_symmetric;
            l.selection = selection_settings(&cfg, &train_env(&cfg)?)?;
        }
        if let Some(window) = args.average_window {
            cfg.average_window = Some(window);
        }
        l.average.window = average_window(&cfg, l.selection)?;
        if l.average.window == 0 {
            l.average.reset();
        }
        if let Some(p) = args.retry_missed {
            cfg.retry_missed = Some(p);
            cfg.retry_missed_keep = args.retry_missed_keep;
            l.missed.configure(missed_targets(&cfg, &train_env(&cfg)?)?);
        }
        if args.episodes.is_some()
            || args.budget_steps.is_some()
            || args.select_every.is_some()
            || args.average_window.is_some()
            || args.retry_missed.is_some()
        {
            write_json(&args.out.join("config.json"), &cfg)?;
        }
        (cfg, l)
    } else {
        if ck.exists() {
            bail!(
                "{}: a run exists here; pass --resume to continue it",
                ck.display()
            );
        }
        let method = Method::parse(&args.method).with_context(|| {
            format!(
                "--method: unknown `{}` (expected evo-cacla, cacla, ddpg or evo-ddpg)",
                args.method
            )
        })?;
        let env = train_env(args)?;
        if env.kind != TaskKind::Flight {
            let flight_only = [
                ("--init-targets", args.init_targets > 0),
                ("--corrections", args.corrections > 0),
                ("--init-target-holds", args.init_target_holds != 1),
                ("--imitate-success", args.imitate_success),
                ("--hindsight", args.hindsight > 0),
                ("--mirror", args.mirror),
                ("--upside-down", args.upside_down),
                ("--reach-bonus", args.reach_bonus != 0.0),
                (
                    "--target-encoding",
                    args.target_encoding != TargetEncoding::Linear.name(),
                ),
                ("--target-region", args.target_region.is_some()),
            ];
            if let Some((flag, _)) = flight_only.iter().find(|(_, set)| *set) {
                bail!("{flag}: only for flight to targets (--creature), not a planar --task");
            }
        }
        let opts = DqlOptions {
            max_episodes: args.episodes,
            max_steps: args.budget_steps,
            patience: args.patience,
            eval_every: args.eval_every,
            reward_scale: if env.kind == TaskKind::Flight {
                0.01
            } else {
                0.1
            },
            critic_warmup: if env.kind == TaskKind::Flight {
                args.critic_warmup
            } else {
                0
            },
            explore_hold: args.explore_hold,
            evo_hold: args.evo_hold,
            explore_sigma: args.explore_sigma,
            evo_sigma: args.evo_sigma,
            evo_keep: args.evo_keep,
            evo_generations: args.evo_generations,
            evo_popsize: args.evo_popsize,
            updates_per_episode: args.updates_per_episode,
            updates_follow_steps: args.updates_follow_steps,
            cacla_sigmas: args.cacla_sigmas,
            cacla_advantage: args.cacla_advantage,
            imitate_success: args.imitate_success,
            hindsight: args.hindsight,
            mirror: args.mirror,
            ..DqlOptions::for_method(method)
        };
        let opts = DqlOptions {
            lr_policy: args.lr_policy.unwrap_or(opts.lr_policy),
            ratio: args.strategy_ratio.unwrap_or(opts.ratio),
            soft_target_tau: args.soft_target_tau.unwrap_or(opts.soft_target_tau),
            ..opts
        };
        if !(opts.lr_policy > 0.0 && opts.lr_policy.is_finite()) {
            bail!(
                "--lr-policy: expected a positive learning rate, got {}",
                opts.lr_policy
            );
        }
        if opts.evo_keep == 0 {
            bail!("--evo-keep: expected at least 1 trajectory kept");
        }
        if opts.evo_generations == 0 {
            bail!("--evo-generations: expected at least 1 generation");
        }
        if opts.evo_popsize < 2 {
            bail!(
                "--evo-popsize: expected at least 2 samples per generation, got {}",
                opts.evo_popsize
            );
        }
        if !(0.0..=1.0).contains(&opts.soft_target_tau) {
            bail!(
                "--soft-target-tau: expected τ in [0, 1], got {}",
                opts.soft_target_tau
            );
        }
        if method.bounded_policy() && opts.cacla_advantage != CaclaAdvantage::TdTarget {
            bail!(
                "--cacla-advantage: only for the CACLA methods (cacla, evo-cacla), not {}",
                method.name()
            );
        }
        if opts.imitate_success && opts.cacla_advantage != CaclaAdvantage::TdTarget {
            bail!(
                "--cacla-advantage: has no effect with --imitate-success, which replaces CACLA's rule"
            );
        }
        if opts.hindsight > 0 && !opts.imitate_success {
            bail!("--hindsight: relabelled flights are imitated; pass --imitate-success too");
        }
        if opts.mirror {
            if !opts.imitate_success {
                bail!("--mirror: mirror images are imitated; pass --imitate-success too");
            }
            rl::mirror::Mirror::of(&env).map_err(|e| anyhow::anyhow!("--{e}"))?;
        }
        if args.symmetric && opts.mirror {
            bail!("--symmetric: π is symmetric already; --mirror would only repeat its tuples");
        }
        if !(args.reach_bonus >= 0.0 && args.reach_bonus.is_finite()) {
            bail!(
                "--reach-bonus: expected a finite reward of 0 or more per step, got {}",
                args.reach_bonus
            );
        }
        if args.corrections > 0 && args.init_targets == 0 {
            bail!("--corrections: corrects the policy fitted to --init-targets; pass that too");
        }
        if args.corrections > 0 && args.correction_every == 0 {
            bail!("--correction-every: expected at least 1 control step");
        }
        if opts.hindsight > 0 && args.obstacles > 0 {
            bail!(
                "--hindsight: not with --obstacles (each target brings its own obstacle field, so a relabelled flight is not a flight to its new target)"
            );
        }
        let selection = selection_settings(args, &env)?;
        let window = average_window(args, selection)?;
        let missed = missed_targets(args, &env)?;
        // Only a valid request leaves a run directory behind.
        std::fs::create_dir_all(&args.out)
            .with_context(|| format!("{}: cannot create", args.out.display()))?;
        let mut l = Learner::new(&env, method, opts, args.seed)?;
        l.symmetric = symmetric_policy(&env, args)?;
        l.selection = selection;
        l.average.window = window;
        l.missed = missed;
        if env.kind == TaskKind::Flight && args.init_generations > 0 {
            let goal = trajopt::straight_goal(&env, 20.0);
            let topts = TrajOptOptions {
                generations: args.init_generations,
                robust_k: args.init_robust,
                seed: args.seed,
                ..TrajOptOptions::default()
            };
            let pb = bar(args.init_generations as u64, "initial trajectory");
            let r = trajopt::optimize(&env, goal, &topts, |g| {
                pb.set_message(format!("best {:.1}", g.best));
                pb.inc(1);
            })?;
            pb.finish_and_clear();
            save_trajectory(&args.out, "initial", &r)?;
            l.add_experience(&r.tuples, r.reached());
            l.fit_policy(&r.tuples, 300)?;
            l.steps += r.simulations * env.horizon as u64;
        }
        if env.kind == TaskKind::Flight && args.init_targets > 0 {
            initial_targets(&env, args, &mut l)?;
        }
        // Absolute paths so that eval and resume work from any directory.
        let mut saved = args.clone();
        if let Some(c) = &args.creature {
            saved.creature = Some(
                std::fs::canonicalize(c)
                    .with_context(|| format!("{}: cannot resolve", c.display()))?,
            );
            if let Some(k) = &args.keyframes
                && PathBuf::from(k).is_file()
            {
                saved.keyframes = Some(std::fs::canonicalize(k)?.display().to_string());
            }
        }
        write_json(&args.out.join("config.json"), &saved)?;
        checkpoint::save(&ck, &l)?;
        (args.clone(), l)
    };
    let env = train_env(&cfg)?;
    learner.symmetric = symmetric_policy(&env, &cfg)?;
    let t0 = Instant::now();
    let limit = cfg.budget_minutes.map(|m| m * 60.0);
    let total = learner.opts.max_episodes.unwrap_or(0);
    let pb = bar(total, learner.method.name());
    pb.set_position(learner.episode);
    let mut stopped_by_clock = false;
    let mut write_error = None;
    checkpoint::train(
        &mut learner,
        &env,
        Some(&ck),
        cfg.checkpoint_every,
        None,
        |l, s| {
            pb.set_position(l.episode);
            let tag = s.name();
            let last = l.curve.last().map_or(f64::NAN, |c| c.eval_return);
            pb.set_message(format!("{tag}, steps {}, eval {last:.1}", l.steps));
            // With each checkpoint the curves, the plot and the policy too, so that a long
            // run can be watched (and compared) while it goes on.
            if cfg.checkpoint_every > 0
                && l.episode.is_multiple_of(cfg.checkpoint_every)
                && let Err(e) = write_outputs(&args.out, l)
            {
                write_error = Some(e);
                return false;
            }
            if limit.is_some_and(|lim| t0.elapsed().as_secs_f64() >= lim) {
                stopped_by_clock = true;
                return false;
            }
            true
        },
    )?;
    if let Some(e) = write_error {
        return Err(e);
    }
    pb.finish_and_clear();
    write_outputs(&args.out, &learner)?;
    let finished_by = if stopped_by_clock {
        "wall-clock budget"
    } else if learner.finished {
        "no improvement"
    } else {
        "budget"
    };
    let report = TrainReport {
        method: learner.method.name().into(),
        episodes: learner.episode,
        steps: learner.steps,
        contributions: learner.contributions,
        returns_by_strategy: returns_by_strategy(&learner),
        best_eval: learner.best_eval,
        final_eval: learner.curve.last().map(|c| c.eval_return),
        selection: learner.selection,
        average_window: learner.average.window,
        retry_missed: learner.missed.probability,
        missed_kept: learner.missed.len(),
        selected: learner.selected.as_ref().map(|b| b.row),
        seconds: t0.elapsed().as_secs_f64(),
        finished_by: finished_by.into(),
    };
    write_json(&args.out.join("summary.json"), &report)?;
    if args.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        println!(
            "{}: {} episodes, {} steps, best eval {:.2} ({finished_by}); wrote {}",
            report.method,
            report.episodes,
            report.steps,
            report.best_eval,
            args.out.display()
        );
    }
    Ok(())
}

fn default_select_targets() -> usize {
    SelectionSettings::default().goals
}

fn default_retry_missed_keep() -> usize {
    100
}

/// The curriculum of `--retry-missed`, for flight only.
fn missed_targets(args: &TrainArgs, env: &Env) -> anyhow::Result<MissedTargets> {
    let p = args.retry_missed.unwrap_or(0.0);
    if p > 0.0 && env.kind != TaskKind::Flight {
        bail!("--retry-missed: only for flight to targets (--creature), not a planar --task");
    }
    MissedTargets::new(p, args.retry_missed_keep)
        .map_err(|e| anyhow::anyhow!("--retry-missed: {e}"))
}

fn default_init_target_generations() -> usize {
    10
}

fn default_init_target_holds() -> usize {
    1
}

fn default_init_epochs() -> usize {
    200
}

fn default_correction_every() -> usize {
    3
}

fn default_correction_points() -> usize {
    1
}

/// What `--init-targets` did (`initial_targets.json`).
#[derive(Serialize)]
struct InitialTargets {
    targets: usize,
    /// Offset poses per trajectory, each held an equal share of the flight.
    holds: usize,
    reached: usize,
    fell: usize,
    simulations: u64,
    /// Tuples put into the replay memory, and those π was fitted to (of them, the hindsight
    /// successes of --hindsight and the mirror images of --mirror).
    tuples: usize,
    fitted_tuples: usize,
    hindsight_tuples: usize,
    mirrored_tuples: usize,
    /// The rounds of --corrections.
    corrections: Vec<RoundSummary>,
    seconds: f64,
}

/// `--init-targets`: trajectory optimization over random targets of the task region; all
/// flights into the replay memory, π fitted to the ones that reach their targets; then the
/// rounds of `--corrections`.
fn initial_targets(env: &Env, args: &TrainArgs, l: &mut Learner) -> anyhow::Result<()> {
    let t0 = Instant::now();
    let mut rng = ChaCha8Rng::seed_from_u64(args.seed ^ 0x1a17_7a26);
    let goals: Vec<Vector3<f64>> = (0..args.init_targets)
        .map(|_| env.sample_goal(&mut rng))
        .collect();
    let topts = target_trajopt_options(env, args);
    let pb = bar(goals.len() as u64, "target trajectories");
    let mut reached = 0;
    let results = trajopt::optimize_goals(env, &goals, &topts, |_, r| {
        reached += usize::from(r.reached());
        pb.set_message(format!("{reached} reached"));
        pb.inc(1);
    })?;
    pb.finish_and_clear();
    let mirror = l.mirror(env);
    let mut success = Vec::new();
    let mut counts = ImitationCounts::default();
    for r in &results {
        counts.absorb(l, env, r, mirror.as_ref(), &mut success);
    }
    let untrained = l.policy.clone();
    l.fit_policy(&success, args.init_epochs)?;
    let simulations: u64 = results.iter().map(|r| r.simulations).sum();
    let copts = CorrectionOptions {
        every: args.correction_every,
        points: args.correction_points,
    };
    let rounds = correction_rounds(
        env,
        l,
        args.corrections,
        || {
            (0..args.init_targets)
                .map(|_| env.sample_goal(&mut rng))
                .collect()
        },
        &topts,
        &copts,
        &mut counts,
        &mut success,
        |l, success| Ok(l.fit_policy_afresh(&untrained, success, args.init_epochs)?),
    )?;
    l.steps += simulations * env.horizon as u64 + rounds_steps(&rounds, env.horizon);
    let report = InitialTargets {
        targets: goals.len(),
        holds: topts.slots.unwrap_or(1),
        reached,
        fell: results.iter().filter(|r| r.fell).count(),
        simulations: simulations + rounds.iter().map(|r| r.simulations).sum::<u64>(),
        tuples: counts.tuples,
        fitted_tuples: success.len(),
        hindsight_tuples: counts.hindsight,
        mirrored_tuples: counts.mirrored,
        corrections: rounds,
        seconds: t0.elapsed().as_secs_f64(),
    };
    eprintln!(
        "initial targets: {} of {} reached ({} simulations, {:.0} s)",
        report.reached, report.targets, report.simulations, report.seconds
    );
    write_json(&args.out.join("initial_targets.json"), &report)
}

/// Episodes between validations of a flight run without `--select-every`: π swings by up to
/// 30 points of validation success over a few hundred episodes (BENCHMARKS.md, session 29).
const FLIGHT_SELECT_EVERY: u64 = 250;

/// The model selection of `--select-every` / `--select-targets`.
fn selection_settings(args: &TrainArgs, env: &Env) -> anyhow::Result<SelectionSettings> {
    let every = args
        .select_every
        .unwrap_or(if env.kind == TaskKind::Flight {
            FLIGHT_SELECT_EVERY
        } else {
            0
        });
    if every > 0 && args.select_targets == 0 {
        bail!("--select-targets: expected at least 1 validation task");
    }
    if args.select_symmetric && every == 0 {
        bail!("--select-symmetric: a way to validate; pass --select-every N > 0 too");
    }
    if args.select_symmetric && args.symmetric {
        bail!("--select-symmetric: π of a --symmetric run flies symmetric already");
    }
    if args.select_symmetric {
        symmetric_on(env, Side::Right, "--select-symmetric")?;
    }
    Ok(SelectionSettings {
        every,
        goals: args.select_targets,
        symmetric: args.select_symmetric,
    })
}

/// The window of `--average-window`, which model selection validates.
fn average_window(args: &TrainArgs, selection: SelectionSettings) -> anyhow::Result<u64> {
    let window = args.average_window.unwrap_or(0);
    if window > 0 && selection.every == 0 {
        bail!(
            "--average-window: the average is judged by model selection; pass --select-every N > 0 too"
        );
    }
    Ok(window)
}

/// The symmetric policy of a `--symmetric` run (π's side: right), checked to have one.
pub(crate) fn symmetric_policy(
    env: &Env,
    args: &TrainArgs,
) -> anyhow::Result<Option<SymmetricPolicy>> {
    if !args.symmetric {
        return Ok(None);
    }
    Ok(Some(symmetric_on(env, Side::Right, "--symmetric")?))
}

/// The symmetric policy of `env` with π's `side`, or why `flag` cannot have one.
fn symmetric_on(env: &Env, side: Side, flag: &str) -> anyhow::Result<SymmetricPolicy> {
    if env.kind != TaskKind::Flight || env.obstacles.is_some() {
        bail!("{flag}: only for flight to targets without obstacles");
    }
    SymmetricPolicy::new(env, side).map_err(|e| anyhow::anyhow!("{flag}: {e}"))
}

/// The optimizer of `--init-targets` (and of the corrections): CMA-ES over
/// `--init-target-holds` offsets held in turn, `--init-target-generations` × 8.
pub(crate) fn target_trajopt_options(env: &Env, args: &TrainArgs) -> TrajOptOptions {
    let pieces = args.init_target_holds.clamp(1, env.horizon.max(1));
    TrajOptOptions {
        generations: args.init_target_generations.max(1),
        robust_k: 0,
        slots: Some(pieces),
        hold: env.horizon.div_ceil(pieces),
        seed: args.seed,
        ..TrajOptOptions::default()
    }
}

pub(crate) fn write_outputs(dir: &Path, l: &Learner) -> anyhow::Result<()> {
    let csv = rl::curve::to_csv(&l.curve);
    skeleton::atomic::write_atomic(&dir.join("curve.csv"), csv.as_bytes())?;
    let mut csv =
        String::from("episode,steps,strategy,simulated,kept,kept_return,simulated_return\n");
    for r in &l.iterations {
        csv.push_str(&format!(
            "{},{},{},{},{},{},{}\n",
            r.episode,
            r.steps,
            r.strategy.name(),
            r.simulated,
            r.kept,
            r.kept_return,
            r.simulated_return
        ));
    }
    skeleton::atomic::write_atomic(&dir.join("iterations.csv"), csv.as_bytes())?;
    let series = vec![Series {
        points: l
            .curve
            .iter()
            .map(|c| (c.steps as f64, c.eval_return))
            .collect(),
        color: PALETTE[0],
        label: l.method.name().into(),
    }];
    write_png(&dir.join("curve.png"), &series).map_err(anyhow::Error::msg)?;
    skeleton::atomic::write_atomic(&dir.join("policy.bin"), &l.policy.to_bytes())?;
    if !l.selections.is_empty() {
        write_selection(dir, l)?;
    }
    Ok(())
}

/// Model selection's outputs: `validation.csv` (one row per validation), `validation.png`
/// (success rate against simulated steps) and the kept π as `selected_policy.bin`.
fn write_selection(dir: &Path, l: &Learner) -> anyhow::Result<()> {
    let mut csv = String::from("episode,steps,success_rate,mean_return,selected,flown\n");
    let chosen = l.selected.as_ref().map(|b| b.row);
    for r in &l.selections {
        csv.push_str(&format!(
            "{},{},{},{},{},{}\n",
            r.episode,
            r.steps,
            r.success_rate,
            r.mean_return,
            u8::from(chosen == Some(*r)),
            r.flown.name()
        ));
    }
    skeleton::atomic::write_atomic(&dir.join("validation.csv"), csv.as_bytes())?;
    let success = |averaged: bool| -> Vec<(f64, f64)> {
        (l.selections.iter())
            .filter(|r| r.flown.averaged() == averaged)
            .map(|r| (r.steps as f64, 100.0 * r.success_rate))
            .collect()
    };
    let mut series = vec![Series {
        points: success(false),
        color: PALETTE[0],
        label: "validation success (%) vs steps".into(),
    }];
    let averaged = success(true);
    if !averaged.is_empty() {
        series.push(Series {
            points: averaged,
            color: PALETTE[2],
            label: format!("policy averaged over {} episodes", l.average.window),
        });
    }
    if let Some(best) = &l.selected {
        let x = best.row.steps as f64;
        series.push(Series {
            points: vec![(x, 0.0), (x, 100.0)],
            color: PALETTE[1],
            label: format!(
                "kept: episode {}, {}",
                best.row.episode,
                best.row.flown.name()
            ),
        });
    }
    write_png(&dir.join("validation.png"), &series).map_err(anyhow::Error::msg)?;
    if let Some(policy) = l.selected_policy() {
        skeleton::atomic::write_atomic(&dir.join("selected_policy.bin"), &policy.to_bytes())?;
    }
    Ok(())
}

/// What `flight eval --symmetric` flew.
#[derive(Serialize)]
struct SymmetryReport {
    side: Side,
    /// With `auto`: the validation targets' success rates flown left and right.
    #[serde(skip_serializing_if = "Option::is_none")]
    validation_success: Option<[f64; 2]>,
}

#[derive(Serialize)]
struct EvalReport {
    targets: usize,
    success_rate: f64,
    mean_final_distance: f64,
    mean_min_distance: f64,
    falls: usize,
    mean_return: f64,
    /// Flight: indices (in draw order) of the targets not reached within the radius.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    missed_targets: Vec<usize>,
    #[serde(skip_serializing_if = "Option::is_none")]
    symmetric: Option<SymmetryReport>,
    policy: PolicyChoice,
    /// With the selected π: the validation that kept it.
    #[serde(skip_serializing_if = "Option::is_none")]
    selected: Option<SelectionRow>,
}

/// The π `flight eval` flies ([`EvalArgs::policy`]), and with the selected one the validation
/// that kept it.
fn flown_policy(
    l: &Learner,
    choice: Option<PolicyChoice>,
    run_dir: &Path,
) -> anyhow::Result<(Mlp, PolicyChoice, Option<SelectionRow>)> {
    let selected = l.selected_policy().zip(l.selected.as_ref().map(|b| b.row));
    match (choice, selected) {
        (Some(PolicyChoice::Final), _) | (None, None) => {
            Ok((l.policy.clone(), PolicyChoice::Final, None))
        }
        (Some(PolicyChoice::Averaged), _) => match l.averaged_policy() {
            Some(p) => Ok((p, PolicyChoice::Averaged, None)),
            None => bail!(
                "--policy averaged: {} keeps no average of π (train with --average-window)",
                run_dir.display()
            ),
        },
        (_, Some((p, row))) => Ok((p, PolicyChoice::Selected, Some(row))),
        (Some(PolicyChoice::Selected), None) => bail!(
            "--policy selected: {} was trained without model selection (--select-every)",
            run_dir.display()
        ),
    }
}

/// `choreo flight eval`.
pub fn eval(args: &EvalArgs) -> anyhow::Result<()> {
    let cfg = load_config(&args.run_dir)?;
    let l = checkpoint::load(&args.run_dir.join("checkpoint.bin"))?;
    let env = train_env(&cfg)?;
    let mut rng = ChaCha8Rng::seed_from_u64(args.seed);
    let goals: Vec<Vector3<f64>> = (0..args.targets)
        .map(|_| env.sample_goal(&mut rng))
        .collect();
    let (policy, which, selected) = flown_policy(&l, args.policy, &args.run_dir)?;
    // A --symmetric run is flown as it was trained, and a selected π the way it was kept,
    // unless a side is asked for.
    let symmetry = match (args.symmetric, selected.and_then(|r| r.flown.side())) {
        (None, Some(side)) => Some((symmetric_on(&env, side, "--symmetric")?, None)),
        (None, _) => symmetric_policy(&env, &cfg)?.map(|sym| (sym, None)),
        (Some(choice), _) => Some(symmetric_side(&policy, &env, args, choice)?),
    };
    let actor = Actor {
        policy: &policy,
        symmetric: symmetry.as_ref().map(|(sym, _)| sym),
    };
    let episodes = evaluation_episodes(actor, &env, &goals);
    let s = EvalSummary::of(&episodes, args.radius, env.kind == TaskKind::Flight);
    if let Some(path) = &args.plot {
        write_png(path, &flights_from_above(&goals, &episodes, args.radius))
            .map_err(anyhow::Error::msg)?;
    }
    let r = EvalReport {
        targets: s.episodes,
        success_rate: s.success_rate,
        mean_final_distance: s.mean_final_distance,
        mean_min_distance: s.mean_min_distance,
        falls: s.falls,
        mean_return: s.mean_return,
        missed_targets: if env.kind == TaskKind::Flight {
            (episodes.iter().enumerate())
                .filter(|(_, e)| e.min_distance > args.radius)
                .map(|(i, _)| i)
                .collect()
        } else {
            Vec::new()
        },
        symmetric: symmetry.map(|(sym, validation_success)| SymmetryReport {
            side: sym.side,
            validation_success,
        }),
        policy: which,
        selected,
    };
    if args.json {
        println!("{}", serde_json::to_string_pretty(&r)?);
    } else {
        let flown = match &r.selected {
            Some(b) => format!("; π kept at episode {}", b.episode),
            None => String::new(),
        };
        println!(
            "{} targets: success {:.0}% (within {} m), mean final distance {:.2} m, falls {}{flown}",
            r.targets,
            100.0 * r.success_rate,
            args.radius,
            r.mean_final_distance,
            r.falls
        );
    }
    Ok(())
}

/// The symmetric policy of `--symmetric`; with `auto`, the side whose flights reach more of
/// `args.targets` validation targets (success rates left and right).
fn symmetric_side(
    policy: &Mlp,
    env: &Env,
    args: &EvalArgs,
    choice: SymmetricChoice,
) -> anyhow::Result<(SymmetricPolicy, Option<[f64; 2]>)> {
    let of = |side| symmetric_on(env, side, "--symmetric");
    match choice {
        SymmetricChoice::Left => Ok((of(Side::Left)?, None)),
        SymmetricChoice::Right => Ok((of(Side::Right)?, None)),
        SymmetricChoice::Auto => {
            let mut rng = ChaCha8Rng::seed_from_u64(args.seed);
            rng.set_stream(1);
            let goals: Vec<Vector3<f64>> = (0..args.targets)
                .map(|_| env.sample_goal(&mut rng))
                .collect();
            let rate = |sym: &SymmetricPolicy| {
                let actor = Actor {
                    policy,
                    symmetric: Some(sym),
                };
                let episodes = evaluation_episodes(actor, env, &goals);
                EvalSummary::of(&episodes, args.radius, true).success_rate
            };
            let (left, right) = (of(Side::Left)?, of(Side::Right)?);
            let rates = [rate(&left), rate(&right)];
            let best = if rates[1] > rates[0] { right } else { left };
            Ok((best, Some(rates)))
        }
    }
}

/// Top view (x, z) of evaluation flights: each root path and a cross on its target, coloured
/// by outcome (reached, missed, fell).
fn flights_from_above(goals: &[Vector3<f64>], episodes: &[Episode], radius: f64) -> Vec<Series> {
    let outcomes = [
        ("reached", PALETTE[0]),
        ("missed", PALETTE[1]),
        ("fell", PALETTE[3]),
    ];
    let mut labelled = [false; 3];
    let mut out = Vec::new();
    for (g, e) in goals.iter().zip(episodes) {
        // Reached as `EvalSummary::success_rate` counts it, whatever followed.
        let k = if e.min_distance <= radius {
            0
        } else if e.fell {
            2
        } else {
            1
        };
        let (name, color) = outcomes[k];
        let label = if std::mem::replace(&mut labelled[k], true) {
            String::new()
        } else {
            name.to_string()
        };
        out.push(Series {
            points: e.root_path().iter().map(|p| (p[0], p[2])).collect(),
            color,
            label,
        });
        out.extend(cross(g.x, g.z, 0.4, color));
    }
    out
}

#[derive(Serialize)]
struct MethodCurve {
    method: String,
    seeds: usize,
    /// The common step grid, and the mean over seeds of each run's evaluation return there.
    steps: Vec<f64>,
    mean_return: Vec<f64>,
    /// Trailing mean of `mean_return` over the comparison window.
    smoothed_return: Vec<f64>,
    /// Last point of `smoothed_return`.
    final_return: f64,
}

#[derive(Serialize)]
struct CompareReport {
    methods: Vec<MethodCurve>,
    /// Evaluation points in each trailing mean.
    window: usize,
    /// For each evolutionary method: simulated steps at which its smoothed mean curve first
    /// reaches the final return of its base method, and that as a fraction of the base's steps.
    steps_to_base_final: Vec<(String, Option<f64>, Option<f64>)>,
}

/// A run's method and learning curve: from its checkpoint, or, where the checkpoint is of
/// another build's format, from the `curve.csv` and `config.json` it wrote when it ended
/// (curves keep their meaning across formats).
fn run_curve(dir: &Path) -> anyhow::Result<(Method, Vec<rl::dql::CurveRow>)> {
    match checkpoint::load(&dir.join("checkpoint.bin")) {
        Ok(l) => Ok((l.method, l.curve)),
        Err(checkpoint::CheckpointError::Version { .. }) => {
            let cfg = dir.join("config.json");
            let text = std::fs::read_to_string(&cfg)
                .with_context(|| format!("{}: cannot read run settings", cfg.display()))?;
            let value: serde_json::Value = serde_json::from_str(&text)
                .with_context(|| format!("{}: not a run settings file", cfg.display()))?;
            let method = value["method"]
                .as_str()
                .and_then(Method::parse)
                .with_context(|| format!("{}: expected a \"method\" name", cfg.display()))?;
            let path = dir.join("curve.csv");
            let text = std::fs::read_to_string(&path)
                .with_context(|| format!("{}: cannot read the learning curve", path.display()))?;
            let rows = rl::curve::parse_csv(&text)
                .map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
            Ok((method, rows))
        }
        Err(e) => Err(e.into()),
    }
}

/// `choreo flight compare`: mean curves per method and steps to reach the base's final return.
pub fn compare(args: &CompareArgs) -> anyhow::Result<()> {
    if args.window == 0 || args.points == 0 {
        bail!("--window and --points: expected at least 1 point");
    }
    let mut by_method: std::collections::BTreeMap<String, Vec<Vec<(f64, f64)>>> =
        Default::default();
    for dir in &args.runs {
        let (method, curve) = run_curve(dir)?;
        if curve.is_empty() {
            bail!("{}: the run has no evaluations yet", dir.display());
        }
        by_method
            .entry(method.name().to_string())
            .or_default()
            .push(
                curve
                    .iter()
                    .map(|c| (c.steps as f64, c.eval_return))
                    .collect(),
            );
    }
    // One step grid for all runs, up to the shortest run's last evaluation, so that the
    // methods are compared at equal simulation budgets (evolutionary iterations simulate
    // many episodes, so their evaluations are fewer and further apart).
    let last = by_method
        .values()
        .flatten()
        .filter_map(|r| r.last().map(|p| p.0))
        .fold(f64::INFINITY, f64::min);
    let steps: Vec<f64> = (1..=args.points)
        .map(|k| last * k as f64 / args.points as f64)
        .collect();
    let mut methods = Vec::new();
    for (m, runs) in &by_method {
        let k = runs.len() as f64;
        let mean: Vec<f64> = steps
            .iter()
            .map(|&x| runs.iter().map(|r| interpolate(r, x)).sum::<f64>() / k)
            .collect();
        let smoothed = trailing_mean(&mean, args.window);
        methods.push(MethodCurve {
            method: m.clone(),
            seeds: runs.len(),
            final_return: smoothed.last().copied().unwrap_or(f64::NAN),
            steps: steps.clone(),
            mean_return: mean,
            smoothed_return: smoothed,
        });
    }
    let mut reach = Vec::new();
    for (evo, base) in [("evo-cacla", "cacla"), ("evo-ddpg", "ddpg")] {
        let (Some(e), Some(b)) = (
            methods.iter().find(|m| m.method == evo),
            methods.iter().find(|m| m.method == base),
        ) else {
            continue;
        };
        let hit = e
            .steps
            .iter()
            .zip(&e.smoothed_return)
            .find(|(_, r)| **r >= b.final_return)
            .map(|(s, _)| *s);
        let base_steps = b.steps.last().copied();
        let frac = match (hit, base_steps) {
            (Some(h), Some(bs)) if bs > 0.0 => Some(h / bs),
            _ => None,
        };
        reach.push((evo.to_string(), hit, frac));
    }
    let order = ["cacla", "evo-cacla", "ddpg", "evo-ddpg"];
    let series: Vec<Series> = methods
        .iter()
        .map(|m| Series {
            points: m
                .steps
                .iter()
                .copied()
                .zip(m.mean_return.iter().copied())
                .collect(),
            color: PALETTE[order.iter().position(|o| *o == m.method).unwrap_or(4)],
            label: format!("{} ({} seeds)", m.method, m.seeds),
        })
        .collect();
    write_png(&args.out, &series).map_err(anyhow::Error::msg)?;
    let report = CompareReport {
        methods,
        window: args.window,
        steps_to_base_final: reach,
    };
    if args.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        for m in &report.methods {
            println!(
                "{}: {} seeds, final return {:.2} (mean of the last {} grid points)",
                m.method, m.seeds, m.final_return, report.window
            );
        }
        for (m, s, f) in &report.steps_to_base_final {
            println!("{m}: reaches the base's final return at {s:?} steps ({f:?} of the base's)");
        }
    }
    Ok(())
}

/// A curve of (steps, return) points, sorted by steps, linearly interpolated at `x` (held at
/// its first and last values outside them).
fn interpolate(curve: &[(f64, f64)], x: f64) -> f64 {
    let i = curve.partition_point(|p| p.0 < x);
    match (i.checked_sub(1).and_then(|j| curve.get(j)), curve.get(i)) {
        (Some(a), Some(b)) if b.0 > a.0 => a.1 + (b.1 - a.1) * (x - a.0) / (b.0 - a.0),
        (_, Some(b)) => b.1,
        (Some(a), None) => a.1,
        (None, None) => f64::NAN,
    }
}

/// Mean of each point and the `window − 1` before it (fewer at the start).
fn trailing_mean(xs: &[f64], window: usize) -> Vec<f64> {
    (0..xs.len())
        .map(|i| {
            let w = &xs[(i + 1).saturating_sub(window.max(1))..=i];
            w.iter().sum::<f64>() / w.len() as f64
        })
        .collect()
}

/// `choreo bench mlp`: forward + MSE + backward + Adam on the 60→64→64→34 tanh net.
pub fn bench_mlp(args: &BenchMlpArgs) -> anyhow::Result<()> {
    if args.batch == 0 || args.iters == 0 || args.repeats == 0 {
        bail!("--batch, --iters and --repeats must be ≥ 1");
    }
    let isa = crate::bench_step::isa(args.isa.as_deref())?;
    let b = args.batch;
    let (mut net, x, t) = rl::mlp::benchmark_problem(b)?;
    let mut adam = Adam::new(net.n_params(), 1e-4);
    let (mut ws, mut d, mut g) = (Workspace::with_isa(isa), Vec::new(), Vec::new());
    let mut step = |net: &mut Mlp| -> anyhow::Result<()> {
        net.forward(&x, b, &mut ws)?;
        Mlp::mse_grad(&ws, &t, &mut d)?;
        net.backward(&mut ws, &d, &mut g, None)?;
        adam.step_on(isa, &mut net.params, &g)?;
        Ok(())
    };
    let sec = crate::bench_step::median_seconds(args.iters, args.repeats, || step(&mut net))?;
    let flops =
        2.0 * b as f64 * (2 * net.macs_per_sample() + net.backward_input_macs_per_sample()) as f64;
    crate::bench_step::StepReport::new(
        b,
        net.n_params(),
        "tanh 60-64-64-34 (linear output)",
        sec,
        flops,
        isa,
    )
    .print(args.json)
}

#[cfg(test)]
mod tests {
    use super::{interpolate, trailing_mean};

    #[test]
    fn trailing_means_average_the_window_before_each_point() {
        assert_eq!(
            trailing_mean(&[1.0, 3.0, 5.0, 7.0], 2),
            vec![1.0, 2.0, 4.0, 6.0]
        );
        assert_eq!(trailing_mean(&[1.0, 3.0], 1), vec![1.0, 3.0]);
        assert_eq!(trailing_mean(&[2.0, 4.0, 9.0], 5), vec![2.0, 3.0, 5.0]);
        assert!(trailing_mean(&[], 5).is_empty());
    }

    #[test]
    fn curves_interpolate_between_evaluations_and_hold_outside() {
        let c = [(100.0, 1.0), (300.0, 5.0), (400.0, 5.0)];
        assert_eq!(interpolate(&c, 200.0), 3.0);
        assert_eq!(interpolate(&c, 300.0), 5.0);
        assert_eq!(interpolate(&c, 50.0), 1.0);
        assert_eq!(interpolate(&c, 900.0), 5.0);
        assert!(interpolate(&[], 1.0).is_nan());
    }
}
