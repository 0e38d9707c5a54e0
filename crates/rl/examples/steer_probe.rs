//! How steerable a creature is on its keyframes, without learning (the reachability figures in
//! BENCHMARKS.md):
//!
//! - `authority`: each action DoF held at ±OFFSET for the whole episode — where the root ends,
//!   its heading and roll, whether it fell;
//! - `steer YAW_DOF,K_YAW,PITCH_DOF,K_PITCH`: a proportional law on the target's bearing and
//!   elevation in the root frame, over 100 targets of the training region;
//! - `cma HOLD GENERATIONS POPSIZE SIGMA`: CMA-ES per target over offsets held HOLD steps, best
//!   of the run, over the first `TARGETS` (default 40) targets of `flight eval --seed 7` — what
//!   an optimizer that knows the target can reach.
//!
//! - `distil TARGETS GENERATIONS EPOCHS`: CMA-ES (one offset held all flight, × 8, σ 0.5) per
//!   training target; the best flights that reach their targets become (observation, action)
//!   samples; a policy network of the learner's shape is fitted to them (Adam, MSE) and flown
//!   greedily to 100 other targets — whether optimized flights generalise into a policy.
//!
//! `cargo run --release -p rl --example steer_probe -- CREATURE.json KEYFRAMES STEPS MODE [ARGS]`
//! (e.g. `assets/creatures/dragon.json energetic 25 steer 1,10,8,-3`). `REGION=dmin,dmax,az,hmin,hmax`
//! replaces the target region.

use flight_sim::aba::quat_at;
use nalgebra::Vector3;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use rl::env::{Env, TargetRegion, root_position};

type Res<T> = Result<T, Box<dyn std::error::Error + Send + Sync>>;

/// Outcome of one episode.
struct Outcome {
    displacement: Vector3<f64>,
    heading_deg: f64,
    roll_deg: f64,
    fell: bool,
    reached: bool,
    ret: f64,
    min_distance: f64,
    /// The goal relative to the start.
    goal: Vector3<f64>,
}

/// Flies `env` to `goal` with `policy(env, t)` as the normalized action of step t.
fn fly(
    env: &mut Env,
    goal: Vector3<f64>,
    policy: &dyn Fn(&Env, usize) -> Vec<f32>,
) -> Res<Outcome> {
    env.reset(goal)?;
    let p0 = root_position(&env.sim);
    let (mut fell, mut reached, mut ret) = (false, false, 0.0);
    for t in 0..env.horizon {
        let r = env.step(&policy(env, t))?;
        ret += r.reward;
        if r.done {
            (fell, reached) = (r.fell, r.reached);
            break;
        }
    }
    let rot = quat_at(env.sim.state.q.as_slice(), 3);
    let (fwd, up) = (rot * Vector3::x(), rot * Vector3::y());
    Ok(Outcome {
        displacement: root_position(&env.sim) - p0,
        heading_deg: (-fwd.z).atan2(fwd.x).to_degrees(),
        roll_deg: up.z.atan2(up.y).to_degrees(),
        fell,
        reached,
        ret,
        min_distance: env.min_distance,
        goal: goal - p0,
    })
}

fn numbers(s: &str) -> Res<Vec<f64>> {
    Ok(s.split(',').map(|x| x.parse()).collect::<Result<_, _>>()?)
}

fn main() -> Res<()> {
    let args: Vec<String> = std::env::args().collect();
    let arg = |i: usize, d: &str| args.get(i).cloned().unwrap_or_else(|| d.to_string());
    let creature = std::path::PathBuf::from(arg(1, "assets/creatures/dragon.json"));
    let steps: usize = arg(3, "25").parse()?;
    let model = flight_sim::Model::load(&creature)?;
    let stem = creature.file_stem().and_then(|s| s.to_str()).unwrap_or("");
    let kf_path = creature.with_file_name(format!("{stem}.{}.keyframes.json", arg(2, "energetic")));
    let kf = flight_sim::Keyframes::load(&kf_path, &model)?;
    let mut env = Env::flight(model, &kf, steps);
    if let Ok(r) = std::env::var("REGION") {
        env.region = r
            .parse::<TargetRegion>()
            .map_err(|e| format!("REGION: {e}"))?;
    }
    let na = env.dims().action;
    let far = Vector3::new(1e3, 0.0, 0.0);
    match arg(4, "authority").as_str() {
        "authority" => {
            let offset: f32 = arg(5, "1.0").parse()?;
            let show = |name: String, o: &Outcome| {
                let d = o.displacement;
                println!(
                    "{name:10} Δ=({:7.2},{:6.2},{:6.2}) heading {:7.1}° roll {:7.1}° fell {}",
                    d.x, d.y, d.z, o.heading_deg, o.roll_deg, o.fell
                );
            };
            show(
                "keyframes".into(),
                &fly(&mut env, far, &|_, _| vec![0.0; na])?,
            );
            for i in 0..na {
                for s in [offset, -offset] {
                    let mut a = vec![0.0; na];
                    a[i] = s;
                    show(
                        format!("dof {i:2} {s:+.1}"),
                        &fly(&mut env, far, &|_, _| a.clone())?,
                    );
                }
            }
        }
        "steer" => {
            let g = numbers(&arg(5, "1,10,8,-3"))?;
            let [yd, ky, pd, kp] = g[..] else {
                return Err("steer: expected YAW_DOF,K_YAW,PITCH_DOF,K_PITCH".into());
            };
            let (yd, pd) = (yd as usize, pd as usize);
            if yd >= na || pd >= na {
                return Err(format!("steer: DoFs must be < {na}").into());
            }
            let mut rng = ChaCha8Rng::seed_from_u64(7);
            let goals: Vec<_> = (0..100).map(|_| env.sample_goal(&mut rng)).collect();
            let law = |e: &Env, _t: usize| {
                let q = e.sim.state.q.as_slice();
                let p = quat_at(q, 3).inverse() * (e.goal - root_position(&e.sim));
                let bearing = p.z.atan2(p.x);
                let elevation = p.y.atan2(p.x.hypot(p.z));
                let mut a = vec![0.0; na];
                a[yd] = (ky * bearing).clamp(-2.0, 2.0) as f32;
                a[pd] = (kp * elevation).clamp(-2.0, 2.0) as f32;
                a
            };
            let outs: Vec<Outcome> = goals
                .iter()
                .map(|g| fly(&mut env, *g, &law))
                .collect::<Res<_>>()?;
            report(&format!("steer {}", arg(5, "1,10,8,-3")), &outs);
        }
        "cma" => {
            let hold: usize = arg(5, "25").parse::<usize>()?.max(1);
            let gens: usize = arg(6, "10").parse()?;
            let pop: usize = arg(7, "8").parse()?;
            let sigma: f64 = arg(8, "0.5").parse()?;
            let mut rng = ChaCha8Rng::seed_from_u64(7);
            let n: usize = std::env::var("TARGETS").map_or(Ok(40), |t| t.parse())?;
            let goals: Vec<_> = (0..n).map(|_| env.sample_goal(&mut rng)).collect();
            let outs: Vec<Outcome> = goals
                .par_iter()
                .enumerate()
                .map(|(gi, goal)| -> Res<Outcome> {
                    let mut e = env.clone();
                    let opts = cma::CmaOptions {
                        popsize: Some(pop),
                        seed: gi as u64 + 1,
                        parallel: false,
                        ..Default::default()
                    };
                    let mut es =
                        cma::Cma::new(&vec![0.0; steps.div_ceil(hold) * na], sigma, &opts)?;
                    let mut best: Option<Outcome> = None;
                    for _ in 0..gens {
                        let xs: Vec<Vec<f64>> = es.ask().iter().map(|x| x.to_vec()).collect();
                        let mut fit = Vec::with_capacity(xs.len());
                        for x in &xs {
                            let o = fly(&mut e, *goal, &|_, t| {
                                x[(t / hold) * na..(t / hold + 1) * na]
                                    .iter()
                                    .map(|v| *v as f32)
                                    .collect()
                            })?;
                            fit.push(-o.ret);
                            if best.as_ref().is_none_or(|b| o.ret > b.ret) {
                                best = Some(o);
                            }
                        }
                        es.tell(&fit)?;
                    }
                    best.ok_or_else(|| "no generation ran".into())
                })
                .collect::<Res<_>>()?;
            report(
                &format!("CMA-ES hold {hold}, {gens} × {pop}, σ {sigma} (best of run)"),
                &outs,
            );
        }
        "distil" => {
            let n_targets: usize = arg(5, "100").parse()?;
            let gens: usize = arg(6, "10").parse()?;
            let epochs: usize = arg(7, "200").parse()?;
            distil(&env, n_targets, gens, epochs)?;
        }
        m => return Err(format!("unknown mode `{m}` (authority | steer | cma | distil)").into()),
    }
    Ok(())
}

/// The `distil` mode (see the module documentation).
fn distil(env: &Env, n_targets: usize, gens: usize, epochs: usize) -> Res<()> {
    use rl::episode::{self, Perturbation};
    let na = env.dims().action;
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let goals: Vec<_> = (0..n_targets).map(|_| env.sample_goal(&mut rng)).collect();
    let t0 = std::time::Instant::now();
    let flights: Vec<rl::episode::Episode> = goals
        .par_iter()
        .enumerate()
        .map(|(gi, goal)| -> Res<rl::episode::Episode> {
            let mut e = env.clone();
            let opts = cma::CmaOptions {
                popsize: Some(8),
                seed: gi as u64 + 1,
                parallel: false,
                ..Default::default()
            };
            let mut es = cma::Cma::new(&vec![0.0; na], 0.5, &opts)?;
            let mut best: Option<rl::episode::Episode> = None;
            for _ in 0..gens {
                let xs: Vec<Vec<f32>> = es
                    .ask()
                    .iter()
                    .map(|x| x.iter().map(|v| *v as f32).collect())
                    .collect();
                let mut fit = Vec::with_capacity(xs.len());
                for x in &xs {
                    let held = |_: usize, _: &Env, _: &[f32]| Res::Ok(x.clone());
                    let ep = episode::run(&mut e, *goal, held, Perturbation::none())?;
                    fit.push(-ep.ret);
                    if best.as_ref().is_none_or(|b| ep.ret > b.ret) {
                        best = Some(ep);
                    }
                }
                es.tell(&fit)?;
            }
            best.ok_or_else(|| "no generation ran".into())
        })
        .collect::<Res<_>>()?;
    let reached = flights
        .iter()
        .filter(|f| !f.fell && f.min_distance <= env.reach_radius)
        .count();
    println!(
        "optimized {} targets in {:.0} s: {reached} reached",
        goals.len(),
        t0.elapsed().as_secs_f64(),
    );
    let eval_goals: Vec<_> = {
        let mut r = ChaCha8Rng::seed_from_u64(7);
        (0..100).map(|_| env.sample_goal(&mut r)).collect()
    };
    for (what, keep) in [
        ("reached flights", true),
        ("every flight that does not fall", false),
    ] {
        let kept: Vec<_> = flights
            .iter()
            .filter(|f| !f.fell && (!keep || f.min_distance <= env.reach_radius))
            .collect();
        println!("fit on {what} ({})", kept.len());
        fit_and_fly(env, &kept, epochs, &eval_goals)?;
    }
    Ok(())
}

/// Fits a policy of the learner's shape to the flights' (observation, action) pairs and flies
/// it greedily to `eval_goals` every quarter of the epochs.
fn fit_and_fly(
    env: &Env,
    flights: &[&rl::episode::Episode],
    epochs: usize,
    eval_goals: &[Vector3<f64>],
) -> Res<()> {
    use rl::mlp::{Adam, Mlp, Workspace};
    let na = env.dims().action;
    let ns = env.dims().dynamic + env.dims().task;
    let x: Vec<f32> = flights
        .iter()
        .flat_map(|f| f.transitions.iter().flat_map(|t| t.s.iter().copied()))
        .collect();
    let y: Vec<f32> = flights
        .iter()
        .flat_map(|f| f.transitions.iter().flat_map(|t| t.a.iter().copied()))
        .collect();
    let n = x.len() / ns.max(1);
    let (spec, _) = rl::dql::network_specs(env, 64);
    let mut net = Mlp::new(&spec, &mut ChaCha8Rng::seed_from_u64(3))?;
    let mut adam = Adam::new(net.n_params(), 1e-3);
    let (mut ws, mut d, mut g) = (Workspace::default(), Vec::new(), Vec::new());
    let mut order: Vec<usize> = (0..n).collect();
    let mut brng = ChaCha8Rng::seed_from_u64(5);
    for epoch in 0..epochs {
        use rand::seq::SliceRandom;
        order.shuffle(&mut brng);
        let mut loss = 0.0;
        for chunk in order.chunks(32) {
            let xb: Vec<f32> = chunk
                .iter()
                .flat_map(|&i| x[i * ns..(i + 1) * ns].iter().copied())
                .collect();
            let yb: Vec<f32> = chunk
                .iter()
                .flat_map(|&i| y[i * na..(i + 1) * na].iter().copied())
                .collect();
            net.forward(&xb, chunk.len(), &mut ws)?;
            loss += Mlp::mse_grad(&ws, &yb, &mut d)? * chunk.len() as f64;
            net.backward(&mut ws, &d, &mut g, None)?;
            adam.step(&mut net.params, &g)?;
        }
        if (epoch + 1) % (epochs / 4).max(1) == 0 {
            let s = rl::dql::evaluate_policy(&net, env, eval_goals, 2.0);
            println!(
                "epoch {:4}: fit MSE {:.4}, held-out targets reached {:.0} %, falls {}, mean closest {:.2} m",
                epoch + 1,
                loss / n.max(1) as f64,
                100.0 * s.success_rate,
                s.falls,
                s.mean_min_distance
            );
        }
    }
    Ok(())
}

fn report(what: &str, outs: &[Outcome]) {
    let n = outs.len().max(1) as f64;
    let ok = outs.iter().filter(|o| o.reached).count();
    let falls = outs.iter().filter(|o| o.fell).count();
    let md = outs.iter().map(|o| o.min_distance).sum::<f64>() / n;
    println!(
        "{what}: reached {ok}/{} ({:.0} %), falls {falls}, mean closest approach {md:.2} m",
        outs.len(),
        100.0 * ok as f64 / n
    );
    let missed: Vec<String> = (outs.iter().enumerate())
        .filter(|(_, o)| !o.reached)
        .map(|(i, _)| i.to_string())
        .collect();
    println!("  missed targets: {}", missed.join(" "));
    // Reached / all by the goal's bearing (|azimuth|) and height.
    let band = |lo: f64, hi: f64, h: fn(f64) -> bool| {
        let inside: Vec<&Outcome> = outs
            .iter()
            .filter(|o| {
                let az = o.goal.z.atan2(o.goal.x).abs();
                az >= lo && az < hi && h(o.goal.y)
            })
            .collect();
        let ok = inside.iter().filter(|o| o.reached).count();
        format!("{ok}/{}", inside.len())
    };
    for (lo, hi) in [(0.0, 0.2), (0.2, 0.4), (0.4, 10.0)] {
        println!(
            "  |azimuth| {lo:.1}–{hi:.1} rad: below {} above {}",
            band(lo, hi, |y| y < 0.0),
            band(lo, hi, |y| y >= 0.0)
        );
    }
}
