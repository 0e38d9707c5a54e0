//! Format tests on the shared CMU assets: AMC vs BVH, every BVH parses, headers, round trips.

use skeleton::asf_amc::{Asf, asf_amc_motion, parse_amc, parse_asf, read_asf_amc};
use skeleton::bvh::{BvhOptions, read_bvh};
use skeleton::convention::{Convention, canonical_name};
use skeleton::data::test_assets_dir;
use skeleton::{Motion, joint_positions};
use std::path::PathBuf;

fn cmu() -> PathBuf {
    test_assets_dir().join("mocap/cmu")
}

/// Max distance (mm) per canonical joint between AMC frame k and BVH frame k + 1 (the Hahne
/// BVH starts with an added T-pose frame), over all frames.
fn max_error_mm(amc: &Motion, metres_per_unit: f64, bvh: &Motion) -> Vec<(&'static str, f64)> {
    assert_eq!(
        bvh.frame_count(),
        amc.frame_count() + 1,
        "BVH has one extra T-pose frame"
    );
    let conv_a = Convention::detect(&amc.skeleton);
    let conv_b = Convention::detect(&bvh.skeleton);
    assert_eq!(conv_a, Convention::CmuRaw);
    let pairs: Vec<(usize, usize, &'static str)> = amc
        .skeleton
        .joints()
        .iter()
        .enumerate()
        .filter_map(|(ja, j)| {
            let c = canonical_name(conv_a, &j.name)?;
            let jb = bvh
                .skeleton
                .joints()
                .iter()
                .position(|b| canonical_name(conv_b, &b.name) == Some(c))?;
            Some((ja, jb, c))
        })
        .collect();
    assert_eq!(
        pairs.len(),
        31,
        "every canonical joint is mapped in both files"
    );
    let mut max = vec![0.0f64; pairs.len()];
    for k in 0..amc.frame_count() {
        let pa = joint_positions(&amc.skeleton, &amc.poses[k]);
        let pb = joint_positions(&bvh.skeleton, &bvh.poses[k + 1]);
        for (i, (ja, jb, _)) in pairs.iter().enumerate() {
            max[i] = max[i].max((pa[*ja] - pb[*jb]).length() * metres_per_unit * 1000.0);
        }
    }
    pairs.iter().map(|p| p.2).zip(max).collect()
}

/// The joints whose chain to the root passes only through bones the converter kept.
const UNSHIFTED: [&str; 14] = [
    "Hips",
    "LHipJoint",
    "LeftUpLeg",
    "LeftLeg",
    "LeftFoot",
    "LeftToeBase",
    "RHipJoint",
    "RightUpLeg",
    "RightLeg",
    "RightFoot",
    "RightToeBase",
    "LowerBack",
    "Spine",
    "Spine1",
];

/// AMC against the CMU (Hahne) BVH of the same trial.
///
/// Investigation: the BVH converter gives two ASF bones zero length. `thorax` (2.07 units ≈
/// 117 mm): in the BVH, Neck, LeftShoulder and RightShoulder have OFFSET 0 0 0 from Spine1, so
/// everything above the chest sits one thorax length lower than the ASF places it. `lwrist` and
/// `rwrist` (1.68 units ≈ 95 mm): LeftFingerBase/LThumb (and right) have OFFSET 0 0 0 from
/// LeftHand. With the ASF as written, the 14 joints below those bones match within 1 mm and the
/// others are off by about 113–200 mm; with those three bone lengths set to zero (what the
/// converter did), all 31 joints match within 1 mm on every frame.
fn check_trial(subject: &str, trial: &str) {
    let asf_path = cmu().join(format!("asfamc/{subject}/{subject}.asf"));
    let amc_path = cmu().join(format!("asfamc/{subject}/{trial}.amc"));
    let import = read_asf_amc(&asf_path, &amc_path).unwrap();
    assert!((import.length_unit_metres - 0.0254 / 0.45).abs() < 1e-12);
    let bvh = read_bvh(&cmu().join(format!("{trial}.bvh")), &BvhOptions::default()).unwrap();

    let as_written = max_error_mm(&import.motion, import.length_unit_metres, &bvh.motion);
    for (name, e) in &as_written {
        println!("{trial} ASF as written: {name}: {e:.4} mm");
        if UNSHIFTED.contains(name) {
            assert!(*e < 1.0, "{trial} {name}: {e} mm");
        } else {
            assert!(
                *e > 100.0,
                "{trial} {name}: expected the converter's thorax/wrist shift, got {e} mm"
            );
        }
    }

    let text = std::fs::read_to_string(&asf_path).unwrap();
    let mut asf: Asf = parse_asf(&text, "asf").unwrap();
    for bone in asf.bones.iter_mut() {
        if ["thorax", "lwrist", "rwrist"].contains(&bone.name.as_str()) {
            bone.length = 0.0;
        }
    }
    let amc = parse_amc(&std::fs::read_to_string(&amc_path).unwrap(), "amc", &asf).unwrap();
    let collapsed = asf_amc_motion(&asf, &amc, "asf", "amc").unwrap();
    let errors = max_error_mm(&collapsed.motion, collapsed.length_unit_metres, &bvh.motion);
    let worst = errors.iter().map(|e| e.1).fold(0.0, f64::max);
    println!(
        "{trial}: max error over all 31 joints and {} frames: {worst:.4} mm",
        amc.frames.len()
    );
    for (name, e) in &errors {
        assert!(*e < 1.0, "{trial} {name}: {e} mm");
    }
}

#[test]
fn amc_matches_bvh_02_05() {
    check_trial("02", "02_05");
}

#[test]
fn amc_matches_bvh_09_01() {
    check_trial("09", "09_01");
}

// ---------------------------------------------------------------- BVH import

use skeleton::bvh::{
    BvhImport, BvhWriteOptions, parse_bvh, write_bvh_file_with_channels, write_bvh_with_channels,
};
use skeleton::convention::{metres_per_unit, rest_height, to_canonical};
use skeleton::euler::RotationOrder;
use skeleton::retarget::retarget;
use skeleton::{DQuat, DVec3, Joint, Skeleton};

fn mocap() -> PathBuf {
    test_assets_dir().join("mocap")
}

fn all_bvh(dir: &std::path::Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            all_bvh(&path, out);
        } else if path.extension().is_some_and(|e| e == "bvh") {
            out.push(path);
        }
    }
}

fn import(rel: &str, opts: &BvhOptions) -> BvhImport {
    read_bvh(&mocap().join(rel), opts).unwrap()
}

#[test]
fn every_bvh_under_mocap_parses() {
    let mut files = Vec::new();
    all_bvh(&mocap(), &mut files);
    files.sort();
    assert!(files.len() >= 35, "found {} files", files.len());
    for path in &files {
        let bvh = read_bvh(path, &BvhOptions::default()).unwrap_or_else(|e| panic!("{e}"));
        let m = &bvh.motion;
        assert!(m.frame_count() > 0, "{}", path.display());
        assert_eq!(bvh.channels.len(), m.skeleton.len());
        let channels: usize = bvh.channels.iter().map(|c| c.len()).sum();
        assert!(channels >= 6);
        assert!(
            m.poses
                .iter()
                .all(|p| p.rotations.len() == m.skeleton.len())
        );
        assert!(
            m.poses
                .iter()
                .all(|p| p.rotations.iter().all(|q| q.is_normalized()))
        );
        println!(
            "{}: {} joints, {} frames, {:.3} fps, {:?}",
            path.display(),
            m.skeleton.len(),
            m.frame_count(),
            m.fps(),
            Convention::detect(&m.skeleton)
        );
    }
}

#[test]
fn cmu_01_01_has_2752_frames_at_120_fps() {
    let bvh = import("cmu_mb2008/01_01.bvh", &BvhOptions::default());
    assert_eq!(bvh.motion.frame_count(), 2752);
    assert!(
        (bvh.motion.fps() - 120.0).abs() < 0.01,
        "{}",
        bvh.motion.fps()
    );
    assert!(bvh.warnings.is_empty(), "{:?}", bvh.warnings);
    assert_eq!(
        Convention::detect(&bvh.motion.skeleton),
        Convention::CmuMotionBuilder2008
    );
    assert_eq!(bvh.channels[0].rotation_order(), Some(RotationOrder::ZYX));
}

#[test]
fn boxing_toes_is_100_fps_with_row_count_warning() {
    let bvh = import("other/Boxing_Toes.bvh", &BvhOptions::default());
    assert!((bvh.motion.fps() - 100.0).abs() < 1e-9);
    assert_eq!(bvh.motion.frame_count(), 3070);
    assert_eq!(bvh.warnings.len(), 1);
    let w = &bvh.warnings[0];
    assert!(
        w.contains("Boxing_Toes.bvh") && w.contains("3069") && w.contains("3070"),
        "{w}"
    );
    assert_eq!(
        Convention::detect(&bvh.motion.skeleton),
        Convention::Biovision
    );
    assert_eq!(bvh.motion.skeleton.len(), 21);
    assert_eq!(bvh.channels[1].rotation_order(), Some(RotationOrder::ZXY));
}

#[test]
fn daz_16_01_header_says_30_fps_and_override_gives_120() {
    let plain = import("cmu_daz/16_01.bvh", &BvhOptions::default());
    assert!((plain.motion.fps() - 30.0).abs() < 0.01);
    let fixed = import(
        "cmu_daz/16_01.bvh",
        &BvhOptions {
            fps_override: Some(120.0),
        },
    );
    assert!((fixed.motion.fps() - 120.0).abs() < 1e-9);
    assert_eq!(fixed.motion.frame_count(), plain.motion.frame_count());
    assert!((fixed.motion.duration() * 4.0 - plain.motion.duration()).abs() < 1e-3);
    assert_eq!(
        Convention::detect(&plain.motion.skeleton),
        Convention::CmuRaw
    );
}

#[test]
fn daz_files_mix_rotation_orders() {
    let bvh = import("cmu_daz/09_01.bvh", &BvhOptions::default());
    assert_eq!(bvh.motion.skeleton.len(), 43);
    assert_eq!(bvh.channels[0].rotation_order(), Some(RotationOrder::ZYX));
    assert_eq!(bvh.channels[1].rotation_order(), Some(RotationOrder::ZXY));
    assert_eq!(Convention::detect(&bvh.motion.skeleton), Convention::CmuDaz);
}

// ---------------------------------------------------------------- round trips

fn size(m: &Motion) -> f64 {
    rest_height(&m.skeleton).max(1e-9)
}

/// Max world-position difference over all joints and frames, relative to skeleton size.
fn relative_difference(a: &Motion, b: &Motion) -> f64 {
    assert_eq!(a.frame_count(), b.frame_count());
    assert_eq!(a.skeleton.len(), b.skeleton.len());
    let mut worst = 0.0f64;
    for (pa, pb) in a.poses.iter().zip(&b.poses) {
        let wa = joint_positions(&a.skeleton, pa);
        let wb = joint_positions(&b.skeleton, pb);
        for (x, y) in wa.iter().zip(&wb) {
            worst = worst.max((*x - *y).length());
        }
    }
    worst / size(a)
}

fn round_trip(rel: &str, order: Option<RotationOrder>) -> f64 {
    let first = import(rel, &BvhOptions::default());
    let opts = BvhWriteOptions {
        rotation_order: order,
        precision: 6,
    };
    let text = write_bvh_with_channels(&first.motion, &first.channels, &opts);
    let second = parse_bvh(&text, "round-trip", &BvhOptions::default()).unwrap();
    assert!((second.motion.frame_time - first.motion.frame_time).abs() < 1e-15);
    match order {
        None => assert_eq!(second.channels, first.channels),
        Some(o) => assert!(
            second
                .channels
                .iter()
                .all(|c| c.rotation_order() == Some(o))
        ),
    }
    let names_a: Vec<_> = first
        .motion
        .skeleton
        .joints()
        .iter()
        .map(|j| &j.name)
        .collect();
    let names_b: Vec<_> = second
        .motion
        .skeleton
        .joints()
        .iter()
        .map(|j| &j.name)
        .collect();
    assert_eq!(names_a, names_b);
    relative_difference(&first.motion, &second.motion)
}

#[test]
fn bvh_round_trip_keeps_layout_and_positions() {
    for rel in [
        "cmu/02_05.bvh",
        "cmu_daz/09_01.bvh",
        "other/Boxing_Toes.bvh",
        "fixtures/test_simple.bvh",
    ] {
        let err = round_trip(rel, None);
        println!("{rel}: round-trip relative error {err:.3e}");
        assert!(err < 1e-6, "{rel}: {err}");
    }
}

#[test]
fn bvh_round_trip_with_changed_rotation_order() {
    for order in [RotationOrder::XYZ, RotationOrder::YZX, RotationOrder::ZXY] {
        let err = round_trip("cmu/09_01.bvh", Some(order));
        println!("09_01 as {order}: relative error {err:.3e}");
        assert!(err < 1e-6, "{order}: {err}");
    }
}

#[test]
fn bvh_file_write_is_atomic_and_reads_back() {
    let first = import("cmu/16_35.bvh", &BvhOptions::default());
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("out.bvh");
    write_bvh_file_with_channels(
        &path,
        &first.motion,
        &first.channels,
        &BvhWriteOptions::default(),
    )
    .unwrap();
    assert!(!dir.path().join("out.bvh.tmp").exists());
    let second = read_bvh(&path, &BvhOptions::default()).unwrap();
    assert!(relative_difference(&first.motion, &second.motion) < 1e-6);
}

#[test]
fn position_channels_on_inner_joints_round_trip() {
    let text = "HIERARCHY\nROOT A\n{\n OFFSET 0 0 0\n CHANNELS 6 Xposition Yposition Zposition Yrotation Xrotation Zrotation\n JOINT B\n {\n  OFFSET 0 1 0\n  CHANNELS 4 Yposition Xrotation Xposition Zrotation\n  End Site\n  {\n   OFFSET 0 2 0\n  }\n }\n}\nMOTION\nFrames: 2\nFrame Time: 0.5\n1 2 3 10 20 30 5 45 7 -60\r\n0 0 0 0 0 0 1 0 0 0\n";
    let bvh = parse_bvh(text, "inline", &BvhOptions::default()).unwrap();
    let p = &bvh.motion.poses[0];
    assert_eq!(p.root_translation, DVec3::new(1.0, 2.0, 3.0));
    let lt = p.local_translations.as_ref().unwrap();
    assert_eq!(
        lt[1],
        DVec3::new(7.0, 5.0, 0.0),
        "missing Z keeps the offset's 0"
    );
    // Rotation of B: Xrotation 45 then Zrotation -60, listed order.
    let expected =
        DQuat::from_rotation_x(45f64.to_radians()) * DQuat::from_rotation_z((-60f64).to_radians());
    assert!(p.rotations[1].angle_between(expected) < 1e-12);
    let out = write_bvh_with_channels(&bvh.motion, &bvh.channels, &BvhWriteOptions::default());
    let back = parse_bvh(&out, "again", &BvhOptions::default()).unwrap();
    assert!(relative_difference(&bvh.motion, &back.motion) < 1e-9);
    assert_eq!(
        bvh.motion.poses[1].local_translations.as_ref().unwrap()[1],
        DVec3::new(0.0, 1.0, 0.0)
    );
}

// ---------------------------------------------------------------- conventions

/// World positions of joints kept by `to_canonical` equal the originals, for every frame used.
fn assert_canonical_keeps_world(m: &Motion, stride: usize) -> Motion {
    let canon = to_canonical(m).unwrap();
    let conv = Convention::detect(&m.skeleton);
    for k in (0..m.frame_count()).step_by(stride) {
        let wa = joint_positions(&m.skeleton, &m.poses[k]);
        let wb = joint_positions(&canon.skeleton, &canon.poses[k]);
        for (ja, joint) in m.skeleton.joints().iter().enumerate() {
            if let Some(c) = canonical_name(conv, &joint.name) {
                let jb = canon.skeleton.find(c).unwrap();
                assert!(
                    (wa[ja] - wb[jb]).length() < 1e-9 * size(m),
                    "{} frame {k}",
                    joint.name
                );
            }
        }
    }
    canon
}

#[test]
fn canonical_mapping_of_every_convention() {
    let cases = [
        ("cmu/02_05.bvh", Convention::CmuMotionBuilder2010, 31),
        ("cmu_mb2008/01_01.bvh", Convention::CmuMotionBuilder2008, 31),
        ("cmu_daz/16_01.bvh", Convention::CmuRaw, 31),
        ("cmu_daz/09_01.bvh", Convention::CmuDaz, 25),
        ("other/Boxing_Toes.bvh", Convention::Biovision, 21),
    ];
    for (rel, conv, kept) in cases {
        let bvh = import(rel, &BvhOptions::default());
        assert_eq!(Convention::detect(&bvh.motion.skeleton), conv, "{rel}");
        let canon = assert_canonical_keeps_world(&bvh.motion, 37);
        assert_eq!(canon.skeleton.len(), kept, "{rel}");
        assert_eq!(canon.skeleton.joint(0).unwrap().name, "Hips");
        assert_eq!(
            Convention::detect(&canon.skeleton),
            Convention::CmuMotionBuilder2008
        );
        println!(
            "{rel}: height {:.2} units, {} m/unit",
            rest_height(&bvh.motion.skeleton),
            metres_per_unit(&bvh.motion.skeleton, conv)
        );
    }
    let amc = read_asf_amc(
        &cmu().join("asfamc/09/09.asf"),
        &cmu().join("asfamc/09/09_01.amc"),
    )
    .unwrap();
    let canon = assert_canonical_keeps_world(&amc.motion, 7);
    assert_eq!(canon.skeleton.len(), 31);
}

#[test]
fn dropping_an_inner_joint_folds_it_into_its_children() {
    // Rename Spine (between LowerBack and Spine1) to a name no convention knows.
    let bvh = import("cmu/02_05.bvh", &BvhOptions::default());
    let names = bvh
        .motion
        .skeleton
        .joints()
        .iter()
        .map(|j| {
            if j.name == "Spine" {
                "Extra".to_string()
            } else {
                j.name.clone()
            }
        })
        .collect();
    let skeleton = bvh.motion.skeleton.renamed(names).unwrap();
    let motion = Motion {
        skeleton,
        ..bvh.motion.clone()
    };
    let canon = assert_canonical_keeps_world(&motion, 11);
    assert_eq!(canon.skeleton.len(), 30);
    assert!(canon.skeleton.find("Spine").is_none());
    let spine1 = canon.skeleton.find("Spine1").unwrap();
    assert_eq!(
        canon.skeleton.joint(spine1).unwrap().parent,
        canon.skeleton.find("LowerBack")
    );
}

#[test]
fn metres_per_unit_by_convention_and_height() {
    let cmu_bvh = import("cmu/02_05.bvh", &BvhOptions::default());
    let m = metres_per_unit(&cmu_bvh.motion.skeleton, Convention::CmuMotionBuilder2010);
    assert!((m - 0.05644).abs() < 1e-4);
    let daz = import("cmu_daz/09_01.bvh", &BvhOptions::default());
    assert_eq!(
        metres_per_unit(&daz.motion.skeleton, Convention::CmuDaz),
        0.01
    );
    // The same skeleton expressed in metres, centimetres and inches.
    let s = &cmu_bvh.motion.skeleton;
    let u = skeleton::convention::CMU_METRES_PER_UNIT;
    assert_eq!(metres_per_unit(&s.scaled(u), Convention::Unknown), 1.0);
    assert_eq!(
        metres_per_unit(&s.scaled(u * 100.0), Convention::Unknown),
        0.01
    );
    assert_eq!(
        metres_per_unit(&s.scaled(u / 0.0254), Convention::Unknown),
        0.0254
    );
}

// ---------------------------------------------------------------- retargeting

/// The body's joint hierarchy from the glb's JSON chunk (node names, translations, children).
fn body_skeleton() -> Skeleton {
    let bytes = std::fs::read(test_assets_dir().join("body/makehuman_cmu_mb.glb")).unwrap();
    let len = u32::from_le_bytes(bytes[12..16].try_into().unwrap()) as usize;
    let json: serde_json::Value = serde_json::from_slice(&bytes[20..20 + len]).unwrap();
    let nodes = json["nodes"].as_array().unwrap();
    let hips = nodes.iter().position(|n| n["name"] == "Hips").unwrap();
    let mut joints = Vec::new();
    let mut queue = std::collections::VecDeque::from([(hips, None::<usize>)]);
    while let Some((node, parent)) = queue.pop_front() {
        let n = &nodes[node];
        assert!(n.get("rotation").is_none(), "rest rotations are identity");
        let t: Vec<f64> = n["translation"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_f64().unwrap())
            .collect();
        let index = joints.len();
        joints.push(Joint {
            name: n["name"].as_str().unwrap().to_string(),
            parent,
            offset: DVec3::new(t[0], t[1], t[2]),
            end_site: None,
        });
        for c in n["children"].as_array().into_iter().flatten() {
            queue.push_back((c.as_u64().unwrap() as usize, Some(index)));
        }
    }
    Skeleton::new(joints).unwrap()
}

/// Retargets every 150th frame of `rel` onto the body; returns (bones checked, worst angle °)
/// over target bones with a single child where both ends have a source joint.
fn retarget_direction_error(rel: &str) -> (usize, f64, Motion, Motion) {
    let body = body_skeleton();
    let bvh = import(rel, &BvhOptions::default());
    let src = Motion {
        poses: bvh.motion.poses.iter().step_by(150).cloned().collect(),
        ..bvh.motion.clone()
    };
    let out = retarget(&src, &body).unwrap();
    assert_eq!(out.frame_count(), src.frame_count());
    let conv = Convention::detect(&src.skeleton);
    let source_of = |name: &str| {
        src.skeleton
            .joints()
            .iter()
            .position(|j| canonical_name(conv, &j.name) == Some(name))
    };
    let mut worst = 0.0f64;
    let mut checked = 0;
    for (k, pose) in out.poses.iter().enumerate() {
        let wt = joint_positions(&body, pose);
        let ws = joint_positions(&src.skeleton, &src.poses[k]);
        for (jt, joint) in body.joints().iter().enumerate() {
            let kids: Vec<usize> = body.children(jt).collect();
            let [child] = kids[..] else { continue };
            let (Some(js), Some(cs)) = (
                source_of(&joint.name),
                source_of(&body.joint(child).unwrap().name),
            ) else {
                continue;
            };
            let angle = (wt[child] - wt[jt])
                .angle_between(ws[cs] - ws[js])
                .to_degrees();
            worst = worst.max(angle);
            checked += 1;
            assert!(angle < 1.0, "{rel} frame {k} {}: {angle}°", joint.name);
        }
    }
    (checked, worst, src, out)
}

#[test]
fn retargeted_bone_directions_follow_the_source() {
    let (checked, worst, src, out) = retarget_direction_error("cmu/02_05.bvh");
    println!("retarget 02_05: {checked} single-child bones, worst direction error {worst:.2e}°");
    assert!(checked >= 12 * out.frame_count());
    // Root height scales by the hip-height ratio.
    let body = body_skeleton();
    let ratio =
        skeleton::retarget::hip_height(&body) / skeleton::retarget::hip_height(&src.skeleton);
    let hip_t = joint_positions(&body, &out.poses[3])[0];
    let hip_s = joint_positions(&src.skeleton, &src.poses[3])[0];
    assert!((hip_t - hip_s * ratio).length() < 1e-9);
    assert!(
        (0.8..1.2).contains(&(ratio / skeleton::convention::CMU_METRES_PER_UNIT)),
        "{ratio}"
    );
    // The body's rest is an A-pose, the BVH's frame 0 a T-pose: the arms must be rotated.
    let world = skeleton::forward_kinematics(&body, &out.poses[0]);
    let arm = world[body.find("LeftArm").unwrap()].rotation;
    let lift = arm.angle_between(DQuat::IDENTITY).to_degrees();
    println!("T-pose frame: body LeftArm world rotation {lift:.1}° from its A-pose rest");
    assert!(lift > 30.0, "{lift}");
}

#[test]
fn retarget_from_daz_and_biovision_conventions() {
    for rel in ["cmu_daz/09_01.bvh", "other/Boxing_Toes.bvh"] {
        let (checked, worst, _, out) = retarget_direction_error(rel);
        println!("retarget {rel}: {checked} bones, worst {worst:.2e}°");
        assert!(checked >= 8 * out.frame_count(), "{rel}: {checked}");
    }
}

// ---------------------------------------------------------------- property: write → parse

mod prop {
    use super::*;
    use proptest::prelude::*;
    use skeleton::Pose;
    use skeleton::bvh::write_bvh;

    fn chain() -> Skeleton {
        let j = |name: &str, parent, offset: DVec3, end_site| Joint {
            name: name.into(),
            parent,
            offset,
            end_site,
        };
        Skeleton::new(vec![
            j("Hips", None, DVec3::ZERO, None),
            j("Spine", Some(0), DVec3::new(0.0, 2.0, 0.1), None),
            j(
                "Head",
                Some(1),
                DVec3::new(0.3, 2.5, 0.0),
                Some(DVec3::new(0.0, 1.0, 0.0)),
            ),
            j(
                "Leg",
                Some(0),
                DVec3::new(1.0, -3.0, 0.0),
                Some(DVec3::new(0.0, -3.0, 0.5)),
            ),
        ])
        .unwrap()
    }

    fn quat() -> impl Strategy<Value = DQuat> {
        (-1.0f64..1.0, -1.0f64..1.0, -1.0f64..1.0, -1.0f64..1.0)
            .prop_filter("non-zero", |(x, y, z, w)| {
                x * x + y * y + z * z + w * w > 1e-3
            })
            .prop_map(|(x, y, z, w)| DQuat::from_xyzw(x, y, z, w).normalize())
    }

    proptest! {
        #[test]
        fn random_poses_survive_export_in_any_order(
            qs in proptest::collection::vec(quat(), 8),
            t in (-50.0f64..50.0, -50.0f64..50.0, -50.0f64..50.0),
            o in 0usize..6,
        ) {
            let skeleton = chain();
            let poses = qs.chunks(4).map(|c| Pose {
                root_translation: DVec3::new(t.0, t.1, t.2),
                rotations: c.to_vec(),
                local_translations: None,
            }).collect();
            let motion = Motion { skeleton, poses, frame_time: 1.0 / 120.0 };
            let order = RotationOrder::ALL[o];
            let text = write_bvh(&motion, &BvhWriteOptions { rotation_order: Some(order), precision: 6 });
            let back = parse_bvh(&text, "prop", &BvhOptions::default()).unwrap();
            prop_assert!(back.channels.iter().all(|c| c.rotation_order() == Some(order)));
            let err = relative_difference(&motion, &back.motion);
            prop_assert!(err < 1e-6, "{}", err);
        }
    }
}

/// Unit conversion scales every joint's world position and leaves timing alone.
#[test]
fn to_metres_scales_world_positions_by_the_unit() {
    use skeleton::convention::{Convention, metres_per_unit, rest_height, to_metres};
    let path = skeleton::data::test_assets_dir().join("mocap/cmu/09_01.bvh");
    let motion = skeleton::bvh::read_bvh(&path, &Default::default())
        .unwrap()
        .motion;
    let factor = metres_per_unit(&motion.skeleton, Convention::detect(&motion.skeleton));
    let metres = to_metres(&motion);
    let height = rest_height(&metres.skeleton);
    assert!((1.2..2.1).contains(&height), "rest height {height} m");
    assert_eq!(metres.frame_time, motion.frame_time);
    for k in [0, 40, motion.frame_count() - 1] {
        let a = skeleton::joint_positions(&motion.skeleton, &motion.poses[k]);
        let b = skeleton::joint_positions(&metres.skeleton, &metres.poses[k]);
        for (pa, pb) in a.iter().zip(&b) {
            assert!(
                (*pa * factor - *pb).length() < 1e-9,
                "frame {k}: {pa} vs {pb}"
            );
        }
    }
}
