//! The two shadow backends against analytic shadows and against each other.

use glam::{DMat4, DQuat, DVec3, Vec3};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use shadow_raster::cpu::CpuBackend;
use shadow_raster::eval::{
    CostTarget, EvalRequest, MISMATCH_SHADOW_ONLY, MISMATCH_TARGET_ONLY, RawEval, ShadowBackend,
    ShadowTerms,
};
use shadow_raster::gpu_backend::GpuBackend;
use shadow_raster::scene::{PoseBatch, ShadowRig, ShadowScene};
use shadow_raster::stage::Stage;
use shadow_raster::target::{Mask, Target, TargetOptions};
use skeleton::mesh::SkinnedMesh;
use skeleton::{Joint, Pose, RigidTransform, Skeleton};

/// A rig of rigid parts: part `k` is bound to joint `k` (bind = identity, all joints at the
/// origin), so a joint's world transform places its part.
fn rigid_rig(parts: &[(Vec<Vec3>, Vec<u32>)]) -> ShadowRig {
    let joints = (0..parts.len())
        .map(|k| Joint {
            name: format!("part{k}"),
            parent: if k == 0 { None } else { Some(0) },
            offset: DVec3::ZERO,
            end_site: None,
        })
        .collect();
    let skeleton = Skeleton::new(joints).unwrap();
    let mut mesh = SkinnedMesh {
        name: "rigid parts".into(),
        positions: Vec::new(),
        normals: Vec::new(),
        indices: Vec::new(),
        joints: Vec::new(),
        weights: Vec::new(),
        rest_pose: Pose::identity(parts.len()),
        inverse_bind: vec![DMat4::IDENTITY; parts.len()],
        skeleton,
    };
    for (k, (pos, idx)) in parts.iter().enumerate() {
        let base = mesh.positions.len() as u32;
        mesh.positions.extend(pos);
        mesh.normals.extend(pos.iter().map(|_| Vec3::Z));
        mesh.joints.extend(pos.iter().map(|_| [k as u16, 0, 0, 0]));
        mesh.weights
            .extend(pos.iter().map(|_| [1.0, 0.0, 0.0, 0.0]));
        mesh.indices.extend(idx.iter().map(|i| i + base));
    }
    ShadowRig::new(&mesh).unwrap()
}

/// A square plate of side `side` in the plane z = 0, centred at the origin.
fn plate(side: f32) -> (Vec<Vec3>, Vec<u32>) {
    let h = side / 2.0;
    (
        vec![
            Vec3::new(-h, -h, 0.0),
            Vec3::new(h, -h, 0.0),
            Vec3::new(h, h, 0.0),
            Vec3::new(-h, h, 0.0),
        ],
        vec![0, 1, 2, 0, 2, 3],
    )
}

/// A rectangle `w × h` in z = 0 with its lower-left corner at `(x, y)`.
fn rect(x: f32, y: f32, w: f32, h: f32) -> (Vec<Vec3>, Vec<u32>) {
    (
        vec![
            Vec3::new(x, y, 0.0),
            Vec3::new(x + w, y, 0.0),
            Vec3::new(x + w, y + h, 0.0),
            Vec3::new(x, y + h, 0.0),
        ],
        vec![0, 1, 2, 0, 2, 3],
    )
}

/// A UV sphere of radius `r` at the origin.
fn sphere(r: f32, rings: u32, segments: u32) -> (Vec<Vec3>, Vec<u32>) {
    let mut pos = vec![Vec3::new(0.0, r, 0.0)];
    for i in 1..rings {
        let phi = std::f32::consts::PI * i as f32 / rings as f32;
        for j in 0..segments {
            let th = std::f32::consts::TAU * j as f32 / segments as f32;
            pos.push(r * Vec3::new(phi.sin() * th.cos(), phi.cos(), phi.sin() * th.sin()));
        }
    }
    pos.push(Vec3::new(0.0, -r, 0.0));
    let ring = |i: u32, j: u32| 1 + (i - 1) * segments + j % segments;
    let last = pos.len() as u32 - 1;
    let mut idx = Vec::new();
    for j in 0..segments {
        idx.extend([0, ring(1, j + 1), ring(1, j)]);
        idx.extend([last, ring(rings - 1, j), ring(rings - 1, j + 1)]);
        for i in 1..rings - 1 {
            idx.extend([ring(i, j), ring(i, j + 1), ring(i + 1, j + 1)]);
            idx.extend([ring(i, j), ring(i + 1, j + 1), ring(i + 1, j)]);
        }
    }
    (pos, idx)
}

fn empty_target(stage: &Stage) -> CostTarget {
    let [w, h] = stage.screen.resolution;
    CostTarget::new(
        &Target::from_mask(Mask::new(w as usize, h as usize), &TargetOptions::default()),
        2.0,
    )
}

fn target_from(mask: Mask) -> CostTarget {
    CostTarget::new(&Target::from_mask(mask, &TargetOptions::default()), 2.0)
}

fn image_mask(raw: &RawEval, stage: &Stage) -> Mask {
    let [w, h] = stage.screen.resolution;
    Mask::from_fn(w as usize, h as usize, |x, y| {
        raw.image[y * w as usize + x] != 0
    })
}

/// Per-part transforms (one rigid transform per joint) of one actor.
fn placed(parts: &[DVec3]) -> Vec<RigidTransform> {
    parts
        .iter()
        .map(|&t| RigidTransform::from_translation(t))
        .collect()
}

/// Evaluates one candidate on the CPU, and on the GPU when there is one (asserting equality).
fn eval_both(
    stage: &Stage,
    rig: ShadowRig,
    actors: &[Vec<RigidTransform>],
    target: &CostTarget,
    request: EvalRequest,
    name: &str,
) -> RawEval {
    let scene = ShadowScene::new(stage, rig).unwrap();
    let mut batch = PoseBatch::new(&scene.rig, actors.len()).unwrap();
    let refs: Vec<&[RigidTransform]> = actors.iter().map(Vec::as_slice).collect();
    batch.push(&scene.rig, &refs).unwrap();
    let cpu = CpuBackend::new()
        .evaluate(&scene, &batch, target, &request)
        .unwrap();
    if let Some(ctx) = shadow_raster::test_context(name) {
        let gpu = GpuBackend::new(ctx)
            .evaluate(&scene, &batch, target, &request)
            .unwrap();
        assert_eq!(gpu, cpu, "{name}: GPU and CPU differ");
    }
    cpu.into_iter().next().unwrap()
}

const IMAGES: EvalRequest = EvalRequest {
    parts: true,
    mismatch: false,
    images: true,
    part_ids: true,
    shadows_only: false,
};

#[test]
fn a_square_plate_casts_the_magnified_square() {
    let stage = Stage::default();
    // Plate 0.5 m at z = 3: 4 m from the light, 8 m from light to screen → magnified 2×,
    // 1 m on a 4 m / 256 px screen = 64 px side.
    let light = stage.light.as_dvec3();
    let centre = DVec3::new(light.x, light.y, 3.0);
    let raw = eval_both(
        &stage,
        rigid_rig(&[plate(0.5)]),
        &[placed(&[centre])],
        &empty_target(&stage),
        IMAGES,
        "square plate",
    );
    assert_eq!(raw.union_area, 64 * 64);
    assert_eq!(raw.actor_area, vec![64 * 64]);
    // Centred on the foot of the light: x = 128 ± 32, y = (2.0 − 1.3)·64 + 128 ± 32.
    let mask = image_mask(&raw, &stage);
    let (mut xs, mut ys) = (Vec::new(), Vec::new());
    for y in 0..256 {
        for x in 0..256 {
            if mask.get(x, y) {
                xs.push(x);
                ys.push(y);
            }
        }
    }
    assert_eq!((xs.iter().min(), xs.iter().max()), (Some(&96), Some(&159)));
    let y0 = 128 + (0.7f64 * 64.0).round() as i64 - 32;
    assert_eq!(
        (ys.iter().min(), ys.iter().max()),
        (Some(&y0), Some(&(y0 + 63)))
    );
}

#[test]
fn a_sphere_casts_the_conic_section_ellipse() {
    let stage = Stage::default();
    let light = stage.light.as_dvec3();
    // Off-axis sphere: the shadow cone meets the screen obliquely → an ellipse, major axis
    // horizontal. Semi-axes a = d sinα cosα / (cos²θ − sin²α), b = d sinα / √(cos²θ − sin²α).
    let r = 0.3;
    let centre = DVec3::new(light.x + 0.6, light.y, 3.0);
    let raw = eval_both(
        &stage,
        rigid_rig(&[sphere(r as f32, 48, 96)]),
        &[placed(&[centre])],
        &empty_target(&stage),
        IMAGES,
        "sphere ellipse",
    );
    let axis = centre - light;
    let dist_c = axis.length();
    let sin_a = r / dist_c;
    let cos_t = axis.normalize().dot(-DVec3::Z);
    let d = light.z + 1.0; // light to screen
    let k = cos_t * cos_t - sin_a * sin_a;
    let a = d * sin_a * (1.0 - sin_a * sin_a).sqrt() / k;
    let b = d * sin_a / k.sqrt();
    let px = 64.0; // pixels per metre
    let expected = std::f64::consts::PI * a * b * px * px;
    let got = f64::from(raw.union_area);
    // The inscribed polygon sphere loses ≈ 0.2 %, pixel sampling ≈ the perimeter/area ratio.
    assert!((got / expected - 1.0).abs() < 0.01, "{got} vs {expected}");
    let mask = image_mask(&raw, &stage);
    let mut xs = (i64::MAX, i64::MIN);
    let mut ys = (i64::MAX, i64::MIN);
    for y in 0..256 {
        for x in 0..256 {
            if mask.get(x, y) {
                xs = (xs.0.min(x), xs.1.max(x));
                ys = (ys.0.min(y), ys.1.max(y));
            }
        }
    }
    let width = (xs.1 - xs.0 + 1) as f64;
    let height = (ys.1 - ys.0 + 1) as f64;
    assert!(
        (width - 2.0 * a * px).abs() <= 1.5,
        "{width} vs {}",
        2.0 * a * px
    );
    assert!(
        (height - 2.0 * b * px).abs() <= 1.5,
        "{height} vs {}",
        2.0 * b * px
    );
    assert!(width >= height, "the major axis is horizontal");
}

#[test]
fn coverage_of_identical_and_disjoint_shapes() {
    let stage = Stage::default();
    let light = stage.light.as_dvec3();
    let centre = DVec3::new(light.x, light.y, 3.0);
    let rig = || rigid_rig(&[plate(0.5)]);
    let first = eval_both(
        &stage,
        rig(),
        &[placed(&[centre])],
        &empty_target(&stage),
        IMAGES,
        "identical: render",
    );
    let same = target_from(image_mask(&first, &stage));
    let raw = eval_both(
        &stage,
        rig(),
        &[placed(&[centre])],
        &same,
        IMAGES,
        "identical",
    );
    let terms = ShadowTerms::new(&raw, &same);
    assert_eq!(
        (terms.target_minus_shadow, terms.shadow_minus_target),
        (0, 0)
    );
    assert_eq!(terms.coherence, 0);
    // Every target sample lies on the shadow's own contour: within half a pixel of a crack,
    // with the same disc features except where sampling rounds to a neighbouring crack.
    let samples = same.samples.len() as f64;
    assert!(terms.contour_position / samples <= 0.25, "{terms:?}");
    assert!(terms.contour_normal / samples < 0.05, "{terms:?}");

    // Moved 0.6 m right (1.2 m = 76.8 px on screen, the square is 64 px): disjoint.
    let moved = centre + DVec3::new(0.6, 0.0, 0.0);
    let raw = eval_both(
        &stage,
        rig(),
        &[placed(&[moved])],
        &same,
        IMAGES,
        "disjoint",
    );
    let terms = ShadowTerms::new(&raw, &same);
    assert_eq!(raw.intersection_area, 0);
    assert_eq!(terms.target_minus_shadow, 64 * 64);
    assert_eq!(terms.shadow_minus_target, 64 * 64);
    // The nearest shadow contour is at least the 12.8 px gap away from every target sample.
    let mean = terms.contour_position / samples;
    assert!(mean > 12.0 * 12.0, "{mean}");
}

#[test]
fn coherence_counts_two_owner_changes_on_a_split_rectangle() {
    let stage = Stage::default();
    let light = stage.light.as_dvec3();
    let at = DVec3::new(light.x, light.y, 3.0);
    // Two actors: left and right halves of a 0.6 × 0.4 m rectangle (2× on screen).
    let left = rigid_rig(&[rect(-0.3, -0.2, 0.3, 0.4)]);
    let raw_l = eval_both(
        &stage,
        left,
        &[placed(&[at])],
        &empty_target(&stage),
        IMAGES,
        "left",
    );
    let right = rigid_rig(&[rect(0.0, -0.2, 0.3, 0.4)]);
    let raw_r = eval_both(
        &stage,
        right,
        &[placed(&[at])],
        &empty_target(&stage),
        IMAGES,
        "right",
    );
    let [w, h] = stage.screen.resolution;
    let union = Mask::from_fn(w as usize, h as usize, |x, y| {
        let k = y * w as usize + x;
        raw_l.image[k] != 0 || raw_r.image[k] != 0
    });
    let target = target_from(union);
    // Both halves as two actors of one rig-less scene: one rig holding both rectangles as parts
    // would be one actor, so give each actor the whole rig and hide the other half far away.
    let both = rigid_rig(&[rect(-0.3, -0.2, 0.3, 0.4), rect(0.0, -0.2, 0.3, 0.4)]);
    let away = DVec3::new(0.0, -10.0, 3.0);
    let raw = eval_both(
        &stage,
        both,
        &[placed(&[at, away]), placed(&[away, at])],
        &target,
        IMAGES,
        "two owners",
    );
    let terms = ShadowTerms::new(&raw, &target);
    assert_eq!(terms.coverage(), 0);
    assert_eq!(target.loops.len(), 1);
    assert_eq!(terms.coherence, 2, "{terms:?}");
    assert_eq!(raw.actor_area, vec![raw_l.union_area, raw_r.union_area]);
}

#[test]
fn a_part_hidden_behind_another_is_fully_occluded() {
    let stage = Stage::default();
    let light = stage.light.as_dvec3();
    let big = DVec3::new(light.x, light.y, 3.0);
    let rig = || rigid_rig(&[plate(0.6), plate(0.2)]);
    // The small plate 0.5 m closer to the screen, inside the big plate's shadow cone.
    let hidden = DVec3::new(light.x + 0.1, light.y, 2.5);
    let raw = eval_both(
        &stage,
        rig(),
        &[placed(&[big, hidden])],
        &empty_target(&stage),
        IMAGES,
        "occluded part",
    );
    assert_eq!(raw.part_unique[1], 0, "{:?}", &raw.part_unique[..2]);
    // The big plate is unique except under the small one: 0.2 m × 8/4.5 = 22.8 px square.
    let small = 0.2 * 8.0 / 4.5 * 64.0;
    let shared = f64::from(raw.union_area - raw.part_unique[0]);
    assert!(
        (shared - small * small).abs() < 2.0 * small,
        "{shared} vs {}",
        small * small
    );
    // Moved out of the cone it contributes its own pixels.
    let visible = DVec3::new(light.x + 1.0, light.y, 2.5);
    let raw = eval_both(
        &stage,
        rig(),
        &[placed(&[big, visible])],
        &empty_target(&stage),
        IMAGES,
        "visible part",
    );
    assert!(raw.part_unique[1] > 500, "{:?}", &raw.part_unique[..2]);
    // Apart from the big plate, the small one's pixels are its own in the part-id image.
    let small = raw.part_ids.iter().filter(|&&p| p == 2).count();
    assert_eq!(small as u32, raw.part_unique[1]);
    assert_eq!(raw.part_unique[0] + raw.part_unique[1], raw.union_area);
}

#[test]
fn mismatch_map_classifies_and_names_the_nearest_part() {
    let stage = Stage::default();
    let light = stage.light.as_dvec3();
    let at = DVec3::new(light.x, light.y, 3.0);
    let rig = || rigid_rig(&[plate(0.5), plate(0.1)]);
    let away = DVec3::new(0.0, -10.0, 3.0);
    let first = eval_both(
        &stage,
        rig(),
        &[placed(&[at, away])],
        &empty_target(&stage),
        IMAGES,
        "mismatch: render",
    );
    let target = target_from(image_mask(&first, &stage));
    // Shift the big plate 0.1 m right (0.2 m = 12.8 px on screen): a target-only strip on the
    // left, a shadow-only strip on the right, both nearest to part 0.
    let shifted = at + DVec3::new(0.1, 0.0, 0.0);
    let request = EvalRequest {
        parts: true,
        mismatch: true,
        images: true,
        part_ids: true,
        shadows_only: false,
    };
    let raw = eval_both(
        &stage,
        rig(),
        &[placed(&[shifted, away])],
        &target,
        request,
        "mismatch",
    );
    let mut classes = [0u32; 3];
    for &m in &raw.mismatch {
        let class = m & 3;
        classes[class as usize] += 1;
        if class == MISMATCH_TARGET_ONLY || class == MISMATCH_SHADOW_ONLY {
            assert_eq!(m >> 2, 1, "nearest part of a mismatch pixel");
        }
    }
    let terms = ShadowTerms::new(&raw, &target);
    assert_eq!(classes[1], terms.target_minus_shadow);
    assert_eq!(classes[2], terms.shadow_minus_target);
    assert!((classes[1] as i64 - 64 * 13).abs() <= 64, "{classes:?}");
}

/// A human-ish articulated test body: the shared CC0 mesh.
fn body() -> SkinnedMesh {
    let path = skeleton::data::test_assets_dir().join("body/makehuman_cmu_mb.glb");
    skeleton::mesh::load_gltf(&path).unwrap()
}

/// Random poses of `actors` bodies standing between light and screen.
fn random_candidate(
    mesh: &SkinnedMesh,
    actors: usize,
    rng: &mut StdRng,
) -> Vec<Vec<RigidTransform>> {
    (0..actors)
        .map(|_| {
            let mut pose = mesh.rest_pose.clone();
            for q in pose.rotations.iter_mut().skip(1) {
                let axis = DVec3::new(
                    rng.random_range(-1.0..1.0),
                    rng.random_range(-1.0..1.0),
                    rng.random_range(-1.0..1.0),
                )
                .normalize_or_zero();
                *q *= DQuat::from_axis_angle(axis, rng.random_range(-0.8..0.8));
            }
            let root = RigidTransform::new(
                DQuat::from_rotation_y(rng.random_range(-3.0..3.0)),
                // The rig's rest mesh spans −0.8 … 0.9 m about the hips.
                DVec3::new(rng.random_range(-0.8..0.8), 0.9, rng.random_range(0.0..3.0)),
            );
            let mut fk = skeleton::ForwardKinematics::default();
            fk.compute(&mesh.skeleton, &pose, root);
            fk.world_from_joint
        })
        .collect()
}

#[test]
fn gpu_and_cpu_agree_on_random_poses_of_one_to_six_actors() {
    let Some(ctx) = shadow_raster::test_context("random poses") else {
        return;
    };
    let mesh = body();
    let stage = Stage::default();
    let scene = ShadowScene::new(&stage, ShadowRig::new(&mesh).unwrap()).unwrap();
    let target_path =
        skeleton::data::test_assets_dir().join("body/makehuman_cmu_mb_front_rest_silhouette.png");
    let target = Target::read_png(&target_path, &TargetOptions::default()).unwrap();
    // The silhouette is not 256²: scale it onto the stage's screen by nearest neighbour.
    let [w, h] = stage.screen.resolution;
    let mask = Mask::from_fn(w as usize, h as usize, |x, y| {
        target.mask.get(
            (x * target.mask.width / w as usize) as i64,
            (y * target.mask.height / h as usize) as i64,
        )
    });
    let target = target_from(mask);
    let mut gpu = GpuBackend::new(ctx);
    let mut cpu = CpuBackend::new();
    let mut rng = StdRng::seed_from_u64(42);
    let request = EvalRequest {
        parts: true,
        mismatch: true,
        images: true,
        part_ids: true,
        shadows_only: false,
    };
    for actors in 1..=6 {
        let mut batch = PoseBatch::new(&scene.rig, actors).unwrap();
        for _ in 0..3 {
            let cand = random_candidate(&mesh, actors, &mut rng);
            let refs: Vec<&[RigidTransform]> = cand.iter().map(Vec::as_slice).collect();
            batch.push(&scene.rig, &refs).unwrap();
        }
        let a = cpu.evaluate(&scene, &batch, &target, &request).unwrap();
        let b = gpu.evaluate(&scene, &batch, &target, &request).unwrap();
        for (k, (x, y)) in a.iter().zip(&b).enumerate() {
            assert_eq!(
                x.image, y.image,
                "{actors} actors, candidate {k}: bitmasks differ"
            );
            assert_eq!(x, y, "{actors} actors, candidate {k}: results differ");
            assert!(
                x.union_area > 1000,
                "{actors} actors, candidate {k}: {}",
                x.union_area
            );
        }
        // Shadows only: the same images and areas, no contour matches, on both backends.
        let quick = EvalRequest {
            shadows_only: true,
            ..request
        };
        let c = cpu.evaluate(&scene, &batch, &target, &quick).unwrap();
        let d = gpu.evaluate(&scene, &batch, &target, &quick).unwrap();
        for (k, ((full, x), y)) in a.iter().zip(&c).zip(&d).enumerate() {
            assert_eq!(
                x, y,
                "{actors} actors, candidate {k}: shadows-only results differ"
            );
            assert!(x.samples.is_empty() && !full.samples.is_empty());
            assert_eq!(
                (&x.image, x.union_area, x.intersection_area, &x.actor_area),
                (
                    &full.image,
                    full.union_area,
                    full.intersection_area,
                    &full.actor_area
                )
            );
        }
    }
}

#[test]
fn back_face_culling_keeps_the_body_shadow() {
    let mesh = body();
    let stage = Stage::default();
    let mut scene = ShadowScene::new(&stage, ShadowRig::new(&mesh).unwrap()).unwrap();
    let mut rng = StdRng::seed_from_u64(9);
    let mut batch = PoseBatch::new(&scene.rig, 2).unwrap();
    for _ in 0..4 {
        let cand = random_candidate(&mesh, 2, &mut rng);
        let refs: Vec<&[RigidTransform]> = cand.iter().map(Vec::as_slice).collect();
        batch.push(&scene.rig, &refs).unwrap();
    }
    let target = empty_target(&stage);
    let culled = CpuBackend::new()
        .evaluate(&scene, &batch, &target, &IMAGES)
        .unwrap();
    scene.cull_back_faces = false;
    let full = CpuBackend::new()
        .evaluate(&scene, &batch, &target, &IMAGES)
        .unwrap();
    for (a, b) in culled.iter().zip(&full) {
        let differ = a.image.iter().zip(&b.image).filter(|(x, y)| x != y).count();
        // The body is closed and wound outward: only pixel centres exactly on a silhouette
        // edge can change owner.
        assert!(
            differ * 1000 <= b.union_area as usize,
            "{differ} of {}",
            b.union_area
        );
        assert!(b.union_area > 1000);
    }
}

#[test]
fn a_box_prop_casts_its_front_face_with_the_prop_bit() {
    let mut stage = Stage::default();
    let light = stage.light;
    // Front face 0.5 m square at z = 3.05: 3.95 m from the light, magnified 8 / 3.95.
    stage.props.push(shadow_raster::stage::BoxProp {
        center: Vec3::new(light.x, light.y, 3.0),
        half_extents: Vec3::new(0.25, 0.25, 0.05),
        yaw_degrees: 0.0,
    });
    let away = DVec3::new(0.0, -10.0, 3.0);
    let raw = eval_both(
        &stage,
        rigid_rig(&[plate(0.1)]),
        &[placed(&[away])],
        &empty_target(&stage),
        IMAGES,
        "box prop",
    );
    let side = 0.5 * 8.0 / 3.95 * 64.0;
    assert_eq!(raw.actor_area, vec![0]);
    assert_eq!(raw.union_area, raw.prop_area);
    assert!(
        (f64::from(raw.prop_area) - side * side).abs() < 2.0 * side,
        "{} vs {}",
        raw.prop_area,
        side * side
    );
    assert!(raw.image.iter().all(|&m| m == 0 || m == 1 << 31));
}
