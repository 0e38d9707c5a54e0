//! Construction of a parameterized motor skill (§5.2.3–5.2.4): control adaptation (Eq. 5.5)
//! at every point of a grid of targets around the creature, solved one after another by the
//! recollective CMA of Algorithm 4 (or by standard CMA, Algorithm 3, for comparison), each
//! result checked for n-cycle stability.

use cma::recollective::{Family, Recollective, RecollectiveOptions};
use cma::{CmaOptions, StopOptions};
use flight_sim::{JointKind, Simulator, State};
use nalgebra::{UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

use super::SkillError;
use super::cycle::{
    AdaptationWeights, CycleOutcome, Egocentric, FAILED_ENERGY, Frame, SkillTarget,
    adaptation_energy, nominal_state, root_pose, root_velocity, simulate_cycle,
};
use super::reference::Reference;

/// The task parameters a skill is built over.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum TaskSpace {
    /// Displacement on the floor, Y_L = (x, z).
    Ground,
    /// Linear and angular displacement, Y = (x, y, z, wx, wy, wz).
    Full,
}

impl TaskSpace {
    /// Y of an outcome in this space.
    pub fn task(self, y: &CycleOutcome) -> Vec<f64> {
        self.select(&y.task())
    }

    /// This space's components of a full task (x, y, z, wx, wy, wz).
    pub fn select(self, t: &[f64; 6]) -> Vec<f64> {
        match self {
            TaskSpace::Ground => vec![t[0], t[2]],
            TaskSpace::Full => t.to_vec(),
        }
    }
}

/// One control-adaptation problem family: a creature at its nominal state S0, its reference.
pub struct SkillProblem {
    /// The simulator at S0 (cloned for every simulation).
    pub start: Simulator,
    pub reference: Reference,
    pub frame: Frame,
    pub space: TaskSpace,
    pub weights: AdaptationWeights,
    pub x0: Vec<f64>,
}

impl SkillProblem {
    /// One cycle of `x` from S0.
    pub fn simulate_from_start(&self, x: &[f64]) -> CycleOutcome {
        let mut sim = self.start.clone();
        simulate_cycle(&mut sim, &self.reference, x, self.frame)
    }

    /// The number of consecutive cycles (≤ `n`) that `x`, repeated from S0, ends within
    /// `epsilon` of S0 (§5.2.3's n-cycle stability, translation on the floor and heading
    /// removed).
    pub fn stable_cycles(&self, x: &[f64], n: usize, epsilon: f64) -> usize {
        let mut sim = self.start.clone();
        for i in 0..n {
            let y = simulate_cycle(&mut sim, &self.reference, x, self.frame);
            if y.failed || state_distance(&self.start.state, &y.end, self.frame) >= epsilon {
                return i;
            }
        }
        n
    }
}

impl<const K: usize> Family<K> for SkillProblem {
    type Outcome = CycleOutcome;
    type Target = SkillTarget;

    fn simulate(&self, x: &[f64]) -> CycleOutcome {
        self.simulate_from_start(x)
    }

    fn task_point(&self, y: &CycleOutcome) -> [f64; K] {
        let t = self.space.task(y);
        std::array::from_fn(|i| t.get(i).copied().unwrap_or(0.0))
    }

    fn fitness(&self, x: &[f64], y: &CycleOutcome, target: &SkillTarget) -> f64 {
        adaptation_energy(&self.weights, &self.x0, x, y, target)
    }
}

/// Distance between the unactuated (root) states of `a` and `b`, with the floor translation
/// and the heading (Frame::Heading) or the whole root pose (Frame::Body) removed: root height
/// and tilt (ground only), and the root's linear (m/s) and angular (rad/s) velocity in its own
/// frame. The actuated joints are left out: their angles at a cycle's start are set by X.
pub fn state_distance(a: &State, b: &State, frame: Frame) -> f64 {
    let reduced = |s: &State| -> [f64; 10] {
        let e = Egocentric::of(s, frame);
        let (p, q) = root_pose(s);
        let (v, w) = (e.vector(&root_velocity(s).0), e.vector(&root_velocity(s).1));
        let tilt = (e.rotation.inverse() * q).scaled_axis();
        let height = if frame == Frame::Heading { p.y } else { 0.0 };
        [height, tilt.x, tilt.y, tilt.z, v.x, v.y, v.z, w.x, w.y, w.z]
    };
    let (ra, rb) = (reduced(a), reduced(b));
    ra.iter()
        .zip(&rb)
        .map(|(x, y)| (x - y) * (x - y))
        .sum::<f64>()
        .sqrt()
}

/// Targets on the floor (Fig. 5.4 for the luxo): a square lattice of spacing `step` inside a
/// disc of `radius` around the start, each to be reached upright, heading kept, at rest.
pub fn ground_grid(radius: f64, step: f64) -> Vec<SkillTarget> {
    let n = (radius / step).floor() as i64;
    let mut out = Vec::new();
    for i in -n..=n {
        for j in -n..=n {
            let (x, z) = (i as f64 * step, j as f64 * step);
            if x * x + z * z <= radius * radius + 1e-9 {
                out.push(SkillTarget::at_rest([x, 0.0, z]));
            }
        }
    }
    out
}

/// Targets in the water (Fig. 5.4 for the turtle; the thesis' cylindrical grid): for every
/// stroke length of `distances` (m, covered in one cycle of `period` s), that far ahead (+x)
/// turned by a steering angle about +y and an elevation angle about the turned +z, on a
/// `steps` × `steps` grid up to ±`steer` and ±`elevation` (radians), each to be reached heading
/// along the turn at the stroke's mean speed.
pub fn swim_grid(
    distances: &[f64],
    period: f64,
    steer: f64,
    elevation: f64,
    steps: usize,
) -> Vec<SkillTarget> {
    let steps = steps.max(1);
    let at = |k: usize, max: f64| {
        if steps == 1 {
            0.0
        } else {
            -max + 2.0 * max * k as f64 / (steps - 1) as f64
        }
    };
    let mut out = Vec::new();
    for d in distances {
        for i in 0..steps {
            for j in 0..steps {
                out.push(swim_target(*d, d / period, at(i, steer), at(j, elevation)));
            }
        }
    }
    out
}

/// One swim target: `distance` ahead turned by `steer` (about +y) and `elevation` (about the
/// turned +z), heading along the turn at `speed`.
pub fn swim_target(distance: f64, speed: f64, steer: f64, elevation: f64) -> SkillTarget {
    let turn = UnitQuaternion::from_axis_angle(&Vector3::y_axis(), steer)
        * UnitQuaternion::from_axis_angle(&Vector3::z_axis(), elevation);
    let p = turn * Vector3::new(distance, 0.0, 0.0);
    let v = turn * Vector3::new(speed, 0.0, 0.0);
    SkillTarget {
        position: [p.x, p.y, p.z],
        rotation: turn.scaled_axis().into(),
        velocity: [v.x, v.y, v.z],
        angular_velocity: [0.0; 3],
    }
}

/// How the nominal state S0 of a controller is reached from a fresh simulator: the creature
/// settles in the controller's first pose, then runs `warmup_cycles` of it (see
/// [`nominal_state`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Warmup {
    pub settle_seconds: f64,
    pub cycles: usize,
}

impl Warmup {
    /// S0 of controller `x` from `fresh`, or `None` when the simulation diverges.
    pub fn start(
        &self,
        fresh: &Simulator,
        reference: &Reference,
        x: &[f64],
        frame: Frame,
    ) -> Option<Simulator> {
        let mut sim = fresh.clone();
        nominal_state(
            &mut sim,
            reference,
            x,
            frame,
            self.settle_seconds,
            self.cycles,
        )
        .then_some(sim)
    }
}

/// Adapts the base controller to its own nominal task (§5.2.2 applied to X0 itself: hop in
/// place, stroke straight ahead): CMA-ES minimizes the mean control-adaptation energy for
/// `target` over `cycles` chained cycles of X from X's own S0 (reached from `fresh` by
/// `warmup`), so that the adapted X0 repeats its task from the S0 it defines. Returns the
/// adapted X0 and its energy.
pub fn adapt_base(
    problem: &SkillProblem,
    fresh: &Simulator,
    warmup: Warmup,
    target: &SkillTarget,
    cycles: usize,
    opts: &ConstructOptions,
) -> Result<(Vec<f64>, f64), SkillError> {
    let cycles = cycles.max(1);
    let energy = |x: &[f64]| {
        let Some(mut sim) = warmup.start(fresh, &problem.reference, x, problem.frame) else {
            return FAILED_ENERGY;
        };
        let mut total = 0.0;
        for _ in 0..cycles {
            let y = simulate_cycle(&mut sim, &problem.reference, x, problem.frame);
            total += adaptation_energy(&problem.weights, &problem.x0, x, &y, target);
            if y.failed {
                return FAILED_ENERGY;
            }
        }
        total / cycles as f64
    };
    let r = cma::minimize(energy, &problem.x0, opts.sigma0, &opts.cma())?;
    Ok((r.x_best, r.f_best))
}

/// Settings of a construction.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ConstructOptions {
    /// CMA generations per grid point (N_g).
    pub generations: u64,
    /// CMA samples per generation (N_s).
    pub popsize: usize,
    pub sigma0: f64,
    /// Recollective CMA (Algorithm 4) or standard CMA (Algorithm 3).
    pub recollective: bool,
    /// Fraction of new simulations per generation (α of Algorithm 4).
    pub alpha: f64,
    pub seed: u64,
    /// n of n-cycle stability.
    pub stability_cycles: usize,
    /// ε of n-cycle stability.
    pub epsilon: f64,
    /// Grid points whose energy is above this are not kept as examples.
    pub max_energy: f64,
}

impl Default for ConstructOptions {
    fn default() -> Self {
        ConstructOptions {
            generations: 30,
            popsize: 12,
            sigma0: 0.2,
            recollective: true,
            alpha: 0.25,
            seed: 1,
            stability_cycles: 5,
            epsilon: 0.3,
            max_energy: 1.0,
        }
    }
}

impl ConstructOptions {
    /// CMA-ES with this popsize, seed and generation budget.
    pub fn cma(&self) -> CmaOptions {
        CmaOptions {
            popsize: Some(self.popsize),
            seed: self.seed,
            parallel: true,
            stop: StopOptions {
                max_iter: Some(self.generations),
                ..StopOptions::default()
            },
            ..CmaOptions::default()
        }
    }
}

/// The result of control adaptation at one grid point.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GridPoint {
    pub target: SkillTarget,
    /// Optimized skill parameters X_j.
    pub x: Vec<f64>,
    /// The task Y_j they perform from S0 (x, y, z, wx, wy, wz).
    pub y: [f64; 6],
    pub energy: f64,
    /// Consecutive stable cycles of X_j repeated (up to the options' n).
    pub stable_cycles: usize,
    /// New simulations this point's optimization ran.
    pub simulations: u64,
    /// Population slots it filled from the cache.
    pub cache_samples: u64,
}

/// Control adaptation over `targets` in order; `progress` sees each finished point.
pub fn construct<const K: usize>(
    problem: &SkillProblem,
    targets: &[SkillTarget],
    opts: &ConstructOptions,
    mut progress: impl FnMut(usize, &GridPoint),
) -> Result<Vec<GridPoint>, SkillError> {
    let ropts = RecollectiveOptions {
        alpha: if opts.recollective { opts.alpha } else { 1.0 },
        sigma0: opts.sigma0,
        warm_start: opts.recollective,
        cma: opts.cma(),
        ..RecollectiveOptions::default()
    };
    let mut solver = Recollective::<SkillProblem, K>::new(problem, ropts)?;
    let mut out = Vec::with_capacity(targets.len());
    for (i, target) in targets.iter().enumerate() {
        let report = solver.solve(target, &problem.x0)?;
        let y = problem.simulate_from_start(&report.x_best);
        let point = GridPoint {
            target: *target,
            y: y.task(),
            energy: report.f_best,
            stable_cycles: problem.stable_cycles(
                &report.x_best,
                opts.stability_cycles,
                opts.epsilon,
            ),
            x: report.x_best,
            simulations: report.simulations,
            cache_samples: report.cache_samples,
        };
        progress(i, &point);
        out.push(point);
    }
    Ok(out)
}

/// The tilt of the root's up axis from the world's (rad): a luxo tipped over by more than
/// [`FALL_TILT`] has fallen.
pub fn tilt(state: &State) -> f64 {
    let (_, q) = root_pose(state);
    (q * Vector3::y()).angle(&Vector3::y())
}

/// Tilt beyond which a ground creature counts as fallen.
pub const FALL_TILT: f64 = 1.0;

/// Whether the model's root is free-floating (the layout the skill's frames read).
pub fn has_free_root(sim: &Simulator) -> bool {
    sim.model
        .bodies
        .first()
        .is_some_and(|b| b.joint.kind == JointKind::Free)
}
