//! End-to-end runs of `choreo flight skill` (§5.2): a small luxo skill, its files, its
//! determinism, and the errors for creatures without a reference.

mod common;
use common::choreo;

use serde_json::Value;
use std::path::{Path, PathBuf};

fn creature(name: &str) -> PathBuf {
    skeleton::data::workspace_root().join(format!("assets/creatures/{name}.json"))
}

fn small_luxo(out: &Path) -> std::process::Output {
    let luxo = creature("luxo");
    choreo(&[
        "flight",
        "skill",
        "--creature",
        luxo.to_str().unwrap(),
        "--grid-radius",
        "0.05",
        "--grid-step",
        "0.05",
        "--generations",
        "4",
        "--base-generations",
        "4",
        "--popsize",
        "8",
        "--goals",
        "2",
        "--max-cycles",
        "3",
        "--compare-standard",
        "--seed",
        "3",
        "--out",
        out.to_str().unwrap(),
        "--json",
    ])
}

#[test]
fn a_small_luxo_skill_is_built_steered_and_written_the_same_twice() {
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = (dir.path().join("a"), dir.path().join("b"));
    let run = small_luxo(&a);
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let report: Value = serde_json::from_slice(&run.stdout).unwrap();
    // The lattice inside a 0.05 m disc at 0.05 m spacing: the centre and four neighbours.
    let c = report["construction"].as_array().unwrap();
    assert_eq!(c.len(), 2);
    for m in c {
        assert_eq!(m["grid_points"], 5);
        assert_eq!(
            m["simulations"].as_u64().unwrap() + m["cache_samples"].as_u64().unwrap(),
            5 * 8 * 4
        );
    }
    assert_eq!(c[0]["method"], "recollective CMA");
    assert!(c[0]["cache_samples"].as_u64().unwrap() > 0);
    assert_eq!(c[1]["cache_samples"], 0);
    assert_eq!(report["skill_parameters"], 4);
    let steering = report["steering"].as_array().unwrap();
    let names: Vec<&str> = steering
        .iter()
        .map(|s| s["steering"].as_str().unwrap())
        .collect();
    assert_eq!(
        names,
        ["differential k-NN", "plain k-NN", "base controller"]
    );
    for s in steering {
        let rate = s["success_rate"].as_f64().unwrap();
        assert!((0.0..=1.0).contains(&rate));
        assert!(s["mean_closest"].as_f64().unwrap() > 0.0);
    }
    for f in ["skill.json", "report.json", "grid.png", "paths.png"] {
        assert!(a.join(f).is_file(), "{f} missing");
    }
    let skill: Value =
        serde_json::from_slice(&std::fs::read(a.join("skill.json")).unwrap()).unwrap();
    assert_eq!(skill["points"].as_array().unwrap().len(), 5);
    // Same seed, same skill (the report also holds wall-clock seconds).
    let again = small_luxo(&b);
    assert!(again.status.success());
    assert_eq!(
        std::fs::read(a.join("skill.json")).unwrap(),
        std::fs::read(b.join("skill.json")).unwrap()
    );
}

/// Runs `choreo flight skill --creature CREATURE EXTRA… --out OUT`, which must fail; its stderr.
fn refused(creature: &Path, extra: &[&str], out: &Path) -> String {
    let mut args = vec!["flight", "skill", "--creature", creature.to_str().unwrap()];
    args.extend_from_slice(extra);
    args.extend(["--out", out.to_str().unwrap()]);
    let run = choreo(&args);
    assert!(!run.status.success(), "{args:?} was accepted");
    String::from_utf8_lossy(&run.stderr).into_owned()
}

#[test]
fn creatures_without_a_skill_reference_and_bad_options_are_refused_by_name() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("o");
    let err = refused(&creature("dragon"), &[], &out);
    assert!(
        err.contains("dragon.json") && err.contains("the luxo or the turtle"),
        "{err}"
    );
    let err = refused(&dir.path().join("nope.json"), &[], &out);
    assert!(err.contains("nope.json"), "{err}");
    let err = refused(&creature("luxo"), &["--alpha", "0"], &out);
    assert!(err.contains("--alpha"), "{err}");
    let err = refused(&creature("turtle"), &["--grid-strokes", "1,-2"], &out);
    assert!(err.contains("--grid-strokes"), "{err}");
    assert!(!out.exists(), "nothing is written for refused options");
}
