//! `choreo shadow morph` end to end, and the shipped target sequences.

mod common;
use common::{choreo, repo};

use serde_json::Value;
use shadow_theatre::morph::TargetSequence;

fn morph(target: &str, handles: &str, out: &std::path::Path) -> Value {
    let target = repo().join(target);
    let handles = repo().join(handles);
    let args = [
        "shadow",
        "morph",
        "--target",
        target.to_str().unwrap(),
        "--handles",
        handles.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--json",
    ];
    let run = choreo(&args);
    assert!(
        run.status.success(),
        "choreo {args:?} failed: {}",
        String::from_utf8_lossy(&run.stderr)
    );
    serde_json::from_slice(&run.stdout).expect("JSON on stdout")
}

#[test]
fn the_shipped_sequences_are_what_morph_makes_now() {
    for (target, name) in [
        ("assets/targets/rabbit_filled.png", "rabbit_ears"),
        ("assets/targets/elephant_filled.png", "elephant_trunk"),
    ] {
        let dir = tempfile::tempdir().unwrap();
        let handles = format!("assets/sequences/{name}.handles.json");
        let report = morph(target, &handles, dir.path());
        assert_eq!(report["frames"], 16, "{name}");
        assert!(
            report["vertices"].as_u64().unwrap() > 300,
            "{name}: {report}"
        );
        assert!(
            report["rest_iou"].as_f64().unwrap() >= 0.97,
            "{name}: {report}"
        );
        let frames = report["per_frame"].as_array().unwrap();
        assert!((frames[0]["area_ratio"].as_f64().unwrap() - 1.0).abs() < 1e-6);
        for f in frames {
            let ratio = f["area_ratio"].as_f64().unwrap();
            assert!((ratio - 1.0).abs() < 0.05, "{name}: {f}");
            assert_eq!(f["flipped_triangles"], 0, "{name}: {f}");
        }
        // Something moved.
        let moved = frames
            .iter()
            .map(|f| f["max_distortion"].as_f64().unwrap())
            .fold(1.0, f64::max);
        assert!(moved > 1.05, "{name}: {moved}");
        let fresh = TargetSequence::read(dir.path()).unwrap();
        let shipped = TargetSequence::read(&repo().join("assets/sequences").join(name)).unwrap();
        assert_eq!(
            fresh, shipped,
            "{name}: regenerate assets/sequences (README)"
        );
        for (i, frame) in shipped.frames.iter().enumerate() {
            let path = repo().join("assets/sequences").join(name).join(&frame.mask);
            let png = shadow_raster::target::Mask::read_png(&path, 128).unwrap();
            assert_eq!(png, shipped.frame_mask(i), "{}", path.display());
        }
        assert!(dir.path().join("contact_sheet.png").is_file());
    }
}

#[test]
fn a_malformed_handles_file_names_the_entry() {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(repo().join("assets/sequences/elephant_trunk.handles.json"))
        .unwrap()
        .replace("\"trunk_curl\": [230, 158]", "\"trunk_curly\": [230, 158]");
    let bad = dir.path().join("bad.json");
    std::fs::write(&bad, text).unwrap();
    let target = repo().join("assets/targets/elephant_filled.png");
    let out = dir.path().join("out");
    let run = choreo(&[
        "shadow",
        "morph",
        "--target",
        target.to_str().unwrap(),
        "--handles",
        bad.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(!run.status.success());
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(stderr.contains("bad.json"), "{stderr}");
    assert!(
        stderr.contains("$.keyframes[1].handles.trunk_curly"),
        "{stderr}"
    );
    assert!(!out.exists(), "nothing written on error");
}
