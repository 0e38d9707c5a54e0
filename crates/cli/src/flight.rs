//! `choreo flight simulate` (trajectory CSV, animated glTF, energy/momentum report) and
//! `choreo bench flight` (µs per physics step).

// `!(x > 0.0)` is used on purpose: it also rejects NaN arguments.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use anyhow::{Context, bail};
use flight_sim::export::{Recording, write_csv, write_glb};
use flight_sim::{Environment, Integrator, Keyframes, Model, SimConfig, Simulator};
use rand::Rng;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// `choreo flight …` subcommands.
#[derive(Debug, Clone, clap::Subcommand)]
pub enum FlightCommand {
    /// Simulate a creature tracking its keyframes under PD servos.
    Simulate(SimulateArgs),
    /// Trajectory optimization from keyframes (optionally under uncertainty, §5.3.2).
    Optimize(crate::flight_rl::OptimizeArgs),
    /// Evolutionary deep Q-learning (or CACLA / DDPG / Evo-DDPG) on targets or a benchmark.
    Train(Box<crate::flight_rl::TrainArgs>),
    /// Evaluate a trained run on random targets.
    Eval(crate::flight_rl::EvalArgs),
    /// Corrections of a trained flight run's policy (DAgger): the optimizer flies on from
    /// states of π's misses, π imitates the continuations that reach their targets.
    Correct(crate::flight_correct::CorrectArgs),
    /// Mean learning curves per method over several runs (PNG) and steps to the base's return.
    Compare(crate::flight_rl::CompareArgs),
    /// Visuomotor stage (§5.3.3) on a run trained with obstacles: collect depth images with the
    /// motor policy, train the image path, compare both in denser fields (Fig. 5.14).
    Visuomotor(crate::flight_visuomotor::VisuomotorArgs),
    /// Parameterized motor skill (§5.2) of the luxo or the turtle: control adaptation over a grid
    /// of targets by recollective CMA, then steering to random goals by differential k-NN.
    Skill(crate::flight_skill::SkillArgs),
}

/// Options shared by simulation and benchmark.
#[derive(Debug, Clone, clap::Args)]
pub struct PhysicsArgs {
    /// Creature JSON file (assets/creatures/*.json).
    #[arg(long)]
    pub creature: PathBuf,
    /// Keyframes: a name (`energetic` → <dir>/<creature>.energetic.keyframes.json) or a path.
    /// Without it the servos hold the zero pose.
    #[arg(long)]
    pub keyframes: Option<String>,
    /// Switch off the thin-shell aerodynamics.
    #[arg(long)]
    pub no_aero: bool,
    /// Switch off gravity.
    #[arg(long)]
    pub no_gravity: bool,
    /// Uniform wind velocity "x,y,z" in m/s (world frame).
    #[arg(long, value_parser = parse_vec3)]
    pub wind: Option<nalgebra::Vector3<f64>>,
    /// Switch off the servos (passive dynamics).
    #[arg(long)]
    pub passive: bool,
    /// Physics time step in seconds.
    #[arg(long, default_value_t = 0.001)]
    pub dt: f64,
    /// Semi-implicit Euler without the base momentum balance (plain symplectic Euler).
    #[arg(long)]
    pub no_momentum_balance: bool,
    /// Integrator: euler (semi-implicit) | rk4.
    #[arg(long, default_value = "euler")]
    pub integrator: String,
}

/// Arguments of `choreo flight simulate`.
#[derive(Debug, Clone, clap::Args)]
pub struct SimulateArgs {
    #[command(flatten)]
    pub physics: PhysicsArgs,
    /// Simulated seconds.
    #[arg(long, default_value_t = 5.0)]
    pub seconds: f64,
    /// Seed of the initial joint-velocity perturbation.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Standard deviation (rad/s) of a random initial velocity on every DoF (0 = none).
    #[arg(long, default_value_t = 0.0)]
    pub perturb: f64,
    /// Output folder (trajectory.csv, <creature>.glb, report.json).
    #[arg(long)]
    pub out: PathBuf,
    /// Samples per second written to the CSV and glTF.
    #[arg(long, default_value_t = 30.0)]
    pub fps: f64,
    /// Print the report as JSON.
    #[arg(long)]
    pub json: bool,
}

/// Arguments of `choreo bench flight`.
#[derive(Debug, Clone, clap::Args)]
pub struct BenchFlightArgs {
    #[command(flatten)]
    pub physics: PhysicsArgs,
    /// Timed steps (after 10% warm-up).
    #[arg(long, default_value_t = 20_000)]
    pub steps: usize,
    /// Repetitions; the median is reported.
    #[arg(long, default_value_t = 5)]
    pub repeats: usize,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
}

struct Setup {
    sim: Simulator,
    keyframes: Option<Keyframes>,
}

fn setup(p: &PhysicsArgs) -> anyhow::Result<Setup> {
    let model = Model::load(&p.creature)?;
    let integrator = match p.integrator.as_str() {
        "euler" => Integrator::SemiImplicitEuler,
        "rk4" => Integrator::Rk4,
        other => bail!("--integrator: unknown `{other}` (expected euler or rk4)"),
    };
    if !(p.dt > 0.0 && p.dt <= 0.1) {
        bail!("--dt: expected a step in (0, 0.1] seconds, got {}", p.dt);
    }
    let mut environment = Environment::for_habitat(model.habitat);
    if p.no_aero {
        environment.aerodynamics = false;
    }
    if p.no_gravity {
        environment.gravity = nalgebra::Vector3::zeros();
    }
    if let Some(w) = p.wind {
        environment.wind = w;
    }
    let keyframes = match &p.keyframes {
        None => None,
        Some(k) => Some(Keyframes::load(
            &keyframe_path(&p.creature, &model.name, k),
            &model,
        )?),
    };
    let mut model = model;
    if p.passive {
        for b in &mut model.bodies {
            b.joint.actuated = false;
        }
    }
    let sim = Simulator::new(
        model,
        SimConfig {
            dt: p.dt,
            integrator,
            environment,
            conserve_momentum: !p.no_momentum_balance,
            ..SimConfig::default()
        },
    );
    Ok(Setup { sim, keyframes })
}

pub(crate) fn parse_vec3(text: &str) -> Result<nalgebra::Vector3<f64>, String> {
    let parts: Vec<&str> = text.split(',').map(str::trim).collect();
    let values: Result<Vec<f64>, _> = parts.iter().map(|p| p.parse::<f64>()).collect();
    match values {
        Ok(v) if v.len() == 3 && v.iter().all(|x| x.is_finite()) => {
            Ok(nalgebra::Vector3::new(v[0], v[1], v[2]))
        }
        _ => Err(format!(
            "expected three finite numbers \"x,y,z\", got `{text}`"
        )),
    }
}

/// Keyframes given as a path, or as a name `k` beside the creature file:
/// `<dir>/<creature name>.<k>.keyframes.json`.
pub(crate) fn keyframe_path(creature: &Path, name: &str, k: &str) -> PathBuf {
    let as_path = PathBuf::from(k);
    if as_path.is_file() {
        return as_path;
    }
    let dir = creature.parent().unwrap_or(Path::new("."));
    dir.join(format!("{name}.{k}.keyframes.json"))
}

/// Runs `choreo flight …`.
pub fn run(cmd: &FlightCommand) -> anyhow::Result<()> {
    match cmd {
        FlightCommand::Simulate(args) => simulate(args),
        FlightCommand::Optimize(args) => crate::flight_rl::optimize(args),
        FlightCommand::Train(args) => crate::flight_rl::train(args),
        FlightCommand::Eval(args) => crate::flight_rl::eval(args),
        FlightCommand::Correct(args) => crate::flight_correct::correct(args),
        FlightCommand::Compare(args) => crate::flight_rl::compare(args),
        FlightCommand::Visuomotor(args) => crate::flight_visuomotor::run(args),
        FlightCommand::Skill(args) => crate::flight_skill::run(args),
    }
}

fn simulate(args: &SimulateArgs) -> anyhow::Result<()> {
    if !(args.seconds > 0.0) {
        bail!("--seconds: expected > 0, got {}", args.seconds);
    }
    if !(args.fps > 0.0) {
        bail!("--fps: expected > 0, got {}", args.fps);
    }
    let Setup { mut sim, keyframes } = setup(&args.physics)?;
    if let Some(k) = &keyframes {
        let s0 = k.initial_state(&sim.model);
        sim.set_state(s0)?;
    }
    if args.perturb > 0.0 {
        let mut rng = ChaCha8Rng::seed_from_u64(args.seed);
        for k in 0..sim.state.v.len() {
            // Box–Muller normal deviates.
            let (u1, u2): (f64, f64) = (rng.random::<f64>().max(1e-300), rng.random());
            sim.state.v[k] +=
                args.perturb * (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos();
        }
    }
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("--out: cannot create {}", args.out.display()))?;
    let steps = (args.seconds / sim.config.dt).round() as u64;
    let every = ((1.0 / args.fps) / sim.config.dt).round().max(1.0) as u64;
    let mut rec = Recording::default();
    if let Some(k) = &keyframes {
        sim.target.copy_from(k.target_at(0.0));
    }
    let e0 = sim.energy();
    let h0 = sim.momentum();
    rec.record(&mut sim);
    let bar = indicatif::ProgressBar::new(steps);
    if args.json {
        bar.set_draw_target(indicatif::ProgressDrawTarget::hidden());
    }
    let mut effort = 0.0;
    let mut peak_torque: f64 = 0.0;
    let started = Instant::now();
    for s in 1..=steps {
        if let Some(k) = &keyframes {
            sim.target.copy_from(k.target_at(sim.state.time));
        }
        sim.step()?;
        effort += sim.servo_torque.norm_squared() * sim.config.dt;
        peak_torque = peak_torque.max(sim.servo_torque.amax());
        if s % every == 0 || s == steps {
            rec.record(&mut sim);
        }
        if s % 1000 == 0 {
            bar.set_position(s);
        }
    }
    bar.finish_and_clear();
    let wall = started.elapsed().as_secs_f64();
    let e1 = sim.energy();
    let h1 = sim.momentum();
    let com = sim.center_of_mass();
    let csv = args.out.join("trajectory.csv");
    write_csv(&csv, &sim.model, &rec)?;
    let glb = args.out.join(format!("{}.glb", sim.model.name));
    write_glb(&glb, &sim.model, &rec)?;
    let png = args.out.join("trajectory.png");
    skeleton::atomic::write_png_atomic(&png, &side_view(&sim.model, &rec, None, false))
        .map_err(|e| anyhow::anyhow!("cannot write {}: {e}", png.display()))?;
    let report = serde_json::json!({
        "creature": sim.model.name,
        "keyframes": keyframes.as_ref().map(|k| k.name.clone()),
        "seconds": sim.state.time,
        "steps": steps,
        "dt": sim.config.dt,
        "aerodynamics": sim.config.environment.aerodynamics,
        "wind": sim.config.environment.wind.as_slice(),
        "energy_start": {"kinetic": e0.kinetic, "potential": e0.potential, "total": e0.total()},
        "energy_end": {"kinetic": e1.kinetic, "potential": e1.potential, "total": e1.total()},
        "momentum_start": h0.as_slice(),
        "momentum_end": h1.as_slice(),
        "center_of_mass_end": com.as_slice(),
        "servo_effort": effort,
        "peak_servo_torque": peak_torque,
        "wall_seconds": wall,
        "us_per_step": wall * 1e6 / steps as f64,
        "trajectory_csv": csv.display().to_string(),
        "gltf": glb.display().to_string(),
        "picture": png.display().to_string(),
    });
    skeleton::atomic::write_atomic(
        &args.out.join("report.json"),
        serde_json::to_string_pretty(&report)?.as_bytes(),
    )
    .with_context(|| format!("cannot write {}", args.out.join("report.json").display()))?;
    if args.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        println!(
            "{}: {:.2} s simulated in {wall:.2} s ({:.1} µs/step); energy {:.1} → {:.1} J; centre of mass {:.2?}",
            sim.model.name,
            sim.state.time,
            wall * 1e6 / steps as f64,
            e0.total(),
            e1.total(),
            com.as_slice()
        );
        println!(
            "wrote {}, {}, {}",
            csv.display(),
            glb.display(),
            png.display()
        );
    }
    Ok(())
}

/// Runs `choreo bench flight`.
pub fn bench(args: &BenchFlightArgs) -> anyhow::Result<()> {
    if args.steps == 0 || args.repeats == 0 {
        bail!("--steps and --repeats: expected at least 1");
    }
    let mut times = Vec::with_capacity(args.repeats);
    let mut name = String::new();
    let mut info = (0, 0, 0);
    for _ in 0..args.repeats {
        let Setup { mut sim, keyframes } = setup(&args.physics)?;
        name.clone_from(&sim.model.name);
        info = (
            sim.model.bodies.len(),
            sim.model.nv,
            sim.model
                .bodies
                .iter()
                .map(|b| b.shells.len())
                .sum::<usize>(),
        );
        let warm = (args.steps / 10).max(1);
        for _ in 0..warm {
            if let Some(k) = &keyframes {
                sim.target.copy_from(k.target_at(sim.state.time));
            }
            sim.step()?;
        }
        let t = Instant::now();
        for _ in 0..args.steps {
            if let Some(k) = &keyframes {
                sim.target.copy_from(k.target_at(sim.state.time));
            }
            sim.step()?;
        }
        times.push(t.elapsed().as_secs_f64() * 1e6 / args.steps as f64);
    }
    times.sort_by(f64::total_cmp);
    let median = times[times.len() / 2];
    if args.json {
        println!(
            "{}",
            serde_json::to_string_pretty(&serde_json::json!({
                "creature": name,
                "bodies": info.0,
                "dof": info.1,
                "shells": info.2,
                "aerodynamics": !args.physics.no_aero,
                "servos": !args.physics.passive,
                "integrator": args.physics.integrator,
                "steps": args.steps,
                "us_per_step": median,
                "us_per_step_all": times,
            }))?
        );
    } else {
        println!(
            "{name}: {median:.2} µs/step (median of {}; {} bodies, {} DoF, {} shells, aero {})",
            args.repeats, info.0, info.1, info.2, !args.physics.no_aero
        );
    }
    Ok(())
}

/// Side view (x right, y up) of the creature's boxes and wing shells at up to 12 instants, with
/// the base path; later instants are drawn darker.
/// Wire-frame snapshots of the creature and its root path seen from the side (x right, y up)
/// or, with `top`, from above (x right, z down); an optional target is drawn as a red cross.
pub(crate) fn side_view(
    model: &Model,
    rec: &Recording,
    target: Option<nalgebra::Vector3<f64>>,
    top: bool,
) -> image::RgbImage {
    use nalgebra::Vector3;
    // Project onto the picture plane: (x, y) from the side, (x, −z) from above.
    let view = |p: Vector3<f64>| {
        if top { Vector3::new(p.x, -p.z, p.y) } else { p }
    };
    let (w, h) = (960u32, 540u32);
    let mut img = image::RgbImage::from_pixel(w, h, image::Rgb([250, 250, 245]));
    // World-space outline segments per sampled frame.
    let picks: Vec<usize> = if rec.frames.len() <= 12 {
        (0..rec.frames.len()).collect()
    } else {
        (0..12).map(|k| k * (rec.frames.len() - 1) / 11).collect()
    };
    let mut segments: Vec<(usize, Vector3<f64>, Vector3<f64>)> = Vec::new();
    for (n, &fi) in picks.iter().enumerate() {
        let f = &rec.frames[fi];
        for (b, (p, r)) in model.bodies.iter().zip(&f.poses) {
            let to_world = |v: Vector3<f64>| view(p + r * v);
            for s in &b.shells {
                for k in 0..s.vertices.len() {
                    let (a, c) = (s.vertices[k], s.vertices[(k + 1) % s.vertices.len()]);
                    segments.push((n, to_world(a), to_world(c)));
                }
            }
            if let Some(shape) = &b.shape {
                let he = shape.half_extents();
                let corner = |k: usize| {
                    let sg = |bit: usize| if k & bit == 0 { -1.0 } else { 1.0 };
                    to_world(b.com + Vector3::new(sg(1) * he.x, sg(2) * he.y, sg(4) * he.z))
                };
                for k in 0..8 {
                    for bit in [1, 2, 4] {
                        if k & bit == 0 {
                            segments.push((n, corner(k), corner(k | bit)));
                        }
                    }
                }
            }
        }
    }
    let path: Vec<Vector3<f64>> = rec
        .frames
        .iter()
        .filter_map(|f| f.poses.first().map(|p| view(p.0)))
        .collect();
    let target = target.map(view);
    let (mut lo, mut hi) = (
        Vector3::repeat(f64::INFINITY),
        Vector3::repeat(f64::NEG_INFINITY),
    );
    for p in segments
        .iter()
        .flat_map(|s| [s.1, s.2])
        .chain(path.iter().copied())
        .chain(target)
    {
        lo = lo.inf(&p);
        hi = hi.sup(&p);
    }
    if !(hi.x >= lo.x) {
        return img;
    }
    let span = ((hi.x - lo.x) / (w as f64 - 40.0))
        .max((hi.y - lo.y) / (h as f64 - 40.0))
        .max(1e-6);
    let cx = (lo.x + hi.x) / 2.0;
    let cy = (lo.y + hi.y) / 2.0;
    let px = |p: &Vector3<f64>| {
        (
            w as f64 / 2.0 + (p.x - cx) / span,
            h as f64 / 2.0 - (p.y - cy) / span,
        )
    };
    let mut line = |a: (f64, f64), b: (f64, f64), color: [u8; 3]| {
        let steps = ((b.0 - a.0).abs().max((b.1 - a.1).abs()).ceil() as usize).max(1);
        for i in 0..=steps {
            let t = i as f64 / steps as f64;
            let (x, y) = (a.0 + (b.0 - a.0) * t, a.1 + (b.1 - a.1) * t);
            if x >= 0.0 && y >= 0.0 && (x as u32) < w && (y as u32) < h {
                img.put_pixel(x as u32, y as u32, image::Rgb(color));
            }
        }
    };
    for win in path.windows(2) {
        line(px(&win[0]), px(&win[1]), [60, 120, 200]);
    }
    let last = picks.len().max(2) - 1;
    for (n, a, b) in &segments {
        let shade = (200.0 - 170.0 * (*n as f64 / last as f64)) as u8;
        line(px(a), px(b), [shade, shade / 2 + 20, 30]);
    }
    if let Some(t) = target {
        let (x, y) = px(&t);
        for d in [(-8.0, -8.0, 8.0, 8.0), (-8.0, 8.0, 8.0, -8.0)] {
            for o in [-1.0, 0.0, 1.0] {
                line(
                    (x + d.0 + o, y + d.1),
                    (x + d.2 + o, y + d.3),
                    [220, 30, 30],
                );
            }
        }
    }
    img
}
