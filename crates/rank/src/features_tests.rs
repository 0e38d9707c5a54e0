use super::*;
use Hdm::*;

/// Standing, facing +Z, left side at +X: h = 0.3, sw = 0.36, hw = 0.2, cl = 0.2, L = 1.62.
fn base() -> [DVec3; JOINTS] {
    let mut f = [DVec3::ZERO; JOINTS];
    let mut set = |h: Hdm, x: f64, y: f64, z: f64| f[h as usize] = DVec3::new(x, y, z);
    set(Root, 0.0, 1.0, 0.0);
    set(LHip, 0.1, 0.95, 0.0);
    set(RHip, -0.1, 0.95, 0.0);
    set(LKnee, 0.1, 0.5, 0.0);
    set(RKnee, -0.1, 0.5, 0.0);
    set(LAnkle, 0.1, 0.08, 0.0);
    set(RAnkle, -0.1, 0.08, 0.0);
    set(LToes, 0.1, 0.02, 0.12);
    set(RToes, -0.1, 0.02, 0.12);
    set(Belly, 0.0, 1.15, 0.0);
    set(Chest, 0.0, 1.3, 0.0);
    set(Neck, 0.0, 1.5, 0.0);
    set(Head, 0.0, 1.6, 0.0);
    set(HeadTop, 0.0, 1.75, 0.0);
    set(LShoulder, 0.18, 1.45, 0.0);
    set(RShoulder, -0.18, 1.45, 0.0);
    set(LElbow, 0.18, 1.15, 0.0);
    set(RElbow, -0.18, 1.15, 0.0);
    set(LWrist, 0.18, 0.9, 0.0);
    set(RWrist, -0.18, 0.9, 0.0);
    set(LFingers, 0.18, 0.8, 0.0);
    set(RFingers, -0.18, 0.8, 0.0);
    f
}

fn track(frames: Vec<[DVec3; JOINTS]>) -> BodyTrack {
    BodyTrack { fps: 30.0, frames }
}

fn bit(frames: Vec<[DVec3; JOINTS]>, name: &str) -> Vec<bool> {
    let i = feature_index(name).unwrap();
    relational_features(&track(frames))
        .iter()
        .map(|b| b >> i & 1 == 1)
        .collect()
}

/// One-frame poses: `edit(pose, value)` at value `inside` is on, at `outside` off.
fn flips(name: &str, inside: f64, outside: f64, edit: impl Fn(&mut [DVec3; JOINTS], f64)) {
    for (v, want) in [(inside, true), (outside, false)] {
        let mut p = base();
        edit(&mut p, v);
        assert_eq!(bit(vec![p], name), vec![want], "{name} at {v}");
    }
}

fn at(p: &mut [DVec3; JOINTS], h: Hdm, v: DVec3) {
    p[h as usize] = v;
}

#[test]
fn standing_pose_has_no_feature_on() {
    let b = base();
    let u = BodyUnits::measure(&b);
    assert!((u.humerus - 0.3).abs() < 1e-12 && (u.shoulder_width - 0.36).abs() < 1e-12);
    assert!((u.height - 1.62).abs() < 1e-12 && (u.chest_length - 0.2).abs() < 1e-12);
    assert_eq!(relational_features(&track(vec![b; 3])), vec![0; 3]);
}

#[test]
fn every_threshold_pair_with_hysteresis() {
    // Values: outside lax, between, inside strict, between, outside lax → off, off, on, on, off.
    for spec in FEATURES.iter() {
        let (l, s) = (spec.lax.0, spec.strict.0);
        let seq: Vec<f64> = match spec.test {
            Within => {
                let (lo, hi) = (spec.lax.0, spec.strict.0);
                let out = if lo > 0.0 { lo - 1.0 } else { spec.lax.1 + 1.0 };
                let mid = if lo > 0.0 {
                    0.5 * (lo + hi)
                } else {
                    0.5 * (spec.lax.1 + spec.strict.1)
                };
                let inn = 0.5 * (spec.strict.0 + spec.strict.1);
                vec![out, mid, inn, mid, out]
            }
            _ => {
                let d = s - l;
                vec![l - d, l + 0.5 * d, s + 0.01 * d, l + 0.5 * d, l - d]
            }
        };
        let (lax, strict): (Vec<bool>, Vec<bool>) =
            seq.iter().map(|&v| predicates(spec, v, 1.0)).unzip();
        assert_eq!(
            hysteresis(&lax, &strict),
            vec![false, false, true, true, false],
            "{}",
            spec.name
        );
        // Exactly at the strict threshold: on for ≥/≤, off for >/<.
        let exact = predicates(spec, s, 1.0).1;
        match spec.test {
            Ge | Le | Within => assert!(exact, "{}", spec.name),
            Gt | Lt => assert!(!exact, "{}", spec.name),
        }
    }
}

fn arm_angle(p: &mut [DVec3; JOINTS], deg: f64) {
    let e = p[RElbow as usize];
    let t = deg.to_radians();
    let dir = DVec3::new(0.0, t.cos(), t.sin());
    at(p, RWrist, e + 0.25 * dir);
    at(p, RFingers, e + 0.35 * dir);
}

#[test]
fn elbow_bent_thresholds_and_hysteresis() {
    flips("rElbowBent", 109.9, 110.1, arm_angle);
    // Lax only (between 110 and 120) never switches it on; from on it keeps it on.
    let seq = [130.0, 115.0, 105.0, 115.0, 119.9, 120.1, 115.0];
    let frames = seq
        .iter()
        .map(|&a| {
            let mut p = base();
            arm_angle(&mut p, a);
            p
        })
        .collect();
    assert_eq!(
        bit(frames, "rElbowBent"),
        vec![false, false, true, true, true, false, false]
    );
}

#[test]
fn static_features_just_inside_and_outside() {
    let e = 1e-3;
    flips("rHandAboveNeck", 0.04 + e, 0.04 - e, |p, v| {
        at(p, RWrist, DVec3::new(-0.18, 1.5 + v, 0.0))
    });
    flips("handsApart", 0.9 + e, 0.9 - e, |p, v| {
        at(p, RWrist, DVec3::new(0.18 - v, 0.9, 0.0))
    });
    flips("rFootBehindLLeg", 0.1125 + e, 0.1125 - e, |p, v| {
        at(p, RAnkle, DVec3::new(-0.1, 0.08, -v))
    });
    flips("lFootBehindRLeg", 0.1125 + e, 0.1125 - e, |p, v| {
        at(p, LAnkle, DVec3::new(0.1, 0.08, -v))
    });
    flips("rFootRaised", 0.36 + e, 0.36 - e, |p, v| {
        at(p, RToes, DVec3::new(-0.1, 0.02 + v, 0.12))
    });
    flips("feetApart", 0.63 + e, 0.63 - e, |p, v| {
        at(p, RAnkle, DVec3::new(0.1 - v, 0.08, 0.0))
    });
    flips("rKneeBent", 109.9, 110.1, |p, deg| {
        let k = p[RKnee as usize];
        let t = deg.to_radians();
        at(p, RAnkle, k + 0.42 * DVec3::new(0.0, t.cos(), -t.sin()));
    });
    flips("feetCrossed", 0.125 + e, 0.125 - e, |p, x| {
        at(p, RAnkle, DVec3::new(x, 0.08, 0.0))
    });
    let humerus = |p: &mut [DVec3; JOINTS], phi: f64| {
        let s = p[RShoulder as usize];
        let t = phi.to_radians();
        at(p, RElbow, s + 0.3 * DVec3::new(-t.sin(), -t.cos(), 0.0));
    };
    flips("rHumerusAbducted", 30.1, 29.9, humerus);
    flips("lHumerusAbducted", 30.1, 29.9, |p, phi| {
        let s = p[LShoulder as usize];
        let t = phi.to_radians();
        at(p, LElbow, s + 0.3 * DVec3::new(t.sin(), -t.cos(), 0.0));
    });
    flips("rFemurAbducted", 50.1, 49.9, |p, phi| {
        let h = p[RHip as usize];
        let t = phi.to_radians();
        at(p, RKnee, h + 0.45 * DVec3::new(-t.sin(), -t.cos(), 0.0));
    });
    flips("rootBehindFeet", 0.15 + e, 0.15 - e, |p, v| {
        at(p, Root, DVec3::new(0.0, 1.0, -v))
    });
    flips("spineHorizontal", 70.1, 69.9, |p, phi| {
        let t = phi.to_radians();
        at(p, Neck, DVec3::new(0.0, 1.0 + 0.5 * t.cos(), 0.5 * t.sin()));
    });
    flips("rHandLow", 0.36 - e, 0.36 + e, |p, v| {
        at(p, RFingers, DVec3::new(-0.18, 0.02 + v, 0.0))
    });
    let rot = |p: &mut [DVec3; JOINTS], v: f64| {
        for h in [LShoulder, LElbow] {
            p[h as usize].z = v;
        }
    };
    flips("shouldersRotRight", 0.12 + e, 0.12 - e, rot);
    flips("shouldersRotLeft", -0.12 - e, -0.12 + e, rot);
    flips("xzExtentLarge", 0.975 + e, 0.975 - e, |p, v| {
        at(p, RWrist, DVec3::new(0.18 - v, 0.9, 0.0))
    });
}

#[test]
fn extent_measured_against_first_frame_height() {
    // Frame 0 sets L = 1.62; frame 1 squashes the body to a height of 0.8·L ± ε.
    for (target, want) in [(0.8 * 1.62 - 1e-3, true), (0.8 * 1.62 + 1e-3, false)] {
        let b = base();
        let s = target / 1.73;
        let squashed = b.map(|p| DVec3::new(p.x, 0.02 + (p.y - 0.02) * s, p.z));
        assert_eq!(bit(vec![b, squashed], "yExtentSmall"), vec![false, want]);
    }
}

#[test]
fn speeds_are_in_humerus_lengths_per_second() {
    let moving = |speed: f64, dir: DVec3| -> Vec<[DVec3; JOINTS]> {
        (0..10)
            .map(|k| base().map(|p| p + dir * speed * k as f64 / 30.0))
            .collect()
    };
    // rootFast: strict 2.3h = 0.69 m/s, lax 2h = 0.6 m/s.
    assert!(bit(moving(0.70, DVec3::X), "rootFast").iter().all(|&b| b));
    assert!(bit(moving(0.68, DVec3::X), "rootFast").iter().all(|&b| !b));
    // The whole body at 0.8 m/s: hands and feet fast (≥ 2.5h = 0.75), but hands do not move
    // relative to the trunk.
    let f = relational_features(&track(moving(0.8, DVec3::Z)));
    for name in [
        "rHandFast",
        "lHandFast",
        "rFootFast",
        "lFootFast",
        "rootFast",
    ] {
        let i = feature_index(name).unwrap();
        assert!(f.iter().all(|b| b >> i & 1 == 1), "{name}");
    }
    for name in [
        "rHandMovesFront",
        "handsMoveTogether",
        "rHandMovesAwayFromRoot",
    ] {
        let i = feature_index(name).unwrap();
        assert!(f.iter().all(|b| b >> i & 1 == 0), "{name}");
    }
    // The right wrist alone moving forward at 1.8h/s ± 0.01 (strict threshold 0.54 m/s).
    for (v, want) in [(0.55, true), (0.53, false)] {
        let frames: Vec<_> = (0..12)
            .map(|k| {
                let mut p = base();
                p[RWrist as usize].z = v * k as f64 / 30.0;
                p
            })
            .collect();
        assert!(
            bit(frames, "rHandMovesFront").iter().all(|&b| b == want),
            "{v}"
        );
    }
}
