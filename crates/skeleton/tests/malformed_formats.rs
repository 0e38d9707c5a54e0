//! Every file in the workspace-root `tests/malformed/` corpus is answered by a specific error.

use skeleton::asf_amc::{AsfAmcError, parse_asf_amc, read_asf_amc};
use skeleton::bvh::{BvhError, BvhOptions, parse_bvh, read_bvh};
use skeleton::data::workspace_root;
use std::path::PathBuf;

fn corpus(name: &str) -> PathBuf {
    workspace_root().join("tests/malformed").join(name)
}

fn bvh_err(name: &str) -> (BvhError, String) {
    let e = read_bvh(&corpus(name), &BvhOptions::default()).expect_err(name);
    let msg = e.to_string();
    assert!(msg.contains(name), "message names the file: {msg}");
    println!("{name}: {msg}");
    (e, msg)
}

fn amc_err(asf: &str, amc: &str) -> (AsfAmcError, String) {
    let e = read_asf_amc(&corpus(asf), &corpus(amc)).expect_err(amc);
    let msg = e.to_string();
    println!("{asf} + {amc}: {msg}");
    (e, msg)
}

#[test]
fn valid_corpus_files_parse() {
    for name in ["valid.bvh", "valid_crlf.bvh"] {
        let bvh = read_bvh(&corpus(name), &BvhOptions::default()).unwrap();
        assert_eq!(bvh.motion.frame_count(), 2);
        assert_eq!(bvh.motion.skeleton.len(), 2);
        assert!(bvh.warnings.is_empty());
    }
    let m = read_asf_amc(&corpus("valid.asf"), &corpus("valid.amc")).unwrap();
    assert_eq!(m.motion.frame_count(), 2);
    assert_eq!(m.motion.skeleton.len(), 3);
    // head: axis Z 90°, dof rx 4° -> a rotation of 4° about the bone's local x (world y).
    let q = m.motion.poses[0].rotations[2];
    let expected = skeleton::DQuat::from_rotation_y(4f64.to_radians());
    assert!(q.angle_between(expected) < 1e-12, "{q:?}");
}

#[test]
fn empty_and_truncated_bvh() {
    for name in ["empty.bvh", "whitespace_only.bvh"] {
        let (e, msg) = bvh_err(name);
        assert!(matches!(e, BvhError::Empty { .. }), "{e:?}");
        assert!(msg.contains("expected 'HIERARCHY'"));
    }
    let (e, msg) = bvh_err("truncated_header.bvh");
    assert!(
        matches!(e, BvhError::UnexpectedEof { line: 10, .. }),
        "{e:?}"
    );
    assert!(
        msg.contains("expected 'JOINT', 'End Site' or '}', found end of file"),
        "{msg}"
    );
    let (e, msg) = bvh_err("missing_motion.bvh");
    assert!(
        matches!(e, BvhError::UnexpectedEof { line: 16, .. }),
        "{e:?}"
    );
    assert!(msg.contains("expected 'MOTION'"), "{msg}");
    let (e, msg) = bvh_err("truncated_motion.bvh");
    assert!(
        matches!(
            e,
            BvhError::ValueCount {
                line: 20,
                expected: 9,
                found: 6,
                ..
            }
        ),
        "{e:?}"
    );
    assert!(
        msg.contains("motion line has 6 values, expected 9"),
        "{msg}"
    );
}

#[test]
fn wrong_channels() {
    let (e, msg) = bvh_err("channel_count_7.bvh");
    assert!(
        matches!(
            e,
            BvhError::ChannelCount {
                line: 9,
                column: 12,
                ..
            }
        ),
        "{e:?}"
    );
    assert!(
        msg.contains("expected CHANNELS count 0 to 6, found 7"),
        "{msg}"
    );
    let (e, msg) = bvh_err("unknown_channel.bvh");
    assert!(
        matches!(
            e,
            BvhError::UnknownChannel {
                line: 9,
                column: 24,
                ..
            }
        ),
        "{e:?}"
    );
    assert!(msg.contains("found 'Wrotation'"), "{msg}");
    let (e, msg) = bvh_err("duplicate_channel.bvh");
    assert!(
        matches!(e, BvhError::DuplicateChannel { line: 9, .. }),
        "{e:?}"
    );
    assert!(
        msg.contains("channel Zrotation listed twice for joint 'Chest'"),
        "{msg}"
    );
    let (e, msg) = bvh_err("too_many_values.bvh");
    assert!(
        matches!(
            e,
            BvhError::ValueCount {
                line: 20,
                column: 20,
                expected: 9,
                found: 10,
                ..
            }
        ),
        "{e:?}"
    );
    assert!(msg.contains("has 10 values, expected 9"), "{msg}");
    let (e, _) = bvh_err("too_few_values.bvh");
    assert!(
        matches!(
            e,
            BvhError::ValueCount {
                line: 19,
                expected: 9,
                found: 8,
                ..
            }
        ),
        "{e:?}"
    );
}

#[test]
fn bad_structure() {
    let (e, msg) = bvh_err("missing_brace.bvh");
    assert!(
        matches!(
            e,
            BvhError::Syntax {
                line: 8,
                column: 3,
                ..
            }
        ),
        "{e:?}"
    );
    assert!(msg.contains("expected '{', found 'OFFSET'"), "{msg}");
    let (e, msg) = bvh_err("duplicate_joint.bvh");
    assert!(matches!(e, BvhError::Skeleton { line: 6, .. }), "{e:?}");
    assert!(msg.contains("'Hips' appears twice"), "{msg}");
    let (e, msg) = bvh_err("bad_number.bvh");
    assert!(
        matches!(
            e,
            BvhError::Syntax {
                line: 12,
                column: 13,
                ..
            }
        ),
        "{e:?}"
    );
    assert!(
        msg.contains("expected an End Site OFFSET value, found '3x'"),
        "{msg}"
    );
}

#[test]
fn bad_values() {
    let (e, msg) = bvh_err("nan_value.bvh");
    assert!(
        matches!(
            e,
            BvhError::NonFinite {
                line: 20,
                column: 10,
                ..
            }
        ),
        "{e:?}"
    );
    assert!(
        msg.contains("expected a finite number, found 'nan'"),
        "{msg}"
    );
    let (e, msg) = bvh_err("huge_value.bvh");
    assert!(
        matches!(
            e,
            BvhError::OutOfRange {
                line: 20,
                column: 12,
                ..
            }
        ),
        "{e:?}"
    );
    assert!(msg.contains("found '1e400'"), "{msg}");
    let (e, msg) = bvh_err("huge_offset.bvh");
    assert!(matches!(e, BvhError::OutOfRange { line: 8, .. }), "{e:?}");
    assert!(
        msg.contains("expected a magnitude below 1e9, found '5e15'"),
        "{msg}"
    );
    let (e, msg) = bvh_err("zero_frame_time.bvh");
    assert!(
        matches!(
            e,
            BvhError::BadFrameTime {
                line: 18,
                column: 13,
                ..
            }
        ),
        "{e:?}"
    );
    assert!(msg.contains("expected a positive frame time"), "{msg}");
    let fixed = read_bvh(
        &corpus("zero_frame_time.bvh"),
        &BvhOptions {
            fps_override: Some(60.0),
        },
    )
    .unwrap();
    assert!((fixed.motion.fps() - 60.0).abs() < 1e-12);
}

#[test]
fn bad_utf8_bvh_reports_byte_offset() {
    let (e, msg) = bvh_err("bad_utf8.bvh");
    assert!(
        matches!(
            e,
            BvhError::InvalidUtf8 {
                offset: 117,
                line: 6,
                column: 10,
                ..
            }
        ),
        "{e:?}"
    );
    assert!(msg.contains("invalid UTF-8 at byte offset 117"), "{msg}");
}

#[test]
fn malformed_asf() {
    let (e, msg) = amc_err("bad_dof.asf", "valid.amc");
    assert!(
        matches!(
            e,
            AsfAmcError::UnknownDof {
                line: 20,
                column: 12,
                ..
            }
        ),
        "{e:?}"
    );
    assert!(
        msg.contains("bad_dof.asf")
            && msg.contains("expected a dof name (rx ry rz tx ty tz l), found 'rw'"),
        "{msg}"
    );
    let (e, msg) = amc_err("missing_hierarchy.asf", "valid.amc");
    assert!(matches!(e, AsfAmcError::MissingSection { .. }), "{e:?}");
    assert!(msg.contains("expected a ':hierarchy' section"), "{msg}");
    let (e, msg) = amc_err("unknown_bone_hierarchy.asf", "valid.amc");
    assert!(
        matches!(e, AsfAmcError::UnknownBone { line: 37, .. }),
        "{e:?}"
    );
    assert!(msg.contains("found 'neck'"), "{msg}");
    let (e, msg) = amc_err("unterminated_bone.asf", "valid.amc");
    assert!(matches!(e, AsfAmcError::UnexpectedEof { .. }), "{e:?}");
    assert!(msg.contains("expected 'end' of bone 'head'"), "{msg}");
    let (e, msg) = amc_err("bad_utf8.asf", "valid.amc");
    assert!(
        matches!(
            e,
            AsfAmcError::InvalidUtf8 {
                offset: 47,
                line: 3,
                column: 8,
                ..
            }
        ),
        "{e:?}"
    );
    assert!(msg.contains("bad_utf8.asf"), "{msg}");
}

#[test]
fn malformed_amc() {
    let (e, msg) = amc_err("valid.asf", "empty.amc");
    assert!(matches!(e, AsfAmcError::Empty { .. }), "{e:?}");
    assert!(msg.contains("empty.amc"), "{msg}");
    let (e, msg) = amc_err("valid.asf", "missing_bone_value.amc");
    assert!(
        matches!(
            e,
            AsfAmcError::ValueCount {
                line: 9,
                expected: 3,
                found: 2,
                ..
            }
        ),
        "{e:?}"
    );
    assert!(
        msg.contains("bone 'spine' has 2 values, expected 3"),
        "{msg}"
    );
    let (e, msg) = amc_err("valid.asf", "missing_bone.amc");
    assert!(
        matches!(e, AsfAmcError::MissingBone { frame: 2, .. }),
        "{e:?}"
    );
    assert!(
        msg.contains("frame 2 has no values for bone 'head'"),
        "{msg}"
    );
    let (e, msg) = amc_err("valid.asf", "unknown_bone.amc");
    assert!(
        matches!(
            e,
            AsfAmcError::UnknownBone {
                line: 6,
                column: 1,
                ..
            }
        ),
        "{e:?}"
    );
    assert!(msg.contains("found 'neck'"), "{msg}");
    let (e, _) = amc_err("valid.asf", "nan_value.amc");
    assert!(
        matches!(
            e,
            AsfAmcError::NonFinite {
                line: 6,
                column: 6,
                ..
            }
        ),
        "{e:?}"
    );
    let (e, _) = amc_err("valid.asf", "huge_value.amc");
    assert!(
        matches!(
            e,
            AsfAmcError::OutOfRange {
                line: 6,
                column: 6,
                ..
            }
        ),
        "{e:?}"
    );
    let (e, msg) = amc_err("valid.asf", "no_frame_number.amc");
    assert!(
        matches!(
            e,
            AsfAmcError::Syntax {
                line: 3,
                column: 1,
                ..
            }
        ),
        "{e:?}"
    );
    assert!(
        msg.contains("expected a frame number, found 'root'"),
        "{msg}"
    );
}

#[test]
fn every_corpus_file_is_covered() {
    let mut names: Vec<String> = std::fs::read_dir(workspace_root().join("tests/malformed"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".bvh") || n.ends_with(".asf") || n.ends_with(".amc"))
        .collect();
    names.sort();
    let source = include_str!("malformed_formats.rs");
    for n in &names {
        assert!(source.contains(&format!("\"{n}\"")), "{n} has no test");
    }
    assert!(names.len() >= 30);
}

#[test]
fn every_prefix_of_a_valid_bvh_is_answered() {
    let text = std::fs::read_to_string(corpus("valid.bvh")).unwrap();
    // Prefixes "0", "0.", "0.0", "0.00" of the frame time "0.0083333" read as a zero frame time.
    let time_value = text.find("Frame Time: ").unwrap() + "Frame Time: 0.00".len();
    for cut in 0..text.len() {
        let result = parse_bvh(&text[..cut], "prefix", &BvhOptions::default());
        match result {
            Ok(bvh) => {
                assert!(cut > time_value, "cut {cut} inside the header parsed");
                // Only the final newline may be missing for both frames to be complete.
                if bvh.motion.frame_count() == 2 {
                    assert_eq!(cut, text.len() - 1);
                    assert!(bvh.warnings.is_empty());
                } else {
                    assert!(
                        bvh.warnings[0].contains("header says 2 frames"),
                        "{:?}",
                        bvh.warnings
                    );
                }
            }
            Err(e) if cut <= time_value => assert!(
                matches!(
                    e,
                    BvhError::Empty { .. }
                        | BvhError::UnexpectedEof { .. }
                        | BvhError::Syntax { .. }
                        | BvhError::UnknownChannel { .. }
                        | BvhError::ChannelCount { .. }
                        | BvhError::BadFrameTime { .. }
                ),
                "cut {cut}: {e:?}"
            ),
            Err(e) => assert!(
                matches!(e, BvhError::ValueCount { expected: 9, .. }),
                "cut {cut}: {e:?}"
            ),
        }
    }
}

#[test]
fn every_prefix_of_a_valid_amc_is_answered() {
    let asf = std::fs::read_to_string(corpus("valid.asf")).unwrap();
    let amc = std::fs::read_to_string(corpus("valid.amc")).unwrap();
    let mut oks = 0;
    for cut in 0..amc.len() {
        match parse_asf_amc(&asf, &amc[..cut], "valid.asf", "prefix.amc") {
            Ok(m) => {
                oks += 1;
                assert!(m.motion.frame_count() <= 2);
            }
            Err(e) => assert!(
                matches!(
                    e,
                    AsfAmcError::Empty { .. }
                        | AsfAmcError::MissingBone { .. }
                        | AsfAmcError::ValueCount { .. }
                        | AsfAmcError::UnknownBone { .. }
                ),
                "cut {cut}: {e:?}"
            ),
        }
    }
    // Only cuts at the end of frame 1's or frame 2's last line (with or without the newline,
    // or inside the final value) give complete frames.
    assert!((2..=6).contains(&oks), "{oks}");
}
