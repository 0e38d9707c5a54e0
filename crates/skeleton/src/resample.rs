//! Resampling a motion to another frame rate: slerp for rotations, lerp for translations.

use crate::{Motion, Pose};

/// Upper bound on the resampled frame count (about 10 days at 120 fps).
pub const MAX_FRAMES: usize = 100_000_000;

/// Resamples `motion` to `fps`: frames at `t = i / fps` for `i = 0 ..= floor(duration * fps)`,
/// each interpolated between the two surrounding source frames.
///
/// Returns the motion unchanged when `fps` is not positive and finite, it has no frames, or the
/// result would exceed [`MAX_FRAMES`].
pub fn resample(motion: &Motion, fps: f64) -> Motion {
    // Small tolerance so that e.g. 2 s at 30 fps gives 61 frames despite rounding.
    let frames = (motion.duration() * fps + 1e-9).floor() + 1.0;
    if !(fps.is_finite() && fps > 0.0)
        || motion.poses.is_empty()
        || motion.frame_time <= 0.0
        || !frames.is_finite()
        || frames > MAX_FRAMES as f64
    {
        return motion.clone();
    }
    let last = motion.poses.len() - 1;
    let count = frames as usize;
    let poses = (0..count)
        .map(|i| {
            let u = i as f64 / fps / motion.frame_time;
            let i0 = (u.floor() as usize).min(last);
            let i1 = (i0 + 1).min(last);
            let a = (u - i0 as f64).clamp(0.0, 1.0);
            match (motion.poses.get(i0), motion.poses.get(i1)) {
                (Some(p0), Some(p1)) => interpolate(p0, p1, a),
                _ => Pose::identity(motion.skeleton.len()),
            }
        })
        .collect();
    Motion {
        skeleton: motion.skeleton.clone(),
        poses,
        frame_time: 1.0 / fps,
    }
}

/// Pose between `a` (at 0) and `b` (at 1), shortest-arc slerp per joint.
pub fn interpolate(a: &Pose, b: &Pose, t: f64) -> Pose {
    let rotations = a
        .rotations
        .iter()
        .zip(&b.rotations)
        .map(|(qa, qb)| qa.slerp(*qb, t).normalize())
        .collect();
    let local_translations = match (&a.local_translations, &b.local_translations) {
        (Some(ta), Some(tb)) => Some(ta.iter().zip(tb).map(|(x, y)| x.lerp(*y, t)).collect()),
        (ta, _) => ta.clone(),
    };
    Pose {
        root_translation: a.root_translation.lerp(b.root_translation, t),
        rotations,
        local_translations,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Joint, Skeleton};
    use glam::{DQuat, DVec3};

    fn spinning(frames: usize, frame_time: f64, rate: f64) -> Motion {
        let skeleton = Skeleton::new(vec![Joint {
            name: "root".into(),
            parent: None,
            offset: DVec3::ZERO,
            end_site: Some(DVec3::X),
        }])
        .unwrap();
        let axis = DVec3::new(1.0, 2.0, -0.5).normalize();
        let poses = (0..frames)
            .map(|i| {
                let t = i as f64 * frame_time;
                Pose {
                    root_translation: DVec3::new(t, 0.0, 0.0),
                    rotations: vec![DQuat::from_axis_angle(axis, rate * t)],
                    local_translations: None,
                }
            })
            .collect();
        Motion {
            skeleton,
            poses,
            frame_time,
        }
    }

    #[test]
    fn constant_rate_rotation_stays_on_geodesic() {
        let rate = 1.3; // rad/s, well below the half-turn per frame limit
        let m = spinning(121, 1.0 / 120.0, rate);
        let axis = DVec3::new(1.0, 2.0, -0.5).normalize();
        let r = resample(&m, 50.0);
        assert_eq!(r.frame_count(), (1.0f64 * 50.0).floor() as usize + 1);
        for (i, pose) in r.poses.iter().enumerate() {
            let t = i as f64 / 50.0;
            let exact = DQuat::from_axis_angle(axis, rate * t);
            assert!(pose.rotations[0].angle_between(exact) < 1e-9, "frame {i}");
            assert!((pose.root_translation.x - t).abs() < 1e-12);
        }
    }

    #[test]
    fn frame_count_is_floor_duration_times_fps_plus_one() {
        let m = spinning(100, 0.01, 1.0); // 0.99 s
        assert_eq!(resample(&m, 30.0).frame_count(), 30); // floor(29.7) + 1
        assert_eq!(resample(&m, 120.0).frame_count(), 119); // floor(118.8) + 1
        assert_eq!(resample(&m, 100.0).frame_count(), 100);
        assert!((resample(&m, 30.0).fps() - 30.0).abs() < 1e-12);
    }
}
