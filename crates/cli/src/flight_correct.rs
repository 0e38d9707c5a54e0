//! Rounds of corrections of a flight policy by the trajectory optimizer (DAgger-style,
//! `rl::correction`): after `--init-targets` in `choreo flight train --corrections N`, and on a
//! trained run by `choreo flight correct RUN_DIR`.

use crate::flight_rl::{bar, load_config, target_trajopt_options, train_env, write_json};
use anyhow::{Context, bail};
use nalgebra::Vector3;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rl::checkpoint;
use rl::correction::{self, CorrectionOptions, RoundSummary};
use rl::dql::Learner;
use rl::env::{Env, TaskKind};
use rl::replay::Transition;
use rl::trajopt::{self, TrajOptOptions};
use serde::Serialize;
use std::path::PathBuf;
use std::time::Instant;

/// Arguments of `choreo flight correct`.
#[derive(Debug, Clone, clap::Args)]
pub struct CorrectArgs {
    /// A flight run directory written by `choreo flight train --imitate-success`.
    pub run_dir: PathBuf,
    /// Rounds of corrections: π flies to --targets fresh targets, the optimizer of the run's
    /// --init-targets flies on from a state of each miss (the run's --correction-every and
    /// --correction-points), the continuations that reach their targets join the memory of
    /// successes, and π imitates that memory for --epochs passes.
    #[arg(long, default_value_t = 1)]
    pub rounds: usize,
    /// Fresh targets per round.
    #[arg(long, default_value_t = 300)]
    pub targets: usize,
    /// Passes of imitation over the memory of successes after each round (0 = none: the
    /// resumed training's imitation updates take them up).
    #[arg(long, default_value_t = 20)]
    pub epochs: usize,
    /// Times each successful continuation's tuples go into the memory of successes (its
    /// weight in π's imitation against the run's own successes).
    #[arg(long, default_value_t = 1)]
    pub weight: usize,
    /// Seed of the targets and the optimizer (default: the run's seed); mixed with the
    /// run's simulated steps, so corrections at different points of a run (a second call
    /// included) draw different targets.
    #[arg(long)]
    pub seed: Option<u64>,
    #[arg(long)]
    pub json: bool,
}

/// Tuples optimized flights gave the learner ([`ImitationCounts::absorb`]).
#[derive(Default)]
pub(crate) struct ImitationCounts {
    pub tuples: usize,
    pub hindsight: usize,
    pub mirrored: usize,
}

impl ImitationCounts {
    /// Puts `r` into the replay memory, and into `success` (what π is fitted to) if it reached
    /// its target, with its hindsight successes and mirror images.
    pub fn absorb(
        &mut self,
        l: &mut Learner,
        env: &Env,
        r: &trajopt::TrajOptResult,
        mirror: Option<&rl::mirror::Mirror>,
        success: &mut Vec<Transition>,
    ) {
        self.tuples += r.tuples.len();
        l.add_experience(&r.tuples, r.reached());
        if r.reached() {
            success.extend_from_slice(&r.tuples);
        }
        let extras = l.add_imitation_extras(env, &r.flight(), mirror);
        self.hindsight += extras.hindsight;
        self.mirrored += extras.mirrored;
        success.extend(extras.tuples);
    }
}

/// `rounds` rounds of corrections of `l.policy`: each draws its targets by `draw`, corrects
/// π's misses ([`correction::correct`], optimizer seeds `topts.seed + (round + 1) · 2³²`),
/// absorbs the continuations and calls `refit` with every success so far. Each round is
/// reported on stderr as it ends.
#[allow(clippy::too_many_arguments)]
pub(crate) fn correction_rounds(
    env: &Env,
    l: &mut Learner,
    rounds: usize,
    mut draw: impl FnMut() -> Vec<Vector3<f64>>,
    topts: &TrajOptOptions,
    copts: &CorrectionOptions,
    counts: &mut ImitationCounts,
    success: &mut Vec<Transition>,
    mut refit: impl FnMut(&mut Learner, &[Transition]) -> anyhow::Result<()>,
) -> anyhow::Result<Vec<RoundSummary>> {
    let mirror = l.mirror(env);
    let mut summaries = Vec::with_capacity(rounds);
    for round in 0..rounds {
        let goals = draw();
        let round_topts = TrajOptOptions {
            seed: topts.seed.wrapping_add(((round as u64) + 1) << 32),
            ..topts.clone()
        };
        let pb = bar(0, &format!("corrections, round {}", round + 1));
        let corrected = correction::correct(
            env,
            l.actor(),
            &goals,
            &round_topts,
            copts,
            |n, k, total| {
                pb.set_length(total as u64);
                pb.set_message(format!("{k} reached"));
                pb.set_position(n as u64);
            },
        )?;
        pb.finish_and_clear();
        for r in &corrected.corrections {
            counts.absorb(l, env, r, mirror.as_ref(), success);
        }
        refit(l, success)?;
        let summary = corrected.summary();
        eprintln!(
            "corrections, round {}: π reached {} of {} targets ({} falls); {} of {} restarts reached",
            round + 1,
            summary.policy_reached,
            summary.targets,
            summary.policy_fell,
            summary.corrected,
            summary.corrections
        );
        summaries.push(summary);
    }
    Ok(summaries)
}

/// Simulated control steps of `rounds`: optimizer rollouts of `horizon` steps and π's flights.
pub(crate) fn rounds_steps(rounds: &[RoundSummary], horizon: usize) -> u64 {
    rounds
        .iter()
        .map(|r| r.simulations * horizon as u64 + r.policy_steps)
        .sum()
}

/// What `choreo flight correct` did (`corrections_<episode>_<steps>.json`, with the run's
/// episode count and simulated steps afterwards).
#[derive(Serialize)]
struct CorrectReport {
    /// The run's episode count when the corrections ran.
    episode: u64,
    rounds: Vec<RoundSummary>,
    /// Continuation tuples put into the replay memory, and the successes among them (with
    /// their hindsight successes and mirror images), each --weight times in the memory of
    /// successes.
    tuples: usize,
    success_tuples: usize,
    weight: usize,
    /// The memory of successes afterwards, and the minibatches π imitated from it.
    successes_memory: usize,
    imitation_minibatches: usize,
    /// The run's simulated control steps afterwards (the rounds' counted in).
    steps: u64,
    /// With model selection: the corrected π's validation.
    #[serde(skip_serializing_if = "Option::is_none")]
    validation: Option<rl::selection::SelectionRow>,
    seconds: f64,
}

/// `choreo flight correct`.
pub fn correct(args: &CorrectArgs) -> anyhow::Result<()> {
    let t0 = Instant::now();
    let cfg = load_config(&args.run_dir)?;
    let ck = args.run_dir.join("checkpoint.bin");
    let mut l = checkpoint::load(&ck)?;
    let env = train_env(&cfg)?;
    l.symmetric = crate::flight_rl::symmetric_policy(&env, &cfg)?;
    if env.kind != TaskKind::Flight {
        bail!(
            "{}: corrections are for flight to targets (--creature), not a planar --task",
            args.run_dir.display()
        );
    }
    if !l.opts.imitate_success {
        bail!(
            "{}: the run was trained without --imitate-success, so π would never learn the corrections",
            args.run_dir.display()
        );
    }
    if args.rounds == 0 || args.targets == 0 {
        bail!("--rounds and --targets: expected at least one round of at least one target");
    }
    if args.weight == 0 {
        bail!("--weight: expected at least 1 (each success once)");
    }
    let seed = args.seed.unwrap_or(cfg.seed);
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0xc0_44ec7 ^ l.steps.rotate_left(17));
    let topts = TrajOptOptions {
        seed: seed ^ l.steps.rotate_left(29),
        ..target_trajopt_options(&env, &cfg)
    };
    let copts = CorrectionOptions {
        every: cfg.correction_every,
        points: cfg.correction_points,
    };
    let mut counts = ImitationCounts::default();
    let mut success = Vec::new();
    let mut minibatches = 0;
    let mut weighted = 0;
    let mut imitation_rng = ChaCha8Rng::seed_from_u64(seed ^ 0x0141_7a7e ^ l.steps);
    let rounds = correction_rounds(
        &env,
        &mut l,
        args.rounds,
        || {
            (0..args.targets)
                .map(|_| env.sample_goal(&mut rng))
                .collect()
        },
        &topts,
        &copts,
        &mut counts,
        &mut success,
        |l, success| {
            let new = success.get(weighted..).unwrap_or(&[]);
            for _ in 1..args.weight {
                l.add_successes(new);
            }
            weighted = success.len();
            minibatches += l.imitate_successes(args.epochs, &mut imitation_rng)?;
            Ok(())
        },
    )?;
    l.steps += rounds_steps(&rounds, env.horizon);
    // The corrected π competes with the kept one.
    let validation = (l.selection.every > 0).then(|| l.select(&env));
    checkpoint::save(&ck, &l)?;
    crate::flight_rl::write_outputs(&args.run_dir, &l)?;
    let report = CorrectReport {
        episode: l.episode,
        rounds,
        tuples: counts.tuples,
        success_tuples: success.len(),
        weight: args.weight,
        successes_memory: l.successes.len(),
        imitation_minibatches: minibatches,
        steps: l.steps,
        validation,
        seconds: t0.elapsed().as_secs_f64(),
    };
    let path = args.run_dir.join(format!(
        "corrections_{}_{}.json",
        report.episode, report.steps
    ));
    write_json(&path, &report).with_context(|| format!("{}: cannot write", path.display()))?;
    if args.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        println!(
            "{} rounds at episode {}: {} success tuples added, memory of successes {}; wrote {}",
            report.rounds.len(),
            report.episode,
            report.success_tuples,
            report.successes_memory,
            path.display()
        );
    }
    Ok(())
}
