//! End-to-end runs of `choreo flight optimize | train | eval | compare` and `choreo bench mlp`.

mod common;
use common::{choreo, fails_with, refused};

use serde_json::Value;
use std::path::PathBuf;

fn creatures() -> PathBuf {
    skeleton::data::workspace_root().join("assets/creatures")
}

fn ok(args: &[&str]) -> Value {
    let run = choreo(args);
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    serde_json::from_slice(&run.stdout).unwrap()
}

/// `choreo flight train` of the spore on its flap keyframes without the initial trajectory
/// optimization, into `run`, with `extra` arguments.
fn train_spore(run: &std::path::Path, extra: &[&str]) -> std::process::Output {
    train_creature("spore", "flap", run, extra)
}

/// [`train_spore`] for a shipped `creature` flying its `keyframes` set.
fn train_creature(
    creature: &str,
    keyframes: &str,
    run: &std::path::Path,
    extra: &[&str],
) -> std::process::Output {
    let creature = creatures().join(format!("{creature}.json"));
    let mut args = vec![
        "flight",
        "train",
        "--creature",
        creature.to_str().unwrap(),
        "--keyframes",
        keyframes,
        "--init-generations",
        "0",
        "--out",
        run.to_str().unwrap(),
        "--json",
    ];
    args.extend_from_slice(extra);
    choreo(&args)
}

/// Two targets of one CMA-ES generation each optimized before learning, and no episode.
const TWO_INIT_TARGETS: [&str; 6] = [
    "--init-targets",
    "2",
    "--init-target-generations",
    "1",
    "--episodes",
    "0",
];

/// A run's `initial_targets.json`.
fn initial_targets(run: &std::path::Path) -> Value {
    let text = std::fs::read_to_string(run.join("initial_targets.json")).unwrap();
    serde_json::from_str(&text).unwrap()
}

/// `choreo flight eval RUN --targets N --json` with `extra` arguments, which must succeed.
fn eval_ok(run: impl AsRef<std::path::Path>, targets: usize, extra: &[&str]) -> Value {
    let run = run.as_ref().to_str().unwrap();
    let n = targets.to_string();
    ok(&[&["flight", "eval", run, "--targets", &n, "--json"], extra].concat())
}

/// `choreo flight train --out RUN --resume --json` with `extra` arguments, which must succeed.
fn resume_ok(run: impl AsRef<std::path::Path>, extra: &[&str]) -> Value {
    let run = run.as_ref().to_str().unwrap();
    ok(&[
        &["flight", "train", "--out", run, "--resume", "--json"],
        extra,
    ]
    .concat())
}

/// `choreo flight eval RUN --targets 2` with `extra` arguments, which must fail naming `expect`.
fn eval_fails(run: impl AsRef<std::path::Path>, extra: &[&str], expect: &str) -> String {
    let run = run.as_ref().to_str().unwrap();
    fails_with(
        &[&["flight", "eval", run, "--targets", "2"], extra].concat(),
        expect,
    )
}

/// [`train_spore`] that must succeed; its JSON report.
/// [`train_spore`] with `args` joined, which must be refused naming every `expect` and
/// leave no run directory.
fn train_spore_refused(run: &std::path::Path, args: &[&[&str]], expect: &[&str]) {
    refused(&train_spore(run, &args.concat()), expect);
    assert!(!run.exists(), "a refused run leaves no directory");
}

fn train_spore_ok(run: &std::path::Path, extra: &[&str]) -> Value {
    let out = train_spore(run, extra);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

#[test]
fn optimize_writes_both_trajectories_and_the_robustness_curve() {
    let out = tempfile::tempdir().unwrap();
    let creature = creatures().join("spore.json");
    let o = out.path().to_str().unwrap();
    let r = ok(&[
        "flight",
        "optimize",
        "--creature",
        creature.to_str().unwrap(),
        "--keyframes",
        "flap",
        "--robust",
        "2",
        "--generations",
        "2",
        "--popsize",
        "4",
        "--horizon",
        "3",
        "--robustness-curve",
        "--trials",
        "2",
        "--out",
        o,
        "--json",
    ]);
    assert_eq!(r["creature"], "spore");
    // 2 generations × 4 samples × (2 neighbours + 1 unperturbed), the keyframes likewise, the
    // 4 finalists and the final mean re-estimated over 4 × 2 neighbours and unperturbed, the
    // final nominal rollout.
    assert_eq!(r["simulations"], 27 + 5 * 9 + 1);
    // The goal is 20 m straight ahead of the start; 3 control steps (0.6 s) of a hovering
    // spore do not get there.
    assert_eq!(r["goal"][0], 20.0);
    assert!(r["min_distance"].as_f64().unwrap() > 15.0);
    assert_eq!(r["reached"], false);
    let rows = r["robustness"].as_array().unwrap();
    assert_eq!(rows[0]["sigma"], 0.0);
    for row in rows {
        for variant in ["plain", "robust"] {
            let survived = row[format!("survival_{variant}")].as_f64().unwrap();
            let upright = row[format!("upright_{variant}")].as_f64().unwrap();
            // A rollout that survives did not fall.
            assert!((0.0..=upright).contains(&survived) && upright <= 1.0);
        }
    }
    for f in [
        "robust.json",
        "plain.json",
        "robust.tuples.bin",
        "robustness.png",
        "robustness_upright.png",
        "robustness.csv",
        "trajectory.png",
        "trajectory_top.png",
        "spore.glb",
    ] {
        assert!(out.path().join(f).is_file(), "{f}");
    }
    let traj: Value =
        serde_json::from_slice(&std::fs::read(out.path().join("robust.json")).unwrap()).unwrap();
    assert_eq!(traj["actions"].as_array().unwrap().len(), 3 * 18);
}

#[test]
fn train_resume_eval_compare_on_the_swimmer() {
    let out = tempfile::tempdir().unwrap();
    let run = out.path().join("run");
    let rs = run.to_str().unwrap();
    let base = [
        "flight",
        "train",
        "--task",
        "swimmer",
        "--method",
        "evo-cacla",
        "--horizon",
        "6",
        "--episodes",
        "4",
        "--eval-every",
        "2",
        "--seed",
        "3",
        "--out",
        rs,
        "--json",
    ];
    // The target-reaching options are refused on a planar task, before any file is written.
    for flag in [
        &["--init-targets", "2"][..],
        &["--init-target-holds", "3"][..],
        &["--imitate-success"][..],
        &["--hindsight", "2"][..],
        &["--mirror"][..],
        &["--corrections", "1"][..],
        &["--upside-down"][..],
        &["--target-region", "4,8,1,-2,4"][..],
        &["--retry-missed", "0.5"][..],
        &["--reach-bonus", "20"][..],
        &["--target-encoding", "log"][..],
    ] {
        let mut bad = base.to_vec();
        bad.extend_from_slice(flag);
        let run = choreo(&bad);
        refused(&run, &[flag[0], "planar"]);
    }
    let r = ok(&base);
    assert_eq!(r["episodes"], 4);
    assert_eq!(r["finished_by"], "budget");
    assert_eq!(
        r["selection"]["every"], 0,
        "planar runs do not validate by default"
    );
    // A second start without --resume refuses to overwrite the run.
    assert!(!choreo(&base).status.success());
    let mut resume = base.to_vec();
    resume.push("--resume");
    let r2 = ok(&resume);
    assert_eq!(r2["episodes"], 4);
    // A larger episode budget given with --resume extends the run.
    let extend: Vec<&str> = resume
        .iter()
        .map(|a| if *a == "4" { "6" } else { a })
        .collect();
    let r3 = ok(&extend);
    assert_eq!(r3["episodes"], 6);
    let cfg: Value =
        serde_json::from_str(&std::fs::read_to_string(run.join("config.json")).unwrap()).unwrap();
    assert_eq!(cfg["episodes"], 6);
    for f in [
        "checkpoint.bin",
        "curve.csv",
        "curve.png",
        "policy.bin",
        "config.json",
        "iterations.csv",
    ] {
        assert!(run.join(f).is_file(), "{f}");
    }
    // One row per iteration (6 after the extension); the summary's per-strategy trajectory
    // counts are the contributions.
    let rows = std::fs::read_to_string(run.join("iterations.csv")).unwrap();
    assert_eq!(rows.lines().count(), 1 + 6);
    let by: &Vec<Value> = r3["returns_by_strategy"].as_array().unwrap();
    let kept: u64 = by.iter().map(|s| s["kept"].as_u64().unwrap()).sum();
    let contributed: u64 = r3["contributions"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_u64().unwrap())
        .sum();
    assert_eq!(kept, contributed);
    let e = eval_ok(rs, 3, &[]);
    assert_eq!(e["targets"], 3);
    assert!(e["mean_return"].as_f64().unwrap().is_finite());
    assert!(
        e.get("missed_targets").is_none(),
        "a planar task has no targets: {e}"
    );
    let png = out.path().join("cmp.png");
    let compare = || {
        ok(&[
            "flight",
            "compare",
            rs,
            "--out",
            png.to_str().unwrap(),
            "--json",
        ])
    };
    let c = compare();
    assert_eq!(c["methods"][0]["method"], "evo-cacla");
    let curve: Vec<f64> = c["methods"][0]["mean_return"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    // 30 grid points by default; the final return is the mean of the last five (the window).
    assert_eq!(curve.len(), 30);
    assert_eq!(c["window"], 5);
    let final_return = c["methods"][0]["final_return"].as_f64().unwrap();
    assert!((final_return - curve[25..].iter().sum::<f64>() / 5.0).abs() < 1e-9);
    assert!(png.is_file());
    // A run from another build's checkpoint format is compared from its curve.csv and
    // config.json, to the same figures; a damaged curve is named by file and line.
    let ck = run.join("checkpoint.bin");
    let mut bytes = std::fs::read(&ck).unwrap();
    bytes[..8].copy_from_slice(b"CHRLCK01");
    std::fs::write(&ck, &bytes).unwrap();
    let old = compare();
    assert_eq!(old["methods"], c["methods"]);
    let csv = run.join("curve.csv");
    let mut text = std::fs::read_to_string(&csv).unwrap();
    let line = format!("line {}", text.lines().count() + 1);
    text.push_str("70,seven,1.0,0\n");
    std::fs::write(&csv, text).unwrap();
    let bad = choreo(&["flight", "compare", rs, "--out", png.to_str().unwrap()]);
    refused(&bad, &["curve.csv", line.as_str()]);
}

/// `choreo flight train` of DDPG on the swimmer into `run`: short episodes, a checkpoint (and
/// with it the curves) every two episodes.
fn swimmer_ddpg_args<'a>(run: &'a str, episodes: &'a str) -> Vec<&'a str> {
    vec![
        "flight",
        "train",
        "--task",
        "swimmer",
        "--method",
        "ddpg",
        "--horizon",
        "10",
        "--episodes",
        episodes,
        "--eval-every",
        "4",
        "--checkpoint-every",
        "2",
        "--seed",
        "5",
        "--out",
        run,
        "--json",
    ]
}

#[test]
fn a_killed_run_writes_its_curves_as_it_goes_and_resumes_to_the_uninterrupted_result() {
    let out = tempfile::tempdir().unwrap();
    let whole = out.path().join("whole");
    ok(&swimmer_ddpg_args(whole.to_str().unwrap(), "60"));
    // The same run with a budget it will not live to finish, killed (SIGKILL, no clean-up)
    // once its iteration log shows six episodes.
    let killed = out.path().join("killed");
    let ks = killed.to_str().unwrap();
    let long = swimmer_ddpg_args(ks, "1000000");
    /// Kills the run however the test ends, so that a failed assertion leaves nothing behind.
    struct Run(std::process::Child);
    impl Drop for Run {
        fn drop(&mut self) {
            let _ = self.0.kill();
            let _ = self.0.wait();
        }
    }
    let mut run = Run(std::process::Command::new(env!("CARGO_BIN_EXE_choreo"))
        .args(&long)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap());
    let log = killed.join("iterations.csv");
    let rows = || {
        std::fs::read_to_string(&log)
            .map(|t| t.lines().count().saturating_sub(1))
            .unwrap_or(0)
    };
    let t0 = std::time::Instant::now();
    while rows() < 6 {
        assert!(
            run.0.try_wait().unwrap().is_none(),
            "the run ended before it was killed"
        );
        assert!(t0.elapsed().as_secs() < 600, "no iteration log after 600 s");
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
    run.0.kill().unwrap();
    run.0.wait().unwrap();
    // What it had written mid-run: every episode up to a checkpoint, the curve and its plot.
    let logged = rows();
    assert!(
        (6..60).contains(&logged) && logged % 2 == 0,
        "{logged} rows"
    );
    for f in ["checkpoint.bin", "curve.csv", "curve.png", "policy.bin"] {
        assert!(killed.join(f).is_file(), "{f}");
    }
    // Resumed with the uninterrupted run's budget, it ends where that run ended, byte for byte.
    let mut resume = swimmer_ddpg_args(ks, "60");
    resume.push("--resume");
    let r = ok(&resume);
    assert_eq!(r["episodes"], 60);
    for f in [
        "checkpoint.bin",
        "curve.csv",
        "iterations.csv",
        "policy.bin",
    ] {
        let a = std::fs::read(whole.join(f)).unwrap();
        let b = std::fs::read(killed.join(f)).unwrap();
        assert!(a == b, "{f} differs after the resume");
    }
}

#[test]
fn bench_mlp_reports_the_ten_thousand_parameter_net() {
    let r = ok(&[
        "bench",
        "mlp",
        "--batch",
        "4",
        "--iters",
        "5",
        "--repeats",
        "1",
        "--json",
    ]);
    assert_eq!(r["params"], 10274);
    assert_eq!(r["batch"], 4);
    assert!(r["us_per_step"].as_f64().unwrap() > 0.0);
}

#[test]
fn bench_mlp_runs_the_scalar_reference_and_rejects_unknown_isas() {
    let r = ok(&[
        "bench",
        "mlp",
        "--batch",
        "3",
        "--iters",
        "3",
        "--repeats",
        "1",
        "--isa",
        "scalar",
        "--json",
    ]);
    assert_eq!(r["isa"], "scalar");
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_choreo"))
        .args(["bench", "mlp", "--isa", "sse9", "--iters", "1"])
        .output()
        .unwrap();
    refused(&out, &["--isa sse9"]);
}

/// `--init-targets`: trajectory optimization over random targets before learning; its
/// simulations are counted in the run's steps.
#[test]
fn initial_targets_are_optimized_and_counted() {
    let out = tempfile::tempdir().unwrap();
    let run = out.path().join("run");
    let r = train_spore_ok(
        &run,
        &[
            "--init-targets",
            "2",
            "--init-target-generations",
            "1",
            "--init-target-holds",
            "2",
            "--episodes",
            "0",
            "--horizon",
            "3",
        ],
    );
    let init = initial_targets(&run);
    assert_eq!(init["targets"], 2);
    assert_eq!(init["holds"], 2);
    // Per target: one generation of 8, the keyframes, the final nominal rollout.
    assert_eq!(init["simulations"], 2 * (8 + 1 + 1));
    assert_eq!(r["steps"], 2 * (8 + 1 + 1) * 3);
    assert_eq!(r["episodes"], 0);
    let tuples = init["tuples"].as_u64().unwrap();
    assert!((2..=6).contains(&tuples), "{tuples}");
    assert_eq!(init["hindsight_tuples"], 0, "no --hindsight");
}

/// `--mirror`: the light dragon's optimized flights and their hindsight successes are fitted
/// with their mirror images, one image per tuple.
#[test]
fn initial_targets_give_mirror_images() {
    let out = tempfile::tempdir().unwrap();
    let run = out.path().join("run");
    let mut args = TWO_INIT_TARGETS.to_vec();
    args.extend([
        "--horizon",
        "6",
        "--target-region",
        "5,15,0.6,-4,4",
        "--imitate-success",
        "--hindsight",
        "2",
        "--mirror",
    ]);
    let r = train_creature("dragon_light", "energetic", &run, &args);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let init = initial_targets(&run);
    let count = |k: &str| init[k].as_u64().unwrap();
    let reached = count("reached");
    let hindsight = count("hindsight_tuples");
    assert!(hindsight > 0, "{init}");
    // Own tuples of reached flights (at most 6 each) and hindsight tuples, each mirrored once.
    let mirrored = count("mirrored_tuples");
    assert!(
        (hindsight..=hindsight + 6 * reached).contains(&mirrored),
        "{init}"
    );
    assert!(count("fitted_tuples") >= hindsight + mirrored, "{init}");
}

/// `--corrections`: each round flies the fitted π to fresh targets, optimizes the rest of
/// every miss from its restart points and refits π; the rounds are reported and their
/// simulations, π's flights included, counted in the run's steps.
#[test]
fn corrections_restart_the_optimizer_from_the_policy_misses() {
    let out = tempfile::tempdir().unwrap();
    let run = out.path().join("run");
    let mut args = TWO_INIT_TARGETS.to_vec();
    args.extend([
        "--horizon",
        "8",
        "--imitate-success",
        "--corrections",
        "2",
        "--correction-every",
        "2",
        "--correction-points",
        "1",
    ]);
    let r = train_creature("dragon_light", "energetic", &run, &args);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let report: Value = serde_json::from_slice(&r.stdout).unwrap();
    let init = initial_targets(&run);
    let rounds = init["corrections"].as_array().unwrap();
    assert_eq!(rounds.len(), 2);
    let (mut round_simulations, mut policy_steps) = (0, 0);
    for round in rounds {
        let n = |k: &str| round[k].as_u64().unwrap();
        assert_eq!(n("targets"), 2);
        // One restart (step 2) at most per missed flight, one generation of 8 and the final
        // nominal rollout per restart (the first generation also tries the miss itself).
        let misses = 2 - n("policy_reached");
        assert!(n("corrections") <= misses, "{round}");
        assert!(n("corrected") <= n("corrections"), "{round}");
        assert_eq!(n("simulations"), n("corrections") * (8 + 1 + 1), "{round}");
        assert!((1..=2 * 8).contains(&n("policy_steps")), "{round}");
        round_simulations += n("simulations");
        policy_steps += n("policy_steps");
    }
    // 1.6 s of flight cannot cover the 15 m to the nearest targets: π misses, and restarts run.
    assert!(round_simulations > 0, "{init}");
    let simulations = init["simulations"].as_u64().unwrap();
    assert_eq!(simulations, 2 * (8 + 1 + 1) + round_simulations);
    // Every optimizer rollout counts as a whole flight, π's own flights step by step.
    assert_eq!(
        report["steps"].as_u64().unwrap(),
        simulations * 8 + policy_steps
    );
}

/// `flight correct` on a trained run: rounds of corrections join the memory of successes and
/// count in the run's steps; repeated from the same run they repeat; a run that would never
/// learn them is refused.
#[test]
fn flight_correct_adds_the_continuations_to_a_trained_run() {
    let out = tempfile::tempdir().unwrap();
    let run = out.path().join("run");
    let mut args = TWO_INIT_TARGETS.to_vec();
    args.extend([
        "--horizon",
        "8",
        "--target-region",
        "4,12,0.6,-2,2",
        "--imitate-success",
        "--correction-every",
        "2",
    ]);
    let trained = train_creature("dragon_light", "energetic", &run, &args);
    assert!(
        trained.status.success(),
        "{}",
        String::from_utf8_lossy(&trained.stderr)
    );
    let before: Value = serde_json::from_slice(&trained.stdout).unwrap();
    let copy = out.path().join("copy");
    std::fs::create_dir(&copy).unwrap();
    for f in ["config.json", "checkpoint.bin"] {
        std::fs::copy(run.join(f), copy.join(f)).unwrap();
    }
    let correct = |dir: &std::path::Path, targets: &str, epochs: &str, weight: &str| {
        let mut r = ok(&[
            "flight",
            "correct",
            dir.to_str().unwrap(),
            "--rounds",
            "2",
            "--targets",
            targets,
            "--epochs",
            epochs,
            "--weight",
            weight,
            "--json",
        ]);
        r.as_object_mut().unwrap().remove("seconds");
        r
    };
    let r = correct(&run, "4", "0", "3");
    assert_eq!(
        r,
        correct(&copy, "4", "0", "3"),
        "same run, same corrections"
    );
    let rounds = r["rounds"].as_array().unwrap();
    assert_eq!(rounds.len(), 2);
    let mut steps = before["steps"].as_u64().unwrap();
    for round in rounds {
        let n = |k: &str| round[k].as_u64().unwrap();
        assert_eq!(n("targets"), 4);
        assert!(n("corrections") <= 4 - n("policy_reached"), "{round}");
        steps += n("simulations") * 8 + n("policy_steps");
    }
    assert!(
        rounds
            .iter()
            .any(|x| x["corrections"].as_u64().unwrap() > 0),
        "{r}"
    );
    assert_eq!(r["steps"].as_u64().unwrap(), steps, "{r}");
    assert_eq!(r["imitation_minibatches"], 0);
    assert!(
        r["success_tuples"].as_u64().unwrap() > 0,
        "some continuation reached: {r}"
    );
    let written = run.join(format!("corrections_0_{steps}.json"));
    assert!(written.is_file(), "{}", written.display());
    // A second call adds its successes to the memory the first one left.
    let again = correct(&run, "4", "40", "1");
    // At most 40 passes over the memory, in minibatches of 32, after each of the two rounds
    // (`Learner::imitate_successes`, tested in `rl`).
    let memory = again["successes_memory"].as_u64().unwrap();
    let minibatches = again["imitation_minibatches"].as_u64().unwrap();
    assert!(minibatches <= 2 * 40 * memory / 32, "{again}");
    assert_eq!(
        again["successes_memory"].as_u64().unwrap(),
        r["successes_memory"].as_u64().unwrap() + again["success_tuples"].as_u64().unwrap(),
        "{again}"
    );
    // The run goes on from the corrected checkpoint.
    let resumed = resume_ok(&run, &["--episodes", "1"]);
    assert_eq!(resumed["episodes"], 1);
    assert!(resumed["steps"].as_u64().unwrap() > again["steps"].as_u64().unwrap());

    fails_with(
        &["flight", "correct", run.to_str().unwrap(), "--weight", "0"],
        "--weight",
    );
    // Without --imitate-success π would never learn them.
    let plain = out.path().join("plain");
    let mut args = TWO_INIT_TARGETS.to_vec();
    args.extend(["--horizon", "4"]);
    let t = train_creature("dragon_light", "energetic", &plain, &args);
    assert!(t.status.success(), "{}", String::from_utf8_lossy(&t.stderr));
    let err = fails_with(
        &["flight", "correct", plain.to_str().unwrap()],
        "--imitate-success",
    );
    assert!(err.contains("plain"), "{err}");
}

/// `flight eval --symmetric`: π made left–right symmetric by reflection; `auto` picks its side
/// on validation targets; creatures without a mirror image are refused.
#[test]
fn symmetric_evaluation_picks_a_side_on_validation_targets() {
    let out = tempfile::tempdir().unwrap();
    let run = out.path().join("run");
    let mut args = TWO_INIT_TARGETS.to_vec();
    args.extend(["--horizon", "6", "--target-region", "4,12,0.6,-2,2"]);
    let t = train_creature("dragon_light", "energetic", &run, &args);
    assert!(t.status.success(), "{}", String::from_utf8_lossy(&t.stderr));
    let rs = run.to_str().unwrap();
    let eval = |extra: &[&str]| eval_ok(rs, 6, extra);
    let auto = eval(&["--symmetric", "auto"]);
    let rates: Vec<f64> = auto["symmetric"]["validation_success"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    assert_eq!(rates.len(), 2);
    let side = if rates[1] > rates[0] { "right" } else { "left" };
    assert_eq!(auto["symmetric"]["side"], side, "{auto}");
    // The chosen side flown explicitly is the same evaluation, without the validation.
    let mut fixed = eval(&["--symmetric", side]);
    assert!(
        fixed["symmetric"].get("validation_success").is_none(),
        "{fixed}"
    );
    fixed["symmetric"] = auto["symmetric"].clone();
    assert_eq!(fixed, auto);
    assert!(eval(&[]).get("symmetric").is_none());

    let spore = out.path().join("spore");
    train_spore_ok(&spore, &["--episodes", "0", "--horizon", "3"]);
    let err = eval_fails(&spore, &["--symmetric", "left"], "--symmetric");
    assert!(err.contains("mirror"), "{err}");
}

/// `flight train --symmetric`: kept in the run, flown by `flight eval`, resumed identically;
/// refused with --mirror and for a creature without a mirror image.
#[test]
fn symmetric_runs_fly_symmetric_and_resume_identically() {
    let out = tempfile::tempdir().unwrap();
    let args = |episodes: &'static str| {
        let mut a = TWO_INIT_TARGETS[..4].to_vec();
        a.extend([
            "--horizon",
            "6",
            "--target-region",
            "4,12,0.6,-2,2",
            "--imitate-success",
            "--symmetric",
            "--critic-warmup",
            "0",
            "--episodes",
            episodes,
            "--seed",
            "3",
        ]);
        a
    };
    let whole = out.path().join("whole");
    let t = train_creature("dragon_light", "energetic", &whole, &args("12"));
    assert!(t.status.success(), "{}", String::from_utf8_lossy(&t.stderr));
    let cut = out.path().join("cut");
    let t = train_creature("dragon_light", "energetic", &cut, &args("4"));
    assert!(t.status.success(), "{}", String::from_utf8_lossy(&t.stderr));
    resume_ok(&cut, &["--episodes", "12"]);
    let bytes = |d: &std::path::Path| std::fs::read(d.join("checkpoint.bin")).unwrap();
    assert!(
        bytes(&whole) == bytes(&cut),
        "a resumed symmetric run ends as the whole one"
    );
    let e = eval_ok(&whole, 4, &[]);
    assert_eq!(e["symmetric"]["side"], "right", "{e}");

    let mut with_mirror = args("0");
    with_mirror.push("--mirror");
    let m = train_creature(
        "dragon_light",
        "energetic",
        &out.path().join("m"),
        &with_mirror,
    );
    refused(&m, &["--symmetric"]);
    let spore = train_spore(
        &out.path().join("spore"),
        &["--episodes", "0", "--horizon", "3", "--symmetric"],
    );
    refused(&spore, &["--symmetric", "mirror"]);
}

/// `--hindsight`: the hovering spore's optimized flights, relabelled with points of their own
/// paths inside a region around the start, are fitted too.
#[test]
fn initial_targets_give_hindsight_successes() {
    let out = tempfile::tempdir().unwrap();
    let run = out.path().join("run");
    let mut args = TWO_INIT_TARGETS.to_vec();
    args.extend([
        "--horizon",
        "4",
        "--target-region",
        "0,3,3.1,-6,6",
        "--imitate-success",
        "--hindsight",
        "2",
    ]);
    train_spore_ok(&run, &args);
    let init = initial_targets(&run);
    let hindsight = init["hindsight_tuples"].as_u64().unwrap();
    let fitted = init["fitted_tuples"].as_u64().unwrap();
    // Two flights of at most 4 steps, two relabelled prefixes each.
    assert!((2..=16).contains(&hindsight), "{hindsight}");
    assert!(
        fitted >= hindsight,
        "{fitted} fitted, {hindsight} in hindsight"
    );
}

/// `--target-region` is checked, kept in the run and used by `flight eval`: with every
/// target on the start, every evaluation flight starts on its target.
#[test]
fn bad_learning_settings_are_refused_before_anything_is_written() {
    let out = tempfile::tempdir().unwrap();
    let run = out.path().join("run");
    let evo_cacla = "evo-cacla";
    for (method, flag, value, why) in [
        (evo_cacla, "--soft-target-tau", "1.5", "τ in [0, 1]"),
        (evo_cacla, "--lr-policy", "0", "positive learning rate"),
        (evo_cacla, "--evo-keep", "0", "at least 1 trajectory"),
        (evo_cacla, "--strategy-ratio", "0,0,0", "not all zero"),
        (evo_cacla, "--strategy-ratio", "3,1", "three numbers"),
        (evo_cacla, "--evo-generations", "0", "at least 1 generation"),
        (evo_cacla, "--evo-popsize", "1", "at least 2 samples"),
        (evo_cacla, "--cacla-advantage", "q", "`td` or `critic`"),
        (
            "ddpg",
            "--cacla-advantage",
            "critic",
            "only for the CACLA methods",
        ),
    ] {
        let r = train_spore(
            &run,
            &[
                "--episodes",
                "0",
                "--horizon",
                "3",
                "--method",
                method,
                flag,
                value,
            ],
        );
        refused(&r, &[flag, why]);
        assert!(!run.exists(), "nothing is written for a bad {flag}");
    }
    let r = train_spore(
        &run,
        &[
            "--episodes",
            "0",
            "--imitate-success",
            "--cacla-advantage",
            "critic",
        ],
    );
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(!r.status.success() && err.contains("no effect with --imitate-success"));
    assert!(!run.exists());
    for (extra, why) in [
        (&["--hindsight", "2"][..], "pass --imitate-success"),
        (
            &["--hindsight", "2", "--imitate-success", "--obstacles", "3"][..],
            "not with --obstacles",
        ),
        (&["--mirror"][..], "pass --imitate-success"),
        (&["--corrections", "1"][..], "pass that too"),
        (
            &[
                "--corrections",
                "1",
                "--init-targets",
                "2",
                "--correction-every",
                "0",
            ][..],
            "at least 1 control step",
        ),
        (
            &["--reach-bonus=-1"][..],
            "--reach-bonus: expected a finite reward",
        ),
        (
            &["--reach-bonus", "inf"][..],
            "--reach-bonus: expected a finite reward",
        ),
        (
            &["--target-encoding", "polar"][..],
            "--target-encoding: unknown `polar` (expected linear or log)",
        ),
        // The spore's four wings are named by direction, not by side.
        (
            &["--mirror", "--imitate-success"][..],
            "--mirror: the keyframes are not left–right symmetric",
        ),
    ] {
        let mut args = vec!["--episodes", "0"];
        args.extend_from_slice(extra);
        let r = train_spore(&run, &args);
        let err = String::from_utf8_lossy(&r.stderr);
        assert!(!r.status.success() && err.contains(why), "{err}");
        assert!(!run.exists());
    }
}

/// Targets within 0.5 m are reached on the first step, so a run trained with --reach-bonus 5
/// and a horizon of 3 evaluates 5 × 3 above the same run without: the bonus is kept.
#[test]
fn the_reach_bonus_is_kept_through_eval() {
    let out = tempfile::tempdir().unwrap();
    let near = [
        "--episodes",
        "0",
        "--horizon",
        "3",
        "--target-region",
        "0,0.5,0,-0.2,0.2",
    ];
    let mean_return = |name: &str, extra: &[&str]| {
        let run = out.path().join(name);
        train_spore_ok(&run, &[&near[..], extra].concat());
        let e = eval_ok(&run, 2, &[]);
        assert_eq!(e["success_rate"], 1.0, "{e}");
        e["mean_return"].as_f64().unwrap()
    };
    let plain = mean_return("plain", &[]);
    let paid = mean_return("paid", &["--reach-bonus", "5"]);
    assert!((paid - plain - 15.0).abs() < 1e-9, "{plain} {paid}");
}

/// A trained policy flies otherwise when `flight eval` reads another target code from its
/// config: the code is kept in the run.
#[test]
fn the_target_encoding_is_kept_through_eval() {
    let out = tempfile::tempdir().unwrap();
    let run = out.path().join("log");
    // Enough tuples for minibatch updates that move π's zero output layer.
    let args = ["--episodes", "20", "--critic-warmup", "0", "--horizon", "6"];
    train_spore_ok(&run, &[&args[..], &["--target-encoding", "log"]].concat());
    let config = run.join("config.json");
    let text = std::fs::read_to_string(&config).unwrap();
    let kept: Value = serde_json::from_str(&text).unwrap();
    assert_eq!(kept["target_encoding"], "log");
    let mean_return = || eval_ok(&run, 3, &[])["mean_return"].as_f64().unwrap();
    let with_log = mean_return();
    let key = "\"target_encoding\": ";
    let as_linear = text.replace(&format!("{key}\"log\""), &format!("{key}\"linear\""));
    assert_ne!(as_linear, text);
    std::fs::write(&config, as_linear).unwrap();
    let with_linear = mean_return();
    assert!(
        (with_log - with_linear).abs() > 1e-6,
        "{with_log} {with_linear}"
    );
    std::fs::write(&config, text).unwrap();
    assert_eq!(mean_return(), with_log);
}

#[test]
fn target_regions_are_validated_and_kept_through_eval() {
    let out = tempfile::tempdir().unwrap();
    let run = out.path().join("run");
    let rs = run.to_str().unwrap();
    let train = |region: &str| {
        train_spore(
            &run,
            &[
                "--episodes",
                "0",
                "--horizon",
                "3",
                "--target-region",
                region,
            ],
        )
    };
    for (bad, why) in [
        ("1,2,3", "five finite numbers"),
        ("5,4,0,0,0", "DMIN ≤ DMAX"),
        ("4,8,4,0,0", "AZIMUTH ≤ π"),
        ("4,8,1,2,-2", "HMIN ≤ HMAX"),
    ] {
        let r = train(bad);
        refused(&r, &["--target-region", why]);
        assert!(!run.exists(), "nothing is written for a bad region");
    }
    assert!(train("0,0,0,0,0").status.success());
    let png = out.path().join("flights.png");
    let e = eval_ok(rs, 5, &["--plot", png.to_str().unwrap()]);
    assert_eq!(e["success_rate"], 1.0);
    assert!(e.get("missed_targets").is_none(), "{e}");
    assert!(e["mean_min_distance"].as_f64().unwrap() < 1e-9, "{e}");
    // Every flight reached: the picture has the reached colour and not the missed one.
    let img = image::open(&png).unwrap().to_rgb8();
    let has = |c: [u8; 3]| img.pixels().any(|p| p.0 == c);
    assert!(has(rl::plot::PALETTE[0]) && !has(rl::plot::PALETTE[1]));
}

#[test]
fn obstacle_runs_keep_their_fields_through_eval() {
    let out = tempfile::tempdir().unwrap();
    let run = out.path().join("run");
    let rs = run.to_str().unwrap();
    let r = train_spore_ok(
        &run,
        &[
            "--obstacles",
            "3",
            "--episodes",
            "2",
            "--horizon",
            "4",
            "--seed",
            "5",
        ],
    );
    assert_eq!(r["episodes"], 2);
    let cfg: Value =
        serde_json::from_str(&std::fs::read_to_string(run.join("config.json")).unwrap()).unwrap();
    assert_eq!(cfg["obstacles"], 3);
    // Each target's field is a function of the target and the run's seed: evaluations repeat.
    let (e1, e2) = (eval_ok(rs, 4, &[]), eval_ok(rs, 4, &[]));
    assert_eq!(e1, e2);
    assert_eq!(e1["targets"], 4);
    // The missed targets named are the ones the success rate does not count.
    let missed: Vec<u64> = e1["missed_targets"]
        .as_array()
        .map_or(vec![], |m| m.iter().map(|v| v.as_u64().unwrap()).collect());
    let rate = e1["success_rate"].as_f64().unwrap();
    assert_eq!(missed.len() as f64, (4.0 * (1.0 - rate)).round(), "{e1}");
    assert!(missed.windows(2).all(|w| w[0] < w[1]) && missed.iter().all(|&i| i < 4));

    // The visuomotor stage on that run: data, image-path training, Fig. 5.14 rows.
    let vm = out.path().join("vm");
    let v = ok(&[
        "flight",
        "visuomotor",
        rs,
        "--samples",
        "40",
        "--epochs",
        "2",
        "--densities",
        "3,6",
        "--targets",
        "2",
        "--out",
        vm.to_str().unwrap(),
        "--json",
    ]);
    assert_eq!(v["samples"], 36);
    assert_eq!(v["held_out"], 4);
    assert_eq!(v["conv_params"], 18_512);
    assert_eq!(v["motor_slots"], 3);
    assert_eq!(v["held_out_mse"].as_array().unwrap().len(), 2);
    let rows = v["densities"].as_array().unwrap();
    assert_eq!(rows.len(), 2);
    assert_eq!(rows[1]["obstacles"], 6);
    assert_eq!(rows[1]["visuomotor"]["summary"]["episodes"], 2);
    for f in [
        "visuomotor.bin",
        "visuomotor.json",
        "fig5_14_success.png",
        "fig5_14_collisions.png",
        "depth_samples.png",
    ] {
        assert!(vm.join(f).is_file(), "{f}");
    }
    let bytes = std::fs::read(vm.join("visuomotor.bin")).unwrap();
    let net = rl::visuomotor::VisuomotorNet::from_bytes(&bytes, "visuomotor.bin").unwrap();
    assert_eq!(net.image_branch, rl::dql::OBSTACLE_BRANCH);
    assert!(rl::visuomotor::VisuomotorNet::from_bytes(&bytes[..bytes.len() / 2], "cut").is_err());
}

#[test]
fn visuomotor_needs_a_run_trained_with_obstacles() {
    let out = tempfile::tempdir().unwrap();
    let run = out.path().join("run");
    let rs = run.to_str().unwrap();
    train_spore_ok(&run, &["--episodes", "1", "--horizon", "2"]);
    let r = choreo(&[
        "flight",
        "visuomotor",
        rs,
        "--out",
        out.path().join("vm").to_str().unwrap(),
    ]);
    refused(&r, &["without obstacles", "run"]);
}

#[test]
fn model_selection_keeps_the_best_validated_policy_and_eval_flies_it() {
    let out = tempfile::tempdir().unwrap();
    let run = out.path().join("run");
    let s = train_spore_ok(&run, &["--episodes", "4", "--horizon", "4", "--seed", "2"]);
    assert_eq!(s["episodes"], 4);
    assert_eq!(
        s["selection"]["every"], 250,
        "flight runs validate by default: {s}"
    );
    assert!(
        s.get("selected").is_none(),
        "no validation within 4 episodes: {s}"
    );
    let dir = run.to_str().unwrap();
    assert!(
        !run.join("validation.csv").exists(),
        "no selection asked for"
    );
    eval_fails(dir, &["--policy", "selected"], "without model selection");
    // Switched on for the continuation: validations at episodes 6, 8 and 10.
    resume_ok(
        dir,
        &[
            "--episodes",
            "10",
            "--select-every",
            "2",
            "--select-targets",
            "3",
        ],
    );
    let csv = std::fs::read_to_string(run.join("validation.csv")).unwrap();
    let rows: Vec<Vec<f64>> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').take(5).map(|x| x.parse().unwrap()).collect())
        .collect();
    assert_eq!(
        rows.iter().map(|r| r[0]).collect::<Vec<_>>(),
        [6.0, 8.0, 10.0]
    );
    let kept: Vec<&Vec<f64>> = rows.iter().filter(|r| r[4] == 1.0).collect();
    assert_eq!(kept.len(), 1, "{csv}");
    let best = kept[0];
    // More successes, then a higher mean return: nothing beats the kept one.
    assert!(
        rows.iter().all(|r| (r[2], r[3]) <= (best[2], best[3])),
        "{csv}"
    );
    assert!(run.join("validation.png").exists() && run.join("selected_policy.bin").exists());
    assert!(
        csv.lines().skip(1).all(|l| l.ends_with(",as-trained")),
        "{csv}"
    );
    let e = ok(&["flight", "eval", dir, "--targets", "2", "--json"]);
    assert_eq!(e["policy"], "selected", "{e}");
    assert_eq!(e["selected"]["episode"].as_f64(), Some(best[0]), "{e}");
    let f = eval_ok(dir, 2, &["--policy", "final"]);
    assert_eq!(f["policy"], "final");
    assert!(f.get("selected").is_none(), "{f}");
    let text = std::fs::read_to_string(run.join("config.json")).unwrap();
    let cfg: Value = serde_json::from_str(&text).unwrap();
    assert_eq!(cfg["select_every"], 2, "kept in the run's settings");
}

#[test]
fn the_averaged_policy_is_validated_beside_pi_and_eval_flies_the_kept_one() {
    let out = tempfile::tempdir().unwrap();
    let run = out.path().join("run");
    let common = ["--horizon", "4", "--seed", "3", "--select-targets", "3"];
    train_spore_refused(
        &run,
        &[&common, &["--select-every", "0", "--average-window", "3"]],
        &["--average-window", "--select-every"],
    );
    let extra = [
        &common[..],
        &[
            "--episodes",
            "6",
            "--select-every",
            "2",
            "--average-window",
            "3",
        ],
    ]
    .concat();
    let s = train_spore_ok(&run, &extra);
    assert_eq!(s["average_window"], 3, "{s}");
    let csv = std::fs::read_to_string(run.join("validation.csv")).unwrap();
    let rows: Vec<(String, String)> = (csv.lines().skip(1))
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            (f[0].to_string(), f[5].to_string())
        })
        .collect();
    let expected: Vec<(String, String)> = ["2", "4", "6"]
        .iter()
        .flat_map(|e| {
            [
                (e.to_string(), "as-trained".to_string()),
                (e.to_string(), "averaged".to_string()),
            ]
        })
        .collect();
    assert_eq!(rows, expected, "{csv}");
    let e = eval_ok(&run, 2, &[]);
    assert_eq!(e["policy"], "selected");
    assert_eq!(e["selected"], s["selected"], "{e}");
    let a = eval_ok(&run, 2, &["--policy", "averaged"]);
    assert_eq!(a["policy"], "averaged", "{a}");
    assert!(a.get("selected").is_none(), "{a}");
    // Switched off for a continuation: π alone is validated from there on.
    let dir = run.to_str().unwrap();
    let r = resume_ok(dir, &["--episodes", "8", "--average-window", "0"]);
    assert_eq!(r["average_window"], 0, "{r}");
    let csv = std::fs::read_to_string(run.join("validation.csv")).unwrap();
    let last = csv.lines().last().unwrap();
    assert!(
        last.starts_with("8,") && last.ends_with(",as-trained"),
        "{csv}"
    );
    assert_eq!(csv.lines().count(), 1 + 6 + 1, "{csv}");
    eval_fails(dir, &["--policy", "averaged"], "keeps no average");
}

/// The spore cannot reach a target 15–25 m away in 0.8 s, so every episode misses. At
/// probability 1 each episode after the first flies the first one's target again, and the
/// curriculum keeps that one alone; a continuation can change or switch it off.
#[test]
fn missed_targets_are_flown_again_and_the_setting_resumes() {
    let out = tempfile::tempdir().unwrap();
    let run = out.path().join("run");
    let common = ["--horizon", "4", "--seed", "3", "--episodes", "5"];
    for p in ["--retry-missed=1.5", "--retry-missed=-1"] {
        train_spore_refused(&run, &[&common, &[p]], &["--retry-missed", "[0, 1]"]);
    }
    train_spore_refused(
        &run,
        &[
            &common,
            &["--retry-missed", "0.5", "--retry-missed-keep", "0"],
        ],
        &["--retry-missed", "at least 1"],
    );
    let exploit = ["--retry-missed", "1", "--strategy-ratio", "1,0,0"];
    let s = train_spore_ok(&run, &[&common[..], &exploit].concat());
    assert_eq!(
        (s["retry_missed"].as_f64(), s["missed_kept"].as_u64()),
        (Some(1.0), Some(1)),
        "{s}"
    );
    // Every episode flew one target with one π (Q alone learns in the warm-up), so the five
    // returns are one.
    let iterations = std::fs::read_to_string(run.join("iterations.csv")).unwrap();
    let returns: Vec<&str> = (iterations.lines().skip(1))
        .map(|l| l.rsplit(',').next().unwrap_or(""))
        .collect();
    assert_eq!(returns.len(), 5, "{iterations}");
    assert!(returns.windows(2).all(|w| w[0] == w[1]), "{iterations}");
    let dir = run.to_str().unwrap();
    let r = resume_ok(
        dir,
        &[
            "--episodes",
            "9",
            "--retry-missed",
            "0.5",
            "--retry-missed-keep",
            "3",
        ],
    );
    assert_eq!(r["retry_missed"], 0.5, "{r}");
    let kept = r["missed_kept"].as_u64().unwrap_or(0);
    assert!((1..=3).contains(&kept), "{r}");
    let cfg: Value =
        serde_json::from_str(&std::fs::read_to_string(run.join("config.json")).unwrap()).unwrap();
    assert_eq!(
        (
            cfg["retry_missed"].as_f64(),
            cfg["retry_missed_keep"].as_u64()
        ),
        (Some(0.5), Some(3))
    );
    let r = resume_ok(dir, &["--episodes", "10", "--retry-missed", "0"]);
    assert_eq!(
        (r["retry_missed"].as_f64(), r["missed_kept"].as_u64()),
        (Some(0.0), Some(0)),
        "{r}"
    );
}

#[test]
fn symmetric_model_selection_flies_the_kept_way() {
    let out = tempfile::tempdir().unwrap();
    let run = out.path().join("run");
    let mut args = TWO_INIT_TARGETS[..4].to_vec();
    args.extend([
        "--horizon",
        "6",
        "--target-region",
        "4,12,0.6,-2,2",
        "--imitate-success",
        "--critic-warmup",
        "0",
        "--episodes",
        "4",
        "--seed",
        "3",
        "--select-every",
        "2",
        "--select-targets",
        "4",
        "--select-symmetric",
    ]);
    let t = train_creature("dragon_light", "energetic", &run, &args);
    assert!(t.status.success(), "{}", String::from_utf8_lossy(&t.stderr));
    let csv = std::fs::read_to_string(run.join("validation.csv")).unwrap();
    let kept = csv
        .lines()
        .skip(1)
        .find(|l| l.split(',').nth(4) == Some("1"))
        .unwrap();
    let flown = kept.rsplit(',').next().unwrap().to_string();
    assert!(
        ["as-trained", "symmetric-left", "symmetric-right"].contains(&flown.as_str()),
        "{csv}"
    );
    let dir = run.to_str().unwrap();
    let e = ok(&["flight", "eval", dir, "--targets", "3", "--json"]);
    match flown.strip_prefix("symmetric-") {
        Some(side) => {
            assert_eq!(e["selected"]["flown"]["symmetric"], side, "{e}");
            assert_eq!(e["symmetric"]["side"], side, "{e}");
        }
        None => {
            assert_eq!(e["selected"]["flown"], "as-trained", "{e}");
            assert!(e.get("symmetric").is_none(), "{e}");
        }
    }
    // A side asked for overrides the kept way.
    let l = eval_ok(dir, 3, &["--symmetric", "left"]);
    assert_eq!(l["symmetric"]["side"], "left");
    // Only where π can be mirrored, and only with --select-every.
    let spore = train_spore(
        &out.path().join("spore"),
        &[
            "--episodes",
            "0",
            "--horizon",
            "3",
            "--select-every",
            "1",
            "--select-symmetric",
        ],
    );
    refused(&spore, &["--select-symmetric"]);
    let bare = train_spore(
        &out.path().join("bare"),
        &[
            "--episodes",
            "0",
            "--horizon",
            "3",
            "--select-every",
            "0",
            "--select-symmetric",
        ],
    );
    assert!(String::from_utf8_lossy(&bare.stderr).contains("pass --select-every"));
    let obstacles = train_creature(
        "dragon_light",
        "energetic",
        &out.path().join("obst"),
        &[
            "--episodes",
            "0",
            "--horizon",
            "3",
            "--obstacles",
            "2",
            "--select-symmetric",
        ],
    );
    let err = String::from_utf8_lossy(&obstacles.stderr);
    assert!(
        !obstacles.status.success()
            && err.contains("--select-symmetric")
            && err.contains("obstacles"),
        "{err}"
    );
}
