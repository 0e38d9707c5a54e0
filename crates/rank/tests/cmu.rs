//! Relational features and the affinity matrix on the shared CMU capture.

use motion_graph::{CacheStatus, DbOptions, MotionDb};
use rank::affinity::{EventClip, database_features, load_or_build};
use rank::features::feature_index;

fn db() -> MotionDb {
    let opts = DbOptions {
        only: Some(vec![
            "cmu/09_01".into(),
            "cmu/07_01".into(),
            "cmu/135_04".into(),
        ]),
        ..Default::default()
    };
    MotionDb::build(&skeleton::data::test_assets_dir(), &opts).unwrap()
}

fn frac(bits: &[u64], name: &str) -> f64 {
    let i = feature_index(name).unwrap();
    bits.iter().filter(|b| *b >> i & 1 == 1).count() as f64 / bits.len() as f64
}

#[test]
fn features_and_affinity_on_cmu_trials() {
    let db = db();
    let feats = database_features(&db).unwrap();
    let run = db.clip_index("cmu/09_01").unwrap();
    let walk = db.clip_index("cmu/07_01").unwrap();
    let kick = db.clip_index("cmu/135_04").unwrap();
    for (c, f) in feats.iter().enumerate() {
        assert_eq!(f.len(), db.clips[c].frame_count());
        assert!(f.iter().all(|b| b >> 39 == 0));
    }
    // Running (about 3 m/s) keeps the root fast; the torso stays upright in all three.
    assert!(
        frac(&feats[run], "rootFast") > 0.9,
        "{}",
        frac(&feats[run], "rootFast")
    );
    for c in [run, walk, kick] {
        assert!(frac(&feats[c], "spineHorizontal") < 0.05);
    }
    // Two stretches of the walk are closer to each other than to the kicking trial.
    let ev = |name: &str, clip: usize, first: usize, last: usize| EventClip {
        name: name.into(),
        clip,
        first,
        last,
    };
    let kick_frames = db.clips[kick].frame_count();
    let events = vec![
        ev("walk a", walk, 0, 29),
        ev("walk b", walk, 30, 59),
        ev("kick", kick, kick_frames / 3, kick_frames / 3 + 40),
    ];
    let dir = tempfile::tempdir().unwrap();
    let (a, status) = load_or_build(&db, &events, dir.path()).unwrap();
    assert_eq!(status, CacheStatus::Built);
    let d = |i: usize, j: usize| a.d[i * 3 + j];
    assert!(d(0, 1) < d(0, 2) && d(0, 1) < d(1, 2), "{:?}", a.d);
    assert_eq!(d(0, 1), d(1, 0));
    let (b, status) = load_or_build(&db, &events, dir.path()).unwrap();
    assert_eq!(status, CacheStatus::Loaded);
    assert_eq!(a.d, b.d);
    let (_, status) = load_or_build(&db, &events[..2], dir.path()).unwrap();
    assert_eq!(status, CacheStatus::Built);
}
