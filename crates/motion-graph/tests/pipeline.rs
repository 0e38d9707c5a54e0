//! Database cache, shipped labels, motion graph, connecting paths and random walks on real CMU
//! data (small subsets of the shared data set, so the debug run stays fast).

use motion_graph::db::{CACHE_FILE, CacheStatus, DbOptions, MotionDb};
use motion_graph::graph::{GraphOptions, build_graph};
use motion_graph::labels::{Segment, load_labels, parse_labels, validate};
use motion_graph::paths::{PathOptions, build_path_table};
use motion_graph::synth::{assemble, is_branch, random_walk};
use motion_graph::{Ground2, MotionDb as Db};
use std::path::{Path, PathBuf};

const SUBSET: [&str; 3] = ["cmu/13_17", "cmu/135_04", "other/Boxing_Toes"];

fn data() -> PathBuf {
    skeleton::data::test_assets_dir()
}

fn labels_path() -> PathBuf {
    skeleton::data::workspace_root().join("assets/labels/cmu_fight.json")
}

fn subset_db() -> Db {
    MotionDb::build(
        &data(),
        &DbOptions {
            only: Some(SUBSET.iter().map(|s| s.to_string()).collect()),
            ..Default::default()
        },
    )
    .unwrap()
}

/// The shipped labels of the subset's trials.
fn subset_segments(db: &Db) -> Vec<Segment> {
    let path = labels_path();
    let mut file = parse_labels(&std::fs::read_to_string(&path).unwrap(), &path).unwrap();
    file.clips.retain(|e| SUBSET.contains(&e.trial.as_str()));
    validate(&file, Some(db), &path).unwrap()
}

#[test]
fn cache_is_reused_and_rebuilt_when_stale() {
    let dir = tempfile::tempdir().unwrap();
    let opts = DbOptions {
        only: Some(vec!["cmu/09_01".into(), "cmu/16_35".into()]),
        ..Default::default()
    };
    let (a, s1) = MotionDb::load_or_build(&data(), dir.path(), &opts).unwrap();
    assert_eq!(s1, CacheStatus::Built);
    let (b, s2) = MotionDb::load_or_build(&data(), dir.path(), &opts).unwrap();
    assert_eq!(s2, CacheStatus::Loaded);
    assert_eq!(a.total_frames(), b.total_frames());
    assert_eq!(a.clips[0].positions, b.clips[0].positions);
    // Another frame rate changes the checksum: rebuilt with other frame counts.
    let opts24 = DbOptions {
        fps: 24.0,
        ..opts.clone()
    };
    let (c, s3) = MotionDb::load_or_build(&data(), dir.path(), &opts24).unwrap();
    assert_eq!(s3, CacheStatus::Built);
    assert!(c.total_frames() < a.total_frames());
    // A cache of another format version is not read.
    let cache = dir.path().join(CACHE_FILE);
    let mut bytes = std::fs::read(&cache).unwrap();
    bytes[8] ^= 0xff;
    std::fs::write(&cache, &bytes).unwrap();
    let (_, s4) = MotionDb::load_or_build(&data(), dir.path(), &opts24).unwrap();
    assert_eq!(s4, CacheStatus::Built);
}

#[test]
fn database_is_canonical_metric_and_30_fps() {
    let db = subset_db();
    assert_eq!(db.clips.len(), 3);
    assert_eq!(db.skeleton.len(), 31);
    let key = db.key_joints().unwrap();
    for clip in &db.clips {
        // 120 fps CMU rows (first is the T-pose) and 100 fps Boxing_Toes, at 30 fps.
        let expected = ((clip.source_frames - clip.first_source_frame - 1) as f64 / clip.source_fps
            * 30.0)
            .floor() as usize
            + 1;
        assert_eq!(clip.frame_count(), expected, "{}", clip.trial);
        // Standing hips are about a metre above the floor.
        let j = db.joint_count();
        let mut h: Vec<f64> = (0..clip.frame_count())
            .map(|f| clip.position(f, key.hips, j).y)
            .collect();
        h.sort_by(f64::total_cmp);
        let median = h[h.len() / 2];
        assert!(
            (0.75..1.15).contains(&median),
            "{}: hips {median}",
            clip.trial
        );
        // Some frames have both feet down.
        assert!(clip.contacts.iter().any(|c| c[0] && c[1]), "{}", clip.trial);
    }
    let cmu = &db.clips[db.clip_index("cmu/13_17").unwrap()];
    assert_eq!(cmu.first_source_frame, 1, "the added T-pose row is dropped");
    assert!((cmu.source_fps - 120.0).abs() < 0.01);
    let bt = &db.clips[db.clip_index("other/Boxing_Toes").unwrap()];
    assert!((bt.source_fps - 100.0).abs() < 0.01);
}

#[test]
fn shipped_label_file_is_valid_for_the_whole_data_set() {
    let db = MotionDb::build(&data(), &DbOptions::default()).unwrap();
    let segments = load_labels(&labels_path(), &db).unwrap();
    let verbs: std::collections::BTreeSet<&str> =
        segments.iter().map(|s| s.verb.as_str()).collect();
    for v in [
        "punch",
        "kick",
        "block",
        "get-hit",
        "fall-down",
        "get-up",
        "walk",
        "run",
        "sword-strike",
    ] {
        assert!(verbs.contains(v), "no {v} clip");
    }
    for s in &segments {
        if let Some(k) = s.interaction {
            assert!(k >= s.first && k <= s.last, "{}", s.name);
        }
    }
}

#[test]
fn every_event_clip_has_paths_both_ways_or_is_reported_isolated() {
    let db = subset_db();
    let segments = subset_segments(&db);
    let graph = build_graph(&db, &segments, &GraphOptions::default());
    assert!(graph.stats.scc_frames > db.total_frames() / 2);
    let opts = PathOptions {
        max_paths: 20,
        ..Default::default()
    };
    let table = build_path_table(&db, &graph, &segments, &opts);
    let events: Vec<&Segment> = segments.iter().filter(|s| s.is_event()).collect();
    assert_eq!(table.events.len(), events.len());
    let mut connected = 0;
    for (k, e) in events.iter().enumerate() {
        let out = table
            .entries
            .iter()
            .any(|p| p.from as usize == k && !p.paths.is_empty());
        let inn = table
            .entries
            .iter()
            .any(|p| p.to as usize == k && !p.paths.is_empty());
        assert!(
            (out && inn) || table.isolated.contains(&e.name),
            "{} has out {out} in {inn} but is not reported isolated",
            e.name
        );
        assert!(!(out && inn && table.isolated.contains(&e.name)));
        connected += usize::from(out && inn);
    }
    assert!(
        connected * 2 > events.len(),
        "{connected} of {}",
        events.len()
    );
    // Hit, fall, lie, get up: the Boxing_Toes sequence is connected in order.
    let idx = |n: &str| table.events.iter().position(|e| e == n).unwrap();
    for (a, b) in [
        ("Boxing_Toes-get-hit-00", "Boxing_Toes-fall-down-00"),
        ("Boxing_Toes-fall-down-00", "Boxing_Toes-get-up-00"),
    ] {
        let entry = table.get(idx(a), idx(b)).unwrap();
        assert!(entry.paths[0].branches.is_empty(), "{a} -> {b} plays on");
    }
    // Fewest branches first, each within the time limit, at most max_paths.
    for entry in &table.entries {
        assert!(entry.paths.len() <= 20);
        for w in entry.paths.windows(2) {
            assert!(w[0].branches.len() <= w[1].branches.len());
        }
        for p in &entry.paths {
            assert!(p.duration(db.fps) <= 4.0 + 1e-9);
        }
    }
}

/// Heading of the root from forward kinematics of a pose.
fn fk_heading(db: &Db, pose: &skeleton::Pose) -> Ground2 {
    let world = skeleton::forward_kinematics(&db.skeleton, pose);
    Ground2::from_root(world[0].translation, world[0].rotation)
}

#[test]
fn stored_path_transform_and_duration_match_forward_kinematics() {
    let db = subset_db();
    let segments = subset_segments(&db);
    let graph = build_graph(&db, &segments, &GraphOptions::default());
    let table = build_path_table(
        &db,
        &graph,
        &segments,
        &PathOptions {
            max_paths: 10,
            ..Default::default()
        },
    );
    let mut checked = 0;
    let mut branched = 0;
    for entry in table.entries.iter().take(40) {
        let (_, end) = table.event_frames[entry.from as usize];
        let (start, _) = table.event_frames[entry.to as usize];
        for p in &entry.paths {
            let nodes = p.nodes(end as usize);
            assert_eq!(*nodes.last().unwrap(), start as usize);
            let motion = assemble(&db, &nodes, graph.options.window);
            assert_eq!(motion.frame_count(), p.steps as usize + 1);
            assert!((motion.duration() - p.duration(db.fps)).abs() < 1e-9);
            let first = fk_heading(&db, &motion.poses[0]);
            let last = fk_heading(&db, motion.poses.last().unwrap());
            let recomputed = first.relative(&last);
            assert!(
                recomputed.difference(&p.transform, 1.0) < 1e-6,
                "{:?} vs {:?}",
                recomputed,
                p.transform
            );
            checked += 1;
            branched += usize::from(!p.branches.is_empty());
        }
    }
    assert!(
        checked > 20 && branched > 5,
        "{checked} paths, {branched} with branches"
    );
}

#[test]
fn a_minute_of_random_walk_has_no_joint_jump_at_transitions() {
    // Stated threshold: no joint moves more than 0.2 m between two frames (6 m/s at 30 fps)
    // at a branch or in the blend window after it.
    const MAX_JUMP: f64 = 0.2;
    let db = subset_db();
    let segments = subset_segments(&db);
    let graph = build_graph(&db, &segments, &GraphOptions::default());
    let walk = random_walk(&graph, 60 * 30, 0.5, 7);
    assert_eq!(walk.nodes.len(), 1800);
    assert!(
        walk.branch_steps.len() >= 15,
        "{} branches",
        walk.branch_steps.len()
    );
    for w in walk.nodes.windows(2) {
        assert!(graph.in_graph[w[0]] && graph.in_graph[w[1]]);
    }
    let motion = assemble(&db, &walk.nodes, graph.options.window);
    let positions: Vec<Vec<glam::DVec3>> = motion
        .poses
        .iter()
        .map(|p| skeleton::joint_positions(&db.skeleton, p))
        .collect();
    let mut worst: f64 = 0.0;
    for &k in &walk.branch_steps {
        assert!(is_branch(&db, walk.nodes[k - 1], walk.nodes[k]));
        for s in k..(k + graph.options.window).min(positions.len()) {
            for (a, b) in positions[s - 1].iter().zip(&positions[s]) {
                worst = worst.max((*a - *b).length());
            }
        }
    }
    println!(
        "{} branches, largest joint jump at a transition {worst:.3} m",
        walk.branch_steps.len()
    );
    assert!(
        worst < MAX_JUMP,
        "largest jump at a transition {worst:.3} m"
    );
    // Seeded: the same seed gives the same walk.
    assert_eq!(random_walk(&graph, 300, 0.5, 7).nodes, walk.nodes[..300]);
}

#[test]
fn unknown_trials_and_late_frames_are_named() {
    let db = subset_db();
    let text = r#"{"format":"choreo-labels","version":1,"clips":[
      {"name":"x","trial":"cmu/99_99","first":10,"last":50,"verb":"walk","role":"single"},
      {"name":"y","trial":"cmu/13_17","first":10,"last":99999,"verb":"walk","role":"single"}]}"#;
    let file = parse_labels(text, Path::new("t.json")).unwrap();
    let err = validate(&file, Some(&db), Path::new("t.json"))
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("clips[0] \"x\": trial \"cmu/99_99\" is not in the database"),
        "{err}"
    );
    assert!(
        err.contains("clips[1] \"y\": last frame 99999 is past the trial's 4841 frames"),
        "{err}"
    );
}

#[test]
fn interaction_pairs_put_the_fist_on_the_target_at_the_synchronized_frame() {
    use motion_graph::interaction::{InteractionOptions, interaction_pairs};
    let trials = ["cmu/13_17", "cmu/135_05", "other/Boxing_Toes"];
    let db = MotionDb::build(
        &data(),
        &DbOptions {
            only: Some(trials.iter().map(|s| s.to_string()).collect()),
            ..Default::default()
        },
    )
    .unwrap();
    let path = labels_path();
    let mut file = parse_labels(&std::fs::read_to_string(&path).unwrap(), &path).unwrap();
    file.clips.retain(|e| trials.contains(&e.trial.as_str()));
    let segments = validate(&file, Some(&db), &path).unwrap();
    let opts = InteractionOptions::default();
    let pairs = interaction_pairs(&db, &segments, &opts);
    let by_name = |n: &str| segments.iter().find(|s| s.name == n).unwrap();
    let hits = pairs
        .iter()
        .filter(|p| by_name(&p.responsive).verb == "get-hit")
        .count();
    let blocks = pairs
        .iter()
        .filter(|p| by_name(&p.responsive).verb == "block")
        .count();
    let ducks = pairs
        .iter()
        .filter(|p| by_name(&p.responsive).verb == "duck")
        .count();
    assert!(
        hits >= 3 && blocks >= 3 && ducks >= 1,
        "{hits} hits, {blocks} blocks, {ducks} ducks"
    );
    let j = db.joint_count();
    for p in &pairs {
        let (a, r) = (by_name(&p.active), by_name(&p.responsive));
        let (ca, cr) = (&db.clips[a.clip], &db.clips[r.clip]);
        let (ka, kr) = (p.contact.active_frame, p.contact.responsive_frame);
        // World: the attacker's heading frame at its interaction frame is the origin.
        let world_from_active = ca.heading[ka].inverse();
        let world_from_resp = p.t_ar.compose(&cr.heading[kr].inverse());
        let fist = world_from_active.transform_point(ca.position(
            ka,
            db.skeleton.find(&p.contact.active_joint).unwrap(),
            j,
        ));
        let target = if p.contact.responsive_joint.ends_with("ForeArm") {
            let e = db.skeleton.find(&p.contact.responsive_joint).unwrap();
            let w = db
                .skeleton
                .find(if p.contact.responsive_joint.starts_with("Left") {
                    "LeftHand"
                } else {
                    "RightHand"
                })
                .unwrap();
            (cr.position(kr, e, j) + cr.position(kr, w, j)) * 0.5
        } else {
            cr.position(
                kr,
                db.skeleton.find(&p.contact.responsive_joint).unwrap(),
                j,
            )
        };
        let target = world_from_resp.transform_point(target);
        let d = (fist - target).length();
        if r.verb == "duck" {
            // The fist passes over the ducked head, within the margin but not touching.
            assert!(fist.y > target.y, "{} x {}", p.active, p.responsive);
            assert!(d > opts.contact_tolerance && d <= opts.miss_margin + 1e-9);
        } else {
            assert!(
                d <= opts.contact_tolerance + 1e-9,
                "{} x {}: {d}",
                p.active,
                p.responsive
            );
        }
        assert!((d - p.residual).abs() < 1e-9);
        // T_ra is the inverse placement, and the bodies stand apart.
        assert!(p.t_ar.compose(&p.t_ra).difference(&Ground2::IDENTITY, 1.0) < 1e-9);
        assert!(p.t_ar.x.hypot(p.t_ar.z) >= opts.min_root_distance);
    }
}

#[test]
fn kd_tree_search_finds_exactly_the_pairs_under_the_threshold() {
    use motion_graph::graph::{WindowIndex, window_features};
    let db = MotionDb::build(
        &data(),
        &DbOptions {
            only: Some(vec![
                "cmu/16_35".into(),
                "cmu/09_01".into(),
                "cmu/07_01".into(),
            ]),
            ..Default::default()
        },
    )
    .unwrap();
    let opts = GraphOptions::default();
    let features = window_features(&db, &opts).unwrap();
    let index = WindowIndex::new(&features).unwrap();
    for threshold in [0.004f32, 0.02, 0.1] {
        let mut fast: Vec<(u32, u32)> = index
            .pairs_within(&features, threshold, &|_, _| true)
            .into_iter()
            .map(|(i, j, _)| (i, j))
            .collect();
        fast.sort();
        let mut brute = Vec::new();
        for &i in &index.valid {
            for &j in &index.valid {
                if features.distance(i, j).unwrap() <= threshold {
                    brute.push((i as u32, j as u32));
                }
            }
        }
        brute.sort();
        assert!(brute.len() > index.valid.len(), "threshold {threshold}");
        assert_eq!(fast, brute, "threshold {threshold}");
    }
}
