//! `choreo scene generate / export / random` end to end on a few CMU trials.

mod common;
use common::{choreo, ok, ok_json};

use serde_json::Value;
use std::path::{Path, PathBuf};

const TRIALS: [&str; 3] = ["cmu/13_17", "cmu/135_05", "other/Boxing_Toes"];

/// The shipped labels restricted to `TRIALS`.
fn subset_labels(dir: &Path) -> PathBuf {
    let shipped = common::repo().join("assets/labels/cmu_fight.json");
    let mut v: Value = serde_json::from_str(&std::fs::read_to_string(shipped).unwrap()).unwrap();
    let clips = v["clips"].as_array_mut().unwrap();
    clips.retain(|c| TRIALS.contains(&c["trial"].as_str().unwrap()));
    let path = dir.join("labels.json");
    std::fs::write(&path, serde_json::to_string(&v).unwrap()).unwrap();
    path
}

const DUEL: &str = r#"{
  "name": "duel",
  "characters": ["Kim", "Lee", "Max"],
  "events": {
    "x1": {"verb": "punch", "active": ["Kim"], "responsive": ["Lee"]},
    "x2": {"verb": "punch", "active": ["Lee"], "responsive": ["Kim"]},
    "x3": {"verb": "punch", "active": ["Kim"], "responsive": ["Lee"], "response": "block"}
  },
  "sequences": {"Kim": ["x1", "x2", "x3"], "Lee": ["x1", "x2", "x3"], "Max": []}
}"#;

#[test]
fn generate_export_and_random() {
    let dir = tempfile::tempdir().unwrap();
    let labels = subset_labels(dir.path());
    let db = dir.path().join("db");
    let data = common::assets();
    ok(&[
        "motion",
        "build",
        "--data",
        data.to_str().unwrap(),
        "--only",
        &TRIALS.join(","),
        "--labels",
        labels.to_str().unwrap(),
        "--max-branches",
        "4",
        "--out",
        db.to_str().unwrap(),
    ]);
    let graph = dir.path().join("duel.json");
    std::fs::write(&graph, DUEL).unwrap();
    let scenes = dir.path().join("scenes");
    let args = [
        "scene",
        "generate",
        "--graph",
        graph.to_str().unwrap(),
        "--db",
        db.to_str().unwrap(),
        "--count",
        "12",
        "--samples-per-cycle",
        "300",
        "--seed",
        "5",
        "--out",
        scenes.to_str().unwrap(),
        "--json",
    ];
    let report = ok_json(&args);
    assert_eq!(report["events"], 3);
    assert_eq!(report["edges"], 4);
    // Two exchanges after the first, each with both fighters going the same way.
    assert_eq!(report["cycles"], 2);
    assert_eq!(report["scenes"], 12);
    let share = report["residuals"]["share_within_5cm_1frame"]
        .as_f64()
        .unwrap();
    assert!((0.0..=1.0).contains(&share));
    assert!(report["residuals"]["max_position_m"].as_f64().unwrap() < 1e-6);
    assert!(report["peak_memory_mib"].as_f64().unwrap() > 0.0);
    let summary: Value =
        serde_json::from_str(&std::fs::read_to_string(scenes.join("summary.json")).unwrap())
            .unwrap();
    assert_eq!(summary["scenes"].as_array().unwrap().len(), 12);
    assert_eq!(summary["info"]["characters"][2], "Max");
    // Same seed, same binary file.
    let again = dir.path().join("again");
    let mut args2 = args;
    args2[13] = again.to_str().unwrap();
    ok_json(&args2);
    assert_eq!(
        std::fs::read(scenes.join("scenes.bin")).unwrap(),
        std::fs::read(again.join("scenes.bin")).unwrap()
    );

    // One BVH per character, all of the scene's length.
    let bvh = dir.path().join("bvh");
    ok(&[
        "scene",
        "export",
        "--scenes",
        scenes.to_str().unwrap(),
        "--index",
        "3",
        "--format",
        "bvh",
        "--out",
        bvh.to_str().unwrap(),
    ]);
    let duration = summary["scenes"][3]["duration"].as_f64().unwrap();
    for name in ["Kim", "Lee", "Max"] {
        let m = skeleton::bvh::read_bvh(&bvh.join(format!("{name}.bvh")), &Default::default())
            .unwrap()
            .motion;
        assert_eq!(m.frame_count(), (duration * 30.0).floor() as usize + 1);
        assert_eq!(m.skeleton.len(), 31);
    }
    // One animated glTF with a skinned body per character.
    let glb = dir.path().join("scene.glb");
    let text = ok(&[
        "scene",
        "export",
        "--scenes",
        scenes.to_str().unwrap(),
        "--index",
        "3",
        "--format",
        "gltf",
        "--out",
        glb.to_str().unwrap(),
    ]);
    assert!(text.contains("3 characters"), "{text}");
    let (doc, buffers, _) = gltf::import(&glb).unwrap();
    assert_eq!(doc.skins().count(), 3);
    assert_eq!(doc.meshes().count(), 3);
    let anim = doc.animations().next().unwrap();
    // Every channel's keyframes cover the scene's frames.
    for ch in anim.channels() {
        let reader = ch.reader(|b| Some(&buffers[b.index()]));
        let times: Vec<f32> = reader.read_inputs().unwrap().collect();
        assert_eq!(times.len(), (duration * 30.0).floor() as usize + 1);
    }
    // Out of range index.
    let out = choreo(&[
        "scene",
        "export",
        "--scenes",
        scenes.to_str().unwrap(),
        "--index",
        "12",
        "--format",
        "bvh",
        "--out",
        bvh.to_str().unwrap(),
    ]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("the set has 12 scenes"));

    // Unknown verb: the error names the event, the field and the known verbs.
    let bad = dir.path().join("bad.json");
    std::fs::write(
        &bad,
        DUEL.replace(
            "\"verb\": \"punch\", \"active\": [\"Lee\"]",
            "\"verb\": \"slap\", \"active\": [\"Lee\"]",
        ),
    )
    .unwrap();
    let out = choreo(&[
        "scene",
        "generate",
        "--graph",
        bad.to_str().unwrap(),
        "--db",
        db.to_str().unwrap(),
        "--out",
        dir.path().join("x").to_str().unwrap(),
    ]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("event 'x2', field 'verb': unknown verb 'slap'"),
        "{err}"
    );
    assert!(err.contains("known verbs: block, duck"), "{err}");

    // A random fight of the requested size that validates against the full vocabulary.
    let random = dir.path().join("random.json");
    let text = ok(&[
        "scene",
        "random",
        "--actors",
        "20",
        "--events",
        "268",
        "--seed",
        "4",
        "--out",
        random.to_str().unwrap(),
    ]);
    assert!(text.contains("20 actors, 268 events"), "{text}");
    let g: Value = serde_json::from_str(&std::fs::read_to_string(&random).unwrap()).unwrap();
    assert_eq!(g["events"].as_object().unwrap().len(), 268);
    assert_eq!(g["characters"].as_array().unwrap().len(), 20);
    let steps: usize = g["sequences"]
        .as_object()
        .unwrap()
        .values()
        .map(|s| s.as_array().unwrap().len())
        .sum();
    let two = g["events"]
        .as_object()
        .unwrap()
        .values()
        .filter(|e| e.get("responsive").is_some())
        .count();
    assert_eq!(steps, 268 + two);
}
