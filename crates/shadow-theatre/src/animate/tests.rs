use super::*;
use crate::energy::EnergyWeights;
use crate::morph::{SequenceFrame, Triangulation};
use glam::DVec2;
use shadow_raster::cpu::CpuBackend;
use shadow_raster::stage::Stage;
use shadow_raster::target::PlacementOptions;

/// A 2×1 grid of a rectangle (x 8..40, y 4..60 of a 48² image) moving right by `shift(i)` px.
fn rectangle_sequence(frames: usize, shift: impl Fn(usize) -> f64) -> TargetSequence {
    let rest = vec![
        DVec2::new(8.0, 4.0),
        DVec2::new(40.0, 4.0),
        DVec2::new(40.0, 60.0),
        DVec2::new(8.0, 60.0),
    ];
    // Positive (b − a) × (c − a) with y down.
    let triangles = vec![[0, 2, 1], [0, 3, 2]];
    TargetSequence {
        format: crate::morph::sequence::FORMAT.to_owned(),
        version: crate::morph::sequence::VERSION,
        width: 64,
        height: 64,
        fps: 10.0,
        source: "test".to_owned(),
        triangulation: Triangulation {
            vertices: rest.clone(),
            triangles,
        },
        handles: Vec::new(),
        frames: (0..frames)
            .map(|i| SequenceFrame {
                index: i,
                time: i as f64 / 10.0,
                mask: format!("frame_{i:03}.png"),
                vertices: rest
                    .iter()
                    .map(|v| *v + DVec2::new(shift(i), 0.0))
                    .collect(),
            })
            .collect(),
    }
}

fn small_stage() -> Stage {
    let mut stage = Stage::default();
    stage.screen.resolution = [96, 96];
    stage
}

fn placement(stage: &Stage, seq: &TargetSequence) -> Placement {
    let options = PlacementOptions {
        height_m: 2.0,
        center_x_m: 0.0,
    };
    Placement::standing_on_floor(&seq.frame_mask(0), stage, &options).unwrap()
}

#[test]
fn cone_coordinates_round_trip_and_follow_a_shifted_frame() {
    let stage = small_stage();
    let seq = rectangle_sequence(2, |i| 6.0 * i as f64);
    let place = placement(&stage, &seq);
    let cone = GeneralizedCone::new(&stage, &seq, place);
    let px_w = f64::from(stage.screen.width) / 96.0;
    // Inside the shape's cone, and outside it (a point whose shadow misses the rectangle).
    for p in [DVec3::new(0.1, 1.2, 2.0), DVec3::new(1.7, 0.3, 0.5)] {
        let c = cone.coordinates(0, p).unwrap();
        let back = cone.position(0, &c).unwrap();
        assert!(back.distance(p) < 1e-9, "{p} → {back}");
        // Frame 1 is frame 0 moved 6 source px right: 6·scale screen px, and the point moves by
        // its depth fraction of that (similar triangles from the light).
        let moved = cone.position(1, &c).unwrap();
        let expected = 6.0 * place.scale * px_w * c.depth;
        assert!((moved.x - p.x - expected).abs() < 1e-9, "{}", moved.x - p.x);
        assert!((moved.y - p.y).abs() < 1e-9 && (moved.z - p.z).abs() < 1e-9);
        assert!(c.depth > 0.0 && c.depth < 1.0);
    }
    // Behind the screen casts nothing.
    assert!(cone.coordinates(0, DVec3::new(0.0, 1.0, -2.0)).is_none());
}

#[test]
fn animation_carries_the_actor_with_a_moving_target_and_keeps_its_feet() {
    let path = skeleton::data::test_assets_dir().join("body/makehuman_cmu_mb.glb");
    let body = skeleton::mesh::load_gltf(&path).unwrap();
    let lod = shadow_raster::decimate(&body, 1200).unwrap();
    let stage = small_stage();
    // The rectangle slides 4 source px per frame; frame 1 is the representative.
    let seq = rectangle_sequence(3, |i| 4.0 * i as f64);
    let place = placement(&stage, &seq);
    let targets = placed_targets(&seq, &place, stage.screen.resolution);
    let problem = Problem::new(
        &stage,
        &body,
        &lod,
        &targets[1],
        EnergyWeights::default(),
        &[],
    )
    .unwrap();
    let opts = AnimateOptions {
        representative: 1,
        solve: SolveOptions {
            actors: Some(1),
            trials: 1,
            generations: 12,
            refine: false,
            casting: None,
            ..SolveOptions::default()
        },
        frame_generations: 6,
        ..AnimateOptions::default()
    };
    let mut backend = CpuBackend::with_threads(1).unwrap();
    let anim = animate(&problem, &seq, place, &mut backend, &opts, &mut |_| {}).unwrap();
    assert_eq!(anim.frames.len(), 3);
    assert_eq!(
        anim.frames.iter().map(|f| f.index).collect::<Vec<_>>(),
        vec![0, 1, 2]
    );
    // IK to the carried joints moves the root with the shape: right on later frames, left on
    // earlier ones, by about the shift scaled to the actor's depth.
    let x = |f: usize| anim.frames[f].initial_params[0];
    let c = GeneralizedCone::new(&stage, &seq, place);
    let root = anim.frames[1].evaluation.actors[0].world_from_joint[0].translation;
    let depth = c.coordinates(1, root).unwrap().depth;
    let step = 4.0 * place.scale * f64::from(stage.screen.width) / 96.0 * depth;
    for (from, to) in [(1, 2), (1, 0)] {
        let moved = x(to) - anim.frames[from].params[0];
        let want = step * (to as f64 - from as f64);
        assert!(
            (moved - want).abs() < 0.5 * step,
            "{from}→{to}: {moved} vs {want}"
        );
    }
    for f in &anim.frames {
        assert!(f.evaluation.terms.iou > 0.0);
        assert!(
            f.ik_error < 0.1,
            "frame {}: IK error {}",
            f.index,
            f.ik_error
        );
    }
    let contacts = Contacts::of(
        &anim.frames[1].evaluation.actors,
        &problem.space.foot_joints(),
    );
    // Eq. 3.11 keeps grounded feet near where they were.
    assert!(anim.max_contact_drift(&contacts) < 0.25);
    assert!(anim.mean_angular_velocity().is_finite());
    // An out-of-range representative frame is an error, not a panic.
    let bad = AnimateOptions {
        representative: 3,
        ..opts
    };
    assert!(matches!(
        animate(&problem, &seq, place, &mut backend, &bad, &mut |_| {}),
        Err(AnimateError::Representative {
            frame: 3,
            frames: 3
        })
    ));
}

#[test]
fn eq_3_9_counts_root_travel_and_joint_turns() {
    let path = skeleton::data::test_assets_dir().join("body/makehuman_cmu_mb.glb");
    let body = skeleton::mesh::load_gltf(&path).unwrap();
    let space = crate::actor::PoseSpace::new(&body, 0.0).unwrap();
    let mut fk = ForwardKinematics::default();
    let a = space.place(&space.rest_params(0.0, 1.0, 0.0), &mut fk);
    let mut b = a.clone();
    b.world_from_root.translation.x += 0.5;
    b.pose.rotations[3] *= glam::DQuat::from_rotation_x(0.3);
    let d = actor_diff(&a, &b, 2.0);
    assert!((d - (2.0 * 0.25 + 0.09)).abs() < 1e-9, "{d}");
    assert_eq!(actor_diff(&a, &a, 2.0), 0.0);
}
