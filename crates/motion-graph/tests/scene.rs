//! Candidate scenes end to end on a small subset of the shared CMU data: the event graph,
//! cascade, cycle sampling, editing and storage (issue 7).

use motion_graph::db::{DbOptions, MotionDb};
use motion_graph::event_graph::{EventGraph, parse_event_graph, validate};
use motion_graph::generate::{GenerateOptions, Generator};
use motion_graph::graph::{GraphOptions, MotionGraph, build_graph};
use motion_graph::interaction::{InteractionOptions, InteractionPair, interaction_pairs};
use motion_graph::labels::{Segment, parse_labels};
use motion_graph::paths::{PathOptions, PathTable, build_path_table};
use motion_graph::scene::SceneSet;
use std::collections::BTreeSet;
use std::path::Path;
use std::sync::OnceLock;

const TRIALS: [&str; 3] = ["cmu/13_17", "cmu/135_05", "other/Boxing_Toes"];

struct Data {
    db: MotionDb,
    segments: Vec<Segment>,
    graph: MotionGraph,
    paths: PathTable,
    pairs: Vec<InteractionPair>,
}

fn data() -> &'static Data {
    static DATA: OnceLock<Data> = OnceLock::new();
    DATA.get_or_init(|| {
        let db = MotionDb::build(
            &skeleton::data::test_assets_dir(),
            &DbOptions {
                only: Some(TRIALS.iter().map(|s| s.to_string()).collect()),
                ..Default::default()
            },
        )
        .unwrap();
        let path = skeleton::data::workspace_root().join("assets/labels/cmu_fight.json");
        let mut file = parse_labels(&std::fs::read_to_string(&path).unwrap(), &path).unwrap();
        file.clips.retain(|e| TRIALS.contains(&e.trial.as_str()));
        let segments = motion_graph::labels::validate(&file, Some(&db), &path).unwrap();
        let graph = build_graph(&db, &segments, &GraphOptions::default());
        let paths = build_path_table(
            &db,
            &graph,
            &segments,
            &PathOptions {
                max_paths: 60,
                ..Default::default()
            },
        );
        let pairs = interaction_pairs(&db, &segments, &InteractionOptions::default());
        Data {
            db,
            segments,
            graph,
            paths,
            pairs,
        }
    })
}

fn event_graph(text: &str) -> Result<EventGraph, String> {
    let d = data();
    let verbs: BTreeSet<String> = d.segments.iter().map(|s| s.verb.clone()).collect();
    let labels: BTreeSet<String> = d
        .segments
        .iter()
        .flat_map(|s| s.adverbs.iter().chain(&s.phrases).cloned())
        .collect();
    let p = Path::new("test.json");
    let file = parse_event_graph(text, p).map_err(|e| e.to_string())?;
    validate(&file, &verbs, &labels, p).map_err(|e| e.to_string())
}

fn generator<'a>(g: &'a EventGraph, count: usize, seed: u64) -> Result<Generator<'a>, String> {
    let d = data();
    Generator::new(
        &d.db,
        &d.segments,
        &d.graph,
        &d.paths,
        &d.pairs,
        g,
        GenerateOptions {
            count,
            samples_per_cycle: 400,
            seed,
            ..Default::default()
        },
    )
    .map_err(|e| e.to_string())
}

/// Three fighters in relay (Fig. 4.4's kind): A hits B, B hits C, C hits A. A's edge x1 → x3
/// is walked backwards in the one generalized cycle. Plus two back-to-back exchanges of A
/// and B (parallel edges, an ordinary cycle).
const RELAY: &str = r#"{
  "name": "relay",
  "characters": ["A", "B", "C"],
  "events": {
    "x1": {"verb": "punch", "active": ["A"], "responsive": ["B"]},
    "x2": {"verb": "punch", "active": ["B"], "responsive": ["C"]},
    "x3": {"verb": "punch", "active": ["C"], "responsive": ["A"]},
    "x4": {"verb": "punch", "active": ["A"], "responsive": ["C"]}
  },
  "sequences": {"A": ["x1", "x3", "x4"], "B": ["x1", "x2"], "C": ["x2", "x3", "x4"]}
}"#;

#[test]
fn generalized_cycles_close_within_the_reported_residual() {
    let g = event_graph(RELAY).unwrap();
    let sg = generator(&g, 4, 7).unwrap();
    assert_eq!(
        sg.cycles.len(),
        2,
        "{:?}",
        sg.preparation.cycle_descriptions
    );
    // One cycle uses a backward edge and changes character on the way.
    assert!(
        sg.cycles
            .iter()
            .any(|c| c.free.iter().chain(&c.shared).any(|s| !s.forward)),
        "{:?}",
        sg.preparation.cycle_descriptions
    );
    let set = sg.generate(&|| {}).unwrap();
    assert_eq!(set.scenes.len(), 4);
    for scene in &set.scenes {
        // Before editing, the realized tracks reproduce the sampled ξ of every cycle.
        let before = sg.cycle_sides(scene, false);
        for (k, sides) in before.iter().enumerate() {
            let sampled = scene.residuals.cycle_xi[k];
            assert!(
                (sides.xi() - sampled).abs() < 1e-6,
                "cycle {k}: {} vs {sampled}",
                sides.xi()
            );
        }
        // After editing, each cycle's product is the identity within the residuals.
        let after = sg.cycle_sides(scene, true);
        let r = &scene.residuals;
        for (k, sides) in after.iter().enumerate() {
            let (m, dt) = sides.mismatch();
            let len = (sg.cycles[k].free.len() + sg.cycles[k].shared.len()) as f64;
            let t = (m.x * m.x + m.z * m.z).sqrt();
            // Each interaction on the way adds at most its position error, and a facing
            // error turns the rest of the walk (lever arm of a few metres).
            let bound = len * (r.position + 10.0 * r.angle) + 1e-6;
            assert!(t <= bound, "cycle {k}: {t} m > {bound}");
            assert!(m.yaw.abs() <= len * r.angle + 1e-6);
            assert!(dt.abs() <= len * r.time + 1e-6, "cycle {k}: {dt} s");
        }
        assert!(r.position < 1e-6, "{}", r.position);
        assert!(r.angle < 1e-6, "{}", r.angle);
        for c in &scene.characters {
            for w in c.times.windows(2) {
                assert!(w[1] >= w[0], "time reverses for {}", c.name);
            }
        }
    }
}

#[test]
fn same_seed_same_scenes_and_the_set_round_trips() {
    let g = event_graph(RELAY).unwrap();
    let a = generator(&g, 3, 11).unwrap().generate(&|| {}).unwrap();
    let b = generator(&g, 3, 11).unwrap().generate(&|| {}).unwrap();
    assert_eq!(a, b);
    let c = generator(&g, 3, 12).unwrap().generate(&|| {}).unwrap();
    assert_ne!(a.scenes[0].characters, c.scenes[0].characters);
    let dir = tempfile::tempdir().unwrap();
    a.save(dir.path()).unwrap();
    let back = SceneSet::load(dir.path()).unwrap();
    // Frames, pieces and figures come back exactly; paths and times within half a grid step.
    assert_eq!(back.info, a.info);
    assert_eq!(back.scenes.len(), a.scenes.len());
    use motion_graph::scene::{ANGLE_QUANTUM, PATH_QUANTUM, TIME_QUANTUM};
    for (x, y) in back.scenes.iter().zip(&a.scenes) {
        assert_eq!(x.constraints, y.constraints);
        assert_eq!(x.energies, y.energies);
        assert_eq!(x.residuals, y.residuals);
        for (p, q) in x.characters.iter().zip(&y.characters) {
            assert_eq!(
                (&p.name, &p.nodes, &p.pieces),
                (&q.name, &q.nodes, &q.pieces)
            );
            assert_eq!(p.event_frames, q.event_frames);
            let close = |u: &[motion_graph::Ground2], v: &[motion_graph::Ground2], k: f64| {
                assert_eq!(u.len(), v.len());
                for (g, h) in u.iter().zip(v) {
                    assert!((g.x - h.x).abs() <= k * PATH_QUANTUM, "{g:?} {h:?}");
                    assert!((g.z - h.z).abs() <= k * PATH_QUANTUM, "{g:?} {h:?}");
                    let dy = motion_graph::ground::wrap_angle(g.yaw - h.yaw).abs();
                    assert!(dy <= k * ANGLE_QUANTUM, "{g:?} {h:?}");
                }
            };
            close(&p.original_path, &q.original_path, 0.5 + 1e-6);
            close(&p.root_path, &q.root_path, 1.0 + 1e-6);
            for (s, t) in p.times.iter().zip(&q.times) {
                assert!((s - t).abs() <= 0.5 * TIME_QUANTUM + 1e-12);
            }
        }
    }
    // A damaged file is refused with its name.
    let bin = dir.path().join(motion_graph::scene::SCENES_FILE);
    let mut bytes = std::fs::read(&bin).unwrap();
    let last = bytes.len() - 1;
    bytes[last] ^= 0x55;
    std::fs::write(&bin, &bytes).unwrap();
    let err = SceneSet::load(dir.path()).unwrap_err().to_string();
    assert!(
        err.contains("scenes.bin") && err.contains("checksum"),
        "{err}"
    );
}

#[test]
fn scene_motions_span_the_scene_and_put_the_fist_near_the_target() {
    let g = event_graph(RELAY).unwrap();
    let set = generator(&g, 2, 3).unwrap().generate(&|| {}).unwrap();
    let d = data();
    for scene in &set.scenes {
        let motions = scene.motions(&d.db, 30.0).unwrap();
        let frames = (scene.duration * 30.0).floor() as usize + 1;
        assert_eq!(motions.len(), 3);
        for m in &motions {
            assert_eq!(m.frame_count(), frames);
            // No one floats: the feet stay near the floor.
            let lowest = m
                .poses
                .iter()
                .map(|p| {
                    skeleton::joint_positions(&m.skeleton, p)
                        .iter()
                        .map(|x| x.y)
                        .fold(f64::INFINITY, f64::min)
                })
                .fold(f64::NEG_INFINITY, f64::max);
            assert!(lowest < 0.35, "a body is {lowest} m off the floor");
        }
        for (c, dist) in scene.constraints.iter().zip(&scene.residuals.contact) {
            let pair_gap = d
                .pairs
                .iter()
                .filter(|p| p.t_ar == c.t_ar)
                .map(|p| p.residual)
                .fold(f64::INFINITY, f64::min);
            assert!(
                *dist < pair_gap + 0.25,
                "contact {dist} m, pair gap {pair_gap} m"
            );
        }
    }
}

#[test]
fn poses_at_the_contact_times_equal_the_whole_placed_tracks() {
    use motion_graph::scene::{checked_nodes, placed_poses, placed_sample_at, sample_at};
    let g = event_graph(RELAY).unwrap();
    let set = generator(&g, 2, 5).unwrap().generate(&|| {}).unwrap();
    let d = data();
    let mut compared = 0;
    for scene in &set.scenes {
        for (c, t) in scene.characters.iter().enumerate() {
            let whole = placed_poses(&d.db, t, scene.index).unwrap();
            let nodes = checked_nodes(&d.db, t, scene.index).unwrap();
            let frames = motion_graph::synth::headings(&d.db, &nodes);
            // Every constraint time, the ends, just outside them and a few in between
            // (mid-blend after branches included).
            let (t0, t1) = (t.times[0], *t.times.last().unwrap());
            let mut times: Vec<f64> = scene
                .constraints
                .iter()
                .filter_map(|x| {
                    scene.characters[x.active]
                        .times
                        .get(x.active_frame as usize)
                })
                .copied()
                .collect();
            times.extend([t0 - 1.0, t0, t1, t1 + 1.0]);
            times.extend((0..97).map(|k| t0 + (t1 - t0) * k as f64 / 96.0 + 0.003));
            for &time in &times {
                let a = placed_sample_at(&d.db, t, &nodes, &frames, time).unwrap();
                let b = sample_at(&whole, &t.times, time);
                assert_eq!(a, b, "scene {} character {c} at {time} s", scene.index);
                compared += 1;
            }
        }
    }
    assert!(compared > 500);
}

#[test]
fn infeasible_graphs_name_the_event_or_cycle() {
    // A response no pair has.
    let text = RELAY.replace(
        r#""x2": {"verb": "punch", "active": ["B"], "responsive": ["C"]}"#,
        r#""x2": {"verb": "punch", "active": ["B"], "responsive": ["C"], "response": "fall-down"}"#,
    );
    let g = event_graph(&text).unwrap();
    let err = generator(&g, 1, 1).err().unwrap();
    assert!(err.contains("event x2 (punch: B → C)"), "{err}");
    assert!(err.contains("with a 'fall-down' response"), "{err}");
    // Unknown verb: the message lists the verbs of the data.
    let err = event_graph(&RELAY.replace(
        "\"punch\", \"active\": [\"C\"]",
        "\"slap\", \"active\": [\"C\"]",
    ))
    .unwrap_err();
    assert!(
        err.contains("event 'x3', field 'verb': unknown verb 'slap'"),
        "{err}"
    );
    assert!(
        err.contains("block, duck, fall-down, get-hit, get-up, idle, punch"),
        "{err}"
    );
    // A cycle that must run backwards in time.
    let err =
        event_graph(&RELAY.replace(r#""A": ["x1", "x3", "x4"]"#, r#""A": ["x3", "x1", "x4"]"#))
            .unwrap_err();
    assert!(err.contains("impossible cycle"), "{err}");
}
