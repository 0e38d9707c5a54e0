//! Müller & Röder's 39 relational features (motion-template set, SCA 2006) per frame, as the
//! HDM05 toolbox defines them: each compares a geometric quantity of the pose (plane distances,
//! angles, speeds, extents) with a lax and a strict threshold in body units, and a hysteresis
//! (Schmitt trigger) turns the pair into one bit: on when the strict predicate holds, off when
//! the lax one fails, unchanged in between. Bits are packed into a `u64` per frame (bit i =
//! feature i + 1 of the table in `ranking-features-editing.md`).
//!
//! Joints map from the CMU skeleton's names; the head top is the Head joint's end site.

use crate::{RankError, Result};
use glam::DVec3;
use skeleton::Motion;

/// The HDM05 joints the features use.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(usize)]
pub enum Hdm {
    Root,
    LHip,
    RHip,
    LKnee,
    RKnee,
    LAnkle,
    RAnkle,
    LToes,
    RToes,
    Belly,
    Chest,
    Neck,
    Head,
    HeadTop,
    LShoulder,
    RShoulder,
    LElbow,
    RElbow,
    LWrist,
    RWrist,
    LFingers,
    RFingers,
}

pub const JOINTS: usize = 22;

/// CMU joint names for each [`Hdm`] joint (alternatives in order; `HeadTop` is the end site).
pub const CMU_NAMES: [&[&str]; JOINTS] = [
    &["Hips"],
    &["LeftUpLeg"],
    &["RightUpLeg"],
    &["LeftLeg"],
    &["RightLeg"],
    &["LeftFoot"],
    &["RightFoot"],
    &["LeftToeBase", "LeftFoot"],
    &["RightToeBase", "RightFoot"],
    &["Spine", "LowerBack"],
    &["Spine1", "Spine"],
    &["Neck"],
    &["Head"],
    &["Head"],
    &["LeftArm"],
    &["RightArm"],
    &["LeftForeArm"],
    &["RightForeArm"],
    &["LeftHand"],
    &["RightHand"],
    &["LeftHandFinger1", "LeftFingerBase", "LeftHand"],
    &["RightHandFinger1", "RightFingerBase", "RightHand"],
];

/// World positions of the HDM05 joints per frame.
#[derive(Clone, Debug)]
pub struct BodyTrack {
    pub fps: f64,
    pub frames: Vec<[DVec3; JOINTS]>,
}

/// The track of a motion by forward kinematics (joints found by their CMU names).
pub fn track_from_motion(motion: &Motion) -> Result<BodyTrack> {
    let skel = &motion.skeleton;
    let mut idx = [0usize; JOINTS];
    for (k, names) in CMU_NAMES.iter().enumerate() {
        idx[k] = names
            .iter()
            .find_map(|n| skel.find(n))
            .ok_or_else(|| RankError::Invalid {
                what: "skeleton".into(),
                why: format!(
                    "no joint named {} for the relational features",
                    names.join(" or ")
                ),
            })?;
    }
    let head = idx[Hdm::Head as usize];
    let head_end = skel.joints().get(head).and_then(|j| j.end_site);
    let frames = motion
        .poses
        .iter()
        .map(|pose| {
            let world = skeleton::forward_kinematics(skel, pose);
            let mut f = [DVec3::ZERO; JOINTS];
            for (k, &i) in idx.iter().enumerate() {
                f[k] = world.get(i).map_or(DVec3::ZERO, |t| t.translation);
            }
            let (h, n) = (f[Hdm::Head as usize], f[Hdm::Neck as usize]);
            f[Hdm::HeadTop as usize] = match (head_end, world.get(head)) {
                (Some(e), Some(t)) => t.translation + t.rotation * e,
                _ => h + (h - n),
            };
            f
        })
        .collect();
    if motion.frame_time <= 0.0 {
        return Err(RankError::Invalid {
            what: "motion".into(),
            why: format!("frame time {} is not positive", motion.frame_time),
        });
    }
    Ok(BodyTrack {
        fps: 1.0 / motion.frame_time,
        frames,
    })
}

/// How a quantity is compared with its lax and strict thresholds.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Test {
    Ge,
    Gt,
    Le,
    Lt,
    /// Inside [lo, hi]; thresholds are (lo_lax, hi_lax) and (lo_strict, hi_strict).
    Within,
}

/// Body units the thresholds are measured in (frame 0 of the clip).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Unit {
    /// Humerus length h (speeds: h per second).
    Humerus,
    ShoulderWidth,
    HipWidth,
    ChestLength,
    /// The leg-and-trunk height L of feature 37.
    Height,
    Degrees,
}

/// One feature's thresholds (in `unit`s).
#[derive(Clone, Copy, Debug)]
pub struct FeatureSpec {
    pub name: &'static str,
    pub test: Test,
    pub unit: Unit,
    pub lax: (f64, f64),
    pub strict: (f64, f64),
}

const fn spec(name: &'static str, test: Test, unit: Unit, lax: f64, strict: f64) -> FeatureSpec {
    FeatureSpec {
        name,
        test,
        unit,
        lax: (lax, 0.0),
        strict: (strict, 0.0),
    }
}

const fn within(
    name: &'static str,
    unit: Unit,
    lax: (f64, f64),
    strict: (f64, f64),
) -> FeatureSpec {
    FeatureSpec {
        name,
        test: Test::Within,
        unit,
        lax,
        strict,
    }
}

use Test::*;
use Unit::*;

/// The 39 features in table order.
pub const FEATURES: [FeatureSpec; 39] = [
    spec("rHandMovesFront", Gt, Humerus, 1.3, 1.8),
    spec("lHandMovesFront", Gt, Humerus, 1.3, 1.8),
    spec("rHandAboveNeck", Ge, ChestLength, 0.0, 0.2),
    spec("lHandAboveNeck", Ge, ChestLength, 0.0, 0.2),
    spec("rHandMovesUp", Gt, Humerus, 1.3, 1.8),
    spec("lHandMovesUp", Gt, Humerus, 1.3, 1.8),
    within("rElbowBent", Degrees, (0.0, 120.0), (0.0, 110.0)),
    within("lElbowBent", Degrees, (0.0, 120.0), (0.0, 110.0)),
    spec("handsApart", Ge, ShoulderWidth, 2.0, 2.5),
    spec("handsMoveTogether", Ge, Humerus, 1.2, 1.4),
    spec("rHandMovesAwayFromRoot", Ge, Humerus, 1.2, 1.4),
    spec("lHandMovesAwayFromRoot", Ge, Humerus, 1.2, 1.4),
    spec("rHandFast", Ge, Humerus, 2.0, 2.5),
    spec("lHandFast", Ge, Humerus, 2.0, 2.5),
    spec("rFootBehindLLeg", Ge, Humerus, 0.0, 0.375),
    spec("lFootBehindRLeg", Ge, Humerus, 0.0, 0.375),
    spec("rFootRaised", Ge, Humerus, 1.0, 1.2),
    spec("lFootRaised", Ge, Humerus, 1.0, 1.2),
    spec("feetApart", Ge, Humerus, 1.8, 2.1),
    within("rKneeBent", Degrees, (0.0, 120.0), (0.0, 110.0)),
    within("lKneeBent", Degrees, (0.0, 120.0), (0.0, 110.0)),
    spec("feetCrossed", Le, HipWidth, 0.0, -0.125),
    spec("feetMoveTogether", Ge, Humerus, 1.3, 1.5),
    spec("feetMoveApart", Ge, Humerus, 1.3, 1.5),
    spec("rFootFast", Ge, Humerus, 2.0, 2.5),
    spec("lFootFast", Ge, Humerus, 2.0, 2.5),
    spec("rHumerusAbducted", Lt, Degrees, 155.0, 150.0),
    spec("lHumerusAbducted", Lt, Degrees, 155.0, 150.0),
    spec("rFemurAbducted", Gt, Degrees, 45.0, 50.0),
    spec("lFemurAbducted", Gt, Degrees, 45.0, 50.0),
    spec("rootBehindFeet", Lt, Humerus, -0.35, -0.5),
    within("spineHorizontal", Degrees, (60.0, 120.0), (70.0, 110.0)),
    spec("rHandLow", Lt, Humerus, 1.4, 1.2),
    spec("lHandLow", Lt, Humerus, 1.4, 1.2),
    spec("shouldersRotRight", Ge, Humerus, 0.35, 0.4),
    spec("shouldersRotLeft", Le, Humerus, -0.35, -0.4),
    spec("yExtentSmall", Le, Height, 0.9, 0.8),
    spec("xzExtentLarge", Ge, Humerus, 3.0, 3.25),
    spec("rootFast", Ge, Humerus, 2.0, 2.3),
];

/// Body units of a track (frame 0).
#[derive(Clone, Copy, Debug)]
pub struct BodyUnits {
    pub humerus: f64,
    pub shoulder_width: f64,
    pub hip_width: f64,
    pub chest_length: f64,
    pub height: f64,
}

impl BodyUnits {
    /// h = mean humerus length, sw, hw, cl, and L = tibia + femur + root→belly + belly→chest +
    /// chest→neck + neck→head + head→headtop (right leg).
    pub fn measure(f: &[DVec3; JOINTS]) -> Self {
        let d = |a: Hdm, b: Hdm| (f[a as usize] - f[b as usize]).length();
        use Hdm::*;
        Self {
            humerus: 0.5 * (d(RShoulder, RElbow) + d(LShoulder, LElbow)),
            shoulder_width: d(RShoulder, LShoulder),
            hip_width: d(RHip, LHip),
            chest_length: d(Chest, Neck),
            height: d(RKnee, RAnkle)
                + d(RHip, RKnee)
                + d(Root, Belly)
                + d(Belly, Chest)
                + d(Chest, Neck)
                + d(Neck, Head)
                + d(Head, HeadTop),
        }
    }

    fn scale(&self, u: Unit) -> f64 {
        match u {
            Humerus => self.humerus,
            ShoulderWidth => self.shoulder_width,
            HipWidth => self.hip_width,
            ChestLength => self.chest_length,
            Height => self.height,
            Degrees => 1.0,
        }
    }
}

fn unit(v: DVec3) -> DVec3 {
    v.try_normalize().unwrap_or(DVec3::ZERO)
}

/// plane(p1,p2,p3; q) = n·(q − p3), n = normalize((p1 − p3) × (p2 − p3)).
fn plane_normal(p1: DVec3, p2: DVec3, p3: DVec3) -> DVec3 {
    unit((p1 - p3).cross(p2 - p3))
}

fn angle_deg(a: DVec3, b: DVec3) -> f64 {
    let (la, lb) = (a.length(), b.length());
    if la <= 0.0 || lb <= 0.0 {
        return 0.0;
    }
    (a.dot(b) / (la * lb)).clamp(-1.0, 1.0).acos().to_degrees()
}

/// Forward differences (last repeated), box-filtered over `ceil(ms/1000·fps)` frames (centred),
/// times fps.
fn velocity(p: &[DVec3], fps: f64, ms: Option<f64>) -> Vec<DVec3> {
    let n = p.len();
    let d: Vec<DVec3> = (0..n)
        .map(|i| {
            if i + 1 < n {
                p[i + 1] - p[i]
            } else if n >= 2 {
                p[n - 1] - p[n - 2]
            } else {
                DVec3::ZERO
            }
        })
        .collect();
    let k = ms.map_or(1, |w| ((w / 1000.0 * fps).ceil() as usize).max(1));
    let (lo, hi) = ((k - 1) / 2, k / 2);
    (0..n)
        .map(|i| {
            let a = i.saturating_sub(lo);
            let b = (i + hi).min(n.saturating_sub(1));
            let s: DVec3 = d[a..=b].iter().copied().sum();
            s / (b - a + 1) as f64 * fps
        })
        .collect()
}

/// The 39 raw quantities per frame (`values[i][frame]`, in metres, m/s or degrees).
pub fn feature_values(track: &BodyTrack) -> Vec<Vec<f64>> {
    use Hdm::*;
    let fr = &track.frames;
    let n = fr.len();
    let fps = track.fps;
    let j = |f: usize, h: Hdm| fr[f][h as usize];
    let series = |h: Hdm| -> Vec<DVec3> { fr.iter().map(|f| f[h as usize]).collect() };
    let diff = |q: Hdm, p: Hdm| -> Vec<DVec3> {
        fr.iter().map(|f| f[q as usize] - f[p as usize]).collect()
    };
    // vplane: n·velocity(q − p3) with n from plane(p1,p2,p3); vnplane uses normalize(p2 − p1).
    let vplane = |p1: Hdm, p2: Hdm, p3: Hdm, q: Hdm, ms: Option<f64>, normal_plane: bool| {
        let v = velocity(&diff(q, p3), fps, ms);
        (0..n)
            .map(|f| {
                let nrm = if normal_plane {
                    unit(j(f, p2) - j(f, p1))
                } else {
                    plane_normal(j(f, p1), j(f, p2), j(f, p3))
                };
                nrm.dot(v[f])
            })
            .collect::<Vec<f64>>()
    };
    let speed = |h: Hdm, ms: Option<f64>| -> Vec<f64> {
        velocity(&series(h), fps, ms)
            .iter()
            .map(|v| v.length())
            .collect()
    };
    let per = |g: &dyn Fn(usize) -> f64| -> Vec<f64> { (0..n).map(g).collect() };
    let plane = |f: usize, p1: Hdm, p2: Hdm, p3: Hdm, q: Hdm| {
        plane_normal(j(f, p1), j(f, p2), j(f, p3)).dot(j(f, q) - j(f, p3))
    };
    let nplane = |f: usize, p1: Hdm, p2: Hdm, p3: Hdm, q: Hdm| {
        unit(j(f, p2) - j(f, p1)).dot(j(f, q) - j(f, p3))
    };
    let angle = |f: usize, a: Hdm, b: Hdm, c: Hdm| angle_deg(j(f, a) - j(f, b), j(f, c) - j(f, b));
    let segangle =
        |f: usize, a: Hdm, b: Hdm, c: Hdm, d: Hdm| angle_deg(j(f, a) - j(f, b), j(f, c) - j(f, d));
    let ymin_except = |f: usize, skip: &[Hdm]| {
        (0..JOINTS)
            .filter(|k| !skip.iter().any(|s| *s as usize == *k))
            .map(|k| fr[f][k].y)
            .fold(f64::INFINITY, f64::min)
    };
    let ymax = |f: usize| fr[f].iter().map(|p| p.y).fold(f64::NEG_INFINITY, f64::max);
    let ms250 = Some(250.0);
    let ms100 = Some(100.0);
    let one = None;

    let feet_v = |x: Hdm| vplane(LHip, RHip, RHip, x, ms100, true);
    let (vl, vr) = (feet_v(LAnkle), feet_v(RAnkle));
    let (st_r, sa_r) = (speed(RToes, ms100), speed(RAnkle, ms100));
    let (st_l, sa_l) = (speed(LToes, ms100), speed(LAnkle, ms100));
    let shoulders_rot =
        per(&|f| plane(f, RHip, LHip, Neck, LShoulder) - plane(f, RHip, LHip, Neck, RShoulder));
    vec![
        vplane(Neck, RHip, LHip, RWrist, ms250, false),
        vplane(Neck, RHip, LHip, LWrist, ms250, false),
        per(&|f| nplane(f, Chest, Neck, Neck, RWrist)),
        per(&|f| nplane(f, Chest, Neck, Neck, LWrist)),
        vplane(Chest, Neck, Neck, RWrist, ms250, true),
        vplane(Chest, Neck, Neck, LWrist, ms250, true),
        per(&|f| angle(f, RShoulder, RElbow, RWrist)),
        per(&|f| angle(f, LShoulder, LElbow, LWrist)),
        per(&|f| nplane(f, LShoulder, RShoulder, LWrist, RWrist).abs()),
        vplane(LWrist, RWrist, RWrist, LWrist, ms100, true),
        vplane(RWrist, Root, RWrist, Root, one, true),
        vplane(LWrist, Root, LWrist, Root, one, true),
        speed(RFingers, ms100),
        speed(LFingers, ms100),
        per(&|f| plane(f, Root, LHip, LAnkle, RAnkle)),
        per(&|f| plane(f, Root, RAnkle, RHip, LAnkle)),
        per(&|f| j(f, RToes).y - ymin_except(f, &[])),
        per(&|f| j(f, LToes).y - ymin_except(f, &[])),
        per(&|f| nplane(f, LHip, RHip, LAnkle, RAnkle).abs()),
        per(&|f| angle(f, RHip, RKnee, RAnkle)),
        per(&|f| angle(f, LHip, LKnee, LAnkle)),
        per(&|f| nplane(f, LHip, RHip, LHip, RAnkle) - nplane(f, LHip, RHip, LHip, LAnkle)),
        vl.iter().zip(&vr).map(|(l, r)| l - r).collect(),
        vl.iter().zip(&vr).map(|(l, r)| r - l).collect(),
        st_r.iter().zip(&sa_r).map(|(a, b)| a.min(*b)).collect(),
        st_l.iter().zip(&sa_l).map(|(a, b)| a.min(*b)).collect(),
        per(&|f| segangle(f, Neck, Root, RElbow, RShoulder)),
        per(&|f| segangle(f, Neck, Root, LElbow, LShoulder)),
        per(&|f| segangle(f, Neck, Root, RHip, RKnee)),
        per(&|f| segangle(f, Neck, Root, LHip, LKnee)),
        per(&|f| plane(f, LAnkle, Neck, RAnkle, Root)),
        per(&|f| angle_deg(j(f, Neck) - j(f, Root), DVec3::Y)),
        per(&|f| j(f, RFingers).y - ymin_except(f, &[RFingers, RWrist])),
        per(&|f| j(f, LFingers).y - ymin_except(f, &[LFingers, LWrist])),
        shoulders_rot.clone(),
        shoulders_rot,
        per(&|f| ymax(f) - ymin_except(f, &[])),
        per(&|f| {
            let pts = [LAnkle, RAnkle, LWrist, RWrist, HeadTop, Root].map(|h| j(f, h));
            let mut m: f64 = 0.0;
            for a in &pts {
                for b in &pts {
                    m = m.max(((a.x - b.x).powi(2) + (a.z - b.z).powi(2)).sqrt());
                }
            }
            m
        }),
        speed(Root, one),
    ]
}

/// (lax, strict) predicates of value `v` for `spec`, thresholds scaled by `s`.
pub fn predicates(spec: &FeatureSpec, v: f64, s: f64) -> (bool, bool) {
    let (l, t) = (spec.lax.0 * s, spec.strict.0 * s);
    match spec.test {
        Ge => (v >= l, v >= t),
        Gt => (v > l, v > t),
        Le => (v <= l, v <= t),
        Lt => (v < l, v < t),
        Within => (
            v >= spec.lax.0 * s && v <= spec.lax.1 * s,
            v >= spec.strict.0 * s && v <= spec.strict.1 * s,
        ),
    }
}

/// The two-threshold hysteresis: on where the strict predicate holds, off where the lax one
/// fails, else the previous state (starting off).
pub fn hysteresis(lax: &[bool], strict: &[bool]) -> Vec<bool> {
    let mut on = false;
    lax.iter()
        .zip(strict)
        .map(|(&l, &s)| {
            if s && l {
                on = true;
            } else if !l && !s {
                on = false;
            }
            on
        })
        .collect()
}

/// The 39 feature bits per frame (bit i = feature i + 1).
pub fn relational_features(track: &BodyTrack) -> Vec<u64> {
    let n = track.frames.len();
    let mut bits = vec![0u64; n];
    let Some(first) = track.frames.first() else {
        return bits;
    };
    let units = BodyUnits::measure(first);
    for (i, (spec, vals)) in FEATURES.iter().zip(feature_values(track)).enumerate() {
        let s = units.scale(spec.unit);
        let (lax, strict): (Vec<bool>, Vec<bool>) =
            vals.iter().map(|&v| predicates(spec, v, s)).unzip();
        for (b, on) in bits.iter_mut().zip(hysteresis(&lax, &strict)) {
            if on {
                *b |= 1 << i;
            }
        }
    }
    bits
}

/// Index (0-based bit) of a feature by name.
pub fn feature_index(name: &str) -> Option<usize> {
    FEATURES.iter().position(|f| f.name == name)
}

#[cfg(test)]
#[path = "features_tests.rs"]
mod tests;
