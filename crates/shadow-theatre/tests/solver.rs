//! Principal-pose search on small stages: placement, Strategy 5 and the refinements.

use glam::{DQuat, DVec3};
use shadow_raster::cpu::CpuBackend;
use shadow_raster::eval::{EvalRequest, ShadowBackend};
use shadow_raster::stage::Stage;
use shadow_raster::target::{Mask, Target, TargetOptions};
use shadow_theatre::energy::{EnergyWeights, Problem};
use shadow_theatre::solver::{
    add_actor, block_sweeps, mismatch_parts, occluded_chains, optimize_from, reduced_cma,
    strategy5_actor_count,
};
use skeleton::ForwardKinematics;
use skeleton::mesh::SkinnedMesh;

fn body() -> SkinnedMesh {
    let path = skeleton::data::test_assets_dir().join("body/makehuman_cmu_mb.glb");
    skeleton::mesh::load_gltf(&path).unwrap()
}

fn small_stage() -> Stage {
    let mut stage = Stage::default();
    stage.screen.resolution = [96, 96];
    stage
}

fn problem_for(target: Mask, stage: &Stage, body: &SkinnedMesh, lod: &SkinnedMesh) -> Problem {
    let t = Target::from_mask(target, &TargetOptions::default());
    Problem::new(stage, body, lod, &t, EnergyWeights::default(), &[]).unwrap()
}

const ALL: EvalRequest = EvalRequest {
    parts: true,
    mismatch: true,
    images: true,
    part_ids: false,
    shadows_only: false,
};

#[test]
fn placed_actors_stand_on_the_floor_within_their_limits() {
    let body = body();
    let lod = shadow_raster::decimate(&body, 1500).unwrap();
    let stage = small_stage();
    let p = problem_for(Mask::new(96, 96), &stage, &body, &lod);
    let mut fk = ForwardKinematics::default();
    let rest = p.space.rest_params(0.3, 1.5, 0.5);
    let a = p.space.place(&rest, &mut fk);
    assert_eq!(a.contact, [true, true], "rest pose: both feet down");
    // Large random joint coordinates still give limit-respecting poses on the floor.
    let mut x = rest.clone();
    for (k, v) in x.iter_mut().enumerate().skip(3) {
        *v = ((k * 7919) % 13) as f64 / 6.0 - 1.0;
    }
    let a = p.space.place(&x, &mut fk);
    assert!(p.space.limits.is_pose_satisfied(&a.pose, 1e-6));
    assert!(
        a.contact.iter().any(|&c| c),
        "at least one foot on the floor"
    );
    assert!((a.world_from_root.translation.x - 0.3).abs() < 1e-12);
}

/// A filled triangle, apex up, scaled about the image centre.
fn triangle(size: usize, scale: f64) -> Mask {
    let c = size as f64 / 2.0;
    let (half, height) = (0.3 * size as f64 * scale, 0.6 * size as f64 * scale);
    Mask::from_fn(size, size, |x, y| {
        let (x, y) = (x as f64 + 0.5 - c, y as f64 + 0.5 - c);
        let t = (y + height / 2.0) / height; // 0 at the apex, 1 at the base
        (0.0..=1.0).contains(&t) && x.abs() <= half * t
    })
}

#[test]
fn strategy_five_adds_actors_for_a_larger_target() {
    let body = body();
    let lod = shadow_raster::decimate(&body, 1500).unwrap();
    let stage = small_stage();
    let mut cpu = CpuBackend::new();
    let small = problem_for(triangle(96, 1.0), &stage, &body, &lod);
    let large = problem_for(triangle(96, 1.5), &stage, &body, &lod);
    let n1 = strategy5_actor_count(&small, &mut cpu, 6).unwrap();
    let n2 = strategy5_actor_count(&large, &mut cpu, 6).unwrap();
    assert!(
        n2 > n1,
        "{n1} actors for the triangle, {n2} for it scaled by 1.5"
    );
    assert!((1..=3).contains(&n1), "{n1}");
}

/// The shadow of one actor (parameters `x`) as a target mask.
fn shadow_of(p: &Problem, backend: &mut dyn ShadowBackend, x: &[f64]) -> Mask {
    shadow_of_cast(p, backend, x, 1)
}

/// The combined shadow of `actors` actors as a target mask.
fn shadow_of_cast(p: &Problem, backend: &mut dyn ShadowBackend, x: &[f64], actors: usize) -> Mask {
    let e = p.evaluate(backend, &[x], actors, &ALL).unwrap().remove(0);
    let [w, h] = p.stage.screen.resolution;
    Mask::from_fn(w as usize, h as usize, |i, j| {
        e.raw.image[j * w as usize + i] != 0
    })
}

#[test]
fn reduced_dof_refinement_fills_the_hole_of_a_lowered_arm() {
    let body = body();
    let lod = shadow_raster::decimate(&body, 1500).unwrap();
    let stage = small_stage();
    let mut cpu = CpuBackend::new();
    let blank = problem_for(Mask::new(96, 96), &stage, &body, &lod);
    let space = &blank.space;
    // Target: the right arm raised sideways; start: the same actor with the arm down.
    let mut goal = space.rest_params(0.0, 2.5, std::f64::consts::PI);
    let arm = space
        .joint_offset(space.skeleton.find("RightArm").unwrap())
        .unwrap();
    let raise = (DQuat::from_axis_angle(DVec3::Z, -1.2)).to_scaled_axis();
    goal[arm..arm + 3].copy_from_slice(&raise.to_array());
    let target = shadow_of(&blank, &mut cpu, &goal);
    let p = problem_for(target, &stage, &body, &lod);
    let start = p.space.rest_params(0.0, 2.5, std::f64::consts::PI);
    let before = p.evaluate(&mut cpu, &[&start], 1, &ALL).unwrap().remove(0);
    let hole = p.target.area - before.raw.intersection_area;
    assert!(hole > 30, "the lowered arm leaves a hole of {hole} px");
    // Nothing is fully occluded here, so the second refinement picks the parts by the hole.
    let coords = mismatch_parts(&p, &before, 1);
    assert!(
        coords.contains(&arm),
        "{coords:?} should include the right arm"
    );
    assert!(coords.len() < p.space.dims(), "a reduced set: {coords:?}");
    let (x, e) = reduced_cma(&p, &mut cpu, &start, &coords, 1, 80, 3).unwrap();
    let after = p.evaluate(&mut cpu, &[&x], 1, &ALL).unwrap().remove(0);
    let hole_after = p.target.area - after.raw.intersection_area;
    assert!(e < before.energy, "{e} vs {}", before.energy);
    assert!(hole_after * 3 < hole * 2, "hole {hole} → {hole_after} px");
}

#[test]
fn an_arm_hidden_in_the_body_shadow_is_an_occluded_chain() {
    let body = body();
    let lod = shadow_raster::decimate(&body, 1500).unwrap();
    let stage = small_stage();
    let mut cpu = CpuBackend::new();
    let p = problem_for(Mask::new(96, 96), &stage, &body, &lod);
    // Seen from the light in profile (yaw 90°), the far arm hangs inside the body's shadow.
    let x = p.space.rest_params(0.0, 1.5, std::f64::consts::FRAC_PI_2);
    let e = p.evaluate(&mut cpu, &[&x], 1, &ALL).unwrap().remove(0);
    let coords = occluded_chains(&p, &e, 1);
    let fore = ["LeftForeArm", "RightForeArm"].map(|n| {
        p.space
            .joint_offset(p.space.skeleton.find(n).unwrap())
            .unwrap()
    });
    assert!(
        fore.iter().any(|o| coords.contains(o)),
        "one forearm is hidden: {coords:?}"
    );
    // Facing the light (yaw 0) both arms show: no chain.
    let x = p.space.rest_params(0.0, 1.5, 0.0);
    let e = p.evaluate(&mut cpu, &[&x], 1, &ALL).unwrap().remove(0);
    assert!(occluded_chains(&p, &e, 1).iter().all(|c| !fore.contains(c)));
}

#[test]
fn an_added_actor_fills_the_target_part_no_one_covers() {
    let body = body();
    let lod = shadow_raster::decimate(&body, 1500).unwrap();
    let stage = small_stage();
    let mut cpu = CpuBackend::new();
    // The shadows of two rest-pose actors side by side are the target.
    let empty = problem_for(Mask::new(96, 96), &stage, &body, &lod);
    let mut both = empty.space.rest_params(-0.6, 1.5, std::f64::consts::PI);
    both.extend(empty.space.rest_params(0.6, 1.5, std::f64::consts::PI));
    let target = shadow_of_cast(&empty, &mut cpu, &both, 2);
    let p = problem_for(target, &stage, &body, &lod);
    // One actor stands in the left shadow; the right one is a hole.
    let one = p.space.rest_params(-0.6, 1.5, std::f64::consts::PI);
    let before = p.evaluate(&mut cpu, &[&one], 1, &ALL).unwrap().remove(0);
    let grown = add_actor(&p, &mut cpu, &one, &before, 1, 30, 5).unwrap();
    assert_eq!(grown.len(), 2 * p.space.dims());
    assert_eq!(&grown[..p.space.dims()], one.as_slice(), "the cast is held");
    let after = p.evaluate(&mut cpu, &[&grown], 2, &ALL).unwrap().remove(0);
    assert!(
        after.terms.iou > before.terms.iou + 0.25,
        "IoU {} → {}",
        before.terms.iou,
        after.terms.iou
    );
    // The newcomer went to the right half.
    assert!(
        grown[p.space.dims()] > 0.0,
        "new actor at x = {}",
        grown[p.space.dims()]
    );
}

/// After an actor joins, the search goes on actor by actor: from the grown cast, one sweep of
/// block coordinate descent ends lower than a run over every coordinate at once with as many
/// evaluations (the old trial of a grown cast).
#[test]
fn a_grown_cast_is_settled_actor_by_actor() {
    let body = body();
    let lod = shadow_raster::decimate(&body, 1500).unwrap();
    let stage = small_stage();
    let mut cpu = CpuBackend::new();
    let pi = std::f64::consts::PI;
    let empty = problem_for(Mask::new(96, 96), &stage, &body, &lod);
    let space = &empty.space;
    let dims = space.dims();
    let arm = space
        .joint_offset(space.skeleton.find("RightArm").unwrap())
        .unwrap();
    let raise = DQuat::from_axis_angle(DVec3::Z, -1.2)
        .to_scaled_axis()
        .to_array();
    // Target: two actors, each with the right arm raised sideways.
    let mut both = space.rest_params(-0.6, 1.5, pi);
    both.extend(space.rest_params(0.6, 1.5, pi));
    for a in 0..2 {
        both[a * dims + arm..a * dims + arm + 3].copy_from_slice(&raise);
    }
    let target = shadow_of_cast(&empty, &mut cpu, &both, 2);
    let p = problem_for(target, &stage, &body, &lod);
    // The cast so far: one actor in the left shadow with its arm down; a second joins.
    let one = p.space.rest_params(-0.6, 1.5, pi);
    let before = p.evaluate(&mut cpu, &[&one], 1, &ALL).unwrap().remove(0);
    let grown = add_actor(&p, &mut cpu, &one, &before, 1, 30, 5).unwrap();
    let start = p.evaluate(&mut cpu, &[&grown], 2, &ALL).unwrap().remove(0);
    let (xs, es, spent) = block_sweeps(&p, &mut cpu, &grown, 2, 60, 1, 7).unwrap();
    // The same number of λ = 40 generations over all coordinates at σ 0.5.
    let generations = spent / 40;
    let zero = |_: &[shadow_theatre::actor::PlacedActor]| 0.0;
    let mut quiet = |_: &shadow_theatre::solver::Progress<'_>| {};
    let (_, ef, _) = optimize_from(
        &p,
        &mut cpu,
        &grown,
        2,
        0.5,
        generations,
        7,
        &zero,
        &mut quiet,
    )
    .unwrap();
    assert!(es < start.energy, "{es} vs start {}", start.energy);
    assert!(es < ef, "sweep {es} vs one run over all {ef}");
    let after = p.evaluate(&mut cpu, &[&xs], 2, &ALL).unwrap().remove(0);
    assert!(
        after.terms.iou > start.terms.iou,
        "IoU {} → {}",
        start.terms.iou,
        after.terms.iou
    );
}
