//! End-to-end runs of `choreo flight simulate` and `choreo bench flight`.

mod common;
use common::choreo;

use serde_json::Value;
use std::path::PathBuf;

fn creatures() -> PathBuf {
    skeleton::data::workspace_root().join("assets/creatures")
}

#[test]
fn flight_simulate_writes_trajectory_gltf_and_report() {
    let out = tempfile::tempdir().unwrap();
    let creature = creatures().join("dragon.json");
    let args = [
        "flight",
        "simulate",
        "--creature",
        creature.to_str().unwrap(),
        "--keyframes",
        "gentle",
        "--seconds",
        "0.5",
        "--out",
        out.path().to_str().unwrap(),
        "--json",
    ];
    let run = choreo(&args);
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let report: Value = serde_json::from_slice(&run.stdout).unwrap();
    assert_eq!(report["creature"], "dragon");
    assert_eq!(report["keyframes"], "gentle");
    assert_eq!(report["steps"], 500);
    // Falling under gravity: potential energy decreases.
    let (p0, p1) = (
        report["energy_start"]["potential"].as_f64().unwrap(),
        report["energy_end"]["potential"].as_f64().unwrap(),
    );
    assert!(p1 < p0, "{p0} → {p1}");
    let csv = std::fs::read_to_string(out.path().join("trajectory.csv")).unwrap();
    // header, t = 0, every 33rd step (15 samples) and the final state
    assert_eq!(csv.lines().count(), 1 + 1 + 15 + 1);
    assert!(out.path().join("dragon.glb").is_file());
    let png = image::open(out.path().join("trajectory.png")).unwrap();
    assert_eq!((png.width(), png.height()), (960, 540));
    let on_disk: Value =
        serde_json::from_str(&std::fs::read_to_string(out.path().join("report.json")).unwrap())
            .unwrap();
    assert_eq!(on_disk["steps"], 500);

    // Same seed, same perturbed run; another seed differs.
    let perturbed = |seed: &str| {
        let o = tempfile::tempdir().unwrap();
        let mut a: Vec<&str> = args.to_vec();
        let dir = o.path().to_str().unwrap().to_string();
        a[9] = &dir;
        a.extend(["--perturb", "0.3", "--seed", seed]);
        let r = choreo(&a);
        assert!(r.status.success());
        let v: Value = serde_json::from_slice(&r.stdout).unwrap();
        v["center_of_mass_end"].clone()
    };
    assert_eq!(perturbed("4"), perturbed("4"));
    assert_ne!(perturbed("4"), perturbed("5"));
}

#[test]
fn flight_errors_name_the_file_and_the_problem() {
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("bad.json");
    std::fs::write(
        &bad,
        r#"{"name": "bad", "bodies": [{"name": "root", "joint": {"type": "free"}, "mass": 1, "shape": {"box": [1,1,1]}},
            {"name": "wing", "parent": "torso", "joint": {"type": "ball"}, "mass": 1, "shape": {"box": [1,1,1]}}]}"#,
    )
    .unwrap();
    let run = choreo(&[
        "flight",
        "simulate",
        "--creature",
        bad.to_str().unwrap(),
        "--seconds",
        "0.1",
        "--out",
        dir.path().to_str().unwrap(),
    ]);
    assert!(!run.status.success());
    let err = String::from_utf8_lossy(&run.stderr);
    assert!(
        err.contains("bad.json") && err.contains("wing") && err.contains("torso"),
        "{err}"
    );
    let creature = creatures().join("dragon.json");
    let run = choreo(&[
        "flight",
        "simulate",
        "--creature",
        creature.to_str().unwrap(),
        "--keyframes",
        "nosuch",
        "--out",
        dir.path().to_str().unwrap(),
    ]);
    assert!(!run.status.success());
    assert!(String::from_utf8_lossy(&run.stderr).contains("dragon.nosuch.keyframes.json"));
    let run = choreo(&[
        "flight",
        "simulate",
        "--creature",
        creature.to_str().unwrap(),
        "--wind",
        "1,2",
        "--out",
        dir.path().to_str().unwrap(),
    ]);
    assert!(!run.status.success());
    assert!(String::from_utf8_lossy(&run.stderr).contains("x,y,z"));
}

#[test]
fn bench_flight_reports_the_model_size() {
    let creature = creatures().join("worm.json");
    let run = choreo(&[
        "bench",
        "flight",
        "--creature",
        creature.to_str().unwrap(),
        "--steps",
        "200",
        "--repeats",
        "1",
        "--json",
    ]);
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let v: Value = serde_json::from_slice(&run.stdout).unwrap();
    assert_eq!(v["creature"], "worm");
    assert_eq!(v["dof"], 34 + 6);
    assert_eq!(v["bodies"], 18);
    assert_eq!(v["shells"], 24);
    assert!(v["us_per_step"].as_f64().unwrap() > 0.0);
}
