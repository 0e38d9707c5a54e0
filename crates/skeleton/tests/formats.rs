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
    assert_eq!(bvh.frame_count(), amc.frame_count() + 1, "BVH has one extra T-pose frame");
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
    assert_eq!(pairs.len(), 31, "every canonical joint is mapped in both files");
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
    "Hips", "LHipJoint", "LeftUpLeg", "LeftLeg", "LeftFoot", "LeftToeBase", "RHipJoint",
    "RightUpLeg", "RightLeg", "RightFoot", "RightToeBase", "LowerBack", "Spine", "Spine1",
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
            assert!(*e > 100.0, "{trial} {name}: expected the converter's thorax/wrist shift, got {e} mm");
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
    println!("{trial}: max error over all 31 joints and {} frames: {worst:.4} mm", amc.frames.len());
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
