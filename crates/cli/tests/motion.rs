//! `choreo motion build / stats / walk / annotate` end to end on a few CMU trials.

mod common;
use common::{choreo, ok};

use serde_json::Value;
use std::path::PathBuf;

const TRIALS: [&str; 2] = ["cmu/13_17", "other/Boxing_Toes"];

/// The shipped labels restricted to `TRIALS`.
fn subset_labels(dir: &std::path::Path) -> PathBuf {
    let shipped = skeleton::data::workspace_root().join("assets/labels/cmu_fight.json");
    let mut v: Value = serde_json::from_str(&std::fs::read_to_string(shipped).unwrap()).unwrap();
    let clips = v["clips"].as_array_mut().unwrap();
    clips.retain(|c| TRIALS.contains(&c["trial"].as_str().unwrap()));
    let path = dir.join("labels.json");
    std::fs::write(&path, serde_json::to_string(&v).unwrap()).unwrap();
    path
}

#[test]
fn build_stats_and_walk() {
    let dir = tempfile::tempdir().unwrap();
    let labels = subset_labels(dir.path());
    let out = dir.path().join("db");
    let data = skeleton::data::test_assets_dir();
    let args = [
        "motion",
        "build",
        "--data",
        data.to_str().unwrap(),
        "--only",
        "cmu/13_17,other/Boxing_Toes",
        "--labels",
        labels.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--json",
    ];
    let report: Value = serde_json::from_str(&ok(&args)).unwrap();
    assert_eq!(report["trials"], 2);
    // 4840 rows at 120 fps and 3070 at 100 fps, at 30 fps.
    assert_eq!(report["frames"], 1210 + 921);
    assert!(report["clips_per_verb"]["punch"].as_u64().unwrap() >= 10);
    assert_eq!(report["clips_per_verb"]["get-hit"], 1);
    assert!(report["graph_nodes"].as_u64().unwrap() > 1000);
    assert!(report["path_count"].as_u64().unwrap() > 0);
    assert!(report["interaction_pairs"].as_u64().unwrap() > 0);
    assert!(report["peak_memory_mib"].as_f64().unwrap() > 0.0);
    assert_eq!(report["cached"].as_array().unwrap().len(), 0);
    // Second run: everything from the caches, same figures.
    let again: Value = serde_json::from_str(&ok(&args)).unwrap();
    assert_eq!(again["cached"].as_array().unwrap().len(), 3);
    assert_eq!(again["path_count"], report["path_count"]);

    let stats: Value =
        serde_json::from_str(&ok(&["motion", "stats", out.to_str().unwrap(), "--json"])).unwrap();
    assert_eq!(stats["frames"], report["frames"]);
    assert_eq!(stats["path_count"], report["path_count"]);

    let bvh = dir.path().join("walk.bvh");
    let text = ok(&[
        "motion",
        "walk",
        out.to_str().unwrap(),
        "--seconds",
        "10",
        "--seed",
        "3",
        "--out",
        bvh.to_str().unwrap(),
    ]);
    assert!(text.contains("300 frames"), "{text}");
    let motion = skeleton::bvh::read_bvh(&bvh, &Default::default())
        .unwrap()
        .motion;
    assert_eq!(motion.frame_count(), 300);
    assert_eq!(motion.skeleton.len(), 31);
}

#[test]
fn annotate_writes_proposals_and_a_timeline() {
    let dir = tempfile::tempdir().unwrap();
    let data = skeleton::data::test_assets_dir();
    let shipped = skeleton::data::workspace_root().join("assets/labels/cmu_fight.json");
    ok(&[
        "motion",
        "annotate",
        "other/Boxing_Toes",
        "--data",
        data.to_str().unwrap(),
        "--labels",
        shipped.to_str().unwrap(),
        "--out",
        dir.path().to_str().unwrap(),
    ]);
    let json: Value = serde_json::from_str(
        &std::fs::read_to_string(dir.path().join("other_Boxing_Toes.proposal.json")).unwrap(),
    )
    .unwrap();
    let verbs: Vec<&str> = json["clips"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c["verb"].as_str().unwrap())
        .collect();
    assert!(
        verbs.contains(&"punch") && verbs.contains(&"fall-down"),
        "{verbs:?}"
    );
    let png = image::open(dir.path().join("other_Boxing_Toes.timeline.png")).unwrap();
    assert_eq!(png.width(), 921 * 2);
}

#[test]
fn a_bad_label_file_names_the_entry() {
    let dir = tempfile::tempdir().unwrap();
    let labels = dir.path().join("bad.json");
    std::fs::write(
        &labels,
        r#"{"format":"choreo-labels","version":1,"clips":[
        {"name":"p","trial":"cmu/13_17","first":100,"last":200,"verb":"punch","role":"active"}]}"#,
    )
    .unwrap();
    let data = skeleton::data::test_assets_dir();
    let out = choreo(&[
        "motion",
        "build",
        "--data",
        data.to_str().unwrap(),
        "--only",
        "cmu/13_17",
        "--labels",
        labels.to_str().unwrap(),
        "--out",
        dir.path().join("db").to_str().unwrap(),
    ]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("clips[0] \"p\": verb \"punch\" needs an interaction frame"),
        "{err}"
    );
}
