//! `choreo scene rank / plot / replace / partner / constrain` on scenes generated from a few
//! CMU trials.

mod common;
use common::{choreo, ok, ok_json};

use motion_graph::editing::{Interaction, constraint_residuals};
use motion_graph::ground::wrap_angle;
use motion_graph::scene::{CandidateScene, PieceKind, SceneConstraint, SceneSet};
use serde_json::Value;
use std::path::{Path, PathBuf};

/// What storing a scene on the scenes.bin grids (format 3) may add to residuals read back from
/// it: half a grid step per coordinate of each of two characters, turned through the relative
/// transform.
const STORED_POSITION: f64 = 4.0 * motion_graph::scene::PATH_QUANTUM;
const STORED_ANGLE: f64 = 4.0 * motion_graph::scene::ANGLE_QUANTUM;
const STORED_TIME: f64 = 2.0 * motion_graph::scene::TIME_QUANTUM;

const TRIALS: [&str; 3] = ["cmu/13_17", "cmu/135_05", "other/Boxing_Toes"];

const DUEL: &str = r#"{
  "name": "duel",
  "characters": ["Kim", "Lee", "Max"],
  "events": {
    "x1": {"verb": "punch", "active": ["Kim"], "responsive": ["Lee"]},
    "x2": {"verb": "punch", "active": ["Lee"], "responsive": ["Kim"]},
    "x3": {"verb": "punch", "active": ["Kim"], "responsive": ["Lee"]}
  },
  "sequences": {"Kim": ["x1", "x2", "x3"], "Lee": ["x1", "x2", "x3"], "Max": []}
}"#;

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// Builds a small motion directory and 16 scenes; returns the scene directory.
fn scenes(dir: &Path) -> PathBuf {
    let shipped = common::repo().join("assets/labels/cmu_fight.json");
    let mut v: Value = serde_json::from_str(&std::fs::read_to_string(shipped).unwrap()).unwrap();
    v["clips"]
        .as_array_mut()
        .unwrap()
        .retain(|c| TRIALS.contains(&c["trial"].as_str().unwrap()));
    let labels = dir.join("labels.json");
    std::fs::write(&labels, serde_json::to_string(&v).unwrap()).unwrap();
    let db = dir.join("db");
    let data = common::assets();
    ok(&[
        "motion",
        "build",
        "--data",
        s(&data),
        "--only",
        &TRIALS.join(","),
        "--labels",
        s(&labels),
        "--max-branches",
        "4",
        "--out",
        s(&db),
    ]);
    let graph = dir.join("duel.json");
    std::fs::write(&graph, DUEL).unwrap();
    let out = dir.join("scenes");
    ok(&[
        "scene",
        "generate",
        "--graph",
        s(&graph),
        "--db",
        s(&db),
        "--count",
        "16",
        "--samples-per-cycle",
        "300",
        "--seed",
        "3",
        "--out",
        s(&out),
        "--json",
    ]);
    out
}

fn totals(v: &Value) -> Vec<f64> {
    v["top"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["plausibility"]["total"].as_f64().unwrap())
        .collect()
}

#[test]
fn rank_plot_replace_partner_constrain() {
    let dir = tempfile::tempdir().unwrap();
    let sc = scenes(dir.path());
    let rank = |extra: &[&str]| {
        let mut a = vec!["scene", "rank", "--scenes", s(&sc), "--json"];
        a.extend_from_slice(extra);
        ok_json(&a)
    };
    // Quality only: ascending penalty, the whole set when --top is large.
    let q = rank(&["--method", "quality", "--top", "16"]);
    let t = totals(&q);
    assert_eq!(t.len(), 16);
    assert!(t.windows(2).all(|w| w[0] <= w[1]), "{t:?}");
    // Re-ranking with other weights: collision and diversity ignored.
    let w = dir.path().join("w.json");
    std::fs::write(&w, r#"{"collision": 0, "diversity": 0}"#).unwrap();
    let q0 = rank(&["--method", "quality", "--top", "16", "--weights", s(&w)]);
    for r in q0["top"].as_array().unwrap() {
        let p = &r["plausibility"];
        assert_eq!(p["collision"].as_f64().unwrap(), 0.0);
        let sum = p["deform"].as_f64().unwrap() + p["residual"].as_f64().unwrap();
        assert!((p["total"].as_f64().unwrap() - sum).abs() < 1e-12);
    }
    // DivRank and VisualRank: top k distinct scenes, scores non-increasing, coverage counted.
    for m in ["divrank", "visualrank", "divrank-cumulative"] {
        let v = rank(&["--method", m, "--top", "5", "--clusters", "4"]);
        let ids: Vec<u64> = v["ranked"]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_u64().unwrap())
            .collect();
        let mut d = ids.clone();
        d.sort();
        d.dedup();
        assert_eq!(d.len(), 5, "{m}: {ids:?}");
        let sc: Vec<f64> = v["top"]
            .as_array()
            .unwrap()
            .iter()
            .map(|r| r["score"].as_f64().unwrap())
            .collect();
        assert!(sc.windows(2).all(|w| w[0] >= w[1]), "{m}: {sc:?}");
        let hit = v["coverage"]["clusters_hit"].as_u64().unwrap();
        assert!((1..=4).contains(&hit));
    }
    // A bad weights file names itself and the line.
    std::fs::write(&w, "{\n  \"colision\": 1\n}").unwrap();
    let out = choreo(&["scene", "rank", "--scenes", s(&sc), "--weights", s(&w)]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success() && err.contains("w.json") && err.contains("line 2"),
        "{err}"
    );

    // The MDS picture: three panels.
    let png = dir.path().join("mds.png");
    let v = ok_json(&[
        "scene",
        "plot",
        "--scenes",
        s(&sc),
        "--out",
        s(&png),
        "--top",
        "5",
        "--clusters",
        "4",
        "--json",
    ]);
    assert_eq!(v["methods"].as_array().unwrap().len(), 4);
    let img = image::open(&png).unwrap();
    assert_eq!((img.width(), img.height()), (4 * 360, 360));

    // Action replacement: the DP agrees with brute force; alternatives sorted by E_connect.
    let v = ok_json(&[
        "scene",
        "replace",
        "--scenes",
        s(&sc),
        "--index",
        "0",
        "--event",
        "x2",
        "--check",
        "--json",
    ]);
    assert_eq!(v["check"]["equal"], true, "{v}");
    let e: Vec<f64> = v["best"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["e_connect"].as_f64().unwrap())
        .collect();
    assert!(!e.is_empty() && e.windows(2).all(|w| w[0] <= w[1]), "{e:?}");
    replace_writes_the_dp_choice(dir.path(), &sc);
    let out = choreo(&[
        "scene",
        "replace",
        "--scenes",
        s(&sc),
        "--index",
        "0",
        "--event",
        "nope",
    ]);
    assert!(String::from_utf8_lossy(&out.stderr).contains("x1, x2, x3"));

    // Partner changing lists crossings for the event's pair (possibly none), as JSON.
    let v = ok_json(&[
        "scene",
        "partner",
        "--scenes",
        s(&sc),
        "--index",
        "0",
        "--event",
        "x1",
        "--json",
    ]);
    assert!(v["crossings"].is_array() && v["pairs_with_same_verbs"].as_u64().unwrap() >= 1);

    // A drag handle: Kim moves towards the target, interactions stay satisfied.
    let v = ok_json(&[
        "scene",
        "constrain",
        "--scenes",
        s(&sc),
        "--index",
        "0",
        "--character",
        "Kim",
        "--time",
        "1.0",
        "--position",
        "0.5,0.5",
        "--json",
    ]);
    let before = ((v["before"]["x"].as_f64().unwrap() - 0.5).powi(2)
        + (v["before"]["z"].as_f64().unwrap() - 0.5).powi(2))
    .sqrt();
    let after = v["distance_to_target_m"].as_f64().unwrap();
    assert!(after < before || before < 1e-6, "{before} → {after}");
    assert!(
        v["interaction_position_residual_m"].as_f64().unwrap() < 0.05,
        "{v}"
    );

    // A stiff handle written out: the target is met and every interaction kept to 1e-6.
    let cdir = dir.path().join("constrained");
    let v = ok_json(&[
        "scene",
        "constrain",
        "--scenes",
        s(&sc),
        "--index",
        "0",
        "--character",
        "Kim",
        "--time",
        "1.0",
        "--position",
        "0.5,0.5",
        "--facing",
        "30",
        "--weight",
        "1e6",
        "--out",
        s(&cdir),
        "--json",
    ]);
    let frame = v["frame"].as_u64().unwrap() as usize;
    let set = SceneSet::load(&cdir).unwrap();
    let kim = &set.scenes[0].characters[0];
    let g = kim.root_path[frame];
    assert!(
        ((g.x - 0.5).powi(2) + (g.z - 0.5).powi(2)).sqrt() < 1e-6 + STORED_POSITION,
        "{g:?}"
    );
    assert!(
        (wrap_angle(g.yaw - 30f64.to_radians())).abs() < 1e-6 + STORED_ANGLE,
        "{g:?}"
    );
    let scene = &set.scenes[0];
    let (p, a) = constraint_residuals(
        &scene
            .characters
            .iter()
            .map(|c| c.root_path.clone())
            .collect::<Vec<_>>(),
        &interactions(scene),
    );
    assert!(
        p < 1e-6 + STORED_POSITION && a < 1e-6 + STORED_ANGLE,
        "{p} {a}"
    );
    export_bvh(dir.path(), &cdir, 0);
}

fn interactions(scene: &CandidateScene) -> Vec<Interaction> {
    scene
        .constraints
        .iter()
        .map(SceneConstraint::interaction)
        .collect()
}

/// `scene export` reads the written set: one BVH per character with the scene's frame count.
fn export_bvh(dir: &Path, set_dir: &Path, index: usize) {
    let out = dir.join(format!(
        "bvh_{}",
        set_dir.file_name().unwrap().to_str().unwrap()
    ));
    ok(&[
        "scene",
        "export",
        "--scenes",
        s(set_dir),
        "--index",
        &index.to_string(),
        "--format",
        "bvh",
        "--fps",
        "30",
        "--out",
        s(&out),
    ]);
    let set = SceneSet::load(set_dir).unwrap();
    let (t0, t1) = set.scenes[index].time_span();
    let frames = ((t1 - t0) * 30.0).floor() as usize + 1;
    for c in &set.scenes[index].characters {
        let text = std::fs::read_to_string(out.join(format!("{}.bvh", c.name))).unwrap();
        assert!(text.contains(&format!("Frames: {frames}")), "{}", c.name);
    }
}

/// `scene replace --out`: the written scene plays the alternative the DP connected, through
/// the connecting paths it chose, with every interaction met again; the other scenes are kept.
fn replace_writes_the_dp_choice(dir: &Path, sc: &Path) {
    let out = dir.join("replaced");
    let v = ok_json(&[
        "scene",
        "replace",
        "--scenes",
        s(sc),
        "--index",
        "0",
        "--event",
        "x2",
        "--out",
        s(&out),
        "--json",
    ]);
    let pick = v["written"]["choice"].as_u64().unwrap() as usize;
    let row = &v["best"][pick];
    let clips: Vec<&str> = row["clips"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c.as_str().unwrap())
        .collect();
    assert_eq!(row["is_current"], false, "{v}");
    let paths: Vec<u64> = row["paths"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_u64().unwrap())
        .collect();
    let before = SceneSet::load(sc).unwrap();
    let after = SceneSet::load(&out).unwrap();
    assert_eq!(after.scenes.len(), before.scenes.len());
    assert_eq!(after.scenes[1], before.scenes[1]);
    let scene = &after.scenes[0];
    let k = scene.constraints.iter().find(|k| k.event == 1).unwrap();
    // Slots in DP order: active in, responsive in, responsive out, active out.
    let slots = [
        (k.active, true, paths[0]),
        (k.responsive, true, paths[1]),
        (k.responsive, false, paths[2]),
        (k.active, false, paths[3]),
    ];
    for (c, want) in [(k.active, clips[0]), (k.responsive, clips[1])] {
        let ch = &scene.characters[c];
        let i = ch
            .pieces
            .iter()
            .position(|p| matches!(&p.kind, PieceKind::EventClip { event: 1, .. }))
            .unwrap();
        let PieceKind::EventClip { segment, .. } = &ch.pieces[i].kind else {
            unreachable!()
        };
        assert_eq!(segment, want);
        // The key frame of x2 lies in the new clip; x1 and x3 clips are kept.
        let key = ch.event_frames.iter().find(|f| f.0 == 1).unwrap().1;
        let p = &ch.pieces[i];
        assert!(key >= p.start && key < p.start + p.len);
        for (sc_c, incoming, idx) in slots {
            if sc_c != c {
                continue;
            }
            let j = if incoming { i - 1 } else { i + 1 };
            if let PieceKind::ConnectingPath { from, to, path } = &ch.pieces[j].kind {
                assert_eq!(*path as u64, idx, "{from} → {to}");
                assert_eq!(if incoming { to } else { from }, want);
            }
        }
    }
    assert!(
        scene.residuals.position < 1e-6 && scene.residuals.angle < 1e-6,
        "{:?}",
        scene.residuals
    );
    let (p, a) = constraint_residuals(
        &scene
            .characters
            .iter()
            .map(|c| c.root_path.clone())
            .collect::<Vec<_>>(),
        &interactions(scene),
    );
    assert!(
        p < 1e-6 + STORED_POSITION && a < 1e-6 + STORED_ANGLE,
        "{p} {a}"
    );
    // Synchronized: both characters reach each interaction frame at the same time.
    for k in &scene.constraints {
        let ta = scene.characters[k.active].times[k.active_frame as usize];
        let tr = scene.characters[k.responsive].times[k.responsive_frame as usize];
        assert!(
            (ta - tr).abs() < 1e-6 + STORED_TIME,
            "event {}: {ta} vs {tr}",
            k.event
        );
    }
    export_bvh(dir, &out, 0);
}
