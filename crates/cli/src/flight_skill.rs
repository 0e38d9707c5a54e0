//! `choreo flight skill`: a parameterized motor skill (§5.2) for the luxo or the turtle, built
//! over a grid of targets by recollective CMA, then steered to random goals by differential
//! k-NN regression (Eq. 5.9), beside plain k-NN and the base controller.

use std::path::PathBuf;

use anyhow::{Context, bail};
use flight_sim::{Model, Simulator};
use nalgebra::Vector3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rl::skill::construct::{
    ConstructOptions, GridPoint, SkillProblem, TaskSpace, Warmup, adapt_base, construct,
    ground_grid, has_free_root, swim_grid, swim_target,
};
use rl::skill::controller::{
    Reach, SkillController, Steering, hop_toward, one_cycle_error, reach_goal, swim_toward, usable,
};
use rl::skill::cycle::{AdaptationWeights, Egocentric, Frame, SkillTarget};
use rl::skill::{CreatureSkill, habitat_simulator};
use serde::Serialize;

use rl::plot::{PALETTE, Series, cross};

use crate::flight_rl::{bar, write_json};

/// Seconds the creature holds its first pose to come to rest, and the base controller's cycles
/// after that, before the state is taken as S0.
const SETTLE_SECONDS: f64 = 1.5;
const NOMINAL_CYCLES: usize = 3;
/// Chained cycles from S0 the base controller's adaptation scores.
const ADAPT_CYCLES: usize = 3;

/// Goals whose paths `paths.png` draws.
const PATHS_SHOWN: usize = 10;

fn write_picture(path: &std::path::Path, series: &[Series]) -> anyhow::Result<()> {
    rl::plot::write_png(path, series).map_err(anyhow::Error::msg)
}

/// Arguments of `choreo flight skill`.
#[derive(Debug, Clone, clap::Args)]
pub struct SkillArgs {
    /// Creature JSON file: the luxo (`assets/creatures/luxo.json`, Eqs. 5.1–5.2) or the turtle
    /// (`assets/creatures/turtle.json`, Eqs. 5.3–5.4).
    #[arg(long)]
    pub creature: PathBuf,
    /// Luxo: radius of the grid of hop targets around it, and the longest hop asked for (m).
    #[arg(long, default_value_t = 0.15)]
    pub grid_radius: f64,
    /// Luxo: spacing of the grid (m).
    #[arg(long, default_value_t = 0.05)]
    pub grid_step: f64,
    /// Turtle: steering and elevation angles of the grid, ± this many degrees.
    #[arg(long, default_value_t = 60.0)]
    pub grid_angle: f64,
    /// Turtle: the nominal stroke's length (m per cycle), straight ahead, that the base
    /// controller is adapted to and the grid turns.
    #[arg(long, default_value_t = 0.15)]
    pub stroke: f64,
    /// Turtle: the grid's stroke lengths, as multiples of --stroke (the radial axis of the
    /// thesis' cylindrical grid), comma-separated.
    #[arg(long, value_delimiter = ',', default_value = "0.33,0.67,1,1.33")]
    pub grid_strokes: Vec<f64>,
    /// Turtle: grid points per angle.
    #[arg(long, default_value_t = 5)]
    pub grid_steps: usize,
    /// CMA generations of the base controller's adaptation to its nominal task.
    #[arg(long, default_value_t = 100)]
    pub base_generations: u64,
    /// CMA generations per grid point.
    #[arg(long, default_value_t = 30)]
    pub generations: u64,
    /// CMA samples per generation.
    #[arg(long, default_value_t = 16)]
    pub popsize: usize,
    /// Fraction of each generation simulated anew by recollective CMA (α of Algorithm 4; the
    /// rest comes from the cache). Above (task dimension + 1) / popsize the task-space
    /// ellipsoid of Eq. 5.11 has full rank.
    #[arg(long, default_value_t = 0.5)]
    pub alpha: f64,
    /// Also build the grid with standard CMA (Algorithm 3) and report the simulations saved.
    #[arg(long)]
    pub compare_standard: bool,
    /// n of n-cycle stability: grid results must repeat this many cycles within --epsilon of
    /// S0 to become examples (0 keeps every converged one).
    #[arg(long, default_value_t = 5)]
    pub stable_cycles: usize,
    /// ε of n-cycle stability, on the root's height, tilt (rad) and velocities (m/s, rad/s) in
    /// its own frame.
    #[arg(long, default_value_t = 0.3)]
    pub epsilon: f64,
    /// c_regul of Eq. 5.8: how strongly control adaptation keeps X near X0 (and so how smooth
    /// the examples are in X for the regression to average).
    #[arg(long, default_value_t = 0.1)]
    pub regularization: f64,
    /// Neighbours of the k-NN regression (Eq. 5.9).
    #[arg(long, default_value_t = 4)]
    pub k: usize,
    /// Random goals (luxo: 1–2.5 m away in any direction; turtle: 1.5–3 m ahead within ±60°
    /// of steering and ±30° of elevation).
    #[arg(long, default_value_t = 50)]
    pub goals: usize,
    /// Cycles (hops, strokes) allowed per goal.
    #[arg(long, default_value_t = 40)]
    pub max_cycles: usize,
    /// A goal is reached within this distance (m; horizontal for the luxo).
    #[arg(long, default_value_t = 0.3)]
    pub radius: f64,
    /// Seed of the CMA runs and of the goals.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Output folder (skill.json, report.json, grid.png, paths.png).
    #[arg(long)]
    pub out: PathBuf,
    /// Print the report as JSON.
    #[arg(long)]
    pub json: bool,
}

/// The base controller before and after its adaptation to the nominal task.
#[derive(Serialize)]
struct BaseAdaptation {
    user_x0: Vec<f64>,
    x0: Vec<f64>,
    /// Mean energy per cycle of the adapted X0 over its chained cycles.
    energy: f64,
}

#[derive(Serialize)]
struct Construction {
    method: &'static str,
    grid_points: usize,
    simulations: u64,
    cache_samples: u64,
    /// Grid points with energy ≤ the threshold.
    converged: usize,
    /// Of those, 5-cycle stable (the regression's examples).
    examples: usize,
    mean_energy: f64,
    seconds: f64,
}

#[derive(Serialize)]
struct SteeringReport {
    steering: &'static str,
    /// Mean distance between a wanted in-range task and what the chosen X does from S0.
    one_cycle_error: f64,
    success_rate: f64,
    falls: usize,
    mean_closest: f64,
    /// Mean cycles to the goal over the reached ones (none reached: null).
    mean_cycles_when_reached: Option<f64>,
}

#[derive(Serialize)]
struct SkillReport {
    creature: String,
    skill_parameters: usize,
    base: BaseAdaptation,
    /// What the adapted base controller does from S0 (the task space's Y0).
    y0: Vec<f64>,
    construction: Vec<Construction>,
    steering: Vec<SteeringReport>,
    goals: usize,
    seed: u64,
}

#[derive(Serialize)]
struct SkillFile<'a> {
    creature: &'a str,
    x0: &'a [f64],
    options: &'a ConstructOptions,
    points: &'a [GridPoint],
}

/// What differs between the creatures: the reference, frame, task space, grid, goals and the
/// task asked for on the way to a goal.
struct Creature {
    problem: SkillProblem,
    base: BaseAdaptation,
    /// Random tasks inside the grid's range, for the one-cycle accuracy.
    tasks: Vec<Vec<f64>>,
    targets: Vec<SkillTarget>,
    goals: Vec<Vector3<f64>>,
    desired: Box<dyn Fn(Vector3<f64>) -> Vec<f64>>,
}

fn creature(args: &SkillArgs, opts: &ConstructOptions) -> anyhow::Result<Creature> {
    let model = Model::load(&args.creature)?;
    let name = model.name.clone();
    let CreatureSkill {
        reference,
        frame,
        space,
    } = CreatureSkill::of(&model).with_context(|| args.creature.display().to_string())?;
    let fresh = habitat_simulator(model);
    if !has_free_root(&fresh) {
        bail!("{}: the root must be a free joint", args.creature.display());
    }
    let warmup = Warmup {
        settle_seconds: SETTLE_SECONDS,
        cycles: NOMINAL_CYCLES,
    };
    let nominal = |x: &[f64]| -> anyhow::Result<Simulator> {
        warmup.start(&fresh, &reference, x, frame).with_context(|| {
            format!(
                "{}: the {name} diverged under its base controller",
                args.creature.display()
            )
        })
    };
    let user_x0 = reference.base_params();
    let mut problem = SkillProblem {
        start: nominal(&user_x0)?,
        reference: reference.clone(),
        frame,
        space,
        weights: AdaptationWeights {
            regularization: args.regularization,
            ..AdaptationWeights::default()
        },
        x0: user_x0.clone(),
    };
    // The nominal task: hop in place, or stroke straight ahead.
    let (stroke, speed) = (args.stroke, args.stroke / reference.period);
    let nominal_task = match space {
        TaskSpace::Ground => SkillTarget::at_rest([0.0; 3]),
        TaskSpace::Full => swim_target(stroke, speed, 0.0, 0.0),
    };
    let base_opts = ConstructOptions {
        generations: args.base_generations,
        ..*opts
    };
    let (x0, energy) = adapt_base(
        &problem,
        &fresh,
        warmup,
        &nominal_task,
        ADAPT_CYCLES,
        &base_opts,
    )?;
    problem.start = nominal(&x0)?;
    problem.x0.clone_from(&x0);
    let base = BaseAdaptation {
        user_x0,
        x0,
        energy,
    };
    let mut rng = ChaCha8Rng::seed_from_u64(args.seed);
    let mut angle = |max: f64| rng.random_range(-max..=max);
    let pi = std::f64::consts::PI;
    if space == TaskSpace::Ground {
        let goals = (0..args.goals)
            .map(|_| {
                let (a, r) = (angle(pi), 1.0 + 1.5 * angle(1.0).abs());
                Vector3::new(r * a.cos(), 0.0, r * a.sin())
            })
            .collect();
        let stride = args.grid_radius;
        let tasks = (0..args.goals)
            .map(|_| {
                let (a, r) = (angle(pi), stride * angle(1.0).abs().sqrt());
                vec![r * a.cos(), r * a.sin()]
            })
            .collect();
        return Ok(Creature {
            tasks,
            targets: ground_grid(args.grid_radius, args.grid_step),
            goals,
            desired: Box::new(move |g| hop_toward(g, stride)),
            problem,
            base,
        });
    }
    let max = args.grid_angle.to_radians();
    let start = Egocentric::of(&problem.start.state, Frame::Body);
    let goals = (0..args.goals)
        .map(|_| {
            let (steer, elevation) = (angle(pi / 3.0), angle(pi / 6.0));
            let r = 1.5 + 0.75 * (1.0 + angle(1.0));
            let t = swim_target(r, 0.0, steer, elevation);
            start.origin
                + start.rotation * Vector3::new(t.position[0], t.position[1], t.position[2])
        })
        .collect();
    let distances: Vec<f64> = args.grid_strokes.iter().map(|m| m * stroke).collect();
    let range = distances
        .iter()
        .fold((f64::INFINITY, 0.0f64), |(lo, hi), d| {
            (lo.min(*d), hi.max(*d))
        });
    let period = reference.period;
    let tasks = (0..args.goals)
        .map(|_| {
            let t = swim_target(stroke, speed, angle(max), angle(max));
            t.position.iter().chain(&t.rotation).copied().collect()
        })
        .collect();
    Ok(Creature {
        tasks,
        targets: swim_grid(&distances, reference.period, max, max, args.grid_steps),
        goals,
        desired: Box::new(move |g| swim_toward(g, range, period, max, max)),
        problem,
        base,
    })
}

/// Top view (x, z) of the grid: a segment from every target to what its optimized X does from
/// S0, blue when 5-cycle stable, red when not (after Fig. 5.4).
fn grid_picture(points: &[GridPoint], stable: usize) -> Vec<Series> {
    let mut out = Vec::new();
    let (mut blue, mut red) = (true, true);
    for p in points {
        let ok = p.stable_cycles >= stable;
        let first = if ok { &mut blue } else { &mut red };
        let label = if std::mem::take(first) {
            if ok {
                "stable: target to outcome"
            } else {
                "not stable"
            }
        } else {
            ""
        };
        let t = p.target.position;
        out.push(Series {
            points: vec![(t[0], t[2]), (p.y[0], p.y[2])],
            color: if ok { PALETTE[0] } else { PALETTE[1] },
            label: label.to_string(),
        });
    }
    out
}

/// Top view (x, z) of the differential controller's root paths, each goal a small cross.
fn paths_picture(reaches: &[(Vector3<f64>, Reach)]) -> Vec<Series> {
    let mut out = Vec::new();
    for (i, (g, r)) in reaches.iter().enumerate() {
        let color = PALETTE[i % PALETTE.len()];
        out.push(Series {
            points: r.path.iter().map(|p| (p[0], p[2])).collect(),
            color,
            label: String::new(),
        });
        out.extend(cross(g.x, g.z, 0.05, color));
    }
    out
}

/// Runs `choreo flight skill`.
pub fn run(args: &SkillArgs) -> anyhow::Result<()> {
    if !(args.grid_step > 0.0 && args.grid_radius > 0.0 && args.grid_angle >= 0.0) {
        bail!(
            "--grid-step / --grid-radius / --grid-angle: expected a step > 0, a radius > 0 and an angle ≥ 0, got {} / {} / {}",
            args.grid_step,
            args.grid_radius,
            args.grid_angle
        );
    }
    if args.grid_strokes.is_empty()
        || args
            .grid_strokes
            .iter()
            .any(|m| !(m.is_finite() && *m > 0.0))
    {
        bail!(
            "--grid-strokes: expected positive multiples of --stroke, got {:?}",
            args.grid_strokes
        );
    }
    if args.popsize < 4
        || args.generations == 0
        || args.base_generations == 0
        || args.k == 0
        || args.grid_steps == 0
    {
        bail!(
            "--popsize ≥ 4, --generations ≥ 1, --base-generations ≥ 1, --k ≥ 1 and --grid-steps ≥ 1 expected"
        );
    }
    if !(args.alpha > 0.0 && args.alpha <= 1.0) {
        bail!("--alpha: expected 0 < α ≤ 1, got {}", args.alpha);
    }
    let base_opts = ConstructOptions {
        generations: args.generations,
        popsize: args.popsize,
        seed: args.seed,
        alpha: args.alpha,
        stability_cycles: args.stable_cycles,
        epsilon: args.epsilon,
        ..ConstructOptions::default()
    };
    let Creature {
        problem,
        base,
        tasks,
        targets,
        goals,
        desired,
    } = creature(args, &base_opts)?;
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("{}: cannot create", args.out.display()))?;
    let mut constructions = Vec::new();
    let mut built = None;
    let methods: &[bool] = if args.compare_standard {
        &[true, false]
    } else {
        &[true]
    };
    for &recollective in methods {
        let opts = ConstructOptions {
            recollective,
            ..base_opts
        };
        let what = if recollective {
            "recollective CMA"
        } else {
            "standard CMA"
        };
        let pb = bar(targets.len() as u64, what);
        let t0 = std::time::Instant::now();
        let points = match problem.space {
            TaskSpace::Ground => construct::<2>(&problem, &targets, &opts, |_, p| {
                pb.set_message(format!("E {:.3}", p.energy));
                pb.inc(1);
            })?,
            TaskSpace::Full => construct::<6>(&problem, &targets, &opts, |_, p| {
                pb.set_message(format!("E {:.3}", p.energy));
                pb.inc(1);
            })?,
        };
        pb.finish_and_clear();
        constructions.push(Construction {
            method: what,
            grid_points: points.len(),
            simulations: points.iter().map(|p| p.simulations).sum(),
            cache_samples: points.iter().map(|p| p.cache_samples).sum(),
            converged: points
                .iter()
                .filter(|p| p.energy <= opts.max_energy)
                .count(),
            examples: usable(&points, opts.max_energy, opts.stability_cycles).count(),
            mean_energy: points.iter().map(|p| p.energy).sum::<f64>() / points.len().max(1) as f64,
            seconds: t0.elapsed().as_secs_f64(),
        });
        if recollective {
            built = Some((points, opts));
        }
    }
    let Some((points, opts)) = built else {
        bail!("no skill was built");
    };
    write_json(
        &args.out.join("skill.json"),
        &SkillFile {
            creature: &problem.start.model.name,
            x0: &problem.x0,
            options: &opts,
            points: &points,
        },
    )?;
    write_picture(
        &args.out.join("grid.png"),
        &grid_picture(&points, opts.stability_cycles),
    )?;
    let mut steering = Vec::new();
    for s in Steering::ALL {
        let controller = SkillController::new(
            &problem,
            &points,
            args.k,
            opts.max_energy,
            opts.stability_cycles,
            s,
        );
        let one_cycle = one_cycle_error(&controller, &tasks);
        let pb = bar(goals.len() as u64, s.name());
        let reaches: Vec<Reach> = goals
            .iter()
            .map(|g| {
                let r = reach_goal(&controller, *g, args.radius, args.max_cycles, &desired);
                pb.inc(1);
                r
            })
            .collect();
        pb.finish_and_clear();
        if s == Steering::Differential {
            let shown: Vec<(Vector3<f64>, Reach)> = goals
                .iter()
                .copied()
                .zip(reaches.iter().cloned())
                .take(PATHS_SHOWN)
                .collect();
            write_picture(&args.out.join("paths.png"), &paths_picture(&shown))?;
        }
        let n = goals.len().max(1) as f64;
        let reached: Vec<&Reach> = reaches.iter().filter(|r| r.reached).collect();
        steering.push(SteeringReport {
            steering: s.name(),
            one_cycle_error: one_cycle,
            success_rate: reached.len() as f64 / n,
            falls: reaches.iter().filter(|r| r.fell).count(),
            mean_closest: reaches.iter().map(|r| r.closest).sum::<f64>() / n,
            mean_cycles_when_reached: (!reached.is_empty()).then(|| {
                reached.iter().map(|r| r.cycles as f64).sum::<f64>() / reached.len() as f64
            }),
        });
    }
    let y0 = problem
        .space
        .task(&problem.simulate_from_start(&problem.x0));
    let report = SkillReport {
        creature: problem.start.model.name.clone(),
        skill_parameters: problem.x0.len(),
        base,
        y0,
        construction: constructions,
        steering,
        goals: goals.len(),
        seed: args.seed,
    };
    write_json(&args.out.join("report.json"), &report)?;
    if args.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        for c in &report.construction {
            println!(
                "{}: {} grid points, {} simulations ({} from the cache), {} converged, {} stable examples, {:.1} s",
                c.method,
                c.grid_points,
                c.simulations,
                c.cache_samples,
                c.converged,
                c.examples,
                c.seconds
            );
        }
        for s in &report.steering {
            println!(
                "{}: one-cycle error {:.3}; {:.0} % of {} goals reached, {} falls, mean closest {:.2} m",
                s.steering,
                s.one_cycle_error,
                100.0 * s.success_rate,
                report.goals,
                s.falls,
                s.mean_closest
            );
        }
    }
    Ok(())
}
