//! Model selection: "stop on no improvement" (§5.3.3) with the best policy kept. A learner's π
//! swings from one evaluation to the next, so the π a run ends with is seldom its best. Every
//! [`SelectionSettings::every`] episodes π flies a fixed set of validation tasks, drawn from the
//! run's seed apart from the learning curve's evaluation tasks and from `flight eval`'s, and the
//! best π so far is kept with its scores. With [`PolicyAverage`], the running average of π's
//! weights is validated beside π and may be the one kept.

use crate::dql::{Actor, EvalSummary, Learner, evaluation_episodes};
use crate::env::{Env, TaskKind};
use crate::mirror::{Side, SymmetricPolicy};
use crate::mlp::Mlp;
use nalgebra::Vector3;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// Success radius of the validation flights (m), as in `flight eval`.
pub const SELECTION_RADIUS: f64 = 2.0;

/// When π is validated, and on how many tasks.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct SelectionSettings {
    /// Episodes between validations (0 = no model selection).
    pub every: u64,
    pub goals: usize,
    /// Flight without obstacles, π not trained symmetric: also validate π flown symmetric with
    /// each side's actions ([`SymmetricPolicy`]), and keep the best π with the best of the
    /// three ways.
    pub symmetric: bool,
}

impl Default for SelectionSettings {
    fn default() -> Self {
        SelectionSettings {
            every: 0,
            goals: 100,
            symmetric: false,
        }
    }
}

/// Which π flew a validation, and how. The averaged variants come last so that rows written
/// before them decode unchanged.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Flown {
    /// π as the run acts ([`Learner::actor`]).
    AsTrained,
    /// π made symmetric with this side's actions.
    Symmetric(Side),
    /// The average of π's weights ([`PolicyAverage`]), flown as the run acts.
    Averaged,
    /// The average made symmetric with this side's actions.
    AveragedSymmetric(Side),
}

impl Flown {
    /// Short name for tables: `as-trained`, `symmetric-left`, `averaged-symmetric-right`, ….
    pub fn name(self) -> &'static str {
        match self {
            Flown::AsTrained => "as-trained",
            Flown::Symmetric(Side::Left) => "symmetric-left",
            Flown::Symmetric(Side::Right) => "symmetric-right",
            Flown::Averaged => "averaged",
            Flown::AveragedSymmetric(Side::Left) => "averaged-symmetric-left",
            Flown::AveragedSymmetric(Side::Right) => "averaged-symmetric-right",
        }
    }

    /// The side whose actions a symmetric way flies with.
    pub fn side(self) -> Option<Side> {
        match self {
            Flown::Symmetric(side) | Flown::AveragedSymmetric(side) => Some(side),
            Flown::AsTrained | Flown::Averaged => None,
        }
    }

    /// Whether the averaged π flew.
    pub fn averaged(self) -> bool {
        matches!(self, Flown::Averaged | Flown::AveragedSymmetric(_))
    }

    fn of(averaged: bool, side: Option<Side>) -> Flown {
        match (averaged, side) {
            (false, None) => Flown::AsTrained,
            (false, Some(side)) => Flown::Symmetric(side),
            (true, None) => Flown::Averaged,
            (true, Some(side)) => Flown::AveragedSymmetric(side),
        }
    }
}

/// The exponential moving average of π's weights over the episodes (Polyak & Juditsky 1992;
/// Nikishin et al. 2018 average deep RL policies so), validated beside π: π's success swings
/// by up to 30 points from one validation to the next, and the average smooths that walk.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct PolicyAverage {
    /// Episodes the average spans: each episode moves it 1/window of the way to π (0 = none).
    pub window: u64,
    /// The averaged weights; empty until the first episode after a start or a reset.
    pub params: Vec<f32>,
}

impl PolicyAverage {
    /// Moves the average 1/window of the way to `params`; it starts at the first `params`.
    pub fn absorb(&mut self, params: &[f32]) {
        if self.window == 0 {
            return;
        }
        if self.params.len() != params.len() {
            self.params = params.to_vec();
            return;
        }
        let rate = 1.0 / self.window as f32;
        for (a, p) in self.params.iter_mut().zip(params) {
            *a += rate * (p - *a);
        }
    }

    /// Forgets the average (π was replaced wholesale, by a fit); the next episode restarts it.
    pub fn reset(&mut self) {
        self.params.clear();
    }
}

/// One validation of π: the best of the ways it flew ([`SelectionSettings::symmetric`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SelectionRow {
    pub episode: u64,
    pub steps: u64,
    pub flown: Flown,
    /// Flight: share of the validation targets reached within [`SELECTION_RADIUS`].
    pub success_rate: f64,
    pub mean_return: f64,
}

impl SelectionRow {
    /// Whether this validation beats `other`: more successes, then a higher mean return.
    pub fn beats(&self, other: &SelectionRow) -> bool {
        (self.success_rate, self.mean_return) > (other.success_rate, other.mean_return)
    }
}

/// The best π of the validations so far: its parameters and the validation that chose it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SelectedPolicy {
    pub row: SelectionRow,
    pub params: Vec<f32>,
}

impl Learner {
    /// The run's validation tasks: `select_goals` draws from the seed's own stream.
    pub fn validation_goals(&self, env: &Env) -> Vec<Vector3<f64>> {
        let mut rng = ChaCha8Rng::seed_from_u64(self.seed ^ 0x5e1e_c7ed);
        rng.set_stream(2);
        (0..self.selection.goals)
            .map(|_| env.sample_goal(&mut rng))
            .collect()
    }

    /// Flies π, and its average when there is one, to the validation tasks in each way
    /// [`SelectionSettings`] asks for; records each network's best way and keeps the better of
    /// them when it beats the best so far. Returns the better row.
    pub fn select(&mut self, env: &Env) -> SelectionRow {
        let goals = self.validation_goals(env);
        let mut best = (self.best_way(env, &goals, &self.policy, false), None);
        self.selections.push(best.0);
        if let Some(average) = self.averaged_policy() {
            let row = self.best_way(env, &goals, &average, true);
            self.selections.push(row);
            if row.beats(&best.0) {
                best = (row, Some(average.params));
            }
        }
        let (row, params) = best;
        if self.selected.as_ref().is_none_or(|b| row.beats(&b.row)) {
            self.selected = Some(SelectedPolicy {
                row,
                params: params.unwrap_or_else(|| self.policy.params.clone()),
            });
        }
        row
    }

    /// `policy`'s validation in the best of the ways [`SelectionSettings`] asks for.
    fn best_way(
        &self,
        env: &Env,
        goals: &[Vector3<f64>],
        policy: &Mlp,
        averaged: bool,
    ) -> SelectionRow {
        let mut row = self.validation(env, goals, policy, averaged, None);
        let mirrorable = env.kind == TaskKind::Flight && env.obstacles.is_none();
        if self.selection.symmetric && mirrorable && self.symmetric.is_none() {
            for side in [Side::Left, Side::Right] {
                if let Ok(sym) = SymmetricPolicy::new(env, side) {
                    let r = self.validation(env, goals, policy, averaged, Some(&sym));
                    if r.beats(&row) {
                        row = r;
                    }
                }
            }
        }
        row
    }

    /// `policy`'s flights to `goals`, made symmetric by `sym` when given, else as the run
    /// acts.
    fn validation(
        &self,
        env: &Env,
        goals: &[Vector3<f64>],
        policy: &Mlp,
        averaged: bool,
        sym: Option<&SymmetricPolicy>,
    ) -> SelectionRow {
        let actor = Actor {
            policy,
            symmetric: sym.or(self.symmetric.as_ref()),
        };
        let episodes = evaluation_episodes(actor, env, goals);
        let s = EvalSummary::of(&episodes, SELECTION_RADIUS, env.kind == TaskKind::Flight);
        SelectionRow {
            episode: self.episode,
            steps: self.steps,
            flown: Flown::of(averaged, sym.map(|s| s.side)),
            success_rate: s.success_rate,
            mean_return: s.mean_return,
        }
    }

    /// π's running average as a network; `None` without one.
    pub fn averaged_policy(&self) -> Option<Mlp> {
        self.policy_with(&self.average.params)
    }

    fn policy_with(&self, params: &[f32]) -> Option<Mlp> {
        if params.is_empty() || params.len() != self.policy.params.len() {
            return None;
        }
        let mut policy = self.policy.clone();
        policy.params.copy_from_slice(params);
        Some(policy)
    }

    /// Whether a validation is due after the episode just counted.
    pub fn selection_due(&self) -> bool {
        self.selection.every > 0 && self.episode.is_multiple_of(self.selection.every)
    }

    /// Validations since the one that kept the current best π, counted from its row, since a
    /// `flight correct` validation shares the episode of the one before. Each validation
    /// writes one row of π (and one of its average), so π's rows count them.
    pub fn validations_since_kept(&self) -> u32 {
        let kept = (self.selected.as_ref())
            .and_then(|b| self.selections.iter().rposition(|r| *r == b.row))
            .map_or(0, |i| i + 1);
        let after = (self.selections.iter().skip(kept))
            .filter(|r| !r.flown.averaged())
            .count();
        u32::try_from(after).unwrap_or(u32::MAX)
    }

    /// The kept π of model selection, as a network; `None` when the run has not validated.
    pub fn selected_policy(&self) -> Option<Mlp> {
        self.policy_with(&self.selected.as_ref()?.params)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::checkpoint::train;
    use crate::dql::{Actor, DqlOptions, Method};

    /// A swimmer trained 24 episodes and validated every 4 on 3 tasks, with π averaged over
    /// `window` episodes.
    fn trained_swimmer(window: u64) -> (Env, Learner) {
        let mut env = Env::planar(TaskKind::Swimmer).unwrap();
        env.horizon = 10;
        let opts = DqlOptions {
            hidden: 16,
            batch: 8,
            updates_per_episode: 8,
            evo_generations: 2,
            evo_popsize: 4,
            evo_keep: 2,
            eval_every: 0,
            max_episodes: Some(24),
            ..DqlOptions::default()
        };
        let mut l = Learner::new(&env, Method::EvoCacla, opts, 5).unwrap();
        l.selection = SelectionSettings {
            every: 4,
            goals: 3,
            symmetric: false,
        };
        l.average.window = window;
        train(&mut l, &env, None, 0, None, |_, _| true).unwrap();
        (env, l)
    }

    #[test]
    fn the_kept_policy_is_the_best_validated_one_and_flies_as_validated() {
        let (env, l) = trained_swimmer(0);
        let episodes: Vec<u64> = l.selections.iter().map(|r| r.episode).collect();
        assert_eq!(episodes, [4, 8, 12, 16, 20, 24]);
        let best = l.selected.clone().unwrap();
        assert!(l.selections.iter().all(|r| !r.beats(&best.row)));
        // The returns differ from validation to validation, so selection chose among policies.
        let first = l.selections[0].mean_return;
        assert!(l.selections.iter().any(|r| r.mean_return != first));
        let policy = l.selected_policy().unwrap();
        let goals = l.validation_goals(&env);
        assert_eq!(goals.len(), 3);
        let flown = evaluation_episodes(Actor::plain(&policy), &env, &goals);
        let s = EvalSummary::of(&flown, SELECTION_RADIUS, false);
        assert_eq!(s.mean_return, best.row.mean_return);
        assert_eq!(
            l.validation_goals(&env),
            goals,
            "validation tasks are fixed"
        );
        let after = l
            .selections
            .iter()
            .filter(|r| r.episode > best.row.episode)
            .count();
        assert_eq!(l.validations_since_kept() as usize, after);
    }

    #[test]
    fn the_average_moves_a_window_th_of_the_way_each_episode() {
        let mut avg = PolicyAverage::default();
        avg.absorb(&[1.0, 2.0]);
        assert!(avg.params.is_empty(), "window 0: no average");
        avg.window = 4;
        avg.absorb(&[0.0, 8.0]);
        assert_eq!(avg.params, [0.0, 8.0], "it starts at π");
        // Held at [1, 0], it closes 1/4 of the remaining gap per episode: 1 − (3/4)^n, 8·(3/4)^n.
        for n in 1..=5 {
            avg.absorb(&[1.0, 0.0]);
            let k = 0.75f32.powi(n);
            assert!(
                (avg.params[0] - (1.0 - k)).abs() < 1e-6,
                "{n}: {:?}",
                avg.params
            );
            assert!(
                (avg.params[1] - 8.0 * k).abs() < 1e-5,
                "{n}: {:?}",
                avg.params
            );
        }
        avg.reset();
        avg.absorb(&[3.0, 3.0]);
        assert_eq!(avg.params, [3.0, 3.0], "after a reset it starts again at π");
        // π's network shape changed (a new fit of another size): it starts again too.
        avg.absorb(&[1.0]);
        assert_eq!(avg.params, [1.0]);
    }

    #[test]
    fn the_average_is_validated_beside_pi_and_may_be_kept() {
        let (env, l) = trained_swimmer(6);
        // Each validation flies π, then its average, at the same episode.
        let rows: Vec<(u64, Flown)> = l.selections.iter().map(|r| (r.episode, r.flown)).collect();
        let expected: Vec<(u64, Flown)> = [4, 8, 12, 16, 20, 24]
            .into_iter()
            .flat_map(|e| [(e, Flown::AsTrained), (e, Flown::Averaged)])
            .collect();
        assert_eq!(rows, expected);
        assert_ne!(l.average.params, l.policy.params, "the average lags π");
        let average = l.averaged_policy().unwrap();
        let goals = l.validation_goals(&env);
        let flown = evaluation_episodes(Actor::plain(&average), &env, &goals);
        let last = l.selections.last().unwrap();
        assert_eq!(
            EvalSummary::of(&flown, SELECTION_RADIUS, false).mean_return,
            last.mean_return,
            "the averaged row is the average's flight"
        );
        // The kept π is the best row of either network, and flies as validated.
        let best = l.selected.clone().unwrap();
        assert!(l.selections.iter().all(|r| !r.beats(&best.row)));
        let kept = l.selected_policy().unwrap();
        let flown = evaluation_episodes(Actor::plain(&kept), &env, &goals);
        assert_eq!(
            EvalSummary::of(&flown, SELECTION_RADIUS, false).mean_return,
            best.row.mean_return
        );
        let after = [4u64, 8, 12, 16, 20, 24]
            .iter()
            .filter(|&&e| e > best.row.episode)
            .count();
        assert_eq!(
            l.validations_since_kept() as usize,
            after,
            "validations, not rows"
        );
        // A validation at the same episode, as `flight correct` makes one, counts too. π's
        // weights ×10 saturate its outputs: a π that validates worse.
        let mut again = l.clone();
        again.policy.params.iter_mut().for_each(|w| *w *= 10.0);
        let row = again.select(&env);
        assert_eq!(row.episode, 24);
        assert_eq!(again.selected, l.selected, "the saturated π is not kept");
        assert_eq!(again.validations_since_kept() as usize, after + 1);
    }

    #[test]
    fn patience_counts_validations_without_a_better_policy() {
        let mut env = Env::planar(TaskKind::Swimmer).unwrap();
        env.horizon = 6;
        let opts = DqlOptions {
            hidden: 8,
            batch: 4,
            updates_per_episode: 2,
            evo_generations: 1,
            evo_popsize: 2,
            evo_keep: 1,
            eval_every: 0,
            patience: 2,
            max_episodes: Some(400),
            ..DqlOptions::default()
        };
        let mut l = Learner::new(&env, Method::EvoCacla, opts, 9).unwrap();
        l.selection = SelectionSettings {
            every: 1,
            goals: 1,
            symmetric: false,
        };
        train(&mut l, &env, None, 0, None, |_, _| true).unwrap();
        assert!(l.finished && l.episode < 400, "stopped at {}", l.episode);
        assert_eq!(l.validations_since_kept(), 2);
        let kept = l.selected.as_ref().unwrap().row.episode;
        assert_eq!(
            l.episode,
            kept + 2,
            "two validations without improvement end the run"
        );
    }

    #[test]
    fn symmetric_validation_keeps_the_best_of_the_three_ways_to_fly() {
        use rand::SeedableRng;
        let env = crate::env::tests::flight_env("dragon_light", "energetic", 8);
        let mut l = Learner::new(&env, Method::EvoCacla, DqlOptions::default(), 4).unwrap();
        // Random offsets everywhere (a new learner flies the keyframes, the same all three ways).
        let (spec, _) = crate::dql::network_specs(&env, l.opts.hidden);
        let mut rng = ChaCha8Rng::seed_from_u64(8);
        l.policy = Mlp::new(&spec, &mut rng).unwrap();
        l.selection = SelectionSettings {
            every: 1,
            goals: 4,
            symmetric: true,
        };
        let goals = l.validation_goals(&env);
        let fly = |sym: Option<SymmetricPolicy>| {
            let actor = Actor {
                policy: &l.policy,
                symmetric: sym.as_ref(),
            };
            EvalSummary::of(&evaluation_episodes(actor, &env, &goals), 2.0, true)
        };
        let ways = [
            (Flown::AsTrained, fly(None)),
            (
                Flown::Symmetric(Side::Left),
                fly(SymmetricPolicy::new(&env, Side::Left).ok()),
            ),
            (
                Flown::Symmetric(Side::Right),
                fly(SymmetricPolicy::new(&env, Side::Right).ok()),
            ),
        ];
        assert!(
            ways[1].1.mean_return != ways[2].1.mean_return,
            "the two sides fly differently"
        );
        let row = l.select(&env);
        let (flown, best) = (ways.iter())
            .max_by(|a, b| {
                (a.1.success_rate, a.1.mean_return)
                    .partial_cmp(&(b.1.success_rate, b.1.mean_return))
                    .unwrap()
            })
            .unwrap();
        assert_eq!(row.flown, *flown);
        assert_eq!(
            (row.success_rate, row.mean_return),
            (best.success_rate, best.mean_return)
        );
        assert_eq!(l.selected.as_ref().map(|b| b.row), Some(row));
    }
}
