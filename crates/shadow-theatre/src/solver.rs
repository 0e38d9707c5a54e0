//! Principal poses (§3.3.2): CMA-ES (λ = 40) over all actors at once, several seeded trials,
//! then the refinements of Fig. 3.5 — limb swaps near the mismatches, re-optimize completely
//! occluded chains, else only the parts whose shadows touch mismatches, else add an actor — and
//! Strategy 5 for the initial actor count.

use std::time::Instant;

use cma::{Cma, CmaOptions};
use shadow_raster::eval::{EvalRequest, MISMATCH_TARGET_ONLY, ShadowBackend, decode_mismatch};
use shadow_raster::scene::{MAX_PARTS, PoseBatch};
use skeleton::ForwardKinematics;

use crate::actor::{PlacedActor, ROOT_DIMS};
use crate::casting::limbs::{LimbChoices, ranked_by_mismatch};
use crate::casting::{Cast, CastingOptions, StampSet, casts, greedy, newcomer};
use crate::energy::{EnergyError, Evaluation, Problem};

/// Population size of the thesis.
pub const LAMBDA: usize = 40;
/// Most sweeps of limb swaps over all actors.
const SWAP_SWEEPS: usize = 3;

#[derive(Clone, Debug)]
pub struct SolveOptions {
    /// Actor count; `None` = Strategy 5.
    pub actors: Option<usize>,
    pub max_actors: usize,
    pub trials: usize,
    pub seed: u64,
    /// Generations of the full CMA-ES run of each trial.
    pub generations: u64,
    /// Generations of each refinement run.
    pub refine_generations: u64,
    /// Wall-clock budget for the whole solve, seconds.
    pub time_budget: Option<f64>,
    pub refine: bool,
    /// Stop refining (and adding actors) once the IoU reaches this.
    pub iou_goal: f64,
    /// Start each trial from a cast of library poses ([`crate::casting`]) instead of a row of
    /// rest poses; `None` = the row (Fig. 3.5a).
    pub casting: Option<CastingOptions>,
}

impl Default for SolveOptions {
    fn default() -> Self {
        Self {
            actors: None,
            max_actors: 16,
            trials: 2,
            seed: 1,
            generations: 250,
            refine_generations: 80,
            time_budget: None,
            refine: true,
            iou_goal: 0.92,
            casting: Some(CastingOptions::default()),
        }
    }
}

/// Live report after every generation.
#[derive(Clone, Debug)]
pub struct Progress<'a> {
    pub phase: &'a str,
    pub generation: u64,
    pub best_energy: f64,
    pub best_iou: f64,
    pub evaluations: u64,
}

/// One accepted step of the search.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Step {
    pub phase: String,
    pub actors: usize,
    pub energy: f64,
    pub iou: f64,
    pub evaluations: u64,
    /// Seconds since the search began.
    pub seconds: f64,
}

#[derive(Clone, Debug)]
pub struct Solution {
    pub actors: usize,
    pub params: Vec<f64>,
    pub best: Evaluation,
    pub evaluations: u64,
    pub seconds: f64,
    pub steps: Vec<Step>,
}

#[derive(Debug, thiserror::Error)]
pub enum SolveError {
    #[error(transparent)]
    Energy(#[from] EnergyError),
    #[error("CMA-ES: {0}")]
    Cma(#[from] cma::CmaError),
    #[error("no candidate was evaluated")]
    Empty,
}

/// One CMA-ES run's settings.
#[derive(Clone, Copy)]
struct Run {
    sigma: f64,
    generations: u64,
    seed: u64,
}

/// Energy added to every candidate's (the temporal terms of §3.4.2).
pub type ExtraEnergy<'a> = &'a dyn Fn(&[PlacedActor]) -> f64;

struct Search<'a> {
    problem: &'a Problem,
    backend: &'a mut dyn ShadowBackend,
    progress: &'a mut dyn FnMut(&Progress<'_>),
    start: Instant,
    budget: Option<f64>,
    evaluations: u64,
    extra: Option<ExtraEnergy<'a>>,
    /// End of the current trial's share of the budget.
    trial_end: Option<Instant>,
}

impl<'a> Search<'a> {
    fn new(
        problem: &'a Problem,
        backend: &'a mut dyn ShadowBackend,
        progress: &'a mut dyn FnMut(&Progress<'_>),
        budget: Option<f64>,
        extra: Option<ExtraEnergy<'a>>,
    ) -> Self {
        Self {
            problem,
            backend,
            progress,
            start: Instant::now(),
            budget,
            evaluations: 0,
            extra,
            trial_end: None,
        }
    }

    fn out_of_time(&self) -> bool {
        self.budget
            .is_some_and(|b| self.start.elapsed().as_secs_f64() > b)
            || self.trial_end.is_some_and(|t| Instant::now() > t)
    }

    /// Whether less than `share` of the budget is used (false without a budget).
    fn before_share(&self, share: f64) -> bool {
        self.budget
            .is_some_and(|b| self.start.elapsed().as_secs_f64() < share * b)
    }

    /// Ends the coming trial after `slot` seconds (with the overall budget still in force).
    fn start_trial(&mut self, slot: Option<f64>) {
        self.trial_end = slot.map(|s| Instant::now() + std::time::Duration::from_secs_f64(s));
    }

    /// Each of `trials` trials' equal part of 80 % of the budget left (the rest is the
    /// refinements').
    fn trial_slot(&self, trials: usize) -> Option<f64> {
        self.budget.map(|b| {
            let left = (b - self.start.elapsed().as_secs_f64()).max(0.0);
            0.8 * left / trials.max(1) as f64
        })
    }

    fn evaluate_one(
        &mut self,
        x: &[f64],
        actors: usize,
        request: &EvalRequest,
    ) -> Result<Evaluation, SolveError> {
        self.evaluations += 1;
        self.problem
            .evaluate(self.backend, &[x], actors, request)?
            .into_iter()
            .next()
            .ok_or(SolveError::Empty)
    }

    /// CMA-ES from `x0` with step size `sigma` (× per-coordinate scales) over the coordinates
    /// where `free` is true (the rest held).
    fn cma(
        &mut self,
        phase: &str,
        x0: &[f64],
        free: &[bool],
        actors: usize,
        run: Run,
    ) -> Result<(Vec<f64>, f64), SolveError> {
        let Run {
            sigma,
            generations,
            seed,
        } = run;
        let dims = self.problem.space.dims();
        let (lo, hi) = self.bounds(actors);
        let stds: Vec<f64> = (0..x0.len())
            .map(|k| match k % dims {
                0 | 1 => 0.3,
                2 => 0.4,
                _ => 0.35,
            })
            .collect();
        // The root tilt (the last free joint) is held at its start: a cast's bow, sitting or
        // lying pose keeps its posture, a standing actor stays upright (a tilt of the whole
        // body is a change of pose family, which casting and re-casting make).
        let tilt = dims.saturating_sub(3);
        let fixed: Vec<(usize, f64)> = (0..x0.len())
            .filter(|&k| !free.get(k).copied().unwrap_or(false) || k % dims >= tilt)
            .map(|k| (k, x0.get(k).copied().unwrap_or(0.0)))
            .collect();
        let opts = CmaOptions {
            popsize: Some(LAMBDA),
            seed,
            bounds: Some((lo, hi)),
            stds: Some(stds),
            fixed,
            parallel: false,
            ..CmaOptions::default()
        };
        let mut es = Cma::new(x0, sigma, &opts)?;
        let request = EvalRequest::default();
        // Elitist: the start is kept unless a sample beats it.
        let e = self.evaluate_one(x0, actors, &request)?;
        let f = self.fitness(&e);
        let mut best = (x0.to_vec(), f, e.terms.iou);
        for generation in 0..generations {
            if self.out_of_time() {
                break;
            }
            let pop = es.ask();
            let xs: Vec<&[f64]> = pop.iter().collect();
            let evals = self.problem.evaluate(self.backend, &xs, actors, &request)?;
            self.evaluations += evals.len() as u64;
            let fitness: Vec<f64> = evals.iter().map(|e| self.fitness(e)).collect();
            if let Some((k, &f)) = fitness.iter().enumerate().min_by(|a, b| a.1.total_cmp(b.1))
                && f < best.1
                && let (Some(x), Some(e)) = (xs.get(k), evals.get(k))
            {
                best = (x.to_vec(), f, e.terms.iou);
            }
            drop(xs);
            es.tell(&fitness)?;
            (self.progress)(&Progress {
                phase,
                generation,
                best_energy: best.1,
                best_iou: best.2,
                evaluations: self.evaluations,
            });
            if es.stop_reason().is_some() {
                break;
            }
        }
        Ok((best.0, best.1))
    }

    /// The third refinement: a new actor where the target is most uncovered — the best
    /// library stamp when there are `stamps`, else a rest pose under the missing area's
    /// centroid — placed by CMA-ES over its own coordinates with the cast held.
    fn add_actor(
        &mut self,
        x: &[f64],
        eval: &Evaluation,
        actors: usize,
        generations: u64,
        seed: u64,
        stamps: Option<(&StampSet, &CastingOptions)>,
    ) -> Result<Vec<f64>, SolveError> {
        let problem = self.problem;
        let z = x.get(1).copied().unwrap_or(1.5);
        let dims = problem.space.dims();
        let mut grown = x.to_vec();
        let cast = stamps.and_then(|(set, opts)| newcomer(problem, set, eval, opts));
        let sigma = if cast.is_some() { 0.5 } else { 1.0 };
        grown.extend(cast.unwrap_or_else(|| new_actor_params(problem, eval, z)));
        let mut free = vec![false; grown.len()];
        for f in free.iter_mut().skip(actors * dims) {
            *f = true;
        }
        let run = Run {
            sigma,
            generations,
            seed,
        };
        Ok(self.cma("new actor", &grown, &free, actors + 1, run)?.0)
    }

    /// Block coordinate descent from a cast: CMA-ES over one actor's coordinates at a time with
    /// the others held (`sweeps` passes), then one run over all at a small step.
    fn block_sweeps(
        &mut self,
        x0: &[f64],
        actors: usize,
        generations: u64,
        sweeps: usize,
        seed: u64,
    ) -> Result<(Vec<f64>, f64), SolveError> {
        let dims = self.problem.space.dims();
        let (mut x, mut e) = (x0.to_vec(), f64::INFINITY);
        let per_block = (generations / actors.max(1) as u64).max(25);
        for sweep in 0..sweeps {
            for a in 0..actors {
                if self.out_of_time() {
                    return Ok((x, e));
                }
                let free: Vec<bool> = (0..x.len()).map(|k| k / dims == a).collect();
                let run = Run {
                    sigma: 0.5,
                    generations: per_block,
                    seed: seed.wrapping_add((sweep * actors + a) as u64 * 7717),
                };
                (x, e) = self.cma("actor", &x, &free, actors, run)?;
            }
        }
        let run = Run {
            sigma: 0.25,
            generations: generations / 2,
            seed: seed.wrapping_add(99_991),
        };
        let free = vec![true; x.len()];
        self.cma("cma", &x, &free, actors, run)
    }

    /// Spends a time budget the search left over on re-casting: each actor in turn is taken
    /// out, the best stamp for the shadow the others leave ([`newcomer`]) takes its place,
    /// and a CMA-ES run over that actor alone settles it; the change is kept when it lowers
    /// the energy. Sweeps repeat until one changes nothing or 90 % of the budget is used.
    /// Runs without a budget or stamps, or that reached the IoU goal, end as they were.
    #[allow(clippy::too_many_arguments)]
    fn polish(
        &mut self,
        x: Vec<f64>,
        eval: Evaluation,
        actors: usize,
        opts: &SolveOptions,
        stamps: Option<(&StampSet, &CastingOptions)>,
        request: &EvalRequest,
        steps: &mut Vec<Step>,
    ) -> Result<(Vec<f64>, Evaluation), SolveError> {
        let Some((set, copts)) = stamps else {
            return Ok((x, eval));
        };
        let dims = self.problem.space.dims();
        let (mut x, mut eval) = (x, eval);
        for sweep in 0..actors as u64 {
            let mut changed = false;
            for a in 0..actors {
                if eval.terms.iou >= opts.iou_goal || !self.before_share(0.9) || actors < 2 {
                    return Ok((x, eval));
                }
                let others: Vec<f64> = x
                    .chunks(dims)
                    .enumerate()
                    .filter(|(k, _)| *k != a)
                    .flat_map(|(_, c)| c.iter().copied())
                    .collect();
                let without = self.evaluate_one(&others, actors - 1, request)?;
                let Some(stamp) = newcomer(self.problem, set, &without, copts) else {
                    continue;
                };
                let mut start = x.clone();
                if let Some(block) = start.get_mut(a * dims..(a + 1) * dims) {
                    block.copy_from_slice(&stamp);
                }
                let free: Vec<bool> = (0..x.len()).map(|k| k / dims == a).collect();
                let run = Run {
                    sigma: 0.5,
                    generations: opts.refine_generations / 2,
                    seed: opts
                        .seed
                        .wrapping_add(7717 * (sweep * actors as u64 + a as u64 + 1)),
                };
                let (xr, _) = self.cma("re-cast", &start, &free, actors, run)?;
                let er = self.evaluate_one(&xr, actors, request)?;
                if er.energy < eval.energy {
                    (x, eval, changed) = (xr, er, true);
                    steps.push(self.step("re-cast", actors, &eval));
                }
            }
            if !changed {
                break;
            }
        }
        Ok((x, eval))
    }

    /// A refinement's CMA-ES (§3.3.2): from `x0` at full step over the coordinates `coords`
    /// only; returns the best point and its fitness.
    fn refinement(
        &mut self,
        phase: &str,
        x0: &[f64],
        coords: &[usize],
        actors: usize,
        generations: u64,
        seed: u64,
    ) -> Result<(Vec<f64>, f64), SolveError> {
        let mut free = vec![false; x0.len()];
        for &c in coords {
            if let Some(f) = free.get_mut(c) {
                *f = true;
            }
        }
        let run = Run {
            sigma: 1.0,
            generations,
            seed,
        };
        self.cma(phase, x0, &free, actors, run)
    }

    /// The first two refinements of §3.3.2, two rounds: CMA-ES over the completely occluded
    /// chains ([`occluded_chains`]) where there are some, else over the parts touching missing
    /// shadow ([`mismatch_parts`]); a round's result is kept when it lowers the fitness. `pass`
    /// varies the seeds between calls on the same solution.
    #[allow(clippy::too_many_arguments)]
    fn refine_rounds(
        &mut self,
        x: Vec<f64>,
        eval: Evaluation,
        actors: usize,
        opts: &SolveOptions,
        request: &EvalRequest,
        pass: u64,
        steps: &mut Vec<Step>,
    ) -> Result<(Vec<f64>, Evaluation), SolveError> {
        let problem = self.problem;
        let (mut x, mut eval) = (x, eval);
        let mut e = self.fitness(&eval);
        for round in 0..2 {
            if eval.terms.iou >= opts.iou_goal || self.out_of_time() {
                break;
            }
            let (phase, coords) = match occluded_chains(problem, &eval, actors) {
                c if !c.is_empty() => ("occluded chains", c),
                _ => ("mismatch parts", mismatch_parts(problem, &eval, actors)),
            };
            if coords.is_empty() {
                break;
            }
            let seed = opts.seed.wrapping_add(7919 * (round + 1) + 104_723 * pass);
            let (xr, er) =
                self.refinement(phase, &x, &coords, actors, opts.refine_generations, seed)?;
            if er < e {
                (x, e) = (xr, er);
                eval = self.evaluate_one(&x, actors, request)?;
                steps.push(self.step(phase, actors, &eval));
            }
        }
        Ok((x, eval))
    }

    /// The end of a search with time left: re-casting ([`Self::polish`]), then limb swaps and
    /// the refinement rounds, in passes while one lowers the energy (a re-cast actor opens new
    /// swaps and refinements, and these new re-casts) and 90 % of the budget is not used.
    /// Without a budget only the re-casting's own checks apply (it returns at once).
    #[allow(clippy::too_many_arguments)]
    fn settle(
        &mut self,
        x: Vec<f64>,
        eval: Evaluation,
        actors: usize,
        limbs: &[LimbChoices],
        opts: &SolveOptions,
        stamps: Option<(&StampSet, &CastingOptions)>,
        request: &EvalRequest,
        steps: &mut Vec<Step>,
    ) -> Result<(Vec<f64>, Evaluation), SolveError> {
        let (mut x, mut eval) = (x, eval);
        for pass in 1.. {
            let before = eval.energy;
            (x, eval) = self.polish(x, eval, actors, opts, stamps, request, steps)?;
            if !opts.refine || !self.before_share(0.9) || eval.terms.iou >= opts.iou_goal {
                break;
            }
            (x, eval) = self.limb_swaps(x, eval, actors, limbs, opts, request, steps)?;
            (x, eval) = self.refine_rounds(x, eval, actors, opts, request, pass, steps)?;
            if eval.energy >= before - 1e-9 {
                break;
            }
        }
        Ok((x, eval))
    }

    /// Limb swaps ([`LimbChoices`]): for each actor's limb near the mismatches of `eval` (`x`'s
    /// evaluation, with its mismatch map; most mismatch pixels first, [`ranked_by_mismatch`]),
    /// the library configuration of that limb that lowers the energy most takes its place.
    /// Sweeps repeat while one changes something (at most [`SWAP_SWEEPS`]), within the budget
    /// and below the IoU goal.
    #[allow(clippy::too_many_arguments)]
    fn limb_swaps(
        &mut self,
        x: Vec<f64>,
        eval: Evaluation,
        actors: usize,
        limbs: &[LimbChoices],
        opts: &SolveOptions,
        request: &EvalRequest,
        steps: &mut Vec<Step>,
    ) -> Result<(Vec<f64>, Evaluation), SolveError> {
        let dims = self.problem.space.dims();
        let (mut x, mut eval) = (x, eval);
        let plain = EvalRequest::default();
        let mut f = self.fitness(&eval);
        for _ in 0..SWAP_SWEEPS {
            let mut changed = false;
            let order =
                ranked_by_mismatch(&self.problem.space.skeleton, &eval.raw.mismatch, actors);
            for (a, l) in order {
                if eval.terms.iou >= opts.iou_goal || self.out_of_time() {
                    break;
                }
                let Some(limb) = limbs.get(l) else { continue };
                let candidates: Vec<Vec<f64>> = (0..limb.configurations.len())
                    .filter_map(|k| limb.swapped(&x, a, dims, k))
                    .collect();
                for chunk in candidates.chunks(LAMBDA) {
                    let xs: Vec<&[f64]> = chunk.iter().map(Vec::as_slice).collect();
                    let evals = self.problem.evaluate(self.backend, &xs, actors, &plain)?;
                    self.evaluations += evals.len() as u64;
                    for (y, e) in chunk.iter().zip(&evals) {
                        let fy = self.fitness(e);
                        if fy < f - 1e-9 {
                            (x, f, changed) = (y.clone(), fy, true);
                        }
                    }
                }
            }
            if !changed {
                break;
            }
            eval = self.evaluate_one(&x, actors, request)?;
            steps.push(self.step("limb swap", actors, &eval));
        }
        Ok((x, eval))
    }

    /// `eval` recorded as an accepted step, with the evaluations and time spent so far.
    fn step(&self, phase: &str, actors: usize, eval: &Evaluation) -> Step {
        Step {
            phase: phase.to_owned(),
            actors,
            energy: eval.energy,
            iou: eval.terms.iou,
            evaluations: self.evaluations,
            seconds: self.start.elapsed().as_secs_f64(),
        }
    }

    /// The energy the search minimizes: the problem's plus the extra terms.
    fn fitness(&self, e: &Evaluation) -> f64 {
        e.energy + self.extra.map_or(0.0, |g| g(&e.actors))
    }

    /// The actor count whose best cast scores the lowest energy among `casts` (entry `k` holds
    /// the casts of `start + k` actors, best first); each count's best cast is recorded as a
    /// step.
    fn cast_count(
        &mut self,
        casts: &[Vec<Cast>],
        start: usize,
        request: &EvalRequest,
        steps: &mut Vec<Step>,
    ) -> Result<usize, SolveError> {
        let mut best = (start, f64::INFINITY);
        for (k, c) in casts.iter().enumerate() {
            let n = start + k;
            let Some(c) = c.first().filter(|c| c.entries.len() == n) else {
                break;
            };
            let e = self.evaluate_one(&c.params, n, request)?;
            steps.push(self.step("casting", n, &e));
            if e.energy < best.1 {
                best = (n, e.energy);
            }
        }
        Ok(best.0)
    }

    /// Drops actors whose shadow misses the screen entirely (they add nothing to the shape);
    /// the remaining cast is scored again.
    fn without_idle_actors(
        &mut self,
        params: Vec<f64>,
        eval: Evaluation,
        actors: usize,
        request: &EvalRequest,
    ) -> Result<(Vec<f64>, Evaluation, usize), SolveError> {
        let dims = self.problem.space.dims();
        let keep: Vec<usize> = (0..actors)
            .filter(|&a| eval.raw.actor_area.get(a).is_none_or(|&area| area > 0))
            .collect();
        if keep.len() == actors || keep.is_empty() {
            return Ok((params, eval, actors));
        }
        let kept: Vec<f64> = keep
            .iter()
            .flat_map(|&a| params.get(a * dims..(a + 1) * dims).unwrap_or(&[]).to_vec())
            .collect();
        let eval = self.evaluate_one(&kept, keep.len(), request)?;
        Ok((kept, eval, keep.len()))
    }

    fn bounds(&self, actors: usize) -> (Vec<f64>, Vec<f64>) {
        let (z0, z1) = floor_region(&self.problem.stage);
        let dims = self.problem.space.dims();
        let mut lo = Vec::with_capacity(actors * dims);
        let mut hi = Vec::with_capacity(actors * dims);
        for _ in 0..actors {
            lo.extend([-1.6, z0, -std::f64::consts::PI * 2.0]);
            hi.extend([1.6, z1, std::f64::consts::PI * 2.0]);
            lo.extend(std::iter::repeat_n(-2.5, dims - ROOT_DIMS));
            hi.extend(std::iter::repeat_n(2.5, dims - ROOT_DIMS));
        }
        (lo, hi)
    }

    /// Actors in a row facing the screen (Fig. 3.5a): at the depth where a standing actor's
    /// shadow is as tall as the target, spread so their shadows split its width.
    fn initial(&self, actors: usize) -> Vec<f64> {
        let p = self.problem;
        let stage = &p.stage;
        let extent = TargetExtent::of(p);
        let (lx, lz, sz) = (
            f64::from(stage.light.x),
            f64::from(stage.light.z),
            f64::from(stage.screen.center.z),
        );
        let z = standing_depth(p, f64::INFINITY);
        let mag = (lz - sz) / (lz - z);
        let (left, tw) = (extent.left_m, extent.width_m);
        (0..actors)
            .flat_map(|a| {
                let screen_x = left + tw * (a as f64 + 0.5) / actors as f64;
                let x = (lx + (screen_x - lx) / mag).clamp(-1.5, 1.5);
                p.space.rest_params(x, z, std::f64::consts::PI)
            })
            .collect()
    }
}

/// Screen x (m) of the left and right edges of the target's foreground.
pub fn target_box(p: &Problem) -> (f64, f64) {
    let e = TargetExtent::of(p);
    (e.left_m, e.left_m + e.width_m)
}

/// The target's foreground box on the screen, metres.
struct TargetExtent {
    left_m: f64,
    width_m: f64,
    /// From the floor line (or the box's bottom) to the box's top.
    height_m: f64,
}

impl TargetExtent {
    fn of(p: &Problem) -> Self {
        let stage = &p.stage;
        let (w, h) = (p.target.width as usize, p.target.height as usize);
        let (mut x_lo, mut x_hi, mut y_lo, mut y_hi) = (usize::MAX, 0, usize::MAX, 0);
        for (k, _) in p.target.bits.iter().enumerate().filter(|(_, b)| **b != 0) {
            let (x, y) = (k % w.max(1), k / w.max(1));
            (x_lo, x_hi, y_lo, y_hi) = (x_lo.min(x), x_hi.max(x), y_lo.min(y), y_hi.max(y));
        }
        if x_lo > x_hi {
            return Self {
                left_m: -0.5,
                width_m: 1.0,
                height_m: 1.7,
            };
        }
        let metres_x = f64::from(stage.screen.width) / w.max(1) as f64;
        let metres_y = f64::from(stage.screen.height) / h.max(1) as f64;
        Self {
            left_m: (x_lo as f64 / w as f64 - 0.5) * f64::from(stage.screen.width)
                + f64::from(stage.screen.center.x),
            width_m: (x_hi - x_lo + 1) as f64 * metres_x,
            // Above the floor line where there is one.
            height_m: stage
                .floor_row()
                .map_or((y_hi - y_lo + 1) as f64, |f| f64::from(f) - y_lo as f64)
                * metres_y,
        }
    }
}

/// Depth (z) in the floor region, no deeper than `far`, where a standing actor's shadow reaches
/// the target's top: with the light at height `l`, a head at height `H` casts at `l + (H − l)·m`
/// for the magnification `m = (z_l − z_s)/(z_l − z)`.
fn standing_depth(p: &Problem, far: f64) -> f64 {
    let stage = &p.stage;
    let (z0, z1) = floor_region(stage);
    let (ly, lz, sz) = (
        f64::from(stage.light.y - stage.floor_height),
        f64::from(stage.light.z),
        f64::from(stage.screen.center.z),
    );
    const HEAD: f64 = 1.75;
    let top = TargetExtent::of(p).height_m;
    let mag = if HEAD > ly + 0.05 {
        ((top - ly) / (HEAD - ly)).max(1.05)
    } else {
        (top / HEAD).max(1.05)
    };
    (lz - (lz - sz) / mag).clamp(z0, z1.min(far).max(z0))
}

/// How far towards the light (a share of the way from the floor region's near edge) Strategy 5's
/// reference actor may stand: the stage is "limited" for it there, so a larger target needs more
/// actors (Fig. 3.7) even though single actors may stand deeper to cast large parts.
const STRATEGY5_REACH: f64 = 0.55;

/// Strategy 5: actors from the target's area relative to what one actor can cover — the
/// shadow of an actor with arms spread (±70°) at the depth where its shadow is as tall as the
/// target, within [`STRATEGY5_REACH`] (so a larger target on the same stage needs more actors).
pub fn strategy5_actor_count(
    problem: &Problem,
    backend: &mut dyn ShadowBackend,
    max_actors: usize,
) -> Result<usize, SolveError> {
    let space = &problem.space;
    let mut pose = space.rest.clone();
    for (name, deg) in [("LeftArm", 70.0f64), ("RightArm", -70.0)] {
        if let Some(q) = space
            .skeleton
            .find(name)
            .and_then(|j| pose.rotations.get_mut(j))
        {
            *q = glam::DQuat::from_axis_angle(glam::DVec3::Z, deg.to_radians());
        }
    }
    let (z0, _) = floor_region(&problem.stage);
    let light_z = f64::from(problem.stage.light.z);
    let z = standing_depth(problem, z0 + STRATEGY5_REACH * (light_z - z0));
    let mut fk = ForwardKinematics::default();
    let placed = space.place_pose(pose, 0.0, z, std::f64::consts::PI, &mut fk);
    let mut batch = PoseBatch::new(&problem.scene.rig, 1).map_err(EnergyError::from)?;
    batch
        .push(&problem.scene.rig, &[placed.world_from_joint.as_slice()])
        .map_err(EnergyError::from)?;
    let raw = backend
        .evaluate(
            &problem.scene,
            &batch,
            &problem.target,
            &EvalRequest::default(),
        )
        .map_err(EnergyError::from)?;
    let one = raw.first().map_or(0, |r| r.union_area).max(1);
    let n = (f64::from(problem.target.area) / f64::from(one)).round() as usize;
    Ok(n.clamp(1, max_actors.max(1)))
}

/// Depth range `(z_near_screen, z_near_light)` of the floor region actors stand in: the stage's
/// `floor_region` measured along the screen normal (the actors' floor coordinates are world x, z).
pub fn floor_region(stage: &shadow_raster::stage::Stage) -> (f64, f64) {
    let [near, far] = stage.floor_region();
    let at = |d: f32| f64::from((stage.screen.center + stage.screen.normal * d).z);
    (at(near), at(far))
}

/// Occluded chains (first refinement): free joints on the way up from each hand and the head
/// whose body parts have no unique shadow pixel.
pub fn occluded_chains(problem: &Problem, eval: &Evaluation, actors: usize) -> Vec<usize> {
    let skel = &problem.space.skeleton;
    let dims = problem.space.dims();
    let mut coords = Vec::new();
    for a in 0..actors {
        for end in ["LeftHand", "RightHand", "Head"] {
            let Some(mut j) = skel.find(end) else {
                continue;
            };
            loop {
                let unique = eval
                    .raw
                    .part_unique
                    .get(a * MAX_PARTS + j.min(MAX_PARTS - 1))
                    .copied()
                    .unwrap_or(1);
                if unique != 0 {
                    break;
                }
                if let Some(o) = problem.space.joint_offset(j) {
                    coords.extend((0..3).map(|k| a * dims + o + k));
                }
                match skel.parent(j) {
                    Some(p) if p != 0 => j = p,
                    _ => break,
                }
            }
            // The joint above the chain moves it as a whole.
            if let Some(o) = problem.space.joint_offset(j)
                && eval
                    .raw
                    .part_unique
                    .get(a * MAX_PARTS + j)
                    .copied()
                    .unwrap_or(1)
                    != 0
                && !coords.is_empty()
            {
                coords.extend((0..3).map(|k| a * dims + o + k));
            }
        }
    }
    coords.sort_unstable();
    coords.dedup();
    coords
}

/// Second refinement: free joints (and their parents) of the parts nearest to at least 10 % of
/// the missing-shadow pixels, plus those actors' roots.
pub fn mismatch_parts(problem: &Problem, eval: &Evaluation, actors: usize) -> Vec<usize> {
    let mut count = vec![0u32; actors * MAX_PARTS];
    let mut total = 0u32;
    for &m in &eval.raw.mismatch {
        if let (MISMATCH_TARGET_ONLY, Some(g)) = decode_mismatch(m)
            && let Some(c) = count.get_mut(g)
        {
            *c += 1;
            total += 1;
        }
    }
    let skel = &problem.space.skeleton;
    let dims = problem.space.dims();
    let mut coords = Vec::new();
    for (g, &c) in count.iter().enumerate() {
        if total == 0 || c * 10 < total {
            continue;
        }
        let (a, part) = (g / MAX_PARTS, g % MAX_PARTS);
        coords.extend((0..ROOT_DIMS).map(|k| a * dims + k));
        let mut j = Some(part);
        for _ in 0..3 {
            let Some(jj) = j else { break };
            if let Some(o) = problem.space.joint_offset(jj) {
                coords.extend((0..3).map(|k| a * dims + o + k));
            }
            j = skel.parent(jj);
        }
    }
    coords.sort_unstable();
    coords.dedup();
    coords
}

/// Where to add an actor: the floor x under the centroid of the largest missing area.
fn new_actor_params(problem: &Problem, eval: &Evaluation, z: f64) -> Vec<f64> {
    let w = problem.target.width as usize;
    let (mut sx, mut n) = (0.0, 0.0);
    for (k, (&t, &m)) in problem.target.bits.iter().zip(&eval.raw.image).enumerate() {
        if t != 0 && m == 0 {
            sx += (k % w) as f64 + 0.5;
            n += 1.0;
        }
    }
    let stage = &problem.stage;
    let px = if n > 0.0 { sx / n } else { w as f64 / 2.0 };
    // Screen x in metres → floor x at depth z by similar triangles from the light.
    let screen_x =
        (px / w as f64 - 0.5) * f64::from(stage.screen.width) + f64::from(stage.screen.center.x);
    let (lx, lz, sz) = (
        f64::from(stage.light.x),
        f64::from(stage.light.z),
        f64::from(stage.screen.center.z),
    );
    let x = lx + (screen_x - lx) * (lz - z) / (lz - sz);
    problem
        .space
        .rest_params(x.clamp(-1.5, 1.5), z, std::f64::consts::PI)
}

/// CMA-ES from `x0` over the coordinates `coords` only (a refinement of §3.3.2); returns the
/// best point and its energy.
pub fn reduced_cma(
    problem: &Problem,
    backend: &mut dyn ShadowBackend,
    x0: &[f64],
    coords: &[usize],
    actors: usize,
    generations: u64,
    seed: u64,
) -> Result<(Vec<f64>, f64), SolveError> {
    let mut quiet = |_: &Progress<'_>| {};
    let mut search = Search::new(problem, backend, &mut quiet, None, None);
    search.refinement("refine", x0, coords, actors, generations, seed)
}

/// One CMA-ES run (λ = 40) over all coordinates from `x0` with step `sigma`, minimizing the
/// problem's energy plus `extra` (Alg. 1, line 10); returns the best point, its total energy and
/// the evaluations spent.
#[allow(clippy::too_many_arguments)]
pub fn optimize_from(
    problem: &Problem,
    backend: &mut dyn ShadowBackend,
    x0: &[f64],
    actors: usize,
    sigma: f64,
    generations: u64,
    seed: u64,
    extra: ExtraEnergy<'_>,
    progress: &mut dyn FnMut(&Progress<'_>),
) -> Result<(Vec<f64>, f64, u64), SolveError> {
    let mut search = Search::new(problem, backend, progress, None, Some(extra));
    let free = vec![true; x0.len()];
    let run = Run {
        sigma,
        generations,
        seed,
    };
    let (x, e) = search.cma("frame", x0, &free, actors, run)?;
    Ok((x, e, search.evaluations))
}

/// Block coordinate descent on its own (the trials of a cast or of a grown cast): `sweeps`
/// passes of CMA-ES over one actor's coordinates at a time, then one run over all at a small
/// step; returns the best point, its energy and the evaluations spent.
pub fn block_sweeps(
    problem: &Problem,
    backend: &mut dyn ShadowBackend,
    x0: &[f64],
    actors: usize,
    generations: u64,
    sweeps: usize,
    seed: u64,
) -> Result<(Vec<f64>, f64, u64), SolveError> {
    let mut quiet = |_: &Progress<'_>| {};
    let mut search = Search::new(problem, backend, &mut quiet, None, None);
    let (x, e) = search.block_sweeps(x0, actors, generations, sweeps, seed)?;
    Ok((x, e, search.evaluations))
}

/// The third refinement on its own: `x` (with `actors` actors, scored as `eval`) plus one actor
/// placed where the target is most uncovered; returns the grown coordinates.
pub fn add_actor(
    problem: &Problem,
    backend: &mut dyn ShadowBackend,
    x: &[f64],
    eval: &Evaluation,
    actors: usize,
    generations: u64,
    seed: u64,
) -> Result<Vec<f64>, SolveError> {
    let mut quiet = |_: &Progress<'_>| {};
    let mut search = Search::new(problem, backend, &mut quiet, None, None);
    search.add_actor(x, eval, actors, generations, seed, None)
}

/// The full search: trials, refinements, added actors.
pub fn solve(
    problem: &Problem,
    backend: &mut dyn ShadowBackend,
    opts: &SolveOptions,
    progress: &mut dyn FnMut(&Progress<'_>),
) -> Result<Solution, SolveError> {
    let mut actors = match opts.actors {
        Some(n) => n.clamp(1, opts.max_actors.max(1)),
        None => strategy5_actor_count(problem, backend, opts.max_actors)?,
    };
    let mut search = Search::new(problem, backend, progress, opts.time_budget, None);
    let full = EvalRequest {
        parts: true,
        mismatch: true,
        images: true,
        ..EvalRequest::default()
    };
    let mut steps = Vec::new();
    let mut best: Option<(Vec<f64>, f64)> = None;
    // The best result over the actor counts tried (by IoU: energies of different counts differ).
    let mut kept: Option<(Vec<f64>, Evaluation, usize)> = None;
    // The casting's library and the limb configurations it offers the swaps.
    let library = crate::casting::library::canonical_poses();
    let limbs = LimbChoices::of(&library);
    let stamps = match &opts.casting {
        Some(c) => {
            (search.progress)(&Progress {
                phase: "casting",
                generation: 0,
                best_energy: f64::INFINITY,
                best_iou: 0.0,
                evaluations: search.evaluations,
            });
            let deadline = opts
                .time_budget
                .map(|b| search.start + std::time::Duration::from_secs_f64(b * c.budget_share));
            let set = StampSet::render(problem, search.backend, &library, c, deadline)?;
            search.evaluations += set.evaluations;
            // Strategy 5's count and up to two more (within the maximum), unless given.
            let hi = match opts.actors {
                Some(_) => actors,
                None => (actors + 2).min(opts.max_actors.max(actors)),
            };
            let trials = opts.trials.max(1);
            let all: Vec<Vec<Cast>> = if c.beam > 1 {
                casts(problem, &set, actors, hi, trials, c)
            } else {
                (actors..=hi)
                    .map(|n| {
                        (0..trials)
                            .map(|t| greedy(problem, &set, n, t, c))
                            .collect()
                    })
                    .collect()
            };
            let lo = actors;
            if opts.actors.is_none() {
                actors = search.cast_count(&all, lo, &full, &mut steps)?;
            }
            // The greedy cast of the same count, for comparison (a step, not a start).
            if c.beam > 1 {
                let g = greedy(problem, &set, actors, 0, c);
                if g.entries.len() == actors {
                    let e = search.evaluate_one(&g.params, actors, &full)?;
                    steps.push(search.step("greedy cast", actors, &e));
                }
            }
            let mine = all.into_iter().nth(actors - lo).unwrap_or_default();
            Some((set, c, mine))
        }
        None => None,
    };
    let mut x0 = search.initial(actors);
    let mut first = true;
    loop {
        let free = vec![true; x0.len()];
        let slot = search.trial_slot(opts.trials);
        for trial in 0..opts.trials.max(1) {
            search.start_trial(slot);
            let seed = opts
                .seed
                .wrapping_mul(1000)
                .wrapping_add(trial as u64 + 100 * actors as u64);
            // The first count's trials start from casts (a different first actor each) and
            // descend actor by actor.
            let from_cast = match &stamps {
                Some((_, _, mine)) if first => mine
                    .get(trial)
                    .or(mine.last())
                    .filter(|c| c.entries.len() == actors)
                    .map(|c| c.params.clone()),
                _ => None,
            };
            let (x, e) = match from_cast {
                Some(start) => {
                    if trial > 0 {
                        let e = search.evaluate_one(&start, actors, &full)?;
                        steps.push(search.step("casting", actors, &e));
                    }
                    search.block_sweeps(&start, actors, opts.generations, 2, seed)?
                }
                // An actor was just added to a solved cast: one sweep actor by actor (a run over
                // all actors' coordinates at once barely moves from its start at this size).
                None if !first => search.block_sweeps(&x0, actors, opts.generations, 1, seed)?,
                // The row of rest poses (Fig. 3.5a): a wide run over all actors.
                None => {
                    let run = Run {
                        sigma: 1.0,
                        generations: opts.generations,
                        seed,
                    };
                    search.cma("cma", &x0, &free, actors, run)?
                }
            };
            if opts.trials > 1 && x.len() == actors * problem.space.dims() {
                let ev = search.evaluate_one(&x, actors, &full)?;
                steps.push(search.step(&format!("trial {}", trial + 1), actors, &ev));
            }
            if best.as_ref().is_none_or(|b| e < b.1) && x.len() == actors * problem.space.dims() {
                best = Some((x, e));
            }
        }
        search.trial_end = None;
        first = false;
        let Some((mut x, _)) = best
            .clone()
            .filter(|b| b.0.len() == actors * problem.space.dims())
        else {
            return Err(SolveError::Empty);
        };
        let mut eval = search.evaluate_one(&x, actors, &full)?;
        steps.push(search.step("cma", actors, &eval));
        if opts.refine {
            (x, eval) = search.limb_swaps(x, eval, actors, &limbs, opts, &full, &mut steps)?;
            (x, eval) = search.refine_rounds(x, eval, actors, opts, &full, 0, &mut steps)?;
        }
        // An added actor that did not raise the IoU ends the search (Fig. 3.5: actors are
        // added while they help).
        let improved = kept.as_ref().is_none_or(|k| eval.terms.iou > k.1.terms.iou);
        let done = eval.terms.iou >= opts.iou_goal
            || actors >= opts.max_actors
            || !opts.refine
            || !improved
            || search.out_of_time()
            || opts.actors.is_some();
        if improved {
            kept = Some((x.clone(), eval.clone(), actors));
        }
        if done {
            let (params, best, actors) = kept.unwrap_or((x, eval, actors));
            let with = stamps.as_ref().map(|(set, c, _)| (set, *c));
            let (params, best) =
                search.settle(params, best, actors, &limbs, opts, with, &full, &mut steps)?;
            let (params, best, actors) = search.without_idle_actors(params, best, actors, &full)?;
            return Ok(Solution {
                actors,
                params,
                best,
                evaluations: search.evaluations,
                seconds: search.start.elapsed().as_secs_f64(),
                steps,
            });
        }
        // Last resort: one more actor where the shadow is missing most, then search again.
        let seed = opts.seed.wrapping_add(104_729 * (actors as u64 + 1));
        let with = stamps.as_ref().map(|(set, c, _)| (set, *c));
        x0 = search.add_actor(&x, &eval, actors, opts.refine_generations, seed, with)?;
        actors += 1;
        let placed = search.evaluate_one(&x0, actors, &full)?;
        steps.push(search.step("new actor", actors, &placed));
        best = None;
    }
}

#[cfg(test)]
mod tests {
    use shadow_raster::cpu::CpuBackend;
    use shadow_raster::target::Mask;

    use super::*;
    use crate::casting::tests::{body, problem, shadow_mask};

    /// Re-casting (`Search::polish`) on a case the plain one-actor CMA-ES cannot solve: the
    /// target's second actor kneels, the search's stands in the same spot, and small steps
    /// from standing do not reach kneeling; the library stamp does.
    #[test]
    fn recasting_replaces_a_standing_actor_where_the_target_kneels() {
        let (body, lod) = body();
        let mut cpu = CpuBackend::new();
        let pi = std::f64::consts::PI;
        let all = EvalRequest {
            parts: true,
            mismatch: true,
            images: true,
            ..EvalRequest::default()
        };
        let copts = CastingOptions {
            depths: 2,
            screen_spacing: 0.4,
            sweeps: 2,
            ..CastingOptions::default()
        };
        let library: Vec<_> = crate::casting::library::canonical_poses()
            .into_iter()
            .filter(|q| q.name.starts_with("front Lout Rout"))
            .collect();
        let blank = problem(Mask::new(96, 96), &body, &lod);
        let set = StampSet::render(&blank, &mut cpu, &library, &copts, None).unwrap();
        let named = |e: &crate::casting::StampEntry| set.poses[e.pose].name.as_str();
        let kneel = set
            .entries
            .iter()
            .find(|e| named(e) == "front Lout Rout kneel-wide" && e.x > 0.3)
            .unwrap();
        let stand = set
            .entries
            .iter()
            .find(|e| named(e) == "front Lout Rout" && e.x < -0.3 && e.z == kneel.z)
            .unwrap();
        // The target: one actor standing with arms out, one kneeling beside.
        let mut both = set.poses[stand.pose].params(stand.x, stand.z);
        both.extend(set.poses[kneel.pose].params(kneel.x, kneel.z));
        let target = shadow_mask(&blank, &mut cpu, &both, 2);
        let p = problem(target, &body, &lod);
        // The search's second actor stands (arms down) where the target kneels.
        let dims = p.space.dims();
        let mut start = set.poses[stand.pose].params(stand.x, stand.z);
        start.extend(p.space.rest_params(kneel.x, kneel.z, pi));
        let mut quiet = |_: &Progress<'_>| {};
        let mut search = Search::new(&p, &mut cpu, &mut quiet, Some(1e6), None);
        let free: Vec<bool> = (0..2 * dims).map(|k| k / dims == 1).collect();
        let run = Run {
            sigma: 0.5,
            generations: 20,
            seed: 3,
        };
        let (xp, _) = search.cma("actor", &start, &free, 2, run).unwrap();
        let plain = search.evaluate_one(&xp, 2, &all).unwrap();
        assert!(
            plain.terms.iou < 0.8,
            "plain CMA-ES IoU {}",
            plain.terms.iou
        );
        let opts = SolveOptions {
            refine_generations: 40,
            ..SolveOptions::default()
        };
        let mut steps = Vec::new();
        let (xr, er) = search
            .polish(
                xp.clone(),
                plain.clone(),
                2,
                &opts,
                Some((&set, &copts)),
                &all,
                &mut steps,
            )
            .unwrap();
        assert!(steps.iter().any(|s| s.phase == "re-cast"), "{steps:?}");
        assert!(
            er.energy < 0.5 * plain.energy,
            "energy {} → {}",
            plain.energy,
            er.energy
        );
        assert!(
            er.terms.iou > plain.terms.iou + 0.2,
            "IoU {} → {}",
            plain.terms.iou,
            er.terms.iou
        );
        // The re-cast actor kneels: its hips are far lower than a standing actor's.
        let mut fk = ForwardKinematics::default();
        let hips = |x: &[f64], fk: &mut ForwardKinematics| {
            p.space.place(&x[dims..], fk).world_from_root.translation.y
        };
        let (h_plain, h_recast) = (hips(&xp, &mut fk), hips(&xr, &mut fk));
        assert!(h_recast < h_plain - 0.25, "hips {h_plain} → {h_recast} m");
        // Settling starts with the same re-casting, then swaps and refines while time is
        // left and a pass helps: it ends no higher.
        let limbs = LimbChoices::of(&crate::casting::library::canonical_poses());
        let mut settled_steps = Vec::new();
        let (_, es) = search
            .settle(
                xp,
                plain,
                2,
                &limbs,
                &opts,
                Some((&set, &copts)),
                &all,
                &mut settled_steps,
            )
            .unwrap();
        assert_eq!(
            settled_steps.first().map(|s| s.phase.as_str()),
            Some("re-cast")
        );
        assert!(
            es.energy <= er.energy + 1e-12,
            "settled {} > re-cast {}",
            es.energy,
            er.energy
        );
    }

    /// Limb swaps (`Search::limb_swaps`) on a case the block sweep's one-actor CMA-ES leaves
    /// wrong with more evaluations: the target's actor raises its left arm over its head, the
    /// search's hangs it down; a swap takes the library's raised arm in one move.
    #[test]
    fn a_limb_swap_raises_the_arm_small_steps_leave_hanging() {
        let (body, lod) = body();
        let mut cpu = CpuBackend::new();
        let all = EvalRequest {
            images: true,
            mismatch: true,
            ..EvalRequest::default()
        };
        let library = crate::casting::library::canonical_poses();
        let pose = |name: &str| library.iter().find(|q| q.name == name).unwrap();
        let blank = problem(Mask::new(96, 96), &body, &lod);
        let z = 2.5;
        let goal = pose("front Lup Rout").params(0.0, z);
        let target = shadow_mask(&blank, &mut cpu, &goal, 1);
        let p = problem(target, &body, &lod);
        let start = pose("front Ldown Rout").params(0.0, z);
        let mut quiet = |_: &Progress<'_>| {};
        let mut search = Search::new(&p, &mut cpu, &mut quiet, None, None);
        let first = search.evaluate_one(&start, 1, &all).unwrap();
        let run = Run {
            sigma: 0.5,
            generations: 20,
            seed: 3,
        };
        // The block sweep's move: CMA-ES over the actor's coordinates.
        let before = search.evaluations;
        let (xp, _) = search.cma("actor", &start, &[true; 42], 1, run).unwrap();
        let cma_evaluations = search.evaluations - before;
        let plain = search.evaluate_one(&xp, 1, &all).unwrap();
        let opts = SolveOptions::default();
        let mut steps = Vec::new();
        let before = search.evaluations;
        let limbs = LimbChoices::of(&library);
        let (_, swapped) = search
            .limb_swaps(start, first.clone(), 1, &limbs, &opts, &all, &mut steps)
            .unwrap();
        let swap_evaluations = search.evaluations - before;
        assert!(
            swap_evaluations < cma_evaluations,
            "{swap_evaluations} ≥ {cma_evaluations}"
        );
        assert!(steps.iter().any(|s| s.phase == "limb swap"), "{steps:?}");
        assert!(
            swapped.terms.iou > 0.95 && swapped.terms.iou > plain.terms.iou + 0.05,
            "IoU: start {}, plain CMA-ES {}, swapped {}",
            first.terms.iou,
            plain.terms.iou,
            swapped.terms.iou
        );
    }
}
