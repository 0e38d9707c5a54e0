use shadow_raster::cpu::CpuBackend;
use shadow_raster::eval::EvalRequest;
use shadow_raster::stage::Stage;
use shadow_raster::target::{Mask, Target, TargetOptions};
use skeleton::ForwardKinematics;
use skeleton::mesh::SkinnedMesh;

use super::library::canonical_poses;
use super::*;
use crate::energy::{EnergyWeights, Problem};

/// The test body and its 1,500-triangle level of detail (shared with the solver's tests).
pub(crate) fn body() -> (SkinnedMesh, SkinnedMesh) {
    let path = skeleton::data::test_assets_dir().join("body/makehuman_cmu_mb.glb");
    let body = skeleton::mesh::load_gltf(&path).unwrap();
    let lod = shadow_raster::decimate(&body, 1500).unwrap();
    (body, lod)
}

/// A library pose steadied and placed at the stage centre, 2 m deep: the actor, its world
/// spheres and its own energy terms.
fn steadied_at_centre(
    p: &Problem,
    q: &super::library::LibraryPose,
    fk: &mut ForwardKinematics,
) -> (
    crate::actor::PlacedActor,
    Vec<skeleton::spheres::Sphere>,
    crate::energy::ActorTerms,
) {
    let s = steady(p, q, 2.0, fk);
    let a = p.space.place(&s.params(0.0, 2.0), fk);
    let world = p.spheres.world(&a.world_from_joint);
    let t = p.actor_terms(&a, &world);
    (a, world, t)
}

/// The default stage at 96² scoring `target`.
pub(crate) fn problem(target: Mask, body: &SkinnedMesh, lod: &SkinnedMesh) -> Problem {
    let mut stage = Stage::default();
    stage.screen.resolution = [96, 96];
    let t = Target::from_mask(target, &TargetOptions::default());
    Problem::new(&stage, body, lod, &t, EnergyWeights::default(), &[]).unwrap()
}

/// The 96² shadow of `x` (`actors` actors) on `blank`'s stage, as a target mask.
pub(crate) fn shadow_mask(blank: &Problem, cpu: &mut CpuBackend, x: &[f64], actors: usize) -> Mask {
    let shadow = blank
        .evaluate(cpu, &[x], actors, &IMAGES)
        .unwrap()
        .remove(0);
    Mask::from_fn(96, 96, |i, j| shadow.raw.image[j * 96 + i] != 0)
}

const QUICK: CastingOptions = CastingOptions {
    depths: 2,
    screen_spacing: 0.4,
    margin: 0.3,
    max_solo_energy: 0.25,
    max_penetration: 0.01,
    sweeps: 4,
    distinct_iou: 0.85,
    budget_share: 1.0,
    beam: 8,
};

const IMAGES: EvalRequest = EvalRequest {
    parts: false,
    mismatch: false,
    images: true,
    part_ids: false,
    shadows_only: false,
};

#[test]
fn a_cast_of_stamps_recovers_a_shadow_made_of_stamps_exactly_as_rendered() {
    let (body, lod) = body();
    let mut cpu = CpuBackend::new();
    let library: Vec<_> = canonical_poses().into_iter().step_by(9).collect();
    let blank = problem(Mask::new(96, 96), &body, &lod);
    let set = StampSet::render(&blank, &mut cpu, &library, &QUICK, None).unwrap();
    assert!(set.entries.len() > 50, "{} stamps", set.entries.len());
    // The target: the shadow of two stamps far apart.
    let (a, b) = (
        set.entries.first().unwrap(),
        set.entries
            .iter()
            .rev()
            .find(|e| (e.x - set.entries[0].x).abs() > 1.2)
            .unwrap(),
    );
    let mut x = set.poses[a.pose].params(a.x, a.z);
    x.extend(set.poses[b.pose].params(b.x, b.z));
    let target = shadow_mask(&blank, &mut cpu, &x, 2);
    // Stamps do not depend on the target: the blank stage's set serves.
    let p = problem(target, &body, &lod);
    let c = cast(&p, &set, 2, 0, &QUICK);
    assert_eq!(c.entries.len(), 2);
    // The stamp union is the rendered union, pixel for pixel.
    let e = p
        .evaluate(&mut cpu, &[&c.params], 2, &IMAGES)
        .unwrap()
        .remove(0);
    assert!(
        (c.iou - e.terms.iou).abs() < 1e-12,
        "{} vs {}",
        c.iou,
        e.terms.iou
    );
    assert!(c.iou > 0.97, "cast IoU {}", c.iou);
    // A row of rest poses (Fig. 3.5a) is far from it.
    let (lo, hi) = crate::solver::target_box(&p);
    let row: Vec<f64> = [lo * 0.5, hi * 0.5]
        .iter()
        .flat_map(|&sx| p.space.rest_params(sx, a.z, std::f64::consts::PI))
        .collect();
    let r = p.evaluate(&mut cpu, &[&row], 2, &IMAGES).unwrap().remove(0);
    assert!(
        r.terms.iou + 0.2 < c.iou,
        "row {} cast {}",
        r.terms.iou,
        c.iou
    );
}

/// Hand-made stamps on a 40 × 40 px square target split into columns r1 | r2 | r3 | r4 of
/// 8, 12, 12, 8 px: tiles A = r1 r2 and B = r3 r4 make the square exactly; the decoy C = r2 r3
/// covers more than either (960 px against 800), and D = r1 plus the left half of r4 then
/// covers most of what C leaves (480 px). Greedy takes C, then D, and no single re-cast
/// improves on them (C for A or B uncovers more, D for A or B covers less), so greedy plus
/// sweeps ends at IoU 1440 / 1600 = 0.9; the beam finds A ∪ B.
#[test]
fn the_beam_finds_the_exact_union_where_greedy_and_its_sweeps_stop_short() {
    let (body, lod) = body();
    let n = 96;
    let rows = 20..60;
    let cols = |spans: &[(usize, usize)]| {
        let spans = spans.to_vec();
        let rows = rows.clone();
        move |k: usize| {
            u32::from(
                rows.contains(&(k / n)) && spans.iter().any(|&(a, b)| (a..b).contains(&(k % n))),
            )
        }
    };
    let image = |on: &dyn Fn(usize) -> u32| (0..n * n).map(on).collect::<Vec<u32>>();
    let target = Mask::from_fn(n, n, |i, j| rows.contains(&j) && (20..60).contains(&i));
    let p = problem(target, &body, &lod);
    assert_eq!(p.target.area, 1600);
    let pose = canonical_poses().into_iter().next().unwrap();
    let (z0, z1) = crate::solver::floor_region(&p.stage);
    let shapes = [
        ("A", vec![(20, 40)]),
        ("B", vec![(40, 60)]),
        ("C", vec![(28, 52)]),
        ("D", vec![(20, 28), (52, 56)]),
    ];
    let entries: Vec<StampEntry> = shapes
        .iter()
        .enumerate()
        .map(|(k, (_, spans))| StampEntry {
            pose: 0,
            x: -1.5 + k as f64,
            z: 0.5 * (z0 + z1),
            solo: 0.01,
            stamp: Stamp::from_mask_image(&image(&cols(spans)), n, n, 0),
        })
        .collect();
    let areas: Vec<u32> = entries.iter().map(|e| e.stamp.area).collect();
    assert_eq!(areas, [800, 800, 960, 480]);
    let set = StampSet {
        poses: vec![pose],
        entries,
        props: BitImage::new(n, n),
        evaluations: 0,
    };
    // Overlapping bodies are not what this test is about: every pair is admissible.
    let opts = CastingOptions {
        max_penetration: f64::INFINITY,
        ..QUICK
    };
    let sorted = |c: &Cast| {
        let mut e = c.entries.clone();
        e.sort_unstable();
        e
    };
    let g = greedy(&p, &set, 2, 0, &opts);
    assert_eq!(g.entries, [2, 3], "greedy takes C then D");
    assert!((g.iou - 0.9).abs() < 1e-12, "greedy IoU {}", g.iou);
    // A beam of width 1 is the greedy cast.
    let one = cast(
        &p,
        &set,
        2,
        0,
        &CastingOptions {
            beam: 1,
            ..opts.clone()
        },
    );
    assert_eq!(one.entries, g.entries);
    let b = cast(&p, &set, 2, 0, &opts);
    assert_eq!(sorted(&b), [0, 1], "beam takes A and B");
    assert_eq!(b.iou, 1.0);
    assert!(b.score < g.score - 0.05, "{} vs {}", b.score, g.score);
    // Actor count free in 1..=3: the cheapest cast of any size is the exact pair (a third
    // actor only adds its own cost).
    let all = casts(&p, &set, 1, 3, 2, &opts);
    assert_eq!(all.len(), 3);
    let best = all
        .iter()
        .filter_map(|v| v.first())
        .min_by(|a, b| a.score.total_cmp(&b.score))
        .unwrap();
    assert_eq!(sorted(best), [0, 1]);
    assert_eq!(all[1][0].entries, b.entries);
    // The second variant of two actors is another cast, worse than the exact one.
    assert!(all[1].len() == 2 && sorted(&all[1][1]) != [0, 1]);
    assert!(all[1][1].score > b.score);
    // Deterministic: the same search gives the same casts.
    let again = casts(&p, &set, 1, 3, 2, &opts);
    let ids = |v: &[Vec<Cast>]| -> Vec<Vec<Vec<usize>>> {
        v.iter()
            .map(|c| c.iter().map(|c| c.entries.clone()).collect())
            .collect()
    };
    assert_eq!(ids(&all), ids(&again));
}

#[test]
fn steadying_puts_a_leg_lift_over_its_standing_foot() {
    let (body, lod) = body();
    let p = problem(Mask::new(96, 96), &body, &lod);
    let mut fk = ForwardKinematics::default();
    let solo = |pose: &LibraryPose, fk: &mut ForwardKinematics| {
        let a = p.space.place(&pose.params(0.0, 2.0), fk);
        let world = p.spheres.world(&a.world_from_joint);
        p.actor_terms(&a, &world)
    };
    let lift = canonical_poses()
        .into_iter()
        .find(|q| q.name == "front Lout Rout Lkick")
        .unwrap();
    let before = solo(&lift, &mut fk);
    assert!(before.com_margin > 0.0, "unsteady at first: {before:?}");
    let steadied = steady(&p, &lift, 2.0, &mut fk);
    let after = solo(&steadied, &mut fk);
    assert!(
        after.com_margin_m >= p.weights.min_com_margin - 1e-3,
        "{after:?}"
    );
    assert!(after.weighted(&p.weights) < 0.25 * before.weighted(&p.weights));
    // Only the hips and lower back moved.
    let moved: Vec<&str> = crate::actor::FREE_JOINTS
        .iter()
        .enumerate()
        .filter(|(k, _)| {
            (0..3).any(|i| (steadied.joints[3 * k + i] - lift.joints[3 * k + i]).abs() > 1e-12)
        })
        .map(|(_, n)| *n)
        .collect();
    assert!(!moved.is_empty());
    assert!(moved.iter().all(|n| STEADYING.contains(n)), "{moved:?}");
}

/// Low poses rest on the parts a person rests them on: knees and toes, or the back and the
/// feet; the resting spheres span the support polygon, the COM lies inside it and nothing
/// sinks into the floor.
#[test]
fn kneeling_and_lying_actors_rest_balanced_on_knees_toes_and_back() {
    use crate::physics::{balance, convex_hull};
    let (body, lod) = body();
    let p = problem(Mask::new(96, 96), &body, &lod);
    let mut fk = ForwardKinematics::default();
    let pose = |n: &str| canonical_poses().into_iter().find(|q| q.name == n).unwrap();
    let joint = |a: &crate::actor::PlacedActor, n: &str| {
        a.world_from_joint[p.space.skeleton.find(n).unwrap()].translation
    };
    let stand = p.space.place(
        &p.space.rest_params(0.0, 2.0, std::f64::consts::PI),
        &mut fk,
    );
    assert!(
        stand.body_contacts.is_empty(),
        "standing rests on the soles only"
    );
    let standing_hips = stand.world_from_root.translation.y;

    let kneel = steady(&p, &pose("front Lout Rout kneel-wide"), 2.0, &mut fk);
    let a = p.space.place(&kneel.params(0.0, 2.0), &mut fk);
    for knee in ["LeftLeg", "RightLeg"] {
        let k = joint(&a, knee);
        assert!(
            a.body_contacts
                .iter()
                .any(|s| (s.center - k).length() < 0.12),
            "{knee} at {k} rests on the floor: {:?}",
            a.body_contacts
        );
    }
    assert_eq!(a.contact, [true, true], "toes down");
    let hull = convex_hull(&p.space.support_points(&a));
    let (z0, z1) = hull
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), q| {
            (lo.min(q[1]), hi.max(q[1]))
        });
    assert!(z1 - z0 > 0.25, "knees to toes: {} m", z1 - z0);
    let world = p.spheres.world(&a.world_from_joint);
    let b = balance(&p.space, &p.spheres, &a, &world);
    assert!(b.com_margin >= 0.0, "{b:?}");
    assert!(a.floor_penetration < 1e-9, "{}", a.floor_penetration);
    assert!(a.world_from_root.translation.y < standing_hips - 0.3);

    let lie = steady(&p, &pose("side-a lie-back knees arms-up"), 2.0, &mut fk);
    let a = p.space.place(&lie.params(0.0, 2.0), &mut fk);
    assert!(a.body_contacts.len() >= 2, "{:?}", a.body_contacts);
    let world = p.spheres.world(&a.world_from_joint);
    let b = balance(&p.space, &p.spheres, &a, &world);
    assert!(b.com_margin >= 0.0 && b.support_area > 0.1, "{b:?}");
    assert!(a.floor_penetration < 1e-9, "{}", a.floor_penetration);
    assert!(joint(&a, "Head").y < 0.35, "head at {}", joint(&a, "Head"));
    assert!(a.world_from_root.translation.y < 0.35);
}

/// Every low family holds poses that steady into balance (COM margin ≥ 0, own physics energy
/// under the library's cut, nothing below the floor) and stay low (top of the body under
/// 1.3 m; a standing actor reaches 1.8 m).
#[test]
fn every_low_pose_family_steadies_into_balance_and_stays_low() {
    use rayon::prelude::*;
    let (body, lod) = body();
    let p = problem(Mask::new(96, 96), &body, &lod);
    let families = [
        "squat-deep",
        "kneel ",
        "kneel-L",
        "kneel-R",
        "sit ",
        "bend80",
        "lie-back",
        "lie-a",
    ];
    let poses: Vec<_> = canonical_poses()
        .into_iter()
        .filter(|q| families.iter().any(|f| format!("{} ", q.name).contains(f)))
        .collect();
    let fits: Vec<(String, bool)> = poses
        .par_iter()
        .map_init(ForwardKinematics::default, |fk, q| {
            let (a, world, t) = steadied_at_centre(&p, q, fk);
            let top = world
                .iter()
                .map(|s| s.center.y + s.radius)
                .fold(0.0, f64::max);
            let ok = t.weighted(&p.weights) <= QUICK.max_solo_energy
                && t.com_margin_m >= 0.0
                && a.floor_penetration < 1e-9
                && top < 1.3;
            (format!("{} ", q.name), ok)
        })
        .collect();
    for f in families {
        let n = fits.iter().filter(|(n, _)| n.contains(f)).count();
        let good = fits.iter().filter(|(n, ok)| *ok && n.contains(f)).count();
        assert!(
            n > 0 && good > 0,
            "{f}: {good} of {n} poses balanced and low"
        );
    }
}

/// The tilted front poses (the flanks of a V) steady into balance on either side with the
/// raised hands far out over that side: a diagonal bar from the feet to the hands.
#[test]
fn tilted_poses_balance_with_the_hands_far_out_to_one_side() {
    use rayon::prelude::*;
    let (body, lod) = body();
    let p = problem(Mask::new(96, 96), &body, &lod);
    let poses: Vec<_> = canonical_poses()
        .into_iter()
        .filter(|q| q.name.contains("tilt"))
        .collect();
    assert_eq!(poses.len(), 60);
    let reach: Vec<(String, Option<f64>)> = poses
        .par_iter()
        .map_init(ForwardKinematics::default, |fk, q| {
            let (a, _, t) = steadied_at_centre(&p, q, fk);
            let at = |n: &str| a.world_from_joint[p.space.skeleton.find(n).unwrap()].translation;
            let feet = 0.5 * (at("LeftFoot").x + at("RightFoot").x);
            let hand = [at("LeftHand"), at("RightHand")]
                .into_iter()
                .max_by(|a, b| a.y.total_cmp(&b.y))
                .unwrap();
            let ok = t.weighted(&p.weights) <= QUICK.max_solo_energy
                && t.com_margin_m >= 0.0
                && a.floor_penetration < 1e-9;
            (q.name.clone(), ok.then_some(hand.x - feet))
        })
        .collect();
    for side in ["tilt-r30", "tilt-l30"] {
        let out: Vec<f64> = reach
            .iter()
            .filter(|(n, _)| n.contains(side))
            .filter_map(|(_, d)| *d)
            .collect();
        let far = out.iter().fold(0.0_f64, |m, d| m.max(d.abs()));
        assert!(
            far > 0.5,
            "{side}: {} balanced, highest hand at most {far:.2} m out",
            out.len()
        );
    }
    // The two sides lean opposite ways.
    let mean = |side: &str| {
        let v: Vec<f64> = reach
            .iter()
            .filter(|(n, _)| n.contains(side))
            .filter_map(|(_, d)| *d)
            .collect();
        v.iter().sum::<f64>() / v.len().max(1) as f64
    };
    assert!(mean("tilt-r30") * mean("tilt-l30") < 0.0);
}

/// Diagnostic on the shipped targets (release: `cargo test --release -p shadow-theatre --lib
/// beam_against_greedy -- --ignored --nocapture`; `SHADOW_TARGETS` picks them): the greedy
/// cast and the beam's best at several widths on the full stamp set, by cast score and IoU.
/// The beam's first cast is never worse than greedy (it is among the candidates).
#[test]
#[ignore = "renders the full stamp set (tens of thousands of shadows)"]
fn beam_against_greedy_on_the_shipped_targets() {
    use shadow_raster::target::{Placement, PlacementOptions};
    let path = skeleton::data::test_assets_dir().join("body/makehuman_cmu_mb.glb");
    let body = skeleton::mesh::load_gltf(&path).unwrap();
    let lod = shadow_raster::decimate(&body, shadow_raster::lod::DEFAULT_LOD_TRIANGLES).unwrap();
    let stage = Stage::default();
    let names = std::env::var("SHADOW_TARGETS").unwrap_or_else(|_| "triangle_inverted".into());
    for name in names.split_whitespace() {
        let png =
            skeleton::data::workspace_root().join(format!("assets/targets/{name}_filled.png"));
        let source = Mask::read_png(&png, 128).unwrap();
        let placed =
            Placement::standing_on_floor(&source, &stage, &PlacementOptions::default()).unwrap();
        let [w, h] = stage.screen.resolution;
        let mask = placed.resample(&source, w as usize, h as usize);
        let t = Target::from_mask(mask, &TargetOptions::default());
        let p = Problem::new(&stage, &body, &lod, &t, EnergyWeights::default(), &[]).unwrap();
        let mut cpu = CpuBackend::new();
        let opts = CastingOptions::default();
        let start = std::time::Instant::now();
        let set = StampSet::render(&p, &mut cpu, &canonical_poses(), &opts, None).unwrap();
        println!(
            "{name}: {} poses, {} stamps in {:.1} s",
            set.poses.len(),
            set.entries.len(),
            start.elapsed().as_secs_f64()
        );
        for n in [4, 5, 6] {
            let g = greedy(&p, &set, n, 0, &opts);
            let mut line = format!("  {n} actors: greedy {:.3} IoU {:.3}", g.score, g.iou);
            for width in [8, 16, 32] {
                let start = std::time::Instant::now();
                let o = CastingOptions {
                    beam: width,
                    ..opts.clone()
                };
                let b = cast(&p, &set, n, 0, &o);
                assert!(b.score <= g.score + 1e-12, "{} > {}", b.score, g.score);
                line += &format!(
                    " | beam {width}: {:.3} IoU {:.3} ({:.1} s)",
                    b.score,
                    b.iou,
                    start.elapsed().as_secs_f64()
                );
            }
            println!("{line}");
        }
    }
}
