//! `choreo flight visuomotor`: the visuomotor stage of §5.3.3 on a run trained with obstacles —
//! data collection with the motor policy, image-path training, and the Fig. 5.14 comparison
//! of the motor and visuomotor policies in denser and denser obstacle fields.

use crate::flight_rl::{bar, load_config, train_env, write_json};
use anyhow::{Context, bail};
use nalgebra::Vector3;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rl::checkpoint;
use rl::conv::ConvSpec;
use rl::dql::OBSTACLE_BRANCH;
use rl::plot::{PALETTE, Series};
use rl::vision::DepthCamera;
use rl::visuomotor::VisuomotorNet;
use rl::visuomotor_control::{Controller, ObstacleEval, collect, evaluate};
use serde::Serialize;
use std::path::PathBuf;

/// Arguments of `choreo flight visuomotor`.
#[derive(Debug, Clone, clap::Args)]
pub struct VisuomotorArgs {
    /// A run directory written by `choreo flight train … --obstacles N`.
    pub run_dir: PathBuf,
    /// Training samples (control steps) to collect with the motor policy (thesis: 100,000).
    #[arg(long, default_value_t = 20_000)]
    pub samples: usize,
    /// Per-step exploration noise σ while collecting (normalized action units).
    #[arg(long, default_value_t = 0.3)]
    pub noise: f32,
    /// Passes over the data (minibatches of 32, as the thesis).
    #[arg(long, default_value_t = 10)]
    pub epochs: usize,
    #[arg(long, default_value_t = 1e-3)]
    pub lr: f32,
    /// Obstacle counts of the Fig. 5.14 comparison.
    #[arg(long, value_delimiter = ',', default_value = "5,10,20,40")]
    pub densities: Vec<usize>,
    /// Targets per density.
    #[arg(long, default_value_t = 50)]
    pub targets: usize,
    #[arg(long, default_value_t = 2.0)]
    pub radius: f64,
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    #[arg(long)]
    pub out: PathBuf,
    #[arg(long)]
    pub json: bool,
}

#[derive(Serialize)]
struct DensityRow {
    obstacles: usize,
    motor: ObstacleEval,
    visuomotor: ObstacleEval,
}

#[derive(Serialize)]
struct VisuomotorReport {
    samples: usize,
    held_out: usize,
    conv_params: usize,
    /// Mean training loss per epoch and held-out MSE after it (against the motor policy).
    train_loss: Vec<f64>,
    held_out_mse: Vec<f64>,
    /// Held-out MSE of the student before training (its image path at initialisation).
    held_out_mse_initial: f64,
    /// Held-out MSE of the motor policy itself told that no obstacle is near (every slot
    /// "missing"): how much of its output the obstacles explain; an image path that beats it
    /// has learned where the obstacles are.
    held_out_mse_no_obstacles: f64,
    /// Obstacles the motor policy encodes (the closest ones).
    motor_slots: usize,
    densities: Vec<DensityRow>,
    seconds: f64,
}

/// `choreo flight visuomotor`.
pub fn run(args: &VisuomotorArgs) -> anyhow::Result<()> {
    let t0 = std::time::Instant::now();
    let cfg = load_config(&args.run_dir)?;
    let ck = args.run_dir.join("checkpoint.bin");
    let learner = checkpoint::load(&ck)?;
    let env = train_env(&cfg)?;
    let Some((region, _)) = env.obstacles else {
        bail!(
            "{}: the run was trained without obstacles (train it with --obstacles N)",
            args.run_dir.display()
        );
    };
    // The π model selection kept (obstacle runs validate it as trained), else the last one.
    let kept = learner.selected_policy();
    let teacher = kept.as_ref().unwrap_or(&learner.policy);
    if teacher.spec.branches.len() != OBSTACLE_BRANCH + 1 {
        bail!(
            "{}: the policy has {} input branches; the visuomotor stage needs dynamic, target \
             and obstacle branches (retrain with this version)",
            ck.display(),
            teacher.spec.branches.len()
        );
    }
    if args.samples == 0 || args.epochs == 0 {
        bail!("--samples and --epochs: expected > 0");
    }
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("{}: cannot create", args.out.display()))?;
    let camera = DepthCamera::creature_eye();
    let mut rng = ChaCha8Rng::seed_from_u64(args.seed);
    let mut student =
        VisuomotorNet::from_teacher(teacher, OBSTACLE_BRANCH, &ConvSpec::depth_64(), &mut rng)?;
    let dims = student.data_dims();

    eprintln!(
        "collecting {} samples with the motor policy …",
        args.samples
    );
    let mut data = collect(
        &env,
        teacher,
        &camera,
        dims.0,
        args.samples,
        args.noise,
        args.seed,
    )?;
    let n = data.len(dims);
    let held = data.split_off(n - n / 10, dims);
    write_depth_strip(&args.out.join("depth_samples.png"), &camera, &data, dims)?;

    let mut ws = Default::default();
    let held_out_mse_initial = student.mse(&held, &mut ws)?;
    let held_out_mse_no_obstacles = without_obstacles_mse(teacher, &held, dims, region.slots)?;
    let mut opt = student.distill_optimisers(args.lr)?;
    let (mut train_loss, mut held_out_mse) = (Vec::new(), Vec::new());
    let pb = bar(args.epochs as u64, "image path");
    for _ in 0..args.epochs {
        train_loss.push(student.distill_epoch(&data, 32, &mut opt, &mut ws, &mut rng)?);
        held_out_mse.push(student.mse(&held, &mut ws)?);
        pb.set_message(format!(
            "held-out MSE {:.5}",
            held_out_mse.last().unwrap_or(&0.0)
        ));
        pb.inc(1);
    }
    pb.finish_and_clear();
    skeleton::atomic::write_atomic(&args.out.join("visuomotor.bin"), &student.to_bytes())
        .with_context(|| format!("{}: cannot write", args.out.display()))?;

    // Fig. 5.14: both policies on the same targets and fields, more and more obstacles.
    let mut goal_rng = ChaCha8Rng::seed_from_u64(args.seed ^ 0x5eed);
    let goals: Vec<Vector3<f64>> = (0..args.targets)
        .map(|_| env.sample_goal(&mut goal_rng))
        .collect();
    let pb = bar(args.densities.len() as u64, "obstacle densities");
    let mut densities = Vec::new();
    for &count in &args.densities {
        let mut e = env.clone();
        if let Some((r, _)) = e.obstacles.as_mut() {
            r.count = count;
        }
        let motor = evaluate(&e, Controller::Motor(teacher), &goals, args.radius)?;
        let visuomotor = evaluate(
            &e,
            Controller::Visuomotor(&student, &camera),
            &goals,
            args.radius,
        )?;
        densities.push(DensityRow {
            obstacles: count,
            motor,
            visuomotor,
        });
        pb.inc(1);
    }
    pb.finish_and_clear();
    let curve = |f: &dyn Fn(&DensityRow) -> f64| -> Vec<(f64, f64)> {
        densities
            .iter()
            .map(|d| (d.obstacles as f64, f(d)))
            .collect()
    };
    let series = |a: Vec<(f64, f64)>, b: Vec<(f64, f64)>| {
        vec![
            Series {
                points: a,
                color: PALETTE[0],
                label: "coordinates".into(),
            },
            Series {
                points: b,
                color: PALETTE[2],
                label: "depth images".into(),
            },
        ]
    };
    rl::plot::write_png(
        &args.out.join("fig5_14_success.png"),
        &series(
            curve(&|d| d.motor.summary.success_rate),
            curve(&|d| d.visuomotor.summary.success_rate),
        ),
    )
    .map_err(anyhow::Error::msg)?;
    rl::plot::write_png(
        &args.out.join("fig5_14_collisions.png"),
        &series(
            curve(&|d| d.motor.collision_rate),
            curve(&|d| d.visuomotor.collision_rate),
        ),
    )
    .map_err(anyhow::Error::msg)?;
    let report = VisuomotorReport {
        samples: data.len(dims),
        held_out: held.len(dims),
        conv_params: student.conv.n_params(),
        train_loss,
        held_out_mse,
        held_out_mse_initial,
        held_out_mse_no_obstacles,
        motor_slots: region.slots,
        densities,
        seconds: t0.elapsed().as_secs_f64(),
    };
    write_json(&args.out.join("visuomotor.json"), &report)?;
    if args.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        println!(
            "image path: held-out MSE {:.5} → {:.5} (motor policy told nothing is near: {:.5}; {} samples)",
            report.held_out_mse_initial,
            report.held_out_mse.last().copied().unwrap_or(f64::NAN),
            report.held_out_mse_no_obstacles,
            report.samples
        );
        for d in &report.densities {
            println!(
                "{:3} obstacles: motor success {:.0}% collisions {:.0}% | visuomotor success {:.0}% collisions {:.0}%",
                d.obstacles,
                100.0 * d.motor.summary.success_rate,
                100.0 * d.motor.collision_rate,
                100.0 * d.visuomotor.summary.success_rate,
                100.0 * d.visuomotor.collision_rate
            );
        }
    }
    Ok(())
}

/// MSE against the targets of `teacher` on `data` with every obstacle slot encoded as missing.
fn without_obstacles_mse(
    teacher: &rl::mlp::Mlp,
    data: &rl::visuomotor::DistillData,
    dims: (usize, usize, usize),
    slots: usize,
) -> anyhow::Result<f64> {
    let mut missing = Vec::new();
    rl::obstacles::encode(
        &[],
        slots,
        (&nalgebra::UnitQuaternion::identity(), &Vector3::zeros()),
        1.0,
        &mut missing,
    );
    let mut ws = rl::mlp::Workspace::default();
    let (mut total, mut count) = (0.0, 0usize);
    for (o, t) in data
        .other
        .chunks_exact(dims.0.max(1))
        .zip(data.targets.chunks_exact(dims.2.max(1)))
    {
        let x: Vec<f32> = o.iter().chain(&missing).copied().collect();
        let y = teacher.forward(&x, 1, &mut ws)?;
        total += rl::mlp::squared_error(y, t);
        count += y.len();
    }
    Ok(total / count.max(1) as f64)
}

/// The first eight collected depth images side by side (near white, far black).
fn write_depth_strip(
    path: &std::path::Path,
    camera: &DepthCamera,
    data: &rl::visuomotor::DistillData,
    dims: (usize, usize, usize),
) -> anyhow::Result<()> {
    let k = data.len(dims).min(8);
    let (w, h) = (camera.width as u32, camera.height as u32);
    let mut strip = image::GrayImage::new((w + 2) * k.max(1) as u32, h);
    for i in 0..k {
        let Some(px) = data.images.get(i * dims.1..(i + 1) * dims.1) else {
            break;
        };
        let pic = camera.picture(px);
        image::imageops::overlay(&mut strip, &pic, i64::from((w + 2) * i as u32), 0);
    }
    skeleton::atomic::write_png_atomic(path, &strip)
        .map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))
}
