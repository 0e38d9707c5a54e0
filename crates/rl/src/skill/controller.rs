//! The runtime controller of a parameterized motor skill (§5.2.3): before every cycle, a
//! preparatory simulation of the base parameters X0 from the current state says what task Y′
//! they would do; the differential k-NN regression (Eq. 5.9) turns ΔY = Y − Y′ into ΔX, and
//! the cycle runs with X = X0 + ΔX.

use flight_sim::Simulator;
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use super::construct::{FALL_TILT, GridPoint, SkillProblem, swim_target, tilt};
use super::cycle::{Egocentric, Frame, root_pose, simulate_cycle};
use super::regression::{Example, KnnRegression};

/// How the controller picks its parameters.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Steering {
    /// Differential regression with the preparatory simulation (the thesis' controller).
    Differential,
    /// Regression from the nominal Y0, as if the state were always S0.
    Plain,
    /// The base controller: X0 every cycle.
    Base,
}

impl Steering {
    pub const ALL: [Steering; 3] = [Steering::Differential, Steering::Plain, Steering::Base];

    pub fn name(self) -> &'static str {
        match self {
            Steering::Differential => "differential k-NN",
            Steering::Plain => "plain k-NN",
            Steering::Base => "base controller",
        }
    }
}

/// A controller over the examples of a constructed skill.
pub struct SkillController<'a> {
    pub problem: &'a SkillProblem,
    pub regression: KnnRegression,
    /// Y0: what X0 does from S0.
    pub y0: Vec<f64>,
    pub steering: Steering,
}

impl<'a> SkillController<'a> {
    /// The examples are the grid points with energy ≤ `max_energy` and at least
    /// `stable_cycles` stable cycles.
    pub fn new(
        problem: &'a SkillProblem,
        points: &[GridPoint],
        k: usize,
        max_energy: f64,
        stable_cycles: usize,
        steering: Steering,
    ) -> SkillController<'a> {
        let y0 = problem
            .space
            .task(&problem.simulate_from_start(&problem.x0));
        let examples = usable(points, max_energy, stable_cycles)
            .map(|p| {
                let mut y = problem.space.select(&p.y);
                for (a, b) in y.iter_mut().zip(&y0) {
                    *a -= b;
                }
                Example {
                    dx: p.x.iter().zip(&problem.x0).map(|(a, b)| a - b).collect(),
                    dy: y,
                }
            })
            .collect();
        SkillController {
            problem,
            regression: KnnRegression {
                examples,
                k,
                weights: Vec::new(),
            },
            y0,
            steering,
        }
    }

    /// Skill parameters for performing task `desired` from `sim`'s state.
    pub fn params(&self, sim: &Simulator, desired: &[f64]) -> Vec<f64> {
        let p = self.problem;
        let y_now = match self.steering {
            Steering::Base => return p.x0.clone(),
            Steering::Plain => self.y0.clone(),
            Steering::Differential => {
                let mut prep = sim.clone();
                p.space
                    .task(&simulate_cycle(&mut prep, &p.reference, &p.x0, p.frame))
            }
        };
        let dy: Vec<f64> = desired.iter().zip(&y_now).map(|(a, b)| a - b).collect();
        let dx = self.regression.predict(&dy).unwrap_or_default();
        p.x0.iter()
            .enumerate()
            .map(|(i, x)| x + dx.get(i).copied().unwrap_or(0.0))
            .collect()
    }
}

/// Grid points good enough to be examples.
pub fn usable(
    points: &[GridPoint],
    max_energy: f64,
    stable_cycles: usize,
) -> impl Iterator<Item = &GridPoint> {
    points
        .iter()
        .filter(move |p| p.energy <= max_energy && p.stable_cycles >= stable_cycles)
}

/// How one attempt at a goal went.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Reach {
    pub reached: bool,
    /// A ground creature tipped over (tilt > [`FALL_TILT`]) or the simulation diverged.
    pub fell: bool,
    /// Cycles run.
    pub cycles: usize,
    /// Closest approach of the root to the goal (m; horizontal on the ground).
    pub closest: f64,
    /// The root's position at the start and after every cycle.
    pub path: Vec<[f64; 3]>,
}

/// Moves toward `goal` (world) from `problem`'s S0 a cycle at a time: before each cycle
/// `desired` turns the goal, in the current egocentric frame, into the task to ask for; stops
/// on reaching within `radius`, on a fall or after `max_cycles`.
pub fn reach_goal(
    controller: &SkillController,
    goal: Vector3<f64>,
    radius: f64,
    max_cycles: usize,
    desired: impl Fn(Vector3<f64>) -> Vec<f64>,
) -> Reach {
    let p = controller.problem;
    let mut sim = p.start.clone();
    let distance = |sim: &Simulator| {
        let (r, _) = root_pose(&sim.state);
        let mut d = r - goal;
        if p.frame == Frame::Heading {
            d.y = 0.0;
        }
        d.norm()
    };
    let root = |sim: &Simulator| -> [f64; 3] { root_pose(&sim.state).0.into() };
    let mut reach = Reach {
        reached: false,
        fell: false,
        cycles: 0,
        closest: distance(&sim),
        path: vec![root(&sim)],
    };
    while reach.cycles < max_cycles && !reach.reached && !reach.fell {
        let frame = Egocentric::of(&sim.state, p.frame);
        let x = controller.params(&sim, &desired(frame.point(&goal)));
        let y = simulate_cycle(&mut sim, &p.reference, &x, p.frame);
        reach.path.push(root(&sim));
        reach.cycles += 1;
        reach.closest = reach.closest.min(distance(&sim));
        reach.reached = reach.closest <= radius;
        reach.fell = y.failed || (p.frame == Frame::Heading && tilt(&sim.state) > FALL_TILT);
    }
    reach
}

/// The hop toward a goal at `g` (heading frame), shortened to at most `stride` (m): (x, z).
pub fn hop_toward(g: Vector3<f64>, stride: f64) -> Vec<f64> {
    let len = (g.x * g.x + g.z * g.z).sqrt();
    let s = if len > stride { stride / len } else { 1.0 };
    vec![g.x * s, g.z * s]
}

/// The stroke toward a goal at `g` (body frame): the swim target with the goal's steering and
/// elevation clamped to ±`steer` and ±`elevation` (rad), a quarter of the way to the goal but
/// within the grid's stroke lengths `shortest..=longest` (m), at that stroke's mean speed over
/// a cycle of `period` s (so the creature slows, and turns tighter, near its goal).
pub fn swim_toward(
    g: Vector3<f64>,
    (shortest, longest): (f64, f64),
    period: f64,
    steer: f64,
    elevation: f64,
) -> Vec<f64> {
    let s = (-g.z).atan2(g.x).clamp(-steer, steer);
    let e =
        g.y.atan2((g.x * g.x + g.z * g.z).sqrt())
            .clamp(-elevation, elevation);
    let d = (0.25 * g.norm()).clamp(shortest, longest.max(shortest));
    let t = swim_target(d, d / period, s, e);
    t.position.iter().chain(&t.rotation).copied().collect()
}

/// One-cycle accuracy from S0: the mean Euclidean distance between each wanted task and the
/// task the controller's parameters do from S0 (the regression's own error, without the
/// state drift of chained cycles).
pub fn one_cycle_error(controller: &SkillController, tasks: &[Vec<f64>]) -> f64 {
    let p = controller.problem;
    let total: f64 = tasks
        .iter()
        .map(|want| {
            let x = controller.params(&p.start, want);
            let got = p.space.task(&p.simulate_from_start(&x));
            got.iter()
                .zip(want)
                .map(|(a, b)| (a - b) * (a - b))
                .sum::<f64>()
                .sqrt()
        })
        .sum();
    total / tasks.len().max(1) as f64
}
