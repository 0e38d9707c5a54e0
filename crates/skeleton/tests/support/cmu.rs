//! The CMU MotionBuilder-friendly 31-joint hierarchy (offsets of trial 02_05, canonical names),
//! built by hand in metres for tests and benches.

use glam::DVec3;
use skeleton::{Joint, Skeleton};

/// CMU length unit in metres: 1/0.45 inch.
pub const CMU_UNIT_METRES: f64 = 0.056444;

/// `(name, parent, offset in CMU units, end site)`.
type JointRow = (&'static str, Option<usize>, [f64; 3], Option<[f64; 3]>);

#[rustfmt::skip]
const JOINTS: &[JointRow] = &[
    ("Hips", None, [0.0, 0.0, 0.0], None),
    ("LHipJoint", Some(0), [0.0, 0.0, 0.0], None),
    ("LeftUpLeg", Some(1), [1.65674, -1.80282, 0.62477], None),
    ("LeftLeg", Some(2), [2.59720, -7.13576, 0.0], None),
    ("LeftFoot", Some(3), [2.49236, -6.84770, 0.0], None),
    ("LeftToeBase", Some(4), [0.19704, -0.54136, 2.14581], Some([0.0, 0.0, 1.11249])),
    ("RHipJoint", Some(0), [0.0, 0.0, 0.0], None),
    ("RightUpLeg", Some(6), [-1.61070, -1.80282, 0.62476], None),
    ("RightLeg", Some(7), [-2.59502, -7.12977, 0.0], None),
    ("RightFoot", Some(8), [-2.46780, -6.78024, 0.0], None),
    ("RightToeBase", Some(9), [-0.23024, -0.63258, 2.13368], Some([0.0, 0.0, 1.11569])),
    ("LowerBack", Some(0), [0.0, 0.0, 0.0], None),
    ("Spine", Some(11), [0.01961, 2.05450, -0.14112], None),
    ("Spine1", Some(12), [0.01021, 2.06436, -0.05921], None),
    ("Neck", Some(13), [0.0, 0.0, 0.0], None),
    ("Neck1", Some(14), [0.00713, 1.56711, 0.14968], None),
    ("Head", Some(15), [0.03429, 1.56041, -0.10006], Some([0.01305, 1.62560, -0.05265])),
    ("LeftShoulder", Some(13), [0.0, 0.0, 0.0], None),
    ("LeftArm", Some(17), [3.54205, 0.90436, -0.17364], None),
    ("LeftForeArm", Some(18), [4.86513, 0.0, 0.0], None),
    ("LeftHand", Some(19), [3.35554, 0.0, 0.0], None),
    ("LeftFingerBase", Some(20), [0.0, 0.0, 0.0], None),
    ("LeftHandFinger1", Some(21), [0.66117, 0.0, 0.0], Some([0.53306, 0.0, 0.0])),
    ("LThumb", Some(20), [0.0, 0.0, 0.0], Some([0.54120, 0.0, 0.54120])),
    ("RightShoulder", Some(13), [0.0, 0.0, 0.0], None),
    ("RightArm", Some(24), [-3.49802, 0.75994, -0.32616], None),
    ("RightForeArm", Some(25), [-5.02649, 0.0, 0.0], None),
    ("RightHand", Some(26), [-3.36431, 0.0, 0.0], None),
    ("RightFingerBase", Some(27), [0.0, 0.0, 0.0], None),
    ("RightHandFinger1", Some(28), [-0.73041, 0.0, 0.0], Some([-0.58887, 0.0, 0.0])),
    ("RThumb", Some(27), [0.0, 0.0, 0.0], Some([-0.59786, 0.0, 0.59786])),
];

/// The 31-joint skeleton in metres, hips 0.95 m above the ground at rest.
pub fn cmu_skeleton() -> Skeleton {
    let joints = JOINTS
        .iter()
        .map(|&(name, parent, offset, end_site)| Joint {
            name: name.to_string(),
            parent,
            offset: if parent.is_none() {
                DVec3::new(0.0, 0.95, 0.0)
            } else {
                DVec3::from(offset) * CMU_UNIT_METRES
            },
            end_site: end_site.map(|e| DVec3::from(e) * CMU_UNIT_METRES),
        })
        .collect();
    Skeleton::new(joints).expect("hand-written hierarchy is valid")
}
