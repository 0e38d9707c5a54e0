//! End-to-end runs of the `choreo` binary, as a user would type them.

mod common;
use common::{assets, choreo, ok_json};

use serde_json::Value;
use std::path::Path;

/// Asserts that two `choreo info --json` reports have the same `key` box corner within `tol`.
fn assert_same_corner(a: &Value, b: &Value, key: &str, tol: impl Fn(f64) -> f64) {
    for k in 0..3 {
        let (x, y) = (a[key][k].as_f64().unwrap(), b[key][k].as_f64().unwrap());
        assert!((x - y).abs() < tol(x), "{key} axis {k}: {x} vs {y}");
    }
}

fn path_str(p: &Path) -> &str {
    p.to_str().expect("utf-8 path")
}

#[test]
fn info_reports_01_01_as_2752_frames_at_120_fps() {
    let file = assets().join("mocap/cmu_mb2008/01_01.bvh");
    let v = ok_json(&["info", path_str(&file), "--json"]);
    assert_eq!(v["frames"], 2752);
    assert_eq!(v["fps"].as_f64(), Some(120.0));
    assert_eq!(v["joints"], 31);
    assert!(
        v["warnings"].as_array().is_some_and(|w| w.is_empty()),
        "{v}"
    );
}

#[test]
fn info_reports_boxing_toes_at_100_fps_with_the_row_count_warning() {
    let file = assets().join("mocap/other/Boxing_Toes.bvh");
    let v = ok_json(&["info", path_str(&file), "--json"]);
    assert_eq!(v["fps"].as_f64(), Some(100.0));
    assert_eq!(v["frames"], 3070);
    let warnings = v["warnings"].to_string();
    assert!(
        warnings.contains("3069") && warnings.contains("3070"),
        "{warnings}"
    );
}

#[test]
fn info_finds_the_asf_beside_an_amc() {
    let file = assets().join("mocap/cmu/asfamc/09/09_01.amc");
    let v = ok_json(&["info", path_str(&file), "--json"]);
    assert_eq!(v["kind"], "asf/amc");
    let height = v["bbox_max_m"][1].as_f64().unwrap() - v["bbox_min_m"][1].as_f64().unwrap();
    assert!(
        (1.2..2.2).contains(&height),
        "a person is 1.2–2.2 m tall in metres, got {height}"
    );
}

#[test]
fn a_missing_file_is_an_error_naming_it() {
    let out = choreo(&["info", "/nonexistent/walk.bvh"]);
    assert!(!out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("/nonexistent/walk.bvh"), "{stderr}");
}

#[test]
fn a_malformed_bvh_is_an_error_with_its_line() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("bad.bvh");
    std::fs::write(
        &file,
        "HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0 0\n  CHANNELS 7 Xposition\n}\n",
    )
    .unwrap();
    let out = choreo(&["info", path_str(&file)]);
    assert!(!out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("bad.bvh") && stderr.contains(":5"),
        "{stderr}"
    );
}

#[test]
fn silhouette_reproduces_the_reference_rest_silhouette() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("rest.png");
    let reference = assets().join("body/makehuman_cmu_mb_front_rest_silhouette.png");
    let v = ok_json(&[
        "silhouette",
        "--view",
        "front",
        "--size",
        "512",
        "--out",
        path_str(&out),
        "--compare",
        path_str(&reference),
        "--json",
    ]);
    let iou = v["iou"].as_f64().unwrap();
    assert!(iou >= 0.99, "IoU {iou}");
    assert!(out.is_file());
}

#[test]
fn silhouette_with_a_pose_file_reproduces_the_arms_raised_reference() {
    let dir = tempfile::tempdir().unwrap();
    let pose = dir.path().join("pose.json");
    std::fs::write(
        &pose,
        r#"{"joints":{"LeftArm":{"axis":[0,0,1],"degrees":40},"RightArm":{"axis":[0,0,1],"degrees":-40}}}"#,
    )
    .unwrap();
    let out = dir.path().join("raised.png");
    let reference = assets().join("body/makehuman_cmu_mb_front_armsraised40_silhouette.png");
    let v = ok_json(&[
        "silhouette",
        "--pose-json",
        path_str(&pose),
        "--out",
        path_str(&out),
        "--compare",
        path_str(&reference),
        "--json",
    ]);
    let iou = v["iou"].as_f64().unwrap();
    assert!(iou >= 0.99, "IoU {iou}");
}

#[test]
fn convert_amc_to_bvh_keeps_frames_and_joint_count() {
    let dir = tempfile::tempdir().unwrap();
    let amc = assets().join("mocap/cmu/asfamc/09/09_01.amc");
    let bvh = dir.path().join("09_01.bvh");
    let source = ok_json(&["info", path_str(&amc), "--json"]);
    let out = choreo(&["convert", path_str(&amc), path_str(&bvh)]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let converted = ok_json(&["info", path_str(&bvh), "--json"]);
    assert_eq!(converted["frames"], source["frames"]);
    assert_eq!(converted["joints"], source["joints"]);
    assert_same_corner(&source, &converted, "bbox_max", |a| 1e-4 * a.abs().max(1.0));
}

#[test]
fn convert_bvh_resamples_and_changes_rotation_order() {
    let dir = tempfile::tempdir().unwrap();
    let input = assets().join("mocap/cmu/09_01.bvh");
    let output = dir.path().join("09_01_xyz30.bvh");
    let out = choreo(&[
        "convert",
        path_str(&input),
        path_str(&output),
        "--rotation-order",
        "XYZ",
        "--out-fps",
        "30",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let source = ok_json(&["info", path_str(&input), "--json"]);
    let converted = ok_json(&["info", path_str(&output), "--json"]);
    assert_eq!(converted["fps"].as_f64(), Some(30.0));
    let duration = source["duration_s"].as_f64().unwrap();
    let expected = (duration * 30.0 + 1e-9).floor() as u64 + 1;
    assert_eq!(converted["frames"].as_u64(), Some(expected));
    let text = std::fs::read_to_string(&output).unwrap();
    assert!(text.contains("Xrotation Yrotation Zrotation"));
    assert!(!text.contains("Zrotation Yrotation Xrotation"));
}

#[test]
fn demo_writes_silhouettes_and_a_two_character_scene() {
    let dir = tempfile::tempdir().unwrap();
    let out = choreo(&[
        "demo",
        "--out",
        path_str(dir.path()),
        "--seconds",
        "1",
        "--shadow-seconds",
        "2",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let summary: Value =
        serde_json::from_slice(&std::fs::read(dir.path().join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["frames"], 31);
    // The shadow-theatre solve of the embedded triangle, on a tiny budget.
    let shadow: Value = serde_json::from_slice(
        &std::fs::read(dir.path().join("shadow_triangle/summary.json")).unwrap(),
    )
    .unwrap();
    let iou = shadow["iou"].as_f64().unwrap();
    assert!(iou > 0.0 && iou <= 1.0, "{iou}");
    assert!(dir.path().join("shadow_triangle/overlay.png").is_file());
    let scene = dir.path().join("two_actors_wave.glb");
    let v = ok_json(&["info", path_str(&scene), "--json"]);
    assert_eq!(v["joints"], 31);
    for png in [
        "silhouette_front_rest.png",
        "silhouette_front_arms_raised40.png",
    ] {
        assert!(dir.path().join(png).is_file(), "{png}");
    }
}

#[test]
fn convert_to_metres_keeps_the_motion_in_metres() {
    let dir = tempfile::tempdir().unwrap();
    let input = assets().join("mocap/cmu/09_01.bvh");
    let output = dir.path().join("09_01_m.bvh");
    let out = choreo(&["convert", path_str(&input), path_str(&output), "--metres"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let source = ok_json(&["info", path_str(&input), "--json"]);
    let converted = ok_json(&["info", path_str(&output), "--json"]);
    assert_eq!(converted["metres_per_unit"].as_f64(), Some(1.0));
    assert_same_corner(&source, &converted, "bbox_max_m", |_| 1e-5);
}

/// A reader that closes the pipe before the report is written (`choreo … | head -0`) ends
/// the run as other Unix tools end, by SIGPIPE, not by a panic in the print.
#[cfg(unix)]
#[test]
fn a_closed_pipe_ends_a_run_quietly() {
    use std::os::unix::process::ExitStatusExt;
    use std::process::{Command, Stdio};
    let file = assets().join("mocap/cmu_mb2008/01_01.bvh");
    let mut child = Command::new(env!("CARGO_BIN_EXE_choreo"))
        .args(["info", path_str(&file), "--json"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Closed at once: the file is read and parsed before anything is printed.
    drop(child.stdout.take());
    let out = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!err.contains("panicked"), "{err}");
    assert_eq!(
        out.status.signal(),
        Some(libc::SIGPIPE),
        "{:?}: {err}",
        out.status
    );
}
