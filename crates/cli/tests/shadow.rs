//! `choreo shadow render` and `choreo bench shadow` end to end.

mod common;
use common::{choreo, fails_with, ok, ok_json, repo};

fn gpu_available(what: &str) -> bool {
    shadow_raster::test_context(what).is_some()
}

#[test]
fn render_scores_three_actors_against_a_target_on_both_backends() {
    let dir = tempfile::tempdir().unwrap();
    let poses = repo().join("assets/shadow/three_actors.json");
    let target = repo().join("assets/targets/rabbit_filled.png");
    let out = dir.path().join("pics/three.png");
    let run = |backend: &str| {
        ok_json(&[
            "shadow",
            "render",
            "--poses",
            poses.to_str().unwrap(),
            "--target",
            target.to_str().unwrap(),
            "--backend",
            backend,
            "--lod",
            "3000",
            "--out",
            out.to_str().unwrap(),
            "--json",
        ])
    };
    let cpu = run("cpu");
    let terms = &cpu["terms"];
    let areas: Vec<u64> = terms["actor_area"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_u64().unwrap())
        .collect();
    assert_eq!(areas.len(), 3);
    assert!(areas.iter().all(|&a| a > 1000), "{areas:?}");
    let coverage = terms["target_minus_shadow"].as_u64().unwrap()
        + terms["shadow_minus_target"].as_u64().unwrap();
    assert_eq!(cpu["coverage"].as_u64(), Some(coverage));
    assert!(terms["coherence"].as_u64().unwrap() >= 2);
    let png = image::open(&out).unwrap();
    assert_eq!((png.width(), png.height()), (256, 256));
    assert!(out.with_extension("mismatch.png").exists());
    if gpu_available("shadow render") {
        let gpu = run("gpu");
        assert_eq!(gpu["terms"], cpu["terms"]);
    }
}

#[test]
fn render_names_the_bad_input() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("o.png");
    let bad = dir.path().join("bad.json");
    std::fs::write(&bad, "{\"actors\": [{\"position\": [0, 0]}]}").unwrap();
    let missing = dir.path().join("missing.json");
    for (poses, backend, expect) in [
        (&missing, "cpu", "missing.json"),
        (&bad, "cpu", "bad.json"),
        (&bad, "tpu", "expected gpu or cpu"),
    ] {
        fails_with(
            &[
                "shadow",
                "render",
                "--poses",
                poses.to_str().unwrap(),
                "--backend",
                backend,
                "--out",
                out.to_str().unwrap(),
            ],
            expect,
        );
    }
    assert!(!out.exists(), "nothing is written on bad input");
    let empty = dir.path().join("empty.json");
    std::fs::write(&empty, "{\"actors\": []}").unwrap();
    let o = choreo(&[
        "shadow",
        "render",
        "--poses",
        empty.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(String::from_utf8_lossy(&o.stderr).contains("actors: expected at least one actor"));
}

/// Actor counts the search cannot honour are refused before anything is loaded or written.
#[test]
fn solve_refuses_impossible_actor_counts() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let target = repo().join("assets/targets/triangle_filled.png");
    for (actors, max, expect) in [
        ("auto", "0", "--max-actors 0: expected at least 1"),
        (
            "9",
            "8",
            "--max-actors 8: expected at least 1 and at least --actors 9",
        ),
        ("0", "8", "--actors 0: expected a positive count or auto"),
    ] {
        fails_with(
            &[
                "shadow",
                "solve",
                "--target",
                target.to_str().unwrap(),
                "--actors",
                actors,
                "--max-actors",
                max,
                "--out",
                out.to_str().unwrap(),
            ],
            expect,
        );
    }
    assert!(!out.exists(), "nothing is written on bad input");
}

#[test]
fn bench_is_deterministic_across_threads_and_backends() {
    let run = |extra: &[&str]| {
        let mut args = vec![
            "bench",
            "shadow",
            "--candidates",
            "4",
            "--actors",
            "2",
            "--size",
            "64",
            "--batches",
            "2",
            "--triangles",
            "2000",
            "--json",
        ];
        args.extend_from_slice(extra);
        ok_json(&args)
    };
    let one = run(&["--threads", "1"]);
    let two = run(&["--threads", "2"]);
    assert_eq!(one["first_batch_checksum"], two["first_batch_checksum"]);
    assert!(one["first_batch_checksum"].as_u64().unwrap() > 0);
    assert!(one["evaluations_per_second"].as_f64().unwrap() > 0.0);
    assert_eq!(one["triangles"].as_u64(), Some(2000));
    if gpu_available("bench shadow") {
        let gpu = run(&["--backend", "gpu"]);
        assert_eq!(gpu["first_batch_checksum"], one["first_batch_checksum"]);
    }
}

#[test]
fn solve_writes_a_solution_that_export_reads() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("solve");
    let target = repo().join("assets/targets/triangle_filled.png");
    let solve = |out: &std::path::Path| {
        ok_json(&[
            "shadow",
            "solve",
            "--target",
            target.to_str().unwrap(),
            "--actors",
            "2",
            "--trials",
            "1",
            "--generations",
            "3",
            "--no-refine",
            "--no-cast",
            "--lod",
            "1000",
            "--seed",
            "5",
            "--out",
            out.to_str().unwrap(),
            "--json",
        ])
    };
    let summary = solve(&out);
    assert_eq!(summary["actors"].as_u64(), Some(2));
    let iou = summary["iou"].as_f64().unwrap();
    assert!(iou > 0.05 && iou < 1.0, "{iou}");
    // Three generations, the elitist start and the final full evaluation.
    assert_eq!(summary["evaluations"].as_u64(), Some(3 * 40 + 2));
    // Each step says when it was taken: in order, within the solve's time.
    let seconds: Vec<f64> = summary["steps"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s["seconds"].as_f64().unwrap())
        .collect();
    assert!(!seconds.is_empty());
    assert!(seconds.windows(2).all(|w| w[0] <= w[1]), "{seconds:?}");
    let total = summary["seconds"].as_f64().unwrap();
    assert!(
        seconds.iter().all(|&s| s >= 0.0 && s <= total),
        "{seconds:?} > {total}"
    );
    for f in [
        "overlay.png",
        "mismatch.png",
        "strip.png",
        "solution.json",
        "summary.json",
    ] {
        assert!(out.join(f).exists(), "{f}");
    }
    // The same seed gives the same result.
    let again = solve(&dir.path().join("again"));
    assert_eq!(again["energy"], summary["energy"]);
    // One BVH per actor from the solution.
    let bvh_dir = dir.path().join("bvh");
    let o = choreo(&[
        "shadow",
        "export",
        "--solution",
        out.to_str().unwrap(),
        "--format",
        "bvh",
        "--out",
        bvh_dir.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let bvhs = std::fs::read_dir(&bvh_dir).unwrap().count();
    assert_eq!(bvhs, 2);
}

const STAGE: &str = r#"{"light": [0, 1.3, 7], "screen": {"normal": [0, 0, 1], "offset": -1,
    "center": [0, 2, -1], "up": [0, 1, 0], "width": 4, "height": 4, "resolution": [128, 128]},
    "floor_region": REGION}"#;

/// The stage's `floor_region` bounds where the search puts actors; a bad one is named.
#[test]
fn solve_keeps_actors_in_the_stage_floor_region() {
    let dir = tempfile::tempdir().unwrap();
    let target = repo().join("assets/targets/triangle_filled.png");
    let stage = dir.path().join("stage.json");
    let (target, stage_arg) = (target.to_str().unwrap(), stage.to_str().unwrap());
    fn args<'a>(target: &'a str, stage: &'a str, out: &'a str) -> Vec<&'a str> {
        vec![
            "shadow",
            "solve",
            "--target",
            target,
            "--stage",
            stage,
            "--actors",
            "3",
            "--trials",
            "1",
            "--generations",
            "4",
            "--no-refine",
            "--no-cast",
            "--lod",
            "1000",
            "--out",
            out,
            "--json",
        ]
    }
    std::fs::write(&stage, STAGE.replace("REGION", "[1.0, 1.5]")).unwrap();
    let out = dir.path().join("solve");
    ok(&args(target, stage_arg, out.to_str().unwrap()));
    let text = std::fs::read_to_string(out.join("solution.json")).unwrap();
    let solution: serde_json::Value = serde_json::from_str(&text).unwrap();
    let actors = solution["actors"].as_array().unwrap();
    assert_eq!(actors.len(), 3);
    // 1.0–1.5 m in front of the screen at z = −1.
    for a in actors {
        let z = a["world_from_root"]["translation"][2].as_f64().unwrap();
        assert!((0.0 - 1e-6..=0.5 + 1e-6).contains(&z), "{z}");
    }
    std::fs::write(&stage, STAGE.replace("REGION", "[3.0, 9.0]")).unwrap();
    let bad = dir.path().join("bad");
    fails_with(
        &args(target, stage_arg, bad.to_str().unwrap()),
        "stage.json: floor_region:",
    );
    assert!(!bad.exists(), "nothing is written on bad input");
}
