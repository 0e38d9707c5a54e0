//! `choreo shadow export` end to end: solution JSON in; glTF, BVH, STL and OBJ out.

use glam::{DQuat, DVec3};
use serde_json::Value;
use shadow_raster::stage::Stage;
use shadow_theatre::export::{PosedActor, ShadowSolution, posed_vertices, write_solution_json};
use skeleton::RigidTransform;
use skeleton::mesh::SkinnedMesh;
use std::path::Path;
use std::process::{Command, Output};

fn body() -> SkinnedMesh {
    skeleton::mesh::load_gltf(&skeleton::data::test_assets_dir().join("body/makehuman_cmu_mb.glb"))
        .unwrap()
}

/// Two actors on the floor, the first raising its left arm by `lift` radians.
fn solution(body: &SkinnedMesh, lift: f64) -> ShadowSolution {
    let actors = (0..2)
        .map(|a| {
            let mut pose = body.rest_pose.clone();
            let arm = body.skeleton.find("LeftArm").unwrap();
            if a == 0 {
                pose.rotations[arm] *= DQuat::from_rotation_z(lift);
            }
            let mut actor = PosedActor {
                pose,
                world_from_root: RigidTransform::new(
                    DQuat::from_rotation_y(0.5 * a as f64),
                    DVec3::new(-0.4 + 0.8 * a as f64, 0.0, 0.5),
                ),
            };
            let min_y = posed_vertices(body, &actor)
                .iter()
                .map(|v| f64::from(v.y))
                .fold(f64::INFINITY, f64::min);
            actor.world_from_root.translation.y -= min_y;
            actor
        })
        .collect();
    ShadowSolution {
        stage: Stage::default(),
        actors,
        energies: [("contour".to_string(), 0.5)].into_iter().collect(),
        actor_shadow_area: vec![900, 1000],
        iou: 0.9,
    }
}

fn choreo(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_choreo"))
        .args(args)
        .output()
        .expect("the choreo binary runs")
}

fn ok_json(args: &[&str]) -> Value {
    let out = choreo(args);
    assert!(
        out.status.success(),
        "choreo {args:?} failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("JSON on stdout")
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

#[test]
fn stl_export_is_a_closed_manifold_on_the_plate() {
    let dir = tempfile::tempdir().unwrap();
    let sol_dir = dir.path().join("solved");
    std::fs::create_dir_all(&sol_dir).unwrap();
    write_solution_json(&sol_dir.join("solution.json"), &solution(&body(), 1.2)).unwrap();
    let stl = dir.path().join("print.stl");
    let report = ok_json(&[
        "shadow",
        "export",
        "--solution",
        s(&sol_dir),
        "--format",
        "stl",
        "--out",
        s(&stl),
        "--voxel-mm",
        "2",
        "--json",
    ]);
    let stats = &report["print"]["stats"];
    assert_eq!(stats["bad_edges"], 0, "{report:#}");
    assert_eq!(stats["components"], 1);
    assert!(stats["volume"].as_f64().unwrap() > 100_000.0);
    assert!(stats["bbox_min"][1].as_f64().unwrap().abs() < 1e-9);
    let triangles = stats["triangles"].as_u64().unwrap() as usize;
    assert_eq!(
        std::fs::metadata(&stl).unwrap().len() as usize,
        84 + 50 * triangles
    );
    let png = image::open(dir.path().join("print.png")).unwrap();
    assert_eq!((png.width(), png.height()), (3 * 512, 512));
    // A wrong extension for the format is refused before any work.
    let out = choreo(&[
        "shadow",
        "export",
        "--solution",
        s(&sol_dir),
        "--format",
        "obj",
        "--out",
        s(&stl),
    ]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains(".obj"));
}

#[test]
fn bvh_and_gltf_export_a_sequence() {
    let b = body();
    let dir = tempfile::tempdir().unwrap();
    let seq = dir.path().join("seq");
    std::fs::create_dir_all(&seq).unwrap();
    for f in 0..3 {
        write_solution_json(
            &seq.join(format!("frame{f:03}.json")),
            &solution(&b, 0.4 * f as f64),
        )
        .unwrap();
    }
    let bvh_dir = dir.path().join("bvh");
    let report = ok_json(&[
        "shadow",
        "export",
        "--solution",
        s(&seq),
        "--format",
        "bvh",
        "--out",
        s(&bvh_dir),
        "--frame-time",
        "0.04",
        "--json",
    ]);
    assert_eq!(report["frames"], 3);
    assert_eq!(report["files"].as_array().unwrap().len(), 2);
    let back = skeleton::bvh::read_bvh(
        &bvh_dir.join("actor0.bvh"),
        &skeleton::bvh::BvhOptions::default(),
    )
    .unwrap();
    assert_eq!(back.motion.poses.len(), 3);
    assert!((back.motion.frame_time - 0.04).abs() < 1e-9);
    // The raised hand of frame 2 is higher than that of frame 0.
    let hand = back.motion.skeleton.find("LeftHand").unwrap();
    let y =
        |f: usize| skeleton::joint_positions(&back.motion.skeleton, &back.motion.poses[f])[hand].y;
    assert!(y(2) > y(0) + 0.2, "{} vs {}", y(2), y(0));

    let glb = dir.path().join("scene.glb");
    ok_json(&[
        "shadow",
        "export",
        "--solution",
        s(&seq),
        "--format",
        "gltf",
        "--out",
        s(&glb),
        "--json",
    ]);
    let mesh = skeleton::mesh::load_gltf(&glb).unwrap();
    assert_eq!(mesh.positions.len(), b.positions.len());
}

#[test]
fn malformed_solution_names_the_field() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("solution.json");
    write_solution_json(&path, &solution(&body(), 0.0)).unwrap();
    let mut v: Value = serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    v["actors"][0]["world_from_root"]["rotation"] = serde_json::json!("identity");
    std::fs::write(&path, serde_json::to_string_pretty(&v).unwrap()).unwrap();
    let out = choreo(&[
        "shadow",
        "export",
        "--solution",
        s(&path),
        "--format",
        "gltf",
        "--out",
        s(&dir.path().join("x.glb")),
    ]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("solution.json:") && err.contains("actors[0].world_from_root.rotation"),
        "{err}"
    );
    assert!(!dir.path().join("x.glb").exists());
}
