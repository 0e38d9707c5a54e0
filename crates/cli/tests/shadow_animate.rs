//! `choreo shadow animate` end to end on a shipped target sequence, small stage and budget.

mod common;

use common::{choreo, ok_json, repo};

#[test]
fn animate_writes_every_frame_an_animated_scene_and_bvh() {
    let dir = tempfile::tempdir().unwrap();
    let stage = dir.path().join("stage.json");
    std::fs::write(
        &stage,
        r#"{"light": [0, 1.3, 7], "screen": {"normal": [0, 0, 1], "offset": -1, "center": [0, 2, -1],
            "up": [0, 1, 0], "width": 4, "height": 4, "resolution": [64, 64]}}"#,
    )
    .unwrap();
    let out = dir.path().join("anim");
    let seq = repo().join("assets/sequences/rabbit_ears/sequence.json");
    let s = |p: &std::path::Path| p.display().to_string();
    let args = [
        "shadow",
        "animate",
        "--targets",
        &s(&seq),
        "--stage",
        &s(&stage),
        "--actors",
        "1",
        "--trials",
        "1",
        "--generations",
        "3",
        "--frame-generations",
        "2",
        "--no-cast",
        "--lod",
        "800",
        "--representative",
        "5",
        "--out",
        &s(&out),
        "--json",
    ];
    let summary = ok_json(&args);
    assert_eq!(summary["frames"], 16);
    assert_eq!(summary["actors"], 1);
    let frames = summary["per_frame"].as_array().unwrap();
    assert_eq!(frames.len(), 16);
    for (k, f) in frames.iter().enumerate() {
        assert_eq!(f["frame"], k);
        let iou = f["iou"].as_f64().unwrap();
        assert!((0.0..=1.0).contains(&iou));
        assert!(out.join(format!("frames/frame_{k:03}.json")).is_file());
    }
    // The representative frame is untouched by the temporal terms.
    assert_eq!(frames[5]["temporal"]["smooth"], 0.0);
    assert!(summary["max_contact_drift_m"].as_f64().unwrap() < 0.2);
    let scene = skeleton::mesh::load_gltf(&out.join("animation.glb")).unwrap();
    assert!(!scene.positions.is_empty());
    khronos_validator_finds_no_errors(&out.join("animation.glb"));
    let bvh = skeleton::bvh::read_bvh(&out.join("bvh/actor0.bvh"), &Default::default()).unwrap();
    assert_eq!(bvh.motion.poses.len(), 16);
    assert!(out.join("frames.png").is_file());
    // A frame folder is what `shadow export` reads for sequences.
    let glb = dir.path().join("again.glb");
    let export = choreo(&[
        "shadow",
        "export",
        "--solution",
        &s(&out.join("frames")),
        "--format",
        "gltf",
        "--out",
        &s(&glb),
        "--frame-time",
        "0.125",
    ]);
    assert!(
        export.status.success(),
        "{}",
        String::from_utf8_lossy(&export.stderr)
    );
    // Not a sequence: the error names the folder.
    let bad = choreo(&[
        "shadow",
        "animate",
        "--targets",
        &s(dir.path()),
        "--out",
        &s(&out),
    ]);
    assert!(!bad.status.success());
    assert!(String::from_utf8_lossy(&bad.stderr).contains(&s(dir.path())));
}

/// The Khronos glTF-Validator (tools/gltf-validate, installed by CI, which sets
/// CHOREO_REQUIRE_VALIDATOR=1) reports no errors.
fn khronos_validator_finds_no_errors(path: &std::path::Path) {
    let dir = repo().join("tools/gltf-validate");
    if !dir.join("node_modules/gltf-validator").is_dir() {
        assert!(
            !std::env::var("CHOREO_REQUIRE_VALIDATOR").is_ok_and(|v| v == "1"),
            "CHOREO_REQUIRE_VALIDATOR=1 but the validator is not installed"
        );
        eprintln!("skipping glTF-Validator: run `cd tools/gltf-validate && npm install`");
        return;
    }
    let out = std::process::Command::new("node")
        .arg(dir.join("validate.js"))
        .arg(path)
        .output()
        .unwrap();
    let report: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(report["issues"]["numErrors"], 0, "{report}");
}
